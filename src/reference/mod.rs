//! The CPU reference executor: the plan run in f64 with simple loops, one file per pass,
//! mirroring `shaders/`. Tests use it as the oracle; `--backend cpu` uses it where no adapter
//! exists. Beside it, `lanes` gathers the cosine-power levels that a GPU executor on a CPU
//! adapter has made on the host ([`host_level`]) in f32, eight taps at a time.

pub mod fixup;
pub mod gather;
pub mod lanes;
pub mod reduce;
pub mod sh;
pub mod weight;

use std::convert::Infallible;

use crate::exec::walk::{HostLevel, Passes};
use crate::exec::{Executor, Probe};
use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{average_faces, CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::geometry::region;
use crate::measure::seam::seam_stats;
use crate::plan::{LevelPlan, Pass, Plan, Source};
use crate::report::{LevelReport, Progress, TapCounts};
use crate::Result;

pub use gather::{Falloff, Moments, Walk};

/// The f64 CPU executor (`--backend cpu`): slow, exact, and the oracle of every GPU test.
#[derive(Clone, Copy, Debug)]
pub struct Reference {
    /// Which texels each gather visits: the cone regions (the product) or every texel.
    pub walk: Walk,
}

impl Default for Reference {
    fn default() -> Self {
        Reference {
            walk: Walk::Regions,
        }
    }
}

impl Executor for Reference {
    fn name(&self) -> String {
        "cpu reference (f64)".into()
    }

    fn runs_on_cpu(&self) -> bool {
        true
    }

    fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        crate::exec::check_base(base, plan)?;
        let mut passes = CpuPasses {
            walk: self.walk,
            tables: Vec::new(),
        };
        let Ok(result) = crate::exec::walk::walk(
            &mut passes,
            base,
            plan,
            &mut HostPyramid::default(),
            progress,
        );
        Ok(result)
    }

    fn probe(&self, base: &CubeLevel, probes: &[Probe]) -> Result<Vec<Vec<[f32; 3]>>> {
        self.probe_sharing(base, probes, &mut HostPyramid::default())
    }

    /// By moments from pyramid level k, the level and its moments read from `host`, as the
    /// GPU executor's probes read them (made there once, however many probes read them);
    /// each level's table made once.
    fn probe_sharing(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        host: &mut HostPyramid,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        crate::exec::check_level(base)?;
        for p in probes {
            crate::exec::check_probe(base, p)?;
        }
        let table = cube::texel_table(base.face_size);
        let mut tables = std::collections::BTreeMap::new();
        Ok(probes
            .iter()
            .map(|p| match p.level.source {
                Source::Pyramid(k) => {
                    let (level, moments) = host.level_and_moments(base, k);
                    let n = level.face_size;
                    let table = tables.entry(k).or_insert_with(|| cube::texel_table(n));
                    probe_level(level, table, Some(moments), p, self.walk)
                }
                _ => probe_level(base, &table, None, p, self.walk),
            })
            .collect())
    }

    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        crate::exec::check_sh_order(order)?;
        crate::exec::check_level(level)?;
        Ok(sh::project(level, order).radiance)
    }
}

/// One probe's texels gathered from `base` (whose table is `table`; by `moments`, its energy
/// moments, where the probe's level is a moments level), split across the cores.
fn probe_level(
    base: &CubeLevel,
    table: &[cube::TexelInfo],
    moments: Option<&[[f64; 4]]>,
    p: &Probe,
    walk: Walk,
) -> Vec<[f32; 3]> {
    let lp = p.level;
    let moments = moments.map(|texels| Moments {
        texels,
        lobe_integral: lp.lobe_integral,
    });
    let falloff = Falloff::new(lp);
    let cone = region::region_cone(lp.half_angle_rad, base.face_size);
    let mut out = vec![[0.0f32; 3]; p.texels.len()];
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let chunk = p.texels.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        for (texels, values) in p.texels.chunks(chunk).zip(out.chunks_mut(chunk)) {
            let (falloff, cone) = (&falloff, &cone);
            s.spawn(move || {
                for (&t, v) in texels.iter().zip(values) {
                    let axis = p.axis(t);
                    let (g, _) = gather::gather(
                        base,
                        table,
                        falloff,
                        cone,
                        lp.solid_angle_weighting,
                        moments,
                        axis,
                        walk,
                    );
                    *v = [g[0] as f32, g[1] as f32, g[2] as f32];
                }
            });
        }
    });
    out
}

/// Runs `plan` over `base` on the CPU. `progress` is told each finished level.
pub fn bake(
    base: &CubeLevel,
    plan: &Plan,
    walk: Walk,
    progress: &mut dyn FnMut(&LevelReport),
) -> (Cubemap, Vec<LevelReport>) {
    let mut passes = CpuPasses {
        walk,
        tables: Vec::new(),
    };
    let Ok(result) = crate::exec::walk::walk(
        &mut passes,
        base,
        plan,
        &mut HostPyramid::default(),
        &mut |p| {
            if let Progress::Level(l) = p {
                progress(l)
            }
        },
    );
    result
}

/// The f64 passes, with the normalizer tables they read, built once per face size.
struct CpuPasses {
    walk: Walk,
    tables: Vec<(u32, Vec<cube::TexelInfo>)>,
}

impl CpuPasses {
    fn table(&mut self, face_size: u32) -> &[cube::TexelInfo] {
        let at = match self.tables.iter().position(|(n, _)| *n == face_size) {
            Some(at) => at,
            None => {
                self.tables.push((face_size, cube::texel_table(face_size)));
                self.tables.len() - 1
            }
        };
        &self.tables[at].1
    }
}

impl Passes for CpuPasses {
    type Level = CubeLevel;
    type Moments = Vec<[f64; 4]>;
    type Error = Infallible;
    type Counts = TapCounts;

    fn upload(&mut self, base: &CubeLevel) -> Result<CubeLevel, Infallible> {
        Ok(base.clone())
    }

    fn copy(&mut self, base: &CubeLevel, _lp: &LevelPlan) -> Result<CubeLevel, Infallible> {
        Ok(base.clone())
    }

    fn reduce(&mut self, child: &CubeLevel, _child_size: u32) -> Result<CubeLevel, Infallible> {
        Ok(reduce::reduce(child))
    }

    fn moments_of_base(
        &mut self,
        base: &CubeLevel,
        size: u32,
    ) -> Result<Vec<[f64; 4]>, Infallible> {
        Ok(reduce::level_moments(base, self.table(size)))
    }

    fn level_one_moments(
        &mut self,
        base: &CubeLevel,
        size: u32,
    ) -> Result<Vec<[f64; 4]>, Infallible> {
        let own = reduce::level_moments(base, self.table(size));
        Ok(reduce::reduce_moments(&own, size))
    }

    fn reduce_moments(
        &mut self,
        child: &Vec<[f64; 4]>,
        child_size: u32,
    ) -> Result<Vec<[f64; 4]>, Infallible> {
        Ok(reduce::reduce_moments(child, child_size))
    }

    /// The moments themselves, as [`finish_moments`](Passes::finish_moments) leaves them.
    fn moment_taps_from_host(
        &mut self,
        moments: &[[f64; 4]],
        _size: u32,
    ) -> Result<Vec<[f64; 4]>, Infallible> {
        Ok(moments.to_vec())
    }

    /// The f64 gather computes each tap's centroid and spread from the moments themselves.
    fn finish_moments(
        &mut self,
        moments: &Vec<[f64; 4]>,
        _size: u32,
    ) -> Result<Vec<[f64; 4]>, Infallible> {
        Ok(moments.clone())
    }

    /// The f64 gather weighs each tap by its solid angle itself (`weight::texel_weight`), so the
    /// source is read as it is.
    fn weight(
        &mut self,
        raw: &CubeLevel,
        _size: u32,
        _solid_angle: bool,
    ) -> Result<CubeLevel, Infallible> {
        Ok(raw.clone())
    }

    fn gather(
        &mut self,
        lp: &LevelPlan,
        weighted: &CubeLevel,
        moments: Option<&Vec<[f64; 4]>>,
        _work: &mut dyn FnMut(f64),
    ) -> Result<(CubeLevel, TapCounts), Infallible> {
        let walk = self.walk;
        let table = self.table(weighted.face_size);
        Ok(filter_level_with(
            weighted,
            table,
            moments.map(|m| m.as_slice()),
            lp,
            walk,
        ))
    }

    fn counts(&mut self, counts: TapCounts) -> Result<TapCounts, Infallible> {
        Ok(counts)
    }

    fn fixup(&mut self, level: &mut CubeLevel, lp: &LevelPlan) -> Result<(), Infallible> {
        fixup::apply(level, &lp.fixup);
        Ok(())
    }

    fn read(&mut self, level: &CubeLevel, _size: u32) -> Result<CubeLevel, Infallible> {
        Ok(level.clone())
    }

    fn write(&mut self, level: &mut CubeLevel, texels: &CubeLevel) -> Result<(), Infallible> {
        level.clone_from(texels);
        Ok(())
    }
}

/// Level `lp` made whole on the host from `host`, the base's pyramid and moments made on the
/// host: its gather over its source (the base or a pyramid level; cosine power in f32 by
/// [`lanes`], 2.5–5× the f64 gather's speed, the other kernels in f64), then its passes after the
/// gather (upsampling, the edge fixup, face averaging), as this executor makes them. The
/// walk makes a level so where its executor hands it this ([`Passes::host_maker`]: lavapipe's
/// small levels, `gpu::GpuOptions::host_levels`), a
/// [`MakeHostLevel`](crate::exec::walk::MakeHostLevel).
///
/// Only for levels [`host_makeable`](crate::exec::walk::host_makeable): no copy, no split tail,
/// no patch, read by no later level.
pub fn host_level(base: &CubeLevel, host: &mut HostPyramid, lp: &LevelPlan) -> HostLevel {
    let (src, table, moments) = host_source(base, host, lp);
    let gathered = lp.gathered();
    let (mut texels, counts) = if lanes::applies(&gathered) {
        lanes::filter_level(src, table, moments.as_deref(), &gathered)
    } else {
        filter_level_with(src, table, moments.as_deref(), &gathered, Walk::Regions)
    };
    let mut seam_before = None;
    for pass in lp.passes() {
        match pass {
            Pass::Reduce(_) | Pass::Moments(_) | Pass::Weight | Pass::Gather => {}
            Pass::Upsample => texels = crate::geometry::upsample(&texels, lp.face_size),
            Pass::Fixup | Pass::AverageFaces => {
                seam_before.get_or_insert_with(|| seam_stats(&texels));
                if pass == Pass::Fixup {
                    fixup::apply(&mut texels, &lp.fixup);
                } else {
                    average_faces(&mut texels);
                }
            }
            Pass::Copy | Pass::Tail => {
                unreachable!("a copy or a split level is not made on the host")
            }
        }
    }
    (texels, counts, seam_before)
}

/// What level `lp` gathers from on the host, out of `host`, `base`'s pyramid made there: the
/// base or a pyramid level, its normalizer / solid-angle table, and its energy moments where
/// `lp` gathers by moments.
pub fn host_source<'a>(
    base: &'a CubeLevel,
    host: &'a mut HostPyramid,
    lp: &LevelPlan,
) -> (&'a CubeLevel, &'a [cube::TexelInfo], Option<Vec<[f64; 4]>>) {
    let p = match lp.source {
        Source::Base => 0,
        Source::Pyramid(p) => p,
        Source::Level(_) => unreachable!("a level read from another is not gathered on the host"),
    };
    let moments = lp.moments.then(|| host.moments(base, p).to_vec());
    let (level, table) = host.level_and_table(base, p);
    (level, table, moments)
}

/// One level's gather over every output texel (a patched level's listed tiles only, the rest
/// left zero), split across the machine's cores. A moments level (`LevelPlan::moments`) takes
/// `src`'s texels as points at their centres.
pub fn filter_level(
    src: &CubeLevel,
    table: &[cube::TexelInfo],
    lp: &LevelPlan,
    walk: Walk,
) -> (CubeLevel, TapCounts) {
    let own = lp.moments.then(|| reduce::level_moments(src, table));
    filter_level_with(src, table, own.as_deref(), lp, walk)
}

/// `filter_level` with the energy moments of `src` (a pyramid level) for a moments level.
pub fn filter_level_with(
    src: &CubeLevel,
    table: &[cube::TexelInfo],
    moments: Option<&[[f64; 4]]>,
    lp: &LevelPlan,
    walk: Walk,
) -> (CubeLevel, TapCounts) {
    let falloff = Falloff::new(lp);
    let moments = moments.filter(|_| lp.moments).map(|texels| Moments {
        texels,
        lobe_integral: lp.lobe_integral,
    });
    // A moments level tests each texel's centroid, over the regions of its centre: a centroid
    // inside the cone whose texel centre is not (or the other way round) sits at the rim, where
    // the lobe is at most ε of its peak; leaving it out changes no measured error.
    let cone = region::region_cone(lp.half_angle_rad, src.face_size);
    on_all_cores(lp, |axis| {
        let (v, counts) = gather::gather(
            src,
            table,
            &falloff,
            &cone,
            lp.solid_angle_weighting,
            moments,
            axis,
            walk,
        );
        ([v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32], counts)
    })
}

/// Level `lp`'s texels, each made by `texel` from its direction, split across the machine's
/// cores (a patched level's listed tiles only, the rest left zero), with their tap counts.
pub(crate) fn on_all_cores(
    lp: &LevelPlan,
    texel: impl Fn(glam::DVec3) -> ([f32; 4], TapCounts) + Sync,
) -> (CubeLevel, TapCounts) {
    let n = lp.face_size;
    let total = FACES * (n * n) as usize;
    let threads = std::thread::available_parallelism()
        .map(|t| t.get())
        .unwrap_or(1)
        .min(total.max(1));
    let chunk = total.div_ceil(threads);
    let mut texels = vec![[0.0f32; 4]; total];
    let mut counts = TapCounts::default();
    std::thread::scope(|s| {
        let handles: Vec<_> = texels
            .chunks_mut(chunk)
            .enumerate()
            .map(|(c, out)| {
                let texel = &texel;
                s.spawn(move || {
                    let mut counts = TapCounts::default();
                    for (k, o) in out.iter_mut().enumerate() {
                        let idx = c * chunk + k;
                        let face = idx / (n * n) as usize;
                        let rem = (idx % (n * n) as usize) as u32;
                        // A patched level gathers its listed tiles only.
                        if let Some(tiles) = &lp.tiles {
                            if !tiles.contains(n, face as u32, rem % n, rem / n) {
                                continue;
                            }
                        }
                        let axis = cube::output_direction(
                            face,
                            rem % n,
                            rem / n,
                            n,
                            lp.fixup.mode.direction_mode(),
                        );
                        let (value, c) = texel(axis);
                        counts += c;
                        *o = value;
                    }
                    counts
                })
            })
            .collect();
        for h in handles {
            counts += h.join().expect("reference gather thread panicked");
        }
    });
    (
        CubeLevel {
            face_size: n,
            texels,
        },
        counts,
    )
}
