//! OpenEXR input and output through the `exr` crate, which decodes the DWAB-compressed files in
//! tests/data/hdri that some other readers cannot.

use std::path::Path;

use ::exr::prelude::traits::*;
use ::exr::prelude::{
    ChannelDescription, Encoding, Image as ExrImage, ImageAttributes, IntegerBounds, Layer,
    LayerAttributes, SpecificChannels, Vec2,
};

use std::ops::Range;

use ::exr::block::reader::ChunksReader;
use ::exr::block::UncompressedBlock;
use ::exr::meta::attribute::SampleType;

use super::latlong_source::{latlong_halvings, LatLongReducer, NumberedRows, RowReducer};
use super::resample::{band_bytes, stream_into_cube, RowSupply, Streamed};
use super::{
    cube_to_image, write_atomically, Image, LatLongConvention, Layout, SanitizeOptions,
    SanitizeStats,
};
use crate::{Cubemap, Error, Result};

/// Outputs are lossless: ZIP over 16-scan-line blocks is read by every EXR reader and keeps
/// f32 bit-exact (DWA would reintroduce the ringing that sanitising removed).
const OUTPUT_ENCODING: Encoding = Encoding::SMALL_LOSSLESS;

/// The header of the file's first layer with R, G and B channels, or why there is none.
fn rgb_header(path: &Path) -> Result<::exr::meta::header::Header> {
    Ok(rgb_layer(path)?.1)
}

/// [`rgb_header`] and the layer's index.
fn rgb_layer(path: &Path) -> Result<(usize, ::exr::meta::header::Header)> {
    let input_error = |reason: String| Error::Input {
        path: path.to_owned(),
        reason,
    };
    let meta = ::exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| input_error(e.to_string()))?;
    let has = |header: &::exr::meta::header::Header, name: &str| {
        header.channels.list.iter().any(|c| c.name.eq(name))
    };
    if let Some((i, h)) = meta
        .headers
        .iter()
        .enumerate()
        .find(|(_, h)| has(h, "R") && has(h, "G") && has(h, "B"))
    {
        return Ok((i, h.clone()));
    }
    let channels: Vec<String> = meta
        .headers
        .iter()
        .flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string()))
        .collect();
    Err(input_error(format!(
        "no layer has R, G and B channels (channels present: {})",
        if channels.is_empty() {
            "none".to_string()
        } else {
            channels.join(", ")
        }
    )))
}

/// Width and height of the first layer with R, G and B channels, from the header alone.
pub(super) fn image_size(path: &Path) -> Result<(u32, u32)> {
    layer_size(path, &rgb_header(path)?)
}

/// Width and height of the layer `header` of the file `path`.
fn layer_size(path: &Path, header: &::exr::meta::header::Header) -> Result<(u32, u32)> {
    let size = header.layer_size;
    let dim = |v: usize| {
        u32::try_from(v).map_err(|_| Error::Input {
            path: path.to_owned(),
            reason: format!("a layer {v} pixels wide"),
        })
    };
    Ok((dim(size.0)?, dim(size.1)?))
}

/// Reads the first layer (part) that has R, G and B channels, as RGBA f32; f16, f32 and u32
/// samples are converted, and a missing A channel reads as 1.
///
/// A file whose layers have no R, G, B is an [`Error::Input`] listing the channels it does
/// have (often "Y" for luminance-only files, or "diffuse.R" style names); a truncated or
/// corrupt file is an [`Error::Input`] with the decoder's reason.
pub fn read_exr(path: &Path) -> Result<Image> {
    read_first_rgb_layer(path, |size| new_image(size, &()), set_pixel)
}

/// The pixels of the first layer with R, G and B channels, into the storage `create` makes
/// for the layer's size, each set by `set` as it is decoded.
fn read_first_rgb_layer<S: 'static>(
    path: &Path,
    create: impl Fn(Vec2<usize>) -> S + 'static,
    set: impl Fn(&mut S, Vec2<usize>, (f32, f32, f32, f32)) + 'static,
) -> Result<S> {
    // The header first: it is cheap, and without it we could not name the channels present.
    rgb_header(path)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(move |size, _: &_| create(size), set)
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| Error::Input {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
    Ok(image.layer_data.channel_data.pixels)
}

/// [`read_exr`] of a lat-long map, sanitized and halved `halvings` times while it is decoded
/// (see [`LatLongReducer`]), so that the full-size image is never held.
pub(super) fn read_exr_reduced(
    path: &Path,
    halvings: u32,
    sanitize: &SanitizeOptions,
) -> Result<(Image, SanitizeStats)> {
    let opts = *sanitize;
    let new_reducer = move |size: Vec2<usize>| {
        LatLongReducer::new(size.width() as u32, size.height() as u32, halvings, &opts)
    };
    let add = |reducer: &mut Result<LatLongReducer>, pos: Vec2<usize>, (r, g, b, a)| {
        if let Ok(reducer) = reducer {
            reducer.add(pos.x() as u32, pos.y() as u32, [r, g, b, a]);
        }
    };
    read_first_rgb_layer(path, new_reducer, add)??.finish()
}

/// A lat-long EXR resampled into a cube of `face_size` a band of rows at a time (see
/// [`stream_into_cube`]), sanitized and halved [`latlong_halvings`] times as it is decoded: the
/// map is never held whole, only a band of its rows. `None` where its RGB layer is not one
/// this reader streams (deep data, subsampled channels); the caller reads it whole then.
pub(super) fn stream_exr_latlong(
    path: &Path,
    face_size: u32,
    sanitize: &SanitizeOptions,
    convention: LatLongConvention,
) -> Result<Option<(Streamed, SanitizeStats)>> {
    let Some(rows) = ExrRows::new(path, face_size, sanitize)? else {
        return Ok(None);
    };
    let band = band_bytes(face_size);
    stream_rows(rows, face_size, convention, band).map(Some)
}

/// [`stream_exr_latlong`] of `rows`, `band` bytes of rows at a time.
fn stream_rows(
    mut rows: ExrRows,
    face_size: u32,
    convention: LatLongConvention,
    band: u64,
) -> Result<(Streamed, SanitizeStats)> {
    let (width, height) = (rows.width >> rows.halvings, rows.height >> rows.halvings);
    let streamed = stream_into_cube(width, height, face_size, convention, band, &mut rows)?;
    Ok((streamed, rows.reducer.finish()?))
}

/// The rows of a lat-long EXR's first RGB layer for [`stream_into_cube`]: each load opens the
/// file and decodes only the chunks (scan-line blocks or tiles) that hold rows asked for and
/// not decoded before, in parallel; the rows of a chunk beyond those asked for wait in the
/// [`RowReducer`] until they are.
struct ExrRows<'a> {
    path: &'a Path,
    layer: usize,
    width: u32,
    height: u32,
    halvings: u32,
    /// Per channel of the layer, its slot in an RGBA pixel (R, G, B; the rest are not read:
    /// sanitizing makes alpha 1).
    slots: Vec<Option<usize>>,
    reducer: RowReducer,
    /// The chunks decoded so far, by the position of their first pixel.
    decoded: std::collections::HashSet<(usize, usize)>,
}

impl<'a> ExrRows<'a> {
    fn new(path: &'a Path, face_size: u32, sanitize: &SanitizeOptions) -> Result<Option<Self>> {
        let (layer, header) = rgb_layer(path)?;
        let streamable = !header.deep
            && header
                .channels
                .list
                .iter()
                .all(|c| c.sampling == Vec2(1, 1));
        if !streamable {
            return Ok(None);
        }
        let (width, height) = layer_size(path, &header)?;
        let halvings = latlong_halvings(width, height, face_size);
        let slot = |name: &str| ["R", "G", "B"].iter().position(|s| name == *s);
        let slots = header
            .channels
            .list
            .iter()
            .map(|c| slot(&c.name.to_string()))
            .collect();
        Ok(Some(Self {
            path,
            layer,
            width,
            height,
            halvings,
            slots,
            reducer: RowReducer::new(width, height, halvings, sanitize)?,
            decoded: Default::default(),
        }))
    }

    fn input_error(&self, reason: impl ToString) -> Error {
        Error::Input {
            path: self.path.to_owned(),
            reason: reason.to_string(),
        }
    }

    /// Adds a decoded chunk's pixels to the reducer, row by row.
    fn add_block(
        &mut self,
        header: &::exr::meta::header::Header,
        block: &UncompressedBlock,
    ) -> Result<()> {
        let (x0, y0) = (
            block.index.pixel_position.x(),
            block.index.pixel_position.y(),
        );
        let (w, h) = (block.index.pixel_size.x(), block.index.pixel_size.y());
        if x0 + w > self.width as usize || y0 + h > self.height as usize {
            return Err(self.input_error(format!("a chunk at ({x0}, {y0}) lies outside the image")));
        }
        let mut pixels = vec![[0.0f32, 0.0, 0.0, 1.0]; w * h];
        for line in block.lines(&header.channels) {
            let at = line.location;
            let Some(slot) = self.slots.get(at.channel).copied().flatten() else {
                continue;
            };
            let (x, y) = (at.position.x() - x0, at.position.y() - y0);
            let out = pixels[y * w + x..][..at.sample_count].iter_mut();
            let bytes = line.value;
            match header.channels.list[at.channel].sample_type {
                SampleType::F16 => {
                    for (p, b) in out.zip(bytes.chunks_exact(2)) {
                        p[slot] = ::half::f16::from_le_bytes([b[0], b[1]]).to_f32();
                    }
                }
                SampleType::F32 => {
                    for (p, b) in out.zip(bytes.chunks_exact(4)) {
                        p[slot] = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                    }
                }
                SampleType::U32 => {
                    for (p, b) in out.zip(bytes.chunks_exact(4)) {
                        p[slot] = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32;
                    }
                }
            }
        }
        for (y, row) in pixels.chunks(w).enumerate() {
            self.reducer.add_row(x0 as u32, (y0 + y) as u32, row);
        }
        Ok(())
    }
}

impl RowSupply for ExrRows<'_> {
    fn held_bytes(&self) -> u64 {
        self.reducer.held_bytes()
    }

    fn load(&mut self, rows: &[Range<u32>]) -> Result<NumberedRows> {
        let k = self.halvings;
        let wanted: Vec<Range<usize>> = rows
            .iter()
            .map(|r| (r.start << k) as usize..(r.end << k) as usize)
            .collect();
        let file = std::fs::File::open(self.path).map_err(|e| self.input_error(e))?;
        let reader = ::exr::block::read(std::io::BufReader::new(file), false)
            .map_err(|e| self.input_error(e))?;
        let (layer, decoded) = (self.layer, &mut self.decoded);
        let chunks = reader
            .filter_chunks(false, |_, _, block| {
                let (y, h) = (block.pixel_position.y(), block.pixel_size.y());
                let needed = wanted.iter().any(|r| r.start < y + h && y < r.end);
                block.layer == layer
                    && block.level == Vec2(0, 0)
                    && needed
                    && decoded.insert((block.pixel_position.x(), y))
            })
            .map_err(|e| self.input_error(e))?;
        let mut failed = None;
        let decoding = chunks.decompress_parallel(false, |meta, block| {
            if failed.is_none() {
                failed = self
                    .add_block(&meta.headers[block.index.layer], &block)
                    .err();
            }
            Ok(())
        });
        decoding.map_err(|e| self.input_error(e))?;
        if let Some(error) = failed {
            return Err(error);
        }
        let taken = self.reducer.take(rows);
        taken.map_err(|r| self.input_error(format!("row {} has no pixels", r << k)))
    }
}

/// Writes one RGBA f32 layer, losslessly.
pub fn write_exr(path: &Path, image: &Image) -> Result<()> {
    let exr = ExrImage::from_layer(rgba_layer(image, LayerAttributes::default()));
    write_atomically(path, |w| {
        exr.write().to_buffered(w).map_err(|e| Error::Output {
            path: path.to_owned(),
            reason: e.to_string(),
        })
    })
}

/// Writes every mip level of `cube` into one multi-part EXR: part k is named `"level<k>"` and is
/// the horizontal cross of level k (4N_k × 3N_k, RGBA f32; unused tiles transparent black).
/// Parts of different sizes are legal OpenEXR 2 and the `exr` crate writes them, so no
/// side-car files are needed; note that single-part viewers show only "level0".
pub fn write_exr_levels(path: &Path, cube: &Cubemap) -> Result<()> {
    write_exr_levels_as(path, cube, Layout::HorizontalCross, LatLongConvention::Gltf)
}

/// [`write_exr_levels`] with each level laid out in `layout` (lat-long parts are 4N_k × 2N_k,
/// sampled in `convention`).
pub fn write_exr_levels_as(
    path: &Path,
    cube: &Cubemap,
    layout: Layout,
    convention: LatLongConvention,
) -> Result<()> {
    write_atomically(path, |w| {
        write_exr_levels_to(w, path, cube, layout, convention)
    })
}

/// Streams the multi-part EXR of [`write_exr_levels_as`] into `w`; `path` only names the file in
/// errors.
pub fn write_exr_levels_to<W: std::io::Write + std::io::Seek>(
    w: &mut W,
    path: &Path,
    cube: &Cubemap,
    layout: Layout,
    convention: LatLongConvention,
) -> Result<()> {
    let images: Vec<Image> = cube
        .levels
        .iter()
        .map(|level| cube_to_image(level, layout, convention))
        .collect();
    let Some(level0) = images.first() else {
        return Err(Error::Output {
            path: path.to_owned(),
            reason: "the cube map has no levels".into(),
        });
    };
    // The display window is the file's canvas: level 0's, which contains every smaller part.
    let display =
        IntegerBounds::from_dimensions(Vec2(level0.width as usize, level0.height as usize));
    let layers: Vec<_> = images
        .iter()
        .enumerate()
        .map(|(k, image)| rgba_layer(image, LayerAttributes::named(format!("level{k}").as_str())))
        .collect();
    let exr = ExrImage::from_layers(ImageAttributes::new(display), layers);
    exr.write().to_buffered(w).map_err(|e| Error::Output {
        path: path.to_owned(),
        reason: e.to_string(),
    })
}

/// Reads every RGB(A) layer of a file such as [`write_exr_levels`] writes, in file order
/// (level 0 first), as RGBA f32 images.
pub fn read_exr_levels(path: &Path) -> Result<Vec<Image>> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(new_image, set_pixel)
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| Error::Input {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
    Ok(image
        .layer_data
        .into_iter()
        .map(|layer| layer.channel_data.pixels)
        .collect())
}

fn new_image<C>(size: Vec2<usize>, _: &C) -> Image {
    Image::new(size.width() as u32, size.height() as u32)
}

fn set_pixel(image: &mut Image, pos: Vec2<usize>, (r, g, b, a): (f32, f32, f32, f32)) {
    image.set(pos.x() as u32, pos.y() as u32, [r, g, b, a]);
}

/// An RGBA layer whose pixels come from `P`, a function of the pixel position.
type RgbaLayer<P> = Layer<
    SpecificChannels<
        P,
        (
            ChannelDescription,
            ChannelDescription,
            ChannelDescription,
            ChannelDescription,
        ),
    >,
>;

/// An RGBA f32 layer that reads its pixels from `image` while the file is encoded.
fn rgba_layer(
    image: &Image,
    attributes: LayerAttributes,
) -> RgbaLayer<impl Fn(Vec2<usize>) -> (f32, f32, f32, f32) + Sync + '_> {
    let size = Vec2(image.width as usize, image.height as usize);
    let pixels = SpecificChannels::rgba(move |pos: Vec2<usize>| {
        let [r, g, b, a] = image.get(pos.x() as u32, pos.y() as u32);
        (r, g, b, a)
    });
    Layer::new(size, attributes, OUTPUT_ENCODING, pixels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cube_to_cross;
    use crate::io::test_support::{data_dir, scratch_dir};
    use crate::CubeLevel;

    /// A bundled map streamed a few rows at a time (and at once) gives the cube that decoding
    /// it whole and resampling gives, bit for bit where it is not halved, with the same
    /// sanitizing counts; halved, within f32 rounding of the sums' order. As the bundled
    /// file (f16, DWAB: one chunk of 256 rows), as f32 ZIP (chunks of 16 rows, each decoded
    /// by the band that first needs it) and as f32 tiles.
    #[test]
    fn streamed_exr_is_the_whole_maps_cube() {
        let bundled = data_dir().join("hdri/city.exr");
        let dir = scratch_dir("exr-streamed");
        let image = read_exr(&bundled).unwrap();
        let zip = dir.join("city-zip.exr");
        write_exr(&zip, &image).unwrap();
        // Tiles of 48×40 pixels: blocks that do not span a row, and rows split across them.
        let tiled = dir.join("city-tiled.exr");
        let mut layer = rgba_layer(&image, LayerAttributes::default());
        layer.encoding = Encoding {
            blocks: ::exr::prelude::Blocks::Tiles(Vec2(48, 40)),
            ..Encoding::SMALL_LOSSLESS
        };
        ExrImage::from_layer(layer).write().to_file(&tiled).unwrap();
        for path in [bundled, zip, tiled] {
            streamed_matches_whole(&path);
        }
    }

    fn streamed_matches_whole(path: &Path) {
        let sanitize = SanitizeOptions::default();
        let convention = LatLongConvention::Gltf;
        let (w, h) = image_size(path).unwrap();
        for n in [128u32, 48, 32] {
            let k = latlong_halvings(w, h, n);
            let (image, stats) = read_exr_reduced(path, k, &sanitize).unwrap();
            let whole = crate::io::latlong_into_cube(image, n, convention);
            for band_rows in [5u64, 100_000] {
                let rows = ExrRows::new(path, n, &sanitize).unwrap().unwrap();
                let band = band_rows * 2 * 16 * (w >> k) as u64;
                let (streamed, got) = stream_rows(rows, n, convention, band).unwrap();
                assert_eq!(got, stats, "n={n}");
                // What the memory plan counts: two bands and two chunks of up to 256 rows.
                let row = 16 * (w >> k) as u64;
                let bound = (2 * band + 2 * 256 * row).min(row * (h >> k) as u64);
                let held = streamed.peak_row_bytes;
                assert!(
                    held <= bound,
                    "{path:?} n={n}: {held} bytes held, {bound} planned"
                );
                let tolerance = if k == 0 { 0.0 } else { 2e-6 };
                for (a, b) in streamed.cube.texels.iter().zip(&whole.texels) {
                    for c in 0..4 {
                        assert!(
                            (a[c] - b[c]).abs() <= tolerance * b[c].abs(),
                            "{path:?} n={n} band {band_rows}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }

    fn pattern(width: u32, height: u32) -> Image {
        let mut image = Image::new(width, height);
        for y in 0..height {
            for x in 0..width {
                // Values f16 could not hold, to prove the f32 path is exact.
                image.set(
                    x,
                    y,
                    [
                        x as f32 + 0.123_456_78,
                        y as f32 * 1e5,
                        -1.0 / (1 + x + y) as f32,
                        0.5,
                    ],
                );
            }
        }
        image
    }

    #[test]
    fn write_read_round_trip_is_exact() {
        let dir = scratch_dir("exr-round-trip");
        let path = dir.join("pattern.exr");
        let image = pattern(37, 11);
        write_exr(&path, &image).unwrap();
        assert_eq!(read_exr(&path).unwrap(), image);
    }

    #[test]
    fn levels_round_trip_with_parts_of_different_sizes() {
        let dir = scratch_dir("exr-levels");
        let path = dir.join("levels.exr");
        let levels: Vec<CubeLevel> = [5u32, 2, 1]
            .iter()
            .map(|&n| CubeLevel::from_fn(n, |f, x, y| [f as f32, x as f32, y as f32, n as f32]))
            .collect();
        let cube = Cubemap { levels };
        write_exr_levels(&path, &cube).unwrap();
        let back = read_exr_levels(&path).unwrap();
        assert_eq!(back.len(), 3);
        for (level, image) in cube.levels.iter().zip(&back) {
            assert_eq!(*image, cube_to_cross(level));
        }
        let meta = ::exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let names: Vec<String> = meta
            .headers
            .iter()
            .map(|h| h.own_attributes.layer_name.as_ref().unwrap().to_string())
            .collect();
        assert_eq!(names, ["level0", "level1", "level2"]);
        // Nothing but the one file (no side-cars, no temp files).
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn missing_rgb_names_the_channels_present() {
        let dir = scratch_dir("exr-no-rgb");
        let path = dir.join("luma.exr");
        let size = Vec2(4, 2);
        let layer = Layer::new(
            size,
            LayerAttributes::default(),
            OUTPUT_ENCODING,
            SpecificChannels::build()
                .with_channel("Y")
                .with_channel("Z")
                .with_pixel_fn(|_pos| (1.0f32, 2.0f32)),
        );
        ExrImage::from_layer(layer).write().to_file(&path).unwrap();
        let err = read_exr(&path).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::Input { .. }), "{err:?}");
        assert!(msg.contains("Y, Z") && msg.contains("R, G and B"), "{msg}");
    }

    #[test]
    fn truncated_and_missing_files_are_input_errors() {
        let dir = scratch_dir("exr-truncated");
        let path = dir.join("whole.exr");
        write_exr(&path, &pattern(64, 64)).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        for keep in [10, 400, bytes.len() / 2, bytes.len() - 10] {
            let cut = dir.join(format!("cut{keep}.exr"));
            std::fs::write(&cut, &bytes[..keep]).unwrap();
            match read_exr(&cut) {
                Err(Error::Input { path, reason }) => {
                    assert_eq!(path, cut);
                    assert!(!reason.is_empty());
                }
                other => panic!("truncated to {keep} bytes: expected Error::Input, got {other:?}"),
            }
        }
        let missing = dir.join("nope.exr");
        assert!(matches!(read_exr(&missing), Err(Error::Input { .. })));
    }

    #[test]
    fn reads_the_dwab_hdris() {
        let data = data_dir();
        for name in ["city.exr", "studio.exr"] {
            let image = read_exr(&data.join("hdri").join(name)).unwrap();
            assert_eq!((image.width, image.height), (512, 256), "{name}");
            assert!(
                image.pixels.iter().all(|p| p[3] == 1.0),
                "{name}: missing alpha must read as 1"
            );
            let peak = image
                .pixels
                .iter()
                .flat_map(|p| p[..3].iter().copied())
                .fold(0.0f32, f32::max);
            assert!(peak > 10.0, "{name}: peak {peak}");
        }
    }
}
