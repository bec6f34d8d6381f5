//! The GPU executor's passes over a plan (`exec::walk` walks them): each a dispatch on a
//! device buffer, inside the memory plan, error scopes and device-loss checks of [`Gpu::bake`].

use std::collections::HashMap;

use crate::exec::walk::{walk, MakeHostLevel, Passes};
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::plan::{LevelPlan, Plan};
use crate::report::{LevelReport, Progress, TapCounts};
use crate::{Error, Result};

use super::device::checked;
use super::gather::{sum_counts, LevelCounts};
use super::memory::{MemoryPlan, QUEUED_READ_BYTES};
use super::readback::QueuedRead;
use super::source_texture::{SourceTextures, SourceViews};
use super::table_pass::{self, TableSource};
use super::{readback, schedule, Gpu, GpuOptions};

impl Gpu {
    /// Runs `plan` over `base`. `progress` is told each finished level.
    pub fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        self.bake_with_progress(base, plan, options, &mut |p| {
            if let Progress::Level(l) = p {
                progress(l)
            }
        })
    }

    /// [`bake`](Self::bake), hearing also each submission's share of a level's gather.
    pub fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        let mut host = HostPyramid::default();
        self.bake_sharing(base, plan, options, &mut host, progress)
    }

    /// [`bake_with_progress`](Self::bake_with_progress), sharing `host`, what was made on the
    /// host of `base`'s pyramid, with the caller's other bakes and probes of `base`
    /// (`Executor::bake_sharing`).
    pub fn bake_sharing(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        host: &mut HostPyramid,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        crate::exec::check_base(base, plan)?;
        self.check_memory(plan)?;
        let textured = |n| self.texture_source_fits(n);
        let host_levels =
            super::prepare::host_levels(plan, options, &textured, self.sources_on_host());
        let mut passes = GpuPasses {
            gpu: self,
            options,
            host_levels,
            device_ms: None,
            textures: SourceTextures::default(),
            base_texture: None,
            queued: Vec::new(),
            counted: HashMap::new(),
        };
        let result = checked(&self.device, "", || {
            walk(&mut passes, base, plan, host, progress)
        });
        self.check_lost()?;
        result
    }
}

impl Gpu {
    /// Plans the memory `plan` needs before anything is allocated, against what this adapter
    /// allows.
    pub fn check_memory(&self, plan: &Plan) -> Result<()> {
        let limits = self.device.limits();
        MemoryPlan::new(plan).check(limits.max_buffer_size, &self.adapter_info.name)
    }
}

/// The GPU passes with the options of one bake.
struct GpuPasses<'a> {
    gpu: &'a Gpu,
    options: &'a GpuOptions,
    /// The levels the walk makes on the host (`prepare::host_levels`).
    host_levels: Vec<u32>,
    /// Device time of the gathers since the walk last took it, where the device times them.
    device_ms: Option<f64>,
    /// The sources the gathers read, copied into textures.
    textures: SourceTextures,
    /// Where the table passes read the base as a texture: the buffer that stands for the base
    /// in the walk (holding nothing), and the texture it was written into.
    base_texture: Option<(wgpu::Buffer, wgpu::TextureView)>,
    /// Gathered levels whose texels and tap counts are read behind their gathers, not yet
    /// taken (`readback::QueuedRead`): the walk hands the device the next level's gather
    /// before it reads this one.
    queued: Vec<(wgpu::Buffer, QueuedRead)>,
    /// Tap counts read with their levels' texels, by level, until the walk asks for them.
    counted: HashMap<wgpu::Buffer, TapCounts>,
}

/// A gather's tap counts on the GPU: read, or read with its level's texels (the level).
pub enum GpuCounts {
    /// Read with the gather.
    Read(TapCounts),
    /// Read behind the gather, with the level (`GpuPasses::queued`).
    WithLevel(wgpu::Buffer),
}

impl GpuPasses<'_> {
    /// A buffer holding nothing that stands in the walk for `view`, a source made on the host
    /// straight into a texture, which the gathers read through it.
    fn stand_in_for(&mut self, view: wgpu::TextureView) -> wgpu::Buffer {
        let stands_for = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cubefilter.host_source.stand_in"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        self.textures.insert(stands_for.clone(), view);
        stands_for
    }

    /// Takes `level`'s queued read where it has one: its tap counts kept for
    /// [`Passes::counts`], its texels returned (as they were when gathered).
    fn settle(&mut self, level: &wgpu::Buffer) -> Result<Option<Vec<[f32; 4]>>> {
        let Some(at) = self.queued.iter().position(|(l, _)| l == level) else {
            return Ok(None);
        };
        let (level, read) = self.queued.swap_remove(at);
        let timeout = self.options.timeout;
        let mut parts = read.finish(&self.gpu.device, timeout)?.into_iter();
        let (texels, counts) = (parts.next(), parts.next());
        let (Some(texels), Some(counts)) = (texels, counts) else {
            return Err(Error::Gpu("a queued read came back short".into()));
        };
        self.counted.insert(level, sum_counts(&counts));
        Ok(Some(bytemuck::pod_collect_to_vec(&texels)))
    }

    /// What a table pass reads for `level`: the base's texture where `level` stands for it.
    fn table_source<'b>(&'b self, level: &'b wgpu::Buffer) -> TableSource<'b> {
        match &self.base_texture {
            Some((stands_for, view)) if stands_for == level => TableSource::Texture(view),
            _ => TableSource::Buffer(level),
        }
    }
}

impl Passes for GpuPasses<'_> {
    type Level = wgpu::Buffer;
    type Moments = wgpu::Buffer;
    type Error = Error;
    type Counts = GpuCounts;

    /// Only the table passes (pyramid, moments, weight) read the uploaded base. Where they
    /// read textures it is written straight into one, and a buffer holding nothing stands for
    /// it in the walk: uploaded into a buffer and copied into a texture by each pass, a 1024²
    /// base cost a fresh 96 MiB buffer more and a copy per pass (docs/measurements.md,
    /// "Fixed costs, measured again").
    fn upload(&mut self, base: &CubeLevel) -> Result<wgpu::Buffer> {
        let (g, n) = (self.gpu, base.face_size);
        if !table_pass::reads_textures(n, g.texture_source_fits(n)) {
            return g.level_buffer("cubefilter.level.base", n, Some(&base.texels));
        }
        let view = g.texture_of_texels("cubefilter.level.base", n, &base.texels)?;
        let stands_for = g.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cubefilter.level.base.texture"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        self.base_texture = Some((stands_for.clone(), view));
        Ok(stands_for)
    }

    fn copy(&mut self, base: &CubeLevel, lp: &LevelPlan) -> Result<wgpu::Buffer> {
        // GGX level 0 (r = 0): the base itself, bit for bit (the plan's source is the base).
        let label = format!("cubefilter.level{}", lp.level);
        self.gpu
            .level_buffer(&label, lp.face_size, Some(&base.texels))
    }

    fn reduce(&mut self, child: &wgpu::Buffer, child_size: u32) -> Result<wgpu::Buffer> {
        self.gpu.reduce_source(self.table_source(child), child_size)
    }

    fn moments_of_base(&mut self, base: &wgpu::Buffer, size: u32) -> Result<wgpu::Buffer> {
        self.gpu.moments_pass(self.table_source(base), size, true)
    }

    fn level_one_moments(&mut self, base: &wgpu::Buffer, size: u32) -> Result<wgpu::Buffer> {
        self.gpu.level_one_moments(self.table_source(base), size)
    }

    fn reduce_moments(&mut self, child: &wgpu::Buffer, child_size: u32) -> Result<wgpu::Buffer> {
        self.gpu
            .moments_pass(TableSource::Buffer(child), child_size, false)
    }

    fn finish_moments(&mut self, moments: &wgpu::Buffer, size: u32) -> Result<wgpu::Buffer> {
        self.gpu.moments_finish(moments, size)
    }

    fn weight(&mut self, raw: &wgpu::Buffer, size: u32, solid_angle: bool) -> Result<wgpu::Buffer> {
        self.gpu
            .weight_source(self.table_source(raw), size, solid_angle)
    }

    fn gather(
        &mut self,
        lp: &LevelPlan,
        weighted: &wgpu::Buffer,
        moments: Option<&wgpu::Buffer>,
        work: &mut dyn FnMut(f64),
    ) -> Result<(wgpu::Buffer, GpuCounts)> {
        let g = self.gpu;
        let n = lp.source_size;
        let src = self.textures.view(g, weighted, n);
        let moments_view = moments.and_then(|m| self.textures.view(g, m, n));
        let views = match &src {
            Some(_) => SourceViews {
                src: src.as_ref(),
                moments: moments_view.as_ref(),
            },
            None => SourceViews::BUFFERS,
        };
        // Levels up to QUEUED_READ_BYTES are read behind their gathers (counted in the
        // memory plan); larger ones are read when the walk asks, in pieces.
        let queued = self.options.read_behind && g.level_bytes(lp.face_size)? <= QUEUED_READ_BYTES;
        let (level, counts, device_ms) =
            g.gather_level(lp, weighted, moments, views, self.options, queued, work)?;
        self.device_ms = device_ms.map(|ms| ms + self.device_ms.unwrap_or(0.0));
        match counts {
            LevelCounts::Read(c) => Ok((level, GpuCounts::Read(c))),
            LevelCounts::Queued { counts, encoder } => {
                let sizes = [level.size(), counts.size()];
                let read =
                    QueuedRead::behind(&g.device, &g.queue, encoder, &[&level, &counts], &sizes);
                self.queued.push((level.clone(), read));
                Ok((level.clone(), GpuCounts::WithLevel(level)))
            }
        }
    }

    fn counts(&mut self, counts: GpuCounts) -> Result<TapCounts> {
        match counts {
            GpuCounts::Read(c) => Ok(c),
            GpuCounts::WithLevel(level) => {
                self.settle(&level)?;
                self.counted
                    .remove(&level)
                    .ok_or_else(|| Error::Gpu("a level's tap counts were read twice".into()))
            }
        }
    }

    fn take_device_milliseconds(&mut self) -> Option<f64> {
        self.device_ms.take()
    }

    fn fixup(&mut self, level: &mut wgpu::Buffer, lp: &LevelPlan) -> Result<()> {
        self.settle(level)?;
        let g = self.gpu;
        let windows = g.binding_limits().windows(lp.face_size, 1);
        g.fixup_pipelines()
            .apply(&g.device, &g.queue, level, &windows, &lp.fixup)
    }

    fn read(&mut self, level: &wgpu::Buffer, size: u32) -> Result<CubeLevel> {
        match self.settle(level)? {
            Some(texels) => Ok(CubeLevel {
                face_size: size,
                texels,
            }),
            None => readback::read_level(&self.gpu.device, &self.gpu.queue, level, size),
        }
    }

    fn write(&mut self, level: &mut wgpu::Buffer, texels: &CubeLevel) -> Result<()> {
        self.settle(level)?;
        self.gpu
            .queue
            .write_buffer(level, 0, bytemuck::cast_slice(&texels.texels));
        Ok(())
    }

    fn sources_on_host(&self) -> bool {
        self.gpu.sources_on_host()
    }

    fn host_maker(&self, lp: &LevelPlan) -> Option<MakeHostLevel> {
        self.options
            .host_levels
            .filter(|_| self.host_levels.contains(&lp.level))
    }

    /// Weighted on the host as the weight pass weighs it (the same bits) and written straight
    /// into the texture the gather reads, for which a buffer holding nothing stands in the walk;
    /// into a storage buffer where the gather reads buffers.
    fn weighted_from_host(&mut self, level: &CubeLevel, solid_angle: bool) -> Result<wgpu::Buffer> {
        let g = self.gpu;
        if !g.texture_source_fits(level.face_size) {
            return g.weighted_on_host(level, solid_angle);
        }
        let view = g.weighted_texture_on_host(level, solid_angle)?;
        Ok(self.stand_in_for(view))
    }

    /// Each texel's energy centroid and spread (`pyramid::moments_final`) in f32, as the
    /// moments pass leaves them, written straight into a texture where the gather reads one.
    fn moment_taps_from_host(&mut self, moments: &[[f64; 4]], size: u32) -> Result<wgpu::Buffer> {
        let g = self.gpu;
        let taps = crate::geometry::pyramid::moment_taps(moments);
        if !g.texture_source_fits(size) {
            return g.level_buffer("cubefilter.moment_taps.host", size, Some(&taps));
        }
        let view = g.texture_of_texels("cubefilter.moment_taps.host", size, &taps)?;
        Ok(self.stand_in_for(view))
    }

    fn schedule_name(&self, lp: &LevelPlan) -> Option<&'static str> {
        let o = self.options;
        let s = schedule::schedule(lp, o.all_texels, o.min_quad_efficiency, o.schedule);
        Some(s.name())
    }
}
