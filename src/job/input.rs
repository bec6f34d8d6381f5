//! Reading a job's input: an EXR or HDR image in any layout, six face files, or a KTX2 / DDS
//! cube, sanitized right after loading (DESIGN.md §4) and turned into a cube.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::io::{self, FileKind, Image, LatLongConvention, Layout, SanitizeOptions, SanitizeStats};
use crate::{CubeLevel, Error, Result};

use super::timing::Timings;

/// The placeholder that makes an input path name six face files, one per face.
pub const FACE_PATTERN: &str = "{face}";

/// What [`FACE_PATTERN`] becomes for each face, in storage order +X −X +Y −Y +Z −Z.
pub const DEFAULT_FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// How an input is read.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// Face size of the cube made from a lat-long input [default: input height / 2]. Tiled,
    /// face-file and cube inputs are taken as they are: a different size is an error.
    pub face_size: Option<u32>,
    /// The image layout; `None` detects it from the shape ([`io::detect_layout`]).
    pub layout: Option<Layout>,
    /// Longitude origin of lat-long inputs.
    pub latlong_convention: LatLongConvention,
    /// What [`FACE_PATTERN`] becomes per face.
    pub face_names: [String; 6],
    /// What happens to NaN, ±Inf, negative and huge texels right after loading.
    pub sanitize: SanitizeOptions,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            face_size: None,
            layout: None,
            latlong_convention: LatLongConvention::default(),
            face_names: DEFAULT_FACE_NAMES.map(String::from),
            sanitize: SanitizeOptions::default(),
        }
    }
}

/// What the input was and what sanitizing it changed.
#[derive(Clone, Debug, Serialize)]
pub struct InputReport {
    /// The input path as given (a face pattern for six face files).
    pub path: String,
    /// "exr", "hdr", "ktx2", "dds", or "faces" for six face files.
    pub kind: String,
    /// Size of the image read (of each face file; of the cube's faces for KTX2 and DDS).
    pub width: u32,
    /// Height of the image read, as `width`.
    pub height: u32,
    /// A [`Layout`] name, "faces" or "cube".
    pub layout: String,
    /// The longitude convention, for lat-long inputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latlong_convention: Option<&'static str>,
    /// The six files of a face pattern, in face order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub face_files: Vec<String>,
    /// Face size of the cube baked from it.
    pub face_size: u32,
    /// What sanitizing changed, counted by kind.
    pub sanitize: SanitizeStats,
}

/// Whether `path` is a face pattern (contains [`FACE_PATTERN`]).
pub fn is_face_pattern(path: &Path) -> bool {
    path.to_string_lossy().contains(FACE_PATTERN)
}

/// The six files a face pattern names, in face order.
pub fn face_files(pattern: &Path, face_names: &[String; 6]) -> Vec<PathBuf> {
    let pattern = pattern.to_string_lossy();
    face_names
        .iter()
        .map(|name| PathBuf::from(pattern.replace(FACE_PATTERN, name)))
        .collect()
}

/// Reads an environment (EXR or HDR image in any [`Layout`], six face files, or a KTX2 or DDS
/// cube), sanitizes it (DESIGN.md §4: before any resampling, so a negative texel cannot
/// spread), and turns it into a cube, with the default [`LoadOptions`] apart from the face
/// size and sanitizing.
pub fn load_input(
    path: &Path,
    face_size: Option<u32>,
    sanitize: &SanitizeOptions,
) -> Result<(CubeLevel, InputReport)> {
    load_input_with(
        path,
        &LoadOptions {
            face_size,
            sanitize: *sanitize,
            ..LoadOptions::default()
        },
    )
}

/// [`load_input`] with every option.
pub fn load_input_with(path: &Path, opts: &LoadOptions) -> Result<(CubeLevel, InputReport)> {
    load_input_timed(path, opts, &mut Timings::default())
}

/// [`load_input_with`], timing its stages into `timings`: "decode" (reading the file; a
/// lat-long map is sanitized and halved as it is read), "sanitize" (of other inputs), and
/// "resample" (a lat-long map to a cube, or tiles cut out of an image).
pub fn load_input_timed(
    path: &Path,
    opts: &LoadOptions,
    timings: &mut Timings,
) -> Result<(CubeLevel, InputReport)> {
    // What the headers can refuse (sizes, layouts, the options that do not apply) is refused
    // there, by the same checks a dry run makes.
    let shape = probe_input(path, opts)?;
    if is_face_pattern(path) {
        return timings.time("decode", || load_faces(path, opts));
    }
    let kind = FileKind::of(path)?;
    let report = |(width, height), layout: &str, face_size, sanitize| InputReport {
        path: path.display().to_string(),
        kind: kind_name(kind).into(),
        width,
        height,
        layout: layout.into(),
        latlong_convention: (layout == Layout::LatLong.name())
            .then(|| opts.latlong_convention.name()),
        face_files: vec![],
        face_size,
        sanitize,
    };
    if kind.is_cube() {
        let mut cube = timings.time("decode", || io::read_cube(path))?;
        let n = cube.face_size;
        let stats = timings.time("sanitize", || sanitize_cube(&mut cube, &opts.sanitize))?;
        return Ok((cube, report((n, n), "cube", n, stats)));
    }
    let size = (shape.width, shape.height);
    if shape.layout == Layout::LatLong.name() {
        // Sanitized and halved as it is decoded, a band of rows at a time, and resampled as
        // its rows arrive, so that it is never held whole.
        let n = shape.face_size;
        let made = io::read_latlong_cube(path, n, &opts.sanitize, opts.latlong_convention)?;
        timings.record("decode", made.decode_ms);
        timings.record("resample", made.resample_ms);
        return Ok((made.cube, report(size, shape.layout, n, made.sanitize)));
    }
    let image = timings.time("decode", || io::read_image(path))?;
    let tiled = match opts.layout {
        Some(layout) => layout,
        None => io::detect_layout(image.width, image.height)?,
    };
    // Cut first, then sanitize: unused tiles are not part of the environment, and their
    // contents should not be counted in the report.
    let mut cube = timings.time("resample", || io::image_to_cube(&image, tiled))?;
    let stats = timings.time("sanitize", || sanitize_cube(&mut cube, &opts.sanitize))?;
    let n = cube.face_size;
    Ok((cube, report(size, tiled.name(), n, stats)))
}

fn kind_name(kind: FileKind) -> &'static str {
    match kind {
        FileKind::Exr => "exr",
        FileKind::Hdr => "hdr",
        FileKind::Ktx2 => "ktx2",
        FileKind::Dds => "dds",
    }
}

/// What an input will be, from file headers alone: what the plan, its memory check and
/// `--dry-run` need, before any pixel is decoded or resampled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputShape {
    /// "exr", "hdr", "ktx2", "dds", or "faces" for six face files.
    pub kind: &'static str,
    /// Width of the image (of each face file; of the cube's faces for KTX2 and DDS).
    pub width: u32,
    /// Height of the image, as `width`.
    pub height: u32,
    /// A [`Layout`] name, "faces" or "cube".
    pub layout: &'static str,
    /// Face size of the cube the input becomes.
    pub face_size: u32,
}

/// [`load_input_with`]'s checks and face size, from the headers alone (see [`InputShape`]).
pub fn probe_input(path: &Path, opts: &LoadOptions) -> Result<InputShape> {
    opts.sanitize.validate()?;
    if opts.face_size == Some(0) {
        return Err(Error::Settings("--size must be at least 1".into()));
    }
    if is_face_pattern(path) {
        if let Some(layout) = opts.layout {
            return Err(Error::Settings(format!(
                "--layout {} applies to single images; {} names six face files",
                layout.name(),
                path.display()
            )));
        }
        let first = &face_files(path, &opts.face_names)[0];
        let p = io::probe(first)?;
        check_size_is_native(opts.face_size, p.width, path, "set of face files")?;
        return Ok(InputShape {
            kind: "faces",
            width: p.width,
            height: p.height,
            layout: "faces",
            face_size: p.width,
        });
    }
    let p = io::probe(path)?;
    if p.kind.is_cube() {
        if let Some(layout) = opts.layout {
            return Err(Error::Settings(format!(
                "--layout {} applies to images; {} is a {:?} cube map",
                layout.name(),
                path.display(),
                p.kind
            )));
        }
        check_size_is_native(opts.face_size, p.width, path, "cube map")?;
        return Ok(InputShape {
            kind: kind_name(p.kind),
            width: p.width,
            height: p.height,
            layout: "cube",
            face_size: p.width,
        });
    }
    let layout = match opts.layout {
        Some(layout) => {
            layout.face_size_of(p.width, p.height)?;
            layout
        }
        None => io::detect_layout(p.width, p.height)?,
    };
    let face_size = match layout.face_size_of(p.width, p.height)? {
        Some(native) => {
            check_size_is_native(opts.face_size, native, path, layout.name())?;
            native
        }
        None => opts.face_size.unwrap_or((p.height / 2).max(1)),
    };
    Ok(InputShape {
        kind: kind_name(p.kind),
        width: p.width,
        height: p.height,
        layout: layout.name(),
        face_size,
    })
}

/// Six face files: each an N×N image (EXR or HDR), +X −X +Y −Y +Z −Z, as DESIGN.md §3 orients
/// the faces (row 0 at the top, no flips), all of one size.
fn load_faces(pattern: &Path, opts: &LoadOptions) -> Result<(CubeLevel, InputReport)> {
    let files = face_files(pattern, &opts.face_names);
    let mut faces: Vec<Image> = Vec::with_capacity(6);
    for (face, file) in files.iter().enumerate() {
        let image = io::read_image(file)?;
        if image.width != image.height {
            return Err(Error::InvalidInput(format!(
                "face {} ({}) is {}×{}, but cube faces must be square",
                crate::geometry::cube::FACE_NAMES[face],
                file.display(),
                image.width,
                image.height
            )));
        }
        if let Some(first) = faces.first() {
            if (image.width, image.height) != (first.width, first.height) {
                return Err(Error::InvalidInput(format!(
                    "face {} ({}) is {}×{}, but face +X ({}) is {}×{}: all six faces must be one size",
                    crate::geometry::cube::FACE_NAMES[face],
                    file.display(),
                    image.width,
                    image.height,
                    files[0].display(),
                    first.width,
                    first.height
                )));
            }
        }
        faces.push(image);
    }
    let n = faces[0].width;
    let mut cube = CubeLevel {
        face_size: n,
        texels: faces.into_iter().flat_map(|f| f.pixels).collect(),
    };
    let stats = sanitize_cube(&mut cube, &opts.sanitize)?;
    let report = InputReport {
        path: pattern.display().to_string(),
        kind: "faces".into(),
        width: n,
        height: n,
        layout: "faces".into(),
        latlong_convention: None,
        face_files: files.iter().map(|f| f.display().to_string()).collect(),
        face_size: n,
        sanitize: stats,
    };
    Ok((cube, report))
}

/// `--size` resamples lat-long maps only; anything that already is a cube is taken as it is.
fn check_size_is_native(asked: Option<u32>, native: u32, path: &Path, what: &str) -> Result<()> {
    match asked {
        Some(n) if n != native => Err(Error::Settings(format!(
            "--size {n} asks for resampling, but {} is a {what} of {native}² faces, which is taken as it is",
            path.display()
        ))),
        _ => Ok(()),
    }
}

/// [`io::sanitize`] on a cube level: its texels, face after face, are exactly a vertical strip
/// image, so the level is lent to the image sanitizer and taken back.
pub(crate) fn sanitize_cube(cube: &mut CubeLevel, opts: &SanitizeOptions) -> Result<SanitizeStats> {
    let n = cube.face_size;
    let mut strip = Image {
        width: n,
        height: 6 * n,
        pixels: std::mem::take(&mut cube.texels),
    };
    let result = io::sanitize(&mut strip, opts);
    cube.texels = strip.pixels;
    result
}
