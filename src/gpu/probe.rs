//! The accuracy check's exact values on the device: a level gathered from the base at a list of
//! its texels (gather.wgsl's `gather_probe`, one texel per workgroup as `gather_wide`), so that
//! a level baked from a coarser source can be compared with what the exact gather gives there.
//! The device leaves each walk's sums per lane; the host adds them up and divides.

use std::collections::HashMap;
use std::time::Instant;

use wgpu::util::DeviceExt;

use crate::exec::{check_probe, Probe};
use crate::geometry::cube;
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::pyramid::{self, HostPyramid};
use crate::plan::{LevelPlan, Source};
use crate::Result;

use super::device::{checked, wait_for};
use super::gather::{GatherBindings, ProbeWalk};
use super::probe_cut::{add_runs, ProbeItem};
use super::readback::QueuedRead;
use super::schedule;
use super::source_texture::SourceViews;
use super::spread::Spread;
use super::{Gpu, GpuOptions};

/// One probe's work on the device: its bind group and pipeline, and per item (a tile of its
/// texels, one chunk of their walks) the uniforms' offset and workgroup count.
struct ProbeWork {
    pipeline: wgpu::ComputePipeline,
    /// One per source window.
    bind_groups: Vec<wgpu::BindGroup>,
    items: Vec<ProbeItem>,
    /// Visits of one run of a tile's walks (an item walks `ProbeItem::runs` of them).
    run_visits: f64,
    /// Per listed texel, per run, `lanes` slots of Σ w·rgb·Ω, Σ w·Ω (gather.wgsl's
    /// `probe_slot`).
    sums: wgpu::Buffer,
    lanes: u32,
    runs: u32,
    /// The order the texels are listed in on the device ([`Spread`]).
    listed_order: Spread,
    /// Kept alive until the work is submitted.
    _buffers: Vec<wgpu::Buffer>,
}

impl Gpu {
    /// Per probe, its level gathered from `base` at its texels (RGB). Every probe's work shares
    /// submissions (each inside the visit budget) and one readback.
    pub fn probe(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        options: &GpuOptions,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        self.probe_sharing(base, probes, options, &mut HostPyramid::default())
    }

    /// [`probe`](Self::probe), sharing `host`, what was made on the host of `base`'s pyramid,
    /// with the caller's other bakes and probes of `base` (`Executor::probe_sharing`).
    pub fn probe_sharing(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        options: &GpuOptions,
        host: &mut HostPyramid,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        crate::exec::check_level(base)?;
        for p in probes {
            check_probe(base, p)?;
        }
        let result = checked(&self.device, " in the accuracy check", || {
            let mut sources = ProbeSources {
                weighted_base: [None, None],
                made: HashMap::new(),
                host,
            };
            let mut work = Vec::with_capacity(probes.len());
            for p in probes.iter().filter(|p| !p.texels.is_empty()) {
                let w = match sources.of(self, base, p.level)? {
                    DeviceSource::Buffers { src, moments } => {
                        let (views, moments) = (SourceViews::BUFFERS, moments.as_ref());
                        self.probe_work(p.level, &src, moments, views, p.texels, options)
                    }
                    // Where the gather reads textures it binds no source buffer (the stand-in).
                    DeviceSource::Textures { src, moments } => {
                        let views = SourceViews {
                            src: Some(&src),
                            moments: moments.as_ref(),
                        };
                        let stand_in = &self.stand_ins().1;
                        self.probe_work(p.level, stand_in, None, views, p.texels, options)
                    }
                };
                work.push(w);
            }
            self.note_device_memory();
            let last = self.run_probes(&work, options)?;
            let sizes: Vec<u64> = work.iter().map(|w| w.sums.size()).collect();
            let buffers: Vec<&wgpu::Buffer> = work.iter().map(|w| &w.sums).collect();
            // Read behind the last submission's dispatches, in it: one wait for both.
            let (device, queue) = (&self.device, &self.queue);
            let read = QueuedRead::behind(device, queue, last, &buffers, &sizes);
            let bytes = read.finish(device, options.timeout)?;
            let mut values = bytes.into_iter().zip(&work);
            Ok(probes
                .iter()
                .map(|p| match p.texels.is_empty() {
                    true => Vec::new(),
                    false => {
                        let (b, w) = values.next().expect("one result per probe with texels");
                        let sums: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&b);
                        let per_texel = (w.lanes * w.runs) as usize;
                        let sums = w.listed_order.unspread(&sums, per_texel);
                        let sums = add_runs(&sums, w.runs as usize, w.lanes as usize);
                        finish_sums(&sums, w.lanes, base, p, &mut sources)
                    }
                })
                .collect())
        });
        self.check_lost()?;
        result
    }

    /// Level `lp` gathered over the weighted base `src` at `texels`, cut into items: tiles of
    /// texels inside the visit budget, chunks of walks inside the loop budget.
    fn probe_work(
        &self,
        lp: &LevelPlan,
        src: &wgpu::Buffer,
        moments: Option<&wgpu::Buffer>,
        views: SourceViews,
        texels: &[u32],
        options: &GpuOptions,
    ) -> ProbeWork {
        let count = texels.len() as u32;
        let cut = self.probe_cut(lp, count, options);
        let src_windows = self.source_windows(lp.source_size);
        let (bytes, items, runs) = self.cut_items(&cut, count, &src_windows, options);
        let storage = |label: &str, size: u64| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let init = |label: &str, contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        let params = init(
            "cubefilter.probe.params",
            &bytes,
            wgpu::BufferUsages::STORAGE,
        );
        let listed_order = Spread::new(texels.len());
        let list = init(
            "cubefilter.probe.texels",
            bytemuck::cast_slice(&listed_order.spread(texels)),
            wgpu::BufferUsages::STORAGE,
        );
        let lanes = match cut.walk {
            ProbeWalk::Wide => schedule::WIDE_LANES,
            ProbeWalk::Texel => 1,
        };
        // The probe entry points write only their sums, at accum (where a bind group without
        // one binds dst, as it also does counts).
        let slots = count * lanes * runs;
        let sums = storage("cubefilter.probe.sums", 16 * slots as u64);
        let bind_groups = src_windows
            .iter()
            .map(|&src_window| {
                let bindings = GatherBindings {
                    params: &params,
                    src,
                    dst: &sums,
                    accum: None,
                    counts: &sums,
                    moments,
                    probe_texels: Some(&list),
                    dst_window: None,
                    src_window,
                    views,
                };
                self.gather_bind_group(&bindings, "cubefilter.probe.bind_group")
            })
            .collect();
        ProbeWork {
            pipeline: self.gather.probe_pipeline(
                &self.device,
                cut.kernel,
                cut.walk,
                lp.moments,
                views.textured(),
            ),
            bind_groups,
            items,
            run_visits: cut.per_texel * cut.per_tile as f64,
            sums,
            lanes,
            runs,
            listed_order,
            _buffers: vec![params, list],
        }
    }

    /// The uniforms of a probe of one texel of `lp`, items after items as [`Gpu::probe`]
    /// binds them: what the probe pipeline's warming dispatch reads (`Gpu::prepare`).
    pub(super) fn probe_params(&self, lp: &LevelPlan, options: &GpuOptions) -> Vec<u8> {
        let cut = self.probe_cut(lp, 1, options);
        let windows = self.source_windows(lp.source_size);
        self.cut_items(&cut, 1, &windows, options).0
    }

    /// Every probe's items in order, in submissions of at most the visit budget, each waited
    /// for but the last, whose encoder is returned unsubmitted (for the probes' read to be
    /// recorded behind it).
    fn run_probes(&self, work: &[ProbeWork], options: &GpuOptions) -> Result<wgpu::CommandEncoder> {
        let all: Vec<(&ProbeWork, ProbeItem)> = work
            .iter()
            .flat_map(|w| w.items.iter().map(move |&i| (w, i)))
            .collect();
        let mut next = 0;
        while next < all.len() {
            let budget = self.visit_budget(options);
            let (mut end, mut visits) = (next, 0.0);
            let item_visits = |(w, i): &(&ProbeWork, ProbeItem)| w.run_visits * i.runs as f64;
            while end < all.len() && (end == next || visits + item_visits(&all[end]) <= budget) {
                visits += item_visits(&all[end]);
                end += 1;
            }
            let submitted = Instant::now();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("cubefilter.probe"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("cubefilter.probe"),
                    timestamp_writes: None,
                });
                for (w, item) in &all[next..end] {
                    pass.set_pipeline(&w.pipeline);
                    pass.set_bind_group(0, &w.bind_groups[item.window], &[item.offset]);
                    pass.dispatch_workgroups(item.groups, item.runs, 1);
                }
            }
            if end == all.len() {
                return Ok(encoder);
            }
            let index = self.queue.submit([encoder.finish()]);
            wait_for(&self.device, index, options.timeout)?;
            self.check_lost()?;
            self.measured(visits, submitted.elapsed());
            next = end;
        }
        // No items: nothing to submit but the read.
        Ok(self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cubefilter.probe"),
            }))
    }
}

/// Probe `p`'s values from its walks' sums, `lanes` per listed texel: the lanes added up (in
/// f64) and divided (by the taps' weights, or a moments level's by its lobe's integral);
/// where no texel centre of the source was inside a cone (one narrower than the gap between
/// them), the texel its direction falls in, the filter's limit as θ → 0 (as `finish` in
/// gather.wgsl).
fn finish_sums(
    sums: &[[f32; 4]],
    lanes: u32,
    base: &CubeLevel,
    p: &Probe,
    sources: &mut ProbeSources<'_>,
) -> Vec<[f32; 3]> {
    let lp = p.level;
    sums.chunks_exact(lanes as usize)
        .zip(p.texels)
        .map(|(parts, &t)| {
            let mut sum = [0.0f64; 4];
            for part in parts {
                for (s, v) in sum.iter_mut().zip(part) {
                    *s += *v as f64;
                }
            }
            if sum[3] > 0.0 {
                let by = if lp.moments { lp.lobe_integral } else { sum[3] };
                return [0, 1, 2].map(|c| (sum[c] / by) as f32);
            }
            let source = sources.on_host(base, lp);
            let v = source.texels[cube::nearest_texel(p.axis(t), source.face_size)];
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The sources a probe's levels gather from, each made once on the host and uploaded: the
/// base weighted, and for a level gathered by moments from pyramid level k, that level
/// weighted and what a moments gather reads of its moments (`geometry::pyramid`, in f64: the
/// finest straight from the base, coarser ones from it). Made on the device by the bake's
/// passes instead, from the base uploaded again, the 1024² check spent 0.49–0.58 s on them:
/// two table passes over the base, each copying it into a texture first.
///
/// Where the gather reads textures they are written straight into textures: a storage buffer
/// copied into one cost the 1024² check two copies of the 96 MiB base more.
struct ProbeSources<'h> {
    /// The base weighted by solid angle (1) or not (0).
    weighted_base: [Option<DeviceSource>; 2],
    /// Per (pyramid level, by solid angle): the weighted level and its moments' taps.
    made: HashMap<(u32, bool), DeviceSource>,
    /// Pyramid levels on the host and their energy moments, shared with the caller's other
    /// bakes and probes of the base.
    host: &'h mut HostPyramid,
}

/// A probe's source on the device, and a moments level's moments: textures where the gather
/// reads those, else storage buffers.
#[derive(Clone)]
enum DeviceSource {
    Buffers {
        src: wgpu::Buffer,
        moments: Option<wgpu::Buffer>,
    },
    Textures {
        src: wgpu::TextureView,
        moments: Option<wgpu::TextureView>,
    },
}

impl DeviceSource {
    /// `level` weighted (by solid angle where `solid_angle`) on the host and uploaded, with
    /// `moments` (a moments gather's taps) beside it, as textures where the gather over a level
    /// of its size reads those.
    fn upload(
        gpu: &Gpu,
        level: &CubeLevel,
        solid_angle: bool,
        moments: Option<&[[f32; 4]]>,
    ) -> Result<DeviceSource> {
        let n = level.face_size;
        if gpu.texture_source_fits(n) {
            let moments = moments
                .map(|m| gpu.texture_of_texels("cubefilter.probe.moments", n, m))
                .transpose()?;
            return Ok(DeviceSource::Textures {
                src: gpu.weighted_texture_on_host(level, solid_angle)?,
                moments,
            });
        }
        let moments = match moments {
            Some(m) => Some(gpu.level_buffer("cubefilter.probe.moments", n, Some(m))?),
            None => None,
        };
        Ok(DeviceSource::Buffers {
            src: gpu.weighted_on_host(level, solid_angle)?,
            moments,
        })
    }
}

impl ProbeSources<'_> {
    /// The weighted source `lp` gathers from `base` and, for a moments level, the moments.
    fn of(&mut self, gpu: &Gpu, base: &CubeLevel, lp: &LevelPlan) -> Result<DeviceSource> {
        let w = lp.solid_angle_weighting;
        let Source::Pyramid(k) = lp.source else {
            if self.weighted_base[w as usize].is_none() {
                self.weighted_base[w as usize] = Some(DeviceSource::upload(gpu, base, w, None)?);
            }
            return Ok(self.weighted_base[w as usize].clone().expect("made above"));
        };
        if let Some(made) = self.made.get(&(k, w)) {
            return Ok(made.clone());
        }
        let (level, moments) = self.host.level_and_moments(base, k);
        let taps = pyramid::moment_taps(moments);
        let made = DeviceSource::upload(gpu, level, w, Some(&taps))?;
        self.made.insert((k, w), made.clone());
        Ok(made)
    }

    /// The source `lp` gathers from `base`, on the host: the base, or its pyramid level.
    fn on_host<'a>(&'a mut self, base: &'a CubeLevel, lp: &LevelPlan) -> &'a CubeLevel {
        match lp.source {
            Source::Pyramid(k) => self.host.level(base, k),
            _ => base,
        }
    }
}
