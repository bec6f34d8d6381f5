// One level of the source pyramid: every parent texel becomes the solid-angle-weighted mean of
// its 2×2 children, so Σ Ω·value (the map's energy) is kept exactly (a parent's footprint is
// the union of its children's). Mirrors src/reference/reduce.rs.

// Keep in sync with ReduceParams in src/gpu/gather.rs.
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
