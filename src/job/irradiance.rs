//! Diffuse irradiance beside a bake (`bake --irradiance FILE`): SH coefficients projected on
//! the executor, and a small cube of E/π rendered from them.

use std::path::PathBuf;

use serde::Serialize;

use super::accuracy::{Sample, CHECK_FLOOR_TAPS};
use crate::exec::{check_sh_order, Executor, Probe};
use crate::geometry::sh::ShCoefficients;
use crate::plan::{irradiance_plan, LevelPlan, Plan, Source};
use crate::report::MeasuredError;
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

/// Relative L1 an irradiance cube may differ from the exact cosine convolution unless
/// `--max-error` says otherwise.
pub const DEFAULT_IRRADIANCE_ERROR: f64 = 0.01;

/// Face size of the pyramid level the convolution gathers from (or the base, if smaller): at
/// 32² a 32² output costs about 2e7 taps.
const CONVOLUTION_SOURCE_SIZE: u32 = 32;

/// An irradiance cube and how it was made.
#[derive(Clone, Debug)]
pub struct Irradiance {
    /// The SH projection of the base (written as `.sh.json` whichever cube is written).
    pub coefficients: ShCoefficients,
    /// The cube of E/π.
    pub cube: CubeLevel,
    /// What the cube is and how far it is from the exact convolution on this scene.
    pub measured: IrradianceMeasured,
}

/// How an irradiance cube was made, measured on its scene (`bake --irradiance`'s report and
/// `.sh.json`).
#[derive(Clone, Debug, Serialize)]
pub struct IrradianceMeasured {
    /// "sh" (the coefficients' cube held the target) or "convolution" (the cosine lobe
    /// gathered from `source`).
    pub cube: &'static str,
    /// The cube's error target (relative L1 against the exact cosine convolution).
    pub target: f64,
    /// The SH cube's error against the exact convolution on this scene.
    pub sh_error: MeasuredError,
    /// The convolution's source and its error, where the SH cube missed the target.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convolution_source: Option<Source>,
    /// The convolution's measured error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convolution_error: Option<MeasuredError>,
}

/// The pyramid level a convolution into a `size`² cube from an `n`² base is first gathered
/// from: the coarsest of at least 32² and of the cube's size (the base where it is smaller).
fn first_convolution_source(n: u32, size: u32) -> u32 {
    let mut p = 0;
    while n >> (p + 1) >= CONVOLUTION_SOURCE_SIZE.max(size.min(n)) && (n >> p).is_multiple_of(2) {
        p += 1;
    }
    p
}

/// What [`irradiance`] of an `n`² base into a `size`² cube runs besides the bake, to build
/// ahead (`Executor::prepare_also`): the convolution plan from its first source, and the exact
/// convolution it is checked against (probed); the SH projection is the base's.
pub fn irradiance_passes(n: u32, size: u32) -> Result<(Plan, LevelPlan)> {
    let p = first_convolution_source(n, size);
    let source = if p == 0 {
        Source::Base
    } else {
        Source::Pyramid(p)
    };
    let exact = irradiance_plan(n, size, Source::Base)?.levels.remove(0);
    Ok((irradiance_plan(n, size, source)?, exact))
}

/// Irradiance of `base` by what the scene needs: the SH projection (on the GPU when
/// `executor` is one, else in f64) and its `size`² cube of E/π, measured against the exact
/// cosine convolution at a sample of texels; where it misses `target`, the cube is the cosine
/// convolution itself, gathered from a 32² pyramid level (finer where its own measured error
/// misses). This is what `bake --irradiance FILE` writes.
pub fn irradiance(
    executor: &dyn Executor,
    base: &CubeLevel,
    order: u32,
    size: u32,
    target: f64,
) -> Result<Irradiance> {
    check_sh_order(order)?;
    let coefficients = ShCoefficients {
        order,
        radiance: executor.project_sh(base, order)?,
    };
    let sh_cube = coefficients.irradiance_cube(size.max(1));
    let n = base.face_size;
    let exact_plan = irradiance_plan(n, size, Source::Base)?;
    let exact_level = &exact_plan.levels[0];
    let budget = CHECK_FLOOR_TAPS;
    let sample = Sample::draw(&sh_cube, exact_level, budget, 0x1EEA_D1A4);
    let exact = executor.probe(
        base,
        &[Probe {
            level: exact_level,
            texels: &sample.texels,
        }],
    )?;
    let exact = exact.into_iter().next().unwrap_or_default();
    let sh_error = sample.estimate(&sh_cube, exact_level, &exact);
    let mut measured = IrradianceMeasured {
        cube: "sh",
        target,
        sh_error,
        convolution_source: None,
        convolution_error: None,
    };
    if measured.sh_error.bound <= target {
        return Ok(Irradiance {
            coefficients,
            cube: sh_cube,
            measured,
        });
    }
    // The coarsest pyramid level of at least 32² (the base where it is smaller), finer while
    // the measured error misses the target.
    let mut p = first_convolution_source(n, size);
    loop {
        let source = if p == 0 {
            Source::Base
        } else {
            Source::Pyramid(p)
        };
        let plan = irradiance_plan(n, size, source)?;
        let (cube, _) = executor.bake(base, &plan, &mut |_| {})?;
        let cube = cube.levels.into_iter().next().expect("one level");
        let error = sample.estimate(&cube, exact_level, &exact);
        let done = p == 0 || error.bound <= target;
        measured.cube = "convolution";
        measured.convolution_source = Some(source);
        measured.convolution_error = Some(error);
        if done {
            return Ok(Irradiance {
                coefficients,
                cube,
                measured,
            });
        }
        p -= 1;
    }
}
