//! The one walk over a plan that both executors share: per level, its passes in order
//! (`LevelPlan::passes`), the intermediates they make kept and made once (pyramid levels,
//! moments, weighted sources, chain levels a later level reads), the seam metric before and
//! after the passes that change seams, and the level's report. An executor supplies the
//! passes themselves ([`Passes`]) on its own representation of a level.

use std::collections::HashMap;
use std::time::Instant;

use crate::geometry::cubemap::{average_faces, CubeLevel, Cubemap};
use crate::geometry::pyramid::HostPyramid;
use crate::measure::seam::{seam_stats, SeamStats};
use crate::plan::{LevelPlan, Pass, Plan, Source};
use crate::report::{LevelReport, Progress, TapCounts};

/// The passes of one executor. Each method is one WGSL pass (or its f64 mirror); sizes are
/// face sizes.
pub trait Passes {
    /// A cube level as the executor holds it (a device buffer, texels in memory).
    type Level;
    /// Energy moments of a level (Σ L·Ω·d, Σ L·Ω per texel), or what a gather reads of them.
    type Moments;
    /// What a pass can fail with ([`crate::Error`] on the GPU, none on the CPU).
    type Error;
    /// A gather's tap counts as it returns them: known, or to be read with the level's texels
    /// ([`counts`](Passes::counts)).
    type Counts;

    /// The base, as the executor holds levels.
    fn upload(&mut self, base: &CubeLevel) -> Result<Self::Level, Self::Error>;
    /// Level `lp` as a copy of the base.
    fn copy(&mut self, base: &CubeLevel, lp: &LevelPlan) -> Result<Self::Level, Self::Error>;
    /// One pyramid step: `child` (even face size `child_size`) halved.
    fn reduce(&mut self, child: &Self::Level, child_size: u32) -> Result<Self::Level, Self::Error>;
    /// Energy moments of the base texels themselves (read only where a level gathers pyramid
    /// level 0 by moments).
    fn moments_of_base(
        &mut self,
        base: &Self::Level,
        size: u32,
    ) -> Result<Self::Moments, Self::Error>;
    /// Moments of pyramid level 1, the sums of the base texels' own (even face size `size`):
    /// [`moments_of_base`](Passes::moments_of_base) then
    /// [`reduce_moments`](Passes::reduce_moments), without keeping the base's.
    fn level_one_moments(
        &mut self,
        base: &Self::Level,
        size: u32,
    ) -> Result<Self::Moments, Self::Error>;
    /// Moments of the next pyramid level from its children's.
    fn reduce_moments(
        &mut self,
        child: &Self::Moments,
        child_size: u32,
    ) -> Result<Self::Moments, Self::Error>;
    /// What a moments gather reads of a pyramid level's moments.
    fn finish_moments(
        &mut self,
        moments: &Self::Moments,
        size: u32,
    ) -> Result<Self::Moments, Self::Error>;
    /// A source as the gather reads it (weight.wgsl: weighted by its texels' solid angles).
    fn weight(
        &mut self,
        raw: &Self::Level,
        size: u32,
        solid_angle: bool,
    ) -> Result<Self::Level, Self::Error>;
    /// The gather of level `lp` over its weighted source; `work` hears the fraction done. The
    /// executor may return before the level is made (the GPU's queue runs it), so that the
    /// walk can make the next level's sources and hand the device its gather meanwhile: the
    /// level is made by the time it is read.
    fn gather(
        &mut self,
        lp: &LevelPlan,
        weighted: &Self::Level,
        moments: Option<&Self::Moments>,
        work: &mut dyn FnMut(f64),
    ) -> Result<(Self::Level, Self::Counts), Self::Error>;
    /// A gather's tap counts (read once its level is made).
    fn counts(&mut self, counts: Self::Counts) -> Result<TapCounts, Self::Error>;
    /// The edge fixup of level `lp`, in place.
    fn fixup(&mut self, level: &mut Self::Level, lp: &LevelPlan) -> Result<(), Self::Error>;
    /// The level's texels.
    fn read(&mut self, level: &Self::Level, size: u32) -> Result<CubeLevel, Self::Error>;
    /// Replaces the level's texels.
    fn write(&mut self, level: &mut Self::Level, texels: &CubeLevel) -> Result<(), Self::Error>;
    /// How the gather of `lp` was scheduled, for the report (`None` where there is no choice).
    fn schedule_name(&self, _lp: &LevelPlan) -> Option<&'static str> {
        None
    }
    /// The device's own time for the gathers since this was last asked, milliseconds, where
    /// the executor measures it (GPU timestamp queries); `None` elsewhere.
    fn take_device_milliseconds(&mut self) -> Option<f64> {
        None
    }
    /// What makes level `lp` whole on the host, where the walk is to make it so rather than
    /// by these passes: the GPU executor on a CPU adapter hands over the reference's
    /// (`gpu::GpuOptions::host_levels`) for a plan's small levels where that leaves a pipeline
    /// unbuilt (`gpu::prepare::host_levels`). Only for levels [`host_makeable`].
    fn host_maker(&self, _lp: &LevelPlan) -> Option<MakeHostLevel> {
        None
    }
    /// Whether the sources a gather reads from the base or its pyramid, and their moments, are
    /// better made on the host from the base's texels (the pyramid and the moments by
    /// `geometry::pyramid`, in f64) and handed over ready
    /// ([`weighted_from_host`](Passes::weighted_from_host),
    /// [`moment_taps_from_host`](Passes::moment_taps_from_host)) than made by this executor's
    /// own reduce, moments and weight passes: the GPU executor on a CPU adapter, whose device
    /// is the host's cores.
    fn sources_on_host(&self) -> bool {
        false
    }
    /// What a moments gather reads of a pyramid level of face size `size`, from its texels'
    /// energy moments (Σ L·Ω·d, Σ L·Ω) made on the host in f64
    /// (`geometry::pyramid::base_moments`): as [`finish_moments`](Passes::finish_moments)
    /// makes it from the executor's own.
    fn moment_taps_from_host(
        &mut self,
        moments: &[[f64; 4]],
        size: u32,
    ) -> Result<Self::Moments, Self::Error>;
    /// `level` (made on the host) as a gather reads it: weighted by its texels' solid angles
    /// where `solid_angle`, as [`weight`](Passes::weight) weighs it.
    fn weighted_from_host(
        &mut self,
        level: &CubeLevel,
        solid_angle: bool,
    ) -> Result<Self::Level, Self::Error> {
        let raw = self.upload(level)?;
        self.weight(&raw, level.face_size, solid_angle)
    }
}

/// The intermediates a walk keeps.
struct Kept<'b, P: Passes> {
    /// The base's texels.
    texels: &'b CubeLevel,
    /// The base's pyramid and moments made on the host, where the executor takes its sources
    /// so ([`Passes::sources_on_host`]): the caller's, shared with its other bakes and probes.
    host: &'b mut HostPyramid,
    /// The base as the executor holds it, uploaded when a pass first reads it (none does where
    /// the executor makes its sources on the host).
    base: Option<P::Level>,
    base_size: u32,
    /// Pyramid levels 1, 2, … as far as made (level 0 is the base).
    pyramid: Vec<P::Level>,
    /// Moments of pyramid levels 1, 2, … as far as made (the base's own only where pyramid
    /// level 0 is gathered by moments).
    moments: Vec<P::Moments>,
    /// The base texels' own moments, made only where pyramid level 0 is gathered by moments.
    base_moments: Option<P::Moments>,
    /// What moments gathers read, by pyramid level.
    moment_taps: HashMap<u32, P::Moments>,
    /// Weighted sources, made once each.
    weighted: HashMap<Source, P::Level>,
    /// Output levels a later level gathers from (CubeMapGen's chain), by level.
    outputs: HashMap<u32, P::Level>,
}

impl<P: Passes> Kept<'_, P> {
    /// Uploads the base where no pass has yet (then `pyramid_level(0)` holds it).
    fn upload_base(&mut self, passes: &mut P) -> Result<(), P::Error> {
        if self.base.is_none() {
            self.base = Some(passes.upload(self.texels)?);
        }
        Ok(())
    }

    fn pyramid_level(&self, p: u32) -> &P::Level {
        if p == 0 {
            self.base
                .as_ref()
                .expect("the base is uploaded before it is read")
        } else {
            &self.pyramid[p as usize - 1]
        }
    }

    fn reduce_to(&mut self, passes: &mut P, p: u32) -> Result<(), P::Error> {
        if passes.sources_on_host() {
            // Made on the host as the weighted sources need them (`weight`).
            return Ok(());
        }
        self.upload_base(passes)?;
        while (self.pyramid.len() as u32) < p {
            let k = self.pyramid.len() as u32;
            let next = passes.reduce(self.pyramid_level(k), self.base_size >> k)?;
            self.pyramid.push(next);
        }
        Ok(())
    }

    fn moments_to(&mut self, passes: &mut P, p: u32) -> Result<(), P::Error> {
        if passes.sources_on_host() {
            if !self.moment_taps.contains_key(&p) {
                let size = self.base_size >> p;
                let taps = passes.moment_taps_from_host(self.host.moments(self.texels, p), size);
                self.moment_taps.insert(p, taps?);
            }
            return Ok(());
        }
        if self.base_moments.is_none() && (p == 0 || self.moments.is_empty()) {
            self.upload_base(passes)?;
        }
        if p == 0 && self.base_moments.is_none() {
            let m = passes.moments_of_base(self.pyramid_level(0), self.base_size)?;
            self.base_moments = Some(m);
        }
        if p > 0 && self.moments.is_empty() {
            let m = passes.level_one_moments(self.pyramid_level(0), self.base_size)?;
            self.moments.push(m);
        }
        // Level k's moments are `moments[k − 1]`.
        while (self.moments.len() as u32) < p {
            let k = self.moments.len() as u32;
            let next = passes.reduce_moments(&self.moments[k as usize - 1], self.base_size >> k)?;
            self.moments.push(next);
        }
        if !self.moment_taps.contains_key(&p) {
            let moments = match p {
                0 => self.base_moments.as_ref(),
                p => self.moments.get(p as usize - 1),
            };
            let moments = moments.expect("a level's moments are made before their taps");
            let taps = passes.finish_moments(moments, self.base_size >> p)?;
            self.moment_taps.insert(p, taps);
        }
        Ok(())
    }

    fn weight(&mut self, passes: &mut P, lp: &LevelPlan) -> Result<(), P::Error> {
        if self.weighted.contains_key(&lp.source) {
            return Ok(());
        }
        let solid_angle = lp.solid_angle_weighting;
        // The base is pyramid level 0.
        let w = match lp.source {
            Source::Level(k) => passes.weight(&self.outputs[&k], lp.source_size, solid_angle)?,
            Source::Base => self.weighted_pyramid_level(passes, 0, solid_angle)?,
            Source::Pyramid(p) => self.weighted_pyramid_level(passes, p, solid_angle)?,
        };
        self.weighted.insert(lp.source, w);
        Ok(())
    }

    /// Pyramid level `p` weighted: made on the host where the executor takes its sources so,
    /// else by its own passes (the reductions to `p` already made).
    fn weighted_pyramid_level(
        &mut self,
        passes: &mut P,
        p: u32,
        solid_angle: bool,
    ) -> Result<P::Level, P::Error> {
        if passes.sources_on_host() {
            return passes.weighted_from_host(self.host.level(self.texels, p), solid_angle);
        }
        self.upload_base(passes)?;
        passes.weight(self.pyramid_level(p), self.base_size >> p, solid_angle)
    }
}

/// Runs `plan` over `base` with `passes`; `progress` hears each level's work and its end.
/// `host` holds what was made on the host of `base`'s pyramid (by the caller's other bakes and
/// probes of it), and gets what this walk makes there.
///
/// Each level's passes run up to its gather (`start_level`); its texels are read, and the
/// passes after the gather run (`finish_level`), once the next level's gather is handed to
/// the executor: a GPU then gathers the next level while the host reads, upsamples and
/// measures this one (a level that gathers from the one before it, CubeMapGen's chain, waits
/// for it to be finished first).
pub fn walk<P: Passes>(
    passes: &mut P,
    base: &CubeLevel,
    plan: &Plan,
    host: &mut HostPyramid,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Cubemap, Vec<LevelReport>), P::Error> {
    let mut kept = Kept::<P> {
        texels: base,
        host,
        base: None,
        base_size: base.face_size,
        pyramid: Vec::new(),
        moments: Vec::new(),
        base_moments: None,
        moment_taps: HashMap::new(),
        weighted: HashMap::new(),
        outputs: HashMap::new(),
    };
    let mut done = Finished {
        levels: Vec::with_capacity(plan.levels.len()),
        reports: Vec::with_capacity(plan.levels.len()),
    };
    let mut started: Option<Started<P>> = None;
    for lp in &plan.levels {
        if let Some(s) = started.take_if(|s| lp.source == Source::Level(s.lp.level)) {
            finish_level(passes, &mut kept, s, progress, &mut done)?;
        }
        if let Some(make) = passes.host_maker(lp) {
            // Made while the device gathers the level before it, which is finished first.
            let start = Instant::now();
            let made = make(kept.texels, kept.host, lp);
            let spent = start.elapsed();
            if let Some(s) = started.take() {
                finish_level(passes, &mut kept, s, progress, &mut done)?;
            }
            finish_host_level(lp, made, spent, progress, &mut done);
            continue;
        }
        let kept_for_later = read_later(plan, lp);
        let next = start_level(passes, &mut kept, lp, kept_for_later, progress)?;
        if let Some(s) = started.replace(next) {
            finish_level(passes, &mut kept, s, progress, &mut done)?;
        }
    }
    if let Some(s) = started {
        finish_level(passes, &mut kept, s, progress, &mut done)?;
    }
    Ok((
        Cubemap {
            levels: done.levels,
        },
        done.reports,
    ))
}

/// The levels finished so far, in order, and their reports.
struct Finished {
    levels: Vec<CubeLevel>,
    reports: Vec<LevelReport>,
}

impl Finished {
    /// Adds a level and its report, with the seam metric of its texels as made; `progress`
    /// hears the report.
    fn push(
        &mut self,
        mut report: LevelReport,
        texels: CubeLevel,
        progress: &mut dyn FnMut(Progress),
    ) {
        report.seam_after = Some(seam_stats(&texels));
        progress(Progress::Level(&report));
        self.reports.push(report);
        self.levels.push(texels);
    }
}

/// A level whose passes have run up to its gather (handed to the executor, perhaps not yet
/// made), and what they made.
struct Started<'p, P: Passes> {
    lp: &'p LevelPlan,
    kept_for_later: bool,
    /// The first of its passes not run yet.
    next_pass: usize,
    state: LevelState<P>,
    /// Time the walk spent on the level so far.
    spent: std::time::Duration,
}

/// What a level's passes have made so far.
struct LevelState<P: Passes> {
    /// The level as the executor holds it (none for a copy of the base that nothing changes
    /// or reads again, nor once a last pass made it on the host).
    level: Option<P::Level>,
    /// Its texels, where a pass made them on the host.
    texels: Option<CubeLevel>,
    /// The gathers' tap counts (the core's and a split level's tail's).
    counts: Vec<P::Counts>,
    /// The seam metric before the first pass that changed the seams.
    seam_before: Option<SeamStats>,
}

/// Runs `lp`'s passes up to and including its gather: those that do not need its texels.
fn start_level<'p, P: Passes>(
    passes: &mut P,
    kept: &mut Kept<P>,
    lp: &'p LevelPlan,
    kept_for_later: bool,
    progress: &mut dyn FnMut(Progress),
) -> Result<Started<'p, P>, P::Error> {
    let start = Instant::now();
    let before_texels = |p: &Pass| {
        matches!(
            p,
            Pass::Reduce(_) | Pass::Moments(_) | Pass::Weight | Pass::Copy | Pass::Gather
        )
    };
    let all = lp.passes();
    let next_pass = all
        .iter()
        .position(|p| !before_texels(p))
        .unwrap_or(all.len());
    let mut state = LevelState {
        level: None,
        texels: None,
        counts: Vec::new(),
        seam_before: None,
    };
    let level = (lp, kept_for_later);
    run_passes(passes, kept, level, 0..next_pass, &mut state, progress)?;
    Ok(Started {
        lp,
        kept_for_later,
        next_pass,
        state,
        spent: start.elapsed(),
    })
}

/// Runs the rest of a started level's passes, reads it, and reports it (`progress` hears it).
fn finish_level<P: Passes>(
    passes: &mut P,
    kept: &mut Kept<P>,
    started: Started<P>,
    progress: &mut dyn FnMut(Progress),
    done: &mut Finished,
) -> Result<(), P::Error> {
    let start = Instant::now();
    let Started {
        lp,
        kept_for_later,
        next_pass,
        mut state,
        spent,
    } = started;
    let rest = next_pass..lp.passes().len();
    run_passes(
        passes,
        kept,
        (lp, kept_for_later),
        rest,
        &mut state,
        progress,
    )?;
    let texels = match state.texels.take() {
        Some(t) => t,
        None => passes.read(
            state
                .level
                .as_ref()
                .expect("every level is gathered or copied"),
            lp.face_size,
        )?,
    };
    let mut counts = TapCounts::default();
    for c in state.counts {
        counts += passes.counts(c)?;
    }
    let ms = (spent + start.elapsed()).as_secs_f64() * 1e3;
    let mut report = LevelReport::new(lp, counts, ms);
    report.device_milliseconds = passes.take_device_milliseconds();
    if !lp.copy_source {
        report.schedule = passes.schedule_name(&lp.gathered());
    }
    report.seam_before = state.seam_before;
    done.push(report, texels, progress);
    // Keep a level only if a later level gathers from it.
    if let (true, Some(level)) = (kept_for_later, state.level) {
        kept.outputs.insert(lp.level, level);
    }
    Ok(())
}

/// A level made whole on the host ([`MakeHostLevel`]): its texels, its gather's tap counts,
/// and the seam metric before the first pass that changed the seams.
pub type HostLevel = (CubeLevel, TapCounts, Option<SeamStats>);

/// Makes level `lp` of a bake whole on the host from the base and its pyramid made there
/// (`reference::host_level`: cosine power in f32, eight taps at a time; other kernels in f64).
pub type MakeHostLevel = fn(&CubeLevel, &mut HostPyramid, &LevelPlan) -> HostLevel;

/// Whether level `lp` of `plan` can be made whole on the host ([`MakeHostLevel`]): gathered
/// from the base or a pyramid level, and not a copy, a split level, a patch, nor the source of
/// a later level.
pub fn host_makeable(plan: &Plan, lp: &LevelPlan) -> bool {
    matches!(lp.source, Source::Base | Source::Pyramid(_))
        && !lp.copy_source
        && lp.tiles.is_none()
        && !lp.passes().contains(&Pass::Tail)
        && !read_later(plan, lp)
}

/// Whether a later level of `plan` gathers from level `lp` (CubeMapGen's chain).
fn read_later(plan: &Plan, lp: &LevelPlan) -> bool {
    plan.levels
        .iter()
        .any(|l| l.source == Source::Level(lp.level))
}

/// Reports a level made on the host (`progress` hears it) and adds it to `done`.
fn finish_host_level(
    lp: &LevelPlan,
    (texels, counts, seam_before): HostLevel,
    spent: std::time::Duration,
    progress: &mut dyn FnMut(Progress),
    done: &mut Finished,
) {
    progress(Progress::Work {
        level: lp.level,
        fraction: 1.0,
    });
    let mut report = LevelReport::new(lp, counts, spent.as_secs_f64() * 1e3);
    report.schedule = Some("host");
    report.seam_before = seam_before;
    done.push(report, texels, progress);
}

/// Passes `range` of `level` (its plan, and whether a later level gathers from it) on what
/// its passes before made (`state`), `progress` hearing their work.
fn run_passes<P: Passes>(
    passes: &mut P,
    kept: &mut Kept<P>,
    (lp, kept_for_later): (&LevelPlan, bool),
    range: std::ops::Range<usize>,
    state: &mut LevelState<P>,
    progress: &mut dyn FnMut(Progress),
) -> Result<(), P::Error> {
    let all = lp.passes();
    let only = all.len() == 1;
    let mut work = |fraction| {
        progress(Progress::Work {
            level: lp.level,
            fraction,
        })
    };
    for &pass in &all[range] {
        let level = (lp, kept_for_later, only);
        run_pass(passes, kept, level, pass, state, &mut work)?;
    }
    Ok(())
}

/// One pass of `level` (its plan, whether a later level gathers from it, and whether this is
/// its one pass), on what its passes before made (`state`).
fn run_pass<P: Passes>(
    passes: &mut P,
    kept: &mut Kept<P>,
    (lp, kept_for_later, only): (&LevelPlan, bool, bool),
    pass: Pass,
    state: &mut LevelState<P>,
    work: &mut dyn FnMut(f64),
) -> Result<(), P::Error> {
    let (n, base) = (lp.face_size, kept.texels);
    match pass {
        Pass::Reduce(p) => kept.reduce_to(passes, p)?,
        Pass::Moments(p) => kept.moments_to(passes, p)?,
        Pass::Weight => kept.weight(passes, lp)?,
        // A copy that no later pass changes and no later level reads is the base itself:
        // no upload, no readback (a 4096² level 0 is 1.5 GiB each way).
        Pass::Copy if !kept_for_later && only => state.texels = Some(base.clone()),
        Pass::Copy => state.level = Some(passes.copy(base, lp)?),
        Pass::Gather => {
            let moments = match lp.source {
                Source::Pyramid(p) if lp.moments => kept.moment_taps.get(&p),
                _ => None,
            };
            let gathered = lp.gathered();
            // A split level's core is its taps' share of the level's work.
            let share = gathered.level_taps() / lp.level_taps();
            let work = &mut |f: f64| work(f * share);
            let (l, c) = passes.gather(&gathered, &kept.weighted[&lp.source], moments, work)?;
            state.level = Some(l);
            state.counts.push(c);
        }
        // A split level's tail, added to its core. The sum goes back into the executor's
        // copy only where a later pass or level reads it.
        Pass::Tail => {
            let l = state
                .level
                .as_mut()
                .expect("a split level's core is gathered before its tail");
            let last = lp.passes().last() == Some(&Pass::Tail);
            let write_back = kept_for_later || !last;
            let (sum, c) = add_tail(passes, kept, lp, l, write_back, work)?;
            state.counts.push(c);
            if !write_back {
                state.level = None;
            }
            if last {
                state.texels = Some(sum);
            }
        }
        // Upsampled on the host (`geometry::upsample`), and put back where a later pass or
        // level needs the executor's own copy.
        Pass::Upsample => {
            let l = state
                .level
                .take()
                .expect("a level is gathered before it is upsampled");
            let small = passes.read(&l, lp.gathered().face_size)?;
            let up = crate::geometry::upsample(&small, n);
            let last = lp.passes().last() == Some(&Pass::Upsample);
            if kept_for_later || !last {
                state.level = Some(passes.copy(&up, lp)?);
            }
            if last {
                state.texels = Some(up);
            }
        }
        Pass::Fixup | Pass::AverageFaces => {
            let l = state
                .level
                .as_mut()
                .expect("a level is made before its fixup");
            if state.seam_before.is_none() {
                state.seam_before = Some(seam_stats(&passes.read(l, n)?));
            }
            if pass == Pass::Fixup {
                passes.fixup(l, lp)?;
            } else {
                let mut t = passes.read(l, n)?;
                average_faces(&mut t);
                passes.write(l, &t)?;
                state.texels = Some(t);
            }
        }
    }
    Ok(())
}

/// The tail of split level `lp` gathered from its own (coarser) source, at half the level's
/// size and upsampled where it is halved, and added to `level`, its core, on the host (both
/// parts are divided by the whole lobe's integral, so the level is their sum); the sum is
/// written back into `level` where `write_back`. Returns the sum's texels and the tail's tap
/// counts.
fn add_tail<P: Passes>(
    passes: &mut P,
    kept: &mut Kept<P>,
    lp: &LevelPlan,
    level: &mut P::Level,
    write_back: bool,
    work: &mut dyn FnMut(f64),
) -> Result<(CubeLevel, P::Counts), P::Error> {
    let tail = lp
        .tail_gathered()
        .expect("a level with a tail pass is split");
    let size = lp.gathered().face_size;
    let mut sum = passes.read(level, size)?;
    // The core's share of the level's work is done.
    let done = lp.gathered().level_taps() / lp.level_taps();
    let work = &mut |f: f64| work(done + f * (1.0 - done));
    kept.weight(passes, &tail)?;
    let moments = match tail.source {
        Source::Pyramid(p) => kept.moment_taps.get(&p),
        _ => None,
    };
    let (t, counts) = passes.gather(&tail, &kept.weighted[&tail.source], moments, work)?;
    // A tail gathered at half the level's size is upsampled to it (`Split::tail_halved`).
    let mut tail_texels = passes.read(&t, tail.face_size)?;
    if tail.face_size < size {
        tail_texels = crate::geometry::upsample(&tail_texels, size);
    }
    for (s, a) in sum.texels.iter_mut().zip(&tail_texels.texels) {
        for (s, a) in s.iter_mut().zip(a).take(3) {
            *s += a;
        }
    }
    if write_back {
        passes.write(level, &sum)?;
    }
    Ok((sum, counts))
}
