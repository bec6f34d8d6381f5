//! Diffuse irradiance beside a bake (`bake --irradiance FILE`): SH coefficients projected on
//! the executor, and a small cube of E/π rendered from them.

use std::path::PathBuf;

use crate::exec::{check_sh_order, Executor};
use crate::geometry::sh::ShCoefficients;
use crate::{CubeLevel, Result};

/// Where and how to write diffuse irradiance beside a bake.
#[derive(Clone, Debug)]
pub struct IrradianceOptions {
    /// The cube's file (container by extension); the coefficients go to `<FILE>.sh.json`.
    pub path: PathBuf,
    /// Face size of the irradiance cube.
    pub size: u32,
    /// SH order: 2 (9 coefficients) or 4 (25).
    pub order: u32,
}

/// Largest irradiance cube face: 4096² (1.5 GiB as RGBA f32). Irradiance is smooth (the
/// default is 32²); a larger request is a typo that would otherwise exhaust host memory.
pub const MAX_IRRADIANCE_SIZE: u32 = 4096;

impl IrradianceOptions {
    /// Checks the order (2 or 4) and the face size (1..=[`MAX_IRRADIANCE_SIZE`]) before any
    /// work.
    pub fn validate(&self) -> Result<()> {
        if !(self.order == 2 || self.order == 4) {
            return Err(crate::Error::Settings(format!(
                "--sh-order {} must be 2 or 4",
                self.order
            )));
        }
        if !(1..=MAX_IRRADIANCE_SIZE).contains(&self.size) {
            return Err(crate::Error::Settings(format!(
                "--irradiance-size {} must be 1..={MAX_IRRADIANCE_SIZE} (irradiance is smooth: 32 is the default)",
                self.size
            )));
        }
        Ok(())
    }
}

/// Irradiance of `base` by SH: the projection (on the GPU when `executor` is one, else the
/// f64 CPU projection) and a `size`² cube of E/π rendered from the coefficients.
/// This is what `bake --irradiance FILE` writes (the cube, and the coefficients as
/// [`ShCoefficients::to_json`]).
pub fn irradiance(
    executor: &dyn Executor,
    base: &CubeLevel,
    order: u32,
    size: u32,
) -> Result<(ShCoefficients, CubeLevel)> {
    check_sh_order(order)?;
    let coeffs = ShCoefficients {
        order,
        radiance: executor.project_sh(base, order)?,
    };
    let cube = coeffs.irradiance_cube(size.max(1));
    Ok((coeffs, cube))
}
