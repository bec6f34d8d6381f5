//! The solid-angle weighting pass (shaders/weight.wgsl; CPU mirror src/reference/weight.rs):
//! each source texel becomes (rgb·Ω, Ω), once per source level, so that a gather tap is one load.

use bytemuck::{Pod, Zeroable};

use crate::{CubeLevel, Result};

use super::device::checked;
use super::table_pass::TableItem;
use super::{readback, Gpu};

/// Uniforms of the solid-angle weighting pass. Keep in sync with `WeightParams` in
/// shaders/weight.wgsl (checked against naga's layouter in tests/shaders.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct WeightParams {
    /// First texel of the dispatch, counted from the bound window's start.
    pub first: u32,
    /// One past its last texel, counted the same way.
    pub end: u32,
    /// 1: weight by solid angle; 0: every texel weighs 1.
    pub solid_angle: u32,
    /// Padding to `ReduceParams`' size (the two share a layout).
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
    /// Padding.
    pub _pad3: u32,
    /// Padding.
    pub _pad4: u32,
}

/// Invocations per workgroup of weight.wgsl's entry point.
pub const ENTRY_POINTS: [(&str, [u32; 3]); 1] = [("weight", [64, 1, 1])];

impl Gpu {
    /// A source level multiplied by its texels' solid angles (weight.wgsl).
    pub(super) fn weight_source(
        &self,
        raw: &wgpu::Buffer,
        face_size: u32,
        solid_angle: bool,
    ) -> Result<wgpu::Buffer> {
        let out =
            self.level_buffer(&format!("cubefilter.weighted.{face_size}"), face_size, None)?;
        // Source, table and output share each window.
        let items: Vec<TableItem> = self
            .binding_limits()
            .windows(face_size, 1)
            .into_iter()
            .map(|w| {
                let (first, end) = w.texels();
                let params = WeightParams {
                    first: first - w.base,
                    end: end - w.base,
                    solid_angle: solid_angle as u32,
                    ..Default::default()
                };
                let groups = (end - first).div_ceil(ENTRY_POINTS[0].1[0]);
                TableItem {
                    params: bytemuck::bytes_of(&params).to_vec(),
                    src: w,
                    dst: w,
                    groups: [groups.min(65535), groups.div_ceil(65535), 1],
                }
            })
            .collect();
        self.table_pass(
            "cubefilter.weight",
            self.weight_pipeline(),
            raw,
            &out,
            &items,
        );
        Ok(out)
    }
}

impl Gpu {
    /// The weight pass alone over an in-memory level: (r·Ω, g·Ω, b·Ω, Ω) per texel, Ω the
    /// texel's solid angle (1 without `solid_angle`). For tests against
    /// `reference::weight::weight`, and for engines that compose passes.
    pub fn weight_level(&self, level: &CubeLevel, solid_angle: bool) -> Result<CubeLevel> {
        let n = level.face_size;
        checked(&self.device, " in the weight pass", || {
            let src = self.level_buffer("cubefilter.weight.src", n, Some(&level.texels))?;
            let out = self.weight_source(&src, n, solid_angle)?;
            readback::read_level(&self.device, &self.queue, &out, n)
        })
    }
}
