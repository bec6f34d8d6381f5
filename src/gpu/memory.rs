//! Device memory a bake needs, planned from the plan alone before anything is allocated.

use crate::geometry::cube::FACES;
use crate::plan::{Plan, Source};
use crate::{Error, Result};

/// Device memory a bake needs, planned before anything is allocated (RGBA f32 texels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MemoryPlan {
    /// Everything alive at the peak, an upper bound: base, pyramid and its moments,
    /// solid-angle-weighted sources and their texture copies (src/gpu/source_texture.rs),
    /// solid-angle tables, kept chain levels, and the largest gathered level's output, partial
    /// sums, readback copy and tap counts (or a copied level's upload and readback); or, where
    /// larger, what the accuracy check holds after the bake.
    pub peak_bytes: u64,
    /// The largest single buffer (a full-resolution level).
    pub largest_buffer_bytes: u64,
}

/// Largest gathered level whose texels and tap counts are read behind its gather (the walk
/// goes on to the next level's meanwhile): 8 MiB, a 256² level.
pub const QUEUED_READ_BYTES: u64 = 8 << 20;

impl MemoryPlan {
    /// The memory `plan` needs on the device.
    pub fn new(plan: &Plan) -> MemoryPlan {
        let level_bytes = |n: u32| 16 * FACES as u64 * (n as u64).pow(2);
        let base = level_bytes(plan.base_size);
        let depth = plan
            .levels
            .iter()
            .filter_map(|l| {
                if let Source::Pyramid(p) = l.source {
                    Some(p)
                } else {
                    None
                }
            })
            .max()
            .unwrap_or(0);
        let pyramid: u64 = (1..=depth).map(|p| level_bytes(plan.base_size >> p)).sum();
        // Energy moments of every pyramid level and what the gather reads of them (in a buffer
        // and a texture), where a level uses them; the base's own only where a level gathers
        // pyramid level 0 by moments (level 1's are summed from the base directly).
        let moments_of_base = plan
            .levels
            .iter()
            .any(|l| l.moments && l.source == Source::Pyramid(0));
        let moments = if plan.levels.iter().any(|l| l.moments) {
            3 * pyramid + if moments_of_base { 3 * base } else { 0 }
        } else {
            0
        };
        // Copied levels weight nothing and gather nothing.
        let gathered: Vec<&crate::plan::LevelPlan> =
            plan.levels.iter().filter(|l| !l.copy_source).collect();
        let mut sources: Vec<u32> = gathered.iter().map(|l| l.source_size).collect();
        sources.sort_unstable();
        sources.dedup();
        // A weighted copy, its texture copy and a solid-angle table (an f32 per texel, a quarter
        // of a level) per source size.
        let weighted_and_tables: u64 = sources
            .iter()
            .map(|&n| 2 * level_bytes(n) + level_bytes(n) / 4)
            .sum();
        let chain: u64 = plan
            .levels
            .iter()
            .filter(|l| {
                plan.levels
                    .iter()
                    .any(|m| m.source == Source::Level(l.level))
            })
            .map(|l| level_bytes(l.face_size))
            .sum();
        let largest = |levels: &mut dyn Iterator<Item = &crate::plan::LevelPlan>| {
            levels.map(|l| level_bytes(l.face_size)).max().unwrap_or(0)
        };
        let largest_output = largest(&mut plan.levels.iter());
        // A gathered level: output, partial sums and readback copy, and its tap counts (8 bytes
        // a texel, and their readback copy). A copied one: its upload and readback copy.
        let largest_gathered = largest(&mut gathered.iter().copied());
        let largest_copy = largest(&mut plan.levels.iter().filter(|l| l.copy_source));
        // While a level is read, the next one's gather is in flight with its read queued behind
        // it (a level gathered at most QUEUED_READ_BYTES large, at its gathered size: output,
        // staging copy, and its tap counts and their copy).
        let in_flight = 3 * gathered
            .iter()
            .map(|l| level_bytes(l.gathered().face_size))
            .filter(|&b| b <= QUEUED_READ_BYTES)
            .max()
            .unwrap_or(0);
        let outputs = (4 * largest_gathered).max(2 * largest_copy) + in_flight;
        let bake = base + pyramid + moments + weighted_and_tables + chain + outputs;
        // The accuracy check runs after the bake's buffers are gone: the base, its weighted
        // copy and that copy's texture per solid-angle weighting of the checked levels, and
        // the solid-angle tables the device keeps from the bake, the base's and the pyramid's
        // (the probes' own lists and values are small).
        let checked: Vec<&crate::plan::LevelPlan> = gathered
            .iter()
            .copied()
            .filter(|l| plan.settings.check_accuracy && matches!(l.source, Source::Pyramid(_)))
            .collect();
        let weightings = [true, false]
            .iter()
            .filter(|&&w| checked.iter().any(|l| l.solid_angle_weighting == w))
            .count() as u64;
        let check = if checked.is_empty() {
            0
        } else {
            base + 2 * weightings * base + (base + pyramid) / 4
        };
        MemoryPlan {
            peak_bytes: bake.max(check),
            largest_buffer_bytes: base.max(largest_output),
        }
    }

    /// Fails with an actionable message when a buffer would exceed `max_buffer_bytes`.
    pub fn check(&self, max_buffer_bytes: u64, adapter: &str) -> Result<()> {
        if self.largest_buffer_bytes > max_buffer_bytes {
            let mib = |b: u64| b as f64 / 1048576.0;
            // The largest power-of-two face size whose level fits: 16 · 6 · N² ≤ max.
            let fits = ((max_buffer_bytes / 96) as f64).sqrt().floor() as u64;
            let fits = if fits == 0 { 0 } else { 1u64 << fits.ilog2() };
            return Err(Error::Gpu(format!(
                "this bake needs {:.0} MiB buffers ({:.0} MiB in all) but {adapter} allows {:.0} MiB per buffer: use --size {} or less, or --backend cpu",
                mib(self.largest_buffer_bytes),
                mib(self.peak_bytes),
                mib(max_buffer_bytes),
                fits
            )));
        }
        Ok(())
    }
}

impl std::fmt::Display for MemoryPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mib = |b: u64| b as f64 / 1048576.0;
        write!(
            f,
            "device memory: {:.0} MiB at the peak, largest buffer {:.0} MiB",
            mib(self.peak_bytes),
            mib(self.largest_buffer_bytes)
        )
    }
}
