//! Which of gather.wgsl's cosine-power variants a level runs (the `KERNEL` override): how far
//! into ln(1 − x)'s series its cone reaches, and whether a plan's narrow cones may share the
//! pipeline of its wide ones. Every variant gives the same weights where it applies; the
//! choice only trades a pipeline build against the cost of a tap.

use std::collections::HashSet;
use std::sync::Mutex;

use crate::plan::{Kernel, LevelPlan};

use super::gather::{
    KERNEL_CONE, KERNEL_COSINE, KERNEL_DISC, KERNEL_GAUSSIAN, KERNEL_GGX, KERNEL_POWER,
    KERNEL_POWER_10, KERNEL_POWER_4, KERNEL_POWER_6,
};
use super::schedule::Schedule;

/// A level's gather with fewer expected inside-cone taps than this runs its narrow cosine-power
/// lobe on the 10-term series, not on the 4- or 6-term one: a pipeline costs lavapipe 40–60 ms
/// of CPU to build (each run: its shader cache keeps only the machine code), while the shorter
/// series save at most a few percent of a gather this small (5e7 taps: about 0.1 s here). A
/// pyramid bake then builds two gather pipelines instead of four; gathers from the base keep
/// their own. Such a level may also run on its plan's [`KERNEL_POWER`] pipeline
/// (`gpu::series::SharedSeries`).
pub const SMALL_GATHER_TAPS: f64 = 5e7;

/// x = 1 − cos θ up to which gather.wgsl's `power_log_10` holds (10 terms of ln(1 − x)'s
/// series, truncation below 1e-7 relative); `power_log` takes the logarithm beyond.
pub const SERIES_REACH: f64 = 0.25;

/// The shader's kernel id for a level: the kernel, with cosine power split by how far into
/// ln(1 − x)'s series its cone reaches (x = 1 − cos θ; see `kernel_weight` in gather.wgsl),
/// small gathers sharing the 10-term variant ([`SMALL_GATHER_TAPS`]).
pub fn shader_kernel(lp: &LevelPlan) -> u32 {
    let x_max = 1.0 - lp.half_angle_rad.cos();
    let large = lp.level_taps() >= SMALL_GATHER_TAPS;
    match lp.kernel {
        Kernel::Disc => KERNEL_DISC,
        Kernel::Cone => KERNEL_CONE,
        Kernel::Cosine => KERNEL_COSINE,
        Kernel::Gaussian => KERNEL_GAUSSIAN,
        Kernel::CosinePower if large && x_max < 0.02 => KERNEL_POWER_4,
        Kernel::CosinePower if large && x_max < 0.0625 => KERNEL_POWER_6,
        Kernel::CosinePower if x_max < SERIES_REACH => KERNEL_POWER_10,
        Kernel::CosinePower => KERNEL_POWER,
        Kernel::Ggx => KERNEL_GGX,
    }
}

/// Whether `lp`'s cone reaches past [`SERIES_REACH`], so that its cosine-power weights need
/// the logarithm (`power_log` in gather.wgsl, told by `series[2].w` of the uniforms; where it
/// is 0, `power_log` is `power_log_10`, the same weights).
pub fn reaches_past_series(lp: &LevelPlan) -> bool {
    1.0 - lp.half_angle_rad.cos() >= SERIES_REACH
}

/// A gather pipeline's variant besides its kernel: schedule, moments, texture source.
pub type Variant = (Schedule, bool, bool);

/// The variants whose small [`KERNEL_POWER_10`] levels run on the [`KERNEL_POWER`] pipeline
/// of the same variant: those of a plan that has both, gathering box averages
/// ([`SharedSeries::share`]), so that it builds one pipeline instead of two. The default bake
/// (the bundled map at 128², from the base) builds three instead of four: 0.310 s against
/// 0.330 s whole process and 0.48 against 0.555 s of CPU (medians of 14 alternating runs).
/// `power_log` skips nothing on lavapipe (a branch's masked lanes still run), so a shared
/// level's taps pay for the logarithm too: with every small level on the full kernel,
/// `bench --source pyramid` at 512² gathered level 1 (1.8e7 taps) in 37–46 ms against
/// 28–33 ms. By moments, the 512² `--max-error 0.005` bake's gathers took 254 ms against
/// 233 ms, which ate the build saved (0.685 s against 0.680 s whole process), so moments
/// variants are not shared. Large levels keep their own variant. A variant once shared stays
/// so for the device's later plans (refinements, a batch's other maps): its pipeline is built.
#[derive(Debug, Default)]
pub struct SharedSeries(Mutex<HashSet<Variant>>);

impl SharedSeries {
    /// The kernel id level `lp` runs in `variant`: [`shader_kernel`]'s, or [`KERNEL_POWER`]
    /// for a small [`KERNEL_POWER_10`] level of a shared variant.
    pub fn kernel(&self, lp: &LevelPlan, variant: Variant) -> u32 {
        let kernel = shader_kernel(lp);
        let shared = || {
            self.0
                .lock()
                .expect("shared series poisoned")
                .contains(&variant)
        };
        if kernel == KERNEL_POWER_10 && lp.level_taps() < SMALL_GATHER_TAPS && shared() {
            KERNEL_POWER
        } else {
            kernel
        }
    }

    /// Shares the variants without moments where `gathers` (each level's kernel id, variant
    /// and expected taps) have a [`KERNEL_POWER`] level and every [`KERNEL_POWER_10`] level is
    /// small. Returns the variants shared.
    pub fn share(&self, gathers: &[(u32, Variant, f64)]) -> Vec<Variant> {
        let has = |k: u32, v: &Variant| gathers.iter().any(|g| g.0 == k && g.1 == *v);
        let small = |v: &Variant| {
            let mut power_10 = gathers
                .iter()
                .filter(|g| g.0 == KERNEL_POWER_10 && g.1 == *v);
            power_10.all(|g| g.2 < SMALL_GATHER_TAPS)
        };
        let mut shared: Vec<Variant> = Vec::new();
        for g in gathers {
            let v = g.1;
            let moments = v.1;
            if g.0 == KERNEL_POWER_10
                && !moments
                && has(KERNEL_POWER, &v)
                && small(&v)
                && !shared.contains(&v)
            {
                shared.push(v);
            }
        }
        self.0
            .lock()
            .expect("shared series poisoned")
            .extend(shared.iter().copied());
        shared
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A variant with both kernels shares where its 10-term levels are small and it gathers
    /// box averages; one with the 10-term kernel alone, a large 10-term level, or moments,
    /// keeps it; the shared variant's small levels then run the full kernel, a large one its
    /// own.
    #[test]
    fn a_plan_with_both_kernels_shares_one_pipeline() {
        let quad: Variant = (Schedule::Quad, false, true);
        let wide: Variant = (Schedule::WideQuad, false, true);
        let texel: Variant = (Schedule::PerTexel, false, true);
        let by_moments: Variant = (Schedule::Quad, true, true);
        let series = SharedSeries::default();
        let shared = series.share(&[
            (KERNEL_POWER_10, quad, 1e7),
            (KERNEL_POWER_10, quad, 2e7),
            (KERNEL_POWER, quad, 1e6),
            (KERNEL_POWER_10, wide, 1e8),
            (KERNEL_POWER, wide, 1e6),
            (KERNEL_POWER_10, texel, 1e6),
            (KERNEL_POWER_10, by_moments, 1e6),
            (KERNEL_POWER, by_moments, 1e6),
        ]);
        assert_eq!(shared, vec![quad]);
        let mut settings = crate::plan::Settings::cmft();
        settings.source = Some(crate::plan::SourcePolicy::Pyramid);
        let plan = crate::plan::Plan::new(256, &settings).unwrap();
        let narrow = plan
            .levels
            .iter()
            .find(|l| shader_kernel(l) == KERNEL_POWER_10)
            .expect("a narrow level");
        assert!(narrow.level_taps() < SMALL_GATHER_TAPS);
        assert_eq!(series.kernel(narrow, quad), KERNEL_POWER);
        assert_eq!(series.kernel(narrow, texel), KERNEL_POWER_10);
        assert_eq!(series.kernel(narrow, by_moments), KERNEL_POWER_10);
        let mut large = narrow.clone();
        large.expected_taps = 2.0 * SMALL_GATHER_TAPS;
        assert!(large.level_taps() >= SMALL_GATHER_TAPS);
        assert_eq!(series.kernel(&large, quad), shader_kernel(&large));
    }
}
