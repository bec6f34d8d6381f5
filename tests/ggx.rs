//! The `ggx` preset: its roughness schedule as `--dry-run` prints it, the GGX lobe (constant
//! kept, normalised, level 0 the source), GPU against the CPU reference, and the
//! roughness→level contract in the KTX2 key/value data and the JSON report.

mod common;

use cubefilter::geometry::cube::{self, FACES};
use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{
    ggx_cutoff, ggx_weight, Kernel, Plan, RoughnessMapping, Schedule, Settings, Source,
    SourcePolicy, GGX_EPSILON,
};
use cubefilter::reference::{self, Walk};
use cubefilter::CubeLevel;

use common::*;

fn ggx(mapping: RoughnessMapping, levels: Option<u32>) -> Settings {
    let mut s = Settings::ggx();
    s.schedule = Schedule::Ggx {
        mapping,
        epsilon: GGX_EPSILON,
    };
    s.levels = levels;
    s
}

const MAPPINGS: [RoughnessMapping; 2] = [RoughnessMapping::Linear, RoughnessMapping::Filament];

fn expected_roughness(mapping: RoughnessMapping, m: u32, count: u32) -> f64 {
    let t = m as f64 / (count - 1) as f64;
    match mapping {
        RoughnessMapping::Linear => t,
        RoughnessMapping::Filament => 1.0 - (1.0 - t).sqrt(),
    }
}

#[test]
fn preset_schedule_matches_dry_run() {
    for (flag, mapping) in [
        ("linear", RoughnessMapping::Linear),
        ("filament", RoughnessMapping::Filament),
    ] {
        let run = run_ok(
            cubefilter()
                .args(["bake", "--preset", "ggx", "--size", "256", "--dry-run"])
                .args(["--roughness-mapping", flag]),
        );
        let stdout = String::from_utf8_lossy(&run.stdout);
        // The plan table: 9 levels of the GGX kernel, all from the base.
        let plan_rows: Vec<Vec<&str>> = stdout
            .lines()
            .skip_while(|l| !l.trim_start().starts_with("level"))
            .skip(1)
            .take_while(|l| !l.starts_with("expected"))
            .map(|l| l.split_whitespace().collect())
            .collect();
        assert_eq!(plan_rows.len(), 9, "{stdout}");
        for (m, row) in plan_rows.iter().enumerate() {
            assert_eq!(row[0], m.to_string());
            assert_eq!(row[1], (256u32 >> m).to_string());
            assert_eq!(row[2], "ggx");
            assert_eq!(row[6], "base");
        }
        // The roughness table, exactly as computed: r = mapping(m/8), α = r².
        let rows: Vec<Vec<&str>> = stdout
            .lines()
            .skip_while(|l| !l.starts_with("roughness per level"))
            .skip(2)
            .map(|l| l.split_whitespace().collect())
            .collect();
        assert!(
            stdout.contains(&format!("({flag} mapping, cut-off {GGX_EPSILON:e}")),
            "{stdout}"
        );
        assert_eq!(rows.len(), 9, "{stdout}");
        for (m, row) in rows.iter().enumerate() {
            let r: f64 = row[1].parse().unwrap();
            let alpha: f64 = row[2].parse().unwrap();
            let want = expected_roughness(mapping, m as u32, 9);
            assert_eq!(r, want, "{flag} level {m}");
            assert_eq!(alpha, want * want, "{flag} level {m}");
        }
        // The library plan agrees, and each level's cone ends where the lobe falls to ε.
        let plan = Plan::new(256, &ggx(mapping, Some(9))).unwrap();
        for l in &plan.levels {
            let r = expected_roughness(mapping, l.level, 9);
            assert_eq!(l.roughness, Some(r));
            assert_eq!(l.copy_source, l.level == 0);
            if l.level > 0 {
                assert_eq!(l.cosine_power, r.powi(4), "α² of level {}", l.level);
                let c2 = cube::angle_to_chord2(l.half_angle_rad);
                let w = ggx_weight(l.cosine_power, c2);
                if l.half_angle_rad < 89.0f64.to_radians() {
                    assert!((w / GGX_EPSILON - 1.0).abs() < 1e-9, "{l:?}: w {w}");
                }
                assert!(l.half_angle_rad >= (1.0 / l.face_size as f64).atan());
                assert!(l.half_angle_rad <= std::f64::consts::FRAC_PI_2);
            }
        }
    }
}

#[test]
fn cutoff_and_weight_are_consistent() {
    // The weight equals D_GGX(cos(θ/2))·cos θ / (D(1)·1), evaluated the textbook way in f64.
    for alpha2 in [1e-6, 1e-3, 0.0625, 0.5, 1.0] {
        for deg in [0.0, 0.5, 5.0, 30.0, 60.0, 89.0] {
            let t: f64 = f64::to_radians(deg);
            let mu2 = (0.5 * t).cos().powi(2);
            let d =
                |mu2: f64| alpha2 / (std::f64::consts::PI * (mu2 * (alpha2 - 1.0) + 1.0).powi(2));
            let want = d(mu2) * t.cos() / d(1.0);
            let got = ggx_weight(alpha2, cube::angle_to_chord2(t));
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1e-300) + 1e-300,
                "α²={alpha2} θ={deg}°: {got} vs {want}"
            );
        }
        let c = ggx_cutoff(alpha2, GGX_EPSILON);
        assert!(c > 0.0 && c <= std::f64::consts::FRAC_PI_2);
    }
}

#[test]
fn constant_environment_stays_constant() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    let check = |what: &str, out: &cubefilter::Cubemap, tol: f64| {
        for (k, level) in out.levels.iter().enumerate() {
            for t in &level.texels {
                for ch in 0..3 {
                    let err = ((t[ch] - value[ch]) / value[ch]).abs() as f64;
                    assert!(err < tol, "{what} level {k}: {t:?}");
                }
            }
        }
    };
    for n in [1u32, 3, 8, 32] {
        let base = CubeLevel::filled(n, value);
        for mapping in MAPPINGS {
            let plan = Plan::new(n, &ggx(mapping, Some(9))).unwrap();
            let (out, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            check(&format!("cpu {mapping:?} n={n}"), &out, 1e-6);
            if let Some(gpu) = gpu() {
                let (out, _) = gpu
                    .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                    .unwrap();
                check(&format!("gpu {mapping:?} n={n}"), &out, 2e-5);
            }
        }
    }
}

#[test]
fn level_zero_is_the_source_bit_for_bit() {
    for n in [1u32, 5, 32] {
        let base = noise_cube(n, 900 + n as u64);
        for mapping in MAPPINGS {
            let plan = Plan::new(n, &ggx(mapping, None)).unwrap();
            assert!(plan.levels[0].copy_source);
            assert_eq!(plan.levels[0].source, Source::Base);
            let (out, reports) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            assert_eq!(out.levels[0].texels, base.texels, "cpu n={n}");
            assert_eq!(reports[0].texels_visited, 0);
            if let Some(gpu) = gpu() {
                let (out, _) = gpu
                    .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                    .unwrap();
                assert_eq!(out.levels[0].texels, base.texels, "gpu n={n}");
            }
        }
    }
}

/// ⟨cos θ⟩ of the truncated GGX kernel by a fine 1-D integral over the cone.
fn mean_cos(alpha2: f64, half_angle: f64) -> f64 {
    mean_cos_of(alpha2, half_angle, true)
}

/// The same, of the kernel with (`n_dot_l`) or without its cos θ factor.
fn mean_cos_of(alpha2: f64, half_angle: f64, n_dot_l: bool) -> f64 {
    let steps = 200_000;
    let h = half_angle / steps as f64;
    let (mut m0, mut m1) = (0.0f64, 0.0f64);
    for i in 0..steps {
        let t = (i as f64 + 0.5) * h;
        let mut w = ggx_weight(alpha2, cube::angle_to_chord2(t)) * t.sin();
        if !n_dot_l {
            w /= t.cos();
        }
        m0 += w;
        m1 += w * t.cos();
    }
    m1 / m0
}

#[test]
fn lobe_is_normalised() {
    // Over a linear environment f(d) = 2 + d, a kernel symmetric about the output direction r
    // returns 2 + ⟨cos θ⟩·r: the gather's solid-angle-weighted sum over the texel table must
    // reproduce the lobe's own ⟨cos θ⟩, integrated in 1-D.
    let n = 64;
    let base = CubeLevel::from_fn(n, |f, x, y| {
        let d = cube::texel_direction(f, x, y, n);
        [
            (2.0 + d[0]) as f32,
            (2.0 + d[1]) as f32,
            (2.0 + d[2]) as f32,
            1.0,
        ]
    });
    let plan = Plan::new(n, &ggx(RoughnessMapping::Linear, Some(5))).unwrap();
    let (out, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    for l in &plan.levels[1..] {
        let want = mean_cos(l.cosine_power, l.half_angle_rad);
        let m = l.face_size;
        let mut worst = 0.0f64;
        for face in 0..FACES {
            for y in 0..m {
                for x in 0..m {
                    let d = cube::texel_direction(face, x, y, m);
                    let got = out.levels[l.level as usize].get(face, x, y);
                    for ch in 0..3 {
                        worst = worst.max((got[ch] as f64 - (2.0 + want * d[ch])).abs());
                    }
                }
            }
        }
        println!(
            "level {} (r {:?}, θmax {:.2}°): ⟨cos θ⟩ {want:.6}, worst texel off by {worst:.2e}",
            l.level,
            l.roughness,
            l.half_angle_rad.to_degrees()
        );
        assert!(worst < 2e-4, "level {}: {worst:e}", l.level);
        // Without the N·L factor the mean would be off by far more than that.
        let plain = mean_cos_of(l.cosine_power, l.half_angle_rad, false);
        assert!(
            (plain - want).abs() > 1e-3,
            "level {}: {plain} vs {want}",
            l.level
        );
    }
    // r = 1 (α = 1) is the cosine lobe over the hemisphere: ⟨cos θ⟩ = 2/3 in closed form.
    let last = plan.levels.last().unwrap();
    assert_eq!(last.roughness, Some(1.0));
    let m = mean_cos(last.cosine_power, last.half_angle_rad);
    assert!((m - 2.0 / 3.0).abs() < 1e-6, "{m}");
}

#[test]
fn gpu_matches_cpu_reference() {
    let Some(gpu) = gpu() else { return };
    for (name, base) in [
        ("sun", smooth_cube_with_sun(32)),
        ("noise", noise_cube(16, 77)),
        // Large enough for the wide (workgroup-per-texel) schedule on the rough levels.
        ("sun128", smooth_cube_with_sun(128)),
    ] {
        for mapping in MAPPINGS {
            if name == "sun128" && mapping == RoughnessMapping::Filament {
                continue;
            }
            let plan = Plan::new(base.face_size, &ggx(mapping, None)).unwrap();
            let (c, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            let (g, _) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            for (k, (gl, cl)) in g.levels.iter().zip(&c.levels).enumerate() {
                let cmp = compare_level(gl, cl, 1e-4, 1e-4);
                assert_eq!(
                    cmp.failures,
                    0,
                    "{}",
                    cmp.describe(&format!("{name} {mapping:?} level {k}"))
                );
            }
        }
    }
}

#[test]
fn pyramid_sources_narrow_the_lobe() {
    let mut s = Settings::ggx();
    s.source = Some(SourcePolicy::Pyramid);
    let plan = Plan::new(256, &s).unwrap();
    let exact = Plan::new(256, &Settings::ggx()).unwrap();
    let mut pyramids = 0;
    for (l, e) in plan.levels.iter().zip(&exact.levels) {
        assert_eq!(l.kernel, Kernel::Ggx);
        assert_eq!(
            l.roughness, e.roughness,
            "the contract is the asked roughness"
        );
        if let Source::Pyramid(_) = l.source {
            pyramids += 1;
            assert!(l.cosine_power < e.cosine_power, "{l:?}");
            assert!(l.half_angle_rad <= e.half_angle_rad);
        }
    }
    assert!(pyramids > 0, "{}", plan.table());
    assert_eq!(plan.levels[0].source, Source::Base);
}

#[test]
fn ktx2_and_report_carry_the_roughness_contract() {
    for (flag, mapping) in [
        ("linear", RoughnessMapping::Linear),
        ("filament", RoughnessMapping::Filament),
    ] {
        let dir = scratch(flag);
        let out = dir.join("sky.ktx2");
        run_ok(
            cubefilter()
                .args(["bake", "--preset", "ggx", "--size", "16"])
                .args(["--roughness-mapping", flag, "-o"])
                .arg(&out),
        );
        let bytes = std::fs::read(&out).unwrap();
        let reader = ktx2::Reader::new(&bytes[..]).expect("a valid KTX2 file");
        assert_eq!(reader.header().level_count, 5);
        let kv: Vec<(&str, &[u8])> = reader.key_value_data().collect();
        assert!(kv.iter().any(|(k, _)| *k == "cubefilter.plan"));
        let (_, value) = kv
            .iter()
            .find(|(k, _)| *k == "cubefilter.roughness")
            .expect("cubefilter.roughness in the key/value data");
        let value = value.strip_suffix(&[0]).unwrap_or(value);
        let contract: serde_json::Value = serde_json::from_slice(value).unwrap();
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("sky.ktx2.report.json")).unwrap())
                .unwrap();
        assert_eq!(report["roughness"], contract, "report and KTX2 agree");
        assert_eq!(contract["preset"], "ggx");
        assert_eq!(contract["mapping"], flag);
        assert_eq!(contract["lighting_model"], "ggx-n-dot-l");
        assert_eq!(contract["epsilon"], GGX_EPSILON);
        assert_eq!(contract["level_count"], 5);
        let levels = contract["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 5);
        for (m, l) in levels.iter().enumerate() {
            let r = expected_roughness(mapping, m as u32, 5);
            assert_eq!(l["level"], m as u64);
            assert_eq!(l["face_size"], (16u64 >> m));
            assert_eq!(l["roughness"].as_f64().unwrap(), r);
            assert_eq!(l["alpha"].as_f64().unwrap(), r * r);
            // The shader's lookup inverts the mapping.
            assert!((mapping.level(r, 5) - m as f64).abs() < 1e-12);
        }
    }
}

#[test]
fn cmft_contract_carries_gloss() {
    let plan = Plan::new(16, &Settings::cmft()).unwrap();
    let c = plan.roughness_contract();
    assert_eq!(c.preset, "cmft");
    assert_eq!(c.lighting_model, "phong-brdf");
    assert_eq!(c.levels[0].gloss, Some(1.0));
    assert_eq!(c.levels[0].specular_power, Some(2048.0));
    assert_eq!(c.levels[0].lobe_power, Some(2049.0));
    assert_eq!(c.levels.last().unwrap().gloss, Some(0.0));
}

#[test]
fn pyramid_default_k_follows_the_preset_and_the_flag_overrides_it() {
    // Level 1's source in the dry-run table: the ggx preset's K (1) keeps a 64² pyramid level
    // at 256², the cmft preset's (0.7) and an explicit K beat it either way.
    let source_of_level_1 = |args: &[&str]| {
        let mut all = vec!["--size", "256", "--source", "pyramid"];
        all.extend_from_slice(args);
        dry_run_rows(&all)[1][7].clone()
    };
    assert_eq!(
        cubefilter::plan::Settings::ggx().min_kernel_texels,
        cubefilter::plan::GGX_MIN_KERNEL_TEXELS
    );
    assert_eq!(source_of_level_1(&["--preset", "ggx"]), "64²");
    assert_eq!(
        source_of_level_1(&["--preset", "ggx", "--min-kernel-texels", "2"]),
        "128²"
    );
    assert_eq!(
        source_of_level_1(&["--preset", "ggx", "--min-kernel-texels", "0.7"]),
        "32²"
    );
    assert_eq!(source_of_level_1(&["--preset", "cmft"]), "64²");
    assert_eq!(
        source_of_level_1(&["--preset", "cmft", "--min-kernel-texels", "1.5"]),
        "128²"
    );
}
