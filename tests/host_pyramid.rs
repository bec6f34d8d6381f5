//! What a checked bake makes on the host of its base's pyramid (`geometry::pyramid::HostPyramid`,
//! shared by the first bake, its refinements and the check's references by moments), seen
//! through an executor that notes it after each bake and probe.

mod common;

use std::sync::Mutex;

use cubefilter::exec::{Executor, Probe};
use cubefilter::geometry::pyramid::HostPyramid;
use cubefilter::gpu::GpuExecutor;
use cubefilter::job::{accuracy, two_level};
use cubefilter::plan::{Plan, Settings, Source};
use cubefilter::report::{LevelReport, Progress};
use cubefilter::{CubeLevel, Cubemap, Result};

use common::*;

/// The GPU executor, noting which levels' moments the shared host pyramid holds after each
/// bake and probe that shares it.
struct Watching {
    inner: GpuExecutor,
    seen: Mutex<Vec<(&'static str, Vec<u32>)>>,
}

impl Watching {
    fn note(&self, what: &'static str, host: &HostPyramid) {
        let made = host.levels_with_moments();
        self.seen.lock().unwrap().push((what, made));
    }
}

impl Executor for Watching {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn bake_with_progress(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        self.inner.bake_with_progress(base, plan, progress)
    }

    fn bake_sharing(
        &self,
        base: &CubeLevel,
        plan: &Plan,
        host: &mut HostPyramid,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(Cubemap, Vec<LevelReport>)> {
        let baked = self.inner.bake_sharing(base, plan, host, progress);
        self.note("bake", host);
        baked
    }

    fn probe(&self, base: &CubeLevel, probes: &[Probe]) -> Result<Vec<Vec<[f32; 3]>>> {
        self.inner.probe(base, probes)
    }

    fn probe_sharing(
        &self,
        base: &CubeLevel,
        probes: &[Probe],
        host: &mut HostPyramid,
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        let probed = self.inner.probe_sharing(base, probes, host);
        self.note("probe", host);
        probed
    }

    fn project_sh(&self, level: &CubeLevel, order: u32) -> Result<Vec<[f64; 3]>> {
        self.inner.project_sh(level, order)
    }
}

/// A checked bake by moments makes its check's finest reference level's moments first, in its
/// one pass over the base, and sums its own coarser sources' from them
/// (`HostPyramid::plan_moments`, which `job::accuracy::bake_measured` calls): after the first
/// bake the job's host pyramid holds that level's moments and its own, and the check adds none.
/// (Without the plan it held only its own, and the check made the finer level's from the base
/// again.)
#[test]
fn a_checked_bake_makes_its_checks_finest_moments_first() {
    let Some(inner) = gpu_executor() else {
        return;
    };
    inner.gpu.make_sources_on_host(true);
    let watching = Watching {
        inner,
        seen: Mutex::new(Vec::new()),
    };
    let base = load_cube(&hdri("city.exr"), Some(256)).0;
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    let plan = Plan::first_choice(base.face_size, &settings).unwrap();
    let finest = two_level::finest_reference_moments(&plan).expect("a reference by moments");
    let own: Vec<u32> = plan
        .levels
        .iter()
        .filter(|l| l.moments)
        .filter_map(|l| match l.source {
            Source::Pyramid(k) => Some(k),
            _ => None,
        })
        .collect();
    assert!(
        !own.is_empty() && own.iter().all(|&k| k > finest),
        "the bake's own moments levels {own:?} are coarser than the check's {finest}"
    );
    accuracy::bake_measured(&watching, &base, &settings, &mut |_| {}).unwrap();
    let seen = watching.seen.lock().unwrap();
    let (what, first) = &seen[0];
    assert_eq!(*what, "bake");
    assert_eq!(first.first(), Some(&finest), "{seen:?}");
    for k in &own {
        assert!(first.contains(k), "{seen:?} lacks the bake's P{k}");
    }
    let probed = seen
        .iter()
        .find(|s| s.0 == "probe")
        .expect("the check probed");
    assert_eq!(
        &probed.1, first,
        "the check made moments of its own: {seen:?}"
    );
}
