//! What a bake did, level by level: the per-level report both executors fill in, and the table
//! the benchmark and the bake print. Sits above the plan and below the executors.

use serde::Serialize;

use crate::measure::seam::SeamStats;
use crate::plan::{Kernel, LevelPlan, Source};

/// What a running bake tells its caller.
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// `fraction` (0..=1) of level `level`'s gather is done: the GPU executor says so after
    /// every submission, so that a long level shows movement.
    Work {
        /// The level.
        level: u32,
        /// The share of its gathers done, 0..=1 (a split level's core and tail together).
        fraction: f64,
    },
    /// A level is finished.
    Level(&'a LevelReport),
}

/// What one gather visited.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TapCounts {
    /// Texels whose inside test ran.
    pub visited: u64,
    /// Texels that passed it.
    pub inside: u64,
}

impl std::ops::AddAssign for TapCounts {
    fn add_assign(&mut self, o: Self) {
        self.visited += o.visited;
        self.inside += o.inside;
    }
}

/// What one level of a bake did: its plan in brief, its tap counts, its time and its seams.
#[derive(Clone, Debug, Serialize)]
pub struct LevelReport {
    /// The mip level, 0 the largest.
    pub level: u32,
    /// Its face size.
    pub face_size: u32,
    /// The fall-off it was filtered with.
    pub kernel: Kernel,
    /// Half-angle of the gathered cone, radians.
    pub half_angle_rad: f64,
    /// The same half-angle in degrees.
    pub half_angle_deg: f64,
    /// As [`LevelPlan::cosine_power`]: the exponent n, GGX's α², or 0.
    pub cosine_power: f64,
    /// What the level gathered from.
    pub source: Source,
    /// Face size of that source.
    pub source_size: u32,
    /// Texels of the level, 6·N².
    pub output_texels: u64,
    /// Source texels whose inside test ran.
    pub texels_visited: u64,
    /// Source texels that were inside the cone (and so weighted into the result).
    pub texels_inside: u64,
    /// Wall time of the level's passes and its readback, milliseconds.
    pub milliseconds: f64,
    /// The device's own time for the level's gather, milliseconds, from GPU timestamp queries
    /// (the passes' start to end, summed over its submissions); `None` on the CPU, for copied
    /// levels, and where the device has no timestamp queries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_milliseconds: Option<f64>,
    /// How the GPU gather walked the level (the name of `gpu::schedule::Schedule`); `None` on the CPU
    /// and for copied levels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub schedule: Option<&'static str>,
    /// Seam metric of the level as the gather left it, where a pass changed it afterwards (an
    /// edge fixup, or cmft's mean of six on the 1×1 level).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seam_before: Option<SeamStats>,
    /// Seam metric of the level as written (`None` only where an executor did not measure it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seam_after: Option<SeamStats>,
    /// The level's error against the exact gather, measured on this scene (`job::accuracy`);
    /// `None` for levels gathered from the base, copied, or chained, and where no check ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_error: Option<MeasuredError>,
    /// Solid-angle mean of the level over that of the base (RGB summed): a normalised filter
    /// keeps 1; `None` where it was not computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub energy: Option<f64>,
    /// Share of the sphere (by solid angle) that no output texel's cone reaches; reported where
    /// it is above 1e-3 (the CubeMapGen chain's narrow cones on small levels).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unsampled: Option<f64>,
    /// Tiles baked again from a finer source where the level's check found its error, the
    /// rest kept from `source` (`job::accuracy`); `None` where the whole level is one source's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patch: Option<Patch>,
}

/// Tiles of a level baked again from a finer source where its check found the error.
#[derive(Clone, Debug, Serialize)]
pub struct Patch {
    /// The finer source ([`level_source_label`]).
    pub source: String,
    /// Tiles baked again.
    pub tiles: u32,
    /// Their side, in texels.
    pub tile_size: u32,
    /// Their share of the level's texels.
    pub share: f64,
}

/// A level's error against the exact gather, estimated from exact gathers at a sample of its
/// texels (`job::accuracy`): solid-angle-weighted relative L1, as `measure::metrics` defines it.
#[derive(Clone, Debug, Serialize)]
pub struct MeasuredError {
    /// The estimate.
    pub estimate: f64,
    /// The estimate plus two standard errors (the estimate itself where every texel was
    /// gathered): what `--max-error` holds the level to.
    pub bound: f64,
    /// Texels gathered exactly.
    pub samples: u32,
    /// Every texel of the level was gathered exactly: the estimate is the error.
    pub all_texels: bool,
    /// Expected taps of those exact gathers.
    pub exact_taps: f64,
    /// Sources the level was baked from before this one, whose measured bound missed the
    /// target (`source_label`: "P2", "P2 moments"; empty where the first choice held).
    pub refined_from: Vec<String>,
}

impl LevelReport {
    /// Adds a patch's work (`other`, the bake of some of this level's tiles) to this level's.
    pub fn add_work(&mut self, other: &LevelReport) {
        self.texels_visited += other.texels_visited;
        self.texels_inside += other.texels_inside;
        self.milliseconds += other.milliseconds;
        self.device_milliseconds = match (self.device_milliseconds, other.device_milliseconds) {
            (Some(a), Some(b)) => Some(a + b),
            _ => None,
        };
    }

    /// The report of level `lp` from its tap counts and time; schedule and seams are filled in
    /// by the walk.
    pub fn new(lp: &LevelPlan, counts: TapCounts, milliseconds: f64) -> Self {
        LevelReport {
            level: lp.level,
            face_size: lp.face_size,
            kernel: lp.kernel,
            half_angle_rad: lp.half_angle_rad,
            half_angle_deg: lp.half_angle_rad.to_degrees(),
            cosine_power: lp.cosine_power,
            source: lp.source,
            source_size: lp.source_size,
            output_texels: 6 * (lp.face_size as u64).pow(2),
            texels_visited: counts.visited,
            texels_inside: counts.inside,
            milliseconds,
            device_milliseconds: None,
            schedule: None,
            seam_before: None,
            seam_after: None,
            measured_error: None,
            energy: None,
            unsampled: None,
            patch: None,
        }
    }

    /// Fraction of visited texels that were inside the cone; `None` where the level visited
    /// none (a copied level has no cone).
    pub fn efficiency(&self) -> Option<f64> {
        ratio(self.texels_inside, self.texels_visited)
    }
}

fn ratio(inside: u64, visited: u64) -> Option<f64> {
    (visited > 0).then(|| inside as f64 / visited as f64)
}

/// A fraction as the table's percentage, "-" where there is none.
fn percent(fraction: Option<f64>) -> String {
    fraction.map_or("-".to_string(), |f| format!("{:.1} %", 100.0 * f))
}

/// Milliseconds as the table prints them, "-" where there are none.
fn milliseconds(ms: Option<f64>) -> String {
    ms.map_or("-".to_string(), |ms| format!("{ms:.1}"))
}

/// Inside-texels per second, "-" where nothing was gathered.
fn rate(inside: u64, visited: u64, milliseconds: f64) -> String {
    match visited {
        0 => "-".to_string(),
        _ => format!("{:.3e}", inside as f64 / (milliseconds.max(1e-6) * 1e-3)),
    }
}

/// Per-level table: the one the benchmark and the bake print.
pub fn level_table(levels: &[LevelReport]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| level | size | half-angle° | walk | output texels | visited | inside | inside/visited | ms | device ms | inside/s |"
    );
    let _ = writeln!(s, "|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    let (mut visited, mut inside, mut ms, mut out) = (0u64, 0u64, 0.0f64, 0u64);
    // Summed where every gathered level has it.
    let mut device_ms = Some(0.0);
    for l in levels {
        visited += l.texels_visited;
        inside += l.texels_inside;
        ms += l.milliseconds;
        out += l.output_texels;
        if l.texels_visited > 0 {
            device_ms = device_ms.zip(l.device_milliseconds).map(|(a, b)| a + b);
        }
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {} | {} | {:.3e} | {:.3e} | {} | {:.1} | {} | {} |",
            l.level,
            l.face_size,
            l.half_angle_deg,
            l.schedule.unwrap_or("-"),
            l.output_texels,
            l.texels_visited as f64,
            l.texels_inside as f64,
            percent(l.efficiency()),
            l.milliseconds,
            milliseconds(l.device_milliseconds),
            rate(l.texels_inside, l.texels_visited, l.milliseconds)
        );
    }
    // Over the levels that gathered: a copied level adds nothing to either count.
    let _ = writeln!(
        s,
        "| all | | | | {} | {:.3e} | {:.3e} | {} | {:.1} | {} | {} |",
        out,
        visited as f64,
        inside as f64,
        percent(ratio(inside, visited)),
        ms,
        milliseconds(device_ms.filter(|_| visited > 0)),
        rate(inside, visited, ms)
    );
    s
}

/// A level's source in brief: "base", "L3" (an earlier level), "P2" (pyramid level 2),
/// "P2 moments".
pub fn source_label(source: Source, moments: bool) -> String {
    match source {
        Source::Base => "base".to_string(),
        Source::Level(k) => format!("L{k}"),
        Source::Pyramid(p) if moments => format!("P{p} moments"),
        Source::Pyramid(p) => format!("P{p}"),
    }
}

/// A level's source as [`source_label`] names it, the tail's source where it is split, and the
/// size it was gathered at where it was upsampled: "P6 moments at 256²", "P2 moments, tail P3".
pub fn level_source_label(lp: &crate::plan::LevelPlan) -> String {
    let mut label = source_label(lp.source, lp.moments);
    if let Some(tail) = lp.tail_gathered() {
        label = format!("{label}, tail {}", source_label(tail.source, false));
    }
    match lp.upsample_from {
        Some(size) => format!("{label} at {size}²"),
        None => label,
    }
}

/// A level's source as its report names it: [`level_source_label`], and a patch's share and
/// source where it has one ("P2 moments + 6.2 % P1 moments").
pub fn level_label(lp: &LevelPlan, report: &LevelReport) -> String {
    match &report.patch {
        Some(p) => format!(
            "{} + {:.1} % {}",
            level_source_label(lp),
            100.0 * p.share,
            p.source
        ),
        None => level_source_label(lp),
    }
}

/// Per level, the error model's prediction beside the error measured on the scene, the
/// sources a level was refined from, and its energy (`bake` prints it after the level table);
/// `None` where no level was measured.
pub fn accuracy_table(plan: &crate::plan::Plan, levels: &[LevelReport]) -> Option<String> {
    use std::fmt::Write;
    if levels.iter().all(|l| l.measured_error.is_none()) {
        return None;
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| level | source | predicted | measured | bound | exact texels | refined from | energy |"
    );
    let _ = writeln!(s, "|---:|---|---:|---:|---:|---:|---|---:|");
    for (l, lp) in levels.iter().zip(&plan.levels) {
        let m = l.measured_error.as_ref();
        let num = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2e}"));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            l.level,
            level_label(lp, l),
            num((lp.predicted_error > 0.0).then_some(lp.predicted_error)),
            num(m.filter(|m| m.samples > 0).map(|m| m.estimate)),
            num(m.filter(|m| m.samples > 0).map(|m| m.bound)),
            m.filter(|m| m.samples > 0)
                .map_or("-".to_string(), |m| match m.all_texels {
                    true => format!("all {}", m.samples),
                    false => m.samples.to_string(),
                }),
            m.map_or(String::new(), |m| m.refined_from.join(", ")),
            l.energy.map_or("-".to_string(), |e| format!("{e:.3}"))
        );
    }
    Some(s)
}

/// Warnings about levels a shader should not trust as they are: cones that leave part of the
/// sphere unsampled, and so a mean that drifts from the base's.
pub fn level_warnings(levels: &[LevelReport]) -> Vec<String> {
    levels
        .iter()
        .filter_map(|l| {
            let u = l.unsampled?;
            Some(format!(
                "level {} ({}²): its cones (half-angle {:.2}°) leave {:.1} % of the sphere unsampled; its mean is {:.3}× the base's",
                l.level,
                l.face_size,
                l.half_angle_deg,
                100.0 * u,
                l.energy.unwrap_or(f64::NAN)
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Plan, Settings};

    fn row<'a>(table: &'a str, first: &str) -> Vec<&'a str> {
        let line = table
            .lines()
            .find(|l| l.starts_with(&format!("| {first} |")))
            .unwrap_or_else(|| panic!("no row {first} in\n{table}"));
        line.split('|').map(str::trim).collect()
    }

    #[test]
    fn a_copied_level_shows_no_ratio_and_the_total_counts_only_gathers() {
        let plan = Plan::new(8, &Settings::ggx()).unwrap();
        assert!(
            plan.levels[0].copy_source,
            "GGX level 0 is the source, copied"
        );
        let copied = LevelReport::new(&plan.levels[0], TapCounts::default(), 0.5);
        let gathered = LevelReport::new(
            &plan.levels[1],
            TapCounts {
                visited: 1000,
                inside: 750,
            },
            2.0,
        );
        assert_eq!(copied.efficiency(), None);
        assert_eq!(gathered.efficiency(), Some(0.75));
        let table = level_table(&[copied, gathered]);
        // Columns: "", level, size, half-angle, walk, output, visited, inside, ratio, ms, rate.
        let (l0, l1, all) = (row(&table, "0"), row(&table, "1"), row(&table, "all"));
        assert_eq!((l0[8], l0[10]), ("-", "-"), "{table}");
        assert_eq!(l1[8], "75.0 %", "{table}");
        assert_eq!(all[8], "75.0 %", "{table}");
        assert_eq!(all[6], "1.000e3", "{table}");
        let only_copied =
            level_table(&[LevelReport::new(&plan.levels[0], TapCounts::default(), 0.5)]);
        assert_eq!(row(&only_copied, "all")[8], "-", "{only_copied}");
    }
}
