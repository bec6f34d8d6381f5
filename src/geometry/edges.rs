//! Cube edges and corners, derived from `FACE_BASIS` (not a hand table): two face sides are the
//! same cube edge when their end points coincide on the cube, and the walking order follows
//! from which end meets which. tests/fixup.rs checks the result against `direction_to_face`.

use glam::DVec3;

use super::cube::{face_point, FACES};

/// One of a face's four borders: Top is row y = 0, Bottom y = N−1, Left column x = 0,
/// Right x = N−1. Positions along a side run with increasing x (Top, Bottom) or y (Left, Right).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaceSide {
    /// Row y = 0.
    Top,
    /// Row y = N−1.
    Bottom,
    /// Column x = 0.
    Left,
    /// Column x = N−1.
    Right,
}

impl FaceSide {
    /// Storage order; also the order in which the fixup blends a band texel near a corner
    /// (it lies in two bands).
    pub const ALL: [FaceSide; 4] = [
        FaceSide::Top,
        FaceSide::Bottom,
        FaceSide::Left,
        FaceSide::Right,
    ];

    /// Index in [`FaceSide::ALL`]. Keep in sync with shaders/fixup.wgsl.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Texel (x, y) at position `t` along this side, `k` texels inward, on an N×N face.
    pub fn texel(self, t: u32, k: u32, face_size: u32) -> (u32, u32) {
        let last = face_size - 1;
        match self {
            FaceSide::Top => (t, k),
            FaceSide::Bottom => (t, last - k),
            FaceSide::Left => (k, t),
            FaceSide::Right => (last - k, t),
        }
    }

    /// Face-plane coordinates (a, b) of the side's two ends, at position 0 and at position N−1.
    fn ends(self) -> [(f64, f64); 2] {
        match self {
            FaceSide::Top => [(-1.0, -1.0), (1.0, -1.0)],
            FaceSide::Bottom => [(-1.0, 1.0), (1.0, 1.0)],
            FaceSide::Left => [(-1.0, -1.0), (-1.0, 1.0)],
            FaceSide::Right => [(1.0, -1.0), (1.0, 1.0)],
        }
    }
}

/// A side of one face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FaceEdge {
    /// The face, 0..6 in storage order.
    pub face: usize,
    /// Which of its borders.
    pub side: FaceSide,
}

impl FaceEdge {
    /// The side's two end points on the cube (exact: the basis holds only 0 and ±1).
    fn ends(self) -> [DVec3; 2] {
        self.side.ends().map(|(a, b)| face_point(self.face, a, b))
    }
}

/// One of the 12 cube edges: the two face sides that meet there, and whether position t on the
/// first side faces position N−1−t on the second (`reversed`) or position t.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CubeEdge {
    /// The two face sides that meet at this edge.
    pub sides: [FaceEdge; 2],
    /// Whether position t on `sides[0]` faces position N−1−t on `sides[1]` (else position t).
    pub reversed: bool,
}

impl CubeEdge {
    /// Texel indices `(face * N + y) * N + x` of the two texels facing each other at position
    /// `t` of the first side, each `k` texels inward on its own face.
    pub fn texel_pair(&self, t: u32, k: u32, face_size: u32) -> [usize; 2] {
        let t1 = if self.reversed { face_size - 1 - t } else { t };
        [
            side_texel_index(self.sides[0], t, k, face_size),
            side_texel_index(self.sides[1], t1, k, face_size),
        ]
    }
}

/// Index `(face * N + y) * N + x` of the texel at position `t`, `k` inward, of a face side.
pub fn side_texel_index(side: FaceEdge, t: u32, k: u32, face_size: u32) -> usize {
    let (x, y) = side.side.texel(t, k, face_size);
    let n = face_size as usize;
    (side.face * n + y as usize) * n + x as usize
}

/// The 12 cube edges, derived from the face basis: ordered by the first face side (face, then
/// [`FaceSide::ALL`]) that has not yet been paired.
pub fn cube_edges() -> Vec<CubeEdge> {
    let all: Vec<FaceEdge> = (0..FACES)
        .flat_map(|face| FaceSide::ALL.map(|side| FaceEdge { face, side }))
        .collect();
    let mut edges: Vec<CubeEdge> = Vec::with_capacity(12);
    for &first in &all {
        if edges.iter().any(|e| e.sides.contains(&first)) {
            continue;
        }
        let [p0, p1] = first.ends();
        // Exactly one other side shares both end points (tests/fixup.rs checks this and that
        // the pairing agrees with direction_to_face).
        let (second, reversed) = all
            .iter()
            .filter(|s| **s != first)
            .find_map(|&s| match s.ends() {
                [q0, q1] if q0 == p0 && q1 == p1 => Some((s, false)),
                [q0, q1] if q0 == p1 && q1 == p0 => Some((s, true)),
                _ => None,
            })
            .expect("every face side meets another one: FACE_BASIS is a cube");
        edges.push(CubeEdge {
            sides: [first, second],
            reversed,
        });
    }
    edges
}

/// A corner texel of a face: x = N−1 if `right` else 0, y = N−1 if `down` else 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CornerTexel {
    /// The face, 0..6 in storage order.
    pub face: usize,
    /// The last column (x = N−1) rather than the first.
    pub right: bool,
    /// The last row (y = N−1) rather than the first.
    pub down: bool,
}

impl CornerTexel {
    /// The texel's index `(face * N + y) * N + x` in an N×N level.
    pub fn index(&self, face_size: u32) -> usize {
        let n = face_size as usize;
        let x = if self.right { n - 1 } else { 0 };
        let y = if self.down { n - 1 } else { 0 };
        (self.face * n + y) * n + x
    }

    fn point(&self) -> DVec3 {
        let s = |b: bool| if b { 1.0 } else { -1.0 };
        face_point(self.face, s(self.right), s(self.down))
    }
}

/// The 8 cube corners, each as the three face corner texels that meet there (ascending face),
/// derived from the face basis by grouping face corners that are the same point of the cube.
pub fn cube_corners() -> Vec<[CornerTexel; 3]> {
    let mut groups: Vec<(DVec3, Vec<CornerTexel>)> = Vec::with_capacity(8);
    for face in 0..FACES {
        for (right, down) in [(false, false), (true, false), (false, true), (true, true)] {
            let c = CornerTexel { face, right, down };
            match groups.iter_mut().find(|(p, _)| *p == c.point()) {
                Some((_, members)) => members.push(c),
                None => groups.push((c.point(), vec![c])),
            }
        }
    }
    groups
        .into_iter()
        .map(|(_, m)| [m[0], m[1], m[2]])
        .collect()
}

/// A border texel of an N×N cube (N ≥ 2) and the texels that meet it across the cube's edges:
/// the one facing it across its edge, and at a face corner both others. `members` holds them
/// all, the texel itself included, as ascending texel indices (`count` of them, 2 or 3), so
/// that every member of a group sums them in the same order and gets the same average.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeamGroup {
    /// The border texel's index `(face * N + y) * N + x`.
    pub texel: usize,
    /// The group's texel indices, ascending; only the first `count` are used.
    pub members: [usize; 3],
    /// How many of `members` there are: 2 along an edge, 3 at a cube corner.
    pub count: usize,
}

/// The seam group of every face side position, indexed `(face * 4 + side) * N + t`
/// ([`FaceSide::index`]); a face corner appears under both of its sides. Needs N ≥ 2.
pub fn seam_groups(face_size: u32) -> Vec<SeamGroup> {
    let n = face_size;
    assert!(n >= 2, "a 1×1 cube has no edges, only six texels");
    let nu = n as usize;
    let mut groups = vec![
        SeamGroup {
            texel: 0,
            members: [0; 3],
            count: 0
        };
        FACES * 4 * nu
    ];
    let slot = |s: FaceEdge, t: u32| (s.face * 4 + s.side.index()) * nu + t as usize;
    for edge in cube_edges() {
        for t in 0..n {
            let [i0, i1] = edge.texel_pair(t, 0, n);
            let t1 = if edge.reversed { n - 1 - t } else { t };
            let pair = [i0.min(i1), i0.max(i1), 0];
            groups[slot(edge.sides[0], t)] = SeamGroup {
                texel: i0,
                members: pair,
                count: 2,
            };
            groups[slot(edge.sides[1], t1)] = SeamGroup {
                texel: i1,
                members: pair,
                count: 2,
            };
        }
    }
    // Face corners: the three texels of the cube corner, whichever side they are reached from.
    let corners = cube_corners();
    for g in groups.iter_mut() {
        if let Some(corner) = corners
            .iter()
            .find(|c| c.iter().any(|t| t.index(n) == g.texel))
        {
            let mut m = corner.map(|t| t.index(n));
            m.sort_unstable();
            g.members = m;
            g.count = 3;
        }
    }
    groups
}
