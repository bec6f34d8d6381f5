// Angular-extent gather (Isidoro & Mitchell 2005). Mirrored by src/reference/gather.rs and
// src/reference/region.rs, function for function.
//
// One invocation per output texel (8×8 workgroups, z = face). Each sums, over the per-face
// regions of its cone, source texels whose centre passes the chord-length inside test,
// weighted by the kernel fall-off; the source arrives already multiplied by each texel's solid
// angle from the normalizer table (weight.wgsl), so one load serves a tap.
//
// Work per invocation is split into chunks of at most `chunk_rows` region rows: a submission
// then has bounded cost (driver watchdogs), and lavapipe, whose gallivm caps every invocation
// at 65535 loop iterations in total (silently), never truncates a sum. Partial sums pass
// between chunks through `accum`.

// Keep in sync with GatherParams in src/gpu/gather.rs.
struct GatherParams {
    src_size: u32,
    dst_size: u32,
    // First output row of this tile and the number of rows it covers.
    row_offset: u32,
    row_count: u32,
    // Bit 1: walk every texel (the brute-force check). Bit 2: first chunk. Bit 3: last chunk.
    flags: u32,
    // Which pair of counters in `stats` this submission adds to.
    stats_slot: u32,
    // The inflated cone reaches 90°: walk whole faces.
    region_whole: u32,
    // This chunk covers region rows [chunk_index·chunk_rows, (chunk_index+1)·chunk_rows).
    chunk_index: u32,
    chunk_rows: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    // Inside test: |d − c|² ≤ 4 sin²(θmax/2), computed in f64 on the CPU.
    chord2_max: f32,
    inv_half_angle: f32,
    cosine_power: f32,
    // 1/(2σ²) of the angular Gaussian.
    gauss_k: f32,
    // sin² and cos of the slightly inflated half-angle the regions are built from.
    region_sin2: f32,
    region_cos: f32,
    _pad3: u32,
    _pad4: u32,
}

const FLAG_ALL_TEXELS: u32 = 2u;
const FLAG_FIRST_CHUNK: u32 = 4u;
const FLAG_LAST_CHUNK: u32 = 8u;

// 0 disc, 1 cone, 2 cosine, 3 gaussian, 4 cosine power: Kernel::shader_id in src/plan.rs.
override KERNEL: u32 = 0u;

// Keep in sync with src/reference/region.rs.
const INDEX_MARGIN: f32 = 0.01;
const TINY: f32 = 1e-6;
const UNBOUNDED: f32 = 4.0;

@group(0) @binding(0) var<uniform> params: GatherParams;
// Source texels weighted by solid angle: rgb·Ω, Ω (or rgb, 1 without solid-angle weighting).
@group(0) @binding(1) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> dst: array<vec4<f32>>;
// Partial sums between chunks: Σ w·rgb·Ω, Σ w·Ω.
@group(0) @binding(3) var<storage, read_write> accum: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> stats: array<atomic<u32>>;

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

// ln(1 − x) without losing small x (WGSL has no log1p).
fn ln_one_minus(x: f32) -> f32 {
    if (x < 0.0625) {
        return -x * (1.0 + x * (0.5 + x * (1.0 / 3.0 + x * (0.25 + x * (0.2 + x * (1.0 / 6.0))))));
    }
    return log(1.0 - x);
}

fn kernel_weight(c2: f32) -> f32 {
    if (KERNEL == 0u) {
        return 1.0;
    } else if (KERNEL == 1u) {
        return max(1.0 - angle_of_chord2(c2) * params.inv_half_angle, 0.0);
    } else if (KERNEL == 2u) {
        return max(1.0 - 0.5 * c2, 0.0);
    } else if (KERNEL == 3u) {
        let theta = angle_of_chord2(c2);
        return exp(-theta * theta * params.gauss_k);
    }
    return exp(params.cosine_power * ln_one_minus(0.5 * c2));
}

// Interval of t along p(t) = t·e_t + w·e_w + e_n inside the real nappe of the cone with local
// axis (ct, cw, cn); empty when x > y. See line_span in src/reference/region.rs.
fn line_span(ct: f32, cw: f32, cn: f32, w: f32) -> vec2<f32> {
    let m = cw * w + cn;
    let q = 1.0 + w * w;
    let e = cw - cn * w;
    let disc = params.region_sin2 * q - e * e;
    if (disc < 0.0) {
        return vec2(1.0, -1.0);
    }
    let a = params.region_sin2 - (cw * cw + cn * cn);
    if (abs(a) <= TINY) {
        return vec2(-UNBOUNDED, UNBOUNDED);
    }
    let b = ct * m;
    let root = params.region_cos * sqrt(disc);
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

// Range of row coordinates b the cone reaches on a face, for local axis c. See face_rows in
// src/reference/region.rs.
fn face_rows(c: vec3<f32>) -> vec2<f32> {
    var lo = UNBOUNDED;
    var hi = -UNBOUNDED;
    for (var k = 0; k < 2; k++) {
        let edge = select(-1.0, 1.0, k == 1);
        // Left and right edges: lines along b.
        let s = line_span(c.y, c.x, c.z, edge);
        let s0 = max(s.x, -1.0);
        let s1 = min(s.y, 1.0);
        if (s0 <= s1) {
            lo = min(lo, s0);
            hi = max(hi, s1);
        }
        // Top and bottom edges: lines along a.
        let t = line_span(c.x, c.y, c.z, edge);
        if (max(t.x, -1.0) <= min(t.y, 1.0)) {
            lo = min(lo, edge);
            hi = max(hi, edge);
        }
    }
    let s2 = params.region_sin2;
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

// Texel indices [x, y] whose centres lie in the coordinate interval s; empty when x > y.
fn texel_range(s: vec2<f32>, n: u32) -> vec2<i32> {
    let half_n = 0.5 * f32(n);
    let lo = clamp(s.x, -2.0, 2.0);
    let hi = clamp(s.y, -2.0, 2.0);
    let first = max(i32(ceil((lo + 1.0) * half_n - 0.5 - INDEX_MARGIN)), 0);
    let last = min(i32(floor((hi + 1.0) * half_n - 0.5 + INDEX_MARGIN)), i32(n) - 1);
    return vec2(first, last);
}

// One tap at the texel whose unnormalised direction is p: (kernel weight, 1) inside the cone,
// (0, 0) outside it or past the row's end.
fn tap(p: vec3<f32>, axis: vec3<f32>, valid: bool) -> vec2<f32> {
    let d = p * inverseSqrt(dot(p, p)) - axis;
    let c2 = dot(d, d);
    let inside = valid && c2 <= params.chord2_max;
    return select(vec2(0.0), vec2(kernel_weight(c2), 1.0), inside);
}

@compute @workgroup_size(8, 8, 1)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n_dst = params.dst_size;
    let x = gid.x;
    let y = gid.y + params.row_offset;
    let face = gid.z;
    if (x >= n_dst || gid.y >= params.row_count || y >= n_dst) {
        return;
    }
    let out_index = (face * n_dst + y) * n_dst + x;
    let axis = texel_direction(face, x, y, n_dst);
    let n = params.src_size;
    let inv_n2 = 2.0 / f32(n);
    let whole = (params.flags & FLAG_ALL_TEXELS) != 0u || params.region_whole != 0u;
    let chunk_first = params.chunk_index * params.chunk_rows;
    let chunk_end = chunk_first + params.chunk_rows;

    var sum = vec4<f32>(0.0);
    if ((params.flags & FLAG_FIRST_CHUNK) == 0u) {
        sum = accum[out_index];
    }
    var visited = 0u;
    var inside = 0u;
    // Region rows of earlier faces, to place this face's rows in the chunk sequence.
    var rows_before = 0u;
    for (var f = 0u; f < 6u && rows_before < chunk_end; f++) {
        let m = face_basis(f);
        let c = axis * m;
        var rows = vec2(0, i32(n) - 1);
        if (!whole) {
            let r = face_rows(c);
            if (r.x > r.y) {
                continue;
            }
            rows = texel_range(r, n);
            if (rows.x > rows.y) {
                continue;
            }
        }
        let count = u32(rows.y - rows.x + 1);
        // The part of this face's rows that falls in the chunk.
        let skip = max(chunk_first, rows_before) - rows_before;
        let take = min(chunk_end, rows_before + count) - rows_before;
        rows_before += count;
        // Walking a row steps the unnormalised direction by 2/N along the face's right axis.
        let step = inv_n2 * m[0];
        for (var j = rows.x + i32(skip); j < rows.x + i32(take); j++) {
            let b = texel_center(u32(j), n);
            var cols = vec2(0, i32(n) - 1);
            if (!whole) {
                let s = line_span(c.x, c.y, c.z, b);
                if (s.x > s.y) {
                    continue;
                }
                cols = texel_range(s, n);
            }
            if (cols.x > cols.y) {
                continue;
            }
            // A partial sum per row keeps f32 accumulation error growing with the row length
            // plus the row count, not with the whole tap count.
            var row_sum = vec4<f32>(0.0);
            let row_base = (f * n + u32(j)) * n;
            let last = row_base + u32(cols.y);
            var p = m[2] + texel_center(u32(cols.x), n) * m[0] + b * m[1];
            // Four taps per iteration: fewer loop iterations (lavapipe's budget) and loads in
            // flight together.
            for (var i = row_base + u32(cols.x); i <= last; i += 4u) {
                let t0 = tap(p, axis, true);
                let t1 = tap(p + step, axis, i + 1u <= last);
                let t2 = tap(p + 2.0 * step, axis, i + 2u <= last);
                let t3 = tap(p + 3.0 * step, axis, i + 3u <= last);
                row_sum += src[i] * t0.x + src[min(i + 1u, last)] * t1.x + src[min(i + 2u, last)] * t2.x
                    + src[min(i + 3u, last)] * t3.x;
                inside += u32(t0.y + t1.y + t2.y + t3.y);
                p += 4.0 * step;
            }
            visited += u32(cols.y - cols.x + 1);
            sum += row_sum;
        }
    }
    if ((params.flags & FLAG_LAST_CHUNK) == 0u) {
        accum[out_index] = sum;
    } else {
        var value: vec3<f32>;
        if (sum.w > 0.0) {
            value = sum.xyz / sum.w;
        } else {
            // No texel centre inside a sub-texel cone: its limit is the texel it points into.
            let t = src[nearest_texel(axis, n)];
            value = t.xyz / t.w;
        }
        dst[out_index] = vec4(value, 1.0);
    }
    atomicAdd(&stats[2u * params.stats_slot], visited);
    atomicAdd(&stats[2u * params.stats_slot + 1u], inside);
}
