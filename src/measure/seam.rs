//! How visible a level's cube seams are, and the run-time lookups that go with the warp and
//! stretch remappings.
//!
//! The seam metric compares the two texels that face each other across every cube edge (all
//! 12 edges × N texels, face corners included): a sampler that cannot filter across faces
//! shows each face's border texel up to the edge, so their difference is the step it draws.

use glam::DVec3;
use serde::Serialize;

use crate::geometry::cube::FACES;
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::edges;

/// Seam steps of one level, relative to the level's mean value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SeamStats {
    /// Largest difference across an edge (mean of |ΔR|, |ΔG|, |ΔB| of the pair) / level mean.
    pub max_relative: f64,
    /// Mean of those differences over every pair / level mean.
    pub mean_relative: f64,
    /// The level's mean |value| over all texels and RGB (what the differences are divided by;
    /// 1 for an all-black level, so that the numbers then are absolute).
    pub level_mean: f64,
    /// Texel pairs compared: 12 · N.
    pub pairs: u32,
}

/// The seam metric of one level.
pub fn seam_stats(level: &CubeLevel) -> SeamStats {
    let n = level.face_size;
    let t = &level.texels;
    debug_assert_eq!(t.len(), FACES * (n as usize).pow(2));
    let sum: f64 = t
        .iter()
        .map(|v| (v[0].abs() + v[1].abs() + v[2].abs()) as f64)
        .sum();
    let mean = sum / (3 * t.len()).max(1) as f64;
    let scale = if mean > 0.0 { mean } else { 1.0 };
    let (mut max, mut total, mut pairs) = (0.0f64, 0.0f64, 0u32);
    for edge in edges::cube_edges() {
        for i in 0..n {
            let [a, b] = edge.texel_pair(i, 0, n);
            let d = (0..3)
                .map(|c| (t[a][c] as f64 - t[b][c] as f64).abs())
                .sum::<f64>()
                / 3.0;
            max = max.max(d);
            total += d;
            pairs += 1;
        }
    }
    SeamStats {
        max_relative: max / scale,
        mean_relative: total / pairs.max(1) as f64 / scale,
        level_mean: mean,
        pairs,
    }
}

/// Scale of the two non-major direction components a shader applies before sampling a level
/// baked with `--fixup stretch`: 1 − 1/N for an N×N level, i.e. 1 − 2^level / N0 for mip
/// `level` of an N0² base. The stretched texel i was filtered for face coordinate
/// s = 2i/(N−1) − 1, and s·(1 − 1/N) is the coordinate of its centre, 2(i+½)/N − 1.
pub fn stretch_scale(face_size: u32) -> f64 {
    1.0 - 1.0 / face_size as f64
}

/// The direction to give a plain cube sampler for lookup direction `d` on an N×N level baked
/// with `--fixup stretch` (Castaño's `fix_cube_lookup`).
pub fn stretch_lookup(d: impl Into<DVec3>, face_size: u32) -> DVec3 {
    scale_minor(d.into(), |s| s * stretch_scale(face_size))
}

/// Inverse of the warp s' = a·s³ + s, a = N²/(N−1)³, by the real root of the cubic:
/// s = 2/√(3a) · sinh(⅓ · asinh(s' · (3/2)·√(3a))). (This form does not cancel for large N,
/// where a is small, as Cardano's difference of cube roots does.) Identity for N = 1.
pub fn unwarp(s_warped: f64, face_size: u32) -> f64 {
    if face_size <= 1 {
        return s_warped;
    }
    let n = face_size as f64;
    let a = n * n / (n - 1.0).powi(3);
    let r = (3.0 * a).sqrt();
    2.0 / r * ((1.5 * r * s_warped).asinh() / 3.0).sinh()
}

/// The direction to give a plain cube sampler for lookup direction `d` on an N×N level baked
/// with `--fixup warp`: each non-major face coordinate unwarped (see [`unwarp`]).
pub fn warp_lookup(d: impl Into<DVec3>, face_size: u32) -> DVec3 {
    scale_minor(d.into(), |s| unwarp(s, face_size))
}

/// Applies `f` to the face-plane coordinates (minor / |major|) of `d`, keeping the major axis.
fn scale_minor(d: DVec3, f: impl Fn(f64) -> f64) -> DVec3 {
    let m = d.abs().max_element();
    if m == 0.0 {
        return d;
    }
    // The first of x, y, z with the largest magnitude is the major axis (direction_to_face's
    // tie rule).
    let major = (0..3).find(|&i| d[i].abs() == m).unwrap_or(0);
    DVec3::from_array(std::array::from_fn(|i| {
        if i == major {
            d[i]
        } else {
            f(d[i] / m) * m
        }
    }))
}
