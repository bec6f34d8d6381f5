//! A [`Picture`] as a plotters drawing backend, its text set in the bundled font ([`font`]).
//!
//! plotters draws the axes, the grid and the marks; its own text paths need either system fonts
//! (`ttf`, through font-kit and fontconfig) or its `ab_glyph` feature, which drops each glyph's
//! left side bearing (a label "pyramid K=0.7" reads "pyramidK=0 7" at 13 px). So the backend
//! sets text itself, with the same font and rasteriser as every other picture.

use std::convert::Infallible;

use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

use super::font;
use super::picture::Picture;

/// Draws into the borrowed picture (plotters takes its backend by value).
pub struct Canvas<'a>(pub &'a mut Picture);

impl DrawingBackend for Canvas<'_> {
    type ErrorType = Infallible;

    fn get_size(&self) -> (u32, u32) {
        (self.0.width, self.0.height)
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Infallible>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Infallible>> {
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        (x, y): BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let (r, g, b) = color.rgb;
        self.0.blend(x, y, [r, g, b], color.alpha as f32);
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        (x, y): BackendCoord,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let color = style.color();
        let size = style.size() as f32;
        let (w, h) = font::text_size(text, size);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Center => -(w as i32) / 2,
            HPos::Right => -(w as i32),
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -(h as i32) / 2,
            VPos::Bottom => -(h as i32),
        };
        let turn = style.transform();
        let (r, g, b) = color.rgb;
        let picture = &mut *self.0;
        font::rasterize(text, size, |gx, gy, coverage| {
            let (tx, ty) = turn.transform(gx + dx, gy + dy);
            picture.blend(x + tx, y + ty, [r, g, b], coverage * color.alpha as f32);
        });
        Ok(())
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Infallible>> {
        Ok(font::text_size(text, style.size() as f32))
    }
}
