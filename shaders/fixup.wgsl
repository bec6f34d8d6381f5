// The edge seam fixup (Isidoro & Mitchell 2005 §3, CubeMapGen's FixupCubeEdges), in place on
// one level. Mirrors src/reference/fixup.rs. Separate dispatches, so that no texel is read after
// another invocation wrote it: `fixup_border` adds up every border position's seam group from
// the untouched level into `border`, `fixup_border_finish` turns the sums into each position's
// new value and change, and `fixup_faces` then writes every texel once.
//
// The level is bound one window of global rows at a time (src/gpu/window.rs): `fixup_border` and
// `fixup_faces` run once per window, the first reading only the members inside it. The members
// are added in ascending order, windows in ascending order, so the sums are the same in f32
// whatever the windows.

// Keep in sync with FixupParams in src/gpu/fixup.rs (checked by tests/shaders.rs).
struct FixupParams {
    face_size: u32,
    // d = min(width, N/2): texels 1..d−1 inward follow their edge texel.
    band_texels: u32,
    // 1: pull (shift by the edge texel's change); 0: average (blend toward the edge value).
    pull: u32,
    // 1: Hermite fall-off 3f² − 2f³; 0: linear f.
    hermite: u32,
    // The bound window: global rows [row_first, row_end) (row g is row g mod N of face g / N),
    // bound from the level's texel `base` on.
    row_first: u32,
    row_end: u32,
    base: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: FixupParams;
// Per border position (face * 4 + side) * N + t (sides Top, Bottom, Left, Right as
// cube::FaceSide), two entries: the texel indices to average, ascending (x, y, z; count in w),
// and the position's own texel index (x). Built from the derived cube adjacency on the CPU.
@group(0) @binding(1) var<storage, read> groups: array<vec4<u32>>;
@group(0) @binding(2) var<storage, read_write> level: array<vec4<f32>>;
// Per border position, two entries: after `fixup_border`, the sum of its group and its own
// texel's value; after `fixup_border_finish`, the new value and its change (new − old). Zeroed
// at creation.
@group(0) @binding(3) var<storage, read_write> border: array<vec4<f32>>;

// Whether level texel `i` lies in the bound window.
fn in_window(i: u32) -> bool {
    let n = params.face_size;
    return i >= params.row_first * n && i < params.row_end * n;
}

// Adds the members of every position's group that lie in the window, in ascending order, to
// its sum, and notes its own texel's value where that lies in the window.
@compute @workgroup_size(64, 1, 1)
fn fixup_border(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.face_size;
    let k = gid.x;
    if (n == 1u) {
        // One texel spans 90°: the only seamless 1×1 cube is a constant one (always one window).
        if (k == 0u) {
            var sum = vec4<f32>(0.0);
            for (var f = 0u; f < 6u; f++) {
                sum += level[f];
            }
            border[0] = sum;
            border[1] = vec4<f32>(0.0);
        }
        return;
    }
    if (k >= 24u * n) {
        return;
    }
    let g = groups[2u * k];
    let own = groups[2u * k + 1u].x;
    // The same members in the same order for every member: identical averages.
    var sum = border[2u * k];
    var members = array<u32, 3>(g.x, g.y, g.z);
    for (var m = 0u; m < g.w; m++) {
        if (in_window(members[m])) {
            sum += level[members[m] - params.base];
        }
    }
    border[2u * k] = sum;
    if (in_window(own)) {
        border[2u * k + 1u] = level[own - params.base];
    }
}

// Every position's mean and change from its sum and own value.
@compute @workgroup_size(64, 1, 1)
fn fixup_border_finish(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.face_size;
    let k = gid.x;
    if (n == 1u) {
        if (k == 0u) {
            border[0] = border[0] / 6.0;
        }
        return;
    }
    if (k >= 24u * n) {
        return;
    }
    let count = groups[2u * k].w;
    let mean = border[2u * k] / f32(count);
    border[2u * k + 1u] = mean - border[2u * k + 1u];
    border[2u * k] = mean;
}

fn band_weight(k: u32, d: u32) -> f32 {
    let f = f32(d - k) / f32(d);
    if (params.hermite != 0u) {
        return f * f * (3.0 - 2.0 * f);
    }
    return f;
}

// Border entry of position t on side `side` of `face`.
fn slot(face: u32, side: u32, t: u32) -> u32 {
    return 2u * ((face * 4u + side) * params.face_size + t);
}

@compute @workgroup_size(8, 8, 1)
fn fixup_faces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.face_size;
    let row = params.row_first + gid.y;
    let x = gid.x;
    if (x >= n || row >= params.row_end) {
        return;
    }
    let face = row / n;
    let y = row % n;
    let i = (face * n + y) * n + x - params.base;
    if (n == 1u) {
        level[i] = border[0];
        return;
    }
    let last = n - 1u;
    if (y == 0u) {
        level[i] = border[slot(face, 0u, x)];
        return;
    }
    if (y == last) {
        level[i] = border[slot(face, 1u, x)];
        return;
    }
    if (x == 0u) {
        level[i] = border[slot(face, 2u, y)];
        return;
    }
    if (x == last) {
        level[i] = border[slot(face, 3u, y)];
        return;
    }
    // An inner texel lies in at most two bands (d ≤ N/2); it follows each side's edge texel in
    // side order, like the CPU reference.
    let d = params.band_texels;
    var v = level[i];
    var t = array<u32, 4>(x, x, y, y);
    var k = array<u32, 4>(y, last - y, x, last - x);
    for (var side = 0u; side < 4u; side++) {
        if (k[side] >= d) {
            continue;
        }
        let w = band_weight(k[side], d);
        let s = slot(face, side, t[side]);
        if (params.pull != 0u) {
            v += w * border[s + 1u];
        } else {
            v += w * (border[s] - v);
        }
    }
    // A pull can undershoot next to a bright edge; radiance below zero would poison every
    // level filtered from this one. Mirrors src/reference/fixup.rs.
    if (params.pull != 0u) {
        v = max(v, vec4(0.0));
    }
    level[i] = v;
}
