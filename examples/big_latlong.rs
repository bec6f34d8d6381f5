//! A large lat-long test input, the size photographers ship: a bundled map upsampled
//! (bilinear) to W×H with an outdoor sun composited on, written as an f16 EXR (ZIP, 16-line
//! blocks) that `cubefilter bake` reads as a lat-long map. It is what the host-side timings
//! and peak-memory figures of large inputs are measured on (issue 14).
//!
//! `cargo run --release --example big_latlong -- INPUT.exr OUTPUT.exr [W] [DIAMETER_DEG] [SUN_OVER_MEAN] [X,Y,Z]`
//! (defaults: 16384 wide, so 16384×8192; a 0.5° sun at 3e4 × the map's mean radiance, kept
//! below f16's 65504; the direction 0.3,0.8,-0.5: 53° above the horizon). For example
//! `cargo run --release --example big_latlong -- tests/data/hdri/city.exr /tmp/city16k.exr`
//! takes about a minute on two cores and writes some 300 MB.

use std::path::PathBuf;

use ::exr::prelude::traits::*;
use ::exr::prelude::{Encoding, Image as ExrImage, Layer, LayerAttributes, SpecificChannels, Vec2};
use cubefilter::io::{self, latlong_direction, Image};
use cubefilter::measure::scenes::Disc;
use half::f16;

fn main() -> cubefilter::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!(
            "usage: big_latlong INPUT.exr OUTPUT.exr [W] [DIAMETER_DEG] [SUN_OVER_MEAN] [X,Y,Z]"
        );
        std::process::exit(2);
    }
    let number = |i: usize, default: f64| -> f64 {
        args.get(i)
            .map_or(default, |a| a.parse().expect("a number"))
    };
    let width = number(2, 16384.0) as u32;
    let height = (width / 2).max(1);
    let diameter = number(3, 0.5);
    let over_mean = number(4, 3e4);
    let sun = cubefilter::measure::scenes::direction_arg(
        args.get(5).map(String::as_str),
        glam::DVec3::new(0.3, 0.8, -0.5),
    );
    let direction = sun;

    let mut small = io::read_image(&PathBuf::from(&args[0]))?;
    io::sanitize(&mut small, &io::SanitizeOptions::default())?;
    // f16 holds at most 65504, and the sun is added onto the map: keep the sum below that.
    let radiance = (over_mean * mean_radiance(&small)).min(6.0e4) as f32;

    // The sun touches a band of rows only; it is rendered there, at full resolution, and the
    // rest of the image is the upsampled map, computed as the encoder asks for each pixel.
    let pixel_angle = std::f64::consts::PI / height as f64;
    let theta = cubefilter::geometry::cube::unit(direction).y.acos();
    let reach = (0.5 * diameter).to_radians() + 4.0 * pixel_angle;
    let first_row = ((theta - reach) / pixel_angle).floor().max(0.0) as u32;
    let last_row = (((theta + reach) / pixel_angle).ceil() as u32).min(height);
    let mut band = Image::new(width, last_row - first_row);
    // A pixel is widest along the equator, where it is as wide as it is tall.
    let disc = Disc::new(direction, diameter, pixel_angle);
    let point = |x: u32, y: u32, fx: f64, fy: f64| {
        let u = (x as f64 + fx) / width as f64;
        let v = ((first_row + y) as f64 + fy) / height as f64;
        latlong_direction(u, v)
    };
    disc.add_to(&mut band.pixels, width, point, [radiance; 3]);

    let pixel = |pos: Vec2<usize>| {
        let (x, y) = (pos.x() as u32, pos.y() as u32);
        let mut p = upsampled(&small, x, y, width, height);
        if (first_row..last_row).contains(&y) {
            let s = band.get(x, y - first_row);
            for c in 0..3 {
                p[c] += s[c];
            }
        }
        let h = |v: f32| f16::from_f32(v.min(65504.0));
        (h(p[0]), h(p[1]), h(p[2]))
    };
    let layer = Layer::new(
        Vec2(width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgb(pixel),
    );
    ExrImage::from_layer(layer)
        .write()
        .to_file(&args[1])
        .map_err(|e| cubefilter::Error::Output {
            path: PathBuf::from(&args[1]),
            reason: e.to_string(),
        })?;
    println!(
        "{} → {} ({width}×{height}, f16; sun {diameter}° at {radiance:e} = {over_mean:e} × the mean)",
        args[0], args[1]
    );
    Ok(())
}

/// The map's mean radiance over the sphere (Σ ΔΩ·value / 4π, averaged over R, G and B).
fn mean_radiance(image: &Image) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for y in 0..image.height {
        let sin_theta = (std::f64::consts::PI * (y as f64 + 0.5) / image.height as f64).sin();
        for x in 0..image.width {
            let p = image.get(x, y);
            sum += sin_theta * (p[0] + p[1] + p[2]) as f64 / 3.0;
            weight += sin_theta;
        }
    }
    sum / weight
}

/// Pixel (x, y) of `image` upsampled to `width × height` by bilinear interpolation between
/// pixel centres, wrapping in u and clamped at the poles.
fn upsampled(image: &Image, x: u32, y: u32, width: u32, height: u32) -> [f32; 4] {
    let (w, h) = (image.width, image.height);
    let sx = (x as f64 + 0.5) * w as f64 / width as f64 - 0.5;
    let sy = ((y as f64 + 0.5) * h as f64 / height as f64 - 0.5).clamp(0.0, (h - 1) as f64);
    let (x0, fx) = (sx.floor(), (sx - sx.floor()) as f32);
    let (y0, fy) = (sy.floor() as u32, (sy - sy.floor()) as f32);
    let x0 = (x0 as i64).rem_euclid(w as i64) as u32;
    let (x1, y1) = ((x0 + 1) % w, (y0 + 1).min(h - 1));
    let (p00, p10, p01, p11) = (
        image.get(x0, y0),
        image.get(x1, y0),
        image.get(x0, y1),
        image.get(x1, y1),
    );
    std::array::from_fn(|c| {
        let top = p00[c] + fx * (p10[c] - p00[c]);
        let bottom = p01[c] + fx * (p11[c] - p01[c]);
        top + fy * (bottom - top)
    })
}
