//! Accuracy measured on the scene being baked. Every level gathered from a coarser source than
//! the base (a pyramid level) is compared with the exact gather at a sample of its texels,
//! stratified over the sphere and weighted toward where its energy is, and its error (the
//! solid-angle-weighted relative L1 of `measure::metrics`) is estimated with a bound. With
//! `--max-error E` a level whose bound is above E is baked again from a finer source until it
//! holds (the base, where nothing coarser does): no level is left above E.

use std::collections::HashMap;
use std::time::Instant;

use serde::Serialize;

use crate::exec::{Executor, Probe};
use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::plan::{predicted_upsample_error, LevelPlan, Plan, Settings, Source};
use crate::report::{level_source_label, LevelReport, MeasuredError, Progress};
use crate::Result;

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
    let mut plan = Plan::first_choice(base.face_size, settings)?;
    let mut cost = CheckCost::default();
    let started = Instant::now();
    let (mut cube, mut reports) =
        executor.bake_with_progress(base, &plan, &mut |p: Progress| {
            progress(MeasuredProgress::Bake(p))
        })?;
    cost.bake_milliseconds = ms_since(started);
    let budget = CHECK_SHARE * own_size_taps(&plan);
    let mut history: HashMap<u32, Vec<String>> = HashMap::new();
    // Each level's sample and its exact values, gathered once: a refined level is measured
    // again on the same texels, whose exact values do not depend on the source.
    let mut probed: HashMap<u32, Probed> = HashMap::new();
    let mut check: Vec<u32> = plan
        .levels
        .iter()
        .filter(|l| settings.check_accuracy && is_approximate(l))
        .map(|l| l.level)
        .collect();
    for round in 0..=MAX_ROUNDS {
        if check.is_empty() {
            break;
        }
        progress(MeasuredProgress::Check(CheckEvent::Round {
            round,
            levels: check.len(),
        }));
        let started = Instant::now();
        let (measured, taps) =
            measure_levels(executor, base, &plan, &cube, &check, budget, &mut probed)?;
        cost.check_milliseconds += ms_since(started);
        cost.check_taps += taps;
        let mut failing = Vec::new();
        for (m, error) in check.iter().zip(measured) {
            let refined_from = history.get(m).cloned().unwrap_or_default();
            if settings.max_error.is_some_and(|e| error.bound > e) {
                failing.push((*m, error.bound));
            }
            reports[*m as usize].measured_error = Some(MeasuredError {
                refined_from,
                ..error
            });
        }
        let Some(target) = settings.max_error else {
            break;
        };
        if failing.is_empty() {
            break;
        }
        let refined = refined_levels(&plan, &failing, round, target, &mut history);
        for (lp, &(m, bound)) in refined.iter().zip(&failing) {
            let from = history[&m].last().cloned().unwrap_or_default();
            progress(MeasuredProgress::Check(CheckEvent::Refine {
                level: m,
                bound,
                target,
                from: &from,
                to: &level_source_label(lp),
            }));
        }
        let sub = Plan {
            levels: refined.clone(),
            ..plan.clone()
        };
        let started = Instant::now();
        let (again, again_reports) =
            executor.bake_with_progress(base, &sub, &mut |p: Progress| {
                progress(MeasuredProgress::Bake(p))
            })?;
        cost.refine_milliseconds += ms_since(started);
        cost.rounds += 1;
        for ((lp, level), report) in refined.iter().zip(again.levels).zip(again_reports) {
            cube.levels[lp.level as usize] = level;
            reports[lp.level as usize] = report;
            plan.levels[lp.level as usize] = lp.clone();
        }
        check = refined
            .iter()
            .filter(|l| is_approximate(l))
            .map(|l| l.level)
            .collect();
        mark_exact(&mut reports, &refined, &history);
    }
    describe_levels(base, &plan, &cube, &mut reports);
    Ok(Measured {
        plan,
        cube,
        reports,
        cost,
    })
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

/// The failing levels' next plans (the base in the last round), their sources so far recorded
/// in `history`.
fn refined_levels(
    plan: &Plan,
    failing: &[(u32, f64)],
    round: usize,
    target: f64,
    history: &mut HashMap<u32, Vec<String>>,
) -> Vec<LevelPlan> {
    failing
        .iter()
        .map(|&(m, bound)| {
            let lp = &plan.levels[m as usize];
            // An upsampled level that would meet the target without its upsampling's share
            // is gathered at its own size from the same source first.
            let upsampling = predicted_upsample_error(lp);
            let (source, moments) = if round == MAX_ROUNDS {
                (Source::Base, false)
            } else if upsampling > 0.0 && bound - upsampling <= target {
                (lp.source, lp.moments)
            } else {
                let apply = plan.settings.moments_apply();
                finer_source(lp.source, lp.moments, apply, bound, target)
            };
            history.entry(m).or_default().push(level_source_label(lp));
            plan.level_with_moments(m, source, moments)
        })
        .collect()
}

/// Refined levels that reached the base are exact: their history stays in the report.
fn mark_exact(
    reports: &mut [LevelReport],
    refined: &[LevelPlan],
    history: &HashMap<u32, Vec<String>>,
) {
    for lp in refined.iter().filter(|l| !is_approximate(l)) {
        reports[lp.level as usize].measured_error = Some(MeasuredError {
            estimate: 0.0,
            bound: 0.0,
            samples: 0,
            all_texels: false,
            exact_taps: 0.0,
            refined_from: history[&lp.level].clone(),
        });
    }
}

/// Each level's energy against the base's, and the share of the sphere its cones leave out.
fn describe_levels(base: &CubeLevel, plan: &Plan, cube: &Cubemap, reports: &mut [LevelReport]) {
    let base_mean = solid_angle_mean(base);
    for (report, level) in reports.iter_mut().zip(&cube.levels) {
        report.energy = (base_mean > 0.0).then(|| solid_angle_mean(level) / base_mean);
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
/// the lamp-lit bundled maps and about 18× next to a sun (README, "Speed and accuracy"); a
/// finer pyramid level brings 4× (the error's 1/k²). The sun's figure: a moments rung that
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

/// A level's sample for the check and the exact values at its texels.
pub struct Probed {
    /// The texels drawn, and what each draw weighs.
    pub sample: Sample,
    /// The exact gather at each of `sample.texels` (RGB).
    pub exact: Vec<[f32; 3]>,
}

/// The measured errors of `levels` of `plan` (baked as `cube`), each with the exact taps its
/// sample cost when it was drawn, and the exact taps spent now. A level not in `probed` is
/// sampled first (the new ones sharing `budget` exact taps) and its exact values gathered, in
/// one probe of the executor; every level is then estimated on its sample. A level refined
/// since it was sampled is measured on the same texels: their exact values are its exact
/// gather's whatever the source, and a sample drawn from the coarser bake's energy still
/// weighs its draws truly (the estimate stays unbiased; only its spread could grow, and the
/// bound carries that).
pub fn measure_levels(
    executor: &dyn Executor,
    base: &CubeLevel,
    plan: &Plan,
    cube: &Cubemap,
    levels: &[u32],
    budget: f64,
    probed: &mut HashMap<u32, Probed>,
) -> Result<(Vec<MeasuredError>, f64)> {
    let new: Vec<u32> = levels
        .iter()
        .copied()
        .filter(|m| !probed.contains_key(m))
        .collect();
    if !new.is_empty() {
        let per_level = budget.max(CHECK_FLOOR_TAPS) / new.len() as f64;
        let exact: Vec<LevelPlan> = new.iter().map(|&m| plan.exact_level(m)).collect();
        // Each level's sample on its own thread: the host work is a full pass over the level.
        let samples: Vec<Sample> = std::thread::scope(|s| {
            let drawing: Vec<_> = new
                .iter()
                .zip(&exact)
                .map(|(&m, lp)| {
                    let seed = (m as u64 + 1) * 0x9E37_79B9_7F4A_7C15;
                    let level = &cube.levels[m as usize];
                    s.spawn(move || Sample::draw(level, lp, per_level, seed))
                })
                .collect();
            drawing
                .into_iter()
                .map(|h| h.join().expect("sampling thread panicked"))
                .collect()
        });
        let probes: Vec<Probe> = exact
            .iter()
            .zip(&samples)
            .map(|(lp, s)| Probe {
                level: lp,
                texels: &s.texels,
            })
            .collect();
        let values = executor.probe(base, &probes)?;
        for ((m, sample), exact) in new.iter().zip(samples).zip(values) {
            probed.insert(*m, Probed { sample, exact });
        }
    }
    let errors: Vec<MeasuredError> = levels
        .iter()
        .map(|&m| {
            let p = &probed[&m];
            p.sample
                .estimate(&cube.levels[m as usize], &plan.exact_level(m), &p.exact)
        })
        .collect();
    // Exact taps are spent once per level, when it is first sampled.
    let spent = new.iter().map(|m| probed[m].sample.taps).sum();
    Ok((errors, spent))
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
        let mut history = HashMap::new();
        let near = refined_levels(&plan, &[(2, 0.01 + 0.5 * share)], 0, 0.01, &mut history);
        assert_eq!((near[0].source, near[0].moments), (lp.source, lp.moments));
        assert_eq!(near[0].upsample_from, None);
        let far = refined_levels(&plan, &[(2, 0.03)], 0, 0.01, &mut history);
        assert_ne!(far[0].source, lp.source);
        assert_eq!(far[0].upsample_from, None);
        let size = lp.upsample_from.unwrap();
        let label = format!("{} at {size}²", source_label(lp.source, true));
        assert_eq!(history[&2][0], label);
    }
}
