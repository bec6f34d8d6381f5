//! The speed / accuracy trade, measured: a spread of source policies baked on one executor and
//! compared with the exact result, as a table and a plot (`cubefilter tradeoff`).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::bake::Executor;
use crate::cube;
use crate::io::{decode_texels, encode_texels, OutputFormat};
use crate::plan::{Plan, Settings, SourcePolicy};
use crate::preview::Picture;
use crate::{CubeLevel, Cubemap, Result};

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
        let omega: Vec<f64> = (0..n * n)
            .map(|k| cube::texel_solid_angle(k % n, k / n, n))
            .collect();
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

/// One measured setting.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub name: String,
    pub milliseconds: f64,
    pub texels_inside: u64,
    pub overall: Metrics,
    pub levels: Vec<Metrics>,
    /// The plan's predicted relative L1 per level (0 where it predicts none).
    pub predicted: Vec<f64>,
}

/// The settings a trade table measures, derived from `base` (whose schedule they keep).
pub fn spread(base: &Settings) -> Vec<(String, Settings)> {
    let with = |f: &dyn Fn(&mut Settings)| {
        let mut s = base.clone();
        s.max_error = None;
        f(&mut s);
        s
    };
    let mut v = vec![
        (
            "exact".to_string(),
            with(&|s| s.source = Some(SourcePolicy::Exact)),
        ),
        (
            "chain".to_string(),
            with(&|s| s.source = Some(SourcePolicy::Chain)),
        ),
    ];
    let mut ks = vec![0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 4.0];
    if !ks.contains(&base.min_kernel_texels) {
        ks.push(base.min_kernel_texels);
        ks.sort_by(f64::total_cmp);
    }
    for k in ks {
        v.push((
            pyramid_name(k),
            with(&|s| {
                s.source = Some(SourcePolicy::Pyramid);
                s.min_kernel_texels = k;
            }),
        ));
    }
    // The preset's pyramid by moments: what they buy (cosine-power kernels).
    for k in [base.min_kernel_texels, 1.0] {
        v.push((
            format!("{} moments", pyramid_name(k)),
            with(&|s| {
                s.source = Some(SourcePolicy::Pyramid);
                s.min_kernel_texels = k;
                s.pyramid_moments = true;
            }),
        ));
    }
    v.push((
        "max-error 0.005 moments".to_string(),
        with(&|s| {
            s.max_error = Some(0.005);
            s.pyramid_moments = true;
        }),
    ));
    for e in [0.01, 0.005, 0.002] {
        v.push((format!("max-error {e}"), with(&|s| s.max_error = Some(e))));
    }
    v
}

/// The trade table's name for `--source pyramid --min-kernel-texels k`.
pub fn pyramid_name(k: f64) -> String {
    format!("pyramid K={k}")
}

/// Bakes every setting on `executor` (exact first, as the reference) and measures it; the
/// settings named in `storage_rows` are measured again as each smaller file format holds them.
pub fn run(
    executor: &Executor,
    base: &CubeLevel,
    settings: &[(String, Settings)],
    storage_rows: &[String],
    progress: &mut dyn FnMut(&Row),
) -> Result<Vec<Row>> {
    // Time the bakes, not the first-use compilation of their pipelines or their tables.
    for (_, s) in settings {
        executor.prepare(&Plan::new(base.face_size, s)?);
    }
    let mut exact: Option<Cubemap> = None;
    let mut rows = Vec::new();
    for (name, s) in settings {
        let plan = Plan::new(base.face_size, s)?;
        let start = Instant::now();
        let (cube, reports) = executor.bake(base, &plan, &mut |_| {})?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let reference = exact.get_or_insert_with(|| cube.clone());
        let row = Row {
            name: name.clone(),
            milliseconds: ms,
            texels_inside: reports.iter().map(|r| r.texels_inside).sum(),
            overall: cube_metrics(&cube, reference),
            levels: per_level_metrics(&cube, reference),
            predicted: plan.levels.iter().map(|l| l.predicted_error).collect(),
        };
        progress(&row);
        // What the file formats cost on top: the exact result and the default pyramid as
        // written in each smaller format (encoded and decoded as the KTX2 writer does).
        let mut extra = Vec::new();
        if storage_rows.contains(name) {
            for format in [
                OutputFormat::Rgba16Float,
                OutputFormat::Rgb9e5,
                OutputFormat::B10g11r11,
            ] {
                let start = Instant::now();
                let stored = stored_as(&cube, format);
                let extra_ms = start.elapsed().as_secs_f64() * 1e3;
                extra.push(Row {
                    name: format!("{name} as {}", format.name()),
                    milliseconds: row.milliseconds + extra_ms,
                    overall: cube_metrics(&stored, reference),
                    levels: per_level_metrics(&stored, reference),
                    ..row.clone()
                });
            }
        }
        rows.push(row);
        for r in extra {
            progress(&r);
            rows.push(r);
        }
    }
    Ok(rows)
}

/// `cube` as it reads back from a file in `format` (clamped to its ceilings, rounded).
pub fn stored_as(cube: &Cubemap, format: OutputFormat) -> Cubemap {
    let mut out = cube.clone();
    for level in &mut out.levels {
        let mut bytes = Vec::new();
        encode_texels(&level.texels, format, &mut bytes);
        level.texels = decode_texels(&bytes, format);
    }
    out
}

/// The trade as a Markdown table: time against error, per setting.
pub fn table(rows: &[Row]) -> String {
    use std::fmt::Write;
    let exact_ms = rows.first().map_or(1.0, |r| r.milliseconds);
    let mut s = String::new();
    let _ = writeln!(s, "| setting | ms | speed-up | inside taps | rel. L1 | rel. RMSE | max rel. | PSNR log2(1+x) dB | worst level L1 (predicted) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let (worst, k) = r
            .levels
            .iter()
            .enumerate()
            .fold((0.0f64, 0usize), |(w, k), (i, m)| {
                if m.rel_l1 > w {
                    (m.rel_l1, i)
                } else {
                    (w, k)
                }
            });
        let _ = writeln!(
            s,
            "| {} | {:.0} | {:.1}× | {:.3e} | {:.2e} | {:.2e} | {:.2e} | {:.1} | {:.2e} at L{k} ({:.1e}) |",
            r.name,
            r.milliseconds,
            exact_ms / r.milliseconds,
            r.texels_inside as f64,
            r.overall.rel_l1,
            r.overall.rel_rmse,
            r.overall.max_rel,
            r.overall.psnr_log,
            worst,
            r.predicted.get(k).copied().unwrap_or(0.0)
        );
    }
    s
}

/// A log-log plot of time (x) against relative L1 error (y), one labelled point per setting
/// (the exact result, error 0, sits on the bottom edge). Of the rows for storage formats only
/// the exact result's are drawn: the others would sit on their setting's point.
pub fn plot(rows: &[Row], path: &Path, title: &str) -> Result<()> {
    let rows: Vec<&Row> = rows
        .iter()
        .filter(|r| !r.name.contains(" as ") || r.name.starts_with("exact "))
        .collect();
    let (w, h) = (900u32, 560u32);
    let (left, right, top, bottom) = (90u32, 30u32, 40u32, 60u32);
    // Dark like the preview figure (the built-in font draws light ink).
    let mut pic = Picture::new(w, h, [24, 24, 24]);
    let ink = [225, 225, 225];
    let (t0, t1) = rows.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
        (a.min(r.milliseconds), b.max(r.milliseconds))
    });
    let (x0, x1) = ((t0 * 0.7).log10().floor(), (t1 * 1.4).log10().ceil());
    let (y0, y1) = (-7.0f64, 0.0f64);
    let px = |t: f64| left as f64 + (t.log10() - x0) / (x1 - x0) * (w - left - right) as f64;
    let py = |e: f64| {
        top as f64
            + (y1 - e.max(1e-7).log10().clamp(y0, y1)) / (y1 - y0) * (h - top - bottom) as f64
    };
    // Axes and decade grid.
    for x in left..w - right {
        pic.put(x, h - bottom, ink);
    }
    for y in top..=h - bottom {
        pic.put(left, y, ink);
    }
    for d in (x0 as i32)..=(x1 as i32) {
        let x = px(10f64.powi(d)) as u32;
        for y in (top..h - bottom).step_by(4) {
            pic.put(x, y, [70, 70, 70]);
        }
        let label = if d >= 3 {
            format!("{}S", 10f64.powi(d - 3))
        } else {
            format!("{}MS", 10f64.powi(d))
        };
        pic.text(x.saturating_sub(12), h - bottom + 8, &label, 2);
    }
    for d in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(d)) as u32;
        for x in (left..w - right).step_by(4) {
            pic.put(x, y, [70, 70, 70]);
        }
        pic.text(8, y.saturating_sub(7), &format!("1E{d}"), 2);
    }
    pic.text(left, 10, title, 2);
    pic.text(
        w / 2 - 120,
        h - 22,
        "TIME (LOG)  VS  REL. L1 ERROR (LOG)",
        2,
    );
    // Label boxes placed so far, to keep labels of nearby points from overlapping.
    let mut placed: Vec<(i64, i64, i64, i64)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let (x, y) = (px(r.milliseconds) as i64, py(r.overall.rel_l1) as i64);
        let c = [
            [235, 90, 80],
            [90, 150, 245],
            [90, 210, 120],
            [240, 190, 60],
        ][i % 4];
        for dy in -4i64..=4 {
            for dx in -4i64..=4 {
                if dx * dx + dy * dy <= 16 {
                    pic.put((x + dx) as u32, (y + dy) as u32, c);
                }
            }
        }
        // The first of a few spots beside the point whose box (6 px a glyph, 7 high) is free.
        let width = 6 * r.name.chars().count() as i64;
        let spots = [
            (x + 8, y - 14),
            (x + 8, y + 7),
            (x - 8 - width, y - 14),
            (x - 8 - width, y + 7),
            (x + 8, y - 24),
            (x + 8, y + 17),
            (x - 8 - width, y - 24),
            (x - 8 - width, y + 17),
        ];
        let free = |&(lx, ly): &(i64, i64)| {
            placed
                .iter()
                .all(|&(ax, ay, bx, by)| lx + width < ax || lx > bx || ly + 7 < ay || ly > by)
        };
        let (lx, ly) = spots.iter().copied().find(free).unwrap_or(spots[i % 2]);
        placed.push((lx, ly, lx + width, ly + 7));
        pic.text(lx.max(0) as u32, ly.max(0) as u32, &r.name, 1);
    }
    pic.write_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_cubes_read_back_as_their_format_holds_them() {
        let mut level = CubeLevel::filled(2, [1.0, 0.5, 0.25, 1.0]);
        level.set(3, 1, 0, [1e5, 1.0 + 1.0 / 4096.0, 3.0, 1.0]);
        let cube = Cubemap::from_level(level);
        let half = stored_as(&cube, OutputFormat::Rgba16Float);
        // Exactly representable values survive; 1e5 is clamped to f16's ceiling and 1 + 2⁻¹²
        // rounds to 1 (f16 keeps 10 mantissa bits).
        assert_eq!(half.levels[0].get(0, 0, 0), [1.0, 0.5, 0.25, 1.0]);
        assert_eq!(half.levels[0].get(3, 1, 0), [65504.0, 1.0, 3.0, 1.0]);
        assert_eq!(stored_as(&cube, OutputFormat::Rgba32Float), cube);
        let m = cube_metrics(&half, &cube);
        assert!(m.rel_l1 > 0.0 && m.max_rel > 0.3, "{m:?}");
    }
}
