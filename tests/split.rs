//! GGX levels split into a core and a tail from a coarser pyramid level (`plan::split_tail`):
//! the two executors agree on them (a tail gathered at half the level's size among them), and
//! on a sun map the split is closer to the exact bake than the cut cone it replaces, with
//! fewer taps.

mod common;

use cubefilter::gpu::GpuOptions;
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{truncated_cone, truncation_share, LevelPlan, Plan, Settings};
use cubefilter::reference::{self, Walk};
use cubefilter::report::Progress;
use cubefilter::CubeLevel;
use glam::DVec3;

use common::*;

/// City with a 1° sun of 3e4 at face size `n`.
fn city_with_sun(n: u32) -> CubeLevel {
    sun_map("city.exr", n, DVec3::new(0.3, 0.8, -0.5).normalize())
}

/// The ggx preset's first choice under `--max-error 0.01` at face size `n`.
fn first_choice(n: u32) -> Plan {
    let mut settings = Settings::ggx();
    settings.max_error = Some(0.01);
    Plan::first_choice(n, &settings).unwrap()
}

/// `plan` with only `levels` (each gathers from the base's pyramid, so they bake alone).
fn only(plan: &Plan, levels: Vec<LevelPlan>) -> Plan {
    Plan {
        levels,
        ..plan.clone()
    }
}

#[test]
fn gpu_split_bakes_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let base = city_with_sun(256);
    let plan = first_choice(256);
    let split: Vec<LevelPlan> = plan
        .levels
        .iter()
        .filter(|l| l.split.is_some())
        .cloned()
        .collect();
    assert_eq!(split.len(), 2, "levels 1 and 2 split at 256²");
    // Level 1's tail is gathered at half its size and upsampled, level 2's at its own.
    let halved: Vec<bool> = split.iter().map(|l| l.split.unwrap().tail_halved).collect();
    assert_eq!(halved, [true, false]);
    let plan = only(&plan, split);
    let was = gpu.sources_on_host();
    for host_sources in [true, false] {
        gpu.make_sources_on_host(host_sources);
        // Each level's share of its work done only grows, to 1 at most: the core's share,
        // then the tail's.
        let mut fractions: Vec<(u32, f64)> = Vec::new();
        let (g, reports) = gpu
            .bake_with_progress(&base, &plan, &GpuOptions::default(), &mut |p| {
                if let Progress::Work { level, fraction } = p {
                    fractions.push((level, fraction));
                }
            })
            .unwrap();
        for lp in &plan.levels {
            let f: Vec<f64> = fractions
                .iter()
                .filter(|(l, _)| *l == lp.level)
                .map(|p| p.1)
                .collect();
            assert!(f.len() >= 2, "level {}: {f:?}", lp.level);
            assert!(
                f.windows(2).all(|w| w[0] <= w[1]),
                "level {}: {f:?}",
                lp.level
            );
            assert!(
                (f[f.len() - 1] - 1.0).abs() < 1e-9,
                "level {}: {f:?}",
                lp.level
            );
        }
        // Both gathers' taps are counted.
        for (r, lp) in reports.iter().zip(&plan.levels) {
            let expected = lp.level_taps();
            let inside = r.texels_inside as f64;
            assert!(
                inside > 0.7 * expected && inside < 1.3 * expected,
                "level {}: {inside:.3e} taps inside, {expected:.3e} expected",
                lp.level
            );
        }
        let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
        // As the unsplit GGX moments bakes (tests/pyramid.rs): f32 against f64 near the rim.
        assert_cubes_close("gpu-ggx-split", &g, &c, 1e-3, 1e-4, 0.0, 1e-4);
    }
    gpu.make_sources_on_host(was);
}

#[test]
fn a_split_level_errs_less_than_the_cut_cone_with_fewer_taps() {
    let Some(gpu) = gpu() else { return };
    let n = 256;
    let base = city_with_sun(n);
    let plan = first_choice(n);
    let mut exact_settings = Settings::ggx();
    exact_settings.max_error = None;
    let exact_plan = Plan::new(n, &exact_settings.exact()).unwrap();
    let options = GpuOptions::default();
    let share = truncation_share(plan.settings.kernel) * 0.01;
    for lp in plan.levels.iter().filter(|l| l.split.is_some()) {
        let m = lp.level as usize;
        // The cut cone the split replaced: the same source by moments, its cone cut.
        let uncut = plan.level_with_moments(lp.level, lp.source, true);
        let cut = truncated_cone(uncut, share);
        assert!(cut.half_angle_rad < lp.half_angle_rad);
        assert!(lp.expected_taps < 0.8 * cut.expected_taps);
        let bake = |l: &LevelPlan| {
            let (cube, _) = gpu
                .bake(&base, &only(&plan, vec![l.clone()]), &options, &mut |_| {})
                .unwrap();
            cube.levels.into_iter().next().unwrap()
        };
        let (exact, _) = gpu
            .bake(
                &base,
                &only(&exact_plan, vec![exact_plan.levels[m].clone()]),
                &options,
                &mut |_| {},
            )
            .unwrap();
        let exact = &exact.levels[0];
        let split_error = level_metrics(&bake(lp), exact).rel_l1;
        let cut_error = level_metrics(&bake(&cut), exact).rel_l1;
        println!("level {m}: split {split_error:.3e}, cut {cut_error:.3e}");
        assert!(
            split_error < 0.7 * cut_error,
            "level {m}: split {split_error:.3e} against cut {cut_error:.3e}"
        );
    }
}

/// The dry run says which levels are split and where a tail is gathered at half the level's
/// size: at 256² levels 1 (halved) and 2.
#[test]
fn the_dry_run_shows_the_split_levels() {
    let rows = dry_run_rows(&[
        hdri("city.exr").to_str().unwrap(),
        "--size",
        "256",
        "--preset",
        "ggx",
        "--max-error",
        "0.01",
    ]);
    let note = |m: usize| rows[m].join(" ");
    assert!(
        note(1).contains("tail from 32² past 7.2°, gathered at 64² and upsampled"),
        "{}",
        note(1)
    );
    assert!(note(2).contains("tail from 16² past 14.3°)"), "{}", note(2));
    assert!(!note(3).contains("tail"), "{}", note(3));
}
