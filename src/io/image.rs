//! A plain RGBA f32 image: what every reader produces and every layout conversion consumes.

/// Row-major RGBA f32 pixels, row 0 at the top, pixel (x, y) at `y * width + x`.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` pixels, row by row from the top.
    pub pixels: Vec<[f32; 4]>,
}

impl Image {
    /// A black, fully transparent image of `width × height`.
    pub fn new(width: u32, height: u32) -> Self {
        Self::filled(width, height, [0.0; 4])
    }

    /// An image with every pixel set to `value`.
    pub fn filled(width: u32, height: u32, value: [f32; 4]) -> Self {
        Self {
            width,
            height,
            pixels: vec![value; width as usize * height as usize],
        }
    }

    /// The position of pixel (x, y) in `pixels`.
    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        debug_assert!(
            x < self.width && y < self.height,
            "({x}, {y}) outside {}×{}",
            self.width,
            self.height
        );
        y as usize * self.width as usize + x as usize
    }

    /// Pixel (x, y).
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[self.index(x, y)]
    }

    /// Sets pixel (x, y) to `value`.
    #[inline]
    pub fn set(&mut self, x: u32, y: u32, value: [f32; 4]) {
        let i = self.index(x, y);
        self.pixels[i] = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_major_top_row_first() {
        let mut image = Image::new(3, 2);
        image.set(2, 1, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(image.pixels[5], [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(image.get(2, 1), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(image.get(0, 0), [0.0; 4]);
    }
}
