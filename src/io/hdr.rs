//! Radiance RGBE (.hdr) input through the `image` crate's decoder (feature `hdr`).

use std::io::{BufReader, Read, Seek};
use std::path::Path;

use image::codecs::hdr::HdrDecoder;
use image::ImageDecoder;

use super::latlong_source::LatLongReducer;
use super::{Image, SanitizeOptions, SanitizeStats};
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
/// whatever its runs happen to spell. Stops, leaving the rest to the decoder, at a flat or
/// old-style scanline, at a run that does not fit, or at the end of the file.
fn check_scanline_widths(
    r: &mut impl Read,
    width: u32,
    height: u32,
) -> std::result::Result<(), String> {
    let byte = |r: &mut dyn Read| {
        let mut b = [0u8];
        r.read_exact(&mut b).ok().map(|_| b[0])
    };
    // The header: lines up to an empty one, then the dimension line.
    let mut previous = 0u8;
    let mut blank_seen = false;
    loop {
        let Some(b) = byte(r) else { return Ok(()) };
        if b == b'\n' {
            if blank_seen {
                break;
            }
            blank_seen = previous == b'\n';
        }
        previous = b;
    }
    let mut marker = [0u8; 4];
    for line in 0..height {
        if r.read_exact(&mut marker).is_err()
            || marker[0] != 2
            || marker[1] != 2
            || marker[2] >= 128
        {
            return Ok(());
        }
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
                let Some(count) = byte(r) else { return Ok(()) };
                let (run, skip) = match count {
                    0 => return Ok(()),
                    c if c > 128 => (u32::from(c - 128), 1),
                    c => (u32::from(c), u64::from(c)),
                };
                pos += run;
                let skipped = std::io::copy(&mut r.by_ref().take(skip), &mut std::io::sink());
                if pos > width || skipped.ok() != Some(skip) {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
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
