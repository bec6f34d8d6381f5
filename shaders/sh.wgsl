// Spherical-harmonic projection of a cube level: partial sums of L·Y_lm(d)·Ω per workgroup.
// Mirrors project in src/reference/sh.rs (the basis is geometry::sh::basis; the convention is
// stated in src/geometry/sh.rs).
// Each workgroup of 64 invocations covers a block of 64·16 texels: every invocation sums 16
// texels in f32, the workgroup adds its 64 sums by a tree in shared memory, and invocation 0
// writes one vec4 (rgb, 0) per coefficient; the CPU adds the partials in f64.

// Keep in sync with ShParams in src/gpu/sh.rs.
struct ShParams {
    texel_count: u32,
    // SH order L (0..=4): (L + 1)² coefficients.
    order: u32,
    // Workgroups along x of the 2D dispatch (more than 65535 blocks on big cubes).
    groups_x: u32,
    // The first texel projected; texels [first, texel_count) of the bound window are.
    first: u32,
    // The level's texel index at the bound window's start, and its face size.
    base: u32,
    face_size: u32,
    _pad0: u32,
    _pad1: u32,
}

const SH_MAX: u32 = 25u;
const SH_THREADS: u32 = 64u;
const SH_TEXELS_PER_THREAD: u32 = 16u;

@group(0) @binding(0) var<uniform> params: ShParams;
// Each texel's solid angle (exact, computed in f64 on the CPU, uploaded as f32); directions are
// computed from the texel's index.
@group(0) @binding(1) var<storage, read> table: array<f32>;
// K_l0 for m = 0, √2·K_l|m| otherwise, indexed l² + l + m (sh::basis_factors, f64 → f32).
@group(0) @binding(2) var<storage, read> factors: array<f32>;
@group(0) @binding(3) var<storage, read> src: array<vec4<f32>>;
// (workgroup · 25 + coefficient) → (Σ L·Y·Ω rgb, 0).
@group(0) @binding(4) var<storage, read_write> partials: array<vec4<f32>>;

var<workgroup> tree: array<vec3<f32>, 64>;

@compute @workgroup_size(64, 1, 1)
fn sh_project(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let group = wid.y * params.groups_x + wid.x;
    let order = params.order;
    var acc: array<vec3<f32>, 25>;
    for (var k = 0u; k < SH_MAX; k++) {
        acc[k] = vec3(0.0);
    }
    let base = params.first + group * SH_THREADS * SH_TEXELS_PER_THREAD;
    for (var t = 0u; t < SH_TEXELS_PER_THREAD; t++) {
        let i = base + t * SH_THREADS + lid;
        if (i < params.texel_count) {
            let n = params.face_size;
            let g = i + params.base;
            let k = g % (n * n);
            let d = texel_direction(g / (n * n), k % n, k / n, n);
            let lw = src[i].xyz * table[i];
            // (x + iy)^m = sin^m θ·e^{imφ}; q = P_l^m(z) / sin^m θ by the upward recurrence.
            var re = 1.0;
            var im = 0.0;
            var q_mm = 1.0;
            for (var m = 0u; m <= order; m++) {
                if (m > 0u) {
                    q_mm *= f32(2u * m - 1u);
                }
                var q2 = 0.0;
                var q1 = 0.0;
                for (var l = m; l <= order; l++) {
                    var q: f32;
                    if (l == m) {
                        q = q_mm;
                    } else if (l == m + 1u) {
                        q = d.z * f32(2u * m + 1u) * q_mm;
                    } else {
                        q = (f32(2u * l - 1u) * d.z * q1 - f32(l + m - 1u) * q2) / f32(l - m);
                    }
                    let centre = l * l + l;
                    if (m == 0u) {
                        acc[centre] += lw * (factors[centre] * q);
                    } else {
                        acc[centre + m] += lw * (factors[centre + m] * q * re);
                        acc[centre - m] += lw * (factors[centre - m] * q * im);
                    }
                    q2 = q1;
                    q1 = q;
                }
                let re_next = re * d.x - im * d.y;
                im = re * d.y + im * d.x;
                re = re_next;
            }
        }
    }
    let count = (order + 1u) * (order + 1u);
    for (var k = 0u; k < count; k++) {
        tree[lid] = acc[k];
        workgroupBarrier();
        for (var stride = SH_THREADS / 2u; stride > 0u; stride /= 2u) {
            if (lid < stride) {
                tree[lid] += tree[lid + stride];
            }
            workgroupBarrier();
        }
        if (lid == 0u) {
            partials[group * SH_MAX + k] = vec4(tree[0], 0.0);
        }
        workgroupBarrier();
    }
}
