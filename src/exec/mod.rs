//! The one interface both executors implement: run a plan over a base cube, level by level, and
//! project a cube onto spherical harmonics. Defined here, low in the house, so that the job
//! layer, the pictures and an engine drive either executor alike, and neither executor knows
//! the other: `gpu::GpuExecutor` (wgpu, f32) and `reference::Reference` (f64 loops, the oracle).

pub mod walk;

use crate::plan::Plan;
use crate::report::LevelReport;
use crate::{CubeLevel, Cubemap, Error, Result};

/// Runs plans. Implementations check what they are given ([`check_base`]) before any work.
pub trait Executor {
    /// Which executor this is, for reports: "cpu reference (f64)" or the adapter's name.
    fn name(&self) -> String;

    /// Builds what `plan` will need ahead of a timed bake (pipelines, tables). Optional: a bake
    /// builds what is missing itself.
    fn prepare(&self, _plan: &Plan) -> Result<()> {
        Ok(())
    }

    /// Runs `plan` over `base`; `progress` hears each finished level.
    fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)>;

    /// Radiance SH coefficients L_lm of `level` up to `order` (RGB, index l² + l + m; the
    /// convention of `geometry::sh`).
    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>>;
}

/// Checks that `base` is what `plan` was made for: a whole cube of the plan's face size.
pub fn check_base(base: &CubeLevel, plan: &Plan) -> Result<()> {
    let want = crate::geometry::cube::FACES * (base.face_size as usize).pow(2);
    if base.texels.len() != want {
        return Err(Error::InvalidInput(format!(
            "a {0}² cube holds {want} texels (6·{0}²), but this one has {1}",
            base.face_size,
            base.texels.len()
        )));
    }
    if base.face_size != plan.base_size {
        return Err(Error::InvalidInput(format!(
            "the plan was made for {}² faces but the cube has {}² faces: make the plan with Plan::new(cube.face_size, …)",
            plan.base_size, base.face_size
        )));
    }
    Ok(())
}

/// Checks an SH order before any work: at most `geometry::sh::MAX_ORDER`.
pub fn check_sh_order(order: u32) -> Result<()> {
    let max = crate::geometry::sh::MAX_ORDER;
    if order > max {
        return Err(Error::Settings(format!(
            "SH order {order} is not supported (at most {max}: {} coefficients)",
            crate::geometry::sh::coefficient_count(max)
        )));
    }
    Ok(())
}
