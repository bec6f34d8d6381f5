//! Lat-long → cube resampling by integrating each cube texel's footprint (supersampled
//! bilinear, wrapping in u), so that a sun smaller than a texel is neither lost nor doubled and
//! the map's energy Σ Ω·value survives (DESIGN.md §3).

use std::borrow::Cow;
use std::f64::consts::{FRAC_PI_2, PI};

use glam::DVec3;

use super::atan::{atan2, atan_unit};
use super::latlong::{wrap01, LatLongConvention};
use super::latlong_source::{
    latlong_halvings, reduce_latlong, reduce_row_in_place, row_widths, Knots, RowPair, TapSource,
    TAPS_PER_PIXEL,
};
use super::Image;
use crate::geometry::cube::{face_point, FACES, FACE_BASIS};
use crate::CubeLevel;

/// Most taps per texel axis, for maps that cannot be halved (odd sides).
const MAX_TAPS_PER_AXIS: u32 = 16;

/// Resamples a lat-long map into a cube level of face size N by integrating each cube texel's
/// footprint: up to S×S bilinear taps (wrapping in u, clamped in v) spread evenly over the
/// texel's face-plane square (fewer away from the face centre, where texels subtend less),
/// each weighted by its differential solid angle 1/(1 + a² + b²)^{3/2}, then normalised. A single tap at the texel centre would lose or double a sun smaller than a texel;
/// this keeps the map's energy Σ Ω·value (DESIGN.md §3), and a constant map stays constant.
///
/// S is chosen so that taps fall about 4.5 to a source pixel along each axis. Two energy-
/// preserving reductions keep that affordable and true where the source pixels are smaller
/// than the taps: a map finer than the cube is first halved while its pixels stay no larger
/// than half the cube's texels ([`latlong_halvings`]), so S stays between 9 and 18 however
/// large the map; and rows near the poles, whose pixels are narrower by sin θ, are averaged down in
/// u (see `TapSource`). Without either, a bright pixel can fall between taps and vanish.
/// Rows of texels are resampled in parallel on all cores, each core a band of neighbouring rows
/// at a time, whose taps read a source row interpolated once where the texels are smaller
/// than the map's pixels (`ColumnRows`).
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
    resample(Cow::Borrowed(image), face_size, convention)
}

/// [`latlong_to_cube_with`] of a map it may consume: the halving and the reduction of polar
/// rows then work in the map's own memory, so the peak is the map plus the cube. A map that
/// a reader already halved (see [`latlong_halvings`]) is resampled as it is.
pub fn latlong_into_cube(image: Image, face_size: u32, convention: LatLongConvention) -> CubeLevel {
    resample(Cow::Owned(image), face_size, convention)
}

fn resample(image: Cow<'_, Image>, face_size: u32, convention: LatLongConvention) -> CubeLevel {
    let prepared = Prepared::new(image, face_size, convention);
    let source = prepared.source();
    let mut texels = vec![[0.0f32; 4]; FACES * (face_size as usize).pow(2)];
    let work = Work::rows(face_size);
    integrate(&prepared.taps.faces, &source, face_size, &work, &mut texels);
    CubeLevel { face_size, texels }
}

/// The taps of a cube of one face size over a lat-long map of a given size: each face's tap
/// grid, the pixels in use per map row, and the rows' interpolation knots.
pub(super) struct Taps {
    faces: Vec<FaceTaps>,
    /// Pixels in use per row (see [`row_widths`]).
    pub(super) widths: Vec<u32>,
    pub(super) knots: Knots,
}

impl Taps {
    /// The taps of a cube of face size `n` over a `width × height` map (as halved, see
    /// [`latlong_halvings`]) in `convention`.
    pub(super) fn new(width: u32, height: u32, n: u32, convention: LatLongConvention) -> Self {
        assert!(n > 0, "face size must be at least 1");
        assert!(width > 0 && height > 0, "empty lat-long map");
        let texel = 2.0 / n as f64; // face-plane texel size = its angle at the face centre
        let taps = (TAPS_PER_PIXEL * texel / (PI / height as f64)).ceil();
        let taps = (taps as u32).clamp(2, MAX_TAPS_PER_AXIS);
        // Taps are farthest apart (in angle) at the face centre, where the face plane is tangent.
        let widths = row_widths(width, height, texel / taps as f64);
        let u_shift = convention.u_shift();
        let faces = (0..FACES)
            .map(|face| FaceTaps::new(face, n, taps, u_shift))
            .collect();
        Self {
            faces,
            widths,
            knots: Knots::new(height),
        }
    }
}

/// A map made ready for the taps of a cube of one face size, and those taps.
struct Prepared<'a> {
    image: Cow<'a, Image>,
    taps: Taps,
}

impl<'a> Prepared<'a> {
    fn new(image: Cow<'a, Image>, face_size: u32, convention: LatLongConvention) -> Self {
        assert!(image.width > 0 && image.height > 0, "empty lat-long map");
        let halvings = latlong_halvings(image.width, image.height, face_size);
        let mut image = reduce_latlong(image, halvings);
        let taps = Taps::new(image.width, image.height, face_size, convention);
        if taps.widths.iter().any(|&m| m < image.width) {
            let w = image.width as usize;
            let pixels = &mut image.to_mut().pixels;
            for (row, &m) in pixels.chunks_mut(w).zip(&taps.widths) {
                reduce_row_in_place(row, m);
            }
        }
        Self { image, taps }
    }

    fn source(&self) -> TapSource<'_> {
        TapSource::new(&self.image, &self.taps.widths, &self.taps.knots)
    }
}

/// One item of the resampling's work: texels `x0..x1` of texel row `y` of the four side faces
/// (in the order of their face indices) and of their row N − 1 − y where that is another row
/// (see [`integrate_side_rows`]); or of +Y's row `y` with their mirrors `N − x1..N − x0` in that
/// row, and the same texels of −Y's row N − 1 − y (see [`FaceTaps::integrate_row`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Work {
    y: u32,
    poles: bool,
    x0: u32,
    x1: u32,
}

impl Work {
    /// Every texel of a cube of face size `n`, a whole texel row an item.
    fn rows(n: u32) -> Vec<Work> {
        Self::pieces(n, n)
    }

    /// Every texel of a cube of face size `n`, in items of at most `width` texels a row (with
    /// their mirrors: a second row on the side faces, twice the texels on ±Y), side rows first.
    pub(super) fn pieces(n: u32, width: u32) -> Vec<Work> {
        let piece = |y, poles, x0: u32, end: u32| Work {
            y,
            poles,
            x0,
            x1: (x0 + width).min(end),
        };
        let half = n.div_ceil(2);
        let sides = (0..half).flat_map(|y| {
            (0..n)
                .step_by(width as usize)
                .map(move |x0| piece(y, false, x0, n))
        });
        let poles = (0..n).flat_map(|y| {
            (0..half)
                .step_by(width as usize)
                .map(move |x0| piece(y, true, x0, half))
        });
        sides.chain(poles).collect()
    }

    /// The texels of its row(s) that this item makes: x0..x1, and on ±Y their mirrors.
    fn texels(&self, n: u32) -> [std::ops::Range<usize>; 2] {
        let (x0, x1) = (self.x0 as usize, self.x1 as usize);
        let n = n as usize;
        if self.poles {
            [x0..x1, (n - x1).max(x1)..n - x0]
        } else {
            [x0..x1, 0..0]
        }
    }

    /// The polar angles the taps of its row `y` can have, on the side faces or on +Y (its
    /// mirrored rows' are π minus those): bounds over the texels' face-plane squares, in which
    /// every tap lies.
    pub(super) fn theta_range(&self, n: u32) -> (f64, f64) {
        let texel = 2.0 / n as f64;
        let edge = |k: u32| -1.0 + k as f64 * texel;
        let (a0, a1) = (edge(self.x0), edge(self.x1));
        let (b0, b1) = (edge(self.y), edge(self.y + 1));
        let nearest = |lo: f64, hi: f64| {
            if lo <= 0.0 && hi >= 0.0 {
                0.0
            } else {
                lo.abs().min(hi.abs())
            }
        };
        let farthest = |lo: f64, hi: f64| lo.abs().max(hi.abs());
        let (a_near, a_far) = (nearest(a0, a1), farthest(a0, a1));
        if self.poles {
            // θ = atan(√(a² + b²)) on +Y; the mirrored texels have the same |a|.
            let (b_near, b_far) = (nearest(b0, b1), farthest(b0, b1));
            (a_near.hypot(b_near).atan(), a_far.hypot(b_far).atan())
        } else {
            // θ = π/2 + atan(b/√(1 + a²)): monotonic in b, and in |a| for a fixed b.
            let g = [b0, b1]
                .into_iter()
                .flat_map(|b| [a_near, a_far].map(move |a| b / (1.0 + a * a).sqrt()));
            let (lo, hi) = g.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            (FRAC_PI_2 + lo.atan(), FRAC_PI_2 + hi.atan())
        }
    }
}

/// The texels of `work` of a cube of face size `n` whose faces' taps are `faces`, into
/// `texels` (the cube's, face after face), on all cores.
///
/// Items are taken in order by whichever core is free, so every core stays busy whatever the
/// core count; each is made in the worker's own rows and then copied into the cube.
fn integrate(
    faces: &[FaceTaps],
    source: &TapSource,
    n: u32,
    work: &[Work],
    texels: &mut [[f32; 4]],
) {
    let row_len = n as usize;
    assert_eq!(texels.len(), FACES * row_len * row_len);
    let (sides, polar): (Vec<usize>, Vec<usize>) =
        (0..FACES).partition(|&f| faces[f].columns.is_some());
    let side_faces: [&FaceTaps; 4] = std::array::from_fn(|k| &faces[sides[k]]);
    // +Y's row y and −Y's row N − 1 − y hold mirrored taps (see `integrate_row`).
    let (plus, minus) = (polar[0], polar[1]);
    let f = (&FACE_BASIS[plus], &FACE_BASIS[minus]);
    assert!(f.0.right == f.1.right && f.0.down == -f.1.down && f.0.forward == -f.1.forward);
    let threads = std::thread::available_parallelism()
        .map_or(1, |p| p.get())
        .min(work.len());
    let items = std::sync::Mutex::new(work.iter());
    let cube = std::sync::Mutex::new(texels);
    let at = |face: usize, y: u32| (face * row_len + y as usize) * row_len;
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut sums = RowSums::new(row_len, faces[0].axis.coords.len());
                let mut rows = [(); 8].map(|_| vec![[0.0f32; 4]; row_len]);
                // Items are taken a band at a time ([`RESAMPLE_BAND`]), and a lock is held only
                // to take a band or to copy an item. A poisoned lock means another worker
                // panicked; the scope re-raises it.
                let mut band = Vec::new().into_iter();
                let mut next_item = || {
                    if band.len() == 0 {
                        let mut items = items.lock().ok()?;
                        let taken: Vec<Work> =
                            items.by_ref().take(RESAMPLE_BAND).copied().collect();
                        band = taken.into_iter();
                    }
                    band.next()
                };
                while let Some(item) = next_item() {
                    let ranges = item.texels(n);
                    // Which of `rows` goes where in the cube.
                    let mut writes = [(0, 0); 8];
                    let count = if item.poles {
                        let [row, mirrored, ..] = &mut rows;
                        faces[plus].integrate_row(
                            source,
                            item.y,
                            &ranges,
                            &mut sums,
                            row,
                            Some(mirrored),
                        );
                        writes[0] = (0, at(plus, item.y));
                        writes[1] = (1, at(minus, n - 1 - item.y));
                        2
                    } else {
                        let mirror = n - 1 - item.y != item.y;
                        let row = (item.y, mirror);
                        let texels = &ranges[0];
                        integrate_side_rows(&side_faces, source, row, texels, &mut sums, &mut rows);
                        for k in 0..4 {
                            writes[k] = (k, at(sides[k], item.y));
                            writes[4 + k] = (4 + k, at(sides[k], n - 1 - item.y));
                        }
                        if mirror {
                            8
                        } else {
                            4
                        }
                    };
                    let Ok(mut cube) = cube.lock() else { return };
                    for &(k, start) in &writes[..count] {
                        for range in ranges.iter().filter(|r| !r.is_empty()) {
                            cube[start + range.start..start + range.end]
                                .copy_from_slice(&rows[k][range.clone()]);
                        }
                    }
                }
            });
        }
    });
}

/// One worker's scratch for a texel row: per texel Σ w·value and Σ w, and per tap of the tap
/// row at hand its weight, u and θ.
struct RowSums {
    value: Vec<[f64; 4]>,
    /// The mirrored row's Σ w·value (see [`FaceTaps::integrate_row`]).
    mirror: Vec<[f64; 4]>,
    weight: Vec<f64>,
    tap_weight: Vec<f32>,
    tap_u: Vec<f64>,
    tap_theta: Vec<f64>,
    /// Per tap of the tap row at hand, where its θ falls between the source's rows
    /// ([`FaceTaps::integrate_row`]; on ±Y once for a tap and its mirror).
    tap_rows: Vec<RowPair>,
    /// The rows and weight of each tap of one tap column of a texel row (side faces).
    column: Vec<(RowPair, f32)>,
    /// The side faces' source rows interpolated per tap column, for row y and for its mirror
    /// N − 1 − y (see [`ColumnRows`]).
    rows: [ColumnRows; 2],
}

impl RowSums {
    fn new(n: usize, taps: usize) -> Self {
        Self {
            rows: [ColumnRows::new(n, taps), ColumnRows::new(n, taps)],
            value: vec![[0.0; 4]; n],
            mirror: vec![[0.0; 4]; n],
            weight: vec![0.0; n],
            tap_weight: vec![0.0; taps],
            tap_u: vec![0.0; taps],
            tap_theta: vec![0.0; taps],
            tap_rows: vec![RowPair::default(); taps],
            column: Vec::with_capacity(MAX_TAPS_PER_AXIS as usize),
        }
    }
}

/// Where the taps fall along a face axis, the same for columns and rows: per texel k, S_k taps
/// evenly spaced across it. Along a face-plane axis at coordinate a a texel subtends at most
/// texel/(1 + a²) (at the other coordinate 0), so a texel away from the face centre needs
/// only S/(1 + a²) taps for the centre's angular spacing: a quarter of the taps fewer, and not
/// one tap farther apart than the row reduction of `TapSource` was made for.
struct TapAxis {
    /// Face-plane coordinate of every tap, texel after texel.
    coords: Vec<f64>,
    /// Texel k's taps are `coords[offsets[k]..offsets[k + 1]]`.
    offsets: Vec<usize>,
}

impl TapAxis {
    fn new(n: u32, taps: u32) -> Self {
        let texel = 2.0 / n as f64;
        let mut coords = Vec::new();
        let mut offsets = vec![0];
        for k in 0..n {
            let (a0, a1) = (-1.0 + k as f64 * texel, -1.0 + (k + 1) as f64 * texel);
            let nearest = if a0 <= 0.0 && a1 >= 0.0 {
                0.0
            } else {
                a0.abs().min(a1.abs())
            };
            // The 1e-9 keeps a ratio that is an integer up to rounding from gaining a tap.
            let s = (taps as f64 / (1.0 + nearest * nearest) - 1e-9).ceil();
            let s = (s as u32).clamp(1, taps);
            coords.extend((0..s).map(|i| a0 + (i as f64 + 0.5) * texel / s as f64));
            offsets.push(coords.len());
        }
        Self { coords, offsets }
    }

    /// Indices of texel `k`'s taps.
    #[inline]
    fn texel(&self, k: usize) -> std::ops::Range<usize> {
        self.offsets[k]..self.offsets[k + 1]
    }
}

/// The tap grid of one face in [`latlong_to_cube`]: up to S×S taps per texel (see
/// [`TapAxis`]), evenly spaced in the face plane, with what depends on a tap's column alone
/// computed once.
struct FaceTaps {
    face: usize,
    axis: TapAxis,
    /// Added to the default convention's u to get this map's (see [`LatLongConvention`]).
    u_shift: f64,
    /// On the four side faces "down" is −Y, so a tap's longitude u and its distance from the
    /// Y axis depend on its column alone: computed once per tap column. `None` on ±Y.
    columns: Option<Vec<Column>>,
    /// On ±Y: twice the default convention's longitude u₀ of the face's a = 0 line (the mirror
    /// of its taps at ±a; the line's two halves, half a turn apart, give the same 2·u₀ mod 1).
    twice_u0: f64,
}

impl FaceTaps {
    fn new(face: usize, n: u32, taps: u32, u_shift: f64) -> Self {
        let mut this = Self {
            face,
            axis: TapAxis::new(n, taps),
            u_shift,
            columns: None,
            twice_u0: 0.0,
        };
        if FACE_BASIS[face].down == DVec3::NEG_Y {
            let columns = this
                .axis
                .coords
                .iter()
                .map(|&a| {
                    let DVec3 { x, z, .. } = face_point(face, a, 0.0);
                    Column {
                        u: this.shifted(0.5 + atan2(z, x) / (2.0 * PI)),
                        r2: 1.0 + a * a,
                        inv_horizontal: 1.0 / x.hypot(z),
                    }
                })
                .collect();
            this.columns = Some(columns);
        } else {
            let DVec3 { x, z, .. } = face_point(face, 0.0, 1.0);
            this.twice_u0 = 2.0 * (0.5 + atan2(z, x) / (2.0 * PI));
        }
        this
    }

    /// A default-convention u in this map's convention.
    #[inline]
    fn shifted(&self, u: f64) -> f64 {
        if self.u_shift == 0.0 {
            u
        } else {
            wrap01(u + self.u_shift).clamp(0.0, 1.0)
        }
    }

    /// The solid-angle-weighted means of the taps of texel row `y`, into `out`: tap row by
    /// tap row across the whole face, first each tap's weight and position (a loop without
    /// lookups, which the compiler vectorises on the side faces), then the lookups, in order,
    /// so that consecutive taps read neighbouring pixels.
    ///
    /// With `mirror` (on +Y only), also row N − 1 − y of −Y: its taps are those of this row
    /// mirrored through the equator, ( a, −1, −b) for ( a, 1, b), at the same weights and u and
    /// at θ' = π − θ, so the one computation of each tap serves both faces. [`integrate`] walks
    /// ±Y so and the side faces by [`integrate_side_rows`]; this walk of any one face alone is
    /// what the tests compare both with.
    ///
    /// Only the texels `texels` of the row are made (on ±Y a range and its mirror: the taps
    /// of the first range, halved, give the rest); `out` and `mirror` are indexed by x.
    fn integrate_row(
        &self,
        source: &TapSource,
        y: u32,
        texels: &[std::ops::Range<usize>; 2],
        sums: &mut RowSums,
        out: &mut [[f32; 4]],
        mirror: Option<&mut [[f32; 4]]>,
    ) {
        let xs = || texels.iter().cloned().flatten();
        for x in xs() {
            sums.value[x] = [0.0; 4];
            sums.mirror[x] = [0.0; 4];
            sums.weight[x] = 0.0;
        }
        let first = &texels[0];
        let taps = self.axis.offsets[first.start]..self.axis.offsets[first.end];
        let count = self.axis.coords.len();
        for j in self.axis.texel(y as usize) {
            let b = self.axis.coords[j];
            self.tap_row(b, taps.clone(), sums);
            if self.columns.is_some() {
                for i in taps.clone() {
                    sums.tap_rows[i] = source.locate(sums.tap_theta[i]);
                }
            } else {
                // On ±Y a tap and its mirror at −a have one θ (`tap_row`): located once.
                for m in taps.start..taps.end.min(count.div_ceil(2)) {
                    let rows = source.locate(sums.tap_theta[m]);
                    sums.tap_rows[m] = rows;
                    sums.tap_rows[count - 1 - m] = rows;
                }
            }
            for x in xs() {
                let (value_sum, mirror_sum, weight_sum) =
                    (&mut sums.value[x], &mut sums.mirror[x], &mut sums.weight[x]);
                // A texel's taps of one tap row (at most 16) are summed in f32, 4-wide, and
                // then added to the f64 sums: rounding stays below 1e-6 of the texel's value.
                let (mut values, mut mirrored, mut weights) = ([0.0f32; 4], [0.0f32; 4], 0.0f32);
                for i in self.axis.texel(x) {
                    let (weight, u, rows) = (sums.tap_weight[i], sums.tap_u[i], sums.tap_rows[i]);
                    let value = source.sample_at(rows, u);
                    for c in 0..4 {
                        values[c] += weight * value[c];
                    }
                    if mirror.is_some() {
                        // θ' = π − θ lies between the mirrored rows (see `TapSource::mirrored`).
                        let value = source.sample_at(source.mirrored(rows), u);
                        for c in 0..4 {
                            mirrored[c] += weight * value[c];
                        }
                    }
                    weights += weight;
                }
                for c in 0..4 {
                    value_sum[c] += values[c] as f64;
                    mirror_sum[c] += mirrored[c] as f64;
                }
                *weight_sum += weights as f64;
            }
        }
        let mean = |value: &[f64; 4], weight: f64| value.map(|v| (v / weight) as f32);
        for x in xs() {
            out[x] = mean(&sums.value[x], sums.weight[x]);
        }
        if let Some(mirror) = mirror {
            for x in xs() {
                mirror[x] = mean(&sums.mirror[x], sums.weight[x]);
            }
        }
    }

    /// Weight (the differential solid angle 1/(1 + a² + b²)^{3/2}), u and θ of the taps `taps`
    /// (indices into the axis) of the tap row at face-plane height `b`, into `sums`; on ±Y
    /// also of their mirrors (see below).
    fn tap_row(&self, b: f64, taps: std::ops::Range<usize>, sums: &mut RowSums) {
        match &self.columns {
            // y = −b on side faces, so θ = atan2(|xz|, −b) = π/2 + atan(b/|xz|), |b/|xz|| ≤ 1.
            Some(columns) => {
                for i in taps {
                    let column = &columns[i];
                    let r2 = column.r2 + b * b;
                    sums.tap_weight[i] = (1.0 / (r2 * r2.sqrt())) as f32;
                    sums.tap_u[i] = column.u;
                    sums.tap_theta[i] = FRAC_PI_2 + atan_unit(b * column.inv_horizontal);
                }
            }
            // On ±Y the tap at −a is the tap at a mirrored through the plane of the face's
            // axis and its a = 0 line: the same weight and θ, and the default convention's
            // longitude 2·u₀ − u, u₀ that line's. Tap coordinates are symmetric (`TapAxis`),
            // so the taps of the first half of a tap row (with the middle tap of an odd count)
            // give their mirrors, and the atan2s and square roots are computed for half the taps.
            None => {
                let coords = &self.axis.coords;
                let count = coords.len();
                let half = count.div_ceil(2);
                let computed = taps.start..taps.end.min(half);
                for i in computed.clone() {
                    let a = coords[i];
                    let r2 = 1.0 + a * a + b * b;
                    sums.tap_weight[i] = (1.0 / (r2 * r2.sqrt())) as f32;
                    let DVec3 { x, y, z } = face_point(self.face, a, b);
                    sums.tap_u[i] = 0.5 + atan2(z, x) / (2.0 * PI);
                    // x, z ∈ [−1, 1]: no overflow for hypot to guard against.
                    sums.tap_theta[i] = atan2((x * x + z * z).sqrt(), y);
                }
                for m in computed.clone() {
                    let i = count - 1 - m;
                    if i >= half {
                        sums.tap_weight[i] = sums.tap_weight[m];
                        sums.tap_theta[i] = sums.tap_theta[m];
                        // 2·u₀ − u ∈ (−1, 2): at most one wrap each way.
                        sums.tap_u[i] = wrap01(self.twice_u0 - sums.tap_u[m]).clamp(0.0, 1.0);
                        sums.tap_u[i] = self.shifted(sums.tap_u[i]);
                    }
                }
                for u in &mut sums.tap_u[computed] {
                    *u = self.shifted(*u);
                }
            }
        }
    }
}

/// Texel row `y` of the four side faces at once, into `rows[..4]`, and with `mirror` their
/// row N − 1 − y into `rows[4..]`: the same taps as [`FaceTaps::integrate_row`] (the same
/// weights, positions and lookups, summed in another order), in far less work. On ±X and ±Z a
/// tap's weight and θ depend on its tap column's a and its tap row's b alone, the same on all
/// four faces, and its u on the column alone; so a tap column's weights and rows are found
/// once for four faces, and down a tap column (one u) a source row is interpolated in u once
/// for all the taps that read it, not once per tap. Row N − 1 − y's taps are row y's mirrored
/// through the equator (b ↦ −b: the same weight and u, θ' = π − θ), so their rows come from
/// the same search ([`TapSource::mirrored`]).
fn integrate_side_rows(
    faces: &[&FaceTaps; 4],
    source: &TapSource,
    (y, mirror): (u32, bool),
    texels: &std::ops::Range<usize>,
    sums: &mut RowSums,
    rows: &mut [Vec<[f32; 4]>; 8],
) {
    let axis = &faces[0].axis;
    let columns: [&[Column]; 4] =
        std::array::from_fn(|f| faces[f].columns.as_deref().expect("a side face"));
    let tap_rows = &axis.coords[axis.texel(y as usize)];
    for x in texels.clone() {
        let (mut values, mut weight) = ([[0.0f64; 4]; 8], 0.0f64);
        for i in axis.texel(x) {
            // This tap column's taps in the texel: weights and rows, shared by the four faces.
            let column = &columns[0][i];
            sums.column.clear();
            let mut column_weight = 0.0f32;
            for &b in tap_rows {
                let r2 = column.r2 + b * b;
                let w = (1.0 / (r2 * r2.sqrt())) as f32;
                let theta = FRAC_PI_2 + atan_unit(b * column.inv_horizontal);
                sums.column.push((source.locate(theta), w));
                column_weight += w;
            }
            weight += column_weight as f64;
            let (direct, mirrored) = values.split_at_mut(4);
            let us: [f64; 4] = std::array::from_fn(|f| columns[f][i].u);
            let [rows, mirrored_rows] = &mut sums.rows;
            let taps = &sums.column;
            add_columns(source, taps, us, (i, rows), |p| p, direct);
            if mirror {
                let flip = |p| source.mirrored(p);
                add_columns(source, taps, us, (i, mirrored_rows), flip, mirrored);
            }
        }
        let made = if mirror { 8 } else { 4 };
        for (row, value) in rows.iter_mut().zip(&values).take(made) {
            row[x] = value.map(|v| (v / weight) as f32);
        }
    }
}

/// What a tap on a side face owes to its column alone.
struct Column {
    /// Longitude, in the map's convention.
    u: f64,
    /// 1 + a², a the face-plane coordinate.
    r2: f64,
    /// 1 / |xz|, the inverse distance from the Y axis in the face plane.
    inv_horizontal: f64,
}

#[path = "resample_columns.rs"]
mod columns;
use columns::{add_columns, ColumnRows, RESAMPLE_BAND};

#[path = "resample_stream.rs"]
mod stream;
pub(super) use stream::{band_bytes, stream_into_cube, RowSupply, Streamed};

#[cfg(test)]
#[path = "resample_tests.rs"]
mod tests;
