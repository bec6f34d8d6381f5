//! `cubefilter`: a thin command line over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde::Serialize;

use cubefilter::bake::{self, BackendChoice, Executor, InputReport};
use cubefilter::io::{self, OutputFormat, SanitizeOptions};
use cubefilter::plan::{FixupMode, Kernel, Lighting, Plan, Schedule, Settings};
use cubefilter::report::{self, LevelReport};
use cubefilter::{Error, Result};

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
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum FormatArg {
    Rgba32f,
    Rgba16f,
}

#[derive(Args, Clone)]
struct FilterArgs {
    /// Filtering policy to start from; the flags below override its values.
    #[arg(long, value_enum, default_value = "cmft")]
    preset: Preset,
    /// Kernel fall-off [preset: cubemapgen → cosine, cmft → cosine-power].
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
    /// Number of output levels [cmft: 9; cubemapgen: full chain], clamped to log2(size)+1.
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
}

#[derive(Args)]
struct BakeArgs {
    /// Input EXR: a 2:1 lat-long map or a 4:3 horizontal cross [default: the bundled assets/default.exr].
    input: Option<PathBuf>,
    /// Output file; the container follows the extension (.ktx2 or .exr: one cross per level)
    /// [default: out/<input name>.ktx2].
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Face size of the cube made from a lat-long input [default: input height / 2].
    #[arg(long)]
    size: Option<u32>,
    #[command(flatten)]
    filter: FilterArgs,
    /// Texel format of the KTX2 output (values past f16's 65504 are clamped and counted).
    #[arg(long, value_enum, default_value = "rgba16f")]
    format: FormatArg,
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
    #[command(flatten)]
    filter: FilterArgs,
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
    s
}

/// Flags given for the other preset's schedule would be silently ignored: say so instead.
fn check_flags(f: &FilterArgs) -> Result<()> {
    let cubemapgen_only = f.base_angle.is_some() || f.mip_angle.is_some() || f.mip_scale.is_some();
    let cmft_only = f.gloss_scale.is_some() || f.gloss_bias.is_some() || f.lighting.is_some();
    match f.preset {
        Preset::Cmft if cubemapgen_only => Err(Error::Settings(
            "--base-angle, --mip-angle and --mip-scale belong to --preset cubemapgen".into(),
        )),
        Preset::Cubemapgen if cmft_only => Err(Error::Settings(
            "--gloss-scale, --gloss-bias and --lighting belong to --preset cmft".into(),
        )),
        _ => Ok(()),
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
    plan: &'a Plan,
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

fn run_bake(args: BakeArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT));
    let settings = settings(&args.filter);
    settings.validate()?;
    let sanitize = SanitizeOptions {
        clamp_max: args.clamp,
        strict: args.strict,
    };
    let (base, input_report) = bake::load_input(&input, args.size, &sanitize)?;
    let plan = Plan::new(base.face_size, &settings)?;
    if args.dry_run {
        println!(
            "input {} ({}×{} {}), cube {}²",
            input.display(),
            input_report.width,
            input_report.height,
            input_report.layout,
            base.face_size
        );
        print!("{}", plan.table());
        return Ok(());
    }
    let output = args.output.clone().unwrap_or_else(|| {
        let stem = input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "cube".into());
        PathBuf::from("out").join(format!("{stem}.ktx2"))
    });
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_lowercase);
    if !matches!(ext.as_deref(), Some("ktx2") | Some("exr")) {
        return Err(Error::Settings(format!(
            "{}: the output container follows the extension, which must be .ktx2 or .exr",
            output.display()
        )));
    }
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::Output {
            path: dir.to_owned(),
            reason: e.to_string(),
        })?;
    }
    let s = &input_report.sanitize;
    if s.changed_anything() {
        eprintln!(
            "sanitized input: {} NaN, {} +Inf, {} -Inf, {} negative (most negative {}), {} clamped to {}",
            s.nan, s.pos_inf, s.neg_inf, s.negative, s.most_negative, s.clamped, args.clamp
        );
    }

    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?;
    eprintln!(
        "baking {} ({}² cube, {} levels) on {}",
        input.display(),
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

    let format = match args.format {
        FormatArg::Rgba32f => OutputFormat::Rgba32Float,
        FormatArg::Rgba16f => OutputFormat::Rgba16Float,
    };
    let (format_name, clamped) = if ext.as_deref() == Some("exr") {
        io::write_exr_levels(&output, &cube)?;
        ("rgba32f", 0)
    } else {
        let plan_json = serde_json::to_vec(&plan).map_err(|e| Error::Output {
            path: output.clone(),
            reason: e.to_string(),
        })?;
        let stats = io::write_ktx2(
            &output,
            &cube,
            format,
            &[("cubefilter.plan".to_string(), plan_json)],
        )?;
        (format.name(), stats.clamped)
    };
    let total_ms = start.elapsed().as_secs_f64() * 1e3;
    if clamped > 0 {
        eprintln!("{clamped} values past the {format_name} ceiling were clamped");
    }
    print!("{}", report::level_table(&levels));
    println!(
        "wrote {} ({format_name}, {} levels) in {:.0} ms on {}",
        output.display(),
        cube.levels.len(),
        total_ms,
        executor.name()
    );

    let report_path = args
        .report
        .clone()
        .unwrap_or_else(|| report_beside(&output));
    let report = BakeReport {
        tool: format!("cubefilter {}", env!("CARGO_PKG_VERSION")),
        adapter: executor.name(),
        input: &input_report,
        output: output.display().to_string(),
        format: format_name,
        clamped_on_encode: clamped,
        plan: &plan,
        levels: &levels,
        total_milliseconds: total_ms,
    };
    let json = serde_json::to_vec_pretty(&report).map_err(|e| Error::Output {
        path: report_path.clone(),
        reason: e.to_string(),
    })?;
    io::write_atomically(&report_path, |w| {
        std::io::Write::write_all(w, &json)?;
        Ok(())
    })?;
    println!("report: {}", report_path.display());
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

fn run_bench(args: BenchArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT));
    let (base, _) = bake::load_input(&input, Some(args.size), &SanitizeOptions::default())?;
    let settings = settings(&args.filter);
    let plan = Plan::new(base.face_size, &settings)?;
    let executor = Executor::new(args.backend, &mut |w| eprintln!("warning: {w}"))?;
    // Warm up: the first dispatches of a pipeline pay for driver-side compilation.
    let warm = Plan::new(16, &settings)?;
    let small = bake::load_input(&input, Some(16), &SanitizeOptions::default())?.0;
    executor.bake(&small, &warm, &mut |_| {})?;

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
