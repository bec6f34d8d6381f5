// Multiplies a source level by its texels' solid angles from the solid-angle table, once per
// source level, so that each gather tap is a single load (rgb·Ω, Ω).
// Mirrored by src/reference/weight.rs.

// Keep in sync with WeightParams in src/gpu/weight.rs.
// Texels [first, end) of the bound window (src/gpu/window.rs), in its own indices.
struct WeightParams {
    first: u32,
    end: u32,
    // 1: weight by solid angle; 0: every texel weighs 1.
    solid_angle: u32,
    // The level's face size, and the level texel index where the bound window starts (where
    // the level is read from textures).
    face_size: u32,
    base: u32,
    _pad2: u32,
    _pad3: u32,
    _pad4: u32,
}

@group(0) @binding(0) var<uniform> params: WeightParams;
// Each texel's solid angle (exact, computed in f64 on the CPU).
// The table, src and dst are bound over the same window of the level.
@group(0) @binding(1) var<storage, read> table: array<f32>;
@group(0) @binding(2) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> dst: array<vec4<f32>>;
// `src` and one face of the table as textures, as in reduce.wgsl (TEXTURE_SOURCE: the whole
// level is one window then).
@group(0) @binding(4) var src_texture: texture_2d_array<f32>;
@group(0) @binding(5) var table_texture: texture_2d_array<f32>;
override TEXTURE_SOURCE: bool = false;

@compute @workgroup_size(64, 1, 1)
fn weight(@builtin(global_invocation_id) gid: vec3<u32>) {
    // 2D dispatch: more than 65535 workgroups' worth of texels on big cubes.
    let i = params.first + gid.y * 65535u * 64u + gid.x;
    if (i >= params.end) {
        return;
    }
    var v: vec4<f32>;
    var table_omega: f32;
    if (TEXTURE_SOURCE) {
        let n = params.face_size;
        let g = i + params.base;
        let x = g % n;
        let y = (g / n) % n;
        v = textureLoad(src_texture, vec2(x, y), g / (n * n), 0);
        table_omega = textureLoad(table_texture, vec2(x, y), 0, 0).x;
    } else {
        v = src[i];
        table_omega = table[i];
    }
    let omega = select(1.0, table_omega, params.solid_angle != 0u);
    dst[i] = vec4(v.xyz * omega, omega);
}
