//! The (uniform, solid-angle table, source, destination) layout that weight.wgsl and reduce.wgsl
//! share, its pipelines' builder, and its one encoder.

use wgpu::util::DeviceExt;

use super::device::{shader_module, storage_entry, uniform_entry, PassLayout};
use super::reduce::ReduceParams;
use super::weight::WeightParams;
use super::window::RowWindow;
use super::Gpu;

// The weight and reduce passes share one bind group layout, whose uniform has one size.
const _: () = assert!(std::mem::size_of::<WeightParams>() == std::mem::size_of::<ReduceParams>());

/// Bytes of one entry of the solid-angle table (`device::table_buffer`): an f32 per texel.
pub(super) const TABLE_TEXEL_BYTES: u64 = 4;

/// The shared layout of the table passes.
pub struct TablePassLayout {
    pub(super) layout: PassLayout,
}

impl TablePassLayout {
    /// The layout on `device`.
    pub fn new(device: &wgpu::Device) -> Self {
        TablePassLayout {
            layout: PassLayout::new(
                device,
                "table_pass",
                &[
                    // WeightParams and ReduceParams have the same size.
                    uniform_entry(0, false, std::mem::size_of::<WeightParams>()),
                    storage_entry(1, true),
                    storage_entry(2, true),
                    storage_entry(3, false),
                ],
            ),
        }
    }

    /// The pipeline of entry point `name` of the pass `source` (WGSL, before assembly).
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        name: &str,
        source: &str,
    ) -> wgpu::ComputePipeline {
        let module = shader_module(device, name, source);
        let label = format!("cubefilter.{name}");
        self.layout
            .pipeline(device, &label, &module, name, Default::default())
    }
}

/// One dispatch of a table pass: its uniforms, the window its table and source are bound
/// over, the window of its destination, and its workgroups.
pub(super) struct TableItem {
    /// The pass's uniforms (`WeightParams` or `ReduceParams`).
    pub params: Vec<u8>,
    /// Where the table and the source are bound (the table has the source's face size).
    pub src: RowWindow,
    /// Where the destination is bound.
    pub dst: RowWindow,
    /// Workgroups of the dispatch.
    pub groups: [u32; 3],
}

impl Gpu {
    /// Encodes and submits one pass of the (uniform, solid-angle table, source, destination)
    /// layout that weight.wgsl and reduce.wgsl share: a dispatch per item, each through its
    /// windows, in one submission.
    pub(super) fn table_pass(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
        items: &[TableItem],
    ) {
        let Some(first) = items.first() else {
            return;
        };
        let table = self.table(first.src.face_size);
        let bind_groups: Vec<wgpu::BindGroup> = items
            .iter()
            .map(|item| {
                let params = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents: &item.params,
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                let entries = [
                    (params.as_entire_binding()),
                    item.src.binding(&table, TABLE_TEXEL_BYTES),
                    item.src.binding(src, 16),
                    item.dst.binding(dst, 16),
                ];
                super::device::bind_resources(
                    &self.device,
                    label,
                    &self.table_passes.layout.bind_group,
                    entries.into(),
                )
            })
            .collect();
        self.note_device_memory();
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(label),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            for (item, bind_group) in items.iter().zip(&bind_groups) {
                pass.set_bind_group(0, bind_group, &[]);
                let [x, y, z] = item.groups;
                pass.dispatch_workgroups(x, y, z);
            }
        }
        self.queue.submit([encoder.finish()]);
    }
}
