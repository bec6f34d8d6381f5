// Cube conventions shared by every pass; prepended to each pass by src/gpu/shaders.rs.
// Keep in sync with src/geometry/cube.rs (DESIGN.md §3): faces +X −X +Y −Y +Z −Z; texel (i, j) of an
// N×N face has centre a = 2(i+½)/N − 1 (right), b = 2(j+½)/N − 1 (down), and direction
// normalize(forward + a·right + b·down).

// Columns: right, down, forward. Keep in sync with FACE_BASIS in src/geometry/cube.rs.
fn face_basis(face: u32) -> mat3x3<f32> {
    switch face {
        case 0u: { return mat3x3<f32>(vec3(0.0, 0.0, -1.0), vec3(0.0, -1.0, 0.0), vec3(1.0, 0.0, 0.0)); }
        case 1u: { return mat3x3<f32>(vec3(0.0, 0.0, 1.0), vec3(0.0, -1.0, 0.0), vec3(-1.0, 0.0, 0.0)); }
        case 2u: { return mat3x3<f32>(vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 0.0)); }
        case 3u: { return mat3x3<f32>(vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, -1.0), vec3(0.0, -1.0, 0.0)); }
        case 4u: { return mat3x3<f32>(vec3(1.0, 0.0, 0.0), vec3(0.0, -1.0, 0.0), vec3(0.0, 0.0, 1.0)); }
        default: { return mat3x3<f32>(vec3(-1.0, 0.0, 0.0), vec3(0.0, -1.0, 0.0), vec3(0.0, 0.0, -1.0)); }
    }
}

fn texel_center(i: u32, n: u32) -> f32 {
    return 2.0 * (f32(i) + 0.5) / f32(n) - 1.0;
}

fn texel_direction(face: u32, x: u32, y: u32, n: u32) -> vec3<f32> {
    let m = face_basis(face);
    return normalize(m[2] + texel_center(x, n) * m[0] + texel_center(y, n) * m[1]);
}

// Index of the texel whose footprint holds direction d (faces tie-break X, Y, Z like
// direction_to_face in src/geometry/cube.rs).
fn nearest_texel(d: vec3<f32>, n: u32) -> u32 {
    let ad = abs(d);
    var face: u32;
    if (ad.x >= ad.y && ad.x >= ad.z) {
        face = select(1u, 0u, d.x >= 0.0);
    } else if (ad.y >= ad.z) {
        face = select(3u, 2u, d.y >= 0.0);
    } else {
        face = select(5u, 4u, d.z >= 0.0);
    }
    let m = face_basis(face);
    let major = dot(d, m[2]);
    let a = dot(d, m[0]) / major;
    let b = dot(d, m[1]) / major;
    let x = u32(clamp(i32(floor((a + 1.0) * 0.5 * f32(n))), 0, i32(n) - 1));
    let y = u32(clamp(i32(floor((b + 1.0) * 0.5 * f32(n))), 0, i32(n) - 1));
    return (face * n + y) * n + x;
}

// Face-plane coordinate an output texel is filtered for along one axis, after the seam
// remapping `mode` (0 none; 1 stretch: s = 2i/(N−1) − 1, edge texel centres on the edge;
// 2 warp: s' = a·s³ + s, a = N²/(N−1)³; a 1×1 face keeps its centre). Mirrors
// cube::remapped_coordinate in src/geometry/cube.rs.
fn remapped_coordinate(i: u32, n: u32, mode: u32) -> f32 {
    if (n > 1u && mode == 1u) {
        return 2.0 * f32(i) / f32(n - 1u) - 1.0;
    }
    if (n > 1u && mode == 2u) {
        let s = texel_center(i, n);
        let nf = f32(n);
        let m = f32(n - 1u);
        let a = nf * nf / (m * m * m);
        return a * s * s * s + s;
    }
    if (mode == 1u || mode == 2u) {
        return 0.0;
    }
    return texel_center(i, n);
}

// The direction an output texel is filtered for, after the seam remapping of `mode`
// (0 none, 1 stretch, 2 warp; FixupMode::direction_mode in src/plan/settings.rs). Mirrors
// cube::output_direction in src/geometry/cube.rs.
fn output_direction(face: u32, x: u32, y: u32, n: u32, mode: u32) -> vec3<f32> {
    return normalize(output_point(face, x, y, n, mode));
}

// `output_direction` before normalising: the point on the face plane (forward + a·right +
// b·down), whose components are ±1 and the texel's face-plane coordinates.
fn output_point(face: u32, x: u32, y: u32, n: u32, mode: u32) -> vec3<f32> {
    let m = face_basis(face);
    return m[2] + remapped_coordinate(x, n, mode) * m[0] + remapped_coordinate(y, n, mode) * m[1];
}
