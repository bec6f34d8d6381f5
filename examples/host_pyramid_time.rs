//! Times the host's pyramid work of a bake by moments (`geometry::pyramid`): the energy
//! moments of a pyramid level straight from the base (`base_moments`), the solid-angle
//! halvings down to a level (`HostPyramid::level`) and one halving of the base (`reduce`), on
//! city.exr resampled to a face size; each the best of five runs, with a checksum of what it
//! made so that a change can be seen to leave the bits alone.
//!
//! `cargo run --release --example host_pyramid_time -- [SIZE] [LEVEL]` (defaults 512 and 2).

use std::time::Instant;

#[path = "shared/host_timing.rs"]
mod host_timing;

use cubefilter::geometry::pyramid::{base_moments, reduce, HostPyramid};
use host_timing::{best_of, checksum, city, level_checksum, number_arg};

fn main() -> cubefilter::Result<()> {
    let (size, level) = (number_arg(0, 512), number_arg(1, 2));
    let base = city(size)?;
    let best = |what: &str, f: &dyn Fn() -> u64| {
        let (best, times, sum) = best_of(5, f);
        println!("{what:>34}: best {best:7.2} ms of {times:.1?}, checksum {sum:016x}");
    };
    println!("city.exr at {size}², moments and halvings to level {level}");
    let start = Instant::now();
    let table = cubefilter::geometry::cube::face_solid_angles(size);
    println!(
        "{:>34}: {:7.2} ms (first call, then kept), {} texels",
        "face_solid_angles",
        start.elapsed().as_secs_f64() * 1e3,
        table.len()
    );
    best("base_moments", &|| {
        let m = base_moments(&base, level);
        checksum(m.iter().flatten().map(|v| v.to_bits()))
    });
    best("HostPyramid::level", &|| {
        let mut host = HostPyramid::default();
        level_checksum(host.level(&base, level))
    });
    best("reduce (one halving of the base)", &|| {
        level_checksum(&reduce(&base))
    });
    Ok(())
}
