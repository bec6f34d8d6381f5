//! Spherical-harmonic irradiance: the basis, analytic environments against closed forms, SH
//! against the exact 180° cosine gather, and the GPU projection against the f64 CPU one.

// Coefficients are indexed l² + l + m and channels 0..3 across several arrays at once, as the
// formulas write them; iterator chains would hide which index is which.
#![allow(clippy::needless_range_loop)]

mod common;

use std::f64::consts::PI;

use cubefilter::geometry::cube;
use cubefilter::geometry::sh::{self, coefficient_count, index, ShCoefficients};
use cubefilter::job::irradiance::irradiance;
use cubefilter::plan::{Fixup, Kernel, Plan, Settings, Source};
use cubefilter::reference::sh::project;
use cubefilter::reference::Reference;
use cubefilter::reference::{self, Walk};
use cubefilter::CubeLevel;

use common::*;

/// Legendre polynomial P_l(t) by the three-term recurrence.
fn legendre(l: u32, t: f64) -> f64 {
    let (mut p0, mut p1) = (1.0, t);
    if l == 0 {
        return 1.0;
    }
    for k in 1..l {
        let k = k as f64;
        let p2 = ((2.0 * k + 1.0) * t * p1 - k * p0) / (k + 1.0);
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// The order-L truncated clamped-cosine kernel k_L(t) = Σ_{l≤L} Â_l (2l+1)/4π P_l(t):
/// E_L(n) = ∫ L(d) k_L(d·n) dΩ, while the exact kernel is max(0, t).
fn truncated_cosine(order: u32, t: f64) -> f64 {
    (0..=order)
        .map(|l| sh::cosine_lobe(l) * (2 * l + 1) as f64 / (4.0 * PI) * legendre(l, t))
        .sum()
}

/// max over t of |k_L(t) − max(0, t)|: the worst irradiance error of an order-L expansion per
/// unit of ∫L dΩ, for any non-negative environment (a delta attains it).
fn kernel_bound(order: u32) -> f64 {
    (0..=20000)
        .map(|i| {
            let t = -1.0 + i as f64 / 10000.0;
            (truncated_cosine(order, t) - t.max(0.0)).abs()
        })
        .fold(0.0, f64::max)
}

fn directions() -> Vec<glam::DVec3> {
    (0..200)
        .map(|i| {
            // Fibonacci sphere.
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 200.0;
            let r = (1.0 - z * z).sqrt();
            let phi = i as f64 * PI * (3.0 - 5f64.sqrt());
            glam::DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

#[test]
fn basis_matches_the_ramamoorthi_hanrahan_table() {
    let mut y = vec![0.0; 25];
    for d in directions() {
        let [x, yy, z] = d.to_array();
        sh::basis(4, d, &mut y);
        let want = [
            0.282095,
            0.488603 * yy,
            0.488603 * z,
            0.488603 * x,
            1.092548 * x * yy,
            1.092548 * yy * z,
            0.315392 * (3.0 * z * z - 1.0),
            1.092548 * x * z,
            0.546274 * (x * x - yy * yy),
        ];
        for k in 0..9 {
            assert!(
                (y[k] - want[k]).abs() < 2e-6,
                "Y[{k}]({d:?}) = {}, want {}",
                y[k],
                want[k]
            );
        }
        // Order 4, one closed form per band edge: Y_4,4 = (3/16)√(35/π)(x⁴ − 6x²y² + y⁴),
        // Y_4,0 = (3/16)√(1/π)(35z⁴ − 30z² + 3), Y_3,−3 = (1/4)√(35/2π) y(3x² − y²).
        let y44 =
            3.0 / 16.0 * (35.0 / PI).sqrt() * (x.powi(4) - 6.0 * x * x * yy * yy + yy.powi(4));
        let y40 = 3.0 / 16.0 * (1.0 / PI).sqrt() * (35.0 * z.powi(4) - 30.0 * z * z + 3.0);
        let y3m3 = 0.25 * (35.0 / (2.0 * PI)).sqrt() * yy * (3.0 * x * x - yy * yy);
        assert!((y[index(4, 4)] - y44).abs() < 1e-12);
        assert!((y[index(4, 0)] - y40).abs() < 1e-12);
        assert!((y[index(3, -3)] - y3m3).abs() < 1e-12);
    }
}

#[test]
fn basis_obeys_the_addition_theorem() {
    // Σ_m Y_lm(a)·Y_lm(b) = (2l+1)/4π · P_l(a·b): normalisation and signs of every band.
    let dirs = directions();
    let (mut ya, mut yb) = (vec![0.0; 25], vec![0.0; 25]);
    for (i, &a) in dirs.iter().enumerate().step_by(7) {
        let b = dirs[(i * 13 + 5) % dirs.len()];
        sh::basis(4, a, &mut ya);
        sh::basis(4, b, &mut yb);
        for l in 0..=4u32 {
            let s: f64 = (-(l as i32)..=l as i32)
                .map(|m| ya[index(l, m)] * yb[index(l, m)])
                .sum();
            let want = (2 * l + 1) as f64 / (4.0 * PI) * legendre(l, a.dot(b));
            assert!((s - want).abs() < 1e-12, "l={l}: {s} vs {want}");
        }
    }
}

#[test]
fn basis_is_orthonormal_over_the_cube() {
    let n = 32;
    let table = cube::texel_table(n);
    let mut gram = [[0.0f64; 25]; 25];
    let mut y = vec![0.0; 25];
    for t in &table {
        sh::basis(4, t.direction, &mut y);
        for i in 0..25 {
            for j in 0..25 {
                gram[i][j] += y[i] * y[j] * t.solid_angle;
            }
        }
    }
    for i in 0..25 {
        for j in 0..25 {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!(
                (gram[i][j] - want).abs() < 2e-3,
                "⟨Y{i}, Y{j}⟩ = {}",
                gram[i][j]
            );
        }
    }
}

#[test]
fn cosine_lobe_coefficients() {
    let want = [PI, 2.0 * PI / 3.0, PI / 4.0, 0.0, -PI / 24.0];
    for (l, w) in want.iter().enumerate() {
        assert!((sh::cosine_lobe(l as u32) - w).abs() < 1e-15, "Â_{l}");
    }
    // Â_l is the Funk–Hecke coefficient 2π ∫₀¹ t P_l(t) dt of the clamped cosine.
    for l in 0..=6u32 {
        let steps = 200000;
        let integral: f64 = (0..steps)
            .map(|i| {
                let t = (i as f64 + 0.5) / steps as f64;
                t * legendre(l, t)
            })
            .sum::<f64>()
            / steps as f64;
        assert!(
            (2.0 * PI * integral - sh::cosine_lobe(l)).abs() < 1e-9,
            "l={l}"
        );
    }
}

#[test]
fn constant_environment_irradiance_is_pi_times_radiance() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    for n in [1u32, 3, 16] {
        let level = CubeLevel::filled(n, value);
        for order in [2u32, 4] {
            let c = project(&level, order);
            for ch in 0..3 {
                let l = value[ch] as f64;
                let l00 = c.radiance[0][ch];
                assert!(
                    (l00 - 2.0 * PI.sqrt() * l).abs() < 1e-9 * l00,
                    "n={n}: L00 {l00}"
                );
                for k in 1..coefficient_count(order.min(3)) {
                    assert!(
                        c.radiance[k][ch].abs() < 1e-12 * l00,
                        "n={n} k={k}: {:?}",
                        c.radiance[k]
                    );
                }
                // Band 4 holds the cube's own octahedral-invariant quadrature error only.
                for k in coefficient_count(3)..coefficient_count(order) {
                    let tol = if n == 1 { 2.0 } else { 0.5 / (n * n) as f64 };
                    assert!(
                        c.radiance[k][ch].abs() < tol * l00,
                        "n={n} k={k}: {:?}",
                        c.radiance[k]
                    );
                }
                for d in directions() {
                    let e = c.irradiance_at(d)[ch];
                    let tol = if order == 2 {
                        1e-3
                    } else {
                        0.5 / (n * n) as f64
                    };
                    assert!(
                        (e - PI * l).abs() < tol * PI * l,
                        "n={n} order {order}: E = {e}, want {}",
                        PI * l
                    );
                }
            }
            if n > 1 {
                let cube = c.irradiance_cube(8);
                let tol = if order == 2 {
                    1e-3
                } else {
                    0.5 / (n * n) as f64
                };
                for t in &cube.texels {
                    for ch in 0..3 {
                        assert!(
                            ((t[ch] - value[ch]).abs() as f64) < tol * value[ch] as f64,
                            "E/π {t:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn single_bright_direction_gives_the_truncated_clamped_cosine() {
    let n = 32;
    let (face, x, y) = (4usize, 10u32, 7u32);
    let d = cube::texel_direction(face, x, y, n);
    let omega = cube::texel_solid_angle(x, y, n);
    let energy = 1000.0;
    let mut level = CubeLevel::filled(n, [0.0; 4]);
    let v = (energy / omega) as f32;
    level.set(face, x, y, [v, v, v, 1.0]);
    let energy = v as f64 * omega; // what the f32 texel holds
    let bounds = [kernel_bound(2), kernel_bound(4)];
    // The known order-2 figure: 0.094 of the peak (k_2(0) = 3/32, at the horizon).
    assert!(
        (bounds[0] - 3.0 / 32.0).abs() < 1e-9,
        "order-2 bound {}",
        bounds[0]
    );
    assert!(bounds[1] < bounds[0], "order 4 is closer: {bounds:?}");
    for (order, bound) in [(2u32, bounds[0]), (4, bounds[1])] {
        let c = project(&level, order);
        let mut y = vec![0.0; 25];
        sh::basis(order, d, &mut y);
        for k in 0..coefficient_count(order) {
            assert!(
                (c.radiance[k][0] - energy * y[k]).abs() < 1e-9 * energy,
                "L[{k}]"
            );
        }
        let mut worst = 0.0f64;
        for nrm in directions() {
            let e = c.irradiance_at(nrm)[1];
            let t = d.dot(nrm);
            let want = energy * truncated_cosine(order, t);
            assert!(
                (e - want).abs() < 1e-9 * energy,
                "order {order}: {e} vs {want}"
            );
            worst = worst.max((e - energy * t.max(0.0)).abs() / energy);
        }
        assert!(worst <= bound + 1e-12, "order {order}: {worst} > {bound}");
        eprintln!("delta: order {order} worst |E_sh − E| / energy over 200 directions {worst:.4}, bound {bound:.4}");
    }
}

#[test]
fn linear_gradient_is_exact_at_order_one() {
    let (a, b) = (1.0f64, 0.5f64);
    let n = 32;
    let level = CubeLevel::from_fn(n, |f, x, y| {
        let d = cube::texel_direction(f, x, y, n);
        let v = (a + b * d[2]) as f32;
        [v, 2.0 * v, 0.5 * v, 1.0]
    });
    for order in [1u32, 2, 4] {
        let c = project(&level, order);
        assert!((c.radiance[0][0] - 2.0 * PI.sqrt() * a).abs() < 1e-6);
        assert!((c.radiance[index(1, 0)][0] - (4.0 * PI / 3.0).sqrt() * b).abs() < 1e-3 * b);
        for dir in directions() {
            let e = c.irradiance_at(dir);
            let want = PI * a + 2.0 * PI / 3.0 * b * dir[2];
            for (ch, s) in [1.0, 2.0, 0.5].iter().enumerate() {
                assert!(
                    (e[ch] - s * want).abs() < 1e-3 * s * PI * a,
                    "order {order} {dir:?}: {} vs {}",
                    e[ch],
                    s * want
                );
            }
        }
    }
}

/// E/π by the exact cosine gather: the cosine kernel over a 90° half-angle, no fixup.
fn exact_gather(src: &CubeLevel) -> CubeLevel {
    let n = src.face_size;
    let mut s = Settings::cubemapgen();
    s.levels = Some(1);
    let mut lp = Plan::new(n, &s).unwrap().levels.remove(0);
    lp.kernel = Kernel::Cosine;
    lp.half_angle_rad = std::f64::consts::FRAC_PI_2;
    lp.requested_half_angle_rad = lp.half_angle_rad;
    lp.cosine_power = 0.0;
    lp.source = Source::Base;
    lp.average_faces = false;
    lp.fixup = Fixup::NONE;
    reference::filter_level(src, &cube::texel_table(n), &lp, Walk::Regions).0
}

/// Differences of an SH irradiance cube from the exact gather, over texels and RGB.
#[derive(Debug)]
struct Difference {
    /// max and mean of |sh − exact| / exact, per texel.
    max_rel: f64,
    mean_rel: f64,
    /// mean |sh − exact| / mean exact (the error relative to the map's mean irradiance).
    mean_abs_over_mean: f64,
    /// max |sh − exact| / (Φ/π), Φ = ∫L dΩ: the quantity the kernel bound limits.
    max_abs_over_flux: f64,
}

fn compare(sh_cube: &CubeLevel, exact: &CubeLevel, flux_over_pi: f64) -> Difference {
    let (mut max, mut sum, mut count, mut abs) = (0.0f64, 0.0f64, 0usize, 0.0f64);
    let (mut abs_sum, mut exact_sum) = (0.0f64, 0.0f64);
    for (s, e) in sh_cube.texels.iter().zip(&exact.texels) {
        for ch in 0..3 {
            let (s, e) = (s[ch] as f64, e[ch] as f64);
            let r = (s - e).abs() / e.abs().max(1e-30);
            max = max.max(r);
            sum += r;
            count += 1;
            abs = abs.max((s - e).abs() / flux_over_pi);
            abs_sum += (s - e).abs();
            exact_sum += e.abs();
        }
    }
    Difference {
        max_rel: max,
        mean_rel: sum / count as f64,
        mean_abs_over_mean: abs_sum / exact_sum,
        max_abs_over_flux: abs,
    }
}

fn flux_over_pi(c: &ShCoefficients) -> f64 {
    // Φ = ∫L dΩ = L00·√(4π) (max over channels), divided by π for the E/π cubes.
    (0..3)
        .map(|ch| c.radiance[0][ch] * (4.0 * PI).sqrt() / PI)
        .fold(0.0, f64::max)
}

#[test]
fn sh_irradiance_is_within_the_known_error_of_the_exact_cosine_gather() {
    let (base, _) = load_cube(&hdri("studio.exr"), Some(24));
    let exact = exact_gather(&base);
    // The gather is the exact cosine integral: against Σ L·max(0, d·n)·Ω / π directly.
    let table = cube::texel_table(base.face_size);
    let mut worst = 0.0f64;
    for (i, out) in table.iter().enumerate().step_by(37) {
        let mut e = 0.0f64;
        for (t, src) in base.texels.iter().zip(&table) {
            e += t[1] as f64 * out.direction.dot(src.direction).max(0.0) * src.solid_angle;
        }
        let e = e / PI;
        worst = worst.max((exact.texels[i][1] as f64 - e).abs() / e);
    }
    eprintln!("gather vs direct cosine integral: worst relative {worst:.2e}");
    let mut results = Vec::new();
    for order in [2u32, 4] {
        let c = project(&base, order);
        let cube = c.irradiance_cube(base.face_size);
        let d = compare(&cube, &exact, flux_over_pi(&c));
        eprintln!("studio 24²: order {order}: {d:?}");
        // The rigorous bound for a non-negative map (plus the discrete gather's own slack).
        assert!(
            d.max_abs_over_flux <= kernel_bound(order) + 2e-3,
            "order {order}: {d:?}"
        );
        results.push(d);
    }
    // studio.exr is small bright lamps in a dark room, close to the delta worst case: the
    // per-texel relative difference is large on the dark side (measured: order 2 mean 27 %,
    // max 640 %; 8.4 % of the mean irradiance), and order 4 is closer on every measure.
    assert!(results[0].mean_abs_over_mean < 0.12, "{results:?}");
    assert!(results[1].mean_rel < results[0].mean_rel, "{results:?}");
    assert!(results[1].max_rel < results[0].max_rel, "{results:?}");
    assert!(
        results[1].mean_abs_over_mean < results[0].mean_abs_over_mean,
        "{results:?}"
    );
}

#[test]
fn gpu_projection_equals_cpu_projection() {
    let Some(gpu) = gpu() else { return };
    let (real, _) = load_cube(&hdri("studio.exr"), Some(64));
    let cases = [
        ("studio 64²", real),
        ("noise 7²", noise_cube(7, 3)),
        ("sun 1²", smooth_cube_with_sun(1)),
        ("sun 45²", smooth_cube_with_sun(45)),
    ];
    for (name, level) in &cases {
        for order in [2u32, 4] {
            let cpu = project(level, order);
            let got = gpu.project_sh(level, order).unwrap();
            assert_eq!(got.len(), coefficient_count(order));
            // Per-coefficient scale Σ |L·Y_lm·Ω| (the f32 error bound of gpu/sh.rs is ~2e-6 of it).
            let table = cube::texel_table(level.face_size);
            let mut scale = vec![[0.0f64; 3]; coefficient_count(order)];
            let mut y = vec![0.0; 25];
            for (t, info) in level.texels.iter().zip(&table) {
                sh::basis(order, info.direction, &mut y);
                for k in 0..scale.len() {
                    for ch in 0..3 {
                        scale[k][ch] += (t[ch] as f64 * y[k] * info.solid_angle).abs();
                    }
                }
            }
            let mut worst = 0.0f64;
            for k in 0..got.len() {
                for ch in 0..3 {
                    let r = (got[k][ch] - cpu.radiance[k][ch]).abs() / scale[k][ch].max(1e-30);
                    worst = worst.max(r);
                    assert!(
                        r < 1e-5,
                        "{name} order {order} k={k} ch={ch}: gpu {} cpu {} (scale {})",
                        got[k][ch],
                        cpu.radiance[k][ch],
                        scale[k][ch]
                    );
                }
            }
            let r00 = (got[0][0] - cpu.radiance[0][0]).abs() / cpu.radiance[0][0];
            assert!(r00 < 1e-5, "{name}: L00 relative {r00}");
            eprintln!("{name} order {order}: worst |gpu − cpu| / Σ|LYΩ| {worst:.2e}, L00 relative {r00:.2e}");
        }
    }
}

#[test]
fn irradiance_runs_on_both_executors_and_writes_json() {
    let base = smooth_cube_with_sun(16);
    let made = irradiance(&Reference::default(), &base, 2, 8, 0.01).unwrap();
    let c = &made.coefficients;
    assert_eq!(made.cube.face_size, 8);
    assert_eq!(c.radiance.len(), 9);
    let json = serde_json::to_value(c.to_json()).unwrap();
    assert_eq!(json["coefficient_count"], 9);
    assert_eq!(json["radiance"].as_array().unwrap().len(), 9);
    assert!(json["convention"]
        .as_str()
        .unwrap()
        .contains("Condon-Shortley"));
    let e00 = json["irradiance"][0][0].as_f64().unwrap();
    assert!((e00 - PI * c.radiance[0][0]).abs() < 1e-12 * e00);
    assert!(irradiance(&Reference::default(), &base, 5, 8, 0.01).is_err());
    if let Some(g) = gpu_executor() {
        let made_g = irradiance(&g, &base, 4, 8, 0.01).unwrap();
        let cc = project(&base, 4);
        let cg = &made_g.coefficients;
        assert!((cg.radiance[0][1] - cc.radiance[0][1]).abs() < 1e-5 * cc.radiance[0][1]);
        assert_eq!(made_g.cube.face_size, 8);
    }
}

/// What a bake builds ahead for its irradiance cube (`irradiance_passes`, through
/// `Executor::prepare_also`) is what the irradiance then runs: the convolution from the source
/// it starts on, and a probe of the exact convolution, which gathers from the base. Building
/// them ahead (and warming each once) changes no value of the cube or the coefficients.
#[test]
fn the_irradiance_passes_built_ahead_are_the_ones_it_runs() {
    use cubefilter::exec::{Also, Executor};
    use cubefilter::job::irradiance::irradiance_passes;
    let mut base = smooth_cube(64);
    let sun = glam::DVec3::new(0.3, 0.8, -0.5);
    cubefilter::measure::scenes::add_sun(&mut base, sun, 1.0, [3e4; 3]);
    let (convolution, exact) = irradiance_passes(64, 16).unwrap();
    assert_eq!(exact.source, Source::Base);
    let made = irradiance(&Reference::default(), &base, 2, 16, 0.01).unwrap();
    assert_eq!(
        made.measured.convolution_source,
        Some(convolution.levels[0].source)
    );
    let (Some(cold), Some(warm)) = (gpu_executor(), gpu_executor()) else {
        return;
    };
    let also = Also {
        plans: std::slice::from_ref(&convolution),
        probes: std::slice::from_ref(&exact),
        sh: Some((64, 2)),
    };
    warm.prepare_also(&also).unwrap();
    let a = irradiance(&cold, &base, 2, 16, 0.01).unwrap();
    let b = irradiance(&warm, &base, 2, 16, 0.01).unwrap();
    assert_eq!(a.cube.texels, b.cube.texels);
    assert_eq!(a.coefficients.radiance, b.coefficients.radiance);
    assert_eq!(
        a.measured.convolution_source,
        made.measured.convolution_source
    );
}

/// By default the irradiance cube is within 1 % of the exact cosine convolution: on a map with
/// a sun the SH cube misses that, so the cube written is the convolution, and the error the
/// bake measured agrees with the true one (every texel gathered exactly here).
#[test]
fn irradiance_is_the_convolution_where_sh_misses_the_target() {
    let mut base = smooth_cube(64);
    let sun = glam::DVec3::new(0.3, 0.8, -0.5);
    cubefilter::measure::scenes::add_sun(&mut base, sun, 1.0, [3e4; 3]);
    let made = irradiance(&Reference::default(), &base, 2, 16, 0.01).unwrap();
    let m = &made.measured;
    assert!(m.sh_error.estimate > 0.01, "{m:?}");
    assert_eq!(m.cube, "convolution", "{m:?}");
    // From the 32² pyramid level, not the base.
    assert_eq!(m.convolution_source, Some(Source::Pyramid(1)), "{m:?}");
    let lp = cubefilter::plan::irradiance_plan(64, 16, Source::Base)
        .unwrap()
        .levels
        .remove(0);
    let exact = reference::filter_level(&base, &cube::texel_table(64), &lp, Walk::Regions).0;
    let truth = cubefilter::measure::metrics::level_metrics(&made.cube, &exact).rel_l1;
    assert!(truth < 0.01, "true error {truth}, {m:?}");
    let measured = m.convolution_error.as_ref().unwrap().estimate;
    assert!(
        (measured - truth).abs() < 0.2 * truth + 1e-5,
        "{measured} vs {truth}"
    );
    let sh_truth =
        cubefilter::measure::metrics::level_metrics(&made.coefficients.irradiance_cube(16), &exact)
            .rel_l1;
    assert!(
        (m.sh_error.estimate / sh_truth - 1.0).abs() < 0.2,
        "SH: measured {} true {sh_truth}",
        m.sh_error.estimate
    );
}

/// The README table: SH order 2 and 4 against the exact cosine gather on every bundled HDRI
/// at 64². `cargo test --release --test sh -- --ignored --nocapture measure`
#[test]
#[ignore]
fn measure_sh_against_exact_gather_on_bundled_hdris() {
    let dir = test_data().join("hdri");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    names.sort();
    println!("| map | order 2 max | order 2 mean | order 2 mean abs / mean E | order 4 max | order 4 mean | order 4 mean abs / mean E | order 2 max abs / (Φ/π) | order 4 max abs / (Φ/π) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for path in names {
        let (base, _) = load_cube(&path, Some(64));
        let exact = exact_gather(&base);
        let mut row = format!("| {} ", path.file_stem().unwrap().to_string_lossy());
        let mut abs = String::new();
        for order in [2u32, 4] {
            let c = project(&base, order);
            let d = compare(&c.irradiance_cube(64), &exact, flux_over_pi(&c));
            row += &format!(
                "| {:.1} % | {:.2} % | {:.2} % ",
                100.0 * d.max_rel,
                100.0 * d.mean_rel,
                100.0 * d.mean_abs_over_mean
            );
            abs += &format!("| {:.2} % ", 100.0 * d.max_abs_over_flux);
        }
        println!("{row}{abs}|");
    }
}

/// `bake --irradiance` by default: within 1 % relative L1 of the exact cosine convolution on
/// the lamp-lit maps where SH order 2 is 11–27 % off (the cube is then the convolution), and
/// on an open map where SH may hold. Truth is the f64 convolution at every texel.
#[test]
fn default_irradiance_is_within_one_percent_of_the_convolution() {
    for name in ["lab.exr", "studio.exr", "venice.exr"] {
        let (base, _) = load_cube(&hdri(name), Some(64));
        let made = irradiance(&Reference::default(), &base, 2, 32, 0.01).unwrap();
        let lp = cubefilter::plan::irradiance_plan(64, 32, Source::Base)
            .unwrap()
            .levels
            .remove(0);
        let exact = reference::filter_level(&base, &cube::texel_table(64), &lp, Walk::Regions).0;
        let truth = cubefilter::measure::metrics::level_metrics(&made.cube, &exact).rel_l1;
        println!(
            "{name}: {} cube, true error {truth:.2e}, measured {:?}",
            made.measured.cube, made.measured
        );
        assert!(truth < 0.01, "{name}: {truth}");
    }
}
