//! Orientation: a cube that encodes each texel's direction, and one that encodes its face id,
//! round-trip through every input layout (lat-long in every convention, crosses, strips, six
//! face files, KTX2 and DDS cubes) and every output (KTX2, DDS, EXR in every layout, PNG).
//! How the GPU's own cube sampling sees a written cube is in orientation_gpu.rs.

mod common;

use std::path::Path;

use cubefilter::geometry::cube::{direction_to_face, texel_direction, FACES};
use cubefilter::io::{
    self, cube_to_image, decode_texels, encode_dds, encode_ktx2, image_to_cube,
    latlong_to_cube_with, read_exr_levels, write_exr, write_hdr, Image, LatLongConvention, Layout,
    OutputFormat,
};
use cubefilter::job::{self, LoadOptions, OutputOptions};
use cubefilter::{CubeLevel, Cubemap};

use common::{angle_between, decode_direction, encode_direction, face_id_cube, scratch};

fn direction_cube(n: u32) -> CubeLevel {
    CubeLevel::from_fn(n, |face, x, y| {
        encode_direction(texel_direction(face, x, y, n))
    })
}

fn load(path: &Path, opts: &LoadOptions) -> CubeLevel {
    job::load_input_with(path, opts)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .0
}

#[test]
fn tiled_images_round_trip_through_every_input_layout() {
    let dir = scratch("tiled-inputs");
    for n in [1u32, 4, 5] {
        for (name, cube) in [("dir", direction_cube(n)), ("id", face_id_cube(n))] {
            for layout in Layout::ALL.into_iter().filter(|l| l.grid().is_some()) {
                let image = cube_to_image(&cube, layout, LatLongConvention::Gltf);
                // EXR keeps f32 exactly; the layout is detected from the shape, or forced.
                let exr = dir.join(format!("{name}-{n}-{}.exr", layout.name()));
                write_exr(&exr, &image).unwrap();
                let detected = load(&exr, &LoadOptions::default());
                assert_eq!(detected, cube, "{name} {n}² {layout:?} (detected)");
                let forced = LoadOptions {
                    layout: Some(layout),
                    ..LoadOptions::default()
                };
                assert_eq!(load(&exr, &forced), cube, "{name} {n}² {layout:?} (forced)");
                // Radiance RGBE keeps 8 bits of mantissa against the largest channel.
                let hdr = dir.join(format!("{name}-{n}-{}.hdr", layout.name()));
                write_hdr(&hdr, &image).unwrap();
                let from_hdr = load(&hdr, &LoadOptions::default());
                for (a, b) in from_hdr.texels.iter().zip(&cube.texels) {
                    let largest = b[0].max(b[1]).max(b[2]);
                    for c in 0..3 {
                        assert!(
                            (a[c] - b[c]).abs() <= largest / 128.0,
                            "{name} {n}² {layout:?} .hdr: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn latlong_maps_in_every_convention_give_the_same_cube() {
    let dir = scratch("latlong-inputs");
    let (w, h) = (256u32, 128u32);
    let n = 8;
    for convention in LatLongConvention::ALL {
        let mut directions = Image::new(w, h);
        let mut faces = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let d =
                    convention.direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                directions.set(x, y, encode_direction(d));
                faces.set(x, y, [direction_to_face(d).0 as f32, 0.0, 0.0, 1.0]);
            }
        }
        let dir_path = dir.join(format!("dir-{}.exr", convention.name()));
        let id_path = dir.join(format!("id-{}.hdr", convention.name()));
        write_exr(&dir_path, &directions).unwrap();
        write_hdr(&id_path, &faces).unwrap();
        let opts = LoadOptions {
            face_size: Some(n),
            latlong_convention: convention,
            ..LoadOptions::default()
        };
        let (cube, report) = job::load_input_with(&dir_path, &opts).unwrap();
        assert_eq!(report.layout, "latlong");
        assert_eq!(report.latlong_convention, Some(convention.name()));
        let mut worst = 0.0f64;
        for face in 0..FACES {
            for y in 0..n {
                for x in 0..n {
                    let got = decode_direction(cube.get(face, x, y));
                    worst = worst.max(angle_between(got, texel_direction(face, x, y, n)));
                }
            }
        }
        assert!(
            worst < 0.05,
            "{convention:?}: worst direction error {worst} rad"
        );

        // Face ids: every texel off the face borders lies wholly inside its own face.
        let ids = load(&id_path, &opts);
        for face in 0..FACES {
            for y in 1..n - 1 {
                for x in 1..n - 1 {
                    let id = ids.get(face, x, y)[0];
                    assert!(
                        (id - face as f32).abs() < 0.05,
                        "{convention:?} face {face} ({x}, {y}): id {id}"
                    );
                }
            }
        }

        // Read in the wrong convention, the same map is a quarter turn (or more) off.
        let wrong = LoadOptions {
            latlong_convention: if convention == LatLongConvention::Gltf {
                LatLongConvention::U0NegZ
            } else {
                LatLongConvention::Gltf
            },
            ..opts.clone()
        };
        let off = load(&dir_path, &wrong);
        let d = decode_direction(off.get(4, n / 2, n / 2));
        assert!(angle_between(d, [0.0, 0.0, 1.0]) > 1.0, "{convention:?}");
    }
}

#[test]
fn six_face_files_round_trip() {
    let dir = scratch("faces");
    let n = 5;
    for (names, ext) in [
        (job::input::DEFAULT_FACE_NAMES.map(String::from), "exr"),
        (
            ["right", "left", "top", "bottom", "front", "back"].map(String::from),
            "hdr",
        ),
    ] {
        let cube = face_id_cube(n);
        for (face, name) in names.iter().enumerate() {
            let image = Image {
                width: n,
                height: n,
                pixels: cube.face(face).to_vec(),
            };
            let path = dir.join(format!("sky_{name}.{ext}"));
            if ext == "exr" {
                write_exr(&path, &image).unwrap();
            } else {
                write_hdr(&path, &image).unwrap();
            }
        }
        let pattern = dir.join(format!("sky_{{face}}.{ext}"));
        let opts = LoadOptions {
            face_names: names.clone(),
            ..LoadOptions::default()
        };
        let (back, report) = job::load_input_with(&pattern, &opts).unwrap();
        assert_eq!(back, cube, "{names:?}");
        assert_eq!(report.layout, "faces");
        assert_eq!(report.face_files.len(), 6);
        assert!(report.face_files[4].ends_with(&format!("sky_{}.{ext}", names[4])));
    }
}

#[test]
fn ktx2_and_dds_cubes_round_trip_as_inputs() {
    let dir = scratch("cube-inputs");
    for n in [1u32, 6] {
        for (name, cube) in [("dir", direction_cube(n)), ("id", face_id_cube(n))] {
            let chain = Cubemap::from_level(cube.clone());
            for format in [OutputFormat::Rgba32Float, OutputFormat::Rgba16Float] {
                let ktx = dir.join(format!("{name}-{n}-{}.ktx2", format.name()));
                std::fs::write(&ktx, encode_ktx2(&chain, format, &[]).unwrap().0).unwrap();
                let dds = dir.join(format!("{name}-{n}-{}.dds", format.name()));
                std::fs::write(&dds, encode_dds(&chain, format).unwrap().0).unwrap();
                for path in [&ktx, &dds] {
                    let (back, report) =
                        job::load_input_with(path, &LoadOptions::default()).unwrap();
                    assert_eq!(report.layout, "cube");
                    if format == OutputFormat::Rgba32Float || name == "id" {
                        assert_eq!(back, cube, "{}", path.display());
                    } else {
                        for (a, b) in back.texels.iter().zip(&cube.texels) {
                            for c in 0..3 {
                                assert!((a[c] - b[c]).abs() <= 1e-3, "{}", path.display());
                            }
                        }
                    }
                }
            }
        }
    }
}

/// A chain of face-id levels (8, 4, 2, 1), so that every level's orientation is checked.
fn face_id_chain() -> Cubemap {
    Cubemap {
        levels: [8u32, 4, 2, 1].iter().map(|&n| face_id_cube(n)).collect(),
    }
}

#[test]
fn ktx2_and_dds_outputs_store_faces_in_order_rows_from_the_top() {
    let dir = scratch("cube-outputs");
    let cube = face_id_chain();
    for (ext, format) in [
        ("ktx2", OutputFormat::Rgba32Float),
        ("ktx2", OutputFormat::Rgb9e5),
        ("dds", OutputFormat::Rgba16Float),
        ("dds", OutputFormat::B10g11r11),
    ] {
        let path = dir.join(format!("id-{}.{ext}", format.name()));
        let opts = OutputOptions {
            format,
            ..OutputOptions::default()
        };
        let (staged, report) = job::output::stage_outputs(&path, &cube, &opts).unwrap();
        io::commit_all(staged).unwrap();
        assert_eq!(report.format, format.name());
        let bytes = std::fs::read(&path).unwrap();
        // Level data per face, as an engine's loader would cut it.
        let mut faces_of_level: Vec<Vec<Vec<[f32; 4]>>> = vec![vec![]; cube.levels.len()];
        if ext == "ktx2" {
            let reader = ktx2::Reader::new(&bytes[..]).unwrap();
            for (k, level) in reader.levels().enumerate() {
                let texels = decode_texels(level.data, format);
                let n2 = texels.len() / 6;
                faces_of_level[k] = texels.chunks(n2).map(<[_]>::to_vec).collect();
            }
        } else {
            let dds = ddsfile::Dds::read(&bytes[..]).unwrap();
            for face in 0..6 {
                let data = dds.get_data(face).unwrap();
                let mut at = 0;
                for (k, level) in cube.levels.iter().enumerate() {
                    let len = (level.face_size * level.face_size) as usize * format.texel_bytes();
                    faces_of_level[k].push(decode_texels(&data[at..at + len], format));
                    at += len;
                }
            }
        }
        for (k, level) in cube.levels.iter().enumerate() {
            let n = level.face_size;
            let faces = &faces_of_level[k];
            assert_eq!(faces.len(), FACES, "{ext} {format:?} level {k}: faces");
            for (face, texels) in faces.iter().enumerate() {
                for y in 0..n {
                    for x in 0..n {
                        let t = texels[(y * n + x) as usize];
                        assert_eq!(
                            [t[0], t[1], t[2]],
                            [face as f32, x as f32, y as f32],
                            "{ext} {format:?} level {k} face {face} ({x}, {y})"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn exr_outputs_round_trip_in_every_layout() {
    let dir = scratch("exr-outputs");
    let cube = face_id_chain();
    for layout in Layout::ALL.into_iter().filter(|l| l.grid().is_some()) {
        let path = dir.join(format!("id-{}.exr", layout.name()));
        let opts = OutputOptions {
            image_layout: layout,
            ..OutputOptions::default()
        };
        let (staged, report) = job::output::stage_outputs(&path, &cube, &opts).unwrap();
        io::commit_all(staged).unwrap();
        assert_eq!(report.layout, Some(layout.name()));
        let images = read_exr_levels(&path).unwrap();
        assert_eq!(images.len(), 4);
        for (k, image) in images.iter().enumerate() {
            assert_eq!(
                (image.width, image.height),
                layout.image_size(cube.levels[k].face_size)
            );
            assert_eq!(
                image_to_cube(image, layout).unwrap(),
                cube.levels[k],
                "{layout:?} {k}"
            );
        }
    }
    // Lat-long outputs: each pixel shows its own direction, in every convention, and reads
    // back as the cube it came from.
    let n = 16;
    let directions = Cubemap::from_level(direction_cube(n));
    for convention in LatLongConvention::ALL {
        let path = dir.join(format!("dir-latlong-{}.exr", convention.name()));
        let opts = OutputOptions {
            image_layout: Layout::LatLong,
            latlong_convention: convention,
            ..OutputOptions::default()
        };
        let (staged, _) = job::output::stage_outputs(&path, &directions, &opts).unwrap();
        io::commit_all(staged).unwrap();
        let map = &read_exr_levels(&path).unwrap()[0];
        assert_eq!((map.width, map.height), (4 * n, 2 * n));
        for y in (0..2 * n).step_by(3) {
            for x in (0..4 * n).step_by(5) {
                let want = convention.direction(
                    (x as f64 + 0.5) / map.width as f64,
                    (y as f64 + 0.5) / map.height as f64,
                );
                let got = decode_direction(map.get(x, y));
                assert!(angle_between(got, want) < 0.1, "{convention:?} ({x}, {y})");
            }
        }
        let back = latlong_to_cube_with(map, n, convention);
        for face in 0..FACES {
            let d = decode_direction(back.get(face, n / 2, n / 3));
            assert!(
                angle_between(d, texel_direction(face, n / 2, n / 3, n)) < 0.05,
                "{convention:?} face {face}"
            );
        }
    }
}

#[test]
fn png_previews_show_each_face_in_its_tile() {
    let dir = scratch("png");
    let n = 4;
    // Brightness grows with the face and, within a face, to the right: a tile that is
    // misplaced, mirrored or (for the vertical cross's −Z) not rotated shows.
    let cube = Cubemap::from_level(CubeLevel::from_fn(n, |face, x, _| {
        let v = 1.0 + 8.0 * face as f32 + x as f32;
        [v, v, v, 1.0]
    }));
    for layout in [
        Layout::HorizontalCross,
        Layout::VerticalCross,
        Layout::HorizontalStrip,
    ] {
        let path = dir.join(format!("id-{}.ktx2", layout.name()));
        let opts = OutputOptions {
            image_layout: layout,
            png: true,
            ..OutputOptions::default()
        };
        let (staged, report) = job::output::stage_outputs(&path, &cube, &opts).unwrap();
        io::commit_all(staged).unwrap();
        assert_eq!(report.previews.len(), 1);
        let png = image::open(job::output::preview_path(&path, 0))
            .unwrap()
            .to_rgba8();
        let (cols, rows) = layout.grid().unwrap();
        // Enlarged by a whole factor, above a caption strip (tests/preview.rs checks it).
        let s = cubefilter::pictures::level::enlargement(cols * n, rows * n);
        assert_eq!(png.width(), cols * n * s);
        assert!(png.height() > rows * n * s);
        // Where each face's texel (x, 0) lands, through the documented tile table.
        let tile_of = |face: usize| -> (u32, u32, bool) {
            let (col, row) = match layout {
                Layout::HorizontalCross => [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)][face],
                Layout::VerticalCross => [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (1, 3)][face],
                _ => (face as u32, 0),
            };
            (col, row, layout == Layout::VerticalCross && face == 5)
        };
        let grey = |face: usize, x: u32| {
            let (col, row, rotated) = tile_of(face);
            let (px, py) = if rotated { (n - 1 - x, n - 1) } else { (x, 0) };
            png.get_pixel((col * n + px) * s, (row * n + py) * s).0
        };
        let mut previous = 0u8;
        for face in 0..FACES {
            for x in 0..n {
                let p = grey(face, x);
                assert_eq!(p[3], 255, "{layout:?} face {face}");
                assert!(
                    p[0] > previous,
                    "{layout:?}: face {face} x {x} is not brighter"
                );
                previous = p[0];
            }
        }
        if layout != Layout::HorizontalStrip {
            assert_eq!(
                png.get_pixel(0, 0).0[3],
                0,
                "{layout:?}: unused tiles are transparent"
            );
        }
    }
}
