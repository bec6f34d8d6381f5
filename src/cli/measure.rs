//! `cubefilter tradeoff` (and `--calibrate`) and `cubefilter bench`: measurements, printed.
use std::path::{Path, PathBuf};

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::io;
use cubefilter::job::{self, bench, calibrate, tradeoff};
use cubefilter::plan::{pyramid_error_constant, Settings};
use cubefilter::report::level_table;
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, BenchArgs, FilterUse, TradeoffArgs};
use super::values::{value_name, BackendArg};
use super::{check_gpu_flag, executor, input_or_default};

pub(crate) fn run_tradeoff(args: TradeoffArgs) -> Result<()> {
    check_flags(&args.filter, FilterUse::Tradeoff)?;
    let settings = settings(&args.filter);
    let mut spread = tradeoff::spread(&settings);
    // The rows are what is baked (each sets its own source), so they are what must be valid.
    for (_, s) in &spread {
        s.validate()?;
    }
    if let Some(dir) = &args.calibrate {
        check_calibrate_flags(&args)?;
        let executor = executor(args.backend, GpuOptions::default(), None)?;
        let size = args.size.unwrap_or(bench::DEFAULT_MEASURE_SIZE);
        return run_calibrate(dir, size, &settings, executor.as_ref());
    }
    if let Some(only) = &args.only {
        select_rows(&mut spread, only)?;
    }
    let input = input_or_default(&args.input)?;
    let (base, _) = bench::load_measure_input(&input, args.size)?;
    let executor = executor(args.backend, GpuOptions::default(), None)?;
    let storage_rows = tradeoff::storage_rows(&settings);
    eprintln!(
        "measuring {} on {} ({}² cube) on {}",
        tradeoff::measuring(&spread, &storage_rows),
        input.display(),
        base.face_size,
        executor.name()
    );
    let rows = tradeoff::run(executor.as_ref(), &base, &spread, &storage_rows, &mut |r| {
        eprintln!(
            "  {:<18} {:>8.0} ms  rel. L1 {:.2e}",
            r.name, r.milliseconds, r.overall.rel_l1
        )
    })?;
    println!(
        "cubefilter tradeoff: {} → {}² cube, {}, on {}",
        input.display(),
        base.face_size,
        settings.schedule.describe(),
        executor.name()
    );
    print!("{}", tradeoff::table(&rows));
    let name = input
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!("{name}, {}² cube, on {}", base.face_size, executor.name());
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/tradeoff.png"));
    cubefilter::pictures::plot::plot(&tradeoff::plot_points(&rows), &output, &title)?;
    println!("plot: {}", output.display());
    if let Some(path) = &args.json {
        let json = job::output::pretty_json(&rows, path)?;
        io::write_atomically(path, |w| {
            std::io::Write::write_all(w, &json)?;
            Ok(())
        })?;
    }
    Ok(())
}

/// Keeps the rows `only` names (comma-separated); an unknown name, or a list without "exact"
/// (the reference every error is measured against), is an error listing the names.
fn select_rows(spread: &mut Vec<(String, Settings)>, only: &str) -> Result<()> {
    let names: Vec<&str> = only.split(',').map(str::trim).collect();
    let valid: Vec<&str> = spread.iter().map(|(name, _)| name.as_str()).collect();
    let listed = || {
        valid
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(unknown) = names.iter().find(|n| !valid.contains(n)) {
        return Err(Error::Settings(format!(
            "--only \"{unknown}\" is not a row of this trade table; its rows are {}",
            listed()
        )));
    }
    if !names.contains(&"exact") {
        return Err(Error::Settings(
            "--only must include \"exact\", the reference every error is measured against".into(),
        ));
    }
    spread.retain(|(name, _)| names.contains(&name.as_str()));
    Ok(())
}

/// `--calibrate` measures the maps of its directory and prints its own table: the trade
/// table's input and outputs would change nothing.
fn check_calibrate_flags(args: &TradeoffArgs) -> Result<()> {
    let given = [
        args.input.as_ref().map(|_| "INPUT"),
        args.output.as_ref().map(|_| "-o"),
        args.json.as_ref().map(|_| "--json"),
        args.only.as_ref().map(|_| "--only"),
    ];
    match given.into_iter().flatten().next() {
        Some(flag) => Err(Error::Settings(format!(
            "--calibrate measures every EXR of its directory and prints one table; {flag} \
             belongs to the trade table: leave it out or drop --calibrate"
        ))),
        None => Ok(()),
    }
}

/// Prints the pyramid error model's fit over the maps of `dir` (see `job::calibrate`).
fn run_calibrate(
    dir: &Path,
    size: u32,
    settings: &Settings,
    executor: &dyn Executor,
) -> Result<()> {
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
    let moments = settings.pyramid_moments && settings.moments_apply();
    println!(
        "C (worst over maps) = {worst_all:.4}; the model uses {}",
        pyramid_error_constant(moments)
    );
    Ok(())
}

pub(crate) fn run_bench(args: BenchArgs) -> Result<()> {
    check_flags(&args.filter, FilterUse::Bake)?;
    let settings = settings(&args.filter);
    settings.validate()?;
    let schedule_flag = args
        .schedule
        .map(|s| format!("--schedule {}", value_name(s)));
    if let Some(runs) = args.whole {
        if runs == 0 {
            return Err(Error::Settings(
                "--whole 0 would time nothing: give 1 or more runs".into(),
            ));
        }
        if let Some(flag) = &schedule_flag {
            return Err(Error::Settings(format!(
                "--whole times what `bake` does, which has no {flag}: leave one out"
            )));
        }
    }
    if let Some(flag) = &schedule_flag {
        check_gpu_flag(args.backend, flag)?;
    }
    let input = input_or_default(&args.input)?;
    if let Some(sizes) = &args.sweep {
        if args.size.is_some() || args.schedule.is_some() || args.whole.is_some() {
            return Err(Error::Settings(
                "--sweep bakes at its own sizes, as `bake` does: leave out --size, --schedule and --whole".into(),
            ));
        }
        return print_sweep(&args, &input, &settings, sizes);
    }
    let (base, _) = bench::load_measure_input(&input, args.size)?;
    let options = GpuOptions {
        schedule: args.schedule.map(Into::into),
        ..GpuOptions::default()
    };
    let executor = executor(args.backend, options, schedule_flag.as_deref())?;
    let result = bench::bench(executor.as_ref(), &base, &settings)?;
    println!(
        "cubefilter bench: {} → {}² cube, {} levels, {} on {}",
        input.display(),
        base.face_size,
        result.plan.levels.len(),
        settings.schedule.describe(),
        executor.name()
    );
    print!("{}", level_table(&result.levels));
    let inside: u64 = result.levels.iter().map(|l| l.texels_inside).sum();
    println!(
        "wall time {:.3} s (including readback), {:.3e} inside-cone texels/s",
        result.wall_s,
        inside as f64 / result.wall_s
    );
    if let Some(runs) = args.whole {
        // Each whole run opens its own device, as a fresh `bake` would.
        drop(executor);
        print_whole(&args, &input, &settings, runs, result.wall_s)?;
    }
    Ok(())
}

/// `bench --whole`: the median of `runs` whole bakes, stage by stage, beside the gather-only
/// wall time of the table above.
fn print_whole(
    args: &BenchArgs,
    input: &std::path::Path,
    settings: &cubefilter::plan::Settings,
    runs: u32,
    gather_s: f64,
) -> Result<()> {
    let load = bench::measure_load_options(input, args.size);
    let options = super::bake::single_input(GpuOptions::default());
    let open = || executor(args.backend, options.clone(), None);
    let cpu = args.backend == BackendArg::Cpu;
    let mut all: Vec<_> = bench::bench_whole(&open, input, &load, settings, cpu, runs)?
        .into_iter()
        .map(|r| r.timings)
        .collect();
    all.sort_by(|a, b| a.total_milliseconds.total_cmp(&b.total_milliseconds));
    let median = &all[all.len() / 2];
    let totals: Vec<String> = all
        .iter()
        .map(|t| format!("{:.0}", t.total_milliseconds))
        .collect();
    println!(
        "whole bake (device, pipelines, load, resample, bake, encode, write), {runs} runs from a \
         fresh device: median {:.3} s (runs {} ms) against {:.3} s for the bake alone above",
        median.total_milliseconds / 1e3,
        totals.join(", "),
        gather_s
    );
    println!("median run {}", median.summary());
    Ok(())
}

/// `bench --sweep`: one whole bake per face size, a row each as it finishes.
fn print_sweep(
    args: &BenchArgs,
    input: &std::path::Path,
    settings: &cubefilter::plan::Settings,
    sizes: &[u32],
) -> Result<()> {
    let open = || executor(args.backend, GpuOptions::default(), None);
    let cpu = args.backend == BackendArg::Cpu;
    let target = settings
        .max_error
        .map_or(String::new(), |e| format!(" --max-error {e}"));
    println!(
        "cubefilter bench --sweep: {} at each size, {}{target}: one whole bake each from a fresh device",
        input.display(),
        settings.schedule.describe()
    );
    println!("| size | whole s | gather s | check s | taps visited | taps inside | host peak GiB | device peak GiB |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    let gib = |b: Option<u64>| {
        b.map_or("-".into(), |b| {
            format!("{:.2}", b as f64 / (1u64 << 30) as f64)
        })
    };
    for &n in sizes {
        let load = bench::measure_load_options(input, Some(n));
        let report = bench::bench_whole(&open, input, &load, settings, cpu, 1)?
            .pop()
            .expect("one run");
        let gather_ms: f64 = report.levels.iter().map(|l| l.milliseconds).sum();
        let visited: u64 = report.levels.iter().map(|l| l.texels_visited).sum();
        let inside: u64 = report.levels.iter().map(|l| l.texels_inside).sum();
        println!(
            "| {n} | {:.2} | {:.2} | {:.2} | {:.3e} | {:.3e} | {} | {} |",
            report.timings.total_milliseconds / 1e3,
            gather_ms / 1e3,
            (report.check.check_milliseconds + report.check.refine_milliseconds) / 1e3,
            visited as f64,
            inside as f64,
            gib(report.memory.host_peak_bytes),
            gib(report.memory.device_peak_bytes)
        );
    }
    Ok(())
}
