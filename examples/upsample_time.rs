//! Times the host's upsampling of a level gathered at a smaller size (`geometry::upsample`):
//! city.exr resampled to a face size, halved to the gathered size, then upsampled back, the
//! best of seven runs (on one core under `taskset -c 0`), with a checksum of the bits it made
//! so that a change can be seen to leave them alone.
//!
//! `cargo run --release --example upsample_time -- [FROM] [TO]` (defaults 128 and 512).

#[path = "shared/host_timing.rs"]
mod host_timing;

use cubefilter::geometry::pyramid::reduce;
use cubefilter::geometry::upsample;
use host_timing::{best_of, city, level_checksum, number_arg};

fn main() -> cubefilter::Result<()> {
    let (from, to) = (number_arg(0, 128), number_arg(1, 512));
    let mut small = city(to)?;
    while small.face_size > from {
        small = reduce(&small);
    }
    // The checksum outside the timed runs: the upsample alone is timed.
    let (best, times, up) = best_of(7, || upsample(&small, to));
    let sum = level_checksum(&up);
    println!(
        "{}² → {to}²: best {best:.2} ms of {times:.1?}, checksum {sum:016x}",
        small.face_size
    );
    Ok(())
}
