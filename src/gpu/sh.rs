//! Spherical-harmonic projection on the GPU (shaders/sh.wgsl): per-workgroup f32 partial sums
//! of L·Y_lm·Ω over blocks of 1024 texels, added on the CPU in f64.
//!
//! Error: each partial is 16 sequential f32 additions per invocation and a 6-deep tree, on
//! f32 inputs (Ω and directions rounded from f64, the basis evaluated in f32), so each
//! coefficient is within about 30·2⁻²⁴ ≈ 2e-6 of Σ_texels |L·Y_lm·Ω| of the f64 projection;
//! the f64 sum of the partials adds nothing measurable. tests/sh.rs checks 1e-5 of that sum.

use wgpu::util::DeviceExt;

use crate::geometry::cubemap::CubeLevel;
use crate::geometry::sh::{basis_factors, coefficient_count, MAX_ORDER};
use crate::{Error, Result};

use super::device::{shader_module, storage_entry, uniform_entry, wait, PassLayout};
use super::window::{BindingLimits, RowWindow};
use super::{readback, shaders};

/// Uniforms of the SH projection. Keep in sync with ShParams in shaders/sh.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ShParams {
    /// One past the last texel projected, counted from the bound window's start.
    pub texel_count: u32,
    /// SH order L (0..=4): (L + 1)² coefficients.
    pub order: u32,
    /// Workgroups along x of the 2D dispatch (more than 65535 blocks on big cubes).
    pub groups_x: u32,
    /// The first texel projected, counted from the bound window's start.
    pub first: u32,
    /// The level's texel index at the bound window's start.
    pub base: u32,
    /// Face size of the level (texel directions are computed from indices).
    pub face_size: u32,
    /// Padding to a 16-byte multiple.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
}

/// Invocations per workgroup of sh.wgsl's entry point.
pub const ENTRY_POINTS: [(&str, [u32; 3]); 1] = [("sh_project", [64, 1, 1])];

/// Texels one workgroup sums (64 invocations × 16).
pub const TEXELS_PER_GROUP: u32 = ENTRY_POINTS[0].1[0] * 16;
/// Coefficient slots per workgroup in the partials buffer (order 4).
const SLOTS: u64 = 25;

/// The projection pipeline, built once per device (`Gpu::project_sh`, on first use).
pub struct ShPipelines {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    factors: wgpu::Buffer,
}

impl ShParams {
    /// The uniforms of the projection of window `w` to `order`, with its workgroups (laid out
    /// `groups_x` to a row of the 2D grid, where one row of 65535 does not hold them).
    fn of_window(w: &RowWindow, order: u32) -> (ShParams, u32) {
        let (first, end) = w.texels();
        let groups = (end - first).div_ceil(TEXELS_PER_GROUP);
        let groups_x = groups.min(65535);
        let params = ShParams {
            texel_count: end - w.base,
            order,
            groups_x,
            first: first - w.base,
            base: w.base,
            face_size: w.face_size,
            _pad0: 0,
            _pad1: 0,
        };
        (params, groups)
    }
}

impl ShPipelines {
    /// Compiles sh.wgsl on `device` and uploads the basis factors; a validation error becomes
    /// [`Error::Gpu`].
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let layout = PassLayout::new(
            device,
            "sh",
            &[
                uniform_entry(0, false, std::mem::size_of::<ShParams>()),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, false),
            ],
        );
        let module = shader_module(device, "sh", shaders::SH_WGSL);
        let pipeline = layout.pipeline(
            device,
            "cubefilter.sh.project",
            &module,
            ENTRY_POINTS[0].0,
            Default::default(),
        );
        let factors: Vec<f32> = basis_factors(MAX_ORDER).iter().map(|&f| f as f32).collect();
        let factors = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cubefilter.sh.factors"),
            contents: bytemuck::cast_slice(&factors),
            usage: wgpu::BufferUsages::STORAGE,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("building the SH pipeline failed: {e}")));
        }
        Ok(ShPipelines {
            layout: layout.bind_group,
            pipeline,
            factors,
        })
    }

    /// Radiance coefficients L_lm (RGB, index l² + l + m, the convention of `crate::geometry::sh`) of
    /// `level`, with `table` the device's solid-angle table of its size.
    pub(crate) fn project(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        level: &CubeLevel,
        table: &wgpu::Buffer,
        limits: &BindingLimits,
        order: u32,
    ) -> Result<Vec<[f64; 3]>> {
        if order > MAX_ORDER {
            return Err(Error::Settings(format!(
                "SH order {order} is not supported (at most {MAX_ORDER})"
            )));
        }
        super::device::checked(device, " in the SH projection", || {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cubefilter.sh.level"),
                contents: bytemuck::cast_slice(&level.texels),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let windows = limits.windows(level.face_size, 1);
            self.project_inner(device, queue, &buffer, table, &windows, order)
        })
    }

    /// One workgroup of the projection of window `w` to `order`, over stand-in buffers, not
    /// waited for: lavapipe compiles the pipeline for these uniforms at its first dispatch
    /// (see `gpu::prepare`'s warm-up), so the projection itself compiles nothing.
    pub(crate) fn warm(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        table: &wgpu::Buffer,
        w: &RowWindow,
        order: u32,
    ) {
        let (params, _) = ShParams::of_window(w, order);
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cubefilter.sh.warm"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let stand_in = |usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cubefilter.sh.warm"),
                size: SLOTS * 16,
                usage,
                mapped_at_creation: false,
            })
        };
        let (level, partials) = (
            stand_in(wgpu::BufferUsages::STORAGE),
            stand_in(wgpu::BufferUsages::STORAGE),
        );
        let resources = [
            params.as_entire_binding(),
            w.binding(table, super::table_pass::TABLE_TEXEL_BYTES),
            self.factors.as_entire_binding(),
            level.as_entire_binding(),
            partials.as_entire_binding(),
        ];
        let group = super::device::bind_resources(
            device,
            "cubefilter.sh.warm",
            &self.layout,
            resources.into(),
        );
        let pipelines = [&self.pipeline];
        super::device::dispatch_once(device, queue, "cubefilter.sh.warm", &pipelines, &group, &[]);
    }

    fn project_inner(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        level: &wgpu::Buffer,
        table: &wgpu::Buffer,
        windows: &[RowWindow],
        order: u32,
    ) -> Result<Vec<[f64; 3]>> {
        let count = coefficient_count(order);
        let mut sums = vec![[0.0f64; 3]; count];
        // One dispatch, and one buffer of partial sums, per window of the level.
        let mut partials = Vec::with_capacity(windows.len());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("cubefilter.sh.encoder"),
        });
        for w in windows {
            let (params, groups) = ShParams::of_window(w, order);
            let groups_x = params.groups_x;
            let groups_y = groups.div_ceil(groups_x);
            let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cubefilter.sh.params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            // Padding groups of the 2D grid (group ≥ groups) write zeros into their own slots.
            let size = (groups_x * groups_y) as u64 * SLOTS * 16;
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cubefilter.sh.partials"),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let resources = [
                params.as_entire_binding(),
                w.binding(table, super::table_pass::TABLE_TEXEL_BYTES),
                self.factors.as_entire_binding(),
                w.binding(level, 16),
                buffer.as_entire_binding(),
            ];
            let bind_group = super::device::bind_resources(
                device,
                "cubefilter.sh.bind_group",
                &self.layout,
                resources.into(),
            );
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("cubefilter.sh.pass"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind_group, &[]);
                pass.dispatch_workgroups(groups_x, groups_y, 1);
            }
            partials.push((buffer, size, groups));
        }
        let index = queue.submit([encoder.finish()]);
        wait(device, index)?;
        let buffers: Vec<&wgpu::Buffer> = partials.iter().map(|p| &p.0).collect();
        let sizes: Vec<u64> = partials.iter().map(|p| p.1).collect();
        let bytes = readback::read_buffers(device, queue, &buffers, &sizes)?;
        for (bytes, (_, _, groups)) in bytes.iter().zip(&partials) {
            let partials: &[[f32; 4]] = bytemuck::cast_slice(bytes);
            for g in 0..*groups as usize {
                for (k, s) in sums.iter_mut().enumerate() {
                    let p = partials[g * SLOTS as usize + k];
                    for ch in 0..3 {
                        s[ch] += p[ch] as f64;
                    }
                }
            }
        }
        Ok(sums)
    }
}
