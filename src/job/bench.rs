//! `bench`: the plan's bake timed after its pipelines and tables are built and the driver is
//! warmed by a small bake, so that the table shows the gather's own speed.

use std::path::Path;
use std::time::Instant;

use super::input::load_input;
use crate::exec::Executor;
use crate::io::SanitizeOptions;
use crate::plan::{Plan, Settings};
use crate::report::LevelReport;
use crate::{CubeLevel, Result};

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

/// Times `settings` over `base` on `executor`; `input` gives the 16² warm-up cube.
pub fn bench(
    executor: &dyn Executor,
    input: &Path,
    base: &CubeLevel,
    settings: &Settings,
) -> Result<BenchResult> {
    let plan = Plan::new(base.face_size, settings)?;
    // Time the bake, not the first-use compilation of its pipelines or its tables; one small
    // bake also warms the driver's first dispatches.
    executor.prepare(&plan)?;
    let small = load_input(input, Some(16), &SanitizeOptions::default())?.0;
    executor.bake(&small, &Plan::new(16, settings)?, &mut |_| {})?;
    let start = Instant::now();
    let (_, levels) = executor.bake(base, &plan, &mut |_| {})?;
    Ok(BenchResult {
        plan,
        levels,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
