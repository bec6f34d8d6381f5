//! 8-bit PNG files, for looking at a bake, not for loading it. Tone mapping happens above, in
//! `pictures::tone`; this writes the bytes it is given.

use std::io::Write;
use std::path::Path;

use image::ImageEncoder;

use crate::{Error, Result};

/// Channels of an 8-bit PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngColor {
    /// Three bytes a pixel, opaque.
    Rgb,
    /// Four bytes a pixel, with alpha.
    Rgba,
}

/// Writes `width`×`height` 8-bit pixels (`color`, row by row) as a PNG into `w`; `path` only
/// names the file in errors.
pub fn write_png8_to(
    w: &mut impl Write,
    path: &Path,
    width: u32,
    height: u32,
    color: PngColor,
    bytes: &[u8],
) -> Result<()> {
    let color = match color {
        PngColor::Rgb => image::ExtendedColorType::Rgb8,
        PngColor::Rgba => image::ExtendedColorType::Rgba8,
    };
    image::codecs::png::PngEncoder::new(w)
        .write_image(bytes, width, height, color)
        .map_err(|e| Error::Output {
            path: path.to_owned(),
            reason: e.to_string(),
        })
}
