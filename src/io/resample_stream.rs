//! Lat-long maps resampled a band of rows at a time, so that a 16384×8192 map (2 GiB as RGBA
//! f32) is never held whole: the rows are read from both poles towards the equator, each item
//! of the resampling is made as soon as every row its taps read is loaded, and a row is
//! dropped once no item left reads it. The cube is the same, texel for texel, as
//! [`latlong_into_cube`](super::latlong_into_cube) makes from the whole map: items only split
//! the rows' texels, and each texel's taps and sums are the same.

use std::f64::consts::PI;
use std::ops::Range;
use std::time::Instant;

use super::{integrate, Taps, Work};
use crate::geometry::cube::FACES;
use crate::io::latlong::LatLongConvention;
use crate::io::latlong_source::{reduce_row_in_place, NumberedRows, TapSource};
use crate::{CubeLevel, Result};

/// Where a streamed resampling gets its map's rows.
pub(in crate::io) trait RowSupply {
    /// Rows of the map (as halved, see [`latlong_halvings`](super::latlong_halvings)),
    /// sanitized, at full width: one for every row index in `rows`, in any order.
    fn load(&mut self, rows: &[Range<u32>]) -> Result<NumberedRows>;

    /// Bytes of rows it holds that were not asked for yet (the rest of a decoded chunk).
    fn held_bytes(&self) -> u64 {
        0
    }
}

/// Texels an item makes per row (and as many in its mirrored row): its taps then read a few
/// dozen map rows at most, so that rows can be dropped soon after they are loaded.
const PIECE: u32 = 32;

/// What [`stream_into_cube`] made and what it cost.
pub(in crate::io) struct Streamed {
    pub cube: CubeLevel,
    /// Wall time spent in [`RowSupply::load`], milliseconds; the rest of the call resampled.
    pub load_ms: f64,
    /// The most bytes of map rows held at once, the supply's included.
    pub peak_row_bytes: u64,
}

/// Bytes of map rows [`stream_into_cube`] loads at a time for a cube of face size `n`: a
/// quarter of the cube, and at least 64 MiB, so that a map of up to 2048×1024 is read at once.
pub(in crate::io) fn band_bytes(n: u32) -> u64 {
    (16 * FACES as u64 * (n as u64).pow(2) / 4).max(64 << 20)
}

/// The cube of face size `n` of a `width × height` lat-long map (as halved) in `convention`,
/// its rows loaded from `supply` about `band` bytes at a time.
pub(in crate::io) fn stream_into_cube(
    width: u32,
    height: u32,
    n: u32,
    convention: LatLongConvention,
    band: u64,
    supply: &mut dyn RowSupply,
) -> Result<Streamed> {
    let taps = Taps::new(width, height, n, convention);
    let h = height;
    let max_depth = (h - 1) / 2;
    let mut work: Vec<(Work, (u32, u32))> = Work::pieces(n, PIECE)
        .into_iter()
        .map(|w| (w, depths(&w, n, h)))
        .collect();
    work.sort_by_key(|&(_, (_, deepest))| deepest);
    // Depths a band adds: its rows at both poles' ends.
    let step = (band / (2 * 16 * width as u64)).clamp(1, h as u64) as u32;
    let mut rows: Vec<Vec<[f32; 4]>> = vec![Vec::new(); h as usize];
    let mut texels = vec![[0.0f32; 4]; FACES * (n as usize).pow(2)];
    let (mut load_ms, mut held, mut peak_row_bytes) = (0.0, 0u64, 0u64);
    let (mut next, mut from) = (0, 0);
    while next < work.len() {
        let to = (from + step - 1).max(work[next].1 .1).min(max_depth);
        let start = Instant::now();
        let bands = rows_of_depths(from, to, h);
        let loaded = supply.load(&bands)?;
        load_ms += start.elapsed().as_secs_f64() * 1e3;
        for (r, mut row) in loaded {
            let m = taps.widths[r as usize];
            reduce_row_in_place(&mut row, m);
            row.truncate(m as usize);
            row.shrink_to_fit();
            held += 16 * row.len() as u64;
            rows[r as usize] = row;
        }
        let missing = bands
            .iter()
            .cloned()
            .flatten()
            .find(|&r| rows[r as usize].is_empty());
        assert!(
            missing.is_none(),
            "row {missing:?} was asked for and not given"
        );
        peak_row_bytes = peak_row_bytes.max(held + supply.held_bytes());
        let end = next + work[next..].partition_point(|&(_, (_, deepest))| deepest <= to);
        let items: Vec<Work> = work[next..end].iter().map(|&(w, _)| w).collect();
        let source = TapSource::from_rows(rows.iter().map(Vec::as_slice).collect(), &taps.knots);
        integrate(&taps.faces, &source, n, &items, &mut texels);
        (next, from) = (end, to + 1);
        // Rows shallower than every item left's shallowest are read by none of them.
        let keep = work[next..]
            .iter()
            .map(|&(_, (d, _))| d)
            .min()
            .unwrap_or(u32::MAX);
        for (r, row) in rows.iter_mut().enumerate() {
            if !row.is_empty() && depth(r as u32, h) < keep {
                held -= 16 * row.len() as u64;
                *row = Vec::new();
            }
        }
    }
    Ok(Streamed {
        cube: CubeLevel {
            face_size: n,
            texels,
        },
        load_ms,
        peak_row_bytes,
    })
}

/// Rows from the nearer pole: 0 for the first and last row of an H-row map.
fn depth(row: u32, h: u32) -> u32 {
    row.min(h - 1 - row)
}

/// The rows of depths `from..=to` of an H-row map, as at most two ranges (top and bottom).
fn rows_of_depths(from: u32, to: u32, h: u32) -> Vec<Range<u32>> {
    let top = from..to + 1;
    // Bottom rows H − 1 − d; on an odd map the middle row is the top range's.
    let bottom = (h - 1 - to).max(to + 1)..h - from;
    [top, bottom]
        .into_iter()
        .filter(|r| !r.is_empty())
        .collect()
}

/// The shallowest and deepest rows (see [`depth`]) the taps of `work` read in an H-row map
/// for a cube of face size `n`: from bounds of its taps' polar angles, widened by two rows for
/// the interpolation between rows (whose knots sit within 0.075 of a row of its centre) and
/// rounding. Its mirrored row (−Y's, or the side faces' N − 1 − y) reads the mirrored map rows,
/// of the same depths.
fn depths(work: &Work, n: u32, h: u32) -> (u32, u32) {
    let (t0, t1) = work.theta_range(n);
    let last = (h - 1) as f64;
    let row =
        |theta: f64, margin: f64| (theta * h as f64 / PI + margin).floor().clamp(0.0, last) as u32;
    let (r0, r1) = (row(t0, -2.0), row(t1, 2.0));
    let (d0, d1) = (depth(r0, h), depth(r1, h));
    let max_depth = (h - 1) / 2;
    let crosses = |r: u32| r0 <= r && r <= r1;
    let deepest = if crosses(max_depth) || crosses(h - 1 - max_depth) {
        max_depth
    } else {
        d0.max(d1)
    };
    (d0.min(d1), deepest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;

    use crate::io::latlong_source::{latlong_halvings, reduce_latlong};
    use crate::io::{latlong_to_cube_with, Image};

    /// Rows of an image in memory, counting what was asked for.
    struct InMemory<'a> {
        image: &'a Image,
        loads: usize,
        given: Vec<u32>,
    }

    impl RowSupply for InMemory<'_> {
        fn load(&mut self, rows: &[Range<u32>]) -> Result<NumberedRows> {
            self.loads += 1;
            let w = self.image.width as usize;
            Ok(rows
                .iter()
                .cloned()
                .flatten()
                .map(|r| {
                    self.given.push(r);
                    let start = r as usize * w;
                    (r, self.image.pixels[start..start + w].to_vec())
                })
                .collect())
        }
    }

    fn spiky(w: u32, h: u32, seed: u64) -> Image {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut image = Image::new(w, h);
        for p in image.pixels.iter_mut() {
            let spike = if next() < 0.01 { 3e4 } else { 1.0 };
            *p = [next() * spike, next(), next() * 1e-6, 1.0];
        }
        image
    }

    /// A band of a few rows at a time gives the cube of the whole map, bit for bit, each row
    /// loaded once, on even and odd map heights and face sizes, in two conventions; a band of
    /// a few rows holds less than three quarters of the map at once.
    #[test]
    fn streamed_cube_is_the_whole_maps_bit_for_bit() {
        for (w, h, sizes) in [
            (128u32, 64u32, &[1u32, 5, 16, 33][..]),
            (90, 45, &[3, 8, 21][..]),
        ] {
            let image = spiky(w, h, (w * h) as u64);
            for &n in sizes {
                for convention in [LatLongConvention::Gltf, LatLongConvention::U0PosZ] {
                    let whole = latlong_to_cube_with(&image, n, convention);
                    // A reader halves the map as it decodes (see `latlong_halvings`).
                    let k = latlong_halvings(w, h, n);
                    let halved = reduce_latlong(Cow::Borrowed(&image), k).into_owned();
                    let (w, h) = (halved.width, halved.height);
                    for band_rows in [1u64, 3, 1000] {
                        let mut supply = InMemory {
                            image: &halved,
                            loads: 0,
                            given: vec![],
                        };
                        let band = band_rows * 2 * 16 * w as u64;
                        let streamed =
                            stream_into_cube(w, h, n, convention, band, &mut supply).unwrap();
                        let what = format!("{w}×{h} → {n}², band {band_rows}, {convention:?}");
                        assert!(streamed.cube == whole, "{what}: cube differs");
                        let mut given = supply.given.clone();
                        given.sort_unstable();
                        assert_eq!(given, (0..h).collect::<Vec<_>>(), "{what}: rows");
                        if band_rows == 1000 {
                            assert_eq!(supply.loads, 1, "{what}: one band");
                        } else if n >= 16 {
                            assert!(supply.loads > 2, "{what}: {} bands", supply.loads);
                            assert!(
                                streamed.peak_row_bytes < 16 * (w * h) as u64 * 3 / 4,
                                "{what}: {} bytes held",
                                streamed.peak_row_bytes
                            );
                        }
                    }
                }
            }
        }
    }

    /// Every tap of every item's row `y` lies within the item's polar-angle bounds, from which
    /// its depths come (its mirrored row's by symmetry). A row missing from a band would panic
    /// in the lookup (an empty row), so a bound too narrow fails the test above; this checks
    /// the bound against the taps' own angles at a finer grain.
    #[test]
    fn item_angle_bounds_hold_every_tap() {
        for n in [1u32, 2, 7, 32, 65] {
            let taps = Taps::new(256, 128, n, LatLongConvention::Gltf);
            let count = taps.faces[0].axis.coords.len();
            let mut sums = super::super::RowSums::new(n as usize, count);
            for work in Work::pieces(n, 8) {
                let (t0, t1) = work.theta_range(n);
                let face = if work.poles { 2 } else { 0 };
                let f = &taps.faces[face];
                let [first, second] = work.texels(n);
                let range = f.axis.offsets[first.start]..f.axis.offsets[first.end];
                for j in f.axis.texel(work.y as usize) {
                    f.tap_row(f.axis.coords[j], range.clone(), &mut sums);
                    for x in first.clone().chain(second.clone()) {
                        for i in f.axis.texel(x) {
                            let theta = sums.tap_theta[i];
                            assert!(
                                t0 - 1e-12 <= theta && theta <= t1 + 1e-12,
                                "n={n} {work:?}: θ {theta} outside [{t0}, {t1}]"
                            );
                        }
                    }
                }
            }
        }
    }
}
