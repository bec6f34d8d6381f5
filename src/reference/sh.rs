//! The SH projection in f64, mirroring shaders/sh.wgsl (which sums f32 partials per workgroup):
//! L_lm = Σ_texels L·Y_lm(d)·Ω with the exact texel solid angles.

use crate::geometry::cube::{self, FACES};
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::sh::{
    basis_factors, basis_with, coefficient_count, ShCoefficients, MAX_ORDER,
};

/// Projects a cube level onto the SH basis up to `order` in f64:
/// L_lm = Σ_texels L·Y_lm(d)·Ω with the exact texel solid angles.
pub fn project(level: &CubeLevel, order: u32) -> ShCoefficients {
    assert!(order <= MAX_ORDER, "SH order {order} > {MAX_ORDER}");
    ShCoefficients {
        order,
        radiance: radiance_coefficients(level, order),
    }
}

/// The RGB coefficients L_lm of [`project`], at any order (the bake's SH stops at
/// [`MAX_ORDER`]; `examples/zonal_harmonics.rs` goes to 24).
pub fn radiance_coefficients(level: &CubeLevel, order: u32) -> Vec<[f64; 3]> {
    let table = cube::texel_table(level.face_size);
    let count = coefficient_count(order);
    let mut sums = vec![[0.0f64; 3]; count];
    let mut y = vec![0.0; count];
    let factors = basis_factors(order);
    for (t, info) in level.texels.iter().zip(&table) {
        basis_with(order, &factors, info.direction, &mut y);
        for k in 0..count {
            let w = y[k] * info.solid_angle;
            for ch in 0..3 {
                sums[k][ch] += t[ch] as f64 * w;
            }
        }
    }
    debug_assert_eq!(
        level.texels.len(),
        FACES * (level.face_size as usize).pow(2)
    );
    sums
}
