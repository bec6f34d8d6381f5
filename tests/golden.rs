//! The second oracle: results of an independent brute-force implementation (numpy, f64, all
//! texels, itself checked against cmft) in tests/data/golden. If the GPU path and the CPU
//! reference shared a misunderstanding, these would catch it.

mod common;

use std::path::Path;

use cubefilter::gpu::GpuOptions;
use cubefilter::io;
use cubefilter::plan::{Fixup, FixupMode, Kernel, Plan, Schedule, Settings};
use cubefilter::reference::{self, Walk};
use cubefilter::{CubeLevel, Cubemap};

use common::*;

fn golden_dir() -> std::path::PathBuf {
    test_data().join("golden")
}

fn read_cross(path: &Path) -> CubeLevel {
    let image = io::read_exr(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    io::cross_to_cube(&image).unwrap()
}

fn read_case(name: &str, levels: usize) -> Cubemap {
    Cubemap {
        levels: (0..levels)
            .map(|k| read_cross(&golden_dir().join(name).join(format!("level_{k}.exr"))))
            .collect(),
    }
}

/// Solid-angle-weighted relative L1 of a level against the golden one, and the share of
/// texels off by more than 1e-3 relative.
fn level_error(a: &CubeLevel, g: &CubeLevel) -> (f64, f64) {
    let n = a.face_size;
    let table = cubefilter::geometry::cube::texel_table(n);
    let (mut diff, mut total, mut off) = (0.0, 0.0, 0usize);
    for (i, (x, y)) in a.texels.iter().zip(&g.texels).enumerate() {
        let w = table[i].solid_angle;
        let mut worst = 0.0f64;
        for ch in 0..3 {
            let d = (x[ch] as f64 - y[ch] as f64).abs();
            diff += w * d;
            total += w * (y[ch] as f64).abs();
            worst = worst.max(d / (y[ch] as f64).abs().max(1e-6));
        }
        if worst > 1e-3 {
            off += 1;
        }
    }
    (diff / total, off as f64 / a.texels.len() as f64)
}

fn cubemapgen_settings(kernel: Kernel) -> Settings {
    let mut s = Settings::cubemapgen();
    s.kernel = kernel;
    s.schedule = Schedule::CubeMapGen {
        base_angle_deg: 8.0,
        mip_angle_deg: 10.0,
        mip_scale: 2.0,
    };
    s.levels = Some(5);
    // The preset's own fixup (pull-hermite, width 1) is not what the fixup-none cases ran.
    s.fixup = Fixup::NONE;
    s
}

fn cmft_settings() -> Settings {
    let mut s = Settings::cmft();
    s.levels = Some(5);
    s
}

fn with_fixup(mut s: Settings, mode: FixupMode, width_texels: u32) -> Settings {
    s.fixup = Fixup { mode, width_texels };
    s
}

/// (case, settings, max relative L1 per level, max share of texels off by > 1e-3).
fn cases() -> Vec<(String, Settings, f64, f64)> {
    let mut cases: Vec<(String, Settings, f64, f64)> = fixup_none_cases()
        .into_iter()
        .map(|(name, s, l1, off)| (name.to_string(), s, l1, off))
        .collect();
    // The same kernels with the edge fixup run on every level before it becomes the next
    // level's source (tolerances as for the fixup-none cases of each kernel).
    for (kernel, name, l1, off) in [
        (Kernel::Cone, "cone", 1e-6, 0.0),
        (Kernel::Cosine, "cosine", 1e-6, 0.0),
        (Kernel::Disc, "disc", 1e-5, 0.01),
        (Kernel::Gaussian, "gaussian", 1e-5, 0.01),
    ] {
        for (mode, mode_name, width) in [
            (FixupMode::PullHermite, "pull-hermite", 2),
            (FixupMode::PullLinear, "pull-linear", 3),
        ] {
            cases.push((
                format!("cubemapgen_{name}_base8_mip10_scale2_fixup-{mode_name}-w{width}"),
                with_fixup(cubemapgen_settings(kernel), mode, width),
                l1,
                off,
            ));
        }
    }
    cases
}

fn fixup_none_cases() -> Vec<(&'static str, Settings, f64, f64)> {
    vec![
        (
            "cmft_phong-brdf_gloss10_bias1_levels5",
            cmft_settings(),
            1e-6,
            0.0,
        ),
        (
            "cubemapgen_cone_base8_mip10_scale2_fixup-none-w1",
            cubemapgen_settings(Kernel::Cone),
            1e-6,
            0.0,
        ),
        (
            "cubemapgen_cosine_base8_mip10_scale2_fixup-none-w1",
            cubemapgen_settings(Kernel::Cosine),
            1e-6,
            0.0,
        ),
        // A disc's (and less so a Gaussian's) weight jumps at the rim: a texel within rounding of
        // the boundary may fall either side (the golden README says to expect this).
        (
            "cubemapgen_disc_base8_mip10_scale2_fixup-none-w1",
            cubemapgen_settings(Kernel::Disc),
            1e-5,
            0.01,
        ),
        (
            "cubemapgen_gaussian_base8_mip10_scale2_fixup-none-w1",
            cubemapgen_settings(Kernel::Gaussian),
            1e-5,
            0.01,
        ),
    ]
}

fn check(backend: &str, bake: &dyn Fn(&CubeLevel, &Plan) -> Cubemap) {
    let input = read_cross(&golden_dir().join("input_city_16.exr"));
    assert_eq!(input.face_size, 16);
    let mut failures = Vec::new();
    for (name, settings, max_l1, max_off) in cases() {
        let plan = Plan::new(16, &settings).unwrap();
        let ours = bake(&input, &plan);
        let golden = read_case(&name, plan.levels.len());
        for (k, (a, g)) in ours.levels.iter().zip(&golden.levels).enumerate() {
            let (l1, off) = level_error(a, g);
            println!(
                "{backend} {name} level {k}: relative L1 {l1:.2e}, texels off {:.2} %",
                100.0 * off
            );
            if l1 > max_l1 || off > max_off {
                failures.push(format!(
                    "{name} level {k}: relative L1 {l1:.2e} (max {max_l1:.0e}), {:.2} % texels off",
                    100.0 * off
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{backend} disagrees with the golden results:\n{}",
        failures.join("\n")
    );
}

#[test]
fn cpu_reference_matches_golden() {
    check("cpu", &|input, plan| {
        reference::bake(input, plan, Walk::Regions, &mut |_| {}).0
    });
}

#[test]
fn gpu_matches_golden() {
    let Some(gpu) = gpu() else { return };
    check("gpu", &|input, plan| {
        gpu.bake(input, plan, &GpuOptions::default(), &mut |_| {})
            .unwrap()
            .0
    });
}
