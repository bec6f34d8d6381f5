//! What a plan needs built before its bake (pipelines, solid-angle tables), and nothing else,
//! built side by side on the machine's cores: a driver such as lavapipe compiles every pipeline
//! to machine code, tens of milliseconds each.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::exec::Also;
use crate::plan::{LevelPlan, Pass, Plan, Source};
use crate::{Error, Result};

use wgpu::util::DeviceExt;

use super::reduce::{
    ReduceParams, MOMENTS_BASE, MOMENTS_BASE_HALVED, MOMENTS_FINAL, MOMENTS_REDUCE, REDUCE,
};
use super::schedule::{self, Schedule};
use super::series::{self, SharedSeries, Variant};
use super::{fixup, gather, shaders, source_texture, Gpu, GpuOptions};

/// One thing to build.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Build {
    /// A gather pipeline: shader kernel id, schedule, moments, texture source.
    Gather(u32, Schedule, bool, bool),
    /// weight.wgsl's pipeline: texture source.
    Weight(bool),
    /// Entry point of reduce.wgsl, texture source.
    Reduce(usize, bool),
    /// fixup.wgsl's three pipelines.
    Fixup,
    /// The solid-angle table of a face size: as a buffer, or (true) one face as a texture.
    Table(u32, bool),
    /// An accuracy-check pipeline: shader kernel id, walk, moments, texture source.
    Probe(u32, super::gather::ProbeWalk, bool, bool),
    /// sh.wgsl's projection.
    Sh,
}

/// The first use of a build in a plan, whose uniforms its warming dispatch reads ([`Warm`]).
#[derive(Clone, Debug)]
enum FirstUse {
    /// The gather of this level.
    Gather(LevelPlan),
    /// A probe of this level (the check's exact gathers).
    Probe(LevelPlan),
    /// weight.wgsl over a level of this face size, by solid angle or not.
    Weight { size: u32, solid_angle: bool },
    /// A reduce.wgsl pass over a level of this face size, into one of that size or half it.
    Reduce { size: u32, halves: bool },
    /// An SH projection of a cube of this face size to this order.
    Sh { size: u32, order: u32 },
    /// The edge fixup of a level of this face size.
    Fixup {
        size: u32,
        fixup: crate::plan::Fixup,
    },
    /// Nothing dispatched (a solid-angle table).
    None,
}

/// What `plan`'s passes use, each once with its first use, the gathers (the slowest to
/// compile) first; `textured` tells whether a gather over a source of a face size reads it as
/// a texture, `host_sources` whether the sources read from the base or its pyramid, and the
/// moments, are made on the host (`Gpu::sources_on_host`: no reduce, moments or weight pass
/// for them). The gathers' variants that `series` shares between narrow and wide cones are
/// shared first, so that a plan with both builds one ([`SharedSeries::share`]).
fn builds(
    plan: &Plan,
    options: &GpuOptions,
    textured: &dyn Fn(u32) -> bool,
    host_sources: bool,
    series: &SharedSeries,
) -> Vec<(Build, FirstUse)> {
    let mut uses: Vec<(Build, FirstUse)> = Vec::new();
    let mut add_use = |b: Build, first: FirstUse| uses.push((b, first));
    // Whether a table pass over a level of face size n reads textures, and the table it reads.
    let table_textured = |n: u32| super::table_pass::reads_textures(n, textured(n));
    let table = |n: u32| Build::Table(n, table_textured(n));
    let gather_use = |lp| gather_build(lp, options, textured);
    let on_host = host_levels(plan, options, textured, host_sources);
    for lp in &plan.levels {
        // A level the walk makes on the host runs none of these passes.
        let made_here = !on_host.contains(&lp.level);
        for pass in lp.passes().into_iter().filter(|_| made_here) {
            match pass {
                Pass::Gather => {
                    let (b, first) = gather_use(lp.gathered());
                    add_use(b, first);
                }
                // A split level's tail: its gather, and its source weighted where the device
                // weighs it.
                Pass::Tail => {
                    let tail = lp
                        .tail_gathered()
                        .expect("a level with a tail pass is split");
                    if !host_sources {
                        let (size, solid_angle) = (tail.source_size, tail.solid_angle_weighting);
                        let first = FirstUse::Weight { size, solid_angle };
                        add_use(Build::Weight(table_textured(size)), first);
                        add_use(table(size), FirstUse::None);
                    }
                    let (b, first) = gather_use(tail);
                    add_use(b, first);
                }
                Pass::Weight | Pass::Reduce(_)
                    if host_sources && matches!(lp.source, Source::Base | Source::Pyramid(_)) => {}
                Pass::Moments(_) if host_sources => {}
                // The weight pass reads the source size's table (the gather computes its
                // directions).
                Pass::Weight => {
                    let (size, solid_angle) = (lp.source_size, lp.solid_angle_weighting);
                    let b = Build::Weight(table_textured(size));
                    add_use(b, FirstUse::Weight { size, solid_angle });
                    add_use(table(size), FirstUse::None);
                }
                // The reductions down to a pyramid source read the table of every finer size,
                // each pass its source as a texture where that size fits one.
                Pass::Reduce(p) => {
                    for k in 0..p {
                        let size = plan.base_size >> k;
                        let b = Build::Reduce(REDUCE, table_textured(size));
                        add_use(b, FirstUse::Reduce { size, halves: true });
                        add_use(table(size), FirstUse::None);
                    }
                }
                Pass::Moments(p) => {
                    let base = plan.base_size;
                    let (first, halves) = if p == 0 {
                        (MOMENTS_BASE, false)
                    } else {
                        (MOMENTS_BASE_HALVED, true)
                    };
                    let mut pass = |entry, size: u32, halves| {
                        let b = Build::Reduce(entry, table_textured(size));
                        add_use(b, FirstUse::Reduce { size, halves });
                    };
                    pass(first, base, halves);
                    for k in 1..p {
                        pass(MOMENTS_REDUCE, base >> k, true);
                    }
                    pass(MOMENTS_FINAL, base >> p, false);
                    for k in 0..=p {
                        add_use(table(base >> k), FirstUse::None);
                    }
                }
                Pass::Fixup => {
                    let (size, fixup) = (lp.face_size, lp.fixup);
                    add_use(Build::Fixup, FirstUse::Fixup { size, fixup });
                }
                Pass::Copy | Pass::AverageFaces | Pass::Upsample => {}
            }
        }
        if let Source::Level(_) = lp.source {
            add_use(table(lp.source_size), FirstUse::None);
        }
        if let Some((b, first)) = check_build(plan, lp, textured) {
            add_use(b, first);
        }
    }
    share_series(&mut uses, series);
    first_uses(uses)
}

/// The probe pipeline that checks level `lp` of `plan`: a pyramid level is checked by exact
/// gathers over the weighted base (job::accuracy), unless the check is off. (The probes weigh
/// the base on the host as they upload it.)
fn check_build(
    plan: &Plan,
    lp: &LevelPlan,
    textured: &dyn Fn(u32) -> bool,
) -> Option<(Build, FirstUse)> {
    let checked =
        plan.settings.check_accuracy && !lp.copy_source && matches!(lp.source, Source::Pyramid(_));
    checked.then(|| probe_build(plan.exact_level(lp.level), textured))
}

/// The gathers of `uses` on the kernels they run once `series` shares what they allow
/// ([`SharedSeries::share`]): a small 10-term level of a shared variant on the full kernel.
fn share_series(uses: &mut [(Build, FirstUse)], series: &SharedSeries) {
    let gathers: Vec<(u32, Variant, f64)> = uses
        .iter()
        .filter_map(|(b, first)| match (b, first) {
            (Build::Gather(k, s, m, t), FirstUse::Gather(lp)) => {
                Some((*k, (*s, *m, *t), lp.level_taps()))
            }
            _ => None,
        })
        .collect();
    series.share(&gathers);
    for (b, first) in uses.iter_mut() {
        if let (Build::Gather(k, s, m, t), FirstUse::Gather(lp)) = (b, &*first) {
            *k = series.kernel(lp, (*s, *m, *t));
        }
    }
}

/// Most taps a level the walk makes on the host may gather ([`host_levels`]) where it takes
/// the f64 gather (kernels other than cosine power). That takes about 5.6 ms on two cores for
/// the 4e5 taps of a 256² pyramid bake's 8² level, but 17 ms for the 9.8e5 exact taps of the
/// default bake's 2² level, which lavapipe's `wide` walk gathers in 2 ms: with that level on
/// the host the default bake was no faster.
pub(super) const HOST_GATHER_TAPS: f64 = 5e5;

/// Most taps a cosine-power level the walk makes on the host may gather: the host gathers
/// those in f32, eight taps an instruction (`reference::lanes`), at 1.5–2e8 taps/s on this
/// machine's two cores against 3–8e7 for the f64 gather. The 1.8e6 taps of a 512² measured
/// bake's 16² level take about 10 ms so, where the pipeline they spare costs 80–100 ms of a
/// core to build.
pub(super) const HOST_F32_GATHER_TAPS: f64 = 3e6;

/// Largest source a level made on the host may gather from: the host walk keeps per-texel
/// tables of its source (directions and solid angles; for f32, what each tap needs), 30–50
/// bytes a texel, made for each level, so a few taps over a large base would cost more there
/// than they save.
pub(super) const HOST_SOURCE_SIZE: u32 = 256;

/// Most taps level `lp` may gather to be made on the host (none from a source larger than
/// [`HOST_SOURCE_SIZE`]).
fn host_gather_taps(lp: &LevelPlan) -> f64 {
    if lp.gathered().source_size > HOST_SOURCE_SIZE {
        0.0
    } else if lp.kernel == crate::plan::Kernel::CosinePower {
        HOST_F32_GATHER_TAPS
    } else {
        HOST_GATHER_TAPS
    }
}

/// The levels of `plan` the walk makes whole on the host (`Passes::host_maker`), where
/// the sources are made there (`host_sources`: a CPU adapter) and `options` allow it: the
/// small ones (at most [`HOST_F32_GATHER_TAPS`] taps each for cosine power, else
/// [`HOST_GATHER_TAPS`]; [`host_makeable`]) whose gather pipeline, variant and kernel, none of
/// the larger levels needs, so that it is not built. On lavapipe a gather pipeline costs
/// 30–100 ms of a core to build, and a 256² bake's four smallest levels about 3 ms on two
/// cores. A level whose variant a larger level walks may still go, where its kernel is its
/// own: a 512² measured bake's 16² and 8² levels walk quads by moments as levels 0–4 do, but
/// on the full kernel, their cones reaching past the series.
///
/// [`host_makeable`]: crate::exec::walk::host_makeable
pub(super) fn host_levels(
    plan: &Plan,
    options: &GpuOptions,
    textured: &dyn Fn(u32) -> bool,
    host_sources: bool,
) -> Vec<u32> {
    if !host_sources || options.host_levels.is_none() {
        return Vec::new();
    }
    // A gather's pipeline: its kernel and variant.
    let build = |lp: LevelPlan| gather_build(lp, options, textured).0;
    let (small, rest): (Vec<&LevelPlan>, Vec<&LevelPlan>) = plan
        .levels
        .iter()
        .filter(|lp| !lp.copy_source)
        .partition(|lp| {
            crate::exec::walk::host_makeable(plan, lp)
                && lp.gathered().level_taps() <= host_gather_taps(lp)
        });
    let rest: Vec<Build> = rest
        .iter()
        .flat_map(|lp| [Some(lp.gathered()), lp.tail_gathered()])
        .flatten()
        .map(build)
        .collect();
    small
        .iter()
        .filter(|lp| !rest.contains(&build(lp.gathered())))
        .map(|lp| lp.level)
        .collect()
}

/// The pipeline of the gather `lp` (its kernel and variant: schedule, moments, texture
/// source), with that first use.
fn gather_build(
    lp: LevelPlan,
    options: &GpuOptions,
    textured: &dyn Fn(u32) -> bool,
) -> (Build, FirstUse) {
    let s = schedule::schedule(
        &lp,
        options.all_texels,
        options.min_quad_efficiency,
        options.schedule,
    );
    let t = textured(lp.source_size);
    let b = Build::Gather(series::shader_kernel(&lp), s, lp.moments, t);
    (b, FirstUse::Gather(lp))
}

/// The probe pipeline of level `lp` (gathered from the base, or by moments from a pyramid
/// level), with that first use.
fn probe_build(lp: LevelPlan, textured: &dyn Fn(u32) -> bool) -> (Build, FirstUse) {
    let (kernel, walk) = super::probe_cut::variant(&lp);
    let b = Build::Probe(kernel, walk, lp.moments, textured(lp.source_size));
    (b, FirstUse::Probe(lp))
}

/// What [`Gpu::prepare_also`] builds for `also`: its plans' passes, its probes (the check's
/// exact levels, and its references by moments), its SH projection.
fn also_builds(
    also: &Also,
    options: &GpuOptions,
    textured: &dyn Fn(u32) -> bool,
    host_sources: bool,
    series: &SharedSeries,
) -> Vec<(Build, FirstUse)> {
    let more = also
        .plans
        .iter()
        .flat_map(|p| builds(p, options, textured, host_sources, series));
    let probes = also
        .probes
        .iter()
        .map(|lp| probe_build(lp.clone(), textured));
    let sh = also
        .sh
        .map(|(size, order)| (Build::Sh, FirstUse::Sh { size, order }));
    first_uses(more.chain(probes).chain(sh))
}

/// Each build of `uses` once, with its first use, the gathers and probes (the slowest to
/// compile) first.
fn first_uses(uses: impl IntoIterator<Item = (Build, FirstUse)>) -> Vec<(Build, FirstUse)> {
    let mut out: Vec<(Build, FirstUse)> = Vec::new();
    for (b, first) in uses {
        if !out.iter().any(|(o, _)| *o == b) {
            out.push((b, first));
        }
    }
    out.sort_by_key(|(b, _)| !matches!(b, Build::Gather(..) | Build::Probe(..)));
    out
}

impl Gpu {
    /// Builds what `plan` will use and is not built yet: the pipelines of its passes (only
    /// those) and its solid-angle tables, on up to as many threads as there are cores. A bake
    /// builds what it lacks itself, on first use; calling this first (the CLI does, while the
    /// input loads) takes that time out of the bake, and a benchmark times only the bake.
    pub fn prepare(&self, plan: &Plan, options: &GpuOptions) -> Result<()> {
        self.prepare_builds(
            builds(
                plan,
                options,
                &|n| self.texture_source_fits(n),
                self.sources_on_host(),
                &self.gather.shared_series,
            ),
            options,
        )
    }

    /// [`prepare`](Self::prepare) for what a job runs besides its plan ([`Also`]): the passes
    /// of `also.plans`, the probes of `also.probes`, the SH projection: for the irradiance cube
    /// (`job::irradiance`) of a 256² bake, its stage took 371–525 ms built on first use and
    /// 286–418 ms built ahead (where the wait for the device grew by about as much, both cores
    /// being busy while the input loads).
    pub fn prepare_also(&self, also: &Also, options: &GpuOptions) -> Result<()> {
        let textured = |n| self.texture_source_fits(n);
        let series = &self.gather.shared_series;
        let built = also_builds(also, options, &textured, self.sources_on_host(), series);
        self.prepare_builds(built, options)
    }

    /// Builds `builds` on up to as many threads as there are cores, each pipeline warmed for
    /// its first use as soon as it is built.
    fn prepare_builds(&self, builds: Vec<(Build, FirstUse)>, options: &GpuOptions) -> Result<()> {
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(builds.len());
        let next = AtomicUsize::new(0);
        let warm = Warm::new(self);
        // Error scopes are per thread: each worker catches what its own builds raise (an
        // uncaught one would go to wgpu's default handler, which panics). Each pipeline is
        // warmed as soon as it is built, so that the driver compiles it while the workers
        // build the next ones.
        let work = || {
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            while let Some((b, first)) = builds.get(next.fetch_add(1, Ordering::Relaxed)) {
                if let Some((pipeline, bound)) = self.build(*b, first) {
                    let uniforms = self.warm_uniforms(first, options);
                    warm.submit(self, &pipeline, bound, &uniforms);
                }
            }
            pollster::block_on(scope.pop())
        };
        let errors: Vec<wgpu::Error> = std::thread::scope(|s| {
            let workers: Vec<_> = (1..threads).map(|_| s.spawn(work)).collect();
            let mut errors: Vec<_> = work().into_iter().collect();
            for w in workers {
                errors.extend(w.join().expect("a pipeline builder panicked"));
            }
            errors
        });
        if let Some(e) = errors.first() {
            return Err(Error::Gpu(format!(
                "building the pipelines failed (a cubefilter bug, please report it): {e}"
            )));
        }
        // Submissions run in order: once an empty one is done, every warming dispatch is.
        let index = self.queue.submit([]);
        super::device::wait(&self.device, index)?;
        if let Some(c) = &self.disk_cache {
            c.save();
        }
        Ok(())
    }

    /// Builds `b`; a pipeline comes back with the textures its pass binds, for `Warm` to warm
    /// for its first use. The fixup's and the SH projection's, with layouts of their own, are
    /// warmed here.
    fn build(&self, b: Build, first: &FirstUse) -> Option<(wgpu::ComputePipeline, Bound)> {
        match b {
            Build::Gather(kernel, schedule, moments, textured) => Some((
                self.gather
                    .pipeline(&self.device, kernel, schedule, moments, textured),
                Bound::Gather {
                    textured,
                    moments: moments && textured,
                },
            )),
            Build::Probe(kernel, walk, moments, textured) => Some((
                self.gather
                    .probe_pipeline(&self.device, kernel, walk, moments, textured),
                Bound::Gather {
                    textured,
                    moments: moments && textured,
                },
            )),
            Build::Weight(textured) => Some((
                self.weight_pipeline(textured).clone(),
                Bound::Table { textured },
            )),
            Build::Reduce(k, textured) => Some((
                self.reduce_pipeline(k, textured).clone(),
                Bound::Table { textured },
            )),
            Build::Fixup => {
                let f = self.fixup_pipelines();
                if let FirstUse::Fixup { size, fixup } = first {
                    let window = self.binding_limits().windows(*size, 1)[0];
                    f.warm(&self.device, &self.queue, &window, fixup);
                }
                None
            }
            Build::Table(n, false) => {
                self.table(n);
                None
            }
            Build::Table(n, true) => {
                self.table_texture(n);
                None
            }
            Build::Sh => {
                if let FirstUse::Sh { size, order } = first {
                    self.warm_sh(*size, *order);
                }
                None
            }
        }
    }

    /// weight.wgsl's pipeline, reading textures where `textured`, built on first use.
    pub(super) fn weight_pipeline(&self, textured: bool) -> &wgpu::ComputePipeline {
        self.weight[textured as usize].get_or_init(|| {
            self.table_passes
                .pipeline(&self.device, "weight", shaders::WEIGHT_WGSL, textured)
        })
    }

    /// fixup.wgsl's pipelines, built on first use.
    pub(super) fn fixup_pipelines(&self) -> &fixup::FixupPipelines {
        self.fixup
            .get_or_init(|| fixup::FixupPipelines::new(&self.device))
    }
}

/// The textures a pass binds, as its warming dispatch binds them too.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Bound {
    /// The gather's layout: the source read as a texture (`textured`), and a moments level's
    /// moments too (`moments`); a stand-in where not.
    Gather { textured: bool, moments: bool },
    /// The table passes' layout: the source and the table as textures where `textured`.
    Table { textured: bool },
}

/// What warming a pipeline binds: zeroed buffers in both layouts, textures of the kinds the
/// pass itself binds, and the uniforms of the pipeline's first use in the plan. Each pipeline
/// is dispatched once, one workgroup, over those buffers (every index the shaders make is
/// bounds-checked into them): lavapipe compiles a pipeline at its first dispatch, not when it
/// is created, and this moves that out of the bake.
///
/// Lavapipe compiles a pipeline for what its first dispatch binds. It first tries the
/// uniforms inlined as constants, and keeps that variant if it is less than half the shader,
/// otherwise it compiles the plain shader and stops trying. All-zero uniforms (which the
/// warm-up bound before) made every entry point return at once, so the inlined variant was
/// kept, and the bake's first dispatch, with real uniforms, compiled the shader again: 6–16 ms
/// at each pipeline's first dispatch, on the bake's path. It also compiles one variant per
/// kind of texture bound (its format, and one layer or several), so the stand-ins are of the
/// source's kind (RGBA f32, six layers) and of the table's (R32F, one layer). The gathers
/// hold their uniforms in a storage buffer, so lavapipe has nothing to inline and no variant
/// to try for them (`device::params_entry`); the table passes keep a uniform buffer (theirs
/// moved too changed nothing measurable).
struct Warm {
    storage: Vec<wgpu::Buffer>,
    /// The one-layer RGBA stand-in that passes bind where they read no texture.
    stand_in: wgpu::TextureView,
    source: wgpu::TextureView,
    table: wgpu::TextureView,
}

impl Warm {
    fn new(gpu: &Gpu) -> Warm {
        let d = &gpu.device;
        // As many as the layouts have, so that a binding added to a pass needs nothing here.
        // Zero-initialised by wgpu. One buffer per binding: a buffer may not be bound both
        // read-only and read-write in one dispatch.
        let storages = gpu
            .gather
            .layout
            .storage_bindings
            .max(gpu.table_passes.layout.storage_bindings);
        let storage = (0..storages)
            .map(|_| {
                d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cubefilter.warm"),
                    size: 256,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                })
            })
            .collect();
        Warm {
            storage,
            stand_in: gpu.stand_ins().0.clone(),
            source: source_texture::warm_texture(d, wgpu::TextureFormat::Rgba32Float, 6),
            table: source_texture::warm_texture(d, wgpu::TextureFormat::R32Float, 1),
        }
    }

    /// Submits one workgroup of `pipeline`, binding what its pass binds (`bound`) and
    /// `uniforms`, without waiting.
    fn submit(&self, gpu: &Gpu, pipeline: &wgpu::ComputePipeline, bound: Bound, uniforms: &[u8]) {
        let d = &gpu.device;
        let uniform = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cubefilter.warm"),
            contents: uniforms,
            // The gathers bind it as storage, the table passes as a uniform.
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE,
        });
        let (layout, views, uniform_size) = match bound {
            Bound::Gather { textured, moments } => {
                let src = if textured {
                    &self.source
                } else {
                    &self.stand_in
                };
                let moments = if moments {
                    &self.source
                } else {
                    &self.stand_in
                };
                let size = std::mem::size_of::<gather::GatherParams>();
                (&gpu.gather.layout, [src, moments], size)
            }
            Bound::Table { textured } => {
                let views = match textured {
                    true => [&self.source, &self.table],
                    false => [&self.stand_in, &self.stand_in],
                };
                let size = std::mem::size_of::<ReduceParams>();
                (&gpu.table_passes.layout, views, size)
            }
        };
        let storages = layout.storage_bindings;
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &uniform,
                offset: 0,
                size: wgpu::BufferSize::new(uniform_size as u64),
            }),
        }];
        entries.extend(self.storage[..storages].iter().enumerate().map(|(i, b)| {
            wgpu::BindGroupEntry {
                binding: i as u32 + 1,
                resource: b.as_entire_binding(),
            }
        }));
        // Textures follow the storage buffers, in the layouts' order: the gather's source and
        // moments, the table passes' source and table.
        debug_assert_eq!(layout.texture_bindings, views.len());
        entries.extend(views.iter().enumerate().map(|(k, v)| wgpu::BindGroupEntry {
            binding: (1 + storages + k) as u32,
            resource: wgpu::BindingResource::TextureView(v),
        }));
        let group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cubefilter.warm"),
            layout: &layout.bind_group,
            entries: &entries,
        });
        let offsets: &[u32] = match bound {
            Bound::Gather { .. } => &[0],
            Bound::Table { .. } => &[],
        };
        super::device::dispatch_once(
            d,
            &gpu.queue,
            "cubefilter.warm",
            &[pipeline],
            &group,
            offsets,
        );
    }
}

impl Gpu {
    /// The uniforms of a build's first use, as its pass binds them for its first dispatch
    /// (a gather's or probe's first item; a table pass over a whole level), padded to at least
    /// one uniform struct of the gather's layout.
    fn warm_uniforms(&self, first: &FirstUse, options: &GpuOptions) -> Vec<u8> {
        // A table pass's first dispatch binds its first item's uniforms.
        let first_params = |items: Vec<super::table_pass::TableItem>| {
            items.into_iter().next().map_or_else(Vec::new, |i| i.params)
        };
        let mut bytes = match first {
            FirstUse::Gather(lp) => {
                super::gather_items::GatherWork::new(self, lp, options).params_bytes()
            }
            FirstUse::Probe(lp) => self.probe_params(lp, options),
            FirstUse::Weight { size, solid_angle } => {
                first_params(self.weight_items(*size, *solid_angle))
            }
            FirstUse::Reduce { size, halves } => {
                let n = if *halves { size / 2 } else { *size };
                first_params(self.face_pass_items(*size, n))
            }
            FirstUse::Sh { .. } | FirstUse::Fixup { .. } | FirstUse::None => Vec::new(),
        };
        let least = std::mem::size_of::<gather::GatherParams>();
        if bytes.len() < least {
            bytes.resize(least, 0);
        }
        bytes
    }
}

#[cfg(test)]
#[path = "prepare_tests.rs"]
mod tests;
