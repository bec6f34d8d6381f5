//! Bad input through the command line: truncated or corrupt files, zero or mismatched sizes,
//! unsupported channel sets and formats, non-square faces, unwritable paths, bad flag
//! combinations. Each must give a clear message naming the problem, exit with status 1,
//! never panic, and leave no output (nor a temporary file) behind.
//!
//! The bad input files are tables of `Case`s, each run in a folder of its own by `run_cases`.

mod common;

use std::path::{Path, PathBuf};

use common::{cubefilter, files_in, run_fails, scratch};
use cubefilter::io::{encode_dds, encode_ktx2, write_exr, write_hdr, Image, OutputFormat};
use cubefilter::{CubeLevel, Cubemap};

/// One bad input to `cubefilter bake INPUT FLAGS… -o OUT/sky.ktx2`, which must fail cleanly
/// (`assert_fails`).
struct Case {
    /// Names the case in a failure.
    name: &'static str,
    /// Writes the input into the empty folder given; returns the path to bake.
    input: fn(&Path) -> PathBuf,
    /// Flags between the input and `-o`.
    flags: &'static [&'static str],
    /// What stderr must say.
    needles: &'static [&'static str],
}

/// Runs each case in a fresh folder `<group>/<index>` (its input under `in/`, its output
/// named under `out/`), checking it with `assert_fails`; a failure names the group and case.
fn run_cases(group: &str, cases: &[Case]) {
    for (i, case) in cases.iter().enumerate() {
        let dir = scratch(&format!("{group}/{i}"));
        let (inputs, out) = (dir.join("in"), dir.join("out"));
        std::fs::create_dir_all(&inputs).unwrap();
        let input = (case.input)(&inputs);
        let output = out.join("sky.ktx2");
        let mut args = vec![s(&input)];
        args.extend(case.flags);
        args.extend(["-o", s(&output)]);
        let what = format!("{group} case {:?}", case.name);
        assert_fails(&what, &args, case.needles, &out);
    }
}

/// Runs `cubefilter bake ARGS…` and checks it failed cleanly: exit status 1, every needle in
/// stderr, no panic, and nothing at all written: `out_dir` not even created. Every message
/// starts with `what`.
fn assert_fails(what: &str, args: &[&str], needles: &[&str], out_dir: &Path) {
    let failure = run_fails(what, cubefilter().arg("bake").args(args));
    let stderr = &failure.stderr;
    assert_eq!(
        failure.code,
        Some(1),
        "{what}: {args:?} should fail: {stderr}"
    );
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{what}: {args:?}: {needle:?} not in {stderr}"
        );
    }
    assert!(stderr.contains("error: "), "{what}: {args:?}: {stderr}");
    assert_eq!(
        files_in(out_dir),
        Vec::<String>::new(),
        "{what}: {args:?} left files behind"
    );
    assert!(
        !out_dir.exists(),
        "{what}: {args:?} created {}",
        out_dir.display()
    );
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

/// Writes `bytes` as `dir/name`; returns its path.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Writes `image` as the OpenEXR file `dir/name`; returns its path.
fn exr(dir: &Path, name: &str, image: &Image) -> PathBuf {
    let path = dir.join(name);
    write_exr(&path, image).unwrap();
    path
}

/// `small_map()` as a whole OpenEXR file (left in `dir` as whole.exr).
fn exr_bytes(dir: &Path) -> Vec<u8> {
    std::fs::read(exr(dir, "whole.exr", &small_map())).unwrap()
}

/// `small_map()` as a whole Radiance HDR file (left in `dir` as whole.hdr).
fn hdr_bytes(dir: &Path) -> Vec<u8> {
    let path = dir.join("whole.hdr");
    write_hdr(&path, &small_map()).unwrap();
    std::fs::read(path).unwrap()
}

/// `chain4()` as a KTX2 cube of RGBA16F.
fn ktx_bytes() -> Vec<u8> {
    encode_ktx2(&chain4(), OutputFormat::Rgba16Float, &[])
        .unwrap()
        .0
}

/// `chain4()` as a DDS cube of RGBA16F.
fn dds_bytes() -> Vec<u8> {
    encode_dds(&chain4(), OutputFormat::Rgba16Float).unwrap().0
}

/// Six face files `dir/<stem>_<face>.exr` of constant 1, face f `sizes[f]` (width, height);
/// returns their `{face}` pattern.
fn face_files(dir: &Path, stem: &str, sizes: [(u32, u32); 6]) -> PathBuf {
    for (face, (w, h)) in ["px", "nx", "py", "ny", "pz", "nz"].iter().zip(sizes) {
        exr(
            dir,
            &format!("{stem}_{face}.exr"),
            &Image::filled(w, h, [1.0; 4]),
        );
    }
    dir.join(format!("{stem}_{{face}}.exr"))
}

/// Five 5² faces and a 4² −Z, `box_{face}.exr`.
fn box_faces(dir: &Path) -> PathBuf {
    face_files(dir, "box", [(5, 5), (5, 5), (5, 5), (5, 5), (5, 5), (4, 4)])
}

/// A 32×16 OpenEXR with luminance only.
fn luma_exr(dir: &Path) -> PathBuf {
    use exr::prelude::*;
    let path = dir.join("luma.exr");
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
        .to_file(&path)
        .unwrap();
    path
}

#[test]
fn truncated_and_corrupt_files() {
    run_cases(
        "truncated",
        &[
            Case {
                name: "an EXR cut in half",
                input: |dir| {
                    let b = exr_bytes(dir);
                    put(dir, "half.exr", &b[..b.len() / 2])
                },
                flags: &[],
                needles: &["cannot read", "half.exr"],
            },
            Case {
                name: "an EXR header cut short",
                input: |dir| put(dir, "header.exr", &exr_bytes(dir)[..40]),
                flags: &[],
                needles: &["cannot read", "header.exr"],
            },
            Case {
                name: "an EXR magic, then noise",
                input: |dir| {
                    let mut b = exr_bytes(dir)[..8].to_vec();
                    b.extend((0..400u32).map(|i| (i * 37 % 251) as u8));
                    put(dir, "corrupt.exr", &b)
                },
                flags: &[],
                needles: &["cannot read", "corrupt.exr"],
            },
            Case {
                name: "an empty EXR",
                input: |dir| put(dir, "empty.exr", &[]),
                flags: &[],
                needles: &["cannot read", "empty.exr"],
            },
            Case {
                name: "a Radiance file cut in half",
                input: |dir| {
                    let b = hdr_bytes(dir);
                    put(dir, "half.hdr", &b[..b.len() / 2])
                },
                flags: &[],
                needles: &["cannot read", "half.hdr"],
            },
            Case {
                name: "a Radiance header cut short",
                input: |dir| put(dir, "header.hdr", &hdr_bytes(dir)[..20]),
                flags: &[],
                needles: &["cannot read", "Radiance"],
            },
            Case {
                name: "a KTX2 cut in half",
                input: |dir| {
                    let b = ktx_bytes();
                    put(dir, "half.ktx2", &b[..b.len() / 2])
                },
                flags: &[],
                needles: &["cannot read", "not a valid KTX2 file"],
            },
            Case {
                name: "a DDS 8 bytes short",
                input: |dir| {
                    let b = dds_bytes();
                    put(dir, "short.dds", &b[..b.len() - 8])
                },
                flags: &[],
                needles: &["cannot read", "truncated"],
            },
            Case {
                name: "a DDS header cut short",
                input: |dir| put(dir, "header.dds", &dds_bytes()[..60]),
                flags: &[],
                needles: &["cannot read", "not a valid DDS file"],
            },
            Case {
                name: "no known format",
                input: |dir| put(dir, "noise.bin", b"neither fish nor fowl"),
                flags: &[],
                needles: &["not an OpenEXR, Radiance HDR, KTX2 or DDS file"],
            },
            Case {
                name: "a missing file",
                input: |dir| dir.join("missing.exr"),
                flags: &[],
                needles: &["cannot read", "missing.exr"],
            },
        ],
    );
}

#[test]
fn zero_and_mismatched_sizes() {
    run_cases(
        "sizes",
        &[
            Case {
                name: "a Radiance file that declares a 0×0 image",
                input: |dir| {
                    let header = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n";
                    put(dir, "zero.hdr", header)
                },
                flags: &[],
                needles: &["cannot read", "zero.hdr"],
            },
            Case {
                name: "a KTX2 cube of zero width",
                input: |dir| put(dir, "zero.ktx2", &patched(&ktx_bytes(), 20, 0)),
                flags: &[],
                needles: &["cannot read", "zero pixel width"],
            },
            Case {
                name: "a KTX2 whose header says 5×5 faces over the data of 4×4 ones",
                input: |dir| {
                    put(
                        dir,
                        "lying.ktx2",
                        &patched(&patched(&ktx_bytes(), 20, 5), 24, 5),
                    )
                },
                flags: &[],
                needles: &["level 0 holds 768 bytes, but six 5×5 rgba16f faces are 1200"],
            },
            Case {
                name: "--size 0",
                input: |dir| exr(dir, "map.exr", &small_map()),
                flags: &["--size", "0"],
                needles: &["--size must be at least 1"],
            },
            Case {
                name: "six face files, one of another size",
                input: box_faces,
                flags: &[],
                needles: &[
                    "face -Z",
                    "box_nz.exr",
                    "is 4×4",
                    "5×5",
                    "all six faces must be one size",
                ],
            },
            Case {
                name: "six face files, one missing",
                input: |dir| {
                    let pattern = box_faces(dir);
                    std::fs::remove_file(dir.join("box_py.exr")).unwrap();
                    pattern
                },
                flags: &[],
                needles: &["cannot read", "box_py.exr"],
            },
            Case {
                name: "--size on an input that is already a cube",
                input: |dir| exr(dir, "cross.exr", &Image::filled(16, 12, [1.0; 4])),
                flags: &["--size", "8"],
                needles: &[
                    "--size 8 asks for resampling",
                    "horizontal-cross of 4² faces",
                ],
            },
        ],
    );
}

#[test]
fn unsupported_channels_and_formats() {
    run_cases(
        "channels",
        &[
            Case {
                name: "an EXR with luminance only",
                input: luma_exr,
                flags: &[],
                needles: &[
                    "cannot read",
                    "no layer has R, G and B channels",
                    "channels present: Y",
                ],
            },
            Case {
                name: "a KTX2 of 8-bit RGBA (vkFormat 37)",
                input: |dir| put(dir, "rgba8.ktx2", &patched(&ktx_bytes(), 12, 37)),
                flags: &[],
                needles: &[
                    "texel format R8G8B8A8_UNORM is not supported",
                    "RGBA16F, RGBA32F",
                ],
            },
            Case {
                name: "a DDS of BC7 (DXGI 98)",
                input: |dir| put(dir, "bc7.dds", &patched(&dds_bytes(), 128, 98)),
                flags: &[],
                needles: &["is not supported", "BC7"],
            },
        ],
    );
}

#[test]
fn non_square_faces_and_unknown_shapes() {
    run_cases(
        "non-square",
        &[
            Case {
                name: "a 10×7 image",
                input: |dir| exr(dir, "odd.exr", &Image::filled(10, 7, [1.0; 4])),
                flags: &[],
                needles: &[
                    "input is 10×7",
                    "2:1 lat-long",
                    "4:3 horizontal cross",
                    "3:4 vertical cross",
                    "6:1",
                    "1:6",
                ],
            },
            Case {
                name: "a 100×60 image as a horizontal cross",
                input: |dir| exr(dir, "wide.exr", &Image::filled(100, 60, [1.0; 4])),
                flags: &["--layout", "horizontal-cross"],
                needles: &["input is 100×60", "faces would be 25×20", "square"],
            },
            Case {
                name: "a 100×60 image as a vertical strip",
                input: |dir| exr(dir, "wide.exr", &Image::filled(100, 60, [1.0; 4])),
                flags: &["--layout", "vertical-strip"],
                needles: &[
                    "input is 100×60",
                    "1:6 vertical strip",
                    "faces would be 100×10",
                ],
            },
            Case {
                name: "six 5×4 face files",
                input: |dir| face_files(dir, "flat", [(5, 4); 6]),
                flags: &[],
                needles: &["face +X", "flat_px.exr", "is 5×4", "must be square"],
            },
            Case {
                name: "a KTX2 of 4×2 faces",
                input: |dir| put(dir, "tall.ktx2", &patched(&ktx_bytes(), 24, 2)),
                flags: &[],
                needles: &["faces are 4×2", "must be square"],
            },
            Case {
                name: "a KTX2 of one face",
                input: |dir| put(dir, "flat.ktx2", &patched(&ktx_bytes(), 36, 1)),
                flags: &[],
                needles: &["not a cube map"],
            },
            Case {
                name: "a DDS of 4×2 faces",
                input: |dir| put(dir, "tall.dds", &patched(&dds_bytes(), 12, 2)),
                flags: &[],
                needles: &["faces are 4×2", "must be square"],
            },
            Case {
                name: "a DDS without the cube flags",
                input: |dir| {
                    let bytes = patched(&patched(&dds_bytes(), 136, 0), 112, 0);
                    put(dir, "flat.dds", &bytes)
                },
                flags: &[],
                needles: &["not a cube map"],
            },
        ],
    );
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
        let what = format!("{args:?}");
        let failure = run_fails(&what, cubefilter().arg("bake").args(&args));
        let stderr = &failure.stderr;
        assert_eq!(failure.code, Some(1), "{what}: {stderr}");
        assert!(
            stderr.contains("cannot write") && stderr.contains("a-file"),
            "{what}: {stderr}"
        );
        only_blocker(&out);
    }

    // The output path is an existing directory: the cube is staged, the rename fails, and
    // neither the staged cube nor the staged report is left behind.
    let taken = out.join("taken.ktx2");
    std::fs::create_dir_all(&taken).unwrap();
    let failure = run_fails(
        "an output path that is a directory",
        cubefilter().args(["bake", s(&map), "--backend", "cpu", "-o", s(&taken)]),
    );
    let stderr = &failure.stderr;
    assert_eq!(failure.code, Some(1), "{stderr}");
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
    std::fs::write(&ktx, ktx_bytes()).unwrap();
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
        let what = format!("{args:?}");
        let failure = run_fails(&what, cubefilter().arg("bake").args(&args));
        let stderr = &failure.stderr;
        // clap's own usage errors exit with 2, ours with 1.
        assert!(
            matches!(failure.code, Some(1) | Some(2)),
            "{what}: {stderr}"
        );
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{what}: {needle:?} not in {stderr}"
            );
        }
        assert_eq!(files_in(&out), Vec::<String>::new(), "{what}");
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
    let failure = run_fails(
        "a batch with one bad input",
        cubefilter().args([
            "bake",
            s(&good),
            s(&bad),
            s(&also_good),
            "--out-dir",
            s(&out),
            "--format",
            "rgb9e5",
        ]),
    );
    let (stderr, stdout) = (&failure.stderr, &failure.stdout);
    assert_eq!(failure.code, Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.exr") && stderr.contains("cannot read"),
        "{stderr}"
    );
    assert!(stderr.contains("1 of 3 inputs failed"), "{stderr}");
    assert!(stdout.contains("baked 2 of 3 inputs"), "{stdout}");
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

/// `hdr_bytes` with its first scanline's run-length marker claiming 33 pixels, not 32.
fn hdr_wrong_run_width(dir: &Path) -> Vec<u8> {
    let mut b = hdr_bytes(dir);
    let at = b.windows(4).position(|w| w == [2, 2, 0, 32]).unwrap();
    b[at + 3] = 33;
    b
}

/// Issue 13 item 7: headers that contradict the data, each once baked or slow to refuse.
/// DDS bytes: dwHeight 12, dwWidth 16, dwMipMapCount 28, dwCaps2 112 (cube: 0xFE00), DX10
/// dimension 132.
#[test]
fn headers_that_contradict_the_data() {
    run_cases(
        "contradictions",
        &[
            Case {
                name: "a KTX2 whose level 0 offset points into its header",
                input: |dir| put(dir, "inside.ktx2", &patched(&ktx_bytes(), 80, 8)),
                flags: &[],
                needles: &["cannot read", "level 0's data starts at byte 8"],
            },
            Case {
                // The DFD follows the 3-level index at 152: total size, block header, 4 bytes.
                name: "a KTX2 whose DFD says texel blocks of 256 (a panic in ktx2 0.5)",
                input: |dir| put(dir, "dfd.ktx2", &patched(&ktx_bytes(), 168, 0xFF)),
                flags: &[],
                needles: &["cannot read", "corrupt data format descriptor"],
            },
            Case {
                name: "a DDS whose header says 1×1 over 4² faces",
                input: |dir| {
                    let b = [(12, 1), (16, 1), (28, 1)]
                        .iter()
                        .fold(dds_bytes(), |b, &(at, v)| patched(&b, at, v));
                    put(dir, "small.dds", &b)
                },
                flags: &[],
                needles: &["cannot read", "trailing data", "six 1×1 faces"],
            },
            Case {
                name: "a DDS marked as a volume texture (DDSCAPS2_VOLUME)",
                input: |dir| {
                    put(
                        dir,
                        "vol.dds",
                        &patched(&dds_bytes(), 112, 0x20_0000 | 0xFE00),
                    )
                },
                flags: &[],
                needles: &["cannot read", "a volume texture"],
            },
            Case {
                name: "a DDS whose DX10 header says 3D",
                input: |dir| put(dir, "dim.dds", &patched(&dds_bytes(), 132, 4)),
                flags: &[],
                needles: &["cannot read", "a volume texture"],
            },
            Case {
                name: "a DDS of 0xFFFFFFFF mip levels",
                input: |dir| put(dir, "mips.dds", &patched(&dds_bytes(), 28, u32::MAX)),
                flags: &[],
                needles: &["4294967295 mip levels", "at most 3"],
            },
            Case {
                name: "a Radiance file whose run-length width disagrees with its header",
                input: |dir| put(dir, "rle.hdr", &hdr_wrong_run_width(dir)),
                flags: &[],
                needles: &["cannot read", "33 pixels wide", "header says 32"],
            },
        ],
    );
}
