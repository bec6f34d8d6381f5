//! Shared test support: the GPU (skipped loudly, never in CI), the test data in `tests/data`,
//! synthetic cubes, NaN-aware comparisons that name the worst texel and leave images behind,
//! running the `cubefilter` binary, and scratch directories.
// Each test binary compiles its own copy and uses only some of the helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use cubefilter::geometry::cube::FACE_NAMES;
use cubefilter::gpu::Gpu;
use cubefilter::io::SanitizeOptions;
use cubefilter::job::InputReport;
use cubefilter::{CubeLevel, Cubemap};
use glam::DVec3;

/// Set to skip the GPU tests where no adapter exists; without it "no adapter" is a failure, so
/// a run without a GPU driver never looks green (the README's setup installs lavapipe).
pub const ALLOW_NO_GPU_VAR: &str = "CUBEFILTER_ALLOW_NO_GPU";

/// Set (CI sets it) to make "no adapter" a failure even where `ALLOW_NO_GPU_VAR` is set.
pub const REQUIRE_GPU_VAR: &str = "CUBEFILTER_REQUIRE_GPU";

/// The shared device. Where none exists this fails the test, unless `CUBEFILTER_ALLOW_NO_GPU=1`
/// (and not `CUBEFILTER_REQUIRE_GPU=1`) asks to skip it, which it then says.
pub fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Result<Gpu, String>> = OnceLock::new();
    let set = |var: &str| std::env::var_os(var).is_some_and(|v| !v.is_empty() && v != "0");
    match GPU.get_or_init(|| Gpu::new().map_err(|e| e.to_string())) {
        Ok(g) => Some(g),
        Err(e) if set(ALLOW_NO_GPU_VAR) && !set(REQUIRE_GPU_VAR) => {
            eprintln!("SKIPPING GPU TEST ({ALLOW_NO_GPU_VAR} is set): {e}");
            None
        }
        Err(e) => panic!(
            "no GPU adapter: {e}. Install a Vulkan driver (apt-get install mesa-vulkan-drivers \
             gives lavapipe, a software one), or set {ALLOW_NO_GPU_VAR}=1 to skip the GPU tests"
        ),
    }
}

/// The test data in the repository, `tests/data` (see its README): the HDRIs in `hdri/`, the
/// independent golden results in `golden/`. Always present, so no test skips for want of it.
pub fn test_data() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    assert!(dir.is_dir(), "{} is missing", dir.display());
    dir
}

/// An HDRI of `tests/data/hdri`, by file name.
pub fn hdri(name: &str) -> PathBuf {
    test_data().join("hdri").join(name)
}

/// The command line's bundled default input, `assets/default.exr`.
pub fn default_input() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/default.exr")
}

/// `path` through the library's input path with default sanitizing, resampled to
/// `face_size`² where given; panics naming the path.
pub fn load_cube(path: &Path, face_size: Option<u32>) -> (CubeLevel, InputReport) {
    cubefilter::job::load_input(path, face_size, &SanitizeOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Deterministic hash noise in [0, 1).
pub fn hash01(mut x: u64) -> f64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51afd7ed558ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ceb9fe1a85ec53);
    x ^= x >> 33;
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// An HDR test cube: log-uniform values over [1e-3, 1e3], independent per channel.
pub fn noise_cube(n: u32, seed: u64) -> CubeLevel {
    CubeLevel::from_fn(n, |f, x, y| {
        let k = ((seed * 7 + f as u64) * 4099 + y as u64) * 4099 + x as u64;
        let c = |ch: u64| (10f64.powf(-3.0 + 6.0 * hash01(k * 3 + ch))) as f32;
        [c(0), c(1), c(2), 1.0]
    })
}

/// A smooth cube, every channel positive and varying over the whole sphere.
pub fn smooth_cube(n: u32) -> CubeLevel {
    CubeLevel::from_fn(n, |f, x, y| {
        let d = cubefilter::geometry::cube::texel_direction(f, x, y, n);
        [
            (1.0 + d[0]) as f32,
            (1.5 + d[1]) as f32,
            (2.0 + d[2] * d[0]) as f32,
            1.0,
        ]
    })
}

/// A bundled map at `n`² with a 1° sun of 3e4 composited on (1e4–1e5 × the map's mean) toward
/// `dir`: a scene with an outdoor sun, which the bundled set lacks.
pub fn sun_map(name: &str, n: u32, dir: DVec3) -> CubeLevel {
    let (mut cube, _) = load_cube(&hdri(name), Some(n));
    cubefilter::measure::scenes::add_sun(&mut cube, dir, 1.0, [3e4, 2.9e4, 2.6e4]);
    cube
}

/// A smooth cube plus one bright texel: what filters see in real maps.
pub fn smooth_cube_with_sun(n: u32) -> CubeLevel {
    let mut level = smooth_cube(n);
    level.set(4, n / 3, n / 4, [500.0, 400.0, 300.0, 1.0]);
    level
}

/// Panics, naming `what`, the level and the texel, unless every RGB value of `cube` is finite
/// and non-negative.
pub fn assert_all_finite_non_negative(what: &str, cube: &Cubemap) {
    for (k, level) in cube.levels.iter().enumerate() {
        for (i, t) in level.texels.iter().enumerate() {
            assert!(
                t[..3].iter().all(|v| v.is_finite() && *v >= 0.0),
                "{what} level {k} texel {i}: {t:?}"
            );
        }
    }
}

// Orientation probes: cubes whose texels say where they are.

/// 1 + the unit direction `d`: positive, so that sanitizing (negatives → 0) leaves it be.
pub fn encode_direction(d: impl Into<DVec3>) -> [f32; 4] {
    let d = d.into();
    [
        (1.0 + d[0]) as f32,
        (1.0 + d[1]) as f32,
        (1.0 + d[2]) as f32,
        1.0,
    ]
}

/// The direction `encode_direction` stored in a texel.
pub fn decode_direction(t: [f32; 4]) -> DVec3 {
    DVec3::new(t[0] as f64 - 1.0, t[1] as f64 - 1.0, t[2] as f64 - 1.0)
}

/// Face id, x and y of every texel: a misplaced, flipped or rotated tile shows at once.
pub fn face_id_cube(n: u32) -> CubeLevel {
    CubeLevel::from_fn(n, |face, x, y| [face as f32, x as f32, y as f32, 1.0])
}

/// The angle between two directions (not necessarily unit), in radians, from the chord.
pub fn angle_between(a: impl Into<DVec3>, b: impl Into<DVec3>) -> f64 {
    use cubefilter::geometry::cube::{chord2, unit};
    2.0 * (chord2(unit(a), unit(b)).sqrt() / 2.0).asin()
}

/// Where comparisons leave their images.
pub fn artifacts_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/test-artifacts");
    std::fs::create_dir_all(&dir).expect("create target/test-artifacts");
    dir
}

/// Result of comparing two levels texel by texel (RGB).
#[derive(Debug)]
pub struct Comparison {
    /// Texels over tolerance.
    pub failures: usize,
    pub texels: usize,
    /// Solid-angle-free relative L1: Σ|a − b| / Σ|b|.
    pub rel_l1: f64,
    /// The texel furthest over (or least under) tolerance.
    pub worst: Option<Worst>,
}

/// One texel of a `Comparison`, with both values and its error over the tolerance.
#[derive(Debug)]
pub struct Worst {
    pub face: usize,
    pub x: u32,
    pub y: u32,
    pub actual: [f32; 4],
    pub expected: [f32; 4],
    /// error / tolerance.
    pub ratio: f64,
}

/// NaN-aware comparison per channel with tolerance `rel·|expected| + abs·mean`, where `mean`
/// is the expected level's mean |value| (so that a sun's rounding does not fail a dark texel
/// next to it, while a wrong texel anywhere still does).
pub fn compare_level(actual: &CubeLevel, expected: &CubeLevel, rel: f64, abs: f64) -> Comparison {
    assert_eq!(actual.face_size, expected.face_size, "face sizes differ");
    let n = actual.face_size;
    let mean = expected
        .texels
        .iter()
        .map(|t| (t[0].abs() + t[1].abs() + t[2].abs()) as f64)
        .sum::<f64>()
        / (3 * expected.texels.len()) as f64;
    let abs = abs * mean;
    let mut c = Comparison {
        failures: 0,
        texels: actual.texels.len(),
        rel_l1: 0.0,
        worst: None,
    };
    let (mut diff, mut total) = (0.0f64, 0.0f64);
    for (i, (a, e)) in actual.texels.iter().zip(&expected.texels).enumerate() {
        let mut ratio = 0.0f64;
        for ch in 0..3 {
            let (av, ev) = (a[ch] as f64, e[ch] as f64);
            let r = if av.is_nan() || ev.is_nan() {
                if av.is_nan() && ev.is_nan() {
                    0.0
                } else {
                    f64::INFINITY
                }
            } else {
                diff += (av - ev).abs();
                total += ev.abs();
                (av - ev).abs() / (abs + rel * ev.abs())
            };
            ratio = ratio.max(r);
        }
        if ratio > 1.0 {
            c.failures += 1;
        }
        if c.worst.as_ref().is_none_or(|w| ratio > w.ratio) {
            let rem = (i % (n * n) as usize) as u32;
            c.worst = Some(Worst {
                face: i / (n * n) as usize,
                x: rem % n,
                y: rem / n,
                actual: *a,
                expected: *e,
                ratio,
            });
        }
    }
    c.rel_l1 = if total > 0.0 { diff / total } else { diff };
    c
}

impl Comparison {
    pub fn describe(&self, what: &str) -> String {
        match self.worst {
            Some(Worst {
                face: f,
                x,
                y,
                actual: a,
                expected: e,
                ratio: r,
            }) => format!(
                "{what}: {} of {} texels over tolerance, relative L1 {:.3e}; worst face {} ({}) x {x} y {y}: got {:?}, want {:?} ({r:.2}× tolerance)",
                self.failures, self.texels, self.rel_l1, f, FACE_NAMES[f], a, e
            ),
            None => format!("{what}: empty"),
        }
    }
}

/// Compares every level; on failure writes both cubes as EXR crosses under target/ and panics
/// with the worst texel. `allowed_failures` is a fraction of texels (rim texels of a disc).
pub fn assert_cubes_close(
    name: &str,
    actual: &Cubemap,
    expected: &Cubemap,
    rel: f64,
    abs: f64,
    allowed_failures: f64,
    max_rel_l1: f64,
) {
    assert_eq!(
        actual.levels.len(),
        expected.levels.len(),
        "{name}: level counts differ"
    );
    for (k, (a, e)) in actual.levels.iter().zip(&expected.levels).enumerate() {
        let c = compare_level(a, e, rel, abs);
        let ok =
            (c.failures as f64) <= allowed_failures * c.texels as f64 && c.rel_l1 <= max_rel_l1;
        if !ok {
            let dir = artifacts_dir();
            let _ =
                cubefilter::io::write_exr_levels(&dir.join(format!("{name}-actual.exr")), actual);
            let _ = cubefilter::io::write_exr_levels(
                &dir.join(format!("{name}-expected.exr")),
                expected,
            );
            panic!(
                "{} (images in {})",
                c.describe(&format!("{name} level {k}")),
                dir.display()
            );
        }
    }
}

/// The `cubefilter` binary of this build.
pub fn cubefilter() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cubefilter"))
}

/// Runs `command`, asserting it succeeds (the command and its stderr in the message), and
/// returns its output.
pub fn run_ok(command: &mut Command) -> Output {
    let run = command.output().expect("run the command");
    assert!(
        run.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

/// What a failed run left: its exit code and its output as text.
pub struct Failure {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `command`, asserting it fails without a panic (`what`, the command and its stderr in
/// the message), and returns what it printed.
pub fn run_fails(what: &str, command: &mut Command) -> Failure {
    let run = command.output().expect("run the command");
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(
        !run.status.success(),
        "{what}: {command:?} should fail: {stderr}"
    );
    assert!(
        !stderr.contains("panicked"),
        "{what}: {command:?}: {stderr}"
    );
    Failure {
        code: run.status.code(),
        stdout: String::from_utf8_lossy(&run.stdout).into_owned(),
        stderr,
    }
}

/// The rows of a `--dry-run` plan table, split on whitespace.
pub fn dry_run_rows(args: &[&str]) -> Vec<Vec<String>> {
    let run = run_ok(cubefilter().args(["bake", "--dry-run"]).args(args));
    String::from_utf8_lossy(&run.stdout)
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("level"))
        .skip(1)
        .take_while(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

/// An empty scratch directory `<Cargo's tmp dir for tests>/<test file>/<name>`: each test
/// file (its crate name) has its own folder, each caller a fresh `name` below it.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(env!("CARGO_CRATE_NAME"))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create a scratch directory");
    dir
}

/// The names in `dir`, sorted; none where it does not exist.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// `plan` with every level of 8² or more patched (`LevelPlan::tiles`): a scattered third of
/// its tiles, always the first and the last (the last of an odd face cut at its edge).
pub fn patched_plan(plan: &cubefilter::plan::Plan) -> cubefilter::plan::Plan {
    let mut patched = plan.clone();
    for lp in patched.levels.iter_mut().filter(|l| l.face_size >= 8) {
        let size = cubefilter::job::patch::patch_tile_size(lp.face_size);
        let per_side = lp.face_size.div_ceil(size);
        let count = 6 * per_side * per_side;
        let list = (0..count)
            .filter(|&t| t == 0 || t + 1 == count || hash01(t as u64 + 17 * lp.level as u64) < 0.33)
            .collect();
        lp.tiles = Some(cubefilter::plan::Tiles { size, list });
    }
    patched
}

/// A patched bake (of [`patched_plan`]) against the whole one: every texel of a patched level's
/// tiles the same bits, every other texel zero, and the unpatched levels the same.
pub fn assert_patch_matches(
    what: &str,
    patched_plan: &cubefilter::plan::Plan,
    patched: &Cubemap,
    whole: &Cubemap,
) {
    for (lp, (p, w)) in patched_plan
        .levels
        .iter()
        .zip(patched.levels.iter().zip(&whole.levels))
    {
        let n = lp.face_size;
        for (i, (a, b)) in p.texels.iter().zip(&w.texels).enumerate() {
            let (face, rem) = (i as u32 / (n * n), i as u32 % (n * n));
            let inside = lp
                .tiles
                .as_ref()
                .is_none_or(|t| t.contains(n, face, rem % n, rem / n));
            let expected = if inside { *b } else { [0.0; 4] };
            assert_eq!(
                a[..3],
                expected[..3],
                "{what} level {} texel {i} (face {face}, x {}, y {}, in a tile: {inside})",
                lp.level,
                rem % n,
                rem / n
            );
        }
    }
}

/// Each GPU gather schedule forced on every level it applies to, and `None` (each level's own
/// choice).
pub const EVERY_SCHEDULE: [Option<cubefilter::gpu::schedule::Schedule>; 5] = {
    use cubefilter::gpu::schedule::Schedule;
    [
        None,
        Some(Schedule::PerTexel),
        Some(Schedule::Quad),
        Some(Schedule::Wide),
        Some(Schedule::WideQuad),
    ]
};

/// An executor on the shared device with `options`, or `None` where the GPU tests are skipped.
pub fn gpu_executor_with(
    options: cubefilter::gpu::GpuOptions,
) -> Option<cubefilter::gpu::GpuExecutor> {
    let g = gpu()?;
    Some(cubefilter::gpu::GpuExecutor {
        gpu: Gpu::from_device(g.device.clone(), g.queue.clone(), g.adapter_info.clone()).unwrap(),
        options,
    })
}

/// [`gpu_executor_with`] the default options.
pub fn gpu_executor() -> Option<cubefilter::gpu::GpuExecutor> {
    gpu_executor_with(Default::default())
}

/// One probe per level, `levels[k]` at `lists[k]`'s texels.
pub fn probes_of<'a>(
    levels: &'a [cubefilter::plan::LevelPlan],
    lists: &'a [Vec<u32>],
) -> Vec<cubefilter::exec::Probe<'a>> {
    levels
        .iter()
        .zip(lists)
        .map(|(level, texels)| cubefilter::exec::Probe { level, texels })
        .collect()
}
