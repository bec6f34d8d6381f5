//! Lat-long → cube resampling by integrating each cube texel's footprint (supersampled
//! bilinear, wrapping in u), so that a sun smaller than a texel is neither lost nor doubled and
//! the map's energy Σ Ω·value survives (DESIGN.md §3).

use std::borrow::Cow;
use std::f64::consts::PI;

use glam::DVec3;

use super::latlong::{direction_to_latlong, wrap01, LatLongConvention};
use super::Image;
use crate::geometry::cube::{face_point, FACES, FACE_BASIS};
use crate::CubeLevel;

/// Most taps per texel axis; beyond this the source is first halved (see [`halve_latlong`]).
const MAX_TAPS_PER_AXIS: u32 = 16;
/// Taps per (effective) source pixel along each axis. Bilinear reconstruction is a tent, whose
/// spectrum falls only as 1/f², so a one-pixel sun sampled by a grid of taps aliases: the
/// worst energy errors measured over sun positions were 3.6 % at 2 taps per pixel, 1.6 % at
/// 3–4 and 0.9 % at 4.5 (`sun_smaller_than_a_texel_keeps_its_energy` checks ~1 %). The price:
/// S = 6 (36 taps per texel) at the usual N = H/2, about 60 ns of CPU per tap.
const TAPS_PER_PIXEL: f64 = 4.5;

/// Resamples a lat-long map into a cube level of face size N by integrating each cube texel's
/// footprint: S×S bilinear taps (wrapping in u, clamped in v) spread evenly over the texel's
/// face-plane square, each weighted by its differential solid angle 1/(1 + a² + b²)^{3/2}, then
/// normalised. A single tap at the texel centre would lose or double a sun smaller than a texel;
/// this keeps the map's energy Σ Ω·value (DESIGN.md §3), and a constant map stays constant.
///
/// S is chosen so that taps fall about 4.5 to a source pixel along each axis. Two energy-
/// preserving reductions keep that true where the source pixels are smaller than the taps:
/// a small cube from a large map first halves the map until S ≤ 16, and
/// rows near the poles, whose pixels are narrower by sin θ, are averaged down in u
/// (see `TapSource`). Without either, a bright pixel can fall between taps and vanish.
/// Rows of texels are resampled in parallel on all cores.
///
/// Panics if `face_size` is 0 or the image is empty; [`detect_layout`](super::detect_layout) rejects empty images,
/// and the caller validates the requested size.
pub fn latlong_to_cube(image: &Image, face_size: u32) -> CubeLevel {
    latlong_to_cube_with(image, face_size, LatLongConvention::Gltf)
}

/// [`latlong_to_cube`] for a map in any longitude `convention`.
pub fn latlong_to_cube_with(
    image: &Image,
    face_size: u32,
    convention: LatLongConvention,
) -> CubeLevel {
    assert!(face_size > 0, "face size must be at least 1");
    assert!(image.width > 0 && image.height > 0, "empty lat-long map");
    let n = face_size;
    let texel = 2.0 / n as f64; // face-plane texel size = its angle at the face centre
    let taps_for = |height: u32| (TAPS_PER_PIXEL * texel / (PI / height as f64)).ceil();
    let mut source = Cow::Borrowed(image);
    while taps_for(source.height) > MAX_TAPS_PER_AXIS as f64
        && source.width % 2 == 0
        && source.height % 2 == 0
    {
        source = Cow::Owned(halve_latlong(&source));
    }
    let taps = (taps_for(source.height) as u32).clamp(2, MAX_TAPS_PER_AXIS);
    // Taps are farthest apart (in angle) at the face centre, where the face plane is tangent.
    let source = TapSource::new(&source, texel / taps as f64, convention.u_shift());

    let faces: Vec<FaceTaps> = (0..FACES)
        .map(|face| FaceTaps::new(face, n, taps))
        .collect();

    // Work is handed out in bands of texel rows (all faces' rows in storage order), so every
    // core stays busy whatever the core count; a band is a contiguous slice of the output.
    let row_len = n as usize;
    let band_rows = 4;
    let mut texels = vec![[0.0f32; 4]; FACES * row_len * row_len];
    let bands = std::sync::Mutex::new(texels.chunks_mut(band_rows * row_len).enumerate());
    let band_count = (FACES * row_len).div_ceil(band_rows);
    let threads = std::thread::available_parallelism()
        .map_or(1, |p| p.get())
        .min(band_count);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                // The guard is dropped inside `and_then`, so the lock is held only to take a
                // band. A poisoned lock means another worker panicked; the scope re-raises it.
                let next_band = || bands.lock().ok().and_then(|mut bands| bands.next());
                while let Some((band, out)) = next_band() {
                    for (k, row) in out.chunks_mut(row_len).enumerate() {
                        let global_row = band * band_rows + k;
                        let (face, y) = (global_row / row_len, (global_row % row_len) as u32);
                        for (x, texel) in row.iter_mut().enumerate() {
                            *texel = faces[face].integrate(&source, x as u32, y);
                        }
                    }
                }
            });
        }
    });
    CubeLevel {
        face_size: n,
        texels,
    }
}

/// The tap grid of one face in [`latlong_to_cube`]: S×S taps per texel, evenly spaced in the
/// face plane.
struct FaceTaps {
    face: usize,
    taps: u32,
    step: f64,
    /// On the four side faces "down" is −Y, so a tap's longitude u and its distance from the
    /// Y axis depend on its column alone; computed once per column, they save two of the three
    /// transcendental calls per tap, which dominate the cost. `None` on ±Y.
    columns: Option<Vec<(f64, f64)>>,
}

impl FaceTaps {
    fn new(face: usize, n: u32, taps: u32) -> Self {
        let step = 2.0 / (n * taps) as f64;
        let mut this = Self {
            face,
            taps,
            step,
            columns: None,
        };
        if FACE_BASIS[face].down == DVec3::NEG_Y {
            let columns = (0..n * taps)
                .map(|i| {
                    let DVec3 { x, z, .. } = face_point(face, this.coord(i), 0.0);
                    let (u, _) = direction_to_latlong([x, 0.0, z]);
                    (u, (x * x + z * z).sqrt())
                })
                .collect();
            this.columns = Some(columns);
        }
        this
    }

    /// Face-plane coordinate of tap column (or row) `k`, counted across the whole face.
    #[inline]
    fn coord(&self, k: u32) -> f64 {
        -1.0 + (k as f64 + 0.5) * self.step
    }

    /// The solid-angle-weighted mean of texel (x, y)'s taps.
    fn integrate(&self, source: &TapSource, x: u32, y: u32) -> [f32; 4] {
        let mut sum = [0.0f64; 4];
        let mut weight_sum = 0.0f64;
        for j in y * self.taps..(y + 1) * self.taps {
            let b = self.coord(j);
            for i in x * self.taps..(x + 1) * self.taps {
                let a = self.coord(i);
                let r2 = 1.0 + a * a + b * b;
                let weight = 1.0 / (r2 * r2.sqrt());
                let (u, v) = match &self.columns {
                    // y = −b on side faces; v = atan2(|xz|, y) / π as in direction_to_latlong.
                    Some(columns) => {
                        let (u, horizontal) = columns[i as usize];
                        (u, horizontal.atan2(-b) / PI)
                    }
                    None => direction_to_latlong(face_point(self.face, a, b)),
                };
                let value = source.sample(u, v);
                for c in 0..4 {
                    sum[c] += weight * value[c] as f64;
                }
                weight_sum += weight;
            }
        }
        sum.map(|s| (s / weight_sum) as f32)
    }
}

/// A lat-long map ready for tapping, with two corrections that keep Σ ΔΩ·value exact.
///
/// *Rows near the poles* are sin θ narrower than they are tall, so taps spaced for the pixel
/// height would skip most of their pixels; such rows are averaged down in u (exactly, by
/// overlap, so each row keeps its energy) to as many pixels as the taps resolve, and sampled
/// on that coarser grid. Rows that need no reduction are read from the image in place.
///
/// *Interpolation in v* is linear between per-row knots θ_k rather than between row centres.
/// With centres, the tent of a pole row (flat from the pole to its centre, then falling)
/// integrates to 8 % more than the row's solid angle, because sin θ grows across it: a sun in
/// the first row would come out 8 % too bright. The knots are chosen so that each row's tent,
/// weighted by sin θ, integrates to exactly that row's solid angle (see [`row_knots`]); they
/// differ from the centres by 0.07 pixel in the first row and by under 0.01 from the fifth on.
struct TapSource<'a> {
    image: &'a Image,
    /// Per row: `Some(pixels)` where the row was reduced.
    reduced: Vec<Option<Vec<[f32; 4]>>>,
    /// Polar angle of each row's interpolation knot, increasing.
    knots: Vec<f64>,
    /// Added to the default convention's u to get this map's (see [`LatLongConvention`]).
    u_shift: f64,
}

impl<'a> TapSource<'a> {
    /// `tap_angle`: the largest angular spacing between neighbouring taps.
    fn new(image: &'a Image, tap_angle: f64, u_shift: f64) -> Self {
        let (w, h) = (image.width, image.height);
        let reduced = (0..h)
            .map(|y| {
                let sin_theta = (PI * (y as f64 + 0.5) / h as f64).sin();
                // Pixels of angular width 2π·sin θ / m, each spanning TAPS_PER_PIXEL taps.
                let m = (2.0 * PI * sin_theta / (TAPS_PER_PIXEL * tap_angle)).floor();
                let m = m.clamp(1.0, w as f64) as u32;
                (m < w).then(|| {
                    let row = &image.pixels[(y * w) as usize..((y + 1) * w) as usize];
                    resample_row(row, m)
                })
            })
            .collect();
        Self {
            image,
            reduced,
            knots: row_knots(h),
            u_shift,
        }
    }

    fn row(&self, y: usize) -> &[[f32; 4]] {
        match &self.reduced[y] {
            Some(row) => row,
            None => {
                let w = self.image.width as usize;
                &self.image.pixels[y * w..(y + 1) * w]
            }
        }
    }

    /// Bilinear lookup at (u, v): linear in u along each of the two nearest rows on that row's
    /// own grid (pixel centres at u·W_row − ½, wrapping: the seam at u = 0 is continuous on the
    /// sphere), then linear in θ = πv between the rows' knots (clamped: rows stop at the poles).
    fn sample(&self, u: f64, v: f64) -> [f32; 4] {
        let u = if self.u_shift == 0.0 {
            u
        } else {
            wrap01(u + self.u_shift).clamp(0.0, 1.0)
        };
        let theta = PI * v;
        let knots = &self.knots;
        let last = knots.len() - 1;
        // Knots sit within a tenth of a pixel of the row centres: start there, then settle.
        let (guess, _) = floor_frac(v * knots.len() as f64 - 0.5);
        let mut k = guess.clamp(0, last as i64) as usize;
        while k > 0 && theta < knots[k] {
            k -= 1;
        }
        while k < last && theta >= knots[k + 1] {
            k += 1;
        }
        if k == last || theta <= knots[k] {
            // Beyond the first or last knot: that row alone.
            return sample_row(self.row(k), u);
        }
        let fy = ((theta - knots[k]) / (knots[k + 1] - knots[k])) as f32;
        let top = sample_row(self.row(k), u);
        let bottom = sample_row(self.row(k + 1), u);
        std::array::from_fn(|c| top[c] + fy * (bottom[c] - top[c]))
    }
}

/// Interpolation knots t_0 < … < t_{H−1} (polar angles) for the rows of an H-row lat-long map,
/// such that the hat functions on them, weighted by sin θ, integrate to each row's exact
/// solid angle (up to the common 2π/W).
///
/// With hats on knots, rows 0..=j together weigh 1 up to t_j and fall linearly to 0 at t_{j+1},
/// so their integral is 1 − (sin t_{j+1} − sin t_j)/(t_{j+1} − t_j); it must equal the rows'
/// exact 1 − cos θ_{j+1}, θ_{j+1} = π(j+1)/H being the lower edge of row j. That is: the mean
/// of cos over [t_j, t_{j+1}] equals cos θ_{j+1}. Each equation fixes one knot from its
/// neighbour. Solved from the equator, where sin θ is flat and the centres are exact, towards
/// the poles (the other direction zig-zags), and mirrored, since the sphere is symmetric.
fn row_knots(height: u32) -> Vec<f64> {
    let h = height as usize;
    let pixel = PI / h as f64;
    let mut knots: Vec<f64> = (0..h).map(|k| (k as f64 + 0.5) * pixel).collect();
    // The last knot of the upper half: its row centre (odd H: the equator itself, exactly).
    let start = (h - 1) / 2;
    for j in (0..start).rev() {
        let next = knots[j + 1];
        let target = (PI * (j + 1) as f64 / h as f64).cos();
        // mean_cos(t) over [t, next] grows as t falls; the root lies in (0, next).
        let mean_cos = |t: f64| (next.sin() - t.sin()) / (next - t);
        let (mut lo, mut hi) = (0.0, next);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if mean_cos(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * next {
                break;
            }
        }
        knots[j] = 0.5 * (lo + hi);
    }
    for j in 0..h / 2 {
        knots[h - 1 - j] = PI - knots[j];
    }
    knots
}

/// Linear interpolation along one periodic row at u ∈ [0, 1]. In f32: the weights are in
/// [0, 1], so the result is as exact as the pixels (and a constant row stays constant).
fn sample_row(row: &[[f32; 4]], u: f64) -> [f32; 4] {
    let w = row.len();
    let (x0, fx) = floor_frac(u * w as f64 - 0.5);
    // x0 ∈ [−1, W − 1] for u ∈ [0, 1]: one conditional wrap each way, no division.
    let i0 = if x0 < 0 {
        w - 1
    } else {
        (x0 as usize).min(w - 1)
    };
    let i1 = if i0 + 1 == w { 0 } else { i0 + 1 };
    let (p0, p1, fx) = (row[i0], row[i1], fx as f32);
    std::array::from_fn(|c| p0[c] + fx * (p1[c] - p0[c]))
}

/// ⌊x⌋ and x − ⌊x⌋ for x ≥ −1, without a call: the baseline x86-64 target has no rounding
/// instruction, and `f64::floor` became a libm call worth 8 % of the resampling time.
#[inline]
fn floor_frac(x: f64) -> (i64, f64) {
    debug_assert!(x >= -1.0);
    let i = (x + 1.0) as i64 - 1; // truncation of a non-negative value is its floor
    (i, x - i as f64)
}

/// Averages a periodic row of W pixels down to `m` ≤ W pixels, each the exact mean of the
/// source span it covers (fractional pixels counted by overlap), so the row's sum × pixel
/// width, i.e. its energy, is unchanged.
fn resample_row(row: &[[f32; 4]], m: u32) -> Vec<[f32; 4]> {
    let span = row.len() as f64 / m as f64;
    (0..m)
        .map(|j| {
            let (lo, hi) = (j as f64 * span, (j + 1) as f64 * span);
            let mut sum = [0.0f64; 4];
            let first = lo.floor() as usize;
            let last = (hi.ceil() as usize).min(row.len());
            for (x, p) in row.iter().enumerate().take(last).skip(first) {
                let overlap = hi.min(x as f64 + 1.0) - lo.max(x as f64);
                for c in 0..4 {
                    sum[c] += overlap * p[c] as f64;
                }
            }
            sum.map(|s| (s / span) as f32)
        })
        .collect()
}

/// Solid angle of one lat-long pixel in row `row` of a W×H map: (2π/W)·(cos θ_top − cos θ_bottom).
pub(crate) fn latlong_pixel_solid_angle(row: u32, width: u32, height: u32) -> f64 {
    let theta_top = PI * row as f64 / height as f64;
    let theta_bottom = PI * (row + 1) as f64 / height as f64;
    2.0 * PI / width as f64 * (theta_top.cos() - theta_bottom.cos())
}

/// Halves a lat-long map, each pixel the solid-angle-weighted mean of the 2×2 pixels it
/// replaces, so Σ ΔΩ·value is unchanged: a small cube then taps pixels no smaller than its
/// tap spacing, and a one-pixel sun cannot slip between taps.
fn halve_latlong(image: &Image) -> Image {
    let (w, h) = (image.width / 2, image.height / 2);
    let mut out = Image::new(w, h);
    for y in 0..h {
        // Row weights ∝ solid angle; the 2π/W factor is common and cancels.
        let w0 = latlong_pixel_solid_angle(2 * y, image.width, image.height);
        let w1 = latlong_pixel_solid_angle(2 * y + 1, image.width, image.height);
        let total = 2.0 * (w0 + w1);
        for x in 0..w {
            let (p00, p10) = (image.get(2 * x, 2 * y), image.get(2 * x + 1, 2 * y));
            let (p01, p11) = (image.get(2 * x, 2 * y + 1), image.get(2 * x + 1, 2 * y + 1));
            let mut value = [0.0f32; 4];
            for c in 0..4 {
                let s = w0 * (p00[c] as f64 + p10[c] as f64) + w1 * (p01[c] as f64 + p11[c] as f64);
                value[c] = (s / total) as f32;
            }
            out.set(x, y, value);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube::texel_direction;
    use crate::io::latlong_direction;

    #[test]
    fn resampling_in_a_convention_is_a_roll_of_the_default() {
        // A map rolled by a quarter turn, read in the matching convention, gives the same cube
        // (up to the rows near the poles, which are averaged down on a grid that starts at
        // u = 0 and so moves with the roll: hence smooth content and a tolerance).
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
                        (a[ch] - b[ch]).abs() <= 5e-3 * b[ch],
                        "{c:?}: {a:?} vs {b:?}"
                    );
                }
            }
        }
    }

    fn latlong_energy(image: &Image) -> [f64; 3] {
        let mut e = [0.0; 3];
        for y in 0..image.height {
            let omega = latlong_pixel_solid_angle(y, image.width, image.height);
            for x in 0..image.width {
                let p = image.get(x, y);
                for c in 0..3 {
                    e[c] += omega * p[c] as f64;
                }
            }
        }
        e
    }

    #[test]
    fn latlong_pixel_solid_angles_sum_to_4pi() {
        let total: f64 = (0..256)
            .map(|y| 512.0 * latlong_pixel_solid_angle(y, 512, 256))
            .sum();
        assert!((total - 4.0 * PI).abs() < 1e-12);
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
        let mut worst = (0.0f64, 0, 0, 0);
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
        for &(sx, sy) in &positions {
            let mut image = Image::new(w, h);
            image.set(sx, sy, [1.0e4, 2.0e4, 5.0e3, 1.0]);
            let expected = latlong_energy(&image);
            // From one texel per face (the map is halved first) to finer than the map.
            for n in [1, 3, 8, 16, 32, 50, 64, 150] {
                let got = latlong_to_cube(&image, n).energy();
                for c in 0..3 {
                    let rel = (got[c] - expected[c]) / expected[c];
                    if rel.abs() > worst.0 {
                        worst = (rel.abs(), sx, sy, n);
                    }
                }
            }
        }
        eprintln!(
            "worst sun energy error {:.4} at ({}, {}) n={}",
            worst.0, worst.1, worst.2, worst.3
        );
        assert!(
            worst.0 < 0.012,
            "sun energy off by {:.4} at ({}, {}) n={}",
            worst.0,
            worst.1,
            worst.2,
            worst.3
        );
    }

    #[test]
    fn row_knots_give_each_row_its_solid_angle() {
        for h in [1u32, 2, 3, 5, 8, 64, 256, 1001] {
            let knots = row_knots(h);
            assert_eq!(knots.len(), h as usize);
            assert!(
                knots.windows(2).all(|k| k[0] < k[1]),
                "h={h}: knots not increasing"
            );
            for j in 0..h as usize - 1 {
                // Rows 0..=j weigh 1 up to t_j and fall linearly to 0 at t_{j+1}.
                let (a, b) = (knots[j], knots[j + 1]);
                let integral = 1.0 - (b.sin() - a.sin()) / (b - a);
                let exact = 1.0 - (PI * (j + 1) as f64 / h as f64).cos();
                assert!(
                    (integral - exact).abs() < 1e-13,
                    "h={h} j={j}: {integral} vs {exact}"
                );
            }
            let pixel = PI / h as f64;
            for (k, t) in knots.iter().enumerate() {
                let off = t / pixel - (k as f64 + 0.5);
                assert!(off.abs() < 0.075, "h={h} k={k}: {off}");
            }
        }
    }

    #[test]
    fn halving_preserves_energy() {
        let mut image = Image::new(64, 32);
        for y in 0..32 {
            for x in 0..64 {
                image.set(
                    x,
                    y,
                    [
                        (x * y) as f32,
                        (x + 3 * y) as f32,
                        ((x ^ y) % 7) as f32,
                        1.0,
                    ],
                );
            }
        }
        let e0 = latlong_energy(&image);
        let mut level = image;
        while level.height > 1 {
            level = halve_latlong(&level);
            let e = latlong_energy(&level);
            for c in 0..3 {
                assert!(
                    ((e[c] - e0[c]) / e0[c]).abs() < 1e-6,
                    "{}×{}",
                    level.width,
                    level.height
                );
            }
        }
    }
}
