//! The cmft schedule's wide levels (small cosine powers n) by a zonal-harmonic product against
//! the exact gather: the base projected onto SH up to order L (on the host, f64, one core:
//! `reference::sh::radiance_coefficients`), each level's lobe (cosⁿθ inside the gather's cone,
//! as the gather weighs it) expanded by Funk–Hecke, g_l = 2π ∫ cosⁿθ P_l(cos θ) d(cos θ) over
//! the cone, and the level evaluated as Σ_lm (g_l / g_0) L_lm Y_lm(d) at each texel direction.
//! Prints, per level and order, the solid-angle-weighted relative L1 against the exact bake's
//! level and the times beside the gather's. A measurement, not a test.
//!
//! `cargo run --release --example zonal_harmonics -- [INPUT] [SIZE] [sun]` (defaults: the bundled
//! city.exr, 256; `sun` composites a 1° disc of 3e4 at 0.3, 0.8, −0.5 onto it).

use std::f64::consts::PI;
use std::time::Instant;

use cubefilter::exec::Executor;
use cubefilter::geometry::cube;
use cubefilter::geometry::cubemap::average_faces;
use cubefilter::geometry::sh::{basis_factors, basis_with, coefficient_count, index};
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::sh::radiance_coefficients;
use cubefilter::CubeLevel;

/// Orders the base is projected to.
const ORDERS: [u32; 6] = [2, 4, 8, 12, 16, 24];
/// Levels whose cosine power is at most this are compared.
const MAX_POWER: f64 = 64.0;

#[path = "shared/scene_args.rs"]
mod scene_args;
use scene_args::scene_from_args;

fn main() -> cubefilter::Result<()> {
    let (input, size, base, gpu) = scene_from_args()?;
    // Only the compared levels are gathered (each from the base, so a plan of them alone).
    let mut plan = Plan::new(size, &Settings::cmft().exact())?;
    plan.levels
        .retain(|l| l.cosine_power <= MAX_POWER && !l.copy_source);
    // Pipelines first, so that each level's time is its gather's.
    gpu.prepare(&plan)?;
    let (exact, reports) = gpu.bake(&base, &plan, &mut |_| {})?;
    println!("{input} at {size}², cmft exact on {}", gpu.name());
    println!("| level | size | n | half-angle° | gather ms | order | projection ms | evaluation ms | relative L1 |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for order in ORDERS {
        let started = Instant::now();
        let coefficients = radiance_coefficients(&base, order);
        let projection_ms = started.elapsed().as_secs_f64() * 1e3;
        for (i, lp) in plan.levels.iter().enumerate() {
            let started = Instant::now();
            let g = lobe_coefficients(lp.cosine_power, lp.half_angle_rad.cos(), order);
            let mut level = evaluate(&coefficients, &g, order, lp.face_size);
            // cmft's last level is the mean of its six texels, as the bake makes it.
            if lp.average_faces {
                average_faces(&mut level);
            }
            let evaluation_ms = started.elapsed().as_secs_f64() * 1e3;
            let m = lp.level;
            let error = level_metrics(&level, &exact.levels[i]).rel_l1;
            println!(
                "| {m} | {} | {:.2} | {:.1} | {:.1} | {order} | {projection_ms:.0} | {evaluation_ms:.1} | {error:.2e} |",
                lp.face_size,
                lp.cosine_power,
                lp.half_angle_rad.to_degrees(),
                reports[i].milliseconds,
            );
        }
    }
    Ok(())
}

/// g_l / g_0 for l = 0..=order, g_l = 2π ∫ tⁿ P_l(t) dt over [c0, 1] (Simpson's rule).
fn lobe_coefficients(n: f64, c0: f64, order: u32) -> Vec<f64> {
    let steps = 20_000;
    let h = (1.0 - c0) / steps as f64;
    let mut g = vec![0.0; order as usize + 1];
    for i in 0..=steps {
        let t = c0 + i as f64 * h;
        let w = match i {
            0 => 1.0,
            _ if i == steps => 1.0,
            _ if i % 2 == 1 => 4.0,
            _ => 2.0,
        } * h
            / 3.0;
        let f = t.max(0.0).powf(n);
        // P_l(t) by Bonnet's recursion.
        let (mut p0, mut p1) = (1.0, t);
        for (l, gl) in g.iter_mut().enumerate() {
            let p = match l {
                0 => 1.0,
                1 => t,
                _ => {
                    let p2 = ((2 * l - 1) as f64 * t * p1 - (l - 1) as f64 * p0) / l as f64;
                    (p0, p1) = (p1, p2);
                    p2
                }
            };
            *gl += 2.0 * PI * w * f * p;
        }
    }
    let g0 = g[0];
    g.iter().map(|v| v / g0).collect()
}

/// The level of face size `n` at each texel's direction: Σ_lm g_l L_lm Y_lm(d).
fn evaluate(coefficients: &[[f64; 3]], g: &[f64], order: u32, n: u32) -> CubeLevel {
    let factors = basis_factors(order);
    let mut y = vec![0.0; coefficient_count(order)];
    let texels = cube::texel_table(n)
        .iter()
        .map(|info| {
            basis_with(order, &factors, info.direction, &mut y);
            let mut v = [0.0f64; 3];
            for l in 0..=order {
                for m in -(l as i32)..=(l as i32) {
                    let k = index(l, m);
                    for c in 0..3 {
                        v[c] += g[l as usize] * coefficients[k][c] * y[k];
                    }
                }
            }
            [v[0] as f32, v[1] as f32, v[2] as f32, 1.0]
        })
        .collect();
    CubeLevel {
        face_size: n,
        texels,
    }
}
