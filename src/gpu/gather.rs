//! The gather pass: its uniform struct, pipelines (one per kernel, built once), and encoding.

use bytemuck::{Pod, Zeroable};

use crate::cube;
use crate::plan::{Kernel, LevelPlan};
use crate::reference::region;

use super::shaders;

/// Uniforms of one gather tile. Keep in sync with `GatherParams` in shaders/gather.wgsl
/// (checked against naga's layouter in tests/shaders.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GatherParams {
    pub src_size: u32,
    pub dst_size: u32,
    pub row_offset: u32,
    pub row_count: u32,
    pub flags: u32,
    pub stats_slot: u32,
    pub region_whole: u32,
    pub chunk_index: u32,
    pub chunk_rows: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
    pub chord2_max: f32,
    pub inv_half_angle: f32,
    pub cosine_power: f32,
    pub gauss_k: f32,
    pub region_sin2: f32,
    pub region_cos: f32,
    pub _pad3: u32,
    pub _pad4: u32,
}

pub const FLAG_ALL_TEXELS: u32 = 2;
pub const FLAG_FIRST_CHUNK: u32 = 4;
pub const FLAG_LAST_CHUNK: u32 = 8;

/// Uniforms of the solid-angle weighting pass. Keep in sync with `WeightParams` in
/// shaders/weight.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct WeightParams {
    pub texel_count: u32,
    pub solid_angle: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// lavapipe's gallivm ends an invocation's loops after 65535 iterations in total, silently
/// (LP_MAX_TGSI_LOOP_ITERATIONS); one chunk of the gather stays well below that.
pub const LOOP_BUDGET: u32 = 60_000;

/// Region rows one gather chunk may walk so that its loop iterations (rows plus four-tap
/// steps along each row, plus the face and edge loops) stay inside [`LOOP_BUDGET`].
pub fn chunk_rows(source_size: u32) -> u32 {
    let per_row = source_size.div_ceil(4) + 1;
    ((LOOP_BUDGET - 100) / per_row).max(1)
}

/// An upper bound on the region rows any output texel of the level walks, over all faces.
/// A cone of half-angle θ spans at most 3Nθ + 2 rows of a face (texels shrink at most 3× in
/// angle towards the corners).
pub fn max_region_rows(lp: &LevelPlan, all_texels: bool) -> u32 {
    let n = lp.source_size;
    let cone = region::region_cone(lp.half_angle_rad, n);
    if all_texels || cone.whole_faces {
        return 6 * n;
    }
    let per_face = (3.0 * n as f64 * lp.half_angle_rad + 2.0).ceil().min(n as f64) as u32;
    6 * per_face
}

impl GatherParams {
    /// The level's constants; the per-tile fields (rows, stats slot) are set by the caller.
    pub fn for_level(lp: &LevelPlan, all_texels: bool) -> Self {
        let cone = region::region_cone(lp.half_angle_rad, lp.source_size);
        let sigma = lp.half_angle_rad / 3.0;
        let mut flags = 0;
        if all_texels {
            flags |= FLAG_ALL_TEXELS;
        }
        GatherParams {
            src_size: lp.source_size,
            dst_size: lp.face_size,
            flags,
            region_whole: cone.whole_faces as u32,
            chord2_max: cube::angle_to_chord2(lp.half_angle_rad) as f32,
            inv_half_angle: (1.0 / lp.half_angle_rad) as f32,
            cosine_power: lp.cosine_power as f32,
            gauss_k: (1.0 / (2.0 * sigma * sigma)) as f32,
            region_sin2: cone.sin2 as f32,
            region_cos: cone.cos as f32,
            chunk_rows: chunk_rows(lp.source_size),
            ..Default::default()
        }
    }
}

/// Dynamic-offset stride of the per-tile uniforms (WebGPU's minimum uniform offset alignment).
pub const PARAMS_STRIDE: u64 = 256;

/// The gather's layout and one pipeline per kernel (the kernel is an override constant, so
/// each pipeline's inner loop has no kernel branch), and the solid-angle weighting pass.
pub struct GatherPipelines {
    pub layout: wgpu::BindGroupLayout,
    pipelines: Vec<(Kernel, wgpu::ComputePipeline)>,
    pub weight_layout: wgpu::BindGroupLayout,
    pub weight: wgpu::ComputePipeline,
}

impl GatherPipelines {
    pub fn new(device: &wgpu::Device) -> Self {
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
            label: Some("cubefilter.gather.layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<GatherParams>() as u64),
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, false),
                storage(3, false),
                storage(4, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cubefilter.gather.pipeline_layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("cubefilter.gather.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shaders::assemble(shaders::GATHER_WGSL).into()),
        });
        let pipelines = Kernel::ALL
            .iter()
            .map(|&kernel| {
                let label = format!("cubefilter.gather.{kernel:?}").to_lowercase();
                let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("gather"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("KERNEL", kernel.shader_id() as f64)],
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
                (kernel, pipeline)
            })
            .collect();
        let weight_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cubefilter.weight.layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<WeightParams>() as u64),
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, false),
            ],
        });
        let weight_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("cubefilter.weight.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shaders::assemble(shaders::WEIGHT_WGSL).into()),
        });
        let weight = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("cubefilter.weight"),
            layout: Some(&device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("cubefilter.weight.pipeline_layout"),
                bind_group_layouts: &[Some(&weight_layout)],
                immediate_size: 0,
            })),
            module: &weight_module,
            entry_point: Some("weight"),
            compilation_options: Default::default(),
            cache: None,
        });
        GatherPipelines { layout, pipelines, weight_layout, weight }
    }

    pub fn pipeline(&self, kernel: Kernel) -> &wgpu::ComputePipeline {
        &self.pipelines.iter().find(|(k, _)| *k == kernel).expect("one pipeline per kernel").1
    }
}

/// Estimated texel visits of one output texel, for sizing tiles (never below a row of work).
pub fn estimated_visits(lp: &LevelPlan, all_texels: bool) -> f64 {
    let n = lp.source_size as f64;
    let cone = region::region_cone(lp.half_angle_rad, lp.source_size);
    if all_texels || cone.whole_faces {
        6.0 * n * n
    } else {
        // Regions are tight; allow for their rim slack and per-row overhead.
        1.3 * lp.expected_taps + 4.0 * n
    }
}
