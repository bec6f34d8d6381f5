//! End-to-end input/output: real HDRIs through sanitize and resampling into KTX2 and EXR files,
//! read back with independent readers (the `ktx2` crate's `Reader`, `exr` via our reader).
//!
//! The HDRIs are those of tests/data/hdri (see its README), always present.

mod common;

use cubefilter::geometry::cube::{face_point, FACES};
use cubefilter::io::{
    cross_to_cube, cube_to_cross, detect_layout, direction_to_latlong, encode_ktx2,
    latlong_to_cube, read_exr, read_exr_levels, sanitize, write_exr, write_exr_levels, write_ktx2,
    Image, Layout, OutputFormat, SanitizeOptions,
};
use cubefilter::{CubeLevel, Cubemap, Error};

use std::path::Path;

use common::{files_in, scratch, test_data};

fn latlong_energy(image: &Image) -> [f64; 3] {
    let (w, h) = (image.width, image.height);
    let mut energy = [0.0; 3];
    for y in 0..h {
        let theta_top = std::f64::consts::PI * y as f64 / h as f64;
        let theta_bottom = std::f64::consts::PI * (y + 1) as f64 / h as f64;
        let omega = 2.0 * std::f64::consts::PI / w as f64 * (theta_top.cos() - theta_bottom.cos());
        for x in 0..w {
            let p = image.get(x, y);
            for c in 0..3 {
                energy[c] += omega * p[c] as f64;
            }
        }
    }
    energy
}

/// `cube`, resampled from the lat-long `image`, keeps its energy to 0.5 % per channel.
fn assert_keeps_energy(what: &str, image: &Image, cube: &CubeLevel) {
    let (before, after) = (latlong_energy(image), cube.energy());
    for c in 0..3 {
        let rel = (after[c] - before[c]) / before[c];
        assert!(
            rel.abs() < 0.005,
            "{what} channel {c}: energy {} -> {} ({rel:+.5})",
            before[c],
            after[c]
        );
    }
}

/// A stand-in mip chain for the writers (each level the 2×2 mean of the last); filtering proper
/// belongs to the bake, these tests only need levels of the right sizes with real content.
fn box_chain(level0: CubeLevel) -> Cubemap {
    let mut levels = vec![level0];
    while levels.last().unwrap().face_size > 1 {
        let prev = levels.last().unwrap();
        let n = prev.face_size / 2;
        levels.push(CubeLevel::from_fn(n, |face, x, y| {
            let mut sum = [0.0f32; 4];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = prev.get(face, 2 * x + dx, 2 * y + dy);
                for c in 0..4 {
                    sum[c] += p[c] / 4.0;
                }
            }
            sum
        }));
    }
    Cubemap { levels }
}

#[test]
fn real_hdri_to_ktx2_and_exr_levels_and_back() {
    let dir = scratch("end-to-end");
    let image = sanitized_city();
    let cube = city_cube(&image);
    let n = image.height / 2;
    write_and_check_ktx2_f32(&dir, &cube, n);
    write_and_check_ktx2_f16(&dir, &cube);
    write_and_check_exr_levels(&dir, &cube);
    // Only the three outputs, no temporary files left behind.
    assert_eq!(
        files_in(&dir),
        ["city.ktx2", "city16.ktx2", "city_levels.exr"]
    );
}

/// city.exr, read as a lat-long map and sanitized: DWAB ringing below zero, nothing else.
fn sanitized_city() -> Image {
    let mut image = read_exr(&test_data().join("hdri/city.exr")).unwrap();
    assert_eq!(
        detect_layout(image.width, image.height).unwrap(),
        Layout::LatLong
    );
    let stats = sanitize(&mut image, &SanitizeOptions::default()).unwrap();
    assert!(
        stats.negative > 0,
        "city.exr has DWAB ringing below zero: {stats:?}"
    );
    assert!((stats.most_negative - -0.08).abs() < 0.01, "{stats:?}");
    assert_eq!(
        (stats.nan, stats.pos_inf, stats.neg_inf, stats.clamped),
        (0, 0, 0, 0)
    );
    assert!(image
        .pixels
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));
    image
}

/// The map resampled to N = H/2, which keeps its energy to 0.5 % per channel, under a box chain.
fn city_cube(image: &Image) -> Cubemap {
    let level0 = latlong_to_cube(image, image.height / 2);
    assert_keeps_energy("city.exr", image, &level0);
    let cube = box_chain(level0);
    assert_eq!(cube.level_count(), 8); // 128 … 1
    cube
}

/// KTX2, f32: exact, with the header and key/value data the `ktx2` reader sees.
fn write_and_check_ktx2_f32(dir: &Path, cube: &Cubemap, n: u32) {
    let ktx_path = dir.join("city.ktx2");
    let keys = vec![("cubefilter.source".to_string(), b"city.exr\0".to_vec())];
    let stats32 = write_ktx2(&ktx_path, cube, OutputFormat::Rgba32Float, &keys).unwrap();
    assert_eq!(stats32.clamped, 0);
    let bytes = std::fs::read(&ktx_path).unwrap();
    let reader = ktx2::Reader::new(&bytes[..]).unwrap();
    let header = reader.header();
    assert_eq!(header.format, Some(ktx2::Format::R32G32B32A32_SFLOAT));
    assert_eq!(
        (header.pixel_width, header.pixel_height, header.pixel_depth),
        (n, n, 0)
    );
    assert_eq!(
        (header.face_count, header.layer_count, header.level_count),
        (6, 0, 8)
    );
    assert!(reader.writer().unwrap().starts_with("cubefilter "));
    assert!(reader
        .key_value_data()
        .any(|(k, v)| k == "cubefilter.source" && v == b"city.exr\0"));
    for (k, level) in reader.levels().enumerate() {
        let expected: Vec<u8> = cube.levels[k]
            .texels
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(level.data, &expected[..], "level {k}");
    }
}

/// KTX2, f16: what half rounding gives, and the same bytes as the in-memory encoder.
fn write_and_check_ktx2_f16(dir: &Path, cube: &Cubemap) {
    let ktx16_path = dir.join("city16.ktx2");
    let stats16 = write_ktx2(&ktx16_path, cube, OutputFormat::Rgba16Float, &[]).unwrap();
    assert_eq!(stats16.clamped, 0, "city peaks at 11, far below 65504");
    let bytes16 = std::fs::read(&ktx16_path).unwrap();
    assert_eq!(
        bytes16,
        encode_ktx2(cube, OutputFormat::Rgba16Float, &[]).unwrap().0
    );
    let reader16 = ktx2::Reader::new(&bytes16[..]).unwrap();
    let level0_16: Vec<f32> = reader16
        .levels()
        .next()
        .unwrap()
        .data
        .chunks_exact(2)
        .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
        .collect();
    let level0_32: Vec<f32> = cube.levels[0].texels.iter().flatten().copied().collect();
    for (h, f) in level0_16.iter().zip(&level0_32) {
        assert!(
            (h - f).abs() <= f.abs() * 2f32.powi(-11) + 6e-8,
            "{f} encoded as {h}"
        );
    }
}

/// EXR: one part per level, each a horizontal cross, f32 exact.
fn write_and_check_exr_levels(dir: &Path, cube: &Cubemap) {
    let exr_path = dir.join("city_levels.exr");
    write_exr_levels(&exr_path, cube).unwrap();
    let crosses = read_exr_levels(&exr_path).unwrap();
    assert_eq!(crosses.len(), 8);
    for (k, cross) in crosses.iter().enumerate() {
        assert_eq!(cross_to_cube(cross).unwrap(), cube.levels[k], "level {k}");
    }
}

/// Every HDRI of tests/data: sanitize reports the peak and most negative values that its
/// README lists, and resampling to N = H/2 keeps the map's energy to 0.5 % per channel.
#[test]
fn every_hdri_sanitizes_as_documented_and_keeps_its_energy() {
    let data = test_data();
    // (file, peak, most negative) from tests/data/hdri/README.md, rounded as printed there.
    let table = [
        ("apartment.exr", 20.9, -0.57),
        ("bridge.exr", 104.9, -2.24),
        ("city.exr", 11.0, -0.08),
        ("dawn.exr", 90.7, -5.30),
        ("forest.exr", 64.6, -3.32),
        ("hall.exr", 415.0, -9.06),
        ("lab.exr", 56.0, -6.58),
        ("lobby.exr", 927.0, -67.7),
        ("night.exr", 24.8, -3.00),
        ("studio.exr", 3730.0, -149.0),
        ("venice.exr", 8.6, -0.36),
        ("warehouse.exr", 214.0, -25.5),
    ];
    let close = |got: f32, printed: f64| {
        (got as f64 - printed).abs() <= 0.006f64.max(printed.abs() * 0.006)
    };
    for (name, peak, most_negative) in table {
        let mut image = read_exr(&data.join("hdri").join(name)).unwrap();
        let stats = sanitize(&mut image, &SanitizeOptions::default()).unwrap();
        assert!(
            close(stats.max_value, peak),
            "{name}: peak {} vs {peak}",
            stats.max_value
        );
        assert!(
            close(stats.most_negative, most_negative),
            "{name}: {} vs {most_negative}",
            stats.most_negative
        );
        assert!(
            stats.negative > 0 && stats.clamped == 0 && stats.nan == 0,
            "{name}: {stats:?}"
        );

        let cube = latlong_to_cube(&image, image.height / 2);
        assert_keeps_energy(name, &image, &cube);
    }
}

#[test]
fn studio_reports_its_negative_texels() {
    let data = test_data();
    let original = read_exr(&data.join("hdri/studio.exr")).unwrap();

    let mut image = original.clone();
    let stats = sanitize(&mut image, &SanitizeOptions::default()).unwrap();
    assert!(stats.negative > 0);
    assert!(
        (stats.most_negative - -149.0).abs() < 1.0,
        "most negative {}",
        stats.most_negative
    );
    assert!(
        (stats.max_value - 3730.0).abs() < 10.0,
        "peak {}",
        stats.max_value
    );
    let json = serde_json::to_value(stats).unwrap();
    assert_eq!(json["negative"], stats.negative);

    let mut strict = original.clone();
    let err = sanitize(
        &mut strict,
        &SanitizeOptions {
            strict: true,
            ..Default::default()
        },
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::InvalidInput(_)));
    assert!(msg.contains("-149") && msg.contains("--strict"), "{msg}");
    assert_eq!(
        strict, original,
        "strict mode must not modify the image when it refuses it"
    );
}

/// The golden input is city.exr resampled by an independent implementation (negatives clamped,
/// 2×2 supersampled bilinear) and stored as a horizontal cross: reading it must give a 16² cube,
/// and our own resampling must agree with it face for face, which pins the lat-long convention,
/// the face basis and the cross layout all at once.
#[test]
fn golden_cross_reads_as_a_cube_and_matches_our_resampling() {
    let data = test_data();
    let cross = read_exr(&data.join("golden/input_city_16.exr")).unwrap();
    assert_eq!((cross.width, cross.height), (64, 48));
    assert_eq!(
        detect_layout(cross.width, cross.height).unwrap(),
        Layout::HorizontalCross
    );
    let golden = cross_to_cube(&cross).unwrap();
    assert_eq!(golden.face_size, 16);
    assert_eq!(cube_to_cross(&golden).pixels.len(), cross.pixels.len());

    let mut image = read_exr(&data.join("hdri/city.exr")).unwrap();
    sanitize(&mut image, &SanitizeOptions::default()).unwrap();
    let ours = latlong_to_cube(&image, 16);
    // Our footprint integration is finer than the golden 2×2 taps, so texels differ where the
    // map has detail below a texel; a face or orientation mix-up would be off by far more.
    for face in 0..FACES {
        let (mut diff, mut total) = (0.0f64, 0.0f64);
        for (g, o) in golden.face(face).iter().zip(ours.face(face)) {
            for c in 0..3 {
                diff += (g[c] as f64 - o[c] as f64).abs();
                total += g[c] as f64;
            }
        }
        let rel = diff / total;
        eprintln!("face {face}: relative L1 {rel:.4}");
        assert!(
            rel < 0.08,
            "face {face}: relative L1 difference {rel:.4} to the golden cube"
        );
    }
}

/// Plain bilinear lookup written independently of the library's: pixel centres at
/// (u·W − ½, v·H − ½), wrap in u, clamp in v.
fn bilinear(image: &Image, u: f64, v: f64) -> [f64; 4] {
    let (w, h) = (image.width as i64, image.height as i64);
    let (px, py) = (u * w as f64 - 0.5, v * h as f64 - 0.5);
    let (x0, y0) = (px.floor(), py.floor());
    let (fx, fy) = (px - x0, py - y0);
    let xs = [
        (x0 as i64).rem_euclid(w) as u32,
        (x0 as i64 + 1).rem_euclid(w) as u32,
    ];
    let ys = [
        (y0 as i64).clamp(0, h - 1) as u32,
        (y0 as i64 + 1).clamp(0, h - 1) as u32,
    ];
    let mut out = [0.0; 4];
    for (j, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (i, wx) in [(0, 1.0 - fx), (1, fx)] {
            let p = image.get(xs[i], ys[j]);
            for c in 0..4 {
                out[c] += wy * wx * p[c] as f64;
            }
        }
    }
    out
}

/// Redo the golden file's own recipe (the plain mean of 2×2 bilinear taps per texel) with the
/// library's lat-long and face conventions: it must reproduce the file to f32/f16 precision.
/// Any disagreement in longitude origin, face basis, v direction or cross layout would not.
#[test]
fn golden_cross_is_reproduced_by_its_recipe_under_our_conventions() {
    let data = test_data();
    let golden = cross_to_cube(&read_exr(&data.join("golden/input_city_16.exr")).unwrap()).unwrap();
    let mut image = read_exr(&data.join("hdri/city.exr")).unwrap();
    sanitize(&mut image, &SanitizeOptions::default()).unwrap();
    let n = golden.face_size;
    let mut worst = 0.0f64;
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                let mut sum = [0.0; 4];
                for (i, j) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let a = 2.0 * (x as f64 + (i as f64 + 0.5) / 2.0) / n as f64 - 1.0;
                    let b = 2.0 * (y as f64 + (j as f64 + 0.5) / 2.0) / n as f64 - 1.0;
                    let (u, v) = direction_to_latlong(face_point(face, a, b));
                    let p = bilinear(&image, u, v);
                    for c in 0..4 {
                        sum[c] += p[c] / 4.0;
                    }
                }
                let g = golden.get(face, x, y);
                for c in 0..3 {
                    let rel = (sum[c] - g[c] as f64).abs() / (g[c] as f64).abs().max(1e-3);
                    worst = worst.max(rel);
                }
            }
        }
    }
    assert!(
        worst < 1e-3,
        "worst relative difference to the golden cube: {worst:e}"
    );
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let dir = scratch("bad-inputs");
    let err = detect_layout(1000, 999).unwrap_err();
    assert!(matches!(err, Error::InvalidInput(_)));
    assert!(err.to_string().contains("1000×999"), "{err}");

    let not_exr = dir.join("not.exr");
    std::fs::write(&not_exr, b"this is not an OpenEXR file").unwrap();
    match read_exr(&not_exr) {
        Err(Error::Input { path, .. }) => assert_eq!(path, not_exr),
        other => panic!("expected Error::Input, got {other:?}"),
    }

    // A write into a missing directory names the file it could not write.
    let target = dir.join("missing/out.exr");
    match write_exr(&target, &Image::new(2, 1)) {
        Err(Error::Output { path, .. }) => assert_eq!(path, target),
        other => panic!("expected Error::Output, got {other:?}"),
    }
    match write_ktx2(
        &dir.join("missing/out.ktx2"),
        &box_chain(CubeLevel::filled(2, [1.0; 4])),
        OutputFormat::Rgba32Float,
        &[],
    ) {
        Err(Error::Output { .. }) => {}
        other => panic!("expected Error::Output, got {other:?}"),
    }
}
