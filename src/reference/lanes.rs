//! The host levels' gather (`host_level`) in f32, eight source texels at a time: the same
//! regions, inside test and fall-off as [`gather`](super::gather::gather) (which stays the f64
//! oracle it is tested against), for cosine-power lobes by box averages or by moments. On
//! lavapipe a small level is made on the host where that spares a pipeline; in f64, with a
//! logarithm and an exponential per tap, it cost about 25 ns a tap, which kept the host to the
//! smallest levels.
//!
//! Per source texel the walk keeps what a tap needs in arrays of its own, in f32 (where its
//! centre is, for the inside test; where it is weighed; its amplitude and exponent; its value),
//! so that a row's taps are eight-wide arithmetic without gathers, and the weight
//! Ω·s·cos^{s·n}θ (s a moments tap's widening, 1 for a box) is exp(s·n·ln cos θ) by
//! polynomials instead of library calls. A row's taps are summed in f32 per lane, the rows in
//! f64. On x86-64 the walk is compiled twice, and runs in AVX2's eight-wide registers where the
//! CPU has them (else in SSE2's four-wide ones).

use std::ops::Range;

use glam::DVec3;

use crate::geometry::cube::TexelInfo;
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::region::{self, RegionCone};
use crate::plan::{moments_widening, Kernel, LevelPlan};
use crate::report::TapCounts;

use super::gather::{filtered_value, moment_tap, region_rows, Walk};
use super::weight::texel_weight;

/// Source texels a step of a row's walk takes.
const LANES: usize = 8;

/// Whether [`filter_level`] makes `lp`: cosine-power lobes (the others take the f64 gather).
pub fn applies(lp: &LevelPlan) -> bool {
    lp.kernel == Kernel::CosinePower
}

/// What a tap of one source texel needs, per texel, padded by [`LANES`] so that a row's last
/// step may read past its end (those lanes are masked).
struct Taps {
    /// Unit direction of the texel's centre (the inside test).
    centre: [Vec<f32>; 3],
    /// Where it is weighed: its centre, or a moments tap's energy centroid.
    at: [Vec<f32>; 3],
    /// Ω·s: its solid angle (1 without solid-angle weighting) times the lobe's widening s.
    amplitude: Vec<f32>,
    /// s·n, the exponent of cos θ.
    power: Vec<f32>,
    /// Its RGB.
    value: [Vec<f32>; 3],
}

impl Taps {
    fn new(
        src: &CubeLevel,
        table: &[TexelInfo],
        moments: Option<&[[f64; 4]]>,
        lp: &LevelPlan,
    ) -> Self {
        let len = src.texels.len() + LANES;
        let f32s = || vec![0.0f32; len];
        let mut taps = Taps {
            centre: [f32s(), f32s(), f32s()],
            at: [f32s(), f32s(), f32s()],
            amplitude: f32s(),
            power: f32s(),
            value: [f32s(), f32s(), f32s()],
        };
        let widening = moments_widening(lp.kernel, lp.cosine_power);
        for (i, (t, v)) in table.iter().zip(&src.texels).enumerate() {
            let (at, scale) = match moments {
                Some(m) => moment_tap(m[i], widening),
                None => (t.direction, 1.0),
            };
            let omega = texel_weight(t, lp.solid_angle_weighting);
            for c in 0..3 {
                taps.centre[c][i] = t.direction[c] as f32;
                taps.at[c][i] = at[c] as f32;
                taps.value[c][i] = v[c];
            }
            taps.amplitude[i] = (omega * scale) as f32;
            taps.power[i] = (lp.cosine_power * scale) as f32;
        }
        taps
    }
}

/// One level's gather (cosine power, [`applies`]) over every output texel, on all cores, as
/// [`filter_level_with`](super::filter_level_with) makes it, with `moments`, `src`'s energy
/// moments, for a moments level.
pub fn filter_level(
    src: &CubeLevel,
    table: &[TexelInfo],
    moments: Option<&[[f64; 4]]>,
    lp: &LevelPlan,
) -> (CubeLevel, TapCounts) {
    assert!(applies(lp), "the f32 gather makes cosine-power lobes");
    let moments = moments.filter(|_| lp.moments);
    let taps = Taps::new(src, table, moments, lp);
    let cone = region::region_cone(lp.half_angle_rad, src.face_size);
    let chord2_max = lp.chord2_max();
    // A moments level divides by its lobe's integral, a box level by its weights' sum.
    let normaliser = moments.map(|_| lp.lobe_integral);
    super::on_all_cores(lp, |axis| {
        let sums = texel_sums(&taps, axis, &cone, src.face_size, chord2_max);
        let v = filtered_value(sums.value, sums.weight, normaliser, src, axis);
        (v.map(|c| c as f32), sums.counts)
    })
}

/// One output texel's sums: RGB and weight, the taps counted.
struct Sums {
    value: [f64; 3],
    weight: f64,
    counts: TapCounts,
}

/// A texel's sums per lane: a row's taps in f32 (at most a row's length over [`LANES`] each),
/// added after each row to the f64 sums of the rows before.
struct LaneSums {
    value: [[f32; LANES]; 3],
    weight: [f32; LANES],
    inside: [u32; LANES],
    rows_value: [[f64; LANES]; 3],
    rows_weight: [f64; LANES],
}

impl LaneSums {
    fn new() -> Self {
        LaneSums {
            value: [[0.0; LANES]; 3],
            weight: [0.0; LANES],
            inside: [0; LANES],
            rows_value: [[0.0; LANES]; 3],
            rows_weight: [0.0; LANES],
        }
    }

    /// Adds the row's sums to the rows' and clears them.
    #[inline(always)]
    fn end_row(&mut self) {
        for (rows, row) in self.rows_value.iter_mut().zip(&mut self.value) {
            for j in 0..LANES {
                rows[j] += row[j] as f64;
            }
            *row = [0.0; LANES];
        }
        for j in 0..LANES {
            self.rows_weight[j] += self.weight[j] as f64;
        }
        self.weight = [0.0; LANES];
    }

    fn total(&self, visited: u64) -> Sums {
        let add = |lanes: &[f64; LANES]| lanes.iter().sum::<f64>();
        Sums {
            value: self.rows_value.each_ref().map(add),
            weight: add(&self.rows_weight),
            counts: TapCounts {
                visited,
                inside: self.inside.iter().map(|&k| k as u64).sum(),
            },
        }
    }
}

/// The taps of the output direction `axis` over the source's cone regions (`cone` over an
/// `n`² source), the rows found first and then walked; on a CPU with AVX2 in its eight-wide
/// registers.
fn texel_sums(taps: &Taps, axis: DVec3, cone: &RegionCone, n: u32, chord2_max: f64) -> Sums {
    let mut rows = Vec::with_capacity(4 * n as usize);
    region_rows(axis, n, cone, Walk::Regions, |row| rows.push(row));
    let a = [axis.x as f32, axis.y as f32, axis.z as f32];
    let chord2_max = chord2_max as f32;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, as just detected.
        return unsafe { walk_rows_avx2(taps, &rows, a, chord2_max) };
    }
    walk_rows(taps, &rows, a, chord2_max)
}

/// [`walk_rows`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn walk_rows_avx2(taps: &Taps, rows: &[Range<usize>], a: [f32; 3], chord2_max: f32) -> Sums {
    walk_rows(taps, rows, a, chord2_max)
}

/// The taps of the source texels `rows` for the output direction `a`.
#[inline(always)]
fn walk_rows(taps: &Taps, rows: &[Range<usize>], a: [f32; 3], chord2_max: f32) -> Sums {
    let mut lanes = LaneSums::new();
    let mut visited = 0;
    for row in rows {
        visited += row.len() as u64;
        walk_row(taps, row.clone(), a, chord2_max, &mut lanes);
        lanes.end_row();
    }
    lanes.total(visited)
}

/// The taps of source texels `row` for the output direction `a`, [`LANES`] at a time, into
/// `sums`.
#[inline(always)]
fn walk_row(taps: &Taps, row: Range<usize>, a: [f32; 3], chord2_max: f32, sums: &mut LaneSums) {
    let lanes =
        |v: &[f32], i: usize| -> [f32; LANES] { v[i..i + LANES].try_into().expect("padded") };
    let mut i = row.start;
    while i < row.end {
        let centre = [0, 1, 2].map(|c| lanes(&taps.centre[c], i));
        let at = [0, 1, 2].map(|c| lanes(&taps.at[c], i));
        let value = [0, 1, 2].map(|c| lanes(&taps.value[c], i));
        let (amplitude, power) = (lanes(&taps.amplitude, i), lanes(&taps.power, i));
        for j in 0..LANES {
            let d = [0, 1, 2].map(|c| centre[c][j] - a[c]);
            let inside = i + j < row.end && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= chord2_max;
            let q = [0, 1, 2].map(|c| at[c][j] - a[c]);
            let c2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
            let w = amplitude[j] * exp_neg(power[j] * ln_cos(c2));
            let w = if inside { w } else { 0.0 };
            for (sum, value) in sums.value.iter_mut().zip(&value) {
                sum[j] += w * value[j];
            }
            sums.weight[j] += w;
            sums.inside[j] += inside as u32;
        }
        i += LANES;
    }
}

/// ln cos θ = ln(1 − c²/2) for a squared chord c² in [0, 2], to f32 accuracy relative to
/// itself: ln t = 2·atanh((t − 1)/(t + 1)) by its series in s = (t − 1)/(t + 1), |s| ≤ 1/3,
/// truncated below 2e-8. For t ≥ ½ (c² ≤ 1) s = −c²/(4 − c²) straight from the chord, so a
/// narrow cone's small logarithms keep their digits; below, t = 2^e·f, f in [½, 1).
#[inline(always)]
fn ln_cos(c2: f32) -> f32 {
    let t = (1.0 - 0.5 * c2).max(1e-30);
    let bits = t.to_bits();
    let exponent = ((bits >> 23) as i32 - 126) as f32;
    let f = f32::from_bits((bits & 0x007F_FFFF) | 0x3F00_0000);
    let near = c2 <= 1.0;
    let (num, den) = if near {
        (-c2, 4.0 - c2)
    } else {
        (f - 1.0, f + 1.0)
    };
    let e = if near { 0.0 } else { exponent };
    let s = num / den;
    let q = s * s;
    let p = 1.0
        + q * (1.0 / 3.0
            + q * (1.0 / 5.0
                + q * (1.0 / 7.0 + q * (1.0 / 9.0 + q * (1.0 / 11.0 + q * (1.0 / 13.0))))));
    e * std::f32::consts::LN_2 + 2.0 * s * p
}

/// e^y for y ≤ 0, flushed to 0 below 2^−126, as gather.wgsl's `exp2_small` makes 2^u: u
/// rounded to an integer k by adding 1.5·2^23, 2^(u − k) by a degree-5 polynomial (relative
/// error below 1e-7), 2^k put in the exponent bits.
#[inline(always)]
fn exp_neg(y: f32) -> f32 {
    const MAGIC: f32 = 12582912.0;
    let u = (y * std::f32::consts::LOG2_E).max(-126.0);
    let rounded = u + MAGIC;
    let k = rounded.to_bits() as i32 - 0x4B40_0000;
    let f = u - (rounded - MAGIC);
    let f2 = f * f;
    let p = (1.000_000_1 + f * 0.693_146_97)
        + f2 * ((0.240_221_2 + f * 0.055_507_133) + f2 * (0.009_675_542 + f * 0.001_327_647_2));
    p * f32::from_bits(((k + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube;
    use crate::geometry::pyramid::HostPyramid;
    use crate::plan::{Plan, Settings, SourcePolicy};

    /// Every level of the cmft job over a lit `size`² base (a bright texel among scattered
    /// values), from the pyramid by box averages and by moments and from the base itself:
    /// the f32 gather visits and takes in the texels the f64 one does, to the same values
    /// within f32 rounding.
    fn agrees_with_the_f64_gather(size: u32, policy: SourcePolicy) {
        let base = CubeLevel::from_fn(size, |f, x, y| {
            let v = 0.1 + ((f as u32 * 7 + x * 5 + y * 3) % 11) as f32 * 0.37;
            let sun = (f, x, y) == (4, size / 3, size / 2);
            [if sun { 3e4 } else { v }, 0.5 * v, 1e-6 * v, 1.0]
        });
        let moments_too = policy == SourcePolicy::Pyramid;
        for moments in [false, true].into_iter().filter(|&m| moments_too || !m) {
            let mut settings = Settings::cmft();
            settings.source = Some(policy);
            settings.pyramid_moments = moments;
            let plan = Plan::new(size, &settings).expect("a plan");
            let by_moments = plan.levels.iter().filter(|lp| lp.moments).count();
            assert_eq!(
                by_moments > 0,
                moments,
                "{size}², {policy:?}: levels by moments"
            );
            let mut host = HostPyramid::default();
            for lp in plan.levels.iter().map(|lp| lp.gathered()) {
                let (src, table, m) = super::super::host_source(&base, &mut host, &lp);
                let (f64s, want) =
                    super::super::filter_level_with(src, table, m.as_deref(), &lp, Walk::Regions);
                let (f32s, got) = filter_level(src, table, m.as_deref(), &lp);
                let what = format!("{size}², {policy:?}, moments {moments}, level {}", lp.level);
                assert_eq!(
                    (got.visited, got.inside),
                    (want.visited, want.inside),
                    "{what}"
                );
                for (a, b) in f64s.texels.iter().zip(&f32s.texels) {
                    for c in 0..3 {
                        let err = (a[c] - b[c]).abs() / a[c].abs().max(1e-30);
                        assert!(err < 1e-5, "{what}: {b:?} against {a:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn f32_gather_agrees_with_the_f64_one() {
        agrees_with_the_f64_gather(128, SourcePolicy::Pyramid);
        agrees_with_the_f64_gather(24, SourcePolicy::Exact);
        agrees_with_the_f64_gather(9, SourcePolicy::Exact);
    }

    /// The walk compiled for AVX2 and the one for the baseline's SSE2 (what a CPU without AVX2
    /// runs, which the other tests do not reach on one with it) give the same bits: the same
    /// arithmetic, in the same order, without fused multiply-adds.
    #[test]
    fn both_compilations_of_the_walk_give_the_same_bits() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let src = CubeLevel::from_fn(16, |f, x, y| {
                let v = 0.3 + ((f as u32 * 5 + x * 3 + y * 7) % 13) as f32;
                [v, 0.25 * v, 1e-5 * v, 1.0]
            });
            let table = cube::texel_table(16);
            let mut settings = Settings::cmft();
            settings.source = Some(SourcePolicy::Exact);
            let plan = Plan::new(16, &settings).expect("a plan");
            for lp in &plan.levels {
                let taps = Taps::new(&src, &table, None, lp);
                let cone = region::region_cone(lp.half_angle_rad, 16);
                let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
                let mut rows = Vec::new();
                region_rows(axis, 16, &cone, Walk::Regions, |row| rows.push(row));
                let a = [axis.x as f32, axis.y as f32, axis.z as f32];
                let c2 = lp.chord2_max() as f32;
                let plain = walk_rows(&taps, &rows, a, c2);
                // SAFETY: the CPU has AVX2, as just detected.
                let wide = unsafe { walk_rows_avx2(&taps, &rows, a, c2) };
                let bits = |s: &Sums| (s.value.map(f64::to_bits), s.weight.to_bits());
                assert_eq!(bits(&plain), bits(&wide), "level {}", lp.level);
                assert_eq!(plain.counts, wide.counts, "level {}", lp.level);
            }
        }
    }

    /// The polynomials hold to f32 accuracy over the range a gather meets them.
    #[test]
    fn logarithm_and_exponential_hold_to_f32_accuracy() {
        for k in 0..=20_000 {
            let c2 = 2.0 * k as f64 / 20_000.0;
            let c2 = c2.min(1.999_999);
            let exact = (-0.5 * c2).ln_1p();
            let got = ln_cos(c2 as f32) as f64;
            // Beside its own rounding, the f32 chord's (6e-8 of c²) moved ln t by c²/(2t) as
            // much near the horizon.
            let input = 6e-8 * c2 / (2.0 - c2);
            assert!(
                (got - exact).abs() <= 4e-7 * exact.abs() + input + 1e-12,
                "ln cos at c² = {c2}: {got} against {exact}"
            );
        }
        for small in [1e-9f64, 1e-7, 1e-5, 1e-3] {
            let exact = (-0.5 * small).ln_1p();
            let got = ln_cos(small as f32) as f64;
            assert!((got / exact - 1.0).abs() < 4e-7, "ln cos at c² = {small}");
        }
        for k in 0..=20_000 {
            let y = -87.0 * k as f64 / 20_000.0;
            let exact = y.exp();
            let got = exp_neg(y as f32) as f64;
            // The f32 argument's own rounding (6e-8 of y) moves e^y by as much times |y|.
            assert!(
                (got / exact - 1.0).abs() < 3e-7 + 1.2e-7 * y.abs(),
                "exp at {y}: {got} against {exact}"
            );
        }
        // Below 2^−126 the weight is flushed, not wrapped round to a huge one.
        assert!(exp_neg(-200.0) <= 1.01 * f32::MIN_POSITIVE);
    }
}
