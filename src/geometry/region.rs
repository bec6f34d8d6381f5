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
