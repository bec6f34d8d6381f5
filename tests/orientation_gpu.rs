//! Orientation as the hardware sees it: a written cube (KTX2 and DDS, from a lat-long map of
//! directions and from a face-id cube) is uploaded into a wgpu cube texture and sampled with
//! wgpu's own cube sampling, the arbiter of the convention; it must find the value of the
//! direction it asked for. The file-layout round trips are in orientation.rs.

mod common;

use std::path::Path;

use cubefilter::geometry::cube::{direction_to_face, texel_direction, FACES};
use cubefilter::gpu::Gpu;
use cubefilter::io::{self, write_exr, Image, LatLongConvention, OutputFormat};
use cubefilter::job::{self, LoadOptions, OutputOptions};
use cubefilter::{CubeLevel, Cubemap};

use common::{angle_between, decode_direction, encode_direction, face_id_cube, gpu, scratch};

#[test]
fn gpu_cube_sampling_finds_the_direction_it_asked_for() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("gpu");
    let n = 16;
    let from_latlong = direction_cube_through_latlong(&dir, n);
    for (name, level) in [("from-latlong", from_latlong), ("face-id", face_id_cube(n))] {
        for ext in ["ktx2", "dds"] {
            let path = dir.join(format!("{name}.{ext}"));
            let faces = written_level0_faces(&path, &level);
            let what = format!("{name} {ext}");
            assert_texel_centres_sample_their_texels(gpu, &level, &faces, &what);
            assert_directions_find_their_values(gpu, &level, &faces, name == "face-id", &what);
        }
    }
}

/// An n² direction cube that comes through the real input path: a lat-long map of directions
/// written as EXR and loaded.
fn direction_cube_through_latlong(dir: &Path, n: u32) -> CubeLevel {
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
    job::load_input_with(&map_path, &opts).unwrap().0
}

/// Writes `level` as an RGBA32F cube at `path` (KTX2 or DDS by its extension) and returns
/// level 0's six faces as a loader would upload them.
fn written_level0_faces(path: &Path, level: &CubeLevel) -> Vec<u8> {
    let out = OutputOptions {
        format: OutputFormat::Rgba32Float,
        ..OutputOptions::default()
    };
    let (staged, _) =
        job::output::stage_outputs(path, &Cubemap::from_level(level.clone()), &out).unwrap();
    io::commit_all(staged).unwrap();
    let bytes = std::fs::read(path).unwrap();
    if path.extension().is_some_and(|e| e == "ktx2") {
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
    }
}

/// At every texel centre, nearest sampling returns exactly that texel.
fn assert_texel_centres_sample_their_texels(
    gpu: &Gpu,
    level: &CubeLevel,
    faces: &[u8],
    what: &str,
) {
    let n = level.face_size;
    let mut centres = Vec::new();
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                let d = texel_direction(face, x, y, n);
                centres.push([d[0] as f32, d[1] as f32, d[2] as f32, 0.0]);
            }
        }
    }
    let got = sample_on_gpu(gpu, n, faces, &centres);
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
}

/// At directions anywhere, the value found is that of the direction asked for: on its face
/// (a face-id cube, `face_ids`) or within a texel of it (a direction cube).
fn assert_directions_find_their_values(
    gpu: &Gpu,
    level: &CubeLevel,
    faces: &[u8],
    face_ids: bool,
    what: &str,
) {
    let n = level.face_size;
    let directions = spread_directions(2000);
    let queries: Vec<[f32; 4]> = directions
        .iter()
        .map(|d| [d[0] as f32, d[1] as f32, d[2] as f32, 0.0])
        .collect();
    let got = sample_on_gpu(gpu, n, faces, &queries);
    let texel_angle = 2.0 / n as f64; // a texel's width at a face centre, in radians
    for (d, g) in directions.iter().zip(&got) {
        if face_ids {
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

/// Uploads level 0 of a written file into a wgpu cube texture and samples it with
/// `textureSampleLevel` (nearest) at `directions`, on the shared test device.
fn sample_on_gpu(
    gpu: &Gpu,
    face_size: u32,
    rgba32f_faces: &[u8],
    directions: &[[f32; 4]],
) -> Vec<[f32; 4]> {
    use wgpu::util::DeviceExt;
    let (device, queue) = (&gpu.device, &gpu.queue);
    let view = upload_cube(gpu, face_size, rgba32f_faces);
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
    let (layout, pipeline) = sampling_pipeline(device);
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

/// An n² RGBA32F cube texture holding `rgba32f_faces`, and its cube view.
fn upload_cube(gpu: &Gpu, n: u32, rgba32f_faces: &[u8]) -> wgpu::TextureView {
    let size = wgpu::Extent3d {
        width: n,
        height: n,
        depth_or_array_layers: 6,
    };
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cubefilter.test.orientation.cube"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    // Array layers 0..6 are the faces +X −X +Y −Y +Z −Z (WebGPU, Vulkan, D3D agree).
    gpu.queue.write_texture(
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
        size,
    );
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("cubefilter.test.orientation.cube_view"),
        dimension: Some(wgpu::TextureViewDimension::Cube),
        ..Default::default()
    })
}

/// The sampling kernel: one `textureSampleLevel` per direction, and its bind group layout
/// (cube, sampler, directions, samples).
fn sampling_pipeline(device: &wgpu::Device) -> (wgpu::BindGroupLayout, wgpu::ComputePipeline) {
    let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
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
            storage(2, true),
            storage(3, false),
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
    (layout, pipeline)
}
