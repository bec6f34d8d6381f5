//! The whole job as a library call: load and sanitize an input, plan, execute on the chosen
//! backend, and report. The CLI is a thin layer over this.

use std::path::Path;

use serde::Serialize;

use crate::gpu::{Gpu, GpuOptions};
use crate::io::{self, Layout, SanitizeOptions, SanitizeStats};
use crate::plan::Plan;
use crate::reference::{self, Walk};
use crate::report::LevelReport;
use crate::{CubeLevel, Cubemap, Error, Result};

/// What the input was and what sanitizing it changed.
#[derive(Clone, Debug, Serialize)]
pub struct InputReport {
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub layout: String,
    pub face_size: u32,
    pub sanitize: SanitizeStats,
}

/// Reads an EXR environment (lat-long 2:1 or horizontal cross 4:3), sanitizes it (DESIGN.md §4:
/// before any resampling, so a negative texel cannot spread), and turns it into a cube.
/// `face_size` applies to lat-long input (default: height / 2); a cross is taken as it is.
pub fn load_input(
    path: &Path,
    face_size: Option<u32>,
    sanitize: &SanitizeOptions,
) -> Result<(CubeLevel, InputReport)> {
    let mut image = io::read_exr(path)?;
    let layout = io::detect_layout(image.width, image.height)?;
    let stats = io::sanitize(&mut image, sanitize)?;
    let cube = match layout {
        Layout::LatLong => {
            let n = face_size.unwrap_or((image.height / 2).max(1));
            if n == 0 {
                return Err(Error::Settings("--size must be at least 1".into()));
            }
            io::latlong_to_cube(&image, n)
        }
        Layout::HorizontalCross => {
            if let Some(n) = face_size {
                if n != image.width / 4 {
                    return Err(Error::Settings(format!(
                        "--size {n} asks for resampling, but {} is a horizontal cross of {}² faces, which is taken as it is",
                        path.display(),
                        image.width / 4
                    )));
                }
            }
            io::cross_to_cube(&image)?
        }
    };
    let report = InputReport {
        path: path.display().to_string(),
        width: image.width,
        height: image.height,
        layout: format!("{layout:?}"),
        face_size: cube.face_size,
        sanitize: stats,
    };
    Ok((cube, report))
}

/// Which executor runs the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    /// The GPU if an adapter exists, else the CPU reference with a warning.
    Auto,
    /// The GPU; an error if no adapter exists.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

/// A ready executor.
pub enum Executor {
    Gpu(Box<Gpu>),
    Cpu,
}

impl Executor {
    /// Builds the executor; `warn` hears why `Auto` fell back to the CPU.
    pub fn new(choice: BackendChoice, warn: &mut dyn FnMut(&str)) -> Result<Executor> {
        match choice {
            BackendChoice::Cpu => Ok(Executor::Cpu),
            BackendChoice::Gpu => Ok(Executor::Gpu(Box::new(Gpu::new()?))),
            BackendChoice::Auto => match Gpu::new() {
                Ok(g) => Ok(Executor::Gpu(Box::new(g))),
                Err(e @ Error::NoAdapter(_)) => {
                    warn(&format!("{e}; falling back to the CPU reference (slow)"));
                    Ok(Executor::Cpu)
                }
                Err(e) => Err(e),
            },
        }
    }

    /// "cpu reference" or the adapter's name.
    pub fn name(&self) -> String {
        match self {
            Executor::Gpu(g) => g.adapter_name(),
            Executor::Cpu => "cpu reference (f64)".into(),
        }
    }

    pub fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        match self {
            Executor::Gpu(g) => g.bake(base, plan, &GpuOptions::default(), progress),
            Executor::Cpu => Ok(reference::bake(base, plan, Walk::Regions, progress)),
        }
    }
}
