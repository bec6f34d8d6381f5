//! A lat-long map made ready for the resampler's taps: halved (energy-preserving) to the
//! resolution the cube can hold, as it is decoded or afterwards; rows near the poles averaged
//! down in place; and the per-row interpolation knots that keep each row's solid angle.

use std::borrow::Cow;
use std::f64::consts::PI;

use super::sanitize::Sanitizer;
use super::{Image, SanitizeOptions, SanitizeStats};
use crate::{Error, Result};

/// Taps per (effective) source pixel along each axis. Bilinear reconstruction is a tent, whose
/// spectrum falls only as 1/f², so a one-pixel sun sampled by a grid of taps aliases: the
/// worst energy errors measured over sun positions were 3.6 % at 2 taps per pixel, 1.6 % at
/// 3–4 and 0.9 % at 4.5 (`sun_smaller_than_a_texel_keeps_its_energy` checks ~1 %). The price:
/// S = 6 (36 taps per texel) at the usual N = H/2.
pub(super) const TAPS_PER_PIXEL: f64 = 4.5;

/// How many times a `width × height` lat-long map is halved before it becomes a cube of
/// `face_size`: while the halved map's pixels are still no taller than half the cube's texel
/// at a face centre, and both sides stay even. Half, because a texel at a face corner
/// subtends √2/3 of the angle of one at the centre: a coarser map visibly blurs the corners
/// (a texel one in from the corner of an 8² face drew a fifth of its value from the next face
/// at 1×). A map far finer than the cube then costs the taps of a map at twice the cube's
/// resolution (9 to 18 per texel axis at the face centre, fewer off it), instead of 4.5 per
/// source pixel.
pub fn latlong_halvings(width: u32, height: u32, face_size: u32) -> u32 {
    let texel = 2.0 / face_size.max(1) as f64;
    let (mut w, mut h, mut k) = (width, height, 0);
    while w % 2 == 0 && h % 2 == 0 && h > 0 && 2.0 * PI / h as f64 <= 0.5 * texel {
        (w, h, k) = (w / 2, h / 2, k + 1);
    }
    k
}

/// Solid angle of one lat-long pixel in row `row` of a W×H map: (2π/W)·(cos θ_top − cos θ_bottom).
pub(crate) fn latlong_pixel_solid_angle(row: u32, width: u32, height: u32) -> f64 {
    let theta_top = PI * row as f64 / height as f64;
    let theta_bottom = PI * (row + 1) as f64 / height as f64;
    2.0 * PI / width as f64 * (theta_top.cos() - theta_bottom.cos())
}

/// Per source row of a `width × height` map halved `halvings` times: its share of the block
/// it falls in, ΔΩ(row) / (2^k · Σ ΔΩ over the block's rows), so that the weights of a block's
/// 2^k × 2^k pixels sum to 1 and Σ ΔΩ·value is unchanged (halving k times in a row gives the
/// same block means).
fn block_row_weights(width: u32, height: u32, halvings: u32) -> Vec<f64> {
    let block = 1u32 << halvings;
    let omega = |y: u32| latlong_pixel_solid_angle(y, width, height);
    (0..height)
        .map(|y| {
            let first = y / block * block;
            let total: f64 = (first..first + block).map(omega).sum();
            omega(y) / (block as f64 * total)
        })
        .collect()
}

/// What both reducers do to a source pixel: sanitize it, weigh it by its row's share of its
/// block ([`block_row_weights`], in f32 as the sums are) and add it to its halved pixel.
struct Halving {
    shift: u32,
    row_weight: Vec<f32>,
    sanitizer: Sanitizer,
}

impl Halving {
    /// The halving of a `width × height` map by 2^`halvings`, which must divide both sides.
    fn new(width: u32, height: u32, halvings: u32, sanitize: &SanitizeOptions) -> Result<Self> {
        let block = 1u32 << halvings;
        if !width.is_multiple_of(block) || !height.is_multiple_of(block) {
            return Err(Error::InvalidInput(format!(
                "a {width}×{height} map cannot be halved {halvings} times"
            )));
        }
        let weights = block_row_weights(width, height, halvings);
        Ok(Self {
            shift: halvings,
            row_weight: weights.into_iter().map(|w| w as f32).collect(),
            sanitizer: Sanitizer::new(sanitize)?,
        })
    }

    /// Adds source pixel `value` of row `y`, sanitized, to `out`. Unreduced (k = 0), it is
    /// stored as it is (0 + 1·v).
    #[inline]
    fn add(&mut self, out: &mut [f32; 4], y: u32, value: [f32; 4]) {
        let value = self.sanitizer.pixel(value);
        let w = self.row_weight[y as usize];
        for c in 0..4 {
            out[c] += w * value[c];
        }
    }
}

/// A lat-long map sanitized and halved `k` times as its pixels arrive, in any order, each
/// pixel of the result the solid-angle-weighted mean of the 2^k × 2^k pixels it replaces (see
/// [`block_row_weights`]). A reader that feeds it holds only the halved map, never the full
/// one; sanitizing comes first, as DESIGN.md §4 asks, pixel by pixel. The sums are f32, as the
/// map is: a block's mean is within a few f32 ulps of [`reduce_latlong`]'s f64 one.
pub(crate) struct LatLongReducer {
    image: Image,
    halving: Halving,
}

impl LatLongReducer {
    /// A reducer of a `width × height` map by 2^`halvings`, which must divide both sides.
    pub(crate) fn new(
        width: u32,
        height: u32,
        halvings: u32,
        sanitize: &SanitizeOptions,
    ) -> Result<Self> {
        let halving = Halving::new(width, height, halvings, sanitize)?;
        let image = Image::new(width >> halvings, height >> halvings);
        Ok(LatLongReducer { image, halving })
    }

    /// Adds source pixel (x, y), sanitized. Unreduced (k = 0), it is stored as it is.
    #[inline]
    pub(crate) fn add(&mut self, x: u32, y: u32, value: [f32; 4]) {
        let shift = self.halving.shift;
        let i = self.image.index(x >> shift, y >> shift);
        self.halving.add(&mut self.image.pixels[i], y, value);
    }

    /// The reduced map, and what sanitizing it changed (or the `strict` error).
    pub(crate) fn finish(self) -> Result<(Image, SanitizeStats)> {
        let stats = self.halving.sanitizer.finish()?;
        Ok((self.image, stats))
    }
}

/// Halved rows by index, as a band of them is handed over.
pub(crate) type NumberedRows = Vec<(u32, Vec<[f32; 4]>)>;

/// [`LatLongReducer`] for a map whose rows arrive a block of rows at a time and leave as soon
/// as they are complete, for a resampling that holds a band of rows at a time: each halved row
/// is summed exactly as the reducer sums it, and handed out by [`RowReducer::take`] once all
/// its 2^k source rows are in.
pub(crate) struct RowReducer {
    width: u32,
    halving: Halving,
    /// Halved rows being summed, and the source pixels each holds so far.
    partial: std::collections::HashMap<u32, (Vec<[f32; 4]>, u64)>,
    /// Halved rows complete and not yet taken.
    ready: std::collections::HashMap<u32, Vec<[f32; 4]>>,
}

impl RowReducer {
    /// [`LatLongReducer::new`]'s reduction, a row at a time.
    pub(crate) fn new(width: u32, height: u32, k: u32, opts: &SanitizeOptions) -> Result<Self> {
        Ok(Self {
            width,
            halving: Halving::new(width, height, k, opts)?,
            partial: Default::default(),
            ready: Default::default(),
        })
    }

    /// Adds `pixels` of source row `y`, from column `x` on, sanitized. A row given twice is
    /// the caller's error, and makes the row complete too soon.
    pub(crate) fn add_row(&mut self, x: u32, y: u32, pixels: &[[f32; 4]]) {
        let shift = self.halving.shift;
        let halved = y >> shift;
        let width = (self.width >> shift) as usize;
        let (sum, count) = self
            .partial
            .entry(halved)
            .or_insert_with(|| (vec![[0.0; 4]; width], 0));
        for (i, &value) in pixels.iter().enumerate() {
            self.halving
                .add(&mut sum[(x as usize + i) >> shift], y, value);
        }
        *count += pixels.len() as u64;
        if *count >= (self.width as u64) << shift {
            let (row, _) = self.partial.remove(&halved).expect("the row being summed");
            self.ready.insert(halved, row);
        }
    }

    /// Bytes of the halved rows it holds, complete or not.
    pub(crate) fn held_bytes(&self) -> u64 {
        let partial = self.partial.values().map(|(row, _)| row.len());
        let ready = self.ready.values().map(Vec::len);
        16 * partial.chain(ready).sum::<usize>() as u64
    }

    /// The halved rows `rows`, taken out; or the first of them that is not all in.
    pub(crate) fn take(
        &mut self,
        rows: &[std::ops::Range<u32>],
    ) -> std::result::Result<NumberedRows, u32> {
        let take = |r: u32| self.ready.remove(&r).map(|row| (r, row)).ok_or(r);
        rows.iter().cloned().flatten().map(take).collect()
    }

    /// What sanitizing changed (or the `strict` error).
    pub(crate) fn finish(self) -> Result<SanitizeStats> {
        self.halving.sanitizer.finish()
    }
}

/// `image` halved `halvings` times, each block's mean summed in f64 (see
/// [`block_row_weights`]); borrowed as it is for none.
pub(super) fn reduce_latlong(image: Cow<'_, Image>, halvings: u32) -> Cow<'_, Image> {
    if halvings == 0 {
        return image;
    }
    let weights = block_row_weights(image.width, image.height, halvings);
    let block = 1u32 << halvings;
    let mut out = Image::new(image.width / block, image.height / block);
    for y in 0..out.height {
        for x in 0..out.width {
            let mut sum = [0.0f64; 4];
            for sy in y * block..(y + 1) * block {
                let w = weights[sy as usize];
                for sx in x * block..(x + 1) * block {
                    let p = image.get(sx, sy);
                    for c in 0..4 {
                        sum[c] += w * p[c] as f64;
                    }
                }
            }
            out.set(x, y, sum.map(|s| s as f32));
        }
    }
    Cow::Owned(out)
}

/// A lat-long map ready for tapping, with two corrections that keep Σ ΔΩ·value exact.
///
/// *Rows near the poles* are sin θ narrower than they are tall, so taps spaced for the pixel
/// height would skip most of their pixels; such rows are averaged down in u (exactly, by
/// overlap, so each row keeps its energy) to about as many pixels as the taps resolve, in place at
/// the start of the row's own storage, and sampled on that coarser grid.
///
/// *Interpolation in v* is linear between per-row knots θ_k rather than between row centres.
/// With centres, the tent of a pole row (flat from the pole to its centre, then falling)
/// integrates to 8 % more than the row's solid angle, because sin θ grows across it: a sun in
/// the first row would come out 8 % too bright. The knots are chosen so that each row's tent,
/// weighted by sin θ, integrates to exactly that row's solid angle (see [`row_knots`]); they
/// differ from the centres by 0.07 pixel in the first row and by under 0.01 from the fifth on.
pub(super) struct TapSource<'a> {
    /// Each row's pixels in use: the width, or fewer where the row was reduced; empty for a
    /// row that is not loaded (a streamed map holds a band of rows at a time).
    rows: Vec<&'a [[f32; 4]]>,
    knots: &'a Knots,
}

/// Per-row interpolation knots of an H-row map (see [`row_knots`]), made once per map.
pub(super) struct Knots {
    /// Polar angle of each row's interpolation knot, increasing.
    knots: Vec<f64>,
    /// 1 / (knot k+1 − knot k): a tap multiplies instead of dividing.
    inv_spacing: Vec<f64>,
}

impl Knots {
    pub(super) fn new(height: u32) -> Self {
        let knots = row_knots(height);
        let inv_spacing = knots.windows(2).map(|k| 1.0 / (k[1] - k[0])).collect();
        Self { knots, inv_spacing }
    }
}

/// Pixels in use per row of a `width × height` map sampled by taps `tap_angle` apart (the
/// largest angular spacing between neighbouring taps): the width, or fewer near the poles,
/// where rows are sin θ narrower than they are tall (see [`TapSource`]).
pub(super) fn row_widths(width: u32, height: u32, tap_angle: f64) -> Vec<u32> {
    (0..height)
        .map(|y| {
            let sin_theta = (PI * (y as f64 + 0.5) / height as f64).sin();
            // Pixels of angular width 2π·sin θ / m, each spanning TAPS_PER_PIXEL taps.
            let m = (2.0 * PI * sin_theta / (TAPS_PER_PIXEL * tap_angle)).floor() as u32;
            // A multiple of 4, so that the coarser grid is the same in every longitude
            // convention (they differ by quarter turns) and a map resamples alike in all.
            if m >= width {
                width
            } else if m >= 4 {
                m / 4 * 4
            } else {
                1
            }
        })
        .collect()
}

impl<'a> TapSource<'a> {
    /// The source over `image`, whose rows were reduced in place to `widths` (see
    /// [`row_widths`]).
    pub(super) fn new(image: &'a Image, widths: &[u32], knots: &'a Knots) -> Self {
        let rows = image
            .pixels
            .chunks(image.width as usize)
            .zip(widths)
            .map(|(row, &m)| &row[..m as usize])
            .collect();
        Self::from_rows(rows, knots)
    }

    /// The source over rows given one by one (each reduced to its [`row_widths`]; empty
    /// where not loaded), `knots` made for their number.
    pub(super) fn from_rows(rows: Vec<&'a [[f32; 4]]>, knots: &'a Knots) -> Self {
        assert_eq!(rows.len(), knots.knots.len(), "a knot per row");
        Self { rows, knots }
    }

    #[inline]
    fn row(&self, y: usize) -> &[[f32; 4]] {
        let row = self.rows[y];
        debug_assert!(!row.is_empty(), "row {y} is not loaded");
        row
    }

    /// Bilinear lookup at (u, θ), u ∈ [0, 1] in the default convention, θ the polar angle,
    /// given the rows `rows` that [`locate`](Self::locate) found for θ: linear in u along each
    /// of the two rows on that row's own grid (pixel centres at u·W_row − ½, wrapping: the seam
    /// at u = 0 is continuous on the sphere), then linear in θ between the rows' knots
    /// (clamped: rows stop at the poles).
    #[inline(always)]
    pub(super) fn sample_at(&self, rows: RowPair, u: f64) -> [f32; 4] {
        let top = self.row_at(rows.top, u);
        if rows.bottom == rows.top {
            return top;
        }
        let bottom = self.row_at(rows.bottom, u);
        rows.blend(top, bottom)
    }

    /// The two rows a tap at polar angle `theta` interpolates between, and its weight on the
    /// lower one (the first part of a lookup, which depends on θ alone).
    #[inline(always)]
    pub(super) fn locate(&self, theta: f64) -> RowPair {
        let knots = &self.knots.knots;
        let last = knots.len() - 1;
        // Knots sit within a tenth of a pixel of the row centres: start there, then settle.
        let (guess, _) = floor_frac((theta * (1.0 / PI) * knots.len() as f64 - 0.5).max(-1.0));
        let mut k = guess.clamp(0, last as i64) as usize;
        while k > 0 && theta < knots[k] {
            k -= 1;
        }
        while k < last && theta >= knots[k + 1] {
            k += 1;
        }
        if k == last || theta <= knots[k] {
            // Beyond the first or last knot: that row alone.
            return RowPair {
                top: k as u32,
                bottom: k as u32,
                fy: 0.0,
            };
        }
        RowPair {
            top: k as u32,
            bottom: k as u32 + 1,
            fy: ((theta - knots[k]) * self.knots.inv_spacing[k]) as f32,
        }
    }

    /// Where a tap at π − θ falls, from where one at θ falls: the knots are symmetric
    /// (t_{H−1−k} = π − t_k), so between the mirrored rows at the mirrored fraction. One locate
    /// serves a ±Y tap and its mirror: the resample 8–19 % faster (three alternating runs of a
    /// synthetic 8192×4096 map to 1024², 8.5–9.7 s → 7.6–9.0 s), the values within an f32
    /// rounding of locating π − θ itself.
    #[inline(always)]
    pub(super) fn mirrored(&self, rows: RowPair) -> RowPair {
        let last = self.rows.len() as u32 - 1;
        RowPair {
            top: last - rows.bottom,
            bottom: last - rows.top,
            fy: 1.0 - rows.fy,
        }
    }

    /// Row `k` interpolated at `u` (the second part of [`sample_at`](Self::sample_at)).
    #[inline(always)]
    pub(super) fn row_at(&self, k: u32, u: f64) -> [f32; 4] {
        sample_row(self.row(k as usize), u)
    }
}

/// Where a tap falls between the rows of a [`TapSource`]: rows `top` and `bottom` (the same
/// row beyond the first or last knot), and the lower one's weight.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RowPair {
    pub top: u32,
    pub bottom: u32,
    pub fy: f32,
}

impl RowPair {
    /// The tap's value from its rows' values at its u.
    #[inline]
    pub(super) fn blend(self, top: [f32; 4], bottom: [f32; 4]) -> [f32; 4] {
        std::array::from_fn(|c| top[c] + self.fy * (bottom[c] - top[c]))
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
#[inline]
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

/// Averages a periodic row of W pixels down to its first `m` ≤ W pixels, each the exact mean
/// of the source span it covers (fractional pixels counted by overlap), so the row's sum ×
/// pixel width, i.e. its energy, is unchanged. In place: output j reads from pixel ⌊j·W/m⌋ ≥ j
/// on, so it never reads what an earlier output overwrote.
pub(super) fn reduce_row_in_place(row: &mut [[f32; 4]], m: u32) {
    if m as usize >= row.len() {
        return;
    }
    let span = row.len() as f64 / m as f64;
    for j in 0..m as usize {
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
        row[j] = sum.map(|s| (s / span) as f32);
    }
}

/// A lat-long map's energy Σ ΔΩ·value per colour channel.
#[cfg(test)]
pub(super) fn latlong_energy(image: &Image) -> [f64; 3] {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latlong_pixel_solid_angles_sum_to_4pi() {
        let total: f64 = (0..256)
            .map(|y| 512.0 * latlong_pixel_solid_angle(y, 512, 256))
            .sum();
        assert!((total - 4.0 * PI).abs() < 1e-12);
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

    fn pattern() -> Image {
        let mut image = Image::new(64, 32);
        for y in 0..32 {
            for x in 0..64 {
                let value = [
                    (x * y) as f32,
                    (x + 3 * y) as f32,
                    ((x ^ y) % 7) as f32,
                    1.0,
                ];
                image.set(x, y, value);
            }
        }
        image
    }

    /// The mirror of where a tap at θ falls is where one at π − θ falls: the same value up to
    /// rounding (at a knot one may blend in a neighbour row by ~1e-16), on even and odd
    /// heights, at knots and between them.
    #[test]
    fn mirrored_rows_are_where_the_mirrored_tap_falls() {
        for h in [1u32, 2, 3, 8, 45, 256] {
            let knots = Knots::new(h);
            let rows: Vec<Vec<[f32; 4]>> = (0..h).map(|y| vec![[1.0 + y as f32; 4]]).collect();
            let source = TapSource::from_rows(rows.iter().map(Vec::as_slice).collect(), &knots);
            let thetas = (0..=4000).map(|i| PI * i as f64 / 4000.0);
            for theta in thetas.chain(knots.knots.clone()) {
                let direct = source.sample_at(source.locate(PI - theta), 0.5)[0];
                let mirror = source.sample_at(source.mirrored(source.locate(theta)), 0.5)[0];
                assert!(
                    (direct - mirror).abs() <= 1e-5 * direct,
                    "h={h} θ={theta}: {direct} {mirror}"
                );
            }
        }
    }

    #[test]
    fn halving_preserves_energy() {
        let image = pattern();
        let e0 = latlong_energy(&image);
        let mut level = image;
        while level.height > 1 {
            level = reduce_latlong(Cow::Borrowed(&level), 1).into_owned();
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

    #[test]
    fn halving_k_times_at_once_is_halving_k_times_in_a_row() {
        let image = pattern();
        for k in 1..=5 {
            let at_once = reduce_latlong(Cow::Borrowed(&image), k).into_owned();
            let mut in_a_row = image.clone();
            for _ in 0..k {
                in_a_row = reduce_latlong(Cow::Owned(in_a_row), 1).into_owned();
            }
            for (a, b) in at_once.pixels.iter().zip(&in_a_row.pixels) {
                for c in 0..4 {
                    assert!((a[c] - b[c]).abs() <= 1e-5 * b[c].abs().max(1.0), "k={k}");
                }
            }
        }
    }

    #[test]
    fn reducing_a_row_in_place_keeps_its_sum() {
        let mut row: Vec<[f32; 4]> = (0..97)
            .map(|x| [x as f32, 1.0, (x % 5) as f32, 1.0])
            .collect();
        let sum = |r: &[[f32; 4]], span: f64| -> f64 {
            r.iter().map(|p| p[0] as f64).sum::<f64>() * span
        };
        let before = sum(&row, 1.0);
        reduce_row_in_place(&mut row, 13);
        let after = sum(&row[..13], 97.0 / 13.0);
        assert!(
            (after - before).abs() < 1e-6 * before,
            "{after} vs {before}"
        );
        assert!(row[..13].iter().all(|p| (p[1] - 1.0).abs() < 1e-6));
    }

    #[test]
    fn halvings_stop_at_the_cubes_resolution() {
        // 16384×8192: pixels 3.8e-4 rad; a 2048² cube's texels are 9.8e-4 at a face centre,
        // so halved pixels (7.7e-4) would be more than half a texel.
        assert_eq!(latlong_halvings(16384, 8192, 4096), 0);
        assert_eq!(latlong_halvings(16384, 8192, 2048), 0);
        assert_eq!(latlong_halvings(16384, 8192, 1024), 1);
        assert_eq!(latlong_halvings(16384, 8192, 256), 3);
        assert_eq!(latlong_halvings(512, 256, 128), 0);
        // Odd sides are never halved.
        assert_eq!(latlong_halvings(6, 3, 1), 0);
    }
}
