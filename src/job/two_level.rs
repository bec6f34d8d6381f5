//! The check's dear levels measured in two levels, as multilevel Monte Carlo does: a wide
//! cone's exact texel walks a large share of the base (at 1024², 3·10⁶ taps for a hemisphere),
//! and its level is baked from a source far coarser than the base. Such a level's sample is
//! gathered exactly from the base only at a subsample of its draws, and at every draw from a
//! reference far finer than what the level was baked from: a halved base (the box pyramid, 4×
//! fewer taps a halving) for a level baked from the box pyramid, or for one baked by moments
//! the level gathered by moments from a pyramid level (a moments source is worth a box level
//! 4× its size, so that costs a sixteenth of the box reference's taps). The estimate is the
//! reference's plus what the subsample measures the exact values to move it by
//! (`Sample::estimate_two_level`): unbiased for the error
//! against the exact gather, since a systematic subsample with a random phase is itself a
//! systematic sample, and the moved part is small, as the reference is close to exact.
//!
//! Its draws are priced at what they cost in two levels ([`draw_taps`]), so the level's share
//! of the check's taps buys more of them (`Sample::draw_priced`): the reference carries the
//! sample's spread, and is the cheap part. Priced as exact draws, such samples spent half their
//! share on as few draws as an exact sample would take, and at 256² the plain pyramid's wide
//! levels on lamp-lit maps fell outside a factor 1.5 of the truth in up to 44 % of the seeds
//! replayed (`examples/estimator_replay`, lobby.exr level 6); priced at their cost, with a
//! subsample of every 8th draw and at most 48 draws at the fewest, in none.
//!
//! Where an exact texel is dearest (the level's fewest texels `MIN_SAMPLES_LARGE`) and the
//! sample has 48 draws or more, the subsample takes every 16th draw instead
//! ([`DEAR_SUBSAMPLE_STRIDE`]; the draws are priced as before): at 1024², levels 2–8 of the
//! cmft schedule, whose reference by moments is close enough to exact that their corrections
//! spread little. At 1024² that took the check from 0.91–1.07 s to 0.72–0.79 s (city and
//! city + sun, three alternating runs each), and the 16384×8192 map's GGX check at 2048² from
//! 4.92 to 3.90 s. Replayed over 100 seeds (`estimator_replay`), the estimates outside a factor
//! 1.5 and the bounds under the truth per survey: at 1024² (cmft on city, city + sun,
//! forest + low sun and venice + sun; 29 levels) 0.31, 0.16 and 0.67, against 0.27, 0.14 and
//! 0.65 at every 8th draw; at 512² (both presets, all fifteen scenes; 129 levels) 0.28, 0.09
//! and 1.48, against 0.22, 0.09 and 1.58.

use crate::geometry::cubemap::CubeLevel;
use crate::plan::{LevelPlan, Plan, Source};
use crate::reference::reduce::reduce;

use super::sample::{
    min_samples, Sample, Subsample, MIN_SAMPLES, MIN_SAMPLES_LARGE, SUBSAMPLE_STRIDE,
};

/// How much finer than what a level was baked from its reference must be, in face size: the
/// error falls about 4× a pyramid level (`accuracy::LEVEL_GAIN`), so the reference's is
/// about a sixteenth of the bake's and the subsample corrects little.
const REFERENCE_MARGIN: u32 = 4;
/// What a moments source is worth in face size of a box pyramid level: its error is
/// `accuracy::MOMENTS_GAIN` = 18 times smaller, about two levels.
const MOMENTS_SIZE_GAIN: u32 = 4;
/// Smallest face a reference is gathered from.
const MIN_REFERENCE_SIZE: u32 = 16;
/// The subsample's stride where a level's exact texel is dearest (its fewest texels
/// [`MIN_SAMPLES_LARGE`]) and the sample has draws enough for three exact texels at it: at
/// 1024² the cmft schedule's levels 2–8 (levels 5–8's six exact texels each, at 48 draws and
/// every 8th, had taken 0.44 s of a 1.2 s check). Its draws are still priced at
/// [`SUBSAMPLE_STRIDE`].
pub const DEAR_SUBSAMPLE_STRIDE: usize = 2 * SUBSAMPLE_STRIDE;
/// Most of an exact draw's taps a draw measured in two levels may cost ([`draw_taps`]): above
/// this its extra draws do not pay for the subsample's spread. A draw by moments from the
/// base halved once (the `--max-error` wide levels at 256²) costs 0.625.
const MAX_COST_SHARE: f64 = 0.7;
/// What a tap by moments costs in exact taps (its moments loaded too, the lobe widened):
/// lavapipe, 256², city + sun, 40 texels of levels 3–7 probed exactly and by moments from
/// 128²: 1.7× a plain tap for cosine-power lobes, about 2.5× for GGX's, by the time's slope
/// over the taps. Priced as plain taps, the draws by moments made the checks at 256² longer
/// for fewer taps (six alternating runs, city + sun, medians: GGX 114.5 ms before, 155.5 ms
/// so, 125.5 ms priced at two; cmft 143.5, 171 and 167.5 ms).
pub const MOMENTS_TAP_COST: f64 = 2.0;

/// How a level's sample is measured in two levels.
#[derive(Clone, Debug)]
pub struct Reference {
    /// The base halved this many times is the reference's source.
    pub halvings: u32,
    /// The reference's plan: the exact gather at the halved base's size, from it as its base;
    /// or, for a level baked by moments, that level gathered by moments from pyramid level
    /// `halvings` of the base (`plan.moments`).
    pub plan: LevelPlan,
    /// The subsample gathered exactly (every [`SUBSAMPLE_STRIDE`]-th draw, or every
    /// [`DEAR_SUBSAMPLE_STRIDE`]-th where an exact texel is dearest: [`subsample_stride`]).
    pub subsample: Subsample,
    /// Indices into the sample's texels of the subsample's texels.
    pub exact_texels: Vec<usize>,
    /// Expected taps of the exact subsample and the reference at every texel.
    pub taps: f64,
}

/// The reference level `m` of `plan` (baked; `exact` its exact gather) is measured with on
/// `sample`, or `None` where its exact texels are cheap, or the base cannot be halved far
/// enough below the level's source for it to pay. `seed` picks the subsample's phase.
pub fn reference_for(
    plan: &Plan,
    m: u32,
    exact: &LevelPlan,
    sample: &Sample,
    seed: u64,
) -> Option<Reference> {
    if sample.is_all() || sample.draw_count() < 2 * SUBSAMPLE_STRIDE {
        return None;
    }
    let (halvings, plan) = reference_plan(plan, m, exact)?;
    let stride = subsample_stride(sample, exact);
    let subsample = Subsample {
        phase: (seed >> 33) as usize % stride,
        stride,
    };
    let exact_texels = sample.subsample(subsample);
    let count = sample.texels.len() as f64;
    let taps = count * plan.expected_taps + exact_texels.len() as f64 * exact.expected_taps;
    Some(Reference {
        halvings,
        plan,
        subsample,
        exact_texels,
        taps,
    })
}

/// The stride of `sample`'s exact subsample (`exact` its level's exact gather):
/// [`DEAR_SUBSAMPLE_STRIDE`] where an exact texel is dearest and the sample has three draws
/// or more at that stride, else [`SUBSAMPLE_STRIDE`].
pub fn subsample_stride(sample: &Sample, exact: &LevelPlan) -> usize {
    let dearest = min_samples(exact.expected_taps) == MIN_SAMPLES_LARGE;
    if dearest && sample.draw_count() >= 3 * DEAR_SUBSAMPLE_STRIDE {
        DEAR_SUBSAMPLE_STRIDE
    } else {
        SUBSAMPLE_STRIDE
    }
}

/// The halvings of the base and the gather from it that level `m` of `plan` (`exact` its
/// exact gather) takes its reference from, whatever its sample: `None` where its exact texels
/// are cheap, the base cannot be halved far enough below the level's source, or a draw
/// measured in two levels ([`draw_taps`]) would cost more than 0.7 of an exact one
/// (`MAX_COST_SHARE`). The check prices the level's draws by it before drawing them.
///
/// A level baked from a box pyramid level takes the exact gather from the halved base as its
/// base. A level baked by moments takes the level gathered by moments from the coarsest
/// pyramid level worth `REFERENCE_MARGIN` (4) times its own source, which costs a sixteenth of
/// the box reference's taps for the same worth (`MOMENTS_SIZE_GAIN`): at 256² the box
/// reference would have to be finer than the base itself.
pub fn reference_plan(plan: &Plan, m: u32, exact: &LevelPlan) -> Option<(u32, LevelPlan)> {
    if min_samples(exact.expected_taps) >= MIN_SAMPLES {
        return None;
    }
    let baked = &plan.levels[m as usize];
    let gain = |moments: bool| if moments { MOMENTS_SIZE_GAIN } else { 1 };
    let least =
        (REFERENCE_MARGIN * baked.source_size * gain(baked.moments)).max(MIN_REFERENCE_SIZE);
    let n = exact.source_size;
    let halvings = (1..n.trailing_zeros() + 1)
        .take_while(|&k| (n >> k) * gain(baked.moments) >= least && n >> k >= MIN_REFERENCE_SIZE)
        .last()?;
    let reference = match baked.moments {
        false => exact.from_base_of_size(n >> halvings),
        true => {
            let by_moments = plan.level_with_moments(m, Source::Pyramid(halvings), true);
            let same = by_moments.moments && by_moments.face_size == exact.face_size;
            same.then_some(by_moments)?
        }
    };
    (draw_taps(&reference, exact) <= MAX_COST_SHARE * exact.expected_taps)
        .then_some((halvings, reference))
}

/// The references of `plan`'s levels that the check measures by moments ([`reference_plan`]):
/// what its probes gather besides the exact levels, for `Executor::prepare_also` to build
/// before the bake. None where the check is off.
pub fn moments_references(plan: &Plan) -> Vec<LevelPlan> {
    if !plan.settings.check_accuracy {
        return Vec::new();
    }
    (0..plan.levels.len() as u32)
        .filter(|&m| super::accuracy::is_approximate(&plan.levels[m as usize]))
        .filter_map(|m| reference_plan(plan, m, &plan.exact_level(m)))
        .map(|(_, r)| r)
        .filter(|r| r.moments)
        .collect()
}

/// The finest pyramid level whose moments the check's references by moments read
/// ([`moments_references`]), which the job's host pyramid makes first
/// (`HostPyramid::plan_moments`).
pub fn finest_reference_moments(plan: &Plan) -> Option<u32> {
    moments_references(plan)
        .iter()
        .filter_map(|r| match r.source {
            Source::Pyramid(k) => Some(k),
            _ => None,
        })
        .min()
}

/// Exact taps one draw of level `m` of `plan` (`exact` its exact gather) costs, which the check
/// prices its sample by (`Sample::draw_priced`): [`draw_taps`] where it is measured in two
/// levels ([`reference_plan`]), else the exact gather's.
pub fn draw_price(plan: &Plan, m: u32, exact: &LevelPlan) -> f64 {
    reference_plan(plan, m, exact).map_or(exact.expected_taps, |(_, r)| draw_taps(&r, exact))
}

/// What one draw measured in two levels costs, in exact taps: the reference at every draw (a
/// tap by moments at [`MOMENTS_TAP_COST`]), the exact gather at one in [`SUBSAMPLE_STRIDE`].
pub fn draw_taps(reference: &LevelPlan, exact: &LevelPlan) -> f64 {
    let tap = if reference.moments {
        MOMENTS_TAP_COST
    } else {
        1.0
    };
    reference.expected_taps * tap + exact.expected_taps / SUBSAMPLE_STRIDE as f64
}

/// The base halved 1, 2, … `most` times (the box pyramid of the reference executor).
pub fn halved_bases(base: &CubeLevel, most: u32) -> Vec<CubeLevel> {
    let mut out: Vec<CubeLevel> = Vec::with_capacity(most as usize);
    for _ in 0..most {
        let next = reduce(out.last().unwrap_or(base));
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Settings;

    /// The first choice under `--max-error` bakes the wide levels from a small moments
    /// source, and their samples take a reference by moments from a pyramid level worth at
    /// least [`REFERENCE_MARGIN`] times their source (as large as it, or larger), exact at
    /// every [`SUBSAMPLE_STRIDE`]-th draw, for at most [`MAX_COST_SHARE`] of the exact
    /// sample's taps; level 0, whose exact texels are cheap, takes none.
    #[test]
    fn wide_levels_of_large_bakes_take_a_reference() {
        let mut settings = Settings::cmft();
        settings.max_error = Some(0.005);
        let mut taken = 0;
        for n in [256, 1024] {
            let plan = Plan::first_choice(n, &settings).unwrap();
            for m in 0..plan.levels.len() as u32 {
                let exact = plan.exact_level(m);
                let level = CubeLevel::filled(exact.face_size, [1.0, 0.5, 0.25, 1.0]);
                let sample = Sample::draw(&level, &exact, 0.0, 11);
                let Some(r) = reference_for(&plan, m, &exact, &sample, 0xABCD_0123_4567) else {
                    continue;
                };
                let baked = &plan.levels[m as usize];
                assert!(baked.moments && m > 0, "{n}² level {m}");
                assert!(r.plan.moments && r.plan.source == Source::Pyramid(r.halvings));
                assert!(r.plan.source_size >= REFERENCE_MARGIN * baked.source_size);
                assert_eq!(r.plan.source_size, n >> r.halvings);
                assert_eq!(r.exact_texels, sample.subsample(r.subsample));
                // Unpriced, a dearest level draws its fewest (16): every 8th draw stays.
                assert_eq!(r.subsample.stride, SUBSAMPLE_STRIDE, "{n}² level {m}");
                assert!(r.subsample.phase < r.subsample.stride);
                // Every stride-th draw from its phase.
                assert!((r.exact_texels.len() + 1) * r.subsample.stride >= sample.draw_count());
                let cost = sample.texels.len() as f64 * r.plan.expected_taps
                    + r.exact_texels.len() as f64 * exact.expected_taps;
                assert_eq!(r.taps, cost, "level {m}");
                assert!(cost <= MAX_COST_SHARE * sample.taps, "level {m}");
                taken += 1;
            }
        }
        assert!(taken >= 8, "{taken} levels took a reference");
    }

    /// A level measured in two levels, drawn at the price of its draws, takes as many more
    /// draws as they cost less: with a budget, as many as it pays for at that price; at its
    /// fewest, as many as the fewest exact draws' taps pay for, up to [`MIN_SAMPLES`] (the
    /// cap, at 1024² and 2048², where a draw by moments costs the exact subsample's eighth and
    /// a reference of 1/16–1/64 of an exact draw). Never more than the exact sample's taps,
    /// and a level measured exactly draws as it did.
    #[test]
    fn priced_draws_spend_the_exact_samples_taps() {
        let mut settings = Settings::cmft();
        settings.max_error = Some(0.005);
        let (mut priced, mut capped) = (0, 0);
        for n in [1024, 2048] {
            let plan = Plan::first_choice(n, &settings).unwrap();
            for m in 0..plan.levels.len() as u32 {
                let exact = plan.exact_level(m);
                let level = CubeLevel::filled(exact.face_size, [1.0, 0.5, 0.25, 1.0]);
                for budget in [0.0, 4.0 * crate::job::sample::FLOOR_TAPS] {
                    let plain = Sample::draw(&level, &exact, budget, 11);
                    let Some((_, reference)) = reference_plan(&plan, m, &exact) else {
                        let same = Sample::draw_priced(
                            &level,
                            &exact,
                            budget,
                            exact.expected_taps,
                            11,
                            None,
                        );
                        assert_eq!(same.texels, plain.texels, "{n}² level {m}");
                        continue;
                    };
                    let price = draw_taps(&reference, &exact);
                    assert!(
                        price <= MAX_COST_SHARE * exact.expected_taps,
                        "{n}² level {m}"
                    );
                    let sample = Sample::draw_priced(&level, &exact, budget, price, 11, None);
                    let fewest = ((min_samples(exact.expected_taps) as f64 * exact.expected_taps
                        / price)
                        .floor() as usize)
                        .min(MIN_SAMPLES);
                    let paid = (budget / price).floor() as usize;
                    assert_eq!(sample.draw_count(), paid.max(fewest), "{n}² level {m}");
                    // As many more as the draws cost less, up to the cap at the fewest.
                    let more = (1.5 * plain.draw_count() as f64).min(MIN_SAMPLES.max(paid) as f64);
                    assert!(
                        sample.draw_count() as f64 >= more,
                        "{n}² level {m}: {} draws against {}",
                        sample.draw_count(),
                        plain.draw_count()
                    );
                    let spent = sample.draw_count() as f64 * price;
                    let exact_spent = plain.draw_count() as f64 * exact.expected_taps;
                    assert!(
                        spent <= exact_spent + exact.expected_taps,
                        "{n}² level {m}: {spent:.3e} against {exact_spent:.3e}"
                    );
                    let r = reference_for(&plan, m, &exact, &sample, 0xABCD_0123_4567).unwrap();
                    assert!(r.taps <= spent + exact.expected_taps, "{n}² level {m}");
                    priced += 1;
                    capped += usize::from(budget == 0.0 && fewest == MIN_SAMPLES);
                }
            }
        }
        assert!(priced >= 16, "{priced} samples priced");
        assert!(capped >= 4, "{capped} samples at the cap");
    }

    /// Priced as the check prices them, the `--max-error` first choice's samples take every
    /// 16th draw exactly where an exact texel is dearest and the sample has 48 draws or more
    /// (at 1024², levels 2–8 of the cmft schedule), and every 8th elsewhere (at 256², every
    /// level: there the dearest levels have fewer draws).
    #[test]
    fn the_dearest_levels_are_gathered_exactly_at_every_16th_draw() {
        let mut settings = Settings::cmft();
        settings.max_error = Some(0.005);
        let mut dear = Vec::new();
        for n in [256, 1024] {
            let plan = Plan::first_choice(n, &settings).unwrap();
            for m in 0..plan.levels.len() as u32 {
                let exact = plan.exact_level(m);
                let level = CubeLevel::filled(exact.face_size, [1.0, 0.5, 0.25, 1.0]);
                let price = draw_price(&plan, m, &exact);
                let sample = Sample::draw_priced(&level, &exact, 0.0, price, 11, None);
                let Some(r) = reference_for(&plan, m, &exact, &sample, 0xABCD_0123_4567) else {
                    continue;
                };
                let dearest = min_samples(exact.expected_taps) == MIN_SAMPLES_LARGE;
                let stride = match dearest && sample.draw_count() >= 48 {
                    true => DEAR_SUBSAMPLE_STRIDE,
                    false => SUBSAMPLE_STRIDE,
                };
                assert_eq!(r.subsample.stride, stride, "{n}² level {m}");
                assert_eq!(r.exact_texels, sample.subsample(r.subsample));
                // Two exact texels or more, every stride-th draw from the phase.
                assert!(r.exact_texels.len() >= 2, "{n}² level {m}");
                assert!((r.exact_texels.len() + 1) * stride >= sample.draw_count());
                if stride == DEAR_SUBSAMPLE_STRIDE {
                    dear.push((n, m));
                }
            }
        }
        assert!(dear.iter().all(|&(n, _)| n == 1024), "{dear:?}");
        assert!(dear.len() >= 4, "{dear:?}");
    }

    /// The halved bases are the box pyramid's levels, each half the last's size.
    #[test]
    fn halved_bases_halve_in_turn() {
        let base = CubeLevel::from_fn(8, |f, x, y| [(f as u32 + x * y) as f32, 1.0, 0.5, 1.0]);
        let halved = halved_bases(&base, 2);
        assert_eq!(halved.len(), 2);
        assert_eq!(halved[0].texels, reduce(&base).texels);
        assert_eq!(halved[1].texels, reduce(&halved[0]).texels);
        assert_eq!(halved[1].face_size, 2);
    }

    /// A checked bake by moments plans its check's finest reference level on its host pyramid:
    /// at 256² the base halved once, at 1024² twice, and with `--source pyramid --moments`
    /// too; a bake by box levels, whose references are box ones, plans none.
    #[test]
    fn the_finest_reference_is_planned_where_the_check_runs() {
        let mut settings = Settings::cmft();
        settings.max_error = Some(0.005);
        let finest = |n, s: &Settings| finest_reference_moments(&Plan::first_choice(n, s).unwrap());
        assert_eq!(finest(256, &settings), Some(1));
        assert_eq!(finest(1024, &settings), Some(2));
        settings.max_error = None;
        settings.source = Some(crate::plan::SourcePolicy::Pyramid);
        settings.pyramid_moments = true;
        assert_eq!(finest(256, &settings), Some(1));
        // Box levels take box references, gathered from halved bases: no moments.
        settings.pyramid_moments = false;
        assert_eq!(finest(256, &settings), None);
    }
}
