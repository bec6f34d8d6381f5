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
    /// GGX specular lobe with n = v = r, weighted by N·L: D_GGX(cos(θ/2))·cos θ, cut off where
    /// it falls below ε of its peak (the `ggx` preset; α² travels in `cosine_power`).
    Ggx,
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
            Kernel::Ggx => 8,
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
            Kernel::Ggx => "ggx",
        }
    }

    pub const ALL: [Kernel; 6] = [
        Kernel::Disc,
        Kernel::Cone,
        Kernel::Cosine,
        Kernel::Gaussian,
        Kernel::CosinePower,
        Kernel::Ggx,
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
    pub fn name(self) -> &'static str {
        match self {
            Lighting::Phong => "phong",
            Lighting::PhongBrdf => "phong-brdf",
            Lighting::Blinn => "blinn",
            Lighting::BlinnBrdf => "blinn-brdf",
        }
    }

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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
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

    pub fn name(self) -> &'static str {
        match self {
            RoughnessMapping::Linear => "linear",
            RoughnessMapping::Filament => "filament",
        }
    }
}

/// Relative weight of the GGX kernel (n = v = r, times N·L) at squared chord `c2` from the
/// axis, for a lobe of roughness α²: w(θ)/w(0) = cos θ / (1 + c²·k)², k = (1 − α²)/(4α²).
/// From D(μ) = α²/(π(μ²(α² − 1) + 1)²) at μ² = cos²(θ/2) = 1 − c²/4, whose denominator is
/// α² + (c²/4)(1 − α²): a sum of positive terms, exact for small α. 0 beyond 90°.
pub fn ggx_weight(alpha2: f64, c2: f64) -> f64 {
    let k = ggx_k(alpha2);
    let q = 1.0 + c2 * k;
    (1.0 - 0.5 * c2).max(0.0) / (q * q)
}

/// The constant k = (1 − α²)/(4α²) of [`ggx_weight`] (what the shader receives).
pub fn ggx_k(alpha2: f64) -> f64 {
    (1.0 - alpha2) / (4.0 * alpha2)
}

/// Half-angle where the GGX kernel of roughness α² falls to `epsilon` of its peak, by
/// bisection in f64 (the weight falls monotonically from 1 at θ = 0 to 0 at 90°).
pub fn ggx_cutoff(alpha2: f64, epsilon: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ggx_weight(alpha2, crate::cube::angle_to_chord2(mid)) > epsilon {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    hi
}

/// Default cut-off of the `ggx` preset: the lobe is gathered where its weight is at least
/// 1e-5 of its peak (cmft's ε). GGX falls only as θ⁻⁴, so a narrow lobe leaves about √ε ≈ 0.3 %
/// of its energy outside the cone (a bias toward the lobe's centre, not noise); rough levels
/// reach 90° first and lose nothing but the part below the horizon. Measured at 256² against
/// ε = 1e-8 (README): worst level relative L1 9.3e-3 at ε = 1e-4, 2.4e-3 at 1e-5, 4.1e-4 at 1e-6.
pub const GGX_EPSILON: f64 = 1e-5;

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
    /// GGX radiance: every level m of M from the base, perceptual roughness r = mapping(m),
    /// α = r², the GGX lobe (n = v = r, times N·L) over the cone where it exceeds `epsilon` of
    /// its peak. Level 0 (r = 0) is a copy of the source.
    Ggx {
        mapping: RoughnessMapping,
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
    /// Level 0 is a plain copy of the source, not filtered (cmft's "exclude base").
    pub exclude_base: bool,
    /// Cosine-power levels gather a pyramid source by its energy moments (`LevelPlan::moments`)
    /// instead of as box averages at the texel centres with the kernel narrowed by the box.
    pub pyramid_moments: bool,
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
/// whose width (`kernel_sigma`) spans `k` texels of a pyramid level instead of the base, by
/// moments or by box averages (see `LevelPlan::moments`); what remains of either falls as 1/k².
/// The constants cover the worst level of the twelve bundled HDRIs at 128², measured by
/// `cubefilter tradeoff --calibrate ../shared/data/hdri --size 128` (`--moments` for moments):
/// box worst 0.052 (warehouse.exr), moments 0.0145 (dawn.exr); README, "Speed and accuracy".
pub fn pyramid_error_model(k: f64, moments: bool) -> f64 {
    pyramid_error_constant(moments) / (k * k)
}

/// The calibrated constant of [`pyramid_error_model`].
pub fn pyramid_error_constant(moments: bool) -> f64 {
    if moments {
        PYRAMID_MOMENTS_ERROR_CONSTANT
    } else {
        PYRAMID_ERROR_CONSTANT
    }
}

/// Smallest face size a pyramid source may have.
pub const MIN_PYRAMID_FACE: u32 = 32;

/// `--min-kernel-texels` unless given, for the cmft and CubeMapGen presets: on the 256² cmft
/// job 10–16× faster than exact at 0.39 % relative L1 (README, "Speed and accuracy").
pub const DEFAULT_MIN_KERNEL_TEXELS: f64 = 0.7;

/// `--min-kernel-texels` unless given, for the ggx preset: GGX's θ⁻⁴ tail makes its RMS width
/// overstate its core, so the same K leaves fewer texels across the core (K = 0.7 errs by 10 %
/// on its sharpest level, K = 1 by 1.7 %).
pub const GGX_MIN_KERNEL_TEXELS: f64 = 1.0;

/// Calibrated constant of [`pyramid_error_model`] for box averages.
pub const PYRAMID_ERROR_CONSTANT: f64 = 0.06;

/// Calibrated constant of [`pyramid_error_model`] for moments.
pub const PYRAMID_MOMENTS_ERROR_CONSTANT: f64 = 0.015;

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
            min_kernel_texels: DEFAULT_MIN_KERNEL_TEXELS,
            max_error: None,
            exclude_base: false,
            pyramid_moments: false,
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
            Schedule::Ggx { epsilon, .. } => {
                if !(epsilon > 0.0 && epsilon < 1.0) {
                    return bad(format!("cut-off epsilon {epsilon} must be in (0, 1)"));
                }
                if self.kernel != Kernel::Ggx {
                    return bad(format!(
                        "the ggx schedule filters with the ggx kernel, not {:?}",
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
        // GGX (α² in `cosine_power`): its θ⁻⁴ tail makes the RMS depend on the cut-off, so
        // integrate the truncated lobe numerically: ⟨θ²⟩/2 per axis over the cone.
        Kernel::Ggx => ggx_sigma(cosine_power, half_angle_rad),
        Kernel::Gaussian => half_angle_rad / 3.0,
        // Uniform disc of radius R: R/2 per axis; cos θ over a cone is nearly uniform.
        Kernel::Disc | Kernel::Cosine => half_angle_rad / 2.0,
        // Linear fall-off: ⟨r²⟩ = 0.3 R², per axis 0.15 R².
        Kernel::Cone => half_angle_rad * 0.15f64.sqrt(),
    }
}

/// Per-axis RMS angular radius of the GGX kernel of roughness α² truncated at `half_angle_rad`
/// (midpoint rule in θ with the sin θ area element; smooth integrand, 512 steps).
pub fn ggx_sigma(alpha2: f64, half_angle_rad: f64) -> f64 {
    if alpha2 <= 0.0 {
        return 0.0;
    }
    let steps = 512;
    let h = half_angle_rad / steps as f64;
    let (mut m0, mut m2) = (0.0f64, 0.0f64);
    for i in 0..steps {
        let t = (i as f64 + 0.5) * h;
        let w = ggx_weight(alpha2, crate::cube::angle_to_chord2(t)) * t.sin();
        m0 += w;
        m2 += w * t * t;
    }
    (0.5 * m2 / m0).sqrt()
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

/// ∫ cosⁿθ dΩ over the cone of half-angle θmax: 2π(1 − cosⁿ⁺¹θmax)/(n + 1).
pub fn cosine_power_integral(n: f64, half_angle_rad: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - half_angle_rad.cos().powf(n + 1.0)) / (n + 1.0)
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
    /// Exponent n of the cosine-power lobe; for GGX the α² the gather uses (after any pyramid
    /// narrowing); 0 for other kernels.
    pub cosine_power: f64,
    /// GGX: the level's perceptual roughness r (α = r²), what a shader's lookup inverts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
    /// The level is a copy of its source texel for texel (GGX level 0, r = 0): no gather.
    pub copy_source: bool,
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
    /// Gather from the pyramid by its moments: every pyramid texel's energy placed at its
    /// energy centroid, the lobe cosⁿ widened by the energy's spread v about it (n' = n/(1 + nv),
    /// scaled by n'/n to keep its integral), the sum divided by the lobe's integral. To second
    /// order this is what the base's texels inside the pyramid texel would give, a bright small
    /// light included, which the box average moves to the texel centre.
    pub moments: bool,
    /// ∫ cosⁿθ dΩ over the cone: 2π(1 − cosⁿ⁺¹θmax)/(n + 1) (the normaliser of a moments gather).
    pub lobe_integral: f64,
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
                Schedule::Ggx { mapping, epsilon } => {
                    let r = mapping.roughness(m, count);
                    let alpha2 = r.powi(4);
                    if alpha2 > 0.0 {
                        (Source::Base, ggx_cutoff(alpha2, epsilon), alpha2)
                    } else {
                        (Source::Base, 0.0, 0.0)
                    }
                }
            };
            let roughness = match settings.schedule {
                Schedule::Ggx { mapping, .. } => Some(mapping.roughness(m, count)),
                _ => None,
            };
            // r = 0 is the mirror: the level is the source itself, copied, not gathered.
            let copy_source = (roughness == Some(0.0) || (settings.exclude_base && m == 0))
                && face_size == base_size;
            let natural_size = match source {
                Source::Level(k) => level_size(base_size, k),
                _ => base_size,
            };
            // Below one texel the cone would hold no texel centre but its own: CubeMapGen clamps
            // to atan(1/N) of the source; cmft clamps to atan(1/N) of the output level.
            let min_angle = match settings.schedule {
                Schedule::CubeMapGen { .. } => (1.0 / natural_size as f64).atan(),
                Schedule::Cmft { .. } | Schedule::Ggx { .. } => (1.0 / face_size as f64).atan(),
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
            // Whether a pyramid source would be gathered by moments (see below).
            let by_moments = settings.pyramid_moments
                && settings.kernel == Kernel::CosinePower
                && settings.solid_angle_weighting;
            let model = |k: f64| pyramid_error_model(k, by_moments);
            let (source, predicted_error) = match (settings.max_error, settings.source) {
                _ if copy_source => (Source::Base, 0.0),
                (Some(budget), _) => {
                    // The coarsest pyramid level whose predicted error fits the budget.
                    let mut p = 0;
                    while p < deepest && model(texels_at(p + 1)) <= budget {
                        p += 1;
                    }
                    if p == 0 {
                        (Source::Base, 0.0)
                    } else {
                        (Source::Pyramid(p), model(texels_at(p)))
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
                        p => (Source::Pyramid(p), model(texels_at(p))),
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
            // Cosine-power lobes over a pyramid with solid-angle weighting gather by moments
            // instead: each pyramid texel's energy at its centroid, the lobe widened by its
            // spread (see `LevelPlan::moments`), so the kernel keeps its asked width.
            let moments = matches!(source, Source::Pyramid(_)) && by_moments;
            let (half_angle_rad, cosine_power) = match source {
                Source::Pyramid(_) if moments => (half_angle_rad, cosine_power),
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
                roughness,
                copy_source,
                source,
                source_size,
                box_radius_texels: half_angle_rad / (2.0 / source_size as f64),
                expected_taps: if copy_source {
                    1.0
                } else {
                    (cone_solid_angle(half_angle_rad) / texel_omega).max(1.0)
                },
                average_faces: is_cmft && face_size == 1,
                solid_angle_weighting: settings.solid_angle_weighting,
                fixup: settings.fixup,
                predicted_error,
                moments,
                lobe_integral: cosine_power_integral(cosine_power, half_angle_rad),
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
            "power/α²",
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
            let _ = writeln!(
                s,
                "{:>5} {:>6} {:>13} {:>11.4} {:>11.4} {:>10} {:>12} {:>9.2} {:>10.0} {:>10.2e}{}",
                l.level,
                l.face_size,
                l.kernel.name(),
                l.half_angle_rad.to_degrees(),
                l.requested_half_angle_rad.to_degrees(),
                // GGX: the α² gathered with (after any pyramid narrowing), which spans decades.
                if l.kernel == Kernel::Ggx {
                    format!("{:.3e}", l.cosine_power)
                } else {
                    format!("{:.3}", l.cosine_power)
                },
                src,
                l.box_radius_texels,
                l.expected_taps,
                l.predicted_error,
                if l.copy_source {
                    "  (copy of the source)"
                } else if l.average_faces {
                    "  (then mean of six)"
                } else {
                    ""
                }
            );
        }
        let _ = writeln!(
            s,
            "expected inside-cone taps in total: {:.3e}",
            self.expected_taps()
        );
        if let Schedule::Ggx { mapping, epsilon } = self.settings.schedule {
            let _ = writeln!(
                s,
                "roughness per level ({} mapping, cut-off {epsilon:e} of the peak):",
                mapping.name()
            );
            let _ = writeln!(s, "{:>5} {:>22} {:>22}", "level", "roughness", "alpha");
            for l in &self.levels {
                let r = l.roughness.unwrap_or(0.0);
                let _ = writeln!(s, "{:>5} {:>22} {:>22}", l.level, r, r * r);
            }
        }
        s
    }

    /// The roughness→level contract of this bake: what a material shader needs to pick a level
    /// (stored as the KTX2 key `cubefilter.roughness` and in the JSON report).
    pub fn roughness_contract(&self) -> RoughnessContract {
        let count = self.levels.len() as u32;
        let max_level = count.saturating_sub(1);
        let (preset, mapping, lighting_model, lookup) = match self.settings.schedule {
            Schedule::Ggx { mapping, .. } => (
                "ggx",
                Some(mapping),
                "ggx-n-dot-l".to_string(),
                match mapping {
                    RoughnessMapping::Linear => format!("level = roughness * {max_level}"),
                    RoughnessMapping::Filament => {
                        format!("level = roughness * (2 - roughness) * {max_level}")
                    }
                },
            ),
            Schedule::Cmft { lighting, .. } => (
                "cmft",
                None,
                lighting.name().to_string(),
                format!("level = (1 - gloss) * {max_level}"),
            ),
            Schedule::CubeMapGen { .. } => (
                "cubemapgen",
                None,
                self.settings.kernel.name().to_string(),
                "level = the level whose half_angle_deg matches the material's lobe".to_string(),
            ),
        };
        let levels = self
            .levels
            .iter()
            .map(|l| {
                let (gloss, specular_power) = match self.settings.schedule {
                    Schedule::Cmft {
                        gloss_scale,
                        gloss_bias,
                        ..
                    } => {
                        let g = if count > 1 {
                            1.0 - l.level as f64 / (count - 1) as f64
                        } else {
                            1.0
                        };
                        (Some(g), Some(2f64.powf(gloss_scale * g + gloss_bias)))
                    }
                    _ => (None, None),
                };
                ContractLevel {
                    level: l.level,
                    face_size: l.face_size,
                    roughness: l.roughness,
                    alpha: l.roughness.map(|r| r * r),
                    gloss,
                    specular_power,
                    lobe_power: (l.kernel == Kernel::CosinePower).then_some(l.cosine_power),
                    half_angle_deg: l.half_angle_rad.to_degrees(),
                }
            })
            .collect();
        RoughnessContract {
            preset,
            mapping,
            lighting_model,
            epsilon: match self.settings.schedule {
                Schedule::Ggx { epsilon, .. } | Schedule::Cmft { epsilon, .. } => Some(epsilon),
                Schedule::CubeMapGen { .. } => None,
            },
            level_count: count,
            lookup,
            levels,
        }
    }
}

/// The roughness→level contract a bake wrote for (see `Plan::roughness_contract`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RoughnessContract {
    /// "ggx", "cmft" or "cubemapgen".
    pub preset: &'static str,
    /// GGX: how roughness maps to levels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mapping: Option<RoughnessMapping>,
    /// "ggx-n-dot-l" (GGX with n = v = r, weighted by N·L), the cmft lighting model, or the
    /// CubeMapGen kernel.
    pub lighting_model: String,
    /// Cut-off of the lobe, relative to its peak.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
    pub level_count: u32,
    /// The shader's level for a material, in words.
    pub lookup: String,
    pub levels: Vec<ContractLevel>,
}

/// One level of the contract.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContractLevel {
    pub level: u32,
    pub face_size: u32,
    /// GGX perceptual roughness r.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
    /// GGX α = r².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// cmft gloss 1 − m/(M−1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gloss: Option<f64>,
    /// cmft specular power 2^(scale·gloss + bias), before the lighting model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specular_power: Option<f64>,
    /// The cosine-power exponent the level was filtered with.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lobe_power: Option<f64>,
    pub half_angle_deg: f64,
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
