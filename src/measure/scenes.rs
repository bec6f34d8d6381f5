//! Scenes made for measuring: a sun composited onto a map. The bundled HDRIs have no outdoor
//! sun, and a sun (a disc of half a degree to a degree at 1e4–1e5 × the scene's mean) is
//! where an approximate source errs most; the accuracy tests and `examples/sun_map.rs` make
//! such scenes from the bundled maps.

use glam::DVec3;

use crate::geometry::cube::{self, FACES};
use crate::CubeLevel;

/// Adds a sun to `level`: a disc of angular diameter `diameter_deg` around `direction` with
/// radiance `radiance` (RGB), each texel receiving the share of its footprint the disc covers
/// (measured at enough points per texel that the disc spans at least 16 of them), so the sun's
/// energy does not depend on the face size.
pub fn add_sun(level: &mut CubeLevel, direction: DVec3, diameter_deg: f64, radiance: [f32; 3]) {
    let n = level.face_size;
    let face_len = (n * n) as usize;
    let disc = Disc::new(direction, diameter_deg, 2.0 / n as f64);
    for (face, texels) in level.texels.chunks_mut(face_len).enumerate().take(FACES) {
        let point = |x: u32, y: u32, fx: f64, fy: f64| {
            let a = 2.0 * (x as f64 + fx) / n as f64 - 1.0;
            let b = 2.0 * (y as f64 + fy) / n as f64 - 1.0;
            cube::face_point(face, a, b)
        };
        disc.add_to(texels, n, point, radiance);
    }
}

/// A sun disc ready to be composited onto any grid of texels (a cube face, a lat-long map).
pub struct Disc {
    axis: DVec3,
    cos_radius: f64,
    /// Cosine of the largest angle from the axis at which a texel centre can be touched.
    cos_reach: f64,
    /// Points per texel axis at which coverage is measured.
    sub: u32,
}

impl Disc {
    /// A disc of angular diameter `diameter_deg` around `direction`, for texels no larger than
    /// `texel_angle_rad` along either axis.
    pub fn new(direction: DVec3, diameter_deg: f64, texel_angle_rad: f64) -> Disc {
        let per_texel = 16.0 * texel_angle_rad / diameter_deg.to_radians().max(1e-6);
        let radius = (0.5 * diameter_deg).to_radians();
        Disc {
            axis: cube::unit(direction),
            cos_radius: radius.cos(),
            // Texels whose centre is within the disc's radius plus a texel's diagonal.
            cos_reach: (radius + 1.5 * texel_angle_rad).cos(),
            sub: (per_texel.ceil() as u32).clamp(8, 256),
        }
    }

    /// Adds `radiance` × the covered share of each texel of the row-major grid `texels`
    /// (`width` wide); `point(x, y, fx, fy)` is the direction (any length) of the point at
    /// fractions (fx, fy) ∈ [0, 1)² across texel (x, y).
    pub fn add_to(
        &self,
        texels: &mut [[f32; 4]],
        width: u32,
        point: impl Fn(u32, u32, f64, f64) -> DVec3,
        radiance: [f32; 3],
    ) {
        let sub = self.sub;
        for (i, texel) in texels.iter_mut().enumerate() {
            let (x, y) = ((i % width as usize) as u32, (i / width as usize) as u32);
            if cube::unit(point(x, y, 0.5, 0.5)).dot(self.axis) < self.cos_reach {
                continue;
            }
            let mut covered = 0u32;
            for sy in 0..sub {
                for sx in 0..sub {
                    let (fx, fy) = (
                        (sx as f64 + 0.5) / sub as f64,
                        (sy as f64 + 0.5) / sub as f64,
                    );
                    if cube::unit(point(x, y, fx, fy)).dot(self.axis) >= self.cos_radius {
                        covered += 1;
                    }
                }
            }
            if covered > 0 {
                let share = covered as f32 / (sub * sub) as f32;
                for (t, r) in texel.iter_mut().zip(radiance) {
                    *t += share * r;
                }
            }
        }
    }
}

/// Scales the brightest texels of `level` (those at or above the `quantile` of the RGB sum,
/// e.g. 0.999) by `factor`: a map's own lamps or sun made brighter.
pub fn scale_brightest(level: &mut CubeLevel, quantile: f64, factor: f32) {
    let mut sums: Vec<f32> = level.texels.iter().map(|t| t[0] + t[1] + t[2]).collect();
    sums.sort_by(f32::total_cmp);
    let at = ((sums.len() as f64 * quantile.clamp(0.0, 1.0)) as usize).min(sums.len() - 1);
    let threshold = sums[at];
    for t in &mut level.texels {
        if t[0] + t[1] + t[2] >= threshold {
            for c in &mut t[..3] {
                *c *= factor;
            }
        }
    }
}

/// A direction written "x,y,z" (the examples' sun argument), or `default` where `arg` is
/// `None`. Panics naming the argument where it is not three numbers.
pub fn direction_arg(arg: Option<&str>, default: DVec3) -> DVec3 {
    let Some(arg) = arg else { return default };
    let v: Vec<f64> = arg
        .split(',')
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{arg}: not X,Y,Z")))
        .collect();
    assert_eq!(v.len(), 3, "{arg}: not X,Y,Z");
    DVec3::new(v[0], v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sun_adds_its_disc_energy_at_any_face_size() {
        // Energy of a disc of 1° at radiance 3e4: 3e4 · 2π(1 − cos 0.5°).
        let want = 3e4 * 2.0 * std::f64::consts::PI * (1.0 - 0.5f64.to_radians().cos());
        for n in [32u32, 64, 128] {
            let mut level = CubeLevel::filled(n, [0.0, 0.0, 0.0, 1.0]);
            add_sun(&mut level, DVec3::new(0.3, 0.8, -0.5), 1.0, [3e4; 3]);
            let e = level.energy();
            assert!((e[0] / want - 1.0).abs() < 0.05, "{n}: {} vs {want}", e[0]);
        }
    }
}
