//! An engine's first way in: a file in, a KTX2 out, with the same metadata (`cubefilter.plan`,
//! `cubefilter.roughness`) and JSON report the `cubefilter bake` command writes.
//!
//! `cargo run --release --example bake_file -- [INPUT] [OUTPUT]`
//! (defaults: the bundled assets/default.exr → out/example.ktx2).

use std::path::PathBuf;

use cubefilter::job::{self, Backend, LoadOptions, OutputOptions};
use cubefilter::plan::Settings;

fn main() -> cubefilter::Result<()> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let input = args
        .next()
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/default.exr"));
    let output = args.next().unwrap_or_else(|| "out/example.ktx2".into());

    // The GPU if there is one, else the f64 reference (slow, with a warning).
    let executor = job::executor(Backend::Auto, Default::default(), &mut |w| {
        eprintln!("warning: {w}")
    })?;
    let load = LoadOptions {
        face_size: Some(128),
        ..LoadOptions::default()
    };
    let outcome = job::bake_file(
        executor.as_ref(),
        &input,
        &output,
        &load,
        &Settings::ggx(),
        &OutputOptions::default(),
    )?;
    let report = &outcome.report;
    println!(
        "{} → {} ({} levels, {}) in {:.0} ms on {}",
        input.display(),
        report.output,
        report.levels.len(),
        report.format,
        report.total_milliseconds,
        report.adapter
    );
    println!("shader lookup: {}", report.roughness.lookup);
    Ok(())
}
