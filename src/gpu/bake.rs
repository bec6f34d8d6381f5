//! The GPU executor's walk over a plan: per level its source (pyramid, moments, weighted copy,
//! each made once), the gather or the copy, the fixup, cmft's mean of six, the readback.

use std::collections::HashMap;
use std::time::Instant;

use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::measure::seam;
use crate::plan::{LevelPlan, Plan, Source};
use crate::report::{LevelReport, TapCounts};
use crate::Result;

use super::device::checked;
use super::memory::MemoryPlan;
use super::{readback, schedule, Gpu, GpuOptions};

/// What a bake keeps on the device between levels.
struct Sources {
    base: wgpu::Buffer,
    base_size: u32,
    /// Output levels a later level gathers from (CubeMapGen's chain), by level.
    outputs: Vec<Option<wgpu::Buffer>>,
    /// The source pyramid, built as far as the plan needs; index 0 stands for the base.
    pyramid: Vec<wgpu::Buffer>,
    /// Solid-angle-weighted copies of the levels that serve as sources, made once each.
    weighted: HashMap<Source, wgpu::Buffer>,
    /// Energy moments of the pyramid levels moments levels read; index 0 the base's.
    moments: Vec<wgpu::Buffer>,
    /// ... and what the gather reads of them (centroid, spread), by pyramid level.
    moment_taps: HashMap<u32, wgpu::Buffer>,
}

impl Gpu {
    /// Runs `plan` over `base`. `progress` is told each finished level.
    pub fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        crate::exec::check_base(base, plan)?;
        // Plan memory before allocating anything, against what this adapter allows.
        let memory = MemoryPlan::new(plan);
        let limits = self.device.limits();
        memory.check(
            limits
                .max_buffer_size
                .min(limits.max_storage_buffer_binding_size),
            &self.adapter_info.name,
        )?;
        let result = checked(&self.device, "", || {
            self.bake_inner(base, plan, options, progress)
        });
        self.check_lost()?;
        result
    }

    fn bake_inner(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        let base_buffer =
            self.level_buffer("cubefilter.level.base", base.face_size, Some(&base.texels))?;
        let mut sources = Sources {
            pyramid: vec![base_buffer.clone()],
            base: base_buffer,
            base_size: base.face_size,
            outputs: Vec::with_capacity(plan.levels.len()),
            weighted: HashMap::new(),
            moments: Vec::new(),
            moment_taps: HashMap::new(),
        };
        let mut levels = Vec::with_capacity(plan.levels.len());
        let mut reports = Vec::with_capacity(plan.levels.len());
        for lp in &plan.levels {
            let start = Instant::now();
            let (dst, counts) = if lp.copy_source {
                // GGX level 0 (r = 0): the base itself, bit for bit (the plan's source is the base).
                let label = format!("cubefilter.level{}", lp.level);
                let dst = self.level_buffer(&label, lp.face_size, Some(&base.texels))?;
                (dst, TapCounts::default())
            } else {
                self.prepare_source(&mut sources, lp)?;
                let moments = self.prepare_moments(&mut sources, lp)?;
                let moments = moments.map(|p| &sources.moment_taps[&p]);
                self.gather_level(lp, &sources.weighted[&lp.source], moments, options)?
            };
            let (level, mut report) = self.finish_level(lp, &dst, counts, start)?;
            if !lp.copy_source {
                let s = schedule::schedule(
                    lp,
                    options.all_texels,
                    options.min_quad_efficiency,
                    options.schedule,
                );
                report.schedule = Some(s.name());
            }
            progress(&report);
            reports.push(report);
            levels.push(level);
            // Keep a level on the device only if a later level gathers from it.
            let needed = plan
                .levels
                .iter()
                .any(|l| l.source == Source::Level(lp.level));
            sources.outputs.push(needed.then_some(dst));
        }
        Ok((Cubemap { levels }, reports))
    }

    /// Makes the level's source and its solid-angle-weighted copy, where not made yet.
    fn prepare_source(&self, s: &mut Sources, lp: &LevelPlan) -> Result<()> {
        if s.weighted.contains_key(&lp.source) {
            return Ok(());
        }
        if let Source::Pyramid(p) = lp.source {
            while s.pyramid.len() <= p as usize {
                let k = s.pyramid.len() as u32;
                let next =
                    self.reduce_source(&s.pyramid[k as usize - 1], s.base_size >> (k - 1))?;
                s.pyramid.push(next);
            }
        }
        let raw = match lp.source {
            Source::Base => &s.base,
            Source::Level(k) => s.outputs[k as usize]
                .as_ref()
                .expect("kept for its later levels"),
            Source::Pyramid(p) => &s.pyramid[p as usize],
        };
        let w = self.weight_source(raw, lp.source_size, lp.solid_angle_weighting)?;
        s.weighted.insert(lp.source, w);
        Ok(())
    }

    /// The centroid-and-spread buffer a moments level reads (`Sources::moment_taps`), made
    /// where not made yet; its pyramid level, or `None` for a level that reads none.
    fn prepare_moments(&self, s: &mut Sources, lp: &LevelPlan) -> Result<Option<u32>> {
        let p = match lp.source {
            Source::Pyramid(p) if lp.moments => p,
            _ => return Ok(None),
        };
        if s.moments.is_empty() {
            s.moments
                .push(self.moments_pass(&s.base, s.base_size, true)?);
        }
        while s.moments.len() <= p as usize {
            let k = s.moments.len() as u32;
            let next =
                self.moments_pass(&s.moments[k as usize - 1], s.base_size >> (k - 1), false)?;
            s.moments.push(next);
        }
        if !s.moment_taps.contains_key(&p) {
            let taps = self.moments_finish(&s.moments[p as usize], s.base_size >> p)?;
            s.moment_taps.insert(p, taps);
        }
        Ok(Some(p))
    }

    /// The fixup and cmft's mean of six on a gathered level, its readback and its report.
    fn finish_level(
        &self,
        lp: &LevelPlan,
        dst: &wgpu::Buffer,
        counts: TapCounts,
        start: Instant,
    ) -> Result<(CubeLevel, LevelReport)> {
        let n = lp.face_size;
        let seam_before = if lp.fixup.mode.is_edge_pass() || lp.average_faces {
            Some(seam::seam_stats(&readback::read_level(
                &self.device,
                &self.queue,
                dst,
                n,
            )?))
        } else {
            None
        };
        self.fixup
            .apply(&self.device, &self.queue, dst, n, &lp.fixup)?;
        let mut level = readback::read_level(&self.device, &self.queue, dst, n)?;
        if lp.average_faces {
            crate::geometry::cubemap::average_faces(&mut level);
            self.queue
                .write_buffer(dst, 0, bytemuck::cast_slice(&level.texels));
        }
        let mut report = LevelReport::new(lp, counts, start.elapsed().as_secs_f64() * 1e3);
        report.seam_before = seam_before;
        report.seam_after = Some(seam::seam_stats(&level));
        Ok((level, report))
    }
}
