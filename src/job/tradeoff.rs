//! The speed / accuracy trade, measured: a spread of source policies baked on one executor and
//! compared with the exact result, as a table and a plot (`cubefilter tradeoff`).

use std::time::Instant;

use serde::Serialize;

use super::accuracy::{bake_measured, Measured};
use crate::exec::Executor;
use crate::io::{decode_texels, encode_texels, OutputFormat};
use crate::measure::metrics::{cube_metrics, per_level_metrics, Metrics};
use crate::pictures::plot::PlotPoint;
use crate::plan::{Plan, Settings, SourcePolicy};
use crate::report::MeasuredError;
use crate::{CubeLevel, Cubemap, Result};

/// One measured setting.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The setting's name in the table ("exact", "pyramid K=0.7", "… as rgb9e5").
    pub name: String,
    /// Wall time of its bake (and, for "… as FMT", the encoding), milliseconds.
    pub milliseconds: f64,
    /// Taps inside the cones, over every level.
    pub texels_inside: u64,
    /// The error against the exact result, every level weighing as one sphere.
    pub overall: Metrics,
    /// The error against the exact result, per level.
    pub levels: Vec<Metrics>,
    /// The plan's predicted relative L1 per level (0 where it predicts none).
    pub predicted: Vec<f64>,
    /// Per level, the error the bake measured on this scene (`job::accuracy`): `None` for
    /// levels that are exact by construction (from the base, copied, chained).
    pub measured: Vec<Option<MeasuredError>>,
}

impl Row {
    /// Smallest and largest measured estimate over true error of the levels measured with a
    /// true error above 1e-4 (below, both are f32 rounding): how well the estimator knows
    /// this scene. `None` where no level qualifies.
    pub fn estimate_ratio(&self) -> Option<(f64, f64)> {
        let ratios: Vec<f64> = self
            .levels
            .iter()
            .zip(&self.measured)
            .filter_map(|(t, m)| m.as_ref().filter(|m| m.samples > 0).map(|m| (t.rel_l1, m)))
            .filter(|(t, _)| *t > 1e-4)
            .map(|(t, m)| m.estimate / t)
            .collect();
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(0.0f64, f64::max);
        (!ratios.is_empty()).then_some((lo, hi))
    }
}

/// The settings a trade table measures, derived from `base` (whose schedule they keep).
pub fn spread(base: &Settings) -> Vec<(String, Settings)> {
    // Each row sets its own source; moments only change pyramid sources (`Settings::validate`).
    let with = |f: &dyn Fn(&mut Settings)| {
        let mut s = base.clone();
        s.max_error = None;
        f(&mut s);
        s
    };
    let unpyramided = |policy: SourcePolicy| {
        with(&|s: &mut Settings| {
            s.source = Some(policy);
            s.pyramid_moments = false;
        })
    };
    let mut v = vec![
        ("exact".to_string(), unpyramided(SourcePolicy::Exact)),
        ("chain".to_string(), unpyramided(SourcePolicy::Chain)),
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
    // The preset's pyramid by moments: what they buy (cosine-power and GGX kernels).
    if base.moments_apply() {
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
                s.source = None;
                s.max_error = Some(0.005);
                s.pyramid_moments = true;
            }),
        ));
    }
    for e in [0.01, 0.005, 0.002] {
        v.push((
            format!("max-error {e}"),
            with(&|s| {
                s.source = None;
                s.max_error = Some(e);
            }),
        ));
    }
    v
}

/// The settings whose results are measured again as each smaller file format holds them
/// ([`STORAGE_FORMATS`]): the exact result and the preset's default pyramid.
pub fn storage_rows(base: &Settings) -> Vec<String> {
    vec!["exact".to_string(), pyramid_name(base.min_kernel_texels)]
}

/// The smaller file formats of the "… as FMT" rows.
pub const STORAGE_FORMATS: [OutputFormat; 3] = [
    OutputFormat::Rgba16Float,
    OutputFormat::Rgb9e5,
    OutputFormat::B10g11r11,
];

/// How many rows [`run`] gives for `settings`: one per setting, and one per storage format for
/// each setting named in `storage_rows`.
pub fn row_count(settings: &[(String, Settings)], storage_rows: &[String]) -> usize {
    let stored = settings
        .iter()
        .filter(|(name, _)| storage_rows.contains(name))
        .count();
    settings.len() + stored * STORAGE_FORMATS.len()
}

/// What a trade run will measure, in words: "15 settings (21 rows with the storage formats)".
pub fn measuring(settings: &[(String, Settings)], storage_rows: &[String]) -> String {
    let rows = row_count(settings, storage_rows);
    let noun = |n: usize, one: &str| format!("{n} {one}{}", if n == 1 { "" } else { "s" });
    if rows == settings.len() {
        noun(settings.len(), "setting")
    } else {
        format!(
            "{} ({} with the storage formats)",
            noun(settings.len(), "setting"),
            noun(rows, "row")
        )
    }
}

/// The trade table's name for `--source pyramid --min-kernel-texels k`.
pub fn pyramid_name(k: f64) -> String {
    format!("pyramid K={k}")
}

/// Bakes every setting on `executor` (exact first, as the reference) and measures it; the
/// settings named in `storage_rows` are measured again as each smaller file format holds them.
pub fn run(
    executor: &dyn Executor,
    base: &CubeLevel,
    settings: &[(String, Settings)],
    storage_rows: &[String],
    progress: &mut dyn FnMut(&Row),
) -> Result<Vec<Row>> {
    // Time the bakes, not the first-use compilation of their pipelines or their tables.
    for (_, s) in settings {
        executor.prepare(&Plan::first_choice(base.face_size, s)?)?;
    }
    let mut exact: Option<Cubemap> = None;
    let mut rows = Vec::new();
    for (name, s) in settings {
        let start = Instant::now();
        let Measured {
            plan,
            cube,
            reports,
            ..
        } = bake_measured(executor, base, s, &mut |_| {})?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let reference = exact.get_or_insert_with(|| cube.clone());
        let row = Row {
            name: name.clone(),
            milliseconds: ms,
            texels_inside: reports.iter().map(|r| r.texels_inside).sum(),
            overall: cube_metrics(&cube, reference),
            levels: per_level_metrics(&cube, reference),
            predicted: plan.levels.iter().map(|l| l.predicted_error).collect(),
            measured: reports.iter().map(|r| r.measured_error.clone()).collect(),
        };
        progress(&row);
        // What the file formats cost on top: the exact result and the default pyramid as
        // written in each smaller format (encoded and decoded as the KTX2 writer does).
        let mut extra = Vec::new();
        if storage_rows.contains(name) {
            for format in STORAGE_FORMATS {
                let start = Instant::now();
                let stored = stored_as(&cube, format);
                let extra_ms = start.elapsed().as_secs_f64() * 1e3;
                extra.push(Row {
                    name: format!("{name} as {}", format.name()),
                    milliseconds: row.milliseconds + extra_ms,
                    overall: cube_metrics(&stored, reference),
                    levels: per_level_metrics(&stored, reference),
                    // What the bake measured is the bake's error, not the format's.
                    measured: Vec::new(),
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
    let _ = writeln!(s, "| setting | ms | speed-up | inside taps | rel. L1 | rel. RMSE | max rel. | PSNR log2(1+x) dB | worst level L1 (predicted) | measured there (bound) | measured / true |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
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
        let measured = match r.measured.get(k).cloned().flatten() {
            Some(m) => format!("{:.2e} ({:.2e})", m.estimate, m.bound),
            None => "-".into(),
        };
        let ratio = match r.estimate_ratio() {
            Some((lo, hi)) => format!("{lo:.2}–{hi:.2}"),
            None => "-".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {:.0} | {:.1}× | {:.3e} | {:.2e} | {:.2e} | {:.2e} | {:.1} | {:.2e} at L{k} ({:.1e}) | {measured} | {ratio} |",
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

/// The rows as plot points: of the rows for storage formats only the exact result's are drawn
/// (the others would sit on their setting's point).
pub fn plot_points(rows: &[Row]) -> Vec<PlotPoint> {
    rows.iter()
        .filter(|r| !r.name.contains(" as ") || r.name.starts_with("exact "))
        .map(|r| PlotPoint {
            name: r.name.clone(),
            milliseconds: r.milliseconds,
            rel_l1: r.overall.rel_l1,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_count_names_the_storage_rows_it_adds() {
        let base = Settings::cmft();
        let spread = spread(&base);
        let stored = storage_rows(&base);
        assert_eq!(spread.len(), 15);
        assert_eq!(row_count(&spread, &stored), 21);
        assert_eq!(
            measuring(&spread, &stored),
            "15 settings (21 rows with the storage formats)"
        );
        let only: Vec<_> = spread
            .iter()
            .filter(|(n, _)| n == "exact" || n == "chain")
            .cloned()
            .collect();
        assert_eq!(
            measuring(&only, &stored),
            "2 settings (5 rows with the storage formats)"
        );
        assert_eq!(measuring(&only[1..], &stored), "1 setting");
    }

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
