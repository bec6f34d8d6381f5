//! A map with an outdoor sun, for measuring accuracy where it is hardest: a bundled map (or any
//! input) as a cube, with a disc of the given diameter and radiance composited on, written as
//! a 6:1 strip EXR that `cubefilter bake` reads.
//!
//! `cargo run --release --example sun_map -- INPUT OUTPUT.exr [SIZE] [DIAMETER_DEG] [RADIANCE] [X,Y,Z]`
//! (defaults: 256, 1°, 3e4, the direction 0.3,0.8,-0.5: a sun 53° above the horizon).

use std::path::PathBuf;

use cubefilter::io::{self, LatLongConvention, Layout};
use cubefilter::job::{load_input, LoadOptions};
use cubefilter::measure::scenes::add_sun;

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: sun_map INPUT OUTPUT.exr [SIZE] [DIAMETER_DEG] [RADIANCE] [X,Y,Z]");
        std::process::exit(2);
    }
    let number = |i: usize, default: f64| -> f64 {
        args.get(i)
            .map_or(default, |a| a.parse().expect("a number"))
    };
    let size = number(2, 256.0) as u32;
    let diameter = number(3, 1.0);
    let radiance = number(4, 3e4) as f32;
    let sun = cubefilter::measure::scenes::direction_arg(
        args.get(5).map(String::as_str),
        glam::DVec3::new(0.3, 0.8, -0.5),
    );
    let defaults = LoadOptions::default();
    let (mut cube, _) = load_input(&PathBuf::from(&args[0]), Some(size), &defaults.sanitize)?;
    add_sun(&mut cube, sun, diameter, [radiance; 3]);
    let image = io::cube_to_image(&cube, Layout::HorizontalStrip, LatLongConvention::default());
    io::write_exr(&PathBuf::from(&args[1]), &image)?;
    println!(
        "{} → {} ({size}² faces, sun {diameter}° at {radiance:e})",
        args[0], args[1]
    );
    Ok(())
}
