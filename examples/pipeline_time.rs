//! Times building the pipelines of a 256² bake on a fresh device, several times: what a run
//! pays before its bake (lavapipe builds each pipeline's NIR on every run; its shader cache
//! keeps only the machine code). Run it on one core (`taskset -c 0`) to time the builds one
//! after another.
//!
//! `cargo run --release --example pipeline_time -- [RUNS] [exact|pyramid|max-error]`

use std::time::Instant;

use cubefilter::exec::Executor;
use cubefilter::gpu::{Gpu, GpuExecutor, GpuOptions};
use cubefilter::plan::{Plan, Settings, SourcePolicy};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(5);
    let which = args.get(2).map_or("pyramid", String::as_str);
    let mut settings = Settings::cmft();
    match which {
        "exact" => settings.source = Some(SourcePolicy::Exact),
        "pyramid" => settings.source = Some(SourcePolicy::Pyramid),
        _ => settings.max_error = Some(0.005),
    }
    let plan = Plan::first_choice(256, &settings)?;
    let mut times = Vec::new();
    for _ in 0..runs {
        let executor = GpuExecutor {
            gpu: Gpu::new()?,
            options: GpuOptions::default(),
        };
        let start = Instant::now();
        executor.prepare(&plan)?;
        cubefilter::job::check::prepare(&executor, &plan)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let shown: Vec<String> = times.iter().map(|t| format!("{t:.1}")).collect();
    println!(
        "{which}: pipelines built in {} ms (median {:.1})",
        shown.join(", "),
        times[times.len() / 2]
    );
    Ok(())
}
