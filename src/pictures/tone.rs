//! The one tone-mapping path of every picture and PNG preview: exposure from the log-average
//! luminance, Reinhard x / (1 + x), the sRGB transfer function, 8 bits.

use crate::geometry::cube;
use crate::io::Image;
use crate::CubeLevel;

/// Exposure multiplier that maps the log-average luminance of `level` to middle grey (0.18).
pub fn auto_exposure(level: &CubeLevel) -> f64 {
    let table = cube::texel_table(level.face_size);
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for (t, info) in level.texels.iter().zip(&table) {
        let lum = 0.2126 * t[0] as f64 + 0.7152 * t[1] as f64 + 0.0722 * t[2] as f64;
        sum += info.solid_angle * (1e-4 + lum.max(0.0)).ln();
        weight += info.solid_angle;
    }
    0.18 / (sum / weight).exp()
}

/// Reinhard x / (1 + x) after `exposure`: a display value in [0, 1).
pub fn display(linear: f64, exposure: f64) -> f64 {
    let x = (linear * exposure).max(0.0);
    x / (1.0 + x)
}

/// sRGB encoding of a display value in [0, 1], to 8 bits.
pub fn srgb8(display: f64) -> u8 {
    let v = display.clamp(0.0, 1.0);
    let e = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// Display values of an RGB radiance after `exposure` ([`display`] per channel).
pub fn tone_map(v: [f64; 3], exposure: f64) -> [f32; 3] {
    v.map(|c| display(c, exposure) as f32)
}

/// 8-bit sRGB of an RGB radiance after `exposure`.
pub fn tone_map8(v: [f64; 3], exposure: f64) -> [u8; 3] {
    v.map(|c| srgb8(display(c, exposure)))
}

/// RGBA8 of an HDR image; alpha is kept (0 where a cross has no tile), so a viewer shows
/// unused tiles as empty.
pub fn tone_map_rgba8(image: &Image, exposure: f64) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|p| {
            let [r, g, b] = tone_map8([p[0] as f64, p[1] as f64, p[2] as f64], exposure);
            [r, g, b, if p[3] > 0.0 { 255 } else { 0 }]
        })
        .collect()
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
