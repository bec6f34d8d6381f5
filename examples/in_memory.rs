//! An engine's second way in: its own faces in memory (six N×N faces of linear RGBA f32,
//! +X −X +Y −Y +Z −Z), baked on its own wgpu device, written as the CLI would write them —
//! or kept in memory for upload.
//!
//! `cargo run --release --example in_memory -- [OUTPUT]` (default out/in_memory.ktx2).

use std::path::PathBuf;

use cubefilter::exec::Executor;
use cubefilter::geometry::cube;
use cubefilter::gpu::{Gpu, GpuExecutor, GpuOptions};
use cubefilter::io::SanitizeOptions;
use cubefilter::job::{self, OutputOptions};
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::Reference;
use cubefilter::CubeLevel;

fn main() -> cubefilter::Result<()> {
    let output = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from("out/in_memory.ktx2"), PathBuf::from);

    // An engine's environment: a sky gradient with a small, very bright sun.
    let n = 64;
    let sun = [0.3f64, 0.8, 0.52];
    let faces = CubeLevel::from_fn(n, |face, x, y| {
        let d = cube::texel_direction(face, x, y, n);
        let sky = 0.2 + 0.8 * d[1].max(0.0);
        let cos_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
        let v = if cos_sun > 0.9995 { 5e4 } else { sky };
        [v as f32, v as f32, (v * 1.2) as f32, 1.0]
    });

    // The engine's device would go to `Gpu::from_device(device, queue, adapter_info)`; here
    // the library opens one, or falls back to the reference where no adapter exists.
    let executor: Box<dyn Executor> = match Gpu::new() {
        Ok(gpu) => Box::new(GpuExecutor {
            gpu,
            options: GpuOptions::default(),
        }),
        Err(e) => {
            eprintln!("warning: {e}; using the CPU reference");
            Box::new(Reference::default())
        }
    };

    // In memory: the mip chain, ready to upload.
    let settings = Settings::cmft();
    let plan = Plan::new(n, &settings)?;
    let (mips, levels) = executor.bake(&faces, &plan, &mut |_| {})?;
    println!(
        "{} levels in memory, {} inside-cone taps, on {}",
        mips.levels.len(),
        levels.iter().map(|l| l.texels_inside).sum::<u64>(),
        executor.name()
    );

    // As a file with the CLI's metadata and report (sanitized first, like a file input).
    let outcome = job::bake_faces(
        executor.as_ref(),
        faces,
        &output,
        &SanitizeOptions::default(),
        &settings,
        &OutputOptions::default(),
    )?;
    println!("wrote {} and its report", outcome.report.output);
    Ok(())
}
