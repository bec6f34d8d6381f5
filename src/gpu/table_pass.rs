//! The (uniform, normalizer table, source, destination) layout that weight.wgsl and reduce.wgsl
//! share, its pipelines' builder, and its one encoder.

use wgpu::util::DeviceExt;

use super::device::{bind_buffers, shader_module, storage_entry, uniform_entry, PassLayout};
use super::reduce::ReduceParams;
use super::weight::WeightParams;
use super::Gpu;

// The weight and reduce passes share one bind group layout, whose uniform has one size.
const _: () = assert!(std::mem::size_of::<WeightParams>() == std::mem::size_of::<ReduceParams>());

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

impl Gpu {
    /// Encodes and submits one pass of the (uniform, normalizer table, source, destination)
    /// layout that weight.wgsl and reduce.wgsl share.
    // One argument per binding of the shared layout, plus the label and the dispatch size.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn table_pass(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        params: &[u8],
        table_size: u32,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
        groups: [u32; 3],
    ) {
        let table = self.table(table_size);
        let params = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: params,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = bind_buffers(
            &self.device,
            label,
            &self.table_passes.layout.bind_group,
            &[&params, &table, src, dst],
        );
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(label),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(groups[0], groups[1], groups[2]);
        }
        self.queue.submit([encoder.finish()]);
    }
}
