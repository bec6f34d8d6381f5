//! The edge seam fixup in f64 (Isidoro & Mitchell 2005 §3, CubeMapGen's `FixupCubeEdges`).
//! Mirrors shaders/fixup.wgsl step by step: first every border texel's new value from the
//! original level (corners: mean of three; edge texels 1..N−2: mean of the pair), then every
//! texel of every face from those values, so that no texel is read after it was written.

use crate::cube::{self, FaceSide, FACES};
use crate::cubemap::CubeLevel;
use crate::plan::{Fixup, FixupMode};

/// Band weight of the texel `k` texels inward (1 ≤ k < d) from the edge, for a band of `d`
/// texels: f = (d − k)/d, linear f or Hermite 3f² − 2f³. Mirrored by `band_weight` in
/// shaders/fixup.wgsl.
pub fn band_weight(mode: FixupMode, k: u32, d: u32) -> f64 {
    let f = (d - k) as f64 / d as f64;
    match mode {
        FixupMode::PullHermite | FixupMode::AverageHermite => f * f * (3.0 - 2.0 * f),
        _ => f,
    }
}

/// Texels inward from the edge that the change is blended into: d = min(width, N/2)
/// (CubeMapGen's `fixupDist`; texels 1..d−1 change, so width 1 touches only the border).
pub fn band_texels(fixup: &Fixup, face_size: u32) -> u32 {
    fixup.width_texels.min(face_size / 2)
}

/// Fixes the seams of one level in place; a no-op for modes that are not an edge pass.
pub fn apply(level: &mut CubeLevel, fixup: &Fixup) {
    if !fixup.mode.is_edge_pass() {
        return;
    }
    let n = level.face_size;
    if n == 1 {
        // One texel spans 90°: the only seamless 1×1 cube is a constant one.
        super::average_faces(level);
        return;
    }
    let old = level.texels.clone();
    let groups = cube::seam_groups(n);
    // (new value, change) of every border texel, indexed (face * 4 + side) * N + t.
    let border: Vec<([f64; 4], [f64; 4])> = groups
        .iter()
        .map(|g| {
            let mut mean = [0.0f64; 4];
            for &m in &g.members[..g.count] {
                for (c, v) in mean.iter_mut().enumerate() {
                    *v += old[m][c] as f64;
                }
            }
            let mean = mean.map(|v| v / g.count as f64);
            let change = std::array::from_fn(|c| mean[c] - old[g.texel][c] as f64);
            (mean, change)
        })
        .collect();
    let d = band_texels(fixup, n);
    let pull = matches!(fixup.mode, FixupMode::PullLinear | FixupMode::PullHermite);
    let last = n - 1;
    let nu = n as usize;
    for face in 0..FACES {
        let slot = |side: FaceSide, t: u32| (face * 4 + side.index()) * nu + t as usize;
        for y in 0..n {
            for x in 0..n {
                let i = level.index(face, x, y);
                let value = if y == 0 {
                    border[slot(FaceSide::Top, x)].0
                } else if y == last {
                    border[slot(FaceSide::Bottom, x)].0
                } else if x == 0 {
                    border[slot(FaceSide::Left, y)].0
                } else if x == last {
                    border[slot(FaceSide::Right, y)].0
                } else {
                    let mut v = old[i].map(|c| c as f64);
                    // An inner texel lies in at most two bands (one per axis, as d ≤ N/2); it
                    // follows each side's edge texel in FaceSide::ALL order.
                    for side in FaceSide::ALL {
                        let (t, k) = match side {
                            FaceSide::Top => (x, y),
                            FaceSide::Bottom => (x, last - y),
                            FaceSide::Left => (y, x),
                            FaceSide::Right => (y, last - x),
                        };
                        if k >= d {
                            continue;
                        }
                        let w = band_weight(fixup.mode, k, d);
                        let (edge_value, change) = border[slot(side, t)];
                        for c in 0..4 {
                            v[c] = if pull {
                                // Shift by the edge texel's change, fading inward.
                                v[c] + w * change[c]
                            } else {
                                // Blend toward the edge average.
                                v[c] + w * (edge_value[c] - v[c])
                            };
                        }
                    }
                    // A pull can undershoot next to a bright edge; radiance below zero would
                    // poison every level filtered from this one (DESIGN.md §4).
                    if pull {
                        v = v.map(|c| c.max(0.0));
                    }
                    v
                };
                level.texels[i] = value.map(|c| c as f32);
            }
        }
    }
}
