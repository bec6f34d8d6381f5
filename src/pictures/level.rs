//! The `--png` preview of one level: its image tone-mapped, enlarged by an integer factor
//! (nearest neighbour, so every texel stays one sharp square) until the longer side is at
//! least [`MIN_PREVIEW_PX`], above a caption strip that names the level.

use super::picture::{text_width, Picture};
use super::tone;
use crate::io::Image;
use crate::plan::LevelPlan;

/// The longer side of a preview's image part is at least this many pixels.
pub const MIN_PREVIEW_PX: u32 = 256;
/// Height of the caption's text, pixels.
const CAPTION_TEXT_PX: f32 = 14.0;
/// One caption line, pixels.
const CAPTION_LINE_PX: u32 = 18;
const CAPTION_PAD_PX: u32 = 4;
const CAPTION_BACKGROUND: [u8; 3] = [24, 24, 24];

/// An RGBA8 preview: the enlarged image in rows `0..image_height`, the caption below.
#[derive(Clone, Debug)]
pub struct LevelPreview {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels, caption included.
    pub height: u32,
    /// Pixels per texel along each axis.
    pub scale: u32,
    /// Rows of the enlarged image; the caption strip fills the rest, opaque.
    pub image_height: u32,
    /// The pixels, RGBA8 row by row.
    pub rgba: Vec<u8>,
}

/// The integer factor that brings the longer side of a `width × height` image to at least
/// [`MIN_PREVIEW_PX`] (1 for images already that large).
pub fn enlargement(width: u32, height: u32) -> u32 {
    MIN_PREVIEW_PX.div_ceil(width.max(height).max(1)).max(1)
}

/// Height of the caption strip for `lines` lines.
pub fn caption_height(lines: usize) -> u32 {
    lines as u32 * CAPTION_LINE_PX + 2 * CAPTION_PAD_PX
}

/// The caption of a planned level: its index and face size, then what it was filtered for
/// (the roughness where the plan has one, the cone's half-angle), or that it is a copy.
pub fn caption(lp: &LevelPlan) -> Vec<String> {
    let head = format!("level {} · {}×{}", lp.level, lp.face_size, lp.face_size);
    let detail = if lp.copy_source {
        "the source, copied (roughness 0)".to_string()
    } else {
        let mut parts = Vec::new();
        if let Some(r) = lp.roughness {
            parts.push(format!("roughness {}", trimmed(r)));
        }
        parts.push(format!("half-angle {:.1}°", lp.half_angle_rad.to_degrees()));
        if lp.average_faces {
            parts.push("mean of six".to_string());
        }
        parts.join(" · ")
    };
    vec![head, detail]
}

/// `r` with at most three decimals and no trailing zeros (0.375, 0.5, 1).
fn trimmed(r: f64) -> String {
    let s = format!("{r:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `image` tone-mapped with `exposure`, enlarged, above `caption` (one line per entry). The
/// picture is widened (transparent beside the image) where the caption needs more room.
pub fn level_preview(image: &Image, exposure: f64, caption: &[String]) -> LevelPreview {
    let rgba = tone::tone_map_rgba8(image, exposure);
    let scale = enlargement(image.width, image.height);
    let (image_w, image_h) = (image.width * scale, image.height * scale);
    let caption_w = caption
        .iter()
        .map(|line| text_width(line, CAPTION_TEXT_PX) + 2 * CAPTION_PAD_PX)
        .max()
        .unwrap_or(0);
    let width = image_w.max(caption_w);
    let strip_h = caption_height(caption.len());
    let height = image_h + strip_h;
    let mut out = vec![0u8; (4 * width * height) as usize];
    for y in 0..image_h {
        for x in 0..image_w {
            let src = 4 * ((y / scale) * image.width + x / scale) as usize;
            let dst = 4 * (y * width + x) as usize;
            out[dst..dst + 4].copy_from_slice(&rgba[src..src + 4]);
        }
    }
    let mut strip = Picture::new(width, strip_h, CAPTION_BACKGROUND);
    for (k, line) in caption.iter().enumerate() {
        let y = CAPTION_PAD_PX + k as u32 * CAPTION_LINE_PX;
        strip.text(CAPTION_PAD_PX, y, line, CAPTION_TEXT_PX);
    }
    for (i, rgb) in strip.rgb.chunks_exact(3).enumerate() {
        let dst = 4 * (image_h * width) as usize + 4 * i;
        out[dst..dst + 3].copy_from_slice(rgb);
        out[dst + 3] = 255;
    }
    LevelPreview {
        width,
        height,
        scale,
        image_height: image_h,
        rgba: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_levels_are_enlarged_by_whole_factors() {
        assert_eq!(enlargement(1024, 768), 1);
        assert_eq!(enlargement(128, 96), 2);
        assert_eq!(enlargement(8, 6), 32);
        assert_eq!(enlargement(4, 3), 64);
        assert_eq!(enlargement(1, 6), 43);
        assert_eq!(enlargement(300, 2), 1);
    }

    #[test]
    fn a_preview_keeps_every_texel_as_a_square_above_its_caption() {
        let mut image = Image::new(4, 3);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            let v = i as f32;
            *p = [v, v, v, if i == 0 { 0.0 } else { 1.0 }];
        }
        let caption = vec!["level 7 · 1×1".to_string(), "half-angle 88.8°".to_string()];
        let p = level_preview(&image, 1.0, &caption);
        assert_eq!((p.scale, p.image_height), (64, 192));
        assert_eq!((p.width, p.height), (256, 192 + caption_height(2)));
        let at = |x: u32, y: u32| &p.rgba[4 * (y * p.width + x) as usize..][..4];
        let flat = tone::tone_map_rgba8(&image, 1.0);
        for y in 0..p.image_height {
            for x in 0..p.width {
                let i = 4 * ((y / 64) * 4 + x / 64) as usize;
                assert_eq!(at(x, y), &flat[i..i + 4], "({x}, {y})");
            }
        }
        // The strip is opaque, dark, with light text in it.
        let strip: Vec<&[u8]> = (p.image_height..p.height)
            .flat_map(|y| (0..p.width).map(move |x| (x, y)))
            .map(|(x, y)| at(x, y))
            .collect();
        assert!(strip.iter().all(|px| px[3] == 255));
        assert!(strip.iter().filter(|px| px[0] > 200).count() > 100);
        assert!(
            strip
                .iter()
                .filter(|px| px[..3] == CAPTION_BACKGROUND)
                .count()
                > strip.len() / 2
        );
        // A narrow image (a vertical strip's 1×1 level) widens the picture for its caption,
        // transparent beside the image.
        let narrow = level_preview(&Image::new(1, 6), 1.0, &caption);
        assert_eq!((narrow.scale, narrow.image_height), (43, 258));
        assert!(narrow.width > 43 + 40, "{}", narrow.width);
        let beside = 4 * (10 * narrow.width + 43 + 20) as usize;
        assert_eq!(narrow.rgba[beside + 3], 0);
    }
}
