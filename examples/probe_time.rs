//! Times the accuracy check's exact probes on the device, level by level, at 1 to 512 listed
//! texels: what one exact texel of each level costs, and what a probe pays whatever its
//! texels (its submission, and at large faces the weighted base's upload, made per call
//! here and once per check in a bake). Each probe runs once to warm up and is then timed
//! three times on one device, as the check's probes share one.
//!
//! `cargo run --release --example probe_time -- [SIZE]` (default 256: city.exr, cmft preset).

use std::path::Path;
use std::time::Instant;

use cubefilter::exec::{Executor, Probe};
use cubefilter::gpu::{Gpu, GpuExecutor, GpuOptions};
use cubefilter::job::{load_input, LoadOptions};
use cubefilter::plan::{Plan, Settings};

fn main() -> cubefilter::Result<()> {
    let size: u32 = std::env::args()
        .nth(1)
        .map_or(256, |a| a.parse().expect("a face size"));
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hdri/city.exr");
    let (base, _) = load_input(&input, Some(size), &LoadOptions::default().sanitize)?;
    let plan = Plan::new(size, &Settings::cmft())?;
    let executor = GpuExecutor {
        gpu: Gpu::new()?,
        options: GpuOptions::default(),
    };
    executor.prepare(&plan)?;
    cubefilter::job::check::prepare(&executor, &plan)?;
    println!("| level | exact taps a texel | texels | ms a probe | ms a texel | taps/s |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for m in 0..plan.levels.len() as u32 {
        let lp = plan.exact_level(m);
        let total = 6 * lp.face_size * lp.face_size;
        for count in [1u32, 8, 64, 512] {
            let count = count.min(total);
            // Spread over the level, as a sample's texels are.
            let step = total / count;
            let texels: Vec<u32> = (0..count).map(|i| i * step + step / 2).collect();
            let probes = [Probe {
                level: &lp,
                texels: &texels,
            }];
            executor.probe(&base, &probes)?;
            let runs = 3;
            let started = Instant::now();
            for _ in 0..runs {
                executor.probe(&base, &probes)?;
            }
            let ms = started.elapsed().as_secs_f64() * 1e3 / runs as f64;
            let taps = count as f64 * lp.expected_taps;
            println!(
                "| {m} | {:.0} | {count} | {ms:.2} | {:.3} | {:.2e} |",
                lp.expected_taps,
                ms / count as f64,
                taps / (ms / 1e3)
            );
            if count == total {
                break;
            }
        }
    }
    Ok(())
}
