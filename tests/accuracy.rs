//! Accuracy measured on the scene being baked (`job::accuracy`): the measured error against
//! the true one, `--max-error` holding on scenes with a sun (which the bundled maps lack), the
//! refinement, and the per-level energy and coverage report.

mod common;

use cubefilter::exec::Executor;
use cubefilter::geometry::cube;
use cubefilter::gpu::{Gpu, GpuExecutor};
use cubefilter::job::accuracy::MeasuredProgress;
use cubefilter::job::accuracy::{bake_measured, finer_source, is_approximate, Measured, Sample};
use cubefilter::job::patch::PATCH_MAX_SHARE;
use cubefilter::measure::metrics::level_metrics;
use cubefilter::measure::scenes::add_sun;
use cubefilter::plan::{Fixup, FixupMode, Plan, Settings, Source, SourcePolicy};
use cubefilter::reference::Reference;
use cubefilter::report::{level_source_label, level_warnings, Progress};
use cubefilter::{CubeLevel, Cubemap};
use glam::DVec3;

use common::*;

/// A bundled map with a disc of 3° and 3e3 composited on: at 64² and 128² a moments first
/// choice misses 0.005 on some levels next to it, where a 1° sun of 3e4 it keeps within 0.001
/// on every level at 64² (so that no refinement would run).
fn disc_map(name: &str, n: u32, dir: DVec3) -> CubeLevel {
    let (mut cube, _) = load_cube(&hdri(name), Some(n));
    add_sun(&mut cube, dir.normalize(), 3.0, [3e3, 3e3, 3e3]);
    cube
}

/// forest.exr with the disc low in the west at `n`², and the cmft preset's first five levels
/// held to 0.005: a bake that refines some levels.
fn refining_bake(n: u32) -> (CubeLevel, Settings) {
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    settings.levels = Some(5);
    (
        disc_map("forest.exr", n, DVec3::new(-0.9, 0.15, 0.4)),
        settings,
    )
}

fn exact_bake(executor: &dyn Executor, base: &CubeLevel, settings: &Settings) -> Cubemap {
    let plan = Plan::new(base.face_size, &settings.exact()).unwrap();
    executor.bake(base, &plan, &mut |_| {}).unwrap().0
}

/// Checks a measured bake against the exact one, level by level: every measured level's
/// estimate within a factor 1.5 of its true error (where that is above f32 noise), and with a
/// target, both the bound and the true error within it. Returns the worst true error.
fn check(name: &str, measured: &Measured, exact: &Cubemap, target: Option<f64>) -> f64 {
    let mut worst = 0.0f64;
    for (m, (lp, report)) in measured
        .plan
        .levels
        .iter()
        .zip(&measured.reports)
        .enumerate()
    {
        let truth = level_metrics(&measured.cube.levels[m], &exact.levels[m]).rel_l1;
        worst = worst.max(truth);
        let e = report.measured_error.as_ref();
        println!(
            "{name} level {m} {:?}: true {truth:.3e}, measured {}",
            lp.source,
            e.map_or("-".into(), |e| format!(
                "{:.3e} (bound {:.3e}, {} texels)",
                e.estimate, e.bound, e.samples
            ))
        );
        if is_approximate(lp) {
            let e = e.unwrap_or_else(|| panic!("{name} level {m} was not measured"));
            if truth > 1e-4 {
                let ratio = e.estimate / truth;
                assert!(
                    (1.0 / 1.5..=1.5).contains(&ratio),
                    "{name} level {m}: measured {} vs true {truth}",
                    e.estimate
                );
            }
            if let Some(t) = target {
                assert!(e.bound <= t, "{name} level {m}: bound {} over {t}", e.bound);
            }
        }
        if let Some(t) = target {
            assert!(truth <= t, "{name} level {m}: true error {truth} over {t}");
        }
    }
    worst
}

#[test]
fn max_error_holds_on_sun_maps_and_the_worst_bundled_map() {
    let Some(gpu) = gpu_executor() else { return };
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    let cases = [
        (
            "city + sun",
            sun_map("city.exr", 128, DVec3::new(0.3, 0.8, -0.5)),
        ),
        (
            "forest + low sun",
            sun_map("forest.exr", 128, DVec3::new(-0.9, 0.15, 0.4)),
        ),
        ("warehouse", load_cube(&hdri("warehouse.exr"), Some(128)).0),
    ];
    let mut bought = 0;
    for (name, base) in &cases {
        let measured = bake_measured(&gpu, base, &settings, &mut |_| {}).unwrap();
        let exact = exact_bake(&gpu, base, &settings);
        check(name, &measured, &exact, settings.max_error);
        // A low sun may need the base for most levels; the others keep pyramid levels.
        bought += measured
            .plan
            .levels
            .iter()
            .filter(|l| is_approximate(l))
            .count();
    }
    assert!(bought >= 6, "the target bought nothing");
    // By moments the pyramid keeps a sun where its energy is: the low sun keeps most levels
    // on the pyramid, and the target still holds.
    settings.pyramid_moments = true;
    let (name, base) = &cases[1];
    let measured = bake_measured(&gpu, base, &settings, &mut |_| {}).unwrap();
    let exact = exact_bake(&gpu, base, &settings);
    check(name, &measured, &exact, settings.max_error);
    let kept = measured
        .plan
        .levels
        .iter()
        .filter(|l| is_approximate(l))
        .count();
    assert!(kept >= 4, "{name} by moments: {kept} pyramid levels");
}

#[test]
fn a_patch_keeps_the_promise_at_a_fraction_of_a_whole_refinement() {
    // At 256² level 0 is gathered from P2 moments at 128² and upsampled; the low sun makes it
    // miss 0.005 by a little, in the few tiles around the sun, where both the source and the
    // upsampling err: they are baked again from P1 moments at 256², the rest kept, and the
    // level measured again on a fresh sample holds the target, truly too, for a share of the
    // taps baking it again whole would take.
    let Some(gpu) = gpu_executor() else { return };
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    let base = sun_map("forest.exr", 256, DVec3::new(0.6, 0.15, 0.78));
    // Level 0's reports as each bake made them: the first, then the patch's.
    let mut level0 = Vec::new();
    let measured = bake_measured(&gpu, &base, &settings, &mut |p| {
        if let MeasuredProgress::Bake(Progress::Level(r)) = p {
            if r.level == 0 {
                level0.push(r.clone());
            }
        }
    })
    .unwrap();
    let exact = exact_bake(&gpu, &base, &settings);
    // Every level holds the target, truly and by its bound; the patched one's estimate knows
    // its error.
    for (m, r) in measured.reports.iter().enumerate() {
        let truth = level_metrics(&measured.cube.levels[m], &exact.levels[m]).rel_l1;
        let e = r.measured_error.as_ref().unwrap();
        assert!(
            truth <= 0.005 && e.bound <= 0.005,
            "level {m}: true {truth}, {e:?}"
        );
        if m == 0 {
            let ratio = e.estimate / truth;
            assert!(
                (1.0 / 1.5..=1.5).contains(&ratio),
                "level 0: true {truth}, {e:?}"
            );
        }
    }
    let report = &measured.reports[0];
    let patch = report.patch.as_ref().expect("level 0 was not patched");
    assert!(patch.share < 0.2, "{patch:?}");
    let e = report.measured_error.as_ref().unwrap();
    assert_eq!(e.refined_from, ["P2 moments at 128²"]);
    let whole = measured
        .plan
        .level_with_moments(0, Source::Pyramid(1), true);
    assert_eq!(level_source_label(&whole), patch.source);
    assert_eq!(level0.len(), 2, "level 0 was baked {} times", level0.len());
    let patch_taps = level0[1].texels_inside as f64;
    assert!(
        patch_taps < 0.3 * whole.level_taps(),
        "the patch took {patch_taps:.3e} taps, the whole level {:.3e}",
        whole.level_taps()
    );
    assert_eq!(
        report.texels_inside,
        level0[0].texels_inside + level0[1].texels_inside
    );
}

#[test]
fn the_estimate_knows_the_error_of_a_plain_pyramid_bake() {
    // No target: the default pyramid errs by several per cent next to a sun; the bake
    // reports it, within a factor 1.5.
    let Some(gpu) = gpu_executor() else { return };
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    let base = sun_map("lobby.exr", 128, DVec3::new(0.2, 0.6, 0.77));
    let measured = bake_measured(&gpu, &base, &settings, &mut |_| {}).unwrap();
    let exact = exact_bake(&gpu, &base, &settings);
    let worst = check("lobby + sun, pyramid", &measured, &exact, None);
    assert!(
        worst > 0.01,
        "the sun should make the default pyramid err: {worst}"
    );
}

#[test]
fn wide_levels_measured_in_two_levels_know_their_error() {
    // At 256² the default pyramid bakes the wide levels from 32²: their samples are gathered
    // exactly at a quarter of their draws only, and from the base halved once at every draw
    // (`job::two_level`), for less than the exact sample's taps; each level's estimate is still
    // within a factor 1.5 of its true error.
    let Some(gpu) = gpu_executor() else { return };
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    let base = sun_map("city.exr", 256, DVec3::new(0.5, 0.45, -0.74));
    let measured = bake_measured(&gpu, &base, &settings, &mut |_| {}).unwrap();
    let exact = exact_bake(&gpu, &base, &settings);
    check("city + sun, pyramid", &measured, &exact, None);
    let two_level = measured
        .reports
        .iter()
        .enumerate()
        .filter_map(|(m, r)| Some((m, r.measured_error.as_ref()?)))
        .filter(|(m, e)| {
            let full = e.samples as f64 * measured.plan.exact_level(*m as u32).expected_taps;
            !e.all_texels && e.exact_taps < 0.7 * full
        })
        .count();
    assert!(two_level >= 2, "{two_level} levels measured in two levels");
}

#[test]
fn ggx_max_error_holds_on_a_sun_map() {
    let Some(gpu) = gpu_executor() else { return };
    let mut settings = Settings::ggx();
    settings.max_error = Some(0.01);
    let base = sun_map("venice.exr", 128, DVec3::new(-0.4, 0.7, -0.6));
    let measured = bake_measured(&gpu, &base, &settings, &mut |_| {}).unwrap();
    let exact = exact_bake(&gpu, &base, &settings);
    check("venice + sun, ggx", &measured, &exact, settings.max_error);
}

#[test]
fn the_reference_measures_as_the_gpu_does() {
    // The f64 executor's probes are the same exact gathers: on a small sun map both measure
    // the same errors.
    let base = sun_map("dawn.exr", 32, DVec3::new(0.5, 0.5, 0.7));
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    settings.levels = Some(5);
    let cpu = bake_measured(&Reference::default(), &base, &settings, &mut |_| {}).unwrap();
    let exact = exact_bake(&Reference::default(), &base, &settings);
    check("dawn + sun 32², cpu", &cpu, &exact, None);
    if let Some(gpu) = gpu_executor() {
        let g = bake_measured(&gpu, &base, &settings, &mut |_| {}).unwrap();
        for (a, b) in cpu.reports.iter().zip(&g.reports) {
            if let (Some(a), Some(b)) = (&a.measured_error, &b.measured_error) {
                assert!(
                    (a.estimate - b.estimate).abs() <= 1e-3 * a.estimate + 1e-6,
                    "cpu {a:?} gpu {b:?}"
                );
            }
        }
    }
}

#[test]
fn an_exact_level_measures_zero_and_every_texel_when_small() {
    let base = smooth_cube(16);
    let plan = Plan::new(16, &Settings::cmft()).unwrap();
    let lp = &plan.levels[3];
    let (cube, _) = Reference::default()
        .bake(&base, &plan, &mut |_| {})
        .unwrap();
    let level = &cube.levels[3];
    let sample = Sample::draw(level, lp, 1e9, 1);
    assert_eq!(sample.texels.len(), 6 * 4);
    let exact = sample.values_in(level);
    let e = sample.estimate(level, lp, &exact);
    assert!(e.all_texels && e.estimate == 0.0 && e.bound == 0.0, "{e:?}");
}

#[test]
fn a_sample_finds_a_sun_in_a_dark_level() {
    // One bright texel in a dark 64² level: the sample must hold it, and the error of a level
    // that misses it entirely is estimated at its true value.
    let mut level = CubeLevel::filled(64, [1e-3, 1e-3, 1e-3, 1.0]);
    let sun = level.index(2, 40, 13);
    level.texels[sun] = [1e4, 1e4, 1e4, 1.0];
    let plan = Plan::new(64, &Settings::cmft()).unwrap();
    let sample = Sample::draw(&level, &plan.levels[0], 1e5, 7);
    assert!(sample.texels.contains(&(sun as u32)));
    // The "exact" values: as the level, but the sun missing. The only error is the sun's, so
    // the estimate must be its share of the level's Σ Ω·|value| (what the estimate is relative
    // to), up to one draw of the sun among the draws that fall on it.
    let exact = vec![[1e-3f32; 3]; sample.texels.len()];
    let omega = |i: usize| cube::texel_solid_angle((i % 64) as u32, (i / 64 % 64) as u32, 64);
    let den: f64 = (0..level.texels.len())
        .map(|i| omega(i) * level.texels[i][..3].iter().map(|&v| v as f64).sum::<f64>())
        .sum();
    let want = omega(sun) * 3.0 * (1e4 - 1e-3) / den;
    let e = sample.estimate(&level, &plan.levels[0], &exact);
    assert!((e.estimate / want - 1.0).abs() < 0.01, "{e:?} vs {want}");
    assert!(e.bound >= e.estimate, "{e:?}");
}

#[test]
fn refinement_steps_by_the_error_ratio() {
    // Box → moments at the same pyramid level is expected to cut the error 18×, each pyramid
    // level finer 4×; after level 1 the base.
    let p = Source::Pyramid;
    assert_eq!(finer_source(p(3), false, true, 0.02, 0.005), (p(3), true));
    assert_eq!(finer_source(p(3), false, true, 0.05, 0.005), (p(3), true));
    assert_eq!(finer_source(p(3), false, true, 0.2, 0.005), (p(2), true));
    assert_eq!(
        finer_source(p(3), false, false, 0.015, 0.005),
        (p(2), false)
    );
    assert_eq!(finer_source(p(3), false, false, 0.05, 0.005), (p(1), false));
    assert_eq!(
        finer_source(p(1), true, true, 0.006, 0.005),
        (Source::Base, false)
    );
    assert_eq!(
        finer_source(p(1), false, false, 0.006, 0.005),
        (Source::Base, false)
    );
    assert_eq!(finer_source(p(3), false, true, 1.0, 0.005), (p(1), true));
    assert_eq!(
        finer_source(p(3), false, true, 4.0, 0.005),
        (Source::Base, false)
    );
}

#[test]
fn cubemapgen_small_levels_report_their_unsampled_sphere() {
    let base = smooth_cube_with_sun(32);
    let measured = bake_measured(
        &Reference::default(),
        &base,
        &Settings::cubemapgen(),
        &mut |_| {},
    )
    .unwrap();
    // CubeMapGen's 1° × 2^m cones on 16² … 1² faces reach about a third of the sphere (the
    // cone of one texel's width, clamped, around each texel centre): each such level says so.
    for r in measured.reports.iter().filter(|r| r.face_size <= 16) {
        let u = r.unsampled.unwrap_or(0.0);
        assert!((0.5..0.8).contains(&u), "level {}: unsampled {u}", r.level);
    }
    let warnings = level_warnings(&measured.reports);
    assert_eq!(warnings.len(), 5, "{warnings:?}");
    for r in &measured.reports {
        assert!(r.energy.is_some(), "level {} has no energy", r.level);
    }
    // The cmft schedule's cones cover the sphere at every level.
    let mut cmft = Settings::cmft();
    cmft.levels = Some(6);
    let measured = bake_measured(&Reference::default(), &base, &cmft, &mut |_| {}).unwrap();
    assert!(level_warnings(&measured.reports).is_empty());
}

#[test]
fn refinements_are_announced_and_recorded() {
    // A resolved disc at 64² makes the first choice miss on some levels: each is announced
    // with the source it leaves and the one it goes to, and the report's history says the same.
    use cubefilter::job::accuracy::CheckEvent;
    use cubefilter::report::source_label;
    let (base, settings) = refining_bake(64);
    let mut rounds = Vec::new();
    let mut moves: Vec<(u32, String, String)> = Vec::new();
    let measured = bake_measured(&Reference::default(), &base, &settings, &mut |p| match p {
        MeasuredProgress::Check(CheckEvent::Round { round, .. }) => rounds.push(round),
        MeasuredProgress::Check(CheckEvent::Refine {
            level,
            bound,
            target,
            from,
            to,
            patch_share,
        }) => {
            assert!(bound > target);
            assert!(patch_share.is_none_or(|s| s > 0.0 && s <= PATCH_MAX_SHARE));
            moves.push((level, from.to_string(), to.to_string()));
        }
        MeasuredProgress::Bake(_) => {}
    })
    .unwrap();
    assert!(!moves.is_empty(), "the disc made no level miss");
    assert_eq!(rounds[0], 0);
    for (m, report) in measured.reports.iter().enumerate() {
        let history = report
            .measured_error
            .as_ref()
            .map(|e| e.refined_from.clone())
            .unwrap_or_default();
        let announced: Vec<&(u32, String, String)> =
            moves.iter().filter(|(l, ..)| *l == m as u32).collect();
        let froms: Vec<String> = announced.iter().map(|(_, f, _)| f.clone()).collect();
        assert_eq!(froms, history, "level {m}");
        // The last move names the level's source, or its patch's where it was patched.
        if let Some((_, _, to)) = announced.last() {
            let lp = &measured.plan.levels[m];
            let last = match &report.patch {
                Some(p) => p.source.clone(),
                None => source_label(lp.source, lp.moments),
            };
            assert_eq!(*to, last, "level {m}");
        }
    }
}

#[test]
fn a_pyramid_bake_without_the_check_measures_nothing_and_bakes_the_same() {
    let base = sun_map("city.exr", 64, DVec3::new(0.3, 0.8, -0.5));
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    settings.levels = Some(4);
    let checked = bake_measured(&Reference::default(), &base, &settings, &mut |_| {}).unwrap();
    settings.check_accuracy = false;
    let unchecked = bake_measured(&Reference::default(), &base, &settings, &mut |_| {}).unwrap();
    assert!(checked.reports.iter().any(|r| r.measured_error.is_some()));
    assert!(unchecked.reports.iter().all(|r| r.measured_error.is_none()));
    assert_eq!(unchecked.cost.check_taps, 0.0);
    assert_eq!(checked.cube, unchecked.cube);
    // Without a pyramid source, or with a target to hold, turning the check off is refused.
    settings.source = None;
    assert!(settings.validate().is_err());
    settings.max_error = Some(0.01);
    assert!(settings.validate().is_err());
}

#[test]
fn gpu_probes_match_the_f64_reference_on_every_walk() {
    // The check's exact values on the device against the f64 reference's, texel by texel, on
    // a sun map: narrow cones (one texel per invocation), wide ones (a workgroup's lanes
    // sharing a texel's walk) and cones of 60° and more on a source too small for the wide
    // rule by radius alone (which walked four texels in lockstep before that walk was taken
    // out as slower).
    let Some(gpu) = gpu_executor() else {
        return;
    };
    let base = sun_map("city.exr", 64, DVec3::new(0.3, 0.8, 0.5));
    let plan = Plan::new(64, &Settings::cmft()).unwrap();
    let levels: Vec<_> = (0..plan.levels.len() as u32)
        .map(|m| plan.exact_level(m))
        .collect();
    let degrees: Vec<f64> = levels
        .iter()
        .map(|l| l.half_angle_rad.to_degrees())
        .collect();
    assert!(
        degrees[0] < 10.0 && degrees.iter().any(|&d| d >= 60.0),
        "{degrees:?}"
    );
    let lists: Vec<Vec<u32>> = levels
        .iter()
        .map(|lp| (0..6 * lp.face_size * lp.face_size).step_by(5).collect())
        .collect();
    let probes = probes_of(&levels, &lists);
    let on_gpu = gpu.probe(&base, &probes).unwrap();
    let on_cpu = Reference::default().probe(&base, &probes).unwrap();
    let mut worst = 0.0f64;
    for (k, (g, c)) in on_gpu.iter().zip(&on_cpu).enumerate() {
        assert_eq!(g.len(), lists[k].len());
        for (vg, vc) in g.iter().zip(c) {
            for ch in 0..3 {
                let d = (vg[ch] as f64 - vc[ch] as f64).abs() / (vc[ch] as f64).abs().max(1e-3);
                worst = worst.max(d);
                assert!(
                    d <= 1e-5,
                    "level {k} ({:.1}°): gpu {vg:?} f64 {vc:?}",
                    degrees[k]
                );
            }
        }
    }
    eprintln!("worst relative difference of GPU probes against f64: {worst:.2e}");
}

/// The f64 reference, counting the texels it is asked to gather exactly, per level.
struct CountingProbes {
    inner: Reference,
    probed: std::sync::Mutex<std::collections::HashMap<u32, usize>>,
}

impl Executor for CountingProbes {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(cubefilter::report::Progress),
    ) -> cubefilter::Result<(Cubemap, Vec<cubefilter::report::LevelReport>)> {
        self.inner.bake_with_progress(base, plan, progress)
    }

    fn probe(
        &self,
        base: &CubeLevel,
        probes: &[cubefilter::exec::Probe],
    ) -> cubefilter::Result<Vec<Vec<[f32; 3]>>> {
        let mut probed = self.probed.lock().unwrap();
        for p in probes {
            *probed.entry(p.level.level).or_default() += p.texels.len();
        }
        self.inner.probe(base, probes)
    }

    fn project_sh(&self, level: &CubeLevel, order: u32) -> cubefilter::Result<Vec<[f64; 3]>> {
        self.inner.project_sh(level, order)
    }
}

#[test]
fn a_refined_level_is_measured_again_on_its_first_sample_and_a_patched_one_on_a_fresh_one() {
    // A level baked again whole is measured on the texels of its first sample, whose exact
    // values it already has. A patched level is measured on a fresh sample drawn at the first
    // one's cost (the first chose its tiles, so measuring the patch on it would favour them).
    // Either way each sample's exact gathers run once, and the check's taps count each once.
    // At 128² level 1 is patched from P1 moments; with an edge fixup (whose band a patch
    // would not make) it moves whole from P2 moments to P1 moments instead.
    let (base, settings) = refining_bake(128);
    let mut fixed = settings.clone();
    fixed.fixup = Fixup {
        mode: FixupMode::PullHermite,
        width_texels: 1,
    };
    let (mut patched, mut refined) = (0, 0);
    for settings in [settings, fixed] {
        let counting = CountingProbes {
            inner: Reference::default(),
            probed: Default::default(),
        };
        let measured = bake_measured(&counting, &base, &settings, &mut |_| {}).unwrap();
        assert!(measured.cost.rounds >= 1, "the disc made no level miss");
        let probed = counting.probed.into_inner().unwrap();
        for (m, report) in measured.reports.iter().enumerate() {
            let Some(e) = report.measured_error.as_ref().filter(|e| e.samples > 0) else {
                continue;
            };
            let texels = probed[&(m as u32)];
            if report.patch.is_some() {
                // Two samples: the first and the fresh one the level is measured on.
                assert!(texels > e.samples as usize, "level {m}: {texels} texels");
                patched += 1;
            } else {
                assert_eq!(texels, e.samples as usize, "level {m}");
                refined += usize::from(!e.refined_from.is_empty());
            }
        }
        let taps: f64 = probed
            .iter()
            .map(|(&m, &texels)| texels as f64 * measured.plan.exact_level(m).expected_taps)
            .sum();
        assert!(
            (measured.cost.check_taps - taps).abs() <= 1e-9 * taps,
            "check taps {} against the samples' {taps}",
            measured.cost.check_taps
        );
    }
    assert!(patched > 0, "no level was patched");
    assert!(
        refined > 0,
        "no level was baked again whole and measured again on a pyramid source"
    );
}

/// Gathering a level at half its size per axis and upsampling it errs, against the same gather
/// at its own size, by no more than the model predicts (`upsample_constants`: Catmull-Rom
/// inside the faces, bilinear along their edges), on a sun map at 512², for GGX and
/// cosine-power lobes alike (h/σ 0.44–0.77), and by a share of it that shows the model is not
/// idle; the upsampled level keeps the sun's energy.
#[test]
fn upsampling_errs_within_the_model_on_a_sun_map() {
    let Some(gpu) = gpu_executor() else {
        return;
    };
    let base = sun_map("city.exr", 512, DVec3::new(0.3, 0.8, 0.5));
    for (settings, levels) in [(Settings::ggx(), 2..6u32), (Settings::cmft(), 1..4u32)] {
        let plan = Plan::new(512, &settings).unwrap();
        for m in levels {
            let full = plan.level_with_moments(m, Source::Pyramid(3), true);
            let up = cubefilter::plan::LevelPlan {
                upsample_from: Some(full.face_size / 2),
                ..full.clone()
            };
            let bake = |lp: &cubefilter::plan::LevelPlan| {
                let one = Plan {
                    levels: vec![lp.clone()],
                    ..plan.clone()
                };
                gpu.bake(&base, &one, &mut |_| {})
                    .unwrap()
                    .0
                    .levels
                    .remove(0)
            };
            let (a, b) = (bake(&up), bake(&full));
            assert_eq!(a.face_size, b.face_size);
            let error = level_metrics(&a, &b).rel_l1;
            let model = cubefilter::plan::predicted_upsample_error(&up);
            eprintln!(
                "{:?} level {m} ({}² from {}²): upsampling {error:.2e}, model {model:.2e}",
                settings.kernel,
                full.face_size,
                full.face_size / 2
            );
            assert!(error <= model, "level {m}: {error:.2e} > {model:.2e}");
            assert!(
                error >= 0.02 * model,
                "level {m}: {error:.2e} ≪ {model:.2e}"
            );
            let (ea, eb) = (a.energy(), b.energy());
            for c in 0..3 {
                assert!(
                    (ea[c] / eb[c] - 1.0).abs() < 0.01,
                    "level {m}: {ea:?} {eb:?}"
                );
            }
        }
    }
}

/// The report's device peak is what the bake's buffers and textures held, within the memory
/// plan's bound, beside what the allocator's blocks reserved (at least as much; on lavapipe a
/// 64 MiB block however small the bake, which the plan does not count).
#[test]
fn the_device_peak_is_within_the_plan_and_the_blocks_reserve_more() {
    // A device of its own: the allocator's report covers the whole device, which the other
    // tests here share.
    if gpu_executor().is_none() {
        return;
    }
    let gpu = GpuExecutor {
        gpu: Gpu::new().expect("a second device on the adapter"),
        options: Default::default(),
    };
    let base = sun_map("city.exr", 64, DVec3::new(0.3, 0.8, 0.5));
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    bake_measured(&gpu, &base, &settings, &mut |_| {}).unwrap();
    let plan = Plan::first_choice(64, &settings).unwrap();
    let memory = cubefilter::job::memory::MemoryReport::measure(&gpu, &plan, None);
    let (peak, reserved) = (memory.device_peak_bytes, memory.device_reserved_peak_bytes);
    let (Some(peak), Some(reserved), Some(planned)) = (peak, reserved, memory.device_planned_bytes)
    else {
        panic!("a Vulkan device reports its allocator: {memory:?}");
    };
    assert!(peak > 0 && peak <= planned, "{memory:?}");
    assert!(reserved >= peak, "{memory:?}");
}
