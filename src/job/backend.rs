//! Choosing the executor a job runs on.

use crate::exec::Executor;
use crate::gpu::{Gpu, GpuExecutor, GpuOptions};
use crate::reference::Reference;
use crate::{Error, Result};

/// Which executor runs the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The GPU if an adapter exists, else the CPU reference with a warning.
    Auto,
    /// The GPU; an error if no adapter exists.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

/// Builds the executor; `warn` hears why `Auto` fell back to the CPU.
pub fn executor(
    choice: Backend,
    options: GpuOptions,
    warn: &mut dyn FnMut(&str),
) -> Result<Box<dyn Executor>> {
    let gpu = |g: Gpu| -> Box<dyn Executor> {
        Box::new(GpuExecutor {
            gpu: g,
            options: options.clone(),
        })
    };
    match choice {
        Backend::Cpu => Ok(Box::new(Reference::default())),
        Backend::Gpu => Ok(gpu(Gpu::new()?)),
        Backend::Auto => match Gpu::new() {
            Ok(g) => Ok(gpu(g)),
            Err(e @ Error::NoAdapter(_)) => {
                warn(&format!("{e}; falling back to the CPU reference (slow)"));
                Ok(Box::new(Reference::default()))
            }
            Err(e) => Err(e),
        },
    }
}
