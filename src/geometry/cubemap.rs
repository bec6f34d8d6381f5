//! The `Cubemap` data type: six square faces of RGBA f32 per mip level.

use super::cube::FACES;

/// One mip level: six N×N faces of RGBA f32, texel (face, x, y) at `(face * N + y) * N + x`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubeLevel {
    /// N, the width and height of each face in texels.
    pub face_size: u32,
    /// 6·N² RGBA texels, face by face, each face row-major.
    pub texels: Vec<[f32; 4]>,
}

impl CubeLevel {
    /// A level filled with one value.
    pub fn filled(face_size: u32, value: [f32; 4]) -> Self {
        let n = face_size as usize;
        Self {
            face_size,
            texels: vec![value; FACES * n * n],
        }
    }

    /// A level whose texels are `f(face, x, y)`.
    pub fn from_fn(face_size: u32, mut f: impl FnMut(usize, u32, u32) -> [f32; 4]) -> Self {
        let n = face_size;
        let mut texels = Vec::with_capacity(FACES * (n * n) as usize);
        for face in 0..FACES {
            for y in 0..n {
                for x in 0..n {
                    texels.push(f(face, x, y));
                }
            }
        }
        Self { face_size, texels }
    }

    /// [`from_fn`](Self::from_fn) on the machine's cores, faces split among them
    /// ([`for_each_face`]): the same texels, for a level large enough to pay for the threads.
    pub fn from_fn_par(face_size: u32, f: impl Fn(usize, u32, u32) -> [f32; 4] + Sync) -> Self {
        let n = face_size as usize;
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
        if threads < 2 || n * n * FACES < 1 << 16 {
            return Self::from_fn(face_size, f);
        }
        let mut texels = vec![[0.0f32; 4]; FACES * n * n];
        for_each_face(
            &mut texels,
            threads,
            || (),
            |_, face, part| {
                for (i, t) in part.iter_mut().enumerate() {
                    *t = f(face, (i % n) as u32, (i / n) as u32);
                }
            },
        );
        Self { face_size, texels }
    }

    /// The position of texel (face, x, y) in `texels`.
    #[inline]
    pub fn index(&self, face: usize, x: u32, y: u32) -> usize {
        let n = self.face_size as usize;
        (face * n + y as usize) * n + x as usize
    }

    /// Texel (face, x, y).
    #[inline]
    pub fn get(&self, face: usize, x: u32, y: u32) -> [f32; 4] {
        self.texels[self.index(face, x, y)]
    }

    /// Sets texel (face, x, y) to `value`.
    #[inline]
    pub fn set(&mut self, face: usize, x: u32, y: u32, value: [f32; 4]) {
        let i = self.index(face, x, y);
        self.texels[i] = value;
    }

    /// Σ Ω·value per channel in f64, with exact texel solid angles: the map's integral over
    /// the sphere, which resampling and the pyramid's reduction keep.
    pub fn energy(&self) -> [f64; 3] {
        let n = self.face_size;
        let omega = super::cube::face_solid_angles(n);
        let mut e = [0.0f64; 3];
        for face in self.texels.chunks_exact((n * n) as usize) {
            for (t, w) in face.iter().zip(omega.iter()) {
                for ch in 0..3 {
                    e[ch] += w * t[ch] as f64;
                }
            }
        }
        e
    }

    /// The texels of one face, row-major.
    pub fn face(&self, face: usize) -> &[[f32; 4]] {
        let n2 = (self.face_size * self.face_size) as usize;
        &self.texels[face * n2..(face + 1) * n2]
    }
}

/// A cube map with a mip chain; `levels[0]` is the largest.
#[derive(Clone, Debug, PartialEq)]
pub struct Cubemap {
    /// The mip levels, level 0 (the largest) first.
    pub levels: Vec<CubeLevel>,
}

impl Cubemap {
    /// A cube map of one level, no mips.
    pub fn from_level(level: CubeLevel) -> Self {
        Self {
            levels: vec![level],
        }
    }

    /// Face size of level 0.
    pub fn face_size(&self) -> u32 {
        self.levels[0].face_size
    }

    /// The number of mip levels.
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }
}

/// cmft's last level: every texel becomes the mean of the level (the six 1×1 faces).
pub fn average_faces(level: &mut CubeLevel) {
    let count = level.texels.len() as f64;
    let mut mean = [0.0f64; 4];
    for t in &level.texels {
        for c in 0..4 {
            mean[c] += t[c] as f64 / count;
        }
    }
    let mean = mean.map(|v| v as f32);
    level.texels.iter_mut().for_each(|t| *t = mean);
}

/// Runs `work(scratch, face, part)` for each of the six faces, `part` being the face's
/// `out.len() / 6` values of `out`: the faces shared among up to `threads` threads in runs of
/// consecutive faces, each thread making its `scratch` once (per-face results in `out`, so
/// they are the same on any number of threads).
pub fn for_each_face<T: Send, S>(
    out: &mut [T],
    threads: usize,
    scratch: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, usize, &mut [T]) + Sync,
) {
    let per_face = out.len() / FACES;
    assert_eq!(per_face * FACES, out.len(), "a part of out per face");
    let faces_per_thread = FACES.div_ceil(threads.clamp(1, FACES));
    let (scratch, work) = (&scratch, &work);
    std::thread::scope(|scope| {
        for (k, faces) in out.chunks_mut(faces_per_thread * per_face).enumerate() {
            scope.spawn(move || {
                let mut s = scratch();
                for (f, part) in faces.chunks_mut(per_face).enumerate() {
                    work(&mut s, k * faces_per_thread + f, part);
                }
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every face's part is handed its own face, once, on any number of threads, and each
    /// thread's scratch is made once for its run of faces.
    #[test]
    fn each_face_gets_its_own_part_on_any_number_of_threads() {
        for threads in [0, 1, 2, 4, 7] {
            let mut out = vec![(usize::MAX, 0usize); FACES * 3];
            let made = std::sync::atomic::AtomicUsize::new(0);
            let scratch = || made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            for_each_face(&mut out, threads, scratch, |_, face, part| {
                assert_eq!(part.len(), 3);
                for (k, v) in part.iter_mut().enumerate() {
                    assert_eq!(v.0, usize::MAX, "face {face} written twice");
                    *v = (face, k);
                }
            });
            let want: Vec<(usize, usize)> = (0..FACES * 3).map(|i| (i / 3, i % 3)).collect();
            assert_eq!(out, want, "{threads} threads");
            let runs = FACES.div_ceil(FACES.div_ceil(threads.clamp(1, FACES)));
            assert_eq!(made.into_inner(), runs, "{threads} threads");
        }
    }

    #[test]
    fn energy_of_a_constant_cube_is_its_value_times_four_pi() {
        for n in [1u32, 3, 16] {
            let e = CubeLevel::filled(n, [1.0, 2.0, 0.5, 1.0]).energy();
            let four_pi = 4.0 * std::f64::consts::PI;
            for (got, want) in e.iter().zip([1.0, 2.0, 0.5]) {
                assert!((got / four_pi - want).abs() < 1e-12, "n {n}: {e:?}");
            }
        }
    }
}
