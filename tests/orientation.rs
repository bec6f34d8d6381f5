//! Orientation: a cube that encodes each texel's direction, and one that encodes its face id,
//! round-trip through every input layout (lat-long in every convention, crosses, strips, six
//! face files, KTX2 and DDS cubes) and every output (KTX2, DDS, EXR in every layout, PNG);
//! and the GPU samples a written cube with wgpu's own cube sampling, the hardware being the
//! arbiter of the convention, and finds the value of the direction it asked for.

mod common;

use std::path::{Path, PathBuf};

use cubefilter::geometry::cube::{direction_to_face, normalize, texel_direction, FACES};
use cubefilter::io::{
    self, cube_to_image, decode_texels, encode_dds, encode_ktx2, image_to_cube,
    latlong_to_cube_with, read_exr_levels, write_exr, write_hdr, Image, LatLongConvention, Layout,
    OutputFormat,
};
use cubefilter::job::{self, LoadOptions, OutputOptions};
use cubefilter::{CubeLevel, Cubemap};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("orientation")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 1 + the texel's unit direction: positive, so that sanitizing (negatives → 0) leaves it be.
fn encode_direction(d: [f64; 3]) -> [f32; 4] {
    [
        (1.0 + d[0]) as f32,
        (1.0 + d[1]) as f32,
        (1.0 + d[2]) as f32,
        1.0,
    ]
}

fn decode_direction(t: [f32; 4]) -> [f64; 3] {
    [t[0] as f64 - 1.0, t[1] as f64 - 1.0, t[2] as f64 - 1.0]
}

fn direction_cube(n: u32) -> CubeLevel {
    CubeLevel::from_fn(n, |face, x, y| {
        encode_direction(texel_direction(face, x, y, n))
    })
}

/// Face id, x and y of every texel: a misplaced, flipped or rotated tile shows at once.
fn face_id_cube(n: u32) -> CubeLevel {
    CubeLevel::from_fn(n, |face, x, y| [face as f32, x as f32, y as f32, 1.0])
}

fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (a, b) = (normalize(a), normalize(b));
    let c2: f64 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
    2.0 * (c2.sqrt() / 2.0).asin()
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
        for face in 0..FACES {
            let image = Image {
                width: n,
                height: n,
                pixels: cube.face(face).to_vec(),
            };
            let path = dir.join(format!("sky_{}.{ext}", names[face]));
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
            for face in 0..FACES {
                for y in 0..n {
                    for x in 0..n {
                        let t = faces_of_level[k][face][(y * n + x) as usize];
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
        assert_eq!(png.dimensions(), (cols * n, rows * n));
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
            png.get_pixel(col * n + px, row * n + py).0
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

/// Uploads level 0 of a written file into a wgpu cube texture and samples it with
/// `textureSampleLevel` (nearest) at `directions`, on the shared test device.
fn sample_on_gpu(
    gpu: &cubefilter::gpu::Gpu,
    face_size: u32,
    rgba32f_faces: &[u8],
    directions: &[[f32; 4]],
) -> Vec<[f32; 4]> {
    use wgpu::util::DeviceExt;
    let (device, queue) = (&gpu.device, &gpu.queue);
    let n = face_size;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cubefilter.test.orientation.cube"),
        size: wgpu::Extent3d {
            width: n,
            height: n,
            depth_or_array_layers: 6,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    // Array layers 0..6 are the faces +X −X +Y −Y +Z −Z (WebGPU, Vulkan, D3D agree).
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        rgba32f_faces,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(16 * n),
            rows_per_image: Some(n),
        },
        wgpu::Extent3d {
            width: n,
            height: n,
            depth_or_array_layers: 6,
        },
    );
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("cubefilter.test.orientation.cube_view"),
        dimension: Some(wgpu::TextureViewDimension::Cube),
        ..Default::default()
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("cubefilter.test.orientation.nearest"),
        ..Default::default() // nearest, clamp to edge
    });
    let dirs = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("cubefilter.test.orientation.directions"),
        contents: bytemuck::cast_slice(directions),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_size = (directions.len() * 16) as u64;
    let out = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cubefilter.test.orientation.samples"),
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("cubefilter.test.orientation.layout"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::Cube,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 3,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: false },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
        ],
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("cubefilter.test.orientation.wgsl"),
        source: wgpu::ShaderSource::Wgsl(
            r#"
@group(0) @binding(0) var cube: texture_cube<f32>;
@group(0) @binding(1) var nearest: sampler;
@group(0) @binding(2) var<storage, read> directions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> samples: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= arrayLength(&directions)) {
        return;
    }
    samples[id.x] = textureSampleLevel(cube, nearest, directions[id.x].xyz, 0.0);
}
"#
            .into(),
        ),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("cubefilter.test.orientation.pipeline_layout"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("cubefilter.test.orientation.sample"),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cubefilter.test.orientation.bind_group"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: dirs.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: out.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("cubefilter.test.orientation"),
    });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("cubefilter.test.orientation.sample"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((directions.len() as u32).div_ceil(64), 1, 1);
    }
    queue.submit([encoder.finish()]);
    let bytes = cubefilter::gpu::readback::read_buffer(device, queue, &out, out_size).unwrap();
    bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).to_vec()
}

/// Deterministic directions spread over the sphere.
fn spread_directions(count: usize) -> Vec<[f64; 3]> {
    (0..count)
        .map(|i| {
            let u = common::hash01(2 * i as u64 + 1);
            let v = common::hash01(2 * i as u64 + 2);
            let z = 2.0 * u - 1.0;
            let r = (1.0 - z * z).sqrt();
            let phi = 2.0 * std::f64::consts::PI * v;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

#[test]
fn gpu_cube_sampling_finds_the_direction_it_asked_for() {
    let Some(gpu) = common::gpu() else { return };
    let dir = scratch("gpu");
    let n = 16;

    // The direction cube comes through the real input path: a lat-long map of directions.
    let (w, h) = (512u32, 256u32);
    let mut map = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let d = LatLongConvention::Gltf
                .direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            map.set(x, y, encode_direction(d));
        }
    }
    let map_path = dir.join("directions.exr");
    write_exr(&map_path, &map).unwrap();
    let opts = LoadOptions {
        face_size: Some(n),
        ..LoadOptions::default()
    };
    let (from_latlong, _) = job::load_input_with(&map_path, &opts).unwrap();

    for (name, level) in [("from-latlong", from_latlong), ("face-id", face_id_cube(n))] {
        for ext in ["ktx2", "dds"] {
            let path = dir.join(format!("{name}.{ext}"));
            let out = OutputOptions {
                format: OutputFormat::Rgba32Float,
                ..OutputOptions::default()
            };
            let (staged, _) =
                job::output::stage_outputs(&path, &Cubemap::from_level(level.clone()), &out)
                    .unwrap();
            io::commit_all(staged).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            // Level 0's six faces, as a loader would upload them.
            let faces: Vec<u8> = if ext == "ktx2" {
                ktx2::Reader::new(&bytes[..])
                    .unwrap()
                    .levels()
                    .next()
                    .unwrap()
                    .data
                    .to_vec()
            } else {
                let dds = ddsfile::Dds::read(&bytes[..]).unwrap();
                (0..6)
                    .flat_map(|f| dds.get_data(f).unwrap().to_vec())
                    .collect()
            };
            let what = format!("{name} {ext}");

            // 1. At every texel centre, nearest sampling returns exactly that texel.
            let mut centres = Vec::new();
            for face in 0..FACES {
                for y in 0..n {
                    for x in 0..n {
                        let d = texel_direction(face, x, y, n);
                        centres.push([d[0] as f32, d[1] as f32, d[2] as f32, 0.0]);
                    }
                }
            }
            let got = sample_on_gpu(gpu, n, &faces, &centres);
            for (i, (g, want)) in got.iter().zip(&level.texels).enumerate() {
                let (face, rest) = (i / (n * n) as usize, i % (n * n) as usize);
                assert_eq!(
                    g,
                    want,
                    "{what}: the GPU sampled face {face} texel ({}, {}) and got another texel",
                    rest % n as usize,
                    rest / n as usize
                );
            }

            // 2. At directions anywhere, the value found is that of the direction asked for:
            // within a texel of it (direction cube) or on its face (face-id cube).
            let directions = spread_directions(2000);
            let queries: Vec<[f32; 4]> = directions
                .iter()
                .map(|d| [d[0] as f32, d[1] as f32, d[2] as f32, 0.0])
                .collect();
            let got = sample_on_gpu(gpu, n, &faces, &queries);
            let texel_angle = 2.0 / n as f64; // a texel's width at a face centre, in radians
            for (d, g) in directions.iter().zip(&got) {
                if name == "face-id" {
                    let (face, a, b) = direction_to_face(*d);
                    // Ties on the edges may go either way; stay a hair inside.
                    if a.abs().max(b.abs()) < 0.999 {
                        assert_eq!(g[0], face as f32, "{what}: direction {d:?}");
                    }
                } else {
                    let error = angle_between(decode_direction(*g), *d);
                    assert!(
                        error < 1.5 * texel_angle,
                        "{what}: direction {d:?} found {g:?} ({error} rad off)"
                    );
                }
            }
        }
    }
}
