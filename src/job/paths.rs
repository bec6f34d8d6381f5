//! Whether a bake's files can all be written: no output names the same file as another output
//! or as an input (compared after resolving symlinks and the directories above them), and none
//! exists as a directory, device or other non-regular file. Checked before any work, and again
//! before anything is staged.

use std::path::{Path, PathBuf};

use super::bake::BakeJob;
use super::input::{face_files, is_face_pattern, DEFAULT_FACE_NAMES};
use crate::io;
use crate::{Error, Result};

/// One file of a bake: what it is (for messages), as named, and as resolved.
struct Named {
    role: String,
    resolved: PathBuf,
}

impl Named {
    fn new(role: &str, path: &Path) -> Named {
        Named {
            role: format!("{role} {}", path.display()),
            resolved: io::resolve_path(path),
        }
    }
}

/// The irradiance coefficients' file beside the irradiance cube `path`, `<FILE>.sh.json`.
pub fn sh_json_path(path: &Path) -> PathBuf {
    path.with_extension("sh.json")
}

/// Checks that `jobs` (and the irradiance cube at `irradiance`, where given) can be written
/// without clobbering: every output path distinct from every other and from every input (a
/// face pattern's six files with `face_names`, the default ones unless given), the PNG
/// previews `<output>.level<k>.png` where `png` included, and no output an existing
/// directory or non-regular file. The error names both files.
pub fn check_output_paths(
    jobs: &[BakeJob],
    irradiance: Option<&Path>,
    png: bool,
    face_names: Option<&[String; 6]>,
) -> Result<()> {
    let default_names = DEFAULT_FACE_NAMES.map(String::from);
    let face_names = face_names.unwrap_or(&default_names);
    check_paths(jobs, irradiance, png, |job| {
        if is_face_pattern(&job.input) {
            face_files(&job.input, face_names)
        } else {
            vec![job.input.clone()]
        }
    })
}

/// [`check_output_paths`] with the files each job reads given by `input_files`.
pub(crate) fn check_paths(
    jobs: &[BakeJob],
    irradiance: Option<&Path>,
    png: bool,
    input_files: impl Fn(&BakeJob) -> Vec<PathBuf>,
) -> Result<()> {
    let mut outputs = Vec::new();
    let mut inputs = Vec::new();
    for job in jobs {
        outputs.push(Named::new("the output", &job.output));
        outputs.push(Named::new("the report", &job.report));
        let role = if is_face_pattern(&job.input) {
            "the face file"
        } else {
            "the input"
        };
        inputs.extend(input_files(job).iter().map(|f| Named::new(role, f)));
    }
    if let Some(irradiance) = irradiance {
        outputs.push(Named::new("the irradiance cube", irradiance));
        outputs.push(Named::new(
            "the irradiance coefficients",
            &sh_json_path(irradiance),
        ));
    }
    for path in all_output_paths(jobs, irradiance) {
        if let Some(problem) = io::output_kind_problem(&path) {
            return Err(output_error(&path, problem));
        }
    }
    for (i, a) in outputs.iter().enumerate() {
        if let Some(b) = outputs[..i].iter().find(|b| b.resolved == a.resolved) {
            return Err(same_file(b, a, "be written twice"));
        }
        if let Some(input) = inputs.iter().find(|input| input.resolved == a.resolved) {
            return Err(same_file(a, input, "overwrite the input"));
        }
    }
    if png {
        for output in jobs.iter().map(|j| Named::new("the output", &j.output)) {
            let named = outputs.iter().chain(&inputs);
            if let Some(other) = named
                .into_iter()
                .find(|n| is_preview_of(&n.resolved, &output))
            {
                return Err(Error::Settings(format!(
                    "{} is where --png writes a preview of {}: name another file",
                    other.role, output.role
                )));
            }
        }
    }
    Ok(())
}

fn all_output_paths(jobs: &[BakeJob], irradiance: Option<&Path>) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = jobs
        .iter()
        .flat_map(|j| [j.output.clone(), j.report.clone()])
        .collect();
    if let Some(irradiance) = irradiance {
        paths.push(irradiance.to_owned());
        paths.push(sh_json_path(irradiance));
    }
    paths
}

fn output_error(path: &Path, problem: String) -> Error {
    Error::Output {
        path: path.to_owned(),
        reason: problem,
    }
}

fn same_file(a: &Named, b: &Named, what: &str) -> Error {
    Error::Settings(format!(
        "{} and {} are the same file ({}): it would {what}; name another file",
        a.role,
        b.role,
        a.resolved.display()
    ))
}

/// Whether `path` is a `--png` preview of `output`: `<output name>.level<k>.png` in its
/// directory.
fn is_preview_of(path: &Path, output: &Named) -> bool {
    let (Some(name), Some(out_name)) = (path.file_name(), output.resolved.file_name()) else {
        return false;
    };
    if path.parent() != output.resolved.parent() {
        return false;
    }
    let (name, out_name) = (name.to_string_lossy(), out_name.to_string_lossy());
    name.strip_prefix(&*out_name)
        .and_then(|rest| rest.strip_prefix(".level"))
        .and_then(|rest| rest.strip_suffix(".png"))
        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
}
