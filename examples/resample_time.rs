//! Times reading and resampling a lat-long map into a cube, the two CPU stages before a bake:
//!
//! ```text
//! cargo run --release --example resample_time -- MAP.exr FACE_SIZE
//! cargo run --release --example resample_time -- WIDTH HEIGHT FACE_SIZE   # a synthetic map
//! ```
//!
//! A map file is read as a bake reads it ([`read_latlong_cube`]: an OpenEXR map streamed a
//! band of rows at a time), with the host memory it took.
use std::time::Instant;

use cubefilter::io::{latlong_into_cube, read_latlong_cube, Image, LatLongConvention};
use cubefilter::job::memory::peak_host_bytes;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |i: usize| -> u32 { args[i].parse().expect("a whole number") };
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let convention = LatLongConvention::Gltf;
    let (cube, n) = match args.len() {
        2 => {
            let n = number(1);
            let made = read_latlong_cube(args[0].as_ref(), n, &Default::default(), convention)
                .unwrap_or_else(|e| panic!("{}: {e}", args[0]));
            println!(
                "{} → {n}²: read in {:.2} s, resampled in {:.2} s; map pixels held at most \
                 {:.3} GiB, the cube {:.3} GiB, host peak {:.3} GiB",
                args[0],
                made.decode_ms / 1e3,
                made.resample_ms / 1e3,
                gib(made.map_bytes),
                gib(16 * made.cube.texels.len() as u64),
                gib(peak_host_bytes().unwrap_or(0)),
            );
            (made.cube, n)
        }
        3 => {
            let (w, h, n) = (number(0), number(1), number(2));
            let mut image = Image::new(w, h);
            for (i, p) in image.pixels.iter_mut().enumerate() {
                let v = 1.0 + ((i as u32 % w) * 7 + (i as u32 / w) * 13) as f32 % 17.0 * 0.1;
                *p = [v, 0.5 * v, 0.25 * v, 1.0];
            }
            let start = Instant::now();
            let cube = latlong_into_cube(image, n, convention);
            let s = start.elapsed().as_secs_f64();
            println!("{w}×{h} → {n}² resampled in {s:.2} s");
            (cube, n)
        }
        _ => panic!("usage: resample_time MAP FACE_SIZE | WIDTH HEIGHT FACE_SIZE"),
    };
    println!("{n}² energy {:.6e}", cube.energy()[0]);
}
