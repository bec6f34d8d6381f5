//! The gather pass: its uniform struct, pipelines (one per kernel, built once), and encoding.

use bytemuck::{Pod, Zeroable};

use crate::cube;
use crate::plan::{Kernel, LevelPlan};
use crate::reference::region;

use super::{shaders, storage_entry, uniform_entry};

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
    pub _pad0: u32,
    pub region_whole: u32,
    pub chunk_index: u32,
    pub chunk_taps: u32,
    pub direction_mode: u32,
    pub _pad1: u32,
    pub _pad2: u32,
    pub chord2_max: f32,
    pub inv_half_angle: f32,
    pub cosine_power: f32,
    pub gauss_k: f32,
    pub region_sin: f32,
    pub region_sin2: f32,
    pub region_cos: f32,
    pub lobe_integral: f32,
    pub series: [[f32; 4]; 3],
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

/// Uniforms of the pyramid reduction pass. Keep in sync with `ReduceParams` in
/// shaders/reduce.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ReduceParams {
    pub child_size: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

// The weight and reduce passes share one bind group layout, whose uniform has one size.
const _: () = assert!(std::mem::size_of::<WeightParams>() == std::mem::size_of::<ReduceParams>());

/// lavapipe's gallivm ends a workgroup's loops after 65535 iterations in total, silently
/// (LP_MAX_TGSI_LOOP_ITERATIONS: one counter shared by every loop and, as measured here, by
/// all the SIMD batches of a workgroup). The walk's chunks are sized to stay below it.
pub const LAVAPIPE_LOOP_LIMIT: u32 = 65_535;

/// Loop iterations one invocation may spend per chunk on this adapter. On a CPU adapter: the
/// workgroup's share of gallivm's limit, for 64 invocations run in SIMD batches of bits/32
/// lanes, the width read from the adapter name ("llvmpipe (LLVM 15.0.6, 256 bits)"; 128 bits
/// if absent), with a 10 % margin. On a real GPU no such limit exists and the visit budget
/// per submission alone bounds the work.
pub fn loop_budget(info: &wgpu::AdapterInfo) -> u32 {
    if info.device_type != wgpu::DeviceType::Cpu {
        return 1 << 22;
    }
    let bits = info.name.find(" bits").and_then(|end| {
        let head = &info.name[..end];
        let start = head
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1);
        head[start..].parse::<u32>().ok()
    });
    let lanes = bits.map_or(4, |b| (b / 32).clamp(1, 64));
    LAVAPIPE_LOOP_LIMIT / 10 * 9 * lanes / 64
}

/// Invocations per workgroup of each schedule (the loop budget is shared by a workgroup).
pub fn invocations(schedule: Schedule) -> u32 {
    match schedule {
        Schedule::PerTexel | Schedule::Quad => 64,
        Schedule::Wide | Schedule::WideQuad => WIDE_LANES,
    }
}

/// How one level's gather is scheduled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Schedule {
    /// Each output texel walks its own cone (`gather`).
    PerTexel,
    /// A 2×2 block of output texels shares one walk and its loads (`gather_quad`).
    Quad,
    /// A workgroup of WIDE_LANES invocations shares one output texel's walk (`gather_wide`).
    Wide,
    /// A workgroup of WIDE_LANES invocations shares one 2×2 block's walk (`gather_wide_quad`).
    WideQuad,
}

impl Schedule {
    /// How reports and tables name it.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::PerTexel => "texel",
            Schedule::Quad => "quad",
            Schedule::Wide => "wide",
            Schedule::WideQuad => "wide-quad",
        }
    }
}

/// Invocations that share one output texel in `gather_wide`. Keep in sync with shaders/gather.wgsl.
pub const WIDE_LANES: u32 = 8;

/// Taps per output texel from which a level is walked by whole workgroups (`gather_wide`,
/// where `gather_wide_quad` does not apply): rows are then long enough to keep the lanes busy.
pub const WIDE_MIN_TAPS: f64 = 20000.0;

/// Largest output face walked by whole workgroups one texel at a time: with many output
/// texels the 2×2 blocks keep every lane busy already and share their loads (GGX's level 1
/// at 128²: quads ran at 7–9e8 taps/s, wide walks at 2.4e8).
pub const WIDE_MAX_FACE: u32 = 32;

/// Angle from a 2×2 block's centre to its texels, at most: half the diagonal between texel
/// centres, and texels are largest, in angle, at a face's centre. Centres are 2/N apart in
/// the face plane, or up to 2/(N−1) where stretch or warp moves them out to the edges.
pub fn quad_radius_rad(lp: &LevelPlan) -> f64 {
    let n = lp.face_size as f64;
    let spacing = if lp.fixup.mode.direction_mode() != 0 && lp.face_size > 1 {
        2.0 / (n - 1.0)
    } else {
        2.0 / n
    };
    0.5 * std::f64::consts::SQRT_2 * spacing
}

/// Share of a quad walk's taps that fall inside one texel's cone, estimated at a face centre.
pub fn quad_efficiency(lp: &LevelPlan) -> f64 {
    let theta = lp.half_angle_rad;
    (theta / (theta + quad_radius_rad(lp))).powi(2)
}

/// Taps per output texel from which a level's 2×2 blocks are walked by whole workgroups
/// (`gather_wide_quad`). Below it rows are too short for eight lanes, and the many output
/// texels keep the lanes of `gather_quad` busy. Measured on lavapipe, cmft 256² job: levels
/// of 64² to 4² (6800 to 120000 taps per texel) run 1.3–2.4× faster than as quads or wide
/// walks; level 1 at 128² (3000 taps per texel) runs 1.2× slower.
pub const WIDE_QUAD_MIN_TAPS: f64 = 5000.0;

/// Least share of a shared 2×2 walk inside each texel's cone for `gather_wide_quad`, as
/// `quad_efficiency` estimates it (conservatively: at a face centre). Its lanes skip the
/// weights together outside a cone, so waste costs little more than the inside test, but the
/// walk should stay tight: on the cmft 256² job level 5 (estimate 0.69) keeps 76 % of its
/// visits inside, level 6 (0.59) only 68 %, and runs as a wide walk (100 %) instead.
pub const WIDE_QUAD_MIN_EFFICIENCY: f64 = 0.65;

/// Whether `schedule` can run the level: shared 2×2 walks need a region (not whole faces,
/// not the brute-force walk) and at least a 2² face.
pub fn schedule_applies(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> bool {
    match schedule {
        Schedule::PerTexel | Schedule::Wide => true,
        Schedule::Quad | Schedule::WideQuad => {
            !all_texels
                && lp.face_size >= 2
                && !region::region_cone(lp.half_angle_rad, lp.source_size).whole_faces
        }
    }
}

/// The schedule for a level: `forced` where it applies, else shared 2×2 walks by whole
/// workgroups for wide cones, wide walks where those do not pay, quads where their shared
/// walk stays tight, per texel otherwise.
pub fn schedule(
    lp: &LevelPlan,
    all_texels: bool,
    min_quad_efficiency: f64,
    forced: Option<Schedule>,
) -> Schedule {
    if let Some(s) = forced.filter(|&s| schedule_applies(lp, all_texels, s)) {
        return s;
    }
    let quads = schedule_applies(lp, all_texels, Schedule::Quad);
    let efficiency = quad_efficiency(lp);
    if quads && lp.expected_taps >= WIDE_QUAD_MIN_TAPS && efficiency >= WIDE_QUAD_MIN_EFFICIENCY {
        Schedule::WideQuad
    } else if lp.expected_taps >= WIDE_MIN_TAPS && lp.face_size <= WIDE_MAX_FACE {
        Schedule::Wide
    } else if quads && efficiency >= min_quad_efficiency {
        Schedule::Quad
    } else {
        Schedule::PerTexel
    }
}

/// Half-angle of the cone a level's walks cover under `schedule`.
pub fn walk_half_angle(lp: &LevelPlan, schedule: Schedule) -> f64 {
    match schedule {
        Schedule::PerTexel | Schedule::Wide => lp.half_angle_rad,
        Schedule::Quad | Schedule::WideQuad => lp.half_angle_rad + quad_radius_rad(lp),
    }
}

/// Upper bounds on (taps, rows) of any one walk of the level. Taps: texel footprints inside
/// the cone widened by a texel are disjoint, so their count is at most that cone's solid
/// angle over the smallest texel's (a corner texel). Rows: a cone of half-angle θ spans at
/// most 3Nθ + 2 rows of a face (texels shrink at most 3× in angle towards the corners).
pub fn walk_bounds(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> (u64, u32) {
    let n = lp.source_size;
    let all = (6 * (n as u64).pow(2), 6 * n);
    let theta = walk_half_angle(lp, schedule);
    if all_texels || region::region_cone(theta, n).whole_faces {
        return all;
    }
    let widened = (theta + 2.0 / n as f64).min(std::f64::consts::PI);
    let cone = 2.0 * std::f64::consts::PI * (1.0 - widened.cos());
    let taps = (cone / cube::texel_solid_angle(0, 0, n)).ceil() as u64;
    let rows = 6 * ((3.0 * n as f64 * theta + 2.0).ceil().min(n as f64) as u32);
    (taps.min(all.0), rows.min(all.1))
}

/// The largest f32 not above `x`: the f32 inside bound then never admits a texel the f64
/// bound excludes (at exactly 90°, 4 sin²(45°) rounds up to 2.0 in f32 otherwise).
fn f32_at_most(x: f64) -> f32 {
    let b = x as f32;
    if b as f64 > x && b > 0.0 {
        f32::from_bits(b.to_bits() - 1)
    } else {
        b
    }
}

impl GatherParams {
    /// The level's constants; the per-tile fields (rows, chunk) are set by the caller.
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
            direction_mode: lp.fixup.mode.direction_mode(),
            chord2_max: f32_at_most(cube::angle_to_chord2(lp.half_angle_rad)),
            inv_half_angle: (1.0 / lp.half_angle_rad) as f32,
            // GGX: the lobe's k = (1 − α²)/(4α²), computed in f64 (see `plan::ggx_weight`).
            cosine_power: if lp.kernel == Kernel::Ggx {
                crate::plan::ggx_k(lp.cosine_power) as f32
            } else {
                lp.cosine_power as f32
            },
            gauss_k: (1.0 / (2.0 * sigma * sigma)) as f32,
            region_sin: cone.sin2.sqrt() as f32,
            region_sin2: cone.sin2 as f32,
            region_cos: cone.cos as f32,
            lobe_integral: lp.lobe_integral as f32,
            series: if lp.kernel == Kernel::CosinePower {
                power_series(lp.cosine_power)
            } else {
                Default::default()
            },
            ..Default::default()
        }
    }
}

/// `series` of the gather's uniforms for exponent n: s_k = −n·log2(e)/(2^(k+1)·(k+1)) for
/// k < 10, so that n·log2(1 − c²/2) = c²·(s₀ + c²·(s₁ + …)), then n itself.
pub fn power_series(n: f64) -> [[f32; 4]; 3] {
    let scale = n * std::f64::consts::LOG2_E;
    let mut s = [0.0f32; 12];
    for (k, v) in s.iter_mut().enumerate().take(10) {
        *v = (-scale / (2f64.powi(k as i32 + 1) * (k + 1) as f64)) as f32;
    }
    s[10] = n as f32;
    [
        [s[0], s[1], s[2], s[3]],
        [s[4], s[5], s[6], s[7]],
        [s[8], s[9], s[10], s[11]],
    ]
}

/// Dynamic-offset stride of the per-tile uniforms (WebGPU's minimum uniform offset alignment).
pub const PARAMS_STRIDE: u64 = 256;

/// The gather's layout and one pipeline per kernel (the kernel is an override constant, so
/// each pipeline's inner loop has no kernel branch), and the solid-angle weighting pass.
pub struct GatherPipelines {
    pub layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    /// By (shader kernel id, schedule), each compiled on first use and kept: a driver such as
    /// lavapipe compiles every pipeline to machine code, and a bake needs only a few.
    pipelines:
        std::sync::Mutex<std::collections::HashMap<(u32, Schedule, bool), wgpu::ComputePipeline>>,
    /// Layout of the passes that read a normalizer table: weight.wgsl and reduce.wgsl.
    pub weight_layout: wgpu::BindGroupLayout,
    pub weight: wgpu::ComputePipeline,
    pub reduce: wgpu::ComputePipeline,
    /// The base's energy moments and their 2×2 sums (reduce.wgsl), for moments levels.
    pub moments_base: wgpu::ComputePipeline,
    pub moments_reduce: wgpu::ComputePipeline,
    /// Moments turned into what the gather reads: centroid and spread (reduce.wgsl).
    pub moments_final: wgpu::ComputePipeline,
}

/// The shader's kernel id for a level: the kernel, with cosine power split by how far into
/// ln(1 − x)'s series its cone reaches (x = 1 − cos θ; see `kernel_weight` in gather.wgsl).
pub fn shader_kernel(lp: &LevelPlan) -> u32 {
    let x_max = 1.0 - lp.half_angle_rad.cos();
    match lp.kernel {
        Kernel::CosinePower if x_max < 0.02 => 4,
        Kernel::CosinePower if x_max < 0.0625 => 5,
        Kernel::CosinePower if x_max < 0.25 => 6,
        Kernel::CosinePower => 7,
        k => k.shader_id(),
    }
}

impl GatherPipelines {
    pub fn new(device: &wgpu::Device) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cubefilter.gather.layout"),
            entries: &[
                uniform_entry(0, true, std::mem::size_of::<GatherParams>()),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, false),
                storage_entry(4, false),
                storage_entry(5, false),
                storage_entry(6, true),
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
        let weight_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cubefilter.weight.layout"),
            entries: &[
                // WeightParams and ReduceParams have the same size.
                uniform_entry(0, false, std::mem::size_of::<WeightParams>()),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, false),
            ],
        });
        let table_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cubefilter.table_pass.pipeline_layout"),
            bind_group_layouts: &[Some(&weight_layout)],
            immediate_size: 0,
        });
        let table_pass = |name: &str, source: &str| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(&format!("cubefilter.{name}.wgsl")),
                source: wgpu::ShaderSource::Wgsl(shaders::assemble(source).into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("cubefilter.{name}")),
                layout: Some(&table_layout),
                module: &module,
                entry_point: Some(name),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let weight = table_pass("weight", shaders::WEIGHT_WGSL);
        let reduce = table_pass("reduce", shaders::REDUCE_WGSL);
        let moments_base = table_pass("moments_base", shaders::REDUCE_WGSL);
        let moments_reduce = table_pass("moments_reduce", shaders::REDUCE_WGSL);
        let moments_final = table_pass("moments_final", shaders::REDUCE_WGSL);
        GatherPipelines {
            layout,
            pipeline_layout,
            module,
            pipelines: Default::default(),
            weight_layout,
            weight,
            reduce,
            moments_base,
            moments_reduce,
            moments_final,
        }
    }

    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        kernel: u32,
        schedule: Schedule,
        moments: bool,
    ) -> wgpu::ComputePipeline {
        let mut pipelines = self.pipelines.lock().expect("pipeline cache poisoned");
        pipelines
            .entry((kernel, schedule, moments))
            .or_insert_with(|| {
                let (entry, name) = match schedule {
                    Schedule::PerTexel => ("gather", "texel"),
                    Schedule::Quad => ("gather_quad", "quad"),
                    Schedule::Wide => ("gather_wide", "wide"),
                    Schedule::WideQuad => ("gather_wide_quad", "wide_quad"),
                };
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!(
                        "cubefilter.gather.kernel{kernel}.{name}{}",
                        if moments { ".moments" } else { "" }
                    )),
                    layout: Some(&self.pipeline_layout),
                    module: &self.module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[
                            ("KERNEL", kernel as f64),
                            ("MOMENTS", moments as u32 as f64),
                        ],
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                })
            })
            .clone()
    }
}

/// Estimated texel visits of one walk, for sizing tiles.
pub fn estimated_visits(lp: &LevelPlan, all_texels: bool, schedule: Schedule) -> f64 {
    let n = lp.source_size as f64;
    let cone = region::region_cone(lp.half_angle_rad, lp.source_size);
    if all_texels || cone.whole_faces {
        6.0 * n * n
    } else {
        let share = if matches!(schedule, Schedule::Quad | Schedule::WideQuad) {
            quad_efficiency(lp)
        } else {
            1.0
        };
        (1.1 * lp.expected_taps / share).min(6.0 * n * n)
    }
}
