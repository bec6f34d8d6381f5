//! The text of every picture: DejaVu Sans, bundled (`assets/fonts/`, its licence beside it) so
//! that pictures come out the same on machines without fonts, rasterised by `ab_glyph`.

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};

const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    // The file is part of the crate and parsed by a test; it cannot fail at run time.
    FONT.get_or_init(|| FontRef::try_from_slice(DEJAVU_SANS).expect("bundled DejaVu Sans parses"))
}

/// Width and height in pixels of `text` set at `size_px` (ascent to descent of the line).
pub fn text_size(text: &str, size_px: f32) -> (u32, u32) {
    let scaled = font().as_scaled(PxScale::from(size_px));
    let width = advances(text, size_px).last().map_or(0.0, |&(_, x)| x);
    (
        width.ceil() as u32,
        (scaled.ascent() - scaled.descent()).ceil() as u32,
    )
}

/// The pen position of each character and the line's width after it, kerning included.
fn advances(text: &str, size_px: f32) -> Vec<(f32, f32)> {
    let scaled = font().as_scaled(PxScale::from(size_px));
    let mut pen = 0.0f32;
    let mut previous = None;
    let mut out = Vec::new();
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            pen += scaled.kern(p, id);
        }
        let start = pen;
        pen += scaled.h_advance(id);
        out.push((start, pen));
        previous = Some(id);
    }
    out
}

/// Calls `ink(x, y, coverage)` for every pixel `text` touches, coverage in (0, 1], with (0, 0)
/// the top left of its line box ([`text_size`]). Each glyph is placed by its own bounds, left
/// side bearing included.
pub fn rasterize(text: &str, size_px: f32, mut ink: impl FnMut(i32, i32, f32)) {
    let scale = PxScale::from(size_px);
    let ascent = font().as_scaled(scale).ascent();
    for (c, (pen, _)) in text.chars().zip(advances(text, size_px)) {
        let glyph = font()
            .glyph_id(c)
            .with_scale_and_position(scale, point(pen, ascent));
        if let Some(outline) = font().outline_glyph(glyph) {
            let min = outline.px_bounds().min;
            outline.draw(|x, y, coverage| {
                if coverage > 0.0 {
                    ink(min.x as i32 + x as i32, min.y as i32 + y as i32, coverage);
                }
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_font_sets_text_inside_its_box() {
        let (w, h) = text_size("level 3 · 32×32, half-angle 21.9°", 14.0);
        assert!(w > 150 && w < 300 && (14..=18).contains(&h), "{w}×{h}");
        let mut inked = 0;
        rasterize("level 3 · 32×32, half-angle 21.9°", 14.0, |x, y, _| {
            assert!((-1..=w as i32).contains(&x) && (-1..=h as i32).contains(&y));
            inked += 1;
        });
        assert!(inked > 200, "{inked}");
        // A space advances the pen, and a glyph starts after its left side bearing (plotters'
        // own ab_glyph text drops it): DejaVu's "l" is inked from 0.094 em on.
        assert!(text_size("a b", 14.0).0 >= text_size("ab", 14.0).0 + 3);
        let mut left = i32::MAX;
        rasterize("l", 40.0, |x, _, _| left = left.min(x));
        assert!((2..=4).contains(&left), "{left}");
    }
}
