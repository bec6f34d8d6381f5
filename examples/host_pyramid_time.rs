//! Times the host's pyramid work of a bake by moments (`geometry::pyramid`): the energy
//! moments of a pyramid level straight from the base (`base_moments`), the solid-angle
//! halvings down to a level (`HostPyramid::level`) and one halving of the base (`reduce`), on
//! city.exr resampled to a face size; each the best of five runs, with a checksum of what it
//! made so that a change can be seen to leave the bits alone.
//!
//! `cargo run --release --example host_pyramid_time -- [SIZE] [LEVEL]` (defaults 512 and 2).

use std::path::Path;
use std::time::Instant;

use cubefilter::geometry::pyramid::{base_moments, reduce, HostPyramid};
use cubefilter::job::{load_input, LoadOptions};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |i: usize, default: u32| {
        args.get(i)
            .map_or(default, |a| a.parse().expect("a whole number"))
    };
    let (size, level) = (number(0, 512), number(1, 2));
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hdri/city.exr");
    let (base, _) = load_input(&input, Some(size), &LoadOptions::default().sanitize)?;
    let best = |what: &str, f: &dyn Fn() -> u64| {
        let mut times = Vec::new();
        let mut sum = 0;
        for _ in 0..5 {
            let start = Instant::now();
            sum = f();
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
        let best = times.iter().copied().fold(f64::MAX, f64::min);
        println!("{what:>34}: best {best:7.2} ms of {times:.1?}, checksum {sum:016x}");
    };
    let bits = |values: &mut dyn Iterator<Item = u64>| {
        values.fold(0u64, |h, b| {
            h.rotate_left(5) ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        })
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
        bits(&mut m.iter().flatten().map(|v| v.to_bits()))
    });
    best("HostPyramid::level", &|| {
        let mut host = HostPyramid::default();
        let l = host.level(&base, level);
        bits(&mut l.texels.iter().flatten().map(|v| v.to_bits() as u64))
    });
    best("reduce (one halving of the base)", &|| {
        let l = reduce(&base);
        bits(&mut l.texels.iter().flatten().map(|v| v.to_bits() as u64))
    });
    Ok(())
}
