//! `cubefilter bake`: flags to job options, a progress bar, the printed result.
use std::path::Path;

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::io::{Layout, OutputFormat, SanitizeOptions};
use cubefilter::job::{
    self, BakeEvent, BakeJob, Destinations, IrradianceOptions, LoadOptions, OutputOptions,
};
use cubefilter::plan::{Plan, Settings};
use cubefilter::report::level_table;
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, BakeArgs};
use super::{executor, DEFAULT_INPUT};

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

pub(crate) fn run_bake(args: BakeArgs) -> Result<()> {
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
    let (load, outputs) = load_and_output_options(&args)?;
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

/// How `bake` reads its inputs and writes its outputs, from its flags.
fn load_and_output_options(args: &BakeArgs) -> Result<(LoadOptions, OutputOptions)> {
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
        level_captions: vec![],
        key_values: vec![],
    };
    Ok((load, outputs))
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
    let outcome = job::bake_one(
        job,
        input,
        executor,
        ctx.settings,
        ctx.outputs,
        irradiance,
        &mut |e| match e {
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
        },
    );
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
