//! Accuracy measured on the scene being baked. Every level gathered from a coarser source than
//! the base (a pyramid level) is compared with the exact gather at a sample of its texels,
//! stratified over the sphere and weighted toward where its energy is, and its error (the
//! solid-angle-weighted relative L1 of `measure::metrics`) is estimated with a bound. With
//! `--max-error E` a level whose bound is above E is baked again from a finer source until it
//! holds (the base, where nothing coarser does), first only in the tiles where its sample found
//! the error where that can pay (`job::patch`): no level is left above E.

use std::collections::HashMap;
use std::time::Instant;

use serde::Serialize;

use crate::exec::Executor;
use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::measure::seam::seam_stats;
use crate::plan::{predicted_upsample_error, LevelPlan, Plan, Settings, Source, Tiles};
use crate::report::{level_label, level_source_label, LevelReport, MeasuredError, Patch, Progress};
use crate::Result;

pub use super::check::{measure_levels, Draws, Probed};
use super::patch::{apply_patch, patch_tiles};

pub use super::sample::{
    min_samples, Sample, FLOOR_TAPS, MAX_SAMPLES, MIN_SAMPLES, MIN_SAMPLES_LARGE,
};

/// Exact taps the check may spend: this share of the bake's expected taps, its upsampled
/// levels counted at their own sizes…
pub const CHECK_SHARE: f64 = 0.1;
/// …or this many, whichever is more (a few tens of milliseconds on lavapipe).
pub const CHECK_FLOOR_TAPS: f64 = 1e7;
/// Rounds of refinement before the levels still above the target go to the base.
const MAX_ROUNDS: usize = 4;

/// A baked cube with what the bake did: the plan as finally baked, per-level reports with
/// their measured errors.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The plan as baked, refined levels included.
    pub plan: Plan,
    /// The cube.
    pub cube: Cubemap,
    /// Per level: the executor's report, with `measured_error`, `energy` and `unsampled`.
    pub reports: Vec<LevelReport>,
    /// What the check cost.
    pub cost: CheckCost,
}

/// What measuring and refining a bake cost, beside the bake itself.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct CheckCost {
    /// Wall time of the first bake, milliseconds.
    pub bake_milliseconds: f64,
    /// Wall time of the checks (exact gathers at the samples, and the estimates).
    pub check_milliseconds: f64,
    /// Wall time of the levels baked again from finer sources.
    pub refine_milliseconds: f64,
    /// Rounds of refinement (0 where the first choice held).
    pub rounds: u32,
    /// Expected exact taps of the checks.
    pub check_taps: f64,
}

/// What a measured bake tells its caller as it goes.
#[derive(Clone, Copy, Debug)]
pub enum MeasuredProgress<'a> {
    /// The executor's progress through a bake (the first, or a refinement's).
    Bake(Progress<'a>),
    /// A round of checks, or a refinement.
    Check(CheckEvent<'a>),
}

/// What the accuracy check does, as it does it.
#[derive(Clone, Copy, Debug)]
pub enum CheckEvent<'a> {
    /// The levels about to be checked against exact gathers, in round `round` (0 the first).
    Round {
        /// The round.
        round: usize,
        /// How many levels.
        levels: usize,
    },
    /// A level missed the target and is baked again from a finer source.
    Refine {
        /// The level.
        level: u32,
        /// Its measured bound.
        bound: f64,
        /// The target it missed.
        target: f64,
        /// The source it was baked from (`report::source_label`).
        from: &'a str,
        /// The source it is baked from now.
        to: &'a str,
        /// The share of its texels baked again where only the tiles holding most of its
        /// measured error are (a patch); `None` where the whole level is.
        patch_share: Option<f64>,
    },
}

/// Whether a level is an approximation the check measures: gathered, from a pyramid level.
pub fn is_approximate(lp: &LevelPlan) -> bool {
    !lp.copy_source && matches!(lp.source, Source::Pyramid(_))
}

/// Bakes `settings` over `base`, measures every approximate level on this scene and, with
/// `--max-error`, refines the levels that miss it; `progress` hears every level baked, each
/// round of checks and each refinement.
pub fn bake_measured(
    executor: &dyn Executor,
    base: &CubeLevel,
    settings: &Settings,
    progress: &mut dyn FnMut(MeasuredProgress),
) -> Result<Measured> {
    let plan = Plan::first_choice(base.face_size, settings)?;
    let mut cost = CheckCost::default();
    let started = Instant::now();
    // The first bake, its refinements and the check's references by moments make the base's
    // pyramid on the host once between them, where the executor makes its sources there.
    let mut host = HostPyramid::default();
    if let Some(k) = super::two_level::finest_reference_moments(&plan) {
        host.plan_moments(k);
    }
    let (cube, reports) = executor.bake_sharing(base, &plan, &mut host, &mut |p: Progress| {
        progress(MeasuredProgress::Bake(p))
    })?;
    cost.bake_milliseconds = ms_since(started);
    let mut check: Vec<u32> = plan
        .levels
        .iter()
        .filter(|l| settings.check_accuracy && is_approximate(l))
        .map(|l| l.level)
        .collect();
    let mut bake = Checked {
        executor,
        base,
        host,
        budget: CHECK_SHARE * own_size_taps(&plan),
        plan,
        cube,
        reports,
        cost,
        history: HashMap::new(),
        probed: HashMap::new(),
        redraws: HashMap::new(),
    };
    for round in 0..=MAX_ROUNDS {
        if check.is_empty() {
            break;
        }
        progress(MeasuredProgress::Check(CheckEvent::Round {
            round,
            levels: check.len(),
        }));
        let failing = bake.measure(&check, settings.max_error)?;
        let Some(target) = settings.max_error else {
            break;
        };
        if failing.is_empty() {
            break;
        }
        check = bake.refine(&failing, round, target, progress)?;
    }
    let Checked {
        plan,
        cube,
        mut reports,
        cost,
        ..
    } = bake;
    describe_levels(base, &plan, &cube, &mut reports);
    Ok(Measured {
        plan,
        cube,
        reports,
        cost,
    })
}

/// A bake being checked and refined: what it is, and what the check has learnt so far.
struct Checked<'a> {
    executor: &'a dyn Executor,
    base: &'a CubeLevel,
    /// The base's pyramid and moments made on the host so far (`HostPyramid`).
    host: HostPyramid,
    /// Exact taps for the levels' first samples.
    budget: f64,
    /// The plan as baked so far (a patched level keeps the plan it was patched over).
    plan: Plan,
    cube: Cubemap,
    reports: Vec<LevelReport>,
    cost: CheckCost,
    /// Per level, the sources it was baked from before its current one.
    history: HashMap<u32, Vec<String>>,
    /// Each level's sample and its exact values, gathered once: a level baked again whole is
    /// measured again on the same texels, whose exact values do not depend on the source.
    probed: HashMap<u32, Probed>,
    /// Levels whose sample is drawn afresh (after a patch): how many times, and the exact
    /// taps of their first sample.
    redraws: HashMap<u32, (u64, f64)>,
}

impl Checked<'_> {
    /// Measures `levels` and records their errors; returns those whose bound misses
    /// `target`, with the bound.
    fn measure(&mut self, levels: &[u32], target: Option<f64>) -> Result<Vec<(u32, f64)>> {
        let started = Instant::now();
        let draws = Draws {
            budget: self.budget,
            redraws: &self.redraws,
        };
        let (measured, taps) = measure_levels(
            self.executor,
            self.base,
            &mut self.host,
            &self.plan,
            &self.cube,
            levels,
            &draws,
            &mut self.probed,
        )?;
        self.cost.check_milliseconds += ms_since(started);
        self.cost.check_taps += taps;
        let mut failing = Vec::new();
        for (m, error) in levels.iter().zip(measured) {
            let refined_from = self.history.get(m).cloned().unwrap_or_default();
            if target.is_some_and(|e| error.bound > e) {
                failing.push((*m, error.bound));
            }
            self.reports[*m as usize].measured_error = Some(MeasuredError {
                refined_from,
                ..error
            });
        }
        Ok(failing)
    }

    /// Bakes the `failing` levels of round `round` again: where the check found the error
    /// in few tiles, those from the finer source (a patch), else the whole level. Returns the
    /// levels to measure again.
    fn refine(
        &mut self,
        failing: &[(u32, f64)],
        round: usize,
        target: f64,
        progress: &mut dyn FnMut(MeasuredProgress),
    ) -> Result<Vec<u32>> {
        let refined: Vec<LevelPlan> = refined_levels(&self.plan, failing, round, target)
            .into_iter()
            .zip(failing)
            .map(|(whole, &(m, bound))| {
                let at = m as usize;
                if round == MAX_ROUNDS {
                    return whole;
                }
                // A patch, and a patched level that still misses (baked again whole), take
                // the finer source: for most levels that is `whole`, but an upsampled level
                // is first baked again whole from its own source at its own size.
                let finer = finer_level(&self.plan, m, bound, target);
                if self.reports[at].patch.is_some() {
                    return finer;
                }
                let from = &self.plan.levels[at];
                let probed = &self.probed[&m];
                match patch_tiles(from, &finer, probed, &self.cube.levels[at], bound, target) {
                    Some(tiles) => LevelPlan {
                        tiles: Some(tiles),
                        ..finer
                    },
                    None => whole,
                }
            })
            .collect();
        for (lp, &(m, bound)) in refined.iter().zip(failing) {
            let from = level_label(&self.plan.levels[m as usize], &self.reports[m as usize]);
            self.history.entry(m).or_default().push(from.clone());
            progress(MeasuredProgress::Check(CheckEvent::Refine {
                level: m,
                bound,
                target,
                from: &from,
                to: &level_source_label(lp),
                patch_share: lp.tiles.as_ref().map(|t| t.share(lp.face_size)),
            }));
        }
        let sub = Plan {
            levels: refined.clone(),
            ..self.plan.clone()
        };
        let started = Instant::now();
        let (again, again_reports) =
            self.executor
                .bake_sharing(self.base, &sub, &mut self.host, &mut |p: Progress| {
                    progress(MeasuredProgress::Bake(p))
                })?;
        self.cost.refine_milliseconds += ms_since(started);
        self.cost.rounds += 1;
        for ((lp, level), report) in refined.iter().zip(again.levels).zip(again_reports) {
            match &lp.tiles {
                Some(tiles) => self.take_patch(lp, tiles, &level, &report),
                None => {
                    let m = lp.level as usize;
                    self.cube.levels[m] = level;
                    self.reports[m] = report;
                    self.plan.levels[m] = lp.clone();
                }
            }
        }
        // Each level as now baked (a patched one keeps the plan it was patched over) is
        // measured again, or is exact.
        let (again, exact): (Vec<u32>, Vec<u32>) = refined
            .iter()
            .map(|l| l.level)
            .partition(|&m| is_approximate(&self.plan.levels[m as usize]));
        mark_exact(&mut self.reports, &exact, &self.history);
        Ok(again)
    }

    /// A patch of level `lp` baked as `level` (its `tiles` gathered, the rest zero): its tiles
    /// into the level, its work into the level's report, and a fresh sample to measure it
    /// (the first chose the tiles).
    fn take_patch(
        &mut self,
        lp: &LevelPlan,
        tiles: &Tiles,
        level: &CubeLevel,
        report: &LevelReport,
    ) {
        let m = lp.level as usize;
        apply_patch(&mut self.cube.levels[m], level, tiles);
        let r = &mut self.reports[m];
        r.patch = Some(Patch {
            source: level_source_label(lp),
            tiles: tiles.list.len() as u32,
            tile_size: tiles.size,
            share: tiles.share(lp.face_size),
        });
        r.add_work(report);
        r.seam_after = Some(seam_stats(&self.cube.levels[m]));
        if let Some(first) = self.probed.remove(&lp.level) {
            let entry = self.redraws.entry(lp.level).or_insert((0, first.taps));
            entry.0 += 1;
        }
    }
}

/// The plan's expected taps with every level gathered at its own size: what the check's
/// budget follows. Counted as gathered, the upsampled levels' smaller gathers shrank every
/// level's sample: at 1024² the ggx preset's level 1 on the bundled default input drew 49
/// texels instead of 70, its bound rose from 9.99e-3 to 1.14e-2 over E = 0.01 (its estimate
/// 7.9e-3), and its refinement took 24 s of a 32 s bake.
fn own_size_taps(plan: &Plan) -> f64 {
    plan.levels
        .iter()
        .map(|l| {
            let own = LevelPlan {
                upsample_from: None,
                ..l.clone()
            };
            own.level_taps()
        })
        .sum()
}

/// The failing levels' next plans (the base in the last round), whole levels: a patch is
/// chosen from them afterwards ([`patch_tiles`]).
fn refined_levels(
    plan: &Plan,
    failing: &[(u32, f64)],
    round: usize,
    target: f64,
) -> Vec<LevelPlan> {
    failing
        .iter()
        .map(|&(m, bound)| {
            let lp = &plan.levels[m as usize];
            // An upsampled level that would meet the target without its upsampling's share
            // is gathered at its own size from the same source first.
            let upsampling = predicted_upsample_error(lp);
            if round == MAX_ROUNDS {
                plan.level_with_moments(m, Source::Base, false)
            } else if upsampling > 0.0 && bound - upsampling <= target {
                plan.level_with_moments(m, lp.source, lp.moments)
            } else {
                finer_level(plan, m, bound, target)
            }
        })
        .collect()
}

/// Level `m` of `plan` at its own size from the source its bound `bound` asks for to meet
/// `target` ([`finer_source`]).
fn finer_level(plan: &Plan, m: u32, bound: f64, target: f64) -> LevelPlan {
    let lp = &plan.levels[m as usize];
    let apply = plan.settings.moments_apply();
    let (source, moments) = finer_source(lp.source, lp.moments, apply, bound, target);
    plan.level_with_moments(m, source, moments)
}

/// `levels`, refined to the base, are exact: their history stays in the report.
fn mark_exact(reports: &mut [LevelReport], levels: &[u32], history: &HashMap<u32, Vec<String>>) {
    for &m in levels {
        reports[m as usize].measured_error = Some(MeasuredError {
            estimate: 0.0,
            bound: 0.0,
            samples: 0,
            all_texels: false,
            exact_taps: 0.0,
            refined_from: history[&m].clone(),
        });
    }
}

/// Each level's energy against the base's, and the share of the sphere its cones leave out.
fn describe_levels(base: &CubeLevel, plan: &Plan, cube: &Cubemap, reports: &mut [LevelReport]) {
    // The base's beside the levels' (at 512², 1.6 and 2.1 million texels).
    let (base_mean, means) = std::thread::scope(|s| {
        let levels = s.spawn(|| cube.levels.iter().map(solid_angle_mean).collect::<Vec<_>>());
        let base_mean = solid_angle_mean(base);
        (base_mean, levels.join().expect("a level's energy panicked"))
    });
    for (report, mean) in reports.iter_mut().zip(means) {
        report.energy = (base_mean > 0.0).then(|| mean / base_mean);
    }
    for (report, lp) in reports.iter_mut().zip(&plan.levels) {
        report.unsampled = unsampled_share(lp).filter(|&u| u > 1e-3);
    }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// One step finer on the ladder of sources, each about 4× lower in error than the last: a box
/// pyramid level to its moments where the kernel allows them (`--moments`' error constant is
/// a quarter of the box's, for about 1.5× the time), else to the pyramid level below (4× the
/// taps), the base after pyramid level 1.
pub fn finer_step(source: Source, moments: bool, moments_apply: bool) -> (Source, bool) {
    match source {
        Source::Pyramid(p) if moments_apply && !moments => (Source::Pyramid(p), true),
        Source::Pyramid(p) if p > 1 => (Source::Pyramid(p - 1), moments),
        _ => (Source::Base, false),
    }
}

/// Expected fall of the error from box averages to moments at the same pyramid level: 6–8× on
/// the lamp-lit bundled maps and about 18× next to a sun (docs/measurements.md, "Whole-process
/// time"); a finer pyramid level brings 4× (the error's 1/k²). The sun's figure: a moments rung that
/// misses costs another round on the same sample (a rebake of a level at 1.5× the box's
/// taps), one taken too soon a pyramid level at 4×. Measured at 256² (12 bundled maps and
/// three sun maps, `--max-error` 0.005 cmft and 0.01 GGX): at 6 the GGX sun maps took 7.1 s and
/// the cmft ones 3.9 s, at 18 3.6 s and 3.2 s, the bundled batches the same within the noise.
pub const MOMENTS_GAIN: f64 = 18.0;
/// Expected fall of the error per pyramid level finer.
pub const LEVEL_GAIN: f64 = 4.0;

/// The source for a level whose bound `bound` missed `target`: as many [`finer_step`]s as the
/// expected fall of the error ([`MOMENTS_GAIN`] for the moments rung, [`LEVEL_GAIN`] per level)
/// needs to bring it under the target. Where the error falls slower (a sun near the coarse
/// end falls nearer 1/k), the next round's measurement takes another step.
pub fn finer_source(
    source: Source,
    moments: bool,
    moments_apply: bool,
    bound: f64,
    target: f64,
) -> (Source, bool) {
    let mut at = (source, moments);
    let mut expected = bound;
    loop {
        let next = finer_step(at.0, at.1, moments_apply);
        expected /= if next.1 && !at.1 {
            MOMENTS_GAIN
        } else {
            LEVEL_GAIN
        };
        at = next;
        if expected <= target || at.0 == Source::Base {
            return at;
        }
    }
}

/// Solid-angle mean of a level's RGB sum.
pub fn solid_angle_mean(level: &CubeLevel) -> f64 {
    level.energy().iter().sum::<f64>() / (4.0 * std::f64::consts::PI)
}

/// Share of the sphere, by solid angle, that no output texel's cone of `lp` reaches, measured
/// at the centres of a 4× finer grid; `None` for levels too large to check this way (above
/// 16², where cones hold many texels).
pub fn unsampled_share(lp: &LevelPlan) -> Option<f64> {
    let n = lp.face_size;
    if n > 16 || lp.copy_source {
        return None;
    }
    let mode = lp.fixup.mode.direction_mode();
    let centres: Vec<glam::DVec3> = (0..FACES * (n * n) as usize)
        .map(|i| {
            let (face, rem) = (i / (n * n) as usize, i as u32 % (n * n));
            cube::output_direction(face, rem % n, rem / n, n, mode)
        })
        .collect();
    // Fine texels per output texel along each axis.
    const FINER: u32 = 4;
    let fine = FINER * n;
    let omega = cube::face_solid_angles(fine);
    let bound = lp.chord2_max();
    let (mut out, mut all) = (0.0, 0.0);
    for face in 0..FACES {
        for y in 0..fine {
            for x in 0..fine {
                let d = cube::texel_direction(face, x, y, fine);
                let w = omega[(y * fine + x) as usize];
                all += w;
                // The output texel this fine texel lies in first: its cone nearly always
                // reaches it, and the scan of every centre is left for the rest.
                let own = centres[((face as u32 * n + y / FINER) * n + x / FINER) as usize];
                let reached = cube::chord2(own, d) <= bound
                    || centres.iter().any(|c| cube::chord2(*c, d) <= bound);
                if !reached {
                    out += w;
                }
            }
        }
    }
    Some(out / all)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::source_label;

    /// An upsampled level that misses the target by less than its upsampling's predicted
    /// share is gathered again from the same source at its own size; one that misses by more
    /// goes to a finer source, at its own size too; the history names the upsampled source.
    #[test]
    fn an_upsampled_level_is_first_refined_to_its_own_size() {
        let mut settings = Settings::ggx();
        settings.max_error = Some(0.01);
        let plan = Plan::first_choice(2048, &settings).unwrap();
        let lp = &plan.levels[2];
        assert!(lp.upsample_from.is_some());
        let share = predicted_upsample_error(lp);
        let near = refined_levels(&plan, &[(2, 0.01 + 0.5 * share)], 0, 0.01);
        assert_eq!((near[0].source, near[0].moments), (lp.source, lp.moments));
        assert_eq!(near[0].upsample_from, None);
        let far = refined_levels(&plan, &[(2, 0.03)], 0, 0.01);
        assert_ne!(far[0].source, lp.source);
        assert_eq!(far[0].upsample_from, None);
        // The history names the upsampled source (and no patch: none was made).
        let size = lp.upsample_from.unwrap();
        let label = format!("{} at {size}²", source_label(lp.source, true));
        let report = LevelReport::new(lp, Default::default(), 0.0);
        assert_eq!(level_label(lp, &report), label);
    }
}
