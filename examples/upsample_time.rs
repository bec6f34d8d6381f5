//! Times the host's upsampling of a level gathered at a smaller size (`geometry::upsample`):
//! city.exr resampled to a face size, halved to the gathered size, then upsampled back, each the
//! best of seven runs on all cores and on one, with a checksum of the bits it made so that a
//! change can be seen to leave them alone.
//!
//! `cargo run --release --example upsample_time -- [FROM] [TO]` (defaults 128 and 512).

use std::path::Path;
use std::time::Instant;

use cubefilter::geometry::pyramid::reduce;
use cubefilter::geometry::upsample;
use cubefilter::job::{load_input, LoadOptions};

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |i: usize, default: u32| {
        args.get(i)
            .map_or(default, |a| a.parse().expect("a whole number"))
    };
    let (from, to) = (number(0, 128), number(1, 512));
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hdri/city.exr");
    let (mut small, _) = load_input(&input, Some(to), &LoadOptions::default().sanitize)?;
    while small.face_size > from {
        small = reduce(&small);
    }
    let mut times = Vec::new();
    let mut sum = 0u64;
    for _ in 0..7 {
        let start = Instant::now();
        let up = upsample(&small, to);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        sum = up.texels.iter().flatten().fold(0u64, |h, v| {
            h.rotate_left(5) ^ (v.to_bits() as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        });
    }
    let best = times.iter().copied().fold(f64::MAX, f64::min);
    println!(
        "{}² → {to}²: best {best:.2} ms of {times:.1?}, checksum {sum:016x}",
        small.face_size
    );
    Ok(())
}
