//! The solid-angle weighting of a source level, mirroring shaders/weight.wgsl: each texel
//! becomes (rgb·Ω, Ω), Ω its solid angle from the normalizer table, or 1 without solid-angle
//! weighting. The GPU stores this once per source so that a tap is one load; the reference
//! gather applies [`texel_weight`] per tap, the same factor in f64.

use crate::geometry::cube::TexelInfo;
use crate::geometry::cubemap::CubeLevel;

/// The weight of one source texel: its solid angle, or 1 without solid-angle weighting.
#[inline]
pub fn texel_weight(texel: &TexelInfo, solid_angle_weighting: bool) -> f64 {
    if solid_angle_weighting {
        texel.solid_angle
    } else {
        1.0
    }
}

/// `level` weighted as weight.wgsl weights it: (r·Ω, g·Ω, b·Ω, Ω) per texel, in f64.
pub fn weight(
    level: &CubeLevel,
    table: &[TexelInfo],
    solid_angle_weighting: bool,
) -> Vec<[f64; 4]> {
    level
        .texels
        .iter()
        .zip(table)
        .map(|(v, t)| {
            let omega = texel_weight(t, solid_angle_weighting);
            [
                v[0] as f64 * omega,
                v[1] as f64 * omega,
                v[2] as f64 * omega,
                omega,
            ]
        })
        .collect()
}
