//! The accuracy check's sampling density (`job::sample` draws from it): a baked level's texels
//! weighed by a mix of their solid angles, their energy and its steepness over each 3×3 block,
//! and the bands round the source's lights where those matter (`job::rings`), walked face by
//! face on the machine's cores for the draws of a systematic sample.

use crate::geometry::cube::FACES;
use crate::geometry::cubemap::{for_each_face, CubeLevel};

use super::rings::Rings;
use super::sample::level_l1;

/// Shares of the sampling density that follow the level's energy (its largest over each 3×3
/// block: a sun's neighbourhood is always sampled) and its steepness (the energy's range over
/// each 3×3 block: where a source that misplaces a sun errs most); the rest is spread by solid
/// angle alone.
const ENERGY_SHARE: f64 = 0.35;
/// Least share the rings take (`Rings::share`); below it the density leaves them out, and
/// spends nothing on them (up to 8 lights, each tested at every texel).
const MIN_RING_SHARE: f64 = 0.01;

/// The sampling density of a level's texels (sums to 1; 0 inside an excluded edge band), as
/// its terms' factors and each face's share: the shares' totals are summed face by face (one
/// pass streaming the face's rows through [`BlockExtremes`]' three rows of scratch), and each
/// texel's mix is made again as the draws walk the face ([`Density::draw`]). At 1024² level 0
/// is the check's largest host work: face-sized temporaries (five of them, read twice) had made
/// it 300 ms, and the whole level's mix stored then walked in one pass 190 ms. The faces are
/// shared among the cores (the device waits for the draws); the totals are summed face by face
/// in face order, so the density is the same on any number of cores. Where `rings` call for a
/// share (`Rings::share`), the rings take it from the other three in proportion.
pub(super) fn density<'a>(
    level: &'a CubeLevel,
    band: u32,
    omega: &'a [f64],
    rings: Option<&Rings>,
) -> Density<'a> {
    let n = level.face_size as usize;
    let nn = n * n;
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
    let mut density = Density {
        level,
        omega,
        band: band as usize,
        threads,
        ring_terms: None,
        scale: [0.0; 4],
        face_mass: [0.0; FACES],
    };
    let ring_share = rings.as_ref().map(|r| r.1);
    density.ring_terms = rings.map(|r| r.0);
    // Per face, its four terms summed; the sums in face order.
    let mut totals = [[0.0f64; 4]; FACES];
    let face_blocks = || BlockExtremes::new(n);
    for_each_face(&mut totals, threads, face_blocks, |blocks, face, t| {
        let total = &mut t[0];
        density.face(face).for_each(blocks, |_, terms| {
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
    let share_r = match ring_share {
        Some(share) if sums[3] > 0.0 => share,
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
    density.scale = [0, 1, 2, 3].map(|i| match shares[i] > 0.0 {
        true => shares[i] / sums[i],
        false => 0.0,
    });
    density.face_mass = totals.map(|t| density.mix(t));
    density
}

/// A level's sampling density ([`density`]): each texel's is its four terms mixed by `scale`.
pub(super) struct Density<'a> {
    level: &'a CubeLevel,
    omega: &'a [f64],
    band: usize,
    threads: usize,
    /// The rings' term of every texel, where they take a share.
    ring_terms: Option<Vec<f64>>,
    /// Each term's factor (its share over its total).
    scale: [f64; 4],
    /// Each face's share of the density: its terms' totals mixed.
    face_mass: [f64; FACES],
}

impl Density<'_> {
    /// Face `face`'s texels with what the density mixes.
    fn face(&self, face: usize) -> FaceTerms<'_> {
        let nn = self.omega.len();
        FaceTerms {
            texels: &self.level.texels[face * nn..(face + 1) * nn],
            rings: self
                .ring_terms
                .as_ref()
                .map(|t| &t[face * nn..(face + 1) * nn]),
            omega: self.omega,
            band: self.band,
        }
    }

    /// A texel's density from its terms.
    fn mix(&self, terms: [f64; 4]) -> f64 {
        (0..4).map(|i| self.scale[i] * terms[i]).sum()
    }

    /// The texel each of the ascending positions `us` in [0, 1) falls in, where the density's
    /// running sum over the texels in index order first passes it, with its density: the draws
    /// of a systematic sample. Each face is walked on its own core from its place in the
    /// running sum (the faces' shares before it), making its texels' mix as it goes; a
    /// position the face's rounding leaves past its last texel goes to its last texel drawn
    /// from.
    pub(super) fn draw(&self, us: &[f64]) -> Vec<(u32, f64)> {
        let nn = self.omega.len();
        // Where each face starts in the running sum, and the draws that fall in it.
        let mut starts = [0.0f64; FACES];
        let mut cumulative = 0.0;
        for (start, mass) in starts.iter_mut().zip(&self.face_mass) {
            *start = cumulative;
            cumulative += mass;
        }
        let first_draw = |face: usize| match face {
            0 => 0,
            FACES => us.len(),
            f => us.partition_point(|&u| u < starts[f]),
        };
        let mut faces: Vec<Vec<(u32, f64)>> = vec![Vec::new(); FACES];
        let n = self.level.face_size as usize;
        let face_blocks = || BlockExtremes::new(n);
        for_each_face(
            &mut faces,
            self.threads,
            face_blocks,
            |blocks, face, out| {
                let (first, end) = (first_draw(face), first_draw(face + 1));
                if first == end {
                    return;
                }
                let drawn = &mut out[0];
                drawn.reserve(end - first);
                let (mut next, mut running) = (first, starts[face]);
                let mut last = None;
                self.face(face).for_each(blocks, |k, terms| {
                    let q = self.mix(terms);
                    if next == end || q <= 0.0 {
                        return;
                    }
                    running += q;
                    let t = (face * nn + k) as u32;
                    last = Some((t, q));
                    while next < end && us[next] < running {
                        drawn.push((t, q));
                        next += 1;
                    }
                });
                if let Some(last) = last {
                    drawn.resize(end - first, last);
                }
                // A face holding draws has a share, so some texel of it has a density.
                debug_assert_eq!(drawn.len(), end - first, "face {face}");
            },
        );
        faces.concat()
    }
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
    /// The energies of the row whose extremes are being worked out.
    energy: Vec<f32>,
}

impl BlockExtremes {
    fn new(n: usize) -> Self {
        let v = vec![0.0f32; n];
        BlockExtremes {
            n,
            row_hi: [v.clone(), v.clone(), v.clone()],
            row_lo: [v.clone(), v.clone(), v.clone()],
            hi: v.clone(),
            lo: v.clone(),
            energy: v,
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
    /// its slot: the row's energies first, then their extremes in slices the compiler
    /// vectorises (one texel at a time, the neighbours carried along, level 0's pass at 1024²
    /// took half again as long).
    fn row_extremes(&mut self, texels: &[[f32; 4]], r: usize) {
        let n = self.n;
        let energy = &mut self.energy;
        for (e, t) in energy.iter_mut().zip(&texels[r * n..(r + 1) * n]) {
            *e = t[0].abs() + t[1].abs() + t[2].abs();
        }
        let (hi, lo) = (&mut self.row_hi[r % 3], &mut self.row_lo[r % 3]);
        // The missing neighbours past the face's edges are left out.
        if n == 1 {
            (hi[0], lo[0]) = (energy[0], energy[0]);
            return;
        }
        (hi[0], lo[0]) = (energy[0].max(energy[1]), energy[0].min(energy[1]));
        let (a, b) = (energy[n - 2], energy[n - 1]);
        (hi[n - 1], lo[n - 1]) = (a.max(b), a.min(b));
        let inner = hi[1..n - 1].iter_mut().zip(&mut lo[1..n - 1]);
        for ((h, l), e) in inner.zip(energy.windows(3)) {
            *h = e[0].max(e[1]).max(e[2]);
            *l = e[0].min(e[1]).min(e[2]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::sample::splitmix;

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

    /// The draws made face by face on several cores are those of the whole level's density
    /// stored and walked in one pass, texel by texel in index order (the way they were made
    /// before): the same texels, at the same densities, for faces with and without an edge
    /// band, small and large counts, a sun texel and a face of zeros.
    #[test]
    fn faces_walked_apart_draw_as_one_walk_of_the_stored_density() {
        for (n, band) in [(9u32, 0u32), (64, 2), (96, 0)] {
            let level = CubeLevel::from_fn(n, |f, x, y| {
                let v = ((f as u32 * 13 + x * 7 + y * 3) % 17) as f32 * 0.1;
                let sun = if f == 2 && x == n / 3 && y == n / 2 {
                    3e4
                } else {
                    0.0
                };
                let zero = if f == 4 { 0.0 } else { 1.0 };
                [zero * (v + sun), zero * 0.5 * v, zero * 0.2, 1.0]
            });
            let omega = crate::geometry::cube::face_solid_angles(n);
            let density = density(&level, band, &omega, None);
            let nn = (n * n) as usize;
            let mut q = vec![0.0; FACES * nn];
            let mut blocks = BlockExtremes::new(n as usize);
            for face in 0..FACES {
                density.face(face).for_each(&mut blocks, |k, terms| {
                    q[face * nn + k] = density.mix(terms);
                });
            }
            let total: f64 = q.iter().sum();
            assert!((total - 1.0).abs() < 1e-12, "{total}");
            for (count, seed) in [(7usize, 1u64), (48, 2), (600, 3), (4096, 4)] {
                let u0 = (splitmix(seed) >> 11) as f64 / (1u64 << 53) as f64 / count as f64;
                let mut u = u0;
                let us: Vec<f64> = (0..count)
                    .map(|_| {
                        let at = u;
                        u += 1.0 / count as f64;
                        at
                    })
                    .collect();
                let mut walked = Vec::new();
                let (mut cumulative, mut i) = (0.0, 0usize);
                for &u in &us {
                    while i + 1 < q.len() && cumulative + q[i] <= u {
                        cumulative += q[i];
                        i += 1;
                    }
                    walked.push((i as u32, q[i]));
                }
                assert_eq!(
                    density.draw(&us),
                    walked,
                    "{n}², band {band}, {count} draws"
                );
            }
        }
    }
}
