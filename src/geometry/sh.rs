//! Diffuse irradiance by spherical harmonics (Ramamoorthi & Hanrahan, "An Efficient
//! Representation for Irradiance Environment Maps", SIGGRAPH 2001).
//!
//! # Convention
//!
//! Real spherical harmonics, orthonormal on the sphere (∫ Y_lm Y_l'm' dΩ = δ), indexed
//! `l² + l + m` (so order 2 is 9 coefficients, order 4 is 25), **without** the Condon–Shortley
//! phase: Y_1,−1 = +0.488603·y, Y_1,0 = +0.488603·z, Y_1,1 = +0.488603·x, Y_2,−2 = 1.092548·xy,
//! Y_2,−1 = 1.092548·yz, Y_2,0 = 0.315392·(3z² − 1), Y_2,1 = 1.092548·xz,
//! Y_2,2 = 0.546274·(x² − y²) (the table of Ramamoorthi & Hanrahan). Conventions that include
//! the (−1)^m phase (Sloan's "Stupid SH Tricks", cmft) differ by the sign of every coefficient
//! with odd |m|. Directions are the cube's (DESIGN.md §3): +Y up, the face table of `geometry::cube`.
//! General Y_lm: K_lm·P_l^|m|(z) times √2·cos(mφ) (m > 0), √2·sin(|m|φ) (m < 0) or 1 (m = 0),
//! K_lm = √((2l+1)/4π · (l−|m|)!/(l+|m|)!), evaluated in Cartesian form (no atan2).
//!
//! # Irradiance
//!
//! The radiance coefficients are L_lm = Σ_texels L(d)·Y_lm(d)·Ω (exact texel solid angle, f64).
//! Irradiance is E(n) = Σ_lm Â_l·L_lm·Y_lm(n) with the clamped-cosine coefficients
//! Â_0 = π, Â_1 = 2π/3, Â_2 = π/4, Â_3 = 0, Â_4 = −π/24. The irradiance cube stores
//! E/π (the outgoing radiance of a white Lambertian surface, which is also what the exact
//! 180° cosine gather gives: the cosine-weighted average), so a shader multiplies by albedo.

use serde::Serialize;

use glam::DVec3;

use super::cube;
use super::cubemap::CubeLevel;

/// Highest order supported (25 coefficients).
pub const MAX_ORDER: u32 = 4;

/// Number of coefficients of an order-`order` expansion: (order + 1)².
pub const fn coefficient_count(order: u32) -> usize {
    ((order + 1) * (order + 1)) as usize
}

/// Index of Y_lm in a coefficient vector: l² + l + m.
pub const fn index(l: u32, m: i32) -> usize {
    ((l * l + l) as i32 + m) as usize
}

fn factorial(n: u32) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// Normalisation constant K_lm = √((2l+1)/4π · (l−|m|)!/(l+|m|)!).
pub fn normalisation(l: u32, m: i32) -> f64 {
    let am = m.unsigned_abs();
    ((2 * l + 1) as f64 / (4.0 * std::f64::consts::PI) * factorial(l - am) / factorial(l + am))
        .sqrt()
}

/// Per-coefficient factor the basis multiplies the Legendre part by: K_l0 for m = 0,
/// √2·K_l|m| otherwise. Uploaded to the GPU pass (shaders/sh.wgsl) from here, in f64 → f32.
pub fn basis_factors(order: u32) -> Vec<f64> {
    let mut f = vec![0.0; coefficient_count(order)];
    for l in 0..=order {
        for m in -(l as i32)..=(l as i32) {
            let k = normalisation(l, m);
            f[index(l, m)] = if m == 0 {
                k
            } else {
                std::f64::consts::SQRT_2 * k
            };
        }
    }
    f
}

/// All real SH basis functions up to `order` at unit direction `d`, written to `out`
/// (length at least (order+1)²). Mirrored by `sh_basis` in shaders/sh.wgsl.
pub fn basis(order: u32, d: impl Into<DVec3>, out: &mut [f64]) {
    basis_with(order, &basis_factors(order), d, out);
}

/// [`basis`] with the order's [`basis_factors`] made once by the caller, for many directions
/// (a projection, a cube of values; `examples/zonal_harmonics.rs` at high orders).
pub fn basis_with(order: u32, factors: &[f64], d: impl Into<DVec3>, out: &mut [f64]) {
    let DVec3 { x, y, z } = d.into();
    // (x + iy)^m = sin^m θ · e^{imφ}; Q_l^m = P_l^m(z) / sin^m θ, a polynomial in z.
    let (mut re, mut im) = (1.0f64, 0.0f64);
    for m in 0..=order {
        let mi = m as i32;
        // Q_m^m = (2m − 1)!! (no Condon–Shortley phase).
        let q_mm: f64 = (1..=m).map(|k| (2 * k - 1) as f64).product();
        let (mut q2, mut q1) = (0.0f64, 0.0f64);
        for l in m..=order {
            let q = if l == m {
                q_mm
            } else if l == m + 1 {
                z * (2 * m + 1) as f64 * q_mm
            } else {
                ((2 * l - 1) as f64 * z * q1 - (l + m - 1) as f64 * q2) / (l - m) as f64
            };
            if m == 0 {
                out[index(l, 0)] = factors[index(l, 0)] * q;
            } else {
                out[index(l, mi)] = factors[index(l, mi)] * q * re;
                out[index(l, -mi)] = factors[index(l, -mi)] * q * im;
            }
            q2 = q1;
            q1 = q;
        }
        (re, im) = (re * x - im * y, re * y + im * x);
    }
}

/// The clamped-cosine convolution coefficient Â_l (Ramamoorthi & Hanrahan): π, 2π/3, π/4, 0,
/// −π/24 for l = 0..4; in general 0 for odd l > 1 and
/// 2π·(−1)^(l/2−1) / ((l+2)(l−1)) · l! / (2^l · ((l/2)!)²) for even l.
pub fn cosine_lobe(l: u32) -> f64 {
    use std::f64::consts::PI;
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        _ if !l.is_multiple_of(2) => 0.0,
        _ => {
            let h = l / 2;
            let sign = if (h - 1).is_multiple_of(2) { 1.0 } else { -1.0 };
            2.0 * PI * sign / ((l + 2) as f64 * (l - 1) as f64) * factorial(l)
                / (2f64.powi(l as i32) * factorial(h) * factorial(h))
        }
    }
}

/// RGB coefficients of an order-`order` expansion.
#[derive(Clone, Debug, PartialEq)]
pub struct ShCoefficients {
    /// The highest band l (at most 4), so (order + 1)² coefficients.
    pub order: u32,
    /// Radiance coefficients L_lm per channel (RGB), indexed l² + l + m.
    pub radiance: Vec<[f64; 3]>,
}

impl ShCoefficients {
    /// Irradiance coefficients E_lm = Â_l·L_lm (so that E(n) = Σ E_lm·Y_lm(n)).
    pub fn irradiance(&self) -> Vec<[f64; 3]> {
        let mut out = self.radiance.clone();
        for l in 0..=self.order {
            let a = cosine_lobe(l);
            for m in -(l as i32)..=(l as i32) {
                for c in &mut out[index(l, m)] {
                    *c *= a;
                }
            }
        }
        out
    }

    /// Irradiance E(n) at unit direction `n` (RGB).
    pub fn irradiance_at(&self, n: impl Into<DVec3>) -> [f64; 3] {
        eval(&self.irradiance(), self.order, n.into())
    }

    /// Radiance reconstructed from the truncated expansion at `d` (RGB).
    pub fn radiance_at(&self, d: impl Into<DVec3>) -> [f64; 3] {
        eval(&self.radiance, self.order, d.into())
    }

    /// A small cube of E/π (cosine-weighted average radiance; multiply by albedo), alpha 1.
    pub fn irradiance_cube(&self, face_size: u32) -> CubeLevel {
        let e = self.irradiance();
        let mut y = vec![0.0; coefficient_count(self.order)];
        let factors = basis_factors(self.order);
        CubeLevel::from_fn(face_size, |f, x, yy| {
            basis_with(
                self.order,
                &factors,
                cube::texel_direction(f, x, yy, face_size),
                &mut y,
            );
            let mut v = [0.0f64; 3];
            for (k, c) in e.iter().enumerate() {
                for ch in 0..3 {
                    v[ch] += c[ch] * y[k];
                }
            }
            let s = std::f64::consts::FRAC_1_PI;
            [(v[0] * s) as f32, (v[1] * s) as f32, (v[2] * s) as f32, 1.0]
        })
    }

    /// The JSON document `--irradiance` writes beside the cube (see [`ShJson`]).
    pub fn to_json(&self) -> ShJson {
        let diffuse = self
            .irradiance()
            .iter()
            .map(|c| c.map(|v| v * std::f64::consts::FRAC_1_PI))
            .collect();
        ShJson {
            convention: CONVENTION.into(),
            order: self.order,
            coefficient_count: coefficient_count(self.order),
            index: "l*l + l + m".into(),
            cosine_lobe: (0..=self.order).map(cosine_lobe).collect(),
            radiance: self.radiance.clone(),
            irradiance: self.irradiance(),
            irradiance_over_pi: diffuse,
        }
    }
}

/// Stated in every JSON file so that a reader need not guess.
pub const CONVENTION: &str = "real orthonormal spherical harmonics without the Condon-Shortley phase (Ramamoorthi & Hanrahan 2001: Y1-1 = 0.488603 y, Y10 = 0.488603 z, Y11 = 0.488603 x; conventions with the (-1)^m phase negate odd |m|), index l*l + l + m, directions in the cube frame (+Y up, faces +X -X +Y -Y +Z -Z); radiance = sum over texels of L Y_lm solid_angle (no convolution); irradiance = cosine_lobe[l] * radiance (E(n) = sum irradiance_lm Y_lm(n)); irradiance_over_pi = irradiance / pi (what the irradiance cube stores: multiply by albedo)";

/// The coefficients as written to JSON.
#[derive(Clone, Debug, Serialize)]
pub struct ShJson {
    /// [`CONVENTION`]: the basis, sign and index convention and what each array holds.
    pub convention: String,
    /// The highest band l.
    pub order: u32,
    /// (order + 1)², the length of each coefficient array.
    pub coefficient_count: usize,
    /// How (l, m) maps to an array index: "l*l + l + m".
    pub index: String,
    /// Â_l for l = 0..=order.
    pub cosine_lobe: Vec<f64>,
    /// L_lm, RGB, no convolution.
    pub radiance: Vec<[f64; 3]>,
    /// E_lm = Â_l·L_lm.
    pub irradiance: Vec<[f64; 3]>,
    /// E_lm / π.
    pub irradiance_over_pi: Vec<[f64; 3]>,
}

fn eval(coeffs: &[[f64; 3]], order: u32, d: DVec3) -> [f64; 3] {
    let mut y = vec![0.0; coefficient_count(order)];
    basis(order, d, &mut y);
    let mut v = [0.0f64; 3];
    for (k, c) in coeffs.iter().enumerate() {
        for ch in 0..3 {
            v[ch] += c[ch] * y[k];
        }
    }
    v
}
