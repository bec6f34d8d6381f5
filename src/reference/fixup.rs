//! The edge seam fixup in f64 (Isidoro & Mitchell 2005 §3, CubeMapGen's `FixupCubeEdges`).
//! Mirrors shaders/fixup.wgsl step by step: first every border texel's new value from the
//! original level (corners: mean of three; edge texels 1..N−2: mean of the pair), then every
//! texel of every face from those values, so that no texel is read after it was written.

use crate::geometry::band::{band_texels, band_weight};
use crate::geometry::cube::FACES;
use crate::geometry::cubemap::{average_faces, CubeLevel};
use crate::geometry::edges::{self, FaceSide};
use crate::plan::{Fixup, FixupMode};

/// Fixes the seams of one level in place; a no-op for modes that are not an edge pass.
pub fn apply(level: &mut CubeLevel, fixup: &Fixup) {
    if !fixup.mode.is_edge_pass() {
        return;
    }
    let n = level.face_size;
    if n == 1 {
        // One texel spans 90°: the only seamless 1×1 cube is a constant one.
        average_faces(level);
        return;
    }
    let old = level.texels.clone();
    let groups = edges::seam_groups(n);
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
    let d = band_texels(fixup.width_texels, n);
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
                        let w = band_weight(fixup.mode.is_hermite(), k, d);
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
