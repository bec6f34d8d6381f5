// One level of the source pyramid: every parent texel becomes the solid-angle-weighted mean of
// its 2×2 children, so Σ Ω·value (the map's energy) is kept exactly (a parent's footprint is
// the union of its children's). Mirrors src/reference/reduce.rs.

// Keep in sync with ReduceParams in src/gpu/reduce.rs.
//
// Each dispatch covers global rows [row_first, row_end) of the parent (row g is row g mod N of
// face g / N; src/gpu/window.rs), one invocation per texel; `child` and the table are bound from
// the level's texel `child_base` on, `parent` from `parent_base`.
struct ReduceParams {
    // Face size of the children (even for the halving passes).
    child_size: u32,
    row_first: u32,
    row_end: u32,
    child_base: u32,
    parent_base: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Face, row and column of this invocation's parent texel in a level of face size `n`, or
// face 6 where the invocation lies outside the dispatch's rows.
fn parent_texel(gid: vec3<u32>, n: u32) -> vec3<u32> {
    let g = params.row_first + gid.y;
    if (gid.x >= n || g >= params.row_end) {
        return vec3(6u, 0u, 0u);
    }
    return vec3(g / n, g % n, gid.x);
}

// Index in `child` (and the table) of child k (x + 2y order) of parent texel `t`.
fn child_index(t: vec3<u32>, k: u32) -> u32 {
    let m = params.child_size;
    return (t.x * m + 2u * t.y + k / 2u) * m + 2u * t.z + k % 2u - params.child_base;
}

// Index of texel `t` of a level of face size `n` bound from `base` on.
fn own_index(t: vec3<u32>, n: u32, base: u32) -> u32 {
    return (t.x * n + t.y) * n + t.z - base;
}

@group(0) @binding(0) var<uniform> params: ReduceParams;
// Solid-angle table of the child size (exact, computed in f64 on the CPU).
@group(0) @binding(1) var<storage, read> table: array<f32>;
@group(0) @binding(2) var<storage, read> child: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> parent: array<vec4<f32>>;
// `child` and one face of the table as textures (six layers, and one of r32float), read where
// TEXTURE_SOURCE is set: lavapipe loads storage buffers lane by lane, and these passes do
// little else (src/gpu/table_pass.rs). Other pipelines bind 1×1 stand-ins here.
@group(0) @binding(4) var child_texture: texture_2d_array<f32>;
@group(0) @binding(5) var table_texture: texture_2d_array<f32>;
override TEXTURE_SOURCE: bool = false;

// Child texel (face f, column x, row y), at index i of `child` and the table: its value and
// its solid angle.
fn child_texel(i: u32, f: u32, x: u32, y: u32) -> vec4<f32> {
    if (TEXTURE_SOURCE) {
        return textureLoad(child_texture, vec2(x, y), f, 0);
    }
    return child[i];
}

fn child_omega(i: u32, x: u32, y: u32) -> f32 {
    if (TEXTURE_SOURCE) {
        return textureLoad(table_texture, vec2(x, y), 0, 0).x;
    }
    return table[i];
}

// Child k (x + 2y order) of parent texel `t`: (face, column, row).
fn child_of(t: vec3<u32>, k: u32) -> vec3<u32> {
    return vec3(t.x, 2u * t.z + k % 2u, 2u * t.y + k / 2u);
}

@compute @workgroup_size(8, 8, 1)
fn reduce(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size / 2u;
    let t = parent_texel(gid, n);
    if (t.x == 6u) {
        return;
    }
    var sum = vec3<f32>(0.0);
    var omega = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let i = child_index(t, k);
        let c = child_of(t, k);
        let w = child_omega(i, c.y, c.z);
        sum += w * child_texel(i, c.x, c.y, c.z).xyz;
        omega += w;
    }
    parent[own_index(t, n, params.parent_base)] = vec4(sum / omega, 1.0);
}

// Energy moments of the base's texels (reference::reduce::level_moments): xyz = L·Ω·d and
// w = L·Ω, L the mean of r, g and b, at least MOMENT_FLOOR so that a black texel still has a
// direction; `child` is the base and `child_size` its face size.
const MOMENT_FLOOR: f32 = 1e-30;

// The energy moment of base texel (face f, column x, row y) of face size n, at index i of
// `child` and the table.
fn texel_moment(f: u32, x: u32, y: u32, n: u32, i: u32) -> vec4<f32> {
    let v = child_texel(i, f, x, y);
    let e = max((v.x + v.y + v.z) / 3.0, MOMENT_FLOOR) * child_omega(i, x, y);
    return vec4(e * texel_direction(f, x, y, n), e);
}

@compute @workgroup_size(8, 8, 1)
fn moments_base(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size;
    let p = parent_texel(gid, n);
    if (p.x == 6u) {
        return;
    }
    let i = own_index(p, n, params.child_base);
    parent[own_index(p, n, params.parent_base)] = texel_moment(p.x, p.z, p.y, n, i);
}

// Pyramid level 1's moments straight from the base: each parent the sum of its 2×2 children's
// energy moments, as `moments_base` then `moments_reduce` make it, without the base-size
// buffer between them (a bake never reads the base texels' own moments).
@compute @workgroup_size(8, 8, 1)
fn moments_base_halved(@builtin(global_invocation_id) gid: vec3<u32>) {
    let m = params.child_size;
    let n = m / 2u;
    let t = parent_texel(gid, n);
    if (t.x == 6u) {
        return;
    }
    var sum = vec4<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        sum += texel_moment(t.x, 2u * t.z + k % 2u, 2u * t.y + k / 2u, m, child_index(t, k));
    }
    parent[own_index(t, n, params.parent_base)] = sum;
}

// A pyramid level's moments, the sums of its 2×2 children's (reference::reduce::reduce_moments).
@compute @workgroup_size(8, 8, 1)
fn moments_reduce(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size / 2u;
    let t = parent_texel(gid, n);
    if (t.x == 6u) {
        return;
    }
    var sum = vec4<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        let c = child_of(t, k);
        sum += child_texel(child_index(t, k), c.x, c.y, c.z);
    }
    parent[own_index(t, n, params.parent_base)] = sum;
}

// What the gather reads of a moments level (reference::reduce::moments_final): xyz the energy
// centroid, w = 1 − |Σ L·Ω·d|/Σ L·Ω, the energy's per-axis angular variance about it. In place
// over the level's moments (`child` and `parent` the same size: `child_size`).
@compute @workgroup_size(8, 8, 1)
fn moments_final(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.child_size;
    let t = parent_texel(gid, n);
    if (t.x == 6u) {
        return;
    }
    let m = child_texel(own_index(t, n, params.child_base), t.x, t.z, t.y);
    let len = length(m.xyz);
    parent[own_index(t, n, params.parent_base)] = vec4(m.xyz / len, max(1.0 - len / m.w, 0.0));
}
