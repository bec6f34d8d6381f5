//! How far a result is from the exact one: solid-angle-weighted error metrics per level and
//! over a whole chain (what `tradeoff`, the calibration and the tests measure).

use serde::Serialize;

use crate::geometry::cube;
use crate::{CubeLevel, Cubemap};

/// Errors of a result against the exact one, all weighted by texel solid angle.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Metrics {
    /// Σ Ω·|a − e| / Σ Ω·|e| over RGB.
    pub rel_l1: f64,
    /// √(Σ Ω·(a − e)² / Σ Ω·e²) over RGB.
    pub rel_rmse: f64,
    /// Largest |a − e| / |e| of any texel and channel (|e| floored at 1e-3 of the level mean).
    pub max_rel: f64,
    /// PSNR in dB of log2(1 + x), peak = the exact level's largest log2(1 + x).
    pub psnr_log: f64,
}

#[derive(Default)]
struct Sums {
    abs: f64,
    abs_ref: f64,
    sq: f64,
    sq_ref: f64,
    log_sq: f64,
    weight: f64,
    log_peak: f64,
    max_rel: f64,
}

impl Sums {
    fn add_level(&mut self, a: &CubeLevel, e: &CubeLevel) {
        let n = e.face_size;
        let omega = cube::face_solid_angles(n);
        let mean = e
            .texels
            .iter()
            .map(|t| (t[0] + t[1] + t[2]) as f64)
            .sum::<f64>()
            / (3 * e.texels.len()) as f64;
        let floor = 1e-3 * mean.max(1e-30);
        for (i, (x, y)) in a.texels.iter().zip(&e.texels).enumerate() {
            let w = omega[i % (n * n) as usize];
            for c in 0..3 {
                let (av, ev) = (x[c] as f64, y[c] as f64);
                let d = av - ev;
                self.abs += w * d.abs();
                self.abs_ref += w * ev.abs();
                self.sq += w * d * d;
                self.sq_ref += w * ev * ev;
                let (la, le) = ((1.0 + av.max(0.0)).log2(), (1.0 + ev.max(0.0)).log2());
                self.log_sq += w * (la - le) * (la - le);
                self.weight += w;
                self.log_peak = self.log_peak.max(le);
                self.max_rel = self.max_rel.max(d.abs() / ev.abs().max(floor));
            }
        }
    }

    fn metrics(&self) -> Metrics {
        let mse = self.log_sq / self.weight.max(1e-300);
        Metrics {
            rel_l1: self.abs / self.abs_ref.max(1e-300),
            rel_rmse: (self.sq / self.sq_ref.max(1e-300)).sqrt(),
            max_rel: self.max_rel,
            psnr_log: if mse > 0.0 {
                10.0 * (self.log_peak * self.log_peak / mse).log10()
            } else {
                f64::INFINITY
            },
        }
    }
}

/// Metrics of one level against the exact level.
pub fn level_metrics(actual: &CubeLevel, exact: &CubeLevel) -> Metrics {
    let mut s = Sums::default();
    s.add_level(actual, exact);
    s.metrics()
}

/// Metrics over every level, each level weighing as one sphere.
pub fn cube_metrics(actual: &Cubemap, exact: &Cubemap) -> Metrics {
    let mut s = Sums::default();
    for (a, e) in actual.levels.iter().zip(&exact.levels) {
        s.add_level(a, e);
    }
    s.metrics()
}

/// Metrics of each level against the exact level.
pub fn per_level_metrics(actual: &Cubemap, exact: &Cubemap) -> Vec<Metrics> {
    actual
        .levels
        .iter()
        .zip(&exact.levels)
        .map(|(a, e)| level_metrics(a, e))
        .collect()
}
