//! `cubefilter tradeoff` (and `--calibrate`) and `cubefilter bench`: measurements, printed.
use std::path::Path;

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::io::{self, SanitizeOptions};
use cubefilter::job::{self, bench, calibrate, tradeoff};
use cubefilter::plan::{pyramid_error_constant, Kernel, Settings};
use cubefilter::report::level_table;
use cubefilter::{Error, Result};

use super::args::{check_flags, settings, BenchArgs, TradeoffArgs};
use super::{executor, input_or_default};

pub(crate) fn run_tradeoff(args: TradeoffArgs) -> Result<()> {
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
        "cubefilter tradeoff: {} → {}² cube, {:?}, on {}",
        input.display(),
        base.face_size,
        settings.schedule,
        executor.name()
    );
    print!("{}", tradeoff::table(&rows));
    let name = input
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!("{name}, {}² cube, on {}", base.face_size, executor.name());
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
    let moments = settings.pyramid_moments && settings.kernel == Kernel::CosinePower;
    println!(
        "C (worst over maps) = {worst_all:.4}; the model uses {}",
        pyramid_error_constant(moments)
    );
    Ok(())
}

pub(crate) fn run_bench(args: BenchArgs) -> Result<()> {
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
