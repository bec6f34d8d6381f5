//! `cubefilter bake`: flags to job options, a progress bar, the printed result.
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use cubefilter::exec::Executor;
use cubefilter::gpu::{GpuOptions, MemoryPlan};
use cubefilter::io::{self, LatLongConvention, Layout, OutputFormat, SanitizeOptions};
use cubefilter::job::accuracy::CheckEvent;
use cubefilter::job::{
    self, BakeEvent, BakeJob, Destinations, IrradianceOptions, LoadOptions, Loaded, OutputOptions,
    Timings,
};
use cubefilter::plan::{Plan, Settings};
use cubefilter::report::{accuracy_table, level_table, level_warnings, LevelReport};
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, BakeArgs, FilterUse};
use super::values::{value_name, BackendArg, LayoutArg};
use super::{check_gpu_flag, default_input_for, executor};

/// Steps of the progress bar per level.
const STEPS: u64 = 1000;

/// How a bake shows its progress: a bar that moves with every GPU submission on a terminal,
/// one line per finished level where stderr is not one (CI logs).
struct Feedback {
    bar: Option<indicatif::ProgressBar>,
    levels: u32,
}

impl Feedback {
    fn start(levels: usize) -> Feedback {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(levels as u64 * STEPS);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} [{bar:30}] {elapsed} {msg}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            bar
        });
        Feedback {
            bar,
            levels: levels as u32,
        }
    }

    fn work(&self, level: u32, fraction: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(
                level as u64 * STEPS + (fraction.clamp(0.0, 1.0) * STEPS as f64) as u64,
            );
            bar.set_message(format!("level {}/{}", level + 1, self.levels));
        }
    }

    fn level(&self, l: &LevelReport) {
        let mut line = format!(
            "level {}/{}: {}² done in {:.0} ms",
            l.level + 1,
            self.levels,
            l.face_size,
            l.milliseconds
        );
        if let Some(device) = l.device_milliseconds {
            line += &format!(" ({device:.0} ms on the device)");
        }
        match &self.bar {
            Some(bar) => {
                // The next level's gather may have moved the bar on already.
                bar.set_position(bar.position().max((l.level as u64 + 1) * STEPS));
                bar.set_message(line);
            }
            None => eprintln!("{line}"),
        }
    }

    /// A line about the bake beside the levels (checks, refinements).
    fn note(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.set_message(line.to_string()),
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// `origin`: when the process started, where its whole-process timings start.
pub(crate) fn run_bake(args: BakeArgs, origin: Instant) -> Result<()> {
    check_flags(&args.filter, FilterUse::Bake)?;
    let mut settings = settings(&args.filter);
    settings.check_accuracy = !args.no_check;
    settings.validate()?;
    let max_ms_per_submit = check_bake_flags(&args)?;
    let (load, outputs) = load_and_output_options(&args);
    let destinations = destinations(&args, &load);
    let jobs = job::plan_jobs(&destinations, &default_input_for(&args.inputs)?)?;
    check_latlong_convention(&args, &jobs)?;
    if args.dry_run {
        // From the headers alone: no pixel is decoded or resampled, at any --size.
        for job in &jobs {
            let input = job::input::probe_input(&job.input, &load)?;
            let plan = Plan::first_choice(input.face_size, &settings)?;
            println!(
                "input {} ({}×{} {}), cube {}²",
                job.input.display(),
                input.width,
                input.height,
                input.layout,
                input.face_size
            );
            println!("{}", MemoryPlan::new(&plan));
            // No device is opened for a dry run: its buffers are not counted in host memory
            // even on a CPU adapter.
            let runs = job::memory::Runs {
                reference: matches!(args.backend, BackendArg::Cpu),
                device_in_host: false,
            };
            println!("{}", job::memory::HostMemory::new(&input, &plan, runs));
            print!("{}", plan.table());
            if plan.levels.iter().any(job::accuracy::is_approximate) {
                println!("{}", MEASURED_NOTE);
            }
        }
        return Ok(());
    }
    let gpu_options = GpuOptions {
        max_ms_per_submit: max_ms_per_submit.unwrap_or(GpuOptions::default().max_ms_per_submit),
        ..GpuOptions::default()
    };
    let gpu_flag = max_ms_per_submit.map(|ms| format!("--max-ms-per-submit {ms}"));
    let ctx = BakeContext {
        settings: &settings,
        outputs: &outputs,
        clamp: args.clamp,
    };
    if let [job] = &jobs[..] {
        // A bad header fails before a device is opened, and the host memory is checked before
        // any pixel is decoded; the device opens and builds the plan's pipelines on another
        // thread while the input loads and resamples. One input builds each pipeline for
        // itself alone, so on lavapipe its small levels are made on the host where that saves
        // one; a batch builds it once for all its maps.
        let gpu_options = single_input(gpu_options);
        let mut timings = Timings::since(origin);
        timings.record("start", origin.elapsed().as_secs_f64() * 1e3);
        let open = || executor(args.backend, gpu_options, gpu_flag.as_deref());
        let cpu = args.backend == BackendArg::Cpu;
        let irradiance = irradiance_options(&args);
        let (executor, mut input) = job::open_while_loading(
            open,
            &job.input,
            &load,
            &settings,
            irradiance.as_ref(),
            cpu,
            timings,
        )?;
        let created = input
            .timings
            .time("directories", || job::bake::prepare_directories(&jobs))?;
        let result = bake_and_print(job, input, executor.as_ref(), &ctx, irradiance.as_ref());
        if result.is_err() {
            created.remove_empty();
        }
        leave_for_exit(executor);
        return result.map(|_| ());
    }
    let created = job::bake::prepare_directories(&jobs)?;
    // One executor for every input: the device and its pipelines are built once.
    let opened = Instant::now();
    let result = executor(args.backend, gpu_options, gpu_flag.as_deref()).and_then(|executor| {
        let device_ms = opened.elapsed().as_secs_f64() * 1e3;
        let baked = bake_all(&jobs, &load, executor.as_ref(), &ctx, (origin, device_ms));
        leave_for_exit(executor);
        baked
    });
    if result.is_err() {
        created.remove_empty();
    }
    result
}

/// `options` for a run that bakes one input: its small levels made on the host where that
/// leaves a pipeline unbuilt (`GpuOptions::host_levels`, on a CPU adapter).
pub(crate) fn single_input(options: GpuOptions) -> GpuOptions {
    GpuOptions {
        host_levels: Some(cubefilter::reference::host_level),
        ..options
    }
}

/// Saves what the executor caches for later runs and leaves the rest to the process's exit:
/// `bake` returns to `main` right after, and tearing the device down first (lavapipe freeing
/// its memory and joining its threads) cost 5–11 ms a run.
fn leave_for_exit(executor: Box<dyn Executor>) {
    executor.save_caches();
    std::mem::forget(executor);
}

/// Where `bake`'s outputs go, for `job::plan_jobs`.
fn destinations(args: &BakeArgs, load: &LoadOptions) -> Destinations {
    Destinations {
        inputs: args.inputs.clone(),
        output: args.output.clone(),
        out_dir: args.out_dir.clone(),
        container: args.container.map(Into::into),
        report: args.report.clone(),
        irradiance: args.irradiance.clone(),
        format: args.format.is_some(),
        out_layout: args.out_layout.is_some(),
        png: args.png,
        png_exposure: args.png_exposure.is_some(),
        face_names: Some(load.face_names.clone()),
    }
}

/// The irradiance cube `--irradiance` asks for, with its size and SH order (defaults where
/// not given).
fn irradiance_options(args: &BakeArgs) -> Option<IrradianceOptions> {
    args.irradiance.as_ref().map(|path| IrradianceOptions {
        path: path.clone(),
        size: args.irradiance_size.unwrap_or(DEFAULT_IRRADIANCE_SIZE),
        order: args.sh_order.unwrap_or(DEFAULT_SH_ORDER),
    })
}

/// Bakes every job on one executor, each input's failure reported and the others still baked;
/// `(origin, device_ms)`: when the process started and how long the executor took to open.
fn bake_all(
    jobs: &[BakeJob],
    load: &LoadOptions,
    executor: &dyn Executor,
    ctx: &BakeContext,
    (origin, device_ms): (Instant, f64),
) -> Result<()> {
    let mut failed = Vec::new();
    let mut per_map = Vec::new();
    for job in jobs {
        let mut timings = Timings::default();
        let result = timings
            .time("preflight", || {
                job::memory::preflight(&job.input, load, ctx.settings, executor)
            })
            .and_then(|shape| Plan::first_choice(shape.face_size, ctx.settings))
            // Builds only what an earlier input's plan did not.
            .and_then(|plan| timings.time("pipelines", || job::check::prepare(executor, &plan)))
            .and_then(|_| job::load_input_timed(&job.input, load, &mut timings))
            .and_then(|(base, report)| {
                let input = Loaded {
                    base,
                    report,
                    timings,
                };
                bake_and_print(job, input, executor, ctx, None)
            });
        match result {
            Ok(timings) => per_map.push(timings.total_milliseconds),
            Err(e) => {
                eprintln!("error: {}: {e}", job.input.display());
                failed.push(job.input.display().to_string());
            }
        }
    }
    println!(
        "baked {} of {} inputs on {}",
        jobs.len() - failed.len(),
        jobs.len(),
        executor.name()
    );
    println!("{}", batch_summary(&per_map, origin, device_ms));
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

/// "12 maps in 39.1 s: device opened once in 54 ms; per map 3.26 s on average (median 3.20 s,
/// first 3.51 s, which built the pipelines)".
fn batch_summary(per_map_ms: &[f64], origin: Instant, device_ms: f64) -> String {
    let whole_s = origin.elapsed().as_secs_f64();
    let Some(first) = per_map_ms.first() else {
        return format!("no map baked in {whole_s:.2} s");
    };
    let mut sorted = per_map_ms.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    format!(
        "{} maps in {whole_s:.2} s: device opened once in {device_ms:.0} ms; per map {:.3} s on \
         average of the whole run (median {:.3} s, first {:.3} s, which built the pipelines)",
        per_map_ms.len(),
        whole_s / per_map_ms.len() as f64,
        median / 1e3,
        first / 1e3
    )
}

/// The line a check or a refinement prints.
fn check_line(c: &CheckEvent) -> String {
    match *c {
        CheckEvent::Round { round, levels } => format!(
            "checking {levels} pyramid level{} against exact gathers{}",
            if levels == 1 { "" } else { "s" },
            if round > 0 { " again" } else { "" }
        ),
        CheckEvent::Refine {
            level,
            bound,
            target,
            from,
            to,
            patch_share,
        } => {
            let what = match patch_share {
                Some(share) => format!(
                    "{:.1} % of it (the tiles where the check found its error)",
                    100.0 * share
                ),
                None => "it".to_string(),
            };
            format!(
                "mip level {level}: measured bound {bound:.2e} > {target} from {from}: baking {what} again from {to}"
            )
        }
    }
}

/// What `--dry-run` adds under a plan with pyramid levels: the prediction is the model's, the
/// bake measures.
const MEASURED_NOTE: &str = "pred. err is the error model's (the worst of the bundled maps); the bake measures each pyramid level's error on the scene by exact gathers at a sample of its texels, reports it, and with --max-error bakes a level that misses again from a finer source (first only the tiles where its check found the error)";

/// `--irradiance-size` unless given.
const DEFAULT_IRRADIANCE_SIZE: u32 = 32;
/// `--sh-order` unless given.
const DEFAULT_SH_ORDER: u32 = 2;

/// The bake-only flags' ranges, and the ones that would change nothing in this combination
/// (the filter flags are `check_flags`'s, the outputs `job::plan_jobs`'s); returns
/// `--max-ms-per-submit` where given.
fn check_bake_flags(args: &BakeArgs) -> Result<Option<f64>> {
    let bad = |m: String| Err(Error::Settings(m));
    if let Some(ms) = args.max_ms_per_submit {
        if !(ms.is_finite() && ms > 0.0) {
            return bad(format!(
                "--max-ms-per-submit {ms} must be a positive number of milliseconds"
            ));
        }
        check_gpu_flag(args.backend, &format!("--max-ms-per-submit {ms}"))?;
    }
    if let Some(order) = args.sh_order.filter(|o| !(*o == 2 || *o == 4)) {
        return bad(format!("--sh-order {order} must be 2 or 4"));
    }
    if let Some(size) = args.irradiance_size {
        let max = job::irradiance::MAX_IRRADIANCE_SIZE;
        if !(1..=max).contains(&size) {
            return bad(format!(
                "--irradiance-size {size} must be 1..={max} (irradiance is smooth: 32 is the default)"
            ));
        }
    }
    if args.irradiance.is_none() {
        let given = [
            args.sh_order.map(|_| "--sh-order"),
            args.irradiance_size.map(|_| "--irradiance-size"),
        ];
        if let Some(flag) = given.into_iter().flatten().next() {
            return bad(format!(
                "{flag} shapes the --irradiance output: add --irradiance FILE or leave {flag} out"
            ));
        }
    }
    if let Some(names) = &args.face_names {
        if names.len() != 6
            || names.iter().any(|n| n.is_empty())
            || (1..6).any(|i| names[..i].contains(&names[i]))
        {
            return bad(format!(
                "--face-names needs six different, non-empty names for +X,-X,+Y,-Y,+Z,-Z; got {}",
                names.join(",")
            ));
        }
    }
    if args.face_names.is_some() && !args.inputs.iter().any(|i| job::input::is_face_pattern(i)) {
        return bad(format!(
            "--face-names says what {} in an input becomes, and no input has one: name the six \
             face files as sky_{}.exr or leave --face-names out",
            job::input::FACE_PATTERN,
            job::input::FACE_PATTERN
        ));
    }
    Ok(args.max_ms_per_submit)
}

/// `--latlong-convention` reads lat-long inputs and writes `--out-layout latlong`: where no
/// input is one (as the files' headers say) and no output is written so, it would change
/// nothing. Inputs that cannot be probed are left to the load to report.
fn check_latlong_convention(args: &BakeArgs, jobs: &[BakeJob]) -> Result<()> {
    let Some(convention) = args.latlong_convention else {
        return Ok(());
    };
    if args.out_layout == Some(LayoutArg::LatLong) {
        return Ok(());
    }
    let maybe_latlong = |input: &Path| match args.layout {
        Some(layout) => layout == LayoutArg::LatLong,
        None if job::input::is_face_pattern(input) => false,
        None => match io::probe_layout(input) {
            Ok(layout) => layout == Some(Layout::LatLong),
            // The load reports it, in its own words.
            Err(_) => true,
        },
    };
    if jobs.iter().any(|j| maybe_latlong(&j.input)) {
        return Ok(());
    }
    Err(Error::Settings(format!(
        "--latlong-convention {} applies to lat-long maps, and no input is one (nor is \
         --out-layout latlong): leave --latlong-convention out",
        value_name(convention)
    )))
}

/// How `bake` reads its inputs and writes its outputs, from its flags.
fn load_and_output_options(args: &BakeArgs) -> (LoadOptions, OutputOptions) {
    let mut face_names: [String; 6] = job::input::DEFAULT_FACE_NAMES.map(String::from);
    if let Some(names) = &args.face_names {
        // Six of them: `check_bake_flags`.
        face_names.clone_from_slice(names);
    }
    let latlong_convention = args
        .latlong_convention
        .map_or(LatLongConvention::default(), Into::into);
    let load = LoadOptions {
        face_size: args.size,
        layout: args.layout.map(Into::into),
        latlong_convention,
        face_names,
        sanitize: SanitizeOptions {
            clamp_max: args.clamp,
            strict: args.strict,
        },
    };
    let outputs = OutputOptions {
        format: args.format.map_or(OutputFormat::Rgba16Float, Into::into),
        image_layout: args.out_layout.map_or(Layout::HorizontalCross, Into::into),
        latlong_convention,
        png: args.png,
        png_exposure_ev: args.png_exposure.unwrap_or(0.0),
        level_captions: vec![],
        key_values: vec![],
    };
    (load, outputs)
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
    input: Loaded,
    executor: &dyn Executor,
    ctx: &BakeContext,
    irradiance: Option<&IrradianceOptions>,
) -> Result<Timings> {
    let s = input.report.sanitize;
    let face_size = input.base.face_size;
    let mut feedback: Option<Feedback> = None;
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
                feedback = Some(Feedback::start(plan.levels.len()));
            }
            BakeEvent::Work { level, fraction } => {
                feedback.iter().for_each(|f| f.work(level, fraction))
            }
            BakeEvent::Level(l) => feedback.iter().for_each(|f| f.level(l)),
            BakeEvent::Check(c) => feedback.iter().for_each(|f| f.note(&check_line(&c))),
        },
    );
    feedback.iter().for_each(Feedback::finish);
    let outcome = outcome?;
    let report = &outcome.report;
    if report.encode.clamped > 0 {
        eprintln!(
            "{} values past the {} ceiling were clamped",
            report.encode.clamped, report.encode.format
        );
    }
    if let (Some((cube, sh)), Some(irr), Some(m)) =
        (&outcome.irradiance, irradiance, &report.irradiance)
    {
        let error = match &m.convolution_error {
            Some(c) => format!(
                "the cosine convolution: measured error {:.2e} (SH order {}: {:.2e}, above the target {})",
                c.estimate, irr.order, m.sh_error.estimate, m.target
            ),
            None => format!(
                "SH order {}: measured error {:.2e} against the exact convolution (target {})",
                irr.order, m.sh_error.estimate, m.target
            ),
        };
        println!(
            "irradiance: {} (E/π, {error}), {}",
            cube.display(),
            sh.display()
        );
    }
    print!("{}", level_table(&report.levels));
    if let Some(table) = accuracy_table(&report.plan, &report.levels) {
        print!("{table}");
    }
    for w in level_warnings(&report.levels) {
        eprintln!("warning: {w}");
    }
    println!("{}", report.timings.summary());
    println!("{}", report.memory);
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
    Ok(outcome.report.timings)
}
