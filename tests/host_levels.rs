//! Small levels made on the host (`GpuOptions::host_levels`, which the CLI sets for a single
//! input): on a CPU adapter, a plan's small levels whose gather pipeline (variant and kernel)
//! no larger level needs are made whole on the host (`reference::host_level`: cosine power in
//! f32, eight taps an instruction, `reference::lanes`) instead of by a pipeline built for
//! them alone. Against the device making every level: the same tap counts, texels within f32
//! rounding, those levels reported as made on the host, and the rest bit for bit the same.

mod common;

use std::path::Path;

use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Fixup, FixupMode, Plan, Settings, SourcePolicy};
use cubefilter::reference::host_level;

use common::*;

#[test]
fn small_levels_made_on_the_host_are_the_device_levels() {
    let Some(gpu) = gpu() else { return };
    let mut pyramid = Settings::cmft();
    pyramid.source = Some(SourcePolicy::Pyramid);
    let mut moments = Settings::cmft();
    moments.max_error = Some(0.005);
    // The edge fixup on the host too (cmft's own is none).
    let mut fixed = pyramid.clone();
    fixed.fixup = Fixup {
        mode: FixupMode::PullHermite,
        width_texels: 2,
    };
    let cases = [
        ("cmft --source pyramid", Plan::new(256, &pyramid).unwrap()),
        (
            "cmft --max-error 0.005 (moments)",
            Plan::first_choice(256, &moments).unwrap(),
        ),
        (
            "cmft --source pyramid --fixup pull-hermite --fixup-width 2",
            Plan::new(256, &fixed).unwrap(),
        ),
        (
            "cmft --max-error 0.005 at 512²",
            Plan::first_choice(512, &moments).unwrap(),
        ),
    ];
    for (what, plan) in &cases {
        let base = smooth_cube_with_sun(plan.base_size);
        let bake = |host: bool| {
            let options = GpuOptions {
                host_levels: host.then_some(host_level as _),
                ..GpuOptions::default()
            };
            gpu.bake(&base, plan, &options, &mut |_| {}).unwrap()
        };
        let (device, device_reports) = bake(false);
        let (hosted, hosted_reports) = bake(true);
        let on_host: Vec<u32> = hosted_reports
            .iter()
            .filter(|r| r.schedule == Some("host"))
            .map(|r| r.level)
            .collect();
        assert!(
            device_reports.iter().all(|r| r.schedule != Some("host")),
            "{what}: the device-only bake made a level on the host"
        );
        if !gpu.sources_on_host() {
            // A hardware GPU makes every level itself.
            assert!(on_host.is_empty(), "{what}: {on_host:?} made on the host");
            continue;
        }
        // A 256² bake's four smallest levels (8² to 1², per texel on the device) need a
        // pipeline of their own; levels 0–4 walk quads. At 512² levels 5 and 6 walk quads
        // too, but on the full kernel (their cones reach past the series), which no larger
        // level runs.
        assert_eq!(on_host, [5, 6, 7, 8], "{what}: levels made on the host");
        for (l, (h, d)) in hosted_reports.iter().zip(&device_reports).enumerate() {
            // The same taps inside; a quad walk visits its blocks' union of regions, the host
            // each texel's own (as the device does per texel).
            assert_eq!(
                h.texels_inside, d.texels_inside,
                "{what} level {l}: taps inside"
            );
            assert!(
                h.texels_visited <= d.texels_visited,
                "{what} level {l}: visited {} against {}",
                h.texels_visited,
                d.texels_visited
            );
            let (a, e) = (&hosted.levels[l], &device.levels[l]);
            if on_host.contains(&(l as u32)) {
                // The host's sums against the device's, both in f32.
                let c = compare_level(a, e, 2e-5, 1e-6);
                assert_eq!(
                    c.failures,
                    0,
                    "{}",
                    c.describe(&format!("{what} level {l}"))
                );
                assert!(
                    c.rel_l1 < 2e-6,
                    "{}",
                    c.describe(&format!("{what} level {l}"))
                );
                assert_eq!(
                    h.seam_before.is_some(),
                    d.seam_before.is_some(),
                    "{what} level {l}"
                );
                assert!(h.seam_after.is_some(), "{what} level {l}");
            } else {
                assert_eq!(a.texels, e.texels, "{what} level {l}: device levels differ");
            }
        }
    }
}

/// The walk column of each level of the report at `path`.
fn walks(path: &Path) -> Vec<String> {
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    report["levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["schedule"].as_str().unwrap_or("").to_string())
        .collect()
}

/// `cubefilter bake` of one input makes its small levels on the host (on a CPU adapter); a
/// batch, which builds each pipeline once for all its maps, gathers them on the device.
#[test]
fn the_cli_makes_one_inputs_small_levels_on_the_host_and_not_a_batchs() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("host_levels_cli");
    let args = ["--size", "256", "--source", "pyramid", "--no-check"];
    let one = dir.join("one.ktx2");
    run_ok(cubefilter().arg("bake").args(args).arg("-o").arg(&one));
    let batch = dir.join("batch");
    let inputs = [hdri("city.exr"), hdri("forest.exr")];
    run_ok(
        cubefilter()
            .arg("bake")
            .args(&inputs)
            .args(args)
            .arg("--out-dir")
            .arg(&batch),
    );
    let hosted = |walks: &[String]| walks.iter().filter(|w| *w == "host").count();
    let one = walks(&dir.join("one.ktx2.report.json"));
    let expected = if gpu.sources_on_host() { 4 } else { 0 };
    assert_eq!(hosted(&one), expected, "one input: {one:?}");
    for name in ["city", "forest"] {
        let map = walks(&batch.join(format!("{name}.ktx2.report.json")));
        assert_eq!(hosted(&map), 0, "batch, {name}: {map:?}");
    }
}
