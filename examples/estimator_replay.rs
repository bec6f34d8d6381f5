//! How often the accuracy check's estimate of a level held at its fewest texels falls outside
//! a factor 1.5 of the true error: the scenes and presets of `estimator_survey`, each baked
//! under `--max-error` and exactly, and every level whose sample is held at
//! `MIN_SAMPLES_LARGE` texels (wide cones, where one exact texel is dear) drawn again from many
//! seeds on the host, each draw estimated from the exact bake's values at its texels. Prints,
//! per level, the share of seeds whose estimate is under 1/1.5 or over 1.5 of the truth and
//! whose bound is under the truth, and their sums over all levels: the expected number of
//! levels outside per survey. A measurement, not a test.
//!
//! Levels the check measures in two levels (`job::two_level`: the default pyramid's wide levels,
//! from the halved base; the `--max-error` moments levels' wide ones, by moments from a pyramid
//! level) are replayed as it measures them: each seed's reference (gathered once at every texel
//! any seed draws) and its exact subsample.
//!
//! Beside the check's own subsample (every 8th draw, or every 16th where an exact texel is
//! dearest: `two_level::subsample_stride`), each seed is also estimated at every 8th draw from
//! the same phase, and those shares are printed too. Only the levels replayed are baked
//! exactly, so that large faces stay affordable (at 1024² about five minutes a scene).
//!
//! `cargo run --release --example estimator_replay -- [SIZE] [SEEDS] [WHICH] [SCENES]`
//! (defaults: 256, 100, both, every scene; WHICH as `estimator_survey` takes it, with
//! "pyramid" and "all"; SCENES a comma-separated list of scene names, such as
//! "city.exr,city + sun").

use cubefilter::exec::{Executor, Probe};
use cubefilter::gpu::{Gpu, GpuExecutor};
use cubefilter::job::accuracy::{bake_measured, is_approximate, CHECK_FLOOR_TAPS};
use cubefilter::job::rings::{lights_by_size, Rings};
use cubefilter::job::sample::{
    min_samples, Sample, Subsample, MIN_SAMPLES, MIN_SAMPLES_LARGE, SUBSAMPLE_STRIDE,
};
use cubefilter::job::two_level::{draw_price, halved_bases, reference_for};
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{LevelPlan, Plan, Settings};
use cubefilter::CubeLevel;
#[path = "shared/scenes.rs"]
mod shared;
use shared::{jobs, scenes, RATIO_FLOOR};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = args
        .first()
        .map_or(256, |a| a.parse().expect("a face size"));
    let seeds: u64 = args
        .get(1)
        .map_or(100, |a| a.parse().expect("a seed count"));
    let which = args.get(2).map_or("both", String::as_str);
    let (bundled, sun_maps) = scenes(size)?;
    let gpu = GpuExecutor {
        gpu: Gpu::new()?,
        options: Default::default(),
    };
    println!(
        "{size}² on {}, {seeds} seeds a level, MIN_SAMPLES_LARGE {MIN_SAMPLES_LARGE}",
        gpu.name()
    );
    println!("| scene | preset | level | true | texels | measured from | stride | under | over | bound under true | at stride 8: under, over, bound under |");
    println!("|---|---|---:|---:|---:|---|---:|---:|---:|---:|---|");
    let mut shares: Vec<[f64; 6]> = Vec::new();
    // Only the scenes named, where a fourth argument names them (comma-separated).
    let only: Vec<&str> = args.get(3).map_or(Vec::new(), |a| a.split(',').collect());
    for (name, preset, base, settings) in jobs(&bundled, &sun_maps, which) {
        if only.is_empty() || only.contains(&name) {
            shares.extend(replay(&gpu, name, preset, base, &settings, seeds)?);
        }
    }
    let sum = |i: usize| shares.iter().map(|s| s[i]).sum::<f64>();
    println!(
        "at every 8th draw throughout: expected per survey {:.2} under 1/1.5, {:.2} over 1.5, {:.2} bounds under the truth",
        sum(3),
        sum(4),
        sum(5)
    );
    let worst = shares.iter().map(|s| s[0] + s[1]).fold(0.0, f64::max);
    println!(
        "\n{} levels drawn at their fewest texels: expected per survey {:.2} under 1/1.5, {:.2} over 1.5, {:.2} bounds under the truth; the worst level outside in {:.0} % of seeds",
        shares.len(),
        sum(0),
        sum(1),
        sum(2),
        100.0 * worst
    );
    Ok(())
}

/// One scene under one preset: each level drawn at its fewest texels, replayed from `seeds`
/// seeds, a row each; per such level, the shares of seeds under 1/1.5, over 1.5, and with the
/// bound under the truth, at the check's own subsample and then at every 8th draw.
fn replay(
    gpu: &GpuExecutor,
    name: &str,
    preset: &str,
    base: &CubeLevel,
    settings: &Settings,
    seeds: u64,
) -> cubefilter::Result<Vec<[f64; 6]>> {
    let measured = bake_measured(gpu, base, settings, &mut |_| {})?;
    let baked = &measured.plan;
    let approximate: Vec<u32> = (0..baked.levels.len() as u32)
        .filter(|&m| is_approximate(&baked.levels[m as usize]))
        .collect();
    // Only the levels replayed are baked exactly (at 1024² the narrow ones would take minutes).
    let replayed: Vec<u32> = approximate
        .iter()
        .copied()
        .filter(|&m| min_samples(baked.exact_level(m).expected_taps) < MIN_SAMPLES)
        .collect();
    let exact_plan = Plan {
        levels: replayed.iter().map(|&m| baked.exact_level(m)).collect(),
        ..baked.clone()
    };
    let (exact_cube, _) = gpu.bake(base, &exact_plan, &mut |_| {})?;
    let exact: std::collections::HashMap<u32, CubeLevel> =
        replayed.iter().copied().zip(exact_cube.levels).collect();
    let per_level = CHECK_FLOOR_TAPS / approximate.len().max(1) as f64;
    let sizes: Vec<u32> = approximate
        .iter()
        .map(|&m| baked.levels[m as usize].source_size)
        .collect();
    let lights = lights_by_size(base, &sizes);
    let mut out = Vec::new();
    for &m in &replayed {
        let lp = &baked.levels[m as usize];
        let truth = level_metrics(&measured.cube.levels[m as usize], &exact[&m]).rel_l1;
        let exact_lp = baked.exact_level(m);
        if truth <= RATIO_FLOOR {
            continue;
        }
        let rings = (lp.source_size < exact_lp.source_size)
            .then(|| Rings::new(lights[&lp.source_size].clone(), lp, &exact_lp))
            .flatten();
        let level = Level {
            price: draw_price(baked, m, &exact_lp),
            m,
            baked: &measured.cube.levels[m as usize],
            exact: &exact[&m],
            exact_lp,
            rings,
            per_level,
        };
        let samples: Vec<(Sample, u64)> = (0..seeds).map(|k| level.draw(k)).collect();
        let reference = level.reference(gpu, base, baked, &samples)?;
        let (counts, stride, texels, all) =
            level.redraw(baked, reference.as_ref().map(|r| &r.0), truth, &samples);
        // A level checked at all its texels is estimated exactly: its bound is the true error
        // to rounding, and nothing is drawn.
        if all {
            println!(
                "| {name} | {preset} | {m} | {truth:.2e} | all {texels} | - | - | - | - | - | - |"
            );
            continue;
        }
        let how = reference
            .as_ref()
            .map_or("exact".to_string(), |r| format!("{} + exact", r.1));
        let [u, o, s, u8, o8, s8] = counts.map(|c| c as f64 / seeds as f64);
        println!("| {name} | {preset} | {m} | {truth:.2e} | {texels} | {how} | {stride} | {u:.2} | {o:.2} | {s:.2} | {u8:.2} {o8:.2} {s8:.2} |");
        out.push([u, o, s, u8, o8, s8]);
    }
    Ok(out)
}

/// A level to replay: as baked and exact, how the check draws it.
struct Level<'a> {
    m: u32,
    baked: &'a CubeLevel,
    exact: &'a CubeLevel,
    exact_lp: LevelPlan,
    rings: Option<Rings>,
    per_level: f64,
    /// Exact taps a draw costs (less where it is measured in two levels).
    price: f64,
}

impl Level<'_> {
    /// The sample of this level the check draws at its `k`-th redraw (the first at 0), and its
    /// seed.
    fn draw(&self, k: u64) -> (Sample, u64) {
        let seed = (self.m as u64 + 1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(k.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let sample = Sample::draw_priced(
            self.baked,
            &self.exact_lp,
            self.per_level,
            self.price,
            seed,
            self.rings.as_ref(),
        );
        (sample, seed)
    }

    /// The level gathered exactly from the halved base its check takes a reference from, or
    /// by moments from a pyramid level (`job::two_level`), where its first sample takes one:
    /// at every texel any of `samples` draws (zero elsewhere), and the reference's source
    /// ("128²" for a halved base, "P1 moments" by moments).
    fn reference(
        &self,
        gpu: &GpuExecutor,
        base: &CubeLevel,
        plan: &Plan,
        samples: &[(Sample, u64)],
    ) -> cubefilter::Result<Option<(CubeLevel, String)>> {
        let (sample, seed) = &samples[0];
        let Some(r) = reference_for(plan, self.m, &self.exact_lp, sample, *seed) else {
            return Ok(None);
        };
        // A reference by moments gathers from a pyramid level of the base itself.
        let halved = match r.plan.moments {
            true => None,
            false => halved_bases(base, r.halvings).pop(),
        };
        let mut drawn: Vec<u32> = samples.iter().flat_map(|s| s.0.texels.clone()).collect();
        drawn.sort_unstable();
        drawn.dedup();
        let probe = Probe {
            level: &r.plan,
            texels: &drawn,
        };
        let values = gpu
            .probe(halved.as_ref().unwrap_or(base), &[probe])?
            .remove(0);
        let mut level = CubeLevel::filled(self.baked.face_size, [0.0; 4]);
        for (&t, v) in drawn.iter().zip(values) {
            level.texels[t as usize] = [v[0], v[1], v[2], 1.0];
        }
        let source = match r.plan.moments {
            true => format!("P{} moments", r.halvings),
            false => format!("{}²", r.plan.source_size),
        };
        Ok(Some((level, source)))
    }

    /// Every sample's estimate (`samples`, one a seed) against `truth`: how many are under
    /// 1/1.5, over 1.5, and have their bound under the truth, at the check's own subsample and
    /// then at every 8th draw from the same phase; the check's subsample stride (0 without a
    /// reference; the draws, and so the stride, are the same for every seed); the texels the
    /// last sample drew, and whether they are all the level's (its estimate exact). Where the
    /// check takes a reference (`reference`, at every texel drawn), each seed's is the check's
    /// own, its phase included, and the estimate the two-level one.
    fn redraw(
        &self,
        plan: &Plan,
        reference: Option<&CubeLevel>,
        truth: f64,
        samples: &[(Sample, u64)],
    ) -> ([u64; 6], usize, usize, bool) {
        let (mut counts, mut stride, mut texels, mut all) = ([0u64; 6], 0, 0, false);
        for (sample, seed) in samples {
            let values = sample.values_in(self.exact);
            let two_level = reference.and_then(|level| {
                let r = reference_for(plan, self.m, &self.exact_lp, sample, *seed)?;
                Some((sample.values_in(level), r.subsample))
            });
            // The check's own subsample, and every 8th draw from the same phase.
            let (e, e8, sub_stride) = match two_level {
                Some((refs, sub)) => {
                    let eight = Subsample {
                        phase: sub.phase % SUBSAMPLE_STRIDE,
                        stride: SUBSAMPLE_STRIDE,
                    };
                    (
                        sample.estimate_two_level(self.baked, &refs, &values, sub),
                        sample.estimate_two_level(self.baked, &refs, &values, eight),
                        sub.stride,
                    )
                }
                None => {
                    let e = sample.estimate(self.baked, &self.exact_lp, &values);
                    (e.clone(), e, 0)
                }
            };
            for (k, e) in [(0, &e), (3, &e8)] {
                let ratio = e.estimate / truth;
                counts[k] += u64::from(ratio < 1.0 / 1.5);
                counts[k + 1] += u64::from(ratio > 1.5);
                counts[k + 2] += u64::from(e.bound < truth);
            }
            stride = sub_stride;
            texels = sample.texels.len();
            all = sample.is_all();
        }
        (counts, stride, texels, all)
    }
}
