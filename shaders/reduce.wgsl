// One level of the source pyramid: every parent texel becomes the solid-angle-weighted mean of
// its 2×2 children, so Σ Ω·value (the map's energy) is kept exactly (a parent's footprint is
// the union of its children's). Mirrors src/reference/reduce.rs.

// Keep in sync with ReduceParams in src/gpu/reduce.rs.
struct ReduceParams {
    // Face size of the children (even).
    child_size: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: ReduceParams;
// Normalizer table of the child size: w = solid angle.
@group(0) @binding(1) var<storage, read> table: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> child: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> parent: array<vec4<f32>>;

@compute @workgroup_size(8, 8, 1)
fn reduce(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size / 2u;
    if (gid.x >= n || gid.y >= n) {
        return;
    }
    let m = params.child_size;
    var sum = vec3<f32>(0.0);
    var omega = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let i = (gid.z * m + 2u * gid.y + k / 2u) * m + 2u * gid.x + k % 2u;
        let w = table[i].w;
        sum += w * child[i].xyz;
        omega += w;
    }
    parent[(gid.z * n + gid.y) * n + gid.x] = vec4(sum / omega, 1.0);
}

// Energy moments of the base's texels (reference::reduce::level_moments): xyz = L·Ω·d and
// w = L·Ω, L the mean of r, g and b, at least MOMENT_FLOOR so that a black texel still has a
// direction; `child` is the base and `child_size` its face size.
const MOMENT_FLOOR: f32 = 1e-30;

@compute @workgroup_size(8, 8, 1)
fn moments_base(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size;
    if (gid.x >= n || gid.y >= n) {
        return;
    }
    let i = (gid.z * n + gid.y) * n + gid.x;
    let t = table[i];
    let v = child[i];
    let e = max((v.x + v.y + v.z) / 3.0, MOMENT_FLOOR) * t.w;
    parent[i] = vec4(e * t.xyz, e);
}

// A pyramid level's moments, the sums of its 2×2 children's (reference::reduce::reduce_moments).
@compute @workgroup_size(8, 8, 1)
fn moments_reduce(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size / 2u;
    if (gid.x >= n || gid.y >= n) {
        return;
    }
    let m = params.child_size;
    var sum = vec4<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        sum += child[(gid.z * m + 2u * gid.y + k / 2u) * m + 2u * gid.x + k % 2u];
    }
    parent[(gid.z * n + gid.y) * n + gid.x] = sum;
}

// What the gather reads of a moments level (reference::reduce::moments_final): xyz the energy
// centroid, w = 1 − |Σ L·Ω·d|/Σ L·Ω, the energy's per-axis angular variance about it. In place
// over the level's moments (`child` and `parent` the same size: `child_size`).
@compute @workgroup_size(8, 8, 1)
fn moments_final(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size;
    if (gid.x >= n || gid.y >= n) {
        return;
    }
    let i = (gid.z * n + gid.y) * n + gid.x;
    let m = child[i];
    let len = length(m.xyz);
    parent[i] = vec4(m.xyz / len, max(1.0 - len / m.w, 0.0));
}
