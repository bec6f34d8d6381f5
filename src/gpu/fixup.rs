//! The edge seam fixup pass on the GPU (mirrors src/reference/fixup.rs).

use crate::plan::Fixup;
use crate::Result;

/// Pipelines and layouts of the fixup pass, built once per device.
pub struct FixupPipelines {}

impl FixupPipelines {
    pub fn new(_device: &wgpu::Device) -> Self {
        FixupPipelines {}
    }

    /// Fixes the seams of one level in place. `level` holds 6·N² RGBA f32 texels.
    pub fn apply(
        &self,
        _device: &wgpu::Device,
        _queue: &wgpu::Queue,
        _level: &wgpu::Buffer,
        _face_size: u32,
        _fixup: &Fixup,
    ) -> Result<()> {
        Ok(())
    }
}
