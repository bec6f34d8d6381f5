//! The selective-blur demo (`cubefilter preview --spheres`): a row of mirror-like spheres of
//! roughness 0…1 lit by a baked cube, each pixel reading the level its roughness maps to
//! (Isidoro & Mitchell's per-pixel selective blurring), against the background itself.

use glam::DVec3;

use super::picture::Picture;
use super::tone::tone_map8;
use crate::geometry::cube::unit;
use crate::geometry::sample::{sample, Sampler};
use crate::plan::Plan;
use crate::{Cubemap, Result};

/// Seamless trilinear lookup: bilinear across faces on the two levels around `level`, blended.
pub fn sample_level(cube: &Cubemap, d: impl Into<DVec3>, level: f64) -> [f64; 3] {
    let d = d.into();
    let last = (cube.levels.len() - 1) as f64;
    let l = level.clamp(0.0, last);
    let (l0, t) = (l.floor() as usize, l - l.floor());
    let a = sample(&cube.levels[l0], d, Sampler::Seamless);
    if t == 0.0 || l0 + 1 >= cube.levels.len() {
        return a;
    }
    let b = sample(&cube.levels[l0 + 1], d, Sampler::Seamless);
    [0, 1, 2].map(|c| a[c] + t * (b[c] - a[c]))
}

/// The level of `plan` that stands for `roughness` ∈ [0, 1] (fractional: blend neighbours).
/// GGX plans carry the roughness of each level; other plans are read as linear in level.
pub fn roughness_level(plan: &Plan, roughness: f64) -> f64 {
    let levels: Vec<f64> = plan
        .levels
        .iter()
        .map(|l| l.roughness.unwrap_or(f64::NAN))
        .collect();
    let last = (levels.len() - 1) as f64;
    if levels.iter().any(|r| r.is_nan()) || levels.len() < 2 {
        return roughness.clamp(0.0, 1.0) * last;
    }
    // Piecewise-linear inverse of the plan's roughness per level.
    for m in 0..levels.len() - 1 {
        let (r0, r1) = (levels[m], levels[m + 1]);
        if roughness <= r1 || m + 2 == levels.len() {
            let t = if r1 > r0 {
                ((roughness - r0) / (r1 - r0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            return m as f64 + t;
        }
    }
    last
}

/// Renders `count` spheres of roughness 0…1 in a row, `size` pixels each, over the
/// environment seen straight ahead (−Z) behind them. Each pixel takes the larger of the
/// sampler's own level (from its reflection vector's spread over a pixel) and its roughness
/// level, as the paper's per-pixel rule and the README's shader lookup do.
pub fn render(
    cube: &Cubemap,
    plan: &Plan,
    count: u32,
    size: u32,
    exposure: f64,
) -> Result<Picture> {
    let (w, h) = (count * size, size);
    let mut pic = Picture::new(w, h, [0, 0, 0]);
    let n0 = cube.levels[0].face_size as f64;
    for py in 0..h {
        for px in 0..w {
            let k = px / size;
            let roughness = if count > 1 {
                k as f64 / (count - 1) as f64
            } else {
                0.0
            };
            // Sphere of radius 0.45·size centred in its cell, orthographic view along −Z.
            let x = ((px % size) as f64 + 0.5) / size as f64 * 2.0 - 1.0;
            let y = 1.0 - (py as f64 + 0.5) / size as f64 * 2.0;
            let (sx, sy) = (x / 0.9, y / 0.9);
            let r2 = sx * sx + sy * sy;
            let colour = if r2 >= 1.0 {
                // Background: the environment straight behind, at level 0.
                let d = unit([x * 0.5, y * 0.5, -1.0]);
                sample_level(cube, d, 0.0)
            } else {
                let n = [sx, sy, (1.0 - r2).sqrt()];
                // R = reflect(−v, n) with v = +Z: R = 2(n·v)n − v.
                let r = [
                    2.0 * n[2] * n[0],
                    2.0 * n[2] * n[1],
                    2.0 * n[2] * n[2] - 1.0,
                ];
                // The sampler's own level: the reflection turns by ≈ 2/(√(1 − r²)) per unit of
                // sphere coordinate, a pixel spans 2/(0.9·size) of it, a texel 2/N0 radians.
                let spread = 2.0 / (1.0 - r2).sqrt().max(1e-3) * 2.0 / (0.9 * size as f64);
                let own = (spread * n0 / 2.0).log2().max(0.0);
                let level = own.max(roughness_level(plan, roughness));
                sample_level(cube, unit(r), level)
            };
            pic.put(px, py, tone_map8(colour, exposure));
        }
    }
    for k in 0..count {
        let roughness = if count > 1 {
            k as f64 / (count - 1) as f64
        } else {
            0.0
        };
        pic.text(k * size + 4, 2, &format!("r = {roughness:.2}"), 13.0);
    }
    Ok(pic)
}
