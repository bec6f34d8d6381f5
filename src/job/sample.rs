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
    omega: Vec<f64>,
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
        let n = level.face_size;
        let omega = cube::face_solid_angles(n);
        let nn = (n * n) as usize;
        let total = FACES * nn;
        let want = (budget / lp.expected_taps.max(1.0)).floor() as usize;
        let min = min_samples(lp.expected_taps);
        if total <= want.max(min) {
            return Sample {
                texels: (0..total as u32).collect(),
                draws: (0..total).map(|i| (i, omega[i % nn])).collect(),
                all: true,
                taps: total as f64 * lp.expected_taps,
                omega,
            };
        }
        let count = want.clamp(min, MAX_SAMPLES);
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
            let ys: Vec<f64> = self
                .draws
                .iter()
                .map(|&(at, w)| {
                    let t = &level.texels[self.texels[at] as usize];
                    w * self.draws.len() as f64 * l1_difference(t, &exact[at])
                })
                .collect();
            let s = ys.len() as f64;
            let mean = ys.iter().sum::<f64>() / s;
            let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (s - 1.0).max(1.0);
            let den = den.max(f64::MIN_POSITIVE);
            (mean / den, (var / s).sqrt() / den)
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

/// |t − e| summed over RGB: a baked texel's L1 difference from its exact value.
fn l1_difference(t: &[f32; 4], e: &[f32; 3]) -> f64 {
    (0..3).map(|c| (t[c] as f64 - e[c] as f64).abs()).sum()
}

/// The sampling density of a level's texels (sums to 1; 0 inside an excluded edge band). Face
/// by face through face-sized scratch, twice (the shares' totals, then each texel's mix): at
/// 256² level 0 is the check's largest host work, and whole-level temporaries cost it more in
/// page faults than the arithmetic. The faces are shared among the cores (level 0 is most of
/// the check's host work, and the device waits for it); the totals are summed face by face
/// in face order, so the density is the same on any number of cores. Where `rings` call for
/// a share (`Rings::share`), the rings take it from the other three in proportion.
fn density(level: &CubeLevel, band: u32, omega: &[f64], rings: Option<&Rings>) -> Vec<f64> {
    let n = level.face_size as usize;
    let nn = n * n;
    let band = band as usize;
    let threads = if (PARALLEL_DENSITY_SIZE..=PARALLEL_DENSITY_MAX_SIZE).contains(&n) {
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
    // Each texel outside the band of a face: its index within the face and its terms, solid
    // angle (spread), energy (dense), steepness (steep) and rings, from the face's block
    // extremes.
    let each_texel = |blocks: &BlockExtremes, face: usize, f: &mut dyn FnMut(usize, [f64; 4])| {
        for y in band..n - band {
            for x in band..n - band {
                let k = y * n + x;
                let w = omega[k];
                let ring = rings.as_ref().map_or(0.0, |(t, _)| t[face * nn + k]);
                f(
                    k,
                    [w, w * blocks.hi[k], w * (blocks.hi[k] - blocks.lo[k]), ring],
                );
            }
        }
    };
    let face_texels = |face: usize| &level.texels[face * nn..(face + 1) * nn];
    // Per face, its four terms summed; the sums in face order.
    let mut totals = [[0.0f64; 4]; FACES];
    let face_blocks = || BlockExtremes::new(n);
    for_each_face(&mut totals, threads, face_blocks, |blocks, face, t| {
        blocks.of_face(face_texels(face));
        each_texel(blocks, face, &mut |_, terms| {
            for (s, v) in t[0].iter_mut().zip(terms) {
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
    let mut q = vec![0.0; FACES * nn];
    for_each_face(&mut q, threads, face_blocks, |blocks, face, out| {
        blocks.of_face(face_texels(face));
        each_texel(blocks, face, &mut |k, terms| {
            out[k] = (0..4)
                .filter(|&i| shares[i] > 0.0)
                .map(|i| shares[i] * terms[i] / sums[i])
                .sum();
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

/// Face size from which [`density`] shares a level's faces among the cores…
const PARALLEL_DENSITY_SIZE: usize = 64;
/// …and up to which: each thread holds a face's scratch (40 bytes a texel, 42 MB at 1024²,
/// 670 MB at 4096²), which larger faces would multiply by the cores.
const PARALLEL_DENSITY_MAX_SIZE: usize = 1024;

/// Largest and smallest energy (RGB sum) over each texel's 3×3 block within one face
/// (separably: rows, then columns), in scratch reused face after face.
struct BlockExtremes {
    n: usize,
    energy: Vec<f64>,
    row_hi: Vec<f64>,
    row_lo: Vec<f64>,
    hi: Vec<f64>,
    lo: Vec<f64>,
}

impl BlockExtremes {
    fn new(n: usize) -> Self {
        let v = vec![0.0; n * n];
        BlockExtremes {
            n,
            energy: v.clone(),
            row_hi: v.clone(),
            row_lo: v.clone(),
            hi: v.clone(),
            lo: v,
        }
    }

    fn of_face(&mut self, texels: &[[f32; 4]]) {
        let n = self.n;
        for (e, t) in self.energy.iter_mut().zip(texels) {
            *e = (t[0].abs() + t[1].abs() + t[2].abs()) as f64;
        }
        // Rows (neighbours 1 apart), then columns (n apart).
        extremes_pass(
            n,
            1,
            &self.energy,
            &self.energy,
            &mut self.row_hi,
            &mut self.row_lo,
        );
        extremes_pass(n, n, &self.row_hi, &self.row_lo, &mut self.hi, &mut self.lo);
    }
}

/// Along every line of one face (rows where `step` is 1, columns where it is n): each texel's
/// largest of `src_hi` and smallest of `src_lo` over itself and its two neighbours. Texels are
/// visited in memory order either way: walked down its columns (a cache line a load), the
/// column pass made drawing a 1024² level's sample 1.6× slower.
fn extremes_pass(
    n: usize,
    step: usize,
    src_hi: &[f64],
    src_lo: &[f64],
    hi: &mut [f64],
    lo: &mut [f64],
) {
    for y in 0..n {
        for x in 0..n {
            let i = y * n + x;
            // Position along the line, which decides whether the neighbours exist.
            let a = if step == 1 { x } else { y };
            let (mut h, mut l) = (src_hi[i], src_lo[i]);
            if a > 0 {
                h = h.max(src_hi[i - step]);
                l = l.min(src_lo[i - step]);
            }
            if a + 1 < n {
                h = h.max(src_hi[i + step]);
                l = l.min(src_lo[i + step]);
            }
            hi[i] = h;
            lo[i] = l;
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
        blocks.of_face(&texels);
        let energy = |x: usize, y: usize| {
            let t = texels[y * n + x];
            (t[0].abs() + t[1].abs() + t[2].abs()) as f64
        };
        for y in 0..n {
            for x in 0..n {
                let (mut hi, mut lo) = (f64::MIN, f64::MAX);
                for by in y.saturating_sub(1)..(y + 2).min(n) {
                    for bx in x.saturating_sub(1)..(x + 2).min(n) {
                        hi = hi.max(energy(bx, by));
                        lo = lo.min(energy(bx, by));
                    }
                }
                assert_eq!(
                    (blocks.hi[y * n + x], blocks.lo[y * n + x]),
                    (hi, lo),
                    "({x}, {y})"
                );
            }
        }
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
