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
use cubefilter::job::{self, Backend};
use cubefilter::{Error, Result};

/// The input baked when none is given (see assets/README.md).
pub(crate) const DEFAULT_INPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.exr");

/// The executor for `backend`, warnings to stderr. `gpu_flag` is a GPU-only flag that was
/// given (e.g. "--schedule wide"): it makes `auto` ask for the GPU, since the CPU reference
/// would ignore it.
pub(crate) fn executor(
    backend: values::BackendArg,
    options: GpuOptions,
    gpu_flag: Option<&str>,
) -> Result<Box<dyn Executor>> {
    let backend = match (backend, gpu_flag) {
        (values::BackendArg::Auto, Some(_)) => Backend::Gpu,
        (b, _) => b.into(),
    };
    job::executor(backend, options, &mut |w| eprintln!("warning: {w}")).map_err(|e| {
        match (e, gpu_flag) {
            (Error::NoAdapter(why), Some(flag)) => Error::Settings(format!(
                "{flag} tunes the GPU executor, and no GPU adapter was found ({why}): install a \
                 Vulkan driver or leave {flag} out to run on the CPU reference"
            )),
            (e, _) => e,
        }
    })
}

/// A GPU-only flag with `--backend cpu` would change nothing: refuse it before any work.
pub(crate) fn check_gpu_flag(backend: values::BackendArg, flag: &str) -> Result<()> {
    if backend == values::BackendArg::Cpu {
        return Err(Error::Settings(format!(
            "{flag} tunes the GPU executor, and --backend cpu runs the CPU reference: leave one out"
        )));
    }
    Ok(())
}

pub(crate) fn input_or_default(input: &Option<PathBuf>) -> PathBuf {
    input
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_INPUT))
}
