//! One level of the source pyramid in f64. Mirrors shaders/reduce.wgsl.

use crate::cube::{self, FACES};
use crate::cubemap::CubeLevel;

/// Each parent texel of `child` (even face size) becomes the solid-angle-weighted mean of its
/// 2×2 children. A parent's footprint is the union of its children's, so the map's energy
/// (Σ Ω·value) is unchanged.
pub fn reduce(child: &CubeLevel) -> CubeLevel {
    let m = child.face_size;
    debug_assert!(m.is_multiple_of(2), "only even faces halve exactly");
    let n = m / 2;
    let omega: Vec<f64> = (0..m * m)
        .map(|k| cube::texel_solid_angle(k % m, k / m, m))
        .collect();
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
    debug_assert!(levels
        .iter()
        .all(|l| l.texels.len() == FACES * (l.face_size as usize).pow(2)));
    levels
}
