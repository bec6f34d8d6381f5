//! What a user asks for: presets, schedules, fix-up and source policy, validated once.

use serde::Serialize;

use super::kernel::{Kernel, GGX_EPSILON};
use super::source::{DEFAULT_MIN_KERNEL_TEXELS, GGX_MIN_KERNEL_TEXELS};
use crate::{Error, Result};

/// How cmft turns a gloss value's specular power into the lobe it filters with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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
    /// The name the command line and reports use.
    pub fn name(self) -> &'static str {
        match self {
            Lighting::Phong => "phong",
            Lighting::PhongBrdf => "phong-brdf",
            Lighting::Blinn => "blinn",
            Lighting::BlinnBrdf => "blinn-brdf",
        }
    }

    /// The cosine-power exponent this lighting model filters a specular power n with.
    pub fn apply(self, specular_power: f64) -> f64 {
        match self {
            Lighting::Phong => specular_power,
            Lighting::PhongBrdf => specular_power + 1.0,
            Lighting::Blinn => specular_power / 4.0,
            Lighting::BlinnBrdf => specular_power / 4.0 + 1.0,
        }
    }
}

/// How the `ggx` preset spreads perceptual roughness over the levels: level m of M holds
/// roughness r(m), and a shader reads level m(r) = the inverse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoughnessMapping {
    /// r = m/(M−1); a shader reads level r·(M−1) (glTF-IBL-Sampler, Bevy, three.js-style).
    Linear,
    /// r = 1 − √(1 − m/(M−1)); a shader reads level (M−1)·r·(2 − r) (Filament's cmgen).
    Filament,
}

impl RoughnessMapping {
    /// Perceptual roughness of level `m` of `count` (0 for a single level).
    pub fn roughness(self, m: u32, count: u32) -> f64 {
        if count <= 1 {
            return 0.0;
        }
        let t = m as f64 / (count - 1) as f64;
        match self {
            RoughnessMapping::Linear => t,
            RoughnessMapping::Filament => 1.0 - (1.0 - t).sqrt(),
        }
    }

    /// The (fractional) level a shader samples for perceptual roughness `r` on `count` levels.
    pub fn level(self, r: f64, count: u32) -> f64 {
        let max = count.saturating_sub(1) as f64;
        let r = r.clamp(0.0, 1.0);
        match self {
            RoughnessMapping::Linear => r * max,
            RoughnessMapping::Filament => r * (2.0 - r) * max,
        }
    }

    /// The name the command line and reports use.
    pub fn name(self) -> &'static str {
        match self {
            RoughnessMapping::Linear => "linear",
            RoughnessMapping::Filament => "filament",
        }
    }
}

/// How a level's cube edges are made seamless for samplers that cannot filter across faces
/// (DESIGN.md §1.3). The edge modes run after the level's gather (and, in the CubeMapGen chain,
/// before the level becomes the next one's source); warp and stretch instead move the output
/// texel directions the gather filters for, so that edge texels of both faces coincide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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
    /// The name the command line (`--fixup`) and reports use.
    pub fn name(self) -> &'static str {
        match self {
            FixupMode::None => "none",
            FixupMode::PullLinear => "pull-linear",
            FixupMode::PullHermite => "pull-hermite",
            FixupMode::AverageLinear => "average-linear",
            FixupMode::AverageHermite => "average-hermite",
            FixupMode::Warp => "warp",
            FixupMode::Stretch => "stretch",
        }
    }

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

    /// The edge pass blends with Hermite (smoothstep) weights rather than linear ones.
    pub fn is_hermite(self) -> bool {
        matches!(self, FixupMode::PullHermite | FixupMode::AverageHermite)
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
    /// What is done at the edges.
    pub mode: FixupMode,
    /// Band of texels the edge change is blended into, 1..=16 (CubeMapGen's default 1).
    pub width_texels: u32,
}

impl Fixup {
    /// Texels inward from each edge that an N×N level's band covers (`geometry::band`).
    pub fn band_texels(&self, face_size: u32) -> u32 {
        crate::geometry::band::band_texels(self.width_texels, face_size)
    }

    /// No fixup (the width is then unused).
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
        /// Full cone apex of level 0's filter, degrees (`--base-angle`).
        base_angle_deg: f64,
        /// Full cone apex of level 1's filter, degrees (`--mip-angle`).
        mip_angle_deg: f64,
        /// Factor on the angle per further level (`--mip-scale`).
        mip_scale: f64,
    },
    /// cmft radiance: every level m of L from the base, gloss = 1 − m/(L−1),
    /// n = lighting(2^(gloss_scale·gloss + gloss_bias)), θmax = acos(ε^(1/n)).
    Cmft {
        /// Specular power exponent per unit gloss (`--gloss-scale`).
        gloss_scale: f64,
        /// Specular power exponent at gloss 0 (`--gloss-bias`).
        gloss_bias: f64,
        /// How the specular power becomes the lobe's exponent (`--lighting`).
        lighting: Lighting,
        /// Lobe cut-off, relative to its peak: the cone ends where cosⁿθ = ε.
        epsilon: f64,
    },
    /// GGX radiance: every level m of M from the base, perceptual roughness r = mapping(m),
    /// α = r², the GGX lobe (n = v = r, times N·L) over the cone where it exceeds `epsilon` of
    /// its peak. Level 0 (r = 0) is a copy of the source.
    Ggx {
        /// How roughness is spread over the levels (`--roughness-mapping`).
        mapping: RoughnessMapping,
        /// Lobe cut-off, relative to its peak (`--ggx-epsilon`).
        epsilon: f64,
    },
}

impl Schedule {
    /// The preset whose schedule this is (`--preset`).
    pub fn preset_name(&self) -> &'static str {
        match self {
            Schedule::CubeMapGen { .. } => "cubemapgen",
            Schedule::Cmft { .. } => "cmft",
            Schedule::Ggx { .. } => "ggx",
        }
    }

    /// The schedule in the command line's words, e.g. "--preset cmft --gloss-scale 10
    /// --gloss-bias 1 --lighting phong-brdf" (cmft's ε, which has no flag, is left out).
    pub fn describe(&self) -> String {
        let preset = self.preset_name();
        match *self {
            Schedule::CubeMapGen {
                base_angle_deg,
                mip_angle_deg,
                mip_scale,
            } => format!(
                "--preset {preset} --base-angle {base_angle_deg} --mip-angle {mip_angle_deg} --mip-scale {mip_scale}"
            ),
            Schedule::Cmft {
                gloss_scale,
                gloss_bias,
                lighting,
                ..
            } => format!(
                "--preset {preset} --gloss-scale {gloss_scale} --gloss-bias {gloss_bias} --lighting {}",
                lighting.name()
            ),
            Schedule::Ggx { mapping, epsilon } => format!(
                "--preset {preset} --roughness-mapping {} --ggx-epsilon {epsilon}",
                mapping.name()
            ),
        }
    }
}

/// Everything that decides what a bake computes. Start from a preset, then override fields.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// The angle or gloss schedule that decides each level's extent.
    pub schedule: Schedule,
    /// The fall-off (with the GGX schedule, [`Kernel::Ggx`]).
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
    /// Solid-angle-weighted relative L1 error against the exact result that each level may
    /// have (overrides `source`). `Plan::new` picks sources by the worst-case error model;
    /// `job::accuracy::bake_measured` (what `bake_file`, `bake_faces` and the CLI run) starts
    /// from `Plan::first_choice` and holds every level to it as measured on the scene.
    pub max_error: Option<f64>,
    /// Level 0 is a plain copy of the source, not filtered (cmft's "exclude base").
    pub exclude_base: bool,
    /// Cosine-power levels gather a pyramid source by its energy moments (`LevelPlan::moments`)
    /// instead of as box averages at the texel centres with the kernel narrowed by the box.
    pub pyramid_moments: bool,
    /// Measure each pyramid-sourced level's error on the scene (`job::accuracy`); off only
    /// with `--source pyramid` (`bake --no-check`), for the fastest bake with no error figures.
    pub check_accuracy: bool,
}

/// Where the levels of a plan gather from (the speed / accuracy trade).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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

impl SourcePolicy {
    /// The name the command line (`--source`) and reports use.
    pub fn name(self) -> &'static str {
        match self {
            SourcePolicy::Exact => "exact",
            SourcePolicy::Chain => "chain",
            SourcePolicy::Pyramid => "pyramid",
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self::cubemapgen()
    }
}

impl Settings {
    /// These settings as `--source exact` bakes them, the reference their error is measured
    /// against: every level from the base, no target, no moments (which change pyramid
    /// sources only, `Settings::validate`).
    pub fn exact(&self) -> Self {
        Settings {
            source: Some(SourcePolicy::Exact),
            max_error: None,
            pyramid_moments: false,
            ..self.clone()
        }
    }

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
            min_kernel_texels: DEFAULT_MIN_KERNEL_TEXELS,
            max_error: None,
            exclude_base: false,
            pyramid_moments: false,
            check_accuracy: true,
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
            min_kernel_texels: DEFAULT_MIN_KERNEL_TEXELS,
            max_error: None,
            exclude_base: false,
            pyramid_moments: false,
            check_accuracy: true,
        }
    }

    /// The GGX roughness chain engines expect (glTF-IBL-Sampler, Bevy): linear mapping
    /// r = m/(M−1), α = r², cut-off ε = 1e-5, 9 levels like cmft (256² → 1², and on larger
    /// bases the chain stops at N/256, where the roughest level is still well sampled), every
    /// level from the base, no fixup.
    pub fn ggx() -> Self {
        Settings {
            schedule: Schedule::Ggx {
                mapping: RoughnessMapping::Linear,
                epsilon: GGX_EPSILON,
            },
            kernel: Kernel::Ggx,
            levels: Some(9),
            solid_angle_weighting: true,
            fixup: Fixup::NONE,
            source: None,
            min_kernel_texels: GGX_MIN_KERNEL_TEXELS,
            max_error: None,
            exclude_base: false,
            pyramid_moments: false,
            check_accuracy: true,
        }
    }

    /// Whether a pyramid source can be gathered by its moments under these settings: cosine-
    /// power lobes weighted by solid angle (`LevelPlan::moments`).
    pub fn moments_apply(&self) -> bool {
        matches!(self.kernel, Kernel::CosinePower | Kernel::Ggx) && self.solid_angle_weighting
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
        self.validate_schedule()?;
        self.validate_effects()
    }

    /// The schedule's own ranges, and the kernel it filters with.
    fn validate_schedule(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Settings(m));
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
                if self.kernel == Kernel::Ggx {
                    return bad(
                        "the ggx kernel needs a roughness schedule: use --preset ggx".into(),
                    );
                }
            }
            Schedule::Cmft {
                gloss_scale,
                gloss_bias,
                epsilon,
                ..
            } => {
                // The power is 2^(scale·gloss + bias), gloss in 0..=1: within ±64 each, the
                // exponent stays within ±128, a power f64 holds with room to spare (cmft's
                // own range is scale ≤ 30, bias ≤ 5); ±1e30 would make it 0 or infinite.
                for (name, v) in [("--gloss-scale", gloss_scale), ("--gloss-bias", gloss_bias)] {
                    if !(-64.0..=64.0).contains(&v) {
                        return bad(format!("{name} {v} is outside -64..=64"));
                    }
                }
                if !(epsilon > 0.0 && epsilon < 1.0) {
                    return bad(format!("cut-off epsilon {epsilon} must be in (0, 1)"));
                }
                if self.kernel != Kernel::CosinePower {
                    return bad(format!(
                        "--preset cmft filters with --kernel cosine-power, not --kernel {}",
                        self.kernel.name()
                    ));
                }
            }
            Schedule::Ggx { epsilon, .. } => {
                if !(epsilon > 0.0 && epsilon < 1.0) {
                    return bad(format!("cut-off epsilon {epsilon} must be in (0, 1)"));
                }
                if self.kernel != Kernel::Ggx {
                    return bad(format!(
                        "--preset ggx filters with --kernel ggx, not --kernel {}",
                        self.kernel.name()
                    ));
                }
            }
        }
        Ok(())
    }

    /// Settings that would have no effect in this combination are refused rather than
    /// silently ignored, each with what to do instead.
    fn validate_effects(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Settings(m));
        if let (Some(source), Some(_)) = (self.source, self.max_error) {
            return bad(format!(
                "--source {} and --max-error both choose where levels gather from: give one \
                 (--max-error picks a source per level within its budget)",
                source.name()
            ));
        }
        if self.exclude_base && matches!(self.schedule, Schedule::Ggx { .. }) {
            return bad(
                "--exclude-base changes nothing with --preset ggx: its level 0 (roughness 0) \
                 already is a copy of the source; leave --exclude-base out"
                    .into(),
            );
        }
        if !self.check_accuracy && self.max_error.is_some() {
            return bad("--max-error is held by measuring each level on the scene, which --no-check turns off: \
                 leave out one of them"
                .into());
        }
        if !self.check_accuracy && self.source != Some(SourcePolicy::Pyramid) {
            return bad(
                "--no-check skips measuring pyramid levels, and without --source pyramid no level \
                 gathers from one: it would change nothing"
                    .into(),
            );
        }
        if self.pyramid_moments {
            if !matches!(self.kernel, Kernel::CosinePower | Kernel::Ggx) {
                return bad(format!(
                    "--moments gathers cosine-power and GGX lobes (--preset cmft, ggx); --kernel \
                     {} gathers pyramid texels as box averages: leave --moments out",
                    self.kernel.name()
                ));
            }
            if !self.solid_angle_weighting {
                return bad(
                    "--moments needs solid-angle weighting, which --no-solid-angle turns off: \
                     leave out one of them"
                        .into(),
                );
            }
            if self.max_error.is_none() && self.source != Some(SourcePolicy::Pyramid) {
                let source = self
                    .source
                    .map_or("the base (the preset's source)".to_string(), |s| {
                        format!("--source {}", s.name())
                    });
                return bad(format!(
                    "--moments applies to pyramid sources, but the levels gather from {source}: \
                     add --source pyramid or --max-error E, or leave --moments out"
                ));
            }
        }
        Ok(())
    }
}
