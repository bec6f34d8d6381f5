//! Feedback a user of a long bake gets, and what the library refuses: progress inside a level
//! and one line per level off a terminal, no driver noise, a dry run that reads headers only,
//! GPU tests that fail instead of passing silently where there is no adapter, and executors
//! that check the cube they are given.

mod common;

use cubefilter::exec::Executor;
use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::Reference;
use cubefilter::report::Progress;

use common::*;

/// The GPU probe the next test runs in a child process: passes with an adapter, fails or
/// skips without one as `common::gpu` decides.
#[test]
fn gpu_probe() {
    if let Some(gpu) = gpu() {
        assert!(!gpu.adapter_name().is_empty());
    }
}

#[test]
fn no_adapter_fails_the_gpu_tests_unless_skipping_is_asked_for() {
    let probe = |allow: bool| {
        let mut c = std::process::Command::new(std::env::current_exe().unwrap());
        c.args(["--exact", "gpu_probe", "--nocapture", "--test-threads", "1"])
            // An adapter name that matches none stands for a machine without a driver.
            .env("WGPU_ADAPTER_NAME", "no such adapter")
            .env_remove("CUBEFILTER_REQUIRE_GPU");
        if allow {
            c.env("CUBEFILTER_ALLOW_NO_GPU", "1");
        } else {
            c.env_remove("CUBEFILTER_ALLOW_NO_GPU");
        }
        let out = c.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        (out.status.success(), text)
    };
    let (ok, text) = probe(false);
    assert!(
        !ok && text.contains("no GPU adapter") && text.contains("CUBEFILTER_ALLOW_NO_GPU"),
        "{text}"
    );
    let (ok, text) = probe(true);
    assert!(ok && text.contains("SKIPPING GPU TEST"), "{text}");
}

#[test]
fn off_a_terminal_each_level_prints_a_line() {
    let dir = scratch("lines");
    let run = run_ok(
        cubefilter()
            .args(["bake", "--size", "16", "--backend", "cpu", "-o"])
            .arg(dir.join("out.ktx2")),
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    for k in 1..=5 {
        assert!(stderr.contains(&format!("level {k}/5: ")), "{stderr}");
    }
}

#[test]
fn no_driver_noise_without_a_runtime_dir() {
    let dir = scratch("noise");
    let run = run_ok(
        cubefilter()
            .args(["bake", "--size", "8", "-o"])
            .arg(dir.join("out.ktx2"))
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("NODEVICE_SELECT"),
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
}

#[test]
fn dry_run_reads_headers_only_at_any_size() {
    // 16384² faces would need 25 GB to resample; under a 1.5 GB address-space limit the plan
    // must still come out, so no pixel may be decoded or resampled.
    for size in ["16384", "20000"] {
        let run = run_ok(std::process::Command::new("sh").arg("-c").arg(format!(
            "ulimit -v 1500000; exec '{}' bake --dry-run --size {size}",
            env!("CARGO_BIN_EXE_cubefilter")
        )));
        let stdout = String::from_utf8_lossy(&run.stdout);
        assert!(stdout.contains(&format!("cube {size}²")), "{stdout}");
        assert!(stdout.contains("device memory:"), "{stdout}");
    }
}

#[test]
fn a_gpu_level_reports_its_work_as_it_goes() {
    // Tiny submissions: many per level.
    let Some(executor) = gpu_executor_with(GpuOptions {
        max_visits_per_submit: 2e4,
        max_ms_per_submit: 0.01,
        ..GpuOptions::default()
    }) else {
        return;
    };
    // Tiles are at least 16 rows: 64² gives level 0 four submissions or more.
    let base = smooth_cube_with_sun(64);
    let plan = Plan::new(64, &Settings::cmft()).unwrap();
    let mut events = Vec::new();
    executor
        .bake_with_progress(&base, &plan, &mut |p| {
            events.push(match p {
                Progress::Work { level, fraction } => (level, Some(fraction)),
                Progress::Level(l) => (l.level, None),
            })
        })
        .unwrap();
    // Level 0's work, in order: the next level's gather may be handed over before level 0 is
    // read and reported, so its work can come before level 0's end, but not before its work.
    let level0: Vec<_> = events
        .iter()
        .filter(|e| e.0 == 0 && e.1.is_some())
        .collect();
    assert!(level0.len() >= 3, "{events:?}");
    assert!(level0.windows(2).all(|w| w[0].1 < w[1].1), "{events:?}");
    assert_eq!(level0.last().unwrap().1, Some(1.0));
    let end = events
        .iter()
        .position(|e| *e == (0, None))
        .expect("level 0 ends");
    assert_eq!(
        events[..end].iter().filter(|e| e.0 == 0).count(),
        level0.len(),
        "the level's end follows its work: {events:?}"
    );
    let first_of_1 = events.iter().position(|e| e.0 == 1).expect("level 1 works");
    assert!(
        events[..first_of_1].iter().filter(|e| e.0 == 0).count() == level0.len(),
        "level 1's work follows level 0's: {events:?}"
    );
}

#[test]
fn executors_refuse_cubes_that_are_not_sanitized() {
    let plan = Plan::new(4, &Settings::cmft()).unwrap();
    for (what, value) in [
        ("NaN", f32::NAN),
        ("infinite", f32::INFINITY),
        ("negative", -1e-3),
        ("huge", 1e31),
    ] {
        let mut base = smooth_cube_with_sun(4);
        base.set(3, 1, 2, [1.0, value, 1.0, 1.0]);
        let err = Reference::default()
            .bake(&base, &plan, &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("face -Y x 1 y 2") && err.contains("sanitize"),
            "{what}: {err}"
        );
        assert!(Reference::default().project_sh(&base, 2).is_err(), "{what}");
        if let Some(gpu) = gpu() {
            let err = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap_err();
            assert!(err.to_string().contains("sanitize"), "{what}: {err}");
            assert!(gpu.project_sh(&base, 2).is_err(), "{what}");
        }
    }
    // The sanitizer refuses a ceiling the sums could not hold.
    let mut image = cubefilter::io::Image::filled(2, 1, [1.0; 4]);
    let opts = cubefilter::io::SanitizeOptions {
        clamp_max: 1e38,
        strict: false,
    };
    assert!(cubefilter::io::sanitize(&mut image, &opts).is_err());
}

#[test]
fn a_bake_that_cannot_fit_in_host_memory_is_refused_before_any_work() {
    let dir = scratch("host-memory");
    let out = dir.join("out/sky.ktx2");
    // Under a 3 GB address-space limit a 4096² bake on the f64 reference (about 12 GB) must be
    // refused at once, with the power-of-two --size that fits, and write nothing.
    let run = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 3000000; exec '{}' bake --size 4096 --backend cpu -o '{}'",
            env!("CARGO_BIN_EXE_cubefilter"),
            out.display()
        ))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("GiB of host memory") && stderr.contains("use --size 1024 or less"),
        "{stderr}"
    );
    assert!(!out.exists() && !dir.join("out").exists(), "{stderr}");
}
