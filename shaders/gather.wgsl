// Angular-extent gather (Isidoro & Mitchell 2005). Mirrored by src/reference/gather.rs and
// src/geometry/region.rs, function for function, but for two walks of the GPU's own: the
// mirror walks and the half-space rows of whole-face walks (`accumulate`), which take the same
// taps in another order, within f32 rounding.
//
// Every output texel sums, over the per-face regions of its cone, the source texels whose
// centre passes the chord-length inside test, weighted by the kernel fall-off; the source
// arrives multiplied by each texel's solid angle (weight.wgsl), so `.w` accumulates Σ w·Ω.
//
// Two schedules of the same walk (`accumulate`), 8×8 workgroups, z = face:
// - `gather`: one invocation per output texel walks its own cone.
// - `gather_quad`: one invocation walks one region holding the cones of a 2×2 block of output
//   texels and weights every tap for all four, so each load (what bounds lavapipe) serves
//   four texels. Chosen per level where the shared region stays tight (src/gpu/gather.rs).
// - `gather_wide`: a workgroup of WIDE_LANES invocations shares one output texel's walk, each
//   taking every WIDE_LANES-th texel of a row, and adds up the parts in workgroup memory. For
//   wide cones over few output texels: neighbouring lanes load neighbouring texels, and all
//   cores get work.
// - `gather_probe`, `gather_probe_texel`: `gather_wide` and `gather` over a list of output texels
//   (the accuracy check's exact values), their sums left for the host to add and divide.
// - `gather_wide_quad`: both at once, a workgroup sharing one 2×2 block's walk. The lanes of
//   a SIMD batch then walk the same rows (no lane waits for a longer row of another cone, as
//   in `gather_quad` once its lanes' blocks lie far apart), and each load serves four texels.
//
// Mirror walks (FLAG_MIRROR, FLAG_MIRROR_Y, both block schedules): the cube, its texel grid and
// every kernel are symmetric under the reflections x → −x and y → −y. The first maps column x
// of a face to column N − 1 − x of face f ^ 1 (±X) or of f itself (the other four), the second
// row y to row N − 1 − y of face f ^ 1 (±Y) or of f (see cube.wgsl's face bases). So the
// top-left quarter of every face walks, and each tap's weight for a block texel serves the
// texel's three images too, whose source texels are the tap's images: three more loads and
// twelve more sums per tap instead of twelve more weights. On lavapipe the weights are the cost:
// a 256² exact bake's gather (`bench`, minimum of five runs) took 875 ms against 1306 ms with
// x → −x alone, and 680 ms against 942 ms with both, in a later pair. The images' taps are
// those their own walks would take (exactly where N is a power of two), summed in another
// order: within f32 rounding of the direct walk (`tests/gather.rs`,
// `mirror_walks_match_direct_walks`). Not for moments levels (a texel's
// energy centroid is the scene's, not symmetric), seam-remapped directions, windowed sources
// or faces that are not a multiple of four (src/gpu/gather_items.rs, `GatherWork::new`).
//
// Work per invocation is split into chunks of at most `chunk_taps` taps of its walk: a
// submission then has bounded cost (driver watchdogs), and lavapipe, whose gallivm silently
// ends the loops of a workgroup after 65535 iterations in total, never truncates a sum.
// Partial sums pass between chunks through `accum`.

// Keep in sync with GatherParams in src/gpu/gather.rs.
struct GatherParams {
    src_size: u32,
    dst_size: u32,
    // First output row of this tile and the number of rows it covers.
    row_offset: u32,
    row_count: u32,
    // Bit 1: walk every texel (the brute-force check). Bit 2: first chunk. Bit 3: last chunk.
    // Bit 4: the source is bound in windows, and this item's may not hold every tap.
    // Bit 5: the cone is a few texels wide: the precise inside test (FLAG_PRECISE_RIM).
    flags: u32,
    // Face of the tile's first output texels: the dispatch's z counts from it.
    face_first: u32,
    // The inflated cone reaches 90°: walk whole faces.
    region_whole: u32,
    // This chunk covers taps [chunk_index·chunk_taps, (chunk_index+1)·chunk_taps) of the walk.
    chunk_index: u32,
    chunk_taps: u32,
    // Output direction remapping: 0 none, 1 stretch, 2 warp (output_direction in cube.wgsl).
    direction_mode: u32,
    // Output texel index where the dst, accum and counts bindings start (their window).
    dst_base: u32,
    // Source texel index where the src and moments bindings start.
    src_base: u32,
    // Inside test: |d − c|² ≤ 4 sin²(θmax/2), computed in f64 on the CPU.
    chord2_max: f32,
    inv_half_angle: f32,
    // Cosine power: the exponent n. GGX: k = (1 − α²)/(4α²) (see ggx_weight in src/plan/kernel.rs).
    cosine_power: f32,
    // 1/(2σ²) of the angular Gaussian.
    gauss_k: f32,
    // sin, sin² and cos of the slightly inflated half-angle the regions are built from.
    region_sin: f32,
    region_sin2: f32,
    region_cos: f32,
    // ∫ cosⁿθ dΩ over the cone, computed in f64: what a moments level divides its sums by.
    lobe_integral: f32,
    // Cosine power: n·log2(1 − c²/2) = c²·(s₀ + c²·(s₁ + …)), s_k = −n·log2(e)/(2^(k+1)·(k+1))
    // (ln(1 − x)'s series with n, log2(e) and x = c²/2 folded in, in f64 on the CPU), in
    // `series[k / 4][k % 4]` for k < 10; `series[2].z` = n; `series[2].w` 1 where the cone reaches
    // x = 1/4, past the series (`power_log`), else 0.
    series: array<vec4<f32>, 3>,
    // The source window: global rows [src_row_first, src_row_end) of the source (row g is row
    // g mod N of face g / N; src/gpu/window.rs). Taps outside it are another item's.
    src_row_first: u32,
    src_row_end: u32,
    // First output column of this tile and the number of columns it covers (the whole row
    // but where a patched level gathers only some tiles; probes ignore them).
    col_offset: u32,
    col_count: u32,
    // GGX: a split lobe's share, the weight times 1 − clamp(a·c² + b, 0, 1) for (a, b)
    // (plan::Ramp in src/plan/split.rs; zero where the lobe is whole).
    ramp: vec2<f32>,
    // Probes: the source window's rows are walked in runs of `probe_run_rows` rows (0: the
    // window whole), one run per workgroup row of the dispatch (its y), so that a few texels'
    // long walks fill the device's cores; run y is run `probe_run_base` + y of the
    // `probe_runs` of every texel, whose sums are stored apart (`probe_slot`).
    probe_runs: u32,
    probe_run_rows: u32,
    probe_run_base: u32,
    _pad_probe: array<u32, 3>,
}

const FLAG_ALL_TEXELS: u32 = 2u;
const FLAG_FIRST_CHUNK: u32 = 4u;
const FLAG_LAST_CHUNK: u32 = 8u;
const FLAG_WINDOWED: u32 = 16u;
// Bit 5: a cone a few source texels wide, whose rim passes within f32 rounding of texel
// centres: the inside test takes its chord from face points (`precise_chord2`).
const FLAG_PRECISE_RIM: u32 = 32u;
// Bit 6: a block walk also gathers its blocks' mirror images under x → −x (`accumulate`).
const FLAG_MIRROR: u32 = 64u;
// Bit 8: … and under y → −y; with bit 6 also under both.
const FLAG_MIRROR_Y: u32 = 256u;
// Bit 7, with bit 6 or 8 or both: write only the image under all the reflections asked for (a
// patch's piece in another quarter of a face than the top left).
const FLAG_MIRROR_ONLY: u32 = 128u;

// Kernel ids of the `KERNEL` override: the fall-offs, cosine power split by the reach of
// x = 1 − cos θ in its cone (how much of ln(1 − x)'s series it needs), and GGX (n = v = r,
// times N·L; `cosine_power` carries k = (1 − α²)/(4α²)). Keep in sync with `KERNEL_IDS` in
// src/gpu/gather.rs (checked by tests/shaders.rs).
const KERNEL_DISC: u32 = 0u;
const KERNEL_CONE: u32 = 1u;
const KERNEL_COSINE: u32 = 2u;
const KERNEL_GAUSSIAN: u32 = 3u;
// x < 0.02
const KERNEL_POWER_4: u32 = 4u;
// x < 1/16
const KERNEL_POWER_6: u32 = 5u;
// x < 1/4
const KERNEL_POWER_10: u32 = 6u;
// beyond
const KERNEL_POWER: u32 = 7u;
const KERNEL_GGX: u32 = 8u;
override KERNEL: u32 = 0u;

// A moments level (LevelPlan::moments in src/plan/mod.rs): each source texel's energy sits at its
// energy centroid, read from `moments`, and the lobe widens by the energy's spread there.
override MOMENTS: bool = false;

// The source (and a moments level's moments) are read from `src_texture` (and
// `moments_texture`), 2D arrays of N×N layers, one per face, not from the storage buffers:
// lavapipe loads a storage buffer lane by lane in a loop, and fetches texels 8–9× faster
// (src/gpu/source_texture.rs). They are read-only storage textures, not sampled ones: a sampled
// texture's `textureLoad` takes a mip level, which lavapipe resolves lane by lane in an outlined
// fetch (11 % of an exact bake's time), and a storage texture's binds one level. Off where the
// source is larger than the adapter's textures.
override TEXTURE_SOURCE: bool = false;

// Keep in sync with src/geometry/region.rs.
const INDEX_MARGIN: f32 = 0.01;
const TINY: f32 = 1e-6;
const UNBOUNDED: f32 = 4.0;

// The uniforms, in a read-only storage buffer rather than a uniform one: at a pipeline's first
// dispatch lavapipe tries the shader again with the uniforms that steer its branches and loops
// inlined as constants (re-running its NIR optimisation over the whole shader), and keeps that
// try only where it shrinks the shader by half, which it never does here. With nothing in a
// uniform buffer it does not try (src/gpu/device.rs, `params_entry`). Read once per walk, or
// per texel in `finish`, so the storage loads cost nothing measurable.
@group(0) @binding(0) var<storage, read> params: GatherParams;
// Source texels weighted by solid angle: rgb·Ω, Ω (or rgb, 1 without solid-angle weighting).
// Their directions are computed where they are walked, not read from the normalizer table.
@group(0) @binding(1) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> dst: array<vec4<f32>>;
// Partial sums between chunks: Σ w·rgb·Ω, Σ w·Ω.
@group(0) @binding(3) var<storage, read_write> accum: array<vec4<f32>>;
// Per output texel: source texels visited and inside its cone, summed over the chunks. Plain
// stores, one slot per texel: atomics on shared counters serialise the lanes and cost lavapipe
// more than a short walk itself.
@group(0) @binding(4) var<storage, read_write> counts: array<vec2<u32>>;
// Moments levels: per source texel xyz = Σ L·Ω·d and w = Σ L·Ω over the base texels it holds
// (reduce.wgsl); other levels bind something else here and never read it.
@group(0) @binding(5) var<storage, read> moments: array<vec4<f32>>;
// `src` and `moments` as read-only storage textures, read where TEXTURE_SOURCE is set (other
// pipelines bind a 1×1 stand-in here, as texture-source pipelines bind one at `src` and
// `moments`).
@group(0) @binding(7) var src_texture: texture_storage_2d_array<rgba32float, read>;
@group(0) @binding(8) var moments_texture: texture_storage_2d_array<rgba32float, read>;

// Source texel `i` (its index in the source, counted from the window's start), which is
// texel (x, y) of face f.
fn source_texel(i: u32, f: u32, x: u32, y: u32) -> vec4<f32> {
    if (TEXTURE_SOURCE) {
        return textureLoad(src_texture, vec2(x, y), f);
    }
    return src[i];
}

// Source texel `t` (its index face·N² + y·N + x in the whole source).
fn source_at(t: u32) -> vec4<f32> {
    let n = params.src_size;
    return source_texel(t - params.src_base, t / (n * n), t % n, (t / n) % n);
}

// The cone the regions are built from: sin² and cos of its half-angle, or whole faces.
struct RegionCone {
    sin2: f32,
    cos: f32,
    whole: bool,
}

// asin to f32 accuracy (the Cephes asinf polynomial). Vulkan lets asin be as loose as its
// atan (4096 ULP), and lavapipe's is off by ~1e-4, which shows in cone and Gaussian weights.
fn asin_accurate(x: f32) -> f32 {
    var z: f32;
    var s: f32;
    let big = x > 0.5;
    if (big) {
        z = 0.5 * (1.0 - x);
        s = sqrt(z);
    } else {
        z = x * x;
        s = x;
    }
    let p = ((((4.2163199048e-2 * z + 2.4181311049e-2) * z + 4.5470025998e-2) * z + 7.4953002686e-2) * z + 1.6666752422e-1) * z * s + s;
    return select(p, 1.5707963267948966 - 2.0 * p, big);
}

fn angle_of_chord2(c2: f32) -> f32 {
    return 2.0 * asin_accurate(min(0.5 * sqrt(c2), 1.0));
}

// n·log2(1 − c²/2) by ln(1 − x)'s series (WGSL has no log1p, and lavapipe's log is only good to
// 5e-7 absolute, which an exponent n in the thousands turns into 1e-3), to f32 accuracy where
// the truncation allows: 4 terms for x = c²/2 < 0.02 (truncation below 4e-8 relative), 6 for
// x < 1/16 (below 1e-8), 10 for x < 1/4 (below 1e-7). The coefficients come folded (`series`).
// Evaluated by Estrin's scheme (pairs of terms, then powers of c⁴), not Horner's: lavapipe emits
// no fused multiply-adds, so Horner's rule is a chain of 2·terms dependent operations per tap
// and texel, and halving its depth made the levels that take 6 and 10 terms 15–30 % faster.
fn power_log_4(c2: f32, k: KernelConstants) -> f32 {
    let s = k.series[0];
    let q = c2 * c2;
    return c2 * ((s.x + c2 * s.y) + q * (s.z + c2 * s.w));
}

fn power_log_6(c2: f32, k: KernelConstants) -> f32 {
    let s = k.series[0];
    let t = k.series[1];
    let q = c2 * c2;
    return c2 * ((s.x + c2 * s.y) + q * ((s.z + c2 * s.w) + q * (t.x + c2 * t.y)));
}

fn power_log_10(c2: f32, k: KernelConstants) -> f32 {
    let s = k.series[0];
    let t = k.series[1];
    let v = k.series[2];
    let q = c2 * c2;
    let q2 = q * q;
    let low = (s.x + c2 * s.y) + q * (s.z + c2 * s.w);
    let high = (t.x + c2 * t.y) + q * (t.z + c2 * t.w);
    return c2 * (low + q2 * (high + q2 * (v.x + c2 * v.y)));
}

// On all of [0, 2]: the series below x = 1/4, the built-in log above (reached only by wide
// lobes, whose small n keeps the log's error small), branch-free where the level's cone reaches
// past the series. Elsewhere (`series[2].w` = 0) the series alone, as `power_log_10`, so that a
// plan's narrow and wide cones may share this variant's pipeline (src/gpu/series.rs,
// `SharedSeries`); lavapipe still computes the logarithm for the lanes it masks off.
fn power_log(c2: f32, k: KernelConstants) -> f32 {
    let series = power_log_10(c2, k);
    if (k.series[2].w == 0.0) {
        return series;
    }
    let x = 0.5 * c2;
    return select(series, k.series[2].z * log2(1.0 - x), x >= 0.25);
}

// 2^u for u in [−126, 0] (a weight's exponent), without the built-in's range checks or a
// float-to-int conversion (WGSL's saturates, which costs): adding 1.5·2^23 rounds u to the
// integer k in the low mantissa bits, f = u − k in [−½, ½] takes a degree-5 polynomial
// (relative error below 1e-7; by Estrin's scheme, as `power_log_4`), and 2^k is k + 127 moved
// into the exponent bits.
const ROUND_MAGIC: f32 = 12582912.0;
const ROUND_MAGIC_BITS: u32 = 0x4B400000u;

fn exp2_small(u: f32) -> f32 {
    let v = max(u, -126.0);
    let k = bitcast<i32>(bitcast<u32>(v + ROUND_MAGIC) - ROUND_MAGIC_BITS);
    let f = v - f32(k);
    let f2 = f * f;
    let p = (1.00000007 + f * 0.693146967) + f2 * ((0.240221197 + f * 0.0555071328) + f2 * (0.00967554174 + f * 0.0013276472));
    return p * bitcast<f32>(u32(k + 127) << 23u);
}

// The kernel's constants, read from the uniforms once per walk and passed down as values: the
// tap loop then holds them in registers instead of loading them for every tap.
struct KernelConstants {
    series: array<vec4<f32>, 3>,
    inv_half_angle: f32,
    gauss_k: f32,
    // The cosine power n, or GGX's k.
    power: f32,
    chord2_max: f32,
    // GGX: a split lobe's share (GatherParams.ramp).
    ramp: vec2<f32>,
}

fn kernel_constants() -> KernelConstants {
    return KernelConstants(params.series, params.inv_half_angle, params.gauss_k, params.cosine_power, params.chord2_max, params.ramp);
}

// `widen` is a moments tap's widening of the lobe (`moment_tap`; `no_widening()` elsewhere): for
// cosine power the scale n'/n, the lobe cosⁿ' widened to n' = scale·n, times scale so that its
// integral stays that of cosⁿ; for GGX a = 4k·v (below). Other kernels ignore it.
fn kernel_weight(c2: f32, k: KernelConstants, widen: f32) -> f32 {
    if (KERNEL == KERNEL_DISC) {
        return 1.0;
    } else if (KERNEL == KERNEL_CONE) {
        return max(1.0 - angle_of_chord2(c2) * k.inv_half_angle, 0.0);
    } else if (KERNEL == KERNEL_COSINE) {
        return max(1.0 - 0.5 * c2, 0.0);
    } else if (KERNEL == KERNEL_GAUSSIAN) {
        let theta = angle_of_chord2(c2);
        return exp(-theta * theta * k.gauss_k);
    } else if (KERNEL == KERNEL_GGX) {
        // D_GGX(cos(θ/2))·cos θ over its peak: cos θ / (1 + c²·k)², rational in c², with no
        // cancellation for small α (the plan keeps the cone within 90°, so cos θ ≥ 0).
        // A moments tap blurs it by its energy's spread v to second order (the heat equation:
        // w + v/2·Δw), a = 4k·v = `widen` (0 elsewhere; see moment_tap): the core widens, the
        // tail and the integral stay. Mirrors Falloff::widened in src/reference/gather.rs.
        // One division per tap and texel: lavapipe divides at a fraction of its multiply rate.
        // A split lobe's core or tail takes its share (1 where the lobe is whole).
        let kr2 = c2 * k.power;
        let q = 1.0 + kr2;
        let r = 1.0 / (q * q);
        let share = 1.0 - clamp(c2 * k.ramp.x + k.ramp.y, 0.0, 1.0);
        return max(1.0 - 0.5 * c2, 0.0) * share * r * max(1.0 + widen * (2.0 * kr2 - 1.0) * r, 0.0);
    }
    var u: f32;
    if (KERNEL == KERNEL_POWER_4) {
        u = power_log_4(c2, k);
    } else if (KERNEL == KERNEL_POWER_6) {
        u = power_log_6(c2, k);
    } else if (KERNEL == KERNEL_POWER_10) {
        u = power_log_10(c2, k);
    } else {
        u = power_log(c2, k);
    }
    return widen * exp2_small(widen * u);
}

// `kernel_weight`'s `widen` of a tap that is not widened: GGX's a = 0, cosine power's scale 1.
fn no_widening() -> f32 {
    return select(1.0, 0.0, KERNEL == KERNEL_GGX);
}

// Where a moments tap's energy sits and how its lobe widens, for the kernel constant `power`
// (n, or GGX's k): xyz the energy centroid of source texel i, w its `widen` for
// `kernel_weight`: for cosine power the scale 1/(1 + n·v), for GGX a = 4k·v itself (no
// division); v is its energy's per-axis angular variance (moments_final in reduce.wgsl), and
// m = n for cosⁿ and 4k for GGX its factor (moments_widening in src/plan/kernel.rs). As
// moment_tap in src/reference/gather.rs, which hands GGX the scale too and turns it back into
// a in Falloff::widened.
fn moment_tap(i: u32, f: u32, x: u32, y: u32, power: f32) -> vec4<f32> {
    var m: vec4<f32>;
    if (TEXTURE_SOURCE) {
        m = textureLoad(moments_texture, vec2(x, y), f);
    } else {
        m = moments[i];
    }
    let ggx = KERNEL == KERNEL_GGX;
    let spread = select(power, 4.0 * power, ggx) * m.w;
    return vec4(m.xyz, select(1.0 / (1.0 + spread), spread, ggx));
}

// Interval of t along p(t) = t·e_t + w·e_w + e_n inside the real nappe of the cone with local
// axis (ct, cw, cn); empty when x > y. See line_span in src/geometry/region.rs.
fn line_span(cone: RegionCone, ct: f32, cw: f32, cn: f32, w: f32) -> vec2<f32> {
    let m = cw * w + cn;
    let q = 1.0 + w * w;
    let e = cw - cn * w;
    let disc = cone.sin2 * q - e * e;
    if (disc < 0.0) {
        return vec2(1.0, -1.0);
    }
    let a = cone.sin2 - (cw * cw + cn * cn);
    if (abs(a) <= TINY) {
        return vec2(-UNBOUNDED, UNBOUNDED);
    }
    let b = ct * m;
    let root = cone.cos * sqrt(disc);
    let r1 = (-b + root) / a;
    let r2 = (-b - root) / a;
    let lo = min(r1, r2);
    let hi = max(r1, r2);
    if (a < 0.0) {
        let mid = -b / a;
        if (ct * mid + m > 0.0) {
            return vec2(lo, hi);
        }
        return vec2(1.0, -1.0);
    } else if (ct > 0.0) {
        return vec2(hi, UNBOUNDED);
    }
    return vec2(-UNBOUNDED, lo);
}

// Whether the cone with local axis c may reach the face: false only where it cannot (its
// axis is farther than θ + arccos(1/√3) from the normal). See may_reach_face in
// src/geometry/region.rs.
fn may_reach_face(cone: RegionCone, c: vec3<f32>) -> bool {
    let reach_cos = cone.cos * 0.57735027 - sqrt(cone.sin2) * 0.81649658;
    return cone.whole || c.z >= reach_cos - 1e-4;
}

// Range of row coordinates b the cone reaches on a face, for local axis c. See face_rows in
// src/geometry/region.rs.
fn face_rows(cone: RegionCone, c: vec3<f32>) -> vec2<f32> {
    var lo = UNBOUNDED;
    var hi = -UNBOUNDED;
    for (var k = 0; k < 2; k++) {
        let edge = select(-1.0, 1.0, k == 1);
        // Left and right edges: lines along b.
        let s = line_span(cone, c.y, c.x, c.z, edge);
        let s0 = max(s.x, -1.0);
        let s1 = min(s.y, 1.0);
        if (s0 <= s1) {
            lo = min(lo, s0);
            hi = max(hi, s1);
        }
        // Top and bottom edges: lines along a.
        let t = line_span(cone, c.x, c.y, c.z, edge);
        if (max(t.x, -1.0) <= min(t.y, 1.0)) {
            lo = min(lo, edge);
            hi = max(hi, edge);
        }
    }
    let s2 = cone.sin2;
    let qa = s2 - c.z * c.z;
    let qb = c.y * c.z;
    let qdisc = s2 * (c.y * c.y + c.z * c.z - s2);
    let row_a = s2 - (c.y * c.y + c.z * c.z);
    if (qdisc >= 0.0) {
        if (abs(qa) <= TINY || abs(row_a) <= TINY) {
            lo = -1.0;
            hi = 1.0;
        } else {
            let root = sqrt(qdisc);
            for (var k = 0; k < 2; k++) {
                let v = (-qb + select(-root, root, k == 0)) / qa;
                let u = -(c.x * (c.y * v + c.z)) / row_a;
                if (abs(v) <= 1.0 && abs(u) <= 1.0 && c.x * u + c.y * v + c.z > 0.0) {
                    lo = min(lo, v);
                    hi = max(hi, v);
                }
            }
        }
    }
    return vec2(lo, hi);
}

// Margin on p·axis for the half-space walk's bound (f32 rounding of the local axis and of the
// texel coordinates is about 1e-7).
const HALF_SPACE_MARGIN: f32 = 1e-4;

// Columns of row b (its face-plane coordinate) whose centres a have c.z + b·c.y + a·c.x ≥ h:
// the half-space walk's row span (`accumulate`), for the local axis c.
fn half_space_cols(c: vec3<f32>, b: f32, h: f32, n: u32) -> vec2<i32> {
    let rest = h - c.z - b * c.y;
    if (abs(c.x) <= TINY) {
        // No bound along the row: all of it or none.
        return select(vec2(1, 0), vec2(0, i32(n) - 1), rest <= 0.0);
    }
    let a = rest / c.x;
    let span = select(vec2(-UNBOUNDED, a), vec2(a, UNBOUNDED), c.x > 0.0);
    return texel_range(span, n);
}

// Texel indices [x, y] whose centres lie in the coordinate interval s; empty when x > y.
fn texel_range(s: vec2<f32>, n: u32) -> vec2<i32> {
    let half_n = 0.5 * f32(n);
    let lo = clamp(s.x, -2.0, 2.0);
    let hi = clamp(s.y, -2.0, 2.0);
    let first = max(i32(ceil((lo + 1.0) * half_n - 0.5 - INDEX_MARGIN)), 0);
    let last = min(i32(floor((hi + 1.0) * half_n - 0.5 + INDEX_MARGIN)), i32(n) - 1);
    return vec2(first, last);
}


// One output texel's share of a walk: Σ w·(rgb·Ω, Ω) and how many taps were inside its cone.
struct Taps {
    sum: vec4<f32>,
    inside: u32,
}

// What one walk gathered for up to four output texels.
struct Walked {
    t0: Taps,
    t1: Taps,
    t2: Taps,
    t3: Taps,
    visited: u32,
    // Mirror walks: the sums of the four texels' images under x → −x (m), y → −y (y) and both
    // (z); their inside counts are t0..t3's.
    m: Sums4,
    y: Sums4,
    z: Sums4,
}

// Four texels' sums Σ w·(rgb·Ω, Ω).
struct Sums4 {
    s0: vec4<f32>,
    s1: vec4<f32>,
    s2: vec4<f32>,
    s3: vec4<f32>,
}

// `sums` plus `value` weighted for each of the four texels.
fn add_weighted(sums: Sums4, value: vec4<f32>, w0: f32, w1: f32, w2: f32, w3: f32) -> Sums4 {
    return Sums4(sums.s0 + value * w0, sums.s1 + value * w1, sums.s2 + value * w2, sums.s3 + value * w3);
}

fn add_sums(a: Sums4, b: Sums4) -> Sums4 {
    return Sums4(a.s0 + b.s0, a.s1 + b.s1, a.s2 + b.s2, a.s3 + b.s3);
}

// One tap's weight for one output texel (0 outside its cone) and whether it is inside.
struct TapWeight {
    w: f32,
    inside: u32,
}

// One tap of a shared walk for one output texel: in where `dir` (its centre) is inside the
// cone, weighed at `at` (its centre, or a moments tap's centroid). Branch-free: lavapipe runs a
// branch's body for the whole SIMD batch anyway and blends each sum it writes.
fn tap(dir: vec3<f32>, at: vec3<f32>, axis: vec3<f32>, k: KernelConstants, widen: f32) -> TapWeight {
    let d = dir - axis;
    let c2 = dot(d, d);
    let inside = c2 <= k.chord2_max;
    let e = at - axis;
    return TapWeight(select(0.0, kernel_weight(dot(e, e), k, widen), inside), select(0u, 1u, inside));
}

// |d − c|² for the directions d = p/|p| and c = q/|q| of face-plane points p and q (a source
// texel's and an output texel's), to f32 accuracy relative to itself. The plain difference of
// the f32 unit vectors errs by ~1e-7 absolute, which is 4e-4 of a one-texel chord at 4096², as
// much as next-to-edge neighbours lie off that cone's rim (about 1/N relative): f32 and f64
// then decide them differently. Here p − q is exact (±1s and texel coordinates, dyadic for
// power-of-two sizes) and d − c = (p − q)/|p| + q·(1/|p| − 1/|q|), with
// 1/|p| − 1/|q| = (q − p)·(q + p) / (|p|·|q|·(|p| + |q|)): no cancellation anywhere.
// The f64 reference needs no such care (src/reference/gather.rs).
fn precise_chord2(p: vec3<f32>, q: vec3<f32>) -> f32 {
    let pq = p - q;
    let ip = inverseSqrt(dot(p, p));
    let iq = inverseSqrt(dot(q, q));
    let inverse_difference = dot(-pq, q + p) * ip * iq / (1.0 / ip + 1.0 / iq);
    let c = pq * ip + q * inverse_difference;
    return dot(c, c);
}

// Walks this chunk's rows of the regions of `cone` around `walk_axis`, summing the taps of
// `count` (1, 2 or 4) output texels from the same loads. `count` is a constant at each call
// site, so the unused texels compile away.
//
// `first` and `stride` pick this invocation's share of every row: (0, 1) walks all of it; the
// lanes of `gather_wide` and `gather_wide_quad` pass (lane, WIDE_LANES), and `visited` counts
// the whole walk either way. With `by_rows` they pick its share of the rows instead, each
// walked whole (`gather_probe`), and `visited` counts this invocation's rows.
// Only the global rows `rows_in` of the source window are walked (`window_rows`, or a probe's
// run of them, `probe_rows`). `point0` is
// axes[0]'s face-plane point, for the precise inside test of one texel's walk (FLAG_PRECISE_RIM).
fn accumulate(walk_axis: vec3<f32>, cone: RegionCone, axes: array<vec3<f32>, 4>, point0: vec3<f32>, count: u32, first: u32, stride: u32, by_rows: bool, mirror: u32, rows_in: vec2<u32>) -> Walked {
    let n = params.src_size;
    let chunk_first = params.chunk_index * params.chunk_taps;
    let chunk_end = chunk_first + params.chunk_taps;
    let kc = kernel_constants();
    let precise_rim = (params.flags & FLAG_PRECISE_RIM) != 0u;
    // Read here, not per row: a storage load stays in the loop (lavapipe hoists uniform ones).
    let src_base = params.src_base;
    let zero = Taps(vec4(0.0), 0u);
    let none = Sums4(vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0));
    var out = Walked(zero, zero, zero, zero, 0u, none, none, none);
    let axis0 = axes[0];
    let axis1 = axes[1];
    let axis2 = axes[2];
    let axis3 = axes[3];
    // Taps of the walk before the current row, to place each row in the chunk sequence.
    var taps_before = 0u;
    // A whole-face walk (a cone reaching 90°, inflated) still takes only texels whose face
    // point p has p·axis ≥ h: h = cos θ of the region cone where that is ≥ 0 (|p| ≥ 1), else
    // √3·cos θ (|p| ≤ √3), less a margin for rounding. Every texel inside the cone passes, so
    // the sums are the same; about half the texels of a hemisphere's walk no longer are
    // visited (the brute-force check, FLAG_ALL_TEXELS, still visits every one).
    let half_space = cone.whole && (params.flags & FLAG_ALL_TEXELS) == 0u;
    let half_bound = select(1.7320508 * cone.cos, cone.cos, cone.cos >= 0.0) - HALF_SPACE_MARGIN;
    // The faces and rows of the source window (all of them where the source fits one binding).
    let face_end = min(6u, rows_in.y / n + select(0u, 1u, rows_in.y % n != 0u));
    for (var f = rows_in.x / n; f < face_end && taps_before < chunk_end; f++) {
        let c = walk_axis * face_basis(f);
        var rows = vec2(0, i32(n) - 1);
        if (half_space && c.z + abs(c.x) + abs(c.y) < half_bound) {
            continue;
        }
        if (!cone.whole) {
            if (!may_reach_face(cone, c)) {
                continue;
            }
            let r = face_rows(cone, c);
            if (r.x > r.y) {
                continue;
            }
            rows = texel_range(r, n);
        }
        rows = vec2(max(rows.x, i32(rows_in.x) - i32(f * n)), min(rows.y, i32(rows_in.y) - 1 - i32(f * n)));
        let row_first = select(0, i32(first), by_rows);
        let row_stride = select(1, i32(stride), by_rows);
        let col_first = select(first, 0u, by_rows);
        let col_stride = select(stride, 1u, by_rows);
        for (var j = rows.x + row_first; j <= rows.y && taps_before < chunk_end; j += row_stride) {
            var cols = vec2(0, i32(n) - 1);
            if (!cone.whole) {
                let s = line_span(cone, c.x, c.y, c.z, texel_center(u32(j), n));
                if (s.x > s.y) {
                    continue;
                }
                cols = texel_range(s, n);
            } else if (half_space) {
                cols = half_space_cols(c, texel_center(u32(j), n), half_bound, n);
            }
            if (cols.x > cols.y) {
                continue;
            }
            let len = u32(cols.y - cols.x + 1);
            // The part of this row that falls in the chunk.
            let skip = max(chunk_first, taps_before) - taps_before;
            let take = min(chunk_end, taps_before + len) - taps_before;
            taps_before += len;
            if (skip >= take) {
                continue;
            }
            // Partial sums per row keep f32 accumulation error growing with the row length
            // plus the row count, not with the whole tap count.
            var r0 = zero;
            // A shared walk's sums and inside counts for this row; the counts two to a word in
            // 16-bit halves (a row has at most N < 2^16 taps: MAX_FACE_SIZE in src/plan/mod.rs),
            // two accumulators instead of four.
            var inside01 = 0u;
            var inside23 = 0u;
            var s0 = vec4(0.0);
            var s1 = vec4(0.0);
            var s2 = vec4(0.0);
            var s3 = vec4(0.0);
            var ms = none;
            var ys = none;
            var zs = none;
            // The row's images (see cube.wgsl's face bases): under x → −x row j of face f ^ 1
            // (±X) or of f, its columns reversed; under y → −y row N − 1 − j of face f ^ 1 (±Y)
            // or of f; under both, the x image of that.
            let mirror_face = mirror_x_face(f);
            let mirror_row_end = (mirror_face * n + u32(j)) * n + n - 1u - src_base;
            let y_face = mirror_y_face(f);
            let y_row = n - 1u - u32(j);
            let y_row_start = (y_face * n + y_row) * n - src_base;
            let z_face = mirror_x_face(y_face);
            let z_row_end = (z_face * n + y_row) * n + n - 1u - src_base;
            // Indices into the window's bindings.
            let row_start = (f * n + u32(j)) * n + u32(cols.x) - src_base;
            // Directions are computed, not loaded: one load less per tap, which costs lavapipe
            // more than the arithmetic (measured 1.35× faster alone and in wide walks, where
            // a shared walk also shares the arithmetic). Each from its own index (no drift
            // along the row).
            let m = face_basis(f);
            let row_origin = m[2] + texel_center(u32(j), n) * m[1] - m[0];
            let step = (2.0 / f32(n)) * m[0];
            for (var i = row_start + skip + col_first; i < row_start + take; i += col_stride) {
                let x = i - row_start + u32(cols.x);
                let p = row_origin + (f32(x) + 0.5) * step;
                let dir = p * inverseSqrt(dot(p, p));
                // Moments: the tap is in where its centre is (what the regions guarantee), and
                // weighs as its energy centroid with its lobe widened.
                var at = dir;
                var widen = no_widening();
                if (MOMENTS) {
                    let mt = moment_tap(i, f, x, u32(j), kc.power);
                    at = mt.xyz;
                    widen = mt.w;
                }
                if (count == 1u) {
                    // Alone, loading the value only inside the cone is faster on lavapipe.
                    let d = dir - axis0;
                    var c2 = dot(d, d);
                    if (precise_rim) {
                        c2 = precise_chord2(p, point0);
                    }
                    if (c2 <= kc.chord2_max) {
                        let e = at - axis0;
                        r0.sum += source_texel(i, f, x, u32(j)) * kernel_weight(dot(e, e), kc, widen);
                        r0.inside += 1u;
                    }
                } else {
                    let v = source_texel(i, f, x, u32(j));
                    let w0 = tap(dir, at, axis0, kc, widen);
                    let w1 = tap(dir, at, axis1, kc, widen);
                    s0 += v * w0.w;
                    s1 += v * w1.w;
                    inside01 += w0.inside + (w1.inside << 16u);
                    var w2 = TapWeight(0.0, 0u);
                    var w3 = TapWeight(0.0, 0u);
                    if (count == 4u) {
                        w2 = tap(dir, at, axis2, kc, widen);
                        w3 = tap(dir, at, axis3, kc, widen);
                        s2 += v * w2.w;
                        s3 += v * w3.w;
                        inside23 += w2.inside + (w3.inside << 16u);
                    }
                    if ((mirror & 1u) != 0u) {
                        let vm = source_texel(mirror_row_end - x, mirror_face, n - 1u - x, u32(j));
                        ms = add_weighted(ms, vm, w0.w, w1.w, w2.w, w3.w);
                    }
                    if ((mirror & 2u) != 0u) {
                        let vy = source_texel(y_row_start + x, y_face, x, y_row);
                        ys = add_weighted(ys, vy, w0.w, w1.w, w2.w, w3.w);
                    }
                    if (mirror == 3u) {
                        let vz = source_texel(z_row_end - x, z_face, n - 1u - x, y_row);
                        zs = add_weighted(zs, vz, w0.w, w1.w, w2.w, w3.w);
                    }
                }
            }

            out.visited += take - skip;
            out.t0.sum += r0.sum + s0;
            out.t0.inside += r0.inside + (inside01 & 0xffffu);
            out.t1.sum += s1;
            out.t1.inside += inside01 >> 16u;
            out.t2.sum += s2;
            out.t2.inside += inside23 & 0xffffu;
            out.t3.sum += s3;
            out.t3.inside += inside23 >> 16u;
            out.m = add_sums(out.m, ms);
            out.y = add_sums(out.y, ys);
            out.z = add_sums(out.z, zs);
        }
    }
    return out;
}

// The nearest source texel to `axis` (the limit of a cone holding no texel centre), where the
// source window holds it.
fn window_nearest(axis: vec3<f32>) -> vec4<f32> {
    let n = params.src_size;
    let t = nearest_texel(axis, n);
    if (t < params.src_row_first * n || t >= params.src_row_end * n) {
        return vec4(0.0);
    }
    let v = source_at(t);
    return vec4(v.xyz / v.w, 1.0);
}

// Adds the chunk's taps to the texel's running sum; the last chunk normalises and writes it.
// `index` is the output texel's (or listed texel's) index, counted from the dst window's start.
//
// Where the source is windowed, the nearest texel a cone without taps falls back to may lie in
// another item's window: each item that holds it leaves it in dst (w = 1), which the last item
// reads if no window had a tap.
fn finish(index: u32, axis: vec3<f32>, taps: Taps, visited: u32) {
    let out_index = index - params.dst_base;
    var sum = taps.sum;
    let windowed = (params.flags & FLAG_WINDOWED) != 0u;
    var nearest = vec4(0.0);
    if (windowed) {
        nearest = window_nearest(axis);
        if (nearest.w != 0.0 && (params.flags & FLAG_LAST_CHUNK) == 0u) {
            dst[out_index] = nearest;
        }
    }
    if ((params.flags & FLAG_FIRST_CHUNK) == 0u) {
        sum += accum[out_index];
    }
    if ((params.flags & FLAG_LAST_CHUNK) == 0u) {
        accum[out_index] = sum;
    } else {
        var value: vec3<f32>;
        if (sum.w > 0.0) {
            // A moments level's weights are the lobe's own (its integral is known), not
            // normalised by the taps' solid angles.
            value = sum.xyz / select(sum.w, params.lobe_integral, MOMENTS);
        } else if (!windowed) {
            // No texel centre inside a sub-texel cone: its limit is the texel it points into.
            let t = source_at(nearest_texel(axis, params.src_size));
            value = t.xyz / t.w;
        } else if (nearest.w != 0.0) {
            value = nearest.xyz;
        } else {
            // Left by the item whose window holds it.
            value = dst[out_index].xyz;
        }
        dst[out_index] = vec4(value, 1.0);
    }
    var c = vec2(visited, taps.inside);
    if ((params.flags & FLAG_FIRST_CHUNK) == 0u) {
        c += counts[out_index];
    }
    counts[out_index] = c;
}

fn level_cone() -> RegionCone {
    let whole = (params.flags & FLAG_ALL_TEXELS) != 0u || params.region_whole != 0u;
    return RegionCone(params.region_sin2, params.region_cos, whole);
}

// The region cone widened to hold the cones of every axis within `chord` of `centre`, built
// without trigonometric calls (lavapipe's are only good to ~5e-4).
fn widened_cone(chord: f32) -> RegionCone {
    // Margin for the chord's f32 rounding (about 1e-7).
    let ch = chord + 2e-6;
    let cos_r = 1.0 - 0.5 * ch * ch;
    let sin_r = ch * sqrt(max(1.0 - 0.25 * ch * ch, 0.0));
    let s = params.region_sin * cos_r + params.region_cos * sin_r;
    let k = params.region_cos * cos_r - params.region_sin * sin_r;
    return RegionCone(s * s, k, level_cone().whole || k <= TINY);
}

@compute @workgroup_size(8, 8, 1)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n_dst = params.dst_size;
    let x = gid.x + params.col_offset;
    let y = gid.y + params.row_offset;
    let face = gid.z + params.face_first;
    if (gid.x >= params.col_count || x >= n_dst || gid.y >= params.row_count || y >= n_dst) {
        return;
    }
    let point = output_point(face, x, y, n_dst, params.direction_mode);
    let axis = normalize(point);
    let walked = accumulate(axis, level_cone(), array(axis, axis, axis, axis), point, 1u, 0u, 1u, false, 0u, window_rows());
    finish((face * n_dst + y) * n_dst + x, axis, walked.t0, walked.visited);
}

// A 2×2 block of output texels per invocation, walking one region that holds all four cones:
// every load then serves four texels. Used where the shared region stays tight.
@compute @workgroup_size(8, 8, 1)
fn gather_quad(@builtin(global_invocation_id) gid: vec3<u32>) {
    let last_row = params.row_offset + params.row_count - 1u;
    let x0 = 2u * gid.x + params.col_offset;
    let y0 = 2u * gid.y + params.row_offset;
    if (2u * gid.x >= params.col_count || x0 >= params.dst_size || y0 > last_row) {
        return;
    }
    // A mirror walk's blocks are those of the mirrored halves' first; each also finishes its
    // images.
    let mirror = mirror_bits();
    if (mirror_skips(mirror, x0, y0)) {
        return;
    }
    let b = quad_block(gid.z + params.face_first, x0, y0, last_row);
    let walked = accumulate(b.centre, b.cone, b.axes, b.axes[0], 4u, 0u, 1u, false, mirror, window_rows());
    let taps = array(walked.t0, walked.t1, walked.t2, walked.t3);
    let images = array(Sums4(walked.t0.sum, walked.t1.sum, walked.t2.sum, walked.t3.sum), walked.m, walked.y, walked.z);
    for (var image = 0u; image < 4u; image++) {
        if (writes_image(mirror, image)) {
            let sums = array(images[image].s0, images[image].s1, images[image].s2, images[image].s3);
            for (var k = 0u; k < 4u; k++) {
                finish_block_texel(b, k, Taps(sums[k], taps[k].inside), walked.visited, image);
            }
        }
    }
}

// The reflections a mirror walk gathers the images of: bit 0 x → −x (FLAG_MIRROR), bit 1
// y → −y (FLAG_MIRROR_Y).
fn mirror_bits() -> u32 {
    // Moments levels never walk mirrored (their centroids are the scene's): a constant 0 here
    // compiles the images' loads and sums out of their pipelines.
    if (MOMENTS) {
        return 0u;
    }
    return select(0u, 1u, (params.flags & FLAG_MIRROR) != 0u) | select(0u, 2u, (params.flags & FLAG_MIRROR_Y) != 0u);
}

// Whether the block at (x0, y0) is another's image, made by that one's walk.
fn mirror_skips(mirror: u32, x0: u32, y0: u32) -> bool {
    let half = params.dst_size / 2u;
    return ((mirror & 1u) != 0u && x0 >= half) || ((mirror & 2u) != 0u && y0 >= half);
}

// Whether a walk with reflections `mirror` writes its texels' image under the reflections of
// `image` (0 the texels themselves): every one it gathers, or with FLAG_MIRROR_ONLY only the
// image under all of them.
fn writes_image(mirror: u32, image: u32) -> bool {
    if ((image & ~mirror) != 0u) {
        return false;
    }
    return (params.flags & FLAG_MIRROR_ONLY) == 0u || image == mirror;
}

// The faces of a face's images: under x → −x ±X swap, under y → −y ±Y; the others map to
// themselves (with their columns or rows reversed).
fn mirror_x_face(f: u32) -> u32 {
    return select(f, f ^ 1u, f < 2u);
}

fn mirror_y_face(f: u32) -> u32 {
    return select(f, f ^ 1u, f == 2u || f == 3u);
}

// A 2×2 block of output texels from (x0, y0) on `face`, cut at the face's last column and at
// `last_row`: the texels' axes, and the centre and cone of the walk that holds their cones.
struct Block {
    face: u32,
    x0: u32,
    y0: u32,
    // Whether the second column and row exist.
    has_x1: bool,
    has_y1: bool,
    axes: array<vec3<f32>, 4>,
    centre: vec3<f32>,
    cone: RegionCone,
}

fn quad_block(face: u32, x0: u32, y0: u32, last_row: u32) -> Block {
    let n_dst = params.dst_size;
    let x1 = min(x0 + 1u, n_dst - 1u);
    let y1 = min(y0 + 1u, last_row);
    let a0 = output_direction(face, x0, y0, n_dst, params.direction_mode);
    let a1 = output_direction(face, x1, y0, n_dst, params.direction_mode);
    let a2 = output_direction(face, x0, y1, n_dst, params.direction_mode);
    let a3 = output_direction(face, x1, y1, n_dst, params.direction_mode);
    let centre = normalize(a0 + a1 + a2 + a3);
    let chord = max(max(length(a0 - centre), length(a1 - centre)), max(length(a2 - centre), length(a3 - centre)));
    return Block(face, x0, y0, x0 + 1u < n_dst, y0 + 1u <= last_row, array(a0, a1, a2, a3), centre, widened_cone(chord));
}

// Finishes texel k (x + 2y order) of the block, if it exists; or its image under the
// reflections of `image` (bit 0 x → −x: column N − 1 − x; bit 1 y → −y: row N − 1 − y; the faces
// of `mirror_x_face` and `mirror_y_face`).
fn finish_block_texel(b: Block, k: u32, taps: Taps, visited: u32, image: u32) {
    let dx = k & 1u;
    let dy = k >> 1u;
    if ((dx == 1u && !b.has_x1) || (dy == 1u && !b.has_y1)) {
        return;
    }
    let n_dst = params.dst_size;
    var x = b.x0 + dx;
    var y = b.y0 + dy;
    var face = b.face;
    var a = b.axes[k];
    if ((image & 1u) != 0u) {
        x = n_dst - 1u - x;
        face = mirror_x_face(face);
        a.x = -a.x;
    }
    if ((image & 2u) != 0u) {
        y = n_dst - 1u - y;
        face = mirror_y_face(face);
        a.y = -a.y;
    }
    finish((face * n_dst + y) * n_dst + x, a, taps, visited);
}

// Invocations sharing one output texel in `gather_wide`. Keep in sync with WIDE_LANES in
// src/gpu/gather.rs.
const WIDE_LANES: u32 = 8u;

var<workgroup> wide_sum: array<vec4<f32>, WIDE_LANES>;
var<workgroup> wide_inside: array<u32, WIDE_LANES>;

// The sum of one output texel's walk shared by the WIDE_LANES lanes of a workgroup: lane k takes
// texels k, k + WIDE_LANES, … of every row of this chunk, and the parts meet in workgroup
// memory. Valid in lane 0; called in uniform control flow (it holds a barrier).
fn wide_walk(axis: vec3<f32>, point: vec3<f32>, lane: u32) -> Walked {
    let walked = accumulate(axis, level_cone(), array(axis, axis, axis, axis), point, 1u, lane, WIDE_LANES, false, 0u, window_rows());
    wide_sum[lane] = walked.t0.sum;
    wide_inside[lane] = walked.t0.inside;
    workgroupBarrier();
    var total = walked;
    total.t0 = Taps(vec4(0.0), 0u);
    for (var k = 0u; k < WIDE_LANES; k++) {
        total.t0.sum += wide_sum[k];
        total.t0.inside += wide_inside[k];
    }
    // Every lane walked the same rows; one lane's count is the walk's.
    return total;
}

// One output texel per workgroup (x, y, face from the workgroup id), its walk shared by the
// lanes (`wide_walk`).
@compute @workgroup_size(WIDE_LANES, 1, 1)
fn gather_wide(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let n_dst = params.dst_size;
    let x = wid.x + params.col_offset;
    let y = wid.y + params.row_offset;
    let face = wid.z + params.face_first;
    // Uniform across the workgroup, so returning here keeps the barrier below uniform.
    if (wid.x >= params.col_count || x >= n_dst || wid.y >= params.row_count || y >= n_dst) {
        return;
    }
    let point = output_point(face, x, y, n_dst, params.direction_mode);
    let axis = normalize(point);
    let walked = wide_walk(axis, point, lane);
    if (lane == 0u) {
        finish((face * n_dst + y) * n_dst + x, axis, walked.t0, walked.visited);
    }
}

// The listed output texels of the accuracy check (src/gpu/probe.rs): entry k is the index
// face·N² + y·N + x of an output texel of `dst_size`; its sums go to `accum` (`probe_store`).
@group(0) @binding(6) var<storage, read> probe_texels: array<u32>;

// The face-plane point of the direction listed texel k is filtered for (`output_point`).
fn probe_point(k: u32) -> vec3<f32> {
    let n_dst = params.dst_size;
    let texel = probe_texels[k];
    let face = texel / (n_dst * n_dst);
    let rem = texel % (n_dst * n_dst);
    return output_point(face, rem % n_dst, rem / n_dst, n_dst, params.direction_mode);
}

// One listed texel per invocation, texels [row_offset, row_offset + row_count) of the list, each
// walking its own cone as in `gather` (narrow cones, whose rows are short).
@compute @workgroup_size(64, 1, 1)
fn gather_probe_texel(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    probe_own_walk(gid.x, wid.y);
}

// Listed texel row_offset + i, walking its own cone over run `run` of the window's rows.
fn probe_own_walk(i: u32, run: u32) {
    if (i >= params.row_count) {
        return;
    }
    let k = i + params.row_offset;
    let point = probe_point(k);
    let axis = normalize(point);
    let walked = accumulate(axis, level_cone(), array(axis, axis, axis, axis), point, 1u, 0u, 1u, false, 0u, probe_rows(run));
    probe_store(probe_slot(k, run, 1u, 0u), walked.t0);
}

// The source window's rows, [src_row_first, src_row_end): every tap a gather item may walk.
fn window_rows() -> vec2<u32> {
    return vec2(params.src_row_first, params.src_row_end);
}

// Run `run` of a probe's dispatch: its `probe_run_rows` rows of the window (the window whole
// where that is 0).
fn probe_rows(run: u32) -> vec2<u32> {
    let rows = params.probe_run_rows;
    if (rows == 0u) {
        return window_rows();
    }
    let first = params.src_row_first + run * rows;
    return vec2(first, min(first + rows, params.src_row_end));
}

// Where lane `lane` (of `lanes`) of listed texel k's walk over run `run` of the dispatch keeps
// its sums: each texel's runs side by side, each run's lanes side by side.
fn probe_slot(k: u32, run: u32, lanes: u32, lane: u32) -> u32 {
    return (k * params.probe_runs + params.probe_run_base + run) * lanes + lane;
}

// A probe's sums, left unfinished: a lane of a listed texel's walk over one run of rows adds
// its Σ w·rgb·Ω, Σ w·Ω to its slot (`probe_slot`; where an item's walk is chunked, its first
// chunk stores them), and the host adds the runs (in f32, in order), then the lanes, divides,
// and takes the nearest base texel where no texel centre was inside (src/gpu/probe.rs). No lane waits for another: a workgroup barrier makes lavapipe compile the
// walk as a coroutine, which took it 80–150 ms against 30–45 ms without.
fn probe_store(slot: u32, taps: Taps) {
    var sum = taps.sum;
    if ((params.flags & FLAG_FIRST_CHUNK) == 0u) {
        sum += accum[slot];
    }
    accum[slot] = sum;
}

// One listed texel per workgroup, texels [row_offset, row_offset + row_count) of the list, each
// walk shared by the lanes as in `gather_wide` but by rows: lane k walks rows k, k + WIDE_LANES,
// … whole, each working out its own rows' spans (shared by columns, every lane worked out every
// row's, and a narrow cone's short rows left lanes idle: 15 % slower at 256²'s levels 0–3).
// Each lane's part is stored apart (`probe_store`).
@compute @workgroup_size(WIDE_LANES, 1, 1)
fn gather_probe(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    if (wid.x >= params.row_count) {
        return;
    }
    let k = wid.x + params.row_offset;
    let point = probe_point(k);
    let axis = normalize(point);
    let walked = accumulate(axis, level_cone(), array(axis, axis, axis, axis), point, 1u, lane, WIDE_LANES, true, 0u, probe_rows(wid.y));
    probe_store(probe_slot(k, wid.y, WIDE_LANES, lane), walked.t0);
}

// Rows 4 image + k: texel k's image under the reflections of `image` (FLAG_MIRROR, FLAG_MIRROR_Y).
var<workgroup> wide_quad_sum: array<array<vec4<f32>, WIDE_LANES>, 16>;
var<workgroup> wide_quad_inside: array<array<u32, WIDE_LANES>, 4>;

// One 2×2 block of output texels per workgroup: the lanes share the block's walk as in
// `gather_wide`, and every tap is weighted for the four texels as in `gather_quad`.
@compute @workgroup_size(WIDE_LANES, 1, 1)
fn gather_wide_quad(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let last_row = params.row_offset + params.row_count - 1u;
    let x0 = 2u * wid.x + params.col_offset;
    let y0 = 2u * wid.y + params.row_offset;
    // Uniform across the workgroup, so returning here keeps the barrier below uniform.
    // A mirror walk's blocks are those of the mirrored halves' first, as in `gather_quad`.
    let mirror = mirror_bits();
    if (2u * wid.x >= params.col_count || x0 >= params.dst_size || y0 > last_row || mirror_skips(mirror, x0, y0)) {
        return;
    }
    let b = quad_block(wid.z + params.face_first, x0, y0, last_row);
    let walked = accumulate(b.centre, b.cone, b.axes, b.axes[0], 4u, lane, WIDE_LANES, false, mirror, window_rows());
    wide_quad_sum[0][lane] = walked.t0.sum;
    wide_quad_sum[1][lane] = walked.t1.sum;
    wide_quad_sum[2][lane] = walked.t2.sum;
    wide_quad_sum[3][lane] = walked.t3.sum;
    let images = array(walked.m, walked.y, walked.z);
    for (var image = 0u; image < 3u; image++) {
        wide_quad_sum[4u * image + 4u][lane] = images[image].s0;
        wide_quad_sum[4u * image + 5u][lane] = images[image].s1;
        wide_quad_sum[4u * image + 6u][lane] = images[image].s2;
        wide_quad_sum[4u * image + 7u][lane] = images[image].s3;
    }
    wide_quad_inside[0][lane] = walked.t0.inside;
    wide_quad_inside[1][lane] = walked.t1.inside;
    wide_quad_inside[2][lane] = walked.t2.inside;
    wide_quad_inside[3][lane] = walked.t3.inside;
    workgroupBarrier();
    // Lane l finishes slots l and l + 8 (slot 4·image + texel) where the walk writes them.
    for (var slot = lane; slot < 16u; slot += WIDE_LANES) {
        let image = slot / 4u;
        let texel = slot % 4u;
        if (writes_image(mirror, image)) {
            var total = Taps(vec4(0.0), 0u);
            for (var k = 0u; k < WIDE_LANES; k++) {
                total.sum += wide_quad_sum[slot][k];
                total.inside += wide_quad_inside[texel][k];
            }
            finish_block_texel(b, texel, total, walked.visited, image);
        }
    }
}
