//! The (uniform, solid-angle table, source, destination) layout that weight.wgsl and reduce.wgsl
//! share, its pipelines' builder, and its one encoder.
//!
//! Where the adapter's textures hold the level (up to 1024² faces), the passes read the source
//! and the table as textures (`TEXTURE_SOURCE`), as the gathers do
//! (src/gpu/source_texture.rs): these passes load little else, and lavapipe loads storage
//! buffers lane by lane. At 256² the pyramid's first step and the base's moments took 10–18 ms
//! each so.

use wgpu::util::DeviceExt;

use std::sync::Arc;

use super::device::{shader_module, storage_entry, texture_entry, uniform_entry, PassLayout};
use super::reduce::ReduceParams;
use super::weight::WeightParams;
use super::window::RowWindow;
use super::Gpu;

// The weight and reduce passes share one bind group layout, whose uniform has one size.
const _: () = assert!(std::mem::size_of::<WeightParams>() == std::mem::size_of::<ReduceParams>());

/// Largest face size whose table passes read textures. Each such pass copies its source into
/// a texture, one level more on the device while it runs: at 2048² (a pyramid bake of city.exr)
/// that took the device peak from 0.99 to 1.24 GiB for a bake stage of 3.21 → 3.16 s, where the
/// passes are a small share of the work; at 256² and 512² they are not (docs/measurements.md,
/// "The table passes and the check's exact gathers").
pub(super) const TEXTURE_MAX_FACE: u32 = 1024;

/// Whether the table passes over a level of face size `n` read textures, given whether the
/// adapter's textures hold it (`fits`, [`Gpu::texture_source_fits`]).
pub(super) fn reads_textures(n: u32, fits: bool) -> bool {
    fits && n <= TEXTURE_MAX_FACE
}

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
                    // The source and the table as textures (stand-ins where the pass reads
                    // the buffers).
                    texture_entry(4),
                    texture_entry(5),
                ],
            ),
        }
    }

    /// The pipeline of entry point `name` of the pass `source` (WGSL, before assembly),
    /// reading its source and table from textures where `textured`.
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        name: &str,
        source: &str,
        textured: bool,
    ) -> wgpu::ComputePipeline {
        let module = shader_module(device, name, source);
        let label = format!(
            "cubefilter.{name}{}",
            if textured { ".textured" } else { "" }
        );
        let constants = [("TEXTURE_SOURCE", textured as u32 as f64)];
        let options = wgpu::PipelineCompilationOptions {
            constants: &constants,
            ..Default::default()
        };
        self.layout.pipeline(device, &label, &module, name, options)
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
    ///
    /// `views` are the source and the table as textures, for a pipeline that reads those.
    pub(super) fn table_pass(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
        items: &[TableItem],
        views: Option<&TablePassViews>,
    ) {
        let Some(first) = items.first() else {
            return;
        };
        let (stand_in, stand_in_buffer) = self.stand_ins();
        // A pass that reads textures binds stand-ins for the table and source buffers (and
        // the storage table is never made for its size).
        let (src_view, table_view) = match views {
            Some(v) => (&v.source, &*v.table),
            None => (stand_in, stand_in),
        };
        let table = views.is_none().then(|| self.table(first.src.face_size));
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
                let (table, src) = match &table {
                    Some(t) => (
                        item.src.binding(t, TABLE_TEXEL_BYTES),
                        item.src.binding(src, 16),
                    ),
                    None => (
                        stand_in_buffer.as_entire_binding(),
                        stand_in_buffer.as_entire_binding(),
                    ),
                };
                let entries = [
                    (params.as_entire_binding()),
                    table,
                    src,
                    item.dst.binding(dst, 16),
                    wgpu::BindingResource::TextureView(src_view),
                    wgpu::BindingResource::TextureView(table_view),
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

    /// What a table pass over `src` (a level of face size `n`) reads as textures: the level
    /// (copied into one from its buffer, or the texture it was written into), and one face of
    /// its table; `None` where the adapter's textures do not hold it (or tests asked for
    /// buffers) or it is larger than [`TEXTURE_MAX_FACE`], and the pass reads the buffers.
    pub(super) fn table_pass_views(&self, src: TableSource, n: u32) -> Option<TablePassViews> {
        if let TableSource::Texture(view) = src {
            return Some(TablePassViews {
                source: view.clone(),
                table: self.table_texture(n),
            });
        }
        reads_textures(n, self.texture_source_fits(n)).then(|| TablePassViews {
            source: self.source_texture(src.buffer(self), n),
            table: self.table_texture(n),
        })
    }
}

/// What a table pass reads its source level from: its buffer (copied into a texture where the
/// pass reads textures), or a texture the level was written into from the host, which such a
/// pass then reads with no buffer and no copy (the bake's base, see `upload` in
/// src/gpu/bake.rs).
#[derive(Clone, Copy)]
pub(super) enum TableSource<'a> {
    Buffer(&'a wgpu::Buffer),
    Texture(&'a wgpu::TextureView),
}

impl<'a> TableSource<'a> {
    /// The buffer the pass binds: the level's, or the stand-in (a pass that reads textures
    /// binds no source buffer).
    pub fn buffer(self, gpu: &'a Gpu) -> &'a wgpu::Buffer {
        match self {
            TableSource::Buffer(b) => b,
            TableSource::Texture(_) => &gpu.stand_ins().1,
        }
    }
}

/// A table pass's source and table as textures ([`Gpu::table_pass_views`]).
pub(super) struct TablePassViews {
    source: wgpu::TextureView,
    table: Arc<wgpu::TextureView>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Textures up to 1024² faces, where the adapter's textures hold the level; buffers above
    /// and wherever they do not.
    #[test]
    fn table_passes_read_textures_up_to_1024_where_they_fit() {
        assert!(reads_textures(1, true) && reads_textures(1024, true));
        assert!(!reads_textures(1025, true) && !reads_textures(2048, true));
        assert!(!reads_textures(256, false));
    }
}
