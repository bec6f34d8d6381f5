//! Where levels gather from: the pyramid's limits and the error model that picks its level.

/// Predicted error (solid-angle-weighted relative L1 against exact) of gathering a kernel
/// whose width (`kernel_sigma`) spans `k` texels of a pyramid level instead of the base, by
/// moments or by box averages (see `LevelPlan::moments`); what remains of either falls as 1/k².
/// The constants cover the worst level of the twelve bundled HDRIs at 128², measured by
/// `cubefilter tradeoff --calibrate tests/data/hdri --size 128` (`--moments` for moments):
/// box worst 0.052 (warehouse.exr), moments 0.0145 (dawn.exr); README, "Speed and accuracy".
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
/// job 10–16× faster than exact at 0.39 % relative L1 (README, "Speed and accuracy").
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
