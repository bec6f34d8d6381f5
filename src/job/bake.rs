//! `bake` as library calls: which outputs each input gets (checked before any work), and one
//! input baked, encoded, reported and committed with every file staged first.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::accuracy::{bake_measured, CheckCost, CheckEvent, Measured, MeasuredProgress};
use super::input::{InputReport, FACE_PATTERN};
use super::irradiance::{
    irradiance, IrradianceMeasured, IrradianceOptions, DEFAULT_IRRADIANCE_ERROR,
};
use super::output::{
    level_captions, plan_key_values, pretty_json, report_beside, stage_bytes, stage_outputs,
    Container, OutputOptions, OutputReport,
};
use super::paths::{check_output_paths, check_paths, sh_json_path};
use super::timing::Timings;
use crate::exec::Executor;
use crate::io;
use crate::plan::{Plan, RoughnessContract, Settings};
use crate::report::{LevelReport, Progress};
use crate::{CubeLevel, Cubemap, Error, Result};

/// Where a bake's outputs go, as the `bake` command's flags say it. `None` is a flag not given.
#[derive(Clone, Debug, Default)]
pub struct Destinations {
    /// The inputs; empty means the bundled default.
    pub inputs: Vec<PathBuf>,
    /// `-o`: the one output file.
    pub output: Option<PathBuf>,
    /// `--out-dir`: outputs named after their inputs.
    pub out_dir: Option<PathBuf>,
    /// `--container` of named outputs.
    pub container: Option<Container>,
    /// `--report`: the one report file.
    pub report: Option<PathBuf>,
    /// `--irradiance`: the irradiance cube's file.
    pub irradiance: Option<PathBuf>,
    /// `--format` is given.
    pub format: bool,
    /// `--out-layout` is given.
    pub out_layout: bool,
    /// `--png` is given.
    pub png: bool,
    /// `--png-exposure` is given.
    pub png_exposure: bool,
    /// `--face-names`: what `{face}` becomes in face-pattern inputs (the default names unless
    /// given), for telling whether an output would overwrite a face file.
    pub face_names: Option<[String; 6]>,
}

/// One input of a bake and where its outputs go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BakeJob {
    /// The map to bake (a `{face}` pattern for six face files).
    pub input: PathBuf,
    /// The cube file to write; its extension picks the container.
    pub output: PathBuf,
    /// The JSON report to write.
    pub report: PathBuf,
}

/// The name an input gives its outputs: its file stem, without a {face} placeholder and the
/// separators around it ("sky_{face}.exr" → "sky").
pub fn output_stem(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().replace(FACE_PATTERN, ""))
        .unwrap_or_default();
    let stem = stem.trim_matches(|c: char| c == '_' || c == '-' || c == '.' || c == ' ');
    if stem.is_empty() {
        "cube".into()
    } else {
        stem.into()
    }
}

/// Checks the flags that only make sense together and decides every output path before any
/// work, so that a mistake costs nothing and two inputs never write the same file.
pub fn plan_jobs(d: &Destinations, default_input: &Path) -> Result<Vec<BakeJob>> {
    let inputs: Vec<PathBuf> = if d.inputs.is_empty() {
        vec![default_input.to_owned()]
    } else {
        d.inputs.clone()
    };
    let bad = |m: &str| Err(Error::Settings(m.into()));
    if inputs.len() > 1 && d.out_dir.is_none() {
        return Err(Error::Settings(format!(
            "{} inputs need --out-dir DIR (-o names a single output)",
            inputs.len()
        )));
    }
    if inputs.len() > 1 && d.irradiance.is_some() {
        return bad("--irradiance names one file: bake one input with it");
    }
    if let Some(irradiance) = &d.irradiance {
        if Container::of_path(irradiance).is_none() {
            return Err(Error::Settings(format!(
                "--irradiance {}: its container follows the extension, which must be .dds, .ktx2 or .exr",
                irradiance.display()
            )));
        }
    }
    if inputs.len() > 1 && d.report.is_some() {
        return bad(
            "--report names one file; with several inputs each report is written beside its output",
        );
    }
    if d.container.is_some() && d.output.is_some() {
        return bad("--container applies to outputs cubefilter names (--out-dir); with -o the extension decides");
    }
    let container = d.container.unwrap_or(Container::Ktx2);
    let mut jobs: Vec<BakeJob> = Vec::with_capacity(inputs.len());
    for input in inputs {
        let named = || format!("{}.{}", output_stem(&input), container.extension());
        let output = match (&d.output, &d.out_dir) {
            (Some(output), _) => output.clone(),
            (None, Some(dir)) => dir.join(named()),
            (None, None) => PathBuf::from("out").join(named()),
        };
        let Some(output_container) = Container::of_path(&output) else {
            return Err(Error::Settings(format!(
                "{}: the output container follows the extension, which must be .dds, .ktx2 or .exr",
                output.display()
            )));
        };
        if d.format && output_container == Container::Exr {
            return bad(
                "--format applies to .ktx2 and .dds outputs; EXR outputs are always RGBA f32",
            );
        }
        if d.out_layout && output_container != Container::Exr && !d.png {
            return bad("--out-layout applies to .exr outputs and --png previews");
        }
        if let Some(earlier) = jobs.iter().find(|j| j.output == output) {
            return Err(Error::Settings(format!(
                "{} and {} would both write {}; rename one of them or bake them separately",
                earlier.input.display(),
                input.display(),
                output.display()
            )));
        }
        if d.irradiance.as_ref() == Some(&output) {
            return Err(Error::Settings(format!(
                "--irradiance and the output would both write {}: name another file",
                output.display()
            )));
        }
        let report = d.report.clone().unwrap_or_else(|| report_beside(&output));
        jobs.push(BakeJob {
            input,
            output,
            report,
        });
    }
    if d.png_exposure && !d.png {
        return bad("--png-exposure applies with --png");
    }
    check_output_paths(&jobs, d.irradiance.as_deref(), d.png, d.face_names.as_ref())?;
    Ok(jobs)
}

/// Creates the directories the outputs go to, before any baking, so that an unwritable
/// destination fails at once rather than after the bake. Returns the directories it created:
/// should the job fail, [`CreatedDirs::remove_empty`] takes the empty ones away again.
pub fn prepare_directories(jobs: &[BakeJob]) -> Result<CreatedDirs> {
    let mut created = CreatedDirs::default();
    for path in jobs.iter().flat_map(|j| [&j.output, &j.report]) {
        if let Err(e) = created.create_parent(path) {
            created.remove_empty();
            return Err(e);
        }
    }
    Ok(created)
}

/// Directories a bake created for its outputs, outermost first.
#[derive(Debug, Default)]
#[must_use = "remove_empty() takes the created directories away again after a failure"]
pub struct CreatedDirs {
    dirs: Vec<PathBuf>,
}

impl CreatedDirs {
    /// Creates `path`'s directory and those above it that are missing, remembering each.
    pub fn create_parent(&mut self, path: &Path) -> Result<()> {
        let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) else {
            return Ok(());
        };
        let missing: Vec<&Path> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .collect();
        std::fs::create_dir_all(dir).map_err(|e| Error::Output {
            path: dir.to_owned(),
            reason: e.to_string(),
        })?;
        self.dirs
            .extend(missing.into_iter().rev().map(Path::to_owned));
        Ok(())
    }

    /// The directories created, outermost first.
    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }

    /// Removes the created directories that are empty, innermost first (a failed job's); a
    /// directory holding anything stays.
    pub fn remove_empty(self) {
        for dir in self.dirs.iter().rev() {
            // remove_dir removes only an empty directory.
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// The JSON report of one bake (`<output>.report.json` unless `--report` says otherwise).
#[derive(Clone, Debug, Serialize)]
pub struct BakeReport {
    /// "cubefilter" and its version.
    pub tool: String,
    /// The executor's name: the GPU adapter, or the CPU reference.
    pub adapter: String,
    /// What was read, and what sanitizing changed.
    pub input: InputReport,
    /// The output path.
    pub output: String,
    /// Texel format name ("rgba16f", …), as in `encode`.
    pub format: &'static str,
    /// Channel values clamped on encoding, as in `encode`.
    pub clamped_on_encode: u64,
    /// The container, format, ceiling, clamp count and previews in full.
    pub encode: OutputReport,
    /// The plan that was baked (also the KTX2 key `cubefilter.plan`).
    pub plan: Plan,
    /// The roughness→level contract (also the KTX2 key `cubefilter.roughness`).
    pub roughness: RoughnessContract,
    /// Per level: its plan, tap counts, time and seam metrics.
    pub levels: Vec<LevelReport>,
    /// Wall time of the bake and the encoding of its outputs, milliseconds.
    pub total_milliseconds: f64,
    /// Where the whole run's time went, stage by stage (see [`Timings`]); its total runs from
    /// the start the caller gave (the process's, for the CLI) to the report.
    pub timings: Timings,
    /// The accuracy check inside the bake stage: the first bake, the checks and the
    /// refinement, timed.
    pub check: CheckCost,
    /// `--irradiance`: which cube was written and its error measured on this scene.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub irradiance: Option<IrradianceMeasured>,
    /// Peak host and device memory.
    pub memory: super::memory::MemoryReport,
}

/// What [`bake_one`] tells its caller as it goes.
pub enum BakeEvent<'a> {
    /// The plan is made; the bake starts on `executor`.
    Start {
        /// The plan about to be baked.
        plan: &'a Plan,
        /// The executor's name.
        executor: &'a str,
    },
    /// `fraction` of level `level`'s gather is done (see [`Progress::Work`]).
    Work {
        /// The level.
        level: u32,
        /// The share of its gather done, 0..=1.
        fraction: f64,
    },
    /// A level is done.
    Level(&'a LevelReport),
    /// A round of the accuracy check, or a level baked again from a finer source.
    Check(CheckEvent<'a>),
}

impl<'a> From<MeasuredProgress<'a>> for BakeEvent<'a> {
    fn from(p: MeasuredProgress<'a>) -> Self {
        match p {
            MeasuredProgress::Bake(Progress::Work { level, fraction }) => {
                BakeEvent::Work { level, fraction }
            }
            MeasuredProgress::Bake(Progress::Level(l)) => BakeEvent::Level(l),
            MeasuredProgress::Check(c) => BakeEvent::Check(c),
        }
    }
}

/// What [`bake_one`] wrote.
#[derive(Clone, Debug)]
pub struct BakeOutcome {
    /// The report, as written beside the output.
    pub report: BakeReport,
    /// The irradiance cube and its `.sh.json`, where asked for.
    pub irradiance: Option<(PathBuf, PathBuf)>,
}

/// A loaded input with the timings of its run so far (the stages before the bake: probe,
/// device, decode, resample, …). A `(CubeLevel, InputReport)` is one whose run starts now.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The base cube.
    pub base: CubeLevel,
    /// What was read, and what sanitizing changed.
    pub report: InputReport,
    /// The stages so far; the bake adds its own and the total.
    pub timings: Timings,
}

impl From<(CubeLevel, InputReport)> for Loaded {
    fn from((base, report): (CubeLevel, InputReport)) -> Loaded {
        Loaded {
            base,
            report,
            timings: Timings::default(),
        }
    }
}

/// Bakes and writes one loaded input. Every output (cube, previews, report, irradiance) is
/// staged first and renamed into place together, so a failure anywhere leaves none of them.
pub fn bake_one(
    job: &BakeJob,
    input: impl Into<Loaded>,
    executor: &dyn Executor,
    settings: &Settings,
    outputs: &OutputOptions,
    irradiance_options: Option<&IrradianceOptions>,
    events: &mut dyn FnMut(BakeEvent),
) -> Result<BakeOutcome> {
    let Loaded {
        base,
        report: input_report,
        mut timings,
    } = input.into();
    let load_host_peak = super::memory::peak_host_bytes();
    irradiance_options.map(|irr| irr.validate()).transpose()?;
    let irradiance_path = irradiance_options.map(|irr| irr.path.as_path());
    // Again, for embedders that did not plan the job, with the face files actually read.
    let plan = timings.time("plan", || {
        check_paths(
            std::slice::from_ref(job),
            irradiance_path,
            outputs.png,
            |job| match &input_report.face_files[..] {
                [] => vec![job.input.clone()],
                files => files.iter().map(PathBuf::from).collect(),
            },
        )?;
        Plan::first_choice(base.face_size, settings)
    })?;
    let name = executor.name();
    events(BakeEvent::Start {
        plan: &plan,
        executor: &name,
    });
    let start = Instant::now();
    // The bake with its accuracy check: the plan as finally baked replaces the first choice.
    let baking = Instant::now();
    let Measured {
        plan,
        cube,
        reports: levels,
        cost: check,
    } = bake_measured(executor, &base, settings, &mut |p| {
        events(BakeEvent::from(p))
    })?;
    // Stages "bake" (the first bake and the per-level report), "check" and "refine".
    let baked_ms = baking.elapsed().as_secs_f64() * 1e3;
    timings.record(
        "bake",
        baked_ms - check.check_milliseconds - check.refine_milliseconds,
    );
    if check.check_milliseconds > 0.0 {
        timings.record("check", check.check_milliseconds);
    }
    if check.rounds > 0 {
        timings.record("refine", check.refine_milliseconds);
    }
    let mut outputs = outputs.clone();
    let (mut staged, encoded) = timings.time("encode", || {
        outputs.key_values = plan_key_values(&plan, &job.output)?;
        outputs.level_captions = level_captions(&plan);
        stage_outputs(&job.output, &cube, &outputs)
    })?;
    let total_ms = start.elapsed().as_secs_f64() * 1e3;
    // Staged before the report, so that the report's timings include it.
    let target = settings.max_error.unwrap_or(DEFAULT_IRRADIANCE_ERROR);
    let irradiance_staged = match irradiance_options {
        Some(irr) => Some(timings.time("irradiance", || {
            staged_irradiance(executor, &base, irr, &outputs, target)
        })?),
        None => None,
    };
    let irradiance_measured = irradiance_staged.as_ref().map(|s| s.4.clone());
    timings.finish();
    let memory = super::memory::MemoryReport::measure(executor, &plan, load_host_peak);
    let report = BakeReport {
        tool: format!("cubefilter {}", env!("CARGO_PKG_VERSION")),
        adapter: name,
        input: input_report,
        output: job.output.display().to_string(),
        format: encoded.format,
        clamped_on_encode: encoded.clamped,
        encode: encoded,
        roughness: plan.roughness_contract(),
        plan,
        levels,
        total_milliseconds: total_ms,
        timings,
        check,
        irradiance: irradiance_measured,
        memory,
    };
    staged.push(stage_bytes(
        &job.report,
        &pretty_json(&report, &job.report)?,
    )?);
    commit(staged, irradiance_staged, report)
}

/// The irradiance outputs staged, with the directory made for them and what the cube is.
type IrradianceStaged = (
    Vec<io::StagedFile>,
    PathBuf,
    PathBuf,
    CreatedDirs,
    IrradianceMeasured,
);

/// [`stage_irradiance`] in the irradiance file's directory, created where missing (and taken
/// away again if staging fails).
fn staged_irradiance(
    executor: &dyn Executor,
    base: &CubeLevel,
    irr: &IrradianceOptions,
    outputs: &OutputOptions,
    target: f64,
) -> Result<IrradianceStaged> {
    let mut created = CreatedDirs::default();
    created.create_parent(&irr.path)?;
    match stage_irradiance(executor, base, irr, outputs, target) {
        Ok((files, sh_path, measured)) => Ok((files, irr.path.clone(), sh_path, created, measured)),
        Err(e) => {
            created.remove_empty();
            Err(e)
        }
    }
}

/// Renames every staged file into place together.
fn commit(
    mut staged: Vec<io::StagedFile>,
    irradiance: Option<IrradianceStaged>,
    report: BakeReport,
) -> Result<BakeOutcome> {
    let mut created_dirs = None;
    let mut irradiance_paths = None;
    if let Some((files, cube, sh, created, _)) = irradiance {
        staged.extend(files);
        created_dirs = Some(created);
        irradiance_paths = Some((cube, sh));
    }
    if let Err(e) = io::commit_all(staged) {
        if let Some(created) = created_dirs {
            created.remove_empty();
        }
        return Err(e);
    }
    Ok(BakeOutcome {
        report,
        irradiance: irradiance_paths,
    })
}

/// The irradiance cube (in `outputs`' format, no previews, no metadata) and its coefficients
/// as `<FILE>.sh.json` with what the cube is and its measured error, staged.
fn stage_irradiance(
    executor: &dyn Executor,
    base: &CubeLevel,
    irr: &IrradianceOptions,
    outputs: &OutputOptions,
    target: f64,
) -> Result<(Vec<io::StagedFile>, PathBuf, IrradianceMeasured)> {
    let made = irradiance(executor, base, irr.order, irr.size, target)?;
    let mut irr_outputs = outputs.clone();
    irr_outputs.png = false;
    irr_outputs.key_values.clear();
    let (mut files, _) = stage_outputs(&irr.path, &Cubemap::from_level(made.cube), &irr_outputs)?;
    let sh_path = sh_json_path(&irr.path);
    /// The `.sh.json` document: the coefficients, and what the cube is.
    #[derive(Serialize)]
    struct ShFile<'a> {
        #[serde(flatten)]
        coefficients: crate::geometry::sh::ShJson,
        measured: &'a IrradianceMeasured,
    }
    let file = ShFile {
        coefficients: made.coefficients.to_json(),
        measured: &made.measured,
    };
    files.push(stage_bytes(&sh_path, &pretty_json(&file, &sh_path)?)?);
    Ok((files, sh_path, made.measured))
}
