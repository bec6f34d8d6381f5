//! Tests of src/io/resample.rs.

use super::*;
use crate::geometry::cube::texel_direction;
use crate::io::latlong_direction;
use crate::io::latlong_source::latlong_energy;

#[test]
fn resampling_in_a_convention_is_a_roll_of_the_default() {
    // A map rolled by a quarter turn, read in the matching convention, gives the same cube
    // (up to rounding: rows near the poles are averaged down on grids of a multiple of 4
    // pixels, which quarter turns map onto themselves).
    let (w, h) = (64, 32);
    let mut image = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let phi = 2.0 * PI * (x as f64 + 0.5) / w as f64;
            let theta = PI * (y as f64 + 0.5) / h as f64;
            let r = 2.0 + phi.sin() * theta.sin();
            let g = 2.0 + (2.0 * phi).cos() * theta.sin();
            image.set(x, y, [r as f32, g as f32, 1.0, 1.0]);
        }
    }
    let reference = latlong_to_cube(&image, 8);
    for (c, quarters) in [
        (LatLongConvention::U0NegZ, 1),
        (LatLongConvention::U0PosX, 2),
        (LatLongConvention::U0PosZ, 3),
    ] {
        // Pixel x of the rolled map shows what the default map has at x + W·quarters/4.
        let mut rolled = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                rolled.set(x, y, image.get((x + w * quarters / 4) % w, y));
            }
        }
        let cube = latlong_to_cube_with(&rolled, 8, c);
        for (a, b) in cube.texels.iter().zip(&reference.texels) {
            for ch in 0..3 {
                assert!(
                    (a[ch] - b[ch]).abs() <= 1e-5 * b[ch],
                    "{c:?}: {a:?} vs {b:?}"
                );
            }
        }
    }
}

#[test]
fn constant_map_gives_constant_cube() {
    let value = [0.25, 3.0, 1234.5, 1.0];
    let image = Image::filled(64, 32, value);
    for n in [1, 2, 3, 7, 16, 64] {
        let cube = latlong_to_cube(&image, n);
        for t in &cube.texels {
            for c in 0..4 {
                assert!(((t[c] - value[c]) / value[c]).abs() <= 1e-6, "n={n}: {t:?}");
            }
        }
    }
}

#[test]
fn gradient_map_orientation_matches_convention() {
    // Encode the direction in the map; the cube texel must then hold (about) its own direction.
    let (w, h) = (256, 128);
    let mut image = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let d = latlong_direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            image.set(x, y, [d[0] as f32, d[1] as f32, d[2] as f32, 1.0]);
        }
    }
    let n = 16;
    let cube = latlong_to_cube(&image, n);
    for face in 0..FACES {
        for (x, y) in [(0, 0), (5, 9), (15, 15), (8, 0)] {
            let d = texel_direction(face, x, y, n);
            let t = cube.get(face, x, y);
            let err: f64 = (0..3)
                .map(|c| (t[c] as f64 - d[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(err < 0.05, "face {face} ({x}, {y}): {t:?} vs {d:?}");
        }
    }
}

/// A one-pixel "sun" at many places, from the equator to the poles and across face edges,
/// into cubes from much coarser to finer than the map: its energy must land once.
#[test]
fn sun_smaller_than_a_texel_keeps_its_energy() {
    let (w, h) = (256, 128);
    // A fixed pseudo-random set of positions, plus rows at and next to the poles.
    let mut state = 12345u64;
    let mut next = |m: u32| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) % m as u64) as u32
    };
    let mut positions: Vec<(u32, u32)> = (0..16).map(|_| (next(w), next(h))).collect();
    positions.extend([
        (0, 0),
        (77, 1),
        (150, 3),
        (64, 125),
        (200, 127),
        (128, 64),
        (32, 64),
    ]);
    // From one texel per face (the map is halved first) to finer than the map.
    assert_sun_energy_kept(w, h, &positions, &[1, 3, 8, 16, 32, 50, 64, 150]);
}

/// A one-pixel sun at each of `positions` in a `w × h` map, into cubes of each of `sizes`:
/// the worst energy error over them all must be about 1 %.
fn assert_sun_energy_kept(w: u32, h: u32, positions: &[(u32, u32)], sizes: &[u32]) {
    let mut worst = (0.0f64, 0, 0, 0);
    let mut image = Image::new(w, h);
    for &(sx, sy) in positions {
        image.pixels.fill([0.0; 4]);
        image.set(sx, sy, [1.0e4, 2.0e4, 5.0e3, 1.0]);
        let expected = latlong_energy(&image);
        for &n in sizes {
            let got = latlong_to_cube(&image, n).energy();
            for c in 0..3 {
                let rel = ((got[c] - expected[c]) / expected[c]).abs();
                if rel > worst.0 {
                    worst = (rel, sx, sy, n);
                }
            }
        }
    }
    let (error, x, y, n) = worst;
    eprintln!("worst sun energy error {error:.4} at ({x}, {y}) n={n}");
    assert!(
        error < 0.012,
        "sun energy off by {error:.4} at ({x}, {y}) n={n}"
    );
}

/// Maps much finer than the cube (halved to twice the cube's resolution, then 9–18 taps
/// per texel axis at a face centre, fewer off it): a one-pixel sun in a 2048×1024 map, 10
/// to 80 source pixels per texel axis, still lands once, to about 1 %.
#[test]
fn sun_in_a_large_map_keeps_its_energy() {
    let positions = [
        (0, 0),
        (700, 3),
        (1111, 200),
        (1500, 511),
        (333, 512),
        (90, 1020),
        (1024, 777),
    ];
    assert_sun_energy_kept(2048, 1024, &positions, &[8, 16, 24, 64]);
}

/// The shared walks (four side faces at once, ±Y as mirrored pairs) give what every face's
/// own taps give, row by row, up to the order of their f32 partial sums: on maps with HDR
/// spikes and zeros, with and without halving and reduced polar rows, odd sizes included.
#[test]
fn shared_walks_match_each_face_walked_alone() {
    let mut state = 99u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for (w, h, sizes) in [
        (64, 32, &[1u32, 2, 5, 16, 33][..]),
        (256, 128, &[3, 7, 24][..]),
    ] {
        let mut image = Image::new(w, h);
        for p in image.pixels.iter_mut() {
            let spike = if next() < 0.01 { 1e4 } else { 1.0 };
            *p = [next() * spike, next(), (next() - 0.2).max(0.0), 1.0];
        }
        for &n in sizes {
            let prepared = Prepared::new(Cow::Borrowed(&image), n, LatLongConvention::U0PosX);
            let source = prepared.source();
            let faces = &prepared.taps.faces;
            let mut texels = vec![[0.0f32; 4]; FACES * (n as usize).pow(2)];
            integrate(faces, &source, n, &Work::rows(n), &mut texels);
            let mut sums = RowSums::new(n as usize, faces[0].axis.coords.len());
            let rows = texels.chunks(n as usize).enumerate();
            for (g, row) in rows {
                let (face, y) = (g / n as usize, (g % n as usize) as u32);
                let mut alone = vec![[0.0f32; 4]; n as usize];
                let whole = [0..n as usize, 0..0];
                faces[face].integrate_row(&source, y, &whole, &mut sums, &mut alone, None);
                for (a, b) in row.iter().zip(&alone) {
                    for c in 0..4 {
                        let tolerance = 2e-6 * b[c].abs().max(1e-3);
                        assert!(
                            (a[c] - b[c]).abs() <= tolerance,
                            "{w}×{h} → {n}², face {face} row {y}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }
}

/// The ±Y tap rows computed from their mirrored half are every tap's own weight, u and θ,
/// in every convention, for odd and even tap counts.
#[test]
fn polar_tap_rows_from_their_mirrored_half_are_each_taps_own() {
    for convention in [LatLongConvention::U0PosX, LatLongConvention::Gltf] {
        for (n, taps) in [(1u32, 3u32), (5, 4), (8, 5), (33, 12)] {
            for face in [2, 3] {
                let f = FaceTaps::new(face, n, taps, convention.u_shift());
                assert!(f.columns.is_none(), "face {face} is polar");
                let count = f.axis.coords.len();
                let mut sums = RowSums::new(n as usize, count);
                for &b in &f.axis.coords {
                    f.tap_row(b, 0..count, &mut sums);
                    for (i, &a) in f.axis.coords.iter().enumerate() {
                        let DVec3 { x, y, z } = face_point(face, a, b);
                        let u = f.shifted(0.5 + atan2(z, x) / (2.0 * PI));
                        // u and u ± 1 are the same longitude.
                        let du = (sums.tap_u[i] - u).abs();
                        assert!(
                            du.min(1.0 - du) < 1e-12,
                            "{n} {face} {i}: u {} vs {u}",
                            sums.tap_u[i]
                        );
                        let theta = atan2((x * x + z * z).sqrt(), y);
                        assert!((sums.tap_theta[i] - theta).abs() < 1e-12, "θ");
                        let r2 = 1.0 + a * a + b * b;
                        let w = (1.0 / (r2 * r2.sqrt())) as f32;
                        assert!((sums.tap_weight[i] - w).abs() <= 1e-7 * w, "weight");
                    }
                }
            }
        }
    }
}

#[test]
fn consuming_and_borrowing_give_the_same_cube() {
    let mut image = Image::new(128, 64);
    for (i, p) in image.pixels.iter_mut().enumerate() {
        *p = [(i % 17) as f32, (i % 5) as f32 * 100.0, 1.0, 1.0];
    }
    for n in [4, 16, 40] {
        let borrowed = latlong_to_cube(&image, n);
        let consumed = latlong_into_cube(image.clone(), n, LatLongConvention::Gltf);
        assert_eq!(borrowed, consumed, "n={n}");
    }
}
