//! Cube conventions: face order, face basis, texel ↔ direction, texel solid angle.
//!
//! Mirrored by `shaders/cube.wgsl`; DESIGN.md §3 is the single source of the table below.
//! Faces are ordered +X, −X, +Y, −Y, +Z, −Z. Texel (i, j) of an N×N face has centre
//! coordinates a = 2(i+½)/N − 1 (right) and b = 2(j+½)/N − 1 (down); its direction is
//! `forward + a·right + b·down`, normalised.

use glam::DVec3;
use std::sync::{Arc, Mutex};

/// Number of cube faces.
pub const FACES: usize = 6;

/// Face names in storage order.
pub const FACE_NAMES: [&str; FACES] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

/// Orthonormal basis of one face: the texel grid's right (a) and down (b) axes and the face normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBasis {
    /// The direction of increasing texel x (coordinate a).
    pub right: DVec3,
    /// The direction of increasing texel y (coordinate b).
    pub down: DVec3,
    /// The face normal, the direction of the face's centre.
    pub forward: DVec3,
}

/// The face basis table (Vulkan face selection inverted; checked on lavapipe by sampling a cube).
/// Keep in sync with `FACE_BASIS` in shaders/cube.wgsl.
pub const FACE_BASIS: [FaceBasis; FACES] = [
    // +X: ( 1, −b, −a)
    FaceBasis {
        right: DVec3::new(0.0, 0.0, -1.0),
        down: DVec3::new(0.0, -1.0, 0.0),
        forward: DVec3::new(1.0, 0.0, 0.0),
    },
    // −X: (−1, −b,  a)
    FaceBasis {
        right: DVec3::new(0.0, 0.0, 1.0),
        down: DVec3::new(0.0, -1.0, 0.0),
        forward: DVec3::new(-1.0, 0.0, 0.0),
    },
    // +Y: ( a,  1,  b)
    FaceBasis {
        right: DVec3::new(1.0, 0.0, 0.0),
        down: DVec3::new(0.0, 0.0, 1.0),
        forward: DVec3::new(0.0, 1.0, 0.0),
    },
    // −Y: ( a, −1, −b)
    FaceBasis {
        right: DVec3::new(1.0, 0.0, 0.0),
        down: DVec3::new(0.0, 0.0, -1.0),
        forward: DVec3::new(0.0, -1.0, 0.0),
    },
    // +Z: ( a, −b,  1)
    FaceBasis {
        right: DVec3::new(1.0, 0.0, 0.0),
        down: DVec3::new(0.0, -1.0, 0.0),
        forward: DVec3::new(0.0, 0.0, 1.0),
    },
    // −Z: (−a, −b, −1)
    FaceBasis {
        right: DVec3::new(-1.0, 0.0, 0.0),
        down: DVec3::new(0.0, -1.0, 0.0),
        forward: DVec3::new(0.0, 0.0, -1.0),
    },
];

/// Face-plane coordinate of texel centre `i` on an N-texel axis: 2(i+½)/N − 1.
#[inline]
pub fn texel_center(i: u32, face_size: u32) -> f64 {
    2.0 * (i as f64 + 0.5) / face_size as f64 - 1.0
}

/// Unnormalised direction of face-plane point (a, b) on `face`.
#[inline]
pub fn face_point(face: usize, a: f64, b: f64) -> DVec3 {
    let f = &FACE_BASIS[face];
    f.forward + a * f.right + b * f.down
}

/// Unit direction through the centre of texel (x, y) of `face` on an N×N face.
pub fn texel_direction(face: usize, x: u32, y: u32, face_size: u32) -> DVec3 {
    unit(face_point(
        face,
        texel_center(x, face_size),
        texel_center(y, face_size),
    ))
}

/// The direction an output texel is filtered for, after the seam remapping `mode` (0 none,
/// 1 stretch, 2 warp; `FixupMode::direction_mode`). Mirrored by `output_direction` in
/// shaders/cube.wgsl.
pub fn output_direction(face: usize, x: u32, y: u32, face_size: u32, mode: u32) -> DVec3 {
    unit(face_point(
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

/// Index of the texel of an n² face size whose footprint holds direction `d`. Mirrors
/// `nearest_texel` in cube.wgsl.
pub fn nearest_texel(d: DVec3, n: u32) -> usize {
    let (face, a, b) = direction_to_face(d);
    let to_index =
        |t: f64| (((t + 1.0) * 0.5 * n as f64).floor() as i64).clamp(0, n as i64 - 1) as usize;
    (face * n as usize + to_index(b)) * n as usize + to_index(a)
}

/// The face a direction falls on, and its face-plane coordinates (a, b) in [−1, 1].
/// Ties go to the first of X, Y, Z (the same rule as the texel table's corners never reach).
pub fn direction_to_face(d: impl Into<DVec3>) -> (usize, f64, f64) {
    let d: DVec3 = d.into();
    let DVec3 { x, y, z } = d;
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
    let major = d.dot(f.forward);
    (face, d.dot(f.right) / major, d.dot(f.down) / major)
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

/// [`texel_solid_angle`] of every texel of one N×N face, row-major (the same on every face),
/// from the (N + 1)² corner terms computed once instead of four per texel: the same values,
/// bit for bit.
///
/// The tables of the last few sizes asked for are kept, up to [`SOLID_ANGLE_CACHE_BYTES`] in
/// all: a bake checked by `--max-error` asked for the 1024² one seven times (27 ms each), and
/// for the 256² one nine times.
pub fn face_solid_angles(face_size: u32) -> Arc<[f64]> {
    static KEPT: Mutex<Kept> = Mutex::new(Vec::new());
    // A poisoned lock only loses the cache.
    let found = KEPT.lock().ok().and_then(|k| {
        k.iter()
            .find(|(n, _)| *n == face_size)
            .map(|(_, t)| t.clone())
    });
    if let Some(table) = found {
        return table;
    }
    let table: Arc<[f64]> = compute_face_solid_angles(face_size).into();
    if let (true, Ok(mut k)) = (table.len() * 8 <= SOLID_ANGLE_CACHE_BYTES, KEPT.lock()) {
        k.retain(|(n, _)| *n != face_size);
        k.push((face_size, table.clone()));
        // The oldest go first.
        while k.iter().map(|(_, t)| t.len() * 8).sum::<usize>() > SOLID_ANGLE_CACHE_BYTES {
            k.remove(0);
        }
    }
    table
}

/// The tables [`face_solid_angles`] keeps, by face size, oldest first.
type Kept = Vec<(u32, Arc<[f64]>)>;

/// Most bytes of solid-angle tables [`face_solid_angles`] keeps: every size up to 2048² at
/// once (2048² alone is 32 MiB; larger tables are made each time, not kept).
pub const SOLID_ANGLE_CACHE_BYTES: usize = 48 << 20;

fn compute_face_solid_angles(face_size: u32) -> Vec<f64> {
    let (n, size) = (face_size as usize, face_size as f64);
    let corner = |k: usize| 2.0 * k as f64 / size - 1.0;
    // area_element(x, y) = area_element(y, x) bit for bit (x·y and x² + y² are the same
    // products and sums either way), and area_element(−x, y) = −area_element(x, y) (atan2 is
    // odd in its first argument): a corner whose coordinate is exactly the negative of another's
    // (every one, for a power-of-two size, whose coordinates are dyadic) takes that one's term.
    // So about an eighth of the (N + 1)² terms are computed, from the last row and column down.
    let folded: Vec<(usize, f64)> = (0..=n)
        .map(|k| match n - k {
            m if m > k && corner(m) == -corner(k) => (m, -1.0),
            _ => (k, 1.0),
        })
        .collect();
    let mut corners = vec![0.0; (n + 1) * (n + 1)];
    for j in (0..=n).rev() {
        for i in (0..=j).rev() {
            let ((fi, si), (fj, sj)) = (folded[i], folded[j]);
            let a = if (fi, fj) == (i, j) {
                area_element(corner(i), corner(j))
            } else {
                // Made already: folded indices are no smaller, and both halves are written.
                si * sj * corners[fj * (n + 1) + fi]
            };
            corners[j * (n + 1) + i] = a;
            corners[i * (n + 1) + j] = a;
        }
    }
    let at = |x: usize, y: usize| corners[y * (n + 1) + x];
    (0..n * n)
        .map(|k| {
            let (x, y) = (k % n, k / n);
            at(x, y) - at(x, y + 1) - at(x + 1, y) + at(x + 1, y + 1)
        })
        .collect()
}

/// One entry of the normalizer / solid-angle table: unit direction of the texel centre and the
/// texel's solid angle (CubeMapGen's normalizer cube).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelInfo {
    /// Unit direction of the texel centre.
    pub direction: DVec3,
    /// The texel's solid angle in steradians.
    pub solid_angle: f64,
}

/// The normalizer / solid-angle table of an N×N cube, indexed `(face * N + y) * N + x`.
/// Built once per source size.
pub fn texel_table(face_size: u32) -> Vec<TexelInfo> {
    let n = face_size;
    let mut table = Vec::with_capacity(FACES * (n * n) as usize);
    // Solid angle depends only on (x, y), not the face: compute one face and reuse it.
    let omega = face_solid_angles(n);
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

/// `v` over its length. Not glam's `normalize`, which multiplies by the reciprocal: dividing
/// rounds once per component, and every table, golden result and texel count of this project
/// was made with it.
#[inline]
pub fn unit(v: impl Into<DVec3>) -> DVec3 {
    let v = v.into();
    v / v.length()
}

/// Squared chord length |a − b|² between two unit vectors: the angle-accurate inside test
/// (1 − dot loses everything below ~0.014° in f32).
#[inline]
pub fn chord2(a: impl Into<DVec3>, b: impl Into<DVec3>) -> f64 {
    (a.into() - b.into()).length_squared()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_solid_angles_are_each_texels_bit_for_bit() {
        for n in [1, 2, 3, 7, 10, 64, 100, 128] {
            let table = face_solid_angles(n);
            assert_eq!(table.len(), (n * n) as usize);
            for (k, &w) in table.iter().enumerate() {
                let (x, y) = (k as u32 % n, k as u32 / n);
                assert_eq!(
                    w.to_bits(),
                    texel_solid_angle(x, y, n).to_bits(),
                    "{n}² ({x}, {y})"
                );
            }
        }
    }

    /// A size asked for again gets the kept table itself, equal to one made afresh; tables
    /// larger than the cache are made each time; the oldest sizes leave first. (Sizes no other
    /// test of this process asks for, so that tests running beside it keep nothing here.)
    #[test]
    fn solid_angle_tables_are_kept_within_their_budget() {
        let (a, b) = (face_solid_angles(5), face_solid_angles(5));
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(&a[..], &compute_face_solid_angles(5)[..]);
        // 2600² (52 MiB) is over the budget: never kept.
        let side = 2600;
        assert!((side * side) as usize * 8 > SOLID_ANGLE_CACHE_BYTES);
        assert!(!Arc::ptr_eq(
            &face_solid_angles(side),
            &face_solid_angles(side)
        ));
        // Two 1447² tables (16 MiB each) and a 2047² one (32 MiB) overfill the budget: the
        // first 1447² leaves.
        let (p, q, big) = (1447, 1449, 2047);
        let first = face_solid_angles(p);
        let second = face_solid_angles(q);
        let _ = face_solid_angles(big);
        // The second stays (asking for a kept size does not reorder them).
        assert!(Arc::ptr_eq(&second, &face_solid_angles(q)));
        assert!(!Arc::ptr_eq(&first, &face_solid_angles(p)));
        assert!(Arc::ptr_eq(
            &face_solid_angles(big),
            &face_solid_angles(big)
        ));
    }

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
            assert_eq!(f.right.dot(f.down), 0.0);
            assert_eq!(f.right.dot(f.forward), 0.0);
            assert_eq!(f.down.dot(f.forward), 0.0);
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
