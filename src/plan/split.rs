//! A GGX level's lobe split by angle between gathers by moments: its core from the pyramid
//! level the first choice picked, its long tail from a coarser one (a first choice under
//! `--max-error`, [`split_tail`]).
//!
//! GGX falls as θ⁻⁴, so most of a narrow lobe's cone holds little of its weight, and the first
//! choice used to cut that tail off ([`truncated_cone`](super::truncated_cone)): at 256², level
//! 1 (α² = 2.4e-4) was gathered from P2 by moments over 22.8° of the schedule's 31°, and the cut
//! was most of its error (the same gather uncut: 7.2e-4 on city + sun against 3.0e-3). Beyond
//! a few of a coarser level's texels from the centre the tail is smooth at that level's scale,
//! so the core is gathered from the first choice's level out to [`RAMP_TO_TEXELS`] of the coarser
//! level's texels and the tail from the coarser level over the schedule's whole cone, the
//! weight passing from one to the other linearly in c² from [`RAMP_FROM_TEXELS`] on. Every part
//! is a moments gather divided by the whole cone's lobe integral, so the level is their sum.
//!
//! Measured at 256², city + 1° sun of 3e4 and lobby (`examples/split_tail.rs`: relative L1
//! against the exact bake; each level baked alone in-process, pipelines built, three times):
//!
//! | level | cut before | split | taps a texel | ms (city + sun) |
//! |---|---|---|---|---|
//! | 1 (P2, tail P3 from 7.2° to 10.7°) | 3.01e-3, 3.58e-3 | 1.49e-3, 3.14e-3 | 964 → 653 | 109–114 → 91–102 |
//! | 2 (P3, tail P4 from 14.3° to 21.5°) | 3.23e-3, 1.97e-3 | 1.29e-3, 2.15e-3 | 1510 → 884 | 39–40 → 32–33 |
//!
//! Where the level's face is at least [`TAIL_HALVING_MIN_RATIO`] times the tail source's and
//! the tail holds at most [`TAIL_HALVING_MAX_SHARE`] of the lobe (level 1 at 256²), the tail is
//! gathered at half the level's size and upsampled, a quarter of its taps: level 1 on city +
//! sun 1.49e-3 → 1.71e-3, lobby and forest within 0.1 %. The upsampling errs in a ring round
//! each bright light, at the tail's ramp, which the check's sample then follows
//! (`job::rings`): without that, its estimate of level 1 on a sun map was 1.80 of the truth.
//!
//! The tail comes from one coarser level. A second (P4 then P5, each band twice as far out,
//! measured and not kept: docs/measurements.md) took the taps to 538 and 587 but not the time
//! (114–118 ms and 36–40 ms, against 117–120 and 45–46 ms cut in the same run), at 1.65e-3 and
//! 1.57e-3 on city + sun: each gather pays a set-up for every 2×2 block it walks (a fit of two
//! sizes at 512² put it near 150 taps' worth) and its own dispatch, readback and addition.

use serde::Serialize;

use super::{cone_texels, ggx_weight, Kernel, LevelPlan, Source};
use crate::geometry::cube::angle_to_chord2;

/// Where the weight starts passing from the core to the tail, in the tail source's texels at
/// a face centre (2/N radians each).
pub const RAMP_FROM_TEXELS: f64 = 2.0;
/// Where it has passed: the core's cone.
pub const RAMP_TO_TEXELS: f64 = 3.0;
/// Smallest face of a tail's source.
pub const MIN_TAIL_SIZE: u32 = 8;
/// Share of the level's taps a split must save to be made.
pub const MIN_SPLIT_SAVING: f64 = 0.2;
/// A split level's tail is gathered at half the level's size and upsampled where the level's
/// face is at least this many times its tail source's: the tail is smooth at the scale of its
/// ramp, two of its source's texels, which then are four of the level's texels and two of the
/// halved gather's. At 128² the ggx preset's level 1 (64², tail from 32²: a ratio of 2) halved
/// went from 6.8e-4 to 2.1e-3 on city + sun…
pub const TAIL_HALVING_MIN_RATIO: u32 = 4;
/// …and where the tail holds at most this share of the lobe's integral: the upsampling errs in a
/// ring round each bright light, as much as the tail weighs there. At 256² the ggx preset's
/// level 1 (3.5 % in its tail) halved went from 1.49e-3 to 1.71e-3 on city + sun and stayed
/// within 1 % on lobby and forest; level 2 (11.5 %) went from 1.29e-3 to 2.24e-3 on city + sun,
/// and the check's estimate of it fell to 0.65 of the truth there and on venice + sun.
pub const TAIL_HALVING_MAX_SHARE: f64 = 0.05;

/// A level gathered in two parts ([`split_tail`]): its core from the level's own source
/// (pyramid level p) out to `to_rad`, its tail from level p + 1 over the level's whole cone,
/// the weight passing from the one to the other between `from_rad` and `to_rad` ([`Ramp`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Split {
    /// Where the weight starts passing from the core to the tail, radians.
    pub from_rad: f64,
    /// Where it has passed: the core's cone, radians.
    pub to_rad: f64,
    /// The tail is gathered at half the level's face size and upsampled
    /// ([`TAIL_HALVING_MIN_RATIO`], [`TAIL_HALVING_MAX_SHARE`]).
    pub tail_halved: bool,
}

impl Split {
    /// The core's share (`tail` false) or the tail's of the weight.
    fn ramp(&self, tail: bool) -> Ramp {
        Ramp {
            from_rad: self.from_rad,
            to_rad: self.to_rad,
            tail,
        }
    }
}

/// A gather's share of a split lobe, linear in c² (the squared chord the weight is evaluated
/// at: a moments tap's energy centroid) between `from_rad` and `to_rad`: the core's falls from
/// 1 to 0 there, the tail's rises from 0 to 1, and the two add up to 1 at every angle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ramp {
    /// Where the band starts, radians.
    pub from_rad: f64,
    /// Where it ends, radians.
    pub to_rad: f64,
    /// The tail's share, else the core's.
    pub tail: bool,
}

impl Ramp {
    /// (a, b) of the share 1 − clamp(a·c² + b, 0, 1): what the shader receives (zero
    /// coefficients leave the weight as it is).
    pub fn chord2_coefficients(&self) -> [f64; 2] {
        let (lo, hi) = (angle_to_chord2(self.from_rad), angle_to_chord2(self.to_rad));
        let a = 1.0 / (hi - lo);
        if self.tail {
            [-a, hi * a]
        } else {
            [a, -lo * a]
        }
    }

    /// The share at squared chord `c2`.
    pub fn factor(&self, c2: f64) -> f64 {
        let [a, b] = self.chord2_coefficients();
        1.0 - (a * c2 + b).clamp(0.0, 1.0)
    }
}

impl LevelPlan {
    /// The tail's gather of a split level ([`Split`]): from pyramid level p + 1 by moments over
    /// the level's cone, at the size the level is gathered at (half that where the tail is
    /// halved); `None` where the level is not split.
    pub fn tail_gathered(&self) -> Option<LevelPlan> {
        let (Some(split), Source::Pyramid(p)) = (self.split, self.source) else {
            return None;
        };
        let size = (self.source_size / 2).max(1);
        let gathered = self.upsample_from.unwrap_or(self.face_size);
        let cone = self.half_angle_rad;
        Some(LevelPlan {
            face_size: if split.tail_halved {
                gathered / 2
            } else {
                gathered
            },
            upsample_from: None,
            source: Source::Pyramid(p + 1),
            source_size: size,
            box_radius_texels: cone / (2.0 / size as f64),
            expected_taps: cone_texels(cone, size).max(1.0),
            split: None,
            ramp: Some(split.ramp(true)),
            ..self.clone()
        })
    }

    /// The core's gather of a split level: the level's own source, its cone cut at the ramp's
    /// end, the weight times the core's share.
    pub(super) fn core_of(mut self, split: Split) -> LevelPlan {
        let cone = split.to_rad;
        self.half_angle_rad = cone;
        self.box_radius_texels = cone / (2.0 / self.source_size as f64);
        self.expected_taps = cone_texels(cone, self.source_size).max(1.0);
        self.ramp = Some(split.ramp(false));
        self
    }
}

/// `cut`, a GGX level the first choice gathers by moments from a pyramid level over a cone cut
/// short of `uncut`'s (the same level's schedule cone: [`truncated_cone`](super::truncated_cone)),
/// split instead where that saves [`MIN_SPLIT_SAVING`] of its taps and the ramp ends inside the
/// cut cone: its tail from the next coarser pyramid level, of at least [`MIN_TAIL_SIZE`]², over
/// `uncut`'s whole cone, no longer cut. The level keeps `uncut`'s cone and lobe integral and `cut`'s predicted error (the
/// split's measured error was below the cut's, see the module's table); its expected taps are
/// its gathers'. Levels gathered at a smaller size (`upsample_from`), patched, or with an
/// edge fixup or a mean of six are left as they are.
pub fn split_tail(cut: LevelPlan, uncut: &LevelPlan) -> LevelPlan {
    let plain = cut.fixup.mode == super::FixupMode::None && !cut.average_faces;
    let eligible = cut.kernel == Kernel::Ggx
        && matches!(cut.source, Source::Pyramid(_))
        && cut.moments
        && plain
        && cut.upsample_from.is_none()
        && cut.tiles.is_none()
        && cut.split.is_none()
        && cut.half_angle_rad < uncut.half_angle_rad;
    if !eligible {
        return cut;
    }
    let tail_size = cut.source_size / 2;
    let texel = 2.0 / tail_size as f64;
    let fits = cut.source_size.is_multiple_of(2)
        && tail_size >= MIN_TAIL_SIZE
        && RAMP_TO_TEXELS * texel < cut.half_angle_rad;
    if !fits {
        return cut;
    }
    let mut split = Split {
        from_rad: RAMP_FROM_TEXELS * texel,
        to_rad: RAMP_TO_TEXELS * texel,
        tail_halved: false,
    };
    split.tail_halved = cut.face_size >= TAIL_HALVING_MIN_RATIO * tail_size
        && cut.face_size.is_multiple_of(2)
        && tail_share(uncut, split) <= TAIL_HALVING_MAX_SHARE;
    let level = LevelPlan {
        half_angle_rad: uncut.half_angle_rad,
        box_radius_texels: uncut.box_radius_texels,
        lobe_integral: uncut.lobe_integral,
        split: Some(split),
        ..cut.clone()
    };
    // Taps per texel of the level: a halved tail's over a quarter of the texels.
    let core = level.clone().core_of(split);
    let tail = level.tail_gathered().expect("the level is split");
    let taps = core.expected_taps
        + tail.expected_taps * (tail.face_size as f64 / cut.face_size as f64).powi(2);
    if taps > (1.0 - MIN_SPLIT_SAVING) * cut.expected_taps {
        return cut;
    }
    LevelPlan {
        expected_taps: taps,
        ..level
    }
}

/// The share of `level`'s lobe integral (GGX, over its whole cone) that `split`'s tail holds:
/// ∫ w·(1 − the core's share) dΩ over ∫ w dΩ, by the midpoint rule in θ.
fn tail_share(level: &LevelPlan, split: Split) -> f64 {
    let core = split.ramp(false);
    let steps = 2048;
    let h = level.half_angle_rad / steps as f64;
    let (mut tail, mut whole) = (0.0, 0.0);
    for k in 0..steps {
        let theta = (k as f64 + 0.5) * h;
        let c2 = angle_to_chord2(theta);
        let w = ggx_weight(level.cosine_power, c2) * theta.sin();
        whole += w;
        tail += w * (1.0 - core.factor(c2));
    }
    tail / whole
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Pass, Plan, Settings, GGX_TRUNCATION_SHARE};

    /// The core's and the tail's shares add up to 1 at every angle: the core's is 1 inside the
    /// ramp and 0 past it.
    #[test]
    fn the_shares_add_up_to_one() {
        let split = Split {
            from_rad: 0.12,
            to_rad: 0.18,
            tail_halved: false,
        };
        let (core, tail) = (split.ramp(false), split.ramp(true));
        for k in 0..=600 {
            let theta = k as f64 * 0.6 / 600.0;
            let c2 = angle_to_chord2(theta);
            let shares = [core.factor(c2), tail.factor(c2)];
            let sum: f64 = shares.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "θ {theta}: {shares:?}");
            if theta <= split.from_rad {
                assert_eq!(shares[0], 1.0, "θ {theta}");
            }
            if theta >= split.to_rad {
                assert_eq!(shares[0], 0.0, "θ {theta}");
            }
        }
    }

    /// The ggx preset's first choice under `--max-error 0.01` at 256² splits the levels it used
    /// to cut (1 and 2), each over its whole cone with fewer taps than the cut, its tail from
    /// the next pyramid level; nothing of the cmft preset. A split level's passes make both
    /// sources and gather the tail.
    #[test]
    fn ggx_first_choice_splits_its_cut_levels() {
        let mut settings = Settings::ggx();
        settings.max_error = Some(0.01);
        let plan = Plan::first_choice(256, &settings).unwrap();
        let schedule = Plan::new(256, &settings.exact()).unwrap();
        let split: Vec<u32> = plan
            .levels
            .iter()
            .filter(|l| l.split.is_some())
            .map(|l| l.level)
            .collect();
        assert_eq!(split, [1, 2]);
        for m in split {
            let lp = &plan.levels[m as usize];
            let Source::Pyramid(p) = lp.source else {
                panic!("level {m} reads {:?}", lp.source)
            };
            assert_eq!(
                lp.half_angle_rad,
                schedule.levels[m as usize].half_angle_rad
            );
            let core = lp.gathered();
            let tail = lp.tail_gathered().unwrap();
            assert_eq!(core.half_angle_rad, lp.split.unwrap().to_rad);
            assert_eq!(tail.source, Source::Pyramid(p + 1));
            assert_eq!(tail.half_angle_rad, lp.half_angle_rad);
            assert!(core.ramp.is_some_and(|r| !r.tail) && tail.ramp.is_some_and(|r| r.tail));
            // Level 1's tail (3.5 % of its lobe) is gathered at half its size, level 2's (11.5 %)
            // at its own.
            let halved = lp.split.unwrap().tail_halved;
            assert_eq!(halved, m == 1, "level {m}");
            let (scale, size) = match halved {
                true => (0.25, lp.face_size / 2),
                false => (1.0, lp.face_size),
            };
            assert_eq!(tail.face_size, size);
            let taps = core.expected_taps + tail.expected_taps * scale;
            assert!((taps - lp.expected_taps).abs() < 1e-9);
            let uncut = plan.level_with_moments(lp.level, lp.source, true);
            let cut = crate::plan::truncated_cone(uncut, GGX_TRUNCATION_SHARE * 0.01);
            assert!(cut.half_angle_rad < lp.half_angle_rad, "level {m}");
            assert!(lp.expected_taps < cut.expected_taps, "level {m}");
            let passes = lp.passes();
            for pass in [
                Pass::Moments(p),
                Pass::Moments(p + 1),
                Pass::Gather,
                Pass::Tail,
            ] {
                assert!(passes.contains(&pass), "level {m}: {passes:?}");
            }
        }
        let mut cmft = Settings::cmft();
        cmft.max_error = Some(0.005);
        let plan = Plan::first_choice(256, &cmft).unwrap();
        assert!(plan.levels.iter().all(|l| l.split.is_none()));
    }
}
