//! The plan: every output level's size, kernel, extent and source, computed on the CPU before
//! any GPU work. All filtering policy lives here as plain data; the GPU and CPU executors run
//! the same plan, so they can be compared texel for texel, and `--dry-run` prints it.

mod contract;
mod irradiance;
mod kernel;
mod settings;
mod source;
mod split;
mod tiles;

pub use contract::{ContractLevel, RoughnessContract};
pub use irradiance::irradiance_plan;
pub use kernel::*;
pub use settings::*;
pub use source::*;
pub use split::{
    split_tail, Ramp, Split, MIN_SPLIT_SAVING, MIN_TAIL_SIZE, RAMP_FROM_TEXELS, RAMP_TO_TEXELS,
    TAIL_HALVING_MAX_SHARE, TAIL_HALVING_MIN_RATIO,
};
pub use tiles::{TileRect, Tiles};

use serde::Serialize;

use crate::geometry::cube::angle_to_chord2;
use crate::{Error, Result};

/// Where a level's gather reads from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// The full-resolution input cube.
    Base,
    /// An earlier output level (after its fixup), CubeMapGen's chain.
    Level(u32),
    /// The base reduced p times by 2×2 solid-angle-weighted averaging (face size N0 >> p).
    Pyramid(u32),
}

/// The kernel with its width scaled by `ratio` (≤ 1): the exponent of cosine power grows by
/// 1/ratio² (and its cut-off angle follows from ε), other kernels shrink their half-angle.
fn narrow_kernel(
    settings: &Settings,
    half_angle_rad: f64,
    cosine_power: f64,
    ratio: f64,
) -> (f64, f64) {
    match (settings.kernel, settings.schedule) {
        (Kernel::CosinePower, Schedule::Cmft { epsilon, .. }) => {
            let n = cosine_power / (ratio * ratio);
            (epsilon.powf(1.0 / n).acos().min(half_angle_rad), n)
        }
        // GGX's width follows α (for narrow lobes): α² scales by ratio².
        (Kernel::Ggx, Schedule::Ggx { epsilon, .. }) => {
            let alpha2 = cosine_power * ratio * ratio;
            (ggx_cutoff(alpha2, epsilon).min(half_angle_rad), alpha2)
        }
        _ => (half_angle_rad * ratio, cosine_power),
    }
}

/// One output level of the plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelPlan {
    /// The mip level m, 0 the largest.
    pub level: u32,
    /// Its face size, N0 / 2^m (at least 1).
    pub face_size: u32,
    /// The fall-off it is filtered with.
    pub kernel: Kernel,
    /// Half-angle of the cone the gather visits (after clamping), radians.
    pub half_angle_rad: f64,
    /// The half-angle the schedule asked for before clamping, radians.
    pub requested_half_angle_rad: f64,
    /// Exponent n of the cosine-power lobe; for GGX the α² the gather uses (after any pyramid
    /// narrowing); 0 for other kernels.
    pub cosine_power: f64,
    /// GGX: the level's perceptual roughness r (α = r²), what a shader's lookup inverts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
    /// The level is a copy of its source texel for texel (GGX level 0, r = 0): no gather.
    pub copy_source: bool,
    /// What the level gathers from: the base, an earlier level, or a pyramid level.
    pub source: Source,
    /// Face size of that source.
    pub source_size: u32,
    /// Cone radius measured in source texels at a face centre (θ / (2/N)): the size of the
    /// per-face bounding region the gather walks.
    pub box_radius_texels: f64,
    /// Expected source texels inside one output texel's cone (cone solid angle / mean texel
    /// solid angle), used to bound the work per submission.
    pub expected_taps: f64,
    /// Replace the level by the average of its six texels (cmft's 1×1 level).
    pub average_faces: bool,
    /// Weigh each source texel by its solid angle (off: every texel weighs 1, `--no-solid-angle`).
    pub solid_angle_weighting: bool,
    /// The seam fixup applied to the level after its gather.
    pub fixup: Fixup,
    /// Predicted relative L1 error of this level's source choice against exact (0 for the
    /// base; the chain's error is what its schedule means, not an approximation).
    pub predicted_error: f64,
    /// Gather from the pyramid by its moments: every pyramid texel's energy placed at its
    /// energy centroid, the lobe cosⁿ widened by the energy's spread v about it (n' = n/(1 + nv),
    /// scaled by n'/n to keep its integral; GGX blurred by v to second order, w + v/2·Δw:
    /// [`moments_widening`]), the sum divided by the lobe's integral. To second order this is
    /// what the base's texels inside the pyramid texel would give, a bright small light
    /// included, which the box average moves to the texel centre.
    pub moments: bool,
    /// ∫ w dΩ over the cone, the normaliser of a moments gather ([`lobe_integral`]): cosⁿ's
    /// 2π(1 − cosⁿ⁺¹θmax)/(n + 1), or GGX's [`ggx_integral`].
    pub lobe_integral: f64,
    /// Gathered at this face size and upsampled to `face_size` (seamless bilinear,
    /// [`upsample()`](crate::geometry::upsample())): a first choice under `--max-error` where
    /// the lobe spans many output texels ([`upsampled`]); `None` where the level is gathered
    /// at its own size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upsample_from: Option<u32>,
    /// Gather only these output tiles, the rest of the level left zero: a level patched where
    /// its check found the error (`job::accuracy`). `None`: every texel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tiles: Option<Tiles>,
    /// Gathered in two parts, the lobe's core from `source` and its tail from a coarser
    /// pyramid level ([`split_tail`]); `None` where one gather makes the level.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<Split>,
    /// This gather's share of a split lobe ([`Ramp`]): set on the gathers a split level makes
    /// ([`LevelPlan::gathered`], [`LevelPlan::tail_gathered`]), `None` elsewhere.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ramp: Option<Ramp>,
}

/// One step of a level's work (`LevelPlan::passes`), in order. Both executors walk these
/// (`exec::walk`); steps that make a shared intermediate (a pyramid level, moments, a weighted
/// source) run once per bake however many levels ask for them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Reduce the base down to pyramid level `p` (reduce.wgsl).
    Reduce(u32),
    /// Energy moments of pyramid level `p` and what a moments gather reads of them (reduce.wgsl).
    Moments(u32),
    /// The level's source weighted by its texels' solid angles (weight.wgsl).
    Weight,
    /// The angular-extent gather (gather.wgsl), at the level's gather size
    /// ([`LevelPlan::gathered`]).
    Gather,
    /// A split level's tail gathered and added to its core (`LevelPlan::split`, `tail_gathered`).
    Tail,
    /// The gathered level upsampled to the level's face size (`LevelPlan::upsample_from`).
    Upsample,
    /// The source itself, texel for texel (GGX level 0, cmft's exclude-base).
    Copy,
    /// The edge fixup (fixup.wgsl).
    Fixup,
    /// cmft's 1×1 level: every texel the mean of the six.
    AverageFaces,
}

impl LevelPlan {
    /// This level's gather, kernel and cone as they are, from a base of face `size` (the
    /// accuracy check's reference, a halved base: `job::two_level`).
    pub fn from_base_of_size(&self, size: u32) -> LevelPlan {
        LevelPlan {
            source: Source::Base,
            source_size: size,
            box_radius_texels: box_radius_texels(self.half_angle_rad, size),
            expected_taps: cone_texels(self.half_angle_rad, size).max(1.0),
            split: None,
            ramp: None,
            ..self.clone()
        }
    }

    /// Inside-the-cone taps expected over all of this level's texels (a work estimate).
    pub fn level_taps(&self) -> f64 {
        let n = self.gathered().face_size;
        let texels = match &self.tiles {
            Some(t) => t.texels(n) as f64,
            None => 6.0 * (n as f64).powi(2),
        };
        self.expected_taps * texels
    }

    /// The level as its gather makes it: at `upsample_from`'s face size where it is upsampled
    /// afterwards, else itself; a split level's core ([`split_tail`]).
    pub fn gathered(&self) -> LevelPlan {
        let gathered = LevelPlan {
            face_size: self.upsample_from.unwrap_or(self.face_size),
            upsample_from: None,
            split: None,
            ..self.clone()
        };
        match self.split {
            Some(split) => gathered.core_of(split),
            None => gathered,
        }
    }

    /// Whether the level is its gather alone (and what that reads): no copy, upsampling, edge
    /// fixup or mean of six, each of which would read texels a patch (`tiles`) leaves out.
    pub fn is_gather_alone(&self) -> bool {
        self.passes().iter().all(|p| {
            matches!(
                p,
                Pass::Reduce(_) | Pass::Moments(_) | Pass::Weight | Pass::Gather
            )
        })
    }

    /// The passes that make this level, in order.
    pub fn passes(&self) -> Vec<Pass> {
        let mut passes = Vec::new();
        if self.copy_source {
            passes.push(Pass::Copy);
        } else {
            if let Source::Pyramid(p) = self.source {
                passes.push(Pass::Reduce(p));
                if self.moments {
                    passes.push(Pass::Moments(p));
                }
            }
            if let Some(Source::Pyramid(q)) = self.tail_gathered().map(|t| t.source) {
                passes.extend([Pass::Reduce(q), Pass::Moments(q)]);
            }
            passes.extend([Pass::Weight, Pass::Gather]);
            if self.split.is_some() {
                passes.push(Pass::Tail);
            }
            if self.upsample_from.is_some() {
                passes.push(Pass::Upsample);
            }
        }
        if self.fixup.mode.is_edge_pass() {
            passes.push(Pass::Fixup);
        }
        if self.average_faces {
            passes.push(Pass::AverageFaces);
        }
        passes
    }

    /// Inside-test bound of the cone: the squared chord 4·sin²(θmax/2) (DESIGN.md §4), in f64.
    pub fn chord2_max(&self) -> f64 {
        angle_to_chord2(self.half_angle_rad)
    }

    /// 1/(2σ²) of the angular Gaussian of this level's cone ([`gaussian_k`]).
    pub fn gaussian_k(&self) -> f64 {
        gaussian_k(self.half_angle_rad)
    }
}

/// The whole bake, level by level.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// Face size of the base (the input cube), N0.
    pub base_size: u32,
    /// The settings it was made from.
    pub settings: Settings,
    /// Every output level, level 0 first.
    pub levels: Vec<LevelPlan>,
}

/// The largest face size a plan accepts: the shaders index a level's texels (6·N²) in 32 bits,
/// and count a row's taps (at most N) in 16-bit halves of a word (gather.wgsl, `accumulate`).
/// Such a cube holds 6·26754² texels, 69 GB as RGBA f32.
pub const MAX_FACE_SIZE: u32 = 26_754;

/// Largest level count for a face size: down to 1×1.
pub fn full_chain_levels(face_size: u32) -> u32 {
    32 - face_size.max(1).leading_zeros()
}

/// Face size of mip `level` of a base of `face_size` (never below 1).
pub fn level_size(face_size: u32, level: u32) -> u32 {
    (face_size >> level).max(1)
}

pub(crate) fn cone_solid_angle(half_angle_rad: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - half_angle_rad.cos())
}

/// A cone's radius in source texels at a face centre (`LevelPlan::box_radius_texels`).
fn box_radius_texels(half_angle_rad: f64, source_size: u32) -> f64 {
    half_angle_rad / (2.0 / source_size as f64)
}

/// Source texels expected inside a cone of `half_angle_rad` over a `source_size`² cube: the
/// cone's solid angle over a mean texel's.
pub(crate) fn cone_texels(half_angle_rad: f64, source_size: u32) -> f64 {
    let texel_omega = 4.0 * std::f64::consts::PI / (6.0 * (source_size as f64).powi(2));
    cone_solid_angle(half_angle_rad) / texel_omega
}

impl Plan {
    /// The plan of `settings` for a base of face size `base_size`: validates the settings, then
    /// derives every level's constants. Without `--max-error`, a pyramid level whose lobe spans
    /// many output texels is gathered at a smaller size and upsampled ([`upsampled`]) where
    /// the model puts that at most [`UPSAMPLE_SHARE`] of the level's own predicted error.
    pub fn new(base_size: u32, settings: &Settings) -> Result<Plan> {
        settings.validate()?;
        if base_size == 0 {
            return Err(Error::InvalidInput("the input cube has face size 0".into()));
        }
        if base_size > MAX_FACE_SIZE {
            return Err(Error::InvalidInput(format!(
                "the cube's face size {base_size} is above the largest this build bakes \
                 ({MAX_FACE_SIZE}); resample it smaller (--size)"
            )));
        }
        let max_levels = full_chain_levels(base_size);
        let count = settings.levels.unwrap_or(max_levels).min(max_levels);
        // Without a target, a pyramid level whose lobe spans many output texels is gathered
        // smaller where the upsampling's model error is at most a quarter of the level's own
        // predicted error (the fast mode's level 0 at 256² and above).
        let levels = (0..count)
            .map(|m| level_plan(base_size, settings, m, count, None, 1.0))
            .map(|lp| match settings.max_error {
                None => {
                    // No halving beyond that budget (its budget 0).
                    let budget = UPSAMPLE_SHARE * lp.predicted_error;
                    upsampled(lp, budget, 0.0)
                }
                Some(_) => lp,
            })
            .collect();
        Ok(Plan {
            base_size,
            settings: settings.clone(),
            levels,
        })
    }

    /// The plan a measured bake starts from (`job::accuracy`): as [`Plan::new`], but with
    /// `--max-error` each level's first source is chosen by the error model divided by an
    /// optimism (a typical scene, not the worst bundled one), since the measurement on the scene
    /// moves any level that misses the target to a finer source. Where moments apply (cosine
    /// power and GGX, weighted by solid angle) levels start on moments, by the moments model
    /// over [`MOMENTS_FIRST_CHOICE_OPTIMISM`] (GGX: [`GGX_FIRST_CHOICE_OPTIMISM`]); elsewhere
    /// on box averages, by the box model over [`FIRST_CHOICE_OPTIMISM`]. A pyramid level's
    /// cone is then cut where it leaves out [`truncation_share`] of the target's worth of the
    /// lobe's integral ([`truncated_cone`]), and a level whose lobe spans many output texels
    /// is gathered at a smaller face size and upsampled where the point-light model over
    /// [`upsample_optimism`] puts that at most [`UPSAMPLE_SHARE`] of the target
    /// ([`upsampled`]; one halving to at least [`HALVING_MIN_SIZE`] by [`halving_optimism`]);
    /// a GGX level whose cone was cut is split instead where that saves taps, its tail from a
    /// coarser level over the whole cone ([`split_tail`]); a refined level has the schedule's
    /// cone and its own size again.
    pub fn first_choice(base_size: u32, settings: &Settings) -> Result<Plan> {
        let mut plan = Plan::new(base_size, settings)?;
        if settings.max_error.is_some() {
            let count = plan.levels.len() as u32;
            let mut first = settings.clone();
            first.pyramid_moments = settings.moments_apply();
            let optimism = match (&settings.schedule, first.pyramid_moments) {
                (Schedule::Ggx { .. }, _) => GGX_FIRST_CHOICE_OPTIMISM,
                (_, true) => MOMENTS_FIRST_CHOICE_OPTIMISM,
                (_, false) => FIRST_CHOICE_OPTIMISM,
            };
            // A pyramid level's cone may be cut short by a share of the target too.
            let target = settings.max_error.unwrap_or(0.0);
            let share = truncation_share(settings.kernel) * target;
            let upsampling = UPSAMPLE_SHARE * upsample_optimism(settings.kernel) * target;
            let halving = UPSAMPLE_SHARE * halving_optimism(settings.kernel) * target;
            plan.levels = (0..count)
                .map(|m| level_plan(base_size, &first, m, count, None, optimism))
                .map(|uncut| {
                    let cut = upsampled(truncated_cone(uncut.clone(), share), upsampling, halving);
                    split_tail(cut, &uncut)
                })
                .collect();
        }
        Ok(plan)
    }

    /// Level `m` of this plan gathered from `source` instead (the accuracy check's refinement
    /// and its exact reference): the kernel narrowed for a pyramid source, and the error
    /// model's prediction, as [`Plan::new`] makes them.
    pub fn level_from(&self, m: u32, source: Source) -> LevelPlan {
        self.level_with_moments(m, source, self.settings.pyramid_moments)
    }

    /// [`Plan::level_from`], gathering a pyramid source by its moments where `moments` (and
    /// the kernel allows them: [`Settings::moments_apply`]).
    pub fn level_with_moments(&self, m: u32, source: Source, moments: bool) -> LevelPlan {
        let count = self.levels.len() as u32;
        level_plan(
            self.base_size,
            &self.settings,
            m,
            count,
            Some((source, moments)),
            1.0,
        )
    }

    /// Level `m` as the exact gather makes it: from the base, at the kernel the schedule asks.
    pub fn exact_level(&self, m: u32) -> LevelPlan {
        self.level_from(m, Source::Base)
    }

    /// Total expected inside-the-cone taps (a work estimate, not a measurement).
    pub fn expected_taps(&self) -> f64 {
        self.levels.iter().map(LevelPlan::level_taps).sum()
    }
}

/// What the schedule asks of level `m` of `count`: the source it is defined on, the half-angle
/// it requests (radians, before clamping) and its lobe's cosine power (GGX: α²; else 0).
fn scheduled(settings: &Settings, m: u32, count: u32) -> (Source, f64, f64) {
    match settings.schedule {
        Schedule::CubeMapGen {
            base_angle_deg,
            mip_angle_deg,
            mip_scale,
        } => {
            let apex_deg = if m == 0 {
                base_angle_deg
            } else {
                mip_angle_deg * mip_scale.powi(m as i32 - 1)
            };
            let source = if m == 0 {
                Source::Base
            } else {
                Source::Level(m - 1)
            };
            (source, (0.5 * apex_deg).to_radians(), 0.0)
        }
        Schedule::Cmft {
            gloss_scale,
            gloss_bias,
            lighting,
            epsilon,
        } => {
            let gloss = if count > 1 {
                1.0 - m as f64 / (count - 1) as f64
            } else {
                1.0
            };
            let n = lighting.apply(2f64.powf(gloss_scale * gloss + gloss_bias));
            // Where cosⁿθ falls to ε.
            let theta = epsilon.powf(1.0 / n).acos();
            (Source::Base, theta, n)
        }
        Schedule::Ggx { mapping, epsilon } => {
            let r = mapping.roughness(m, count);
            let alpha2 = r.powi(4);
            if alpha2 > 0.0 {
                (Source::Base, ggx_cutoff(alpha2, epsilon), alpha2)
            } else {
                (Source::Base, 0.0, 0.0)
            }
        }
    }
}

/// Face size of a source of a plan over a `base_size`² base.
pub(crate) fn source_size(base_size: u32, source: Source) -> u32 {
    match source {
        Source::Base => base_size,
        Source::Level(k) => level_size(base_size, k),
        Source::Pyramid(p) => base_size >> p,
    }
}

/// The source policy's choice for one level and its predicted error. `natural` is the
/// schedule's own source, `sigma` the kernel's width (radians).
fn choose_source(
    base_size: u32,
    settings: &Settings,
    m: u32,
    natural: Source,
    sigma: f64,
    by_moments: bool,
    optimism: f64,
) -> (Source, f64) {
    // Texels of pyramid level p per kernel width (its per-axis RMS radius σ over the
    // level's texel angle at a face centre, 2/N).
    let texels_at = |p: u32| sigma * (base_size >> p) as f64 / 2.0;
    // Coarse levels are cheap to gather (few output texels) and are where a coarse source
    // would move a sun by a large fraction of the kernel: never go below 32² faces.
    let mut deepest = max_pyramid_level(base_size);
    while deepest > 0 && (base_size >> deepest) < MIN_PYRAMID_FACE.min(base_size) {
        deepest -= 1;
    }
    // The choice divides the model by `optimism`; the prediction reported is the model's.
    let model = |k: f64| pyramid_error_model(k, by_moments);
    // The coarsest pyramid level that `fits`, or the base where none does.
    let coarsest = |fits: &dyn Fn(u32) -> bool| {
        let mut p = 0;
        while p < deepest && fits(p + 1) {
            p += 1;
        }
        match p {
            0 => (Source::Base, 0.0),
            p => (Source::Pyramid(p), model(texels_at(p))),
        }
    };
    match (settings.max_error, settings.source) {
        (Some(budget), _) => coarsest(&|p| model(texels_at(p)) / optimism <= budget),
        (None, Some(SourcePolicy::Exact)) => (Source::Base, 0.0),
        (None, Some(SourcePolicy::Chain)) => (
            if m == 0 {
                Source::Base
            } else {
                Source::Level(m - 1)
            },
            0.0,
        ),
        (None, Some(SourcePolicy::Pyramid)) => {
            coarsest(&|p| texels_at(p) >= settings.min_kernel_texels)
        }
        (None, None) => (natural, 0.0),
    }
}

/// One level of the plan: the schedule's extent, clamped; the policy's source; the kernel
/// narrowed for a box-filtered pyramid source; the work estimate.
fn level_plan(
    base_size: u32,
    settings: &Settings,
    m: u32,
    count: u32,
    forced: Option<(Source, bool)>,
    optimism: f64,
) -> LevelPlan {
    let face_size = level_size(base_size, m);
    let (natural, requested, cosine_power) = scheduled(settings, m, count);
    let roughness = match settings.schedule {
        Schedule::Ggx { mapping, .. } => Some(mapping.roughness(m, count)),
        _ => None,
    };
    // r = 0 is the mirror: the level is the source itself, copied, not gathered.
    let copy_source =
        (roughness == Some(0.0) || (settings.exclude_base && m == 0)) && face_size == base_size;
    // Below one texel the cone would hold no texel centre but its own: CubeMapGen clamps
    // to atan(1/N) of the source; cmft clamps to atan(1/N) of the output level.
    let min_angle = match settings.schedule {
        Schedule::CubeMapGen { .. } => (1.0 / source_size(base_size, natural) as f64).atan(),
        Schedule::Cmft { .. } | Schedule::Ggx { .. } => (1.0 / face_size as f64).atan(),
    };
    let half_angle_rad = requested.clamp(min_angle, std::f64::consts::FRAC_PI_2);
    let sigma = kernel_sigma(settings.kernel, half_angle_rad, cosine_power);
    // Whether a pyramid source would be gathered by moments (see `LevelPlan::moments`).
    let by_moments = settings.moments_apply() && forced.map_or(settings.pyramid_moments, |f| f.1);
    let (source, predicted_error) = match forced.map(|f| f.0) {
        _ if copy_source => (Source::Base, 0.0),
        Some(Source::Pyramid(p)) => (
            Source::Pyramid(p),
            pyramid_error_model(sigma * (base_size >> p) as f64 / 2.0, by_moments),
        ),
        Some(source) => (source, 0.0),
        None => choose_source(base_size, settings, m, natural, sigma, by_moments, optimism),
    };
    let source_size = source_size(base_size, source);
    // A pyramid texel is the base box-filtered over its footprint, which widens the
    // kernel by the box's variance, h²/12 per axis (h = its angle, 2/N at a face centre).
    // Gather with a kernel narrower by that much, so the two together have the asked width.
    // Cosine-power lobes over a pyramid with solid-angle weighting gather by moments
    // instead: each pyramid texel's energy at its centroid, the lobe widened by its
    // spread (see `LevelPlan::moments`), so the kernel keeps its asked width.
    let moments = matches!(source, Source::Pyramid(_)) && by_moments;
    let (half_angle_rad, cosine_power) = match source {
        Source::Pyramid(_) if !moments => {
            let h = 2.0 / source_size as f64;
            let narrowed = (sigma * sigma - h * h / 12.0)
                .max(0.25 * sigma * sigma)
                .sqrt();
            narrow_kernel(settings, half_angle_rad, cosine_power, narrowed / sigma)
        }
        _ => (half_angle_rad, cosine_power),
    };
    LevelPlan {
        level: m,
        face_size,
        kernel: settings.kernel,
        half_angle_rad,
        requested_half_angle_rad: requested,
        cosine_power,
        roughness,
        copy_source,
        source,
        source_size,
        box_radius_texels: box_radius_texels(half_angle_rad, source_size),
        expected_taps: if copy_source {
            1.0
        } else {
            cone_texels(half_angle_rad, source_size).max(1.0)
        },
        average_faces: matches!(settings.schedule, Schedule::Cmft { .. }) && face_size == 1,
        solid_angle_weighting: settings.solid_angle_weighting,
        fixup: settings.fixup,
        predicted_error,
        moments,
        lobe_integral: lobe_integral(settings.kernel, cosine_power, half_angle_rad),
        upsample_from: None,
        tiles: None,
        split: None,
        ramp: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmft_schedule_matches_golden_parameters() {
        // tests/data/golden/cases.json, cmft_phong-brdf_gloss10_bias1_levels5.
        let mut s = Settings::cmft();
        s.levels = Some(5);
        let plan = Plan::new(16, &s).unwrap();
        let powers = [2049.0, 363.03867196751236, 65.0, 12.313708498984761, 3.0];
        let thetas = [
            0.10590832189278619,
            0.2505149062735771,
            0.5777791958054366,
            1.167341233909065,
            1.5492503128796957,
        ];
        for (l, (n, t)) in plan.levels.iter().zip(powers.iter().zip(thetas)) {
            assert!((l.cosine_power - n).abs() < 1e-9 * n, "{l:?}");
            assert!((l.half_angle_rad - t).abs() < 1e-12, "{l:?}");
            assert_eq!(l.source, Source::Base);
        }
        assert!(plan.levels[4].average_faces);
    }

    /// Faces whose texel indices or row counts would overflow the shaders' words are refused
    /// with an error, not baked wrong.
    #[test]
    fn faces_above_the_largest_are_refused() {
        let s = Settings::cmft();
        assert!(Plan::new(MAX_FACE_SIZE, &s).is_ok());
        assert!(6 * (MAX_FACE_SIZE as u64).pow(2) <= u32::MAX as u64);
        assert!(6 * (MAX_FACE_SIZE as u64 + 1).pow(2) > u32::MAX as u64);
        let e = Plan::new(MAX_FACE_SIZE + 1, &s).unwrap_err().to_string();
        assert!(e.contains("above the largest"), "{e}");
    }

    #[test]
    fn cubemapgen_schedule_halves_apex_and_clamps() {
        let mut s = Settings::cubemapgen();
        s.kernel = Kernel::Cone;
        s.schedule = Schedule::CubeMapGen {
            base_angle_deg: 8.0,
            mip_angle_deg: 10.0,
            mip_scale: 2.0,
        };
        let plan = Plan::new(16, &s).unwrap();
        let apex = [8.0, 10.0, 20.0, 40.0, 80.0];
        for (l, a) in plan.levels.iter().zip(apex) {
            let want = (0.5f64 * a)
                .to_radians()
                .max((1.0 / l.source_size as f64).atan());
            assert!((l.half_angle_rad - want).abs() < 1e-15, "{l:?}");
        }
        assert_eq!(plan.levels[3].source, Source::Level(2));
        // Base angle 0 clamps to one source texel.
        let plan = Plan::new(64, &Settings::cubemapgen()).unwrap();
        assert!((plan.levels[0].half_angle_rad - (1.0f64 / 64.0).atan()).abs() < 1e-15);
        assert_eq!(plan.levels.len(), 7);
    }

    #[test]
    fn odd_and_tiny_sizes_plan() {
        for n in [1u32, 2, 3, 5, 7, 4096] {
            let plan = Plan::new(n, &Settings::cmft()).unwrap();
            assert_eq!(plan.levels.len() as u32, full_chain_levels(n).min(9));
            assert_eq!(
                plan.levels.last().unwrap().face_size,
                level_size(n, plan.levels.len() as u32 - 1)
            );
        }
    }
}
