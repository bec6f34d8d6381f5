//! Every WGSL pass against its same-named f64 mirror in `reference/`, one pass at a time, on
//! HDR noise with a sun: weight.wgsl ↔ reference/weight.rs and each reduce.wgsl entry point ↔
//! reference/reduce.rs. (gather, fixup and sh have theirs in tests/gather.rs, tests/fixup.rs
//! and tests/sh.rs.)

mod common;

use cubefilter::geometry::cube;
use cubefilter::reference::{reduce, weight};
use cubefilter::CubeLevel;

use common::*;

/// A test cube: log-uniform noise over [1e-3, 1e3] with one texel at 1e5.
fn input(n: u32) -> CubeLevel {
    let mut level = noise_cube(n, 7);
    level.set(2, n / 3, n / 2, [1e5, 5e4, 2e4, 1.0]);
    level
}

/// f64 texels as a level of f32, what the GPU stores.
fn as_level(face_size: u32, texels: &[[f64; 4]]) -> CubeLevel {
    CubeLevel {
        face_size,
        texels: texels.iter().map(|t| t.map(|v| v as f32)).collect(),
    }
}

fn assert_close(what: &str, actual: &CubeLevel, expected: &CubeLevel, rel: f64, abs: f64) {
    let c = compare_level(actual, expected, rel, abs);
    assert_eq!(c.failures, 0, "{}", c.describe(what));
    // The alpha channel too (compare_level reads RGB).
    for (i, (a, e)) in actual.texels.iter().zip(&expected.texels).enumerate() {
        let (a, e) = (a[3] as f64, e[3] as f64);
        assert!(
            (a - e).abs() <= rel * e.abs() + 1e-30,
            "{what}: alpha of texel {i}: {a} vs {e}"
        );
    }
}

#[test]
fn weight_pass_matches_its_mirror() {
    let Some(gpu) = gpu() else { return };
    for (n, solid_angle) in [(1, true), (5, true), (16, true), (16, false)] {
        let level = input(n);
        let table = cube::texel_table(n);
        let want = as_level(n, &weight::weight(&level, &table, solid_angle));
        let got = gpu.weight_level(&level, solid_angle).unwrap();
        // One f32 rounding of Ω (built in f64) and one of the product.
        assert_close(
            &format!("weight {n}² solid angle {solid_angle}"),
            &got,
            &want,
            3e-7,
            0.0,
        );
    }
}

/// The accuracy check weighs the base on the host as it uploads it (`Gpu::weight_level_on_host`
/// reads that upload back): the same bits as weight.wgsl on the device, at sizes that are not
/// powers of two, at 41² over its six runs (a face each), and at 150² over two threads' parts
/// of the mapping (`source_texture::fill_mapped`, from 2 × 65536 texels).
#[test]
fn the_host_weighting_is_the_weight_pass_bit_for_bit() {
    let Some(gpu) = gpu() else { return };
    for (n, solid_angle) in [(1, true), (5, true), (41, true), (41, false), (150, true)] {
        let level = input(n);
        let host = gpu.weight_level_on_host(&level, solid_angle).unwrap();
        let device = gpu.weight_level(&level, solid_angle).unwrap();
        assert_eq!(host.face_size, n);
        for (i, (h, d)) in host.texels.iter().zip(&device.texels).enumerate() {
            assert_eq!(
                h.map(f32::to_bits),
                d.map(f32::to_bits),
                "{n}² solid angle {solid_angle}, texel {i}: {h:?} vs {d:?}"
            );
        }
    }
}

#[test]
fn reduce_passes_match_their_mirrors() {
    let Some(gpu) = gpu() else { return };
    for n in [2u32, 6, 32] {
        let level = input(n);
        let table = cube::texel_table(n);
        let got = gpu.reduce_passes(&level).unwrap();
        let what = |pass: &str| format!("{pass} {n}²");
        // Sums of four f32 products, normalised: a few ulps.
        assert_close(
            &what("reduce"),
            &got.parent,
            &reduce::reduce(&level),
            1e-6,
            0.0,
        );
        let moments = reduce::level_moments(&level, &table);
        // Directions and solid angles rounded to f32 once: the xyz moments of a texel whose
        // direction component is near 0 are absolute, not relative, errors.
        assert_close(
            &what("moments_base"),
            &got.moments,
            &as_level(n, &moments),
            1e-6,
            1e-6,
        );
        let parent = reduce::reduce_moments(&moments, n);
        assert_close(
            &what("moments_reduce"),
            &got.parent_moments,
            &as_level(n / 2, &parent),
            1e-6,
            1e-6,
        );
        // The same sums in one pass from the level.
        assert_close(
            &what("moments_base_halved"),
            &got.halved_moments,
            &as_level(n / 2, &parent),
            1e-6,
            1e-6,
        );
        let taps: Vec<[f64; 4]> = moments.iter().map(|&m| reduce::moments_final(m)).collect();
        // The spread v = 1 − |Σ L·Ω·d|/Σ L·Ω is 0 for a single texel: it cancels to ~1e-7.
        let c = compare_level(&got.taps, &as_level(n, &taps), 1e-6, 1e-6);
        assert_eq!(c.failures, 0, "{}", c.describe(&what("moments_final")));
        for (g, w) in got.taps.texels.iter().zip(&taps) {
            assert!(
                (g[3] as f64 - w[3]).abs() < 5e-7,
                "moments_final spread {} vs {}",
                g[3],
                w[3]
            );
        }
    }
}

#[test]
fn reduce_passes_refuse_odd_faces() {
    let Some(gpu) = gpu() else { return };
    let err = gpu.reduce_passes(&input(5)).unwrap_err().to_string();
    assert!(err.contains("even face size"), "{err}");
}
