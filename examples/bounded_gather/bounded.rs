//! The exact gather bounded from a pyramid level, without walking all of the base: each block
//! of 2^k × 2^k base texels keeps its sums per channel (Σ ω·L and its first and second
//! moments about the block's centroid c, and the second moment of |ω·L|, ω the texel's
//! weight), and a block the cone holds whole adds its part of the gather to second order in
//! d, with the third-order remainder bounded. A block the cone's rim crosses is walked texel by
//! texel, as the exact gather walks it. So the value is the exact gather's to within a slack
//! that is proven, not estimated.
//!
//! The kernel is a function of μ = o·d alone (o the output direction): w(μ). Taylor's theorem
//! about μc = o·c for a texel direction d of the block, t = o·(d − c):
//! w(o·d) = w(μc) + w′(μc)·t + ½·w″(μc)·t² + w‴(ξ)·t³/6, ξ between μc and o·d. Every texel
//! direction of the block, and c (their ω-weighted mean), lie in the block's convex hull,
//! where o·x spans [μ⁻, μ⁺]: the cosines of the angles α ∓ β, α the angle from o to the
//! block's centre direction u and β the widest angle from u to a texel centre of the block
//! (reached at a corner texel: a cap narrower than a hemisphere is convex in the face plane's
//! gnomonic projection). So |t| ≤ max(μ⁺ − μc, μc − μ⁻) = r, and a texel's remainder is at
//! most max|w‴|·r·t²/6 over [μ⁻, μ⁺]: the block's, that times oᵀ·Σ|ω·L|(d − c)(d − c)ᵀ·o.
//! Where the kernel is a polynomial of degree two or less in μ (the disc, `cosine`, cosⁿ at
//! n ≤ 2) the slack is nil.
//!
//! The value is N/D (D the weight sum); with slacks a and b of N and D it lies within
//! (a + |N/D|·b)/(D − b) of the exact N/D. f64 throughout: the exact gather the check compares
//! with is f32, a few 1e-7 relative from this mathematics.

use glam::DVec3;

use cubefilter::geometry::cube::{self, TexelInfo, FACES};
use cubefilter::plan::{ggx_k, Kernel, LevelPlan};
use cubefilter::reference::gather::Falloff;
use cubefilter::reference::weight::texel_weight;
use cubefilter::CubeLevel;

/// A symmetric 3×3 matrix: xx, yy, zz, xy, xz, yz.
type Sym = [f64; 6];

/// d·dᵀ.
fn outer(d: DVec3) -> Sym {
    [
        d.x * d.x,
        d.y * d.y,
        d.z * d.z,
        d.x * d.y,
        d.x * d.z,
        d.y * d.z,
    ]
}

/// Σ of `v`·(d·dᵀ) added to `m`.
fn add_outer(m: &mut Sym, d: DVec3, v: f64) {
    for (m, e) in m.iter_mut().zip(outer(d)) {
        *m += v * e;
    }
}

/// oᵀ·m·o, `oo` = [ox², oy², oz², 2ox·oy, 2ox·oz, 2oy·oz].
fn quadratic(m: &Sym, oo: &Sym) -> f64 {
    m.iter().zip(oo).map(|(m, o)| m * o).sum()
}

/// One channel's sums over a block (or its weights'): Σ ω·L, Σ ω·L·(d − c),
/// Σ ω·L·(d − c)(d − c)ᵀ, and of |ω·L| the same three, c the block's centroid.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    zeroth: f64,
    first: DVec3,
    second: Sym,
    abs_zeroth: f64,
    abs_first: DVec3,
    magnitude: Sym,
}

/// `m` plus a·bᵀ + b·aᵀ.
fn add_symmetric(m: &mut Sym, a: DVec3, b: DVec3) {
    let e = [
        2.0 * a.x * b.x,
        2.0 * a.y * b.y,
        2.0 * a.z * b.z,
        a.x * b.y + b.x * a.y,
        a.x * b.z + b.x * a.z,
        a.y * b.z + b.y * a.z,
    ];
    for (m, e) in m.iter_mut().zip(e) {
        *m += e;
    }
}

impl Sums {
    /// Adds `v` at offset `d` (`dd` = d·dᵀ) to the signed sums.
    fn add_signed(&mut self, d: DVec3, dd: &Sym, v: f64) {
        self.zeroth += v;
        self.first += v * d;
        for (m, e) in self.second.iter_mut().zip(dd) {
            *m += v * e;
        }
    }

    /// Adds `other`, whose sums are about a centroid `delta` from this one's (d − c becomes
    /// (d − c′) + δ: the parallel-axis theorem).
    fn merge(&mut self, other: &Sums, delta: DVec3) {
        self.zeroth += other.zeroth;
        self.first += other.first + other.zeroth * delta;
        for (m, o) in self.second.iter_mut().zip(other.second) {
            *m += o;
        }
        add_symmetric(&mut self.second, other.first, delta);
        add_outer(&mut self.second, delta, other.zeroth);
        self.abs_zeroth += other.abs_zeroth;
        self.abs_first += other.abs_first + other.abs_zeroth * delta;
        for (m, o) in self.magnitude.iter_mut().zip(other.magnitude) {
            *m += o;
        }
        add_symmetric(&mut self.magnitude, other.abs_first, delta);
        add_outer(&mut self.magnitude, delta, other.abs_zeroth);
    }
}

/// One block's sums: its geometry, and the base texels' weighted values about its centroid.
#[derive(Clone, Copy, Debug, Default)]
struct Block {
    /// Unit direction of the block's centre.
    centre: DVec3,
    /// cos β and sin β, β the widest angle from `centre` to a texel centre of the block.
    cos_beta: f64,
    sin_beta: f64,
    /// The ω-weighted mean of its texels' directions (inside the unit ball).
    centroid: DVec3,
    /// The weights' sums (ω for L), then each channel's.
    sums: [Sums; 4],
}

/// A base's blocks of 2^k × 2^k texels (pyramid level k), for [`BoundedGather::gather`].
pub struct Blocks {
    /// log2 of the block's side in base texels.
    pub k: u32,
    /// Face size of the base.
    base_size: u32,
    /// The texels were weighed by their solid angles.
    solid_angle_weighting: bool,
    blocks: Vec<Block>,
}

impl Blocks {
    /// The blocks of pyramid level `k` of `base` (its face size divisible by 2^k; `table` its
    /// normalizer table), its texels weighed by their solid angles or by 1.
    pub fn new(base: &CubeLevel, table: &[TexelInfo], k: u32, solid_angle_weighting: bool) -> Self {
        let n = base.face_size;
        assert!(
            n.is_multiple_of(1 << k),
            "{n}² faces do not halve {k} times"
        );
        let blocks = blocks_of(table, n, k, |face, bx, by, centre| {
            let texels = block_texels(face, bx, by, 1 << k, n);
            make_block(base, table, texels, centre, solid_angle_weighting)
        });
        Blocks {
            k,
            base_size: n,
            solid_angle_weighting,
            blocks,
        }
    }

    /// The blocks of pyramid level k + 1, each the four of this level it covers (`table` the
    /// base's normalizer table): as [`Blocks::new`] would make them, to rounding, without
    /// reading the base again.
    pub fn coarser(&self, table: &[TexelInfo]) -> Self {
        let (n, k) = (self.base_size, self.k + 1);
        assert!(
            n.is_multiple_of(1 << k),
            "{n}² faces do not halve {k} times"
        );
        let fine = n >> self.k;
        let blocks = blocks_of(table, n, k, |face, bx, by, _| {
            let at = |x: u32, y: u32| {
                &self.blocks[(face * fine as usize + y as usize) * fine as usize + x as usize]
            };
            let children =
                [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(x, y)| at(2 * bx + x, 2 * by + y));
            let weight: f64 = children.iter().map(|c| c.sums[0].zeroth).sum();
            let centroid = children
                .iter()
                .map(|c| c.sums[0].zeroth * c.centroid)
                .sum::<DVec3>()
                / weight;
            let mut block = Block {
                centroid,
                ..Block::default()
            };
            for child in children {
                for (s, c) in block.sums.iter_mut().zip(&child.sums) {
                    s.merge(c, child.centroid - centroid);
                }
            }
            block
        });
        Blocks {
            k,
            base_size: n,
            solid_angle_weighting: self.solid_angle_weighting,
            blocks,
        }
    }
}

/// The blocks of pyramid level `k` of an n² base, each made by `make` (face, bx, by) and given
/// its geometry from `table`; on the host's threads.
fn blocks_of(
    table: &[TexelInfo],
    n: u32,
    k: u32,
    make: impl Fn(usize, u32, u32, DVec3) -> Block + Sync,
) -> Vec<Block> {
    let (m, side) = (n >> k, 1u32 << k);
    let mut blocks = vec![Block::default(); FACES * (m * m) as usize];
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let per = blocks.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        for (c, chunk) in blocks.chunks_mut(per).enumerate() {
            let make = &make;
            s.spawn(move || {
                for (i, block) in chunk.iter_mut().enumerate() {
                    let b = c * per + i;
                    let (face, rem) = (b / (m * m) as usize, (b % (m * m) as usize) as u32);
                    let (bx, by) = (rem % m, rem / m);
                    let corners = [(0, 0), (side - 1, 0), (0, side - 1), (side - 1, side - 1)].map(
                        |(x, y)| {
                            let (x, y) = (bx * side + x, by * side + y);
                            table[(face * n as usize + y as usize) * n as usize + x as usize]
                                .direction
                        },
                    );
                    let centre = cube::unit(corners.iter().sum::<DVec3>());
                    *block = make(face, bx, by, centre);
                    block.centre = centre;
                    block.cos_beta = corners
                        .iter()
                        .map(|d| d.dot(centre))
                        .fold(1.0f64, f64::min)
                        .clamp(-1.0, 1.0);
                    block.sin_beta = (1.0 - block.cos_beta * block.cos_beta).max(0.0).sqrt();
                }
            });
        }
    });
    blocks
}

/// The base indices of block (bx, by) of `face`, `side` texels square, on an n² base.
fn block_texels(face: usize, bx: u32, by: u32, side: u32, n: u32) -> impl Iterator<Item = usize> {
    (by * side..(by + 1) * side).flat_map(move |y| {
        let row = (face * n as usize + y as usize) * n as usize;
        (bx * side..(bx + 1) * side).map(move |x| row + x as usize)
    })
}

/// A block's centroid and sums over `texels` of `base` (its geometry is `blocks_of`'s,
/// `centre` its centre direction): taken in one pass about `centre` and moved to the centroid
/// (the parallel-axis theorem). Those of |ω·L| are the signed sums less twice those of the
/// negative values (|x| = x − 2·min(x, 0)), which a sanitized input has none of.
fn make_block(
    base: &CubeLevel,
    table: &[TexelInfo],
    texels: impl Iterator<Item = usize>,
    centre: DVec3,
    solid_angle_weighting: bool,
) -> Block {
    let (mut raw, mut negative) = ([Sums::default(); 4], [Sums::default(); 4]);
    for i in texels {
        let t = &table[i];
        let w = texel_weight(t, solid_angle_weighting);
        let d = t.direction - centre;
        let dd = outer(d);
        let v = base.texels[i];
        let values = [w, w * v[0] as f64, w * v[1] as f64, w * v[2] as f64];
        for ((s, n), x) in raw.iter_mut().zip(&mut negative).zip(values) {
            s.add_signed(d, &dd, x);
            if x < 0.0 {
                n.add_signed(d, &dd, x);
            }
        }
    }
    let centroid = centre + raw[0].first / raw[0].zeroth;
    let mut block = Block {
        centroid,
        ..Block::default()
    };
    for ((s, r), n) in block.sums.iter_mut().zip(&mut raw).zip(&negative) {
        r.abs_zeroth = r.zeroth - 2.0 * n.zeroth;
        r.abs_first = r.first - 2.0 * n.first;
        r.magnitude = std::array::from_fn(|j| r.second[j] - 2.0 * n.second[j]);
        s.merge(r, centre - centroid);
    }
    block
}

/// The kernel as a function of μ = cos θ, where it is twice differentiable.
#[derive(Clone, Copy, Debug)]
enum Lobe {
    /// w = 1.
    Flat,
    /// w = max(0, μ).
    Linear,
    /// w = μⁿ (μ > 0).
    Power(f64),
    /// w = max(0, μ)/(1 + 2k(1 − μ))².
    Ggx(f64),
}

impl Lobe {
    fn of(kernel: Kernel, cosine_power: f64) -> Option<Lobe> {
        match kernel {
            Kernel::Disc => Some(Lobe::Flat),
            Kernel::Cosine => Some(Lobe::Linear),
            Kernel::CosinePower => Some(Lobe::Power(cosine_power)),
            Kernel::Ggx => Some(Lobe::Ggx(ggx_k(cosine_power))),
            // Functions of θ, not smooth in μ at the axis.
            Kernel::Cone | Kernel::Gaussian => None,
        }
    }

    /// w, w′ and w″ at μ = `at`, and the most |w‴| reaches on [lo, hi] (`at` within it);
    /// `None` where w is not thrice differentiable on it.
    fn expand(self, at: f64, lo: f64, hi: f64) -> Option<[f64; 4]> {
        match self {
            Lobe::Flat => Some([1.0, 0.0, 0.0, 0.0]),
            Lobe::Linear if lo >= 0.0 => Some([at, 1.0, 0.0, 0.0]),
            Lobe::Linear if hi <= 0.0 => Some([0.0; 4]),
            Lobe::Linear => None,
            Lobe::Power(n) if lo > 0.0 => {
                let w = (n * at.ln()).exp();
                let third =
                    (n * (n - 1.0) * (n - 2.0)).abs() * lo.powf(n - 3.0).max(hi.powf(n - 3.0));
                Some([w, n * w / at, n * (n - 1.0) * w / (at * at), third])
            }
            Lobe::Power(_) => None,
            Lobe::Ggx(k) if lo >= 0.0 => {
                // w = μ/q², q = 1 + 2k(1 − μ): w′ = 1/q² + 4kμ/q³, w″ = 8k/q³ + 24k²μ/q⁴,
                // w‴ = 72k²/q⁴ + 192k³μ/q⁵, positive and rising in μ for k ≥ 0.
                let q = 1.0 + 2.0 * k * (1.0 - at);
                let (q2, q3) = (q * q, q * q * q);
                let w = at / q2;
                let slope = 1.0 / q2 + 4.0 * k * at / q3;
                let curvature = 8.0 * k / q3 + 24.0 * k * k * at / (q3 * q);
                let qh = 1.0 + 2.0 * k * (1.0 - hi);
                let third = 72.0 * k * k / qh.powi(4) + 192.0 * k * k * k * hi / qh.powi(5);
                Some([w, slope, curvature, third.abs()])
            }
            Lobe::Ggx(_) => None,
        }
    }
}

/// The exact gather of one level (from the base, `LevelPlan::source` `Base`) bounded from a
/// base's [`Blocks`].
pub struct BoundedGather<'a> {
    base: &'a CubeLevel,
    table: &'a [TexelInfo],
    blocks: &'a Blocks,
    falloff: Falloff,
    lobe: Lobe,
    /// cos θmax: the inside test's μ.
    mu_cut: f64,
}

/// A bounded value: RGB, and per channel how far from it the exact gather may lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounded {
    /// The value.
    pub value: [f64; 3],
    /// Per channel, the most |value − exact| may be.
    pub slack: [f64; 3],
}

/// How much wider than rounding a block must clear the cone's rim to be taken whole (or left
/// out): the inside test runs on squared chords, in f32 on the device.
const RIM_MARGIN: f64 = 1e-7;

impl<'a> BoundedGather<'a> {
    /// The gather of `lp` (the level's exact gather) over `base` (`table` its normalizer
    /// table) bounded from `blocks`; `None` where the kernel is not smooth in cos θ (cone,
    /// Gaussian) or the blocks were weighed otherwise than the level weighs.
    pub fn new(
        base: &'a CubeLevel,
        table: &'a [TexelInfo],
        blocks: &'a Blocks,
        lp: &LevelPlan,
    ) -> Option<Self> {
        let same = blocks.base_size == base.face_size
            && blocks.solid_angle_weighting == lp.solid_angle_weighting;
        let lobe = Lobe::of(lp.kernel, lp.cosine_power)?;
        same.then(|| BoundedGather {
            base,
            table,
            blocks,
            falloff: Falloff::new(lp),
            lobe,
            mu_cut: 1.0 - 0.5 * lp.chord2_max(),
        })
    }

    /// The gather for unit direction `axis`, bounded.
    pub fn gather(&self, axis: DVec3) -> Bounded {
        // Index 0 the weights, 1..4 the channels.
        let mut sums = [0.0f64; 4];
        let mut slacks = [0.0f64; 4];
        let side = 1u32 << self.blocks.k;
        let m = self.blocks.base_size >> self.blocks.k;
        let o = axis;
        let oo = [
            o.x * o.x,
            o.y * o.y,
            o.z * o.z,
            2.0 * o.x * o.y,
            2.0 * o.x * o.z,
            2.0 * o.y * o.z,
        ];
        for (b, block) in self.blocks.blocks.iter().enumerate() {
            let cos_a = axis.dot(block.centre).clamp(-1.0, 1.0);
            let (cb, sb) = (block.cos_beta, block.sin_beta);
            // cos(α − β), or 1 where the block holds the axis.
            if cos_a < cb && cos_a * cb + sb < self.mu_cut - RIM_MARGIN {
                // Even with sin α = 1 the block lies outside: no square root needed.
                continue;
            }
            let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
            let hi = if cos_a >= cb {
                1.0
            } else {
                cos_a * cb + sin_a * sb
            };
            if hi < self.mu_cut - RIM_MARGIN {
                continue;
            }
            let lo = if cos_a <= -cb {
                -1.0
            } else {
                cos_a * cb - sin_a * sb
            };
            let at = axis.dot(block.centroid);
            let expanded = (lo >= self.mu_cut + RIM_MARGIN)
                .then(|| self.lobe.expand(at, lo, hi))
                .flatten();
            let Some([w, w1, w2, w3]) = expanded else {
                // The rim crosses it: its texels as the exact gather takes them.
                let (face, rem) = (b / (m * m) as usize, (b % (m * m) as usize) as u32);
                let texels = block_texels(face, rem % m, rem / m, side, self.blocks.base_size);
                self.walk(texels, axis, &mut sums);
                continue;
            };
            // |o·(d − c)| over the block, times the third derivative's most, over 6.
            let reach = (hi - at).max(at - lo);
            let remainder = w3 * reach / 6.0;
            for (c, s) in block.sums.iter().enumerate() {
                sums[c] +=
                    w * s.zeroth + w1 * o.dot(s.first) + 0.5 * w2 * quadratic(&s.second, &oo);
                slacks[c] += remainder * quadratic(&s.magnitude, &oo);
            }
        }
        let den = sums[0];
        let value: [f64; 3] = std::array::from_fn(|c| sums[c + 1] / den);
        let room = den - slacks[0];
        let slack = std::array::from_fn(|c| {
            if room > 0.0 {
                (slacks[c + 1] + value[c].abs() * slacks[0]) / room
            } else {
                f64::INFINITY
            }
        });
        Bounded { value, slack }
    }

    /// Adds `texels`' taps to the sums as the exact gather takes them.
    fn walk(&self, texels: impl Iterator<Item = usize>, axis: DVec3, sums: &mut [f64; 4]) {
        for i in texels {
            let t = &self.table[i];
            let c2 = cube::chord2(t.direction, axis);
            if c2 <= self.falloff.chord2_max {
                let w =
                    self.falloff.weight(c2) * texel_weight(t, self.blocks.solid_angle_weighting);
                let v = self.base.texels[i];
                sums[0] += w;
                for c in 0..3 {
                    sums[c + 1] += w * v[c] as f64;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubefilter::geometry::region;
    use cubefilter::plan::{Plan, Settings};
    use cubefilter::reference::gather::{gather, Walk};

    /// A 32² base of smooth colour with a few bright texels and a negative one.
    fn lit_base() -> CubeLevel {
        CubeLevel::from_fn(32, |f, x, y| {
            let s = 1.0 + 0.5 * ((x as f32 * 0.3 + f as f32).sin() * (y as f32 * 0.2).cos());
            let mut v = [s, 0.6 * s, 0.3 + 0.1 * f as f32, 1.0];
            if (f, x, y) == (2, 9, 20) {
                v = [3e4, 2.9e4, 2.6e4, 1.0];
            }
            if (f, x, y) == (4, 3, 3) {
                v[1] = -0.5;
            }
            v
        })
    }

    /// Blocks merged from the finer level's hold the sums of blocks made from the base.
    #[test]
    fn coarser_blocks_are_the_base_s_blocks() {
        let base = lit_base();
        let table = cube::texel_table(32);
        let merged = Blocks::new(&base, &table, 1, true)
            .coarser(&table)
            .coarser(&table);
        let made = Blocks::new(&base, &table, 3, true);
        assert_eq!(merged.k, 3);
        assert_eq!(merged.blocks.len(), made.blocks.len());
        for (a, b) in merged.blocks.iter().zip(&made.blocks) {
            assert!((a.centre - b.centre).length() < 1e-15 && a.cos_beta == b.cos_beta);
            assert!((a.centroid - b.centroid).length() < 1e-13);
            for (x, y) in a.sums.iter().zip(&b.sums) {
                let scale = y.abs_zeroth.max(1e-300);
                let close = |p: f64, q: f64| (p - q).abs() <= 1e-11 * scale;
                assert!(close(x.zeroth, y.zeroth) && close(x.abs_zeroth, y.abs_zeroth));
                assert!((x.first - y.first).length() <= 1e-11 * scale);
                assert!((x.abs_first - y.abs_first).length() <= 1e-11 * scale);
                let spread = y.magnitude.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
                for i in 0..6 {
                    assert!((x.second[i] - y.second[i]).abs() <= 1e-9 * spread);
                    assert!((x.magnitude[i] - y.magnitude[i]).abs() <= 1e-9 * spread);
                }
            }
        }
    }

    /// Every level of the cmft and GGX schedules, bounded from the blocks of 16², 8² and 4² (the
    /// coarser two merged from the finer blocks), lies within its slack of the exact gather
    /// (the f64 reference) at directions all over the sphere, and some texels are bounded to
    /// within 1e-3 by blocks taken whole (the bound is not vacuous).
    #[test]
    fn the_exact_gather_lies_within_the_slack() {
        let base = lit_base();
        let table = cube::texel_table(32);
        for settings in [Settings::cmft(), Settings::ggx()] {
            let plan = Plan::new(32, &settings).unwrap();
            let mut blocks = Blocks::new(&base, &table, 1, true);
            let mut tight = 0;

            for k in 1..=3 {
                if k > 1 {
                    // The finer blocks merged, as the check makes them.
                    blocks = blocks.coarser(&table);
                }
                for m in 1..plan.levels.len() as u32 {
                    let lp = plan.exact_level(m);
                    if lp.copy_source {
                        continue;
                    }
                    let bounded = BoundedGather::new(&base, &table, &blocks, &lp).unwrap();
                    let cone = region::region_cone(lp.half_angle_rad, 32);
                    let falloff = Falloff::new(&lp);
                    for t in (0..6 * lp.face_size * lp.face_size).step_by(5) {
                        let n = lp.face_size;
                        let (face, rem) = ((t / (n * n)) as usize, t % (n * n));
                        let axis = cube::output_direction(face, rem % n, rem / n, n, 0);
                        let (exact, _) = gather(
                            &base,
                            &table,
                            &falloff,
                            &cone,
                            true,
                            None,
                            axis,
                            Walk::Regions,
                        );
                        let b = bounded.gather(axis);
                        let relative = b.slack[0] / exact[0].abs();
                        tight += usize::from(relative > 0.0 && relative < 1e-3);
                        let channels = b.value.iter().zip(&b.slack).zip(&exact);
                        for (c, ((&v, &s), &e)) in channels.enumerate() {
                            assert!(
                                (v - e).abs() <= s + 1e-9 * e.abs(),
                                "level {m} k {k} texel {t} channel {c}: {v} vs {e} slack {s}"
                            );
                        }
                    }
                }
            }
            assert!(tight > 0, "no texel was bounded closely");
        }
    }
}
