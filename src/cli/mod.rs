//! The command line: flags (`args`), their value types (`values`), and one file per command
//! that maps flags to `cubefilter::job` calls and prints. Binary only.

pub mod args;
pub mod bake;
pub mod measure;
pub mod preview;
pub mod values;

use std::path::PathBuf;

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::job;
use cubefilter::Result;

/// The input baked when none is given (see assets/README.md).
pub(crate) const DEFAULT_INPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.exr");

/// The executor for `backend`, warnings to stderr.
pub(crate) fn executor(
    backend: values::BackendArg,
    options: GpuOptions,
) -> Result<Box<dyn Executor>> {
    job::executor(backend.into(), options, &mut |w| eprintln!("warning: {w}"))
}

pub(crate) fn input_or_default(input: &Option<PathBuf>) -> PathBuf {
    input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT))
}
