//! What a plan needs built before its bake (pipelines, solid-angle tables), and nothing else,
//! built side by side on the machine's cores: a driver such as lavapipe compiles every pipeline
//! to machine code, tens of milliseconds each.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::plan::{Pass, Plan, Source};
use crate::{Error, Result};

use super::device::PassLayout;
use super::reduce::{MOMENTS_BASE, MOMENTS_BASE_HALVED, MOMENTS_FINAL, MOMENTS_REDUCE, REDUCE};
use super::schedule::{self, Schedule};
use super::{fixup, gather, shaders, Gpu, GpuOptions};

/// One thing to build.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Build {
    /// A gather pipeline: shader kernel id, schedule, moments, texture source.
    Gather(u32, Schedule, bool, bool),
    /// weight.wgsl's pipeline: texture source.
    Weight(bool),
    /// Entry point of reduce.wgsl, texture source.
    Reduce(usize, bool),
    Fixup,
    /// The solid-angle table of a face size: as a buffer, or (true) one face as a texture.
    Table(u32, bool),
    /// An accuracy-check pipeline: shader kernel id, walk, texture source.
    Probe(u32, super::gather::ProbeWalk, bool),
}

/// What `plan`'s passes use, each once, the gathers (the slowest to compile) first;
/// `textured` tells whether a gather over a source of a face size reads it as a texture.
fn builds(plan: &Plan, options: &GpuOptions, textured: &dyn Fn(u32) -> bool) -> Vec<Build> {
    let mut out: Vec<Build> = Vec::new();
    let mut add = |b: Build| {
        if !out.contains(&b) {
            out.push(b);
        }
    };
    // Whether a table pass over a level of face size n reads textures, and the table it reads.
    let table_textured = |n: u32| super::table_pass::reads_textures(n, textured(n));
    let table = |n: u32| Build::Table(n, table_textured(n));
    for lp in &plan.levels {
        for pass in lp.passes() {
            match pass {
                Pass::Gather => {
                    let lp = &lp.gathered();
                    let s = schedule::schedule(
                        lp,
                        options.all_texels,
                        options.min_quad_efficiency,
                        options.schedule,
                    );
                    let t = textured(lp.source_size);
                    add(Build::Gather(gather::shader_kernel(lp), s, lp.moments, t));
                }
                // The weight pass reads the source size's table (the gather computes its
                // directions).
                Pass::Weight => {
                    add(Build::Weight(table_textured(lp.source_size)));
                    add(table(lp.source_size));
                }
                // The reductions down to a pyramid source read the table of every finer size,
                // each pass its source as a texture where that size fits one.
                Pass::Reduce(p) => {
                    for k in 0..p {
                        let child = plan.base_size >> k;
                        add(Build::Reduce(REDUCE, table_textured(child)));
                        add(table(child));
                    }
                }
                Pass::Moments(p) => {
                    let base = plan.base_size;
                    let first = if p == 0 {
                        MOMENTS_BASE
                    } else {
                        MOMENTS_BASE_HALVED
                    };
                    add(Build::Reduce(first, table_textured(base)));
                    for k in 1..p {
                        add(Build::Reduce(MOMENTS_REDUCE, table_textured(base >> k)));
                    }
                    add(Build::Reduce(MOMENTS_FINAL, table_textured(base >> p)));
                    for k in 0..=p {
                        add(table(base >> k));
                    }
                }
                Pass::Fixup => add(Build::Fixup),
                Pass::Copy | Pass::AverageFaces | Pass::Upsample => {}
            }
        }
        if let Source::Level(_) = lp.source {
            add(table(lp.source_size));
        }
        // A pyramid level is checked by exact gathers over the weighted base (job::accuracy),
        // unless the check is off.
        if plan.settings.check_accuracy
            && !lp.copy_source
            && matches!(lp.source, Source::Pyramid(_))
        {
            // The probes weigh the base on the host as they upload it.
            let (kernel, walk) = super::probe::variant(&plan.exact_level(lp.level));
            add(Build::Probe(kernel, walk, textured(plan.base_size)));
        }
    }
    out.sort_by_key(|b| !matches!(b, Build::Gather(..) | Build::Probe(..)));
    out
}

impl Gpu {
    /// Builds what `plan` will use and is not built yet: the pipelines of its passes (only
    /// those) and its solid-angle tables, on up to as many threads as there are cores. A bake
    /// builds what it lacks itself, on first use; calling this first (the CLI does, while the
    /// input loads) takes that time out of the bake, and a benchmark times only the bake.
    pub fn prepare(&self, plan: &Plan, options: &GpuOptions) -> Result<()> {
        let builds = builds(plan, options, &|n| self.texture_source_fits(n));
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
            while let Some(b) = builds.get(next.fetch_add(1, Ordering::Relaxed)) {
                if let Some(p) = self.build(*b) {
                    warm.submit(self, &p);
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

    /// Builds `b`; a pipeline comes back with whether it has the gather's layout (else the
    /// table passes').
    fn build(&self, b: Build) -> Option<(wgpu::ComputePipeline, bool)> {
        match b {
            Build::Gather(kernel, schedule, moments, textured) => Some((
                self.gather
                    .pipeline(&self.device, kernel, schedule, moments, textured),
                true,
            )),
            Build::Probe(kernel, walk, textured) => Some((
                self.gather
                    .probe_pipeline(&self.device, kernel, walk, textured),
                true,
            )),
            Build::Weight(textured) => Some((self.weight_pipeline(textured).clone(), false)),
            Build::Reduce(k, textured) => Some((self.reduce_pipeline(k, textured).clone(), false)),
            Build::Fixup => {
                self.fixup_pipelines();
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

/// What warming a pipeline binds: zeroed buffers in both layouts. Each pipeline is dispatched
/// once over nothing (all-zero uniforms, for which every entry point returns at once):
/// lavapipe compiles a pipeline to machine code at its first dispatch, not when it is
/// created, and this moves that out of the bake.
struct Warm {
    gather_group: wgpu::BindGroup,
    table_group: wgpu::BindGroup,
}

impl Warm {
    fn new(gpu: &Gpu) -> Warm {
        let d = &gpu.device;
        let buffer = |usage| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cubefilter.warm"),
                size: 256,
                usage,
                mapped_at_creation: false,
            })
        };
        // Zero-initialised by wgpu. One buffer per binding: a buffer may not be bound both
        // read-only and read-write in one dispatch.
        let uniform = buffer(wgpu::BufferUsages::UNIFORM);
        // As many as the layouts have, so that a binding added to a pass needs nothing here.
        let gather_layout = &gpu.gather.layout;
        let table_layout = &gpu.table_passes.layout;
        let storages = gather_layout
            .storage_bindings
            .max(table_layout.storage_bindings);
        let storage: Vec<wgpu::Buffer> = (0..storages)
            .map(|_| buffer(wgpu::BufferUsages::STORAGE))
            .collect();
        let (stand_in_view, _) = gpu.stand_ins();
        let group = |layout: &PassLayout, uniform_size: usize| {
            let storages = layout.storage_bindings;
            let mut entries = vec![wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &uniform,
                    offset: 0,
                    size: wgpu::BufferSize::new(uniform_size as u64),
                }),
            }];
            entries.extend(storage[..storages].iter().enumerate().map(|(i, b)| {
                wgpu::BindGroupEntry {
                    binding: i as u32 + 1,
                    resource: b.as_entire_binding(),
                }
            }));
            // Textures follow the storage buffers.
            entries.extend((0..layout.texture_bindings).map(|k| wgpu::BindGroupEntry {
                binding: (1 + storages + k) as u32,
                resource: wgpu::BindingResource::TextureView(stand_in_view),
            }));
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cubefilter.warm"),
                layout: &layout.bind_group,
                entries: &entries,
            })
        };
        Warm {
            gather_group: group(gather_layout, std::mem::size_of::<gather::GatherParams>()),
            table_group: group(
                table_layout,
                std::mem::size_of::<super::weight::WeightParams>(),
            ),
        }
    }

    /// Submits one dispatch of `pipeline` (with whether it has the gather's layout), without
    /// waiting for it.
    fn submit(&self, gpu: &Gpu, (pipeline, is_gather): &(wgpu::ComputePipeline, bool)) {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cubefilter.warm"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("cubefilter.warm"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            if *is_gather {
                pass.set_bind_group(0, &self.gather_group, &[0]);
            } else {
                pass.set_bind_group(0, &self.table_group, &[]);
            }
            pass.dispatch_workgroups(1, 1, 1);
        }
        gpu.queue.submit([encoder.finish()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Settings, SourcePolicy};

    /// The gather kernels a plan's builds use.
    fn gather_kernels(settings: &Settings) -> Vec<u32> {
        let plan = Plan::new(256, settings).unwrap();
        builds(&plan, &GpuOptions::default(), &|_| true)
            .iter()
            .filter_map(|b| match b {
                Build::Gather(kernel, ..) => Some(*kernel),
                _ => None,
            })
            .collect()
    }

    /// A 256² pyramid bake's narrow cosine-power lobes (every gather small) share the 10-term
    /// series, so fewer pipelines are built; the exact bake's large level 0 keeps the 4-term one.
    #[test]
    fn small_gathers_share_one_series_variant() {
        use super::gather::{KERNEL_POWER_10, KERNEL_POWER_4, KERNEL_POWER_6};
        let mut settings = Settings::cmft();
        settings.source = Some(SourcePolicy::Pyramid);
        settings.check_accuracy = false;
        let pyramid = gather_kernels(&settings);
        assert!(pyramid.contains(&KERNEL_POWER_10), "{pyramid:?}");
        assert!(!pyramid.contains(&KERNEL_POWER_4) && !pyramid.contains(&KERNEL_POWER_6));
        settings.source = Some(SourcePolicy::Exact);
        settings.check_accuracy = true;
        let exact = gather_kernels(&settings);
        assert!(exact.contains(&KERNEL_POWER_4), "{exact:?}");
    }

    /// A pyramid bake builds the check's pipelines only where it measures its error.
    #[test]
    fn the_check_pipelines_are_built_only_for_a_checked_bake() {
        let mut settings = Settings::cmft();
        settings.source = Some(SourcePolicy::Pyramid);
        let probes = |s: &Settings| {
            let plan = Plan::new(64, s).unwrap();
            builds(&plan, &GpuOptions::default(), &|_| true)
                .iter()
                .filter(|b| matches!(b, Build::Probe(..)))
                .count()
        };
        assert!(probes(&settings) > 0);
        settings.check_accuracy = false;
        assert_eq!(probes(&settings), 0);
    }
}
