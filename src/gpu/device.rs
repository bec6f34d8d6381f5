//! Device set-up and the plumbing every pass shares: adapter choice, error scopes, waiting,
//! bind-group helpers and the solid-angle table upload.

use std::time::Duration;

use wgpu::util::DeviceExt;

use crate::geometry::cube;
use crate::{Error, Result};

/// Picks an adapter and opens a device on it, with the adapter's own limits. Without
/// `WGPU_BACKEND` the primary backends (Vulkan, Metal, DX12) are searched first, and GL only
/// where they have no adapter for us: bringing up GL's instance (EGL) alone took 30–40 ms
/// here, beside lavapipe's 40–50 ms for Vulkan.
pub(crate) async fn open_device() -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo)> {
    let searches = match wgpu::Backends::from_env() {
        Some(chosen) => vec![chosen],
        None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::all()],
    };
    let mut missing = None;
    for backends in searches {
        match open_device_on(backends).await {
            Err(e @ Error::NoAdapter(_)) => missing = Some(e),
            opened => return opened,
        }
    }
    Err(missing.expect("at least one search"))
}

/// [`open_device`] over `backends` only.
async fn open_device_on(
    backends: wgpu::Backends,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo)> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
    });
    let adapters = instance.enumerate_adapters(backends).await;
    let names: Vec<String> = adapters
        .iter()
        .map(|a| format!("{} ({})", a.get_info().name, a.get_info().backend.to_str()))
        .collect();
    let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
        Ok(want) => {
            let want = want.to_lowercase();
            adapters
                .into_iter()
                .find(|a| a.get_info().name.to_lowercase().contains(&want))
                .ok_or_else(|| {
                    Error::NoAdapter(format!(
                        "WGPU_ADAPTER_NAME={want} matches none of [{}]",
                        names.join(", ")
                    ))
                })?
        }
        Err(_) => {
            let rank = |t: wgpu::DeviceType| match t {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu => 2,
                wgpu::DeviceType::Cpu => 3,
                wgpu::DeviceType::Other => 4,
            };
            adapters
                .into_iter()
                .filter(|a| {
                    a.get_downlevel_capabilities()
                        .flags
                        .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
                })
                .min_by_key(|a| rank(a.get_info().device_type))
                .ok_or_else(|| {
                    Error::NoAdapter(format!(
                        "no compute-capable adapter on {}",
                        backend_names(backends)
                    ))
                })?
        }
    };
    // Pipeline caches where the adapter has them and the disk cache is on (see pipeline_cache),
    // and timestamp queries where it has them (the levels' device time, see timer).
    let cache = if super::pipeline_cache::directory().is_some() {
        wgpu::Features::PIPELINE_CACHE
    } else {
        wgpu::Features::empty()
    };
    let features = adapter.features() & (cache | wgpu::Features::TIMESTAMP_QUERY);
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("cubefilter.device"),
            required_features: features,
            // The adapter's own limits: large cubes need big storage buffers.
            required_limits: adapter.limits(),
            ..Default::default()
        })
        .await
        .map_err(|e| Error::Gpu(format!("the adapter refused a device: {e}")))?;
    Ok((device, queue, adapter.get_info()))
}

/// The backends searched, in the words that chose them: "WGPU_BACKEND=vulkan" as the user set
/// it, else "the backends vulkan, metal, dx12, gl, webgpu".
fn backend_names(backends: wgpu::Backends) -> String {
    if let Ok(chosen) = std::env::var("WGPU_BACKEND") {
        return format!("WGPU_BACKEND={chosen}");
    }
    let names: Vec<&str> = wgpu::Backend::ALL
        .into_iter()
        .filter(|&b| b != wgpu::Backend::Noop && backends.contains(b.into()))
        .map(wgpu::Backend::to_str)
        .collect();
    format!("the backends {}", names.join(", "))
}

/// Runs `f` inside out-of-memory and validation error scopes and turns what they catch into
/// errors a user can act on; `what` (e.g. " in the SH projection") says where.
pub(crate) fn checked<T>(
    device: &wgpu::Device,
    what: &str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = f();
    let validation = pollster::block_on(validation.pop());
    let oom = pollster::block_on(oom.pop());
    if let Some(e) = oom {
        return Err(Error::Gpu(format!(
            "out of GPU memory{what}: {e}; use a smaller --size"
        )));
    }
    if let Some(e) = validation {
        return Err(Error::Gpu(format!(
            "validation error{what} (a cubefilter bug, please report it): {e}"
        )));
    }
    result
}

/// A pass's bind-group layout and pipeline layout, built once: what every pass file would
/// otherwise set up the same way.
pub struct PassLayout {
    /// The layout of the pass's one bind group, which its bind groups are made with.
    pub bind_group: wgpu::BindGroupLayout,
    pipeline: wgpu::PipelineLayout,
    /// Its storage-buffer bindings (after the uniforms at binding 0), for `Gpu::prepare`'s
    /// warm-up, which binds a dummy buffer to each.
    pub(crate) storage_bindings: usize,
    /// Its texture bindings, which follow the storage buffers' (the warm-up binds a stand-in).
    pub(crate) texture_bindings: usize,
}

impl PassLayout {
    /// `name` labels the layouts (`cubefilter.<name>.layout`).
    pub fn new(device: &wgpu::Device, name: &str, entries: &[wgpu::BindGroupLayoutEntry]) -> Self {
        let bind_group = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("cubefilter.{name}.layout")),
            entries,
        });
        let pipeline = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&format!("cubefilter.{name}.pipeline_layout")),
            bind_group_layouts: &[Some(&bind_group)],
            immediate_size: 0,
        });
        let storage_bindings = entries
            .iter()
            // Binding 0 holds the uniforms, in a storage buffer or a uniform one.
            .filter(|e| e.binding != 0)
            .filter(|e| {
                matches!(
                    e.ty,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { .. },
                        ..
                    }
                )
            })
            .count();
        let texture_bindings = entries
            .iter()
            .filter(|e| matches!(e.ty, wgpu::BindingType::Texture { .. }))
            .count();
        PassLayout {
            bind_group,
            pipeline,
            storage_bindings,
            texture_bindings,
        }
    }

    /// The compute pipeline of `entry` in `module` on this layout.
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        label: &str,
        module: &wgpu::ShaderModule,
        entry: &str,
        options: wgpu::PipelineCompilationOptions,
    ) -> wgpu::ComputePipeline {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&self.pipeline),
            module,
            entry_point: Some(entry),
            compilation_options: options,
            cache: super::pipeline_cache::of(device).as_ref(),
        })
    }
}

/// A pass's WGSL (`shaders/<name>.wgsl`) assembled with the shared helpers, as a module.
pub fn shader_module(device: &wgpu::Device, name: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&format!("cubefilter.{name}.wgsl")),
        source: wgpu::ShaderSource::Wgsl(super::shaders::assemble(source).into()),
    })
}

/// One workgroup of each of `pipelines` in turn over `group` (with dynamic `offsets`),
/// submitted and not waited for: the warm-up dispatches of `Gpu::prepare`.
pub(crate) fn dispatch_once(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    pipelines: &[&wgpu::ComputePipeline],
    group: &wgpu::BindGroup,
    offsets: &[u32],
) {
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: None,
        });
        for pipeline in pipelines {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, offsets);
            pass.dispatch_workgroups(1, 1, 1);
        }
    }
    queue.submit([encoder.finish()]);
}

/// A bind group of `resources`, binding i holding the i-th (whole buffers, or windows of
/// them: src/gpu/window.rs).
pub(crate) fn bind_resources(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: Vec<wgpu::BindingResource>,
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = resources
        .into_iter()
        .enumerate()
        .map(|(i, resource)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource,
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A compute-stage storage buffer entry of a bind group layout.
pub(crate) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Storage { read_only },
        false,
        None,
    )
}

/// The gather's uniforms at binding 0 as a read-only storage buffer with a dynamic offset
/// (one item's at a time), `size` bytes. A uniform buffer's loads that steer branches and
/// loops make lavapipe re-optimise the whole shader with their values inlined at each
/// pipeline's first dispatch (`update_inline_shader_state` in Mesa's lvp_execute.c), which it
/// then throws away for the gathers: 12–15 % of their build time on one core.
pub(crate) fn params_entry(size: usize) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        0,
        wgpu::BufferBindingType::Storage { read_only: true },
        true,
        wgpu::BufferSize::new(size as u64),
    )
}

/// A compute-stage uniform buffer entry of a bind group layout, `size` bytes.
pub(crate) fn uniform_entry(
    binding: u32,
    has_dynamic_offset: bool,
    size: usize,
) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Uniform,
        has_dynamic_offset,
        wgpu::BufferSize::new(size as u64),
    )
}

/// A compute-stage entry of a bind group layout for an unfilterable f32 2D-array texture.
pub(crate) fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2Array,
            multisampled: false,
        },
        count: None,
    }
}

/// A read-only RGBA32F storage texture, a 2D array: how the gathers read their sources.
/// Lavapipe reads one 2.1–2.8× as fast as a sampled texture's `textureLoad` of the same texels,
/// whose mip level it resolves lane by lane (`examples/load_rate.rs`).
pub(crate) fn storage_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::ReadOnly,
            format: wgpu::TextureFormat::Rgba32Float,
            view_dimension: wgpu::TextureViewDimension::D2Array,
        },
        count: None,
    }
}

fn buffer_entry(
    binding: u32,
    ty: wgpu::BufferBindingType,
    has_dynamic_offset: bool,
    min_binding_size: Option<wgpu::BufferSize>,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size,
        },
        count: None,
    }
}

/// The solid-angle table of an N×N cube as a storage buffer of f32, one per texel: built in
/// f64 and uploaded as f32, since the solid-angle formula cancels catastrophically in f32.
pub(crate) fn table_buffer(device: &wgpu::Device, face_size: u32) -> wgpu::Buffer {
    // Each texel's solid angle, exact in f64 (`cube::face_solid_angles`, the same on every face)
    // and stored as f32, in the level's own texel order so that it is bound over the level's
    // windows. The passes compute directions where they need them: with them the table was
    // four times the size (400 MiB at 2048², about 1.5 s to build and upload on this machine).
    let omega = super::weight::face_omega(face_size);
    let mut data = Vec::with_capacity(cube::FACES * omega.len());
    for _ in 0..cube::FACES {
        data.extend_from_slice(&omega);
    }
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(&format!("cubefilter.table.{face_size}")),
        contents: bytemuck::cast_slice(&data),
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// Longest wait for one submission where the caller sets none of its own
/// (`GpuOptions::timeout` defaults to it).
pub(crate) const WAIT_TIMEOUT: Duration = Duration::from_secs(120);

/// Blocks until submission `index` is done.
pub(crate) fn wait(device: &wgpu::Device, index: wgpu::SubmissionIndex) -> Result<()> {
    wait_for(device, index, WAIT_TIMEOUT)
}

pub(crate) fn wait_for(
    device: &wgpu::Device,
    index: wgpu::SubmissionIndex,
    timeout: Duration,
) -> Result<()> {
    device
        .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: Some(timeout) })
        .map(|_| ())
        .map_err(|e| match e {
            wgpu::PollError::Timeout => Error::Gpu(format!(
                "a submission did not finish within {} s; lower the work per submission or use a smaller --size",
                timeout.as_secs()
            )),
            other => Error::Gpu(format!("waiting for the GPU failed: {other}")),
        })
}
