//! Lat-long (equirectangular) maps: the longitude conventions, directions ↔ (u, v), and cube →
//! lat-long by seamless sampling. The other way, lat-long → cube, is `resample`.

use std::f64::consts::PI;

use glam::DVec3;

use super::Image;
use crate::geometry::sample::{sample, Sampler};
use crate::CubeLevel;

/// Where the longitude of a lat-long map starts, which differs between tools. All of them keep
/// +Y up (v = acos(y)/π, v = 0 the top row) and the same sense of rotation, in which u grows
/// from −X towards −Z, +X, +Z; they differ by the direction at the left edge (u = 0), that is
/// by a rotation about +Y in steps of 90°.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatLongConvention {
    /// glTF-IBL-Sampler and three.js: u = ½ + atan2(z, x)/2π; u = 0 is −X, the centre +X,
    /// u = ¾ is +Z.
    #[default]
    Gltf,
    /// u = 0 is −Z, the centre +Z, u = ¼ is +X: u = ¼ + atan2(z, x)/2π (mod 1).
    U0NegZ,
    /// u = 0 is +X, the centre −X, u = ¼ is +Z: u = atan2(z, x)/2π (mod 1), the plain spherical
    /// longitude.
    U0PosX,
    /// u = 0 is +Z, the centre −Z, u = ¼ is −X: u = ¾ + atan2(z, x)/2π (mod 1).
    U0PosZ,
}

impl LatLongConvention {
    /// Every convention, the default first.
    pub const ALL: [LatLongConvention; 4] = [
        LatLongConvention::Gltf,
        LatLongConvention::U0NegZ,
        LatLongConvention::U0PosX,
        LatLongConvention::U0PosZ,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            LatLongConvention::Gltf => "gltf",
            LatLongConvention::U0NegZ => "u0-neg-z",
            LatLongConvention::U0PosX => "u0-pos-x",
            LatLongConvention::U0PosZ => "u0-pos-z",
        }
    }

    /// This convention's u minus the default's, for the same direction (mod 1).
    pub(crate) fn u_shift(self) -> f64 {
        match self {
            LatLongConvention::Gltf => 0.0,
            LatLongConvention::U0NegZ => -0.25,
            LatLongConvention::U0PosX => -0.5,
            LatLongConvention::U0PosZ => -0.75,
        }
    }

    /// Unit direction of (u, v) ∈ [0, 1]² in this convention.
    pub fn direction(self, u: f64, v: f64) -> DVec3 {
        latlong_direction(u - self.u_shift(), v)
    }

    /// (u, v) of a direction (any length > 0) in this convention; u ∈ [0, 1), v ∈ [0, 1].
    pub fn uv(self, d: impl Into<DVec3>) -> (f64, f64) {
        let (u, v) = direction_to_latlong(d);
        (wrap01(u + self.u_shift()), v)
    }
}

/// x mod 1 in [0, 1) for x ∈ [−1, 2).
#[inline]
pub(crate) fn wrap01(x: f64) -> f64 {
    if x < 0.0 {
        x + 1.0
    } else if x >= 1.0 {
        x - 1.0
    } else {
        x
    }
}

/// Unit direction of lat-long coordinates (u, v) ∈ [0, 1]² in the default convention:
/// u = ½ + atan2(z, x)/2π, v = acos(y)/π (v = 0 is +Y, the top row).
pub fn latlong_direction(u: f64, v: f64) -> DVec3 {
    let phi = 2.0 * PI * (u - 0.5);
    let theta = PI * v;
    let (sin_theta, cos_theta) = theta.sin_cos();
    DVec3::new(sin_theta * phi.cos(), cos_theta, sin_theta * phi.sin())
}

/// Lat-long coordinates (u, v) of a direction (any length > 0) in the default convention;
/// u ∈ (0, 1], v ∈ [0, 1]. The polar angle comes from atan2(|xz|, y), not acos(y): acos loses
/// half the digits near the poles, where cube texels of large faces are smallest.
pub fn direction_to_latlong(d: impl Into<DVec3>) -> (f64, f64) {
    let DVec3 { x, y, z } = d.into();
    let u = 0.5 + z.atan2(x) / (2.0 * PI);
    let v = x.hypot(z).atan2(y) / PI;
    (u, v)
}

/// Samples a cube level into a `width × height` lat-long map in `convention`: one seamless
/// bilinear tap per pixel centre (the map is finer than the cube it comes from at the 4N × 2N
/// of [`Layout::image_size`](super::Layout::image_size), so one tap does not alias). Alpha is 1.
pub fn cube_to_latlong(
    level: &CubeLevel,
    width: u32,
    height: u32,
    convention: LatLongConvention,
) -> Image {
    let mut image = Image::new(width, height);
    for y in 0..height {
        let v = (y as f64 + 0.5) / height as f64;
        for x in 0..width {
            let u = (x as f64 + 0.5) / width as f64;
            let d = convention.direction(u, v);
            let [r, g, b] = sample(level, d, Sampler::Seamless);
            image.set(x, y, [r as f32, g as f32, b as f32, 1.0]);
        }
    }
    image
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube::{texel_direction, FACES};
    use crate::io::{cube_to_image, latlong_to_cube_with, Layout};

    #[test]
    fn conventions_put_the_documented_direction_at_u0_and_the_centre() {
        let close = |a: DVec3, b: DVec3| (a - b).abs().max_element() < 1e-12;
        let (x, z) = (DVec3::X, DVec3::Z);
        let neg = |d: DVec3| -d;
        // (convention, u = 0, u = ¼, u = ½)
        let table = [
            (LatLongConvention::Gltf, neg(x), neg(z), x),
            (LatLongConvention::U0NegZ, neg(z), x, z),
            (LatLongConvention::U0PosX, x, z, neg(x)),
            (LatLongConvention::U0PosZ, z, neg(x), neg(z)),
        ];
        for (c, at0, at_quarter, at_half) in table {
            assert!(close(c.direction(0.0, 0.5), at0), "{c:?}");
            assert!(close(c.direction(0.25, 0.5), at_quarter), "{c:?}");
            assert!(close(c.direction(0.5, 0.5), at_half), "{c:?}");
            assert!(close(c.direction(0.7, 0.0), DVec3::Y), "{c:?}");
            for &(u, v) in &[(0.01, 0.3), (0.5, 0.5), (0.9, 0.99), (0.26, 0.7)] {
                let (u2, v2) = c.uv(c.direction(u, v));
                assert!((u2 - u).abs() < 1e-12 && (v2 - v).abs() < 1e-12, "{c:?}");
            }
        }
        assert_eq!(LatLongConvention::default(), LatLongConvention::Gltf);
    }

    #[test]
    fn cube_to_latlong_and_back_keeps_directions() {
        let n = 16;
        let directions = CubeLevel::from_fn(n, |face, x, y| {
            let d = texel_direction(face, x, y, n);
            [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]
        });
        for c in LatLongConvention::ALL {
            let map = cube_to_image(&directions, Layout::LatLong, c);
            assert_eq!((map.width, map.height), (64, 32));
            // Each pixel holds (about) its own direction in this convention.
            for y in [0, 5, 16, 31] {
                for x in [0, 13, 32, 63] {
                    let d = c.direction((x as f64 + 0.5) / 64.0, (y as f64 + 0.5) / 32.0);
                    let p = map.get(x, y);
                    let err: f64 = (0..3).map(|i| (p[i] as f64 - d[i]).powi(2)).sum::<f64>();
                    assert!(err.sqrt() < 0.08, "{c:?} ({x}, {y}): {p:?} vs {d:?}");
                }
            }
            let back = latlong_to_cube_with(&map, n, c);
            for face in 0..FACES {
                for (x, y) in [(0, 0), (7, 9), (15, 15)] {
                    let d = texel_direction(face, x, y, n);
                    let t = back.get(face, x, y);
                    let err: f64 = (0..3).map(|i| (t[i] as f64 - d[i]).powi(2)).sum::<f64>();
                    assert!(err.sqrt() < 0.08, "{c:?} face {face} ({x}, {y})");
                }
            }
        }
    }

    /// A cube whose every texel encodes (face, x, y), so a misplaced or flipped tile shows.
    #[test]
    fn latlong_direction_round_trip() {
        for &u in &[0.01, 0.25, 0.5, 0.75, 0.999, 1.0] {
            for &v in &[1e-9, 0.01, 0.3, 0.5, 0.9, 1.0 - 1e-9] {
                let d = latlong_direction(u, v);
                assert!((d.length_squared() - 1.0).abs() < 1e-14);
                let (u2, v2) = direction_to_latlong(d);
                assert!(
                    (u2 - u).abs() < 1e-12 && (v2 - v).abs() < 1e-12,
                    "({u}, {v}) -> ({u2}, {v2})"
                );
            }
        }
        // The convention itself: centre of the map looks down +X, u = ¾ is +Z, top row is +Y.
        let close = |a: DVec3, b: [f64; 3]| (a - DVec3::from_array(b)).abs().max_element() < 1e-12;
        assert!(close(latlong_direction(0.5, 0.5), [1.0, 0.0, 0.0]));
        assert!(close(latlong_direction(0.75, 0.5), [0.0, 0.0, 1.0]));
        assert!(close(latlong_direction(0.0, 0.5), [-1.0, 0.0, 0.0]));
        assert!(close(latlong_direction(0.3, 0.0), [0.0, 1.0, 0.0]));
        let (_, v) = direction_to_latlong([0.0, -2.0, 0.0]);
        assert_eq!(v, 1.0);
    }
}
