//! A job's outputs are committed together or not at all (issue 13, items 5 and 6): no output
//! names another output or an input (after resolving), none replaces a directory or device, a
//! symlinked output is written through, a failed job leaves the previous outputs as they were,
//! and temporaries and created directories do not outlive their run.

mod common;

use std::path::{Path, PathBuf};

use common::{cubefilter, hdri, run_fails, run_ok, scratch};

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A tiny, fast bake of a bundled HDRI into `args`' outputs.
fn bake(input: &Path, args: &[&str]) -> std::process::Command {
    let mut command = cubefilter();
    command
        .args(["bake", s(input), "--size", "8", "--backend", "cpu"])
        .args(args);
    command
}

/// The names in `dir`, sorted (hidden temporaries included).
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A copy of a bundled HDRI in `dir`, to be (not) overwritten.
fn input_copy(dir: &Path) -> PathBuf {
    let input = dir.join("in.exr");
    std::fs::copy(hdri("dawn.exr"), &input).unwrap();
    input
}

#[test]
fn report_equal_to_the_output_is_refused() {
    let dir = scratch("report-is-output");
    let o = dir.join("o.ktx2");
    let failure = run_fails(
        "--report equal to -o",
        &mut bake(&hdri("dawn.exr"), &["-o", s(&o), "--report", s(&o)]),
    );
    assert!(
        failure.stderr.contains("the output") && failure.stderr.contains("the report"),
        "{}",
        failure.stderr
    );
    assert!(failure.stderr.contains("same file"), "{}", failure.stderr);
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
}

#[test]
fn irradiance_equal_to_the_output_is_refused() {
    let dir = scratch("irradiance-is-output");
    let o = dir.join("o.ktx2");
    // The same file spelled another way too: resolved, not compared as written.
    let other_spelling = dir.join(".").join("o.ktx2");
    for irradiance in [&o, &other_spelling] {
        let failure = run_fails(
            "--irradiance equal to -o",
            &mut bake(
                &hdri("dawn.exr"),
                &["-o", s(&o), "--irradiance", s(irradiance)],
            ),
        );
        assert!(failure.stderr.contains("o.ktx2"), "{}", failure.stderr);
        assert!(names(&dir).is_empty(), "{:?}", names(&dir));
    }
}

#[test]
fn output_equal_to_the_input_is_refused() {
    let dir = scratch("output-is-input");
    let input = input_copy(&dir);
    let before = std::fs::read(&input).unwrap();
    let link = dir.join("link.exr");
    std::os::unix::fs::symlink("in.exr", &link).unwrap();
    for output in [&input, &link] {
        let failure = run_fails(
            "-o equal to the input",
            &mut bake(&input, &["-o", s(output)]),
        );
        assert!(
            failure.stderr.contains("overwrite the input") && failure.stderr.contains("in.exr"),
            "{}",
            failure.stderr
        );
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);
    assert_eq!(names(&dir), ["in.exr", "link.exr"]);
}

#[test]
fn output_equal_to_a_face_file_is_refused() {
    let dir = scratch("output-is-face");
    let px = dir.join("sky_px.exr");
    std::fs::write(&px, b"a face").unwrap();
    let pattern = dir.join("sky_{face}.exr");
    let failure = run_fails(
        "-o equal to a face file",
        &mut bake(&pattern, &["-o", s(&px)]),
    );
    assert!(
        failure.stderr.contains("the face file") && failure.stderr.contains("sky_px.exr"),
        "{}",
        failure.stderr
    );
    assert_eq!(std::fs::read(&px).unwrap(), b"a face");
}

#[test]
fn a_report_naming_a_directory_renames_nothing() {
    let dir = scratch("report-is-dir");
    let o = dir.join("o.ktx2");
    run_ok(&mut bake(&hdri("dawn.exr"), &["-o", s(&o)]));
    let before = std::fs::read(&o).unwrap();
    let report_dir = dir.join("reports");
    std::fs::create_dir(&report_dir).unwrap();
    let failure = run_fails(
        "--report naming a directory",
        &mut bake(
            &hdri("night.exr"),
            &["-o", s(&o), "--report", s(&report_dir)],
        ),
    );
    assert!(
        failure.stderr.contains("is a directory") && failure.stderr.contains("reports"),
        "{}",
        failure.stderr
    );
    assert_eq!(std::fs::read(&o).unwrap(), before, "the old output changed");
    assert_eq!(names(&dir), ["o.ktx2", "o.ktx2.report.json", "reports"]);
}

#[test]
fn a_device_as_report_is_refused() {
    let dir = scratch("report-is-device");
    let o = dir.join("o.ktx2");
    let failure = run_fails(
        "--report /dev/null",
        &mut bake(&hdri("dawn.exr"), &["-o", s(&o), "--report", "/dev/null"]),
    );
    assert!(
        failure.stderr.contains("/dev/null") && failure.stderr.contains("not a regular file"),
        "{}",
        failure.stderr
    );
    assert!(names(&dir).is_empty());
}

#[test]
fn a_symlinked_output_is_written_through() {
    let dir = scratch("symlinked-output");
    let real = dir.join("real");
    std::fs::create_dir(&real).unwrap();
    std::fs::write(real.join("o.ktx2"), b"old").unwrap();
    let link = dir.join("link.ktx2");
    std::os::unix::fs::symlink("real/o.ktx2", &link).unwrap();
    run_ok(&mut bake(&hdri("dawn.exr"), &["-o", s(&link)]));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let written = std::fs::read(real.join("o.ktx2")).unwrap();
    assert!(written.starts_with(b"\xabKTX 20\xbb"), "not a KTX2 file");
    assert_eq!(
        names(&real),
        ["o.ktx2"],
        "temporaries left beside the target"
    );
    assert_eq!(names(&dir), ["link.ktx2", "link.ktx2.report.json", "real"]);
}

#[test]
fn stale_temporaries_are_swept_and_live_ones_kept() {
    let dir = scratch("sweep");
    // No process has this id (pid_max is at most 2^22); the test's own process is alive.
    let dead = dir.join(".o.ktx2.999999999-0.tmp");
    let live = dir.join(format!(".o.ktx2.{}-0.tmp", std::process::id()));
    let unrelated = dir.join(".o.ktx2.999999999.tmp");
    for path in [&dead, &live, &unrelated] {
        std::fs::write(path, b"partial").unwrap();
    }
    run_ok(&mut bake(
        &hdri("dawn.exr"),
        &["-o", s(&dir.join("o.ktx2"))],
    ));
    assert!(!dead.exists(), "the dead process's temporary was kept");
    assert!(live.exists(), "a running process's temporary was removed");
    assert!(unrelated.exists(), "a file not of our naming was removed");
}

#[test]
fn a_failed_bake_removes_the_directories_it_created() {
    let dir = scratch("created-dirs");
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    std::fs::write(&a, b"not an image").unwrap();
    std::fs::write(&b, b"not an image either").unwrap();
    let out = dir.join("new").join("deeper");
    run_fails(
        "two corrupt inputs",
        cubefilter().args([
            "bake",
            s(&a),
            s(&b),
            "--size",
            "8",
            "--backend",
            "cpu",
            "--out-dir",
            s(&out),
        ]),
    );
    assert_eq!(names(&dir), ["a.exr", "b.exr"], "created directories left");
}

#[test]
fn previews_and_coefficients_are_outputs_too() {
    let dir = scratch("previews-and-sh");
    let o = dir.join("o.ktx2");
    let preview = dir.join("o.ktx2.level0.png");
    let failure = run_fails(
        "--report where a --png preview goes",
        &mut bake(
            &hdri("dawn.exr"),
            &["-o", s(&o), "--png", "--report", s(&preview)],
        ),
    );
    assert!(
        failure.stderr.contains("preview") && failure.stderr.contains("o.ktx2.level0.png"),
        "{}",
        failure.stderr
    );
    let irradiance = dir.join("irr.ktx2");
    let sh = dir.join("irr.sh.json");
    let failure = run_fails(
        "--report where the irradiance coefficients go",
        &mut bake(
            &hdri("dawn.exr"),
            &[
                "-o",
                s(&o),
                "--irradiance",
                s(&irradiance),
                "--report",
                s(&sh),
            ],
        ),
    );
    assert!(
        failure.stderr.contains("the irradiance coefficients")
            && failure.stderr.contains("irr.sh.json"),
        "{}",
        failure.stderr
    );
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
}
