//! An 8-bit sRGB picture with text: what the previews, the spheres demo and the trade plot
//! draw into, written as PNG through `io`.

use std::path::Path;

use super::font;
use crate::io;
use crate::{Error, Result};

/// Light ink, for text on the dark pictures.
pub const INK: [u8; 3] = [225, 225, 225];

/// An 8-bit sRGB picture.
#[derive(Clone, Debug)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Three bytes (R, G, B) a pixel, row by row from the top.
    pub rgb: Vec<u8>,
}

impl Picture {
    /// A picture filled with one colour.
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Picture {
        Picture {
            width,
            height,
            rgb: background.repeat((width * height) as usize),
        }
    }

    /// Sets one pixel; pixels outside the picture are ignored.
    pub fn put(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y * self.width + x) as usize;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Mixes `c` into one pixel with weight `alpha` in [0, 1]; pixels outside are ignored.
    pub fn blend(&mut self, x: i32, y: i32, c: [u8; 3], alpha: f32) {
        if x < 0 || y < 0 || x as u32 >= self.width || y as u32 >= self.height {
            return;
        }
        let i = 3 * (y as u32 * self.width + x as u32) as usize;
        let a = alpha.clamp(0.0, 1.0);
        for (old, new) in self.rgb[i..i + 3].iter_mut().zip(c) {
            *old = (*old as f32 * (1.0 - a) + new as f32 * a).round() as u8;
        }
    }

    /// Writes `s` in the light ink with the top left of its line box at (x, y), `size_px`
    /// high (the bundled DejaVu Sans, [`font`]).
    pub fn text(&mut self, x: u32, y: u32, s: &str, size_px: f32) {
        self.text_in(x as i32, y as i32, s, size_px, INK);
    }

    /// [`Picture::text`] in colour `c`, placed anywhere (parts outside are cut off).
    pub fn text_in(&mut self, x: i32, y: i32, s: &str, size_px: f32, c: [u8; 3]) {
        font::rasterize(s, size_px, |gx, gy, coverage| {
            self.blend(x + gx, y + gy, c, coverage)
        });
    }

    /// Writes the picture as an 8-bit sRGB PNG (through a temporary file).
    pub fn write_png(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::Output {
                path: dir.to_owned(),
                reason: e.to_string(),
            })?;
        }
        io::write_atomically(path, |w| {
            io::write_png8_to(
                w,
                path,
                self.width,
                self.height,
                io::PngColor::Rgb,
                &self.rgb,
            )
        })
    }
}

/// Width in pixels of `s` written `size_px` high.
pub fn text_width(s: &str, size_px: f32) -> u32 {
    font::text_size(s, size_px).0
}
