//! The command line's flags (clap derive lives here, on the binary side) and their mapping
//! to library settings.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use cubefilter::plan::{FixupMode, Schedule, Settings, SourcePolicy};
use cubefilter::{Error, Result};

use super::values::{
    BackendArg, ContainerArg, FixupArg, FormatArg, KernelArg, LatLongArg, LayoutArg, LightingArg,
    RoughnessMappingArg, ScheduleArg, SourceArg,
};

#[derive(Parser)]
#[command(
    name = "cubefilter",
    version,
    about = "Bakes HDR environment maps into prefiltered, seamless cubemaps with a full mip chain (angular extent filtering, Isidoro & Mitchell 2005) on the GPU."
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Filter an environment map into a cubemap mip chain.
    Bake(BakeArgs),
    /// Time the cmft-compatible 9-level job on a real HDRI and print a per-level table.
    Bench(BenchArgs),
    /// Measure the speed / accuracy trade: bake a spread of source policies and compare each
    /// with the exact result (table + PNG plot).
    Tradeoff(TradeoffArgs),
    /// Render a PNG of low levels as per-face and seamless samplers see them, across a cube
    /// corner: no filtering / filtered / filtered with edge fixup (the paper's figure).
    Preview(PreviewArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Preset {
    /// CubeMapGen's chain: each level filtered from the previous one with a growing angle.
    Cubemapgen,
    /// cmft's radiance schedule: cosine-power lobes from gloss, every level from the base.
    Cmft,
    /// GGX roughness per level (r = m/(M−1), α = r², as glTF-IBL-Sampler and Bevy read it),
    /// 9 levels, level 0 the source itself, every other level from the base.
    Ggx,
}

#[derive(Args, Clone)]
pub(crate) struct FilterArgs {
    /// Filtering policy to start from; the flags below override its values.
    #[arg(long, value_enum, default_value = "cmft")]
    pub(crate) preset: Preset,
    /// Kernel fall-off [preset: cubemapgen → cosine, cmft → cosine-power, ggx → ggx].
    #[arg(long, value_enum)]
    pub(crate) kernel: Option<KernelArg>,
    /// CubeMapGen level-0 filter angle, as CubeMapGen's full cone apex in degrees [default 0: one texel].
    #[arg(long, value_name = "DEG")]
    pub(crate) base_angle: Option<f64>,
    /// CubeMapGen level-1 filter angle, full cone apex in degrees [default 1.0].
    #[arg(long, value_name = "DEG")]
    pub(crate) mip_angle: Option<f64>,
    /// CubeMapGen per-level angle scale [default 2.0].
    #[arg(long, value_name = "X")]
    pub(crate) mip_scale: Option<f64>,
    /// Number of output levels [cmft, ggx: 9; cubemapgen: full chain], clamped to log2(size)+1.
    #[arg(long)]
    pub(crate) levels: Option<u32>,
    /// cmft gloss scale: n = 2^(scale·gloss + bias) [default 10].
    #[arg(long, value_name = "S")]
    pub(crate) gloss_scale: Option<f64>,
    /// cmft gloss bias [default 1].
    #[arg(long, value_name = "B")]
    pub(crate) gloss_bias: Option<f64>,
    /// cmft lighting model turning n into the lobe exponent [default phong-brdf: n+1].
    #[arg(long, value_enum)]
    pub(crate) lighting: Option<LightingArg>,
    /// ggx: perceptual roughness of level m of M: linear r = m/(M−1) (glTF-IBL-Sampler, Bevy)
    /// or filament r = 1 − √(1 − m/(M−1)) [default linear].
    #[arg(long, value_enum)]
    pub(crate) roughness_mapping: Option<RoughnessMappingArg>,
    /// ggx: gather the lobe where its weight is at least this fraction of its peak [default 1e-5].
    #[arg(long, value_name = "EPS")]
    pub(crate) ggx_epsilon: Option<f64>,
    /// Weight every tap equally instead of by its texel's solid angle.
    #[arg(long)]
    pub(crate) no_solid_angle: bool,
    /// Seam fixup for samplers that cannot filter across faces [cubemapgen: pull-hermite;
    /// cmft: none, right for seamless cube samplers].
    #[arg(long, value_enum)]
    pub(crate) fixup: Option<FixupArg>,
    /// Texels the edge change is blended into, 1..=16 [default 1].
    #[arg(long, value_name = "TEXELS")]
    pub(crate) fixup_width: Option<u32>,
    /// Where levels gather from: exact (the full-resolution base), chain (the previous level,
    /// CubeMapGen) or pyramid (a reduced base, bounded cost; a level whose lobe spans many
    /// output texels gathered smaller and upsampled, where the model puts that within a quarter
    /// of its own error) [cmft: exact; cubemapgen: chain].
    #[arg(long, value_enum)]
    pub(crate) source: Option<SourceArg>,
    /// For --source pyramid: the coarsest reduced source on which the kernel's width (its
    /// per-axis RMS radius; for cosⁿ, 1/√n) still spans this many texels, never below 32²
    /// [default 0.7; ggx: 1].
    #[arg(long, value_name = "K")]
    pub(crate) min_kernel_texels: Option<f64>,
    /// Make level 0 a plain copy of the source instead of filtering it (cmft's exclude-base).
    #[arg(long)]
    pub(crate) exclude_base: bool,
    /// For --source pyramid, cosine-power and GGX kernels: gather each pyramid texel by its
    /// energy moments (its energy at its energy centroid, the lobe widened by its spread)
    /// instead of as a box average at its centre: 2–6× lower error (18–40× next to a sun),
    /// about 1.5× the time. --max-error starts these kernels on moments without it
    #[arg(long)]
    pub(crate) moments: bool,
    /// Hold every level's error (solid-angle-weighted relative L1 against the exact gather) to
    /// at most E, e.g. 0.005, measured on this scene: each level starts on a coarse pyramid
    /// source (by moments for cosine-power and GGX kernels), its error is measured by exact
    /// gathers at a sample of its texels, and a level whose bound misses E is baked again from
    /// a finer source (moments, a finer pyramid level, the base) until it holds. Also the
    /// --irradiance target [default 0.01].
    #[arg(long, value_name = "E")]
    pub(crate) max_error: Option<f64>,
}

#[derive(Args)]
pub(crate) struct BakeArgs {
    /// Input environment(s): OpenEXR or Radiance .hdr images laid out as a 2:1 lat-long map,
    /// 4:3 horizontal cross, 3:4 vertical cross (−Z rotated 180°), 6:1 or 1:6 strip (faces +X −X
    /// +Y −Y +Z −Z); six face files named by a {face} pattern (sky_{face}.exr reads sky_px.exr …
    /// sky_nz.exr, see --face-names); or a KTX2 / DDS cube to re-filter (level 0 is read).
    /// Several inputs need --out-dir [default: the bundled assets/default.exr].
    #[arg(value_name = "INPUT")]
    pub(crate) inputs: Vec<PathBuf>,
    /// Output file; the container follows the extension: .ktx2, .dds, or .exr (one image per
    /// level, see --out-layout) [default: out/<input name>.ktx2].
    #[arg(short, long, conflicts_with = "out_dir")]
    pub(crate) output: Option<PathBuf>,
    /// Write each input's outputs to DIR/<input name>.<container> (with its report beside it);
    /// needed for several inputs, which share one device and its pipelines.
    #[arg(long, value_name = "DIR")]
    pub(crate) out_dir: Option<PathBuf>,
    /// Container of outputs that cubefilter names (--out-dir, or the default out/…) [default: ktx2].
    #[arg(long, value_enum)]
    pub(crate) container: Option<ContainerArg>,
    /// Face size of the cube made from a lat-long input [default: input height / 2]; other
    /// inputs are taken at their own face size.
    #[arg(long)]
    pub(crate) size: Option<u32>,
    /// Layout of image inputs [default: detected from the shape: 2:1, 4:3, 3:4, 6:1 or 1:6].
    #[arg(long, value_enum)]
    pub(crate) layout: Option<LayoutArg>,
    /// Longitude origin of lat-long maps, read and written (lat-long inputs, --out-layout
    /// latlong); all keep +Y up (v = 0 the top row) and differ by the direction at the left
    /// edge u = 0 [default: gltf].
    #[arg(long, value_enum)]
    pub(crate) latlong_convention: Option<LatLongArg>,
    /// What {face} in an input becomes for +X, −X, +Y, −Y, +Z, −Z, comma-separated (e.g.
    /// posx,negx,posy,negy,posz,negz or right,left,top,bottom,front,back) [default:
    /// px,nx,py,ny,pz,nz].
    #[arg(long, value_delimiter = ',')]
    pub(crate) face_names: Option<Vec<String>>,
    #[command(flatten)]
    pub(crate) filter: FilterArgs,
    /// Texel format of KTX2 and DDS outputs [default: rgba16f]; EXR outputs are always RGBA f32.
    #[arg(long, value_enum)]
    pub(crate) format: Option<FormatArg>,
    /// Layout of each level's image in EXR outputs and PNG previews (lat-long: 4N×2N in
    /// --latlong-convention) [default: horizontal-cross].
    #[arg(long, value_enum)]
    pub(crate) out_layout: Option<LayoutArg>,
    /// Also write a tone-mapped 8-bit PNG of every level beside the output: <output>.level<k>.png.
    #[arg(long)]
    pub(crate) png: bool,
    /// PNG exposure in stops on top of the automatic one (level 0's log-average → 0.18) [default: 0].
    #[arg(long, value_name = "EV", allow_negative_numbers = true)]
    pub(crate) png_exposure: Option<f64>,
    /// Executor: auto = GPU if an adapter exists, else the CPU reference with a warning.
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) backend: BackendArg,
    /// Where to write the JSON report [default: beside the output, <output>.report.json].
    #[arg(long, value_name = "FILE")]
    pub(crate) report: Option<PathBuf>,
    /// Print the plan and exit without baking.
    #[arg(long)]
    pub(crate) dry_run: bool,
    /// Largest value kept from the input; +Inf and anything above become this.
    #[arg(long, default_value_t = 1e8)]
    pub(crate) clamp: f32,
    /// Fail on negative input texels instead of setting them to 0.
    #[arg(long)]
    pub(crate) strict: bool,
    /// With --source pyramid: skip measuring each level's error on the scene (exact gathers at a
    /// sample of its texels, about a quarter of a 256² bake on a software adapter); the report
    /// then has no measured errors.
    #[arg(long)]
    pub(crate) no_check: bool,
    /// Also write diffuse irradiance: an E/π cube (multiply by albedo; container by extension)
    /// and the spherical-harmonic coefficients as <FILE>.sh.json. The cube is the SH one where
    /// it is measured within 1 % (or --max-error) of the exact cosine convolution on this
    /// scene, else the convolution itself; the .sh.json and the report say which, with the
    /// measured errors. One input only.
    #[arg(long, value_name = "FILE")]
    pub(crate) irradiance: Option<PathBuf>,
    /// Face size of the --irradiance cube [default: 32].
    #[arg(long, value_name = "N")]
    pub(crate) irradiance_size: Option<u32>,
    /// Spherical-harmonic order of --irradiance: 2 (9 coefficients) or 4 (25, as cmft)
    /// [default: 2].
    #[arg(long, value_name = "ORDER")]
    pub(crate) sh_order: Option<u32>,
    /// Longest one GPU submission should run, in milliseconds (work is batched by the
    /// throughput measured as the bake goes; well under the 2 s Windows driver watchdog)
    /// [default: 250]. GPU only: with --backend auto it asks for the GPU.
    #[arg(long, value_name = "MS")]
    pub(crate) max_ms_per_submit: Option<f64>,
}

#[derive(Args)]
pub(crate) struct TradeoffArgs {
    /// Input, as for `bake` [default: the bundled assets/default.exr].
    pub(crate) input: Option<PathBuf>,
    /// Face size of the cube made from a lat-long input (and of each --calibrate map)
    /// [default: 256]; other inputs are taken at their own face size.
    #[arg(long)]
    pub(crate) size: Option<u32>,
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) backend: BackendArg,
    #[command(flatten)]
    pub(crate) filter: FilterArgs,
    /// Where to write the plot [default: out/tradeoff.png].
    #[arg(short, long)]
    pub(crate) output: Option<PathBuf>,
    /// Also write the rows (per level metrics included) as JSON here.
    #[arg(long, value_name = "FILE")]
    pub(crate) json: Option<PathBuf>,
    /// Measure only these settings (names as in the table, comma-separated; "exact" among
    /// them), e.g. "exact,pyramid K=1".
    #[arg(long, value_name = "NAMES")]
    pub(crate) only: Option<String>,
    /// Calibrate the pyramid error model instead: measure every EXR in this directory with
    /// pyramids of several K and print the constant C of error ≈ C / k² (no INPUT, -o,
    /// --json or --only).
    #[arg(long, value_name = "DIR")]
    pub(crate) calibrate: Option<PathBuf>,
}

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Input, as for `bake` [default: the bundled assets/default.exr].
    pub(crate) input: Option<PathBuf>,
    /// Face size of the cube made from a lat-long input [default: 256]; other inputs (crosses,
    /// strips, face files, KTX2 and DDS cubes) are taken at their own face size.
    #[arg(long)]
    pub(crate) size: Option<u32>,
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) backend: BackendArg,
    /// Walk every level with this GPU schedule where it applies, to compare schedules
    /// [default: chosen per level]. GPU only: with --backend auto it asks for the GPU.
    #[arg(long, value_enum)]
    pub(crate) schedule: Option<ScheduleArg>,
    /// Also time the whole of `cubefilter bake INPUT -o FILE` with these flags, RUNS times
    /// (default 3) from a fresh device each: device, pipelines, load, resample, bake, encode
    /// and write, stage by stage, beside the gather-only table. Not with --schedule.
    #[arg(long, value_name = "RUNS", num_args = 0..=1, default_missing_value = "3")]
    pub(crate) whole: Option<u32>,
    /// Instead, time one whole bake (as --whole) at each of these face sizes, comma-separated
    /// [default: 64,128,…,4096], and print a row per size: whole-process and gather time, the
    /// accuracy check's, taps, and peak host and device memory. Not with --size or --schedule.
    #[arg(
        long,
        value_name = "SIZES",
        value_delimiter = ',',
        num_args = 0..=1,
        default_missing_value = "64,128,256,512,1024,2048,4096"
    )]
    pub(crate) sweep: Option<Vec<u32>>,
    #[command(flatten)]
    pub(crate) filter: FilterArgs,
}

#[derive(Args)]
pub(crate) struct PreviewArgs {
    /// Input EXR, as for `bake` [default: the bundled assets/default.exr].
    pub(crate) input: Option<PathBuf>,
    /// Output PNG.
    #[arg(short, long, default_value = "out/preview.png")]
    pub(crate) output: PathBuf,
    /// Face size of the cube made from a lat-long input [default: input height / 2].
    #[arg(long)]
    pub(crate) size: Option<u32>,
    /// Face sizes of the levels to show, comma-separated [default: 4,2]; not with --spheres.
    #[arg(long, value_delimiter = ',')]
    pub(crate) level_sizes: Option<Vec<u32>>,
    /// Where the camera looks, x,y,z [default: 1,1,1, the +X +Y +Z cube corner]; not with
    /// --spheres.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub(crate) look: Option<Vec<f64>>,
    /// Field of view, degrees [default: 90]; not with --spheres.
    #[arg(long)]
    pub(crate) fov: Option<f64>,
    /// Panel width and height in pixels.
    #[arg(long, default_value_t = 256)]
    pub(crate) panel: u32,
    /// Exposure in stops on top of the automatic one.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) exposure: f64,
    /// Render the selective-blur demo instead: a row of spheres of roughness 0…1 lit by the
    /// bake, each pixel reading the level its roughness maps to (use with --preset ggx).
    #[arg(long)]
    pub(crate) spheres: bool,
    /// Number of spheres in the --spheres row [default: 6].
    #[arg(long)]
    pub(crate) sphere_count: Option<u32>,
    /// The bakes' filtering; "with fixup" uses --fixup, or pull-hermite where the preset has
    /// none.
    #[command(flatten)]
    pub(crate) filter: FilterArgs,
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) backend: BackendArg,
}

/// The library settings the filter flags ask for.
pub(crate) fn settings(f: &FilterArgs) -> Settings {
    let mut s = match f.preset {
        Preset::Cubemapgen => Settings::cubemapgen(),
        Preset::Cmft => Settings::cmft(),
        Preset::Ggx => Settings::ggx(),
    };
    if let Some(k) = f.kernel {
        s.kernel = k.into();
    }
    match &mut s.schedule {
        Schedule::CubeMapGen {
            base_angle_deg,
            mip_angle_deg,
            mip_scale,
        } => {
            *base_angle_deg = f.base_angle.unwrap_or(*base_angle_deg);
            *mip_angle_deg = f.mip_angle.unwrap_or(*mip_angle_deg);
            *mip_scale = f.mip_scale.unwrap_or(*mip_scale);
        }
        Schedule::Cmft {
            gloss_scale,
            gloss_bias,
            lighting,
            ..
        } => {
            *gloss_scale = f.gloss_scale.unwrap_or(*gloss_scale);
            *gloss_bias = f.gloss_bias.unwrap_or(*gloss_bias);
            *lighting = f.lighting.map_or(*lighting, Into::into);
        }
        Schedule::Ggx { mapping, epsilon } => {
            *mapping = f.roughness_mapping.map_or(*mapping, Into::into);
            *epsilon = f.ggx_epsilon.unwrap_or(*epsilon);
        }
    }
    if f.levels.is_some() {
        s.levels = f.levels;
    }
    s.solid_angle_weighting = !f.no_solid_angle;
    if let Some(mode) = f.fixup {
        s.fixup.mode = mode.into();
    }
    if let Some(width) = f.fixup_width {
        s.fixup.width_texels = width;
    }
    s.source = f.source.map(Into::into);
    if let Some(k) = f.min_kernel_texels {
        s.min_kernel_texels = k;
    }
    s.max_error = f.max_error;
    s.exclude_base |= f.exclude_base;
    s.pyramid_moments |= f.moments;
    s
}

/// What a command does with its filter flags, where that decides which of them take effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FilterUse {
    /// One bake as the flags say (`bake`, `bench`, `preview --spheres`).
    Bake,
    /// The seam preview: a bake without fixup beside one with (`--fixup`, else pull-hermite).
    SeamPreview,
    /// The trade table: every source policy, each row its own (`tradeoff`).
    Tradeoff,
}

/// A flag that would change nothing in this combination is refused, naming it and what to do
/// instead, rather than silently ignored. Checks on the settings themselves are
/// `Settings::validate`'s (an embedder gets those too); these need to know what was given.
pub(crate) fn check_flags(f: &FilterArgs, usage: FilterUse) -> Result<()> {
    check_preset_flags(f)?;
    let s = settings(f);
    let bad = |m: String| Err(Error::Settings(m));
    if usage == FilterUse::SeamPreview && f.fixup == Some(FixupArg::None) {
        return bad("preview compares a bake without fixup with one with it, so --fixup none \
             would show the same bake twice: leave --fixup out (pull-hermite) or name the fixup to show"
            .into());
    }
    let mut fixup = s.fixup.mode;
    if usage == FilterUse::SeamPreview && fixup == FixupMode::None {
        fixup = FixupMode::PullHermite;
    }
    if f.fixup_width.is_some() && !fixup.is_edge_pass() {
        return bad(format!(
            "--fixup-width sets the band of the edge fixups (--fixup pull-linear, pull-hermite, \
             average-linear or average-hermite); with --fixup {} it would change nothing",
            fixup.name()
        ));
    }
    if usage == FilterUse::Tradeoff {
        if let Some(flag) = [
            f.source.map(|_| "--source"),
            f.max_error.map(|_| "--max-error"),
        ]
        .into_iter()
        .flatten()
        .next()
        {
            return bad(format!(
                "tradeoff measures every source policy itself, one row each, so {flag} would \
                 change nothing: choose rows with --only (e.g. --only \"exact,max-error 0.005\")"
            ));
        }
    } else if f.min_kernel_texels.is_some() && s.source != Some(SourcePolicy::Pyramid) {
        let instead = match (s.max_error, s.source) {
            (Some(_), _) => {
                return bad(
                    "--min-kernel-texels chooses the level of --source pyramid, and \
                     --max-error picks each level's source by its budget instead: give one of them"
                        .into(),
                )
            }
            (None, Some(source)) => format!("--source {}", source.name()),
            (None, None) => match s.schedule {
                Schedule::CubeMapGen { .. } => "the previous level (the preset's source)".into(),
                _ => "the base (the preset's source)".into(),
            },
        };
        return bad(format!(
            "--min-kernel-texels chooses the level of --source pyramid, but the levels gather \
             from {instead}: add --source pyramid or leave --min-kernel-texels out"
        ));
    }
    Ok(())
}

/// Flags given for the other preset's schedule would be silently ignored: say so instead.
fn check_preset_flags(f: &FilterArgs) -> Result<()> {
    let cubemapgen_only = f.base_angle.is_some() || f.mip_angle.is_some() || f.mip_scale.is_some();
    let cmft_only = f.gloss_scale.is_some() || f.gloss_bias.is_some() || f.lighting.is_some();
    let ggx_only = f.roughness_mapping.is_some() || f.ggx_epsilon.is_some();
    let not_cubemapgen = "--base-angle, --mip-angle and --mip-scale belong to --preset cubemapgen";
    let not_cmft = "--gloss-scale, --gloss-bias and --lighting belong to --preset cmft";
    let not_ggx = "--roughness-mapping and --ggx-epsilon belong to --preset ggx";
    let wrong = match f.preset {
        Preset::Cmft if cubemapgen_only => Some(not_cubemapgen),
        Preset::Cmft if ggx_only => Some(not_ggx),
        Preset::Cubemapgen if cmft_only => Some(not_cmft),
        Preset::Cubemapgen if ggx_only => Some(not_ggx),
        Preset::Ggx if cubemapgen_only => Some(not_cubemapgen),
        Preset::Ggx if cmft_only => Some(not_cmft),
        _ => None,
    };
    match wrong {
        Some(m) => Err(Error::Settings(m.into())),
        None => Ok(()),
    }
}
