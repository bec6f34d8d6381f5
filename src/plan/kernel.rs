//! The kernels: fall-off shapes, their widths and cut-offs (all policy constants of a kernel
//! live here, computed in f64; both executors read them through the plan).

use serde::Serialize;

use crate::geometry::cube::angle_to_chord2;

/// Angular fall-off of the filter kernel (CubeMapGen's filter types).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// Uniform weight inside the cone.
    Disc,
    /// Weight falls linearly with angle, from 1 at the centre to 0 at the rim: 1 − θ/θmax.
    Cone,
    /// Weight cos θ (CubeMapGen's "cosine": the dot product, clamped at 0).
    Cosine,
    /// Angular Gaussian exp(−θ²/2σ²) with σ = θmax/3 (three deviations at the rim).
    Gaussian,
    /// Phong lobe cosⁿθ, cut off where it falls below ε (cmft's radiance filter).
    CosinePower,
    /// GGX specular lobe with n = v = r, weighted by N·L: D_GGX(cos(θ/2))·cos θ, cut off where
    /// it falls below ε of its peak (the `ggx` preset; α² travels in `cosine_power`).
    Ggx,
}

impl Kernel {
    /// The name the command line and reports use.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Disc => "disc",
            Kernel::Cone => "cone",
            Kernel::Cosine => "cosine",
            Kernel::Gaussian => "gaussian",
            Kernel::CosinePower => "cosine-power",
            Kernel::Ggx => "ggx",
        }
    }

    /// Every kernel.
    pub const ALL: [Kernel; 6] = [
        Kernel::Disc,
        Kernel::Cone,
        Kernel::Cosine,
        Kernel::Gaussian,
        Kernel::CosinePower,
        Kernel::Ggx,
    ];
}

/// Relative weight of the GGX kernel (n = v = r, times N·L) at squared chord `c2` from the
/// axis, for a lobe of roughness α²: w(θ)/w(0) = cos θ / (1 + c²·k)², k = (1 − α²)/(4α²).
/// From D(μ) = α²/(π(μ²(α² − 1) + 1)²) at μ² = cos²(θ/2) = 1 − c²/4, whose denominator is
/// α² + (c²/4)(1 − α²): a sum of positive terms, exact for small α. 0 beyond 90°.
pub fn ggx_weight(alpha2: f64, c2: f64) -> f64 {
    let k = ggx_k(alpha2);
    let q = 1.0 + c2 * k;
    (1.0 - 0.5 * c2).max(0.0) / (q * q)
}

/// The constant k = (1 − α²)/(4α²) of [`ggx_weight`] (what the shader receives).
pub fn ggx_k(alpha2: f64) -> f64 {
    (1.0 - alpha2) / (4.0 * alpha2)
}

/// Half-angle where the GGX kernel of roughness α² falls to `epsilon` of its peak, by
/// bisection in f64 (the weight falls monotonically from 1 at θ = 0 to 0 at 90°).
pub fn ggx_cutoff(alpha2: f64, epsilon: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ggx_weight(alpha2, angle_to_chord2(mid)) > epsilon {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    hi
}

/// Default cut-off of the `ggx` preset: the lobe is gathered where its weight is at least
/// 1e-5 of its peak (cmft's ε). GGX falls only as θ⁻⁴, so a narrow lobe leaves about √ε ≈ 0.3 %
/// of its energy outside the cone (a bias toward the lobe's centre, not noise); rough levels
/// reach 90° first and lose nothing but the part below the horizon. Measured at 256² against
/// ε = 1e-8 (README): worst level relative L1 9.3e-3 at ε = 1e-4, 2.4e-3 at 1e-5, 4.1e-4 at 1e-6.
pub const GGX_EPSILON: f64 = 1e-5;

/// Standard deviations of the angular Gaussian that fit inside its cone: σ = θmax / 3.
pub const GAUSSIAN_SIGMAS_AT_RIM: f64 = 3.0;

/// σ of the angular Gaussian of a cone of half-angle `half_angle_rad` (see [`GAUSSIAN_SIGMAS_AT_RIM`]).
pub fn gaussian_sigma(half_angle_rad: f64) -> f64 {
    half_angle_rad / GAUSSIAN_SIGMAS_AT_RIM
}

/// 1/(2σ²) of the angular Gaussian exp(−θ²/2σ²) of a cone of half-angle `half_angle_rad`.
pub fn gaussian_k(half_angle_rad: f64) -> f64 {
    let sigma = gaussian_sigma(half_angle_rad);
    1.0 / (2.0 * sigma * sigma)
}

/// Per-axis RMS angular radius of a kernel (small-angle): the width that box-filtered pyramid
/// texels add to, and what `--min-kernel-texels` counts texels of.
pub fn kernel_sigma(kernel: Kernel, half_angle_rad: f64, cosine_power: f64) -> f64 {
    match kernel {
        // cosⁿθ ≈ exp(−nθ²/2).
        Kernel::CosinePower => (1.0 / cosine_power.max(1e-9)).sqrt().min(half_angle_rad),
        // GGX (α² in `cosine_power`): its θ⁻⁴ tail makes the RMS depend on the cut-off, so
        // integrate the truncated lobe numerically: ⟨θ²⟩/2 per axis over the cone.
        Kernel::Ggx => ggx_sigma(cosine_power, half_angle_rad),
        Kernel::Gaussian => gaussian_sigma(half_angle_rad),
        // Uniform disc of radius R: R/2 per axis; cos θ over a cone is nearly uniform.
        Kernel::Disc | Kernel::Cosine => half_angle_rad / 2.0,
        // Linear fall-off: ⟨r²⟩ = 0.3 R², per axis 0.15 R².
        Kernel::Cone => half_angle_rad * 0.15f64.sqrt(),
    }
}

/// Per-axis RMS angular radius of the GGX kernel of roughness α² truncated at `half_angle_rad`
/// (midpoint rule in θ with the sin θ area element; smooth integrand, 512 steps).
pub fn ggx_sigma(alpha2: f64, half_angle_rad: f64) -> f64 {
    if alpha2 <= 0.0 {
        return 0.0;
    }
    let steps = 512;
    let h = half_angle_rad / steps as f64;
    let (mut m0, mut m2) = (0.0f64, 0.0f64);
    for i in 0..steps {
        let t = (i as f64 + 0.5) * h;
        let w = ggx_weight(alpha2, angle_to_chord2(t)) * t.sin();
        m0 += w;
        m2 += w * t * t;
    }
    (0.5 * m2 / m0).sqrt()
}

/// ∫ w dΩ over the cone of half-angle θmax for the GGX kernel of roughness α² ([`ggx_weight`],
/// w = u/(1 + 2k(1 − u))² with u = cos θ): with S = 1 + 2k(1 − cos θmax), in closed form
/// 2π/(2k)·[(1 + 1/(2k))(1 − 1/S) − ln S/(2k)]; where k is small (α near 1) that cancels, and
/// a midpoint rule in u over the smooth integrand takes its place.
pub fn ggx_integral(alpha2: f64, half_angle_rad: f64) -> f64 {
    let k = ggx_k(alpha2);
    let lo = half_angle_rad.cos();
    if k < 1e-3 {
        let steps = 4096;
        let h = (1.0 - lo) / steps as f64;
        let sum: f64 = (0..steps)
            .map(|i| {
                let u = lo + (i as f64 + 0.5) * h;
                let q = 1.0 + 2.0 * k * (1.0 - u);
                u / (q * q)
            })
            .sum();
        return 2.0 * std::f64::consts::PI * sum * h;
    }
    let s = 1.0 + 2.0 * k * (1.0 - lo);
    let inv = 1.0 / (2.0 * k);
    2.0 * std::f64::consts::PI * inv * ((1.0 + inv) * (1.0 - 1.0 / s) - s.ln() * inv)
}

/// The integral over its cone that a moments gather of `kernel` divides by
/// (`LevelPlan::lobe_integral`): cosine power n or GGX α², both carried in `cosine_power`.
pub fn lobe_integral(kernel: Kernel, cosine_power: f64, half_angle_rad: f64) -> f64 {
    match kernel {
        Kernel::Ggx => ggx_integral(cosine_power, half_angle_rad),
        _ => cosine_power_integral(cosine_power, half_angle_rad),
    }
}

/// The m of a moments tap's widening factor 1/(1 + m·v), v its energy's spread: n for cosⁿ,
/// widened to n/(1 + nv) (exact where cosⁿ is its Gaussian, e^(−nθ²/2)) and scaled to keep its
/// integral; 4k for GGX (k = (1 − α²)/(4α²), the shader's constant for GGX), whose lobe is
/// blurred by v to second order instead, w + v/2·Δw = w·(1 + 4kv·(2kc² − 1)/(1 + kc²)²): a
/// k/(1 + 4kv) in the core would also swell the θ⁻⁴ tail by 1 + 4kv, which a blur leaves as
/// it is (that form measured 2.77e-2 against the box's 2.41e-2 on the bundled map's sharpest
/// GGX level from 64²).
pub fn moments_widening(kernel: Kernel, cosine_power: f64) -> f64 {
    match kernel {
        Kernel::Ggx => 4.0 * ggx_k(cosine_power),
        _ => cosine_power,
    }
}

/// ∫ cosⁿθ dΩ over the cone of half-angle θmax: 2π(1 − cosⁿ⁺¹θmax)/(n + 1).
pub fn cosine_power_integral(n: f64, half_angle_rad: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - half_angle_rad.cos().powf(n + 1.0)) / (n + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ w dΩ by a fine midpoint rule in θ, for comparison.
    fn ggx_integral_numeric(alpha2: f64, half_angle_rad: f64) -> f64 {
        let steps = 200_000;
        let h = half_angle_rad / steps as f64;
        let sum: f64 = (0..steps)
            .map(|i| {
                let t = (i as f64 + 0.5) * h;
                ggx_weight(alpha2, angle_to_chord2(t)) * t.sin()
            })
            .sum();
        2.0 * std::f64::consts::PI * sum * h
    }

    #[test]
    fn ggx_integral_matches_quadrature_on_both_branches() {
        // Sharp lobes (the closed form), α near 1 (the midpoint rule in cos θ, k < 1e-3) and
        // the boundary between them.
        for alpha in [1.0 / 64.0, 0.1, 0.3, 0.7, 0.97, 0.999, 1.0] {
            let alpha2: f64 = alpha * alpha;
            let half = ggx_cutoff(alpha2, GGX_EPSILON).min(std::f64::consts::FRAC_PI_2);
            let (a, b) = (
                ggx_integral(alpha2, half),
                ggx_integral_numeric(alpha2, half),
            );
            assert!((a - b).abs() <= 1e-7 * b, "α {alpha}: {a} vs {b}");
        }
    }
}
