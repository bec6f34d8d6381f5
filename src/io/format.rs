//! Texel formats of the written cubes, shared by the KTX2 and DDS writers, and their encoders.
//!
//! Each format has a hard ceiling (DESIGN.md §4): values beyond it are clamped before
//! encoding, never rounded to infinity, and every clamped channel value is counted.

use half::f16;
use half::slice::HalfFloatSliceExt;
use serde::Serialize;

use super::packed::{self, RGB9E5_MAX, UFLOAT10_MAX, UFLOAT11_MAX};

/// The largest finite f16; anything beyond would encode as infinity.
pub const F16_MAX: f32 = 65504.0;

/// The texel format of a written KTX2 or DDS cube.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputFormat {
    /// RGBA 32-bit float (VK_FORMAT_R32G32B32A32_SFLOAT 109, DXGI 2): exact.
    Rgba32Float,
    /// RGBA 16-bit float (VK_FORMAT_R16G16B16A16_SFLOAT 97, DXGI 10): half the size; values
    /// clamped to ±65504.
    Rgba16Float,
    /// Shared-exponent RGB (VK_FORMAT_E5B9G9R9_UFLOAT_PACK32 123, DXGI R9G9B9E5_SHAREDEXP 67):
    /// 4 bytes, no alpha, values clamped to [0, 65408].
    Rgb9e5,
    /// Packed small floats (VK_FORMAT_B10G11R11_UFLOAT_PACK32 122, DXGI R11G11B10_FLOAT 26):
    /// 4 bytes, no alpha, R and G clamped to [0, 65024], B to [0, 64512].
    B10g11r11,
}

impl OutputFormat {
    /// Every format, in the order the command line lists them.
    pub const ALL: [OutputFormat; 4] = [
        OutputFormat::Rgba16Float,
        OutputFormat::Rgba32Float,
        OutputFormat::Rgb9e5,
        OutputFormat::B10g11r11,
    ];

    /// The short name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Rgba32Float => "rgba32f",
            OutputFormat::Rgba16Float => "rgba16f",
            OutputFormat::Rgb9e5 => "rgb9e5",
            OutputFormat::B10g11r11 => "rg11b10f",
        }
    }

    /// Bytes per texel (the texel block size: all four are uncompressed).
    pub fn texel_bytes(self) -> usize {
        match self {
            OutputFormat::Rgba32Float => 16,
            OutputFormat::Rgba16Float => 8,
            OutputFormat::Rgb9e5 | OutputFormat::B10g11r11 => 4,
        }
    }

    /// The largest value each of R, G and B can hold.
    pub fn ceiling(self) -> [f32; 3] {
        match self {
            OutputFormat::Rgba32Float => [f32::MAX; 3],
            OutputFormat::Rgba16Float => [F16_MAX; 3],
            OutputFormat::Rgb9e5 => [RGB9E5_MAX; 3],
            OutputFormat::B10g11r11 => [UFLOAT11_MAX, UFLOAT11_MAX, UFLOAT10_MAX],
        }
    }

    /// Whether the format stores alpha (the packed formats do not).
    pub fn has_alpha(self) -> bool {
        matches!(self, OutputFormat::Rgba32Float | OutputFormat::Rgba16Float)
    }
}

/// What encoding changed, for the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EncodeStats {
    /// Channel values outside the format's range (past its ceiling, or negative or NaN for the
    /// unsigned packed formats) that were clamped into it.
    pub clamped: u64,
}

/// Texels from which [`encode_each`] encodes two slices side by side: two 128² faces.
const SIDE_BY_SIDE_TEXELS: usize = 1 << 15;

/// Encodes `slices` in `format` one after another ([`encode_texels`]), handing each one's bytes
/// to `write` in order, two at a time on two threads where they are large (a 512² chain is
/// 8.4 million values, 8–10 ms on one core); returns how many values were clamped.
pub(crate) fn encode_each(
    slices: &[&[[f32; 4]]],
    format: OutputFormat,
    write: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
) -> std::io::Result<u64> {
    let mut clamped = 0;
    let (mut first, mut second) = (Vec::new(), Vec::new());
    let mut k = 0;
    while k < slices.len() {
        first.clear();
        let pair = slices
            .get(k + 1)
            .filter(|next| slices[k].len() + next.len() >= SIDE_BY_SIDE_TEXELS);
        match pair {
            Some(next) => {
                second.clear();
                clamped += std::thread::scope(|s| {
                    let other = s.spawn(|| encode_texels(next, format, &mut second));
                    let here = encode_texels(slices[k], format, &mut first);
                    here + other.join().expect("encoding a face panicked")
                });
                write(&first)?;
                write(&second)?;
                k += 2;
            }
            None => {
                clamped += encode_texels(slices[k], format, &mut first);
                write(&first)?;
                k += 1;
            }
        }
    }
    Ok(clamped)
}

/// Appends `texels` in `format`, little-endian as KTX2 and DDS both require, and returns how
/// many channel values were clamped to the format's range.
pub(crate) fn encode_texels(texels: &[[f32; 4]], format: OutputFormat, out: &mut Vec<u8>) -> u64 {
    let mut clamped = 0u64;
    out.reserve(texels.len() * format.texel_bytes());
    match format {
        OutputFormat::Rgba32Float => {
            for value in texels.iter().flatten() {
                out.extend_from_slice(&value.to_le_bytes());
            }
        }
        OutputFormat::Rgba16Float => {
            // In runs through scratch, converted a slice at a time (the CPU's own conversion,
            // several values an instruction, where it has one), clamped and counted without a
            // branch: a 512² chain is 8.4 million values, which one at a time took 50 ms, and
            // with a branch per value 9–10 ms.
            const RUN: usize = 4096;
            let values = texels.as_flattened();
            let (mut wide, mut narrow) = ([0.0f32; RUN], [f16::ZERO; RUN]);
            let mut bits = [0u16; RUN];
            for run in values.chunks(RUN) {
                for (w, &value) in wide.iter_mut().zip(run) {
                    // Clamp before converting: f16 rounds anything ≥ 65520 to infinity. NaN
                    // passes through as NaN (sanitised inputs have none; hiding one would hide
                    // a bug).
                    clamped += (value.abs() > F16_MAX) as u64;
                    *w = value.clamp(-F16_MAX, F16_MAX);
                }
                let k = run.len();
                narrow[..k].convert_from_f32_slice(&wide[..k]);
                for (b, h) in bits.iter_mut().zip(&narrow[..k]) {
                    *b = h.to_bits().to_le();
                }
                out.extend_from_slice(bytemuck::cast_slice(&bits[..k]));
            }
        }
        OutputFormat::Rgb9e5 => {
            for t in texels {
                let (texel, c) = packed::encode_rgb9e5([t[0], t[1], t[2]]);
                clamped += c as u64;
                out.extend_from_slice(&texel.to_le_bytes());
            }
        }
        OutputFormat::B10g11r11 => {
            for t in texels {
                let (texel, c) = packed::encode_b10g11r11([t[0], t[1], t[2]]);
                clamped += c as u64;
                out.extend_from_slice(&texel.to_le_bytes());
            }
        }
    }
    clamped
}

/// Decodes tightly packed little-endian texels in `format`, as KTX2 and DDS store them; the
/// packed formats read alpha as 1. `bytes` must hold whole texels.
pub fn decode_texels(bytes: &[u8], format: OutputFormat) -> Vec<[f32; 4]> {
    let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    match format {
        OutputFormat::Rgba32Float => bytes
            .chunks_exact(16)
            .map(|t| std::array::from_fn(|c| f32::from_bits(word(&t[4 * c..]))))
            .collect(),
        OutputFormat::Rgba16Float => bytes
            .chunks_exact(8)
            .map(|t| std::array::from_fn(|c| f16::from_le_bytes([t[2 * c], t[2 * c + 1]]).to_f32()))
            .collect(),
        OutputFormat::Rgb9e5 => bytes
            .chunks_exact(4)
            .map(|t| {
                let [r, g, b] = packed::decode_rgb9e5(word(t));
                [r, g, b, 1.0]
            })
            .collect(),
        OutputFormat::B10g11r11 => bytes
            .chunks_exact(4)
            .map(|t| {
                let [r, g, b] = packed::decode_b10g11r11(word(t));
                [r, g, b, 1.0]
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip_per_format() {
        let texels = [[1.0, 0.5, 0.25, 1.0], [100.0, 2.0, 0.0, 1.0]];
        for format in OutputFormat::ALL {
            let mut bytes = Vec::new();
            assert_eq!(encode_texels(&texels, format, &mut bytes), 0, "{format:?}");
            assert_eq!(bytes.len(), 2 * format.texel_bytes());
            assert_eq!(decode_texels(&bytes, format), texels, "{format:?}");
        }
    }

    /// Slices encoded two at a time on two threads (large ones) or alone (small ones) come
    /// out in order, as one after another would, with the clamped values counted once.
    #[test]
    fn slices_side_by_side_encode_as_one_after_another() {
        let big = |seed: usize| -> Vec<[f32; 4]> {
            (0..SIDE_BY_SIDE_TEXELS)
                .map(|i| {
                    let v = ((i * 7919 + seed * 104_729) % 1000) as f32 * 97.5 - 100.0;
                    [v, -v, v * 3.0, 1.0]
                })
                .collect()
        };
        let (a, b, c) = (big(1), big(2), vec![[7e4, 1.0, -2.0, 0.5]; 5]);
        let slices: Vec<&[[f32; 4]]> = vec![&a, &c, &b, &a, &c];
        for format in [OutputFormat::Rgba16Float, OutputFormat::Rgba32Float] {
            let (mut one_by_one, mut clamped) = (Vec::new(), 0);
            for s in &slices {
                clamped += encode_texels(s, format, &mut one_by_one);
            }
            let mut side_by_side = Vec::new();
            let counted = encode_each(&slices, format, &mut |bytes| {
                side_by_side.extend_from_slice(bytes);
                Ok(())
            })
            .unwrap();
            assert_eq!(counted, clamped, "{format:?}");
            assert!(side_by_side == one_by_one, "{format:?}");
        }
    }

    /// Half floats written a run at a time are what converting each value alone gives, over
    /// more than one run (a last run cut short), with values clamped to ±65504 and counted,
    /// subnormals, signed zeros and NaN.
    #[test]
    fn half_floats_in_runs_are_each_value_converted_alone() {
        let mut state = 0x9E37_79B9u32;
        let specials = [
            0.0,
            -0.0,
            1e-7,
            -3e-5,
            65504.0,
            65519.0,
            65520.0,
            -1e6,
            f32::INFINITY,
            f32::NAN,
        ];
        let texels: Vec<[f32; 4]> = (0..3001)
            .map(|i| {
                std::array::from_fn(|c| {
                    state ^= state << 13;
                    state ^= state >> 17;
                    state ^= state << 5;
                    match (i * 4 + c) % 97 {
                        k if k < specials.len() => specials[k],
                        _ => f32::from_bits(0x3000_0000 + (state >> 4)) - 1e-3,
                    }
                })
            })
            .collect();
        let mut bytes = Vec::new();
        let clamped = encode_texels(&texels, OutputFormat::Rgba16Float, &mut bytes);
        let mut want = Vec::new();
        let mut want_clamped = 0;
        for &v in texels.as_flattened() {
            let c = if v.abs() > F16_MAX {
                want_clamped += 1;
                v.clamp(-F16_MAX, F16_MAX)
            } else {
                v
            };
            want.extend_from_slice(&f16::from_f32(c).to_le_bytes());
        }
        assert_eq!(clamped, want_clamped);
        assert!(clamped > 0);
        assert_eq!(bytes, want);
    }
}
