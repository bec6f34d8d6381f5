//! The accuracy check's probes by moments (`Executor::probe` of a level gathered by moments
//! from a pyramid level, the reference `job::two_level` measures a moments level's wide
//! cones with): what a bake of that level gives at the listed texels, on the device and in
//! f64, and the first choice's levels that take one.

mod common;

use cubefilter::exec::{Executor, Probe};
use cubefilter::job::two_level::{moments_references, reference_plan};
use cubefilter::plan::{LevelPlan, Plan, Settings, Source};
use cubefilter::reference::Reference;
use cubefilter::CubeLevel;
use glam::DVec3;

use common::*;

/// Largest relative difference, channel by channel, of `a` against `b` (floored at `floor`).
fn worst_relative(a: &[[f32; 3]], b: &[[f32; 3]], floor: f64) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] as f64, y[c] as f64)))
        .map(|(x, y)| (x - y).abs() / y.abs().max(floor))
        .fold(0.0, f64::max)
}

/// Level `lp` baked alone by `executor` from `base`, at `texels` (RGB).
fn baked_at(
    executor: &dyn Executor,
    base: &CubeLevel,
    plan: &Plan,
    lp: &LevelPlan,
    texels: &[u32],
) -> Vec<[f32; 3]> {
    let alone = Plan {
        levels: vec![lp.clone()],
        ..plan.clone()
    };
    let (cube, _) = executor.bake(base, &alone, &mut |_| {}).unwrap();
    let level = &cube.levels[0];
    texels
        .iter()
        .map(|&t| {
            let v = level.texels[t as usize];
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn probes_by_moments_are_the_moments_bake_at_those_texels() {
    // On a sun map at 64², levels gathered by moments from pyramid levels 1 and 2, narrow and
    // wide: each executor's probe at a list of texels against its own bake of the level
    // there, and the device's probe (from textures and from buffers) against the f64 one.
    let Some(gpu) = gpu_executor() else {
        return;
    };
    let base = sun_map("city.exr", 64, DVec3::new(0.3, 0.8, 0.5));
    let plan = Plan::new(64, &Settings::cmft()).unwrap();
    let cpu = Reference::default();
    let mut compared = 0;
    for m in [1u32, 3, 5] {
        for k in [1u32, 2] {
            let lp = plan.level_with_moments(m, Source::Pyramid(k), true);
            assert!(
                lp.moments && lp.source_size == 64 >> k,
                "level {m} from P{k}"
            );
            if !lp.is_gather_alone() {
                continue;
            }
            let n = lp.face_size;
            let texels: Vec<u32> = (0..6 * n * n).step_by(3).collect();
            let probe = [Probe {
                level: &lp,
                texels: &texels,
            }];
            let on_gpu = gpu.probe(&base, &probe).unwrap().remove(0);
            // Read from the storage buffers, as on an adapter whose textures are too small.
            gpu.gpu.read_sources_from_buffers(true);
            let from_buffers = gpu.probe(&base, &probe).unwrap().remove(0);
            gpu.gpu.read_sources_from_buffers(false);
            assert!(
                worst_relative(&from_buffers, &on_gpu, 1e-3) <= 1e-5,
                "level {m} from P{k}"
            );
            let on_cpu = cpu.probe(&base, &probe).unwrap().remove(0);
            let gpu_bake = baked_at(&gpu, &base, &plan, &lp, &texels);
            let cpu_bake = baked_at(&cpu, &base, &plan, &lp, &texels);
            let own_cpu = worst_relative(&on_cpu, &cpu_bake, 1e-3);
            let own_gpu = worst_relative(&on_gpu, &gpu_bake, 1e-3);
            let across = worst_relative(&on_gpu, &on_cpu, 1e-3);
            eprintln!(
                "level {m} ({:.1}°) from P{k} moments: probe against bake {own_cpu:.1e} (f64), {own_gpu:.1e} (device); device against f64 {across:.1e}",
                lp.half_angle_rad.to_degrees()
            );
            assert!(own_cpu <= 1e-6, "level {m} from P{k}: f64 {own_cpu:.2e}");
            // The device's bake sums its moments in f32 on the device, its probe in f64 on
            // the host: the probe is the f64 bake's, to the gather's rounding.
            assert!(
                across <= 1e-5,
                "level {m} from P{k}: device against f64 {across:.2e}"
            );
            assert!(own_gpu <= 1e-3, "level {m} from P{k}: device {own_gpu:.2e}");
            compared += 1;
        }
    }
    assert!(compared >= 4, "{compared} levels compared");
}

#[test]
fn a_probe_gathers_from_the_base_or_by_moments_from_its_pyramid() {
    // A box pyramid source, a pyramid level the base does not halve to, and a source of
    // another size are refused before any work, on both executors.
    let base = CubeLevel::filled(16, [1.0, 1.0, 1.0, 1.0]);
    let plan = Plan::new(16, &Settings::cmft()).unwrap();
    let by_moments = plan.level_with_moments(2, Source::Pyramid(1), true);
    let boxed = LevelPlan {
        moments: false,
        ..by_moments.clone()
    };
    let too_far = LevelPlan {
        source: Source::Pyramid(5),
        source_size: 0,
        ..by_moments.clone()
    };
    let wrong_size = LevelPlan {
        source_size: 4,
        ..by_moments.clone()
    };
    let texels = [0u32, 7];
    let cpu = Reference::default();
    for lp in [&boxed, &too_far, &wrong_size] {
        let probe = [Probe {
            level: lp,
            texels: &texels,
        }];
        let e = cpu.probe(&base, &probe).unwrap_err().to_string();
        assert!(e.contains("by moments from a pyramid level"), "{e}");
        if let Some(gpu) = gpu_executor() {
            assert!(gpu.probe(&base, &probe).is_err());
        }
    }
    let probe = [Probe {
        level: &by_moments,
        texels: &texels,
    }];
    assert_eq!(cpu.probe(&base, &probe).unwrap()[0].len(), 2);
}

#[test]
fn moments_levels_of_the_first_choice_take_a_reference_by_moments() {
    // Under --max-error the first choice's wide moments levels take their reference by
    // moments (at 256² from pyramid level 1, where a box one would have to be finer than the
    // base), worth at least 4× their own source; and the references the check gathers so
    // are the ones prepared before the bake.
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    for (n, least) in [(256u32, 3usize), (1024, 6)] {
        let plan = Plan::first_choice(n, &settings).unwrap();
        let mut by_moments = Vec::new();
        for m in 0..plan.levels.len() as u32 {
            let exact = plan.exact_level(m);
            let Some((k, r)) = reference_plan(&plan, m, &exact) else {
                continue;
            };
            let baked = &plan.levels[m as usize];
            assert!(baked.moments, "{n}² level {m}");
            assert!(
                r.moments && r.source == Source::Pyramid(k),
                "{n}² level {m}"
            );
            assert_eq!((r.face_size, r.source_size), (exact.face_size, n >> k));
            assert!(r.source_size >= 4 * baked.source_size, "{n}² level {m}");
            assert!(
                r.expected_taps <= exact.expected_taps / 4.0,
                "{n}² level {m}"
            );
            by_moments.push(r);
        }
        assert!(
            by_moments.len() >= least,
            "{n}²: {} references",
            by_moments.len()
        );
        assert_eq!(moments_references(&plan), by_moments, "{n}²");
        // Without the check there is nothing to prepare.
        let mut unchecked = plan.clone();
        unchecked.settings.check_accuracy = false;
        assert!(moments_references(&unchecked).is_empty());
    }
}

#[test]
fn gpu_probes_of_a_few_wide_texels_match_the_f64_reference() {
    // At 512² a wide cone's walk is longer than lavapipe's loop limit lets one dispatch run,
    // so it is cut into runs of source rows, which a probe of a few texels dispatches together
    // (a row of workgroups each, their sums kept apart and added on the host). The values are
    // the f64 reference's all the same.
    let Some(gpu) = gpu_executor() else {
        return;
    };
    let base = sun_map("city.exr", 512, DVec3::new(0.3, 0.8, 0.5));
    let plan = Plan::new(512, &Settings::cmft()).unwrap();
    let levels: Vec<_> = [3u32, 5, 8].map(|m| plan.exact_level(m)).to_vec();
    let lists: Vec<Vec<u32>> = levels
        .iter()
        .map(|lp| {
            let total = 6 * lp.face_size * lp.face_size;
            (0..3)
                .map(|k| (k * total / 3 + total / 7) % total)
                .collect()
        })
        .collect();
    let probes = probes_of(&levels, &lists);
    let on_gpu = gpu.probe(&base, &probes).unwrap();
    let on_cpu = Reference::default().probe(&base, &probes).unwrap();
    for (k, (g, c)) in on_gpu.iter().zip(&on_cpu).enumerate() {
        assert_eq!(g.len(), 3);
        let worst = worst_relative(g, c, 1e-3);
        assert!(worst <= 1e-5, "probe {k}: {worst:.2e}: gpu {g:?} f64 {c:?}");
    }
}
