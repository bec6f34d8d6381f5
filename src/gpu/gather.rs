//! The gather pass (shaders/gather.wgsl; CPU mirror src/reference/gather.rs): its uniform
//! struct, pipelines (one per kernel, built once), and encoding in bounded submissions.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use crate::geometry::cube::FACES;
use crate::geometry::region;
use crate::plan::{ggx_k, Kernel, LevelPlan};
use crate::report::TapCounts;
use crate::Result;

use super::device::{params_entry, storage_entry, storage_texture_entry, wait_for, PassLayout};
use super::gather_items::GatherWork;
use super::schedule::{self, Schedule};
use super::series::SharedSeries;
pub use super::series::{shader_kernel, SERIES_REACH, SMALL_GATHER_TAPS};
use super::source_texture::SourceViews;
use super::timer::PassTimer;
use super::window::RowWindow;
use super::{readback, shaders, specialize, Gpu, GpuOptions};

/// Uniforms of one gather tile. Keep in sync with `GatherParams` in shaders/gather.wgsl
/// (checked against naga's layouter in tests/shaders.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GatherParams {
    /// Face size of the (weighted) source level.
    pub src_size: u32,
    /// Face size of the output level.
    pub dst_size: u32,
    /// First output row of this tile.
    pub row_offset: u32,
    /// Output rows this tile covers.
    pub row_count: u32,
    /// [`FLAG_ALL_TEXELS`], [`FLAG_FIRST_CHUNK`], [`FLAG_LAST_CHUNK`], [`FLAG_WINDOWED`],
    /// [`FLAG_PRECISE_RIM`].
    pub flags: u32,
    /// Face of the tile's first output texels (the dispatch's z counts from it).
    pub face_first: u32,
    /// 1 where the inflated cone reaches 90°: walk whole faces.
    pub region_whole: u32,
    /// This chunk covers taps [chunk_index·chunk_taps, (chunk_index + 1)·chunk_taps) of a walk.
    pub chunk_index: u32,
    /// Taps per chunk (inside the adapter's loop budget).
    pub chunk_taps: u32,
    /// Output direction remapping: 0 none, 1 stretch, 2 warp (`output_direction` in cube.wgsl).
    pub direction_mode: u32,
    /// Output texel index where the dst, accum and counts windows start.
    pub dst_base: u32,
    /// Source texel index where the src and moments windows start.
    pub src_base: u32,
    /// The inside test's bound |d − c|² ≤ 4 sin²(θmax/2), computed in f64, rounded down.
    pub chord2_max: f32,
    /// 1/θmax in 1/rad, for the cone kernel.
    pub inv_half_angle: f32,
    /// Cosine power: the exponent n. GGX: k = (1 − α²)/(4α²) (see `plan::ggx_weight`).
    pub cosine_power: f32,
    /// 1/(2σ²) of the angular Gaussian, in 1/rad².
    pub gauss_k: f32,
    /// sin of the slightly inflated half-angle the regions are built from.
    pub region_sin: f32,
    /// sin² of the region half-angle.
    pub region_sin2: f32,
    /// cos of the region half-angle.
    pub region_cos: f32,
    /// ∫ cosⁿθ dΩ over the cone, computed in f64: what a moments level divides its sums by.
    pub lobe_integral: f32,
    /// Cosine power: [`power_series`] of n, ln(1 − x)'s series with n and log2(e) folded in.
    pub series: [[f32; 4]; 3],
    /// First global row (face · N + row) of the source window.
    pub src_row_first: u32,
    /// One past its last (6·N where the source is bound whole).
    pub src_row_end: u32,
    /// First output column of this tile (0 but where a patched level gathers some tiles).
    pub col_offset: u32,
    /// Output columns this tile covers (the face size but where a patched level gathers some
    /// tiles; probes ignore it).
    pub col_count: u32,
    /// GGX: a split lobe's share, the weight times 1 − clamp(a·c² + b, 0, 1) for (a, b)
    /// (`plan::Ramp`; zero where the lobe is whole).
    pub ramp: [f32; 2],
    /// Probes: every listed texel's walk is cut into this many runs of source rows, whose sums
    /// are kept apart (1 elsewhere).
    pub probe_runs: u32,
    /// Probes: rows per run of the source window, one run per workgroup row of a dispatch (0:
    /// the window whole, as the gathers walk it).
    pub probe_run_rows: u32,
    /// Probes: the index among `probe_runs` of the dispatch's first run.
    pub probe_run_base: u32,
    /// Pads the uniforms to the WGSL struct's size.
    pub _pad_probe: [u32; 3],
}

/// `flags` bit: walk every source texel (the brute-force check), not the cone's regions.
pub const FLAG_ALL_TEXELS: u32 = 2;
/// `flags` bit: the first chunk of a walk, which starts the texel's sums rather than adding.
pub const FLAG_FIRST_CHUNK: u32 = 4;
/// `flags` bit: the last chunk of a walk, which normalises the sums and writes the texel.
pub const FLAG_LAST_CHUNK: u32 = 8;
/// `flags` bit: the source is bound in windows, so one item may not hold every tap of a walk.
pub const FLAG_WINDOWED: u32 = 16;
/// `flags` bit: a cone at most [`PRECISE_RIM_TEXELS`] source texels in radius, whose one-texel
/// walks take the inside test's chord from face points (`precise_chord2` in gather.wgsl): at
/// such radii texel centres next to a face's edges lie off the rim by about 1/N relative, which
/// f32 unit directions no longer resolve at 4096².
pub const FLAG_PRECISE_RIM: u32 = 32;
/// `flags` bit: a block walk of the left half of every face also gathers its blocks' mirror
/// images under x → −x (the right halves: ±X swap, the other faces map to themselves), from the
/// same weights: the cube and every kernel are symmetric under the reflection, so one weight
/// serves a texel and its image, at the cost of a second load (`GatherWork::new` says where).
pub const FLAG_MIRROR: u32 = 64;
/// `flags` bit: the same under y → −y (the bottom halves: ±Y swap); with [`FLAG_MIRROR`] also
/// under both, so the top-left quarter of every face walks for the whole level.
pub const FLAG_MIRROR_Y: u32 = 256;
/// `flags` bit, with [`FLAG_MIRROR`] or [`FLAG_MIRROR_Y`] or both: write only the image under all
/// the reflections asked for (a patch's piece in another quarter of a face than the top left,
/// walked from its image there).
pub const FLAG_MIRROR_ONLY: u32 = 128;
/// The `flags` bits by their WGSL names (tests/shaders.rs checks them against gather.wgsl).
pub const FLAG_IDS: [(&str, u32); 8] = [
    ("FLAG_ALL_TEXELS", FLAG_ALL_TEXELS),
    ("FLAG_FIRST_CHUNK", FLAG_FIRST_CHUNK),
    ("FLAG_LAST_CHUNK", FLAG_LAST_CHUNK),
    ("FLAG_WINDOWED", FLAG_WINDOWED),
    ("FLAG_PRECISE_RIM", FLAG_PRECISE_RIM),
    ("FLAG_MIRROR", FLAG_MIRROR),
    ("FLAG_MIRROR_ONLY", FLAG_MIRROR_ONLY),
    ("FLAG_MIRROR_Y", FLAG_MIRROR_Y),
];

/// Radius (in source texels at a face centre) up to which a cone takes [`FLAG_PRECISE_RIM`].
pub const PRECISE_RIM_TEXELS: f64 = 4.0;

/// The largest f32 not above `x`: the f32 inside bound then never admits a texel the f64
/// bound excludes (at exactly 90°, 4 sin²(45°) rounds up to 2.0 in f32 otherwise).
fn f32_at_most(x: f64) -> f32 {
    let b = x as f32;
    if b as f64 > x && b > 0.0 {
        f32::from_bits(b.to_bits() - 1)
    } else {
        b
    }
}

impl GatherParams {
    /// The level's constants; the per-tile fields (rows, chunk) are set by the caller.
    pub fn for_level(lp: &LevelPlan, all_texels: bool) -> Self {
        let cone = region::region_cone(lp.half_angle_rad, lp.source_size);
        let mut flags = 0;
        if all_texels {
            flags |= FLAG_ALL_TEXELS;
        }
        // The chord over a face-centre texel's angle, 2/N.
        let radius_texels = lp.chord2_max().sqrt() * lp.source_size as f64 / 2.0;
        if radius_texels <= PRECISE_RIM_TEXELS {
            flags |= FLAG_PRECISE_RIM;
        }
        GatherParams {
            src_size: lp.source_size,
            dst_size: lp.face_size,
            flags,
            region_whole: cone.whole_faces as u32,
            direction_mode: lp.fixup.mode.direction_mode(),
            chord2_max: f32_at_most(lp.chord2_max()),
            inv_half_angle: (1.0 / lp.half_angle_rad) as f32,
            // GGX: the lobe's k = (1 − α²)/(4α²), computed in f64 (see `plan::ggx_weight`).
            cosine_power: if lp.kernel == Kernel::Ggx {
                ggx_k(lp.cosine_power) as f32
            } else {
                lp.cosine_power as f32
            },
            gauss_k: lp.gaussian_k() as f32,
            region_sin: cone.sin2.sqrt() as f32,
            region_sin2: cone.sin2 as f32,
            region_cos: cone.cos as f32,
            lobe_integral: lp.lobe_integral as f32,
            series: if lp.kernel == Kernel::CosinePower {
                let mut series = power_series(lp.cosine_power);
                series[2][3] = if super::series::reaches_past_series(lp) {
                    1.0
                } else {
                    0.0
                };
                series
            } else {
                Default::default()
            },
            src_row_end: FACES as u32 * lp.source_size,
            col_count: lp.face_size,
            ramp: lp
                .ramp
                .map_or([0.0; 2], |r| r.chord2_coefficients().map(|c| c as f32)),
            probe_runs: 1,
            ..Default::default()
        }
    }
}

/// `series` of the gather's uniforms for exponent n: s_k = −n·log2(e)/(2^(k+1)·(k+1)) for
/// k < 10, so that n·log2(1 − c²/2) = c²·(s₀ + c²·(s₁ + …)), then n itself.
pub fn power_series(n: f64) -> [[f32; 4]; 3] {
    let scale = n * std::f64::consts::LOG2_E;
    let mut s = [0.0f32; 12];
    for (k, v) in s.iter_mut().enumerate().take(10) {
        *v = (-scale / (2f64.powi(k as i32 + 1) * (k + 1) as f64)) as f32;
    }
    s[10] = n as f32;
    [
        [s[0], s[1], s[2], s[3]],
        [s[4], s[5], s[6], s[7]],
        [s[8], s[9], s[10], s[11]],
    ]
}

/// Dynamic-offset stride of the per-tile uniforms (WebGPU's minimum uniform offset alignment).
pub const PARAMS_STRIDE: u64 = 256;

/// The gather's layout and one pipeline per kernel (the kernel is an override constant, so
/// each pipeline's inner loop has no kernel branch).
pub struct GatherPipelines {
    pub(super) layout: PassLayout,
    /// gather.wgsl in naga's IR, from which each pipeline's shader is specialised
    /// (`specialize`), and as one module with overrides where that fails.
    shader: specialize::Shader,
    /// By (shader kernel id, schedule), each compiled on first use and kept: a driver such as
    /// lavapipe compiles every pipeline to machine code, and a bake needs only a few.
    pipelines: std::sync::Mutex<
        std::collections::HashMap<(u32, Schedule, bool, bool), wgpu::ComputePipeline>,
    >,
    /// The probe entry points by shader kernel id, walk, moments and texture source (the
    /// accuracy check, src/gpu/probe.rs).
    probes: std::sync::Mutex<
        std::collections::HashMap<(u32, ProbeWalk, bool, bool), wgpu::ComputePipeline>,
    >,
    /// The variants whose small [`KERNEL_POWER_10`] levels run on the [`KERNEL_POWER`]
    /// pipeline (`series::SharedSeries`).
    pub(super) shared_series: SharedSeries,
}

/// The ids of gather.wgsl's `KERNEL` override, by the names of its `KERNEL_*` constants
/// (tests/shaders.rs checks them against the WGSL).
pub const KERNEL_IDS: [(&str, u32); 9] = [
    ("KERNEL_DISC", KERNEL_DISC),
    ("KERNEL_CONE", KERNEL_CONE),
    ("KERNEL_COSINE", KERNEL_COSINE),
    ("KERNEL_GAUSSIAN", KERNEL_GAUSSIAN),
    ("KERNEL_POWER_4", KERNEL_POWER_4),
    ("KERNEL_POWER_6", KERNEL_POWER_6),
    ("KERNEL_POWER_10", KERNEL_POWER_10),
    ("KERNEL_POWER", KERNEL_POWER),
    ("KERNEL_GGX", KERNEL_GGX),
];
/// Shader kernel id of [`Kernel::Disc`].
pub const KERNEL_DISC: u32 = 0;
/// Shader kernel id of [`Kernel::Cone`].
pub const KERNEL_CONE: u32 = 1;
/// Shader kernel id of [`Kernel::Cosine`].
pub const KERNEL_COSINE: u32 = 2;
/// Shader kernel id of [`Kernel::Gaussian`].
pub const KERNEL_GAUSSIAN: u32 = 3;
/// Cosine power whose cone keeps x = 1 − cos θ below 0.02 (4 terms of ln(1 − x)'s series).
pub const KERNEL_POWER_4: u32 = 4;
/// … below 1/16 (6 terms).
pub const KERNEL_POWER_6: u32 = 5;
/// … below 1/4 (10 terms).
pub const KERNEL_POWER_10: u32 = 6;
/// … beyond (the full logarithm).
pub const KERNEL_POWER: u32 = 7;
/// Shader kernel id of [`Kernel::Ggx`].
pub const KERNEL_GGX: u32 = 8;

/// Invocations per workgroup of each gather.wgsl entry point, and output texels per workgroup
/// along x and y: `gather` one texel per invocation, `gather_quad` a 2×2 block each,
/// `gather_wide` one texel per workgroup, `gather_wide_quad` one block per workgroup.
pub const ENTRY_POINTS: [(&str, Schedule, [u32; 3], u32); 4] = [
    ("gather", Schedule::PerTexel, [8, 8, 1], 8),
    ("gather_quad", Schedule::Quad, [8, 8, 1], 16),
    (
        "gather_wide",
        Schedule::Wide,
        [schedule::WIDE_LANES, 1, 1],
        1,
    ),
    (
        "gather_wide_quad",
        Schedule::WideQuad,
        [schedule::WIDE_LANES, 1, 1],
        2,
    ),
];

/// The accuracy check's walks over listed texels, by [`ProbeWalk`]: `gather_probe`, one texel
/// per workgroup of WIDE_LANES invocations as `gather_wide`; `gather_probe_texel`, one per
/// invocation as `gather`.
pub const PROBE_ENTRY_POINTS: [(&str, [u32; 3]); 2] = [
    ("gather_probe", [schedule::WIDE_LANES, 1, 1]),
    ("gather_probe_texel", [64, 1, 1]),
];

/// How a probe walks its listed texels' cones (the index of its entry point in
/// [`PROBE_ENTRY_POINTS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ProbeWalk {
    /// A workgroup's lanes share one texel's walk: wide cones, whose long rows differ by texel.
    Wide = 0,
    /// One texel per invocation: narrow cones, whose short walks differ by texel.
    Texel = 1,
}

/// The entry point of a schedule and its output texels per workgroup along x and y.
pub(super) fn entry_point(schedule: Schedule) -> (&'static str, u32) {
    let e = ENTRY_POINTS
        .iter()
        .find(|e| e.1 == schedule)
        .expect("every schedule has an entry point");
    (e.0, e.3)
}

impl GatherPipelines {
    /// The layout and shader module on `device`; pipelines are compiled as levels need them.
    pub fn new(device: &wgpu::Device) -> Self {
        let layout = PassLayout::new(
            device,
            "gather",
            &[
                params_entry(std::mem::size_of::<GatherParams>()),
                storage_entry(1, true),
                storage_entry(2, false),
                storage_entry(3, false),
                storage_entry(4, false),
                storage_entry(5, true),
                storage_entry(6, true),
                storage_texture_entry(7),
                storage_texture_entry(8),
            ],
        );
        GatherPipelines {
            shader: specialize::Shader::new("gather", shaders::GATHER_WGSL),
            layout,
            pipelines: Default::default(),
            probes: Default::default(),
            shared_series: Default::default(),
        }
    }

    /// The probe entry point of `walk` for shader kernel id `kernel`, reading energy moments
    /// if `moments` and its source from a texture if `textured`: compiled on first use, then
    /// cached.
    pub fn probe_pipeline(
        &self,
        device: &wgpu::Device,
        kernel: u32,
        walk: ProbeWalk,
        moments: bool,
        textured: bool,
    ) -> wgpu::ComputePipeline {
        let entry = PROBE_ENTRY_POINTS[walk as usize].0;
        let label = format!(
            "cubefilter.gather.kernel{kernel}.{entry}{}",
            if moments { ".moments" } else { "" }
        );
        let overrides = Overrides {
            kernel,
            moments,
            textured,
        };
        self.cached(
            &self.probes,
            (kernel, walk, moments, textured),
            device,
            &label,
            entry,
            overrides,
        )
    }

    /// The pipeline under `key` in `cache`, else compiled (outside the lock, so that
    /// `Gpu::prepare` builds variants side by side) from `entry` with `overrides`, and kept.
    fn cached<K: std::hash::Hash + Eq>(
        &self,
        cache: &std::sync::Mutex<std::collections::HashMap<K, wgpu::ComputePipeline>>,
        key: K,
        device: &wgpu::Device,
        label: &str,
        entry: &str,
        overrides: Overrides,
    ) -> wgpu::ComputePipeline {
        if let Some(p) = cache.lock().expect("pipeline cache poisoned").get(&key) {
            return p.clone();
        }
        let constants = [
            ("KERNEL", overrides.kernel as f64),
            ("MOMENTS", overrides.moments as u32 as f64),
            ("TEXTURE_SOURCE", overrides.textured as u32 as f64),
        ];
        let (module, constants) = self.shader.module(device, label, entry, &constants);
        let options = wgpu::PipelineCompilationOptions {
            constants,
            zero_initialize_workgroup_memory: false,
        };
        let built = self.layout.pipeline(device, label, &module, entry, options);
        let mut pipelines = cache.lock().expect("pipeline cache poisoned");
        pipelines.entry(key).or_insert(built).clone()
    }

    /// The pipeline of shader kernel id `kernel` (see [`shader_kernel`]) under `schedule`,
    /// reading energy moments if `moments` and its source from textures if `textured`:
    /// compiled on first use, then cached.
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        kernel: u32,
        schedule: Schedule,
        moments: bool,
        textured: bool,
    ) -> wgpu::ComputePipeline {
        let (entry, _) = entry_point(schedule);
        let label = format!(
            "cubefilter.gather.kernel{kernel}.{}{}{}",
            schedule.name(),
            if moments { ".moments" } else { "" },
            if textured { ".texture" } else { "" }
        );
        let key = (kernel, schedule, moments, textured);
        let overrides = Overrides {
            kernel,
            moments,
            textured,
        };
        self.cached(&self.pipelines, key, device, &label, entry, overrides)
    }
}

/// The override constants of one gather pipeline: `KERNEL`, `MOMENTS`, `TEXTURE_SOURCE`.
#[derive(Clone, Copy)]
struct Overrides {
    kernel: u32,
    moments: bool,
    textured: bool,
}

/// The buffers one level's gather binds besides its uniforms.
pub(super) struct GatherBindings<'a> {
    pub params: &'a wgpu::Buffer,
    pub src: &'a wgpu::Buffer,
    pub dst: &'a wgpu::Buffer,
    pub accum: Option<&'a wgpu::Buffer>,
    pub counts: &'a wgpu::Buffer,
    pub moments: Option<&'a wgpu::Buffer>,
    /// `gather_probe`'s texel list (other entry points bind their source there and never read it).
    pub probe_texels: Option<&'a wgpu::Buffer>,
    /// Where dst, accum and counts are bound (`None`: whole, as a probe's sums are).
    pub dst_window: Option<RowWindow>,
    /// Where src and moments are bound.
    pub src_window: RowWindow,
    /// src and moments as textures, where the gather reads those.
    pub views: SourceViews<'a>,
}

/// A level's tap counts ([`Gpu::gather_level`]): read, or left in their buffer (visited and
/// inside per output texel, two u32s each) with the encoder of the gather's last dispatches,
/// unsubmitted, for a read to be recorded behind them.
pub(super) enum LevelCounts {
    Read(TapCounts),
    Queued {
        counts: wgpu::Buffer,
        encoder: wgpu::CommandEncoder,
    },
}

/// The tap counts of a level from its counts buffer's bytes.
pub(super) fn sum_counts(bytes: &[u8]) -> TapCounts {
    let counters: Vec<[u32; 2]> = bytemuck::pod_collect_to_vec(bytes);
    counters.iter().fold(TapCounts::default(), |mut c, p| {
        c += TapCounts {
            visited: p[0] as u64,
            inside: p[1] as u64,
        };
        c
    })
}

impl Gpu {
    /// One level's gather: output rows in tiles, each tile's taps in chunks, submissions
    /// bounded by the visit budget. Returns the level's buffer and its tap counts; where
    /// `queued` (and the device has no timestamp queries to read), its last dispatches are
    /// left unsubmitted and the counts in their buffer, for a read recorded behind them
    /// (`readback::QueuedRead`).
    // The level, its sources, and how to run it.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn gather_level(
        &self,
        lp: &LevelPlan,
        src: &wgpu::Buffer,
        moments: Option<&wgpu::Buffer>,
        views: SourceViews,
        options: &GpuOptions,
        queued: bool,
        work: &mut dyn FnMut(f64),
    ) -> Result<(wgpu::Buffer, LevelCounts, Option<f64>)> {
        let n = lp.face_size;
        let dst = self.level_buffer(&format!("cubefilter.level{}", lp.level), n, None)?;
        let cut = GatherWork::new(self, lp, options);
        // A walk in one item never touches accum (dst is bound there instead).
        let accum = if cut.chunks > 1 || cut.src_windows.len() > 1 {
            Some(self.level_buffer(&format!("cubefilter.accum{}", lp.level), n, None)?)
        } else {
            None
        };
        let label = |what: &str| format!("cubefilter.gather.level{}.{what}", lp.level);
        let params = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label("params")),
                contents: &cut.params_bytes(),
                usage: wgpu::BufferUsages::STORAGE,
            });
        // Visited and inside counts per output texel (shaders/gather.wgsl, `counts`).
        let counts_size = 8 * FACES as u64 * (n as u64).pow(2);
        let counts = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label("counts")),
            size: counts_size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        // One bind group per (output window, source window).
        let bind_groups: Vec<Vec<wgpu::BindGroup>> = cut
            .dst_windows
            .iter()
            .map(|&d| {
                cut.src_windows
                    .iter()
                    .map(|&src_window| {
                        let bindings = GatherBindings {
                            params: &params,
                            src,
                            dst: &dst,
                            accum: accum.as_ref(),
                            counts: &counts,
                            moments,
                            probe_texels: None,
                            dst_window: Some(d),
                            src_window,
                            views,
                        };
                        self.gather_bind_group(&bindings, &label("bind_group"))
                    })
                    .collect()
            })
            .collect();
        let variant = (cut.schedule, moments.is_some(), views.textured());
        let kernel = self.gather.shared_series.kernel(lp, variant);
        let (schedule, moments_bound, textured) = variant;
        let pipeline =
            self.gather
                .pipeline(&self.device, kernel, schedule, moments_bound, textured);
        self.note_device_memory();
        let mut timer = PassTimer::new(self, cut.items(), &label("timestamps"));
        let queued = queued && timer.is_none();
        let last = self.dispatch_gather(
            &cut,
            &pipeline,
            &bind_groups,
            options,
            &label,
            &mut timer,
            queued,
            work,
        )?;
        if let Some(encoder) = last {
            return Ok((dst, LevelCounts::Queued { counts, encoder }, None));
        }
        let device_ms = match &timer {
            Some(t) => t.read(self)?,
            None => None,
        };
        let mut counters = vec![0u8; counts_size as usize];
        readback::read_into(&self.device, &self.queue, &counts, &mut counters)?;
        Ok((dst, LevelCounts::Read(sum_counts(&counters)), device_ms))
    }

    pub(super) fn gather_bind_group<'a>(
        &self,
        b: &GatherBindings<'a>,
        label: &str,
    ) -> wgpu::BindGroup {
        let (stand_in_view, stand_in_buffer) = self.stand_ins();
        // A gather that reads textures binds the stand-in where the source buffers go: a
        // texture source never needs windows.
        let src = |buffer| match b.views.src {
            Some(_) => stand_in_buffer.as_entire_binding(),
            None => b.src_window.binding(buffer, 16),
        };
        let dst = |buffer: &'a wgpu::Buffer, texel_bytes| match b.dst_window {
            Some(w) => w.binding(buffer, texel_bytes),
            None => buffer.as_entire_binding(),
        };
        let resources = [
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: b.params,
                offset: 0,
                size: wgpu::BufferSize::new(std::mem::size_of::<GatherParams>() as u64),
            }),
            src(b.src),
            dst(b.dst, 16),
            // A one-chunk level never touches accum; bind dst there to avoid allocating it.
            dst(b.accum.unwrap_or(b.dst), 16),
            dst(b.counts, 8),
            // Read by moments levels only; others bind their source there.
            src(b.moments.unwrap_or(b.src)),
            // Read by probes only; others bind their source there.
            match b.probe_texels {
                Some(list) => list.as_entire_binding(),
                None => src(b.src),
            },
            wgpu::BindingResource::TextureView(b.views.src.unwrap_or(stand_in_view)),
            wgpu::BindingResource::TextureView(b.views.moments.unwrap_or(stand_in_view)),
        ];
        super::device::bind_resources(
            &self.device,
            label,
            &self.gather.layout.bind_group,
            resources.into(),
        )
    }

    /// Batches the level's items into submissions of at most the visit budget, each waited
    /// for (its time feeds the throughput estimate that sizes the next); where `leave_last`,
    /// the last batch's encoder is returned unsubmitted, for the level's read to be recorded
    /// behind it (lavapipe holds back a submission while one runs, so a read submitted apart
    /// would keep the host waiting for the gather). Each submission's pass is timed by `timer`
    /// where there is one.
    // The level's work and its bindings, and what watches it: options, labels, timer, progress.
    #[allow(clippy::too_many_arguments)]
    fn dispatch_gather(
        &self,
        work: &GatherWork,
        pipeline: &wgpu::ComputePipeline,
        bind_groups: &[Vec<wgpu::BindGroup>],
        options: &GpuOptions,
        label: &dyn Fn(&str) -> String,
        timer: &mut Option<PassTimer>,
        leave_last: bool,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Option<wgpu::CommandEncoder>> {
        let group = work.group();
        let items = work.items();
        let mut item = 0u32;
        while item < items {
            // As many items as the time budget allows at the throughput measured so far.
            let budget = self.visit_budget(options);
            let (mut batch_end, mut visits) = (item, 0.0);
            while batch_end < items
                && (batch_end == item || visits + work.item_visits(batch_end) <= budget)
            {
                visits += work.item_visits(batch_end);
                batch_end += 1;
            }
            let submitted = Instant::now();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&label("encoder")),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(&label("pass")),
                    timestamp_writes: timer.as_mut().and_then(PassTimer::next_pass),
                });
                pass.set_pipeline(pipeline);
                for k in item..batch_end {
                    let (tile, w) = work.item(k);
                    let bind_group = &bind_groups[tile.window][w];
                    pass.set_bind_group(0, bind_group, &[(k as u64 * PARAMS_STRIDE) as u32]);
                    pass.dispatch_workgroups(
                        tile.col_count.div_ceil(group),
                        tile.row_count.div_ceil(group),
                        tile.faces,
                    );
                }
            }
            item = batch_end;
            if leave_last && item == items {
                // Handed over: what is left is the device's.
                self.left_unwaited();
                progress(1.0);
                return Ok(Some(encoder));
            }
            let index = self.queue.submit([encoder.finish()]);
            wait_for(&self.device, index, options.timeout)?;
            self.check_lost()?;
            self.measured(visits, submitted.elapsed());
            progress(item as f64 / items as f64);
        }
        Ok(None)
    }
}
