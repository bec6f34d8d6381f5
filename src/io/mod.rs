//! Input and output: one file per format or layout.
//!
//! Everything here sits at the edge of the system (DESIGN.md §2): readers turn files into an
//! [`Image`] (OpenEXR, Radiance .hdr) or straight into a [`CubeLevel`] (KTX2, DDS cubes),
//! [`sanitize()`] makes it safe for the shaders, the layout conversions turn an image into a
//! cube level, and the writers encode a [`Cubemap`](crate::Cubemap) as KTX2, DDS, EXR or PNG.
//! Every writer goes through [`stage_file`] (usually as [`write_atomically`]), so a failed
//! write never leaves a half-written file where a good one is expected.

mod atan;
mod dds;
mod exr;
mod format;
mod hdr;
mod image;
mod ktx2;
mod latlong;
mod latlong_source;
mod layout;
mod packed;
mod png;
mod probe;
mod resample;
mod sanitize;
mod staging;

pub use self::dds::{dxgi_format, encode_dds, read_dds_cube, write_dds, write_dds_to, CUBE_CAPS2};
pub use self::exr::{
    read_exr, read_exr_levels, write_exr, write_exr_levels, write_exr_levels_as,
    write_exr_levels_to,
};
pub(crate) use self::format::encode_texels;
pub use self::format::{decode_texels, EncodeStats, OutputFormat, F16_MAX};
pub use self::hdr::{read_hdr, write_hdr};
pub use self::image::Image;
pub use self::ktx2::{encode_ktx2, read_ktx2_cube, vk_format, write_ktx2, write_ktx2_to};
pub use self::latlong::{
    cube_to_latlong, direction_to_latlong, latlong_direction, LatLongConvention,
};
pub use self::latlong_source::latlong_halvings;
pub use self::layout::{
    cross_to_cube, cube_to_cross, cube_to_image, detect_layout, image_to_cube, Layout,
};
pub use self::packed::{
    decode_b10g11r11, decode_rgb9e5, encode_b10g11r11, encode_rgb9e5, RGB9E5_MAX, UFLOAT10_MAX,
    UFLOAT11_MAX,
};
pub use self::png::{write_png8_to, PngColor};
pub use self::probe::{probe, probe_layout, Probe, MAX_FACE_SIZE, MAX_IMAGE_PIXELS};
pub use self::resample::{latlong_into_cube, latlong_to_cube, latlong_to_cube_with};
pub use self::sanitize::{sanitize, SanitizeOptions, SanitizeStats, MAX_VALUE};
pub use self::staging::{
    commit_all, output_kind_problem, resolve_path, stage_file, sweep_stale_temp_files, StagedFile,
};

use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::Path;

use crate::{CubeLevel, Error, Result};

/// The kinds of input file, told apart by their first bytes (the extension only where the
/// bytes say nothing, so that a truncated file still gets its decoder's message).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FileKind {
    /// OpenEXR: an image in some [`Layout`].
    Exr,
    /// Radiance RGBE: an image in some [`Layout`].
    Hdr,
    /// A KTX2 cube map.
    Ktx2,
    /// A DDS cube map.
    Dds,
}

impl FileKind {
    /// The kind's name, as reports write it: "exr", "hdr", "ktx2" or "dds".
    pub fn name(self) -> &'static str {
        match self {
            FileKind::Exr => "exr",
            FileKind::Hdr => "hdr",
            FileKind::Ktx2 => "ktx2",
            FileKind::Dds => "dds",
        }
    }

    /// Whether the file holds a cube (KTX2, DDS) rather than an image in a layout.
    pub fn is_cube(self) -> bool {
        matches!(self, FileKind::Ktx2 | FileKind::Dds)
    }

    /// Recognises `path` from its magic bytes, else from its extension. A missing or unreadable
    /// file, and one that is neither, is an [`Error::Input`].
    pub fn of(path: &Path) -> Result<FileKind> {
        let input_error = |reason: String| Error::Input {
            path: path.to_owned(),
            reason,
        };
        let mut head = Vec::with_capacity(12);
        File::open(path)
            .and_then(|f| f.take(12).read_to_end(&mut head))
            .map_err(|e| input_error(e.to_string()))?;
        let by_magic = if head.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            Some(FileKind::Exr)
        } else if head.starts_with(b"#?RADIANCE") || head.starts_with(b"#?RGBE") {
            Some(FileKind::Hdr)
        } else if head.starts_with(&[0xab, b'K', b'T', b'X', b' ', b'2', b'0', 0xbb]) {
            Some(FileKind::Ktx2)
        } else if head.starts_with(b"DDS ") {
            Some(FileKind::Dds)
        } else {
            None
        };
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let by_extension = match extension.as_deref() {
            Some("exr") => Some(FileKind::Exr),
            Some("hdr") | Some("rgbe") | Some("pic") => Some(FileKind::Hdr),
            Some("ktx2") => Some(FileKind::Ktx2),
            Some("dds") => Some(FileKind::Dds),
            _ => None,
        };
        by_magic.or(by_extension).ok_or_else(|| {
            input_error(
                "not an OpenEXR, Radiance HDR, KTX2 or DDS file (unknown signature and extension)"
                    .into(),
            )
        })
    }
}

/// Reads an OpenEXR or Radiance .hdr image (see [`FileKind::of`]). Its header is checked
/// first against [`MAX_IMAGE_PIXELS`] and the file's length, so that a hostile header cannot
/// make it allocate what no machine has; a panic inside a decoder becomes an error.
pub fn read_image(path: &Path) -> Result<Image> {
    read_checked(path, |p| match p.kind {
        FileKind::Exr => read_exr(path),
        _ => read_hdr(path),
    })
}

/// `read` of an image file (EXR or HDR) given its header, once the header passed
/// [`probe::check_limits`]; a panic inside a decoder becomes an error.
fn read_checked<T>(path: &Path, read: impl FnOnce(&Probe) -> Result<T>) -> Result<T> {
    probe::guarded(path, || {
        let p = probe::header(path)?;
        probe::check_limits(path, &p)?;
        if p.kind.is_cube() {
            return Err(Error::Input {
                path: path.to_owned(),
                reason: format!("a {} file holds a cube map, not an image", p.kind.name()),
            });
        }
        read(&p)
    })
}

/// [`read_image`] of a lat-long map that becomes a cube of `face_size`, sanitized and halved
/// [`latlong_halvings`] times as it is decoded (the same halvings [`latlong_into_cube`] would
/// make, so it then makes none): what is held is the halved map, not the file's full size.
pub fn read_latlong(
    path: &Path,
    face_size: u32,
    sanitize: &SanitizeOptions,
) -> Result<(Image, SanitizeStats)> {
    read_checked(path, |p| {
        let halvings = latlong_halvings(p.width, p.height, face_size);
        match p.kind {
            FileKind::Exr => exr::read_exr_reduced(path, halvings, sanitize),
            _ => hdr::read_hdr_reduced(path, halvings, sanitize),
        }
    })
}

/// A lat-long map made into a cube by [`read_latlong_cube`], and what that cost.
#[derive(Clone, Debug)]
pub struct LatLongCube {
    /// The cube.
    pub cube: CubeLevel,
    /// What sanitizing the map changed.
    pub sanitize: SanitizeStats,
    /// Reading and decoding the file, milliseconds.
    pub decode_ms: f64,
    /// Resampling the map into the cube, milliseconds.
    pub resample_ms: f64,
    /// The most bytes of map pixels held at once.
    pub map_bytes: u64,
}

/// [`read_latlong`] and [`latlong_into_cube`] in one: the cube of face size `face_size` of the
/// lat-long map in `path`, in `convention`. The map is streamed: decoded, sanitized and halved
/// a band of rows at a time and resampled as its rows arrive, so that it is never held whole
/// (a 16384×8192 map is 2 GiB as RGBA f32; a band is a quarter of the cube, at least 64 MiB),
/// and the cube is the same, texel for texel. OpenEXR maps decode only the chunks that hold a
/// band's rows; Radiance maps are first walked for their scanlines' offsets. A Radiance map
/// with flat or old-style scanlines, and an OpenEXR layer with deep data or subsampled
/// channels, is read whole, halved, and resampled.
pub fn read_latlong_cube(
    path: &Path,
    face_size: u32,
    sanitize: &SanitizeOptions,
    convention: LatLongConvention,
) -> Result<LatLongCube> {
    read_checked(path, |p| {
        let start = std::time::Instant::now();
        let streamed = match p.kind {
            FileKind::Exr => exr::stream_exr_latlong(path, face_size, sanitize, convention)?,
            _ => hdr::stream_hdr_latlong(path, face_size, sanitize, convention)?,
        };
        if let Some((streamed, stats)) = streamed {
            let total = start.elapsed().as_secs_f64() * 1e3;
            return Ok(LatLongCube {
                cube: streamed.cube,
                sanitize: stats,
                decode_ms: streamed.load_ms,
                resample_ms: total - streamed.load_ms,
                map_bytes: streamed.peak_row_bytes,
            });
        }
        let halvings = latlong_halvings(p.width, p.height, face_size);
        let (image, stats) = match p.kind {
            FileKind::Exr => exr::read_exr_reduced(path, halvings, sanitize),
            _ => hdr::read_hdr_reduced(path, halvings, sanitize),
        }?;
        let decode_ms = start.elapsed().as_secs_f64() * 1e3;
        let map_bytes = 16 * image.pixels.len() as u64;
        let cube = latlong_into_cube(image, face_size, convention);
        Ok(LatLongCube {
            cube,
            sanitize: stats,
            decode_ms,
            resample_ms: start.elapsed().as_secs_f64() * 1e3 - decode_ms,
            map_bytes,
        })
    })
}

/// Bytes of map rows that [`read_latlong_cube`] holds at its peak for a `width × height` map
/// of `kind` ("exr" or "hdr") made into a cube of face size `face_size`, from the header
/// alone: for OpenEXR two bands and the rest of two chunks of at most 256 rows (or the halved
/// map, if less); for Radiance the halved map and the decoder's RGB copy of the full one,
/// which is what a file that cannot be streamed takes (a header does not say which).
pub fn latlong_input_bytes(kind: &str, width: u32, height: u32, face_size: u32) -> u64 {
    let pixels = width as u64 * height as u64;
    let halved = 16 * (pixels >> (2 * latlong_halvings(width, height, face_size)));
    if kind == "hdr" {
        return 12 * pixels + halved;
    }
    let chunks = 2 * 256 * 16 * width as u64;
    halved.min(2 * resample::band_bytes(face_size) + chunks)
}

/// Reads level 0 of a KTX2 or DDS cube map (see [`read_ktx2_cube`], [`read_dds_cube`]), its
/// face size first checked against [`MAX_FACE_SIZE`]; a panic inside a decoder becomes an
/// error.
pub fn read_cube(path: &Path) -> Result<CubeLevel> {
    probe::guarded(path, || {
        let p = probe::header(path)?;
        probe::check_limits(path, &p)?;
        read_cube_unchecked(path, p.kind)
    })
}

fn read_cube_unchecked(path: &Path, kind: FileKind) -> Result<CubeLevel> {
    match kind {
        FileKind::Ktx2 => read_ktx2_cube(path),
        FileKind::Dds => read_dds_cube(path),
        kind => Err(Error::Input {
            path: path.to_owned(),
            reason: format!("a {} file holds an image, not a cube map", kind.name()),
        }),
    }
}

/// Writes `path` through a temporary file in the same directory that is renamed into place
/// only after `write` succeeded and the data reached the disk. On any failure (a panic in
/// `write` included) the temporary file is removed and an existing file at `path` is left
/// untouched.
///
/// The writer is seekable because the EXR encoder patches its offset tables. Plain I/O errors
/// (from `write` or from creating, syncing and renaming the file) become
/// [`Error::Output`] naming `path`; other errors from `write` pass through unchanged.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    stage_file(path, write)?.commit()
}

#[cfg(test)]
pub(crate) mod test_support {
    use std::path::PathBuf;

    /// A fresh, empty scratch directory under `target/` for one test.
    pub fn scratch_dir(name: &str) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target/test-io")
            .join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The test data in the repository, `tests/data` (the HDRIs in `hdri/`; see its README),
    /// the folder of the integration tests' `common::test_data()`. Always present.
    pub fn data_dir() -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        assert!(dir.is_dir(), "{} is missing", dir.display());
        dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn failed_write_leaves_old_file_and_no_temp() {
        let dir = test_support::scratch_dir("atomic");
        let path = dir.join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        let err = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(Error::Io(std::io::Error::other("disk on fire")))
        })
        .unwrap_err();
        match err {
            Error::Output { path: p, reason } => {
                assert_eq!(p, path);
                assert!(reason.contains("disk on fire"), "{reason}");
            }
            other => panic!("expected Error::Output, got {other:?}"),
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            leftovers,
            vec![std::ffi::OsString::from("out.bin")],
            "temp file left behind"
        );

        write_atomically(&path, |w| Ok(w.write_all(b"new")?)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn panicking_writer_leaves_no_temp_file() {
        let dir = test_support::scratch_dir("atomic-panic");
        let path = dir.join("out.bin");
        let caught = std::panic::catch_unwind(|| {
            let _ = write_atomically(&path, |w| {
                w.write_all(b"partial")?;
                panic!("encoder bug");
            });
        });
        assert!(caught.is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    #[test]
    fn missing_directory_is_an_output_error() {
        let dir = test_support::scratch_dir("atomic-missing");
        let path = dir.join("no/such/dir/out.bin");
        let err = write_atomically(&path, |w| Ok(w.write_all(b"x")?)).unwrap_err();
        assert!(matches!(err, Error::Output { .. }), "{err:?}");
    }
}
