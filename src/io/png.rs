//! Tone-mapped 8-bit PNG previews of HDR images, for looking at a bake, not for loading it.

use std::io::Write;
use std::path::Path;

use image::ImageEncoder;

use super::Image;
use crate::{Error, Result};

/// Reinhard x / (1 + x) per channel after multiplying by `exposure`, then the sRGB transfer
/// function, 8 bits; alpha is kept (0 where a cross has no tile), so a viewer shows unused
/// tiles as empty.
pub fn tone_map_rgba8(image: &Image, exposure: f64) -> Vec<u8> {
    let encode = |linear: f64| {
        let x = (linear * exposure).max(0.0);
        let display = x / (1.0 + x);
        let srgb = if display <= 0.003_130_8 {
            12.92 * display
        } else {
            1.055 * display.powf(1.0 / 2.4) - 0.055
        };
        (srgb * 255.0 + 0.5).clamp(0.0, 255.0) as u8
    };
    image
        .pixels
        .iter()
        .flat_map(|p| {
            let alpha = if p[3] > 0.0 { 255 } else { 0 };
            [
                encode(p[0] as f64),
                encode(p[1] as f64),
                encode(p[2] as f64),
                alpha,
            ]
        })
        .collect()
}

/// Writes the tone-mapped PNG of `image` into `w`; `path` only names the file in errors.
pub fn write_png_to(w: &mut impl Write, path: &Path, image: &Image, exposure: f64) -> Result<()> {
    let rgba = tone_map_rgba8(image, exposure);
    image::codecs::png::PngEncoder::new(w)
        .write_image(
            &rgba,
            image.width,
            image.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| Error::Output {
            path: path.to_owned(),
            reason: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tone_map_is_monotonic_and_keeps_empty_tiles_transparent() {
        let image = Image {
            width: 4,
            height: 1,
            pixels: vec![
                [0.0, 0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0, 1.0],
                [1e6, 1e6, 1e6, 1.0],
                [5.0, 5.0, 5.0, 0.0],
            ],
        };
        let rgba = tone_map_rgba8(&image, 1.0);
        assert_eq!(&rgba[0..4], &[0, 0, 0, 255]);
        // x = 1 → ½ → sRGB 0.7354 → 188.
        assert_eq!(&rgba[4..8], &[188, 188, 188, 255]);
        assert_eq!(&rgba[8..12], &[255, 255, 255, 255]);
        assert_eq!(rgba[15], 0);
    }
}
