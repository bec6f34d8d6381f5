//! The one interface both executors implement: run a plan over a base cube, level by level, and
//! project a cube onto spherical harmonics. Defined here, low in the house, so that the job
//! layer, the pictures and an engine drive either executor alike, and neither executor knows
//! the other: `gpu::GpuExecutor` (wgpu, f32) and `reference::Reference` (f64 loops, the oracle).

pub mod walk;

use crate::geometry::pyramid::HostPyramid;
use crate::io;
use crate::plan::Plan;
use crate::report::{LevelReport, Progress};
use crate::{CubeLevel, Cubemap, Error, Result};

/// Runs plans. Implementations check what they are given ([`check_base`]) before any work.
pub trait Executor {
    /// Which executor this is, for reports: "cpu reference (f64)" or the adapter's name.
    fn name(&self) -> String;

    /// Builds what `plan` will need ahead of a timed bake (pipelines, tables). Optional: a bake
    /// builds what is missing itself.
    fn prepare(&self, _plan: &Plan) -> Result<()> {
        Ok(())
    }

    /// Builds what a job will run besides its plan's passes ([`Also`]: the irradiance cube's),
    /// as [`prepare`](Self::prepare) does for a plan. Optional, as that is.
    fn prepare_also(&self, _also: &Also) -> Result<()> {
        Ok(())
    }

    /// Writes what later runs reuse (the GPU executor's pipeline cache) where it changed. Its
    /// drop does too; a process about to exit may call this and skip the drop (the CLI does:
    /// a lavapipe device took 5–11 ms to tear down).
    fn save_caches(&self) {}

    /// Whether the bake runs on the host's own memory and cores (the f64 reference), which the
    /// job layer's host-memory plan counts.
    fn runs_on_cpu(&self) -> bool {
        false
    }

    /// The most device memory this executor's allocations have held so far, bytes, where the
    /// device reports it (sampled at each pass's allocations).
    fn device_memory_peak(&self) -> Option<u64> {
        None
    }

    /// The most device memory the device's allocator reserved for them so far (its memory
    /// blocks, used or not), bytes, where the device reports it.
    fn device_memory_reserved_peak(&self) -> Option<u64> {
        None
    }

    /// Whether the device's buffers live in host memory (a CPU adapter such as lavapipe), so
    /// that the host-memory plan counts them too.
    fn device_memory_is_host(&self) -> bool {
        false
    }

    /// Fails, before any pixel work, where `plan` cannot run here (the memory it needs against
    /// the device's limits). A bake checks this itself.
    fn check_plan(&self, _plan: &Plan) -> Result<()> {
        Ok(())
    }

    /// Runs `plan` over `base`; `progress` hears each finished level.
    fn bake(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(&LevelReport),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        self.bake_with_progress(base, plan, &mut |p| {
            if let Progress::Level(l) = p {
                progress(l)
            }
        })
    }

    /// [`bake`](Self::bake), hearing also how far each level's gather is ([`Progress::Work`]).
    fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)>;

    /// [`bake_with_progress`](Self::bake_with_progress), sharing `host` with the caller's
    /// other bakes and probes of `base`: what was made on the host of its pyramid and moments,
    /// which an executor that makes its sources there reads and adds to (the GPU executor on
    /// a CPU adapter); others ignore it.
    fn bake_sharing(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        host: &mut HostPyramid,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        let _ = host;
        self.bake_with_progress(base, plan, progress)
    }

    /// [`probe`](Self::probe), sharing `host` as [`bake_sharing`](Self::bake_sharing) does:
    /// the references by moments read their pyramid level and its moments from it.
    fn probe_sharing(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        host: &mut HostPyramid,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        let _ = host;
        self.probe(base, probes)
    }

    /// The exact values of listed texels: per [`Probe`], its level gathered from `base` at its
    /// texels (RGB, in the order listed). What the accuracy check compares a baked level with;
    /// each probe's level gathers from the base, or by moments from a pyramid level of it (the
    /// check's reference for a level baked from a far coarser one's moments: `job::two_level`)
    /// as a bake would gather it there.
    fn probe(&self, base: &CubeLevel, probes: &[Probe]) -> Result<Vec<Vec<[f32; 3]>>>;

    /// Radiance SH coefficients L_lm of `level` up to `order` (RGB, index l² + l + m; the
    /// convention of `geometry::sh`).
    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>>;
}

/// What a job will run besides its plan's passes, for [`Executor::prepare_also`]: the passes
/// of other plans, probes of levels, and an SH projection (`job::irradiance`'s).
#[derive(Clone, Copy, Debug, Default)]
pub struct Also<'a> {
    /// Plans to be baked besides the job's own.
    pub plans: &'a [Plan],
    /// Levels to be probed ([`Executor::probe`]).
    pub probes: &'a [crate::plan::LevelPlan],
    /// An SH projection of a cube of this face size to this order ([`Executor::project_sh`]).
    pub sh: Option<(u32, u32)>,
}

/// Texels of one level to gather exactly ([`Executor::probe`]).
#[derive(Clone, Copy, Debug)]
pub struct Probe<'a> {
    /// The level, as gathered from the base (`Source::Base`), or by moments from a pyramid
    /// level of it (`Source::Pyramid`, `moments`).
    pub level: &'a crate::plan::LevelPlan,
    /// Its texels, as indices face·N² + y·N + x.
    pub texels: &'a [u32],
}

impl Probe<'_> {
    /// The direction listed texel `t` (an index of [`texels`](Self::texels)' kind) is
    /// filtered for: the level's output direction there (`probe_point` in gather.wgsl).
    pub fn axis(&self, t: u32) -> glam::DVec3 {
        let lp = self.level;
        let n = lp.face_size;
        let (face, rem) = ((t / (n * n)) as usize, t % (n * n));
        let mode = lp.fixup.mode.direction_mode();
        crate::geometry::cube::output_direction(face, rem % n, rem / n, n, mode)
    }
}

/// Checks a probe before any work: the level gathers from the base, or by moments from a
/// pyramid level of it ([`Executor::probe`]), and every texel exists.
pub fn check_probe(base: &CubeLevel, probe: &Probe) -> Result<()> {
    let lp = probe.level;
    let from = match lp.source {
        crate::plan::Source::Base if !lp.moments => Some(0),
        crate::plan::Source::Pyramid(k) if lp.moments && (1..32).contains(&k) => Some(k),
        _ => None,
    };
    // A pyramid level k of the base halves it k times, each an even size.
    let halves =
        |k: u32| base.face_size.is_multiple_of(1 << k) && lp.source_size == base.face_size >> k;
    if !from.is_some_and(halves) {
        return Err(Error::InvalidInput(format!(
            "level {} probes a base of {}² faces but gathers from {:?} ({}²{}): a probe gathers from the base, or by moments from a pyramid level of it",
            lp.level,
            base.face_size,
            lp.source,
            lp.source_size,
            if lp.moments { ", by moments" } else { "" }
        )));
    }
    let count = (crate::geometry::cube::FACES as u64) * (lp.face_size as u64).pow(2);
    if let Some(t) = probe.texels.iter().find(|&&t| t as u64 >= count) {
        return Err(Error::InvalidInput(format!(
            "texel {t} is outside level {} ({count} texels)",
            lp.level
        )));
    }
    Ok(())
}

/// Checks that `base` is what `plan` was made for: a whole cube of the plan's face size, every
/// RGB value finite, non-negative and at most [`io::MAX_VALUE`] (what `io::sanitize` makes of
/// any input; the shaders assume it, and one NaN or negative texel would spread into every
/// level), and every patched level's tiles valid.
pub fn check_base(base: &CubeLevel, plan: &Plan) -> Result<()> {
    check_size(base)?;
    if base.face_size != plan.base_size {
        return Err(Error::InvalidInput(format!(
            "the plan was made for {}² faces but the cube has {}² faces: make the plan with Plan::new(cube.face_size, …)",
            plan.base_size, base.face_size
        )));
    }
    for lp in &plan.levels {
        check_tiles(lp)?;
    }
    check_values(base)
}

/// Checks a patched level's tiles (`LevelPlan::tiles`): a side of at least one texel, listed
/// once each in increasing order, each on the level's faces, and a level whose passes are its
/// gather alone (an edge fixup, upsampling or cmft's mean of six would read the texels left
/// out).
fn check_tiles(lp: &crate::plan::LevelPlan) -> Result<()> {
    let Some(tiles) = &lp.tiles else {
        return Ok(());
    };
    let bad = |why: String| {
        Err(Error::InvalidInput(format!(
            "level {} lists tiles to gather, but {why}",
            lp.level
        )))
    };
    if tiles.size == 0 {
        return bad("their side is 0".into());
    }
    let count = crate::geometry::cube::FACES as u64 * (tiles.per_side(lp.face_size) as u64).pow(2);
    if !tiles.list.windows(2).all(|w| w[0] < w[1]) {
        return bad("they are not listed once each in increasing order".into());
    }
    if let Some(&t) = tiles.list.iter().find(|&&t| t as u64 >= count) {
        return bad(format!("tile {t} is outside its {count} tiles"));
    }
    if !lp.is_gather_alone() {
        return bad("its passes are more than a gather (a copy, upsampling, an edge fixup or the mean of six), which would read the texels left out".into());
    }
    Ok(())
}

/// Checks that `level` is a whole cube (6·N² texels, N ≥ 1) whose RGB values are finite,
/// non-negative and at most [`io::MAX_VALUE`].
pub fn check_level(level: &CubeLevel) -> Result<()> {
    check_size(level)?;
    check_values(level)
}

fn check_size(level: &CubeLevel) -> Result<()> {
    let want = crate::geometry::cube::FACES * (level.face_size as usize).pow(2);
    if level.face_size == 0 || level.texels.len() != want {
        return Err(Error::InvalidInput(format!(
            "a {0}² cube holds {want} texels (6·{0}²), but this one has {1}",
            level.face_size,
            level.texels.len()
        )));
    }
    Ok(())
}

/// Fails on the first texel whose RGB is not finite, negative or above [`io::MAX_VALUE`],
/// naming it and counting the others.
fn check_values(level: &CubeLevel) -> Result<()> {
    let bad = |v: f32| !(0.0..=io::MAX_VALUE).contains(&v);
    let mut count = 0usize;
    let mut first = None;
    for (i, t) in level.texels.iter().enumerate() {
        if t[..3].iter().any(|&v| bad(v)) {
            count += 1;
            first.get_or_insert((i, *t));
        }
    }
    match first {
        None => Ok(()),
        Some((i, t)) => {
            let n2 = (level.face_size as usize).pow(2);
            let (face, rem) = (i / n2, i % n2);
            let n = level.face_size as usize;
            Err(Error::InvalidInput(format!(
                "{count} texels hold NaN, infinite, negative or values above {:e} (first: face {} x {} y {} = {:?}): sanitize the cube first (cubefilter::io::sanitize, or job::bake_faces, which does)",
                io::MAX_VALUE,
                crate::geometry::cube::FACE_NAMES[face],
                rem % n,
                rem / n,
                &t[..3]
            )))
        }
    }
}

/// Checks an SH order before any work: at most `geometry::sh::MAX_ORDER`.
pub fn check_sh_order(order: u32) -> Result<()> {
    let max = crate::geometry::sh::MAX_ORDER;
    if order > max {
        return Err(Error::Settings(format!(
            "SH order {order} is not supported (at most {max}: {} coefficients)",
            crate::geometry::sh::coefficient_count(max)
        )));
    }
    Ok(())
}
