//! atan and atan2 in f64 without libm calls, for the resampler's taps (src/io/resample.rs),
//! where the calls were most of a tap's cost.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// atan(t) to within an ulp or two, without a libm call (the calls were most of a tap's cost):
/// Cephes' `atan`, reduced to |x| ≤ 0.66 and a rational approximation there.
#[inline]
pub(super) fn atan(t: f64) -> f64 {
    let x = t.abs();
    // tan(3π/8) = 2.414…: beyond, atan x = π/2 − atan(1/x); above 0.66, π/4 + atan((x−1)/(x+1)).
    let (offset, x) = if x > 2.414_213_562_373_095 {
        (FRAC_PI_2, -1.0 / x)
    } else if x > 0.66 {
        (FRAC_PI_4, (x - 1.0) / (x + 1.0))
    } else {
        (0.0, x)
    };
    (offset + atan_reduced(x)).copysign(t)
}

/// Cephes' rational approximation of atan x for |x| ≤ 0.66.
#[inline]
fn atan_reduced(x: f64) -> f64 {
    const P: [f64; 5] = [
        -8.750_608_600_031_904e-1,
        -1.615_753_718_733_365e1,
        -7.500_855_792_314_705e1,
        -1.228_866_684_490_136e2,
        -6.485_021_904_942_025e1,
    ];
    const Q: [f64; 5] = [
        2.485_846_490_142_306e1,
        1.650_270_098_316_988e2,
        4.328_810_604_912_903e2,
        4.853_903_996_359_137e2,
        1.945_506_571_482_614e2,
    ];
    let z = x * x;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    x + x * z * p / q
}

/// [`atan`] for |t| ≤ 1, without branches (the side faces' θ), so that a loop of them vectorises.
#[inline]
pub(super) fn atan_unit(t: f64) -> f64 {
    let x = t.abs();
    let big = x > 0.66;
    let reduced = if big { (x - 1.0) / (x + 1.0) } else { x };
    let offset = if big { FRAC_PI_4 } else { 0.0 };
    (offset + atan_reduced(reduced)).copysign(t)
}

/// atan2(y, x) from [`atan`], for finite arguments (atan2(0, 0) = 0).
#[inline]
pub(super) fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let r = if ax >= ay {
        if ax == 0.0 {
            0.0
        } else {
            atan(ay / ax)
        }
    } else {
        FRAC_PI_2 - atan(ax / ay)
    };
    let r = if x < 0.0 { PI - r } else { r };
    r.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan_matches_libm() {
        let mut worst = 0.0f64;
        for k in -2000..=2000 {
            let t = k as f64 / 400.0;
            worst = worst.max((atan(t) - t.atan()).abs());
            for (y, x) in [(t, 1.0), (1.0, t), (t, -1.0), (-1.0, t), (-t, -0.3)] {
                worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 1e-15, "{worst}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
    }
}
