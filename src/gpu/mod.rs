//! The wgpu executor: device setup, pipelines built once, per-level encoding, readback.
//!
//! Algorithm code receives a device and never creates one: [`Gpu::new`] picks an adapter,
//! [`Gpu::from_device`] adopts an engine's, and both share the same inner code.

pub mod fixup;
pub mod gather;
pub mod readback;
pub mod sh;
pub mod shaders;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use wgpu::util::DeviceExt;

use crate::cube::{self, FACES};
use crate::cubemap::{CubeLevel, Cubemap};
use crate::plan::{LevelPlan, Plan, Source};
use crate::reference::{self, TapCounts};
use crate::report::LevelReport;
use crate::seam;
use crate::{Error, Result};

use gather::{GatherParams, GatherPipelines, ReduceParams, WeightParams, PARAMS_STRIDE};

/// How the GPU executor splits and checks its work.
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Longest a submission should run, so that none trips a driver watchdog (Windows TDR is
    /// 2 s) and progress moves: work is batched by the throughput measured so far.
    pub max_ms_per_submit: f64,
    /// Upper bound on source-texel visits per submission whatever the throughput.
    pub max_visits_per_submit: f64,
    /// Walk every texel of every face instead of the cone regions (the brute-force check).
    pub all_texels: bool,
    /// Longest wait for one submission before the bake is abandoned with an error.
    pub timeout: Duration,
    /// Share of a shared 2×2 walk's taps that must be inside each texel's cone for a level to
    /// use quad scheduling (`gather_quad` in shaders/gather.wgsl); above 1 disables it.
    pub min_quad_efficiency: f64,
    /// Run every level with this schedule where it applies (tests and experiments); `None`
    /// lets `gather::schedule` choose per level.
    pub schedule: Option<gather::Schedule>,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            max_ms_per_submit: 250.0,
            max_visits_per_submit: 1.5e8,
            all_texels: false,
            timeout: Duration::from_secs(120),
            min_quad_efficiency: 0.75,
            schedule: None,
        }
    }
}

/// A device with the pipelines built for it, reusable across levels and files.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
    gather: GatherPipelines,
    fixup: fixup::FixupPipelines,
    /// The SH projection, built on first use (only `--irradiance` needs it).
    sh: std::sync::OnceLock<sh::ShPipelines>,
    /// Normalizer / solid-angle tables by face size, built once per size (the gather, the
    /// pyramid and the SH projection all read them).
    tables: Mutex<HashMap<u32, Arc<wgpu::Buffer>>>,
    lost: Arc<Mutex<Option<String>>>,
    /// Loop iterations one invocation may run per dispatch (see `gather::loop_budget`).
    loop_budget: u32,
    /// Measured throughput, texel visits per millisecond (a guess by adapter type until the
    /// first submission is timed).
    visits_per_ms: Mutex<f64>,
}

impl Gpu {
    /// Picks an adapter: `WGPU_ADAPTER_NAME` (substring, case-insensitive) and `WGPU_BACKEND`
    /// are honoured; otherwise a discrete GPU, then integrated, then virtual, then a CPU
    /// adapter such as lavapipe.
    pub fn new() -> Result<Gpu> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Gpu> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapters = instance.enumerate_adapters(backends).await;
        let names: Vec<String> = adapters
            .iter()
            .map(|a| format!("{} ({:?})", a.get_info().name, a.get_info().backend))
            .collect();
        let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(want) => {
                let want = want.to_lowercase();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&want))
                    .ok_or_else(|| {
                        Error::NoAdapter(format!(
                            "WGPU_ADAPTER_NAME={want} matches none of [{}]",
                            names.join(", ")
                        ))
                    })?
            }
            Err(_) => {
                let rank = |t: wgpu::DeviceType| match t {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu => 2,
                    wgpu::DeviceType::Cpu => 3,
                    wgpu::DeviceType::Other => 4,
                };
                adapters
                    .into_iter()
                    .filter(|a| {
                        a.get_downlevel_capabilities()
                            .flags
                            .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
                    })
                    .min_by_key(|a| rank(a.get_info().device_type))
                    .ok_or_else(|| {
                        Error::NoAdapter(format!(
                            "backends {backends:?} offer no compute-capable adapter"
                        ))
                    })?
            }
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("cubefilter.device"),
                required_features: wgpu::Features::empty(),
                // The adapter's own limits: large cubes need big storage buffers.
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| Error::Gpu(format!("the adapter refused a device: {e}")))?;
        Self::from_device(device, queue, adapter.get_info())
    }

    /// Adopts an existing device (an engine's), building the pipelines on it.
    pub fn from_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter_info: wgpu::AdapterInfo,
    ) -> Result<Gpu> {
        let lost = Arc::new(Mutex::new(None));
        let lost_cb = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = lost_cb.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let gather = GatherPipelines::new(&device);
        let fixup = fixup::FixupPipelines::new(&device);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("building the pipelines failed: {e}")));
        }
        let loop_budget = gather::loop_budget(&adapter_info);
        // Conservative starting points: lavapipe on two cores does ~3e5 visits/ms.
        let visits_per_ms = Mutex::new(if adapter_info.device_type == wgpu::DeviceType::Cpu {
            1e5
        } else {
            1e7
        });
        Ok(Gpu {
            device,
            queue,
            adapter_info,
            gather,
            fixup,
            sh: std::sync::OnceLock::new(),
            tables: Mutex::new(HashMap::new()),
            lost,
            loop_budget,
            visits_per_ms,
        })
    }

    /// Visits one submission may carry: half of what the measured throughput does in the time
    /// budget (the estimates of a submission's visits are themselves approximate).
    fn visit_budget(&self, options: &GpuOptions) -> f64 {
        let rate = *self.visits_per_ms.lock().expect("throughput poisoned");
        (0.5 * rate * options.max_ms_per_submit).clamp(1e4, options.max_visits_per_submit)
    }

    /// Folds a timed submission into the throughput estimate (submissions too short to time
    /// well are skipped; the estimate follows slowdowns at once and speed-ups gradually).
    fn measured(&self, visits: f64, elapsed: Duration) {
        let ms = elapsed.as_secs_f64() * 1e3;
        if ms < 5.0 {
            return;
        }
        let rate = visits / ms;
        let mut r = self.visits_per_ms.lock().expect("throughput poisoned");
        *r = if rate < *r {
            rate
        } else {
            0.7 * *r + 0.3 * rate
        };
    }

    /// "name (backend, type)" of the adapter that runs the bakes.
    pub fn adapter_name(&self) -> String {
        let i = &self.adapter_info;
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    fn check_lost(&self) -> Result<()> {
        match self.lost.lock().ok().and_then(|l| l.clone()) {
            Some(m) => Err(Error::Gpu(format!("the device was lost ({m}); the driver may have reset it: try a smaller --size or another adapter"))),
            None => Ok(()),
        }
    }

    /// The normalizer / solid-angle table of an N×N cube on the device, cached per size.
    fn table(&self, face_size: u32) -> Arc<wgpu::Buffer> {
        let mut tables = self.tables.lock().expect("table cache poisoned");
        tables
            .entry(face_size)
            .or_insert_with(|| Arc::new(table_buffer(&self.device, face_size)))
            .clone()
    }

    /// Radiance SH coefficients L_lm of `level` up to `order` (RGB, index l² + l + m, the
    /// convention of `crate::sh`): f32 partial sums on the device, added in f64.
    pub fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        let pipelines = match self.sh.get() {
            Some(p) => p,
            None => {
                let built = sh::ShPipelines::new(&self.device)?;
                self.sh.get_or_init(|| built)
            }
        };
        let table = self.table(level.face_size);
        pipelines.project(&self.device, &self.queue, level, &table, order)
    }

    fn level_buffer(
        &self,
        label: &str,
        face_size: u32,
        contents: Option<&[[f32; 4]]>,
    ) -> Result<wgpu::Buffer> {
        let size = (FACES as u64) * (face_size as u64).pow(2) * 16;
        let limits = self.device.limits();
        let max = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if size > max {
            return Err(Error::Gpu(format!(
                "a {face_size}² RGBA32F level needs a {:.0} MiB buffer but {} allows {:.0} MiB: use a smaller --size or --backend cpu",
                size as f64 / 1048576.0,
                self.adapter_info.name,
                max as f64 / 1048576.0
            )));
        }
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        Ok(match contents {
            Some(texels) => self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(texels),
                    usage,
                }),
            None => self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            }),
        })
    }

    /// Builds what `plan` will use and is not built yet: its gather pipelines (compiled on
    /// first use; on lavapipe each costs tens of milliseconds) and its normalizer tables. A
    /// bake does this itself; a benchmark calls it first so that it times only the bake.
    pub fn prepare(&self, plan: &Plan, options: &GpuOptions) {
        for lp in &plan.levels {
            let schedule = gather::schedule(
                lp,
                options.all_texels,
                options.min_quad_efficiency,
                options.schedule,
            );
            self.gather.pipeline(
                &self.device,
                gather::shader_kernel(lp),
                schedule,
                lp.moments,
            );
            self.table(lp.source_size);
            // The reductions down to a pyramid source read the table of every finer size.
            if let Source::Pyramid(p) = lp.source {
                for k in 0..p {
                    self.table(plan.base_size >> k);
                }
            }
        }
    }

    /// Runs `plan` over `base`. `progress` is told each finished level.
    pub fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        options: &GpuOptions,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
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
        let mut outputs: Vec<Option<wgpu::Buffer>> = Vec::with_capacity(plan.levels.len());
        // The source pyramid, built as far as the plan needs; index 0 stands for the base.
        let mut pyramid: Vec<wgpu::Buffer> = vec![base_buffer.clone()];
        // Solid-angle-weighted copies of the levels that serve as sources, made once each.
        let mut weighted: HashMap<Source, wgpu::Buffer> = HashMap::new();
        // Energy moments of the pyramid levels moments levels read; index 0 the base's.
        let mut moments: Vec<wgpu::Buffer> = Vec::new();
        // ... and what the gather reads of them (centroid, spread), by pyramid level.
        let mut moment_taps: HashMap<u32, wgpu::Buffer> = HashMap::new();
        let mut levels = Vec::with_capacity(plan.levels.len());
        let mut reports = Vec::with_capacity(plan.levels.len());
        for lp in &plan.levels {
            let start = Instant::now();
            if !lp.copy_source && !weighted.contains_key(&lp.source) {
                if let Source::Pyramid(p) = lp.source {
                    while pyramid.len() <= p as usize {
                        let k = pyramid.len() as u32;
                        let next = self
                            .reduce_source(&pyramid[k as usize - 1], base.face_size >> (k - 1))?;
                        pyramid.push(next);
                    }
                }
                let raw = match lp.source {
                    Source::Base => &base_buffer,
                    Source::Level(k) => outputs[k as usize]
                        .as_ref()
                        .expect("kept for its later levels"),
                    Source::Pyramid(p) => &pyramid[p as usize],
                };
                let w = self.weight_source(raw, lp.source_size, lp.solid_angle_weighting)?;
                weighted.insert(lp.source, w);
            }
            let level_moments = match lp.source {
                Source::Pyramid(p) if lp.moments && !lp.copy_source => {
                    if moments.is_empty() {
                        moments.push(self.moments_pass(&base_buffer, base.face_size, true)?);
                    }
                    while moments.len() <= p as usize {
                        let k = moments.len() as u32;
                        let next = self.moments_pass(
                            &moments[k as usize - 1],
                            base.face_size >> (k - 1),
                            false,
                        )?;
                        moments.push(next);
                    }
                    if let std::collections::hash_map::Entry::Vacant(e) = moment_taps.entry(p) {
                        e.insert(self.moments_finish(&moments[p as usize], base.face_size >> p)?);
                    }
                    Some(&moment_taps[&p])
                }
                _ => None,
            };
            let (dst, counts) = if lp.copy_source {
                // GGX level 0 (r = 0): the base itself, bit for bit (the plan's source is the base).
                let label = format!("cubefilter.level{}", lp.level);
                let dst = self.level_buffer(&label, lp.face_size, Some(&base.texels))?;
                (dst, TapCounts::default())
            } else {
                self.gather_level(lp, &weighted[&lp.source], level_moments, options)?
            };
            let n = lp.face_size;
            let seam_before = if lp.fixup.mode.is_edge_pass() || lp.average_faces {
                Some(seam::seam_stats(&readback::read_level(
                    &self.device,
                    &self.queue,
                    &dst,
                    n,
                )?))
            } else {
                None
            };
            self.fixup
                .apply(&self.device, &self.queue, &dst, n, &lp.fixup)?;
            let mut level = readback::read_level(&self.device, &self.queue, &dst, n)?;
            if lp.average_faces {
                reference::average_faces(&mut level);
                self.queue
                    .write_buffer(&dst, 0, bytemuck::cast_slice(&level.texels));
            }
            let mut report = LevelReport::new(lp, counts, start.elapsed().as_secs_f64() * 1e3);
            if !lp.copy_source {
                report.schedule = Some(
                    gather::schedule(
                        lp,
                        options.all_texels,
                        options.min_quad_efficiency,
                        options.schedule,
                    )
                    .name(),
                );
            }
            report.seam_before = seam_before;
            report.seam_after = Some(seam::seam_stats(&level));
            progress(&report);
            reports.push(report);
            levels.push(level);
            // Keep a level on the device only if a later level gathers from it.
            let needed = plan
                .levels
                .iter()
                .any(|l| l.source == Source::Level(lp.level));
            outputs.push(needed.then_some(dst));
        }
        Ok((Cubemap { levels }, reports))
    }

    /// A source level multiplied by its texels' solid angles (weight.wgsl).
    /// A source level multiplied by its texels' solid angles (weight.wgsl).
    fn weight_source(
        &self,
        raw: &wgpu::Buffer,
        face_size: u32,
        solid_angle: bool,
    ) -> Result<wgpu::Buffer> {
        let texels = FACES as u32 * face_size * face_size;
        let out =
            self.level_buffer(&format!("cubefilter.weighted.{face_size}"), face_size, None)?;
        let params = WeightParams {
            texel_count: texels,
            solid_angle: solid_angle as u32,
            ..Default::default()
        };
        let groups = texels.div_ceil(64);
        self.table_pass(
            "cubefilter.weight",
            &self.gather.weight,
            bytemuck::bytes_of(&params),
            face_size,
            raw,
            &out,
            [groups.min(65535), groups.div_ceil(65535), 1],
        );
        Ok(out)
    }

    /// One level of the source pyramid (reduce.wgsl): `child` (even face size) halved.
    fn reduce_source(&self, child: &wgpu::Buffer, child_size: u32) -> Result<wgpu::Buffer> {
        self.face_pass(
            "pyramid",
            &self.gather.reduce,
            child,
            child_size,
            child_size / 2,
        )
    }

    /// Energy moments (reduce.wgsl): of the base texels themselves (`of_base`, `src` the raw
    /// base of face size `size`), or of a pyramid level from its children's (`src` the moments
    /// of face size `size`).
    fn moments_pass(&self, src: &wgpu::Buffer, size: u32, of_base: bool) -> Result<wgpu::Buffer> {
        if of_base {
            self.face_pass("moments", &self.gather.moments_base, src, size, size)
        } else {
            self.face_pass("moments", &self.gather.moments_reduce, src, size, size / 2)
        }
    }

    /// The centroid and spread a moments gather reads, from a level's moments (reduce.wgsl).
    fn moments_finish(&self, raw: &wgpu::Buffer, size: u32) -> Result<wgpu::Buffer> {
        self.face_pass("moment_taps", &self.gather.moments_final, raw, size, size)
    }

    /// A reduce.wgsl pass over `src` (face size `child_size`, the `ReduceParams` and the table
    /// it reads) into a new level of face size `n`, one invocation per output texel.
    fn face_pass(
        &self,
        name: &str,
        pipeline: &wgpu::ComputePipeline,
        src: &wgpu::Buffer,
        child_size: u32,
        n: u32,
    ) -> Result<wgpu::Buffer> {
        let out = self.level_buffer(&format!("cubefilter.{name}.{n}"), n, None)?;
        let params = ReduceParams {
            child_size,
            ..Default::default()
        };
        self.table_pass(
            &format!("cubefilter.{name}"),
            pipeline,
            bytemuck::bytes_of(&params),
            child_size,
            src,
            &out,
            [n.div_ceil(8), n.div_ceil(8), FACES as u32],
        );
        Ok(out)
    }

    /// Encodes and submits one pass of the (uniform, normalizer table, source, destination)
    /// layout that weight.wgsl and reduce.wgsl share.
    #[allow(clippy::too_many_arguments)]
    fn table_pass(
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
            &self.gather.weight_layout,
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

    /// One level's gather: output rows in tiles, each tile's taps in chunks, submissions
    /// bounded by the visit budget. Returns the level's buffer and its tap counts.
    fn gather_level(
        &self,
        lp: &LevelPlan,
        src: &wgpu::Buffer,
        moments: Option<&wgpu::Buffer>,
        options: &GpuOptions,
    ) -> Result<(wgpu::Buffer, TapCounts)> {
        let n = lp.face_size;
        let dst = self.level_buffer(&format!("cubefilter.level{}", lp.level), n, None)?;
        let level_params = GatherParams::for_level(lp, options.all_texels);
        let schedule = gather::schedule(
            lp,
            options.all_texels,
            options.min_quad_efficiency,
            options.schedule,
        );
        // Chunks of the walk: each stays inside the adapter's loop budget, counting one
        // iteration per tap, per row (even a skipped one) and a few for the faces.
        let (max_taps, max_rows) = gather::walk_bounds(lp, options.all_texels, schedule);
        // `loop_budget` is per invocation of a 64-invocation workgroup; smaller workgroups
        // share gallivm's limit among fewer invocations.
        let budget = self.loop_budget * 64 / gather::invocations(schedule);
        let chunk_taps = if matches!(
            schedule,
            gather::Schedule::Wide | gather::Schedule::WideQuad
        ) {
            // Each lane runs one iteration per WIDE_LANES taps of a row, and up to two per row.
            budget
                .saturating_sub(2 * max_rows + 64)
                .max(64)
                .saturating_mul(gather::WIDE_LANES)
        } else {
            budget.saturating_sub(max_rows + 64).max(64)
        };
        let chunks = max_taps.div_ceil(chunk_taps as u64).max(1) as u32;
        let level_params = GatherParams {
            chunk_taps,
            ..level_params
        };
        let accum = if chunks > 1 {
            Some(self.level_buffer(&format!("cubefilter.accum{}", lp.level), n, None)?)
        } else {
            None
        };

        // Tiles of whole output rows (on all six faces), sized to the visit budget.
        let per_texel = gather::estimated_visits(lp, options.all_texels, schedule);
        let per_chunk_row = (per_texel / chunks as f64).max(1.0) * 6.0 * n as f64;
        // Tiles of whole output rows that fit one submission's budget; they start on block rows.
        let rows_per_tile =
            ((self.visit_budget(options) / per_chunk_row).floor() as u32).clamp(1, n);
        let rows_per_tile = if rows_per_tile < n {
            (rows_per_tile - rows_per_tile % 16).max(16).min(n)
        } else {
            n
        };
        let tiles = n.div_ceil(rows_per_tile);
        let items = (tiles * chunks) as u64;
        let mut params_bytes = vec![0u8; (items * PARAMS_STRIDE) as usize];
        for t in 0..tiles {
            for c in 0..chunks {
                let mut flags = level_params.flags;
                if c == 0 {
                    flags |= gather::FLAG_FIRST_CHUNK;
                }
                if c + 1 == chunks {
                    flags |= gather::FLAG_LAST_CHUNK;
                }
                let p = GatherParams {
                    row_offset: t * rows_per_tile,
                    row_count: rows_per_tile.min(n - t * rows_per_tile),
                    chunk_index: c,
                    flags,
                    ..level_params
                };
                let at = ((t * chunks + c) as u64 * PARAMS_STRIDE) as usize;
                params_bytes[at..at + std::mem::size_of::<GatherParams>()]
                    .copy_from_slice(bytemuck::bytes_of(&p));
            }
        }
        let label = |what: &str| format!("cubefilter.gather.level{}.{what}", lp.level);
        let params = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label("params")),
                contents: &params_bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        // Visited and inside counts per output texel (shaders/gather.wgsl, `counts`).
        let counts_size = 8 * FACES as u64 * (n as u64).pow(2);
        let counts = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label("counts")),
            size: counts_size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label("bind_group")),
            layout: &self.gather.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &params,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<GatherParams>() as u64),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.table(lp.source_size).as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: src.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: dst.as_entire_binding(),
                },
                // A one-chunk level never touches accum; bind dst there to avoid allocating it.
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: accum.as_ref().unwrap_or(&dst).as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: counts.as_entire_binding(),
                },
                // Read by moments levels only; others bind their source there.
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: moments.unwrap_or(src).as_entire_binding(),
                },
            ],
        });
        let pipeline = self.gather.pipeline(
            &self.device,
            gather::shader_kernel(lp),
            schedule,
            moments.is_some(),
        );
        // Output texels per workgroup along x and y.
        let group = match schedule {
            gather::Schedule::PerTexel => 8,
            gather::Schedule::Quad => 16,
            gather::Schedule::Wide => 1,
            gather::Schedule::WideQuad => 2,
        };
        // Batch dispatches into submissions of at most the visit budget.
        let item_visits = per_chunk_row * rows_per_tile as f64;
        let mut item = 0u32;
        while (item as u64) < items {
            // As many items as the time budget allows at the throughput measured so far.
            let budget = self.visit_budget(options);
            let per_submit = ((budget / item_visits).floor() as u32).max(1);
            let batch_end = (item + per_submit).min(items as u32);
            let submitted = Instant::now();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&label("encoder")),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(&label("pass")),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipeline);
                for k in item..batch_end {
                    let t = k / chunks;
                    let rows = rows_per_tile.min(n - t * rows_per_tile);
                    pass.set_bind_group(0, &bind_group, &[(k as u64 * PARAMS_STRIDE) as u32]);
                    pass.dispatch_workgroups(n.div_ceil(group), rows.div_ceil(group), FACES as u32);
                }
            }
            let index = self.queue.submit([encoder.finish()]);
            wait_for(&self.device, index, options.timeout)?;
            self.check_lost()?;
            self.measured(item_visits * (batch_end - item) as f64, submitted.elapsed());
            item = batch_end;
        }
        let counters: Vec<u32> = bytemuck::cast_slice(&readback::read_buffer(
            &self.device,
            &self.queue,
            &counts,
            counts_size,
        )?)
        .to_vec();
        let counts = counters.chunks(2).fold(TapCounts::default(), |mut c, p| {
            c += TapCounts {
                visited: p[0] as u64,
                inside: p[1] as u64,
            };
            c
        });
        Ok((dst, counts))
    }
}

/// Runs `f` inside out-of-memory and validation error scopes and turns what they catch into
/// errors a user can act on; `what` (e.g. " in the SH projection") says where.
pub(crate) fn checked<T>(
    device: &wgpu::Device,
    what: &str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = f();
    let validation = pollster::block_on(validation.pop());
    let oom = pollster::block_on(oom.pop());
    if let Some(e) = oom {
        return Err(Error::Gpu(format!(
            "out of GPU memory{what}: {e}; use a smaller --size"
        )));
    }
    if let Some(e) = validation {
        return Err(Error::Gpu(format!(
            "validation error{what} (a cubefilter bug, please report it): {e}"
        )));
    }
    result
}

/// A bind group binding each of `buffers`, whole, at bindings 0, 1, … in order.
pub(crate) fn bind_buffers(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A compute-stage storage buffer entry of a bind group layout.
pub(crate) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Storage { read_only },
        false,
        None,
    )
}

/// A compute-stage uniform buffer entry of a bind group layout, `size` bytes.
pub(crate) fn uniform_entry(
    binding: u32,
    has_dynamic_offset: bool,
    size: usize,
) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(
        binding,
        wgpu::BufferBindingType::Uniform,
        has_dynamic_offset,
        wgpu::BufferSize::new(size as u64),
    )
}

fn buffer_entry(
    binding: u32,
    ty: wgpu::BufferBindingType,
    has_dynamic_offset: bool,
    min_binding_size: Option<wgpu::BufferSize>,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size,
        },
        count: None,
    }
}

/// The normalizer / solid-angle table of an N×N cube as a storage buffer of vec4 (unit
/// direction, solid angle): built in f64 and uploaded as f32, since the solid-angle formula
/// cancels catastrophically in f32.
pub(crate) fn table_buffer(device: &wgpu::Device, face_size: u32) -> wgpu::Buffer {
    let data: Vec<[f32; 4]> = cube::texel_table(face_size)
        .iter()
        .map(|t| {
            let d = t.direction;
            [d[0] as f32, d[1] as f32, d[2] as f32, t.solid_angle as f32]
        })
        .collect();
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(&format!("cubefilter.table.{face_size}")),
        contents: bytemuck::cast_slice(&data),
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// Device memory a bake needs, planned before anything is allocated (RGBA f32 texels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MemoryPlan {
    /// Everything alive at the peak, an upper bound: base, pyramid and its moments,
    /// solid-angle-weighted sources, normalizer tables, kept chain levels, and the largest
    /// level's output, partial sums, readback copy and tap counts.
    pub peak_bytes: u64,
    /// The largest single buffer (a full-resolution level).
    pub largest_buffer_bytes: u64,
}

impl MemoryPlan {
    pub fn new(plan: &Plan) -> MemoryPlan {
        let level_bytes = |n: u32| 16 * FACES as u64 * (n as u64).pow(2);
        let base = level_bytes(plan.base_size);
        let depth = plan
            .levels
            .iter()
            .filter_map(|l| {
                if let Source::Pyramid(p) = l.source {
                    Some(p)
                } else {
                    None
                }
            })
            .max()
            .unwrap_or(0);
        let pyramid: u64 = (1..=depth).map(|p| level_bytes(plan.base_size >> p)).sum();
        // Energy moments, of the base and of every pyramid level, and what the gather reads of
        // them, where a level uses them.
        let moments = if plan.levels.iter().any(|l| l.moments) {
            base + 2 * pyramid
        } else {
            0
        };
        let mut sources: Vec<u32> = plan.levels.iter().map(|l| l.source_size).collect();
        sources.sort_unstable();
        sources.dedup();
        // A weighted copy and a normalizer table per source size.
        let weighted_and_tables: u64 = sources.iter().map(|&n| 2 * level_bytes(n)).sum();
        let chain: u64 = plan
            .levels
            .iter()
            .filter(|l| {
                plan.levels
                    .iter()
                    .any(|m| m.source == Source::Level(l.level))
            })
            .map(|l| level_bytes(l.face_size))
            .sum();
        let largest_output = plan
            .levels
            .iter()
            .map(|l| level_bytes(l.face_size))
            .max()
            .unwrap_or(0);
        // Output, partial sums and readback copy of the largest level, and its tap counts
        // (8 bytes a texel, and their readback copy).
        MemoryPlan {
            peak_bytes: base + pyramid + moments + weighted_and_tables + chain + 4 * largest_output,
            largest_buffer_bytes: base.max(largest_output),
        }
    }

    /// Fails with an actionable message when a buffer would exceed `max_buffer_bytes`.
    pub fn check(&self, max_buffer_bytes: u64, adapter: &str) -> Result<()> {
        if self.largest_buffer_bytes > max_buffer_bytes {
            let mib = |b: u64| b as f64 / 1048576.0;
            // Face size whose level fits: 16 · 6 · N² ≤ max.
            let fits = ((max_buffer_bytes / 96) as f64).sqrt().floor() as u64;
            return Err(Error::Gpu(format!(
                "this bake needs {:.0} MiB buffers ({:.0} MiB in all) but {adapter} allows {:.0} MiB per buffer: use --size {} or less, or --backend cpu",
                mib(self.largest_buffer_bytes),
                mib(self.peak_bytes),
                mib(max_buffer_bytes),
                fits
            )));
        }
        Ok(())
    }
}

/// Blocks until submission `index` is done.
pub(crate) fn wait(device: &wgpu::Device, index: wgpu::SubmissionIndex) -> Result<()> {
    wait_for(device, index, Duration::from_secs(120))
}

fn wait_for(device: &wgpu::Device, index: wgpu::SubmissionIndex, timeout: Duration) -> Result<()> {
    device
        .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: Some(timeout) })
        .map(|_| ())
        .map_err(|e| match e {
            wgpu::PollError::Timeout => Error::Gpu(format!(
                "a submission did not finish within {} s; lower the work per submission or use a smaller --size",
                timeout.as_secs()
            )),
            other => Error::Gpu(format!("waiting for the GPU failed: {other}")),
        })
}
