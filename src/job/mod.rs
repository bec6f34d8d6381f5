//! The job layer: each command (`bake`, `tradeoff`, `bench`) as library calls, from input files
//! to committed output files, with the naming, staging, KTX2 metadata and report the CLI
//! writes. An engine bakes a file with [`bake_file`] or its own faces with [`bake_faces`].

pub mod accuracy;
pub mod backend;
pub mod bake;
pub mod bench;
pub mod calibrate;
pub mod check;
mod density;
pub mod input;
pub mod irradiance;
pub mod memory;
pub mod output;
pub mod patch;
pub mod paths;
pub mod rings;
pub mod sample;
pub mod timing;
pub mod tradeoff;
pub mod two_level;

use std::path::Path;

pub use backend::{executor, open_while_loading, Backend};
pub use bake::{
    bake_one, plan_jobs, BakeEvent, BakeJob, BakeOutcome, BakeReport, Destinations, Loaded,
};
pub use input::{load_input, load_input_timed, load_input_with, InputReport, LoadOptions};
pub use irradiance::IrradianceOptions;
pub use output::{Container, OutputOptions};
pub use timing::Timings;

use crate::exec::Executor;
use crate::io::SanitizeOptions;
use crate::plan::Settings;
use crate::{CubeLevel, Error, Result};

/// Bakes the environment in `input` into `output` (container by extension) with `settings`,
/// writing the same file, KTX2 metadata and report (`<output>.report.json`) as
/// `cubefilter bake`. Nothing is written if anything fails.
pub fn bake_file(
    executor: &dyn Executor,
    input: &Path,
    output: &Path,
    load: &LoadOptions,
    settings: &Settings,
    outputs: &OutputOptions,
) -> Result<BakeOutcome> {
    let job = BakeJob {
        input: input.to_owned(),
        output: output.to_owned(),
        report: output::report_beside(output),
    };
    // The report's timings run from this call: the checks and the load are stages too.
    let mut timings = Timings::default();
    timings.time("preflight", || {
        memory::preflight(input, load, settings, executor)
    })?;
    let (base, report) = load_input_timed(input, load, &mut timings)?;
    let created = timings.time("directories", || {
        bake::prepare_directories(std::slice::from_ref(&job))
    })?;
    let loaded = Loaded {
        base,
        report,
        timings,
    };
    let result = bake_one(&job, loaded, executor, settings, outputs, None, &mut |_| {});
    if result.is_err() {
        created.remove_empty();
    }
    result
}

/// Bakes an engine's own cube (six N×N faces of linear RGBA f32, +X −X +Y −Y +Z −Z, oriented as
/// DESIGN.md §3) into `output`, as [`bake_file`] does: sanitized first (NaN, Inf, negatives and
/// values above `sanitize.clamp_max` are fixed and counted), then planned, baked and written.
pub fn bake_faces(
    executor: &dyn Executor,
    mut faces: CubeLevel,
    output: &Path,
    sanitize: &SanitizeOptions,
    settings: &Settings,
    outputs: &OutputOptions,
) -> Result<BakeOutcome> {
    let n = faces.face_size;
    let want = crate::geometry::cube::FACES * (n as usize).pow(2);
    if n == 0 || faces.texels.len() != want {
        return Err(Error::InvalidInput(format!(
            "six {n}×{n} faces hold {want} texels, but {} were given",
            faces.texels.len()
        )));
    }
    let stats = input::sanitize_cube(&mut faces, sanitize)?;
    let report = InputReport {
        path: "(in memory)".into(),
        kind: "faces".into(),
        width: n,
        height: n,
        layout: "faces".into(),
        latlong_convention: None,
        face_files: vec![],
        face_size: n,
        sanitize: stats,
    };
    let job = BakeJob {
        input: "(in memory)".into(),
        output: output.to_owned(),
        report: output::report_beside(output),
    };
    let created = bake::prepare_directories(std::slice::from_ref(&job))?;
    let result = bake_one(
        &job,
        (faces, report),
        executor,
        settings,
        outputs,
        None,
        &mut |_| {},
    );
    if result.is_err() {
        created.remove_empty();
    }
    result
}
