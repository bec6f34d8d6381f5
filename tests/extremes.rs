//! The extremes of DESIGN.md §4 and issue 4 in cone and face size, on the CPU reference and
//! (where an adapter exists) the GPU: sub-texel and hemispherical cones, cosine powers from 1 to
//! 1e6, tiny and odd faces, and a plan for 4096². The numeric extremes (f32 angles, a sun
//! eleven decades above its background, NaN / ±Inf / negative input) are in
//! extremes_numerics.rs.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use cubefilter::geometry::cube::{self, FACES};
use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Fixup, Kernel, LevelPlan, Plan, Schedule, Settings, Source};
use cubefilter::reference::{self, Walk};
use cubefilter::{CubeLevel, Cubemap};

use common::*;

// ---------------------------------------------------------------------------------------------
// Helpers

/// A one-level plan gathering an `out_n`² level from an `src_n`² base with an explicit kernel,
/// half-angle and power (no clamping: the extremes are the point).
fn single_level(
    kernel: Kernel,
    src_n: u32,
    out_n: u32,
    half_angle_rad: f64,
    power: f64,
) -> LevelPlan {
    let mut s = Settings::cmft();
    s.levels = Some(1);
    let mut lp = Plan::new(src_n, &s).unwrap().levels.remove(0);
    lp.kernel = kernel;
    lp.face_size = out_n;
    lp.half_angle_rad = half_angle_rad;
    lp.requested_half_angle_rad = half_angle_rad;
    lp.cosine_power = power;
    lp.source = Source::Base;
    lp.source_size = src_n;
    lp.average_faces = false;
    lp.fixup = Fixup::NONE;
    lp.box_radius_texels = half_angle_rad / (2.0 / src_n as f64);
    let cone = 2.0 * PI * (1.0 - half_angle_rad.cos());
    let texel = 4.0 * PI / (6.0 * (src_n as f64).powi(2));
    lp.expected_taps = (cone / texel).max(1.0);
    lp
}

/// A plan of one or more hand-made levels over a `base_size`² base.
fn plan_of(base_size: u32, levels: Vec<LevelPlan>) -> Plan {
    let mut settings = Settings::cmft();
    settings.levels = Some(levels.len() as u32);
    Plan {
        base_size,
        settings,
        levels,
    }
}

fn cpu_level(base: &CubeLevel, lp: &LevelPlan) -> (CubeLevel, cubefilter::report::TapCounts) {
    let table = cube::texel_table(base.face_size);
    reference::filter_level(base, &table, lp, Walk::Regions)
}

fn gpu_cube(gpu: &cubefilter::gpu::Gpu, base: &CubeLevel, plan: &Plan) -> Cubemap {
    gpu.bake(base, plan, &GpuOptions::default(), &mut |_| {})
        .unwrap()
        .0
}

/// Distance in units in the last place between two finite f32 of the same sign.
fn ulps(a: f32, b: f32) -> u32 {
    (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32
}

/// Largest relative deviation of any RGB value of `cube` from `value`.
fn max_deviation_from_constant(cube: &Cubemap, value: [f32; 4]) -> f64 {
    let mut worst = 0.0f64;
    for level in &cube.levels {
        for t in &level.texels {
            for ch in 0..3 {
                let e = ((t[ch] - value[ch]) as f64 / value[ch] as f64).abs();
                worst = worst.max(if e.is_nan() { f64::INFINITY } else { e });
            }
        }
    }
    worst
}

/// The source texels whose (closed) footprint holds direction `d`: one, or two or four where
/// `d` lies on a texel boundary, so that a tie may go either way.
fn footprint_candidates(d: glam::DVec3, n: u32) -> Vec<usize> {
    let (face, a, b) = cube::direction_to_face(d);
    let axis = |t: f64| {
        let s = (t + 1.0) * 0.5 * n as f64;
        let clamp = |v: f64| (v.floor() as i64).clamp(0, n as i64 - 1) as usize;
        let (lo, hi) = (clamp(s - 1e-9), clamp(s + 1e-9));
        if lo == hi {
            vec![lo]
        } else {
            vec![lo, hi]
        }
    };
    let mut v = Vec::new();
    for y in axis(b) {
        for x in axis(a) {
            v.push((face * n as usize + y) * n as usize + x);
        }
    }
    v
}

const ALL_KERNELS: [Kernel; 6] = Kernel::ALL;

// ---------------------------------------------------------------------------------------------
// Sub-texel cones

const SUB_TEXEL_SIZES: [u32; 6] = [1, 2, 3, 5, 7, 16];

fn sub_texel_rad() -> f64 {
    0.001f64.to_radians()
}

#[test]
fn sub_texel_cone_is_the_source_texel_cpu() {
    // 0.001° is far below a texel of any of these faces (a 16² texel spans 7°): on a same-size
    // output the cone holds exactly the texel at its centre, on a half-size output no texel
    // centre at all, and the gather falls back to the texel the direction points into.
    for n in SUB_TEXEL_SIZES {
        let base = noise_cube(n, 100 + n as u64);
        for kernel in ALL_KERNELS {
            let lp = single_level(kernel, n, n, sub_texel_rad(), 1e6);
            let (out, counts) = cpu_level(&base, &lp);
            assert_eq!(
                counts.inside,
                (FACES as u64) * (n as u64).pow(2),
                "n={n} {kernel:?}: each cone must hold exactly its own texel"
            );
            assert_eq!(out.texels.len(), base.texels.len());
            for (i, (o, s)) in out.texels.iter().zip(&base.texels).enumerate() {
                assert_eq!(o[..3], s[..3], "n={n} {kernel:?} texel {i}");
            }

            let m = (n / 2).max(1);
            let lp = single_level(kernel, n, m, sub_texel_rad(), 1e6);
            let (out, counts) = cpu_level(&base, &lp);
            // Halving an even face puts every output centre on a corner of four source texels;
            // on odd faces some output centres coincide with source centres (and hold them).
            if n % 2 == 0 {
                assert_eq!(counts.inside, 0, "n={n}→{m} {kernel:?}: no centre inside");
            }
            check_nearest("cpu", &base, &out, 0);
        }
    }
}

#[test]
fn sub_texel_cone_is_the_source_texel_gpu() {
    let Some(gpu) = gpu() else { return };
    let mut worst_same = 0u32;
    let mut worst_half = 0u32;
    for n in SUB_TEXEL_SIZES {
        let base = noise_cube(n, 100 + n as u64);
        for kernel in ALL_KERNELS {
            let m = (n / 2).max(1);
            let plan = plan_of(
                n,
                vec![
                    single_level(kernel, n, n, sub_texel_rad(), 1e6),
                    single_level(kernel, n, m, sub_texel_rad(), 1e6),
                ],
            );
            let (out, reports) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            assert_eq!(
                reports[0].texels_inside,
                (FACES as u64) * (n as u64).pow(2),
                "n={n} {kernel:?}: each cone must hold exactly its own texel"
            );
            if n % 2 == 0 {
                assert_eq!(reports[1].texels_inside, 0, "n={n}→{m} {kernel:?}");
            }
            // The GPU stores rgb·Ω, multiplies by the weight and divides by Ω·weight, four
            // roundings of f32: the texel comes back within a few ulps, not bit for bit.
            for (i, (o, s)) in out.levels[0].texels.iter().zip(&base.texels).enumerate() {
                for ch in 0..3 {
                    let u = ulps(o[ch], s[ch]);
                    worst_same = worst_same.max(u);
                    assert!(u <= 4, "n={n} {kernel:?} texel {i}: {o:?} vs source {s:?}");
                }
            }
            worst_half = worst_half.max(check_nearest("gpu", &base, &out.levels[1], 4));
        }
    }
    println!("sub-texel cones on the GPU: same size within {worst_same} ulp, half size within {worst_half} ulp of the source texel");
}

/// Every texel of `out` equals (within `max_ulps`) one of the source texels whose footprint
/// holds its direction. Returns the largest ulp distance seen.
fn check_nearest(what: &str, base: &CubeLevel, out: &CubeLevel, max_ulps: u32) -> u32 {
    let (n, m) = (base.face_size, out.face_size);
    let mut worst = 0;
    for face in 0..FACES {
        for y in 0..m {
            for x in 0..m {
                let d = cube::texel_direction(face, x, y, m);
                let got = out.get(face, x, y);
                let candidates = footprint_candidates(d, n);
                let best = candidates
                    .iter()
                    .map(|&c| {
                        let s = base.texels[c];
                        (0..3).map(|ch| ulps(got[ch], s[ch])).max().unwrap()
                    })
                    .min()
                    .unwrap();
                assert!(
                    best <= max_ulps,
                    "{what} {n}²→{m}² face {face} ({x}, {y}): got {got:?}, nearest source texels {:?}",
                    candidates.iter().map(|&c| base.texels[c]).collect::<Vec<_>>()
                );
                worst = worst.max(best);
            }
        }
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// Wide cones: up to a hemisphere

/// Half-angles up to 90°, for each kernel, on small cubes. Round angles below 90° are avoided:
/// small cubes have texel pairs exactly 60° apart (a 2² cube has), and a discontinuous kernel
/// then sees exact ties at its rim.
fn wide_cases() -> Vec<(Kernel, u32, f64)> {
    let mut v = Vec::new();
    for n in [1u32, 2, 5, 8] {
        for deg in [33.3, 61.7, 85.0, 89.9, 90.0] {
            for kernel in ALL_KERNELS {
                v.push((kernel, n, f64::to_radians(deg)));
            }
        }
    }
    v
}

/// CubeMapGen's cosine kernel with a 180° apex on every level (half-angle 90°).
fn cosine_hemisphere_settings() -> Settings {
    let mut s = Settings::cubemapgen();
    s.kernel = Kernel::Cosine;
    s.fixup = Fixup::NONE;
    s.schedule = Schedule::CubeMapGen {
        base_angle_deg: 180.0,
        mip_angle_deg: 180.0,
        mip_scale: 2.0,
    };
    s
}

#[test]
fn wide_cones_keep_a_constant_constant_cpu() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    let mut worst = 0.0f64;
    for (kernel, n, theta) in wide_cases() {
        let base = CubeLevel::filled(n, value);
        let (out, counts) = cpu_level(&base, &single_level(kernel, n, n, theta, 3.0));
        assert!(counts.inside > 0);
        let e = max_deviation_from_constant(&Cubemap::from_level(out), value);
        assert!(
            e < 1e-6,
            "{kernel:?} n={n} θ={}°: {e:e}",
            theta.to_degrees()
        );
        worst = worst.max(e);
    }
    for n in [1u32, 3, 8] {
        let plan = Plan::new(n, &cosine_hemisphere_settings()).unwrap();
        for l in &plan.levels {
            assert_eq!(l.half_angle_rad, FRAC_PI_2, "180° apex is a 90° half-angle");
        }
        let (out, _) = reference::bake(
            &CubeLevel::filled(n, value),
            &plan,
            Walk::Regions,
            &mut |_| {},
        );
        worst = worst.max(max_deviation_from_constant(&out, value));
    }
    assert!(worst < 1e-6);
    println!("wide cones, CPU: constant kept to {worst:.2e}");
}

#[test]
fn wide_cones_gpu_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    let mut worst_const = 0.0f64;
    let mut worst_l1 = [0.0f64; ALL_KERNELS.len()];
    let mut ties = Vec::new();
    for n in [1u32, 2, 5, 8] {
        let base = noise_cube(n, 300 + n as u64);
        let flat = CubeLevel::filled(n, value);
        let cases: Vec<_> = wide_cases().into_iter().filter(|c| c.1 == n).collect();
        let levels: Vec<LevelPlan> = cases
            .iter()
            .map(|&(k, _, t)| single_level(k, n, n, t, 3.0))
            .collect();
        let plan = plan_of(n, levels);
        let g = gpu_cube(gpu, &base, &plan);
        let gf = gpu_cube(gpu, &flat, &plan);
        worst_const = worst_const.max(max_deviation_from_constant(&gf, value));
        for (k, (lp, (kernel, _, theta))) in plan.levels.iter().zip(&cases).enumerate() {
            let (c, _) = cpu_level(&base, lp);
            let cmp = compare_level(&g.levels[k], &c, 1e-4, 1e-4);
            // A disc (or the Gaussian's 1 % rim) is discontinuous at θmax, so a texel centre
            // within rounding of the rim may fall either side in f32 and f64 (gather.rs allows
            // 2 % of texels). At exactly 90° such ties are exact: centres at exactly 90° from
            // an output direction exist on every face size here (on a 1² cube they are the
            // four neighbouring faces), and whether they are in is decided by the last bit of
            // 4·sin²(45°), 1.9999999999999996 in f64 but 2.0 in f32. Kernels that fall to zero
            // at the rim are continuous there and must agree everywhere.
            let rim_tie = matches!(kernel, Kernel::Disc | Kernel::Gaussian);
            let exact_tie = rim_tie && *theta == 90f64.to_radians();
            let (allowed, max_l1) = if rim_tie { (0.02, 2e-3) } else { (0.0, 2e-5) };
            let ki = ALL_KERNELS.iter().position(|x| x == kernel).unwrap();
            if exact_tie {
                ties.push(format!(
                    "{} n={n}: rel L1 {:.1e}",
                    kernel.name(),
                    cmp.rel_l1
                ));
                continue;
            }
            worst_l1[ki] = worst_l1[ki].max(cmp.rel_l1);
            assert!(
                cmp.failures as f64 <= allowed * cmp.texels as f64 && cmp.rel_l1 <= max_l1,
                "{}",
                cmp.describe(&format!("{kernel:?} n={n} θ={}°", theta.to_degrees()))
            );
        }
    }
    for n in [1u32, 3, 8] {
        let plan = Plan::new(n, &cosine_hemisphere_settings()).unwrap();
        let base = noise_cube(n, 400 + n as u64);
        let g = gpu_cube(gpu, &base, &plan);
        let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
        assert_cubes_close(&format!("cosine-180-{n}"), &g, &c, 1e-4, 1e-4, 0.0, 2e-5);
        let gf = gpu_cube(gpu, &CubeLevel::filled(n, value), &plan);
        worst_const = worst_const.max(max_deviation_from_constant(&gf, value));
    }
    assert!(worst_const < 2e-5, "constant drifted by {worst_const:e}");
    let per_kernel: Vec<String> = ALL_KERNELS
        .iter()
        .zip(worst_l1)
        .map(|(k, e)| format!("{}: {e:.2e}", k.name()))
        .collect();
    println!(
        "wide cones, GPU: constant kept to {worst_const:.2e}; worst rel L1 vs CPU {}; not compared (exact rim ties at 90°): {}",
        per_kernel.join(", "),
        ties.join(", ")
    );
}

// ---------------------------------------------------------------------------------------------
// Cosine powers from 1 to 1e6

const POWERS: [f64; 7] = [1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6];

/// cmft's cut-off: where cosⁿθ falls to 1e-5, at most 90°.
fn power_cutoff(n: f64) -> f64 {
    1e-5f64.powf(1.0 / n).acos().min(FRAC_PI_2)
}

/// A source fine enough that the lobe's cut-off spans at least ~1.2 texels (capped at 512²,
/// which 1e6's 0.28° still spans), gathered into a 4² output whose centres fall between
/// source centres.
fn power_case(n: f64) -> (u32, LevelPlan) {
    let theta = power_cutoff(n);
    let mut src = 8u32;
    while src < 512 && theta * src as f64 / 2.0 < 1.2 {
        src *= 2;
    }
    (src, single_level(Kernel::CosinePower, src, 4, theta, n))
}

#[test]
fn cosine_powers_keep_a_constant_constant_cpu() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for p in POWERS {
        let (src, lp) = power_case(p);
        let (out, counts) = cpu_level(&CubeLevel::filled(src, value), &lp);
        assert!(counts.inside >= 6 * 16, "power {p}: {counts:?}");
        let e = max_deviation_from_constant(&Cubemap::from_level(out), value);
        assert!(e < 1e-6, "power {p} over {src}²: {e:e}");
    }
}

#[test]
fn cosine_powers_gpu_match_cpu() {
    let Some(gpu) = gpu() else { return };
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for p in POWERS {
        let (src, lp) = power_case(p);
        let plan = plan_of(src, vec![lp.clone()]);
        let gf = gpu_cube(gpu, &CubeLevel::filled(src, value), &plan);
        let e = max_deviation_from_constant(&gf, value);
        assert!(e < 2e-5, "power {p} over {src}²: constant drifted by {e:e}");

        let base = noise_cube(src, 500 + p.log10() as u64);
        let (g, reports) = gpu
            .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
            .unwrap();
        let (c, counts) = cpu_level(&base, &lp);
        assert_eq!(reports[0].texels_inside, counts.inside, "power {p}");
        let cmp = compare_level(&g.levels[0], &c, 1e-4, 1e-4);
        println!(
            "power {p:>7}: θmax {:>8.4}°, {src:>3}² source, {:>6.1} taps/texel, GPU vs CPU rel L1 {:.2e}, constant within {e:.1e}",
            lp.half_angle_rad.to_degrees(),
            counts.inside as f64 / 96.0,
            cmp.rel_l1
        );
        assert!(
            cmp.failures == 0 && cmp.rel_l1 <= 2e-5,
            "{}",
            cmp.describe(&format!("power {p} over {src}²"))
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Tiny and odd faces; a plan for 4096²

fn schedules() -> Vec<(&'static str, Settings)> {
    vec![
        ("cmft", Settings::cmft()),
        ("cubemapgen", Settings::cubemapgen()),
    ]
}

#[test]
fn tiny_and_odd_faces_bake_cpu() {
    for n in [1u32, 2, 3, 5, 7] {
        let base = noise_cube(n, 600 + n as u64);
        for (name, s) in schedules() {
            let plan = Plan::new(n, &s).unwrap();
            assert_eq!(plan.levels.len() as u32, 32 - n.leading_zeros());
            let (out, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            for (k, (level, lp)) in out.levels.iter().zip(&plan.levels).enumerate() {
                assert_eq!(level.face_size, (n >> k).max(1), "{name} n={n}");
                assert_eq!(level.face_size, lp.face_size);
            }
            assert_all_finite_non_negative(&format!("cpu {name} n={n}"), &out);
        }
    }
}

#[test]
fn tiny_and_odd_faces_gpu_match_cpu() {
    let Some(gpu) = gpu() else { return };
    for n in [1u32, 2, 3, 5, 7] {
        let base = noise_cube(n, 600 + n as u64);
        for (name, s) in schedules() {
            let plan = Plan::new(n, &s).unwrap();
            let g = gpu_cube(gpu, &base, &plan);
            assert_all_finite_non_negative(&format!("gpu {name} n={n}"), &g);
            let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            assert_cubes_close(&format!("odd-{name}-{n}"), &g, &c, 1e-4, 1e-4, 0.0, 2e-5);
        }
    }
}

#[test]
fn plan_for_4096_is_sane() {
    let plan = Plan::new(4096, &Settings::cmft()).unwrap();
    println!("{}", plan.table());
    assert_eq!(plan.levels.len(), 9);
    let mut previous_angle = 0.0;
    for (m, l) in plan.levels.iter().enumerate() {
        assert_eq!(l.face_size, 4096 >> m);
        assert_eq!(l.source, Source::Base);
        assert_eq!(l.source_size, 4096);
        assert!(!l.average_faces, "level {m} of 4096 is not 1×1");
        // Gloss falls linearly: n = 2^(10·(1 − m/8) + 1) + 1 (phong-brdf), θ where cosⁿ = 1e-5.
        let n = 2f64.powf(10.0 * (1.0 - m as f64 / 8.0) + 1.0) + 1.0;
        assert!((l.cosine_power - n).abs() < 1e-9 * n, "level {m}: {l:?}");
        let theta = 1e-5f64.powf(1.0 / n).acos();
        assert!((l.half_angle_rad - theta).abs() < 1e-12, "level {m}");
        assert!(l.half_angle_rad > previous_angle && l.half_angle_rad < FRAC_PI_2);
        previous_angle = l.half_angle_rad;
        // Expected taps: the cone's solid angle over a mean 4096² texel.
        let taps = 2.0 * PI * (1.0 - theta.cos()) / (4.0 * PI / (6.0 * 4096f64.powi(2)));
        assert!(
            (l.expected_taps - taps).abs() < 1e-6 * taps,
            "level {m}: {}",
            l.expected_taps
        );
        assert!(l.box_radius_texels > 1.0);
    }
    // Level 0 (n = 2049, θ ≈ 6.07°) holds ~2.8e5 taps per texel; level 8 (n = 3, θ ≈ 88.8°)
    // about half the sphere, 4.9e7.
    assert!((2.5e5..3.2e5).contains(&plan.levels[0].expected_taps));
    assert!((4.5e7..5.1e7).contains(&plan.levels[8].expected_taps));
    let total: f64 = plan
        .levels
        .iter()
        .map(|l| l.expected_taps * 6.0 * (l.face_size as f64).powi(2))
        .sum();
    assert!((plan.expected_taps() - total).abs() < 1e-9 * total);
    println!(
        "4096² cmft plan: {:.3e} expected taps",
        plan.expected_taps()
    );
}
