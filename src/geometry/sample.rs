//! Bilinear sampling of a cube level in a direction, as a per-face sampler (each face its own
//! clamp-to-edge 2D texture) or a seamless cube sampler (bilinear across face edges; past a face
//! corner the mean of the three corner texels, as ARB_seamless_cube_map says) sees it. Used by
//! the lat-long writer, the previews and the spheres demo.

use glam::DVec3;

use super::cube;
use super::cubemap::CubeLevel;
use super::edges::{self, CubeEdge, FaceSide};

/// How a level is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampler {
    /// Each face a separate clamp-to-edge bilinear 2D texture: seams show.
    PerFace,
    /// Bilinear across face edges (Vulkan, D3D10+, GL with seamless cube maps).
    Seamless,
}

/// Bilinear sample of `level` in direction `d` (need not be unit length).
pub fn sample(level: &CubeLevel, d: impl Into<DVec3>, sampler: Sampler) -> [f64; 3] {
    let n = level.face_size as i64;
    let (face, a, b) = cube::direction_to_face(d);
    // Continuous texel coordinates: texel i's centre at i.
    let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
    let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
    let (i0, j0) = (u.floor() as i64, v.floor() as i64);
    let (fu, fv) = (u - i0 as f64, v - j0 as f64);
    let mut out = [0.0f64; 3];
    for (di, dj, w) in [
        (0, 0, (1.0 - fu) * (1.0 - fv)),
        (1, 0, fu * (1.0 - fv)),
        (0, 1, (1.0 - fu) * fv),
        (1, 1, fu * fv),
    ] {
        if w == 0.0 {
            continue;
        }
        let t = match sampler {
            Sampler::PerFace => {
                let i = (i0 + di).clamp(0, n - 1) as u32;
                let j = (j0 + dj).clamp(0, n - 1) as u32;
                rgb(level.get(face, i, j))
            }
            Sampler::Seamless => seamless_tap(level, face, i0 + di, j0 + dj),
        };
        for c in 0..3 {
            out[c] += w * t[c];
        }
    }
    out
}

fn rgb(t: [f32; 4]) -> [f64; 3] {
    [t[0] as f64, t[1] as f64, t[2] as f64]
}

/// Texel (i, j) of `face`, where i or j may be one step past the face: then the texel facing
/// the border one across the cube edge, and past a face corner the mean of the three corner
/// texels.
fn seamless_tap(level: &CubeLevel, face: usize, i: i64, j: i64) -> [f64; 3] {
    let n = level.face_size as i64;
    let (ci, cj) = (i.clamp(0, n - 1) as u32, j.clamp(0, n - 1) as u32);
    let across = |side: FaceSide, t: u32| -> [f64; 3] {
        let (edge, first) = edge_of(face, side);
        let pair = edge.texel_pair(
            if first {
                t
            } else if edge.reversed {
                level.face_size - 1 - t
            } else {
                t
            },
            0,
            level.face_size,
        );
        rgb(level.texels[pair[if first { 1 } else { 0 }]])
    };
    let horizontal = if i < 0 {
        Some(FaceSide::Left)
    } else if i >= n {
        Some(FaceSide::Right)
    } else {
        None
    };
    let vertical = if j < 0 {
        Some(FaceSide::Top)
    } else if j >= n {
        Some(FaceSide::Bottom)
    } else {
        None
    };
    match (horizontal, vertical) {
        (None, None) => rgb(level.get(face, ci, cj)),
        (Some(side), None) => across(side, cj),
        (None, Some(side)) => across(side, ci),
        (Some(h), Some(v)) => {
            let own = rgb(level.get(face, ci, cj));
            let a = across(h, cj);
            let b = across(v, ci);
            std::array::from_fn(|c| (own[c] + a[c] + b[c]) / 3.0)
        }
    }
}

/// The cube edge on `side` of `face`, and whether that side is the edge's first.
fn edge_of(face: usize, side: FaceSide) -> (CubeEdge, bool) {
    // Derived once: the lat-long writer and the upsampling ask for each texel near an edge.
    static EDGES: std::sync::OnceLock<Vec<CubeEdge>> = std::sync::OnceLock::new();
    let me = edges::FaceEdge { face, side };
    EDGES
        .get_or_init(edges::cube_edges)
        .iter()
        .find_map(|&e| {
            if e.sides[0] == me {
                Some((e, true))
            } else if e.sides[1] == me {
                Some((e, false))
            } else {
                None
            }
        })
        .expect("every face side is on a cube edge")
}
