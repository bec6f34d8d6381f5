//! What the host timing examples share (`host_pyramid_time`, `upsample_time`): their
//! whole-number arguments, the bundled city.exr at a face size, the best of a few runs of a
//! piece of host work, and checksums of the bits it made, so that a change can be seen to
//! leave them alone.

use std::path::Path;
use std::time::Instant;

use cubefilter::job::{load_input, LoadOptions};
use cubefilter::CubeLevel;

/// Argument `i` (after the program's name) as a whole number, `default` where it is absent.
pub fn number_arg(i: usize, default: u32) -> u32 {
    std::env::args()
        .nth(i + 1)
        .map_or(default, |a| a.parse().expect("a whole number"))
}

/// city.exr resampled to a `size`² cube, as a bake loads it.
pub fn city(size: u32) -> cubefilter::Result<CubeLevel> {
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hdri/city.exr");
    Ok(load_input(&input, Some(size), &LoadOptions::default().sanitize)?.0)
}

/// A checksum of `bits`, in order.
pub fn checksum(bits: impl Iterator<Item = u64>) -> u64 {
    bits.fold(0u64, |h, b| {
        h.rotate_left(5) ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15)
    })
}

/// The checksum of a level's texels' bits.
pub fn level_checksum(level: &CubeLevel) -> u64 {
    checksum(level.texels.iter().flatten().map(|v| v.to_bits() as u64))
}

/// `work` run `runs` times: the best time and every time (ms), and what the last run made.
pub fn best_of<T>(runs: usize, work: impl Fn() -> T) -> (f64, Vec<f64>, T) {
    let mut times = Vec::with_capacity(runs);
    let mut made = None;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let this = work();
        times.push(start.elapsed().as_secs_f64() * 1e3);
        // The last run's result dropped outside the timing.
        made = Some(this);
    }
    let best = times.iter().copied().fold(f64::MAX, f64::min);
    (best, times, made.expect("at least one run"))
}
