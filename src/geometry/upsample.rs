//! A cube level made larger: each texel of the N×N level the seamless bilinear sample of the
//! smaller one in its direction (`sample::Sampler::Seamless`: across face edges, and at a face
//! corner the mean of its three texels), for levels whose lobe spans many texels and which are
//! gathered at a smaller size (`LevelPlan::upsample_from`).

use super::cube::{texel_direction, FACES};
use super::cubemap::CubeLevel;
use super::sample::{sample, Sampler};

/// `level` upsampled to face size `face_size` (at least the level's own): every texel the
/// seamless bilinear sample of `level` at its centre's direction, rows shared among the cores.
pub fn upsample(level: &CubeLevel, face_size: u32) -> CubeLevel {
    assert!(face_size >= level.face_size, "upsampling to a smaller face");
    let n = face_size as usize;
    let mut texels = vec![[0.0f32; 4]; FACES * n * n];
    let threads = std::thread::available_parallelism().map_or(1, |p| p.get());
    // Rows of all faces, in order, dealt out in contiguous runs.
    let rows_per_thread = (FACES * n).div_ceil(threads);
    std::thread::scope(|scope| {
        for (k, chunk) in texels.chunks_mut(rows_per_thread * n).enumerate() {
            scope.spawn(move || {
                for (j, row) in chunk.chunks_mut(n).enumerate() {
                    let r = k * rows_per_thread + j;
                    let (face, y) = (r / n, (r % n) as u32);
                    for (x, t) in row.iter_mut().enumerate() {
                        let d = texel_direction(face, x as u32, y, face_size);
                        let v = sample(level, d, Sampler::Seamless);
                        *t = [v[0] as f32, v[1] as f32, v[2] as f32, 1.0];
                    }
                }
            });
        }
    });
    CubeLevel { face_size, texels }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cube::texel_direction;
    use glam::DVec3;

    /// A constant level stays constant; a level that is a smooth function of direction comes
    /// back close to that function at the larger size, across face edges too; and a level
    /// upsampled to its own size is itself.
    #[test]
    fn upsampling_keeps_constants_and_follows_smooth_levels() {
        let constant = CubeLevel::filled(5, [2.0, 1.0, 0.5, 1.0]);
        let up = upsample(&constant, 20);
        assert!(up.texels.iter().all(|t| (t[0] - 2.0).abs() < 1e-6
            && (t[1] - 1.0).abs() < 1e-6
            && (t[2] - 0.5).abs() < 1e-6));
        // A lobe 40° wide around a direction between three faces.
        let axis = DVec3::new(0.6, 0.5, -0.62).normalize();
        let f = |d: DVec3| (8.0 * (d.normalize().dot(axis) - 1.0)).exp();
        let coarse = CubeLevel::from_fn(32, |face, x, y| {
            let v = f(texel_direction(face, x, y, 32)) as f32;
            [v, 0.5 * v, 0.25, 1.0]
        });
        let fine = upsample(&coarse, 128);
        // Worst error inside the faces and in their outer coarse texel's band (where the
        // taps cross edges and corners): bilinear errs by about h²/(8σ²) of the peak, 0.4 %.
        let (mut inner, mut band) = (0.0f64, 0.0f64);
        for face in 0..FACES {
            for y in 0..128 {
                for x in 0..128 {
                    let want = f(texel_direction(face, x, y, 128));
                    let got = fine.get(face, x, y)[0] as f64;
                    let near_edge = x.min(y).min(127 - x).min(127 - y) < 4;
                    let worst = if near_edge { &mut band } else { &mut inner };
                    *worst = worst.max((got - want).abs());
                }
            }
        }
        assert!(
            inner < 8e-3 && band < 8e-3,
            "inner {inner:.2e}, edge band {band:.2e}"
        );
        assert_eq!(upsample(&coarse, 32), coarse);
    }
}
