//! `cubefilter`: a thin command line over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde::Serialize;

use cubefilter::bake::{
    self, BackendChoice, Container, Executor, InputReport, LoadOptions, OutputOptions, OutputReport,
};
use cubefilter::io::{self, LatLongConvention, Layout, OutputFormat, SanitizeOptions};
use cubefilter::plan::{
    FixupMode, Kernel, Lighting, Plan, RoughnessContract, RoughnessMapping, Schedule, Settings,
    SourcePolicy,
};
use cubefilter::report::{self, LevelReport};
use cubefilter::{CubeLevel, Error, Result};

/// The input baked when none is given (see assets/README.md).
const DEFAULT_INPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.exr");

#[derive(Parser)]
#[command(
    name = "cubefilter",
    version,
    about = "Bakes HDR environment maps into prefiltered, seamless cubemaps with a full mip chain (angular extent filtering, Isidoro & Mitchell 2005) on the GPU."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
enum Preset {
    /// CubeMapGen's chain: each level filtered from the previous one with a growing angle.
    Cubemapgen,
    /// cmft's radiance schedule: cosine-power lobes from gloss, every level from the base.
    Cmft,
    /// GGX roughness per level (r = m/(M−1), α = r², as glTF-IBL-Sampler and Bevy read it),
    /// 9 levels, level 0 the source itself, every other level from the base.
    Ggx,
}

/// Texel format of KTX2 and DDS outputs (each encoding's ceiling in brackets; values past it
/// are clamped and counted in the report).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum FormatArg {
    /// RGBA 16-bit float, 8 bytes a texel [±65504].
    Rgba16f,
    /// RGBA 32-bit float, 16 bytes a texel, exact.
    Rgba32f,
    /// Shared-exponent RGB9E5 (E5B9G9R9_UFLOAT_PACK32 / R9G9B9E5_SHAREDEXP), 4 bytes, no alpha [65408].
    Rgb9e5,
    /// Packed floats B10G11R11_UFLOAT_PACK32 / R11G11B10_FLOAT, 4 bytes, no alpha [R, G 65024; B 64512].
    Rg11b10f,
}

impl FormatArg {
    fn format(self) -> OutputFormat {
        match self {
            FormatArg::Rgba16f => OutputFormat::Rgba16Float,
            FormatArg::Rgba32f => OutputFormat::Rgba32Float,
            FormatArg::Rgb9e5 => OutputFormat::Rgb9e5,
            FormatArg::Rg11b10f => OutputFormat::B10g11r11,
        }
    }
}

#[derive(Args, Clone)]
struct FilterArgs {
    /// Filtering policy to start from; the flags below override its values.
    #[arg(long, value_enum, default_value = "cmft")]
    preset: Preset,
    /// Kernel fall-off [preset: cubemapgen → cosine, cmft → cosine-power, ggx → ggx].
    #[arg(long, value_enum)]
    kernel: Option<Kernel>,
    /// CubeMapGen level-0 filter angle, as CubeMapGen's full cone apex in degrees [default 0: one texel].
    #[arg(long, value_name = "DEG")]
    base_angle: Option<f64>,
    /// CubeMapGen level-1 filter angle, full cone apex in degrees [default 1.0].
    #[arg(long, value_name = "DEG")]
    mip_angle: Option<f64>,
    /// CubeMapGen per-level angle scale [default 2.0].
    #[arg(long, value_name = "X")]
    mip_scale: Option<f64>,
    /// Number of output levels [cmft, ggx: 9; cubemapgen: full chain], clamped to log2(size)+1.
    #[arg(long)]
    levels: Option<u32>,
    /// cmft gloss scale: n = 2^(scale·gloss + bias) [default 10].
    #[arg(long, value_name = "S")]
    gloss_scale: Option<f64>,
    /// cmft gloss bias [default 1].
    #[arg(long, value_name = "B")]
    gloss_bias: Option<f64>,
    /// cmft lighting model turning n into the lobe exponent [default phong-brdf: n+1].
    #[arg(long, value_enum)]
    lighting: Option<Lighting>,
    /// ggx: perceptual roughness of level m of M: linear r = m/(M−1) (glTF-IBL-Sampler, Bevy)
    /// or filament r = 1 − √(1 − m/(M−1)) [default linear].
    #[arg(long, value_enum)]
    roughness_mapping: Option<RoughnessMapping>,
    /// ggx: gather the lobe where its weight is at least this fraction of its peak [default 1e-5].
    #[arg(long, value_name = "EPS")]
    ggx_epsilon: Option<f64>,
    /// Weight every tap equally instead of by its texel's solid angle.
    #[arg(long)]
    no_solid_angle: bool,
    /// Seam fixup for samplers that cannot filter across faces [cubemapgen: pull-hermite;
    /// cmft: none, right for seamless cube samplers].
    #[arg(long, value_enum)]
    fixup: Option<FixupMode>,
    /// Texels the edge change is blended into, 1..=16 [default 1].
    #[arg(long, value_name = "TEXELS")]
    fixup_width: Option<u32>,
    /// Where levels gather from: exact (the full-resolution base), chain (the previous level,
    /// CubeMapGen) or pyramid (a reduced base, bounded cost) [cmft: exact; cubemapgen: chain].
    #[arg(long, value_enum)]
    source: Option<SourcePolicy>,
    /// For --source pyramid: the coarsest reduced source on which the kernel's width (its
    /// per-axis RMS radius; for cosⁿ, 1/√n) still spans this many texels, never below 32²
    /// [default 0.7; ggx: 1].
    #[arg(long, value_name = "K")]
    min_kernel_texels: Option<f64>,
    /// Make level 0 a plain copy of the source instead of filtering it (cmft's exclude-base).
    #[arg(long)]
    exclude_base: bool,
    /// For --source pyramid and --max-error, cosine-power kernels: gather each pyramid texel by
    /// its energy moments (its energy at its energy centroid, the lobe widened by its spread)
    /// instead of as a box average at its centre: 2–6× lower error, about 1.5× the time
    #[arg(long)]
    moments: bool,
    /// Let the plan choose, per level, the cheapest source whose predicted error
    /// (solid-angle-weighted relative L1 against exact) is at most E, e.g. 0.005.
    #[arg(long, value_name = "E")]
    max_error: Option<f64>,
}

#[derive(Args)]
struct BakeArgs {
    /// Input environment(s): OpenEXR or Radiance .hdr images laid out as a 2:1 lat-long map,
    /// 4:3 horizontal cross, 3:4 vertical cross (−Z rotated 180°), 6:1 or 1:6 strip (faces +X −X
    /// +Y −Y +Z −Z); six face files named by a {face} pattern (sky_{face}.exr reads sky_px.exr …
    /// sky_nz.exr, see --face-names); or a KTX2 / DDS cube to re-filter (level 0 is read).
    /// Several inputs need --out-dir [default: the bundled assets/default.exr].
    #[arg(value_name = "INPUT")]
    inputs: Vec<PathBuf>,
    /// Output file; the container follows the extension: .ktx2, .dds, or .exr (one image per
    /// level, see --out-layout) [default: out/<input name>.ktx2].
    #[arg(short, long, conflicts_with = "out_dir")]
    output: Option<PathBuf>,
    /// Write each input's outputs to DIR/<input name>.<container> (with its report beside it);
    /// needed for several inputs, which share one device and its pipelines.
    #[arg(long, value_name = "DIR")]
    out_dir: Option<PathBuf>,
    /// Container of outputs that cubefilter names (--out-dir, or the default out/…) [default: ktx2].
    #[arg(long, value_enum)]
    container: Option<Container>,
    /// Face size of the cube made from a lat-long input [default: input height / 2]; other
    /// inputs are taken at their own face size.
    #[arg(long)]
    size: Option<u32>,
    /// Layout of image inputs [default: detected from the shape: 2:1, 4:3, 3:4, 6:1 or 1:6].
    #[arg(long, value_enum)]
    layout: Option<Layout>,
    /// Longitude origin of lat-long maps, read and written; all keep +Y up (v = 0 the top row)
    /// and differ by the direction at the left edge u = 0.
    #[arg(long, value_enum, default_value = "gltf")]
    latlong_convention: LatLongConvention,
    /// What {face} in an input becomes for +X, −X, +Y, −Y, +Z, −Z, comma-separated (e.g.
    /// posx,negx,posy,negy,posz,negz or right,left,top,bottom,front,back).
    #[arg(long, value_delimiter = ',', default_value = "px,nx,py,ny,pz,nz")]
    face_names: Vec<String>,
    #[command(flatten)]
    filter: FilterArgs,
    /// Texel format of KTX2 and DDS outputs [default: rgba16f]; EXR outputs are always RGBA f32.
    #[arg(long, value_enum)]
    format: Option<FormatArg>,
    /// Layout of each level's image in EXR outputs and PNG previews (lat-long: 4N×2N in
    /// --latlong-convention) [default: horizontal-cross].
    #[arg(long, value_enum)]
    out_layout: Option<Layout>,
    /// Also write a tone-mapped 8-bit PNG of every level beside the output: <output>.level<k>.png.
    #[arg(long)]
    png: bool,
    /// PNG exposure in stops on top of the automatic one (level 0's log-average → 0.18) [default: 0].
    #[arg(long, value_name = "EV", allow_negative_numbers = true)]
    png_exposure: Option<f64>,
    /// Executor: auto = GPU if an adapter exists, else the CPU reference with a warning.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendChoice,
    /// Where to write the JSON report [default: beside the output, <output>.report.json].
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Print the plan and exit without baking.
    #[arg(long)]
    dry_run: bool,
    /// Largest value kept from the input; +Inf and anything above become this.
    #[arg(long, default_value_t = 1e8)]
    clamp: f32,
    /// Fail on negative input texels instead of setting them to 0.
    #[arg(long)]
    strict: bool,
    /// Also write diffuse irradiance from spherical harmonics: an E/π cube (multiply by albedo;
    /// container by extension) and the coefficients as <FILE>.sh.json. One input only.
    #[arg(long, value_name = "FILE")]
    irradiance: Option<PathBuf>,
    /// Face size of the --irradiance cube.
    #[arg(long, value_name = "N", default_value_t = 32)]
    irradiance_size: u32,
    /// Spherical-harmonic order of --irradiance: 2 (9 coefficients) or 4 (25, as cmft).
    #[arg(long, value_name = "ORDER", default_value_t = 2)]
    sh_order: u32,
    /// Longest one GPU submission should run, in milliseconds (work is batched by the
    /// throughput measured as the bake goes; well under the 2 s Windows driver watchdog).
    #[arg(long, value_name = "MS", default_value_t = 250.0)]
    max_ms_per_submit: f64,
}

#[derive(Args)]
struct TradeoffArgs {
    /// Input EXR [default: the bundled assets/default.exr].
    input: Option<PathBuf>,
    /// Face size of the cube.
    #[arg(long, default_value_t = 256)]
    size: u32,
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendChoice,
    #[command(flatten)]
    filter: FilterArgs,
    /// Where to write the plot.
    #[arg(short, long, default_value = "out/tradeoff.png")]
    output: PathBuf,
    /// Also write the rows (per level metrics included) as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Measure only these settings (names as in the table, comma-separated), e.g.
    /// "exact,pyramid K=1".
    #[arg(long, value_name = "NAMES")]
    only: Option<String>,
    /// Calibrate the pyramid error model instead: measure every EXR in this directory with
    /// pyramids of several K and print the constant C of error ≈ C / k².
    #[arg(long, value_name = "DIR")]
    calibrate: Option<PathBuf>,
}

#[derive(Args)]
struct BenchArgs {
    /// Input EXR [default: the bundled assets/default.exr].
    input: Option<PathBuf>,
    /// Face size of the benchmark cube.
    #[arg(long, default_value_t = 256)]
    size: u32,
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendChoice,
    /// Walk every level with this GPU schedule where it applies, to compare schedules
    /// [default: chosen per level]
    #[arg(long, value_enum)]
    schedule: Option<ScheduleChoice>,
    #[command(flatten)]
    filter: FilterArgs,
}

/// The GPU gather's schedules (`gpu::gather::Schedule`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum ScheduleChoice {
    /// One invocation per output texel.
    Texel,
    /// One invocation per 2×2 block of output texels, one walk and its loads shared.
    Quad,
    /// Eight invocations share one output texel's walk.
    Wide,
    /// Eight invocations share one 2×2 block's walk.
    WideQuad,
}

impl From<ScheduleChoice> for cubefilter::gpu::gather::Schedule {
    fn from(c: ScheduleChoice) -> Self {
        use cubefilter::gpu::gather::Schedule;
        match c {
            ScheduleChoice::Texel => Schedule::PerTexel,
            ScheduleChoice::Quad => Schedule::Quad,
            ScheduleChoice::Wide => Schedule::Wide,
            ScheduleChoice::WideQuad => Schedule::WideQuad,
        }
    }
}

#[derive(Args)]
struct PreviewArgs {
    /// Input EXR, as for `bake` [default: the bundled assets/default.exr].
    input: Option<PathBuf>,
    /// Output PNG.
    #[arg(short, long, default_value = "out/preview.png")]
    output: PathBuf,
    /// Face size of the cube made from a lat-long input [default: input height / 2].
    #[arg(long)]
    size: Option<u32>,
    /// Face sizes of the levels to show, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4,2")]
    level_sizes: Vec<u32>,
    /// Where the camera looks, x,y,z [default: the +X +Y +Z cube corner].
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,1,1",
        allow_hyphen_values = true
    )]
    look: Vec<f64>,
    /// Field of view, degrees.
    #[arg(long, default_value_t = 90.0)]
    fov: f64,
    /// Panel width and height in pixels.
    #[arg(long, default_value_t = 256)]
    panel: u32,
    /// Exposure in stops on top of the automatic one.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f64,
    /// Render the selective-blur demo instead: a row of spheres of roughness 0…1 lit by the
    /// bake, each pixel reading the level its roughness maps to (use with --preset ggx).
    #[arg(long)]
    spheres: bool,
    /// Number of spheres in the --spheres row.
    #[arg(long, default_value_t = 6)]
    sphere_count: u32,
    /// The bakes' filtering; "with fixup" uses --fixup, or pull-hermite where that is none.
    #[command(flatten)]
    filter: FilterArgs,
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendChoice,
}

fn settings(f: &FilterArgs) -> Settings {
    let mut s = match f.preset {
        Preset::Cubemapgen => Settings::cubemapgen(),
        Preset::Cmft => Settings::cmft(),
        Preset::Ggx => Settings::ggx(),
    };
    if let Some(k) = f.kernel {
        s.kernel = k;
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
            *lighting = f.lighting.unwrap_or(*lighting);
        }
        Schedule::Ggx { mapping, epsilon } => {
            *mapping = f.roughness_mapping.unwrap_or(*mapping);
            *epsilon = f.ggx_epsilon.unwrap_or(*epsilon);
        }
    }
    if f.levels.is_some() {
        s.levels = f.levels;
    }
    s.solid_angle_weighting = !f.no_solid_angle;
    if let Some(mode) = f.fixup {
        s.fixup.mode = mode;
    }
    if let Some(width) = f.fixup_width {
        s.fixup.width_texels = width;
    }
    s.source = f.source;
    if let Some(k) = f.min_kernel_texels {
        s.min_kernel_texels = k;
    }
    s.max_error = f.max_error;
    s.exclude_base |= f.exclude_base;
    s.pyramid_moments |= f.moments;
    s
}

/// Flags given for the other preset's schedule would be silently ignored: say so instead.
fn check_flags(f: &FilterArgs) -> Result<()> {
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

#[derive(Serialize)]
struct BakeReport<'a> {
    tool: String,
    adapter: String,
    input: &'a InputReport,
    output: String,
    format: &'static str,
    clamped_on_encode: u64,
    /// The container, format, ceiling, clamp count and previews in full.
    encode: &'a OutputReport,
    plan: &'a Plan,
    /// The roughness→level contract (also the KTX2 key `cubefilter.roughness`).
    roughness: &'a RoughnessContract,
    levels: &'a [LevelReport],
    total_milliseconds: f64,
}

fn progress_bar(levels: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(levels as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} level {pos}/{len} [{bar:30}] {elapsed} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}

/// One input of a bake and where its outputs go.
struct BakeJob {
    input: PathBuf,
    output: PathBuf,
    report: PathBuf,
}

/// The name an input gives its outputs: its file stem, without a {face} placeholder and the
/// separators around it ("sky_{face}.exr" → "sky").
fn output_stem(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().replace(bake::FACE_PATTERN, ""))
        .unwrap_or_default();
    let stem = stem.trim_matches(|c: char| c == '_' || c == '-' || c == '.' || c == ' ');
    if stem.is_empty() {
        "cube".into()
    } else {
        stem.into()
    }
}

/// Checks the flags that only make sense together and decides every output path before any
/// work, so that a mistake costs nothing and two inputs never write the same file.
fn bake_jobs(args: &BakeArgs) -> Result<Vec<BakeJob>> {
    let inputs: Vec<PathBuf> = if args.inputs.is_empty() {
        vec![PathBuf::from(DEFAULT_INPUT)]
    } else {
        args.inputs.clone()
    };
    if inputs.len() > 1 && args.out_dir.is_none() {
        return Err(Error::Settings(format!(
            "{} inputs need --out-dir DIR (-o names a single output)",
            inputs.len()
        )));
    }
    if inputs.len() > 1 && args.irradiance.is_some() {
        return Err(Error::Settings(
            "--irradiance names one file: bake one input with it".into(),
        ));
    }
    if !(args.sh_order == 2 || args.sh_order == 4) || args.irradiance_size == 0 {
        return Err(Error::Settings(format!(
            "--sh-order {} / --irradiance-size {}: the order is 2 or 4, the size at least 1",
            args.sh_order, args.irradiance_size
        )));
    }
    if inputs.len() > 1 && args.report.is_some() {
        return Err(Error::Settings(
            "--report names one file; with several inputs each report is written beside its output"
                .into(),
        ));
    }
    if args.container.is_some() && args.output.is_some() {
        return Err(Error::Settings(
            "--container applies to outputs cubefilter names (--out-dir); with -o the extension decides"
                .into(),
        ));
    }
    if args.face_names.len() != 6
        || args.face_names.iter().any(|n| n.is_empty())
        || (1..6).any(|i| args.face_names[..i].contains(&args.face_names[i]))
    {
        return Err(Error::Settings(format!(
            "--face-names needs six different, non-empty names for +X,-X,+Y,-Y,+Z,-Z; got {:?}",
            args.face_names
        )));
    }
    let container = args.container.unwrap_or(Container::Ktx2);
    let mut jobs: Vec<BakeJob> = Vec::with_capacity(inputs.len());
    for input in inputs {
        let output = match (&args.output, &args.out_dir) {
            (Some(output), _) => output.clone(),
            (None, Some(dir)) => {
                dir.join(format!("{}.{}", output_stem(&input), container.extension()))
            }
            (None, None) => PathBuf::from("out").join(format!(
                "{}.{}",
                output_stem(&input),
                container.extension()
            )),
        };
        let Some(output_container) = Container::of_path(&output) else {
            return Err(Error::Settings(format!(
                "{}: the output container follows the extension, which must be .dds, .ktx2 or .exr",
                output.display()
            )));
        };
        if args.format.is_some() && output_container == Container::Exr {
            return Err(Error::Settings(
                "--format applies to .ktx2 and .dds outputs; EXR outputs are always RGBA f32"
                    .into(),
            ));
        }
        if args.out_layout.is_some() && output_container != Container::Exr && !args.png {
            return Err(Error::Settings(
                "--out-layout applies to .exr outputs and --png previews".into(),
            ));
        }
        if let Some(earlier) = jobs.iter().find(|j| j.output == output) {
            return Err(Error::Settings(format!(
                "{} and {} would both write {}; rename one of them or bake them separately",
                earlier.input.display(),
                input.display(),
                output.display()
            )));
        }
        let report = args
            .report
            .clone()
            .unwrap_or_else(|| report_beside(&output));
        jobs.push(BakeJob {
            input,
            output,
            report,
        });
    }
    if args.png_exposure.is_some() && !args.png {
        return Err(Error::Settings("--png-exposure applies with --png".into()));
    }
    Ok(jobs)
}

/// Creates the directories the outputs go to, before any baking, so that an unwritable
/// destination fails at once rather than after the bake.
fn prepare_directories(jobs: &[BakeJob]) -> Result<()> {
    for path in jobs.iter().flat_map(|j| [&j.output, &j.report]) {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::Output {
                path: dir.to_owned(),
                reason: e.to_string(),
            })?;
        }
    }
    Ok(())
}

fn run_bake(args: BakeArgs) -> Result<()> {
    if !(args.max_ms_per_submit.is_finite() && args.max_ms_per_submit > 0.0) {
        return Err(Error::Settings(format!(
            "--max-ms-per-submit {} must be a positive number of milliseconds",
            args.max_ms_per_submit
        )));
    }
    check_flags(&args.filter)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let jobs = bake_jobs(&args)?;
    let mut face_names: [String; 6] = bake::DEFAULT_FACE_NAMES.map(String::from);
    face_names.clone_from_slice(&args.face_names);
    let load = LoadOptions {
        face_size: args.size,
        layout: args.layout,
        latlong_convention: args.latlong_convention,
        face_names,
        sanitize: SanitizeOptions {
            clamp_max: args.clamp,
            strict: args.strict,
        },
    };
    let outputs = OutputOptions {
        format: args
            .format
            .map_or(OutputFormat::Rgba16Float, FormatArg::format),
        image_layout: args.out_layout.unwrap_or(Layout::HorizontalCross),
        latlong_convention: args.latlong_convention,
        png: args.png,
        png_exposure_ev: args.png_exposure.unwrap_or(0.0),
        key_values: vec![],
    };

    if args.dry_run {
        for job in &jobs {
            let (base, input_report) = bake::load_input_with(&job.input, &load)?;
            let plan = Plan::new(base.face_size, &settings)?;
            println!(
                "input {} ({}×{} {}), cube {}²",
                job.input.display(),
                input_report.width,
                input_report.height,
                input_report.layout,
                base.face_size
            );
            print!("{}", plan.table());
        }
        return Ok(());
    }
    if let [job] = &jobs[..] {
        // A bad input fails before a directory is made or a device opened.
        let input = bake::load_input_with(&job.input, &load)?;
        prepare_directories(&jobs)?;
        let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?
            .with_max_ms_per_submit(args.max_ms_per_submit);
        let irradiance = args.irradiance.as_ref().map(|path| Irradiance {
            path: path.clone(),
            size: args.irradiance_size,
            order: args.sh_order,
        });
        return bake_one(
            job,
            input,
            &executor,
            &settings,
            &outputs,
            args.clamp,
            irradiance.as_ref(),
        );
    }
    prepare_directories(&jobs)?;
    // One executor for every input: the device and its pipelines are built once.
    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?
        .with_max_ms_per_submit(args.max_ms_per_submit);
    let mut failed = Vec::new();
    for job in &jobs {
        let result = bake::load_input_with(&job.input, &load).and_then(|input| {
            bake_one(job, input, &executor, &settings, &outputs, args.clamp, None)
        });
        if let Err(e) = result {
            eprintln!("error: {}: {e}", job.input.display());
            failed.push(job.input.display().to_string());
        }
    }
    println!(
        "baked {} of {} inputs on {}",
        jobs.len() - failed.len(),
        jobs.len(),
        executor.name()
    );
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!(
            "{} of {} inputs failed ({}); each other input's outputs were written",
            failed.len(),
            jobs.len(),
            failed.join(", ")
        )))
    }
}

/// Bakes and writes one loaded input. Every output (cube, previews, report) is staged first
/// and renamed into place together, so a failure anywhere leaves none of them.
/// Where and how to write diffuse irradiance beside a bake.
struct Irradiance {
    path: PathBuf,
    size: u32,
    order: u32,
}

fn bake_one(
    job: &BakeJob,
    (base, input_report): (CubeLevel, InputReport),
    executor: &Executor,
    settings: &Settings,
    outputs: &OutputOptions,
    clamp: f32,
    irradiance: Option<&Irradiance>,
) -> Result<()> {
    let plan = Plan::new(base.face_size, settings)?;
    let s = &input_report.sanitize;
    if s.changed_anything() {
        eprintln!(
            "sanitized input: {} NaN, {} +Inf, {} -Inf, {} negative (most negative {}), {} clamped to {}",
            s.nan, s.pos_inf, s.neg_inf, s.negative, s.most_negative, s.clamped, clamp
        );
    }
    eprintln!(
        "baking {} ({}² cube, {} levels) on {}",
        job.input.display(),
        base.face_size,
        plan.levels.len(),
        executor.name()
    );
    let start = Instant::now();
    let bar = progress_bar(plan.levels.len());
    let (cube, levels) = executor.bake(&base, &plan, &mut |l| {
        bar.set_message(format!("{}² done in {:.0} ms", l.face_size, l.milliseconds));
        bar.inc(1);
    })?;
    bar.finish_and_clear();

    let plan_json = serde_json::to_vec(&plan).map_err(|e| Error::Output {
        path: job.output.clone(),
        reason: e.to_string(),
    })?;
    let mut outputs = outputs.clone();
    let contract = plan.roughness_contract();
    let contract_json = serde_json::to_vec(&contract).map_err(|e| Error::Output {
        path: job.output.clone(),
        reason: e.to_string(),
    })?;
    outputs.key_values = vec![
        ("cubefilter.plan".to_string(), plan_json),
        ("cubefilter.roughness".to_string(), contract_json),
    ];
    let (mut staged, encoded) = bake::stage_outputs(&job.output, &cube, &outputs)?;
    let total_ms = start.elapsed().as_secs_f64() * 1e3;
    if encoded.clamped > 0 {
        eprintln!(
            "{} values past the {} ceiling were clamped",
            encoded.clamped, encoded.format
        );
    }
    let report = BakeReport {
        tool: format!("cubefilter {}", env!("CARGO_PKG_VERSION")),
        adapter: executor.name(),
        input: &input_report,
        output: job.output.display().to_string(),
        format: encoded.format,
        clamped_on_encode: encoded.clamped,
        encode: &encoded,
        plan: &plan,
        roughness: &contract,
        levels: &levels,
        total_milliseconds: total_ms,
    };
    let json = serde_json::to_vec_pretty(&report).map_err(|e| Error::Output {
        path: job.report.clone(),
        reason: e.to_string(),
    })?;
    staged.push(io::stage_file(&job.report, |w| {
        std::io::Write::write_all(w, &json)?;
        Ok(())
    })?);
    if let Some(irr) = irradiance {
        if let Some(dir) = irr.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::Output {
                path: dir.to_owned(),
                reason: e.to_string(),
            })?;
        }
        let (coefficients, cube) =
            cubefilter::sh::irradiance(executor, &base, irr.order, irr.size)?;
        let mut irr_outputs = outputs.clone();
        irr_outputs.png = false;
        irr_outputs.key_values.clear();
        let (files, _) = bake::stage_outputs(
            &irr.path,
            &cubefilter::Cubemap::from_level(cube),
            &irr_outputs,
        )?;
        staged.extend(files);
        let sh_path = irr.path.with_extension("sh.json");
        let sh_json =
            serde_json::to_vec_pretty(&coefficients.to_json()).map_err(|e| Error::Output {
                path: sh_path.clone(),
                reason: e.to_string(),
            })?;
        staged.push(io::stage_file(&sh_path, |w| {
            std::io::Write::write_all(w, &sh_json)?;
            Ok(())
        })?);
        println!(
            "irradiance: {} (E/π, SH order {}), {}",
            irr.path.display(),
            irr.order,
            sh_path.display()
        );
    }
    io::commit_all(staged)?;

    print!("{}", report::level_table(&levels));
    println!(
        "wrote {} ({}, {} levels) in {:.0} ms on {}",
        job.output.display(),
        encoded.format,
        cube.levels.len(),
        total_ms,
        executor.name()
    );
    for preview in &encoded.previews {
        println!("preview: {preview}");
    }
    println!("report: {}", job.report.display());
    Ok(())
}

fn report_beside(output: &Path) -> PathBuf {
    let mut name = output
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".report.json");
    output.with_file_name(name)
}

fn run_tradeoff(args: TradeoffArgs) -> Result<()> {
    use cubefilter::tradeoff;
    check_flags(&args.filter)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?;
    if let Some(dir) = &args.calibrate {
        return calibrate(dir, args.size, &settings, &executor);
    }
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT));
    let (base, _) = bake::load_input(&input, Some(args.size), &SanitizeOptions::default())?;
    let mut spread = tradeoff::spread(&settings);
    if let Some(only) = &args.only {
        let names: Vec<&str> = only.split(',').map(str::trim).collect();
        spread.retain(|(name, _)| names.contains(&name.as_str()));
        if spread.first().is_none_or(|(name, _)| name != "exact") {
            return Err(Error::Settings(
                "--only must include \"exact\", the reference every error is measured against"
                    .into(),
            ));
        }
    }
    eprintln!(
        "measuring {} settings on {} ({}² cube) on {}",
        spread.len(),
        input.display(),
        base.face_size,
        executor.name()
    );
    let storage_rows = [
        "exact".to_string(),
        tradeoff::pyramid_name(settings.min_kernel_texels),
    ];
    let rows = tradeoff::run(&executor, &base, &spread, &storage_rows, &mut |r| {
        eprintln!(
            "  {:<18} {:>8.0} ms  rel. L1 {:.2e}",
            r.name, r.milliseconds, r.overall.rel_l1
        )
    })?;
    println!(
        "cubefilter tradeoff: {} → {}² cube, {:?}, on {}",
        input.display(),
        base.face_size,
        settings.schedule,
        executor.name()
    );
    print!("{}", tradeoff::table(&rows));
    let name = input
        .file_stem()
        .map(|s| s.to_string_lossy().to_uppercase())
        .unwrap_or_default();
    tradeoff::plot(
        &rows,
        &args.output,
        &format!(
            "{name} {0}X{0} ON {1}",
            base.face_size,
            executor.name().to_uppercase()
        ),
    )?;
    println!("plot: {}", args.output.display());
    if let Some(path) = &args.json {
        let json = serde_json::to_vec_pretty(&rows).map_err(|e| Error::Output {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        io::write_atomically(path, |w| {
            std::io::Write::write_all(w, &json)?;
            Ok(())
        })?;
    }
    Ok(())
}

/// Fits the pyramid error model: for every map and K, each level's measured relative L1
/// against exact times k² (k = the kernel radius in texels of the pyramid level used).
fn calibrate(dir: &Path, size: u32, settings: &Settings, executor: &Executor) -> Result<()> {
    use cubefilter::plan::{Source, SourcePolicy};
    use cubefilter::tradeoff;
    let mut maps: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::Input {
            path: dir.to_owned(),
            reason: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("exr")))
        .collect();
    maps.sort();
    println!("| map | worst error·k² | at level | k | measured L1 |");
    println!("|---|---:|---:|---:|---:|");
    let mut worst_all = 0.0f64;
    for map in &maps {
        let (base, _) = bake::load_input(map, Some(size), &SanitizeOptions::default())?;
        let mut exact_settings = settings.clone();
        exact_settings.source = Some(SourcePolicy::Exact);
        exact_settings.max_error = None;
        let exact_plan = Plan::new(size, &exact_settings)?;
        let exact = executor.bake(&base, &exact_plan, &mut |_| {})?.0;
        let mut worst = (0.0f64, 0u32, 0.0f64, 0.0f64);
        for k in [0.7, 1.0, 1.5, 2.0, 3.0] {
            let mut s = exact_settings.clone();
            s.source = Some(SourcePolicy::Pyramid);
            s.min_kernel_texels = k;
            let plan = Plan::new(size, &s)?;
            let cube = executor.bake(&base, &plan, &mut |_| {})?.0;
            for (lp, (a, e)) in plan
                .levels
                .iter()
                .zip(cube.levels.iter().zip(&exact.levels))
            {
                if let Source::Pyramid(_) = lp.source {
                    let x = &exact_plan.levels[lp.level as usize];
                    let sigma =
                        cubefilter::plan::kernel_sigma(x.kernel, x.half_angle_rad, x.cosine_power);
                    let radius = sigma * lp.source_size as f64 / 2.0;
                    let err = tradeoff::level_metrics(a, e).rel_l1;
                    if err * radius * radius > worst.0 {
                        worst = (err * radius * radius, lp.level, radius, err);
                    }
                }
            }
        }
        worst_all = worst_all.max(worst.0);
        println!(
            "| {} | {:.4} | {} | {:.2} | {:.2e} |",
            map.file_name().unwrap_or_default().to_string_lossy(),
            worst.0,
            worst.1,
            worst.2,
            worst.3
        );
    }
    println!(
        "C (worst over maps) = {worst_all:.4}; the model uses {}",
        cubefilter::plan::pyramid_error_constant(
            settings.pyramid_moments && settings.kernel == cubefilter::plan::Kernel::CosinePower
        )
    );
    Ok(())
}

fn run_bench(args: BenchArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT));
    let (base, _) = bake::load_input(&input, Some(args.size), &SanitizeOptions::default())?;
    let settings = settings(&args.filter);
    let plan = Plan::new(base.face_size, &settings)?;
    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?
        .with_schedule(args.schedule.map(Into::into));
    // Time the bake, not the first-use compilation of its pipelines or its tables; one small
    // bake also warms the driver's first dispatches.
    executor.prepare(&plan);
    let small = bake::load_input(&input, Some(16), &SanitizeOptions::default())?.0;
    executor.bake(&small, &Plan::new(16, &settings)?, &mut |_| {})?;

    let start = Instant::now();
    let (_, levels) = executor.bake(&base, &plan, &mut |_| {})?;
    let wall = start.elapsed().as_secs_f64();
    println!(
        "cubefilter bench: {} → {}² cube, {} levels, {:?} on {}",
        input.display(),
        base.face_size,
        plan.levels.len(),
        settings.schedule,
        executor.name()
    );
    print!("{}", report::level_table(&levels));
    let inside: u64 = levels.iter().map(|l| l.texels_inside).sum();
    println!(
        "wall time {:.3} s (including readback), {:.3e} inside-cone texels/s",
        wall,
        inside as f64 / wall
    );
    Ok(())
}

fn run_preview(args: PreviewArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT));
    let settings = settings(&args.filter);
    settings.validate()?;
    if args.panel == 0 || args.panel > 4096 {
        return Err(Error::Settings(format!(
            "--panel {} is outside 1..=4096 pixels",
            args.panel
        )));
    }
    if !(args.fov > 0.0 && args.fov < 180.0) {
        return Err(Error::Settings(format!(
            "--fov {} is outside (0, 180) degrees",
            args.fov
        )));
    }
    let look = match args.look[..] {
        [x, y, z] => [x, y, z],
        _ => return Err(Error::Settings("--look takes three numbers, x,y,z".into())),
    };
    if look.iter().all(|&c| c == 0.0) || look.iter().any(|c| !c.is_finite()) {
        return Err(Error::Settings(
            "--look needs a finite, non-zero direction".into(),
        ));
    }
    let (base, _) = bake::load_input(&input, args.size, &SanitizeOptions::default())?;
    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?;
    if args.spheres {
        if args.sphere_count == 0 || args.sphere_count > 32 {
            return Err(Error::Settings(format!(
                "--sphere-count {} is outside 1..=32",
                args.sphere_count
            )));
        }
        let plan = Plan::new(base.face_size, &settings)?;
        let (cube, _) = executor.bake(&base, &plan, &mut |_| {})?;
        let exposure =
            cubefilter::preview::auto_exposure(&cube.levels[0]) * 2f64.powf(args.exposure);
        let picture =
            cubefilter::spheres::render(&cube, &plan, args.sphere_count, args.panel, exposure)?;
        picture.write_png(&args.output)?;
        println!(
            "wrote {} ({}×{}): spheres of roughness 0…1, {} levels of {}² on {}",
            args.output.display(),
            picture.width,
            picture.height,
            cube.levels.len(),
            base.face_size,
            executor.name()
        );
        return Ok(());
    }
    let options = cubefilter::preview::PreviewOptions {
        level_sizes: args.level_sizes.clone(),
        panel_px: args.panel,
        look,
        fov_deg: args.fov,
        exposure_ev: args.exposure,
    };
    eprintln!(
        "baking {} ({}² cube) with and without fixup on {}",
        input.display(),
        base.face_size,
        executor.name()
    );
    let (picture, levels) = cubefilter::preview::preview(&executor, &base, &settings, &options)?;
    picture.write_png(&args.output)?;
    println!("seam metric (largest / mean step across an edge, relative to the level mean):");
    for (size, stats) in cubefilter::preview::seam_table(&levels) {
        let [a, b, c] = stats.map(|s| format!("{:.4} / {:.4}", s.max_relative, s.mean_relative));
        println!("  {size}×{size}: no filtering {a}, filtered {b}, filtered + fixup {c}");
    }
    println!(
        "wrote {} ({}×{}): columns no filtering / filtered / filtered + fixup; per level, rows per-face sampler / seamless sampler",
        args.output.display(),
        picture.width,
        picture.height
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(a) => run_bake(a),
        Command::Bench(a) => run_bench(a),
        Command::Tradeoff(a) => run_tradeoff(a),
        Command::Preview(a) => run_preview(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
