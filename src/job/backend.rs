//! Choosing the executor a job runs on.

use std::path::Path;
use std::time::Instant;

use super::bake::Loaded;
use super::input::{load_input_timed, probe_input, LoadOptions};
use super::irradiance::{irradiance_passes, IrradianceOptions};
use super::memory;
use super::timing::Timings;
use crate::exec::{Also, Executor};
use crate::gpu::{Gpu, GpuExecutor, GpuOptions};
use crate::plan::{Plan, Settings};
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
) -> Result<Box<dyn Executor + Send>> {
    let gpu = |g: Gpu| -> Box<dyn Executor + Send> {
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

/// An executor opened, and made ready for the input's plan, on another thread while the input
/// is read and resampled on this one: most of a short bake's fixed cost. `timings` (the run's
/// so far) gets the stages of both; the executor's own appear under `overlapped`.
///
/// The order of the checks, and so of the errors, is that of opening first and loading after:
/// the header and its plan, then `open`'s error, then
/// [`preflight`](super::memory::preflight), then the load's. The host memory is checked before
/// a pixel is read, for the executor the caller expects (`cpu`: the CPU reference); where that
/// fails, nothing is loaded until the executor is open and the full preflight has said why.
pub fn open_while_loading(
    open: impl FnOnce() -> Result<Box<dyn Executor + Send>> + Send,
    input: &Path,
    load: &LoadOptions,
    settings: &Settings,
    irradiance: Option<&IrradianceOptions>,
    cpu: bool,
    mut timings: Timings,
) -> Result<(Box<dyn Executor + Send>, Loaded)> {
    let shape = timings.time("probe", || probe_input(input, load))?;
    // The main thread's time from here to the device's join, less the load's own stages, is
    // its wait for the device: the plan and the memory check before the load (a fraction of a
    // millisecond) go to it too, and so does a start of the load delayed by the device's
    // thread, which a busy machine may run first (up to 14 ms of a 50 ms bake under load).
    let section = Instant::now();
    let plan = Plan::first_choice(shape.face_size, settings)?;
    let host_fits = memory::available_bytes().is_none_or(|available| {
        // The device is not open yet: its buffers are counted by the preflight that follows.
        let runs = memory::Runs {
            reference: cpu,
            device_in_host: false,
        };
        memory::check_host_memory(&shape, &plan, settings, runs, available).is_ok()
    });
    let mut loading = Timings::default();
    let (opened, loaded) = std::thread::scope(|s| {
        let opening = s.spawn(|| {
            let start = Instant::now();
            let executor = open()?;
            let device_ms = ms(start);
            let start = Instant::now();
            if executor.check_plan(&plan).is_ok() {
                super::check::prepare(executor.as_ref(), &plan)?;
            }
            if let Some(irr) = irradiance {
                let (convolution, exact) = irradiance_passes(shape.face_size, irr.size)?;
                executor.prepare_also(&Also {
                    plans: &[convolution],
                    probes: &[exact],
                    sh: Some((shape.face_size, irr.order)),
                })?;
            }
            Ok::<_, Error>((executor, device_ms, ms(start)))
        });
        let loaded = host_fits.then(|| load_input_timed(input, load, &mut loading));
        let opened = opening.join();
        let waited = ms(section) - loading.stages_milliseconds();
        loading.record("wait for the device", waited.max(0.0));
        (opened, loaded)
    });
    let (executor, device_ms, pipelines_ms) =
        opened.map_err(|_| Error::Gpu("the thread opening the device panicked".into()))??;
    timings.stages.extend(loading.stages);
    timings.record_overlapped("device", device_ms);
    timings.record_overlapped("pipelines", pipelines_ms);
    timings.time("preflight", || {
        memory::preflight(input, load, settings, executor.as_ref())
    })?;
    let (base, report) = match loaded {
        Some(loaded) => loaded?,
        None => load_input_timed(input, load, &mut timings)?,
    };
    Ok((
        executor,
        Loaded {
            base,
            report,
            timings,
        },
    ))
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}
