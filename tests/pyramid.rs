//! The pyramid source policy (issue 4): the 2×2 solid-angle-weighted reduction, GPU pyramid
//! bakes against the CPU reference, what the plan picks, and the error model and `max_error`
//! budget against measurement on real maps.

mod common;

use cubefilter::geometry::cube;
use cubefilter::gpu::GpuOptions;
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{Plan, Settings, Source, SourcePolicy, MIN_PYRAMID_FACE};
use cubefilter::reference::reduce::{pyramid, reduce};
use cubefilter::reference::{self, Walk};
use cubefilter::{CubeLevel, Cubemap};
use glam::DVec3;

use common::*;

/// Σ Ω·|value|·2⁻²⁴ per channel: how far rounding every texel of `level` to f32 can move its
/// energy.
fn f32_rounding_bound(level: &CubeLevel) -> [f64; 3] {
    let n = level.face_size;
    let mut e = [0.0f64; 3];
    for (i, t) in level.texels.iter().enumerate() {
        let rem = (i % (n * n) as usize) as u32;
        let w = cube::texel_solid_angle(rem % n, rem / n, n);
        for ch in 0..3 {
            e[ch] += w * (t[ch] as f64).abs() * 2f64.powi(-24);
        }
    }
    e
}

fn pyramid_settings(k: f64) -> Settings {
    let mut s = Settings::cmft();
    s.source = Some(SourcePolicy::Pyramid);
    s.min_kernel_texels = k;
    s
}

fn exact_settings() -> Settings {
    let mut s = Settings::cmft();
    s.source = Some(SourcePolicy::Exact);
    s
}

/// An HDRI of tests/data at `size`².
fn load(name: &str, size: u32) -> CubeLevel {
    load_cube(&hdri(name), Some(size)).0
}

fn cpu_bake(base: &CubeLevel, plan: &Plan) -> Cubemap {
    reference::bake(base, plan, Walk::Regions, &mut |_| {}).0
}

fn pyramid_levels(plan: &Plan) -> usize {
    plan.levels
        .iter()
        .filter(|l| matches!(l.source, Source::Pyramid(_)))
        .count()
}

// ---------------------------------------------------------------------------------------------
// The reduction

#[test]
fn reduce_keeps_a_constant_constant() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for n in [2u32, 4, 6, 10, 64] {
        let parent = reduce(&CubeLevel::filled(n, value));
        assert_eq!(parent, CubeLevel::filled(n / 2, value), "{n}² → {}²", n / 2);
    }
    let levels = pyramid(&CubeLevel::filled(64, value), 6);
    assert_eq!(levels.len(), 7);
    for (p, level) in levels.iter().enumerate() {
        assert_eq!(
            *level,
            CubeLevel::filled(64 >> p, value),
            "pyramid level {p}"
        );
    }
}

#[test]
fn reduce_preserves_energy() {
    // A parent's footprint is the union of its four children's, so Σ Ω·value is unchanged
    // exactly, up to the parents' rounding to f32 (each ≤ 2⁻²⁴ relative). Where the parents are
    // exact in f32 (children constant per 2×2 block), the energy must agree to f64 rounding.
    let n = 64;
    let blocky = CubeLevel::from_fn(n, |f, x, y| {
        let k = ((f as u64 * 64 + (y / 2) as u64) * 64 + (x / 2) as u64) * 3;
        let c = |ch: u64| (10f64.powf(-3.0 + 6.0 * hash01(k + ch))) as f32;
        [c(0), c(1), c(2), 1.0]
    });
    let parent = reduce(&blocky);
    let (e0, e1) = (blocky.energy(), parent.energy());
    let mut worst_blocky = 0.0f64;
    for ch in 0..3 {
        let rel = (e1[ch] / e0[ch] - 1.0).abs();
        worst_blocky = worst_blocky.max(rel);
        assert!(rel < 1e-12, "block-constant {n}²: energy moved by {rel:e}");
    }
    for (i, t) in parent.texels.iter().enumerate() {
        let (face, rem) = (i / 32 / 32, (i % (32 * 32)) as u32);
        assert_eq!(
            *t,
            blocky.get(face, 2 * (rem % 32), 2 * (rem / 32)),
            "parent {i}"
        );
    }

    // Independent texels: the energy moves by no more than the parents' f32 rounding, and each
    // parent is the f64 Ω-weighted mean of its children to within half an f32 ulp.
    let mut worst_noise = 0.0f64;
    let mut worst_of_bound = 0.0f64;
    for (what, child) in [
        ("noise", noise_cube(n, 3)),
        ("sun", smooth_cube_with_sun(n)),
    ] {
        let levels = pyramid(&child, 6);
        for pair in levels.windows(2) {
            let (c, p) = (&pair[0], &pair[1]);
            let m = c.face_size;
            let (e0, e1, bound) = (c.energy(), p.energy(), f32_rounding_bound(p));
            for ch in 0..3 {
                let d = (e1[ch] - e0[ch]).abs();
                assert!(
                    d <= bound[ch],
                    "{what} {m}² → {}²: energy moved by {d:e}, more than f32 rounding allows ({:e})",
                    m / 2,
                    bound[ch]
                );
                worst_noise = worst_noise.max(d / e0[ch]);
                worst_of_bound = worst_of_bound.max(d / bound[ch]);
            }
            for face in 0..6 {
                for y in 0..m / 2 {
                    for x in 0..m / 2 {
                        let (mut sum, mut weight) = ([0.0f64; 3], 0.0f64);
                        for (cx, cy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            let (cx, cy) = (2 * x + cx, 2 * y + cy);
                            let w = cube::texel_solid_angle(cx, cy, m);
                            let v = c.get(face, cx, cy);
                            for ch in 0..3 {
                                sum[ch] += w * v[ch] as f64;
                            }
                            weight += w;
                        }
                        let got = p.get(face, x, y);
                        for ch in 0..3 {
                            let want = sum[ch] / weight;
                            let err = (got[ch] as f64 - want).abs();
                            assert!(
                                err <= want * 2f64.powi(-24) * 1.0000001,
                                "{what} {m}² face {face} ({x}, {y}): {} vs {want}",
                                got[ch]
                            );
                        }
                    }
                }
            }
            assert_eq!(
                p.texels.iter().map(|t| t[3]).sum::<f32>(),
                p.texels.len() as f32
            );
        }
    }
    println!(
        "reduce: energy kept to {worst_blocky:.1e} (f64) where the parents are exact in f32; \
         to {worst_noise:.1e} relative ({:.0} % of the f32 rounding bound) on noise and a sun",
        100.0 * worst_of_bound
    );
}

// ---------------------------------------------------------------------------------------------
// GPU pyramid bakes against the CPU reference

#[test]
fn gpu_pyramid_bakes_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let cases = [
        ("noise-64", noise_cube(64, 21)),
        ("noise-128", noise_cube(128, 22)),
        ("bridge-64", load("bridge.exr", 64)),
    ];
    for (name, base) in cases {
        for (k, moments) in [
            (0.7, false),
            (1.0, false),
            (2.0, false),
            (0.7, true),
            (1.0, true),
            (2.0, true),
        ] {
            let mut s = pyramid_settings(k);
            s.pyramid_moments = moments;
            let plan = Plan::new(base.face_size, &s).unwrap();
            let name = format!("{name}{}", if moments { "-moments" } else { "" });
            assert!(pyramid_levels(&plan) > 0, "{name} K={k}: no pyramid level");
            let (g, reports) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            let (c, cpu_reports) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            for (x, y) in reports.iter().zip(&cpu_reports) {
                assert_eq!(x.source, y.source);
                let d = (x.texels_inside as f64 - y.texels_inside as f64).abs()
                    / y.texels_inside.max(1) as f64;
                assert!(
                    d < 1e-4,
                    "{name} K={k} level {}: inside counts {} vs {}",
                    x.level,
                    x.texels_inside,
                    y.texels_inside
                );
            }
            let worst = g
                .levels
                .iter()
                .zip(&c.levels)
                .map(|(a, e)| compare_level(a, e, 1e-4, 1e-4).rel_l1)
                .fold(0.0f64, f64::max);
            println!(
                "{name} K={k}: {} of {} levels from the pyramid, GPU vs CPU worst level rel L1 {worst:.2e}",
                pyramid_levels(&plan),
                plan.levels.len()
            );
            // By moments, the spread v = 1 − |Σ L·Ω·d|/Σ L·Ω cancels in f32 to ~1e-7 absolute
            // and the lobe exponent n·v magnifies that near the rim (n up to 2049): per texel
            // within 1e-3 relative, L1 within 1e-4 (the pyramid's own error against exact is
            // 10–100× larger). Box averages: as every other gather.
            let (rel, l1) = if moments { (1e-3, 1e-4) } else { (1e-4, 2e-5) };
            assert_cubes_close(
                &format!("gpu-pyramid-{name}-K{k}"),
                &g,
                &c,
                rel,
                1e-4,
                0.0,
                l1,
            );
        }
    }
}

/// Where a bake makes its sources on the host (`Gpu::sources_on_host`, a CPU adapter's default:
/// the pyramid and its moments in f64, each source weighed as the weight pass weighs it) and
/// where the device's reduce, moments and weight passes make them (in f32), the bakes agree:
/// from the base bit for bit, from box averages to f32 rounding, by moments within what the
/// f32 spread's cancellation allows (`gpu_pyramid_bakes_match_cpu`).
#[test]
fn host_and_device_sources_bake_alike() {
    use std::sync::OnceLock;
    let Some(shared) = gpu() else { return };
    static DEVICES: OnceLock<(cubefilter::gpu::Gpu, cubefilter::gpu::Gpu)> = OnceLock::new();
    let (host, device) = DEVICES.get_or_init(|| {
        let host = cubefilter::gpu::Gpu::new().expect("a second device on the adapter");
        host.make_sources_on_host(true);
        let device = cubefilter::gpu::Gpu::new().expect("a third device on the adapter");
        device.make_sources_on_host(false);
        (host, device)
    });
    assert!(host.sources_on_host() && !device.sources_on_host());
    let cpu_adapter = shared.adapter_info.device_type == wgpu::DeviceType::Cpu;
    assert_eq!(
        shared.sources_on_host(),
        cpu_adapter,
        "the default follows the adapter"
    );
    let base = load("bridge.exr", 64);
    let mut moments = pyramid_settings(0.7);
    moments.pyramid_moments = true;
    let cases = [
        ("exact", exact_settings(), None),
        ("pyramid", pyramid_settings(0.7), Some((2e-6, 2e-7))),
        ("pyramid moments", moments, Some((1e-3, 1e-4))),
    ];
    for (what, s, tolerance) in cases {
        let plan = Plan::new(base.face_size, &s).unwrap();
        let bake = |g: &cubefilter::gpu::Gpu| {
            g.bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap()
                .0
        };
        let (on_host, on_device) = (bake(host), bake(device));
        match tolerance {
            None => assert!(on_host == on_device, "{what}: not the same bits"),
            Some((rel, l1)) => {
                assert!(
                    on_host != on_device,
                    "{what}: the same bits, so one path twice?"
                );
                assert_cubes_close(what, &on_host, &on_device, rel, 1e-6, 0.0, l1);
            }
        }
    }
}

/// Where the sources are made on the host, a bake shares its base's pyramid and moments with
/// the probes that follow it (`Executor::bake_sharing`, `probe_sharing`: the accuracy check's
/// references by moments), and the probes read the same values as from a pyramid of their
/// own.
#[test]
fn probes_read_the_pyramid_their_bake_made() {
    use cubefilter::exec::{Executor, Probe};
    use cubefilter::geometry::pyramid::HostPyramid;
    let Some(executor) = gpu_executor() else {
        return;
    };
    executor.gpu.make_sources_on_host(true);
    let base = load("bridge.exr", 64);
    let mut s = pyramid_settings(0.7);
    s.pyramid_moments = true;
    let plan = Plan::new(base.face_size, &s).unwrap();
    let mut host = HostPyramid::default();
    executor
        .bake_sharing(&base, &plan, &mut host, &mut |_| {})
        .unwrap();
    let made = host.levels_with_moments();
    assert!(!made.is_empty(), "the bake made no moments on the host");
    let m = plan
        .levels
        .iter()
        .find(|l| l.moments)
        .expect("a level by moments")
        .level;
    let Source::Pyramid(k) = plan.levels[m as usize].source else {
        panic!("level {m} is not from the pyramid");
    };
    assert!(made.contains(&k), "{made:?} lacks P{k}");
    let reference = plan.level_with_moments(m, Source::Pyramid(k), true);
    let texels: Vec<u32> = (0..6 * reference.face_size.pow(2)).step_by(7).collect();
    let probes = [Probe {
        level: &reference,
        texels: &texels,
    }];
    let shared = executor.probe_sharing(&base, &probes, &mut host).unwrap();
    let own = executor.probe(&base, &probes).unwrap();
    assert_eq!(
        host.levels_with_moments(),
        made,
        "the probe made its moments again"
    );
    let close = |a: &[[f32; 3]], b: &[[f32; 3]], scale: f32, what: &str| {
        for (a, b) in a.iter().zip(b) {
            for c in 0..3 {
                let tolerance = 1e-6 * (scale * b[c]).abs().max(1e-6);
                assert!(
                    (a[c] - scale * b[c]).abs() <= tolerance,
                    "{what}: {a:?} {b:?}"
                );
            }
        }
    };
    close(&shared[0], &own[0], 1.0, "shared against own");
    // That they read it, not a pyramid of their own: a host pyramid made of the base at twice
    // its radiance (the moment taps do not scale) makes both the probe's reference and the
    // bake's level by moments twice as bright.
    let doubled = CubeLevel {
        face_size: base.face_size,
        texels: base
            .texels
            .iter()
            .map(|t| [2.0 * t[0], 2.0 * t[1], 2.0 * t[2], t[3]])
            .collect(),
    };
    let mut other = HostPyramid::default();
    other.level_and_moments(&doubled, k);
    let read = executor.probe_sharing(&base, &probes, &mut other).unwrap();
    close(
        &read[0],
        &own[0],
        2.0,
        "the probe over the doubled host pyramid",
    );
    let (plain, _) = executor
        .bake_with_progress(&base, &plan, &mut |_| {})
        .unwrap();
    let (over, _) = executor
        .bake_sharing(&base, &plan, &mut other, &mut |_| {})
        .unwrap();
    let level = |c: &Cubemap| -> Vec<[f32; 3]> {
        c.levels[m as usize]
            .texels
            .iter()
            .map(|t| [t[0], t[1], t[2]])
            .collect()
    };
    close(
        &level(&over),
        &level(&plain),
        2.0,
        "the bake over the doubled host pyramid",
    );
}

// ---------------------------------------------------------------------------------------------
// What the plan picks

#[test]
fn pyramid_plan_at_256() {
    let plan = Plan::new(256, &pyramid_settings(1.0)).unwrap();
    let exact = Plan::new(256, &exact_settings()).unwrap();
    println!("{}", plan.table());
    assert_eq!(plan.levels.len(), exact.levels.len());
    for (l, e) in plan.levels.iter().zip(&exact.levels) {
        assert_eq!(l.face_size, e.face_size);
        match l.source {
            Source::Pyramid(p) => {
                assert!(p >= 1);
                assert_eq!(l.source_size, 256 >> p);
                assert!(
                    l.source_size >= MIN_PYRAMID_FACE && l.source_size >= 32,
                    "level {}: source {}²",
                    l.level,
                    l.source_size
                );
                assert!(l.predicted_error > 0.0);
                // The kernel was narrowed for the box's widening, never widened.
                assert!(l.half_angle_rad <= e.half_angle_rad + 1e-15);
                assert!(l.cosine_power >= e.cosine_power);
            }
            Source::Base => assert_eq!(l.predicted_error, 0.0),
            Source::Level(_) => panic!("the pyramid policy never chains: {l:?}"),
        }
    }
    assert!(
        pyramid_levels(&plan) >= plan.levels.len() - 1,
        "only {} of {} levels from the pyramid",
        pyramid_levels(&plan),
        plan.levels.len()
    );
    let speedup = exact.expected_taps() / plan.expected_taps();
    println!(
        "expected taps: exact {:.3e}, pyramid {:.3e} ({speedup:.1}× fewer)",
        exact.expected_taps(),
        plan.expected_taps()
    );
    assert!(speedup >= 5.0, "pyramid only {speedup:.2}× fewer taps");
}

// ---------------------------------------------------------------------------------------------
// The error model and the budget, against measurement

#[test]
fn error_model_is_conservative_on_real_maps() {
    let mut failures = Vec::new();
    for map in ["bridge.exr", "studio.exr"] {
        let base = load(map, 64);
        let exact = cpu_bake(&base, &Plan::new(64, &exact_settings()).unwrap());
        for k in [1.0, 2.0] {
            let plan = Plan::new(64, &pyramid_settings(k)).unwrap();
            assert!(pyramid_levels(&plan) > 0, "{map} K={k}: no pyramid level");
            let out = cpu_bake(&base, &plan);
            for (m, lp) in plan.levels.iter().enumerate() {
                let measured = level_metrics(&out.levels[m], &exact.levels[m]).rel_l1;
                let Source::Pyramid(p) = lp.source else {
                    assert_eq!(measured, 0.0, "{map} K={k} level {m} from the base");
                    continue;
                };
                println!(
                    "{map} 64² K={k} level {m} ({}², P{p} {}²): measured rel L1 {measured:.2e}, predicted {:.2e} ({:.0} % of it)",
                    lp.face_size,
                    lp.source_size,
                    lp.predicted_error,
                    100.0 * measured / lp.predicted_error
                );
                if measured >= lp.predicted_error {
                    failures.push(format!(
                        "{map} K={k} level {m}: measured {measured:.3e} ≥ predicted {:.3e}",
                        lp.predicted_error
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "the error model under-predicts:\n{}",
        failures.join("\n")
    );
}

#[test]
fn max_error_budget_is_met() {
    let budget = 0.005;
    let base = load("bridge.exr", 64);
    let mut s = Settings::cmft();
    s.max_error = Some(budget);
    let plan = Plan::new(64, &s).unwrap();
    println!("{}", plan.table());
    assert!(pyramid_levels(&plan) > 0, "the budget bought nothing");
    for lp in &plan.levels {
        assert!(lp.predicted_error <= budget, "{lp:?}");
    }
    let exact = cpu_bake(&base, &Plan::new(64, &exact_settings()).unwrap());
    let out = cpu_bake(&base, &plan);
    // The product's path too, where there is one.
    let gpu_out = gpu().map(|g| {
        g.bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
            .unwrap()
            .0
    });
    for (m, lp) in plan.levels.iter().enumerate() {
        let measured = level_metrics(&out.levels[m], &exact.levels[m]).rel_l1;
        let on_gpu = gpu_out
            .as_ref()
            .map(|g| level_metrics(&g.levels[m], &exact.levels[m]).rel_l1);
        println!(
            "bridge 64² E={budget} level {m} ({:?}): measured {measured:.2e} (GPU {}), predicted {:.2e}",
            lp.source,
            on_gpu.map_or("-".to_string(), |e| format!("{e:.2e}")),
            lp.predicted_error
        );
        assert!(
            measured <= budget,
            "level {m}: {measured:e} over the budget"
        );
        if let Some(e) = on_gpu {
            assert!(e <= budget, "level {m} on the GPU: {e:e} over the budget");
        }
    }
}

#[test]
fn moments_keep_small_lights_in_place() {
    // warehouse.exr, lit by small bright lamps, the bundled map the box pyramid handles worst:
    // a lamp inside a pyramid texel moves to the texel's centre in a box average, and stays
    // where it is in the texel's energy centroid. Measured at 128², K = 0.7 (relative L1 over
    // all levels): box 1.2e-2, moments 1.6e-3.
    let base = load("warehouse.exr", 128);
    let exact = cpu_bake(&base, &Plan::new(128, &exact_settings()).unwrap());
    let mut errors = Vec::new();
    for moments in [false, true] {
        let mut s = pyramid_settings(0.7);
        s.pyramid_moments = moments;
        let plan = Plan::new(128, &s).unwrap();
        assert!(plan
            .levels
            .iter()
            .all(|l| l.moments == (moments && matches!(l.source, Source::Pyramid(_)))));
        let cube = cpu_bake(&base, &plan);
        errors.push(cubefilter::measure::metrics::cube_metrics(&cube, &exact).rel_l1);
    }
    println!(
        "warehouse 128² K=0.7 rel L1: box {:.2e}, moments {:.2e}",
        errors[0], errors[1]
    );
    assert!(errors[1] < 3e-3, "moments: {:.2e}", errors[1]);
    assert!(
        errors[1] * 4.0 < errors[0],
        "box {:.2e} vs moments {:.2e}",
        errors[0],
        errors[1]
    );
}

fn ggx_pyramid_settings(moments: bool) -> Settings {
    let mut s = Settings::ggx();
    s.source = Some(SourcePolicy::Pyramid);
    s.pyramid_moments = moments;
    s
}

#[test]
fn ggx_moments_keep_a_sun_in_place() {
    // GGX lobes by moments (the lobe's k widened to k/(1 + 4k·v), its integral kept): a 1° sun
    // of 3e4 on city.exr stays at its energy centroid instead of moving to its pyramid texel's
    // centre. Relative L1 over all levels against the exact bake, f64 reference.
    let mut base = load("city.exr", 64);
    cubefilter::measure::scenes::add_sun(&mut base, DVec3::new(0.4, 0.7, 0.6), 1.0, [3e4; 3]);
    let mut exact_s = Settings::ggx();
    exact_s.source = Some(SourcePolicy::Exact);
    let exact = cpu_bake(&base, &Plan::new(64, &exact_s).unwrap());
    let mut errors = Vec::new();
    for moments in [false, true] {
        let plan = Plan::new(64, &ggx_pyramid_settings(moments)).unwrap();
        assert!(plan
            .levels
            .iter()
            .any(|l| l.moments == moments && matches!(l.source, Source::Pyramid(_))));
        let cube = cpu_bake(&base, &plan);
        errors.push(cubefilter::measure::metrics::cube_metrics(&cube, &exact).rel_l1);
    }
    println!(
        "city + sun 64², ggx pyramid rel L1: box {:.2e}, moments {:.2e}",
        errors[0], errors[1]
    );
    assert!(
        errors[1] * 3.0 < errors[0],
        "box {:.2e} vs moments {:.2e}",
        errors[0],
        errors[1]
    );
}

#[test]
fn gpu_ggx_moments_bakes_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let mut base = load("bridge.exr", 64);
    cubefilter::measure::scenes::add_sun(&mut base, DVec3::new(-0.3, 0.6, 0.7), 1.0, [3e4; 3]);
    let plan = Plan::new(64, &ggx_pyramid_settings(true)).unwrap();
    assert!(plan.levels.iter().any(|l| l.moments));
    let (g, _) = gpu
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap();
    let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    // As the cosine-power moments: the spread cancels in f32 near 1e-7, which GGX's k
    // magnifies near the rim.
    assert_cubes_close("gpu-ggx-moments", &g, &c, 1e-3, 1e-4, 0.0, 1e-4);
}
