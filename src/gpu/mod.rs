//! The wgpu executor: device setup, pipelines built once, per-level encoding, readback.
//!
//! Algorithm code receives a device and never creates one: [`Gpu::new`] picks an adapter,
//! [`Gpu::from_device`] adopts an engine's, and both share the same inner code.

mod bake;
pub mod device;
pub mod fixup;
pub mod gather;
mod gather_items;
pub mod memory;
pub mod pipeline_cache;
mod prepare;
mod probe;
mod probe_cut;
pub mod readback;
pub mod reduce;
pub mod schedule;
mod series;
pub mod sh;
pub mod shaders;
mod source_texture;
mod specialize;
mod spread;
pub mod table_pass;
mod timer;
pub mod weight;
pub mod window;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::exec::{Executor, Probe};
use crate::geometry::cube::FACES;
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::plan::Plan;
use crate::report::{LevelReport, Progress};
use crate::{Error, Result};

pub use memory::MemoryPlan;
pub use schedule::Schedule;

use device::table_buffer;
use gather::GatherPipelines;
use reduce::ReducePipelines;
use table_pass::TablePassLayout;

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
    pub schedule: Option<schedule::Schedule>,
    /// Gather the other three quarters of a block level's faces from the walks of their top-left
    /// quarters (`FLAG_MIRROR`, `FLAG_MIRROR_Y` in shaders/gather.wgsl) where that applies; off
    /// for tests that compare both ways.
    pub mirror: bool,
    /// Read a gathered level (up to `memory::QUEUED_READ_BYTES`) behind its gather, recorded
    /// with its last dispatches, so that the walk hands over the next level's gather before
    /// it reads this one (`exec::walk`); off, every level is waited for and then read, as
    /// tests that compare both ways need.
    pub read_behind: bool,
    /// What makes a plan's small levels whole on the host, on a CPU adapter (lavapipe), where
    /// that leaves a gather pipeline unbuilt (`prepare::host_levels`): the reference's
    /// (`reference::host_level`, cosine power in f32, which this layer does not import). The
    /// CLI hands it over for a single input's bake, which builds each pipeline for itself
    /// alone; a batch builds the pipeline once for all its maps, where the host would make the
    /// levels again for each. `None` (the default): the device gathers every level, as tests
    /// of its kernels need.
    pub host_levels: Option<crate::exec::walk::MakeHostLevel>,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            max_ms_per_submit: 250.0,
            max_visits_per_submit: 1.5e8,
            all_texels: false,
            timeout: device::WAIT_TIMEOUT,
            min_quad_efficiency: 0.75,
            schedule: None,
            mirror: true,
            read_behind: true,
            host_levels: None,
        }
    }
}

/// The device's measured throughput in texel visits per millisecond, which sizes submissions
/// ([`GpuOptions::max_ms_per_submit`]). Submissions are timed in windows of at least
/// [`Throughput::WINDOW_MS`]: a short one alone times mostly its fixed latency, so short ones
/// are added up until they fill a window. A window slower than the estimate replaces it at
/// once, a faster one moves it gradually. (Short submissions used to be skipped: one slow
/// submission, a first use, left the estimate so low that every submission after it was short,
/// and it never rose again; a probe of 512 texels at 256² then took 171 submissions of 0.45 ms.)
#[derive(Clone, Copy, Debug, PartialEq)]
struct Throughput {
    /// The estimate.
    visits_per_ms: f64,
    /// Visits and milliseconds of the submissions not yet folded in.
    pending_visits: f64,
    pending_ms: f64,
}

impl Throughput {
    /// Shortest span of submissions timed as one.
    const WINDOW_MS: f64 = 5.0;

    fn new(visits_per_ms: f64) -> Self {
        Throughput {
            visits_per_ms,
            pending_visits: 0.0,
            pending_ms: 0.0,
        }
    }

    /// Adds a submission of `visits` that took `ms`; folds the window in once it is full.
    fn fold(&mut self, visits: f64, ms: f64) {
        self.pending_visits += visits;
        self.pending_ms += ms;
        if self.pending_ms < Self::WINDOW_MS {
            return;
        }
        let rate = self.pending_visits / self.pending_ms;
        self.visits_per_ms = if rate < self.visits_per_ms {
            rate
        } else {
            0.7 * self.visits_per_ms + 0.3 * rate
        };
        (self.pending_visits, self.pending_ms) = (0.0, 0.0);
    }
}

/// A device with the pipelines built for it, reusable across levels and files.
pub struct Gpu {
    /// The device every buffer and pipeline is made on (the caller's, or one `Gpu::new` chose).
    pub device: wgpu::Device,
    /// The device's queue, which every pass is submitted to.
    pub queue: wgpu::Queue,
    /// The adapter's name, backend and type, for the report and the schedule's guesses.
    pub adapter_info: wgpu::AdapterInfo,
    gather: GatherPipelines,
    /// The layout weight.wgsl and reduce.wgsl share, and their pipelines.
    table_passes: TablePassLayout,
    /// The pipelines of weight.wgsl, reduce.wgsl and fixup.wgsl, each built on first use or by
    /// [`Gpu::prepare`] where a plan needs it.
    /// weight.wgsl's pipelines: reading buffers, and textures.
    weight: [std::sync::OnceLock<wgpu::ComputePipeline>; 2],
    reduce: ReducePipelines,
    fixup: std::sync::OnceLock<fixup::FixupPipelines>,
    /// The pipeline cache kept on disk, where [`Gpu::new`] opened one.
    disk_cache: Option<pipeline_cache::DiskCache>,
    /// The SH projection, built on first use (only `--irradiance` needs it).
    sh: std::sync::OnceLock<sh::ShPipelines>,
    /// Normalizer / solid-angle tables by face size, built once per size (the gather, the
    /// pyramid and the SH projection all read them).
    tables: Mutex<HashMap<u32, Arc<wgpu::Buffer>>>,
    /// One face of each table as a texture, by face size (`table_texture`).
    table_textures: Mutex<HashMap<u32, Arc<wgpu::TextureView>>>,
    lost: Arc<Mutex<Option<String>>>,
    /// Loop iterations one invocation may run per dispatch (see `gather::loop_budget`).
    loop_budget: u32,
    /// Measured throughput (a guess by adapter type until the first submissions are timed).
    throughput: Mutex<Throughput>,
    /// A submission was left without a wait since the last timed one ([`Gpu::measured`]).
    unwaited: std::sync::atomic::AtomicBool,
    /// Most bytes one binding holds: the adapter's limit, or less where
    /// [`limit_bindings`](Gpu::limit_bindings) asked for it.
    binding_bytes: std::sync::atomic::AtomicU64,
    /// The most device memory the allocator has reserved at any sample so far, bytes (0: none
    /// reported).
    device_peak: std::sync::atomic::AtomicU64,
    /// The most device memory the allocator's blocks reserved at any sample (≥ `device_peak`).
    device_reserved_peak: std::sync::atomic::AtomicU64,
    /// Gathers read their sources from the storage buffers, not from texture copies
    /// ([`read_sources_from_buffers`](Gpu::read_sources_from_buffers)).
    buffer_sources: std::sync::atomic::AtomicBool,
    /// Where bakes make their sources where [`make_sources_on_host`](Gpu::make_sources_on_host)
    /// chose: 0 by the adapter's type, 1 on the host, 2 on the device.
    host_sources: std::sync::atomic::AtomicU8,
    /// What pipelines bind where they read no texture or no buffer (src/gpu/source_texture.rs).
    stand_ins: std::sync::OnceLock<(wgpu::TextureView, wgpu::Buffer)>,
}

/// A [`Gpu`] with the options it bakes with: the GPU side of [`Executor`].
pub struct GpuExecutor {
    /// The device and its pipelines.
    pub gpu: Gpu,
    /// How bakes are scheduled and bounded on it.
    pub options: GpuOptions,
}

impl Executor for GpuExecutor {
    fn name(&self) -> String {
        self.gpu.adapter_name()
    }

    fn prepare(&self, plan: &Plan) -> Result<()> {
        self.gpu.prepare(plan, &self.options)
    }

    fn prepare_also(&self, also: &crate::exec::Also) -> Result<()> {
        self.gpu.prepare_also(also, &self.options)
    }

    fn check_plan(&self, plan: &Plan) -> Result<()> {
        self.gpu.check_memory(plan)
    }

    fn save_caches(&self) {
        self.gpu.save_caches();
    }

    fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        self.gpu
            .bake_with_progress(base, plan, &self.options, progress)
    }

    fn bake_sharing(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        host: &mut HostPyramid,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        self.gpu
            .bake_sharing(base, plan, &self.options, host, progress)
    }

    fn probe(&self, base: &CubeLevel, probes: &[Probe]) -> Result<Vec<Vec<[f32; 3]>>> {
        self.gpu.probe(base, probes, &self.options)
    }

    fn probe_sharing(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        host: &mut HostPyramid,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        self.gpu.probe_sharing(base, probes, &self.options, host)
    }

    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        self.gpu.project_sh(level, order)
    }

    fn device_memory_peak(&self) -> Option<u64> {
        self.gpu.device_memory_peak()
    }

    fn device_memory_reserved_peak(&self) -> Option<u64> {
        self.gpu.device_memory_reserved_peak()
    }

    fn device_memory_is_host(&self) -> bool {
        self.gpu.adapter_info.device_type == wgpu::DeviceType::Cpu
    }
}

impl Gpu {
    /// Picks an adapter: `WGPU_ADAPTER_NAME` (substring, case-insensitive) and `WGPU_BACKEND`
    /// are honoured; otherwise a discrete GPU, then integrated, then virtual, then a CPU
    /// adapter such as lavapipe.
    ///
    /// Its pipelines go through wgpu's pipeline cache where the adapter has one, kept on disk
    /// between runs ([`pipeline_cache`]: `CUBEFILTER_PIPELINE_CACHE=off` turns it off).
    pub fn new() -> Result<Gpu> {
        let (device, queue, info) = pollster::block_on(device::open_device())?;
        let disk_cache = pipeline_cache::directory()
            .and_then(|dir| pipeline_cache::DiskCache::open(&device, &info, &dir));
        if let Some(c) = &disk_cache {
            pipeline_cache::register(&device, c.cache.clone());
        }
        match Self::from_device(device.clone(), queue, info) {
            Ok(mut gpu) => {
                gpu.disk_cache = disk_cache;
                Ok(gpu)
            }
            Err(e) => {
                pipeline_cache::unregister(&device);
                Err(e)
            }
        }
    }

    /// Adopts an existing device (an engine's). Only the layouts and the gather's shader module
    /// are built here; each pipeline is built when a bake first needs it, or by
    /// [`prepare`](Self::prepare) for a plan.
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
        let table_passes = TablePassLayout::new(&device);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("building the pipelines failed: {e}")));
        }
        let loop_budget = schedule::loop_budget(&adapter_info);
        // Conservative starting points: lavapipe on two cores does ~3e5 visits/ms.
        let throughput = Mutex::new(Throughput::new(
            if adapter_info.device_type == wgpu::DeviceType::Cpu {
                1e5
            } else {
                1e7
            },
        ));
        Ok(Gpu {
            device,
            queue,
            adapter_info,
            gather,
            table_passes,
            weight: Default::default(),
            reduce: Default::default(),
            fixup: Default::default(),
            disk_cache: None,
            sh: std::sync::OnceLock::new(),
            tables: Mutex::new(HashMap::new()),
            table_textures: Mutex::new(HashMap::new()),
            lost,
            loop_budget,
            throughput,
            unwaited: Default::default(),
            binding_bytes: std::sync::atomic::AtomicU64::new(u64::MAX),
            device_peak: Default::default(),
            device_reserved_peak: Default::default(),
            buffer_sources: Default::default(),
            host_sources: Default::default(),
            stand_ins: Default::default(),
        })
    }

    /// Whether levels report their device time (`LevelReport::device_milliseconds`): where the
    /// device has timestamp queries (a device from [`Gpu::new`] asks for them where the adapter
    /// has them; an adopted device has them where its owner asked), and is not a CPU adapter.
    ///
    /// Lavapipe 22.3's timestamps do not bracket the work between them. With the warm-up
    /// binding zeroed uniforms they spanned 74–98 % of a gather's wall time, but its moments
    /// gathers' spanned 0.1–0.3 ms of 200 ms; once the warm-up binds each pipeline's real
    /// uniforms (`prepare`'s `Warm`), every gather's spanned 0.0–0.2 ms of 46–82 ms (256², the
    /// pyramid levels). On a CPU adapter the device's time is the host's own, which the wall
    /// times show.
    pub fn timestamps(&self) -> bool {
        self.adapter_info.device_type != wgpu::DeviceType::Cpu
            && self
                .device
                .features()
                .contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Visits one submission may carry: half of what the measured throughput does in the time
    /// budget (the estimates of a submission's visits are themselves approximate).
    fn visit_budget(&self, options: &GpuOptions) -> f64 {
        let rate = self
            .throughput
            .lock()
            .expect("throughput poisoned")
            .visits_per_ms;
        (0.5 * rate * options.max_ms_per_submit).clamp(1e4, options.max_visits_per_submit)
    }

    /// Folds a timed submission into the throughput estimate (`Throughput::fold`), unless a
    /// submission before it was left without a wait ([`left_unwaited`](Self::left_unwaited)):
    /// its wait then covered that one's work too.
    fn measured(&self, visits: f64, elapsed: Duration) {
        if self
            .unwaited
            .swap(false, std::sync::atomic::Ordering::Relaxed)
        {
            return;
        }
        let ms = elapsed.as_secs_f64() * 1e3;
        let mut t = self.throughput.lock().expect("throughput poisoned");
        t.fold(visits, ms);
    }

    /// Says that a submission was left without a wait (a gather whose read is queued behind
    /// it): the next timed one is not folded into the throughput estimate.
    fn left_unwaited(&self) {
        self.unwaited
            .store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// What one binding may hold here: the adapter's limits, within any smaller limit set by
    /// [`limit_bindings`](Self::limit_bindings).
    pub fn binding_limits(&self) -> window::BindingLimits {
        let mut l = window::BindingLimits::of(&self.device);
        let asked = self
            .binding_bytes
            .load(std::sync::atomic::Ordering::Relaxed);
        l.max_bytes = l.max_bytes.min(asked);
        l
    }

    /// Binds at most `max_bytes` of a buffer at once, as an adapter with that limit would:
    /// levels larger than that are reached through windows (src/gpu/window.rs). For tests and
    /// for checking a bake against a smaller adapter's limit; at least 4 KiB, and it should
    /// hold a few rows of the largest level (a window holds at least two rows of a face: a
    /// limit below that makes a binding over it, which the device refuses as an error).
    pub fn limit_bindings(&self, max_bytes: u64) {
        self.binding_bytes
            .store(max_bytes.max(4096), std::sync::atomic::Ordering::Relaxed);
    }

    /// Samples the device memory the allocator holds now into the peaks (where the backend
    /// reports it: Vulkan and DX12 do): what the buffers and textures take, and what its
    /// memory blocks reserve (64 MiB at the least on lavapipe, whatever a small bake needs).
    /// Called where a pass has made its buffers.
    pub(crate) fn note_device_memory(&self) {
        use std::sync::atomic::Ordering::Relaxed;
        if let Some(r) = self.device.generate_allocator_report() {
            self.device_peak.fetch_max(r.total_allocated_bytes, Relaxed);
            self.device_reserved_peak
                .fetch_max(r.total_reserved_bytes, Relaxed);
        }
    }

    /// The most device memory the buffers and textures held at any sample since the device
    /// was opened, bytes (what the memory plan bounds); `None` where the backend reports none.
    pub fn device_memory_peak(&self) -> Option<u64> {
        match self.device_peak.load(std::sync::atomic::Ordering::Relaxed) {
            0 => None,
            b => Some(b),
        }
    }

    /// The most device memory the allocator's blocks reserved at any sample, bytes.
    pub fn device_memory_reserved_peak(&self) -> Option<u64> {
        match self
            .device_reserved_peak
            .load(std::sync::atomic::Ordering::Relaxed)
        {
            0 => None,
            b => Some(b),
        }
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

    /// The solid-angle table of an N×N cube on the device (`device::table_buffer`), cached per size.
    fn table(&self, face_size: u32) -> Arc<wgpu::Buffer> {
        let mut tables = self.tables.lock().expect("table cache poisoned");
        tables
            .entry(face_size)
            .or_insert_with(|| Arc::new(table_buffer(&self.device, face_size)))
            .clone()
    }

    /// Radiance SH coefficients L_lm of `level` up to `order` (RGB, index l² + l + m, the
    /// convention of `crate::geometry::sh`): f32 partial sums on the device, added in f64.
    pub fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        crate::exec::check_sh_order(order)?;
        crate::exec::check_level(level)?;
        let pipelines = self.sh_pipelines()?;
        let table = self.table(level.face_size);
        pipelines.project(
            &self.device,
            &self.queue,
            level,
            &table,
            &self.binding_limits(),
            order,
        )
    }

    /// sh.wgsl's pipeline, built on first use.
    fn sh_pipelines(&self) -> Result<&sh::ShPipelines> {
        match self.sh.get() {
            Some(p) => Ok(p),
            None => {
                let built = sh::ShPipelines::new(&self.device)?;
                Ok(self.sh.get_or_init(|| built))
            }
        }
    }

    /// Builds sh.wgsl's pipeline and dispatches one workgroup of it with the uniforms of a
    /// projection of a `size`² cube to `order` over stand-in buffers (as `prepare` warms the
    /// other pipelines). A failure to build is left for the projection itself to report.
    pub(super) fn warm_sh(&self, size: u32, order: u32) {
        if let Ok(p) = self.sh_pipelines() {
            let window = self.binding_limits().windows(size, 1)[0];
            p.warm(&self.device, &self.queue, &self.table(size), &window, order);
        }
    }

    /// Bytes of a level of face size `face_size` (RGBA32F), where the adapter allows a buffer
    /// that large: passes bind windows of it (src/gpu/window.rs), so the buffer itself is
    /// bounded by the adapter's buffer limit only.
    fn level_bytes(&self, face_size: u32) -> Result<u64> {
        let size = (FACES as u64) * (face_size as u64).pow(2) * 16;
        let max = self.device.limits().max_buffer_size;
        if size > max {
            return Err(Error::Gpu(format!(
                "a {face_size}² RGBA32F level needs a {:.0} MiB buffer but {} allows {:.0} MiB: use a smaller --size or --backend cpu",
                size as f64 / 1048576.0,
                self.adapter_info.name,
                max as f64 / 1048576.0
            )));
        }
        Ok(size)
    }

    fn level_buffer(
        &self,
        label: &str,
        face_size: u32,
        contents: Option<&[[f32; 4]]>,
    ) -> Result<wgpu::Buffer> {
        let size = self.level_bytes(face_size)?;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: LEVEL_USAGE,
            mapped_at_creation: false,
        });
        // Written through the queue, not mapped at creation: wgpu fills a buffer mapped at
        // creation with zeros first (a 96 MiB memset for a 1024² base, which is then
        // overwritten whole).
        if let Some(texels) = contents {
            self.queue
                .write_buffer(&buffer, 0, bytemuck::cast_slice(texels));
        }
        Ok(buffer)
    }
}

/// What a level's buffer is used for: bound by the passes, copied from and into.
const LEVEL_USAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::COPY_SRC)
    .union(wgpu::BufferUsages::COPY_DST);

impl Gpu {
    /// Writes the pipeline cache to its file where it changed since it was read or last
    /// written: what the bakes built since (a pipeline first used late, e.g. SH).
    pub fn save_caches(&self) {
        if let Some(c) = &self.disk_cache {
            c.save();
        }
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        self.save_caches();
        pipeline_cache::unregister(&self.device);
    }
}

#[cfg(test)]
mod tests {
    use super::Throughput;

    /// After one slow first submission the estimate recovers from short submissions, which
    /// add up to timed windows, and a slower window replaces it at once.
    #[test]
    fn the_throughput_estimate_recovers_from_a_slow_submission() {
        let mut t = Throughput::new(1e5);
        // A first use: 1000 visits in 6 ms.
        t.fold(1e3, 6.0);
        assert!(t.visits_per_ms < 200.0);
        // The device does 1e5 visits a ms after 0.45 ms of latency a submission; each
        // submission holds what 125 ms of the estimate would (half of 250 ms).
        for _ in 0..40 {
            let visits = (125.0 * t.visits_per_ms).clamp(1e4, 1.5e8);
            t.fold(visits, 0.45 + visits / 1e5);
        }
        assert!(t.visits_per_ms > 0.9e5, "{}", t.visits_per_ms);
        // A full window slower than the estimate replaces it (a fresh estimate, so that no
        // short submissions are pending in the window).
        let mut t = Throughput::new(1e5);
        t.fold(1e5, 10.0);
        assert_eq!(t.visits_per_ms, 1e4);
    }
}
