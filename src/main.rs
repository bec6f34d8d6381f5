//! `cubefilter`: a thin command line over the library. Flags live in `cli/` (clap types stay on
//! the binary side); every command is a call into `cubefilter::job`, and this file prints.

mod cli;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;

use cli::args::{check_flags, settings, BakeArgs, BenchArgs, Cli, Command, PreviewArgs, TradeoffArgs};
use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::io::{self, Layout, OutputFormat, SanitizeOptions};
use cubefilter::job::{
    self, bench, calibrate, tradeoff, BakeEvent, BakeJob, Destinations, IrradianceOptions,
    LoadOptions, OutputOptions,
};
use cubefilter::pictures::{preview, spheres, tone};
use cubefilter::plan::{pyramid_error_constant, Kernel, Plan, Settings};
use cubefilter::report::level_table;
use cubefilter::{Error, Result};

/// The input baked when none is given (see assets/README.md).
const DEFAULT_INPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.exr");

/// The executor for `backend`, warnings to stderr.
fn executor(backend: cli::values::BackendArg, options: GpuOptions) -> Result<Box<dyn Executor>> {
    job::executor(backend.into(), options, &mut |w| eprintln!("warning: {w}"))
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
    if !(args.max_ms_per_submit.is_finite() && args.max_ms_per_submit > 0.0) {
        return Err(Error::Settings(format!(
            "--max-ms-per-submit {} must be a positive number of milliseconds",
            args.max_ms_per_submit
        )));
    }
    check_flags(&args.filter)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    if !(args.sh_order == 2 || args.sh_order == 4) || args.irradiance_size == 0 {
        return Err(Error::Settings(format!(
            "--sh-order {} / --irradiance-size {}: the order is 2 or 4, the size at least 1",
            args.sh_order, args.irradiance_size
        )));
    }
    let destinations = Destinations {
        inputs: args.inputs.clone(),
        output: args.output.clone(),
        out_dir: args.out_dir.clone(),
        container: args.container.map(Into::into),
        report: args.report.clone(),
        irradiance: args.irradiance.is_some(),
        format: args.format.is_some(),
        out_layout: args.out_layout.is_some(),
        png: args.png,
        png_exposure: args.png_exposure.is_some(),
    };
    let jobs = job::plan_jobs(&destinations, Path::new(DEFAULT_INPUT))?;
    if args.face_names.len() != 6
        || args.face_names.iter().any(|n| n.is_empty())
        || (1..6).any(|i| args.face_names[..i].contains(&args.face_names[i]))
    {
        return Err(Error::Settings(format!(
            "--face-names needs six different, non-empty names for +X,-X,+Y,-Y,+Z,-Z; got {:?}",
            args.face_names
        )));
    }
    let mut face_names: [String; 6] = job::input::DEFAULT_FACE_NAMES.map(String::from);
    face_names.clone_from_slice(&args.face_names);
    let load = LoadOptions {
        face_size: args.size,
        layout: args.layout.map(Into::into),
        latlong_convention: args.latlong_convention.into(),
        face_names,
        sanitize: SanitizeOptions {
            clamp_max: args.clamp,
            strict: args.strict,
        },
    };
    let outputs = OutputOptions {
        format: args.format.map_or(OutputFormat::Rgba16Float, Into::into),
        image_layout: args.out_layout.map_or(Layout::HorizontalCross, Into::into),
        latlong_convention: args.latlong_convention.into(),
        png: args.png,
        png_exposure_ev: args.png_exposure.unwrap_or(0.0),
        key_values: vec![],
    };
    if args.dry_run {
        for job in &jobs {
            let (base, input) = job::load_input_with(&job.input, &load)?;
            let plan = Plan::new(base.face_size, &settings)?;
            println!(
                "input {} ({}×{} {}), cube {}²",
                job.input.display(),
                input.width,
                input.height,
                input.layout,
                base.face_size
            );
            print!("{}", plan.table());
        }
        return Ok(());
    }
    let gpu_options = GpuOptions {
        max_ms_per_submit: args.max_ms_per_submit,
        ..GpuOptions::default()
    };
    let ctx = BakeContext {
        settings: &settings,
        outputs: &outputs,
        clamp: args.clamp,
    };
    if let [job] = &jobs[..] {
        // A bad input fails before a directory is made or a device opened.
        let input = job::load_input_with(&job.input, &load)?;
        job::bake::prepare_directories(&jobs)?;
        let executor = executor(args.backend, gpu_options)?;
        let irradiance = args.irradiance.as_ref().map(|path| IrradianceOptions {
            path: path.clone(),
            size: args.irradiance_size,
            order: args.sh_order,
        });
        return bake_and_print(job, input, executor.as_ref(), &ctx, irradiance.as_ref());
    }
    job::bake::prepare_directories(&jobs)?;
    // One executor for every input: the device and its pipelines are built once.
    let executor = executor(args.backend, gpu_options)?;
    let mut failed = Vec::new();
    for job in &jobs {
        let result = job::load_input_with(&job.input, &load)
            .and_then(|input| bake_and_print(job, input, executor.as_ref(), &ctx, None));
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

/// What every input of one `bake` shares.
struct BakeContext<'a> {
    settings: &'a Settings,
    outputs: &'a OutputOptions,
    clamp: f32,
}

/// Bakes one loaded input through the job layer, with a progress bar, and prints the result.
fn bake_and_print(
    job: &BakeJob,
    input: (cubefilter::CubeLevel, job::InputReport),
    executor: &dyn Executor,
    ctx: &BakeContext,
    irradiance: Option<&IrradianceOptions>,
) -> Result<()> {
    let s = input.1.sanitize;
    let face_size = input.0.face_size;
    let mut bar: Option<indicatif::ProgressBar> = None;
    let outcome = job::bake_one(job, input, executor, ctx.settings, ctx.outputs, irradiance, &mut |e| {
        match e {
            BakeEvent::Start { plan, executor } => {
                if s.changed_anything() {
                    eprintln!(
                        "sanitized input: {} NaN, {} +Inf, {} -Inf, {} negative (most negative {}), {} clamped to {}",
                        s.nan, s.pos_inf, s.neg_inf, s.negative, s.most_negative, s.clamped, ctx.clamp
                    );
                }
                eprintln!(
                    "baking {} ({face_size}² cube, {} levels) on {executor}",
                    job.input.display(),
                    plan.levels.len(),
                );
                bar = Some(progress_bar(plan.levels.len()));
            }
            BakeEvent::Level(l) => {
                if let Some(bar) = &bar {
                    bar.set_message(format!("{}² done in {:.0} ms", l.face_size, l.milliseconds));
                    bar.inc(1);
                }
            }
        }
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let outcome = outcome?;
    let report = &outcome.report;
    if report.encode.clamped > 0 {
        eprintln!(
            "{} values past the {} ceiling were clamped",
            report.encode.clamped, report.encode.format
        );
    }
    if let (Some((cube, sh)), Some(irr)) = (&outcome.irradiance, irradiance) {
        println!(
            "irradiance: {} (E/π, SH order {}), {}",
            cube.display(),
            irr.order,
            sh.display()
        );
    }
    print!("{}", level_table(&report.levels));
    println!(
        "wrote {} ({}, {} levels) in {:.0} ms on {}",
        job.output.display(),
        report.encode.format,
        report.levels.len(),
        report.total_milliseconds,
        report.adapter
    );
    for preview in &report.encode.previews {
        println!("preview: {preview}");
    }
    println!("report: {}", job.report.display());
    Ok(())
}

fn input_or_default(input: &Option<PathBuf>) -> PathBuf {
    input.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT))
}

fn run_tradeoff(args: TradeoffArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let executor = executor(args.backend, GpuOptions::default())?;
    if let Some(dir) = &args.calibrate {
        return run_calibrate(dir, args.size, &settings, executor.as_ref());
    }
    let input = input_or_default(&args.input);
    let (base, _) = job::load_input(&input, Some(args.size), &SanitizeOptions::default())?;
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
    let rows = tradeoff::run(executor.as_ref(), &base, &spread, &storage_rows, &mut |r| {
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
    let title = format!(
        "{name} {0}X{0} ON {1}",
        base.face_size,
        executor.name().to_uppercase()
    );
    cubefilter::pictures::plot::plot(&tradeoff::plot_points(&rows), &args.output, &title)?;
    println!("plot: {}", args.output.display());
    if let Some(path) = &args.json {
        let json = job::output::pretty_json(&rows, path)?;
        io::write_atomically(path, |w| {
            std::io::Write::write_all(w, &json)?;
            Ok(())
        })?;
    }
    Ok(())
}

/// Prints the pyramid error model's fit over the maps of `dir` (see `job::calibrate`).
fn run_calibrate(dir: &Path, size: u32, settings: &Settings, executor: &dyn Executor) -> Result<()> {
    println!("| map | worst error·k² | at level | k | measured L1 |");
    println!("|---|---:|---:|---:|---:|");
    let mut worst_all = 0.0f64;
    for map in calibrate::maps_in(dir)? {
        let row = calibrate::calibrate_map(&map, size, settings, executor)?;
        worst_all = worst_all.max(row.error_k2);
        println!(
            "| {} | {:.4} | {} | {:.2} | {:.2e} |",
            row.map, row.error_k2, row.level, row.k, row.error
        );
    }
    let moments = settings.pyramid_moments && settings.kernel == Kernel::CosinePower;
    println!(
        "C (worst over maps) = {worst_all:.4}; the model uses {}",
        pyramid_error_constant(moments)
    );
    Ok(())
}

fn run_bench(args: BenchArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = input_or_default(&args.input);
    let (base, _) = job::load_input(&input, Some(args.size), &SanitizeOptions::default())?;
    let settings = settings(&args.filter);
    let options = GpuOptions {
        schedule: args.schedule.map(Into::into),
        ..GpuOptions::default()
    };
    let executor = executor(args.backend, options)?;
    let result = bench::bench(executor.as_ref(), &input, &base, &settings)?;
    println!(
        "cubefilter bench: {} → {}² cube, {} levels, {:?} on {}",
        input.display(),
        base.face_size,
        result.plan.levels.len(),
        settings.schedule,
        executor.name()
    );
    print!("{}", level_table(&result.levels));
    let inside: u64 = result.levels.iter().map(|l| l.texels_inside).sum();
    println!(
        "wall time {:.3} s (including readback), {:.3e} inside-cone texels/s",
        result.wall_s,
        inside as f64 / result.wall_s
    );
    Ok(())
}

fn run_preview(args: PreviewArgs) -> Result<()> {
    check_flags(&args.filter)?;
    let input = input_or_default(&args.input);
    let settings = settings(&args.filter);
    settings.validate()?;
    let options = preview_options(&args)?;
    let (base, _) = job::load_input(&input, args.size, &SanitizeOptions::default())?;
    let executor = executor(args.backend, GpuOptions::default())?;
    if args.spheres {
        if args.sphere_count == 0 || args.sphere_count > 32 {
            return Err(Error::Settings(format!(
                "--sphere-count {} is outside 1..=32",
                args.sphere_count
            )));
        }
        let plan = Plan::new(base.face_size, &settings)?;
        let (cube, _) = executor.bake(&base, &plan, &mut |_| {})?;
        let exposure = tone::auto_exposure(&cube.levels[0]) * 2f64.powf(args.exposure);
        let picture = spheres::render(&cube, &plan, args.sphere_count, args.panel, exposure)?;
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
    eprintln!(
        "baking {} ({}² cube) with and without fixup on {}",
        input.display(),
        base.face_size,
        executor.name()
    );
    let (picture, levels) = preview::preview(executor.as_ref(), &base, &settings, &options)?;
    picture.write_png(&args.output)?;
    println!("seam metric (largest / mean step across an edge, relative to the level mean):");
    for (size, stats) in preview::seam_table(&levels) {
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

/// The preview's camera and panels, checked.
fn preview_options(args: &PreviewArgs) -> Result<preview::PreviewOptions> {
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
    Ok(preview::PreviewOptions {
        level_sizes: args.level_sizes.clone(),
        panel_px: args.panel,
        look,
        fov_deg: args.fov,
        exposure_ev: args.exposure,
    })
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
