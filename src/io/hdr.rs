//! Radiance RGBE (.hdr) input through the `image` crate's decoder (feature `hdr`).

use std::io::{BufReader, Read, Seek};
use std::path::Path;

use image::codecs::hdr::HdrDecoder;
use image::ImageDecoder;

use std::ops::Range;

use super::latlong_source::{latlong_halvings, LatLongReducer, NumberedRows, RowReducer};
use super::resample::{band_bytes, stream_into_cube, RowSupply, Streamed};
use super::{Image, LatLongConvention, SanitizeOptions, SanitizeStats};
use crate::{Error, Result};

/// Reads a Radiance .hdr file (RGBE, flat or run-length encoded, standard `-Y H +X W`
/// orientation) as RGBA f32 with alpha 1. A truncated or corrupt file is an [`Error::Input`]
/// with the decoder's reason.
pub fn read_hdr(path: &Path) -> Result<Image> {
    let (width, height, bytes) = decode_hdr(path)?;
    let pixels = bytes.chunks_exact(12).map(rgb_pixel).collect();
    Ok(Image {
        width,
        height,
        pixels,
    })
}

/// [`read_hdr`] of a lat-long map, sanitized and halved `halvings` times as its decoded rows
/// are converted (see [`LatLongReducer`]): the decoder's RGB bytes are held, never the RGBA
/// image.
pub(super) fn read_hdr_reduced(
    path: &Path,
    halvings: u32,
    sanitize: &SanitizeOptions,
) -> Result<(Image, SanitizeStats)> {
    let (width, height, bytes) = decode_hdr(path)?;
    let mut reducer = LatLongReducer::new(width, height, halvings, sanitize)?;
    for (y, row) in bytes.chunks_exact(12 * width as usize).enumerate() {
        for (x, p) in row.chunks_exact(12).enumerate() {
            reducer.add(x as u32, y as u32, rgb_pixel(p));
        }
    }
    reducer.finish()
}

/// Width, height and the decoded RGB f32 bytes of a Radiance file.
fn decode_hdr(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let input_error = |reason: String| Error::Input {
        path: path.to_owned(),
        reason,
    };
    let decoder = open_hdr(path)?;
    let (width, height) = decoder.dimensions();
    let file = std::fs::File::open(path).map_err(|e| input_error(e.to_string()))?;
    check_scanline_widths(&mut BufReader::new(file), width, height).map_err(input_error)?;
    let mut bytes = vec![0u8; decoder.total_bytes() as usize];
    decoder
        .read_image(&mut bytes)
        .map_err(|e| input_error(format!("cannot decode the pixels ({e})")))?;
    Ok((width, height, bytes))
}

/// One decoded pixel (three little-endian f32) as RGBA with alpha 1.
fn rgb_pixel(p: &[u8]) -> [f32; 4] {
    let c = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    [c(0), c(4), c(8), 1.0]
}

/// Walks the run-length encoded scanlines of a Radiance file and refuses one whose marker
/// (2, 2, width high, width low) names another width than the header: the `image` decoder
/// ignores those bytes, so a file whose runs disagree with its header would be read as
/// whatever its runs happen to spell.
fn check_scanline_widths(
    r: &mut impl Read,
    width: u32,
    height: u32,
) -> std::result::Result<(), String> {
    scanline_offsets(r, width, height).map(|_| ())
}

/// [`check_scanline_widths`], and the byte offset of every scanline where each is run-length
/// encoded per component (the encoding writers use for widths 8 to 32767): `None` at a flat or
/// old-style scanline, at a run that does not fit, or at the end of the file, where the walk
/// stops and leaves the rest to the decoder.
fn scanline_offsets(
    r: &mut impl Read,
    width: u32,
    height: u32,
) -> std::result::Result<Option<Vec<u64>>, String> {
    let mut at = 0u64;
    let byte = |r: &mut dyn Read| {
        let mut b = [0u8];
        r.read_exact(&mut b).ok().map(|_| b[0])
    };
    // The header: lines up to an empty one, then the dimension line.
    let mut previous = 0u8;
    let mut blank_seen = false;
    loop {
        let Some(b) = byte(r) else { return Ok(None) };
        at += 1;
        if b == b'\n' {
            if blank_seen {
                break;
            }
            blank_seen = previous == b'\n';
        }
        previous = b;
    }
    let mut offsets = Vec::with_capacity(height as usize);
    let mut marker = [0u8; 4];
    for line in 0..height {
        offsets.push(at);
        if r.read_exact(&mut marker).is_err()
            || marker[0] != 2
            || marker[1] != 2
            || marker[2] >= 128
        {
            return Ok(None);
        }
        at += 4;
        let said = u32::from(marker[2]) << 8 | u32::from(marker[3]);
        if said != width {
            return Err(format!(
                "corrupt: scanline {line} is run-length encoded {said} pixels wide, but the \
                 header says {width}"
            ));
        }
        for _ in 0..4 {
            let mut pos = 0u32;
            while pos < width {
                let Some(count) = byte(r) else {
                    return Ok(None);
                };
                let (run, skip) = match count {
                    0 => return Ok(None),
                    c if c > 128 => (u32::from(c - 128), 1),
                    c => (u32::from(c), u64::from(c)),
                };
                pos += run;
                let skipped = std::io::copy(&mut r.by_ref().take(skip), &mut std::io::sink());
                if pos > width || skipped.ok() != Some(skip) {
                    return Ok(None);
                }
                at += 1 + skip;
            }
        }
    }
    Ok(Some(offsets))
}

/// A lat-long Radiance map resampled into a cube a band of rows at a time (see
/// [`stream_into_cube`]), as [`super::exr::stream_exr_latlong`] does for OpenEXR: its
/// scanlines are found by a walk of their runs, and each band seeks to its rows and decodes
/// only them. `None` where a scanline is not run-length encoded per component (the caller
/// reads the file whole then).
pub(super) fn stream_hdr_latlong(
    path: &Path,
    face_size: u32,
    sanitize: &SanitizeOptions,
    convention: LatLongConvention,
) -> Result<Option<(Streamed, SanitizeStats)>> {
    let band = band_bytes(face_size);
    stream_hdr_bands(path, face_size, sanitize, convention, band)
}

/// [`stream_hdr_latlong`], `band` bytes of rows at a time.
fn stream_hdr_bands(
    path: &Path,
    face_size: u32,
    sanitize: &SanitizeOptions,
    convention: LatLongConvention,
    band: u64,
) -> Result<Option<(Streamed, SanitizeStats)>> {
    let input_error = |reason: String| Error::Input {
        path: path.to_owned(),
        reason,
    };
    let (width, height) = open_hdr(path)?.dimensions();
    let file = std::fs::File::open(path).map_err(|e| input_error(e.to_string()))?;
    let offsets =
        scanline_offsets(&mut BufReader::new(file), width, height).map_err(input_error)?;
    let Some(offsets) = offsets else {
        return Ok(None);
    };
    let halvings = latlong_halvings(width, height, face_size);
    let mut rows = HdrRows {
        path,
        width,
        halvings,
        offsets,
        reducer: RowReducer::new(width, height, halvings, sanitize)?,
    };
    let (w, h) = (width >> halvings, height >> halvings);
    let streamed = stream_into_cube(w, h, face_size, convention, band, &mut rows)?;
    Ok(Some((streamed, rows.reducer.finish()?)))
}

/// The rows of a Radiance lat-long for [`stream_into_cube`], by the scanlines' offsets.
struct HdrRows<'a> {
    path: &'a Path,
    width: u32,
    halvings: u32,
    offsets: Vec<u64>,
    reducer: RowReducer,
}

impl RowSupply for HdrRows<'_> {
    fn held_bytes(&self) -> u64 {
        self.reducer.held_bytes()
    }

    fn load(&mut self, rows: &[Range<u32>]) -> Result<NumberedRows> {
        let input_error = |reason: String| Error::Input {
            path: self.path.to_owned(),
            reason,
        };
        let file = std::fs::File::open(self.path).map_err(|e| input_error(e.to_string()))?;
        let mut file = BufReader::new(file);
        let w = self.width as usize;
        let (mut rgbe, mut pixels) = (vec![[0u8; 4]; w], vec![[0.0f32; 4]; w]);
        let k = self.halvings;
        for range in rows {
            let first = (range.start << k) as usize;
            file.seek(std::io::SeekFrom::Start(self.offsets[first]))
                .map_err(|e| input_error(e.to_string()))?;
            for y in first..(range.end << k) as usize {
                decode_scanline(&mut file, &mut rgbe)
                    .map_err(|e| input_error(format!("scanline {y}: {e}")))?;
                for (p, q) in pixels.iter_mut().zip(&rgbe) {
                    *p = rgbe_to_rgba(*q);
                }
                self.reducer.add_row(0, y as u32, &pixels);
            }
        }
        let taken = self.reducer.take(rows);
        taken.map_err(|r| input_error(format!("row {} was not decoded", r << k)))
    }
}

/// One scanline run-length encoded per component, its marker first (which
/// [`scanline_offsets`] checked), into `out`: as the `image` decoder reads it.
fn decode_scanline(r: &mut impl Read, out: &mut [[u8; 4]]) -> std::io::Result<()> {
    let mut marker = [0u8; 4];
    r.read_exact(&mut marker)?;
    let width = out.len();
    let mut literal = [0u8; 128];
    for c in 0..4 {
        let mut pos = 0;
        while pos < width {
            let mut count = [0u8];
            r.read_exact(&mut count)?;
            let too_long = || std::io::Error::other("a run past the scanline's end");
            if count[0] <= 128 {
                let n = count[0] as usize;
                let values = &mut literal[..n];
                r.read_exact(values)?;
                let span = out.get_mut(pos..pos + n).ok_or_else(too_long)?;
                for (p, &v) in span.iter_mut().zip(values.iter()) {
                    p[c] = v;
                }
                pos += n;
            } else {
                let n = (count[0] - 128) as usize;
                let mut value = [0u8];
                r.read_exact(&mut value)?;
                let span = out.get_mut(pos..pos + n).ok_or_else(too_long)?;
                for p in span {
                    p[c] = value[0];
                }
                pos += n;
            }
        }
    }
    Ok(())
}

/// An RGBE pixel as RGBA f32 with alpha 1, exactly as the `image` decoder converts it (a
/// mantissa times 2^(e − 136), built from the exponent's bits).
fn rgbe_to_rgba([r, g, b, e]: [u8; 4]) -> [f32; 4] {
    let bits = if e > 1 {
        u32::from(e - 1) << 23
    } else {
        u32::from(e) << 22
    };
    let scale = f32::from_bits(bits) * 0.00390625;
    [
        scale * f32::from(r),
        scale * f32::from(g),
        scale * f32::from(b),
        1.0,
    ]
}

/// Width and height of a Radiance .hdr file, from its header alone.
pub(crate) fn hdr_size(path: &Path) -> Result<(u32, u32)> {
    Ok(open_hdr(path)?.dimensions())
}

/// The decoder of `path` with its header read (a non-empty image).
fn open_hdr(path: &Path) -> Result<HdrDecoder<BufReader<std::fs::File>>> {
    let input_error = |reason: String| Error::Input {
        path: path.to_owned(),
        reason,
    };
    let mut file = std::fs::File::open(path).map_err(|e| input_error(e.to_string()))?;
    // Strict mode insists on the "#?RADIANCE" signature; files that other programs wrote
    // ("#?RGBE", …) are read without it, their signature line being a comment to the parser.
    let mut head = Vec::with_capacity(10);
    (&mut file)
        .take(10)
        .read_to_end(&mut head)
        .and_then(|_| file.rewind())
        .map_err(|e| input_error(e.to_string()))?;
    let strict = !head.starts_with(b"#?") || head.starts_with(b"#?RADIANCE");
    let decoder = HdrDecoder::with_strictness(BufReader::new(file), strict)
        .map_err(|e| input_error(format!("not a valid Radiance HDR file ({e})")))?;
    let (width, height) = decoder.dimensions();
    if width == 0 || height == 0 {
        return Err(input_error(format!("the image is {width}×{height}")));
    }
    Ok(decoder)
}

/// Writes `image` as a run-length encoded Radiance .hdr (RGB; alpha is dropped). Used by tests
/// and tools that need .hdr input; the bake's outputs are KTX2, DDS, EXR and PNG.
pub fn write_hdr(path: &Path, image: &Image) -> Result<()> {
    use image::codecs::hdr::HdrEncoder;
    let pixels: Vec<image::Rgb<f32>> = image
        .pixels
        .iter()
        .map(|p| image::Rgb([p[0], p[1], p[2]]))
        .collect();
    super::write_atomically(path, |w| {
        HdrEncoder::new(w)
            .encode(&pixels, image.width as usize, image.height as usize)
            .map_err(|e| Error::Output {
                path: path.to_owned(),
                reason: e.to_string(),
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_support::scratch_dir;

    #[test]
    fn round_trips_within_rgbe_precision() {
        let dir = scratch_dir("hdr-round-trip");
        let path = dir.join("pattern.hdr");
        let mut image = Image::new(40, 20);
        for y in 0..20 {
            for x in 0..40 {
                image.set(x, y, [x as f32 * 10.0 + 1.0, y as f32 + 0.5, 0.25, 1.0]);
            }
        }
        write_hdr(&path, &image).unwrap();
        let back = read_hdr(&path).unwrap();
        assert_eq!((back.width, back.height), (40, 20));
        for (a, b) in back.pixels.iter().zip(&image.pixels) {
            for c in 0..3 {
                // 8-bit mantissa against the largest channel: 1/256 of it.
                let largest = b[0].max(b[1]).max(b[2]);
                assert!((a[c] - b[c]).abs() <= largest / 128.0, "{a:?} vs {b:?}");
            }
            assert_eq!(a[3], 1.0);
        }
    }

    /// A run-length encoded map streamed a few rows at a time gives the cube that decoding it
    /// whole gives, bit for bit (halved: within f32 rounding of the sums' order), with the
    /// same sanitizing counts.
    #[test]
    fn streamed_hdr_is_the_whole_maps_cube() {
        let dir = scratch_dir("hdr-streamed");
        let path = dir.join("map.hdr");
        let mut image = Image::new(96, 48);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            let spike = if i % 97 == 0 { 3e4 } else { 1.0 };
            *p = [
                (i % 13) as f32 * spike,
                (i % 7) as f32 * 0.1,
                1e-5 * (i % 3) as f32,
                1.0,
            ];
        }
        write_hdr(&path, &image).unwrap();
        let sanitize = SanitizeOptions::default();
        let convention = LatLongConvention::Gltf;
        for n in [24u32, 9, 6] {
            let k = latlong_halvings(96, 48, n);
            let (map, stats) = read_hdr_reduced(&path, k, &sanitize).unwrap();
            let whole = crate::io::latlong_into_cube(map, n, convention);
            // Three rows a band (of the map as halved), and the whole map at once.
            for band in [3 * 2 * 16 * (96 >> k), 1 << 30] {
                let (streamed, got) = stream_hdr_bands(&path, n, &sanitize, convention, band)
                    .unwrap()
                    .expect("run-length encoded");
                assert_eq!(got, stats, "n={n}");
                let tolerance = if k == 0 { 0.0 } else { 2e-6 };
                for (a, b) in streamed.cube.texels.iter().zip(&whole.texels) {
                    for c in 0..4 {
                        let what = format!("n={n}, band {band}: {a:?} vs {b:?}");
                        assert!((a[c] - b[c]).abs() <= tolerance * b[c].abs(), "{what}");
                    }
                }
            }
        }
        // Flat scanlines (narrower than 8 pixels) are left to the whole decoder.
        let narrow = dir.join("narrow.hdr");
        write_hdr(&narrow, &Image::filled(6, 3, [1.0, 2.0, 3.0, 1.0])).unwrap();
        assert!(stream_hdr_latlong(&narrow, 2, &sanitize, convention)
            .unwrap()
            .is_none());
    }

    #[test]
    fn reads_files_signed_by_other_programs() {
        let dir = scratch_dir("hdr-rgbe");
        let path = dir.join("rgbe.hdr");
        write_hdr(&path, &Image::filled(8, 4, [2.0, 1.0, 0.5, 1.0])).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut other = b"#?RGBE".to_vec();
        other.extend_from_slice(&bytes[b"#?RADIANCE".len()..]);
        std::fs::write(&path, other).unwrap();
        let image = read_hdr(&path).unwrap();
        assert_eq!((image.width, image.height), (8, 4));
        assert_eq!(image.pixels[0], [2.0, 1.0, 0.5, 1.0]);
    }

    #[test]
    fn garbage_and_truncated_files_are_input_errors() {
        let dir = scratch_dir("hdr-bad");
        let good = dir.join("good.hdr");
        write_hdr(&good, &Image::filled(64, 32, [1.0, 2.0, 3.0, 1.0])).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        for keep in [0, 5, 30, bytes.len() / 2, bytes.len() - 1] {
            let cut = dir.join(format!("cut{keep}.hdr"));
            std::fs::write(&cut, &bytes[..keep]).unwrap();
            assert!(
                matches!(read_hdr(&cut), Err(Error::Input { .. })),
                "truncated to {keep}"
            );
        }
    }
}
