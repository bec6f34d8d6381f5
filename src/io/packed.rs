//! The two packed HDR encodings engines use for prefiltered cubes: shared-exponent RGB9E5 and
//! the small unsigned floats of B10G11R11. 32 bits per texel, no alpha, no negative values.
//!
//! Both are written bit for bit as the formats define them, so the encoders can be checked
//! against hand-computed values (tests below and tests/formats.rs):
//!
//! - RGB9E5 (`VK_FORMAT_E5B9G9R9_UFLOAT_PACK32`, `DXGI_FORMAT_R9G9B9E5_SHAREDEXP`): R in bits
//!   0–8, G 9–17, B 18–26, the shared exponent in 27–31; value = m · 2^(e − 15 − 9). The
//!   encoder is the one in the EXT_texture_shared_exponent specification, rounding half up.
//! - B10G11R11 (`VK_FORMAT_B10G11R11_UFLOAT_PACK32`, `DXGI_FORMAT_R11G11B10_FLOAT`): R in bits
//!   0–10 and G in 11–21 (5-bit exponent, 6-bit mantissa), B in 22–31 (5-bit exponent, 5-bit
//!   mantissa); exponent bias 15 as in f16, with denormals. Rounds to nearest, ties to even
//!   (what f32 → f16 conversion does).

/// The largest RGB9E5 value: (511 / 512) · 2¹⁶.
pub const RGB9E5_MAX: f32 = 65408.0;
/// The largest 11-bit float (R and G of B10G11R11): (1 + 63/64) · 2¹⁵.
pub const UFLOAT11_MAX: f32 = 65024.0;
/// The largest 10-bit float (B of B10G11R11): (1 + 31/32) · 2¹⁵.
pub const UFLOAT10_MAX: f32 = 64512.0;

const RGB9E5_MANTISSA_BITS: i32 = 9;
const RGB9E5_BIAS: i32 = 15;

/// Clamps one channel of an unsigned format to `[0, max]`; returns the value and whether it
/// had to change (NaN, negative or above `max`; a negative zero is just zero).
#[inline]
fn clamp_unsigned(v: f32, max: f32) -> (f32, bool) {
    if v.is_nan() || v < 0.0 {
        (0.0, true)
    } else if v > max {
        (max, true)
    } else {
        (v.max(0.0), false) // turns −0 into +0
    }
}

/// ⌊log₂ x⌋ for a finite x > 0, exactly, from the bits (a libm log2 can be off by one just
/// below a power of two). Subnormal f32 values are far below every exponent used here, so
/// they report −127.
#[inline]
fn floor_log2(x: f32) -> i32 {
    let biased = ((x.to_bits() >> 23) & 0xff) as i32;
    if biased == 0 {
        -127
    } else {
        biased - 127
    }
}

/// Encodes RGB as RGB9E5; returns the packed texel and how many of the three channels were
/// clamped to `[0, RGB9E5_MAX]` (NaN and negative values count, and become 0).
pub fn encode_rgb9e5(rgb: [f32; 3]) -> (u32, u32) {
    let mut clamped = 0;
    let c = rgb.map(|v| {
        let (v, changed) = clamp_unsigned(v, RGB9E5_MAX);
        clamped += changed as u32;
        v
    });
    let max_c = c[0].max(c[1]).max(c[2]);
    // exp_shared_p = max(−B − 1, ⌊log₂ max_c⌋) + 1 + B, as in the specification.
    let floor_log = if max_c > 0.0 {
        floor_log2(max_c)
    } else {
        i32::MIN
    };
    let mut exponent = floor_log.max(-RGB9E5_BIAS - 1) + 1 + RGB9E5_BIAS;
    // Scaling by a power of two is exact in f64, so floor(x + ½) rounds exactly.
    let quantise = |v: f32, e: i32| {
        (v as f64 * 2f64.powi(RGB9E5_BIAS + RGB9E5_MANTISSA_BITS - e) + 0.5).floor()
    };
    if quantise(max_c, exponent) == (1 << RGB9E5_MANTISSA_BITS) as f64 {
        exponent += 1;
    }
    let [r, g, b] = c.map(|v| quantise(v, exponent) as u32);
    debug_assert!(r < 512 && g < 512 && b < 512 && (0..32).contains(&exponent));
    (r | g << 9 | b << 18 | (exponent as u32) << 27, clamped)
}

/// Decodes an RGB9E5 texel.
pub fn decode_rgb9e5(texel: u32) -> [f32; 3] {
    let exponent = (texel >> 27) as i32;
    let scale = 2f64.powi(exponent - RGB9E5_BIAS - RGB9E5_MANTISSA_BITS);
    [0, 9, 18].map(|shift| (((texel >> shift) & 0x1ff) as f64 * scale) as f32)
}

/// Encodes one channel as an unsigned float with a 5-bit exponent (bias 15) and
/// `mantissa_bits` of mantissa, rounding to nearest even; `v` must already be in `[0, max]`.
fn encode_ufloat(v: f32, mantissa_bits: u32) -> u32 {
    const MIN_NORMAL: f32 = 1.0 / 16384.0; // 2⁻¹⁴
    if v < MIN_NORMAL {
        // Denormal: m · 2^(−14 − M). Rounding up to 2^M gives the smallest normal's code.
        return (v as f64 * 2f64.powi(14 + mantissa_bits as i32)).round_ties_even() as u32;
    }
    let bits = v.to_bits();
    let exponent = ((bits >> 23) & 0xff) - 127 + 15;
    // Exponent and mantissa side by side, so that a mantissa rounding up carries into the
    // exponent as it should.
    let combined = exponent << 23 | (bits & 0x7f_ffff);
    let shift = 23 - mantissa_bits;
    let half = 1u32 << (shift - 1);
    let rest = combined & ((1 << shift) - 1);
    let mut code = combined >> shift;
    if rest > half || (rest == half && code & 1 == 1) {
        code += 1;
    }
    code
}

/// Decodes an unsigned float with a 5-bit exponent (bias 15) and `mantissa_bits` of mantissa.
fn decode_ufloat(code: u32, mantissa_bits: u32) -> f32 {
    let exponent = (code >> mantissa_bits) as i32;
    let mantissa = (code & ((1 << mantissa_bits) - 1)) as f64;
    let one = (1u32 << mantissa_bits) as f64;
    let value = if exponent == 0 {
        mantissa / one * 2f64.powi(-14)
    } else if exponent == 31 {
        if mantissa == 0.0 {
            f64::INFINITY
        } else {
            f64::NAN
        }
    } else {
        (1.0 + mantissa / one) * 2f64.powi(exponent - 15)
    };
    value as f32
}

/// Encodes RGB as B10G11R11; returns the packed texel and how many channels were clamped to
/// their range (`[0, 65024]` for R and G, `[0, 64512]` for B; NaN and negatives become 0).
pub fn encode_b10g11r11(rgb: [f32; 3]) -> (u32, u32) {
    let (r, cr) = clamp_unsigned(rgb[0], UFLOAT11_MAX);
    let (g, cg) = clamp_unsigned(rgb[1], UFLOAT11_MAX);
    let (b, cb) = clamp_unsigned(rgb[2], UFLOAT10_MAX);
    let texel = encode_ufloat(r, 6) | encode_ufloat(g, 6) << 11 | encode_ufloat(b, 5) << 22;
    (texel, cr as u32 + cg as u32 + cb as u32)
}

/// Decodes a B10G11R11 texel.
pub fn decode_b10g11r11(texel: u32) -> [f32; 3] {
    [
        decode_ufloat(texel & 0x7ff, 6),
        decode_ufloat((texel >> 11) & 0x7ff, 6),
        decode_ufloat(texel >> 22, 5),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rgb9e5_code_decodes_and_re_encodes_to_itself() {
        // Only codes in canonical form (the largest mantissa fills the exponent, or the
        // exponent is 0) are what the encoder produces; all of those must survive.
        for e in 0..32u32 {
            for m in [0u32, 1, 2, 255, 256, 257, 300, 510, 511] {
                let texel = m | (m / 2) << 9 | (m / 3) << 18 | e << 27;
                let canonical = m >= 256 || e == 0;
                if !canonical {
                    continue;
                }
                let (again, clamped) = encode_rgb9e5(decode_rgb9e5(texel));
                assert_eq!(clamped, 0);
                assert_eq!(again, texel, "e={e} m={m}");
            }
        }
    }

    #[test]
    fn every_ufloat_code_round_trips() {
        for bits in [6u32, 5] {
            for code in 0..(31u32 << bits) {
                let v = decode_ufloat(code, bits);
                assert_eq!(
                    encode_ufloat(v, bits),
                    code,
                    "{bits} bits, code {code}: {v}"
                );
            }
        }
    }

    #[test]
    fn ufloat_rounding_matches_f16_truncated() {
        // Where the exponent range agrees with f16's, a ufloat is an f16 with a shorter
        // mantissa: check against the half crate on values that need no double rounding.
        for code in 0..(31u32 << 6) {
            let v = decode_ufloat(code, 6);
            let h = half::f16::from_f32(v).to_bits() as u32;
            assert_eq!(h >> 4, code, "{v}");
        }
    }
}
