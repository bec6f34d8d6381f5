//! Flag combinations. One rule for every command: a flag that would change nothing where it is
//! given is refused (exit code 1, no panic, nothing written, a message naming the flags in the
//! command line's own words and saying what to do instead); where the flags do apply, the
//! command runs. No message shows Rust debug text.

mod common;

use std::path::{Path, PathBuf};

use common::{cubefilter, files_in, run_fails, run_ok, scratch, smooth_cube};
use cubefilter::io::{cube_to_cross, write_exr, write_ktx2, Image, OutputFormat};
use cubefilter::Cubemap;

/// Rust debug text that must never reach a user (`Debug` of settings, enums, lists, options).
const DEBUG_TEXT: [&str; 12] = [
    "Cmft {",
    "CubeMapGen {",
    "Ggx {",
    "Backends(",
    "Some(",
    "PhongBrdf",
    "CosinePower",
    "PullHermite",
    "not Disc",
    "Ktx2",
    "LatLong",
    "[\"",
];

fn assert_no_debug_text(what: &str, text: &str) {
    for debug in DEBUG_TEXT {
        assert!(
            !text.contains(debug),
            "{what}: debug text {debug:?} in: {text}"
        );
    }
}

/// An 8² KTX2 cube: an input that is taken at its own size.
fn cube_input(dir: &Path) -> PathBuf {
    let path = dir.join("cube.ktx2");
    let cube = Cubemap::from_level(smooth_cube(8));
    write_ktx2(&path, &cube, OutputFormat::Rgba16Float, &[]).unwrap();
    path
}

/// An 8² horizontal cross EXR: an image that is not a lat-long map.
fn cross_input(dir: &Path) -> PathBuf {
    let path = dir.join("cross.exr");
    write_exr(&path, &cube_to_cross(&smooth_cube(8))).unwrap();
    path
}

/// Six 4² face files `sky_a.exr` … `sky_f.exr`; returns the pattern `sky_{face}.exr`.
fn face_files(dir: &Path) -> PathBuf {
    for name in ["a", "b", "c", "d", "e", "f"] {
        let image = Image {
            width: 4,
            height: 4,
            pixels: vec![[1.0, 0.5, 0.25, 1.0]; 16],
        };
        write_exr(&dir.join(format!("sky_{name}.exr")), &image).unwrap();
    }
    dir.join("sky_{face}.exr")
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// One refused combination: what it is, its command line (`{cube}`, `{cross}`, `{dir}` and
/// `{out}` stand for an 8² KTX2 cube, an 8² cross EXR, their directory and the directory that
/// must stay empty), and fragments of the message: the combination's flags in the command
/// line's words.
type Refused = (
    &'static str,
    &'static [&'static str],
    &'static [&'static str],
);

/// `bake`'s refused combinations (each also gets `--size 8`).
const BAKE_REFUSED: &[Refused] = &[
    (
        "--moments with --source exact",
        &["--moments", "--source", "exact"],
        &["--moments", "--source exact", "--source pyramid"],
    ),
    (
        "--moments with the preset's source",
        &["--moments"],
        &["--moments", "--source pyramid", "--max-error"],
    ),
    (
        "--moments with --source chain",
        &["--moments", "--source", "chain"],
        &["--moments", "--source chain"],
    ),
    (
        "--moments with a disc kernel",
        &[
            "--preset",
            "cubemapgen",
            "--kernel",
            "disc",
            "--source",
            "pyramid",
            "--moments",
        ],
        &["--moments", "--kernel disc"],
    ),
    (
        "--moments with --no-solid-angle",
        &["--source", "pyramid", "--moments", "--no-solid-angle"],
        &["--moments", "--no-solid-angle"],
    ),
    (
        "--sh-order without --irradiance",
        &["--sh-order", "4"],
        &["--sh-order", "--irradiance FILE"],
    ),
    (
        "--irradiance-size without --irradiance",
        &["--irradiance-size", "8"],
        &["--irradiance-size", "--irradiance FILE"],
    ),
    (
        "--fixup-width with --fixup none",
        &["--fixup", "none", "--fixup-width", "3"],
        &["--fixup-width", "--fixup none"],
    ),
    (
        "--fixup-width with cmft's fixup (none)",
        &["--fixup-width", "3"],
        &["--fixup-width", "--fixup none"],
    ),
    (
        "--fixup-width with --fixup warp",
        &["--fixup", "warp", "--fixup-width", "3"],
        &["--fixup-width", "--fixup warp"],
    ),
    (
        "--exclude-base with --preset ggx",
        &["--preset", "ggx", "--exclude-base"],
        &["--exclude-base", "--preset ggx"],
    ),
    (
        "--min-kernel-texels with the preset's source",
        &["--min-kernel-texels", "2"],
        &["--min-kernel-texels", "--source pyramid"],
    ),
    (
        "--min-kernel-texels with --source exact",
        &["--source", "exact", "--min-kernel-texels", "2"],
        &["--min-kernel-texels", "--source exact"],
    ),
    (
        "--min-kernel-texels with --max-error",
        &["--max-error", "0.01", "--min-kernel-texels", "2"],
        &["--min-kernel-texels", "--max-error"],
    ),
    (
        "--source with --max-error",
        &["--source", "pyramid", "--max-error", "0.01"],
        &["--source pyramid", "--max-error"],
    ),
    (
        "--face-names without a {face} input",
        &["--face-names", "a,b,c,d,e,f"],
        &["--face-names", "{face}"],
    ),
    (
        "--latlong-convention with a cube input",
        &["{cube}", "--latlong-convention", "u0-pos-x"],
        &[
            "--latlong-convention u0-pos-x",
            "lat-long",
            "--out-layout latlong",
        ],
    ),
    (
        "--latlong-convention with a cross input",
        &["{cross}", "--latlong-convention", "u0-neg-z"],
        &["--latlong-convention u0-neg-z", "lat-long"],
    ),
    (
        "--latlong-convention with a batch of cubes",
        &[
            "{cube}",
            "{cross}",
            "--out-dir",
            "{out}",
            "--latlong-convention",
            "u0-pos-z",
        ],
        &["--latlong-convention u0-pos-z"],
    ),
    (
        "--max-ms-per-submit with --backend cpu",
        &["--backend", "cpu", "--max-ms-per-submit", "100"],
        &["--max-ms-per-submit 100", "--backend cpu"],
    ),
    (
        "--mip-angle with --preset cmft",
        &["--mip-angle", "2"],
        &["--mip-angle", "--preset cubemapgen"],
    ),
    (
        "--kernel disc with --preset cmft",
        &["--kernel", "disc"],
        &["--preset cmft", "--kernel cosine-power", "--kernel disc"],
    ),
    (
        "--png-exposure without --png",
        &["--png-exposure", "1"],
        &["--png-exposure", "--png"],
    ),
    (
        "--no-check with --max-error",
        &["--no-check", "--max-error", "0.01"],
        &["--no-check", "--max-error"],
    ),
    (
        "--no-check without a pyramid source",
        &["--no-check"],
        &["--no-check", "--source pyramid"],
    ),
];

/// `bench`'s, `tradeoff`'s and `preview`'s refused combinations.
const OTHERS_REFUSED: &[Refused] = &[
    (
        "--schedule with --backend cpu",
        &[
            "bench",
            "--size",
            "8",
            "--backend",
            "cpu",
            "--schedule",
            "wide",
        ],
        &["--schedule wide", "--backend cpu"],
    ),
    (
        "bench --whole with --schedule",
        &["bench", "--size", "8", "--whole", "--schedule", "wide"],
        &["--whole", "--schedule wide"],
    ),
    (
        "bench --whole 0",
        &["bench", "--size", "8", "--whole", "0"],
        &["--whole 0"],
    ),
    (
        "bench --moments with the preset's source",
        &["bench", "--size", "8", "--moments"],
        &["--moments", "--source pyramid"],
    ),
    (
        "tradeoff --only with an unknown name",
        &["tradeoff", "--size", "8", "--only", "exact,bogus"],
        &[
            "--only",
            "\"bogus\"",
            "\"exact\"",
            "\"chain\"",
            "\"pyramid K=0.7\"",
        ],
    ),
    (
        "tradeoff --only without exact",
        &["tradeoff", "--size", "8", "--only", "chain"],
        &["--only", "\"exact\""],
    ),
    (
        "tradeoff --source",
        &["tradeoff", "--size", "8", "--source", "pyramid"],
        &["--source", "--only"],
    ),
    (
        "tradeoff --max-error",
        &["tradeoff", "--size", "8", "--max-error", "0.01"],
        &["--max-error", "--only"],
    ),
    (
        "tradeoff --moments with a disc kernel",
        &[
            "tradeoff",
            "--size",
            "8",
            "--preset",
            "cubemapgen",
            "--kernel",
            "disc",
            "--moments",
        ],
        &["--moments", "--kernel disc"],
    ),
    (
        "tradeoff --calibrate with --only",
        &["tradeoff", "--calibrate", "{dir}", "--only", "exact"],
        &["--calibrate", "--only"],
    ),
    (
        "tradeoff --calibrate with --json",
        &["tradeoff", "--calibrate", "{dir}", "--json", "x.json"],
        &["--calibrate", "--json"],
    ),
    (
        "tradeoff --calibrate with an input",
        &["tradeoff", "--calibrate", "{dir}", "{cube}"],
        &["--calibrate", "INPUT"],
    ),
    (
        "preview --sphere-count without --spheres",
        &["preview", "--size", "8", "--sphere-count", "4"],
        &["--sphere-count", "--spheres"],
    ),
    (
        "preview --spheres with --fov",
        &["preview", "--size", "8", "--spheres", "--fov", "60"],
        &["--fov", "--spheres"],
    ),
    (
        "preview --spheres with --look",
        &["preview", "--size", "8", "--spheres", "--look", "1,0,0"],
        &["--look", "--spheres"],
    ),
    (
        "preview --spheres with --level-sizes",
        &["preview", "--size", "8", "--spheres", "--level-sizes", "4"],
        &["--level-sizes", "--spheres"],
    ),
    (
        "the seam preview with --fixup none",
        &["preview", "--size", "8", "--fixup", "none"],
        &["--fixup none", "leave --fixup out"],
    ),
    (
        "preview --spheres, --fixup-width, no fixup",
        &["preview", "--size", "8", "--spheres", "--fixup-width", "2"],
        &["--fixup-width", "--fixup none"],
    ),
];

/// Runs one refused combination in `dir` and checks how it fails; `out` must stay empty.
fn assert_refused(dir: &Path, inputs: &Path, (what, args, fragments): &Refused, bake: bool) {
    let cube = s(&inputs.join("cube.ktx2"));
    let cross = s(&inputs.join("cross.exr"));
    let args: Vec<String> = args
        .iter()
        .map(|a| match *a {
            "{cube}" => cube.clone(),
            "{cross}" => cross.clone(),
            "{dir}" => s(inputs),
            "{out}" => s(&dir.join("out")),
            a => a.to_string(),
        })
        .collect();
    let out = dir.join("out");
    let mut command = cubefilter();
    command.current_dir(dir);
    if bake {
        command.args(["bake", "--size", "8"]);
    }
    command.args(&args);
    if !args.iter().any(|a| a == "--backend") {
        command.args(["--backend", "cpu"]);
    }
    // Every output where a command has one, to see that none is written.
    let command_name = if bake { "bake" } else { args[0].as_str() };
    match command_name {
        "bake" if !args.iter().any(|a| a == "--out-dir") => {
            command.arg("-o").arg(out.join("sky.ktx2"));
        }
        "preview" => {
            command.arg("-o").arg(out.join("preview.png"));
        }
        "tradeoff" if !args.iter().any(|a| a == "--calibrate") => {
            command.arg("-o").arg(out.join("plot.png"));
            command.arg("--json").arg(out.join("rows.json"));
        }
        _ => {}
    }
    let failure = run_fails(what, &mut command);
    assert_eq!(failure.code, Some(1), "{what}: {}", failure.stderr);
    for fragment in fragments.iter() {
        assert!(
            failure.stderr.contains(fragment),
            "{what}: {fragment:?} missing from: {}",
            failure.stderr
        );
    }
    assert_no_debug_text(what, &failure.stderr);
    assert!(failure.stdout.is_empty(), "{what}: {}", failure.stdout);
    assert!(
        files_in(&out).is_empty(),
        "{what} wrote {:?}",
        files_in(&out)
    );
    assert!(!dir.join("x.json").exists(), "{what} wrote x.json");
}

#[test]
fn every_flag_that_would_change_nothing_is_refused() {
    let dir = scratch("refused");
    let inputs = dir.join("inputs");
    std::fs::create_dir_all(&inputs).unwrap();
    cube_input(&inputs);
    cross_input(&inputs);
    for refused in BAKE_REFUSED {
        assert_refused(&dir, &inputs, refused, true);
    }
    for refused in OTHERS_REFUSED {
        assert_refused(&dir, &inputs, refused, false);
    }
    assert_eq!(files_in(&inputs), ["cross.exr", "cube.ktx2"]);
}

#[test]
fn irradiance_in_an_unknown_container_fails_before_any_baking() {
    let dir = scratch("irradiance-container");
    let failure = run_fails(
        "--irradiance x.png",
        cubefilter()
            .args(["bake", "--size", "8", "--backend", "cpu", "-o"])
            .arg(dir.join("sky.ktx2"))
            .arg("--irradiance")
            .arg(dir.join("x.png")),
    );
    assert_eq!(failure.code, Some(1));
    assert!(
        failure.stderr.contains("--irradiance") && failure.stderr.contains(".ktx2"),
        "{}",
        failure.stderr
    );
    // Refused before the bake started: no progress, no table, no file.
    assert!(!failure.stderr.contains("baking"), "{}", failure.stderr);
    assert!(failure.stdout.is_empty(), "{}", failure.stdout);
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));

    let same = run_fails(
        "--irradiance naming the output",
        cubefilter()
            .args(["bake", "--size", "8", "--backend", "cpu", "-o"])
            .arg(dir.join("sky.ktx2"))
            .arg("--irradiance")
            .arg(dir.join("sky.ktx2")),
    );
    assert!(same.stderr.contains("--irradiance"), "{}", same.stderr);
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
}

#[test]
fn flags_where_they_apply_still_run() {
    let dir = scratch("applies");
    let cube = cube_input(&dir);
    let pattern = face_files(&dir);
    let exr_out = s(&dir.join("out.exr"));
    let irr = s(&dir.join("irr.exr"));
    let cases: Vec<Vec<String>> = [
        vec!["--fixup-width", "3", "--fixup", "pull-linear"],
        vec!["--preset", "cubemapgen", "--fixup-width", "2"],
        vec!["--source", "pyramid", "--moments"],
        vec!["--source", "pyramid", "--no-check"],
        vec!["--max-error", "0.01", "--moments"],
        vec!["--source", "pyramid", "--min-kernel-texels", "2"],
        vec!["--exclude-base"],
        vec!["--preset", "cubemapgen", "--exclude-base"],
        vec!["--latlong-convention", "u0-pos-x"],
        vec![
            "--irradiance",
            &irr,
            "--sh-order",
            "4",
            "--irradiance-size",
            "4",
        ],
        vec!["--max-ms-per-submit", "100"],
    ]
    .iter()
    .map(|a| {
        let mut all = vec!["--size", "8"];
        all.extend_from_slice(a);
        all.iter().map(|x| x.to_string()).collect()
    })
    .chain([
        vec![s(&cube), "--latlong-convention".into(), "u0-pos-x".into()]
            .into_iter()
            .chain(["--out-layout", "latlong", "-o", &exr_out].map(String::from))
            .collect(),
        vec![
            s(&pattern),
            "--face-names".into(),
            "a,b,c,d,e,f".into(),
            "-o".into(),
            s(&dir.join("faces.ktx2")),
        ],
    ])
    .collect();
    for args in cases {
        let run = run_ok(cubefilter().args(["bake", "--dry-run"]).args(&args));
        let stdout = String::from_utf8_lossy(&run.stdout);
        assert!(stdout.contains("level"), "{args:?}: {stdout}");
        assert_no_debug_text(&format!("{args:?}"), &stdout);
    }
    // A dry run writes nothing.
    assert!(!dir.join("out.exr").exists() && !dir.join("irr.exr").exists());
}

#[test]
fn the_seam_preview_takes_a_fixup_width_for_its_default_fixup() {
    let dir = scratch("preview-width");
    let out = dir.join("preview.png");
    run_ok(
        cubefilter()
            .args([
                "preview",
                "--size",
                "16",
                "--backend",
                "cpu",
                "--panel",
                "16",
            ])
            .args(["--fixup-width", "2", "-o"])
            .arg(&out),
    );
    assert!(out.exists());
}

#[test]
fn measurements_take_a_cube_input_at_its_own_size() {
    let dir = scratch("cube-input");
    let cube = cube_input(&dir);
    let run = run_ok(
        cubefilter()
            .arg("bench")
            .arg(&cube)
            .args(["--backend", "cpu"]),
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("8² cube"), "{stdout}");
    assert!(
        stdout.contains("--preset cmft --gloss-scale 10 --gloss-bias 1 --lighting phong-brdf"),
        "{stdout}"
    );
    assert_no_debug_text("bench", &stdout);
    assert_no_debug_text("bench", &String::from_utf8_lossy(&run.stderr));

    let plot = dir.join("plot.png");
    let run = run_ok(
        cubefilter()
            .arg("tradeoff")
            .arg(&cube)
            .args(["--backend", "cpu", "--only", "exact,chain", "-o"])
            .arg(&plot),
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("8² cube"), "{stdout}");
    assert_no_debug_text("tradeoff", &stdout);
    assert!(plot.exists());

    // A --size the user gives is still checked against the cube's own.
    let sized = run_fails(
        "bench --size on a cube input",
        cubefilter()
            .arg("bench")
            .arg(&cube)
            .args(["--size", "16", "--backend", "cpu"]),
    );
    assert!(sized.stderr.contains("--size 16"), "{}", sized.stderr);
}

#[cfg(target_os = "linux")]
#[test]
fn no_adapter_messages_name_the_backend_as_the_user_did() {
    // No Metal on Linux: the search finds nothing.
    let failure = run_fails(
        "no adapter on WGPU_BACKEND=metal",
        cubefilter().env("WGPU_BACKEND", "metal").args([
            "bench",
            "--size",
            "8",
            "--backend",
            "gpu",
        ]),
    );
    assert!(
        failure.stderr.contains("WGPU_BACKEND=metal"),
        "{}",
        failure.stderr
    );
    assert_no_debug_text("no adapter", &failure.stderr);
    // A GPU-only flag makes --backend auto ask for the GPU, and says why it cannot run.
    let failure = run_fails(
        "--schedule without an adapter",
        cubefilter().env("WGPU_BACKEND", "metal").args([
            "bench",
            "--size",
            "8",
            "--schedule",
            "wide",
        ]),
    );
    assert!(
        failure.stderr.contains("--schedule wide") && failure.stderr.contains("WGPU_BACKEND=metal"),
        "{}",
        failure.stderr
    );
    assert_no_debug_text("--schedule without an adapter", &failure.stderr);
}
