//! The plan: every output level's size, kernel, extent and source, computed on the CPU before
//! any GPU work. All filtering policy lives here as plain data; the GPU and CPU executors run
//! the same plan, so they can be compared texel for texel, and `--dry-run` prints it.

use serde::Serialize;

use crate::{Error, Result};

/// Angular fall-off of the filter kernel (CubeMapGen's filter types).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// Uniform weight inside the cone.
    Disc,
    /// Weight falls linearly with angle, from 1 at the centre to 0 at the rim: 1 − θ/θmax.
    Cone,
    /// Weight cos θ (CubeMapGen's "cosine": the dot product, clamped at 0).
    Cosine,
    /// Angular Gaussian exp(−θ²/2σ²) with σ = θmax/3 (three deviations at the rim).
    Gaussian,
    /// Phong lobe cosⁿθ, cut off where it falls below ε (cmft's radiance filter).
    CosinePower,
}

impl Kernel {
    /// Index used by the shaders' `KERNEL` override constant. Keep in sync with shaders/gather.wgsl.
    pub fn shader_id(self) -> u32 {
        match self {
            Kernel::Disc => 0,
            Kernel::Cone => 1,
            Kernel::Cosine => 2,
            Kernel::Gaussian => 3,
            Kernel::CosinePower => 4,
        }
    }

    /// The name the command line and reports use.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Disc => "disc",
            Kernel::Cone => "cone",
            Kernel::Cosine => "cosine",
            Kernel::Gaussian => "gaussian",
            Kernel::CosinePower => "cosine-power",
        }
    }

    pub const ALL: [Kernel; 5] = [
        Kernel::Disc,
        Kernel::Cone,
        Kernel::Cosine,
        Kernel::Gaussian,
        Kernel::CosinePower,
    ];
}

/// How cmft turns a gloss value's specular power into the lobe it filters with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Lighting {
    /// n
    Phong,
    /// n + 1 (Phong lobe times the cosine term)
    PhongBrdf,
    /// n / 4 (Blinn half-vector lobe approximated around the reflection vector)
    Blinn,
    /// n / 4 + 1
    BlinnBrdf,
}

impl Lighting {
    pub fn apply(self, specular_power: f64) -> f64 {
        match self {
            Lighting::Phong => specular_power,
            Lighting::PhongBrdf => specular_power + 1.0,
            Lighting::Blinn => specular_power / 4.0,
            Lighting::BlinnBrdf => specular_power / 4.0 + 1.0,
        }
    }
}

/// How a level's cube edges are made seamless for samplers that cannot filter across faces
/// (DESIGN.md §1.3). The edge modes run after the level's gather (and, in the CubeMapGen chain,
/// before the level becomes the next one's source); warp and stretch instead move the output
/// texel directions the gather filters for, so that edge texels of both faces coincide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum FixupMode {
    /// Leave edges as filtered: right for seamless cube samplers (Vulkan, D3D11+, Metal, WebGPU).
    None,
    /// Average edge pairs, pull inner texels by the edge's change, linear fall-off.
    PullLinear,
    /// Average edge pairs, pull inner texels by the edge's change, Hermite fall-off (CubeMapGen's default).
    PullHermite,
    /// Average edge pairs, blend inner texels toward the edge average, linear fall-off.
    AverageLinear,
    /// Average edge pairs, blend inner texels toward the edge average, Hermite fall-off.
    AverageHermite,
    /// Filter for warped directions (NVTT / ModifiedCubeMapGen): s' = a·s³ + s.
    Warp,
    /// Filter for stretched directions: edge texel centres on the edge, s = 2i/(N−1) − 1.
    Stretch,
}

impl FixupMode {
    /// The mode changes texels after the gather (as opposed to the directions it filters for).
    pub fn is_edge_pass(self) -> bool {
        matches!(
            self,
            FixupMode::PullLinear
                | FixupMode::PullHermite
                | FixupMode::AverageLinear
                | FixupMode::AverageHermite
        )
    }

    /// Id of the direction remapping in the shaders' `output_direction` (0 none, 1 stretch,
    /// 2 warp). Keep in sync with shaders/cube.wgsl.
    pub fn direction_mode(self) -> u32 {
        match self {
            FixupMode::Stretch => 1,
            FixupMode::Warp => 2,
            _ => 0,
        }
    }
}

/// Edge fixup settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Fixup {
    pub mode: FixupMode,
    /// Band of texels the edge change is blended into, 1..=16 (CubeMapGen's default 1).
    pub width_texels: u32,
}

impl Fixup {
    pub const NONE: Fixup = Fixup {
        mode: FixupMode::None,
        width_texels: 1,
    };
}

/// The angle or gloss schedule that decides each level's extent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "schedule", rename_all = "kebab-case")]
pub enum Schedule {
    /// CubeMapGen: level 0 filtered from the source with `base_angle_deg`, level 1 from level 0
    /// with `mip_angle_deg`, each later level from the previous one with the angle times
    /// `mip_scale`. Angles are CubeMapGen's full cone apex in degrees.
    CubeMapGen {
        base_angle_deg: f64,
        mip_angle_deg: f64,
        mip_scale: f64,
    },
    /// cmft radiance: every level m of L from the base, gloss = 1 − m/(L−1),
    /// n = lighting(2^(gloss_scale·gloss + gloss_bias)), θmax = acos(ε^(1/n)).
    Cmft {
        gloss_scale: f64,
        gloss_bias: f64,
        lighting: Lighting,
        epsilon: f64,
    },
}

/// Everything that decides what a bake computes. Start from a preset, then override fields.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    pub schedule: Schedule,
    pub kernel: Kernel,
    /// Number of output levels; `None` means the full chain down to 1×1.
    pub levels: Option<u32>,
    /// Weight each tap by its texel's solid angle (CubeMapGen's default; off only to mimic
    /// tools that do not).
    pub solid_angle_weighting: bool,
    /// Seam handling for samplers without cross-face filtering.
    pub fixup: Fixup,
    /// Where each level gathers from; `None` means the schedule's own (cmft: exact,
    /// CubeMapGen: chain).
    pub source: Option<SourcePolicy>,
    /// For the pyramid policy: the pre-reduced source is the coarsest one on which the
    /// kernel's radius still spans this many texels.
    pub min_kernel_texels: f64,
    /// Solid-angle-weighted relative L1 error against the exact result that the plan may
    /// spend, per level, to choose a cheaper source (overrides `source`).
    pub max_error: Option<f64>,
}

/// Where the levels of a plan gather from (the speed / accuracy trade).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SourcePolicy {
    /// Every level from the full-resolution base: the reference quality.
    Exact,
    /// Every level from the previous, fixed-up level (CubeMapGen).
    Chain,
    /// Every level from a solid-angle-weighted 2×2 reduction of the base, just fine enough
    /// that the kernel spans `min_kernel_texels` texels: bounded cost per output texel.
    Pyramid,
}

/// Predicted error (solid-angle-weighted relative L1 against exact) of gathering a kernel
/// whose width (`kernel_sigma`) spans `k` texels of a pyramid level instead of the base. The
/// box reduction's widening is compensated to second order (see `Plan::new`); what remains
/// falls as 1/k². The constant covers the worst level of the twelve bundled HDRIs at 128²,
/// measured by `cubefilter tradeoff --calibrate ../shared/data/hdri --size 128` (worst 0.052,
/// warehouse.exr; README, "Speed and accuracy").
pub fn pyramid_error_model(k: f64) -> f64 {
    PYRAMID_ERROR_CONSTANT / (k * k)
}

/// Smallest face size a pyramid source may have.
pub const MIN_PYRAMID_FACE: u32 = 32;

/// Calibrated constant of [`pyramid_error_model`].
pub const PYRAMID_ERROR_CONSTANT: f64 = 0.06;

impl Default for Settings {
    fn default() -> Self {
        Self::cubemapgen()
    }
}

impl Settings {
    /// CubeMapGen's defaults: cosine kernel, base angle 0 (level 0 is the source at one texel's
    /// extent), initial mip angle 1°, ×2 per level, solid-angle weighting on.
    pub fn cubemapgen() -> Self {
        Settings {
            schedule: Schedule::CubeMapGen {
                base_angle_deg: 0.0,
                mip_angle_deg: 1.0,
                mip_scale: 2.0,
            },
            kernel: Kernel::Cosine,
            levels: None,
            solid_angle_weighting: true,
            fixup: Fixup {
                mode: FixupMode::PullHermite,
                width_texels: 1,
            },
            source: None,
            min_kernel_texels: 1.0,
            max_error: None,
        }
    }

    /// cmft's radiance defaults: cosine power, gloss scale 10, bias 1, phong-brdf, ε = 1e-5,
    /// 9 levels.
    pub fn cmft() -> Self {
        Settings {
            schedule: Schedule::Cmft {
                gloss_scale: 10.0,
                gloss_bias: 1.0,
                lighting: Lighting::PhongBrdf,
                epsilon: 1e-5,
            },
            kernel: Kernel::CosinePower,
            levels: Some(9),
            solid_angle_weighting: true,
            fixup: Fixup::NONE,
            source: None,
            min_kernel_texels: 1.0,
            max_error: None,
        }
    }

    /// Checks ranges once, with a message that names the offending value.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Settings(m));
        if let Some(0) = self.levels {
            return bad("--levels must be at least 1".into());
        }
        if !(self.min_kernel_texels.is_finite() && self.min_kernel_texels >= 0.5) {
            return bad(format!(
                "--min-kernel-texels {} must be at least 0.5",
                self.min_kernel_texels
            ));
        }
        if let Some(e) = self.max_error {
            if !(e.is_finite() && e >= 0.0) {
                return bad(format!(
                    "--max-error {e} must be a non-negative relative error, e.g. 0.005"
                ));
            }
        }
        if !(1..=16).contains(&self.fixup.width_texels) {
            return bad(format!(
                "--fixup-width {} is outside 1..=16 texels",
                self.fixup.width_texels
            ));
        }
        match self.schedule {
            Schedule::CubeMapGen {
                base_angle_deg,
                mip_angle_deg,
                mip_scale,
            } => {
                for (name, v) in [
                    ("--base-angle", base_angle_deg),
                    ("--mip-angle", mip_angle_deg),
                ] {
                    if !(0.0..=360.0).contains(&v) {
                        return bad(format!(
                            "{name} {v} is outside 0..=360 degrees (full cone apex)"
                        ));
                    }
                }
                if !(mip_scale.is_finite() && mip_scale > 0.0) {
                    return bad(format!("--mip-scale {mip_scale} must be a positive number"));
                }
                if self.kernel == Kernel::CosinePower {
                    return bad(
                        "the cosine-power kernel needs a gloss schedule: use --preset cmft".into(),
                    );
                }
            }
            Schedule::Cmft {
                gloss_scale,
                gloss_bias,
                epsilon,
                ..
            } => {
                if !(gloss_scale.is_finite() && gloss_bias.is_finite()) {
                    return bad("--gloss-scale and --gloss-bias must be finite".into());
                }
                if !(epsilon > 0.0 && epsilon < 1.0) {
                    return bad(format!("cut-off epsilon {epsilon} must be in (0, 1)"));
                }
                if self.kernel != Kernel::CosinePower {
                    return bad(format!(
                        "the cmft schedule filters with the cosine-power kernel, not {:?}",
                        self.kernel
                    ));
                }
            }
        }
        Ok(())
    }
}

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

/// Per-axis RMS angular radius of a kernel (small-angle): the width that box-filtered pyramid
/// texels add to, and what `--min-kernel-texels` counts texels of.
pub fn kernel_sigma(kernel: Kernel, half_angle_rad: f64, cosine_power: f64) -> f64 {
    match kernel {
        // cosⁿθ ≈ exp(−nθ²/2).
        Kernel::CosinePower => (1.0 / cosine_power.max(1e-9)).sqrt().min(half_angle_rad),
        Kernel::Gaussian => half_angle_rad / 3.0,
        // Uniform disc of radius R: R/2 per axis; cos θ over a cone is nearly uniform.
        Kernel::Disc | Kernel::Cosine => half_angle_rad / 2.0,
        // Linear fall-off: ⟨r²⟩ = 0.3 R², per axis 0.15 R².
        Kernel::Cone => half_angle_rad * 0.15f64.sqrt(),
    }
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
        _ => (half_angle_rad * ratio, cosine_power),
    }
}

/// Deepest pyramid level of a base: halving stays exact (a parent texel's footprint is the
/// union of its four children's) only while the face size is even.
pub fn max_pyramid_level(base_size: u32) -> u32 {
    base_size.max(1).trailing_zeros()
}

/// One output level of the plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelPlan {
    pub level: u32,
    pub face_size: u32,
    pub kernel: Kernel,
    /// Half-angle of the cone the gather visits (after clamping), radians.
    pub half_angle_rad: f64,
    /// The half-angle the schedule asked for before clamping, radians.
    pub requested_half_angle_rad: f64,
    /// Exponent n of the cosine-power lobe (0 for other kernels).
    pub cosine_power: f64,
    pub source: Source,
    pub source_size: u32,
    /// Cone radius measured in source texels at a face centre (θ / (2/N)): the size of the
    /// per-face bounding region the gather walks.
    pub box_radius_texels: f64,
    /// Expected source texels inside one output texel's cone (cone solid angle / mean texel
    /// solid angle), used to bound the work per submission.
    pub expected_taps: f64,
    /// Replace the level by the average of its six texels (cmft's 1×1 level).
    pub average_faces: bool,
    pub solid_angle_weighting: bool,
    pub fixup: Fixup,
    /// Predicted relative L1 error of this level's source choice against exact (0 for the
    /// base; the chain's error is what its schedule means, not an approximation).
    pub predicted_error: f64,
}

/// The whole bake, level by level.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub base_size: u32,
    pub settings: Settings,
    pub levels: Vec<LevelPlan>,
}

/// Largest level count for a face size: down to 1×1.
pub fn full_chain_levels(face_size: u32) -> u32 {
    32 - face_size.max(1).leading_zeros()
}

/// Face size of mip `level` of a base of `face_size` (never below 1).
pub fn level_size(face_size: u32, level: u32) -> u32 {
    (face_size >> level).max(1)
}

fn cone_solid_angle(half_angle_rad: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - half_angle_rad.cos())
}

impl Plan {
    pub fn new(base_size: u32, settings: &Settings) -> Result<Plan> {
        settings.validate()?;
        if base_size == 0 {
            return Err(Error::InvalidInput("the input cube has face size 0".into()));
        }
        let max_levels = full_chain_levels(base_size);
        let count = settings.levels.unwrap_or(max_levels).min(max_levels);
        let mut levels = Vec::with_capacity(count as usize);
        for m in 0..count {
            let face_size = level_size(base_size, m);
            let (source, requested, cosine_power) = match settings.schedule {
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
            };
            let natural_size = match source {
                Source::Level(k) => level_size(base_size, k),
                _ => base_size,
            };
            // Below one texel the cone would hold no texel centre but its own: CubeMapGen clamps
            // to atan(1/N) of the source; cmft clamps to atan(1/N) of the output level.
            let min_angle = match settings.schedule {
                Schedule::CubeMapGen { .. } => (1.0 / natural_size as f64).atan(),
                Schedule::Cmft { .. } => (1.0 / face_size as f64).atan(),
            };
            let max_angle = std::f64::consts::FRAC_PI_2;
            let half_angle_rad = requested.clamp(min_angle, max_angle);
            // Texels of pyramid level p per kernel width (its per-axis RMS radius σ over the
            // level's texel angle at a face centre, 2/N).
            let sigma = kernel_sigma(settings.kernel, half_angle_rad, cosine_power);
            let texels_at = |p: u32| sigma * (base_size >> p) as f64 / 2.0;
            // Coarse levels are cheap to gather (few output texels) and are where a coarse source
            // would move a sun by a large fraction of the kernel: never go below 32² faces.
            let mut deepest = max_pyramid_level(base_size);
            while deepest > 0 && (base_size >> deepest) < MIN_PYRAMID_FACE.min(base_size) {
                deepest -= 1;
            }
            let (source, predicted_error) = match (settings.max_error, settings.source) {
                (Some(budget), _) => {
                    // The coarsest pyramid level whose predicted error fits the budget.
                    let mut p = 0;
                    while p < deepest && pyramid_error_model(texels_at(p + 1)) <= budget {
                        p += 1;
                    }
                    if p == 0 {
                        (Source::Base, 0.0)
                    } else {
                        (Source::Pyramid(p), pyramid_error_model(texels_at(p)))
                    }
                }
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
                    let mut p = 0;
                    while p < deepest && texels_at(p + 1) >= settings.min_kernel_texels {
                        p += 1;
                    }
                    match p {
                        0 => (Source::Base, 0.0),
                        p => (Source::Pyramid(p), pyramid_error_model(texels_at(p))),
                    }
                }
                (None, None) => (source, 0.0),
            };
            let source_size = match source {
                Source::Base => base_size,
                Source::Level(k) => level_size(base_size, k),
                Source::Pyramid(p) => base_size >> p,
            };
            // A pyramid texel is the base box-filtered over its footprint, which widens the
            // kernel by the box's variance, h²/12 per axis (h = its angle, 2/N at a face centre).
            // Gather with a kernel narrower by that much, so the two together have the asked width.
            let (half_angle_rad, cosine_power) = match source {
                Source::Pyramid(_) => {
                    let h = 2.0 / source_size as f64;
                    let narrowed = (sigma * sigma - h * h / 12.0)
                        .max(0.25 * sigma * sigma)
                        .sqrt();
                    narrow_kernel(settings, half_angle_rad, cosine_power, narrowed / sigma)
                }
                _ => (half_angle_rad, cosine_power),
            };
            let texel_omega = 4.0 * std::f64::consts::PI / (6.0 * (source_size as f64).powi(2));
            let is_cmft = matches!(settings.schedule, Schedule::Cmft { .. });
            levels.push(LevelPlan {
                level: m,
                face_size,
                kernel: settings.kernel,
                half_angle_rad,
                requested_half_angle_rad: requested,
                cosine_power,
                source,
                source_size,
                box_radius_texels: half_angle_rad / (2.0 / source_size as f64),
                expected_taps: (cone_solid_angle(half_angle_rad) / texel_omega).max(1.0),
                average_faces: is_cmft && face_size == 1,
                solid_angle_weighting: settings.solid_angle_weighting,
                fixup: settings.fixup,
                predicted_error,
            });
        }
        Ok(Plan {
            base_size,
            settings: settings.clone(),
            levels,
        })
    }

    /// Total expected inside-the-cone taps (a work estimate, not a measurement).
    pub fn expected_taps(&self) -> f64 {
        self.levels
            .iter()
            .map(|l| l.expected_taps * 6.0 * (l.face_size as f64).powi(2))
            .sum()
    }

    /// A human-readable table of the plan (what `--dry-run` prints).
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:>5} {:>6} {:>13} {:>11} {:>11} {:>10} {:>12} {:>9} {:>10} {:>10}",
            "level",
            "size",
            "kernel",
            "half-angle°",
            "requested°",
            "power",
            "source",
            "box r(tx)",
            "taps/texel",
            "pred. err"
        );
        for l in &self.levels {
            let src = match l.source {
                Source::Base => "base".to_string(),
                Source::Level(k) => format!("L{k}"),
                Source::Pyramid(p) => format!("P{p} {}²", l.source_size),
            };
            let _ =
                writeln!(
                s,
                "{:>5} {:>6} {:>13} {:>11.4} {:>11.4} {:>10.3} {:>12} {:>9.2} {:>10.0} {:>10.2e}{}",
                l.level,
                l.face_size,
                l.kernel.name(),
                l.half_angle_rad.to_degrees(),
                l.requested_half_angle_rad.to_degrees(),
                l.cosine_power,
                src,
                l.box_radius_texels,
                l.expected_taps,
                l.predicted_error,
                if l.average_faces { "  (then mean of six)" } else { "" }
            );
        }
        let _ = writeln!(
            s,
            "expected inside-cone taps in total: {:.3e}",
            self.expected_taps()
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmft_schedule_matches_golden_parameters() {
        // ../shared/data/golden/cases.json, cmft_phong-brdf_gloss10_bias1_levels5.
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
