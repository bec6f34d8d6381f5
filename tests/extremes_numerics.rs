//! The numeric extremes of DESIGN.md §4 and issue 4, on the CPU reference and (where an
//! adapter exists) the GPU: the chord-length inside test in f32, a sun eleven decades above its
//! background (energy and f32 accumulation), and NaN / ±Inf / negative input through the
//! command line. The extremes of cone and face size are in extremes.rs.

mod common;

use cubefilter::geometry::cube;
use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Fixup, Plan, Schedule, Settings};
use cubefilter::reference::{self, Walk};
use cubefilter::{CubeLevel, Cubemap};
use glam::DVec3;

use common::*;

// ---------------------------------------------------------------------------------------------
// The chord-length inside test in f32

#[test]
fn chord_length_survives_f32_where_one_minus_dot_fails() {
    // Many unit vector pairs 0.01° and 0.001° apart, in every orientation, rounded to f32.
    let mut worst_chord = [0.0f64; 2];
    let mut best_dot = [f64::INFINITY; 2];
    for (k, deg) in [0.01f64, 0.001].into_iter().enumerate() {
        let theta = deg.to_radians();
        for i in 0..2000u64 {
            // A random axis and a random perpendicular, in f64.
            let r = |j: u64| 2.0 * hash01(i * 16 + j + 1000 * k as u64) - 1.0;
            let a = cube::unit([r(0), r(1), r(2) + 1e-3]);
            let t = DVec3::new(r(3), r(4), r(5) + 1e-3);
            let p = cube::unit(t - t.dot(a) * a);
            let b = a * theta.cos() + p * theta.sin();
            let (af, bf) = (a.as_vec3().to_array(), b.as_vec3().to_array());
            // The true angle between the vectors f32 holds, in f64 (the rounding moves it by
            // up to ~3e-3 relative at 0.001°, so compare with that, not with θ).
            let (a64, b64) = (a.as_vec3().as_dvec3(), b.as_vec3().as_dvec3());
            let truth = a64.cross(b64).length().atan2(a64.dot(b64));
            assert!((truth / theta - 1.0).abs() < 1e-2);

            let d = [af[0] - bf[0], af[1] - bf[1], af[2] - bf[2]];
            let c2: f32 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let chord_angle = 2.0f32 * (0.5f32 * c2.sqrt()).min(1.0).asin();
            let dot: f32 = af[0] * bf[0] + af[1] * bf[1] + af[2] * bf[2];
            let acos_angle = dot.min(1.0).acos();
            let one_minus_dot = 1.0f32 - dot;
            let chord_err = (chord_angle as f64 / truth - 1.0).abs();
            let acos_err = (acos_angle as f64 / truth - 1.0).abs();
            let omd_err = (one_minus_dot as f64 / (1.0 - truth.cos()) - 1.0).abs();
            worst_chord[k] = worst_chord[k].max(chord_err);
            best_dot[k] = best_dot[k].min(acos_err.min(omd_err));
            assert!(
                chord_err < 1e-3,
                "{deg}°: chord gives {chord_angle:e}, truth {truth:e}"
            );
            assert!(
                acos_err > 0.1 && omd_err > 0.1,
                "{deg}°: acos(dot) {acos_angle:e} / 1 − dot {one_minus_dot:e} came out usable"
            );
            // The inside test itself: a cone of 1.5·θ holds b by chord, and 1 − dot cannot
            // tell (in f32 it sees 0 or one ulp of 1, a huge angle either way).
            let bound = cube::angle_to_chord2(1.5 * truth) as f32;
            assert!(c2 <= bound);
            assert!((cube::angle_to_chord2(0.5 * truth) as f32) < c2);
        }
    }
    println!(
        "f32 angle from the chord: worst relative error {:.1e} at 0.01°, {:.1e} at 0.001°; from acos(dot) or 1 − dot: at best {:.2} and {:.2} relative",
        worst_chord[0], worst_chord[1], best_dot[0], best_dot[1]
    );
}

// ---------------------------------------------------------------------------------------------
// A sun eleven decades above its background

const BACKGROUND: f32 = 1e-6;
const SUN: f32 = 1e5;
const SUN_SIZE: u32 = 64;

/// 1e-6 everywhere and 1e5 in texel `at` (face, x, y) of an n² cube.
fn sun_map(n: u32, at: (usize, u32, u32)) -> CubeLevel {
    let mut level = CubeLevel::filled(n, [BACKGROUND, BACKGROUND, BACKGROUND, 1.0]);
    level.set(at.0, at.1, at.2, [SUN, SUN, SUN, 1.0]);
    level
}

/// Where the sun goes: off-centre, at a face centre, on an edge, in a corner.
const SUN_SPOTS: [(usize, u32, u32); 6] = [
    (4, SUN_SIZE / 3, SUN_SIZE / 4),
    (2, SUN_SIZE / 2, SUN_SIZE / 2 - 1),
    (0, 5, 50),
    (1, SUN_SIZE - 1, 20),
    (5, 0, 0),
    (3, 17, 45),
];

/// cmft's schedule (every level from the base) and a CubeMapGen cosine chain whose cones hold
/// texels (base 4°, mip 8°; no fixup, which is not meant to keep energy).
///
/// CubeMapGen's own defaults (mip angle 1°, ×2) are not here: with the half-angle clamped to
/// atan(1/N) of the source, a cone around a half-size output centre (on the corner of four
/// source texels, √2/N away) holds no source centre for every level of a 64² chain, so each
/// level is the nearest-texel fallback of the previous one, and a one-texel sun is simply
/// dropped from level 1 on (energy −100 %, on both paths: the sub-texel fallback of DESIGN §4).
fn sun_plans(size: u32) -> Vec<(&'static str, Plan)> {
    let mut cosine = Settings::cubemapgen();
    cosine.fixup = Fixup::NONE;
    cosine.schedule = Schedule::CubeMapGen {
        base_angle_deg: 4.0,
        mip_angle_deg: 8.0,
        mip_scale: 2.0,
    };
    vec![
        ("cmft", Plan::new(size, &Settings::cmft()).unwrap()),
        ("cubemapgen-cosine", Plan::new(size, &cosine).unwrap()),
    ]
}

/// Relative energy change of every level of `out` against the input.
fn energy_errors(base: &CubeLevel, out: &Cubemap) -> Vec<f64> {
    let e_in = base.energy()[0];
    out.levels
        .iter()
        .map(|l| l.energy()[0] / e_in - 1.0)
        .collect()
}

fn percents(errors: &[f64]) -> String {
    errors
        .iter()
        .map(|e| format!("{:+.3}%", 100.0 * e))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn sun_energy_is_conserved_cpu() {
    // Normalised kernels on the sphere keep Σ Ω·value only approximately: each output texel
    // is normalised by its own weight sum W(x), so a source texel s reaches the level with
    // weight Σ_x Ω_x·w(x, s)/W(x), which is Ω_s only as far as the output texels sample the
    // lobe finely (and W is the same everywhere). For a smooth map the two agree to ~1e-6;
    // for white noise to ~0.1 %; for a single-texel sun not at all on coarse levels, whose
    // kernel widths are only 0.3–0.7 output texels (σ·N/2, from `kernel_sigma`): there the
    // level's energy depends on where the sun falls between output centres.
    for (name, plan) in sun_plans(SUN_SIZE) {
        let mut worst_sun = vec![0.0f64; plan.levels.len()];
        for at in SUN_SPOTS {
            let base = sun_map(SUN_SIZE, at);
            let (out, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            for (w, e) in worst_sun.iter_mut().zip(energy_errors(&base, &out)) {
                if e.abs() > w.abs() {
                    *w = e;
                }
            }
        }
        let smooth = smooth_cube(SUN_SIZE);
        let (out, _) = reference::bake(&smooth, &plan, Walk::Regions, &mut |_| {});
        let smooth_errors = energy_errors(&smooth, &out);
        let noise = noise_cube(SUN_SIZE, 9);
        let (out, _) = reference::bake(&noise, &plan, Walk::Regions, &mut |_| {});
        let noise_errors = energy_errors(&noise, &out);
        let widths: Vec<String> = plan
            .levels
            .iter()
            .map(|l| {
                let sigma =
                    cubefilter::plan::kernel_sigma(l.kernel, l.half_angle_rad, l.cosine_power);
                format!("{:.2}", sigma * l.face_size as f64 / 2.0)
            })
            .collect();
        println!("{name} {SUN_SIZE}², CPU reference, energy change per level (Σ Ω·value against the input's):");
        println!("  kernel width in output texels: {}", widths.join(" "));
        println!(
            "  smooth map: {}",
            smooth_errors
                .iter()
                .map(|e| format!("{e:+.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!("  noise:      {}", percents(&noise_errors));
        println!(
            "  one-texel sun, largest over {} positions: {}",
            SUN_SPOTS.len(),
            percents(&worst_sun)
        );
        let sun_bounds = sun_energy_bounds(name);
        for k in 0..plan.levels.len() {
            let size = plan.levels[k].face_size;
            assert!(
                smooth_errors[k].abs() < 1e-6,
                "{name} level {k} ({size}²): smooth map energy {:e}",
                smooth_errors[k]
            );
            assert!(
                noise_errors[k].abs() < 2e-3,
                "{name} level {k} ({size}²): noise energy {:e}",
                noise_errors[k]
            );
            assert!(
                worst_sun[k].abs() < sun_bounds[k],
                "{name} level {k} ({size}²): sun energy off by {:.3}% (bound {:.1}%)",
                100.0 * worst_sun[k],
                100.0 * sun_bounds[k]
            );
        }
    }
}

/// Per-level bounds on a one-texel sun's energy change, a little above the measurement of
/// `sun_energy_is_conserved_cpu` (64², six sun positions): cmft +0.40 +1.08 +1.84 −4.97
/// −16.1 +37.1 +33.2 %; the cosine chain −5.56 −2.96 −5.53 +5.26 +20.0 +26.8 +26.8 % (a
/// cosine over a cone is nearly a disc: its sharp rim makes the count of output centres that
/// see the sun jump).
fn sun_energy_bounds(plan: &str) -> [f64; 7] {
    match plan {
        "cmft" => [0.006, 0.016, 0.03, 0.075, 0.25, 0.5, 0.5],
        _ => [0.08, 0.05, 0.08, 0.08, 0.3, 0.4, 0.4],
    }
}

#[test]
fn sun_gpu_accumulation_error_is_bounded() {
    // f32 sums on the GPU against the f64 reference, on the map whose values span eleven
    // decades. Texels are told apart by the reference: "dark" where the sun adds less than
    // half the background (the sun is outside the cone or at its faint rim), "sunlit" where it
    // dominates. The 128² plans hold up to ~49k taps per output texel (the 1×1 level).
    let Some(gpu) = gpu() else { return };
    for size in [SUN_SIZE, 2 * SUN_SIZE] {
        let base = sun_map(size, (4, size / 3, size / 4));
        for (name, plan) in sun_plans(size) {
            let (g, _) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            assert_all_finite_non_negative(name, &g);
            let energy_gpu = energy_errors(&base, &g);
            let energy_cpu = energy_errors(&base, &c);
            for (k, (gl, cl)) in g.levels.iter().zip(&c.levels).enumerate() {
                let metrics = cubefilter::measure::metrics::level_metrics(gl, cl);
                let (mut max_sunlit, mut max_dark, mut dark) = (0.0f64, 0.0f64, 0usize);
                for (a, e) in gl.texels.iter().zip(&cl.texels) {
                    for ch in 0..3 {
                        let (av, ev) = (a[ch] as f64, e[ch] as f64);
                        let r = (av - ev).abs() / ev;
                        if ev < 1.5 * BACKGROUND as f64 {
                            max_dark = max_dark.max(r);
                            dark += (ch == 0) as usize;
                        } else {
                            max_sunlit = max_sunlit.max(r);
                        }
                    }
                }
                let energy_diff = energy_gpu[k] - energy_cpu[k];
                println!(
                    "{name} {size}² level {k} ({}²): GPU vs f64 rel L1 {:.2e}, max rel {:.2e} over {} sunlit texels, {:.2e} over {dark} dark ones; energy {:+.4}% (GPU − CPU {:+.1e})",
                    gl.face_size,
                    metrics.rel_l1,
                    max_sunlit,
                    gl.texels.len() - dark,
                    max_dark,
                    100.0 * energy_gpu[k],
                    energy_diff,
                );
                // Measured on lavapipe at most: rel L1 3.0e-6, sunlit 1.1e-5, dark 9.1e-7, energy
                // 1.9e-6 (cmft; its cosine-power weights, not the sums, set the figure: the
                // cosine chain stays below 7.2e-7).
                assert!(
                    metrics.rel_l1 < 5e-6,
                    "{name} {size}² level {k}: rel L1 {:e}",
                    metrics.rel_l1
                );
                assert!(
                    max_sunlit < 2e-5,
                    "{name} {size}² level {k}: sunlit max rel {max_sunlit:e}"
                );
                assert!(
                    max_dark < 2e-6,
                    "{name} {size}² level {k}: dark max rel {max_dark:e}"
                );
                assert!(
                    energy_diff.abs() < 3e-6,
                    "{name} {size}² level {k}: GPU energy differs by {energy_diff:e}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// NaN, ±Inf and negative input through the command line

/// A 32×16 lat-long map of 0.5 with NaN, ±Inf and negative values in known places.
/// Returns the image and the expected counts (nan, +inf, −inf, negative), per colour value.
fn poisoned_latlong() -> (cubefilter::io::Image, [u64; 4]) {
    let mut image = cubefilter::io::Image::filled(32, 16, [0.5, 0.5, 0.5, 1.0]);
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    image.set(3, 4, [nan, 0.5, 0.5, 1.0]);
    image.set(25, 10, [nan, nan, nan, 1.0]);
    image.set(10, 2, [inf, inf, 0.5, 1.0]);
    image.set(20, 8, [-inf, 0.5, 0.5, 1.0]);
    image.set(5, 12, [-149.0, -3.0, 0.5, 1.0]);
    image.set(30, 15, [0.5, 0.5, -1e-3, 1.0]);
    image.set(0, 0, [-inf, nan, -2.0, 1.0]);
    (image, [4 + 1, 2, 1 + 1, 3 + 1])
}

fn decode_ktx2_rgba16f(bytes: &[u8]) -> Vec<Vec<f32>> {
    let reader = ktx2::Reader::new(bytes).expect("a valid KTX2 file");
    assert_eq!(
        reader.header().format,
        Some(ktx2::Format::R16G16B16A16_SFLOAT)
    );
    assert_eq!(reader.header().face_count, 6);
    reader
        .levels()
        .map(|level| {
            level
                .data
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect()
        })
        .collect()
}

#[test]
fn nan_inf_and_negative_input_is_sanitized_counted_and_never_output() {
    let dir = scratch("poisoned");
    let input = dir.join("poisoned.exr");
    let (image, [nan, pos_inf, neg_inf, negative]) = poisoned_latlong();
    cubefilter::io::write_exr(&input, &image).unwrap();
    // The file really holds them (EXR f32 keeps NaN and Inf).
    let back = cubefilter::io::read_exr(&input).unwrap();
    assert!(back.get(3, 4)[0].is_nan() && back.get(10, 2)[0] == f32::INFINITY);

    let mut backends = vec!["cpu"];
    if gpu().is_some() {
        backends.push("gpu");
    }
    for backend in backends {
        let out = dir.join(format!("{backend}.ktx2"));
        let report_path = dir.join(format!("{backend}.json"));
        run_ok(
            cubefilter()
                .arg("bake")
                .arg(&input)
                .args(["--size", "8", "--backend", backend, "-o"])
                .arg(&out)
                .arg("--report")
                .arg(&report_path),
        );
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report_path).unwrap()).unwrap();
        let s = &report["input"]["sanitize"];
        assert_eq!(s["nan"], nan, "{backend}: {s}");
        assert_eq!(s["pos_inf"], pos_inf, "{backend}: {s}");
        assert_eq!(s["neg_inf"], neg_inf, "{backend}: {s}");
        assert_eq!(s["negative"], negative, "{backend}: {s}");
        assert_eq!(s["most_negative"], -149.0, "{backend}: {s}");
        let levels = decode_ktx2_rgba16f(&std::fs::read(&out).unwrap());
        assert_eq!(levels.len(), 4, "8² → 4 levels");
        for (k, level) in levels.iter().enumerate() {
            let n = 8usize >> k;
            assert_eq!(level.len(), 6 * n * n * 4);
            for (i, v) in level.iter().enumerate() {
                assert!(
                    v.is_finite() && *v >= 0.0,
                    "{backend} level {k} value {i}: {v}"
                );
            }
        }
        // +Inf became the 1e8 clamp, past f16's 65504: clamped again on encode, and counted.
        let clamped = report["clamped_on_encode"].as_u64().unwrap();
        println!("{backend}: sanitize {s}; {clamped} values clamped on encode");
        assert!(clamped > 0, "{backend}: {report}");
    }

    // --strict refuses the negatives with a message and writes nothing.
    let out = dir.join("strict.ktx2");
    let report_path = dir.join("strict.json");
    let stderr = run_fails(
        "--strict on negative input",
        cubefilter()
            .arg("bake")
            .arg(&input)
            .args(["--size", "8", "--backend", "cpu", "--strict", "-o"])
            .arg(&out)
            .arg("--report")
            .arg(&report_path),
    )
    .stderr;
    assert!(
        stderr.contains("4 texels") && stderr.contains("negative") && stderr.contains("--strict"),
        "{stderr}"
    );
    assert!(!out.exists(), "--strict left an output behind");
    assert!(!report_path.exists(), "--strict left a report behind");
    println!("--strict: {}", stderr.trim());
}
