//! Conservative per-face regions of a cone, in f64. Mirrors the region half of
//! shaders/gather.wgsl function for function.
//!
//! On one face, in its local frame (t along the face's right axis, w along down, n along the
//! normal), a texel centre is the point p = (a, b, 1) and the cone with unit axis c and half-angle
//! θ < 90° holds it when c·p ≥ cos θ·|p|. Along any line of the face plane that set is one
//! interval (the cone is convex), found by a quadratic; the rows a face needs are bounded by
//! the cone's crossings of the face's four edges and by the conic's horizontal tangents. Every
//! inside texel is then visited exactly once, and the visited set is the inside set up to a
//! sliver of margin.

use glam::DVec3;

/// The cone as the region logic sees it: slightly inflated so that f32 rounding in the shader
/// can never push an inside texel out of its region.
#[derive(Clone, Copy, Debug)]
pub struct RegionCone {
    /// sin² of the inflated half-angle.
    pub sin2: f64,
    /// cos of the inflated half-angle.
    pub cos: f64,
    /// The inflated cone reaches 90° or beyond: not convex, walk whole faces.
    pub whole_faces: bool,
}

/// Safety margins, shared with the shader (see `GatherParams` in src/gpu/gather.rs).
/// The inflation is a thousandth of a face-centre texel's angle; the index margin a hundredth
/// of a texel. Both only ever add texels to a region, never remove one.
pub fn region_cone(half_angle_rad: f64, source_size: u32) -> RegionCone {
    let inflated = half_angle_rad + 2e-3 / source_size as f64;
    RegionCone {
        sin2: inflated.sin().powi(2),
        cos: inflated.cos(),
        whole_faces: inflated >= std::f64::consts::FRAC_PI_2 - 1e-9,
    }
}

/// Texels by which a span's first and last texel indices are widened before rounding, so that
/// a centre on the span's end is never lost to rounding. Keep in sync with shaders/gather.wgsl.
pub const INDEX_MARGIN: f64 = 0.01;
const TINY: f64 = 1e-6;
/// Stands for ±∞ at an open end of a span (the face plane ends at ±1).
const UNBOUNDED: f64 = 4.0;

/// Interval of t along the line p(t) = t·e_t + w·e_w + e_n that lies in the real nappe of the
/// cone whose local axis is (ct, cw, cn). Returns (lo, hi); empty when lo > hi. Unbounded ends
/// are ±UNBOUNDED (the caller clips to the face).
pub fn line_span(ct: f64, cw: f64, cn: f64, w: f64, cone: &RegionCone) -> (f64, f64) {
    let m = cw * w + cn;
    let q = 1.0 + w * w;
    // Discriminant / cos²θ, written without the cancellation of (c·p)² − cos²θ·|p|².
    let e = cw - cn * w;
    let disc = cone.sin2 * q - e * e;
    if disc < 0.0 {
        return (1.0, -1.0);
    }
    // Leading coefficient ct² − cos²θ, as sin²θ − cw² − cn² (accurate for any axis).
    let a = cone.sin2 - (cw * cw + cn * cn);
    if a.abs() <= TINY {
        // The line runs parallel to a generator: one end unbounded. Walk the whole line.
        return (-UNBOUNDED, UNBOUNDED);
    }
    let b = ct * m;
    let root = cone.cos * disc.sqrt();
    let r1 = (-b + root) / a;
    let r2 = (-b - root) / a;
    let (lo, hi) = (r1.min(r2), r1.max(r2));
    if a < 0.0 {
        // Bounded chord of one nappe: keep it if that nappe is the real one.
        let mid = -b / a;
        if ct * mid + m > 0.0 {
            (lo, hi)
        } else {
            (1.0, -1.0)
        }
    } else if ct > 0.0 {
        // The line's +t end points into the cone.
        (hi, UNBOUNDED)
    } else {
        (-UNBOUNDED, lo)
    }
}

/// cos and sin of the widest angle between a face's normal and a direction on the face,
/// arccos(1/√3) (towards a cube corner).
const CORNER_COS: f64 = 0.577_350_269_189_625_8;
const CORNER_SIN: f64 = 0.816_496_580_927_726;
/// Slack of [`may_reach_face`]'s test, far above f32 rounding of its terms (about 1e-7).
const REACH_MARGIN: f64 = 1e-4;

/// Whether the cone with local axis c (normal component `c.z`) may reach the face: `false`
/// only where it cannot. Every direction on a face lies within arccos(1/√3) of its normal, so
/// a cone whose axis is farther than θ + arccos(1/√3) from the normal misses the face. One
/// comparison, against [`face_rows`]' four edge crossings: a narrow cone's walk skips the
/// faces it does not touch (up to five of six) at once.
pub fn may_reach_face(c: DVec3, cone: &RegionCone) -> bool {
    // θ + arccos(1/√3) < 145° for θ < 90°, where cos still falls as the angle grows.
    let reach_cos = cone.cos * CORNER_COS - cone.sin2.sqrt() * CORNER_SIN;
    cone.whole_faces || c.z >= reach_cos - REACH_MARGIN
}

/// Range of face-plane row coordinates b in [−1, 1] that the cone reaches on one face, for the
/// local axis c = (cx, cy, cz) (right, down, normal components). Empty when lo > hi.
pub fn face_rows(c: DVec3, cone: &RegionCone) -> (f64, f64) {
    let DVec3 {
        x: cx,
        y: cy,
        z: cz,
    } = c;
    let (mut lo, mut hi) = (UNBOUNDED, -UNBOUNDED);
    let mut include = |v0: f64, v1: f64| {
        lo = lo.min(v0);
        hi = hi.max(v1);
    };
    // Crossings of the left and right edges (a = ±1), lines along b.
    for edge in [-1.0, 1.0] {
        let (s0, s1) = line_span(cy, cx, cz, edge, cone);
        let (s0, s1) = (s0.max(-1.0), s1.min(1.0));
        if s0 <= s1 {
            include(s0, s1);
        }
    }
    // Crossings of the top and bottom edges (b = ±1), lines along a.
    for edge in [-1.0, 1.0] {
        let (s0, s1) = line_span(cx, cy, cz, edge, cone);
        if s0.max(-1.0) <= s1.min(1.0) {
            include(edge, edge);
        }
    }
    // Interior extremes: rows where the row line touches the conic (its discriminant is zero),
    // (sin²θ − cz²)·b² + 2·cy·cz·b + (sin²θ − cy²) = 0.
    let qa = cone.sin2 - cz * cz;
    let qb = cy * cz;
    let qdisc = cone.sin2 * (cy * cy + cz * cz - cone.sin2);
    let row_a = cone.sin2 - (cy * cy + cz * cz);
    if qdisc >= 0.0 {
        if qa.abs() <= TINY || row_a.abs() <= TINY {
            // Parabola, or tangent rows parallel to a generator: give up on tightness.
            include(-1.0, 1.0);
        } else {
            let root = qdisc.sqrt();
            for v in [(-qb + root) / qa, (-qb - root) / qa] {
                if v.abs() > 1.0 {
                    continue;
                }
                // The touching point of that row, and whether it is on the real nappe.
                let u = -(cx * (cy * v + cz)) / row_a;
                if u.abs() <= 1.0 && cx * u + cy * v + cz > 0.0 {
                    include(v, v);
                }
            }
        }
    }
    (lo, hi)
}

/// Texel index range [first, last] of centres whose coordinate lies in [lo, hi] on an N-texel
/// axis, widened by the index margin; empty when first > last.
pub fn texel_range(lo: f64, hi: f64, n: u32) -> (i64, i64) {
    let half_n = 0.5 * n as f64;
    let lo = lo.clamp(-2.0, 2.0);
    let hi = hi.clamp(-2.0, 2.0);
    let first = ((lo + 1.0) * half_n - 0.5 - INDEX_MARGIN).ceil().max(0.0) as i64;
    let last = ((hi + 1.0) * half_n - 0.5 + INDEX_MARGIN)
        .floor()
        .min(n as f64 - 1.0) as i64;
    (first, last)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube;

    /// No face that holds a texel centre inside the cone, or that `face_rows` would walk, is
    /// ever skipped: axes all over the sphere, from a hundredth of a degree to 89.9°.
    #[test]
    fn may_reach_face_never_skips_a_face_the_cone_reaches() {
        let n = 24;
        let mut skipped = 0;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..3000 {
            let axis = cube::unit(DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5));
            let theta = (1e-4f64).max(next().powi(2) * 1.569);
            let cone = region_cone(theta, n);
            for (face, basis) in cube::FACE_BASIS.iter().enumerate() {
                let local = DVec3::new(
                    axis.dot(basis.right),
                    axis.dot(basis.down),
                    axis.dot(basis.forward),
                );
                let reaches = may_reach_face(local, &cone);
                skipped += !reaches as u32;
                let (v0, v1) = face_rows(local, &cone);
                assert!(
                    reaches || v0 > v1,
                    "axis {axis}, θ {theta}, face {face}: rows {v0}..{v1}"
                );
                let inside = (0..n * n).any(|k| {
                    let d = cube::texel_direction(face, k % n, k / n, n);
                    d.dot(axis) >= theta.cos()
                });
                assert!(
                    reaches || !inside,
                    "axis {axis}, θ {theta}, face {face} holds a texel"
                );
            }
        }
        // And it does skip: most faces of narrow cones.
        assert!(skipped > 3000 * 2, "{skipped} faces skipped");
    }
}
