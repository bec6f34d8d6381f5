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
use super::gather::{
    GatherBindings, GatherParams, ProbeWalk, KERNEL_POWER, KERNEL_POWER_10, KERNEL_POWER_4,
    KERNEL_POWER_6, PARAMS_STRIDE, PROBE_ENTRY_POINTS,
};
use super::gather_items::{item_params, walk_chunks_in, Tile};
use super::readback::QueuedRead;
use super::schedule::{self, Schedule};
use super::series::shader_kernel;
use super::source_texture::SourceViews;
use super::spread::Spread;
use super::window::RowWindow;
use super::{Gpu, GpuOptions};

/// The shader kernel a probe of `lp` runs: cosine power always by the full `power_log` (its
/// series below x = 1/4, the logarithm beyond; as accurate as the split variants everywhere),
/// so that one pipeline serves every level of a check.
fn probe_kernel(lp: &LevelPlan) -> u32 {
    match shader_kernel(lp) {
        KERNEL_POWER_4 | KERNEL_POWER_6 | KERNEL_POWER_10 => KERNEL_POWER,
        k => k,
    }
}

/// Every item's uniforms (PARAMS_STRIDE apart) and its (offset, workgroups, source window):
/// tiles of `per_tile` listed texels, each walk over every row range of `ranges` (each inside
/// the source window of the binding it names) in `chunks`, `group` texels per workgroup.
fn probe_items(
    level: &GatherParams,
    count: u32,
    per_tile: u32,
    ranges: &[(RowWindow, usize)],
    chunks: u32,
    group: u32,
) -> (Vec<u8>, Vec<ProbeItem>) {
    let tiles: Vec<Tile> = (0..count.div_ceil(per_tile))
        .map(|t| Tile {
            row_offset: t * per_tile,
            row_count: per_tile.min(count - t * per_tile),
            col_offset: 0,
            col_count: level.dst_size,
            face_first: 0,
            faces: 1,
            window: 0,
            flags: 0,
        })
        .collect();
    let windows: Vec<RowWindow> = ranges.iter().map(|r| r.0).collect();
    let (bytes, params) = item_params(level, &tiles, &[], &windows, chunks);
    let per_window = chunks as usize;
    let items = params
        .iter()
        .enumerate()
        .map(|(k, p)| ProbeItem {
            offset: (k as u64 * PARAMS_STRIDE) as u32,
            groups: p.row_count.div_ceil(group),
            window: ranges[(k / per_window) % ranges.len()].1,
        })
        .collect();
    (bytes, items)
}

/// The source rows a probe's walks are split into: each window's rows in runs of at most
/// `rows` (all of them where `rows` is `None`), with the index of the window whose binding
/// they are read through. A run's walk visits only its own rows: unlike chunks of a walk's
/// taps, which each count the taps of every row before their own (the rows' spans computed
/// again and again: at 4096², 180 chunks of a hemisphere's walk over its 12 000 rows), a
/// run costs its taps and the region set-up of its faces.
fn row_ranges(src_windows: &[RowWindow], rows: Option<u32>) -> Vec<(RowWindow, usize)> {
    src_windows
        .iter()
        .enumerate()
        .flat_map(|(k, w)| {
            let step = rows.unwrap_or(w.end_row - w.first_row).max(1);
            (w.first_row..w.end_row)
                .step_by(step as usize)
                .map(move |first| {
                    let end_row = (first + step).min(w.end_row);
                    (
                        RowWindow {
                            first_row: first,
                            end_row,
                            ..*w
                        },
                        k,
                    )
                })
        })
        .collect()
}

/// One dispatch of a probe: its uniforms' offset, workgroups, and source window.
#[derive(Clone, Copy, Debug)]
struct ProbeItem {
    offset: u32,
    groups: u32,
    window: usize,
}

/// The pipeline a probe of `lp` runs: its shader kernel ([`probe_kernel`]) and how its
/// texels' walks are spread over a workgroup's lanes. (A lockstep walk, four listed texels per
/// invocation sharing each load of the whole source, measured 3–4× slower than the wide walk
/// on lavapipe at 256² and 1024², and was taken out.)
pub(super) fn variant(lp: &LevelPlan) -> (u32, ProbeWalk) {
    let walk = if lp.box_radius_texels >= WIDE_RADIUS_TEXELS || lp.half_angle_rad >= WIDE_HALF_ANGLE
    {
        ProbeWalk::Wide
    } else {
        ProbeWalk::Texel
    };
    (probe_kernel(lp), walk)
}

/// Half-angle from which a probe's lanes share each texel's walk whatever the source's size:
/// a cone of 60° holds a quarter of the sphere.
const WIDE_HALF_ANGLE: f64 = std::f64::consts::FRAC_PI_3;

/// Cone radius, in source texels at a face centre, from which a probe's lanes share each
/// texel's walk (`gather_probe`) rather than each walking its own (`gather_probe_texel`).
/// Listed texels lie far apart, so lanes walking their own cones load from far apart and
/// diverge: at 256² the check's levels 0–2 (radii 14–33 texels) ran at 0.6–0.9e8 exact
/// visits/s so, against 2.2–4.4e8 for the wide levels; walked wide, a batch of the twelve
/// bundled maps spent 1.18–1.20 s checking against 1.28–1.32 s (two alternating batches), and
/// 1024² was unchanged (1.96–2.07 s against 1.95–2.09 s).
const WIDE_RADIUS_TEXELS: f64 = 8.0;

/// Most workgroups one dispatch may have along x (WebGPU's limit).
const MAX_GROUPS: u32 = 65535;

/// One probe's work on the device: its bind group and pipeline, and per item (a tile of its
/// texels, one chunk of their walks) the uniforms' offset and workgroup count.
struct ProbeWork {
    pipeline: wgpu::ComputePipeline,
    /// One per source window.
    bind_groups: Vec<wgpu::BindGroup>,
    items: Vec<ProbeItem>,
    item_visits: f64,
    /// Per listed texel, `lanes` slots of Σ w·rgb·Ω, Σ w·Ω (gather.wgsl's `probe_store`).
    sums: wgpu::Buffer,
    lanes: u32,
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
                        let sums = w.listed_order.unspread(&sums, w.lanes as usize);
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
        let (level, chunks) = (&cut.level, cut.chunks);
        let src_windows = self.source_windows(lp.source_size);
        let ranges = row_ranges(&src_windows, cut.rows_per_item);
        let (bytes, items) = probe_items(level, count, cut.per_tile, &ranges, chunks, cut.group);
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
        let sums = storage("cubefilter.probe.sums", 16 * (count * lanes) as u64);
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
            item_visits: cut.per_texel * cut.per_tile as f64,
            sums,
            lanes,
            listed_order,
            _buffers: vec![params, list],
        }
    }

    /// The uniforms of a probe of one texel of `lp`, items after items as [`Gpu::probe`]
    /// binds them: what the probe pipeline's warming dispatch reads (`Gpu::prepare`).
    pub(super) fn probe_params(&self, lp: &LevelPlan, options: &GpuOptions) -> Vec<u8> {
        let cut = self.probe_cut(lp, 1, options);
        let ranges = row_ranges(&self.source_windows(lp.source_size), cut.rows_per_item);
        probe_items(&cut.level, 1, cut.per_tile, &ranges, cut.chunks, cut.group).0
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
            while end < all.len() && (end == next || visits + all[end].0.item_visits <= budget) {
                visits += all[end].0.item_visits;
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
                    pass.dispatch_workgroups(item.groups, 1, 1);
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
            let moments = moments.map(|m| gpu.texture_of_texels("cubefilter.probe.moments", n, m));
            return Ok(DeviceSource::Textures {
                src: gpu.weighted_texture_on_host(level, solid_angle),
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

/// How a probe of `count` texels is cut up ([`Gpu::probe_cut`]).
struct ProbeCut {
    kernel: u32,
    walk: ProbeWalk,
    /// The level's uniforms, chunk size set.
    level: GatherParams,
    chunks: u32,
    /// Source rows per item, where a walk is split by rows (see [`row_ranges`]) rather than
    /// into chunks of its taps.
    rows_per_item: Option<u32>,
    /// Estimated visits of one texel's item.
    per_texel: f64,
    /// Listed texels per workgroup.
    group: u32,
    /// Listed texels per tile (per item).
    per_tile: u32,
}

impl Gpu {
    /// The walk, chunks and tiles of a probe of `count` texels of `lp`.
    fn probe_cut(&self, lp: &LevelPlan, count: u32, options: &GpuOptions) -> ProbeCut {
        // Narrow cones walk short rows: one invocation per texel; wide ones share a texel's
        // long rows among a workgroup's lanes.
        let (kernel, walk) = variant(lp);
        let schedule = match walk {
            ProbeWalk::Wide => Schedule::Wide,
            ProbeWalk::Texel => Schedule::PerTexel,
        };
        let invocations = PROBE_ENTRY_POINTS[walk as usize].1[0];
        let visits = schedule::estimated_visits(lp, false, schedule);
        let n = lp.source_size;
        let budget = self.loop_budget * 64 / invocations;
        let (chunk_taps, chunks, rows_per_item, per_texel) = match walk {
            ProbeWalk::Wide => {
                // Each lane walks every WIDE_LANES-th row whole (gather.wgsl's `gather_probe`):
                // at most ⌈rows / WIDE_LANES⌉ rows of the walk's widest (a cone spans as many
                // columns of a face as rows), an iteration each and one more; the face loop and
                // set-up take the rest of a 64-iteration margin. Where the whole walk does not
                // fit, it is split into runs of source rows (see [`row_ranges`]).
                let (_, max_rows) = schedule::walk_bounds(lp, false, schedule);
                let widest = (max_rows / 6).clamp(1, n);
                let lanes = schedule::WIDE_LANES;
                let rows = lanes * (budget.saturating_sub(64) / (widest + 1)).max(1);
                if max_rows <= rows {
                    (u32::MAX, 1, None, visits)
                } else {
                    let run_visits = (rows as f64 * widest as f64).min(visits);
                    (u32::MAX, 1, Some(rows), run_visits)
                }
            }
            ProbeWalk::Texel => {
                let (chunk_taps, chunks) =
                    walk_chunks_in(self, lp, false, schedule, invocations, false);
                // A walk longer than one chunk is split into runs of source rows instead, as
                // many as the loop budget allows: per row, one iteration per tap and one more.
                let rows = (budget.saturating_sub(64) / (n + 1)).max(1);
                if chunks > 1 && rows < 6 * n {
                    let run_visits = (rows as f64 * n as f64).min(visits);
                    (u32::MAX, 1, Some(rows), run_visits)
                } else {
                    (chunk_taps, chunks, None, visits / chunks as f64)
                }
            }
        };
        // Listed texels per workgroup: one for the wide walk, one per invocation otherwise.
        let group = match walk {
            ProbeWalk::Wide => 1,
            ProbeWalk::Texel => invocations,
        };
        let per_tile = ((self.visit_budget(options) / per_texel.max(1.0)).floor() as u32)
            .clamp(1, count.min(MAX_GROUPS * group));
        let level = GatherParams {
            chunk_taps,
            ..GatherParams::for_level(lp, false)
        };
        ProbeCut {
            kernel,
            walk,
            level,
            chunks,
            rows_per_item,
            per_texel,
            group,
            per_tile,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of rows cover each window's rows exactly once, in order, each naming its window's
    /// binding; without a run length, one run per window.
    #[test]
    fn row_ranges_cover_every_window_once() {
        let window = |first_row, end_row, base| RowWindow {
            first_row,
            end_row,
            base,
            face_size: 16,
        };
        let windows = [window(0, 40, 0), window(40, 96, 512)];
        assert_eq!(
            row_ranges(&windows, None),
            vec![(windows[0], 0), (windows[1], 1)]
        );
        let runs = row_ranges(&windows, Some(16));
        let rows: Vec<(u32, u32, u32, usize)> = runs
            .iter()
            .map(|(w, k)| (w.first_row, w.end_row, w.base, *k))
            .collect();
        assert_eq!(
            rows,
            vec![
                (0, 16, 0, 0),
                (16, 32, 0, 0),
                (32, 40, 0, 0),
                (40, 56, 512, 1),
                (56, 72, 512, 1),
                (72, 88, 512, 1),
                (88, 96, 512, 1),
            ]
        );
    }
}
