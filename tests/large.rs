//! Numerics at the top of the size range (issue 14): at 2048² (and, `#[ignore]`d for time, at
//! 4096²) a sunlit map's levels are gathered on the GPU at sampled texels and compared with the
//! f64 reference there, the one-texel cone also at every texel of each face's first two rows
//! (see `the_narrowest_cone_baked_at_4096_matches_f64`). At these sizes every level and the base exceed lavapipe's 128 MiB
//! binding, so the gathers read the source through windows (src/gpu/window.rs), and a wide
//! cone sums up to 5·10⁷ taps in f32: the test bounds that accumulation error (DESIGN.md §4).
//! Odd sizes run on a device limited to 1 MiB bindings, through which 1023² is windowed.

mod common;

use std::sync::OnceLock;

use common::{
    assert_patch_matches, gpu, patched_plan, probes_of, smooth_cube, smooth_cube_with_sun,
};
use cubefilter::exec::{Executor, Probe};
use cubefilter::gpu::{Gpu, GpuOptions};
use cubefilter::measure::scenes::add_sun;
use cubefilter::plan::{Fixup, LevelPlan, Plan, Settings};
use cubefilter::reference::Reference;
use cubefilter::CubeLevel;
use glam::DVec3;

/// Relative error every sampled texel must keep, GPU against f64.
const TOLERANCE: f64 = 1e-5;

/// A smooth sky with an outdoor sun: a 0.53° disc at 3·10⁴ × the sky.
fn sunlit(n: u32) -> (CubeLevel, DVec3) {
    let mut level = smooth_cube(n);
    let sun = DVec3::new(0.3, 0.8, -0.5).normalize();
    add_sun(&mut level, sun, 0.53, [3e4, 2.8e4, 2.5e4]);
    (level, sun)
}

/// `count` texels of level `lp` spread over its faces, plus its corners' and the texel the sun
/// lies in: where seams and the sun make the sums hardest.
fn sample(lp: &LevelPlan, count: u32, sun: DVec3) -> Vec<u32> {
    let n = lp.face_size;
    let all = 6 * n * n;
    let mut texels: Vec<u32> = (0..count)
        .map(|k| ((k as u64 * all as u64 + all as u64 / 2) / count as u64) as u32)
        .collect();
    texels.extend([0, n - 1, n * n - 1, all - 1]);
    let (face, a, b) = cubefilter::geometry::cube::direction_to_face(sun);
    let at = |s: f64| (((s + 1.0) * 0.5 * n as f64) as u32).min(n - 1);
    texels.push((face as u32 * n + at(b)) * n + at(a));
    texels.sort_unstable();
    texels.dedup();
    texels
}

/// The worst relative difference of `gpu` from `reference` over every channel of every texel.
fn worst(gpu: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    gpu.iter()
        .zip(reference)
        .flat_map(|(g, r)| (0..3).map(move |c| (g[c] as f64, r[c] as f64)))
        .map(|(g, r)| (g - r).abs() / r.abs().max(1e-30))
        .fold(0.0, f64::max)
}

/// Every level of `settings` at face size `n` gathered from the sunlit base at `per_level`
/// sampled texels, on `g` and in f64; fails naming the worst level.
fn every_level_matches_f64(g: &Gpu, n: u32, settings: &Settings, per_level: u32) {
    let (base, sun) = sunlit(n);
    let plan = Plan::new(n, settings).unwrap();
    let levels: Vec<LevelPlan> = plan
        .levels
        .iter()
        .filter(|l| !l.copy_source)
        .map(|l| plan.exact_level(l.level))
        .collect();
    let lists: Vec<Vec<u32>> = levels.iter().map(|l| sample(l, per_level, sun)).collect();
    let probes = probes_of(&levels, &lists);
    let on_gpu = g.probe(&base, &probes, &GpuOptions::default()).unwrap();
    let in_f64 = Reference::default().probe(&base, &probes).unwrap();
    for ((lp, a), b) in levels.iter().zip(&on_gpu).zip(&in_f64) {
        let e = worst(a, b);
        eprintln!(
            "{n}²: level {} ({}², half-angle {:.3}°): worst relative difference {e:.2e} over {} texels",
            lp.level,
            lp.face_size,
            lp.half_angle_rad.to_degrees(),
            a.len()
        );
        assert!(
            e <= TOLERANCE,
            "{n}² level {}: {e:.2e} > {TOLERANCE:e}",
            lp.level
        );
    }
}

/// The narrowest cone (CubeMapGen's level 0, one texel) baked whole on `g` at face size `n`,
/// against f64 at sampled texels: the gather's output windows too.
fn narrowest_bake_matches_f64(g: &Gpu, n: u32) {
    let (base, sun) = sunlit(n);
    let mut s = Settings::cubemapgen();
    s.levels = Some(1);
    // The fixup changes edge texels after the gather; this compares the gather.
    s.fixup = Fixup::NONE;
    let plan = Plan::new(n, &s).unwrap();
    let cube = g
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap()
        .0;
    let lp = plan.exact_level(0);
    let mut texels = sample(&lp, 4096, sun);
    // And every texel of each face's first two rows: next to the edges a one-texel cone's rim
    // passes closest to neighbouring texel centres (about 1/N relative).
    texels.extend((0..6).flat_map(|f| f * n * n..f * n * n + 2 * n));
    texels.sort_unstable();
    texels.dedup();
    let reference = Reference::default()
        .probe(
            &base,
            &[Probe {
                level: &lp,
                texels: &texels,
            }],
        )
        .unwrap();
    let baked: Vec<[f32; 3]> = texels
        .iter()
        .map(|&t| {
            let v = cube.levels[0].texels[t as usize];
            [v[0], v[1], v[2]]
        })
        .collect();
    let e = worst(&baked, &reference[0]);
    eprintln!("{n}²: baked level 0: worst relative difference {e:.2e}");
    assert!(e <= TOLERANCE, "{n}²: {e:.2e} > {TOLERANCE:e}");
}

#[test]
fn every_ggx_level_at_2048_matches_f64_on_sampled_texels() {
    let Some(g) = gpu() else { return };
    every_level_matches_f64(g, 2048, &Settings::ggx(), 4);
}

#[test]
fn the_narrowest_cone_baked_at_2048_matches_f64() {
    let Some(g) = gpu() else { return };
    narrowest_bake_matches_f64(g, 2048);
}

#[test]
#[ignore = "4096² takes minutes on lavapipe: run with --ignored"]
fn every_ggx_level_at_4096_matches_f64_on_sampled_texels() {
    let Some(g) = gpu() else { return };
    every_level_matches_f64(g, 4096, &Settings::ggx(), 4);
}

/// CubeMapGen's one-texel cone has the radius atan(1/N), and next to a face's edges the angle
/// between neighbouring texel centres falls towards 1/N, so those neighbours sit off the rim by
/// about 1/N relative: less, at 4096², than f32 unit directions resolve of so narrow a cone's
/// squared chord (about 4e-4). With the chord taken from face points (FLAG_PRECISE_RIM) f32
/// decides them as f64 does; before, 0.14 % of a whole 4096² bake's texels were over 1e-5 (by a
/// neighbour's weight, 2.95e-4 on this sample; 5.9e-4 on the 2048² test's edge rows).
#[test]
#[ignore = "4096² takes minutes on lavapipe: run with --ignored"]
fn the_narrowest_cone_baked_at_4096_matches_f64() {
    let Some(g) = gpu() else { return };
    narrowest_bake_matches_f64(g, 4096);
}

/// A device of its own whose bindings hold at most 1 MiB, so that an odd 1023² is windowed.
fn small_bindings() -> Option<&'static Gpu> {
    gpu()?;
    static GPU: OnceLock<Gpu> = OnceLock::new();
    Some(GPU.get_or_init(|| {
        let g = Gpu::new().expect("a second device on the adapter");
        g.limit_bindings(1 << 20);
        g
    }))
}

#[test]
fn a_patch_through_windows_gathers_its_tiles_as_the_whole_level_does() {
    // 1 MiB bindings window a 128² level (six faces of 16-byte texels are 1.5 MiB): a patch's
    // tiles are cut at the windows' rows and each piece gathered through its own window.
    let Some(g) = small_bindings() else { return };
    let n = 128;
    assert!(!g.binding_limits().fits_whole(n));
    let base = smooth_cube_with_sun(n);
    let mut settings = Settings::cmft();
    settings.levels = Some(2);
    let plan = Plan::new(n, &settings).unwrap();
    let patched = patched_plan(&plan);
    let options = GpuOptions::default();
    let (whole, _) = g.bake(&base, &plan, &options, &mut |_| {}).unwrap();
    let (part, _) = g.bake(&base, &patched, &options, &mut |_| {}).unwrap();
    assert_patch_matches("windowed 128²", &patched, &part, &whole);
}

#[test]
fn odd_sizes_match_f64_with_1023_through_windows() {
    let Some(g) = small_bindings() else { return };
    // 3², 5² and 7² fit one binding (the smallest limit a device takes, 4 KiB, would still
    // hold 5²); 1023² does not, and its rows do not split evenly into windows.
    let limits = g.binding_limits();
    assert!(limits.fits_whole(7) && !limits.fits_whole(1023));
    assert!(limits.windows(1023, 1).len() > 6);
    for n in [3, 5, 7, 1023] {
        narrowest_bake_matches_f64(g, n);
        every_level_matches_f64(g, n, &Settings::cmft(), 8);
    }
}
