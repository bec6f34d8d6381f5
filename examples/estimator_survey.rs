//! How well the accuracy check knows each level's error: every bundled map and three sun maps
//! (a 1° disc of 3e4 composited on), baked under `--max-error` and exactly, level by level:
//! the check's estimate and bound beside the true error (the solid-angle-weighted relative L1
//! against the exact bake), their ratio, and a summary of the levels outside a factor 1.5 and
//! of any bound or true error over the target. A measurement, not a test: it prints what it
//! finds and exits 0 either way.
//!
//! `cargo run --release --example estimator_survey -- [SIZE] [cmft|ggx|both|pyramid|all]`
//! (defaults: 256, both; cmft at `--max-error 0.005` over all fifteen scenes, ggx at 0.01 over
//! the sun maps and three bundled ones; pyramid: all fifteen under the plain pyramid with no
//! target, whose wide levels are measured in two levels; all: the three). About three minutes
//! at 256² on lavapipe, most of it the exact bakes.

use cubefilter::exec::Executor;
use cubefilter::gpu::{Gpu, GpuExecutor};
use cubefilter::job::accuracy::{bake_measured, is_approximate};
use cubefilter::measure::metrics::per_level_metrics;
use cubefilter::plan::{Plan, Settings};
use cubefilter::CubeLevel;
#[path = "shared/scenes.rs"]
mod shared;
use shared::{jobs, scenes, RATIO_FLOOR};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = args
        .first()
        .map_or(256, |a| a.parse().expect("a face size"));
    let which = args.get(1).map_or("both", String::as_str);
    let (bundled, sun_maps) = scenes(size)?;
    let gpu = GpuExecutor {
        gpu: Gpu::new()?,
        options: Default::default(),
    };
    println!("{size}² on {}", gpu.name());
    println!(
        "| scene | preset | level | source | true | estimate | bound | texels | estimate/true |"
    );
    println!("|---|---|---:|---|---:|---:|---:|---:|---:|");
    let mut tally = Tally::default();
    for (name, preset, base, settings) in jobs(&bundled, &sun_maps, which) {
        survey(&gpu, name, preset, base, &settings, &mut tally)?;
    }
    println!(
        "\n{} measured levels with a true error over {RATIO_FLOOR:e}: estimate/true {:.2}–{:.2}, {} outside a factor 1.5 ({} under, {} over); {} levels below it; {} bounds and {} true errors over the target",
        tally.rated,
        tally.lowest,
        tally.highest,
        tally.under + tally.over,
        tally.under,
        tally.over,
        tally.small,
        tally.bound_over,
        tally.true_over
    );
    Ok(())
}

/// What the survey found, over every scene and preset.
struct Tally {
    rated: usize,
    small: usize,
    under: usize,
    over: usize,
    lowest: f64,
    highest: f64,
    bound_over: usize,
    true_over: usize,
}

impl Default for Tally {
    fn default() -> Self {
        Tally {
            rated: 0,
            small: 0,
            under: 0,
            over: 0,
            lowest: f64::INFINITY,
            highest: 0.0,
            bound_over: 0,
            true_over: 0,
        }
    }
}

/// One scene under one preset: its measured bake against its exact bake, a row per measured
/// level.
fn survey(
    gpu: &GpuExecutor,
    name: &str,
    preset: &str,
    base: &CubeLevel,
    settings: &Settings,
    tally: &mut Tally,
) -> cubefilter::Result<()> {
    let measured = bake_measured(gpu, base, settings, &mut |_| {})?;
    let plan = Plan::new(base.face_size, &settings.exact())?;
    let (exact, _) = gpu.bake(base, &plan, &mut |_| {})?;
    let target = settings.max_error.unwrap_or(f64::INFINITY);
    let truths = per_level_metrics(&measured.cube, &exact);
    let levels = measured.plan.levels.iter().zip(&measured.reports);
    for (m, ((lp, report), truth)) in levels.zip(&truths).enumerate() {
        let truth = truth.rel_l1;
        tally.true_over += usize::from(truth > target);
        let Some(e) = report
            .measured_error
            .as_ref()
            .filter(|_| is_approximate(lp))
        else {
            continue;
        };
        tally.bound_over += usize::from(e.bound > target);
        let ratio = e.estimate / truth;
        if truth > RATIO_FLOOR {
            tally.rated += 1;
            tally.lowest = tally.lowest.min(ratio);
            tally.highest = tally.highest.max(ratio);
            tally.under += usize::from(ratio < 1.0 / 1.5);
            tally.over += usize::from(ratio > 1.5);
        } else {
            tally.small += 1;
        }
        println!(
            "| {name} | {preset} | {m} | {} | {truth:.2e} | {:.2e} | {:.2e} | {} | {ratio:.2} |",
            cubefilter::report::level_label(lp, report),
            e.estimate,
            e.bound,
            e.samples
        );
    }
    Ok(())
}
