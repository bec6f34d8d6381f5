//! An engine's two ways in write what the CLI writes: `job::bake_file` and `job::bake_faces`
//! give the same KTX2 bytes (texels and the `cubefilter.plan` / `cubefilter.roughness` keys) as
//! `cubefilter bake` with the same settings, and the library refuses a cube that does not fit
//! its plan instead of baking something wrong.

mod common;

use cubefilter::exec::Executor;
use cubefilter::io::SanitizeOptions;
use cubefilter::job::{self, LoadOptions, OutputOptions};
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::Reference;

use common::*;

fn ktx2_key(bytes: &[u8], key: &str) -> bool {
    bytes.windows(key.len()).any(|w| w == key.as_bytes())
}

#[test]
fn bake_file_writes_what_the_cli_writes() {
    let dir = scratch("file");
    let cli_out = dir.join("cli.ktx2");
    run_ok(
        cubefilter()
            .args([
                "bake",
                "--backend",
                "cpu",
                "--size",
                "16",
                "--preset",
                "ggx",
                "-o",
            ])
            .arg(&cli_out)
            .arg(default_input()),
    );
    let lib_out = dir.join("lib.ktx2");
    let load = LoadOptions {
        face_size: Some(16),
        ..LoadOptions::default()
    };
    let outcome = job::bake_file(
        &Reference::default(),
        &default_input(),
        &lib_out,
        &load,
        &Settings::ggx(),
        &OutputOptions::default(),
    )
    .unwrap();
    let (cli, lib) = (
        std::fs::read(&cli_out).unwrap(),
        std::fs::read(&lib_out).unwrap(),
    );
    assert!(ktx2_key(&lib, "cubefilter.plan") && ktx2_key(&lib, "cubefilter.roughness"));
    assert!(cli == lib, "the library's KTX2 differs from the CLI's");
    assert!(dir.join("lib.ktx2.report.json").exists());
    assert_eq!(outcome.report.levels.len(), 5);
    assert_eq!(outcome.report.roughness.lookup, "level = roughness * 4");
}

#[test]
fn bake_faces_writes_what_the_cli_writes_for_the_same_cube() {
    let dir = scratch("faces");
    // The CLI reads a cube from KTX2 as it is; the library gets the same faces in memory.
    let faces = smooth_cube_with_sun(8);
    let input = dir.join("faces.ktx2");
    cubefilter::io::write_ktx2(
        &input,
        &cubefilter::Cubemap::from_level(faces.clone()),
        cubefilter::io::OutputFormat::Rgba32Float,
        &[],
    )
    .unwrap();
    let cli_out = dir.join("cli.ktx2");
    run_ok(
        cubefilter()
            .args(["bake", "--backend", "cpu", "-o"])
            .arg(&cli_out)
            .arg(&input),
    );
    let lib_out = dir.join("lib.ktx2");
    job::bake_faces(
        &Reference::default(),
        faces,
        &lib_out,
        &SanitizeOptions::default(),
        &Settings::cmft(),
        &OutputOptions::default(),
    )
    .unwrap();
    let (cli, lib) = (
        std::fs::read(&cli_out).unwrap(),
        std::fs::read(&lib_out).unwrap(),
    );
    assert!(cli == lib, "the library's KTX2 differs from the CLI's");
}

#[test]
fn bake_faces_sanitizes_and_refuses_what_does_not_fit() {
    let dir = scratch("refuse");
    let mut faces = smooth_cube_with_sun(4);
    faces.set(1, 0, 0, [f32::NAN, -5.0, f32::INFINITY, 1.0]);
    let outcome = job::bake_faces(
        &Reference::default(),
        faces.clone(),
        &dir.join("ok.ktx2"),
        &SanitizeOptions::default(),
        &Settings::cmft(),
        &OutputOptions::default(),
    )
    .unwrap();
    let s = outcome.report.input.sanitize;
    assert_eq!((s.nan, s.negative, s.pos_inf), (1, 1, 1));
    // Half a cube is refused before anything is written.
    let mut half = faces.clone();
    half.texels.truncate(half.texels.len() / 2);
    let bad = dir.join("bad.ktx2");
    let err = job::bake_faces(
        &Reference::default(),
        half,
        &bad,
        &SanitizeOptions::default(),
        &Settings::cmft(),
        &OutputOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("texels"), "{err}");
    assert!(!bad.exists());
    // A plan made for another face size is refused by the executor itself.
    let plan = Plan::new(8, &Settings::cmft()).unwrap();
    let err = Reference::default()
        .bake(&faces, &plan, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("plan was made for 8²"), "{err}");
    if let Some(gpu) = gpu() {
        let err = gpu
            .bake(&faces, &plan, &Default::default(), &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(err.contains("plan was made for 8²"), "{err}");
    }
}
