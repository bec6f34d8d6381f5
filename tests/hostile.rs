//! Hostile headers: sizes that would make a reader allocate what no machine has are refused
//! from the header, with a message, before anything is allocated (issue 13, item 1).

mod common;

use std::path::{Path, PathBuf};

use cubefilter::io::{write_dds, write_exr, write_ktx2, Image, OutputFormat};
use cubefilter::{CubeLevel, Cubemap};

use common::*;

fn patch_u32(path: &Path, at: usize, values: &[u32]) {
    let mut bytes = std::fs::read(path).unwrap();
    for (k, v) in values.iter().enumerate() {
        bytes[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

/// A valid small file of each kind, then its header made to declare `huge` sizes.
fn hostile_files(dir: &Path) -> Vec<(&'static str, PathBuf, &'static str)> {
    let cube = Cubemap::from_level(CubeLevel::filled(4, [1.0; 4]));
    let ktx2 = dir.join("huge.ktx2");
    write_ktx2(&ktx2, &cube, OutputFormat::Rgba16Float, &[]).unwrap();
    // pixelWidth, pixelHeight.
    patch_u32(&ktx2, 20, &[1 << 30, 1 << 30]);
    let dds = dir.join("huge.dds");
    write_dds(&dds, &cube, OutputFormat::Rgba16Float).unwrap();
    // dwHeight, dwWidth.
    patch_u32(&dds, 12, &[1 << 30, 1 << 30]);
    let exr = dir.join("huge.exr");
    write_exr(&exr, &Image::filled(8, 4, [1.0; 4])).unwrap();
    let mut bytes = std::fs::read(&exr).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
    // xMin, yMin, xMax, yMax: a 2:1 map of 65536×32768 (32 GiB as RGBA f32).
    for (k, v) in [0i32, 0, 65535, 32767].iter().enumerate() {
        bytes[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&exr, bytes).unwrap();
    let hdr = dir.join("huge.hdr");
    let mut text = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n".to_vec();
    text.extend([0u8; 64]);
    std::fs::write(&hdr, text).unwrap();
    let short = dir.join("short.hdr");
    let mut text = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4096 +X 8192\n".to_vec();
    text.extend([0u8; 64]);
    std::fs::write(&short, text).unwrap();
    vec![
        ("KTX2 of 2^30 faces", ktx2, "faces up to 16384²"),
        ("DDS of 2^30 faces", dds, "faces up to 16384²"),
        ("EXR of 65536×32768", exr, "images up to"),
        ("HDR of 200000×100000", hdr, "images up to"),
        ("HDR of 8192×4096 in 64 bytes", short, "truncated"),
    ]
}

#[test]
fn huge_headers_are_refused_before_allocating() {
    let dir = scratch("huge");
    for (what, path, message) in hostile_files(&dir) {
        for args in [
            &["bake", "--backend", "cpu", "--dry-run"][..],
            &["bake", "--backend", "cpu"],
        ] {
            let failure = run_fails(
                what,
                cubefilter()
                    .args(args)
                    .arg(&path)
                    .arg("-o")
                    .arg(dir.join("out.ktx2")),
            );
            assert_eq!(failure.code, Some(1), "{what}: {}", failure.stderr);
            assert!(
                failure.stderr.contains(message),
                "{what}: {}",
                failure.stderr
            );
        }
        assert!(!dir.join("out.ktx2").exists(), "{what}");
    }
}

#[test]
fn near_max_inputs_never_give_non_finite_outputs() {
    // 3.4e38 is finite in f32, but sums of a few such values overflow: the clamp is capped at
    // 1e30 and the output, on the GPU as on the CPU, stays finite (issue 13, item 4).
    let dir = scratch("near-max");
    let input = dir.join("bright.exr");
    let mut image = Image::filled(16, 8, [1.0, 1.0, 1.0, 1.0]);
    for (i, p) in image.pixels.iter_mut().enumerate() {
        if i % 3 == 0 {
            *p = [3.4e38, 3.4e38, 3.4e38, 1.0];
        }
    }
    write_exr(&input, &image).unwrap();
    let refused = run_fails(
        "--clamp 1e38",
        cubefilter()
            .args(["bake", "--clamp", "1e38", "--dry-run"])
            .arg(&input),
    );
    assert!(
        refused.stderr.contains("at most 1e30"),
        "{}",
        refused.stderr
    );
    for backend in ["gpu", "cpu"] {
        for preset in ["cmft", "ggx", "cubemapgen"] {
            let out = dir.join(format!("{backend}-{preset}.exr"));
            run_ok(
                cubefilter()
                    .args([
                        "bake",
                        "--clamp",
                        "1e30",
                        "--backend",
                        backend,
                        "--preset",
                        preset,
                    ])
                    .arg(&input)
                    .arg("-o")
                    .arg(&out),
            );
            let levels = cubefilter::io::read_exr_levels(&out).unwrap();
            for (k, level) in levels.iter().enumerate() {
                assert!(
                    level.pixels.iter().all(|t| t.iter().all(|v| v.is_finite())),
                    "{backend} {preset}: a non-finite texel in level {k}"
                );
            }
        }
    }
}

#[test]
fn an_irradiance_cube_too_large_is_refused_before_any_work() {
    // 70000² faces would need 470 GB: refused up front, nothing written, no temp file left.
    let dir = scratch("irradiance-size");
    let out = dir.join("out");
    let failure = run_fails(
        "--irradiance-size 70000",
        cubefilter()
            .args([
                "bake",
                "--size",
                "8",
                "--backend",
                "cpu",
                "--irradiance-size",
                "70000",
            ])
            .arg("--irradiance")
            .arg(out.join("irr.ktx2"))
            .arg("-o")
            .arg(out.join("sky.ktx2")),
    );
    assert_eq!(failure.code, Some(1), "{}", failure.stderr);
    assert!(
        failure
            .stderr
            .contains("--irradiance-size 70000 must be 1..=4096"),
        "{}",
        failure.stderr
    );
    assert!(!out.exists(), "{}", failure.stderr);
    // The library refuses it too.
    let irr = cubefilter::job::IrradianceOptions {
        path: out.join("irr.ktx2"),
        size: 70000,
        order: 2,
    };
    assert!(irr.validate().is_err());
}
