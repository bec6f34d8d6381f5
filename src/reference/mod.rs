//! The CPU reference executor: the plan run in f64 with simple loops, one file per pass,
//! mirroring `shaders/`. Tests use it as the oracle; `--backend cpu` uses it where no adapter
//! exists.

pub mod fixup;
pub mod gather;
pub mod reduce;
pub mod sh;
pub mod weight;

use std::time::Instant;

use crate::exec::Executor;
use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::{CubeLevel, Cubemap};
use crate::geometry::region;
use crate::measure::seam;
use crate::plan::{LevelPlan, Plan, Source};
use crate::report::{LevelReport, TapCounts};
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

    fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        crate::exec::check_base(base, plan)?;
        Ok(bake(base, plan, self.walk, progress))
    }

    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        crate::exec::check_sh_order(order)?;
        Ok(sh::project(level, order).radiance)
    }
}

/// Runs `plan` over `base` on the CPU. `progress` is told each finished level.
pub fn bake(
    base: &CubeLevel,
    plan: &Plan,
    walk: Walk,
    progress: &mut dyn FnMut(&LevelReport),
) -> (Cubemap, Vec<LevelReport>) {
    let mut levels: Vec<CubeLevel> = Vec::with_capacity(plan.levels.len());
    let mut reports = Vec::with_capacity(plan.levels.len());
    let mut tables: Vec<(u32, Vec<cube::TexelInfo>)> = Vec::new();
    let depth = plan.levels.iter().filter_map(|l| match l.source {
        Source::Pyramid(p) => Some(p),
        _ => None,
    });
    let depth = depth.max().unwrap_or(0);
    let pyramid = reduce::pyramid(base, depth);
    let moments = if plan.levels.iter().any(|l| l.moments) {
        let table = cube::texel_table(base.face_size);
        let m = reduce::moments_pyramid(base, &table, depth);
        tables.push((base.face_size, table));
        m
    } else {
        Vec::new()
    };
    for lp in &plan.levels {
        let start = Instant::now();
        let src = match lp.source {
            Source::Base => base,
            Source::Level(k) => &levels[k as usize],
            Source::Pyramid(p) => &pyramid[p as usize],
        };
        if !tables.iter().any(|(n, _)| *n == src.face_size) {
            tables.push((src.face_size, cube::texel_table(src.face_size)));
        }
        let table = &tables
            .iter()
            .find(|(n, _)| *n == src.face_size)
            .expect("table built above")
            .1;
        let (mut out, counts) = if lp.copy_source {
            (src.clone(), TapCounts::default())
        } else {
            let m = match lp.source {
                Source::Pyramid(p) if lp.moments => Some(moments[p as usize].as_slice()),
                _ => None,
            };
            filter_level_with(src, table, m, lp, walk)
        };
        let seam_before =
            (lp.fixup.mode.is_edge_pass() || lp.average_faces).then(|| seam::seam_stats(&out));
        fixup::apply(&mut out, &lp.fixup);
        if lp.average_faces {
            crate::geometry::cubemap::average_faces(&mut out);
        }
        let mut report = LevelReport::new(lp, counts, start.elapsed().as_secs_f64() * 1e3);
        report.seam_before = seam_before;
        report.seam_after = Some(seam::seam_stats(&out));
        progress(&report);
        reports.push(report);
        levels.push(out);
    }
    (Cubemap { levels }, reports)
}

/// One level's gather over every output texel, split across the machine's cores. A moments
/// level (`LevelPlan::moments`) takes `src`'s texels as points at their centres.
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
    let n = lp.face_size;
    let falloff = Falloff::new(lp);
    let moments = moments.filter(|_| lp.moments).map(|texels| Moments {
        texels,
        lobe_integral: lp.lobe_integral,
    });
    // A moments level tests each texel's centroid, over the regions of its centre: a centroid
    // inside the cone whose texel centre is not (or the other way round) sits at the rim, where
    // the lobe is at most ε of its peak; leaving it out changes no measured error.
    let cone = region::region_cone(lp.half_angle_rad, src.face_size);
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
                let falloff = &falloff;
                let cone = &cone;
                s.spawn(move || {
                    let mut counts = TapCounts::default();
                    for (k, o) in out.iter_mut().enumerate() {
                        let idx = c * chunk + k;
                        let face = idx / (n * n) as usize;
                        let rem = (idx % (n * n) as usize) as u32;
                        let axis = cube::output_direction(
                            face,
                            rem % n,
                            rem / n,
                            n,
                            lp.fixup.mode.direction_mode(),
                        );
                        let (v, c2) = gather::gather(
                            src,
                            table,
                            falloff,
                            cone,
                            lp.solid_angle_weighting,
                            moments,
                            axis,
                            walk,
                        );
                        counts += c2;
                        *o = [v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32];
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
