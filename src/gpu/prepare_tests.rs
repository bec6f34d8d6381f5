//! Tests of `gpu::prepare`: what a plan builds, and each build's first use.

use super::*;
use crate::plan::{Settings, SourcePolicy};

/// What `plan` builds with the default options, every source a texture, its sources made on
/// the host where `host`.
fn plan_builds(plan: &Plan, host: bool) -> Vec<(Build, FirstUse)> {
    let options = GpuOptions::default();
    builds(plan, &options, &|_| true, host, &Default::default())
}

/// The gather kernels a plan's builds use.
fn gather_kernels(settings: &Settings) -> Vec<u32> {
    let plan = Plan::new(256, settings).unwrap();
    plan_builds(&plan, false)
        .iter()
        .filter_map(|(b, _)| match b {
            Build::Gather(kernel, ..) => Some(*kernel),
            _ => None,
        })
        .collect()
}

/// Where the sources are made on the host (`Gpu::sources_on_host`), a pyramid bake by
/// moments builds its gathers and nothing of the reduce, moments or weight passes; made
/// by the passes, it builds those too.
#[test]
fn sources_made_on_the_host_build_no_table_pass() {
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    settings.pyramid_moments = true;
    settings.check_accuracy = false;
    let plan = Plan::new(64, &settings).unwrap();
    let table_passes = |host: bool| {
        plan_builds(&plan, host)
            .iter()
            .filter(|(b, _)| !matches!(b, Build::Gather(..)))
            .count()
    };
    let gathers = plan_builds(&plan, true)
        .iter()
        .filter(|(b, _)| matches!(b, Build::Gather(..)))
        .count();
    assert!(gathers > 0);
    assert_eq!(table_passes(true), 0);
    assert!(table_passes(false) > 0);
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

/// The default bake's plan (128², from the base) has narrow and wide cosine-power cones under
/// one block walk gathering box averages: they share the full kernel's pipeline, where each
/// level's own kernel would build two; the 512² `--max-error` plan, by moments, keeps both.
#[test]
fn a_box_plan_shares_one_cosine_power_pipeline_per_walk() {
    use super::gather::{KERNEL_POWER, KERNEL_POWER_10};
    let gathers = |plan: &Plan| -> Vec<(u32, Schedule, bool)> {
        plan_builds(plan, false)
            .iter()
            .filter_map(|(b, _)| match b {
                Build::Gather(k, s, m, _) => Some((*k, *s, *m)),
                _ => None,
            })
            .collect()
    };
    // A walk built on both the 10-term and the full kernel.
    let both = |built: &[(u32, Schedule, bool)]| {
        built.iter().any(|a| {
            a.0 == KERNEL_POWER_10
                && built
                    .iter()
                    .any(|b| b.0 == KERNEL_POWER && b.1 == a.1 && b.2 == a.2)
        })
    };
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Exact);
    let plan = Plan::new(128, &settings).unwrap();
    let own: Vec<u32> = plan
        .levels
        .iter()
        .map(|l| series::shader_kernel(&l.gathered()))
        .collect();
    assert!(
        own.contains(&KERNEL_POWER_10) && own.contains(&KERNEL_POWER),
        "{own:?}"
    );
    let built = gathers(&plan);
    assert!(!both(&built), "{built:?}");
    assert!(built.iter().any(|g| g.0 == KERNEL_POWER_10), "{built:?}");
    let mut settings = Settings::cmft();
    settings.max_error = Some(0.005);
    let plan = Plan::first_choice(512, &settings).unwrap();
    let built = gathers(&plan);
    assert!(both(&built), "{built:?}");
}

/// Each pipeline is warmed for its first use in the plan: a gather for the first level it
/// gathers, the pyramid's halving for the base, a probe for the first checked level.
#[test]
fn each_pipeline_is_warmed_for_its_first_use() {
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    let plan = Plan::new(64, &settings).unwrap();
    let builds = plan_builds(&plan, false);
    let first_gather = plan.levels.iter().find(|l| !l.copy_source).unwrap();
    let first_checked = plan
        .levels
        .iter()
        .find(|l| matches!(l.source, Source::Pyramid(_)))
        .unwrap();
    let mut seen = (false, false, false);
    for (b, first) in &builds {
        match (b, first) {
            (Build::Gather(..), FirstUse::Gather(lp)) => {
                if lp.level == first_gather.level {
                    assert_eq!(lp.face_size, first_gather.gathered().face_size);
                    seen.0 = true;
                }
            }
            (Build::Reduce(REDUCE, _), FirstUse::Reduce { size, halves }) => {
                assert!(*halves && *size == 64, "{size} {halves}");
                seen.1 = true;
            }
            (Build::Probe(..), FirstUse::Probe(lp)) => {
                // The exact gather of the level it checks.
                assert_eq!(lp.source, Source::Base);
                seen.2 |= lp.level == first_checked.level;
            }
            // One weight pipeline: warmed for the first gathered level's source.
            (Build::Weight(_), FirstUse::Weight { size, solid_angle }) => {
                assert!(*solid_angle && *size == first_gather.source_size);
            }
            (Build::Table(..), FirstUse::None) => {}
            other => panic!("a build warmed for another kind of use: {other:?}"),
        }
    }
    assert_eq!(seen, (true, true, true), "{builds:?}");
    // CubeMapGen's edge fixup, warmed for the first level that has one.
    let plan = Plan::new(64, &Settings::cubemapgen()).unwrap();
    let fixed = plan
        .levels
        .iter()
        .find(|l| l.fixup.mode.is_edge_pass())
        .unwrap();
    let all = plan_builds(&plan, false);
    let fixup = all.iter().find(|(b, _)| *b == Build::Fixup).unwrap();
    match fixup.1 {
        FirstUse::Fixup { size, fixup } => {
            assert_eq!((size, fixup), (fixed.face_size, fixed.fixup));
        }
        ref other => panic!("the fixup warmed for {other:?}"),
    }
}

/// A probe by moments (the check's reference for a moments level) builds the probe
/// pipeline reading moments, warmed for that probe, beside the exact one.
#[test]
fn a_probe_by_moments_builds_its_moments_pipeline() {
    let plan = Plan::new(64, &Settings::cmft()).unwrap();
    let exact = plan.exact_level(4);
    let by_moments = plan.level_with_moments(4, Source::Pyramid(1), true);
    let probes = [exact.clone(), by_moments.clone()];
    let also = Also {
        plans: &[],
        probes: &probes,
        sh: None,
    };
    let built: Vec<(Build, FirstUse)> = also_builds(
        &also,
        &GpuOptions::default(),
        &|_| true,
        false,
        &Default::default(),
    );
    let moments: Vec<bool> = built
        .iter()
        .map(|(b, first)| match (b, first) {
            (Build::Probe(_, _, moments, true), FirstUse::Probe(lp)) => {
                assert_eq!(lp.moments, *moments);
                *moments
            }
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(moments, vec![false, true]);
}

/// A pyramid bake builds the check's pipelines only where it measures its error.
#[test]
fn the_check_pipelines_are_built_only_for_a_checked_bake() {
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    let probes = |s: &Settings| {
        let plan = Plan::new(64, s).unwrap();
        plan_builds(&plan, false)
            .iter()
            .filter(|(b, _)| matches!(b, Build::Probe(..)))
            .count()
    };
    assert!(probes(&settings) > 0);
    settings.check_accuracy = false;
    assert_eq!(probes(&settings), 0);
}

/// A 256² pyramid bake whose sources are made on the host, given a maker of host levels: its
/// four smallest levels (per texel, a variant no larger level needs) are made on the host, and
/// their pipeline is not built. Without a maker, without host sources, or where larger levels
/// need the variant (the exact bake's), the device makes every level.
/// A pipeline is a variant and a kernel: small levels on a kernel of their own are made on
/// the host too.
#[test]
fn small_levels_of_a_variant_of_their_own_are_made_on_the_host() {
    let mut settings = Settings::cmft();
    settings.source = Some(SourcePolicy::Pyramid);
    settings.check_accuracy = false;
    let plan = Plan::new(256, &settings).unwrap();
    let maker = GpuOptions {
        host_levels: Some(|_, _, _| unreachable!("nothing is made here")),
        ..GpuOptions::default()
    };
    let device = GpuOptions::default();
    let levels =
        |plan: &Plan, options: &GpuOptions, host| host_levels(plan, options, &|_| true, host);
    assert_eq!(levels(&plan, &maker, true), [5, 6, 7, 8]);
    assert!(levels(&plan, &device, true).is_empty());
    assert!(levels(&plan, &maker, false).is_empty());
    let per_texel = |options: &GpuOptions| {
        builds(&plan, options, &|_| true, true, &Default::default())
            .iter()
            .filter(|(b, _)| matches!(b, Build::Gather(_, Schedule::PerTexel, ..)))
            .count()
    };
    assert_eq!(per_texel(&maker), 0);
    assert!(per_texel(&device) > 0);
    settings.source = Some(SourcePolicy::Exact);
    settings.check_accuracy = true;
    let exact = Plan::new(256, &settings).unwrap();
    assert!(levels(&exact, &maker, true).is_empty());
    // A 512² measured bake's levels 5 and 6 walk quads by moments as levels 0–4 do, but on the
    // full kernel (their cones reach past the series), which no larger level runs: made on
    // the host (cosine power, in f32, up to 3e6 taps), they spare that pipeline.
    settings.source = None;
    settings.max_error = Some(0.005);
    let measured = Plan::first_choice(512, &settings).unwrap();
    assert_eq!(levels(&measured, &maker, true), [5, 6, 7, 8]);
    let full_kernel = |options: &GpuOptions| {
        builds(&measured, options, &|_| true, true, &Default::default())
            .iter()
            .filter(|(b, _)| matches!(b, Build::Gather(super::gather::KERNEL_POWER, ..)))
            .count()
    };
    assert_eq!(full_kernel(&maker), 0);
    assert!(full_kernel(&device) > 0);
    // The same plan's small levels over a source larger than HOST_SOURCE_SIZE (as a base of
    // 1024² would be) stay on the device, however few their taps.
    let mut large = measured.clone();
    for lp in &mut large.levels {
        lp.source_size = 4 * HOST_SOURCE_SIZE;
    }
    assert!(levels(&large, &maker, true).is_empty());
}
