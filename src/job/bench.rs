//! `bench`: the plan's bake timed after its pipelines and tables are built and the driver is
//! warmed by a small bake, so that the table shows the gather's own speed.

use std::path::Path;
use std::time::Instant;

use super::input::{is_face_pattern, load_input, InputReport};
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
    let face_size = match face_size {
        Some(n) => Some(n),
        None if is_face_pattern(path) => None,
        None => match io::probe_layout(path) {
            Ok(Some(Layout::LatLong)) => Some(DEFAULT_MEASURE_SIZE),
            // Tiled images and cubes have their own size; a file that cannot be probed gets
            // its error from the load itself.
            _ => None,
        },
    };
    load_input(path, face_size, &SanitizeOptions::default())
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
