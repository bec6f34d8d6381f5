//! Square tiles of a level's faces: what a patched level (`LevelPlan::tiles`) gathers.

use serde::Serialize;

use crate::geometry::cube::FACES;

/// Square tiles of a level's faces: `size` texels a side (the last of a row or column cut at
/// the face's edge), listed by index face·T² + ty·T + tx, T = ⌈N / size⌉, in increasing order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Tiles {
    /// Texels a side.
    pub size: u32,
    /// The tiles, sorted.
    pub list: Vec<u32>,
}

/// Where one tile lies on its face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRect {
    /// Its face.
    pub face: u32,
    /// Its first column and row.
    pub x: u32,
    /// Its first row.
    pub y: u32,
    /// Its columns (at most `size`).
    pub width: u32,
    /// Its rows.
    pub height: u32,
}

impl Tiles {
    /// Tiles a side of a face of `n` texels.
    pub fn per_side(&self, n: u32) -> u32 {
        n.div_ceil(self.size)
    }

    /// The tile holding texel (x, y) of `face` on faces of `n` texels.
    pub fn index_of(&self, n: u32, face: u32, x: u32, y: u32) -> u32 {
        let t = self.per_side(n);
        (face * t + y / self.size) * t + x / self.size
    }

    /// Whether texel (x, y) of `face` is in a listed tile.
    pub fn contains(&self, n: u32, face: u32, x: u32, y: u32) -> bool {
        self.list
            .binary_search(&self.index_of(n, face, x, y))
            .is_ok()
    }

    /// Where listed tile `index` lies on faces of `n` texels.
    pub fn rect(&self, n: u32, index: u32) -> TileRect {
        let t = self.per_side(n);
        let (face, rem) = (index / (t * t), index % (t * t));
        let (x, y) = ((rem % t) * self.size, (rem / t) * self.size);
        TileRect {
            face,
            x,
            y,
            width: self.size.min(n - x),
            height: self.size.min(n - y),
        }
    }

    /// Texels in the listed tiles, on faces of `n` texels.
    pub fn texels(&self, n: u32) -> u64 {
        self.list
            .iter()
            .map(|&i| {
                let r = self.rect(n, i);
                r.width as u64 * r.height as u64
            })
            .sum()
    }

    /// The share of a level of `n`² faces that the listed tiles cover.
    pub fn share(&self, n: u32) -> f64 {
        self.texels(n) as f64 / (FACES as f64 * (n as f64).powi(2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tiles of an odd face (the last of each row and column cut at its edge) cover every
    /// texel once, and a texel is in a listed tile exactly where that tile's rect holds it.
    #[test]
    fn tiles_partition_odd_faces() {
        for (n, size) in [(37u32, 8u32), (64, 32), (5, 8)] {
            let per_side = n.div_ceil(size);
            let all = Tiles {
                size,
                list: (0..6 * per_side * per_side).collect(),
            };
            assert_eq!(all.texels(n), 6 * (n as u64).pow(2), "{n}² by {size}");
            let some = Tiles {
                size,
                list: all.list.iter().copied().filter(|t| t % 3 == 1).collect(),
            };
            for face in 0..6 {
                for y in 0..n {
                    for x in 0..n {
                        let index = some.index_of(n, face, x, y);
                        let r = all.rect(n, index);
                        assert_eq!(r.face, face);
                        assert!((r.x..r.x + r.width).contains(&x));
                        assert!((r.y..r.y + r.height).contains(&y));
                        assert_eq!(some.contains(n, face, x, y), index % 3 == 1);
                    }
                }
            }
        }
    }
}
