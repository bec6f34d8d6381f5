//! How a level's gather is scheduled on the device: per texel, 2×2 blocks sharing a walk,
//! or whole workgroups sharing one; and the bounds that split a walk into chunks (lavapipe's
//! loop limit) and submissions (the time budget).

use crate::geometry::cube;
use crate::geometry::region;
use crate::plan::LevelPlan;

/// lavapipe's gallivm ends a workgroup's loops after 65535 iterations in total, silently
/// (LP_MAX_TGSI_LOOP_ITERATIONS: one counter shared by every loop and, as measured here, by
/// all the SIMD batches of a workgroup). The walk's chunks are sized to stay below it.
pub const LAVAPIPE_LOOP_LIMIT: u32 = 65_535;

/// Loop iterations one invocation may spend per chunk on this adapter. On a CPU adapter: the
/// workgroup's share of gallivm's limit, for 64 invocations run in SIMD batches of bits/32
/// lanes, the width read from the adapter name ("llvmpipe (LLVM 15.0.6, 256 bits)"; 128 bits
/// if absent), with a 10 % margin. On a real GPU no such limit exists and the visit budget
/// per submission alone bounds the work.
pub fn loop_budget(info: &wgpu::AdapterInfo) -> u32 {
    if info.device_type != wgpu::DeviceType::Cpu {
        return 1 << 22;
    }
    let bits = info.name.find(" bits").and_then(|end| {
        let head = &info.name[..end];
        let start = head
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1);
        head[start..].parse::<u32>().ok()
    });
    let lanes = bits.map_or(4, |b| (b / 32).clamp(1, 64));
    LAVAPIPE_LOOP_LIMIT / 10 * 9 * lanes / 64
}

/// Invocations per workgroup of each schedule (the loop budget is shared by a workgroup).
pub fn invocations(schedule: Schedule) -> u32 {
    match schedule {
        Schedule::PerTexel | Schedule::Quad => 64,
        Schedule::Wide | Schedule::WideQuad => WIDE_LANES,
    }
}

/// How one level's gather is scheduled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Schedule {
    /// Each output texel walks its own cone (`gather`).
    PerTexel,
    /// A 2×2 block of output texels shares one walk and its loads (`gather_quad`).
    Quad,
    /// A workgroup of WIDE_LANES invocations shares one output texel's walk (`gather_wide`).
    Wide,
    /// A workgroup of WIDE_LANES invocations shares one 2×2 block's walk (`gather_wide_quad`).
    WideQuad,
}

impl Schedule {
    /// How reports and tables name it.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::PerTexel => "texel",
            Schedule::Quad => "quad",
            Schedule::Wide => "wide",
            Schedule::WideQuad => "wide-quad",
        }
    }
}

/// Invocations that share one output texel in `gather_wide`. Keep in sync with shaders/gather.wgsl.
pub const WIDE_LANES: u32 = 8;

/// Taps per output texel from which a level is walked by whole workgroups (`gather_wide`,
/// where `gather_wide_quad` does not apply): rows are then long enough to keep the lanes busy.
pub const WIDE_MIN_TAPS: f64 = 20000.0;

/// Largest output face walked by whole workgroups one texel at a time: with many output
/// texels the 2×2 blocks keep every lane busy already and share their loads (GGX's level 1
/// at 128²: quads ran at 7–9e8 taps/s, wide walks at 2.4e8).
pub const WIDE_MAX_FACE: u32 = 32;

/// Angle from a 2×2 block's centre to its texels, at most: half the diagonal between texel
/// centres, and texels are largest, in angle, at a face's centre. Centres are 2/N apart in
/// the face plane, or up to 2/(N−1) where stretch or warp moves them out to the edges.
pub fn quad_radius_rad(lp: &LevelPlan) -> f64 {
    let n = lp.face_size as f64;
    let spacing = if lp.fixup.mode.direction_mode() != 0 && lp.face_size > 1 {
        2.0 / (n - 1.0)
    } else {
        2.0 / n
    };
    0.5 * std::f64::consts::SQRT_2 * spacing
}

/// Share of a quad walk's taps that fall inside one texel's cone, estimated at a face centre.
pub fn quad_efficiency(lp: &LevelPlan) -> f64 {
    let theta = lp.half_angle_rad;
    (theta / (theta + quad_radius_rad(lp))).powi(2)
}

/// Taps per output texel from which a level's 2×2 blocks are walked by whole workgroups
/// (`gather_wide_quad`). Below it rows are too short for eight lanes, and the many output
/// texels keep the lanes of `gather_quad` busy. Measured on lavapipe, cmft 256² job: levels
/// of 64² to 4² (6800 to 120000 taps per texel) run 1.3–2.4× faster than as quads or wide
/// walks; level 1 at 128² (3000 taps per texel) runs 1.2× slower.
pub const WIDE_QUAD_MIN_TAPS: f64 = 5000.0;

/// Least share of a shared 2×2 walk inside each texel's cone for `gather_wide_quad`, as
/// `quad_efficiency` estimates it (conservatively: at a face centre). Its lanes skip the
/// weights together outside a cone, so waste costs little more than the inside test: on the
/// cmft 256² job level 6 (4², estimate 0.59) keeps 68 % of its visits inside and still ran in
/// 35.8 ms against 47.2 ms as a wide walk (100 %); at 128² level 4 (8², 0.646) in 16.0–16.3 ms
/// against 24.9–25.3 ms wide and 47.6–52.9 ms per texel, level 5 (4², 0.566) in 8.8–9.1 ms
/// against 11.9–12.2 ms wide. A 2² face (about 0.45) runs wide: 16.8 ms against 29.1 ms at 256².
pub const WIDE_QUAD_MIN_EFFICIENCY: f64 = 0.55;

/// Taps per output texel from which a small level that quads do not suit (their shared walk
/// too loose) has its 2×2 blocks walked by whole workgroups even below [`WIDE_QUAD_MIN_TAPS`],
/// rather than per texel: a face of at most [`WIDE_MAX_FACE`]² has few texels to spread over
/// the lanes. The cmft job's level 2 at 128² (32², 1955 taps a texel, quad estimate 0.747)
/// ran in 44.8–44.9 ms so, against 64.0–70.8 ms per texel (58.8–59.7 ms as quads).
pub const WIDE_QUAD_SMALL_FACE_MIN_TAPS: f64 = 1000.0;

/// Taps of a whole level from which a small face takes [`WIDE_QUAD_SMALL_FACE_MIN_TAPS`]:
/// smaller gathers take a few milliseconds whatever their schedule, and a schedule of their
/// own could cost a pipeline more (40–60 ms of lavapipe's CPU to build), as it would the
/// pyramid bake's levels 5–6 (4e5 and 2e5 taps).
pub const WIDE_QUAD_SMALL_FACE_MIN_LEVEL_TAPS: f64 = 1e6;

/// Whether `schedule` can run the level: shared 2×2 walks need a region (not whole faces,
/// not the brute-force walk) and at least a 2² face.
pub fn schedule_applies(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> bool {
    match schedule {
        Schedule::PerTexel | Schedule::Wide => true,
        Schedule::Quad | Schedule::WideQuad => {
            !all_texels
                && lp.face_size >= 2
                && !region::region_cone(lp.half_angle_rad, lp.source_size).whole_faces
        }
    }
}

/// The schedule for a level: `forced` where it applies, else shared 2×2 walks by whole
/// workgroups for wide cones (and for small faces that quads do not suit, see
/// [`WIDE_QUAD_SMALL_FACE_MIN_TAPS`]), wide walks where those do not pay, quads where their
/// shared walk stays tight, per texel otherwise.
pub fn schedule(
    lp: &LevelPlan,
    all_texels: bool,
    min_quad_efficiency: f64,
    forced: Option<Schedule>,
) -> Schedule {
    if let Some(s) = forced.filter(|&s| schedule_applies(lp, all_texels, s)) {
        return s;
    }
    let quads = schedule_applies(lp, all_texels, Schedule::Quad);
    let efficiency = quad_efficiency(lp);
    // Only where the level would run per texel or wide otherwise: a level that quads suit
    // keeps them (and the plan its pipelines).
    let small_face = lp.face_size <= WIDE_MAX_FACE
        && efficiency < min_quad_efficiency
        && lp.expected_taps >= WIDE_QUAD_SMALL_FACE_MIN_TAPS
        && lp.level_taps() >= WIDE_QUAD_SMALL_FACE_MIN_LEVEL_TAPS;
    let wide_quad_taps = lp.expected_taps >= WIDE_QUAD_MIN_TAPS || small_face;
    if quads && wide_quad_taps && efficiency >= WIDE_QUAD_MIN_EFFICIENCY {
        Schedule::WideQuad
    } else if lp.expected_taps >= WIDE_MIN_TAPS && lp.face_size <= WIDE_MAX_FACE {
        Schedule::Wide
    } else if quads && efficiency >= min_quad_efficiency {
        Schedule::Quad
    } else {
        Schedule::PerTexel
    }
}

/// Half-angle of the cone a level's walks cover under `schedule`.
pub fn walk_half_angle(lp: &LevelPlan, schedule: Schedule) -> f64 {
    match schedule {
        Schedule::PerTexel | Schedule::Wide => lp.half_angle_rad,
        Schedule::Quad | Schedule::WideQuad => lp.half_angle_rad + quad_radius_rad(lp),
    }
}

/// Upper bounds on (taps, rows) of any one walk of the level. Taps: texel footprints inside
/// the cone widened by a texel are disjoint, so their count is at most that cone's solid
/// angle over the smallest texel's (a corner texel). Rows: a cone of half-angle θ spans at
/// most 3Nθ + 2 rows of a face (texels shrink at most 3× in angle towards the corners).
pub fn walk_bounds(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> (u64, u32) {
    let n = lp.source_size;
    let all = (6 * (n as u64).pow(2), 6 * n);
    let theta = walk_half_angle(lp, schedule);
    if all_texels || region::region_cone(theta, n).whole_faces {
        return all;
    }
    let widened = (theta + 2.0 / n as f64).min(std::f64::consts::PI);
    let cone = 2.0 * std::f64::consts::PI * (1.0 - widened.cos());
    let taps = (cone / cube::texel_solid_angle(0, 0, n)).ceil() as u64;
    let rows = 6 * ((3.0 * n as f64 * theta + 2.0).ceil().min(n as f64) as u32);
    (taps.min(all.0), rows.min(all.1))
}

/// Estimated texel visits of one walk, for sizing tiles.
pub fn estimated_visits(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> f64 {
    let n = lp.source_size as f64;
    let cone = region::region_cone(lp.half_angle_rad, lp.source_size);
    if all_texels || cone.whole_faces {
        6.0 * n * n
    } else {
        let share = if matches!(schedule, Schedule::Quad | Schedule::WideQuad) {
            quad_efficiency(lp)
        } else {
            1.0
        };
        (1.1 * lp.expected_taps / share).min(6.0 * n * n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Plan, Settings, SourcePolicy};

    fn schedules(size: u32, source: SourcePolicy) -> Vec<Schedule> {
        let mut settings = Settings::cmft();
        settings.source = Some(source);
        let plan = Plan::first_choice(size, &settings).unwrap();
        plan.levels
            .iter()
            .map(|lp| schedule(&lp.gathered(), false, 0.75, None))
            .collect()
    }

    /// The exact cmft bake at 128² (the bundled map's default) walks its small levels that
    /// quads do not suit by whole workgroups in 2×2 blocks, not per texel: levels 2 (32²), 4
    /// (8²) and 5 (4²); a 2² face stays wide. At 256² level 6 (4²) joins them.
    #[test]
    fn small_exact_levels_share_2x2_walks_by_workgroups() {
        use Schedule::*;
        let exact_128 = schedules(128, SourcePolicy::Exact);
        assert_eq!(
            exact_128,
            [Quad, Quad, WideQuad, WideQuad, WideQuad, WideQuad, Wide, Wide]
        );
        let exact_256 = schedules(256, SourcePolicy::Exact);
        assert_eq!(exact_256[6], WideQuad);
        assert_eq!(&exact_256[7..], [Wide, Wide]);
    }

    /// A pyramid bake's small levels (a few 1e5 taps each) keep one schedule for all of them,
    /// so that the bake builds no third gather pipeline.
    #[test]
    fn small_gathers_keep_their_schedule() {
        use Schedule::*;
        let pyramid_256 = schedules(256, SourcePolicy::Pyramid);
        assert_eq!(&pyramid_256[5..], [PerTexel; 4]);
        assert!(pyramid_256[..5].iter().all(|&s| s == Quad));
    }
}
