//! Cube conventions: face order, face basis, texel ↔ direction, texel solid angle.
//!
//! Mirrored by `shaders/cube.wgsl`; DESIGN.md §3 is the single source of the table below.
//! Faces are ordered +X, −X, +Y, −Y, +Z, −Z. Texel (i, j) of an N×N face has centre
//! coordinates a = 2(i+½)/N − 1 (right) and b = 2(j+½)/N − 1 (down); its direction is
//! `forward + a·right + b·down`, normalised.

/// Number of cube faces.
pub const FACES: usize = 6;

/// Face names in storage order.
pub const FACE_NAMES: [&str; FACES] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

/// Orthonormal basis of one face: the texel grid's right (a) and down (b) axes and the face normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBasis {
    pub right: [f64; 3],
    pub down: [f64; 3],
    pub forward: [f64; 3],
}

/// The face basis table (Vulkan face selection inverted; checked on lavapipe by sampling a cube).
/// Keep in sync with `FACE_BASIS` in shaders/cube.wgsl.
pub const FACE_BASIS: [FaceBasis; FACES] = [
    // +X: ( 1, −b, −a)
    FaceBasis {
        right: [0.0, 0.0, -1.0],
        down: [0.0, -1.0, 0.0],
        forward: [1.0, 0.0, 0.0],
    },
    // −X: (−1, −b,  a)
    FaceBasis {
        right: [0.0, 0.0, 1.0],
        down: [0.0, -1.0, 0.0],
        forward: [-1.0, 0.0, 0.0],
    },
    // +Y: ( a,  1,  b)
    FaceBasis {
        right: [1.0, 0.0, 0.0],
        down: [0.0, 0.0, 1.0],
        forward: [0.0, 1.0, 0.0],
    },
    // −Y: ( a, −1, −b)
    FaceBasis {
        right: [1.0, 0.0, 0.0],
        down: [0.0, 0.0, -1.0],
        forward: [0.0, -1.0, 0.0],
    },
    // +Z: ( a, −b,  1)
    FaceBasis {
        right: [1.0, 0.0, 0.0],
        down: [0.0, -1.0, 0.0],
        forward: [0.0, 0.0, 1.0],
    },
    // −Z: (−a, −b, −1)
    FaceBasis {
        right: [-1.0, 0.0, 0.0],
        down: [0.0, -1.0, 0.0],
        forward: [0.0, 0.0, -1.0],
    },
];

/// Face-plane coordinate of texel centre `i` on an N-texel axis: 2(i+½)/N − 1.
#[inline]
pub fn texel_center(i: u32, face_size: u32) -> f64 {
    2.0 * (i as f64 + 0.5) / face_size as f64 - 1.0
}

/// Unnormalised direction of face-plane point (a, b) on `face`.
#[inline]
pub fn face_point(face: usize, a: f64, b: f64) -> [f64; 3] {
    let f = &FACE_BASIS[face];
    [
        f.forward[0] + a * f.right[0] + b * f.down[0],
        f.forward[1] + a * f.right[1] + b * f.down[1],
        f.forward[2] + a * f.right[2] + b * f.down[2],
    ]
}

/// Unit direction through the centre of texel (x, y) of `face` on an N×N face.
pub fn texel_direction(face: usize, x: u32, y: u32, face_size: u32) -> [f64; 3] {
    normalize(face_point(
        face,
        texel_center(x, face_size),
        texel_center(y, face_size),
    ))
}

/// The direction an output texel is filtered for, after the seam remapping `mode` (0 none,
/// 1 stretch, 2 warp; `FixupMode::direction_mode`). Mirrored by `output_direction` in
/// shaders/cube.wgsl.
pub fn output_direction(face: usize, x: u32, y: u32, face_size: u32, mode: u32) -> [f64; 3] {
    normalize(face_point(
        face,
        remapped_coordinate(x, face_size, mode),
        remapped_coordinate(y, face_size, mode),
    ))
}

/// Direction remapping id of stretch in [`output_direction`] (`FixupMode::direction_mode`).
pub const DIRECTION_STRETCH: u32 = 1;
/// Direction remapping id of warp in [`output_direction`].
pub const DIRECTION_WARP: u32 = 2;

/// Face-plane coordinate an output texel is filtered for along one axis, after the seam
/// remapping `mode` (0 none, 1 stretch, 2 warp). Mirrored by `remapped_coordinate` in
/// shaders/cube.wgsl.
///
/// - stretch (NVTT, ModifiedCubeMapGen): s = 2i/(N−1) − 1, so the first and last texel centres
///   sit on the face's edges and the two texels facing each other across a cube edge are
///   filtered for the same direction;
/// - warp: s' = a·s³ + s on the standard centre s, with a = N²/(N−1)³ so that the edge texel
///   centre (s = ±(N−1)/N) lands on the edge (s' = ±1) while the middle of the face barely moves.
///
/// A 1×1 face has a single texel at the centre under every mode.
pub fn remapped_coordinate(i: u32, face_size: u32, mode: u32) -> f64 {
    let n = face_size as f64;
    match mode {
        DIRECTION_STRETCH if face_size > 1 => 2.0 * i as f64 / (n - 1.0) - 1.0,
        DIRECTION_WARP if face_size > 1 => {
            let s = texel_center(i, face_size);
            let m = n - 1.0;
            let a = n * n / (m * m * m);
            a * s * s * s + s
        }
        DIRECTION_STRETCH | DIRECTION_WARP => 0.0,
        _ => texel_center(i, face_size),
    }
}

/// The face a direction falls on, and its face-plane coordinates (a, b) in [−1, 1].
/// Ties go to the first of X, Y, Z (the same rule as the texel table's corners never reach).
pub fn direction_to_face(d: [f64; 3]) -> (usize, f64, f64) {
    let [x, y, z] = d;
    let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
    let face = if ax >= ay && ax >= az {
        if x >= 0.0 {
            0
        } else {
            1
        }
    } else if ay >= az {
        if y >= 0.0 {
            2
        } else {
            3
        }
    } else if z >= 0.0 {
        4
    } else {
        5
    };
    let f = &FACE_BASIS[face];
    let major = dot(d, f.forward);
    (face, dot(d, f.right) / major, dot(d, f.down) / major)
}

/// Solid angle of the face-plane rectangle [0, x] × [0, y] (signed), the area-element integral
/// A(x, y) = atan2(xy, √(x² + y² + 1)). CubeMapGen's `AreaElement`.
#[inline]
fn area_element(x: f64, y: f64) -> f64 {
    (x * y).atan2((x * x + y * y + 1.0).sqrt())
}

/// Exact solid angle subtended by texel (x, y) of an N×N face (CubeMapGen's `TexelCoordSolidAngle`).
/// In f64 on purpose: in f32 the four-term difference cancels (11 % off at 1024², 160 % at 4096²).
pub fn texel_solid_angle(x: u32, y: u32, face_size: u32) -> f64 {
    let n = face_size as f64;
    let x0 = 2.0 * x as f64 / n - 1.0;
    let y0 = 2.0 * y as f64 / n - 1.0;
    let x1 = 2.0 * (x + 1) as f64 / n - 1.0;
    let y1 = 2.0 * (y + 1) as f64 / n - 1.0;
    area_element(x0, y0) - area_element(x0, y1) - area_element(x1, y0) + area_element(x1, y1)
}

/// One entry of the normalizer / solid-angle table: unit direction of the texel centre and the
/// texel's solid angle (CubeMapGen's normalizer cube).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelInfo {
    pub direction: [f64; 3],
    pub solid_angle: f64,
}

/// The normalizer / solid-angle table of an N×N cube, indexed `(face * N + y) * N + x`.
/// Built once per source size.
pub fn texel_table(face_size: u32) -> Vec<TexelInfo> {
    let n = face_size;
    let mut table = Vec::with_capacity(FACES * (n * n) as usize);
    // Solid angle depends only on (x, y), not the face: compute one face and reuse it.
    let omega: Vec<f64> = (0..n * n)
        .map(|k| texel_solid_angle(k % n, k / n, n))
        .collect();
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                table.push(TexelInfo {
                    direction: texel_direction(face, x, y, n),
                    solid_angle: omega[(y * n + x) as usize],
                });
            }
        }
    }
    table
}

#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub fn normalize(v: [f64; 3]) -> [f64; 3] {
    let len = dot(v, v).sqrt();
    [v[0] / len, v[1] / len, v[2] / len]
}

/// Squared chord length |a − b|² between two unit vectors: the angle-accurate inside test
/// (1 − dot loses everything below ~0.014° in f32).
#[inline]
pub fn chord2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    dot(d, d)
}

/// Angle between unit vectors from their chord: θ = 2·asin(|a − b| / 2).
#[inline]
pub fn chord2_to_angle(c2: f64) -> f64 {
    2.0 * (0.5 * c2.sqrt()).min(1.0).asin()
}

/// Squared chord of a half-angle: 4·sin²(θ/2).
#[inline]
pub fn angle_to_chord2(theta: f64) -> f64 {
    let s = (0.5 * theta).sin();
    4.0 * s * s
}

// ---------------------------------------------------------------------------------------------
// Cube edges and corners, derived from FACE_BASIS (not a hand table): two face sides are the
// same cube edge when their end points coincide on the cube, and the walking order follows
// from which end meets which. tests/fixup.rs checks the result against `direction_to_face`.

/// One of a face's four borders: Top is row y = 0, Bottom y = N−1, Left column x = 0,
/// Right x = N−1. Positions along a side run with increasing x (Top, Bottom) or y (Left, Right).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaceSide {
    Top,
    Bottom,
    Left,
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
    pub face: usize,
    pub side: FaceSide,
}

impl FaceEdge {
    /// The side's two end points on the cube (exact: the basis holds only 0 and ±1).
    fn ends(self) -> [[f64; 3]; 2] {
        self.side.ends().map(|(a, b)| face_point(self.face, a, b))
    }
}

/// One of the 12 cube edges: the two face sides that meet there, and whether position t on the
/// first side faces position N−1−t on the second (`reversed`) or position t.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CubeEdge {
    pub sides: [FaceEdge; 2],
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
    pub face: usize,
    pub right: bool,
    pub down: bool,
}

impl CornerTexel {
    pub fn index(&self, face_size: u32) -> usize {
        let n = face_size as usize;
        let x = if self.right { n - 1 } else { 0 };
        let y = if self.down { n - 1 } else { 0 };
        (self.face * n + y) * n + x
    }

    fn point(&self) -> [f64; 3] {
        let s = |b: bool| if b { 1.0 } else { -1.0 };
        face_point(self.face, s(self.right), s(self.down))
    }
}

/// The 8 cube corners, each as the three face corner texels that meet there (ascending face),
/// derived from the face basis by grouping face corners that are the same point of the cube.
pub fn cube_corners() -> Vec<[CornerTexel; 3]> {
    let mut groups: Vec<([f64; 3], Vec<CornerTexel>)> = Vec::with_capacity(8);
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
    pub texel: usize,
    pub members: [usize; 3],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solid_angles_sum_to_4pi() {
        for n in [1u32, 2, 3, 5, 7, 16, 255, 256, 1024] {
            let face: f64 = (0..n * n).map(|k| texel_solid_angle(k % n, k / n, n)).sum();
            let total = 6.0 * face;
            assert!(
                (total - 4.0 * std::f64::consts::PI).abs() < 1e-9,
                "n={n}: {total}"
            );
        }
    }

    #[test]
    fn basis_is_right_handed_orthonormal_and_matches_table() {
        for (face, f) in FACE_BASIS.iter().enumerate() {
            assert_eq!(dot(f.right, f.down), 0.0);
            assert_eq!(dot(f.right, f.forward), 0.0);
            assert_eq!(dot(f.down, f.forward), 0.0);
            // Each face's texel centres must select that face (the Vulkan face-selection rule).
            for (x, y) in [(0, 0), (3, 0), (0, 3), (3, 3), (1, 2)] {
                let d = texel_direction(face, x, y, 4);
                let (f2, a, b) = direction_to_face(d);
                assert_eq!(f2, face);
                assert!((a - texel_center(x, 4)).abs() < 1e-12);
                assert!((b - texel_center(y, 4)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn chord_angle_round_trip_at_tiny_angles() {
        for theta in [1e-7, 1e-4, 0.01, 0.5, 1.5, 3.0] {
            let back = chord2_to_angle(angle_to_chord2(theta));
            assert!(
                (back - theta).abs() <= 1e-12 * theta.max(1.0),
                "{theta} -> {back}"
            );
        }
    }
}
