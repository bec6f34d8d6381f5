//! The pyramid and its energy moments (shaders/reduce.wgsl; CPU mirror src/reference/reduce.rs):
//! 2×2 solid-angle-weighted reductions of the base, one invocation per output texel.

use bytemuck::{Pod, Zeroable};

use crate::geometry::cube::FACES;
use crate::{CubeLevel, Error, Result};

use super::device::checked;
use super::table_pass::{TableItem, TablePassLayout, TableSource};
use super::{readback, shaders, Gpu};

/// Uniforms of the pyramid reduction pass. Keep in sync with `ReduceParams` in
/// shaders/reduce.wgsl (checked against naga's layouter in tests/shaders.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ReduceParams {
    /// Face size of the level being read (even for the halving passes).
    pub child_size: u32,
    /// First global row (face · N + row) of the output this dispatch writes.
    pub row_first: u32,
    /// One past its last.
    pub row_end: u32,
    /// Level texel index where the child (and its table) binding starts.
    pub child_base: u32,
    /// Level texel index where the output binding starts.
    pub parent_base: u32,
    /// Padding to a 16-byte multiple.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// Invocations per workgroup of reduce.wgsl's entry points: 8×8 output texels of every face.
pub const ENTRY_POINTS: [(&str, [u32; 3]); 5] = [
    ("reduce", GROUP),
    ("moments_base", GROUP),
    ("moments_reduce", GROUP),
    ("moments_final", GROUP),
    ("moments_base_halved", GROUP),
];
const GROUP: [u32; 3] = [8, 8, 1];

/// The reduce.wgsl pipelines, one per entry point of [`ENTRY_POINTS`] reading buffers and one
/// reading textures, each built on first use (a pyramid without moments needs only `reduce`).
#[derive(Default)]
pub struct ReducePipelines {
    built: [[std::sync::OnceLock<wgpu::ComputePipeline>; 5]; 2],
}

/// Index in [`ENTRY_POINTS`] of one pyramid step: a level's 2×2 solid-angle-weighted reduction.
pub const REDUCE: usize = 0;
/// … of the base's energy moments and their 2×2 sums, for moments levels.
pub const MOMENTS_BASE: usize = 1;
/// … of the next pyramid level's moments, the sums of its children's.
pub const MOMENTS_REDUCE: usize = 2;
/// … of moments turned into what the gather reads: centroid and spread.
pub const MOMENTS_FINAL: usize = 3;
/// … of pyramid level 1's moments straight from the base (the first two in one pass).
pub const MOMENTS_BASE_HALVED: usize = 4;

impl ReducePipelines {
    /// The pipeline of entry point `k` with the shared table-pass `layout`, reading textures
    /// where `textured`, built on first use.
    pub fn get(
        &self,
        device: &wgpu::Device,
        layout: &TablePassLayout,
        k: usize,
        textured: bool,
    ) -> &wgpu::ComputePipeline {
        self.built[textured as usize][k].get_or_init(|| {
            layout.pipeline(device, ENTRY_POINTS[k].0, shaders::REDUCE_WGSL, textured)
        })
    }
}

impl Gpu {
    /// Entry point `k` of reduce.wgsl, reading textures where `textured`, built on first use.
    pub(super) fn reduce_pipeline(&self, k: usize, textured: bool) -> &wgpu::ComputePipeline {
        self.reduce
            .get(&self.device, &self.table_passes, k, textured)
    }

    /// One level of the source pyramid (reduce.wgsl): `child` (even face size) halved.
    pub(super) fn reduce_source(
        &self,
        child: TableSource,
        child_size: u32,
    ) -> Result<wgpu::Buffer> {
        self.face_pass("pyramid", REDUCE, child, child_size, child_size / 2)
    }

    /// Energy moments (reduce.wgsl): of the base texels themselves (`of_base`, `src` the raw
    /// base of face size `size`), or of a pyramid level from its children's (`src` the moments
    /// of face size `size`).
    pub(super) fn moments_pass(
        &self,
        src: TableSource,
        size: u32,
        of_base: bool,
    ) -> Result<wgpu::Buffer> {
        if of_base {
            self.face_pass("moments", MOMENTS_BASE, src, size, size)
        } else {
            self.face_pass("moments", MOMENTS_REDUCE, src, size, size / 2)
        }
    }

    /// Pyramid level 1's energy moments straight from the base of face size `size` (even):
    /// what [`moments_pass`](Self::moments_pass) of the base and then of its moments make, in
    /// one pass and without the base-size buffer between them.
    pub(super) fn level_one_moments(&self, base: TableSource, size: u32) -> Result<wgpu::Buffer> {
        self.face_pass("moments", MOMENTS_BASE_HALVED, base, size, size / 2)
    }

    /// The centroid and spread a moments gather reads, from a level's moments (reduce.wgsl).
    pub(super) fn moments_finish(&self, raw: &wgpu::Buffer, size: u32) -> Result<wgpu::Buffer> {
        self.face_pass(
            "moment_taps",
            MOMENTS_FINAL,
            TableSource::Buffer(raw),
            size,
            size,
        )
    }

    /// A reduce.wgsl pass over `src` (face size `child_size`, the `ReduceParams` and the table
    /// it reads) into a new level of face size `n`, one invocation per output texel.
    fn face_pass(
        &self,
        name: &str,
        entry: usize,
        src: TableSource,
        child_size: u32,
        n: u32,
    ) -> Result<wgpu::Buffer> {
        let out = self.level_buffer(&format!("cubefilter.{name}.{n}"), n, None)?;
        let items = self.face_pass_items(child_size, n);
        let views = self.table_pass_views(src, child_size);
        let pipeline = self.reduce_pipeline(entry, views.is_some());
        self.table_pass(
            &format!("cubefilter.{name}"),
            pipeline,
            src.buffer(self),
            &out,
            &items,
            views.as_ref(),
        );
        Ok(out)
    }

    /// The dispatches of a reduce.wgsl pass over a level of face size `child_size` into one of
    /// face size `n`: runs of output rows whose children fit a window too.
    pub(super) fn face_pass_items(&self, child_size: u32, n: u32) -> Vec<TableItem> {
        let limits = self.binding_limits();
        // Output windows whose children fit a window too: a halving pass reads global rows
        // [2·first, 2·end) of the child (child row 2g + k of parent row g), others the same rows.
        let ratio = child_size / n;
        let step = GROUP[1];
        let per = limits
            .rows_per_window(n, step)
            .min(limits.rows_per_window(child_size, step * ratio) / ratio)
            .max(1);
        let rows = FACES as u32 * n;
        (0..rows.div_ceil(per))
            .map(|k| {
                let (first, end) = (k * per, ((k + 1) * per).min(rows));
                let dst = limits.window(n, first, end);
                let child = limits.window(child_size, first * ratio, end * ratio);
                let params = ReduceParams {
                    child_size,
                    row_first: first,
                    row_end: end,
                    child_base: child.base,
                    parent_base: dst.base,
                    ..Default::default()
                };
                TableItem {
                    params: bytemuck::bytes_of(&params).to_vec(),
                    src: child,
                    dst,
                    groups: [n.div_ceil(GROUP[0]), (end - first).div_ceil(GROUP[1]), 1],
                }
            })
            .collect()
    }
}

/// What [`Gpu::reduce_passes`] computes for one level: the pass outputs, read back.
#[derive(Clone, Debug)]
pub struct ReduceOutputs {
    /// The level halved (reduce), face size N/2.
    pub parent: CubeLevel,
    /// Energy moments of the level's texels (moments_base), face size N.
    pub moments: CubeLevel,
    /// Those moments summed 2×2 (moments_reduce), face size N/2.
    pub parent_moments: CubeLevel,
    /// The same sums straight from the level (moments_base_halved), face size N/2.
    pub halved_moments: CubeLevel,
    /// Centroid and spread of the level's moments (moments_final), face size N.
    pub taps: CubeLevel,
}

impl Gpu {
    /// Every reduce.wgsl pass once over an in-memory level of even face size. For tests
    /// against `reference::reduce`, and for engines that compose passes.
    pub fn reduce_passes(&self, level: &CubeLevel) -> Result<ReduceOutputs> {
        let n = level.face_size;
        if n < 2 || !n.is_multiple_of(2) {
            return Err(Error::InvalidInput(format!(
                "a {n}² level cannot be halved: the pyramid needs an even face size"
            )));
        }
        checked(&self.device, " in the reduce passes", || {
            let read =
                |b: &wgpu::Buffer, size| readback::read_level(&self.device, &self.queue, b, size);
            let src = self.level_buffer("cubefilter.reduce.src", n, Some(&level.texels))?;
            let source = TableSource::Buffer(&src);
            let moments = self.moments_pass(source, n, true)?;
            let parent_moments = self.moments_pass(TableSource::Buffer(&moments), n, false)?;
            let taps = self.moments_finish(&moments, n)?;
            Ok(ReduceOutputs {
                parent: read(&self.reduce_source(source, n)?, n / 2)?,
                moments: read(&moments, n)?,
                parent_moments: read(&parent_moments, n / 2)?,
                halved_moments: read(&self.level_one_moments(source, n)?, n / 2)?,
                taps: read(&taps, n)?,
            })
        })
    }
}
