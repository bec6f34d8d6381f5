//! The accuracy check's sample (`job::accuracy`): texels drawn from a baked level by a density
//! that mixes their solid angles, their energy and its steepness (systematic sampling, so that
//! one sun texel cannot escape it), and the level's error against its exact gather estimated
//! from the exact values there, with a bound.

use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{average_faces, CubeLevel};
use crate::plan::LevelPlan;
use crate::report::MeasuredError;

use super::density::density;
use super::rings::Rings;

/// Fewest texels a sampled level is checked at (a level with fewer is checked at all), where
/// so many cost at most [`FLOOR_TAPS`]…
pub const MIN_SAMPLES: usize = 48;
/// …and the fewest where they would cost more (as many as [`FLOOR_TAPS`] pays for, down to
/// this): a wide cone's exact texel costs a large share of the base (at 256², 2×10⁵ taps for a
/// 67° cone), and its level's error, smooth with the lobe, needs few texels to bound.
pub const MIN_SAMPLES_LARGE: usize = 16;
/// Exact taps the fewest texels of one level may cost before their count goes below
/// [`MIN_SAMPLES`]: a few milliseconds on lavapipe.
pub const FLOOR_TAPS: f64 = 1.5e6;
/// Most texels one level is checked at.
pub const MAX_SAMPLES: usize = 4096;

/// Fewest texels a level is checked at where one exact texel costs `taps`: [`MIN_SAMPLES`]
/// where they cost at most [`FLOOR_TAPS`], else as many as that pays for, but never under
/// [`MIN_SAMPLES_LARGE`].
pub fn min_samples(taps: f64) -> usize {
    let paid = (FLOOR_TAPS / taps.max(1.0)).floor() as usize;
    paid.clamp(MIN_SAMPLES_LARGE, MIN_SAMPLES)
}

/// Standard errors added to the estimate for its bound.
const BOUND_SIGMAS: f64 = 2.0;
/// A subsample of a sample's draws takes every this-many-th (`Sample::subsample`). At 4, a
/// level measured in two levels spent as much on its subsample as on its reference; at 8 its
/// draws cost 3/8 of an exact one rather than 1/2 where the reference is the base halved once,
/// and the replay's levels outside a factor 1.5 went from 0.21 to 0.04 a survey
/// (`examples/estimator_replay 256 100 pyramid`).
pub const SUBSAMPLE_STRIDE: usize = 8;

/// A systematic subsample of a sample's draws: draws `phase`, `phase + stride`, ….
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Subsample {
    /// The first draw taken, below `stride`.
    pub phase: usize,
    /// Every this-many-th draw is taken.
    pub stride: usize,
}

/// Texels drawn from a level for the check, and what each draw weighs.
#[derive(Clone, Debug)]
pub struct Sample {
    /// The distinct texels to gather exactly (indices face·N² + y·N + x).
    pub texels: Vec<u32>,
    /// Per draw: its index into `texels` and Ω/(S·q), its weight in the estimate.
    draws: Vec<(usize, f64)>,
    /// Every texel of the level is in `texels`.
    all: bool,
    /// Expected exact taps of the texels.
    pub(crate) taps: f64,
    /// Solid angles of one face's texels (`cube::face_solid_angles`), for the estimate.
    omega: std::sync::Arc<[f64]>,
}

impl Sample {
    /// Draws texels of `level` (baked) to compare with its exact gather `lp`, as many as
    /// `budget` exact taps allow within [`min_samples`]..=[`MAX_SAMPLES`]: every texel where
    /// they are fewer or cheap enough, else a systematic sample from a density mixing the
    /// texels' solid angles, their energy and its steepness (`density`). Edge-fixup levels are
    /// sampled off the fixup band, which the gather alone does not make.
    pub fn draw(level: &CubeLevel, lp: &LevelPlan, budget: f64, seed: u64) -> Sample {
        Sample::draw_lit(level, lp, budget, seed, None)
    }

    /// [`Sample::draw`], the density also following `rings` where it has them: the bands
    /// round the source's lights where a coarse source errs beyond what the level's energy
    /// shows (`job::rings`).
    pub fn draw_lit(
        level: &CubeLevel,
        lp: &LevelPlan,
        budget: f64,
        seed: u64,
        rings: Option<&Rings>,
    ) -> Sample {
        Sample::draw_priced(level, lp, budget, lp.expected_taps, seed, rings)
    }

    /// [`Sample::draw_lit`] where one draw costs `draw_taps` exact taps rather than the exact
    /// gather's (a level measured in two levels, `job::two_level::draw_taps`): as many draws
    /// as `budget` pays for at that price, and at least as many as the fewest exact draws
    /// ([`min_samples`]) would cost, up to [`MIN_SAMPLES`]. Every texel is taken (all exact)
    /// only where the budget pays for them at the exact price.
    pub fn draw_priced(
        level: &CubeLevel,
        lp: &LevelPlan,
        budget: f64,
        draw_taps: f64,
        seed: u64,
        rings: Option<&Rings>,
    ) -> Sample {
        let n = level.face_size;
        let omega = cube::face_solid_angles(n);
        let nn = (n * n) as usize;
        let total = FACES * nn;
        let exact_taps = lp.expected_taps.max(1.0);
        let min = min_samples(exact_taps);
        if total <= ((budget / exact_taps).floor() as usize).max(min) {
            return Sample {
                texels: (0..total as u32).collect(),
                draws: (0..total).map(|i| (i, omega[i % nn])).collect(),
                all: true,
                taps: total as f64 * lp.expected_taps,
                omega,
            };
        }
        let price = draw_taps.clamp(1.0, exact_taps);
        // Cheaper draws buy more of them at the fewest, up to the count of a level whose texels
        // are cheap: at 2048² a two-level draw costs 3/16 of an exact one, and 85 draws (the
        // fewest exact draws' taps) made GGX `--max-error 0.01`'s check 3.9 → 6.9 s.
        let fewest = ((min as f64 * exact_taps / price).floor() as usize).clamp(min, MIN_SAMPLES);
        let count = ((budget / price).floor() as usize).clamp(fewest, MAX_SAMPLES);
        let band = if lp.fixup.mode.is_edge_pass() && n > 2 * lp.fixup.width_texels {
            lp.fixup.width_texels
        } else {
            0
        };
        let density = density(level, band, &omega, rings);
        // Systematic sampling: draw j is where the cumulative density passes u_j.
        let mut u = (splitmix(seed) >> 11) as f64 / (1u64 << 53) as f64 / count as f64;
        let us: Vec<f64> = (0..count)
            .map(|_| {
                let at = u;
                u += 1.0 / count as f64;
                at
            })
            .collect();
        let mut texels = Vec::with_capacity(count);
        let mut draws = Vec::with_capacity(count);
        for (t, q) in density.draw(&us) {
            // Draws come in texel order, so a texel drawn again is the last one listed.
            if texels.last() != Some(&t) {
                texels.push(t);
            }
            let at = texels.len() - 1;
            let omega = omega[t as usize % nn];
            draws.push((at, omega / (count as f64 * q)));
        }
        Sample {
            taps: texels.len() as f64 * lp.expected_taps,
            texels,
            draws,
            all: false,
            omega,
        }
    }

    /// Each drawn texel with its share of the estimate's numerator (over its draws, Ω/(S·q)
    /// times |b − x|, the L1 of level texel b against exact value x): where the sample found
    /// the level's error.
    pub fn texel_errors(&self, level: &CubeLevel, exact: &[[f32; 3]]) -> Vec<(u32, f64)> {
        let mut errors: Vec<(u32, f64)> = self.texels.iter().map(|&t| (t, 0.0)).collect();
        for &(at, w) in &self.draws {
            errors[at].1 += w * l1_difference(&level.texels[self.texels[at] as usize], &exact[at]);
        }
        errors
    }

    /// Whether every texel of the level is in the sample (its estimate is the error).
    pub fn is_all(&self) -> bool {
        self.all
    }

    /// `level`'s RGB at the sample's texels, in their order: the exact values
    /// [`estimate`](Self::estimate) reads, where the exact level is at hand whole (tests,
    /// `examples/estimator_replay`).
    pub fn values_in(&self, level: &CubeLevel) -> Vec<[f32; 3]> {
        self.texels
            .iter()
            .map(|&t| {
                let v = level.texels[t as usize];
                [v[0], v[1], v[2]]
            })
            .collect()
    }

    /// The measured error of `level` (baked; the level drawn from, or another of its size)
    /// given the exact values of the sample's texels.
    pub fn estimate(&self, level: &CubeLevel, lp: &LevelPlan, exact: &[[f32; 3]]) -> MeasuredError {
        let n = level.face_size;
        let nn = (n * n) as usize;
        assert_eq!(
            self.omega.len(),
            nn,
            "a sample estimates a level of its own size"
        );
        let omega = &self.omega;
        let l1 = |t: &[f32; 4]| (t[0].abs() + t[1].abs() + t[2].abs()) as f64;
        let (estimate, sigma) = if self.all {
            // Every texel: finish the exact level as the bake finished this one.
            let mut e = CubeLevel {
                face_size: n,
                texels: exact.iter().map(|v| [v[0], v[1], v[2], 1.0]).collect(),
            };
            if lp.fixup.mode.is_edge_pass() {
                crate::reference::fixup::apply(&mut e, &lp.fixup);
            }
            if lp.average_faces {
                average_faces(&mut e);
            }
            let (mut num, mut den) = (0.0, 0.0);
            for (i, (b, x)) in level.texels.iter().zip(&e.texels).enumerate() {
                let w = omega[i % nn];
                num += w * l1_difference(b, &[x[0], x[1], x[2]]);
                den += w * l1(x);
            }
            (num / den.max(f64::MIN_POSITIVE), 0.0)
        } else {
            let den = level_l1(level, omega);
            let ys = self.terms(level, self.draws.iter(), |b, at| {
                l1_difference(b, &exact[at])
            });
            let (mean, sigma) = mean_and_error(&ys);
            let den = den.max(f64::MIN_POSITIVE);
            (mean / den, sigma / den)
        };
        MeasuredError {
            estimate,
            bound: estimate + BOUND_SIGMAS * sigma,
            samples: self.texels.len() as u32,
            all_texels: self.all,
            exact_taps: self.taps,
            refined_from: Vec::new(),
        }
    }
}

impl Sample {
    /// How many draws the sample made (a texel drawn twice counts twice).
    pub fn draw_count(&self) -> usize {
        self.draws.len()
    }

    /// The texels (indices into `texels`, ascending) of the subsample `sub` of the draws: a
    /// systematic sample itself, with a spacing `sub.stride` times the sample's, whose offset
    /// is uniform over it where `sub.phase` is drawn uniformly.
    pub fn subsample(&self, sub: Subsample) -> Vec<usize> {
        let mut at: Vec<usize> = self.subsample_draws(sub).map(|d| d.0).collect();
        at.dedup();
        at
    }

    /// Per draw of `draws` (the sample's, or a subsample's), its term of an estimate of
    /// Σ Ω·diff over the level: Ω/q times `diff` of the drawn texel's baked value and its
    /// index into `texels`.
    fn terms<'s>(
        &'s self,
        level: &CubeLevel,
        draws: impl Iterator<Item = &'s (usize, f64)>,
        diff: impl Fn(&[f32; 4], usize) -> f64,
    ) -> Vec<f64> {
        let s = self.draws.len() as f64;
        draws
            .map(|&(at, w)| w * s * diff(&level.texels[self.texels[at] as usize], at))
            .collect()
    }

    fn subsample_draws(&self, sub: Subsample) -> impl Iterator<Item = &(usize, f64)> {
        self.draws.iter().skip(sub.phase).step_by(sub.stride)
    }

    /// The measured error of `level` from a reference close to its exact gather, `reference`
    /// at every texel of the sample, and the exact values `exact` at the subsample `sub`
    /// (what it holds at other texels is not read): the reference's estimate of Σ Ω·|b − y| plus the subsample's
    /// of Σ Ω·(|b − x| − |b − y|), unbiased for Σ Ω·|b − x| (`job::two_level`). The bound adds
    /// both parts' standard errors (as if they were perfectly correlated).
    pub fn estimate_two_level(
        &self,
        level: &CubeLevel,
        reference: &[[f32; 3]],
        exact: &[[f32; 3]],
        sub: Subsample,
    ) -> MeasuredError {
        assert!(!self.all, "a level gathered whole needs no reference");
        let den = level_l1(level, &self.omega).max(f64::MIN_POSITIVE);
        let ys = self.terms(level, self.draws.iter(), |b, at| {
            l1_difference(b, &reference[at])
        });
        let zs = self.terms(level, self.subsample_draws(sub), |b, at| {
            l1_difference(b, &exact[at]) - l1_difference(b, &reference[at])
        });
        let (mean_y, sigma_y) = mean_and_error(&ys);
        let (mean_z, sigma_z) = mean_and_error(&zs);
        let estimate = ((mean_y + mean_z) / den).max(0.0);
        MeasuredError {
            estimate,
            bound: estimate + BOUND_SIGMAS * (sigma_y + sigma_z) / den,
            samples: self.texels.len() as u32,
            all_texels: false,
            exact_taps: self.taps,
            refined_from: Vec::new(),
        }
    }
}

/// The mean of `ys` and its standard error.
fn mean_and_error(ys: &[f64]) -> (f64, f64) {
    let s = ys.len() as f64;
    let mean = ys.iter().sum::<f64>() / s;
    let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (s - 1.0).max(1.0);
    (mean, (var / s).sqrt())
}

/// |t − e| summed over RGB: a baked texel's L1 difference from its exact value.
fn l1_difference(t: &[f32; 4], e: &[f32; 3]) -> f64 {
    (0..3).map(|c| (t[c] as f64 - e[c] as f64).abs()).sum()
}

/// Σ Ω·(|r| + |g| + |b|) over a level's texels.
pub(super) fn level_l1(level: &CubeLevel, omega: &[f64]) -> f64 {
    let nn = omega.len();
    level
        .texels
        .iter()
        .enumerate()
        .map(|(i, t)| omega[i % nn] * (t[0].abs() + t[1].abs() + t[2].abs()) as f64)
        .sum()
}

/// SplitMix64: a seeded, reproducible offset for the systematic sample.
pub(super) fn splitmix(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Plan, Settings};

    /// A two-level estimate averaged over the subsample's phases is the plain estimate
    /// on exact values (the phases' subsamples split the draws), and with an exact reference
    /// every phase's is; a reference off the exact values moves each phase's estimate.
    #[test]
    fn two_level_estimates_average_to_the_exact_one_over_their_phases() {
        let plan = Plan::new(32, &Settings::cmft()).unwrap();
        let lp = plan.exact_level(3);
        let n = lp.face_size;
        let mut state = 0x5EED_u64;
        let mut noise = || {
            state = splitmix(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let level = CubeLevel::from_fn(n, |f, x, y| {
            let v = 1.0 + (f as u32 * 7 + x * 3 + y) as f32 * 0.05;
            [v, 0.5 * v, 0.25, 1.0]
        });
        let total = level.texels.len();
        let sample = Sample::draw(&level, &lp, 16.0 * lp.expected_taps, 3);
        assert!(
            !sample.is_all() && sample.draw_count() == MIN_SAMPLES,
            "{}",
            sample.texels.len()
        );
        let exact: Vec<[f32; 3]> = sample
            .texels
            .iter()
            .map(|&t| {
                let b = level.texels[t as usize];
                [b[0] * (1.0 + 0.1 * noise()), b[1], b[2] - 0.05 * noise()]
            })
            .collect();
        let reference: Vec<[f32; 3]> = exact
            .iter()
            .map(|x| [x[0] * (1.0 + 0.02 * noise()), x[1] + 0.01 * noise(), x[2]])
            .collect();
        let plain = sample.estimate(&level, &lp, &exact);
        let mut mean = 0.0;
        for phase in 0..SUBSAMPLE_STRIDE {
            let sub = Subsample {
                phase,
                stride: SUBSAMPLE_STRIDE,
            };
            let at = sample.subsample(sub);
            assert!(at.windows(2).all(|w| w[0] < w[1]) && *at.last().unwrap() < total);
            let same = sample.estimate_two_level(&level, &exact, &exact, sub);
            assert!((same.estimate - plain.estimate).abs() <= 1e-12 * plain.estimate);
            let two = sample.estimate_two_level(&level, &reference, &exact, sub);
            assert!(two.estimate != plain.estimate && two.bound > two.estimate);
            mean += two.estimate / SUBSAMPLE_STRIDE as f64;
        }
        assert!(
            (mean - plain.estimate).abs() <= 1e-12 * plain.estimate,
            "{mean} against {}",
            plain.estimate
        );
    }

    /// At 256² the cmft schedule's narrow levels are checked at 48 texels or more, and its wide
    /// ones, whose exact texels each cost a large share of the base, at fewer (never under 16,
    /// nor over what [`FLOOR_TAPS`] pays for), and the 1×1 level at all six.
    #[test]
    fn the_fewest_texels_follow_what_an_exact_texel_costs() {
        let plan = Plan::new(256, &Settings::cmft()).unwrap();
        let mut counts = Vec::new();
        for m in 0..plan.levels.len() as u32 {
            let lp = plan.exact_level(m);
            let level = CubeLevel::filled(lp.face_size, [1.0, 0.5, 0.25, 1.0]);
            let sample = Sample::draw(&level, &lp, 0.0, 7);
            let total = 6 * (lp.face_size * lp.face_size) as usize;
            let n = sample.texels.len();
            if sample.all {
                assert_eq!(n, total, "level {m}");
            } else {
                assert!(n >= MIN_SAMPLES_LARGE, "level {m}: {n}");
                let floor_taps = FLOOR_TAPS.max(MIN_SAMPLES_LARGE as f64 * lp.expected_taps);
                assert!(n == MIN_SAMPLES || sample.taps <= floor_taps, "level {m}");
            }
            counts.push((n, sample.all));
        }
        assert!(counts[0].0 >= MIN_SAMPLES, "{counts:?}");
        assert!(
            counts.iter().any(|c| c.0 < MIN_SAMPLES && !c.1),
            "{counts:?}"
        );
        assert_eq!(counts.last().unwrap().0, 6);
        assert_eq!(min_samples(FLOOR_TAPS / 48.0), MIN_SAMPLES);
        assert_eq!(min_samples(FLOOR_TAPS / 20.0), 20);
        assert_eq!(min_samples(1e9), MIN_SAMPLES_LARGE);
    }
}
