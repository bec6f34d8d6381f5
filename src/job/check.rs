//! The check's measuring step (`job::accuracy` runs it and refines what fails): each level's
//! sample drawn (`job::sample`, following the rings round the source's lights where they
//! matter, `job::rings`), its exact values gathered in one probe of the executor, measured in
//! two levels where its exact texels are dear (`job::two_level`), and its error estimated.

use std::collections::HashMap;

use crate::exec::{Also, Executor, Probe};
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::plan::{LevelPlan, Plan};
use crate::report::MeasuredError;
use crate::Result;

use super::accuracy::CHECK_FLOOR_TAPS;
use super::rings::{self, Rings};
use super::sample::Sample;
use super::two_level::{draw_price, halved_bases, moments_references, reference_for, Reference};

/// Builds what `plan`'s bake and its check run ([`Executor::prepare`]): also the probes of the
/// references the check gathers by moments (`two_level::moments_references`), which the
/// plan's own passes do not name. Optional, as that is.
pub fn prepare(executor: &dyn Executor, plan: &Plan) -> Result<()> {
    let probes = moments_references(plan);
    if probes.is_empty() {
        return executor.prepare(plan);
    }
    executor.prepare_also(&Also {
        plans: std::slice::from_ref(plan),
        probes: &probes,
        sh: None,
    })
}

/// What the check's samples may cost: `budget` exact taps shared by the levels drawn for the
/// first time, and per level drawn again (after a patch) how many times it was and the taps
/// of its first sample, which a fresh one costs again.
pub struct Draws<'a> {
    /// Exact taps for the first samples (at least [`CHECK_FLOOR_TAPS`] among them).
    pub budget: f64,
    /// Per level drawn again: (times, taps of its first sample).
    pub redraws: &'a HashMap<u32, (u64, f64)>,
}

/// A level's sample for the check and the exact values at its texels.
pub struct Probed {
    /// The texels drawn, and what each draw weighs.
    pub sample: Sample,
    /// The exact gather at each of `sample.texels` (RGB); where the level is measured in two
    /// levels, the reference's value at the texels the exact gather was not made at.
    pub exact: Vec<[f32; 3]>,
    /// The reference's values at every texel, where the level is measured in two levels.
    pub two_level: Option<TwoLevel>,
    /// Exact taps the values cost (the base's and the reference's).
    pub taps: f64,
}

/// A sample measured in two levels: how, and the reference's values at its texels.
pub struct TwoLevel {
    /// How the reference was made, and where the exact values are.
    pub reference: Reference,
    /// The reference at every texel of the sample.
    pub values: Vec<[f32; 3]>,
}

impl Probed {
    /// The level's measured error as baked now (`level`, whose exact gather is `exact_lp`).
    fn estimate(&self, level: &CubeLevel, exact_lp: &LevelPlan) -> MeasuredError {
        let error = match &self.two_level {
            None => self.sample.estimate(level, exact_lp, &self.exact),
            Some(t) => {
                self.sample
                    .estimate_two_level(level, &t.values, &self.exact, t.reference.subsample)
            }
        };
        MeasuredError {
            exact_taps: self.taps,
            ..error
        }
    }
}

/// The measured errors of `levels` of `plan` (baked as `cube`), each with the exact taps its
/// sample cost when it was drawn, and the exact taps spent now. A level not in `probed` is
/// sampled first (the new ones sharing the `draws` budget, one drawn again after a patch at
/// its first sample's cost with a new seed) and its exact values gathered, in one probe of the
/// base (with the references by moments, and one of each halved base a box reference is
/// gathered from, for the levels measured in two levels);
/// every level is then estimated on its sample. A level baked again whole since it was sampled
/// is measured on the same texels: their exact values are its exact gather's whatever the
/// source (gathered then where its two-level sample lacked them), and a sample drawn from the
/// coarser bake's energy still weighs its draws truly (the estimate stays unbiased; only its
/// spread could grow, and the bound carries that). A patch was chosen from its sample's
/// errors, so it is not measured on that sample.
///
/// `host` is what the job made on the host of `base`'s pyramid and moments, which the
/// references by moments read and add to (`Executor::probe_sharing`).
// The bake being checked (executor, base and its host pyramid, plan, cube), the levels, and
// what the check knows of them.
#[allow(clippy::too_many_arguments)]
pub fn measure_levels(
    executor: &dyn Executor,
    base: &CubeLevel,
    host: &mut HostPyramid,
    plan: &Plan,
    cube: &Cubemap,
    levels: &[u32],
    draws: &Draws,
    probed: &mut HashMap<u32, Probed>,
) -> Result<(Vec<MeasuredError>, f64)> {
    let new: Vec<u32> = levels
        .iter()
        .copied()
        .filter(|m| !probed.contains_key(m))
        .collect();
    let mut spent = 0.0;
    if !new.is_empty() {
        let first_draws = new
            .iter()
            .filter(|m| !draws.redraws.contains_key(m))
            .count();
        let per_level = draws.budget.max(CHECK_FLOOR_TAPS) / first_draws.max(1) as f64;
        let exact: Vec<LevelPlan> = new.iter().map(|&m| plan.exact_level(m)).collect();
        let rings = level_rings(base, plan, &new, &exact);
        let seeds: Vec<u64> = new
            .iter()
            .map(|m| {
                // A level drawn again takes a new seed.
                let redraw = draws.redraws.get(m).map_or(0, |r| r.0);
                (*m as u64 + 1)
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .wrapping_add(redraw.wrapping_mul(0xD1B5_4A32_D192_ED03))
            })
            .collect();
        // Each level's sample on its own thread: the host work is a full pass over the level.
        let samples: Vec<Sample> = std::thread::scope(|s| {
            let drawing: Vec<_> = new
                .iter()
                .zip(&exact)
                .zip(&rings)
                .zip(&seeds)
                .map(|(((&m, lp), rings), &seed)| {
                    // A level drawn again costs what its first sample cost.
                    let taps = draws.redraws.get(&m).map_or(per_level, |r| r.1);
                    let level = &cube.levels[m as usize];
                    // A level measured in two levels draws as many more as its draws cost less.
                    let price = draw_price(plan, m, lp);
                    s.spawn(move || {
                        Sample::draw_priced(level, lp, taps, price, seed, rings.as_ref())
                    })
                })
                .collect();
            drawing
                .into_iter()
                .map(|h| h.join().expect("sampling thread panicked"))
                .collect()
        });
        let references: Vec<Option<Reference>> = (0..new.len())
            .map(|i| reference_for(plan, new[i], &exact[i], &samples[i], seeds[i]))
            .collect();
        let values = probe_samples(executor, base, host, &exact, &samples, references)?;
        for ((m, sample), (exact, two_level)) in new.iter().zip(samples).zip(values) {
            let taps = two_level.as_ref().map_or(sample.taps, |t| t.reference.taps);
            spent += taps;
            let p = Probed {
                sample,
                exact,
                two_level,
                taps,
            };
            probed.insert(*m, p);
        }
    }
    // A level measured in two levels and baked again since is measured on exact values: its
    // finer source may be no coarser than the reference.
    let again: Vec<u32> = levels
        .iter()
        .copied()
        .filter(|m| !new.contains(m) && probed[m].two_level.is_some())
        .collect();
    spent += complete_exact(executor, base, plan, &again, probed)?;
    let errors: Vec<MeasuredError> = levels
        .iter()
        .map(|&m| probed[&m].estimate(&cube.levels[m as usize], &plan.exact_level(m)))
        .collect();
    Ok((errors, spent))
}

/// A sample's values, RGB per texel.
type Values = Vec<[f32; 3]>;

/// Per sample, its exact values (all of them, or where it has a reference its subsample's,
/// the reference's elsewhere) and the reference's values at all its texels: one probe of the
/// base (the references by moments among it), and one of each halved base a box reference is
/// made from.
fn probe_samples(
    executor: &dyn Executor,
    base: &CubeLevel,
    host: &mut HostPyramid,
    exact: &[LevelPlan],
    samples: &[Sample],
    references: Vec<Option<Reference>>,
) -> Result<Vec<(Values, Option<TwoLevel>)>> {
    let exact_texels: Vec<Vec<u32>> = samples
        .iter()
        .zip(&references)
        .map(|(s, r)| match r {
            None => s.texels.clone(),
            Some(r) => r.exact_texels.iter().map(|&at| s.texels[at]).collect(),
        })
        .collect();
    // The exact gathers and the references by moments probe the base itself, in one probe.
    let by_moments: Vec<usize> = (0..samples.len())
        .filter(|&i| references[i].as_ref().is_some_and(|r| r.plan.moments))
        .collect();
    let mut probes = listed(exact, &exact_texels);
    probes.extend(by_moments.iter().map(|&i| Probe {
        level: &references[i].as_ref().expect("filtered above").plan,
        texels: &samples[i].texels,
    }));
    let mut exact_values = executor.probe_sharing(base, &probes, host)?;
    let mut reference_values: Vec<Option<Values>> = vec![None; samples.len()];
    for (&i, values) in by_moments.iter().zip(exact_values.split_off(samples.len())) {
        reference_values[i] = Some(values);
    }
    // The box references, one probe of each halved base.
    let boxed = |r: &Reference| !r.plan.moments;
    let most = references
        .iter()
        .flatten()
        .filter(|r| boxed(r))
        .map(|r| r.halvings)
        .max();
    let halved = most.map_or_else(Vec::new, |k| halved_bases(base, k));
    for (k, halved) in halved.iter().enumerate() {
        let at: Vec<usize> = (0..samples.len())
            .filter(|&i| {
                references[i]
                    .as_ref()
                    .is_some_and(|r| boxed(r) && r.halvings == k as u32 + 1)
            })
            .collect();
        if at.is_empty() {
            continue;
        }
        let probes: Vec<Probe> = at
            .iter()
            .map(|&i| Probe {
                level: &references[i].as_ref().expect("filtered above").plan,
                texels: &samples[i].texels,
            })
            .collect();
        for (&i, values) in at.iter().zip(executor.probe(halved, &probes)?) {
            reference_values[i] = Some(values);
        }
    }
    Ok(exact_values
        .into_iter()
        .zip(references)
        .zip(reference_values)
        .map(|((exact, reference), values)| match (reference, values) {
            (Some(reference), Some(values)) => {
                // The exact values where they were gathered, the reference's elsewhere.
                let mut all = values.clone();
                for (&at, v) in reference.exact_texels.iter().zip(exact) {
                    all[at] = v;
                }
                (all, Some(TwoLevel { reference, values }))
            }
            _ => (exact, None),
        })
        .collect())
}

/// Per level plan of `levels` (each gathering from `base`), its values at its list of `texels`.
fn probe_lists(
    executor: &dyn Executor,
    base: &CubeLevel,
    levels: &[LevelPlan],
    texels: &[Vec<u32>],
) -> Result<Vec<Values>> {
    executor.probe(base, &listed(levels, texels))
}

/// A probe of each of `levels` at its list of `texels`.
fn listed<'a>(levels: &'a [LevelPlan], texels: &'a [Vec<u32>]) -> Vec<Probe<'a>> {
    levels
        .iter()
        .zip(texels)
        .map(|(level, texels)| Probe { level, texels })
        .collect()
}

/// The exact values of `levels`' samples (measured in two levels) at the texels their
/// subsamples left out, in one probe; returns the exact taps spent. Each is then measured on
/// exact values alone.
fn complete_exact(
    executor: &dyn Executor,
    base: &CubeLevel,
    plan: &Plan,
    levels: &[u32],
    probed: &mut HashMap<u32, Probed>,
) -> Result<f64> {
    if levels.is_empty() {
        return Ok(0.0);
    }
    let exact: Vec<LevelPlan> = levels.iter().map(|&m| plan.exact_level(m)).collect();
    let missing: Vec<Vec<usize>> = levels
        .iter()
        .map(|m| {
            let p = &probed[m];
            let known = &p
                .two_level
                .as_ref()
                .expect("measured in two levels")
                .reference;
            (0..p.sample.texels.len())
                .filter(|at| known.exact_texels.binary_search(at).is_err())
                .collect()
        })
        .collect();
    let texels: Vec<Vec<u32>> = levels
        .iter()
        .zip(&missing)
        .map(|(m, at)| at.iter().map(|&a| probed[m].sample.texels[a]).collect())
        .collect();
    let values = probe_lists(executor, base, &exact, &texels)?;
    let mut spent = 0.0;
    for (((m, at), values), lp) in levels.iter().zip(&missing).zip(values).zip(&exact) {
        let p = probed.get_mut(m).expect("probed");
        for (&a, v) in at.iter().zip(values) {
            p.exact[a] = v;
        }
        p.two_level = None;
        let taps = at.len() as f64 * lp.expected_taps;
        p.taps += taps;
        spent += taps;
    }
    Ok(spent)
}

/// Per level of `levels` (with `exact`, their exact gathers' plans), the rings round the
/// lights of the source it was baked from (`job::rings`); the lights are found once per
/// source size.
fn level_rings(
    base: &CubeLevel,
    plan: &Plan,
    levels: &[u32],
    exact: &[LevelPlan],
) -> Vec<Option<Rings>> {
    // Levels baked from anything coarser than the base.
    let coarse = |(&m, exact): (&u32, &LevelPlan)| {
        let baked = &plan.levels[m as usize];
        (baked.source_size < exact.source_size).then_some(baked)
    };
    let sizes: Vec<u32> = levels
        .iter()
        .zip(exact)
        .filter_map(coarse)
        .map(|b| b.source_size)
        .collect();
    let lights = rings::lights_by_size(base, &sizes);
    levels
        .iter()
        .zip(exact)
        .map(|level| {
            let baked = coarse(level)?;
            Rings::new(lights[&baked.source_size].clone(), baked, level.1)
        })
        .collect()
}
