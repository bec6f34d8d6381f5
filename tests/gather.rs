//! The angular-extent gather: invariants, regions against brute force, GPU against the CPU
//! reference.

mod common;

use cubefilter::geometry::cube;
use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Kernel, LevelPlan, Plan, Schedule, Settings, Source};
use cubefilter::reference::{self, Walk};
use cubefilter::report::LevelReport;
use cubefilter::{CubeLevel, Cubemap};

use common::*;

fn cubemapgen(kernel: Kernel, base: f64, mip: f64) -> Settings {
    let mut s = Settings::cubemapgen();
    s.kernel = kernel;
    s.schedule = Schedule::CubeMapGen {
        base_angle_deg: base,
        mip_angle_deg: mip,
        mip_scale: 2.0,
    };
    s
}

fn all_settings() -> Vec<(String, Settings)> {
    let mut v: Vec<(String, Settings)> =
        [Kernel::Disc, Kernel::Cone, Kernel::Cosine, Kernel::Gaussian]
            .iter()
            .map(|&k| (format!("cubemapgen-{k:?}"), cubemapgen(k, 8.0, 10.0)))
            .collect();
    v.push(("cmft".into(), Settings::cmft()));
    v
}

#[test]
fn constant_environment_stays_constant_cpu() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for n in [1u32, 3, 8] {
        let base = CubeLevel::filled(n, value);
        for (name, s) in all_settings() {
            let plan = Plan::new(n, &s).unwrap();
            let (out, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            for (k, level) in out.levels.iter().enumerate() {
                for t in &level.texels {
                    for ch in 0..3 {
                        let err = (t[ch] - value[ch]).abs() / value[ch];
                        assert!(err < 1e-6, "{name} n={n} level {k}: {t:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn constant_environment_stays_constant_gpu() {
    let Some(gpu) = gpu() else { return };
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for n in [1u32, 3, 8, 32] {
        let base = CubeLevel::filled(n, value);
        for (name, s) in all_settings() {
            let plan = Plan::new(n, &s).unwrap();
            let (out, _) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            for (k, level) in out.levels.iter().enumerate() {
                for t in &level.texels {
                    for ch in 0..3 {
                        let err = (t[ch] - value[ch]).abs() / value[ch];
                        assert!(err < 2e-5, "{name} n={n} level {k}: {t:?}");
                    }
                }
            }
        }
    }
}

/// A one-level plan with an explicit half-angle over a source of size n.
fn single_level(kernel: Kernel, n: u32, half_angle_rad: f64, power: f64) -> LevelPlan {
    let mut s = Settings::cmft();
    s.levels = Some(1);
    let mut lp = Plan::new(n, &s).unwrap().levels.remove(0);
    lp.kernel = kernel;
    lp.half_angle_rad = half_angle_rad;
    lp.requested_half_angle_rad = half_angle_rad;
    lp.cosine_power = power;
    lp.source = Source::Base;
    lp.average_faces = false;
    lp
}

#[test]
fn regions_miss_nothing() {
    // Half-angles from below one texel to a hemisphere, on odd, tiny and power-of-two faces:
    // the region walk must give exactly the brute-force result (same inside texels, same order).
    for n in [1u32, 2, 3, 7, 8, 16, 32] {
        let src = noise_cube(n, n as u64);
        let table = cube::texel_table(n);
        let texel = (1.0 / n as f64).atan();
        let angles = [
            0.3 * texel,
            texel,
            2.5 * texel,
            0.2,
            0.7,
            1.2,
            1.5,
            std::f64::consts::FRAC_PI_2 - 1e-4, // just inside a hemisphere
            std::f64::consts::FRAC_PI_2,
        ];
        for &theta in &angles {
            for kernel in [Kernel::Disc, Kernel::CosinePower] {
                let lp = single_level(kernel, n, theta, 8.0);
                let (regions, rc) = reference::filter_level(&src, &table, &lp, Walk::Regions);
                let (brute, bc) = reference::filter_level(&src, &table, &lp, Walk::AllTexels);
                assert_eq!(
                    rc.inside, bc.inside,
                    "n={n} θ={theta}: regions found {} inside texels, brute force {}",
                    rc.inside, bc.inside
                );
                assert_eq!(regions, brute, "n={n} θ={theta} {kernel:?}");
                assert!(rc.visited <= bc.visited);
            }
        }
    }
}

#[test]
fn regions_are_tight() {
    // The walk must visit little more than the cone (≥ 70 % inside) for cones a few texels wide.
    let n = 64;
    let src = noise_cube(n, 1);
    let table = cube::texel_table(n);
    for theta in [0.1, 0.3, 0.8, 1.3] {
        let lp = single_level(Kernel::Disc, n, theta, 1.0);
        let (_, c) = reference::filter_level(&src, &table, &lp, Walk::Regions);
        let eff = c.inside as f64 / c.visited as f64;
        assert!(
            eff > 0.9,
            "θ={theta}: only {:.1} % of visited texels inside",
            100.0 * eff
        );
    }
}

#[test]
fn gpu_regions_miss_nothing() {
    // Every walk against the brute force (every texel of every face): the cones' regions, and
    // the half-space bound of the walks whose cones reach 90° (GGX's wide levels, the last
    // levels of the others), on every block and single-texel schedule the sizes pick. The same
    // inside taps, and never more visits.
    let Some(gpu) = gpu() else { return };
    for n in [1u32, 2, 3, 7, 16, 32] {
        let base = noise_cube(n, 11 + n as u64);
        for s in [
            cubemapgen(Kernel::Disc, 20.0, 40.0),
            Settings::cmft(),
            Settings::ggx(),
        ] {
            let plan = Plan::new(n, &s).unwrap();
            let regions = GpuOptions::default();
            let brute = GpuOptions {
                all_texels: true,
                ..GpuOptions::default()
            };
            let (a, ra) = gpu.bake(&base, &plan, &regions, &mut |_| {}).unwrap();
            let (b, rb) = gpu.bake(&base, &plan, &brute, &mut |_| {}).unwrap();
            for ((x, y), lp) in ra.iter().zip(&rb).zip(&plan.levels) {
                assert_eq!(x.texels_inside, y.texels_inside, "n={n} level {}", x.level);
                assert!(
                    x.texels_visited <= y.texels_visited,
                    "n={n} level {}",
                    x.level
                );
                // A cone within a degree of 90° (whole faces once inflated or widened for a
                // block) takes the half-space bound: about half of every face, not all of it.
                if lp.half_angle_rad.to_degrees() >= 89.0 {
                    assert!(
                        x.texels_visited as f64 <= 0.75 * y.texels_visited as f64,
                        "n={n} level {}: {} of {} visited",
                        x.level,
                        x.texels_visited,
                        y.texels_visited
                    );
                }
            }
            assert_cubes_close(
                &format!("gpu-regions-vs-brute-{n}"),
                &a,
                &b,
                1e-5,
                1e-9,
                0.0,
                1e-5,
            );
        }
    }
}

/// The GPU's bake within 1e-4 relative + 1e-4 of the level mean of the CPU reference's, per
/// texel, and 2e-5 relative L1; a disc's rim texels can fall either side of the boundary in
/// f32 against f64, so for it 2 % of texels may miss and L1 is held to 2e-3.
fn assert_gpu_matches_cpu(name: &str, kernel: Kernel, gpu: &Cubemap, cpu: &Cubemap) {
    let (allowed, l1) = if kernel == Kernel::Disc {
        (0.02, 2e-3)
    } else {
        (0.0, 2e-5)
    };
    assert_cubes_close(name, gpu, cpu, 1e-4, 1e-4, allowed, l1);
}

/// GPU and CPU see the same inside taps but for the few rim texels f32 and f64 put on
/// different sides of the boundary (1e-3 of the count).
fn assert_inside_close(what: &str, gpu: &LevelReport, cpu: &LevelReport) {
    let d = (gpu.texels_inside as f64 - cpu.texels_inside as f64).abs()
        / (cpu.texels_inside as f64).max(1.0);
    assert!(
        d < 1e-3,
        "{what} level {}: inside counts {} vs {}",
        gpu.level,
        gpu.texels_inside,
        cpu.texels_inside
    );
}

#[test]
fn gpu_matches_cpu_reference_synthetic() {
    let Some(gpu) = gpu() else { return };
    for n in [5u32, 16, 32] {
        let base = smooth_cube_with_sun(n);
        for (name, s) in all_settings() {
            let plan = Plan::new(n, &s).unwrap();
            let (g, gr) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            let (c, cr) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            assert_gpu_matches_cpu(&format!("gpu-vs-cpu-{name}-{n}"), s.kernel, &g, &c);
            for (x, y) in gr.iter().zip(&cr) {
                assert_inside_close(&format!("{name} n={n}"), x, y);
            }
        }
    }
}

#[test]
fn gpu_tap_counts_match_cpu_on_wide_cones() {
    // Wide cones over a 64² source: tens of thousands of taps per texel, enough to trip
    // lavapipe's per-workgroup loop limit if a chunk were sized wrong (sums then silently
    // lose taps). Every level must see exactly the texels the CPU reference sees.
    let Some(gpu) = gpu() else { return };
    let n = 64;
    let base = noise_cube(n, 5);
    let plan = Plan::new(n, &Settings::cmft()).unwrap();
    let (g, gr) = gpu
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap();
    let (c, cr) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    for (x, y) in gr.iter().zip(&cr) {
        let d = (x.texels_inside as f64 - y.texels_inside as f64).abs() / y.texels_inside as f64;
        assert!(
            d < 1e-4,
            "level {} ({}²): GPU saw {} inside texels, CPU {}",
            x.level,
            x.face_size,
            x.texels_inside,
            y.texels_inside
        );
    }
    assert_gpu_matches_cpu("gpu-vs-cpu-wide-64", Kernel::CosinePower, &g, &c);
}

#[test]
fn gpu_matches_cpu_reference_on_real_hdri() {
    // studio.exr: a 3730× light next to DWAB's negative ringing (sanitized to 0), the hardest
    // of the bundled maps for f32 accumulation.
    let Some(gpu) = gpu() else { return };
    let (base, input) = load_cube(&hdri("studio.exr"), Some(24));
    assert!(
        input.sanitize.negative > 0,
        "studio.exr should hold negative texels"
    );
    for (name, s) in all_settings() {
        let plan = Plan::new(base.face_size, &s).unwrap();
        let (g, _) = gpu
            .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
            .unwrap();
        let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
        assert_gpu_matches_cpu(&format!("gpu-vs-cpu-studio-{name}"), s.kernel, &g, &c);
    }
}

#[test]
fn tiny_submission_budget_changes_nothing_but_the_batching() {
    // A 1 ms budget splits every level into many submissions of a few rows each; the per-texel
    // sums do not depend on how output rows are batched, so the result is bit-identical.
    let Some(gpu) = gpu() else { return };
    let base = smooth_cube_with_sun(32);
    let plan = Plan::new(32, &Settings::cmft()).unwrap();
    let (a, _) = gpu
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap();
    let tight = GpuOptions {
        max_ms_per_submit: 1.0,
        max_visits_per_submit: 2e5,
        ..GpuOptions::default()
    };
    let (b, rb) = gpu.bake(&base, &plan, &tight, &mut |_| {}).unwrap();
    assert_eq!(a, b);
    assert!(rb.iter().all(|r| r.texels_inside > 0));
}

#[test]
fn cmft_exclude_base_copies_level_zero() {
    let base = smooth_cube_with_sun(16);
    let mut s = Settings::cmft();
    s.exclude_base = true;
    let plan = Plan::new(16, &s).unwrap();
    assert!(plan.levels[0].copy_source && !plan.levels[1].copy_source);
    let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    assert_eq!(c.levels[0].texels, base.texels);
    // The other levels are those of the plain cmft schedule.
    let (plain, _) = reference::bake(
        &base,
        &Plan::new(16, &Settings::cmft()).unwrap(),
        Walk::Regions,
        &mut |_| {},
    );
    assert_eq!(c.levels[1..], plain.levels[1..]);
    if let Some(gpu) = gpu() {
        let (g, _) = gpu
            .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
            .unwrap();
        assert_eq!(g.levels[0].texels, base.texels);
    }
}

#[test]
fn every_schedule_matches_cpu() {
    // The four walks of the gather (per texel, 2×2 blocks, and both shared by a workgroup)
    // sum the same taps: each, forced on every level it can run, must match the reference.
    use cubefilter::gpu::schedule::{self as gather, Schedule};
    let Some(gpu) = gpu() else { return };
    let n = 32;
    let base = smooth_cube_with_sun(n);
    for (name, s) in [
        ("cmft", Settings::cmft()),
        ("gaussian", cubemapgen(Kernel::Gaussian, 8.0, 10.0)),
    ] {
        let plan = Plan::new(n, &s).unwrap();
        let (c, cr) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
        for schedule in [
            Schedule::PerTexel,
            Schedule::Quad,
            Schedule::Wide,
            Schedule::WideQuad,
        ] {
            let options = GpuOptions {
                schedule: Some(schedule),
                ..GpuOptions::default()
            };
            let (g, gr) = gpu.bake(&base, &plan, &options, &mut |_| {}).unwrap();
            let what = format!("{name}-{}", schedule.name());
            assert_gpu_matches_cpu(&format!("schedule-{what}"), s.kernel, &g, &c);
            for ((x, y), lp) in gr.iter().zip(&cr).zip(&plan.levels) {
                if gather::schedule_applies(lp, false, schedule) {
                    assert_eq!(
                        x.schedule,
                        Some(schedule.name()),
                        "{what} level {}",
                        x.level
                    );
                }
                assert_inside_close(&what, x, y);
            }
        }
    }
}

#[test]
fn mirror_walks_match_direct_walks() {
    // A block level's faces gathered from their top-left quarters' walks (one weight for a texel
    // and its images under x → −x, y → −y and both: `FLAG_MIRROR`, `FLAG_MIRROR_Y`) against
    // every texel walking its own cone: the same taps, summed in another order. On a
    // power-of-two face the images' coordinates are exact, so every texel visits and takes in
    // the same taps; on 20² (a multiple of four, not of two's powers) a rim texel may fall the
    // other side in f32.
    use cubefilter::gpu::schedule::Schedule;
    let Some(gpu) = gpu() else { return };
    for n in [32u32, 20] {
        let base = smooth_cube_with_sun(n);
        for (name, s) in [
            ("cmft", Settings::cmft()),
            ("ggx", Settings::ggx()),
            ("cone", cubemapgen(Kernel::Cone, 8.0, 10.0)),
        ] {
            let plan = Plan::new(n, &s).unwrap();
            for schedule in [Schedule::Quad, Schedule::WideQuad] {
                let bake = |mirror: bool| {
                    let options = GpuOptions {
                        schedule: Some(schedule),
                        mirror,
                        ..GpuOptions::default()
                    };
                    gpu.bake(&base, &plan, &options, &mut |_| {}).unwrap()
                };
                let ((m, mr), (d, dr)) = (bake(true), bake(false));
                let what = format!("mirror-{name}-{n}-{}", schedule.name());
                let off = if n.is_power_of_two() { 0.0 } else { 0.01 };
                assert_cubes_close(&what, &m, &d, 2e-6, 1e-7, off, 1e-6);
                // The images sum in another order, so some texels differ in their last bits:
                // were none to, no level would have walked mirrored. (GGX at 20² gathers only
                // 10², 5², … faces, none a multiple of four: there none does.)
                let mirrored = plan
                    .levels
                    .iter()
                    .any(|lp| !lp.copy_source && lp.face_size.is_multiple_of(4));
                let differ = m
                    .levels
                    .iter()
                    .zip(&d.levels)
                    .any(|(a, b)| a.texels != b.texels);
                assert_eq!(differ, mirrored, "{what}: whether the mirror walks ran");
                for (x, y) in mr.iter().zip(&dr) {
                    assert_eq!(
                        x.texels_visited, y.texels_visited,
                        "{what} level {}",
                        x.level
                    );
                    if n.is_power_of_two() {
                        assert_eq!(x.texels_inside, y.texels_inside, "{what} level {}", x.level);
                    } else {
                        assert_inside_close(&what, x, y);
                    }
                }
            }
        }
    }
}

#[test]
fn a_patch_gathers_its_tiles_as_the_whole_level_does() {
    // A patched level (the accuracy check's refinement of the tiles that hold its error)
    // gathers only its tiles, each texel exactly as the whole level's gather makes it: the
    // pieces start on even rows and columns, so they walk the same 2×2 blocks. On every GPU
    // schedule and the CPU reference, odd faces (whose last tiles are cut) and moments levels.
    use cubefilter::plan::SourcePolicy;
    for n in [40u32, 37] {
        let base = smooth_cube_with_sun(n);
        let mut pyramid = Settings::cmft();
        pyramid.source = Some(SourcePolicy::Pyramid);
        pyramid.pyramid_moments = true;
        for (name, s) in [("cmft", Settings::cmft()), ("moments", pyramid)] {
            let plan = Plan::new(n, &s).unwrap();
            let patched = patched_plan(&plan);
            let (whole, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            let (part, _) = reference::bake(&base, &patched, Walk::Regions, &mut |_| {});
            assert_patch_matches(&format!("cpu {name} {n}²"), &patched, &part, &whole);
            let Some(gpu) = gpu() else { continue };
            for schedule in EVERY_SCHEDULE {
                let options = GpuOptions {
                    schedule,
                    ..GpuOptions::default()
                };
                let (whole, all) = gpu.bake(&base, &plan, &options, &mut |_| {}).unwrap();
                let (part, some) = gpu.bake(&base, &patched, &options, &mut |_| {}).unwrap();
                let what = format!("gpu {name} {n}² {schedule:?}");
                assert_patch_matches(&what, &patched, &part, &whole);
                // A patch visits only its tiles' share of its level's texels.
                for ((lp, a), s) in patched.levels.iter().zip(&all).zip(&some) {
                    if lp.tiles.is_some() {
                        assert!(
                            0 < s.texels_visited && s.texels_visited < a.texels_visited,
                            "{what} level {}",
                            lp.level
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn bad_tiles_are_refused_before_anything_is_baked() {
    // A plan from the library may list any tiles: out of range, unsorted, of side 0, or on a
    // level whose fixup, mean of six or upsampling would read the texels a patch leaves out. Each is an
    // error on both executors, naming the level.
    use cubefilter::exec::Executor;
    use cubefilter::plan::{Fixup, FixupMode, Tiles};
    let n = 16;
    let base = smooth_cube_with_sun(n);
    let plan = Plan::new(n, &Settings::cmft()).unwrap();
    let with = |m: usize, tiles: Tiles, fixup: Option<Fixup>| {
        let mut p = plan.clone();
        p.levels[m].tiles = Some(tiles);
        if let Some(f) = fixup {
            p.levels[m].fixup = f;
        }
        p
    };
    let tiles = |size: u32, list: Vec<u32>| Tiles { size, list };
    let pull = Fixup {
        mode: FixupMode::PullHermite,
        width_texels: 1,
    };
    let last = plan.levels.len() - 1;
    let cases = [
        ("side 0", with(0, tiles(0, vec![0]), None)),
        ("out of range", with(0, tiles(8, vec![0, 24]), None)),
        ("unsorted", with(0, tiles(8, vec![3, 1]), None)),
        ("repeated", with(0, tiles(8, vec![1, 1]), None)),
        ("edge fixup", with(0, tiles(8, vec![1]), Some(pull))),
        ("mean of six", with(last, tiles(8, vec![0]), None)),
        ("upsampled", {
            let mut p = with(0, tiles(8, vec![1]), None);
            p.levels[0].upsample_from = Some(n / 2);
            p
        }),
    ];
    let reference = cubefilter::reference::Reference::default();
    let gpu = gpu_executor();
    for (what, plan) in &cases {
        let mut executors: Vec<&dyn Executor> = vec![&reference];
        if let Some(g) = &gpu {
            executors.push(g);
        }
        for e in executors {
            let err = e.bake(&base, plan, &mut |_| {}).map(|_| ()).unwrap_err();
            assert!(
                err.to_string().contains("lists tiles"),
                "{what} on {}: {err}",
                e.name()
            );
        }
    }
    // A valid patch of the same plan bakes.
    reference
        .bake(&base, &with(0, tiles(8, vec![1, 5]), None), &mut |_| {})
        .unwrap();
}
