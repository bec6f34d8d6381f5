//! Times reading and resampling a lat-long map into a cube, the two CPU stages before a bake:
//!
//! ```text
//! cargo run --release --example resample_time -- MAP.exr FACE_SIZE
//! cargo run --release --example resample_time -- WIDTH HEIGHT FACE_SIZE   # a synthetic map
//! ```
use std::time::Instant;

use cubefilter::io::{latlong_into_cube, read_latlong, Image, LatLongConvention, SanitizeOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |i: usize| -> u32 { args[i].parse().expect("a whole number") };
    let start = Instant::now();
    let (image, n) = match args.len() {
        2 => {
            let n = number(1);
            let (image, _) = read_latlong(args[0].as_ref(), n, &SanitizeOptions::default())
                .unwrap_or_else(|e| panic!("{}: {e}", args[0]));
            (image, n)
        }
        3 => {
            let (w, h) = (number(0), number(1));
            let mut image = Image::new(w, h);
            for (i, p) in image.pixels.iter_mut().enumerate() {
                let v = 1.0 + ((i as u32 % w) * 7 + (i as u32 / w) * 13) as f32 % 17.0 * 0.1;
                *p = [v, 0.5 * v, 0.25 * v, 1.0];
            }
            (image, number(2))
        }
        _ => panic!("usage: resample_time MAP FACE_SIZE | WIDTH HEIGHT FACE_SIZE"),
    };
    let (w, h) = (image.width, image.height);
    println!("{w}×{h} read in {:.2} s", start.elapsed().as_secs_f64());
    let start = Instant::now();
    let cube = latlong_into_cube(image, n, LatLongConvention::Gltf);
    let energy = cube.energy();
    println!(
        "{w}×{h} → {n}² resampled in {:.2} s (energy {:.6e})",
        start.elapsed().as_secs_f64(),
        energy[0]
    );
}
