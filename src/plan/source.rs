//! Where levels gather from: the pyramid's limits and the error model that picks its level.

use super::{cone_solid_angle, cone_texels, lobe_integral, Kernel, LevelPlan, Source};

/// Predicted error (solid-angle-weighted relative L1 against exact) of gathering a kernel
/// whose width (`kernel_sigma`) spans `k` texels of a pyramid level instead of the base, by
/// moments or by box averages (see `LevelPlan::moments`); what remains of either falls as 1/k².
/// The constants cover the worst level of the twelve bundled HDRIs at 128², measured by
/// `cubefilter tradeoff --calibrate tests/data/hdri --size 128` (`--moments` for moments):
/// box worst 0.052 (warehouse.exr), moments 0.0145 (dawn.exr); README, "The sources a level
/// gathers from".
pub fn pyramid_error_model(k: f64, moments: bool) -> f64 {
    pyramid_error_constant(moments) / (k * k)
}

/// The calibrated constant of [`pyramid_error_model`].
pub fn pyramid_error_constant(moments: bool) -> f64 {
    if moments {
        PYRAMID_MOMENTS_ERROR_CONSTANT
    } else {
        PYRAMID_ERROR_CONSTANT
    }
}

/// Smallest face size a pyramid source may have.
pub const MIN_PYRAMID_FACE: u32 = 32;

/// `--min-kernel-texels` unless given, for the cmft and CubeMapGen presets: on the 256² cmft
/// job 10–16× faster than exact at 0.39 % relative L1 (docs/measurements.md, "Whole-process
/// time").
pub const DEFAULT_MIN_KERNEL_TEXELS: f64 = 0.7;

/// `--min-kernel-texels` unless given, for the ggx preset: GGX's θ⁻⁴ tail makes its RMS width
/// overstate its core, so the same K leaves fewer texels across the core (K = 0.7 errs by 10 %
/// on its sharpest level, K = 1 by 1.7 %).
pub const GGX_MIN_KERNEL_TEXELS: f64 = 1.0;

/// Calibrated constant of [`pyramid_error_model`] for box averages.
pub const PYRAMID_ERROR_CONSTANT: f64 = 0.06;

/// Calibrated constant of [`pyramid_error_model`] for moments.
pub const PYRAMID_MOMENTS_ERROR_CONSTANT: f64 = 0.015;

/// Deepest pyramid level of a base: halving stays exact (a parent texel's footprint is the
/// union of its four children's) only while the face size is even.
pub fn max_pyramid_level(base_size: u32) -> u32 {
    base_size.max(1).trailing_zeros()
}

/// How much lower than the worst bundled scene's error a measured bake first expects
/// (`Plan::first_choice`): two to three pyramid levels coarser than the worst-case model (it
/// falls as 1/k², k halving per level). A level that misses costs a quarter of its finer
/// bake or less; scenes that need finer sources are moved there by their measured error.
pub const FIRST_CHOICE_OPTIMISM: f64 = 32.0;

/// [`FIRST_CHOICE_OPTIMISM`] for cosine-power lobes weighted by solid angle, whose first
/// choice gathers by moments: the moments model over 10. Measured at 256², cmft preset,
/// `--max-error 0.005`, a batch of the twelve bundled maps, against the box first choice at 32
/// in the same session: 5.3–6.1 s at 8 and 5.6–5.7 s at 10 and 12, box first 7.3–7.5 s (its
/// refinements rebake most maps' sharpest levels by moments); at 6 the bundled map's level 0
/// starts on P1 and the batch took 7.1–8.0 s. 512², bundled map: 2.2–2.7 s at 8 and 12, box
/// first 2.8–3.1 s.
pub const MOMENTS_FIRST_CHOICE_OPTIMISM: f64 = 10.0;

/// [`FIRST_CHOICE_OPTIMISM`] for GGX lobes, whose first choice gathers by moments: none, the
/// moments model as it stands. The model's width (the lobe's RMS radius) is set by GGX's θ⁻⁴
/// tail, which overstates the core that a coarse source blurs, so the box model ran low on
/// GGX's sharpest gathered level (31° at 256²: from 32², 1.42e-1 measured on the bundled map
/// against 1.04e-1 predicted). Measured at 256², `--preset ggx --max-error 0.01`, on the bundled
/// map, city and three sun maps: box first at 4 took 0.74–1.41 s with a refinement round on
/// four of them; moments first at 1 0.83–1.02 s with none (at 4 every map needed a round,
/// 1.9–2.1 s). On the twelve bundled maps the box first choice visited 7.7e9 texels in all at
/// 4, 1.09e10 at 1 and 1.11e10 at 32.
pub const GGX_FIRST_CHOICE_OPTIMISM: f64 = 1.0;

/// Share of `--max-error`'s target E that a first choice may spend on cutting a pyramid
/// level's cone short of the schedule's ε: the share of the lobe's integral left out (0: no
/// cut). The error this adds is about that share times the scene's contrast between the lobe's
/// tail and its core, and the measurement moves a level that misses to a finer source, whose
/// cone is the schedule's again.
///
/// GGX's θ⁻⁴ tail holds much of its cone's taps and little of its energy: at α = 1/64 (the
/// ggx preset's level 1) a cut at E/4 = 0.0025 of E = 0.01 keeps 22.8° of the 31° that
/// ε = 1e-5 gives, 45 % fewer taps. Cosine-power lobes are not cut: their taps fall about as
/// fast as their energy, and the cut's error lies in a ring around each bright source, where
/// the check's sample (drawn by energy and its steepness) looks less. On four sun maps at 256²
/// (`tradeoff`), a cut at E/4 or E/10 left the measured error 0.56–0.69 of the true one on
/// some levels, against 0.87–1.13 uncut; with GGX cut at E/4, 0.71–1.71 (uncut 0.83–1.71).
pub fn truncation_share(kernel: Kernel) -> f64 {
    match kernel {
        Kernel::Ggx => GGX_TRUNCATION_SHARE,
        _ => 0.0,
    }
}

/// [`truncation_share`] of GGX lobes.
pub const GGX_TRUNCATION_SHARE: f64 = 0.25;

/// Share of a level's expected taps a cut must save to be made ([`truncated_cone`]): a lobe
/// whose tail holds few of its taps (cosⁿ or GGX lobes over most of a hemisphere) keeps the
/// schedule's cone and its lower error.
pub const MIN_TRUNCATION_SAVING: f64 = 0.3;

/// `lp` with its cone cut at the smallest half-angle (not below the level's one-texel
/// clamp, atan(1/N)) that keeps all but `share` of the lobe's integral over its cone: cosine
/// power and GGX levels from a pyramid source, where that saves [`MIN_TRUNCATION_SAVING`] of
/// the cone's solid angle (others are returned as they are). Its expected
/// taps, box radius and lobe integral follow; its predicted error grows by `share`.
pub fn truncated_cone(mut lp: LevelPlan, share: f64) -> LevelPlan {
    let lobe = matches!(lp.kernel, Kernel::CosinePower | Kernel::Ggx);
    if !lobe || !matches!(lp.source, Source::Pyramid(_)) || share <= 0.0 {
        return lp;
    }
    let integral = |theta: f64| lobe_integral(lp.kernel, lp.cosine_power, theta);
    let keep = (1.0 - share) * integral(lp.half_angle_rad);
    let (mut lo, mut hi) = (0.0f64, lp.half_angle_rad);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if integral(mid) >= keep {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let theta = hi.max((1.0 / lp.face_size as f64).atan());
    let saving = 1.0 - cone_solid_angle(theta) / cone_solid_angle(lp.half_angle_rad);
    if saving < MIN_TRUNCATION_SAVING {
        return lp;
    }
    lp.half_angle_rad = theta;
    lp.box_radius_texels = theta / (2.0 / lp.source_size as f64);
    lp.expected_taps = cone_texels(theta, lp.source_size).max(1.0);
    lp.lobe_integral = integral(theta);
    lp.predicted_error += share;
    lp
}

/// Share of `--max-error`'s target E that a first choice may spend on gathering a level at a
/// smaller face size and upsampling it ([`upsampled`]).
pub const UPSAMPLE_SHARE: f64 = 0.25;

/// How much lower than a point light's the first choice expects a scene's upsampling error
/// for cosine-power lobes ([`upsampled`] from
/// [`Plan::first_choice`](crate::plan::Plan::first_choice)): the model is the sharpest case,
/// a lobe's output that is one point light, and a scene's light is mostly smoother. Measured
/// at 256², cmft preset, `--max-error 0.005`, level 0 gathered at 128² (the model 2.07e-2) and
/// upsampled, against its own-size gather from the same source (P2 moments): city 6.10e-4
/// against 5.79e-4, lobby 3.41e-3 against 3.17e-3, city with a 1° sun 3.40e-3 against
/// 1.15e-3, forest with a low sun 7.15e-3 (bound) against 5.48e-3: 30–700× under the model on
/// the bundled maps and about 3× next to a sun. A level that misses is patched from the next
/// finer source at its own size where the check finds its error in few tiles, else baked
/// again whole at its own size.
pub const UPSAMPLE_FIRST_CHOICE_OPTIMISM: f64 = 20.0;

/// The first choice's optimism for upsampling `kernel`'s lobes: [`UPSAMPLE_FIRST_CHOICE_OPTIMISM`]
/// for cosine power; none for GGX, as for its pyramid levels ([`GGX_FIRST_CHOICE_OPTIMISM`]):
/// at 20 the ggx preset's levels 2–3 at 256² were gathered at 32² and 16², and the check's 16
/// texels on level 3 (32²) estimated 0.60–1.92 of the true error on four of seven scenes,
/// against 0.82–1.11 for the level at its own size.
pub fn upsample_optimism(kernel: Kernel) -> f64 {
    match kernel {
        Kernel::Ggx => 1.0,
        _ => UPSAMPLE_FIRST_CHOICE_OPTIMISM,
    }
}

/// The first choice's optimism for gathering a level at half its size, to a size of at least
/// [`HALVING_MIN_SIZE`], where [`upsample_optimism`] would keep it at its own: 60 for cosine
/// power (GGX as [`upsample_optimism`]). Measured at 256², cmft preset, `--max-error 0.005`,
/// level 1 (128²) gathered at 64² from P2 moments (h/σ = 0.92; the model at 60 allows it, at
/// 20 not): on the twelve bundled maps 6.3e-4–4.3e-3 true, eight within E as baked and four
/// patched from P1 moments in 1.3–10.9 % of the level; with a 1° sun of 3e4 on city and venice
/// patched in 0.8 % and 0.5 %, forest with a low sun baked again at its own size. A batch of
/// the twelve took 7.35–7.94 s of CPU against 8.04–8.67 s (three batches each, alternating).
pub const HALVING_FIRST_CHOICE_OPTIMISM: f64 = 60.0;

/// Smallest face size [`HALVING_FIRST_CHOICE_OPTIMISM`] gathers a level at: below it the
/// upsampler's bilinear band along the edges (6/size of a face) is a tenth of the level or
/// more, and the model's edge term the less certain one. At 512², level 3 (64²) gathered at
/// 32² by that optimism missed E on city and forest with a sun (baked again in part and whole).
pub const HALVING_MIN_SIZE: u32 = 64;

/// [`HALVING_FIRST_CHOICE_OPTIMISM`] for `kernel`'s lobes.
pub fn halving_optimism(kernel: Kernel) -> f64 {
    match kernel {
        Kernel::Ggx => upsample_optimism(kernel),
        _ => HALVING_FIRST_CHOICE_OPTIMISM,
    }
}

/// Relative L1 error of upsampling a point light's lobe from spacing h (σ the lobe's peak
/// width: cosⁿ ≈ 1 − θ²/(2σ²) with σ = 1/√n; GGX's 1/(1 + θ²/(4α²))² with σ = α), measured
/// on a fine grid at the worst of on-grid and half-texel offsets for h/σ from 1/4 to 1: inside
/// a face, Catmull-Rom, C₃·(h/σ)³ with C₃ = 0.050 for cosine power (a Gaussian) and 0.020 for
/// GGX (whose energy lies more in its flat tail); along the faces' edges, where the upsampler
/// is bilinear, C₂·(h/σ)² with C₂ = 0.127 and 0.054. A point light is the sharpest thing a
/// lobe's output holds; a scene's other light is smoother and errs less.
pub fn upsample_constants(kernel: Kernel) -> Option<(f64, f64)> {
    match kernel {
        Kernel::CosinePower => Some((0.050, 0.127)),
        Kernel::Ggx => Some((0.020, 0.054)),
        _ => None,
    }
}

/// Largest h/σ the constants of [`upsample_constants`] were measured at.
const MAX_UPSAMPLE_H_OVER_SIGMA: f64 = 1.0;

/// Most halvings per axis of an upsampled level's gather.
const MAX_UPSAMPLE_HALVINGS: u32 = 2;

/// The lobe's peak width σ in radians ([`upsample_constants`]), for cosine power and GGX.
fn peak_sigma(lp: &LevelPlan) -> Option<f64> {
    match lp.kernel {
        Kernel::CosinePower if lp.cosine_power > 0.0 => Some(1.0 / lp.cosine_power.sqrt()),
        Kernel::Ggx if lp.cosine_power > 0.0 => Some(lp.cosine_power.sqrt()),
        _ => None,
    }
}

/// The model's upsampling error from face size `size` (h = 2/size, the widest texel's
/// angle): a point light inside a face (Catmull-Rom), plus the bilinear band along the edges
/// (1.5 texels each side of each edge, 6/size of a face) weighted by its share of the face,
/// as light spread over the sphere meets it. A point light inside that band errs as bilinear
/// does; the check measures that case.
fn upsample_error((c3, c2): (f64, f64), sigma: f64, size: u32) -> f64 {
    let r = 2.0 / size as f64 / sigma;
    c3 * r.powi(3) + (6.0 / size as f64).min(1.0) * c2 * r * r
}

/// The predicted error of `lp`'s upsampling (0 where it is gathered at its own size).
pub fn predicted_upsample_error(lp: &LevelPlan) -> f64 {
    match (
        lp.upsample_from,
        upsample_constants(lp.kernel),
        peak_sigma(lp),
    ) {
        (Some(size), Some(c), Some(sigma)) => upsample_error(c, sigma, size),
        _ => 0.0,
    }
}

/// `lp` gathered at the smallest face size N/2^k (k ≤ 2) whose upsampling to N errs by at
/// most `budget` by the model ([`upsample_constants`], h/σ ≤ 1): pyramid levels of cosine
/// power or GGX, without an edge fixup, stretched directions or face averaging, where a size
/// 2× smaller per axis or more qualifies (others are returned as they are). Its predicted
/// error grows by the upsampling's. With the first choice's budget (E/4 times
/// [`upsample_optimism`]) and E = 0.01 the ggx preset's levels 1–6 qualify at 2048², none at
/// 512² or less; with E = 0.005 the cmft schedule's level 0 at 256², levels 0–2 at 512² and
/// 0–4 at 1024², none at 128². A level that stays at its own size by `budget` is gathered at
/// half of it where that is at least [`HALVING_MIN_SIZE`] and errs by at most `halving_budget`
/// (the cmft schedule's level 1 at 256²).
pub fn upsampled(mut lp: LevelPlan, budget: f64, halving_budget: f64) -> LevelPlan {
    let (Some(c), Some(sigma)) = (upsample_constants(lp.kernel), peak_sigma(&lp)) else {
        return lp;
    };
    let plain = lp.fixup.mode == crate::plan::FixupMode::None && !lp.average_faces;
    if !plain || !matches!(lp.source, Source::Pyramid(_)) || lp.copy_source || budget <= 0.0 {
        return lp;
    }
    let fits = |size: u32, budget: f64| {
        2.0 / size as f64 / sigma <= MAX_UPSAMPLE_H_OVER_SIGMA
            && upsample_error(c, sigma, size) <= budget
    };
    let mut size = lp.face_size;
    while size.is_multiple_of(2)
        && size > 2
        && lp.face_size / size < 1 << MAX_UPSAMPLE_HALVINGS
        && fits(size / 2, budget)
    {
        size /= 2;
    }
    if size == lp.face_size
        && size.is_multiple_of(2)
        && size / 2 >= HALVING_MIN_SIZE
        && fits(size / 2, halving_budget)
    {
        size /= 2;
    }
    if size < lp.face_size {
        lp.predicted_error += upsample_error(c, sigma, size);
        lp.upsample_from = Some(size);
    }
    lp
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Pass, Plan, Settings};

    /// Each level of `plan` with its predicted upsampling error, once it is asserted that the
    /// levels upsampled are those `expected` names.
    fn upsampling_errors<'a>(
        plan: &'a Plan,
        expected: &dyn Fn(u32) -> bool,
    ) -> Vec<(&'a LevelPlan, f64)> {
        plan.levels
            .iter()
            .map(|lp| {
                let m = lp.level;
                assert_eq!(
                    lp.upsample_from.is_some(),
                    expected(m),
                    "{}² level {m}",
                    plan.base_size
                );
                (lp, predicted_upsample_error(lp))
            })
            .collect()
    }

    /// A `--max-error` first choice gathers levels whose lobes span many output texels at a
    /// smaller size, the smallest (at most 4× per axis) within its share of the target by the
    /// point-light model over the first choice's optimism and h/σ ≤ 1, or else at half its
    /// size (at least 64²) by the halving's optimism (the ggx preset's levels 1–6 at 2048² with
    /// E = 0.01, none at 256²; the cmft schedule's levels 0–1 at 256², level 1 by the halving,
    /// and 0–4 at 1024² with E = 0.005), nothing at 128² or without `--max-error`; a refined
    /// level is gathered at its own size.
    #[test]
    fn first_choice_upsamples_only_levels_many_texels_wide() {
        let mut ggx = Settings::ggx();
        ggx.max_error = Some(0.01);
        let mut cmft = Settings::cmft();
        cmft.max_error = Some(0.005);
        let cases = [
            (&ggx, 2048, 1..=6),
            (&cmft, 1024, 0..=4),
            (&cmft, 256, 0..=1),
        ];
        let mut halved = Vec::new();
        for (settings, n, upsampled_levels) in cases {
            let optimism = upsample_optimism(settings.kernel);
            let budget = UPSAMPLE_SHARE * optimism * settings.max_error.unwrap();
            let halving_budget =
                UPSAMPLE_SHARE * halving_optimism(settings.kernel) * settings.max_error.unwrap();
            let plan = Plan::first_choice(n, settings).unwrap();
            for (lp, e) in upsampling_errors(&plan, &|m| upsampled_levels.contains(&m)) {
                let m = lp.level;
                if e > budget + 1e-15 {
                    // Only by the halving: half the level's size, no smaller than 64².
                    let size = lp.upsample_from.unwrap();
                    assert!(e <= halving_budget + 1e-15, "level {m}: {e}");
                    assert!(
                        lp.face_size == 2 * size && size >= HALVING_MIN_SIZE,
                        "level {m}"
                    );
                    halved.push((settings.kernel, n, m));
                }
                assert_eq!(e > 0.0, lp.upsample_from.is_some());
                assert_eq!(
                    lp.passes().contains(&Pass::Upsample),
                    lp.upsample_from.is_some()
                );
                assert_eq!(
                    lp.gathered().face_size,
                    lp.upsample_from.unwrap_or(lp.face_size)
                );
                let Some(size) = lp.upsample_from else {
                    continue;
                };
                // The smallest that qualifies: half of it would err by more, or be over 4×
                // (or below the halving's smallest size, for a level halved by its optimism).
                let smaller = LevelPlan {
                    upsample_from: Some(size / 2),
                    ..lp.clone()
                };
                let h_over_sigma = 2.0 / (size / 2) as f64 / peak_sigma(lp).unwrap();
                assert!(
                    lp.face_size / size == 4
                        || predicted_upsample_error(&smaller) > budget
                        || h_over_sigma > MAX_UPSAMPLE_H_OVER_SIGMA,
                    "level {m} at {size}²"
                );
            }
            let refined = plan.level_with_moments(1, plan.levels[1].source, true);
            assert_eq!(refined.upsample_from, None);
            let small = Plan::first_choice(128, settings).unwrap();
            assert!(small.levels.iter().all(|l| l.upsample_from.is_none()));
            let mut plain = settings.clone();
            plain.max_error = None;
            let plain = Plan::first_choice(n, &plain).unwrap();
            assert!(plain.levels.iter().all(|l| l.upsample_from.is_none()));
        }
        assert_eq!(halved, vec![(Kernel::CosinePower, 256, 1)]);
    }

    /// Without a target, `--source pyramid` gathers a level smaller where the upsampling's
    /// model error is at most a quarter of the level's own prediction: the cmft schedule's
    /// level 0 at 256² (from 128²), levels 0–2 at 512², nothing at 128², and nothing where
    /// every level is gathered from the base.
    #[test]
    fn the_fast_mode_upsamples_within_a_quarter_of_its_own_prediction() {
        let mut pyramid = Settings::cmft();
        pyramid.source = Some(crate::plan::SourcePolicy::Pyramid);
        for (n, upsampled_levels) in [(128, 0..0), (256, 0..1), (512, 0..3)] {
            let plan = Plan::new(n, &pyramid).unwrap();
            for (lp, e) in upsampling_errors(&plan, &|m| upsampled_levels.contains(&m)) {
                let m = lp.level;
                // The prediction grew by the upsampling's, at most a quarter of what it was.
                assert!(
                    e <= UPSAMPLE_SHARE * (lp.predicted_error - e) + 1e-15,
                    "{n}² level {m}"
                );
            }
            let exact = Plan::new(n, &Settings::cmft()).unwrap();
            assert!(exact.levels.iter().all(|l| l.upsample_from.is_none()));
        }
    }

    /// A `--max-error` first choice cuts a narrow GGX lobe's cone to what keeps all but E/4 of
    /// its integral, leaves near-hemisphere lobes whole, and a refined level (as the check
    /// rebuilds it) has the schedule's cone again.
    #[test]
    fn first_choice_cuts_only_cones_whose_tail_holds_many_taps() {
        let mut settings = Settings::ggx();
        settings.max_error = Some(0.01);
        let first = Plan::first_choice(2048, &settings).unwrap();
        let plain = Plan::new(2048, &settings).unwrap();
        let l1 = &first.levels[1];
        let full = plain.level_with_moments(1, l1.source, l1.moments);
        assert!(matches!(l1.source, Source::Pyramid(_)));
        let kept = lobe_integral(l1.kernel, l1.cosine_power, l1.half_angle_rad)
            / lobe_integral(l1.kernel, l1.cosine_power, full.half_angle_rad);
        let share = GGX_TRUNCATION_SHARE * 0.01;
        assert!((kept - (1.0 - share)).abs() < 1e-9, "kept {kept}");
        assert!(l1.half_angle_rad < 0.8 * full.half_angle_rad, "{l1:?}");
        assert!(l1.expected_taps < 0.7 * full.expected_taps);
        assert_eq!(
            l1.lobe_integral,
            lobe_integral(l1.kernel, l1.cosine_power, l1.half_angle_rad)
        );
        // Level 8 (α = 1) spans a hemisphere: a cut would save little, so none is made.
        let l8 = &first.levels[8];
        let full8 = plain.level_with_moments(8, l8.source, l8.moments);
        assert_eq!(l8.half_angle_rad, full8.half_angle_rad);
        // Without --max-error, and from the base, nothing is cut.
        settings.max_error = None;
        // (Angles compared: a copied level's lobe integral is NaN, never equal to itself.)
        let angles = |p: &Plan| {
            p.levels
                .iter()
                .map(|l| l.half_angle_rad)
                .collect::<Vec<_>>()
        };
        let unmeasured = Plan::new(2048, &settings).unwrap();
        let first = Plan::first_choice(2048, &settings).unwrap();
        assert_eq!(angles(&first), angles(&unmeasured));
        let base = truncated_cone(plain.exact_level(1), share);
        assert_eq!(base.half_angle_rad, plain.exact_level(1).half_angle_rad);
    }
}
