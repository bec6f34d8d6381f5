//! Where a run's time goes: the report's `timings` stages add up to the whole run, and the
//! pipeline cache on disk is used when sound and ignored (then replaced) when it is not.

mod common;

use std::path::Path;
use std::time::Instant;

use common::{cubefilter, hdri, noise_cube, run_ok, scratch};

/// The report of a bake of `input` at 32² into `dir`, and the bake's wall time seen from
/// outside the process, milliseconds.
fn bake_report(input: &Path, dir: &Path, cache: &str) -> (serde_json::Value, f64) {
    let out = dir.join("out.ktx2");
    let start = Instant::now();
    run_ok(
        cubefilter()
            .env("CUBEFILTER_PIPELINE_CACHE", cache)
            .arg("bake")
            .arg(input)
            .args(["--size", "32", "--source", "pyramid", "-o"])
            .arg(&out),
    );
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let report = std::fs::read_to_string(dir.join("out.ktx2.report.json")).unwrap();
    (serde_json::from_str(&report).unwrap(), wall_ms)
}

/// The stages' milliseconds added up, and the total.
fn stages_and_total(timings: &serde_json::Value) -> (f64, f64) {
    let total = timings["total_milliseconds"].as_f64().unwrap();
    let stages = timings["stages"].as_array().unwrap();
    let sum: f64 = stages
        .iter()
        .map(|s| s["milliseconds"].as_f64().unwrap())
        .sum();
    (sum, total)
}

fn stage_ms(timings: &serde_json::Value, name: &str) -> Option<f64> {
    timings["stages"]
        .as_array()?
        .iter()
        .find(|s| s["stage"] == name)
        .and_then(|s| s["milliseconds"].as_f64())
}

/// The stages of one bake are timed each on its own, the total from the process's start: what
/// no stage accounts for is the gap between them, and it must stay under 5 % of the total.
fn check_stages_add_up(timings: &serde_json::Value, what: &str) {
    let (sum, total) = stages_and_total(timings);
    assert!(total > 0.0, "{what}: {timings}");
    assert!(
        (sum - total).abs() <= 0.05 * total,
        "{what}: the stages add up to {sum:.1} ms of {total:.1} ms: {timings}"
    );
}

#[test]
fn stages_add_up_to_the_whole_run() {
    let dir = scratch("stages");
    let (report, wall_ms) = bake_report(&hdri("city.exr"), &dir, "off");
    let timings = &report["timings"];
    check_stages_add_up(timings, "single bake");
    let total = timings["total_milliseconds"].as_f64().unwrap();
    // Measured from inside the process, so never more than its life seen from outside.
    assert!(total <= wall_ms, "{total} ms reported, {wall_ms} ms seen");
    for stage in ["probe", "decode", "resample", "bake", "encode"] {
        assert!(stage_ms(timings, stage).is_some(), "no {stage}: {timings}");
    }
    // The levels are timed inside the bake stage.
    let levels: f64 = report["levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["milliseconds"].as_f64().unwrap())
        .sum();
    let bake = stage_ms(timings, "bake").unwrap();
    assert!(levels <= bake, "levels {levels} ms in a {bake} ms bake");

    // A batch: each input's stages add up to its own run.
    let batch = dir.join("batch");
    run_ok(
        cubefilter()
            .env("CUBEFILTER_PIPELINE_CACHE", "off")
            .arg("bake")
            .args([hdri("city.exr"), hdri("night.exr")])
            .args(["--size", "32", "--out-dir"])
            .arg(&batch),
    );
    for name in ["city", "night"] {
        let text = std::fs::read_to_string(batch.join(format!("{name}.ktx2.report.json"))).unwrap();
        let report: serde_json::Value = serde_json::from_str(&text).unwrap();
        check_stages_add_up(&report["timings"], name);
    }
}

#[test]
fn a_damaged_pipeline_cache_is_ignored_and_replaced() {
    if common::gpu().is_none() {
        return;
    }
    let dir = scratch("cache");
    let cache = dir.join("cache");
    let cache_arg = cache.to_str().unwrap();
    let input = hdri("studio.exr");
    let (first, _) = bake_report(&input, &dir, cache_arg);
    let cube = std::fs::read(dir.join("out.ktx2")).unwrap();
    let files: Vec<_> = match std::fs::read_dir(&cache) {
        Ok(entries) => entries.map(|e| e.unwrap().path()).collect(),
        Err(_) => vec![],
    };
    if files.is_empty() {
        eprintln!(
            "skipping the damaged-cache check: {} keeps no pipeline cache",
            first["adapter"]
        );
        return;
    }
    let good = std::fs::read(&files[0]).unwrap();
    let mut flipped = good.clone();
    *flipped.last_mut().unwrap() ^= 0x55;
    for damage in [
        b"garbage".to_vec(),
        good[..good.len() / 2].to_vec(),
        flipped,
    ] {
        for f in &files {
            std::fs::write(f, &damage).unwrap();
        }
        bake_report(&input, &dir, cache_arg);
        assert_eq!(std::fs::read(dir.join("out.ktx2")).unwrap(), cube);
        // Replaced by a sound one.
        assert_eq!(std::fs::read(&files[0]).unwrap()[..8], good[..8]);
    }
}

#[test]
fn bench_whole_times_the_whole_bake_beside_the_gather() {
    let run = run_ok(
        cubefilter()
            .env("CUBEFILTER_PIPELINE_CACHE", "off")
            .arg("bench")
            .arg(hdri("night.exr"))
            .args(["--size", "16", "--source", "pyramid", "--whole", "2"]),
    );
    let out = String::from_utf8_lossy(&run.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("whole bake"))
        .unwrap_or_else(|| panic!("no whole-bake line: {out}"));
    assert!(
        line.contains("2 runs") && line.contains("bake alone"),
        "{line}"
    );
    let median = out
        .lines()
        .find(|l| l.starts_with("median run time:"))
        .unwrap_or_else(|| panic!("no median run: {out}"));
    for stage in ["decode", "resample", "bake", "encode"] {
        assert!(median.contains(stage), "{median}");
    }
}

#[test]
fn bench_sweep_prints_a_row_per_size_with_its_memory() {
    let run = run_ok(
        cubefilter()
            .env("CUBEFILTER_PIPELINE_CACHE", "off")
            .arg("bench")
            .arg(hdri("night.exr"))
            .args(["--sweep", "8,16", "--preset", "ggx", "--max-error", "0.01"]),
    );
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(out.contains("--max-error 0.01"), "{out}");
    for n in [8, 16] {
        let row = out
            .lines()
            .find(|l| l.starts_with(&format!("| {n} |")))
            .unwrap_or_else(|| panic!("no {n}² row: {out}"));
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(cells.len(), 8, "{row}");
        // Whole-process time at least the gather's; a measured host peak on Linux.
        let whole: f64 = cells[1].parse().unwrap();
        let gather: f64 = cells[2].parse().unwrap();
        assert!(whole >= gather && gather >= 0.0, "{row}");
        let host: f64 = cells[6]
            .parse()
            .unwrap_or_else(|_| panic!("host peak: {row}"));
        assert!(host > 0.0, "{row}");
    }
    // Not with a size of its own.
    let refused = cubefilter()
        .args(["bench", "--sweep", "8", "--size", "16"])
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--sweep"));
}

/// A library bake (`job::bake_file`, as an engine calls it) reports its stages from the call.
/// The run is short (about 80 ms, most of it the decode), so a thread descheduled for 4 ms
/// between two stages, as the suite's other tests loading both cores once made it, is 5 % of
/// it: the better of two runs is checked. Unmeasured work between stages would show in both
/// (their gap is 0.1–0.2 ms on an idle machine).
#[test]
fn a_library_bake_reports_its_stages() {
    use cubefilter::job::{bake_file, LoadOptions, OutputOptions};
    use cubefilter::plan::Settings;
    let dir = scratch("library");
    let load = LoadOptions {
        face_size: Some(16),
        ..LoadOptions::default()
    };
    let run = || {
        let outcome = bake_file(
            &cubefilter::reference::Reference::default(),
            &hdri("night.exr"),
            &dir.join("night.ktx2"),
            &load,
            &Settings::default(),
            &OutputOptions::default(),
        )
        .unwrap();
        serde_json::to_value(&outcome.report.timings).unwrap()
    };
    let gap = |t: &serde_json::Value| {
        let (sum, total) = stages_and_total(t);
        (total - sum).abs() / total
    };
    let (first, second) = (run(), run());
    let timings = if gap(&first) <= gap(&second) {
        first
    } else {
        second
    };
    check_stages_add_up(&timings, "bake_file");
    for stage in ["preflight", "decode", "resample", "bake", "encode"] {
        assert!(stage_ms(&timings, stage).is_some(), "no {stage}: {timings}");
    }
}

/// Each gathered level reports the device's own time for its gather where the device has
/// timestamp queries and is not a CPU adapter (lavapipe, the CI adapter, has them, but its
/// timestamps do not bracket the work: `Gpu::timestamps`): more than nothing, and within the
/// level's wall time; a copied level has none, and the CPU reference none at all.
#[test]
fn gathered_levels_report_their_device_time() {
    use cubefilter::exec::Executor;
    use cubefilter::gpu::GpuOptions;
    use cubefilter::plan::{Plan, Settings};
    let Some(gpu) = common::gpu() else {
        return;
    };
    if gpu.adapter_info.device_type == wgpu::DeviceType::Cpu {
        assert!(!gpu.timestamps(), "a CPU adapter reports no device time");
    }
    let base = noise_cube(32, 7);
    // GGX: level 0 is a copy of the base, the others gather.
    let plan = Plan::new(32, &Settings::ggx()).unwrap();
    let (_, reports) = gpu
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap();
    for (lp, r) in plan.levels.iter().zip(&reports) {
        match (lp.copy_source, gpu.timestamps()) {
            (false, true) => {
                let device = r
                    .device_milliseconds
                    .expect("a gathered level's device time");
                assert!(
                    device > 0.0 && device <= r.milliseconds * 1.01 + 0.05,
                    "level {}: {device} ms on the device, {} ms wall",
                    r.level,
                    r.milliseconds
                );
            }
            _ => assert_eq!(r.device_milliseconds, None, "level {}", r.level),
        }
    }
    let cpu = cubefilter::reference::Reference::default();
    let (_, reports) = cpu.bake(&base, &plan, &mut |_| {}).unwrap();
    assert!(reports.iter().all(|r| r.device_milliseconds.is_none()));
}
