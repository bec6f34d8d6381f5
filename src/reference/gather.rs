//! The angular-extent gather in f64. Mirrors the mathematics of shaders/gather.wgsl (regions,
//! inside test, fall-offs, the sub-texel fallback); the shader's schedules (2×2 blocks sharing
//! a walk, workgroups sharing one, chunks) only reorder that work, and tests hold them to
//! this result.
//!
//! Every output texel is the average of all source texels whose centre lies inside the cone of
//! half-angle θmax around the output texel's direction, weighted by the kernel's fall-off and
//! by the texel's solid angle. The cone's per-face regions (see `region`) keep the walk to the
//! texels that matter, each visited once.

use glam::DVec3;

use crate::geometry::cube::{self, TexelInfo, FACE_BASIS};
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::region::{self, RegionCone};
use crate::plan::{ggx_k, ggx_weight, moments_widening, Kernel, LevelPlan, Ramp};
use crate::report::TapCounts;

use super::weight::texel_weight;

/// Which source texels a gather visits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Walk {
    /// Per-face cone regions (the product).
    Regions,
    /// Every texel of every face (the brute-force check of the regions).
    AllTexels,
}

/// Per-level constants of the fall-off, derived once from the plan.
#[derive(Clone, Copy, Debug)]
pub struct Falloff {
    /// The fall-off shape.
    pub kernel: Kernel,
    /// θmax, the cone's half-angle in radians.
    pub half_angle_rad: f64,
    /// Inside test bound: 4·sin²(θmax/2).
    pub chord2_max: f64,
    /// Cosine power: the exponent n; GGX: α² (as in [`LevelPlan::cosine_power`]).
    pub cosine_power: f64,
    /// 1/(2σ²) of the angular Gaussian, σ = θmax/3.
    pub gauss_k: f64,
    /// GGX: a split lobe's share of the weight ([`LevelPlan::ramp`]).
    pub ramp: Option<Ramp>,
}

impl Falloff {
    /// The fall-off of `level`.
    pub fn new(level: &LevelPlan) -> Self {
        Falloff {
            kernel: level.kernel,
            half_angle_rad: level.half_angle_rad,
            chord2_max: level.chord2_max(),
            cosine_power: level.cosine_power,
            gauss_k: level.gaussian_k(),
            ramp: level.ramp,
        }
    }

    /// A moments tap's weight at squared chord `c2` from the axis, its lobe widened by `scale`
    /// = 1/(1 + m·v) ([`moments_widening`]): cosⁿ' with n' = scale·n, times scale to keep the
    /// integral; GGX blurred by the spread v to second order, w·(1 + 4kv·(2kc² − 1)/(1 + kc²)²)
    /// (w + v/2·Δw, which keeps the tail and the integral). Only for the kernels moments apply to.
    pub fn widened(&self, c2: f64, scale: f64) -> f64 {
        match self.kernel {
            Kernel::Ggx => {
                let kr2 = c2 * ggx_k(self.cosine_power);
                let q = 1.0 + kr2;
                let a = (1.0 - scale) / scale;
                (1.0 - 0.5 * c2).max(0.0) / (q * q)
                    * (1.0 + a * (2.0 * kr2 - 1.0) / (q * q)).max(0.0)
                    * self.share(c2)
            }
            _ => scale * (scale * self.cosine_power * (-0.5 * c2).ln_1p()).exp(),
        }
    }

    /// Kernel weight of a tap at squared chord `c2` from the axis (inside the cone).
    pub fn weight(&self, c2: f64) -> f64 {
        match self.kernel {
            Kernel::Disc => 1.0,
            Kernel::Cone => (1.0 - cube::chord2_to_angle(c2) / self.half_angle_rad).max(0.0),
            // cos θ = 1 − c²/2.
            Kernel::Cosine => (1.0 - 0.5 * c2).max(0.0),
            Kernel::Gaussian => {
                let theta = cube::chord2_to_angle(c2);
                (-theta * theta * self.gauss_k).exp()
            }
            // cosⁿθ = exp(n·ln(1 − c²/2)); ln_1p keeps small angles exact.
            Kernel::CosinePower => (self.cosine_power * (-0.5 * c2).ln_1p()).exp(),
            // α² travels in `cosine_power`.
            Kernel::Ggx => ggx_weight(self.cosine_power, c2) * self.share(c2),
        }
    }

    /// A split GGX lobe's share at squared chord `c2` (1 where the lobe is whole).
    fn share(&self, c2: f64) -> f64 {
        self.ramp.map_or(1.0, |r| r.factor(c2))
    }
}

/// A pyramid level's energy moments (`reduce::level_moments`, `reduce::reduce_moments`) and the lobe's integral: what
/// a moments gather (`LevelPlan::moments`) reads besides the level itself.
#[derive(Clone, Copy, Debug)]
pub struct Moments<'a> {
    /// Per pyramid texel, (Σ L·Ω·d, Σ L·Ω) over the base texels it holds.
    pub texels: &'a [[f64; 4]],
    /// ∫ cosⁿθ dΩ over the cone, what a moments gather divides its sum by.
    pub lobe_integral: f64,
}

/// Where a pyramid texel's energy sits and how the lobe widens for it: the energy centroid and
/// 1/(1 + n·v), v the energy's per-axis angular variance about the centroid
/// ([`reduce::moments_final`](super::reduce::moments_final)). Mirrors moment_tap in gather.wgsl.
pub fn moment_tap(m: [f64; 4], n: f64) -> (DVec3, f64) {
    let [x, y, z, v] = super::reduce::moments_final(m);
    (DVec3::new(x, y, z), 1.0 / (1.0 + n * v))
}

/// The filtered value of direction `axis` (unit) over `src`, whose table is `table`.
// Each argument is a separate binding, uniform or flag of gather.wgsl's walk, so the two read
// side by side; a struct of them would only move the list.
#[allow(clippy::too_many_arguments)]
pub fn gather(
    src: &CubeLevel,
    table: &[TexelInfo],
    falloff: &Falloff,
    cone: &RegionCone,
    solid_angle_weighting: bool,
    moments: Option<Moments>,
    axis: DVec3,
    walk: Walk,
) -> ([f64; 4], TapCounts) {
    let n = src.face_size;
    let mut sum = [0.0f64; 3];
    let mut weight_sum = 0.0f64;
    let mut counts = TapCounts::default();
    let tap = |idx: usize, counts: &mut TapCounts, sum: &mut [f64; 3], weight_sum: &mut f64| {
        counts.visited += 1;
        let t = &table[idx];
        // In where the texel's centre is; a moments tap weighs at its energy centroid.
        let c2 = cube::chord2(t.direction, axis);
        if c2 <= falloff.chord2_max {
            counts.inside += 1;
            let omega = texel_weight(t, solid_angle_weighting);
            let w = if let Some(m) = moments {
                // The lobe widened by the tap's energy spread, its integral kept.
                let widening = moments_widening(falloff.kernel, falloff.cosine_power);
                let (at, scale) = moment_tap(m.texels[idx], widening);
                let c2 = cube::chord2(at, axis);
                falloff.widened(c2, scale) * omega
            } else {
                falloff.weight(c2) * omega
            };
            let v = src.texels[idx];
            for ch in 0..3 {
                sum[ch] += w * v[ch] as f64;
            }
            *weight_sum += w;
        }
    };
    region_rows(axis, n, cone, walk, |row| {
        for idx in row {
            tap(idx, &mut counts, &mut sum, &mut weight_sum);
        }
    });
    let lobe_integral = moments.map(|m| m.lobe_integral);
    (
        filtered_value(sum, weight_sum, lobe_integral, src, axis),
        counts,
    )
}

/// An output texel's value from its gather's sums (Σ w·rgb, Σ w): divided by the lobe's
/// integral for a moments gather (`lobe_integral`), else by the weights' sum; where no texel
/// centre was inside (a cone narrower than the gap between them) the limit of the filter as
/// θ → 0, the texel of `src` that the direction `axis` falls in.
pub fn filtered_value(
    sum: [f64; 3],
    weight_sum: f64,
    lobe_integral: Option<f64>,
    src: &CubeLevel,
    axis: DVec3,
) -> [f64; 4] {
    if weight_sum > 0.0 {
        let normaliser = lobe_integral.unwrap_or(weight_sum);
        [
            sum[0] / normaliser,
            sum[1] / normaliser,
            sum[2] / normaliser,
            1.0,
        ]
    } else {
        let v = src.texels[cube::nearest_texel(axis, src.face_size)];
        [v[0] as f64, v[1] as f64, v[2] as f64, 1.0]
    }
}

/// The source texels a gather around `axis` visits over an `n`² source, row by row: per face
/// the rows its cone region (`cone`, see `region`) reaches, and in each the span of texels
/// whose centres may lie inside, as a range of indices into the level's texels (every texel
/// of every face for [`Walk::AllTexels`] or a cone taking whole faces).
pub fn region_rows(
    axis: DVec3,
    n: u32,
    cone: &RegionCone,
    walk: Walk,
    mut row: impl FnMut(std::ops::Range<usize>),
) {
    let everything = walk == Walk::AllTexels || cone.whole_faces;
    for (face, basis) in FACE_BASIS.iter().enumerate() {
        let local = DVec3::new(
            axis.dot(basis.right),
            axis.dot(basis.down),
            axis.dot(basis.forward),
        );
        let (row_first, row_last) = if everything {
            (0, n as i64 - 1)
        } else {
            if !region::may_reach_face(local, cone) {
                continue;
            }
            let (v0, v1) = region::face_rows(local, cone);
            if v0 > v1 {
                continue;
            }
            region::texel_range(v0, v1, n)
        };
        for y in row_first..=row_last {
            let (x_first, x_last) = if everything {
                (0, n as i64 - 1)
            } else {
                let b = cube::texel_center(y as u32, n);
                let (u0, u1) = region::line_span(local[0], local[1], local[2], b, cone);
                if u0 > u1 {
                    continue;
                }
                region::texel_range(u0, u1, n)
            };
            if x_first > x_last {
                continue;
            }
            let start = (face * n as usize + y as usize) * n as usize;
            row(start + x_first as usize..start + x_last as usize + 1);
        }
    }
}
