//! The exact gather bounded from blocks of the base (`bounded.rs`): what its proven slack and
//! its cost are, level by level and block size by block size, against the f64 exact gather at
//! the same texels. Measured for the check's exact values on lavapipe and not kept there (see
//! docs/measurements.md, "Exact values bounded on the host"); kept here as the tool that
//! measured it, and as the proof's check: the run fails if an exact value lies outside its
//! slack, and its tests (`bounded.rs`, run by `cargo test` with the suite) check the bound on
//! a small lit base at every level of both schedules.
//!
//! `cargo run --release --example bounded_gather -- [SIZE] [TEXELS]` (defaults 128 and 12
//! texels a level): city.exr and city with a 1° sun of 3e4, cmft and GGX presets, blocks of
//! 2¹…2⁴ base texels a side.

use std::time::Instant;

use cubefilter::geometry::{cube, region};
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::gather::{gather, Falloff, Walk};

mod bounded;
// The scenes the estimator examples share; this one reads only two of them.
#[allow(dead_code)]
#[path = "../shared/scenes.rs"]
mod shared;

use bounded::{Blocks, BoundedGather};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = args
        .first()
        .map_or(128, |a| a.parse().expect("a face size"));
    let texels: u32 = args
        .get(1)
        .map_or(12, |a| a.parse().expect("a texel count"));
    let (bundled, suns) = shared::scenes(size)?;
    let table = cube::texel_table(size);
    let mut outside = 0;
    println!("| scene | preset | k | build ms | level | slack / value | most off / slack | bounded ms a texel | exact f64 ms a texel | exact taps a texel |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (name, base) in [&bundled[2], &suns[0]] {
        for (preset, settings) in [("cmft", Settings::cmft()), ("ggx", Settings::ggx())] {
            let plan = Plan::new(size, &settings)?;
            let mut blocks: Option<Blocks> = None;
            for k in 1..=4u32 {
                if !size.is_multiple_of(1 << k) || size >> k < 2 {
                    break;
                }
                let started = Instant::now();
                let made = match blocks.take() {
                    None => Blocks::new(base, &table, k, true),
                    Some(finer) => finer.coarser(&table),
                };
                let build = ms(started);
                for m in 2..plan.levels.len() as u32 {
                    let lp = plan.exact_level(m);
                    let Some(bounded) = BoundedGather::new(base, &table, &made, &lp) else {
                        continue;
                    };
                    let n = lp.face_size;
                    let count = (6 * n * n).min(texels);
                    let axes: Vec<glam::DVec3> = (0..count)
                        .map(|i| {
                            let t = i * (6 * n * n / count);
                            let (face, rem) = ((t / (n * n)) as usize, t % (n * n));
                            cube::output_direction(face, rem % n, rem / n, n, 0)
                        })
                        .collect();
                    let started = Instant::now();
                    let values: Vec<_> = axes.iter().map(|&a| bounded.gather(a)).collect();
                    let bounded_ms = ms(started) / count as f64;
                    let falloff = Falloff::new(&lp);
                    let cone = region::region_cone(lp.half_angle_rad, size);
                    let started = Instant::now();
                    let exact: Vec<[f64; 4]> = axes
                        .iter()
                        .map(|&a| {
                            let walk = Walk::Regions;
                            gather(base, &table, &falloff, &cone, true, None, a, walk).0
                        })
                        .collect();
                    let exact_ms = ms(started) / count as f64;
                    let (mut slack, mut value, mut worst) = (0.0, 0.0, 0.0f64);
                    for (b, e) in values.iter().zip(&exact) {
                        for ((&v, &s), &e) in b.value.iter().zip(&b.slack).zip(e) {
                            let off = (v - e).abs();
                            if off > s + 1e-9 * e.abs() {
                                outside += 1;
                            }
                            if s > 0.0 {
                                worst = worst.max(off / s);
                            }
                            slack += s;
                            value += e.abs();
                        }
                    }
                    println!(
                        "| {name} | {preset} | {k} | {build:.1} | {m} | {:.1e} | {worst:.3} | {bounded_ms:.3} | {exact_ms:.3} | {:.0} |",
                        slack / value,
                        lp.expected_taps
                    );
                }
                blocks = Some(made);
            }
        }
    }
    if outside > 0 {
        eprintln!("{outside} exact values lay outside their slack");
        std::process::exit(1);
    }
    Ok(())
}

/// Milliseconds since `t`.
fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
