//! The command line end to end: the README's main command, the report, dry runs and errors.

mod common;

use common::{cubefilter, dry_run_rows, run_fails, run_ok, scratch};

#[test]
fn bake_writes_ktx2_and_report() {
    let dir = scratch("bake");
    let out = dir.join("sky.ktx2");
    // CI has lavapipe; elsewhere `auto` falls back to the CPU reference with a warning.
    run_ok(cubefilter().args(["bake", "--size", "16", "-o"]).arg(&out));
    let bytes = std::fs::read(&out).unwrap();
    let reader = ktx2::Reader::new(&bytes[..]).expect("a valid KTX2 file");
    assert_eq!(reader.header().face_count, 6);
    assert_eq!(reader.header().level_count, 5);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("sky.ktx2.report.json")).unwrap()).unwrap();
    let levels = report["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 5);
    for l in levels {
        assert!(l["texels_inside"].as_u64().unwrap() > 0);
        assert!(l["texels_visited"].as_u64().unwrap() >= l["texels_inside"].as_u64().unwrap());
        assert!(l["half_angle_rad"].as_f64().unwrap() > 0.0);
    }
    assert!(
        report["input"]["sanitize"]["negative"].as_u64().unwrap() > 0,
        "the bundled map has negative texels"
    );
    assert!(!report["adapter"].as_str().unwrap().is_empty());
}

#[test]
fn bake_writes_exr_levels() {
    let dir = scratch("exr");
    let out = dir.join("sky.exr");
    run_ok(
        cubefilter()
            .args([
                "bake",
                "--size",
                "8",
                "--preset",
                "cubemapgen",
                "--kernel",
                "cone",
                "--base-angle",
                "8",
                "-o",
            ])
            .arg(&out),
    );
    let levels = cubefilter::io::read_exr_levels(&out).unwrap();
    assert_eq!(levels.len(), 4);
    assert_eq!((levels[0].width, levels[0].height), (32, 24));
}

#[test]
fn dry_run_prints_the_plan_and_writes_nothing() {
    let dir = scratch("dry");
    let out = dir.join("sky.ktx2");
    let run = run_ok(
        cubefilter()
            .args(["bake", "--size", "64", "--dry-run", "-o"])
            .arg(&out),
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("cosine-power") || stdout.contains("cosinepower"),
        "{stdout}"
    );
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
            .count(),
        7,
        "{stdout}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = scratch("bad");
    let out = dir.join("sky.ktx2");
    let garbage = dir.join("garbage.exr");
    std::fs::write(&garbage, b"not an exr").unwrap();
    for (args, needle) in [
        (
            vec![
                "bake".to_string(),
                dir.join("missing.exr").display().to_string(),
            ],
            "cannot read",
        ),
        (
            vec!["bake".to_string(), garbage.display().to_string()],
            "cannot read",
        ),
        (
            vec![
                "bake".to_string(),
                "--size".into(),
                "8".into(),
                "--fixup-width".into(),
                "40".into(),
            ],
            "fixup-width",
        ),
        (
            vec![
                "bake".to_string(),
                "--size".into(),
                "8".into(),
                "--mip-scale".into(),
                "2".into(),
            ],
            "cubemapgen",
        ),
    ] {
        let what = format!("{args:?}");
        let stderr = run_fails(&what, cubefilter().args(&args).arg("-o").arg(&out)).stderr;
        assert!(stderr.contains(needle), "{what}: {stderr}");
        assert!(!out.exists(), "{what} left an output behind");
    }
    let png = run_fails(
        "a .png output",
        cubefilter()
            .args(["bake", "--size", "8", "-o"])
            .arg(dir.join("sky.png")),
    );
    assert!(png.stderr.contains(".ktx2 or .exr"), "{}", png.stderr);
}

#[test]
fn bake_writes_irradiance_cube_and_coefficients() {
    let dir = scratch("irradiance");
    let out = dir.join("sky.ktx2");
    let irr = dir.join("irr/irradiance.exr");
    run_ok(
        cubefilter()
            .args([
                "bake",
                "--size",
                "16",
                "--sh-order",
                "4",
                "--irradiance-size",
                "8",
                "-o",
            ])
            .arg(&out)
            .arg("--irradiance")
            .arg(&irr),
    );
    let levels = cubefilter::io::read_exr_levels(&irr).unwrap();
    assert_eq!(
        (levels[0].width, levels[0].height),
        (32, 24),
        "one 8² cross"
    );
    let sh: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("irr/irradiance.sh.json")).unwrap())
            .unwrap();
    assert_eq!(sh["order"], 4);
    assert_eq!(sh["coefficient_count"], 25);
    // Irradiance of a non-negative map is positive; the cube stores E/π.
    assert!(levels[0]
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .all(|p| p[0] > 0.0 && p[1] > 0.0 && p[2] > 0.0));
    let bad = run_fails(
        "--irradiance with --sh-order 3",
        cubefilter()
            .args(["bake", "--size", "8", "--sh-order", "3", "--irradiance"])
            .arg(dir.join("x.exr"))
            .arg("-o")
            .arg(dir.join("y.ktx2")),
    );
    assert!(bad.stderr.contains("--sh-order"), "{}", bad.stderr);
}

#[test]
fn dry_run_prints_the_cmft_and_cubemapgen_schedules_exactly() {
    // cmft: the powers and cut-off angles of tests/data/golden/cases.json.
    let rows = dry_run_rows(&["--size", "16", "--levels", "5"]);
    let powers = [2049.0, 363.03867196751236, 65.0, 12.313708498984761, 3.0];
    let thetas = [
        0.10590832189278619f64,
        0.2505149062735771,
        0.5777791958054366,
        1.167341233909065,
        1.5492503128796957,
    ];
    assert_eq!(rows.len(), 5);
    for (row, (n, t)) in rows.iter().zip(powers.iter().zip(thetas)) {
        assert_eq!(row[2], "cosine-power");
        assert!(
            (row[3].parse::<f64>().unwrap() - t.to_degrees()).abs() < 5e-5,
            "{row:?}"
        );
        assert!((row[5].parse::<f64>().unwrap() - n).abs() < 5e-4, "{row:?}");
        assert_eq!(row[6], "base");
    }
    // CubeMapGen: apex 8°, then 10° × 2^(m−1), halved, each level from the previous one.
    let rows = dry_run_rows(&[
        "--size",
        "16",
        "--levels",
        "5",
        "--preset",
        "cubemapgen",
        "--kernel",
        "cone",
        "--base-angle",
        "8",
        "--mip-angle",
        "10",
    ]);
    let half = [4.0, 5.0, 10.0, 20.0, 40.0];
    for (m, (row, h)) in rows.iter().zip(half).enumerate() {
        assert_eq!(row[2], "cone");
        assert_eq!(row[3], format!("{h:.4}"));
        assert_eq!(
            row[6],
            if m == 0 {
                "base".to_string()
            } else {
                format!("L{}", m - 1)
            }
        );
    }
}

/// The README's exit codes: 2 for a usage error caught by the argument parser, 1 for a job
/// that fails (here an input that does not exist), 0 for success.
#[test]
fn exit_codes_are_2_for_usage_and_1_for_failure() {
    let dir = scratch("exit-codes");
    let usage = run_fails(
        "unknown flag",
        cubefilter().args(["bake", "--no-such-flag"]),
    );
    assert_eq!(usage.code, Some(2), "{}", usage.stderr);
    let missing = dir.join("missing.exr");
    let failed = run_fails(
        "missing input",
        cubefilter()
            .arg("bake")
            .arg(&missing)
            .arg("-o")
            .arg(dir.join("sky.ktx2")),
    );
    assert_eq!(failed.code, Some(1), "{}", failed.stderr);
}

/// `--gloss-scale` and `--gloss-bias` are bounded to ±64, so 2^(scale·gloss + bias) stays
/// finite and non-zero; ±1e30 is refused with the range.
#[test]
fn gloss_scale_and_bias_are_bounded() {
    for flag in [
        "--gloss-scale=1e30",
        "--gloss-bias=-1e30",
        "--gloss-scale=64.5",
    ] {
        let failure = run_fails(
            flag,
            cubefilter().args([
                "bake",
                "--dry-run",
                "--size",
                "16",
                "--preset",
                "cmft",
                flag,
            ]),
        );
        assert_eq!(failure.code, Some(1), "{flag}: {}", failure.stderr);
        let name = flag.split('=').next().unwrap();
        assert!(
            failure.stderr.contains(name) && failure.stderr.contains("outside -64..=64"),
            "{flag}: {}",
            failure.stderr
        );
    }
    let rows = dry_run_rows(&[
        "--size",
        "16",
        "--preset",
        "cmft",
        "--gloss-scale=64",
        "--gloss-bias=-64",
    ]);
    assert!(!rows.is_empty());
}

#[test]
fn dry_run_names_the_sources_gathered_by_moments() {
    // GGX's measured bake starts its gathered levels on pyramid moments; the plan says so per
    // level, and a box pyramid's levels say nothing more than their pyramid level.
    let ggx = dry_run_rows(&["--preset", "ggx", "--max-error", "0.01", "--size", "64"]);
    assert!(ggx.len() > 2, "{ggx:?}");
    for row in &ggx[1..] {
        assert!(row[6].starts_with('P') && row[8] == "moments", "{row:?}");
    }
    let boxes = dry_run_rows(&["--source", "pyramid", "--size", "64"]);
    assert!(boxes.iter().any(|r| r[6].starts_with('P')), "{boxes:?}");
    assert!(
        boxes.iter().all(|r| !r.contains(&"moments".to_string())),
        "{boxes:?}"
    );
}
