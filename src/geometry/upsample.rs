//! A cube level made larger, for levels whose lobe spans many texels and which are gathered at
//! a smaller size (`LevelPlan::upsample_from`): inside each face by Catmull-Rom (bicubic, the
//! 4×4 texels around the point; its error falls as h³ where bilinear's falls as h²), and where
//! those texels would cross the face's edge by the seamless bilinear sample
//! (`sample::Sampler::Seamless`: across face edges, and at a face corner the mean of its three
//! texels).

use super::cube::{texel_center, texel_direction, FACES};
use super::cubemap::{for_each_face, CubeLevel};
use super::sample::{sample, Sampler};

/// Catmull-Rom weights of the texels at −1, 0, 1, 2 from a point `t` ∈ [0, 1) past texel 0.
fn catmull_rom(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        -0.5 * t3 + t2 - 0.5 * t,
        1.5 * t3 - 2.5 * t2 + 1.0,
        -1.5 * t3 + 2.0 * t2 + 0.5 * t,
        0.5 * t3 - 0.5 * t2,
    ]
}

/// An output texel's first source texel along one axis and the four taps' weights, or `None`
/// where they would leave the face.
type AxisTaps = Option<(usize, [f64; 4])>;

/// One axis of the Catmull-Rom sample at `n_out` output texels from `n_src`: for each output
/// texel, the first of its four source texels and their weights, or `None` where the four would
/// leave the face. An output texel's centre lies on the face it belongs to, at face coordinate
/// `texel_center`, so both axes of every face share these.
fn axis_taps(n_out: u32, n_src: u32) -> Vec<AxisTaps> {
    let n = n_src as i64;
    (0..n_out)
        .map(|x| {
            // Continuous source texel coordinate: texel i's centre at i.
            let u = (texel_center(x, n_out) + 1.0) * 0.5 * n_src as f64 - 0.5;
            let i0 = u.floor() as i64;
            (i0 >= 1 && i0 + 2 < n).then(|| ((i0 - 1) as usize, catmull_rom(u - i0 as f64)))
        })
        .collect()
}

/// The output columns whose four taps lie on the face, the same on every face and row: each
/// with its first tap and weights, and as one run (the first tap grows with the column).
struct OnFace {
    columns: Vec<(usize, usize, [f64; 4])>,
    inner: std::ops::Range<usize>,
}

impl OnFace {
    fn new(taps: &[AxisTaps]) -> Self {
        let columns: Vec<(usize, usize, [f64; 4])> = taps
            .iter()
            .enumerate()
            .filter_map(|(x, t)| t.map(|(i, w)| (x, i, w)))
            .collect();
        let inner = columns.first().map_or(0..0, |f| f.0..f.0 + columns.len());
        debug_assert!(columns.iter().zip(inner.clone()).all(|(c, x)| c.0 == x));
        Self { columns, inner }
    }
}

/// One source row's Catmull-Rom sums along the row for each output column (Σ_p w_p·t) and the
/// least of those four taps, per channel, each `n` long (meaningful only at the columns whose
/// taps lie on the face): planar, so that the vertical sums below run along contiguous columns.
#[derive(Clone, Default)]
struct RowSums {
    sums: [Vec<f64>; 3],
    least: [Vec<f64>; 3],
}

impl RowSums {
    /// Source row `src`'s sums at the columns `columns` (each with its first tap and weights).
    fn fill(&mut self, src: &[[f32; 4]], n: usize, columns: &[(usize, usize, [f64; 4])]) {
        for c in 0..3 {
            self.sums[c].resize(n, 0.0);
            self.least[c].resize(n, f64::MAX);
        }
        for &(x, i, w) in columns {
            for c in 0..3 {
                let mut sum = 0.0f64;
                let mut low = f64::MAX;
                for (wp, t) in w.iter().zip(&src[i..i + 4]) {
                    sum += wp * t[c] as f64;
                    low = low.min(t[c] as f64);
                }
                self.sums[c][x] = sum;
                self.least[c][x] = low;
            }
        }
    }
}

/// Face `face` of `level` upsampled into `out` (`n`² texels): Catmull-Rom, separably (each
/// source row's sums along it once per output column, then four rows' per output), where the
/// 4×4 texels lie on the face; elsewhere the seamless bilinear sample. Output rows are made in
/// order, so only the four source rows they read are held (a 4096² level 0 gathered at 1024²
/// would hold 200 MB per face otherwise). The columns on the face (`on_face`) are walked as one
/// run, without a branch.
fn upsample_face(
    level: &CubeLevel,
    face: usize,
    (taps, on_face): (&[AxisTaps], &OnFace),
    out: &mut [[f32; 4]],
) {
    let n = taps.len();
    let m = level.face_size as usize;
    let inner = on_face.inner.clone();
    let seamless = |x: usize, y: usize| {
        let v = sample(
            level,
            texel_direction(face, x as u32, y as u32, n as u32),
            Sampler::Seamless,
        );
        [v[0] as f32, v[1] as f32, v[2] as f32, 1.0]
    };
    // Source rows `first`.. of the window, as the output rows reach them; `spare` keeps the
    // rows' buffers once they leave it.
    let mut window: std::collections::VecDeque<RowSums> = Default::default();
    let mut spare: Vec<RowSums> = Vec::new();
    let mut first = 0usize;
    for (y, out_row) in out.chunks_mut(n).enumerate() {
        let Some((j, w)) = taps[y] else {
            for (x, t) in out_row.iter_mut().enumerate() {
                *t = seamless(x, y);
            }
            continue;
        };
        while !window.is_empty() && first < j {
            spare.extend(window.pop_front());
            first += 1;
        }
        if window.is_empty() {
            first = j;
        }
        while window.len() < 4 {
            let row = first + window.len();
            let mut sums = spare.pop().unwrap_or_default();
            sums.fill(
                &level.texels[(face * m + row) * m..][..m],
                n,
                &on_face.columns,
            );
            window.push_back(sums);
        }
        for x in (0..inner.start).chain(inner.end..n) {
            out_row[x] = seamless(x, y);
        }
        let rows: [&RowSums; 4] = [0, 1, 2, 3].map(|q| &window[q]);
        vertical_sums(&rows, w, inner.clone(), out_row);
    }
}

/// Output columns `inner` of one row from its four source rows' sums (weights `w`): each
/// channel's sum made in the order of its taps (from 0, as a running sum, so that the level is
/// the same whatever the loop's shape), no lower than the least of its 16 taps where that is
/// below 0.
fn vertical_sums(
    rows: &[&RowSums; 4],
    w: [f64; 4],
    inner: std::ops::Range<usize>,
    out_row: &mut [[f32; 4]],
) {
    let out = &mut out_row[inner.clone()];
    for c in 0..3 {
        let s: [&[f64]; 4] = rows.map(|r| &r.sums[c][inner.clone()]);
        let l: [&[f64]; 4] = rows.map(|r| &r.least[c][inner.clone()]);
        for (x, t) in out.iter_mut().enumerate() {
            // Catmull-Rom's negative lobes undershoot beside a bright texel; no lower than its
            // taps, a level of non-negative light stays non-negative (and the error can only
            // shrink, as the true value is no lower either for a lobe of non-negative weights).
            let mut v = 0.0f64;
            v += w[0] * s[0][x];
            v += w[1] * s[1][x];
            v += w[2] * s[2][x];
            v += w[3] * s[3][x];
            let low = f64::MAX.min(l[0][x]).min(l[1][x]).min(l[2][x]).min(l[3][x]);
            t[c] = v.max(low.min(0.0)) as f32;
        }
    }
    for t in out.iter_mut() {
        t[3] = 1.0;
    }
}

/// `level` upsampled to face size `face_size` (at least the level's own), faces shared among
/// the cores: each texel `level` sampled at its centre's direction, by Catmull-Rom where the
/// 4×4 texels around it lie on one face, else by the seamless bilinear sample.
pub fn upsample(level: &CubeLevel, face_size: u32) -> CubeLevel {
    assert!(face_size >= level.face_size, "upsampling to a smaller face");
    let n = face_size as usize;
    let taps = axis_taps(face_size, level.face_size);
    let on_face = OnFace::new(&taps);
    let mut texels = vec![[0.0f32; 4]; FACES * n * n];
    let threads = std::thread::available_parallelism().map_or(1, |p| p.get());
    for_each_face(
        &mut texels,
        threads,
        || (),
        |_, face, out| upsample_face(level, face, (&taps, &on_face), out),
    );
    CubeLevel { face_size, texels }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// A constant level stays constant; a level that is a smooth function of direction comes
    /// back close to that function at the larger size, closer inside the faces (Catmull-Rom)
    /// than along their edges (bilinear across them); and a level upsampled to its own size
    /// is itself.
    #[test]
    fn upsampling_keeps_constants_and_follows_smooth_levels() {
        let constant = CubeLevel::filled(5, [2.0, 1.0, 0.5, 1.0]);
        let up = upsample(&constant, 20);
        let near = |t: &[f32; 4], v: [f32; 3]| (0..3).all(|c| (t[c] - v[c]).abs() < 1e-6);
        assert!(up.texels.iter().all(|t| near(t, [2.0, 1.0, 0.5])));
        // A lobe 40° wide around a direction between three faces.
        let axis = DVec3::new(0.6, 0.5, -0.62).normalize();
        let f = |d: DVec3| (8.0 * (d.normalize().dot(axis) - 1.0)).exp();
        let coarse = CubeLevel::from_fn(32, |face, x, y| {
            let v = f(texel_direction(face, x, y, 32)) as f32;
            [v, 0.5 * v, 0.25, 1.0]
        });
        let fine = upsample(&coarse, 128);
        // Worst error inside the faces and in their outer band of 1.5 coarse texels (where
        // the taps cross edges and corners): bilinear errs by about h²/(8σ²) of the peak,
        // 0.4 %, Catmull-Rom by far less.
        let (mut inner, mut band) = (0.0f64, 0.0f64);
        for face in 0..FACES {
            for y in 0..128 {
                for x in 0..128 {
                    let want = f(texel_direction(face, x, y, 128));
                    let got = fine.get(face, x, y)[0] as f64;
                    let near_edge = x.min(y).min(127 - x).min(127 - y) < 8;
                    let worst = if near_edge { &mut band } else { &mut inner };
                    *worst = worst.max((got - want).abs());
                }
            }
        }
        assert!(
            inner < 5e-4 && band < 8e-3,
            "inner {inner:.2e}, edge band {band:.2e}"
        );
        assert_eq!(upsample(&coarse, 32), coarse);
    }

    /// The separable sum is the 4×4 Catmull-Rom sample at each texel's direction, found as the
    /// seamless sampler finds its face and coordinates, at ratios that are not powers of two.
    #[test]
    fn the_separable_sum_is_the_sample_at_each_direction() {
        use crate::geometry::cube::direction_to_face;
        for (small, large) in [(12u32, 40u32), (25, 100), (7, 8)] {
            let level = CubeLevel::from_fn(small, |face, x, y| {
                let v = ((face * 31 + x as usize * 7 + y as usize * 13) % 17) as f32 - 3.0;
                [v, 0.5 * v + 1.0, 2.0, 1.0]
            });
            let up = upsample(&level, large);
            let n = small as i64;
            for face in 0..FACES {
                for y in 0..large {
                    for x in 0..large {
                        let (f, a, b) = direction_to_face(texel_direction(face, x, y, large));
                        let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
                        let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
                        let (i0, j0) = (u.floor() as i64, v.floor() as i64);
                        let want = if i0 < 1 || j0 < 1 || i0 + 2 >= n || j0 + 2 >= n {
                            sample(
                                &level,
                                texel_direction(face, x, y, large),
                                Sampler::Seamless,
                            )
                        } else {
                            assert_eq!(f, face);
                            let (wu, wv) = (catmull_rom(u - i0 as f64), catmull_rom(v - j0 as f64));
                            let mut out = [0.0f64; 3];
                            let mut least = [f64::MAX; 3];
                            for (q, wq) in wv.iter().enumerate() {
                                for (p, wp) in wu.iter().enumerate() {
                                    let t = level.get(
                                        f,
                                        (i0 - 1 + p as i64) as u32,
                                        (j0 - 1 + q as i64) as u32,
                                    );
                                    for c in 0..3 {
                                        out[c] += wp * wq * t[c] as f64;
                                        least[c] = least[c].min(t[c] as f64);
                                    }
                                }
                            }
                            [0, 1, 2].map(|c| out[c].max(least[c].min(0.0)))
                        };
                        let got = up.get(face, x, y);
                        for c in 0..3 {
                            assert!(
                                (got[c] as f64 - want[c]).abs() <= 1e-5 * (1.0 + want[c].abs()),
                                "{small}→{large} face {face} ({x}, {y}) channel {c}: {} against {}",
                                got[c],
                                want[c]
                            );
                        }
                    }
                }
            }
        }
    }

    /// A single bright texel on a black face (the sharpest light a level can hold) comes back
    /// without negative texels beside it, where Catmull-Rom's negative lobes would put them,
    /// and with its light spread around it.
    #[test]
    fn a_bright_texel_on_black_upsamples_without_negative_light() {
        let mut level = CubeLevel::filled(16, [0.0, 0.0, 0.0, 1.0]);
        level.set(2, 8, 8, [1e4, 5e3, 1.0, 1.0]);
        let up = upsample(&level, 64);
        let least = up
            .texels
            .iter()
            .flat_map(|t| t[..3].to_vec())
            .fold(f32::MAX, f32::min);
        assert!(least >= 0.0, "{least:e}");
        assert!(up.get(2, 33, 33)[0] > 1e3);
    }
}
