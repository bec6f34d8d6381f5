//! Where a level gathered from a coarse source errs out of sight of its own energy: in rings
//! round the source's bright texels. The accuracy check's sample (`job::sample`) follows them.
//!
//! A pyramid gather counts a source texel where its *centre* is inside the cone, so a sun in a
//! texel whose centre lies across an output texel's rim is counted wrongly there: the error
//! sits in a band, one source texel wide, round the sun at the cone's half-angle. A GGX level
//! cut short of the schedule's cone (`truncated_cone` in `src/plan/source.rs`) leaves out
//! what the sun gives between the two half-angles: an annulus. Neither shows in the level's
//! own energy or its steepness, which peak at the sun. On city.exr with a 1° sun of 3e4 at
//! 256², two texels at 88.6° and 88.9° from the sun held 51 % of the ggx preset's level 6
//! error (a 90° cone from P3 moments), and the sample, drawn by energy and steepness,
//! estimated that level at 0.44× or 2.6× the truth as it missed or hit them.

use std::collections::HashMap;

use glam::DVec3;

use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::CubeLevel;
use crate::plan::LevelPlan;
use crate::reference::gather::Falloff;

/// Most bright source texels followed…
pub const MAX_LIGHTS: usize = 8;
/// …each holding at least this share of the source's energy.
pub const MIN_LIGHT_SHARE: f64 = 0.005;
/// The sampling density's share for the rings where they are predicted to hold at least
/// [`RING_SHARE_FULL_AT`] of the level's predicted error (less in proportion below).
pub const RING_SHARE: f64 = 0.15;
/// See [`RING_SHARE`].
pub const RING_SHARE_FULL_AT: f64 = 0.1;
/// Texels a side of the tiles [`Rings::face_terms`] culls the lights by.
pub const TILE: u32 = 16;
/// Steps of the numerical integrals over the lobe.
const STEPS: usize = 512;

/// A bright texel of the source a level is gathered from: its centre's direction and its
/// energy Σ Ω·(|r| + |g| + |b|).
#[derive(Clone, Copy, Debug)]
pub struct Light {
    /// Unit direction of the texel's centre.
    pub dir: DVec3,
    /// Σ Ω·(|r| + |g| + |b|) of the base texels it holds.
    pub energy: f64,
}

/// Per size of `sizes`, the brightest texels of `base` reduced to that size (each base texel
/// counted in the texel its centre falls in, as the pyramid's 2×2 reductions do for even
/// sizes): at most [`MAX_LIGHTS`], each with at least [`MIN_LIGHT_SHARE`] of the energy,
/// brightest first. One pass over the base, at the largest size; a smaller size that divides
/// it is summed from it.
pub fn lights_by_size(base: &CubeLevel, sizes: &[u32]) -> HashMap<u32, Vec<Light>> {
    let mut sizes: Vec<u32> = sizes.iter().map(|&s| s.max(1)).collect();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes.dedup();
    let mut found = HashMap::new();
    let mut finest: Option<(u32, Vec<f64>)> = None;
    for size in sizes {
        let grid = match &finest {
            Some((from, grid)) if from % size == 0 => summed(grid, *from, size),
            _ => {
                let grid = energy_grid(base, size);
                if finest.is_none() {
                    finest = Some((size, grid.clone()));
                }
                grid
            }
        };
        found.insert(size, brightest(&grid, size));
    }
    found
}

/// Σ Ω·(|r| + |g| + |b|) of `base` per texel of `size`² faces.
fn energy_grid(base: &CubeLevel, size: u32) -> Vec<f64> {
    let n = base.face_size as usize;
    let s = size as usize;
    let omega = cube::face_solid_angles(base.face_size);
    // Which coarse column (or row) each base column falls in.
    let coarse: Vec<usize> = (0..n).map(|x| ((2 * x + 1) * s) / (2 * n)).collect();
    let mut energy = vec![0.0f64; FACES * s * s];
    for face in 0..FACES {
        for y in 0..n {
            let row = &base.texels[(face * n + y) * n..(face * n + y + 1) * n];
            let weights = &omega[y * n..(y + 1) * n];
            let out = &mut energy[(face * s + coarse[y]) * s..(face * s + coarse[y] + 1) * s];
            for ((t, w), &c) in row.iter().zip(weights).zip(&coarse) {
                out[c] += w * (t[0].abs() + t[1].abs() + t[2].abs()) as f64;
            }
        }
    }
    energy
}

/// `grid` (`from`² faces) summed over blocks into `to`² faces (`to` divides `from`).
fn summed(grid: &[f64], from: u32, to: u32) -> Vec<f64> {
    let (f, t) = (from as usize, to as usize);
    let k = f / t;
    let mut out = vec![0.0f64; FACES * t * t];
    for (i, e) in grid.iter().enumerate() {
        let (face, r) = (i / (f * f), i % (f * f));
        out[(face * t + (r / f) / k) * t + (r % f) / k] += e;
    }
    out
}

/// The brightest texels of an energy grid of `size`² faces.
fn brightest(energy: &[f64], size: u32) -> Vec<Light> {
    let s = size as usize;
    let total: f64 = energy.iter().sum();
    let mut order: Vec<usize> = (0..energy.len())
        .filter(|&i| energy[i] >= MIN_LIGHT_SHARE * total && energy[i] > 0.0)
        .collect();
    order.sort_by(|a, b| energy[*b].total_cmp(&energy[*a]));
    order.truncate(MAX_LIGHTS);
    order
        .into_iter()
        .map(|i| {
            let (face, r) = (i / (s * s), i % (s * s));
            Light {
                dir: cube::texel_direction(face, (r % s) as u32, (r / s) as u32, size),
                energy: energy[i],
            }
        })
        .collect()
}

/// The rings of one level round its source's lights, and the density they call for.
#[derive(Clone, Debug)]
pub struct Rings {
    lights: Vec<Light>,
    /// cos θ bounds of the rim band, θ within a source texel's half-diagonal of the cut.
    rim_cos: (f64, f64),
    /// The angles θ from a light between which its bands lie (the rim band and the annulus).
    band: (f64, f64),
    /// The lobe's weight at the band's inner edge (the most a wrongly counted light weighs).
    rim_weight: f64,
    /// cos θ bounds of a split level's halved tail's band (`Split::tail_halved`): its ramp, a
    /// tail-source texel wider each side, where the upsampled tail errs round a light.
    tail_cos: Option<(f64, f64)>,
    /// cos θ of the baked cone's half-angle and of the exact one's (an annulus where the
    /// baked cone is cut short).
    cut_cos: f64,
    full_cos: f64,
    falloff: Falloff,
    /// What the rings hold over the lobe's integral, per unit of light energy: Σ over the
    /// lights of this times their energy, over the level's Σ Ω·|b|, is their predicted
    /// relative error.
    per_energy: f64,
    /// The level's predicted error as baked (`LevelPlan::predicted_error`).
    predicted: f64,
}

impl Rings {
    /// The rings of `baked` (the level's plan as baked) against `exact` (its exact gather's),
    /// round `lights` of the source it was gathered from; `None` where the level reads the
    /// base or no light is bright enough.
    pub fn new(lights: Vec<Light>, baked: &LevelPlan, exact: &LevelPlan) -> Option<Rings> {
        if lights.is_empty() || baked.source_size == 0 || baked.source_size >= exact.source_size {
            return None;
        }
        let falloff = Falloff::new(baked);
        let weight = |theta: f64| falloff.weight(2.0 - 2.0 * theta.cos());
        let cut = baked.half_angle_rad;
        let full = exact.half_angle_rad.max(cut);
        // Half a source texel's diagonal, as an angle at the face's centre (the widest).
        let delta = std::f64::consts::SQRT_2 / baked.source_size as f64;
        let integral = |from: f64, to: f64| {
            let h = (to - from) / STEPS as f64;
            (0..STEPS)
                .map(|k| {
                    let t = from + (k as f64 + 0.5) * h;
                    weight(t) * t.sin()
                })
                .sum::<f64>()
                * h
                * std::f64::consts::TAU
        };
        let lobe = integral(0.0, cut);
        if lobe <= 0.0 {
            return None;
        }
        let inner = (cut - delta).max(0.0);
        let outer = (cut + delta).min(std::f64::consts::PI);
        let rim_weight = weight(inner);
        let rim_area = std::f64::consts::TAU * (inner.cos() - outer.cos());
        let annulus = if full > cut { integral(cut, full) } else { 0.0 };
        // A tail gathered at half the level's size and upsampled misplaces some of what the
        // lights give where it rises: counted as the lobe's weight there.
        let tail = baked
            .split
            .filter(|s| s.tail_halved)
            .zip(baked.tail_gathered())
            .map(|(s, tail)| {
                let h = 2.0 / tail.source_size as f64;
                ((s.from_rad - h).max(0.0), s.to_rad + h)
            });
        let tail_ring = tail.map_or(0.0, |(from, to)| integral(from, to));
        Some(Rings {
            lights,
            rim_cos: (outer.cos(), inner.cos()),
            band: (tail.map_or(inner, |t| t.0.min(inner)), outer.max(full)),
            rim_weight,
            tail_cos: tail.map(|(from, to)| (to.cos(), from.cos())),
            cut_cos: cut.cos(),
            full_cos: full.cos(),
            falloff,
            per_energy: (rim_weight * rim_area + annulus + tail_ring) / lobe,
            predicted: baked.predicted_error,
        })
    }

    /// The density's share for the rings of the level, baked, whose Σ Ω·|b| is `level_l1`:
    /// [`RING_SHARE`] where the rings' predicted relative error is at least
    /// [`RING_SHARE_FULL_AT`] of the level's predicted error, less in proportion below.
    pub fn share(&self, level_l1: f64) -> f64 {
        let energy: f64 = self.lights.iter().map(|l| l.energy).sum();
        let ring_error = self.per_energy * energy / level_l1.max(f64::MIN_POSITIVE);
        if ring_error.is_nan() || ring_error <= 0.0 {
            return 0.0;
        }
        let full_at = RING_SHARE_FULL_AT * self.predicted;
        if full_at > 0.0 {
            RING_SHARE * (ring_error / full_at).min(1.0)
        } else {
            RING_SHARE
        }
    }

    /// Ω times [`Rings::at`] for every texel of `face` of an `n`² level (`omega`, one face's
    /// solid angles) into `out`, in tiles of [`TILE`]² texels: a light is tested only in the
    /// tiles its bands may cross (each tile's texels within the angle of its farthest corner
    /// from its centre direction), so a narrow cone's ring costs its own texels, not the level's.
    pub fn face_terms(&self, face: usize, n: u32, omega: &[f64], out: &mut [f64]) {
        let size = n as f64;
        let plane = |k: u32| 2.0 * k as f64 / size - 1.0;
        let mut near = Vec::with_capacity(self.lights.len());
        for y0 in (0..n).step_by(TILE as usize) {
            for x0 in (0..n).step_by(TILE as usize) {
                let (x1, y1) = ((x0 + TILE).min(n), (y0 + TILE).min(n));
                let centre = cube::unit(cube::face_point(
                    face,
                    0.5 * (plane(x0) + plane(x1)),
                    0.5 * (plane(y0) + plane(y1)),
                ));
                let radius = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                    .iter()
                    .map(|&(x, y)| {
                        let corner = cube::unit(cube::face_point(face, plane(x), plane(y)));
                        centre.dot(corner).clamp(-1.0, 1.0).acos()
                    })
                    .fold(0.0, f64::max);
                near.clear();
                near.extend(self.lights.iter().filter(|l| {
                    let theta = centre.dot(l.dir).clamp(-1.0, 1.0).acos();
                    theta - radius <= self.band.1 && theta + radius >= self.band.0
                }));
                if near.is_empty() {
                    continue;
                }
                for y in y0..y1 {
                    for x in x0..x1 {
                        let k = (y * n + x) as usize;
                        let d = cube::texel_direction(face, x, y, n);
                        out[k] = omega[k] * self.sum_at(d, near.iter().copied());
                    }
                }
            }
        }
    }

    /// What the rings give at an output texel of direction `d` (to be weighed by its solid
    /// angle): per light whose rim band it is in, the light's energy times the lobe's weight
    /// at the band's inner edge; per light in its annulus, the energy times the weight there.
    pub fn at(&self, d: DVec3) -> f64 {
        self.sum_at(d, self.lights.iter())
    }

    /// [`Rings::at`] over `lights` only.
    fn sum_at<'a>(&self, d: DVec3, lights: impl Iterator<Item = &'a Light>) -> f64 {
        let mut r = 0.0;
        for l in lights {
            let c = d.dot(l.dir);
            if c >= self.rim_cos.0 && c <= self.rim_cos.1 {
                r += l.energy * self.rim_weight;
            }
            let in_tail = self.tail_cos.is_some_and(|(lo, hi)| c >= lo && c <= hi);
            if (c < self.cut_cos && c > self.full_cos) || in_tail {
                r += l.energy * self.falloff.weight(2.0 - 2.0 * c);
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::sample::Sample;
    use crate::measure::scenes::add_sun;
    use crate::plan::{LevelPlan, Plan, Settings};

    const SUN: DVec3 = DVec3::new(0.3, 0.8, -0.5);

    fn sun_map(size: u32) -> CubeLevel {
        let mut base = CubeLevel::filled(size, [1.0, 1.0, 1.0, 1.0]);
        add_sun(&mut base, SUN.normalize(), 1.0, [3e4, 2.9e4, 2.6e4]);
        base
    }

    /// The brightest texel of a sun map is the sun's; a size summed from a finer one is the
    /// same as one made from the base; a map with no bright texel has no lights.
    #[test]
    fn lights_find_the_sun_at_every_size() {
        let base = sun_map(64);
        let lights = lights_by_size(&base, &[16, 8, 16]);
        assert_eq!(lights.len(), 2);
        for size in [16, 8] {
            let sun = lights[&size][0];
            let texel = 2.0 / size as f64;
            assert!(
                sun.dir.angle_between(SUN.normalize()) < texel,
                "{size}²: {sun:?}"
            );
        }
        let (direct, summed) = (
            energy_grid(&base, 8),
            summed(&energy_grid(&base, 16), 16, 8),
        );
        for (a, b) in direct.iter().zip(&summed) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} against {b}");
        }
        let flat = CubeLevel::filled(64, [1.0, 1.0, 1.0, 1.0]);
        assert!(lights_by_size(&flat, &[16])[&16].is_empty());
    }

    /// The ggx preset's level 6 at 256², baked from P3 as the plan's first choice, and the
    /// rings round the sun of `base`.
    fn level_six_rings(base: &CubeLevel) -> (Plan, Rings) {
        let mut settings = Settings::ggx();
        settings.max_error = Some(0.01);
        let plan = Plan::new(base.face_size, &settings).unwrap();
        let baked = &plan.levels[6];
        assert!(baked.source_size < base.face_size, "{baked:?}");
        let lights = lights_by_size(base, &[baked.source_size]);
        let rings = Rings::new(
            lights[&baked.source_size].clone(),
            baked,
            &plan.exact_level(6),
        );
        (plan.clone(), rings.expect("a sun makes rings"))
    }

    /// The tiles only leave out lights whose bands miss them: every texel's term is its own
    /// Ω·`at`, and the sun's rim band crosses some texels.
    #[test]
    fn tiled_terms_are_every_texels_own() {
        let base = sun_map(256);
        let (plan, rings) = level_six_rings(&base);
        for n in [plan.levels[6].face_size, 40] {
            let omega = cube::face_solid_angles(n);
            let mut crossed = 0;
            for face in 0..FACES {
                let mut terms = vec![0.0; (n * n) as usize];
                rings.face_terms(face, n, &omega, &mut terms);
                for (k, t) in terms.iter().enumerate() {
                    let (x, y) = (k as u32 % n, k as u32 / n);
                    let d = cube::texel_direction(face, x, y, n);
                    assert_eq!(*t, omega[k] * rings.at(d), "face {face} ({x}, {y}) of {n}²");
                    crossed += usize::from(*t > 0.0);
                }
            }
            assert!(crossed > 0, "{n}²");
        }
    }

    /// Where half a level's error lies in two texels of the rim band round a sun (as on
    /// city.exr with a sun, the ggx preset's level 6), a sample of 16 that follows the rings
    /// estimates it within a factor 1.5 on at least 38 of 40 seeds, and more often than one
    /// drawn by energy and steepness alone (40 against 36 here: this level glows smoothly up to
    /// the rim, which lets the steepness find it; on the real scene it did not).
    #[test]
    fn a_sample_follows_the_rings_where_the_error_hides() {
        let base = sun_map(256);
        let (plan, rings) = level_six_rings(&base);
        let baked = &plan.levels[6];
        let exact_plan = plan.exact_level(6);
        let n = baked.face_size;
        let nn = (n * n) as usize;
        let omega = cube::face_solid_angles(n);
        // The level glows round the sun; its error is 0.2 % of it, and 10 % at the two texels
        // of the rim band nearest the rim.
        let direction = |i: usize| {
            let k = (i % nn) as u32;
            cube::texel_direction(i / nn, k % n, k / n, n)
        };
        let off_rim =
            |i: usize| (direction(i).angle_between(SUN.normalize()) - baked.half_angle_rad).abs();
        let mut band: Vec<usize> = (0..6 * nn)
            .filter(|&i| rings.at(direction(i)) > 0.0)
            .collect();
        band.sort_by(|&a, &b| off_rim(a).total_cmp(&off_rim(b)));
        let mut exact = CubeLevel::filled(n, [1.0, 1.0, 1.0, 1.0]);
        let mut level = exact.clone();
        let (mut error, mut total) = (0.0, 0.0);
        for (i, (x, b)) in exact.texels.iter_mut().zip(&mut level.texels).enumerate() {
            let glow = 1.0 + 50.0 * direction(i).dot(SUN.normalize()).max(0.0).powi(4) as f32;
            *x = [glow, glow, glow, 1.0];
            let off = if band[..2].contains(&i) { 0.1 } else { 0.002 } * glow;
            *b = [glow + off, glow + off, glow + off, 1.0];
            error += omega[i % nn] * 3.0 * off as f64;
            total += omega[i % nn] * 3.0 * glow as f64;
        }
        assert!(error > 0.0);
        let truth = error / total;
        let within = |with_rings: bool| {
            (0..40u64)
                .filter(|&seed| {
                    let r = with_rings.then_some(&rings);
                    let sample = Sample::draw_lit(&level, &exact_plan, 0.0, seed, r);
                    assert!(!sample.is_all() && sample.texels.len() <= 16);
                    let values = sample.values_in(&exact);
                    let ratio = sample.estimate(&level, &exact_plan, &values).estimate / truth;
                    (1.0 / 1.5..=1.5).contains(&ratio)
                })
                .count()
        };
        let (plain, followed) = (within(false), within(true));
        assert!(followed >= 38, "with the rings {followed} of 40 within 1.5");
        assert!(plain < followed, "without {plain} of 40 within 1.5");
    }

    /// A split level whose tail is gathered at half its size and upsampled (the ggx preset's
    /// level 1 at 256²) has a ring at the tail's ramp round the sun, and the same level with
    /// its tail at its own size has none there.
    #[test]
    fn a_halved_tail_rings_its_ramp() {
        let base = sun_map(256);
        let mut settings = Settings::ggx();
        settings.max_error = Some(0.01);
        let plan = Plan::first_choice(256, &settings).unwrap();
        let halved = plan.levels[1].clone();
        let split = halved.split.expect("level 1 is split");
        assert!(split.tail_halved);
        let whole = LevelPlan {
            split: Some(crate::plan::Split {
                tail_halved: false,
                ..split
            }),
            ..halved.clone()
        };
        let lights = lights_by_size(&base, &[halved.source_size])[&halved.source_size].clone();
        let exact = plan.exact_level(1);
        // A direction at `theta` from the sun.
        let sun = lights[0].dir;
        let side = sun.cross(DVec3::Z).normalize();
        let at = |theta: f64| sun * theta.cos() + side * theta.sin();
        let mid = 0.5 * (split.from_rad + split.to_rad);
        let near = 0.25 * split.from_rad;
        let rings = Rings::new(lights.clone(), &halved, &exact).expect("a sun makes rings");
        assert!(rings.at(at(mid)) > 0.0);
        assert_eq!(rings.at(at(near)), 0.0);
        let plain = Rings::new(lights, &whole, &exact).expect("a sun makes rings");
        assert_eq!(plain.at(at(mid)), 0.0);
        assert!(rings.per_energy > plain.per_energy);
    }
}
