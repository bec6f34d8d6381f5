//! The accuracy check's sample (`job::accuracy`): texels drawn from a baked level by a density
//! that mixes their solid angles, their energy and its steepness (systematic sampling, so that
//! one sun texel cannot escape it), and the level's error against its exact gather estimated
//! from the exact values there, with a bound.

use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{average_faces, for_each_face, CubeLevel};
use crate::plan::LevelPlan;
use crate::report::MeasuredError;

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

/// Shares of the sampling density that follow the level's energy (its largest over each 3×3
/// block: a sun's neighbourhood is always sampled) and its steepness (the energy's range over
/// each 3×3 block: where a source that misplaces a sun errs most); the rest is spread by solid
/// angle alone.
const ENERGY_SHARE: f64 = 0.35;
/// Least share the rings take (`Rings::share`); below it the density leaves them out, and
/// spends nothing on them (up to 8 lights, each tested at every texel).
const MIN_RING_SHARE: f64 = 0.01;
/// Standard errors added to the estimate for its bound.
const BOUND_SIGMAS: f64 = 2.0;
/// A subsample of a sample's draws takes every this-many-th (`Sample::subsample`). At 4, a
/// level measured in two levels spent as much on its subsample as on its reference; at 8 its
/// draws cost 3/8 of an exact one rather than 1/2 where the reference is the base halved once,
/// and the replay's levels outside a factor 1.5 went from 0.21 to 0.04 a survey
/// (`examples/estimator_replay 256 100 pyramid`).
pub const SUBSAMPLE_STRIDE: usize = 8;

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
        let q = density(level, band, &omega, rings);
        let mut texels = Vec::with_capacity(count);
        let mut draws = Vec::with_capacity(count);
        let mut u = (splitmix(seed) >> 11) as f64 / (1u64 << 53) as f64 / count as f64;
        let mut cumulative = 0.0;
        let mut i = 0usize;
        for _ in 0..count {
            // The next draw is where the cumulative density passes u (systematic sampling).
            while i + 1 < total && cumulative + q[i] <= u {
                cumulative += q[i];
                i += 1;
            }
            // Draws come in texel order, so a texel drawn again is the last one listed.
            let t = i as u32;
            if texels.last() != Some(&t) {
                texels.push(t);
            }
            let at = texels.len() - 1;
            let omega = omega[t as usize % nn];
            draws.push((at, omega / (count as f64 * q[i])));
            u += 1.0 / count as f64;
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

    /// The texels (indices into `texels`, ascending) of the subsample of draws `phase`,
    /// `phase` + [`SUBSAMPLE_STRIDE`], …: a systematic sample itself, with a spacing
    /// [`SUBSAMPLE_STRIDE`] times the sample's, whose offset is uniform over it where `phase`
    /// is drawn uniformly.
    pub fn subsample(&self, phase: usize) -> Vec<usize> {
        let mut at: Vec<usize> = self.subsample_draws(phase).map(|d| d.0).collect();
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

    fn subsample_draws(&self, phase: usize) -> impl Iterator<Item = &(usize, f64)> {
        self.draws.iter().skip(phase).step_by(SUBSAMPLE_STRIDE)
    }

    /// The measured error of `level` from a reference close to its exact gather, `reference`
    /// at every texel of the sample, and the exact values `exact` at the subsample `phase`
    /// (what it holds at other texels is not read): the reference's estimate of Σ Ω·|b − y| plus the subsample's
    /// of Σ Ω·(|b − x| − |b − y|), unbiased for Σ Ω·|b − x| (`job::two_level`). The bound adds
    /// both parts' standard errors (as if they were perfectly correlated).
    pub fn estimate_two_level(
        &self,
        level: &CubeLevel,
        reference: &[[f32; 3]],
        exact: &[[f32; 3]],
        phase: usize,
    ) -> MeasuredError {
        assert!(!self.all, "a level gathered whole needs no reference");
        let den = level_l1(level, &self.omega).max(f64::MIN_POSITIVE);
        let ys = self.terms(level, self.draws.iter(), |b, at| {
            l1_difference(b, &reference[at])
        });
        let zs = self.terms(level, self.subsample_draws(phase), |b, at| {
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

/// The sampling density of a level's texels (sums to 1; 0 inside an excluded edge band). Face
/// by face, twice (the shares' totals, then each texel's mix), each pass streaming the face's
/// rows through [`BlockExtremes`]' three rows of scratch: at 1024² level 0 is the check's
/// largest host work, and face-sized temporaries (five of them, read twice) had made it
/// 300 ms. The faces are shared among the cores (the device waits for the draws); the totals
/// are summed face by face in face order, so the density is the same on any number of cores.
/// Where `rings` call for a share (`Rings::share`), the rings take it from the other three in
/// proportion.
fn density(level: &CubeLevel, band: u32, omega: &[f64], rings: Option<&Rings>) -> Vec<f64> {
    let n = level.face_size as usize;
    let nn = n * n;
    let band = band as usize;
    let threads = if n >= PARALLEL_DENSITY_SIZE {
        std::thread::available_parallelism().map_or(1, |p| p.get().min(FACES))
    } else {
        1
    };
    // The rings' term of every texel (Ω times `Rings::at`), where they take a share.
    let rings = rings.and_then(|r| {
        let share = r.share(level_l1(level, omega));
        (share >= MIN_RING_SHARE).then(|| {
            let mut terms = vec![0.0; FACES * nn];
            for_each_face(
                &mut terms,
                threads,
                || (),
                |_, face, out| {
                    r.face_terms(face, n as u32, omega, out);
                },
            );
            (terms, share)
        })
    });
    let ring_terms = rings.as_ref().map(|(t, _)| t.as_slice());
    let each_texel = |face: usize| FaceTerms {
        texels: &level.texels[face * nn..(face + 1) * nn],
        rings: ring_terms.map(|t| &t[face * nn..(face + 1) * nn]),
        omega,
        band,
    };
    // Per face, its four terms summed; the sums in face order.
    let mut totals = [[0.0f64; 4]; FACES];
    let face_blocks = || BlockExtremes::new(n);
    for_each_face(&mut totals, threads, face_blocks, |blocks, face, t| {
        let total = &mut t[0];
        each_texel(face).for_each(blocks, |_, terms| {
            for (s, v) in total.iter_mut().zip(terms) {
                *s += v;
            }
        });
    });
    let mut sums = [0.0f64; 4];
    for t in &totals {
        for (s, v) in sums.iter_mut().zip(t) {
            *s += v;
        }
    }
    // Shares of the four densities, those with nothing to follow given to the solid angle.
    let share_r = match rings {
        Some((_, share)) if sums[3] > 0.0 => share,
        _ => 0.0,
    };
    let rest = 1.0 - share_r;
    let share_d = if sums[1] > 0.0 {
        rest * ENERGY_SHARE
    } else {
        0.0
    };
    let share_g = if sums[2] > 0.0 {
        rest * ENERGY_SHARE
    } else {
        0.0
    };
    let shares = [1.0 - share_d - share_g - share_r, share_d, share_g, share_r];
    // Each term's factor in a texel's density: its share over its total (a term with no share
    // has a total of 0, and no factor).
    let scale = [0, 1, 2, 3].map(|i| match shares[i] > 0.0 {
        true => shares[i] / sums[i],
        false => 0.0,
    });
    let mut q = vec![0.0; FACES * nn];
    for_each_face(&mut q, threads, face_blocks, |blocks, face, out| {
        each_texel(face).for_each(blocks, |k, terms| {
            out[k] = (0..4).map(|i| scale[i] * terms[i]).sum();
        });
    });
    q
}

/// Σ Ω·(|r| + |g| + |b|) over a level's texels.
fn level_l1(level: &CubeLevel, omega: &[f64]) -> f64 {
    let nn = omega.len();
    level
        .texels
        .iter()
        .enumerate()
        .map(|(i, t)| omega[i % nn] * (t[0].abs() + t[1].abs() + t[2].abs()) as f64)
        .sum()
}

/// One face's texels outside the band, with what [`density`] mixes.
struct FaceTerms<'a> {
    texels: &'a [[f32; 4]],
    /// The face's ring terms, where the rings take a share.
    rings: Option<&'a [f64]>,
    /// Solid angles of one face's texels.
    omega: &'a [f64],
    band: usize,
}

impl FaceTerms<'_> {
    /// Calls `f(k, terms)` for each texel k of the face outside the band, in memory order:
    /// its solid angle (spread), energy (dense), steepness (steep) and rings, from its block
    /// extremes.
    fn for_each(self, blocks: &mut BlockExtremes, mut f: impl FnMut(usize, [f64; 4])) {
        let (omega, rings, band) = (self.omega, self.rings, self.band);
        let n = blocks.n;
        blocks.scan(self.texels, band, |y, hi, lo| {
            for x in band..n - band {
                let k = y * n + x;
                let w = omega[k];
                let (h, l) = (hi[x] as f64, lo[x] as f64);
                f(k, [w, w * h, w * (h - l), rings.map_or(0.0, |r| r[k])]);
            }
        });
    }
}

/// Face size from which [`density`] shares a level's faces among the cores.
const PARALLEL_DENSITY_SIZE: usize = 64;

/// Largest and smallest energy (RGB sum, in f32 as a texel's sum is: the extremes are then
/// exact) over each texel's 3×3 block within one face, row by row: each row's extremes along
/// it, in a ring of three rows, then across the rows at hand.
struct BlockExtremes {
    n: usize,
    /// Row extremes of rows y − 1, y, y + 1, at `y % 3` of their own row.
    row_hi: [Vec<f32>; 3],
    row_lo: [Vec<f32>; 3],
    /// The current row's block extremes.
    hi: Vec<f32>,
    lo: Vec<f32>,
}

impl BlockExtremes {
    fn new(n: usize) -> Self {
        let v = vec![0.0f32; n];
        BlockExtremes {
            n,
            row_hi: [v.clone(), v.clone(), v.clone()],
            row_lo: [v.clone(), v.clone(), v.clone()],
            hi: v.clone(),
            lo: v,
        }
    }

    /// Calls `row(y, hi, lo)` for the rows y in band..n − band of face `texels`, in order,
    /// with every texel's block extremes along that row.
    fn scan(
        &mut self,
        texels: &[[f32; 4]],
        band: usize,
        mut row: impl FnMut(usize, &[f32], &[f32]),
    ) {
        let n = self.n;
        // The next row whose extremes along it are to be worked out.
        let mut next = band.saturating_sub(1);
        for y in band..n.saturating_sub(band) {
            let below = (y + 1).min(n - 1);
            while next <= below {
                self.row_extremes(texels, next);
                next += 1;
            }
            self.hi.copy_from_slice(&self.row_hi[y % 3]);
            self.lo.copy_from_slice(&self.row_lo[y % 3]);
            for r in [y.wrapping_sub(1), y + 1] {
                if r < n {
                    let (h, l) = (&self.row_hi[r % 3], &self.row_lo[r % 3]);
                    for x in 0..n {
                        self.hi[x] = self.hi[x].max(h[x]);
                        self.lo[x] = self.lo[x].min(l[x]);
                    }
                }
            }
            row(y, &self.hi, &self.lo);
        }
    }

    /// Row r's energies' extremes over each texel and its two neighbours along the row, into
    /// its slot.
    fn row_extremes(&mut self, texels: &[[f32; 4]], r: usize) {
        let n = self.n;
        let energy = |x: usize| {
            let t = texels[r * n + x];
            t[0].abs() + t[1].abs() + t[2].abs()
        };
        let (hi, lo) = (&mut self.row_hi[r % 3], &mut self.row_lo[r % 3]);
        let (mut left, mut here) = (f32::NAN, energy(0));
        for x in 0..n {
            let right = if x + 1 < n { energy(x + 1) } else { f32::NAN };
            // f32::max and min ignore a NaN: the missing neighbours past the face's edges.
            hi[x] = here.max(left).max(right);
            lo[x] = here.min(left).min(right);
            (left, here) = (here, right);
        }
    }
}

/// SplitMix64: a seeded, reproducible offset for the systematic sample.
fn splitmix(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Plan, Settings};

    /// Each texel's block extremes are the largest and smallest energy of the 3×3 block around
    /// it, clipped to the face, on an odd face of scattered values.
    #[test]
    fn block_extremes_are_each_texels_3x3_block() {
        let n = 7usize;
        let mut state = 0x1234_5678u64;
        let texels: Vec<[f32; 4]> = (0..n * n)
            .map(|_| {
                state = splitmix(state);
                let v = (state >> 40) as f32 / (1u64 << 24) as f32;
                [v, -0.5 * v, 0.25, 1.0]
            })
            .collect();
        let mut blocks = BlockExtremes::new(n);
        let energy = |x: usize, y: usize| {
            let t = texels[y * n + x];
            (t[0].abs() + t[1].abs() + t[2].abs()) as f64
        };
        for band in [0, 1, 2] {
            let mut rows = Vec::new();
            blocks.scan(&texels, band, |y, hi_row, lo_row| {
                rows.push(y);
                for x in 0..n {
                    let (mut hi, mut lo) = (f64::MIN, f64::MAX);
                    for by in y.saturating_sub(1)..(y + 2).min(n) {
                        for bx in x.saturating_sub(1)..(x + 2).min(n) {
                            hi = hi.max(energy(bx, by));
                            lo = lo.min(energy(bx, by));
                        }
                    }
                    assert_eq!((hi_row[x] as f64, lo_row[x] as f64), (hi, lo), "({x}, {y})");
                }
            });
            assert_eq!(rows, (band..n - band).collect::<Vec<_>>(), "band {band}");
        }
    }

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
            let at = sample.subsample(phase);
            assert!(at.windows(2).all(|w| w[0] < w[1]) && *at.last().unwrap() < total);
            let same = sample.estimate_two_level(&level, &exact, &exact, phase);
            assert!((same.estimate - plain.estimate).abs() <= 1e-12 * plain.estimate);
            let two = sample.estimate_two_level(&level, &reference, &exact, phase);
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
