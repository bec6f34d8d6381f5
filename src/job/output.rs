//! Writing a job's outputs: the container by extension, previews beside it, the KTX2 metadata
//! (`cubefilter.plan`, `cubefilter.roughness`), every file staged and committed together.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::io::{self, LatLongConvention, Layout, OutputFormat, StagedFile};
use crate::pictures::{level, tone};
use crate::plan::Plan;
use crate::{Cubemap, Error, Result};

/// The container of a written cube, named by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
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

    /// The file extension of the container, without the dot.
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
    /// Caption lines of each level's PNG ([`level_captions`] of the plan); a level without
    /// one is captioned with its index and face size.
    pub level_captions: Vec<Vec<String>>,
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
            level_captions: vec![],
            key_values: vec![],
        }
    }
}

/// What was written, for the report.
#[derive(Clone, Debug, Serialize)]
pub struct OutputReport {
    /// The cube file written.
    pub path: String,
    /// Its container.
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

/// The PNG captions of every level of `plan` (see [`level::caption`]).
pub fn level_captions(plan: &Plan) -> Vec<Vec<String>> {
    plan.levels.iter().map(level::caption).collect()
}

/// `<output file name>.level<k>.png`, beside the output: the level tone-mapped, enlarged to
/// at least 256 px by a whole factor, above its caption ([`level::level_preview`]).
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
        let exposure = tone::auto_exposure(&cube.levels[0]) * opts.png_exposure_ev.exp2();
        for (k, level) in cube.levels.iter().enumerate() {
            let png = preview_path(path, k);
            let image = io::cube_to_image(level, opts.image_layout, opts.latlong_convention);
            let caption = opts
                .level_captions
                .get(k)
                .cloned()
                .unwrap_or_else(|| vec![format!("level {k} · {0}×{0}", level.face_size)]);
            let preview = level::level_preview(&image, exposure, &caption);
            staged.push(io::stage_file(&png, |w| {
                io::write_png8_to(
                    w,
                    &png,
                    preview.width,
                    preview.height,
                    io::PngColor::Rgba,
                    &preview.rgba,
                )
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

/// `<output file name>.report.json`, beside the output.
pub fn report_beside(output: &Path) -> PathBuf {
    let mut name = output
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".report.json");
    output.with_file_name(name)
}

/// The KTX2 key/value entries every bake writes: the plan (`cubefilter.plan`) and the
/// roughness→level contract (`cubefilter.roughness`), both compact JSON.
pub fn plan_key_values(plan: &Plan, output: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    let failed = |e: serde_json::Error| Error::Output {
        path: output.to_owned(),
        reason: e.to_string(),
    };
    Ok(vec![
        (
            "cubefilter.plan".to_string(),
            serde_json::to_vec(plan).map_err(failed)?,
        ),
        (
            "cubefilter.roughness".to_string(),
            serde_json::to_vec(&plan.roughness_contract()).map_err(failed)?,
        ),
    ])
}

/// Writes `bytes` as a staged file (see [`io::stage_file`]).
pub fn stage_bytes(path: &Path, bytes: &[u8]) -> Result<StagedFile> {
    io::stage_file(path, |w| {
        std::io::Write::write_all(w, bytes)?;
        Ok(())
    })
}

/// Serialises `value` as pretty JSON, naming `path` in the error.
pub fn pretty_json(value: &impl Serialize, path: &Path) -> Result<Vec<u8>> {
    serde_json::to_vec_pretty(value).map_err(|e| Error::Output {
        path: path.to_owned(),
        reason: e.to_string(),
    })
}
