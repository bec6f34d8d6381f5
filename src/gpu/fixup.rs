//! The edge seam fixup pass on the GPU (mirrors src/reference/fixup.rs): `fixup_border` reads
//! the untouched level into a small buffer of border values and changes, then `fixup_faces`
//! writes every texel once from it, in place.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use crate::geometry::cube::FACES;
use crate::geometry::edges;
use crate::plan::{Fixup, FixupMode};
use crate::Result;

use super::device::{shader_module, storage_entry, uniform_entry, PassLayout};
use super::shaders;
use super::window::RowWindow;

/// Invocations per workgroup of fixup.wgsl's entry points: one per border position (twice),
/// then 8×8 texels of a window's rows.
pub const ENTRY_POINTS: [(&str, [u32; 3]); 3] = [
    ("fixup_border", [64, 1, 1]),
    ("fixup_border_finish", [64, 1, 1]),
    ("fixup_faces", [8, 8, 1]),
];

/// Uniforms of the fixup pass. Keep in sync with `FixupParams` in shaders/fixup.wgsl
/// (checked against naga's layouter in tests/shaders.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FixupParams {
    /// N, the level's face size.
    pub face_size: u32,
    /// d = min(width, N/2): texels 1..d−1 inward follow their edge texel.
    pub band_texels: u32,
    /// 1: pull (shift by the edge texel's change); 0: average (blend toward the edge value).
    pub pull: u32,
    /// 1: Hermite fall-off 3f² − 2f³; 0: linear f.
    pub hermite: u32,
    /// First global row (face · N + row) of the bound window.
    pub row_first: u32,
    /// One past its last.
    pub row_end: u32,
    /// The level's texel index where the window's binding starts.
    pub base: u32,
    /// Padding to a 16-byte multiple.
    pub _pad: u32,
}

impl FixupParams {
    /// The uniforms that apply `fixup` to an N×N level.
    pub fn new(face_size: u32, fixup: &Fixup) -> Self {
        FixupParams {
            face_size,
            band_texels: fixup.band_texels(face_size),
            pull: matches!(fixup.mode, FixupMode::PullLinear | FixupMode::PullHermite) as u32,
            hermite: matches!(
                fixup.mode,
                FixupMode::PullHermite | FixupMode::AverageHermite
            ) as u32,
            ..Default::default()
        }
    }
}

/// The seam groups of an N×N level as the shader reads them: per border position, the member
/// indices (ascending, count in w) and the position's own texel. One dummy entry for N = 1.
pub fn group_table(face_size: u32) -> Vec<[u32; 4]> {
    if face_size < 2 {
        return vec![[0; 4]; 2];
    }
    edges::seam_groups(face_size)
        .iter()
        .flat_map(|g| {
            let m = g.members.map(|i| i as u32);
            [
                [m[0], m[1], m[2], g.count as u32],
                [g.texel as u32, 0, 0, 0],
            ]
        })
        .collect()
}

/// Pipelines and layouts of the fixup pass, built once per device.
pub struct FixupPipelines {
    layout: wgpu::BindGroupLayout,
    border: wgpu::ComputePipeline,
    border_finish: wgpu::ComputePipeline,
    faces: wgpu::ComputePipeline,
}

impl FixupPipelines {
    /// Compiles fixup.wgsl's two entry points on `device`.
    pub fn new(device: &wgpu::Device) -> Self {
        let layout = PassLayout::new(
            device,
            "fixup",
            &[
                uniform_entry(0, false, std::mem::size_of::<FixupParams>()),
                storage_entry(1, true),
                storage_entry(2, false),
                storage_entry(3, false),
            ],
        );
        let module = shader_module(device, "fixup", shaders::FIXUP_WGSL);
        let pipeline = |(entry, _): (&str, [u32; 3])| {
            let label = format!("cubefilter.fixup.{entry}");
            layout.pipeline(device, &label, &module, entry, Default::default())
        };
        FixupPipelines {
            border: pipeline(ENTRY_POINTS[0]),
            border_finish: pipeline(ENTRY_POINTS[1]),
            faces: pipeline(ENTRY_POINTS[2]),
            layout: layout.bind_group,
        }
    }

    /// One workgroup of each entry point with the uniforms of `fixup`'s dispatch over `window`
    /// (the first of its level), over stand-in buffers, not waited for: lavapipe compiles a
    /// pipeline for the uniforms of its first dispatch (`gpu::prepare`'s warm-up), so the bake's
    /// fixup compiles nothing.
    pub fn warm(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        window: &RowWindow,
        fixup: &Fixup,
    ) {
        let n = window.face_size;
        let params = FixupParams {
            row_first: window.first_row,
            row_end: window.end_row,
            base: window.base,
            ..FixupParams::new(n, fixup)
        };
        let init = |contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cubefilter.fixup.warm"),
                contents,
                usage,
            })
        };
        let stand_in = || init(&[0; 256], wgpu::BufferUsages::STORAGE);
        let params = init(bytemuck::bytes_of(&params), wgpu::BufferUsages::UNIFORM);
        let groups = init(
            bytemuck::cast_slice(&group_table(n)),
            wgpu::BufferUsages::STORAGE,
        );
        let (level, border) = (stand_in(), stand_in());
        let resources = [
            params.as_entire_binding(),
            groups.as_entire_binding(),
            level.as_entire_binding(),
            border.as_entire_binding(),
        ];
        let group = super::device::bind_resources(
            device,
            "cubefilter.fixup.warm",
            &self.layout,
            resources.into(),
        );
        let pipelines = [&self.border, &self.border_finish, &self.faces];
        super::device::dispatch_once(
            device,
            queue,
            "cubefilter.fixup.warm",
            &pipelines,
            &group,
            &[],
        );
    }

    /// Fixes the seams of one level in place. `level` holds 6·N² RGBA f32 texels, bound
    /// through `windows` (src/gpu/window.rs). A no-op for modes that are not an edge pass (warp
    /// and stretch act in the gather).
    pub fn apply(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        level: &wgpu::Buffer,
        windows: &[RowWindow],
        fixup: &Fixup,
    ) -> Result<()> {
        let Some(first) = windows.first() else {
            return Ok(());
        };
        if !fixup.mode.is_edge_pass() {
            return Ok(());
        }
        let n = first.face_size;
        let label = |what: &str| format!("cubefilter.fixup.{n}.{what}");
        let groups = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&label("groups")),
            contents: bytemuck::cast_slice(&group_table(n)),
            usage: wgpu::BufferUsages::STORAGE,
        });
        // Two vec4 per border position: 24·N positions (one for N = 1).
        let positions = if n < 2 {
            1
        } else {
            4 * FACES as u64 * n as u64
        };
        let border = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label("border")),
            size: positions * 32,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let bind_groups: Vec<wgpu::BindGroup> = windows
            .iter()
            .map(|w| {
                let params = FixupParams {
                    row_first: w.first_row,
                    row_end: w.end_row,
                    base: w.base,
                    ..FixupParams::new(n, fixup)
                };
                let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&label("params")),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let resources = [
                    params.as_entire_binding(),
                    groups.as_entire_binding(),
                    w.binding(level, 16),
                    border.as_entire_binding(),
                ];
                super::device::bind_resources(
                    device,
                    &label("bind_group"),
                    &self.layout,
                    resources.into(),
                )
            })
            .collect();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some(&label("encoder")),
        });
        let border_groups = (positions as u32).div_ceil(ENTRY_POINTS[0].1[0]);
        // Every border value is computed before any texel is written.
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(&label("border")),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.border);
            for bind_group in &bind_groups {
                pass.set_bind_group(0, bind_group, &[]);
                pass.dispatch_workgroups(border_groups, 1, 1);
            }
            pass.set_pipeline(&self.border_finish);
            pass.dispatch_workgroups(border_groups, 1, 1);
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(&label("faces")),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.faces);
            let [x, y, _] = ENTRY_POINTS[2].1;
            for (w, bind_group) in windows.iter().zip(&bind_groups) {
                pass.set_bind_group(0, bind_group, &[]);
                pass.dispatch_workgroups(n.div_ceil(x), w.rows().div_ceil(y), 1);
            }
        }
        queue.submit([encoder.finish()]);
        Ok(())
    }
}
