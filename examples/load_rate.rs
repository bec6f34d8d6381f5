//! How fast the adapter loads source texels three ways: from a storage buffer (`src[i]`), from
//! a sampled texture (`textureLoad` with a mip level) and from a read-only storage texture
//! (`textureLoad` of its one level), with the same indices and arithmetic, as the gather's
//! inner loop reads its source (src/gpu/source_texture.rs says why the gather reads storage
//! textures).
//!
//! `cargo run --release --example load_rate` prints, per way, the time of 2.7e8 divergent vec4
//! loads (neighbouring invocations read neighbouring texels of a 256²×6 RGBA32F level) and
//! loads per second, twice each, alternating. Pipeline compilation is outside the timing.

use wgpu::util::DeviceExt;

/// Face size of the level read.
const N: u32 = 256;
/// Workgroups along x, y and z; each invocation makes 32×32 loads.
const GROUPS: [u32; 3] = [8, 8, 64];

const SHADER: &str = r#"
@group(0) @binding(0) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(1) var tex: texture_2d_array<f32>;
@group(0) @binding(2) var<storage, read_write> dst: array<vec4<f32>>;
@group(0) @binding(3) var image: texture_storage_2d_array<rgba32float, read>;
// 0: storage buffer, 1: texture, 2: read-only storage texture.
override WAY: u32 = 0u;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) g: vec3<u32>) {
    var s = vec4(0.0);
    let n = 256u;
    let face = g.z % 6u;
    for (var j = 0u; j < 32u; j++) {
        let row = (g.y * 3u + j) % n;
        for (var i = 0u; i < 32u; i++) {
            let col = (g.x * 3u + i) % n;
            if (WAY == 1u) {
                s += textureLoad(tex, vec2(col, row), face, 0);
            } else if (WAY == 2u) {
                s += textureLoad(image, vec2(col, row), face);
            } else {
                s += src[(face * n + row) * n + col];
            }
        }
    }
    dst[(g.z * 64u + g.y) * 64u + g.x] = s;
}
"#;

fn main() {
    pollster::block_on(run());
}

/// What the two pipelines read and write.
struct Resources {
    buffer: wgpu::Buffer,
    view: wgpu::TextureView,
    out: wgpu::Buffer,
}

async fn run() {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions::default())
        .await
        .expect("an adapter");
    println!("adapter: {}", adapter.get_info().name);
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor::default())
        .await
        .expect("a device");
    let r = resources(&device, &queue);
    let invocations = GROUPS.iter().product::<u32>() as u64 * 64;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let pipelines: Vec<(u32, wgpu::ComputePipeline)> = [0, 1, 2]
        .into_iter()
        .map(|way| {
            let constants = [("WAY", way as f64)];
            let p = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: None,
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            });
            (way, p)
        })
        .collect();
    let dispatch = |pipeline: &wgpu::ComputePipeline, groups: [u32; 3]| {
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: r.buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&r.view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: r.out.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&r.view),
                },
            ],
        });
        let started = std::time::Instant::now();
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(groups[0], groups[1], groups[2]);
        }
        let index = queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: None,
            })
            .expect("the dispatch finishes");
        started.elapsed().as_secs_f64()
    };
    // A first dispatch of one workgroup each compiles the pipelines (lavapipe compiles at the
    // first dispatch).
    for (_, p) in &pipelines {
        dispatch(p, [1, 1, 1]);
    }
    let loads = invocations as f64 * 32.0 * 32.0;
    for _ in 0..2 {
        for (way, p) in &pipelines {
            let s = dispatch(p, GROUPS);
            let way = ["storage buffer", "texture", "storage texture"][*way as usize];
            println!(
                "{way:>14}: {:.3e} loads in {:.1} ms, {:.3e} loads/s",
                loads,
                s * 1e3,
                loads / s
            );
        }
    }
}

fn resources(device: &wgpu::Device, queue: &wgpu::Queue) -> Resources {
    let texels = (6 * N * N) as usize;
    let data: Vec<f32> = (0..4 * texels).map(|i| (i % 97) as f32 * 0.01).collect();
    let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&data),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: N,
                height: N,
                depth_or_array_layers: 6,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&data),
    );
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    let out = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: GROUPS.iter().product::<u32>() as u64 * 64 * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    Resources { buffer, view, out }
}
