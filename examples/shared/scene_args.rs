//! The arguments the single-scene examples share (`zonal_harmonics`, `split_tail`):
//! `[INPUT] [SIZE] [sun]`, defaulting to the bundled city.exr at 256², `sun` compositing a 1°
//! disc of 3e4 at 0.3, 0.8, −0.5 onto it.

use cubefilter::gpu::{Gpu, GpuExecutor};
use cubefilter::job::load_input;
use cubefilter::measure::scenes::add_sun;
use cubefilter::CubeLevel;
use glam::DVec3;

/// The input's name, the face size and the base as the arguments ask, and a GPU executor.
pub fn scene_from_args() -> cubefilter::Result<(String, u32, CubeLevel, GpuExecutor)> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = args
        .first()
        .map_or("tests/data/hdri/city.exr", String::as_str)
        .to_string();
    let size: u32 = args.get(1).map_or(256, |a| a.parse().expect("a face size"));
    let (mut base, _) = load_input(input.as_ref(), Some(size), &Default::default())?;
    if args.get(2).map(String::as_str) == Some("sun") {
        let sun = DVec3::new(0.3, 0.8, -0.5).normalize();
        add_sun(&mut base, sun, 1.0, [3e4, 2.9e4, 2.6e4]);
    }
    let gpu = GpuExecutor {
        gpu: Gpu::new()?,
        options: Default::default(),
    };
    Ok((input, size, base, gpu))
}
