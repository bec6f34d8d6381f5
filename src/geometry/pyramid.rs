//! The source pyramid on the host, in f64: a level's solid-angle-weighted halving and its
//! energy moments. Mirrors shaders/reduce.wgsl. The CPU executor's reduce passes
//! (`reference::reduce`), and what the accuracy check's references by moments gather from on
//! either executor ([`base_moments`], [`HostPyramid`]).

use std::collections::BTreeMap;

use glam::DVec3;

use super::cube::{self, FACES};
use super::cubemap::CubeLevel;

/// Each parent texel of `child` (even face size) becomes the solid-angle-weighted mean of its
/// 2×2 children. A parent's footprint is the union of its children's, so the map's energy
/// (Σ Ω·value) is unchanged.
pub fn reduce(child: &CubeLevel) -> CubeLevel {
    let m = child.face_size;
    debug_assert!(m.is_multiple_of(2), "only even faces halve exactly");
    let n = m / 2;
    let omega = cube::face_solid_angles(m);
    CubeLevel::from_fn_par(n, |face, x, y| {
        let mut sum = [0.0f64; 3];
        let mut weight = 0.0;
        for k in 0..4u32 {
            let (cx, cy) = (2 * x + k % 2, 2 * y + k / 2);
            let w = omega[(cy * m + cx) as usize];
            let v = child.get(face, cx, cy);
            for c in 0..3 {
                sum[c] += w * v[c] as f64;
            }
            weight += w;
        }
        [
            (sum[0] / weight) as f32,
            (sum[1] / weight) as f32,
            (sum[2] / weight) as f32,
            1.0,
        ]
    })
}

/// The pyramid of `base` down to level `depth` (index p holds base >> p; index 0 is a copy).
pub fn pyramid(base: &CubeLevel, depth: u32) -> Vec<CubeLevel> {
    let mut levels = vec![base.clone()];
    for _ in 0..depth {
        let next = reduce(levels.last().expect("starts with the base"));
        levels.push(next);
    }
    levels
}

/// Luminance of a texel for the energy moments: the mean of its three channels, at least
/// `MOMENT_FLOOR` so that a black texel keeps a direction. Mirrors moments_base in reduce.wgsl.
pub fn moment_luminance(v: [f32; 4]) -> f64 {
    ((v[0] as f64 + v[1] as f64 + v[2] as f64) / 3.0).max(MOMENT_FLOOR)
}

/// Least luminance of a texel in its moments.
pub const MOMENT_FLOOR: f64 = 1e-30;

/// Energy moments of `level`'s texels, each a point at its centre: xyz = L·Ω·d, w = L·Ω.
pub fn level_moments(level: &CubeLevel, table: &[cube::TexelInfo]) -> Vec<[f64; 4]> {
    level
        .texels
        .iter()
        .zip(table)
        .map(|(v, t)| {
            let e = moment_luminance(*v) * t.solid_angle;
            [
                e * t.direction[0],
                e * t.direction[1],
                e * t.direction[2],
                e,
            ]
        })
        .collect()
}

/// The energy moments of the next pyramid level: each parent texel's Σ L·Ω·d and Σ L·Ω over
/// its 2×2 children (`child` of face size `m`, even). Mirrors `moments_reduce` in
/// shaders/reduce.wgsl.
pub fn reduce_moments(child: &[[f64; 4]], m: u32) -> Vec<[f64; 4]> {
    let n = m / 2;
    // Each parent summed apart and then stored: its memory's first touch is a write (see
    // `base_moments`).
    let mut parent = Vec::with_capacity(FACES * (n * n) as usize);
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                let mut out = [0.0f64; 4];
                for k in 0..4u32 {
                    let (cx, cy) = (2 * x + k % 2, 2 * y + k / 2);
                    let c = child[(face * m as usize + cy as usize) * m as usize + cx as usize];
                    for i in 0..4 {
                        out[i] += c[i];
                    }
                }
                parent.push(out);
            }
        }
    }
    parent
}

/// The energy moments of pyramid level `k` of `base` (face size divisible by 2^k) straight from
/// the base's texels: what [`level_moments`] then `k` times [`reduce_moments`] make (a parent's
/// footprint is the union of its children's, so its sums are those over its 2^k × 2^k block),
/// to rounding, without the base-size moments between (at 1024², 200 MB). One pass over the
/// base, row by row (each parent's children added row by row, left to right: the order, and so
/// the bits, of a walk parent by parent), on the machine's cores. Walked parent by parent, each
/// reading its block's short runs of rows and making the level's texels too, levels 2 and 4 of
/// a 1024² base took 100–128 ms and 80 ms on lavapipe's 2-core machine; row by row, moments
/// alone, 79–85 ms and 32–39 ms (three runs each, a later hour). What the check's references by
/// moments, and the bakes' sources by moments where the executor makes them on the host, read.
pub fn base_moments(base: &CubeLevel, k: u32) -> Vec<[f64; 4]> {
    let m = base.face_size;
    debug_assert!(
        m.is_multiple_of(1 << k),
        "only faces divisible by 2^k halve k times"
    );
    let (n, block) = ((m >> k) as usize, 1usize << k);
    let omega = cube::face_solid_angles(m);
    let rows = FACES * n;
    let mut moments = vec![[0.0f64; 4]; rows * n];
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let per = rows.div_ceil(threads).max(1) * n;
    std::thread::scope(|s| {
        for (c, sums) in moments.chunks_mut(per).enumerate() {
            let omega = &omega;
            s.spawn(move || {
                // A parent row's sums are made in a row of the thread's own and then stored:
                // added to in place, the fresh (zero-page) memory of `moments` took a
                // copy-on-write fault per page, each flushing the other cores' TLBs (2 % of a
                // 512² bake's samples on a 2-core VM).
                let mut row_sums = vec![[0.0f64; 4]; n];
                for (r, out) in sums.chunks_mut(n).enumerate() {
                    let row = c * per / n + r;
                    let (face, py) = (row / n, row % n);
                    row_sums.fill([0.0; 4]);
                    for y in (py * block..(py + 1) * block).map(|y| y as u32) {
                        let texels = &base.texels[(face * m as usize + y as usize) * m as usize..];
                        for (x, v) in (0..m).zip(texels) {
                            let w = omega[(y * m + x) as usize];
                            let e = moment_luminance(*v) * w;
                            let d = cube::texel_direction(face, x, y, m);
                            let sums = &mut row_sums[x as usize >> k];
                            sums[0] += e * d.x;
                            sums[1] += e * d.y;
                            sums[2] += e * d.z;
                            sums[3] += e;
                        }
                    }
                    out.copy_from_slice(&row_sums);
                }
            });
        }
    });
    moments
}

/// One base's pyramid levels and their energy moments made on the host, each once, for every
/// bake and probe of a job to share (`Executor::bake_sharing`, `Executor::probe_sharing`: the
/// first bake, its refinements and the accuracy check's references by moments). It holds no
/// reference to the base: every call passes it, and it must be the same base each time.
#[derive(Debug, Default)]
pub struct HostPyramid {
    /// Pyramid levels 1, 2, … made so far, by level.
    levels: BTreeMap<u32, CubeLevel>,
    /// Their energy moments (Σ L·Ω·d, Σ L·Ω per texel) made so far, by level.
    moments: BTreeMap<u32, Vec<[f64; 4]>>,
    /// The finest level whose moments the job will ask for ([`plan_moments`](Self::plan_moments)).
    planned: Option<u32>,
    /// The normalizer / solid-angle tables of the levels asked for with theirs, by level.
    tables: BTreeMap<u32, Vec<cube::TexelInfo>>,
}

impl HostPyramid {
    /// Pyramid level `k` of `base` (level 0 is the base): halved from the finest level made so
    /// far below it, the levels between kept.
    pub fn level<'a>(&'a mut self, base: &'a CubeLevel, k: u32) -> &'a CubeLevel {
        if k == 0 {
            return base;
        }
        if self.levels.contains_key(&k) {
            return &self.levels[&k];
        }
        let made = self.levels.range(..k).next_back().map_or(0, |(&j, _)| j);
        for j in made..k {
            let finer = if j == 0 { base } else { &self.levels[&j] };
            let next = reduce(finer);
            self.levels.insert(j + 1, next);
        }
        &self.levels[&k]
    }

    /// Says that the job will ask for the moments of level `k` (and perhaps of coarser
    /// levels, before it): the first moments made from the base are then level `k`'s (or
    /// those asked for, where finer), and coarser ones are summed from them. A checked bake
    /// by moments made its sources' moments from the base, then its check's references made
    /// a finer level's from the base again: at 1024², 110 ms of the check for level 2.
    pub fn plan_moments(&mut self, k: u32) {
        self.planned = Some(self.planned.map_or(k, |j| j.min(k)));
    }

    /// The energy moments of pyramid level `k` of `base`: summed from the finest level's made
    /// so far below it, else in one pass over the base on the machine's cores
    /// ([`base_moments`]), without the moments between; where a finer level is planned
    /// ([`plan_moments`](Self::plan_moments)) that pass makes its moments, kept, and `k`'s
    /// are summed from them.
    pub fn moments(&mut self, base: &CubeLevel, k: u32) -> &[[f64; 4]] {
        if !self.moments.contains_key(&k) {
            if self.moments.range(..k).next_back().is_none() {
                let first = self.planned.map_or(k, |j| j.min(k));
                self.moments.insert(first, base_moments(base, first));
            }
            if !self.moments.contains_key(&k) {
                let (&finer, moments) = self.moments.range(..k).next_back().expect("made above");
                let made = (finer..k).fold(moments.clone(), |m, j| {
                    reduce_moments(&m, base.face_size >> j)
                });
                self.moments.insert(k, made);
            }
        }
        &self.moments[&k]
    }

    /// The levels whose moments are made (for tests, and for callers that check what was
    /// shared).
    pub fn levels_with_moments(&self) -> Vec<u32> {
        self.moments.keys().copied().collect()
    }

    /// Pyramid level `k` of `base` ([`level`](Self::level)) and the normalizer / solid-angle
    /// table of its size (`cube::texel_table`), made once for all the levels that gather
    /// from it (on lavapipe, a bake's small levels made on the host).
    pub fn level_and_table<'a>(
        &'a mut self,
        base: &'a CubeLevel,
        k: u32,
    ) -> (&'a CubeLevel, &'a [cube::TexelInfo]) {
        let n = self.level(base, k).face_size;
        self.tables.entry(k).or_insert_with(|| cube::texel_table(n));
        let level = if k == 0 { base } else { &self.levels[&k] };
        (level, &self.tables[&k])
    }

    /// Pyramid level `k` of `base` and its energy moments ([`level`](Self::level),
    /// [`moments`](Self::moments)).
    pub fn level_and_moments<'a>(
        &'a mut self,
        base: &'a CubeLevel,
        k: u32,
    ) -> (&'a CubeLevel, &'a [[f64; 4]]) {
        self.moments(base, k);
        self.level(base, k);
        let level = if k == 0 { base } else { &self.levels[&k] };
        (level, &self.moments[&k])
    }
}

/// What a moments gather reads of a level's moments, texel by texel ([`moments_final`]), in
/// f32 as the moments pass leaves it: what both executors' host-made moment taps upload.
pub fn moment_taps(moments: &[[f64; 4]]) -> Vec<[f32; 4]> {
    moments
        .iter()
        .map(|&m| moments_final(m).map(|v| v as f32))
        .collect()
}

/// What a moments gather reads of one texel's moments `m` (Σ L·Ω·d, Σ L·Ω): the energy
/// centroid and v = 1 − |Σ L·Ω·d|/Σ L·Ω, the energy's per-axis angular variance about it.
/// Mirrors `moments_final` in shaders/reduce.wgsl.
pub fn moments_final(m: [f64; 4]) -> [f64; 4] {
    let len = DVec3::new(m[0], m[1], m[2]).length();
    let v = (1.0 - len / m[3]).max(0.0);
    [m[0] / len, m[1] / len, m[2] / len, v]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 16² base of scattered values (varied by `seed`) with one bright texel `sun` on
    /// every face.
    fn lit_base(seed: u32, sun: (u32, u32), bright: f32) -> CubeLevel {
        CubeLevel::from_fn(16, |f, x, y| {
            let v = ((f as u32 * seed + x * 7 + y * 3) % 13) as f32;
            [v, 0.25 * v, if (x, y) == sun { bright } else { 0.2 }, 1.0]
        })
    }

    /// A host pyramid's levels are the base reduced k times, to the bit, whatever was asked
    /// first; its moments those straight from the base or summed from a finer level's, to
    /// rounding; and nothing is made twice.
    #[test]
    fn a_host_pyramid_makes_each_level_once_as_the_reductions_do() {
        let base = lit_base(5, (9, 2), 3e4);
        let mut host = HostPyramid::default();
        // Moments first: they make no level.
        let direct = host.moments(&base, 2).to_vec();
        let summed = host.moments(&base, 3).to_vec();
        assert_eq!(host.levels_with_moments(), vec![2, 3]);
        let mut reduced = base.clone();
        for k in 1..=3u32 {
            reduced = reduce(&reduced);
            assert_eq!(host.level(&base, k).texels, reduced.texels, "level {k}");
        }
        let straight = base_moments(&base, 3);
        for (a, b) in summed.iter().zip(&straight) {
            for i in 0..4 {
                assert!((a[i] - b[i]).abs() <= 1e-12 * b[3].abs(), "{a:?} {b:?}");
            }
        }
        assert_eq!(direct, base_moments(&base, 2));
        let (level, moments) = host.level_and_moments(&base, 2);
        assert_eq!(level.face_size, 4);
        assert_eq!(moments, &direct[..]);
        assert!(std::ptr::eq(host.level(&base, 0), &base));
    }

    /// Pyramid level k's moments straight from the base are the base's moments summed 2×2 k
    /// times, to rounding.
    #[test]
    fn moments_straight_from_the_base_are_the_reduced_ones() {
        let base = lit_base(7, (3, 9), 1e4);
        let mut chained = level_moments(&base, &cube::texel_table(16));
        for k in 1..=3u32 {
            chained = reduce_moments(&chained, 16 >> (k - 1));
            let direct = base_moments(&base, k);
            assert_eq!(direct.len(), FACES * (16usize >> k).pow(2));
            for (a, b) in direct.iter().zip(&chained) {
                for i in 0..4 {
                    assert!(
                        (a[i] - b[i]).abs() <= 1e-12 * b[3].abs(),
                        "level {k}: {a:?} {b:?}"
                    );
                }
            }
        }
    }

    /// With a finer level planned, the first moments asked for are summed from the planned
    /// level's, which are made from the base once and kept; later ones are summed from the
    /// finest made.
    #[test]
    fn planned_moments_are_made_first_and_summed_from() {
        let base = lit_base(3, (11, 4), 2e4);
        let mut host = HostPyramid::default();
        host.plan_moments(2);
        host.plan_moments(1);
        let m3 = host.moments(&base, 3).to_vec();
        assert_eq!(host.levels_with_moments(), vec![1, 3]);
        let m2 = host.moments(&base, 2).to_vec();
        assert_eq!(host.levels_with_moments(), vec![1, 2, 3]);
        let m1 = base_moments(&base, 1);
        assert_eq!(host.moments(&base, 1), &m1[..]);
        assert_eq!(m2, reduce_moments(&m1, 8));
        assert_eq!(m3, reduce_moments(&m2, 4));
        // Unplanned, level 3's come straight from the base (the same to rounding only).
        let straight = HostPyramid::default().moments(&base, 3).to_vec();
        assert_eq!(straight, base_moments(&base, 3));
    }
}
