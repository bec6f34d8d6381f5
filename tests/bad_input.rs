//! Bad input through the command line: truncated or corrupt files, zero or mismatched sizes,
//! unsupported channel sets and formats, non-square faces, unwritable paths, bad flag
//! combinations. Each must give a clear message naming the problem, exit with status 1,
//! never panic, and leave no output (nor a temporary file) behind.

use std::path::{Path, PathBuf};
use std::process::Command;

use cubefilter::io::{encode_dds, encode_ktx2, write_exr, write_hdr, Image, OutputFormat};
use cubefilter::{CubeLevel, Cubemap};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("bad-input")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files_in(dir: &Path) -> Vec<String> {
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

/// Runs `cubefilter bake ARGS…` and checks it failed cleanly: exit status 1, every needle in
/// stderr, no panic, and nothing at all written under `out_dir`.
fn assert_fails(args: &[&str], needles: &[&str], out_dir: &Path) {
    let run = Command::new(env!("CARGO_BIN_EXE_cubefilter"))
        .arg("bake")
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{args:?} should fail: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: {needle:?} not in {stderr}"
        );
    }
    assert!(stderr.contains("error: "), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert_eq!(
        files_in(out_dir),
        Vec::<String>::new(),
        "{args:?} left files behind"
    );
    if !args.contains(&"--out-dir") {
        assert!(!out_dir.exists(), "{args:?} created {}", out_dir.display());
    }
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A small lat-long map with real content.
fn small_map() -> Image {
    let mut image = Image::new(32, 16);
    for y in 0..16 {
        for x in 0..32 {
            image.set(x, y, [1.0 + x as f32, 1.0 + y as f32, 2.0, 1.0]);
        }
    }
    image
}

fn chain4() -> Cubemap {
    Cubemap {
        levels: [4u32, 2, 1]
            .iter()
            .map(|&n| CubeLevel::filled(n, [1.0, 2.0, 3.0, 1.0]))
            .collect(),
    }
}

fn patched(bytes: &[u8], at: usize, value: u32) -> Vec<u8> {
    let mut bytes = bytes.to_vec();
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
    bytes
}

#[test]
fn truncated_and_corrupt_files() {
    let dir = scratch("truncated");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    let output = out.join("sky.ktx2");

    let exr = inputs.join("whole.exr");
    write_exr(&exr, &small_map()).unwrap();
    let exr_bytes = std::fs::read(&exr).unwrap();
    let hdr = inputs.join("whole.hdr");
    write_hdr(&hdr, &small_map()).unwrap();
    let hdr_bytes = std::fs::read(&hdr).unwrap();
    let ktx = encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
        .unwrap()
        .0;
    let dds = encode_dds(&chain4(), OutputFormat::Rgba16Float).unwrap().0;

    let mut corrupt_exr = exr_bytes[..8].to_vec(); // the magic, then noise
    corrupt_exr.extend((0..400u32).map(|i| (i * 37 % 251) as u8));
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "half.exr",
            exr_bytes[..exr_bytes.len() / 2].to_vec(),
            vec!["cannot read", "half.exr"],
        ),
        (
            "header.exr",
            exr_bytes[..40].to_vec(),
            vec!["cannot read", "header.exr"],
        ),
        (
            "corrupt.exr",
            corrupt_exr,
            vec!["cannot read", "corrupt.exr"],
        ),
        ("empty.exr", vec![], vec!["cannot read", "empty.exr"]),
        (
            "half.hdr",
            hdr_bytes[..hdr_bytes.len() / 2].to_vec(),
            vec!["cannot read", "half.hdr"],
        ),
        (
            "header.hdr",
            hdr_bytes[..20].to_vec(),
            vec!["cannot read", "Radiance"],
        ),
        (
            "half.ktx2",
            ktx[..ktx.len() / 2].to_vec(),
            vec!["cannot read", "not a valid KTX2 file"],
        ),
        (
            "short.dds",
            dds[..dds.len() - 8].to_vec(),
            vec!["cannot read", "truncated"],
        ),
        (
            "header.dds",
            dds[..60].to_vec(),
            vec!["cannot read", "not a valid DDS file"],
        ),
        (
            "noise.bin",
            b"neither fish nor fowl".to_vec(),
            vec!["not an OpenEXR, Radiance HDR, KTX2 or DDS file"],
        ),
    ];
    for (name, bytes, needles) in cases {
        let path = inputs.join(name);
        std::fs::write(&path, bytes).unwrap();
        assert_fails(&[s(&path), "-o", s(&output)], &needles, &out);
    }
    let missing = inputs.join("missing.exr");
    assert_fails(
        &[s(&missing), "-o", s(&output)],
        &["cannot read", "missing.exr"],
        &out,
    );
}

#[test]
fn zero_and_mismatched_sizes() {
    let dir = scratch("sizes");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    let output = out.join("sky.ktx2");

    // A Radiance file that declares a 0×0 image.
    let zero = inputs.join("zero.hdr");
    std::fs::write(&zero, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n").unwrap();
    assert_fails(
        &[s(&zero), "-o", s(&output)],
        &["cannot read", "zero.hdr"],
        &out,
    );

    // A KTX2 cube of zero width.
    let ktx = encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
        .unwrap()
        .0;
    let zero_ktx = inputs.join("zero.ktx2");
    std::fs::write(&zero_ktx, patched(&ktx, 20, 0)).unwrap();
    assert_fails(
        &[s(&zero_ktx), "-o", s(&output)],
        &["cannot read", "zero pixel width"],
        &out,
    );

    // A KTX2 whose header says 5×5 faces over the data of 4×4 ones.
    let lying = inputs.join("lying.ktx2");
    std::fs::write(&lying, patched(&patched(&ktx, 20, 5), 24, 5)).unwrap();
    assert_fails(
        &[s(&lying), "-o", s(&output)],
        &["level 0 holds 768 bytes, but six 5×5 rgba16f faces are 1200"],
        &out,
    );

    // --size 0.
    let map = inputs.join("map.exr");
    write_exr(&map, &small_map()).unwrap();
    assert_fails(
        &[s(&map), "--size", "0", "-o", s(&output)],
        &["--size must be at least 1"],
        &out,
    );

    // Six face files, one of another size.
    for (face, size) in ["px", "nx", "py", "ny", "pz", "nz"]
        .iter()
        .zip([5, 5, 5, 5, 5, 4])
    {
        write_exr(
            &inputs.join(format!("box_{face}.exr")),
            &Image::filled(size, size, [1.0; 4]),
        )
        .unwrap();
    }
    let pattern = inputs.join("box_{face}.exr");
    assert_fails(
        &[s(&pattern), "-o", s(&output)],
        &[
            "face -Z",
            "box_nz.exr",
            "is 4×4",
            "5×5",
            "all six faces must be one size",
        ],
        &out,
    );
    // …and one missing.
    std::fs::remove_file(inputs.join("box_py.exr")).unwrap();
    assert_fails(
        &[s(&pattern), "-o", s(&output)],
        &["cannot read", "box_py.exr"],
        &out,
    );

    // --size on an input that is already a cube.
    let cross = inputs.join("cross.exr");
    write_exr(&cross, &Image::filled(16, 12, [1.0; 4])).unwrap();
    assert_fails(
        &[s(&cross), "--size", "8", "-o", s(&output)],
        &[
            "--size 8 asks for resampling",
            "horizontal-cross of 4² faces",
        ],
        &out,
    );
}

#[test]
fn unsupported_channels_and_formats() {
    let dir = scratch("channels");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    let output = out.join("sky.ktx2");

    // An EXR with luminance only.
    use exr::prelude::*;
    let luma = inputs.join("luma.exr");
    let layer = Layer::new(
        Vec2(32, 16),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::build()
            .with_channel("Y")
            .with_pixel_fn(|_| (1.0f32,)),
    );
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_file(&luma)
        .unwrap();
    assert_fails(
        &[s(&luma), "-o", s(&output)],
        &[
            "cannot read",
            "no layer has R, G and B channels",
            "channels present: Y",
        ],
        &out,
    );

    // A KTX2 of 8-bit RGBA (vkFormat 37), a DDS of BC7 (DXGI 98), a legacy DDS of A8R8G8B8.
    let ktx = encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
        .unwrap()
        .0;
    let rgba8 = inputs.join("rgba8.ktx2");
    std::fs::write(&rgba8, patched(&ktx, 12, 37)).unwrap();
    assert_fails(
        &[s(&rgba8), "-o", s(&output)],
        &[
            "texel format R8G8B8A8_UNORM is not supported",
            "RGBA16F, RGBA32F",
        ],
        &out,
    );
    let dds = encode_dds(&chain4(), OutputFormat::Rgba16Float).unwrap().0;
    let bc7 = inputs.join("bc7.dds");
    std::fs::write(&bc7, patched(&dds, 128, 98)).unwrap();
    assert_fails(
        &[s(&bc7), "-o", s(&output)],
        &["is not supported", "BC7"],
        &out,
    );
}

#[test]
fn non_square_faces_and_unknown_shapes() {
    let dir = scratch("non-square");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    let output = out.join("sky.ktx2");

    let odd = inputs.join("odd.exr");
    write_exr(&odd, &Image::filled(10, 7, [1.0; 4])).unwrap();
    assert_fails(
        &[s(&odd), "-o", s(&output)],
        &[
            "input is 10×7",
            "2:1 lat-long",
            "4:3 horizontal cross",
            "3:4 vertical cross",
            "6:1",
            "1:6",
        ],
        &out,
    );
    let wide = inputs.join("wide.exr");
    write_exr(&wide, &Image::filled(100, 60, [1.0; 4])).unwrap();
    assert_fails(
        &[s(&wide), "--layout", "horizontal-cross", "-o", s(&output)],
        &["input is 100×60", "faces would be 25×20", "square"],
        &out,
    );
    assert_fails(
        &[s(&wide), "--layout", "vertical-strip", "-o", s(&output)],
        &[
            "input is 100×60",
            "1:6 vertical strip",
            "faces would be 100×10",
        ],
        &out,
    );

    for face in ["px", "nx", "py", "ny", "pz", "nz"] {
        write_exr(
            &inputs.join(format!("flat_{face}.exr")),
            &Image::filled(5, 4, [1.0; 4]),
        )
        .unwrap();
    }
    let pattern = inputs.join("flat_{face}.exr");
    assert_fails(
        &[s(&pattern), "-o", s(&output)],
        &["face +X", "flat_px.exr", "is 5×4", "must be square"],
        &out,
    );

    let ktx = encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
        .unwrap()
        .0;
    let tall = inputs.join("tall.ktx2");
    std::fs::write(&tall, patched(&ktx, 24, 2)).unwrap();
    assert_fails(
        &[s(&tall), "-o", s(&output)],
        &["faces are 4×2", "must be square"],
        &out,
    );
    let flat = inputs.join("flat.ktx2");
    std::fs::write(&flat, patched(&ktx, 36, 1)).unwrap();
    assert_fails(&[s(&flat), "-o", s(&output)], &["not a cube map"], &out);

    let dds = encode_dds(&chain4(), OutputFormat::Rgba16Float).unwrap().0;
    let tall_dds = inputs.join("tall.dds");
    std::fs::write(&tall_dds, patched(&dds, 12, 2)).unwrap();
    assert_fails(
        &[s(&tall_dds), "-o", s(&output)],
        &["faces are 4×2", "must be square"],
        &out,
    );
    let flat_dds = inputs.join("flat.dds");
    std::fs::write(&flat_dds, patched(&patched(&dds, 136, 0), 112, 0)).unwrap();
    assert_fails(&[s(&flat_dds), "-o", s(&output)], &["not a cube map"], &out);
}

#[test]
fn unwritable_paths() {
    let dir = scratch("unwritable");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let map = inputs.join("map.exr");
    write_exr(&map, &small_map()).unwrap();
    // A regular file where a directory is needed: fails even for root, unlike permissions.
    let blocker = out.join("a-file");
    std::fs::write(&blocker, b"not a directory").unwrap();
    let beneath = blocker.join("sky.ktx2");
    let only_blocker = |out: &Path| assert_eq!(files_in(out), ["a-file"]);

    for args in [
        vec![s(&map), "-o", s(&beneath)],
        vec![s(&map), "--out-dir", s(&blocker)],
        vec![
            s(&map),
            "-o",
            s(&out.join("fine.ktx2")),
            "--report",
            s(&blocker.join("r.json")),
        ],
    ] {
        let run = Command::new(env!("CARGO_BIN_EXE_cubefilter"))
            .arg("bake")
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("cannot write") && stderr.contains("a-file"),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        only_blocker(&out);
    }

    // The output path is an existing directory: the cube is staged, the rename fails, and
    // neither the staged cube nor the staged report is left behind.
    let taken = out.join("taken.ktx2");
    std::fs::create_dir_all(&taken).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_cubefilter"))
        .args(["bake", s(&map), "--backend", "cpu", "-o", s(&taken)])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot write") && stderr.contains("taken.ktx2"),
        "{stderr}"
    );
    assert_eq!(files_in(&out), ["a-file", "taken.ktx2"]);
    assert_eq!(files_in(&taken), Vec::<String>::new());
}

#[test]
fn bad_flag_combinations() {
    let dir = scratch("flags");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(inputs.join("other")).unwrap();
    let a = inputs.join("a.exr");
    let b = inputs.join("b.exr");
    let a_again = inputs.join("other/a.hdr");
    write_exr(&a, &small_map()).unwrap();
    write_exr(&b, &small_map()).unwrap();
    write_hdr(&a_again, &small_map()).unwrap();
    let ktx = inputs.join("cube.ktx2");
    std::fs::write(
        &ktx,
        encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
            .unwrap()
            .0,
    )
    .unwrap();
    let exr_out = out.join("sky.exr");
    let ktx_out = out.join("sky.ktx2");
    let png_out = out.join("sky.png");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec![s(&a), s(&b), "-o", s(&ktx_out)],
            vec!["2 inputs need --out-dir", "-o names a single output"],
        ),
        (vec![s(&a), s(&b)], vec!["2 inputs need --out-dir"]),
        (
            vec![s(&a), s(&a_again), "--out-dir", s(&out)],
            vec!["would both write", "a.ktx2"],
        ),
        (
            vec![s(&a), s(&b), "--out-dir", s(&out), "--report", "r.json"],
            vec!["--report names one file"],
        ),
        (
            vec![s(&a), "--format", "rgb9e5", "-o", s(&exr_out)],
            vec!["--format applies to .ktx2 and .dds"],
        ),
        (
            vec![s(&a), "--out-layout", "latlong", "-o", s(&ktx_out)],
            vec!["--out-layout applies"],
        ),
        (
            vec![s(&a), "--container", "dds", "-o", s(&ktx_out)],
            vec!["--container applies"],
        ),
        (
            vec![s(&a), "--png-exposure", "1", "-o", s(&ktx_out)],
            vec!["--png-exposure applies with --png"],
        ),
        (
            vec![s(&a), "--face-names", "a,b,c", "-o", s(&ktx_out)],
            vec!["--face-names needs six"],
        ),
        (
            vec![s(&ktx), "--layout", "latlong", "-o", s(&ktx_out)],
            vec!["--layout latlong applies to images"],
        ),
        (vec![s(&a), "-o", s(&png_out)], vec![".dds, .ktx2 or .exr"]),
    ];
    for (args, needles) in cases {
        let run = Command::new(env!("CARGO_BIN_EXE_cubefilter"))
            .arg("bake")
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        // clap's own usage errors exit with 2, ours with 1.
        assert!(
            matches!(run.status.code(), Some(1) | Some(2)),
            "{args:?}: {stderr}"
        );
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{args:?}: {needle:?} not in {stderr}"
            );
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert_eq!(files_in(&out), Vec::<String>::new(), "{args:?}");
    }
}

/// A batch with one bad input: the good ones are written (each atomically), the bad one
/// leaves nothing, the run fails and names it.
#[test]
fn batch_with_a_bad_input_writes_the_good_ones_only() {
    let dir = scratch("batch");
    let (inputs, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&inputs).unwrap();
    let good = inputs.join("good.exr");
    let also_good = inputs.join("also.hdr");
    let bad = inputs.join("bad.exr");
    write_exr(&good, &small_map()).unwrap();
    write_hdr(&also_good, &small_map()).unwrap();
    std::fs::write(&bad, b"\x76\x2f\x31\x01 and then nothing useful").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_cubefilter"))
        .args([
            "bake",
            s(&good),
            s(&bad),
            s(&also_good),
            "--out-dir",
            s(&out),
            "--format",
            "rgb9e5",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.exr") && stderr.contains("cannot read"),
        "{stderr}"
    );
    assert!(stderr.contains("1 of 3 inputs failed"), "{stderr}");
    assert!(stdout.contains("baked 2 of 3 inputs"), "{stdout}");
    assert!(!stderr.contains("panicked"));
    assert_eq!(
        files_in(&out),
        [
            "also.ktx2",
            "also.ktx2.report.json",
            "good.ktx2",
            "good.ktx2.report.json"
        ]
    );
}
