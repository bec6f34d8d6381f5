//! Image layouts of a cube and their conversions: lat-long (equirectangular) with its longitude
//! conventions, horizontal and vertical crosses, horizontal and vertical strips.
//!
//! Conventions are DESIGN.md §3 and are converted here, at the edge of the system, never
//! pre-flipped elsewhere. Faces in storage order +X −X +Y −Y +Z −Z, each tile row 0 at the top
//! and not flipped, except where a layout says so:
//!
//! - horizontal cross (4N × 3N): +Y at column 1 of row 0; row 1 is −X, +Z, +X, −Z; −Y at
//!   column 1 of row 2;
//! - vertical cross (3N × 4N): rows 0–2 as the horizontal cross without its last column, and
//!   −Z below −Y at column 1 of row 3, **rotated 180°** (so that it joins −Y along the cube edge
//!   they share);
//! - horizontal strip (6N × N) and vertical strip (N × 6N): the faces in storage order, left to
//!   right or top to bottom (the vertical strip is exactly [`CubeLevel`]'s memory layout);
//! - lat-long (2:1): v = acos(y)/π with v = 0 the top row, and the longitude origin given by a
//!   [`LatLongConvention`]; the default is glTF-IBL-Sampler's and three.js's,
//!   u = ½ + atan2(z, x)/2π.

use super::latlong::{cube_to_latlong, LatLongConvention};
use super::Image;
use crate::geometry::cube::FACES;
use crate::{CubeLevel, Error, Result};

/// How the six directions of the environment are laid out in one image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Layout {
    /// Equirectangular, 2:1 (see `--latlong-convention`).
    LatLong,
    /// Horizontal cross, 4:3: +Y above +Z, row −X +Z +X −Z, −Y below +Z.
    HorizontalCross,
    /// Vertical cross, 3:4: as the horizontal cross, with −Z below −Y rotated 180°.
    VerticalCross,
    /// Horizontal strip, 6:1: +X −X +Y −Y +Z −Z left to right.
    HorizontalStrip,
    /// Vertical strip, 1:6: +X −X +Y −Y +Z −Z top to bottom.
    VerticalStrip,
}

/// Where each face's tile sits in a tiled layout: (column, row, rotated by 180°).
type Tiles = [(u32, u32, bool); FACES];

const HORIZONTAL_CROSS: Tiles = [
    (2, 1, false), // +X
    (0, 1, false), // −X
    (1, 0, false), // +Y
    (1, 2, false), // −Y
    (1, 1, false), // +Z
    (3, 1, false), // −Z
];
const VERTICAL_CROSS: Tiles = [
    (2, 1, false),
    (0, 1, false),
    (1, 0, false),
    (1, 2, false),
    (1, 1, false),
    (1, 3, true), // −Z below −Y, upside down
];
const HORIZONTAL_STRIP: Tiles = [
    (0, 0, false),
    (1, 0, false),
    (2, 0, false),
    (3, 0, false),
    (4, 0, false),
    (5, 0, false),
];
const VERTICAL_STRIP: Tiles = [
    (0, 0, false),
    (0, 1, false),
    (0, 2, false),
    (0, 3, false),
    (0, 4, false),
    (0, 5, false),
];

impl Layout {
    /// Every layout, in the order detection and the help list them.
    pub const ALL: [Layout; 5] = [
        Layout::LatLong,
        Layout::HorizontalCross,
        Layout::VerticalCross,
        Layout::HorizontalStrip,
        Layout::VerticalStrip,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Layout::LatLong => "latlong",
            Layout::HorizontalCross => "horizontal-cross",
            Layout::VerticalCross => "vertical-cross",
            Layout::HorizontalStrip => "horizontal-strip",
            Layout::VerticalStrip => "vertical-strip",
        }
    }

    /// Tiles across and down, for the tiled layouts (`None` for lat-long).
    pub fn grid(self) -> Option<(u32, u32)> {
        match self {
            Layout::LatLong => None,
            Layout::HorizontalCross => Some((4, 3)),
            Layout::VerticalCross => Some((3, 4)),
            Layout::HorizontalStrip => Some((6, 1)),
            Layout::VerticalStrip => Some((1, 6)),
        }
    }

    fn tiles(self) -> Option<&'static Tiles> {
        match self {
            Layout::LatLong => None,
            Layout::HorizontalCross => Some(&HORIZONTAL_CROSS),
            Layout::VerticalCross => Some(&VERTICAL_CROSS),
            Layout::HorizontalStrip => Some(&HORIZONTAL_STRIP),
            Layout::VerticalStrip => Some(&VERTICAL_STRIP),
        }
    }

    /// "4:3 horizontal cross" and so on, for messages.
    fn shape(self) -> &'static str {
        match self {
            Layout::LatLong => "2:1 lat-long map",
            Layout::HorizontalCross => "4:3 horizontal cross",
            Layout::VerticalCross => "3:4 vertical cross",
            Layout::HorizontalStrip => "6:1 horizontal strip",
            Layout::VerticalStrip => "1:6 vertical strip",
        }
    }

    /// The image size that holds faces of size N in this layout (lat-long: 4N × 2N, so its
    /// equator has about the resolution of the cube's).
    pub fn image_size(self, face_size: u32) -> (u32, u32) {
        match self.grid() {
            Some((cols, rows)) => (cols * face_size, rows * face_size),
            None => (4 * face_size, 2 * face_size),
        }
    }

    /// The face size of a `width × height` image in this tiled layout, or an error that names the
    /// size and why it does not fit (faces must be whole and square). Lat-long has no face size:
    /// it is accepted at any non-empty size.
    pub fn face_size_of(self, width: u32, height: u32) -> Result<Option<u32>> {
        if width == 0 || height == 0 {
            return Err(Error::InvalidInput(format!(
                "input is {width}×{height}: the image is empty"
            )));
        }
        let Some((cols, rows)) = self.grid() else {
            return Ok(None);
        };
        if width.is_multiple_of(cols)
            && height.is_multiple_of(rows)
            && width / cols == height / rows
        {
            return Ok(Some(width / cols));
        }
        let face_w = width as f64 / cols as f64;
        let face_h = height as f64 / rows as f64;
        Err(Error::InvalidInput(format!(
            "input is {width}×{height}: a {} must be {cols}N×{rows}N, and its faces would be \
             {}×{} (cube faces must be whole and square)",
            self.shape(),
            trim(face_w),
            trim(face_h)
        )))
    }
}

/// A number for a message: integers plainly, others with two decimals.
fn trim(x: f64) -> String {
    if x.fract() == 0.0 {
        format!("{x}")
    } else {
        format!("{x:.2}")
    }
}

/// Recognises the layout from the image size alone: 2:1 lat-long, 4:3 horizontal cross, 3:4
/// vertical cross, 6:1 horizontal strip, 1:6 vertical strip, each with whole square faces.
pub fn detect_layout(width: u32, height: u32) -> Result<Layout> {
    let (w, h) = (width as u64, height as u64);
    if h > 0 && w == 2 * h {
        return Ok(Layout::LatLong);
    }
    if let Some(layout) = Layout::ALL[1..]
        .iter()
        .copied()
        .find(|l| l.face_size_of(width, height).is_ok())
    {
        return Ok(layout);
    }
    Err(Error::InvalidInput(format!(
        "input is {width}×{height}: expected a 2:1 lat-long map, a 4:3 horizontal cross, a 3:4 \
         vertical cross, a 6:1 horizontal strip or a 1:6 vertical strip, each with whole square \
         faces (or six face files, or a KTX2 or DDS cube)"
    )))
}

/// Cuts a tiled image (crosses, strips) into a cube level; unused tiles are ignored. Lat-long
/// maps need resampling instead: see [`latlong_to_cube`](super::latlong_to_cube).
pub fn image_to_cube(image: &Image, layout: Layout) -> Result<CubeLevel> {
    let tiles = layout.tiles().ok_or_else(|| {
        Error::InvalidInput(
            "a lat-long map is resampled (latlong_to_cube), not cut into tiles".into(),
        )
    })?;
    let n = layout
        .face_size_of(image.width, image.height)?
        .expect("tiled layouts have a face size");
    Ok(CubeLevel::from_fn(n, |face, x, y| {
        let (col, row, rotated) = tiles[face];
        let (tx, ty) = if rotated {
            (n - 1 - x, n - 1 - y)
        } else {
            (x, y)
        };
        image.get(col * n + tx, row * n + ty)
    }))
}

/// Lays a cube level out as a tiled image; the unused tiles are black with alpha 0, so a viewer
/// shows them as empty rather than as a black environment. For lat-long see
/// [`cube_to_latlong`], which [`cube_to_image`] calls.
fn cube_to_tiles(level: &CubeLevel, tiles: &Tiles, cols: u32, rows: u32) -> Image {
    let n = level.face_size;
    let mut image = Image::new(cols * n, rows * n);
    for (face, &(col, row, rotated)) in tiles.iter().enumerate() {
        for y in 0..n {
            for x in 0..n {
                let (tx, ty) = if rotated {
                    (n - 1 - x, n - 1 - y)
                } else {
                    (x, y)
                };
                image.set(col * n + tx, row * n + ty, level.get(face, x, y));
            }
        }
    }
    image
}

/// Lays a cube level out in `layout`: tiles are copied exactly; a lat-long map
/// ([`Layout::image_size`], 4N × 2N) is sampled from the cube in `convention`.
pub fn cube_to_image(level: &CubeLevel, layout: Layout, convention: LatLongConvention) -> Image {
    match (layout.tiles(), layout.grid()) {
        (Some(tiles), Some((cols, rows))) => cube_to_tiles(level, tiles, cols, rows),
        _ => {
            let (w, h) = layout.image_size(level.face_size);
            cube_to_latlong(level, w, h, convention)
        }
    }
}

/// Cuts a horizontal cross (4N × 3N) into a cube level of face size N; the unused tiles are ignored.
pub fn cross_to_cube(image: &Image) -> Result<CubeLevel> {
    image_to_cube(image, Layout::HorizontalCross)
}

/// Lays a cube level out as a horizontal cross (4N × 3N); the six unused tiles are black with
/// alpha 0.
pub fn cube_to_cross(level: &CubeLevel) -> Image {
    cube_to_tiles(level, &HORIZONTAL_CROSS, 4, 3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube::texel_direction;

    #[test]
    fn detect_layout_accepts_every_documented_shape() {
        assert_eq!(detect_layout(512, 256).unwrap(), Layout::LatLong);
        assert_eq!(detect_layout(2, 1).unwrap(), Layout::LatLong);
        assert_eq!(detect_layout(64, 48).unwrap(), Layout::HorizontalCross);
        assert_eq!(detect_layout(4, 3).unwrap(), Layout::HorizontalCross);
        assert_eq!(detect_layout(48, 64).unwrap(), Layout::VerticalCross);
        assert_eq!(detect_layout(3, 4).unwrap(), Layout::VerticalCross);
        assert_eq!(detect_layout(96, 16).unwrap(), Layout::HorizontalStrip);
        assert_eq!(detect_layout(6, 1).unwrap(), Layout::HorizontalStrip);
        assert_eq!(detect_layout(16, 96).unwrap(), Layout::VerticalStrip);
        assert_eq!(detect_layout(1, 6).unwrap(), Layout::VerticalStrip);
        for (w, h) in [
            (1000u32, 999u32),
            (0, 0),
            (256, 256),
            (6, 4),
            (10, 7),
            (0, 6),
        ] {
            let err = detect_layout(w, h).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("{w}×{h}")), "{msg}");
            for shape in ["2:1", "4:3", "3:4", "6:1", "1:6"] {
                assert!(msg.contains(shape), "{msg}");
            }
        }
        let err = Layout::HorizontalCross.face_size_of(100, 60).unwrap_err();
        assert_eq!(
            err.to_string(),
            "input is 100×60: a 4:3 horizontal cross must be 4N×3N, and its faces would be 25×20 \
             (cube faces must be whole and square)"
        );
        assert!(Layout::VerticalStrip.face_size_of(7, 43).is_err());
        assert_eq!(Layout::VerticalStrip.face_size_of(7, 42).unwrap(), Some(7));
        assert_eq!(Layout::LatLong.face_size_of(300, 100).unwrap(), None);
    }

    #[test]
    fn every_tiled_layout_round_trips_and_joins_its_tiles_on_the_sphere() {
        for layout in Layout::ALL.into_iter().filter(|l| l.grid().is_some()) {
            for n in [1, 2, 3, 5, 8] {
                let cube = face_id_cube(n);
                let image = cube_to_image(&cube, layout, LatLongConvention::Gltf);
                assert_eq!((image.width, image.height), layout.image_size(n));
                assert_eq!(detect_layout(image.width, image.height).unwrap(), layout);
                assert_eq!(
                    image_to_cube(&image, layout).unwrap(),
                    cube,
                    "{layout:?} n={n}"
                );
            }
            // In a cross, every pair of tiles that touch in the image must touch on the cube:
            // the texels on either side of a shared tile border point (almost) the same way.
            // (A strip's tiles follow storage order, and +X, −X are not neighbours.)
            if !matches!(layout, Layout::HorizontalCross | Layout::VerticalCross) {
                continue;
            }
            let n = 8;
            let directions = CubeLevel::from_fn(n, |face, x, y| {
                let d = texel_direction(face, x, y, n);
                [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]
            });
            let image = cube_to_image(&directions, layout, LatLongConvention::Gltf);
            let used = |x: u32, y: u32| image.get(x, y)[3] == 1.0;
            let close = |p: [f32; 4], q: [f32; 4]| {
                let d2: f32 = (0..3).map(|c| (p[c] - q[c]).powi(2)).sum();
                d2.sqrt() < 2.5 / n as f32
            };
            let mut borders = 0;
            for y in 0..image.height {
                for x in 0..image.width {
                    for (nx, ny) in [(x + 1, y), (x, y + 1)] {
                        let crosses = (nx % n == 0 && nx != x) || (ny % n == 0 && ny != y);
                        if nx >= image.width || ny >= image.height || !crosses {
                            continue;
                        }
                        if used(x, y) && used(nx, ny) {
                            borders += 1;
                            assert!(
                                close(image.get(x, y), image.get(nx, ny)),
                                "{layout:?}: ({x}, {y}) and ({nx}, {ny}) are not neighbours"
                            );
                        }
                    }
                }
            }
            assert_eq!(
                borders,
                5 * n,
                "{layout:?}: a cross has 5 shared tile borders"
            );
        }
    }

    #[test]
    fn vertical_cross_neg_z_is_rotated() {
        let n = 3;
        let cube = face_id_cube(n);
        let image = cube_to_image(&cube, Layout::VerticalCross, LatLongConvention::Gltf);
        // The −Z tile's top-left pixel is the face's bottom-right texel.
        assert_eq!(image.get(n, 3 * n), [5.0, 2.0, 2.0, 1.0]);
        assert_eq!(image.get(2 * n - 1, 4 * n - 1), [5.0, 0.0, 0.0, 1.0]);
        // The rest as in the horizontal cross.
        assert_eq!(image.get(n, 0), [2.0, 0.0, 0.0, 1.0]);
        assert_eq!(image.get(0, n), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(image.get(2 * n, n), [0.0, 0.0, 0.0, 1.0]);
    }

    fn face_id_cube(n: u32) -> CubeLevel {
        CubeLevel::from_fn(n, |face, x, y| [face as f32, x as f32, y as f32, 1.0])
    }

    #[test]
    fn cross_round_trips_and_matches_the_documented_tiles() {
        for n in [1, 2, 3, 5, 16] {
            let cube = face_id_cube(n);
            let cross = cube_to_cross(&cube);
            assert_eq!((cross.width, cross.height), (4 * n, 3 * n));
            assert_eq!(cross_to_cube(&cross).unwrap(), cube);
            // +Y above +Z, −Y below it, row 1 = −X +Z +X −Z, no flips.
            assert_eq!(cross.get(n, 0), [2.0, 0.0, 0.0, 1.0]);
            assert_eq!(cross.get(n, 2 * n + n - 1), [3.0, 0.0, (n - 1) as f32, 1.0]);
            for (col, face) in [(0, 1.0), (1, 4.0), (2, 0.0), (3, 5.0)] {
                assert_eq!(
                    cross.get(col * n + n - 1, n),
                    [face, (n - 1) as f32, 0.0, 1.0]
                );
            }
            assert_eq!(
                cross.get(0, 0),
                [0.0; 4],
                "unused tiles are transparent black"
            );
        }
        assert!(matches!(
            cross_to_cube(&Image::new(64, 47)),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            cross_to_cube(&Image::new(3, 3)),
            Err(Error::InvalidInput(_))
        ));
    }

    #[test]
    fn cross_neighbours_are_continuous_on_the_sphere() {
        // Adjacent tiles in the cross must be adjacent on the cube: the texel just across a
        // tile border points (almost) the same way as the one inside it.
        let n = 8;
        let directions = CubeLevel::from_fn(n, |face, x, y| {
            let d = texel_direction(face, x, y, n);
            [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]
        });
        let cross = cube_to_cross(&directions);
        let close = |p: [f32; 4], q: [f32; 4]| {
            let d2: f32 = (0..3).map(|c| (p[c] - q[c]).powi(2)).sum();
            d2.sqrt() < 2.5 / n as f32
        };
        for k in 0..n {
            // Along row 1: −X|+Z, +Z|+X, +X|−Z.
            for col in 1..4 {
                assert!(close(
                    cross.get(col * n - 1, n + k),
                    cross.get(col * n, n + k)
                ));
            }
            // +Y above +Z, +Z above −Y.
            assert!(close(cross.get(n + k, n - 1), cross.get(n + k, n)));
            assert!(close(cross.get(n + k, 2 * n - 1), cross.get(n + k, 2 * n)));
        }
    }
}
