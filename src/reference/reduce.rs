//! One level of the source pyramid in f64. Mirrors shaders/reduce.wgsl.

use glam::DVec3;

use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::CubeLevel;

/// Each parent texel of `child` (even face size) becomes the solid-angle-weighted mean of its
/// 2×2 children. A parent's footprint is the union of its children's, so the map's energy
/// (Σ Ω·value) is unchanged.
pub fn reduce(child: &CubeLevel) -> CubeLevel {
    let m = child.face_size;
    debug_assert!(m.is_multiple_of(2), "only even faces halve exactly");
    let n = m / 2;
    let omega = cube::face_solid_angles(m);
    CubeLevel::from_fn(n, |face, x, y| {
        let mut sum = [0.0f64; 3];
        let mut weight = 0.0;
        for k in 0..4u32 {
            let (cx, cy) = (2 * x + k % 2, 2 * y + k / 2);
            let w = omega[(cy * m + cx) as usize];
            let v = child.get(face, cx, cy);
            for c in 0..3 {
                sum[c] += w * v[c] as f64;
            }
            weight += w;
        }
        [
            (sum[0] / weight) as f32,
            (sum[1] / weight) as f32,
            (sum[2] / weight) as f32,
            1.0,
        ]
    })
}

/// The pyramid of `base` down to level `depth` (index p holds base >> p; index 0 is a copy).
pub fn pyramid(base: &CubeLevel, depth: u32) -> Vec<CubeLevel> {
    let mut levels = vec![base.clone()];
    for _ in 0..depth {
        let next = reduce(levels.last().expect("starts with the base"));
        levels.push(next);
    }
    levels
}

/// Luminance of a texel for the energy moments: the mean of its three channels, at least
/// `MOMENT_FLOOR` so that a black texel keeps a direction. Mirrors moments_base in reduce.wgsl.
pub fn moment_luminance(v: [f32; 4]) -> f64 {
    ((v[0] as f64 + v[1] as f64 + v[2] as f64) / 3.0).max(MOMENT_FLOOR)
}

/// Least luminance of a texel in its moments.
pub const MOMENT_FLOOR: f64 = 1e-30;

/// Energy moments of `level`'s texels, each a point at its centre: xyz = L·Ω·d, w = L·Ω.
pub fn level_moments(level: &CubeLevel, table: &[cube::TexelInfo]) -> Vec<[f64; 4]> {
    level
        .texels
        .iter()
        .zip(table)
        .map(|(v, t)| {
            let e = moment_luminance(*v) * t.solid_angle;
            [
                e * t.direction[0],
                e * t.direction[1],
                e * t.direction[2],
                e,
            ]
        })
        .collect()
}

/// The energy moments of the next pyramid level: each parent texel's Σ L·Ω·d and Σ L·Ω over
/// its 2×2 children (`child` of face size `m`, even). Mirrors `moments_reduce` in
/// shaders/reduce.wgsl.
pub fn reduce_moments(child: &[[f64; 4]], m: u32) -> Vec<[f64; 4]> {
    let n = m / 2;
    let mut parent = vec![[0.0f64; 4]; FACES * (n * n) as usize];
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                let out = &mut parent[(face * n as usize + y as usize) * n as usize + x as usize];
                for k in 0..4u32 {
                    let (cx, cy) = (2 * x + k % 2, 2 * y + k / 2);
                    let c = child[(face * m as usize + cy as usize) * m as usize + cx as usize];
                    for i in 0..4 {
                        out[i] += c[i];
                    }
                }
            }
        }
    }
    parent
}

/// What a moments gather reads of one texel's moments `m` (Σ L·Ω·d, Σ L·Ω): the energy
/// centroid and v = 1 − |Σ L·Ω·d|/Σ L·Ω, the energy's per-axis angular variance about it.
/// Mirrors `moments_final` in shaders/reduce.wgsl.
pub fn moments_final(m: [f64; 4]) -> [f64; 4] {
    let len = DVec3::new(m[0], m[1], m[2]).length();
    let v = (1.0 - len / m[3]).max(0.0);
    [m[0] / len, m[1] / len, m[2] / len, v]
}
