//! Fitting the pyramid error model (`tradeoff --calibrate DIR`): for every map and K, each
//! level's measured relative L1 against exact times k² (k = the kernel radius in texels of the
//! pyramid level used); the worst over the maps is the model's constant C of error ≈ C / k².

use std::path::{Path, PathBuf};

use super::input::load_input;
use crate::exec::Executor;
use crate::io::SanitizeOptions;
use crate::measure::metrics::level_metrics;
use crate::plan::{kernel_sigma, Plan, Settings, Source, SourcePolicy};
use crate::{Error, Result};

/// The worst level of one map.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationRow {
    /// The map's file name.
    pub map: String,
    /// Measured error · k², the candidate constant.
    pub error_k2: f64,
    /// The level with the largest `error_k2`.
    pub level: u32,
    /// Kernel radius in texels of the pyramid level used.
    pub k: f64,
    /// Measured relative L1.
    pub error: f64,
}

/// The EXR maps of `dir`, sorted by name.
pub fn maps_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut maps: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::Input {
            path: dir.to_owned(),
            reason: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("exr")))
        .collect();
    maps.sort();
    Ok(maps)
}

/// Measures one map at face size `size` with pyramids of several K; `row` hears it.
pub fn calibrate_map(
    map: &Path,
    size: u32,
    settings: &Settings,
    executor: &dyn Executor,
) -> Result<CalibrationRow> {
    let (base, _) = load_input(map, Some(size), &SanitizeOptions::default())?;
    let exact_settings = settings.exact();
    let exact_plan = Plan::new(size, &exact_settings)?;
    let exact = executor.bake(&base, &exact_plan, &mut |_| {})?.0;
    let mut worst = (0.0f64, 0u32, 0.0f64, 0.0f64);
    for k in [0.7, 1.0, 1.5, 2.0, 3.0] {
        let mut s = exact_settings.clone();
        s.pyramid_moments = settings.pyramid_moments;
        s.source = Some(SourcePolicy::Pyramid);
        s.min_kernel_texels = k;
        let plan = Plan::new(size, &s)?;
        let cube = executor.bake(&base, &plan, &mut |_| {})?.0;
        for (lp, (a, e)) in plan
            .levels
            .iter()
            .zip(cube.levels.iter().zip(&exact.levels))
        {
            if let Source::Pyramid(_) = lp.source {
                let x = &exact_plan.levels[lp.level as usize];
                let sigma = kernel_sigma(x.kernel, x.half_angle_rad, x.cosine_power);
                let radius = sigma * lp.source_size as f64 / 2.0;
                let err = level_metrics(a, e).rel_l1;
                if err * radius * radius > worst.0 {
                    worst = (err * radius * radius, lp.level, radius, err);
                }
            }
        }
    }
    Ok(CalibrationRow {
        map: map
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned(),
        error_k2: worst.0,
        level: worst.1,
        k: worst.2,
        error: worst.3,
    })
}
