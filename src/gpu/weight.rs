//! The solid-angle weighting pass (shaders/weight.wgsl; CPU mirror src/reference/weight.rs):
//! each source texel becomes (rgb·Ω, Ω), once per source level, so that a gather tap is one load.

use bytemuck::{Pod, Zeroable};

use crate::geometry::cube::{self, FACES};
use crate::{CubeLevel, Result};

use super::device::checked;
use super::table_pass::{TableItem, TableSource};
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
    /// The level's face size (read where the pass reads textures).
    pub face_size: u32,
    /// Level texel index where the bound window starts (`first` and `end` count from it).
    pub base: u32,
    /// Padding to `ReduceParams`' size (the two share a layout).
    /// Padding.
    pub _pad2: u32,
    /// Padding.
    pub _pad3: u32,
    /// Padding.
    pub _pad4: u32,
}

/// Each texel's solid angle on one face of size `n`, as the table of the weight pass holds it
/// (exact in f64, stored as f32; the same on every face).
pub fn face_omega(n: u32) -> Vec<f32> {
    cube::face_solid_angles(n)
        .iter()
        .map(|&w| w as f32)
        .collect()
}

/// Texels `first..first + out.len()` of `level` as weight.wgsl makes them, in f32 with the
/// same operations, so bit for bit: (r·Ω, g·Ω, b·Ω, Ω), or (r, g, b, 1) without
/// `solid_angle`; `omega` is [`face_omega`] of its face size.
fn weigh_run(
    level: &CubeLevel,
    omega: &[f32],
    solid_angle: bool,
    first: usize,
    out: &mut [[f32; 4]],
) {
    let per_face = omega.len();
    for (k, (o, v)) in out.iter_mut().zip(&level.texels[first..]).enumerate() {
        let w = if solid_angle {
            omega[(first + k) % per_face]
        } else {
            1.0
        };
        *o = [v[0] * w, v[1] * w, v[2] * w, w];
    }
}

/// Invocations per workgroup of weight.wgsl's entry point.
pub const ENTRY_POINTS: [(&str, [u32; 3]); 1] = [("weight", [64, 1, 1])];

impl Gpu {
    /// A source level multiplied by its texels' solid angles (weight.wgsl).
    pub(super) fn weight_source(
        &self,
        raw: TableSource,
        face_size: u32,
        solid_angle: bool,
    ) -> Result<wgpu::Buffer> {
        let out =
            self.level_buffer(&format!("cubefilter.weighted.{face_size}"), face_size, None)?;
        let items = self.weight_items(face_size, solid_angle);
        let views = self.table_pass_views(raw, face_size);
        self.table_pass(
            "cubefilter.weight",
            self.weight_pipeline(views.is_some()),
            raw.buffer(self),
            &out,
            &items,
            views.as_ref(),
        );
        Ok(out)
    }

    /// The dispatches of [`weight_source`](Self::weight_source) over a level of `face_size`:
    /// one per window, in which source, table and output share it.
    pub(super) fn weight_items(&self, face_size: u32, solid_angle: bool) -> Vec<TableItem> {
        self.binding_limits()
            .windows(face_size, 1)
            .into_iter()
            .map(|w| {
                let (first, end) = w.texels();
                let params = WeightParams {
                    first: first - w.base,
                    end: end - w.base,
                    solid_angle: solid_angle as u32,
                    face_size,
                    base: w.base,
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
            .collect()
    }
}

impl Gpu {
    /// `level` weighted as [`weight_source`](Self::weight_source) weighs it (the same bits),
    /// made on the host while it is copied into the buffer, in runs through a small scratch and
    /// on the cores side by side (`source_texture::fill_mapped`): the copy is one the upload
    /// makes anyway, while the pass would upload the raw level and load two storage buffers per
    /// texel, which lavapipe does lane by lane (about 10 ms at 256², 16× that at 1024²). For the accuracy check where its probes read buffers
    /// (where they read textures, [`weighted_texture_on_host`](Self::weighted_texture_on_host)).
    pub(super) fn weighted_on_host(
        &self,
        level: &CubeLevel,
        solid_angle: bool,
    ) -> Result<wgpu::Buffer> {
        let n = level.face_size;
        debug_assert_eq!(level.texels.len(), FACES * (n as usize).pow(2));
        let size = self.level_bytes(n)?;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cubefilter.weighted.host"),
            size,
            usage: super::LEVEL_USAGE,
            mapped_at_creation: true,
        });
        let omega = face_omega(n);
        let side = n as usize;
        super::source_texture::fill_mapped(&buffer, 0, FACES * side, side, &|first, run| {
            weigh_run(level, &omega, solid_angle, first, run)
        });
        buffer.unmap();
        Ok(buffer)
    }

    /// `level` weighted as [`weighted_on_host`](Self::weighted_on_host) weighs it (the same
    /// bits), written straight into a texture ([`Gpu::texture_from_host`]): for a probe that
    /// reads its source as a texture, which then needs no storage buffer and no copy of one.
    pub(super) fn weighted_texture_on_host(
        &self,
        level: &CubeLevel,
        solid_angle: bool,
    ) -> Result<wgpu::TextureView> {
        let omega = face_omega(level.face_size);
        self.texture_from_host("cubefilter.weighted.host", level.face_size, |first, run| {
            weigh_run(level, &omega, solid_angle, first, run)
        })
    }

    /// [`weight_level`](Self::weight_level) as the accuracy check weighs the base: on the
    /// host, in its upload (`weighted_on_host`), read back. For tests against the pass.
    pub fn weight_level_on_host(&self, level: &CubeLevel, solid_angle: bool) -> Result<CubeLevel> {
        let n = level.face_size;
        checked(&self.device, " weighing on the host", || {
            let out = self.weighted_on_host(level, solid_angle)?;
            readback::read_level(&self.device, &self.queue, &out, n)
        })
    }

    /// The weight pass alone over an in-memory level: (r·Ω, g·Ω, b·Ω, Ω) per texel, Ω the
    /// texel's solid angle (1 without `solid_angle`). For tests against
    /// `reference::weight::weight`, and for engines that compose passes.
    pub fn weight_level(&self, level: &CubeLevel, solid_angle: bool) -> Result<CubeLevel> {
        let n = level.face_size;
        checked(&self.device, " in the weight pass", || {
            let src = self.level_buffer("cubefilter.weight.src", n, Some(&level.texels))?;
            let out = self.weight_source(TableSource::Buffer(&src), n, solid_angle)?;
            readback::read_level(&self.device, &self.queue, &out, n)
        })
    }
}
