//! `bench`: the plan's bake timed after its pipelines and tables are built and the driver is
//! warmed by a small bake, so that the table shows the gather's own speed.

use std::path::Path;
use std::time::Instant;

use super::backend::open_while_loading;
use super::bake::{bake_one, BakeJob, BakeReport};
use super::input::{is_face_pattern, load_input, InputReport, LoadOptions};
use super::output::{report_beside, OutputOptions};
use super::timing::Timings;
use crate::exec::Executor;
use crate::io::{self, Layout, SanitizeOptions};
use crate::plan::{Plan, Settings};
use crate::report::LevelReport;
use crate::{CubeLevel, Result};

/// The face size `bench` and `tradeoff` resample a lat-long input to unless told.
pub const DEFAULT_MEASURE_SIZE: u32 = 256;

/// A timed bake.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// The plan that was timed.
    pub plan: Plan,
    /// Per level: tap counts and time.
    pub levels: Vec<LevelReport>,
    /// Wall time of the bake, readback included, seconds.
    pub wall_s: f64,
}

/// The input of a measurement (`bench`, `tradeoff`): at `face_size`² where given; otherwise a
/// lat-long map at [`DEFAULT_MEASURE_SIZE`]², and anything that already is a cube (a cross or
/// strip image, six face files, a KTX2 or DDS cube) at its own size.
pub fn load_measure_input(path: &Path, face_size: Option<u32>) -> Result<(CubeLevel, InputReport)> {
    load_input(
        path,
        measure_face_size(path, face_size),
        &SanitizeOptions::default(),
    )
}

/// The face size a measurement takes `path` at: `face_size` where given, else
/// [`DEFAULT_MEASURE_SIZE`] for a lat-long map and the input's own for a cube.
fn measure_face_size(path: &Path, face_size: Option<u32>) -> Option<u32> {
    match face_size {
        Some(n) => Some(n),
        None if is_face_pattern(path) => None,
        None => match io::probe_layout(path) {
            Ok(Some(Layout::LatLong)) => Some(DEFAULT_MEASURE_SIZE),
            // Tiled images and cubes have their own size; a file that cannot be probed gets
            // its error from the load itself.
            _ => None,
        },
    }
}

/// Times `settings` over `base` on `executor`, after a warm-up bake of a 16² cube.
pub fn bench(
    executor: &dyn Executor,
    base: &CubeLevel,
    settings: &Settings,
) -> Result<BenchResult> {
    let plan = Plan::new(base.face_size, settings)?;
    // Time the bake, not the first-use compilation of its pipelines or its tables; one small
    // bake also warms the driver's first dispatches (its texels do not matter for that).
    executor.prepare(&plan)?;
    let small = CubeLevel::filled(16, [1.0, 1.0, 1.0, 1.0]);
    executor.bake(&small, &Plan::new(16, settings)?, &mut |_| {})?;
    let start = Instant::now();
    let (_, levels) = executor.bake(base, &plan, &mut |_| {})?;
    Ok(BenchResult {
        plan,
        levels,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// How [`load_measure_input`] reads `path`, as [`LoadOptions`] for a whole bake.
pub fn measure_load_options(path: &Path, face_size: Option<u32>) -> LoadOptions {
    LoadOptions {
        face_size: measure_face_size(path, face_size),
        ..LoadOptions::default()
    }
}

/// Times what `cubefilter bake INPUT -o FILE` does with `settings`, `runs` times, each from a
/// fresh executor (`open`): device and pipelines (on another thread while the input loads and
/// resamples), the bake, the encoding and the write (into a temporary directory, removed
/// after). Only the process's own start is left out. Returns each run's report: its timings,
/// tap counts and memory (the host peak counted from the run's start where the system lets
/// it be reset, see [`reset_peak_host`](super::memory::reset_peak_host)).
pub fn bench_whole(
    open: &(dyn Fn() -> Result<Box<dyn Executor + Send>> + Sync),
    input: &Path,
    load: &LoadOptions,
    settings: &Settings,
    cpu: bool,
    runs: u32,
) -> Result<Vec<BakeReport>> {
    let dir = std::env::temp_dir().join(format!("cubefilter-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| crate::Error::Output {
        path: dir.clone(),
        reason: e.to_string(),
    })?;
    let output = dir.join("bench.ktx2");
    let job = BakeJob {
        input: input.to_owned(),
        report: report_beside(&output),
        output,
    };
    let mut all = Vec::new();
    let result = (0..runs).try_for_each(|_| {
        super::memory::reset_peak_host();
        let timings = Timings::default();
        let (executor, loaded) =
            open_while_loading(open, input, load, settings, None, cpu, timings)?;
        let outputs = OutputOptions::default();
        let outcome = bake_one(
            &job,
            loaded,
            executor.as_ref(),
            settings,
            &outputs,
            None,
            &mut |_| {},
        )?;
        all.push(outcome.report);
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&dir);
    result.map(|_| all)
}
