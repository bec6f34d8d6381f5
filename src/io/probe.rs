//! What a file's header says, read before any pixel is decoded: the size a plan and its memory
//! check need (`--dry-run` at any `--size`), and the limits that keep a hostile header from
//! making a reader allocate what no machine has.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use super::{detect_layout, read_cube_unchecked, FileKind, Layout};
use crate::{Error, Result};

/// Largest image read, in pixels: 2²⁹, a 32768×16384 lat-long map (8 GiB as RGBA f32, the
/// form images take in memory). Larger headers are refused before anything is allocated.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 29;

/// Largest cube face read, in texels: 16384² (six faces are 24 GiB as RGBA f32).
pub const MAX_FACE_SIZE: u32 = 16384;

/// What a file's header says, before any pixel is decoded: its kind and its size (an image's
/// width and height; a cube's face size as both).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Probe {
    /// What the file is.
    pub kind: FileKind,
    /// Image width in pixels; a cube's face size.
    pub width: u32,
    /// Image height in pixels; a cube's face size.
    pub height: u32,
}

/// Reads only the header of an EXR, HDR, KTX2 or DDS file: what a plan and its memory check
/// need before any pixel work. The full read still validates everything; where a cube's
/// header is odd (zero or non-square faces) the full reader explains it in its own words.
pub fn probe(path: &Path) -> Result<Probe> {
    guarded(path, || {
        let p = header(path)?;
        check_limits(path, &p)?;
        if p.kind.is_cube() && (p.width == 0 || p.width != p.height) {
            let n = read_cube_unchecked(path, p.kind)?.face_size;
            return Ok(Probe {
                width: n,
                height: n,
                ..p
            });
        }
        Ok(p)
    })
}

/// The layout an image file would be read in, detected from its header's size alone (no
/// pixels decoded); `None` for a KTX2 or DDS cube. An unreadable file, or a shape that no
/// layout has, is the error reading it would give.
pub fn probe_layout(path: &Path) -> Result<Option<Layout>> {
    let p = probe(path)?;
    if p.kind.is_cube() {
        return Ok(None);
    }
    detect_layout(p.width, p.height).map(Some)
}

/// The header's kind and size, unchecked.
pub(super) fn header(path: &Path) -> Result<Probe> {
    let kind = FileKind::of(path)?;
    let (width, height) = match kind {
        FileKind::Exr => super::exr::image_size(path)?,
        FileKind::Hdr => super::hdr::hdr_size(path)?,
        FileKind::Ktx2 | FileKind::Dds => {
            // KTX2: pixelWidth and pixelHeight at bytes 20 and 24; DDS: "DDS ", dwSize,
            // dwFlags, then dwHeight at 12 and dwWidth at 16.
            let mut head = [0u8; 28];
            File::open(path)
                .and_then(|mut f| f.read_exact(&mut head))
                .map_err(|e| input_error(path, format!("cannot read its header: {e}")))?;
            let u32_at = |at: usize| {
                u32::from_le_bytes([head[at], head[at + 1], head[at + 2], head[at + 3]])
            };
            match kind {
                FileKind::Ktx2 => (u32_at(20), u32_at(24)),
                _ => (u32_at(16), u32_at(12)),
            }
        }
    };
    Ok(Probe {
        kind,
        width,
        height,
    })
}

/// Refuses headers past [`MAX_IMAGE_PIXELS`] or [`MAX_FACE_SIZE`], and Radiance files too
/// short to hold the pixels their header declares (saturating, so no product wraps).
pub(super) fn check_limits(path: &Path, p: &Probe) -> Result<()> {
    let (w, h) = (p.width as u64, p.height as u64);
    if p.kind.is_cube() {
        if p.width.max(p.height) > MAX_FACE_SIZE {
            return Err(input_error(
                path,
                format!("its header declares {w}×{h} faces; cubefilter reads faces up to {MAX_FACE_SIZE}²"),
            ));
        }
        return Ok(());
    }
    let pixels = w.saturating_mul(h);
    if pixels > MAX_IMAGE_PIXELS {
        return Err(input_error(
            path,
            format!(
                "its header declares a {w}×{h} image ({:.1} GiB as RGBA f32); cubefilter reads images up to {MAX_IMAGE_PIXELS} pixels (32768×16384)",
                pixels as f64 * 16.0 / (1u64 << 30) as f64
            ),
        ));
    }
    if p.kind == FileKind::Hdr {
        let len = std::fs::metadata(path).map_or(u64::MAX, |m| m.len());
        let least = hdr_min_bytes(w, h);
        if len < least {
            return Err(input_error(
                path,
                format!(
                    "truncated: {w}×{h} pixels need at least {least} bytes, the file has {len}"
                ),
            ));
        }
    }
    Ok(())
}

/// The fewest bytes `w`×`h` Radiance pixels can take: run-length encoded, each scanline a
/// 4-byte marker and, per channel, a (count, value) pair per run of up to 127 equal bytes
/// (flat scanlines take 4 bytes a pixel, more than this).
fn hdr_min_bytes(w: u64, h: u64) -> u64 {
    let per_line = 8u64.saturating_mul(w.div_ceil(127)).saturating_add(4);
    h.saturating_mul(per_line)
}

fn input_error(path: &Path, reason: String) -> Error {
    Error::Input {
        path: path.to_owned(),
        reason,
    }
}

/// Runs a reader, turning a panic inside a dependency into an [`Error::Input`] naming the file
/// (the decoders are not ours to fix; the process must not end without a message).
pub(super) fn guarded<T>(path: &Path, read: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        Err(input_error(
            path,
            format!("its decoder failed ({what}); the file is corrupt or of a kind cubefilter does not read"),
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radiance_bound_is_below_any_real_encoding() {
        // A constant 512×256 map, run-length encoded: 4 + 4·2·5 bytes a line at the least.
        assert_eq!(hdr_min_bytes(512, 256), 256 * (4 + 40));
        assert_eq!(hdr_min_bytes(u64::MAX, u64::MAX), u64::MAX);
    }

    #[test]
    fn a_panicking_reader_is_an_error_naming_the_file() {
        let err = guarded(Path::new("x.ktx2"), || -> Result<()> { panic!("bad dfd") })
            .unwrap_err()
            .to_string();
        assert!(err.contains("x.ktx2") && err.contains("bad dfd"), "{err}");
    }
}
