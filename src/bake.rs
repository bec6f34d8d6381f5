//! The whole job as a library call: load and sanitize an input, plan, execute on the chosen
//! backend, encode and write, and report. The CLI is a thin layer over this.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::gpu::{Gpu, GpuOptions};
use crate::io::{
    self, FileKind, Image, LatLongConvention, Layout, OutputFormat, SanitizeOptions, SanitizeStats,
    StagedFile,
};
use crate::plan::Plan;
use crate::reference::{self, Walk};
use crate::report::LevelReport;
use crate::{CubeLevel, Cubemap, Error, Result};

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
    pub path: String,
    /// "exr", "hdr", "ktx2", "dds", or "faces" for six face files.
    pub kind: String,
    /// Size of the image read (of each face file; of the cube's faces for KTX2 and DDS).
    pub width: u32,
    pub height: u32,
    /// A [`Layout`] name, "faces" or "cube".
    pub layout: String,
    /// The longitude convention, for lat-long inputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latlong_convention: Option<&'static str>,
    /// The six files of a face pattern, in face order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub face_files: Vec<String>,
    pub face_size: u32,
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
    if opts.face_size == Some(0) {
        return Err(Error::Settings("--size must be at least 1".into()));
    }
    if is_face_pattern(path) {
        return load_faces(path, opts);
    }
    let kind = FileKind::of(path)?;
    if kind.is_cube() {
        if let Some(layout) = opts.layout {
            return Err(Error::Settings(format!(
                "--layout {} applies to images; {} is a {kind:?} cube map",
                layout.name(),
                path.display()
            )));
        }
        let mut cube = io::read_cube(path)?;
        let n = cube.face_size;
        check_size_is_native(opts.face_size, n, path, "cube map")?;
        let stats = sanitize_cube(&mut cube, &opts.sanitize)?;
        let report = InputReport {
            path: path.display().to_string(),
            kind: kind_name(kind).into(),
            width: n,
            height: n,
            layout: "cube".into(),
            latlong_convention: None,
            face_files: vec![],
            face_size: n,
            sanitize: stats,
        };
        return Ok((cube, report));
    }

    let mut image = io::read_image(path)?;
    let layout = match opts.layout {
        Some(layout) => {
            layout.face_size_of(image.width, image.height)?;
            layout
        }
        None => io::detect_layout(image.width, image.height)?,
    };
    let (cube, stats) = match layout {
        Layout::LatLong => {
            let stats = io::sanitize(&mut image, &opts.sanitize)?;
            let n = opts.face_size.unwrap_or((image.height / 2).max(1));
            let cube = io::latlong_to_cube_with(&image, n, opts.latlong_convention);
            (cube, stats)
        }
        tiled => {
            // Cut first, then sanitize: unused tiles are not part of the environment, and their
            // contents should not be counted in the report.
            let mut cube = io::image_to_cube(&image, tiled)?;
            check_size_is_native(opts.face_size, cube.face_size, path, tiled.name())?;
            let stats = sanitize_cube(&mut cube, &opts.sanitize)?;
            (cube, stats)
        }
    };
    let report = InputReport {
        path: path.display().to_string(),
        kind: kind_name(kind).into(),
        width: image.width,
        height: image.height,
        layout: layout.name().into(),
        latlong_convention: (layout == Layout::LatLong).then(|| opts.latlong_convention.name()),
        face_files: vec![],
        face_size: cube.face_size,
        sanitize: stats,
    };
    Ok((cube, report))
}

fn kind_name(kind: FileKind) -> &'static str {
    match kind {
        FileKind::Exr => "exr",
        FileKind::Hdr => "hdr",
        FileKind::Ktx2 => "ktx2",
        FileKind::Dds => "dds",
    }
}

/// Six face files: each an N×N image (EXR or HDR), +X −X +Y −Y +Z −Z, as DESIGN.md §3 orients
/// the faces (row 0 at the top, no flips), all of one size.
fn load_faces(pattern: &Path, opts: &LoadOptions) -> Result<(CubeLevel, InputReport)> {
    if let Some(layout) = opts.layout {
        return Err(Error::Settings(format!(
            "--layout {} applies to single images; {} names six face files",
            layout.name(),
            pattern.display()
        )));
    }
    let files = face_files(pattern, &opts.face_names);
    let mut faces: Vec<Image> = Vec::with_capacity(6);
    for (face, file) in files.iter().enumerate() {
        let image = io::read_image(file)?;
        if image.width != image.height {
            return Err(Error::InvalidInput(format!(
                "face {} ({}) is {}×{}, but cube faces must be square",
                crate::cube::FACE_NAMES[face],
                file.display(),
                image.width,
                image.height
            )));
        }
        if let Some(first) = faces.first() {
            if (image.width, image.height) != (first.width, first.height) {
                return Err(Error::InvalidInput(format!(
                    "face {} ({}) is {}×{}, but face +X ({}) is {}×{}: all six faces must be one size",
                    crate::cube::FACE_NAMES[face],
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
    check_size_is_native(opts.face_size, n, pattern, "set of face files")?;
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
fn sanitize_cube(cube: &mut CubeLevel, opts: &SanitizeOptions) -> Result<SanitizeStats> {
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

/// The container of a written cube, named by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Container {
    /// KTX2 cube map, full mip chain, in `--format`.
    Ktx2,
    /// DDS cube map with the DX10 header, full mip chain, in `--format`.
    Dds,
    /// Multi-part OpenEXR, one RGBA f32 part per level, in `--out-layout`.
    Exr,
}

impl Container {
    /// The container an output path asks for, by its extension (case-insensitive).
    pub fn of_path(path: &Path) -> Option<Container> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ktx2" => Some(Container::Ktx2),
            "dds" => Some(Container::Dds),
            "exr" => Some(Container::Exr),
            _ => None,
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Container::Ktx2 => "ktx2",
            Container::Dds => "dds",
            Container::Exr => "exr",
        }
    }
}

/// How a baked cube is written.
#[derive(Clone, Debug)]
pub struct OutputOptions {
    /// Texel format of KTX2 and DDS outputs (EXR is always RGBA f32).
    pub format: OutputFormat,
    /// How EXR outputs and PNG previews lay out each level.
    pub image_layout: Layout,
    /// Longitude convention of lat-long EXR outputs and previews.
    pub latlong_convention: LatLongConvention,
    /// Also write a tone-mapped PNG per level beside the output ([`preview_path`]).
    pub png: bool,
    /// PNG exposure in stops on top of the automatic one (level 0's log-average → 0.18).
    pub png_exposure_ev: f64,
    /// Extra KTX2 key/value entries.
    pub key_values: Vec<(String, Vec<u8>)>,
}

impl Default for OutputOptions {
    fn default() -> Self {
        Self {
            format: OutputFormat::Rgba16Float,
            image_layout: Layout::HorizontalCross,
            latlong_convention: LatLongConvention::default(),
            png: false,
            png_exposure_ev: 0.0,
            key_values: vec![],
        }
    }
}

/// What was written, for the report.
#[derive(Clone, Debug, Serialize)]
pub struct OutputReport {
    pub path: String,
    pub container: Container,
    /// Texel format name ("rgba16f", …); "rgba32f" for EXR.
    pub format: &'static str,
    /// The largest value R, G and B can hold in `format`.
    pub ceiling: [f32; 3],
    /// Channel values clamped into the format's range on encoding (DESIGN.md §4).
    pub clamped: u64,
    /// Layout of each level's image, for EXR outputs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<&'static str>,
    /// The PNG previews, level 0 first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub previews: Vec<String>,
}

/// `<output file name>.level<k>.png`, beside the output.
pub fn preview_path(output: &Path, level: usize) -> PathBuf {
    let mut name = output
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".level{level}.png"));
    output.with_file_name(name)
}

/// Encodes `cube` into `path` (container by extension) and its previews, each staged beside its
/// final path and none renamed into place yet: commit them with [`io::commit_all`] once every
/// output of the job (its report too) has been staged, so that a failure leaves nothing.
pub fn stage_outputs(
    path: &Path,
    cube: &Cubemap,
    opts: &OutputOptions,
) -> Result<(Vec<StagedFile>, OutputReport)> {
    let container = Container::of_path(path).ok_or_else(|| {
        Error::Settings(format!(
            "{}: the output container follows the extension, which must be .dds, .ktx2 or .exr",
            path.display()
        ))
    })?;
    let mut staged = Vec::new();
    let (format, clamped) = match container {
        Container::Ktx2 => {
            let mut stats = io::EncodeStats::default();
            staged.push(io::stage_file(path, |w| {
                stats = io::write_ktx2_to(w, cube, opts.format, &opts.key_values)?;
                Ok(())
            })?);
            (opts.format, stats.clamped)
        }
        Container::Dds => {
            let mut stats = io::EncodeStats::default();
            staged.push(io::stage_file(path, |w| {
                stats = io::write_dds_to(w, cube, opts.format)?;
                Ok(())
            })?);
            (opts.format, stats.clamped)
        }
        Container::Exr => {
            staged.push(io::stage_file(path, |w| {
                io::write_exr_levels_to(w, path, cube, opts.image_layout, opts.latlong_convention)
            })?);
            (OutputFormat::Rgba32Float, 0)
        }
    };
    let mut previews = Vec::new();
    if opts.png {
        let exposure = crate::preview::auto_exposure(&cube.levels[0]) * opts.png_exposure_ev.exp2();
        for (k, level) in cube.levels.iter().enumerate() {
            let png = preview_path(path, k);
            let image = io::cube_to_image(level, opts.image_layout, opts.latlong_convention);
            staged.push(io::stage_file(&png, |w| {
                io::write_png_to(w, &png, &image, exposure)
            })?);
            previews.push(png.display().to_string());
        }
    }
    let report = OutputReport {
        path: path.display().to_string(),
        container,
        format: format.name(),
        ceiling: format.ceiling(),
        clamped,
        layout: (container == Container::Exr).then(|| opts.image_layout.name()),
        previews,
    };
    Ok((staged, report))
}

/// Which executor runs the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    /// The GPU if an adapter exists, else the CPU reference with a warning.
    Auto,
    /// The GPU; an error if no adapter exists.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

/// A ready executor.
pub enum Executor {
    Gpu(Box<Gpu>, GpuOptions),
    Cpu,
}

impl Executor {
    /// Builds the executor; `warn` hears why `Auto` fell back to the CPU.
    pub fn new(choice: BackendChoice, warn: &mut dyn FnMut(&str)) -> Result<Executor> {
        match choice {
            BackendChoice::Cpu => Ok(Executor::Cpu),
            BackendChoice::Gpu => Ok(Executor::Gpu(Box::new(Gpu::new()?), GpuOptions::default())),
            BackendChoice::Auto => match Gpu::new() {
                Ok(g) => Ok(Executor::Gpu(Box::new(g), GpuOptions::default())),
                Err(e @ Error::NoAdapter(_)) => {
                    warn(&format!("{e}; falling back to the CPU reference (slow)"));
                    Ok(Executor::Cpu)
                }
                Err(e) => Err(e),
            },
        }
    }

    /// Sets the longest a GPU submission should run (ignored on the CPU).
    pub fn with_max_ms_per_submit(mut self, ms: f64) -> Executor {
        if let Executor::Gpu(_, options) = &mut self {
            options.max_ms_per_submit = ms;
        }
        self
    }

    /// Runs every GPU level with `schedule` where it applies (measuring; ignored on the CPU).
    pub fn with_schedule(mut self, schedule: Option<crate::gpu::gather::Schedule>) -> Executor {
        if let Executor::Gpu(_, options) = &mut self {
            options.schedule = schedule;
        }
        self
    }

    /// Builds the pipelines and tables `plan` needs ahead of a timed bake (GPU only).
    pub fn prepare(&self, plan: &Plan) {
        if let Executor::Gpu(g, options) = self {
            g.prepare(plan, options);
        }
    }

    /// "cpu reference" or the adapter's name.
    pub fn name(&self) -> String {
        match self {
            Executor::Gpu(g, _) => g.adapter_name(),
            Executor::Cpu => "cpu reference (f64)".into(),
        }
    }

    pub fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        match self {
            Executor::Gpu(g, options) => g.bake(base, plan, options, progress),
            Executor::Cpu => Ok(reference::bake(base, plan, Walk::Regions, progress)),
        }
    }
}
