//! Input sanitising: the shaders may assume every value is finite and non-negative (DESIGN.md §4).
//!
//! Real HDRIs break that: DWAB ringing leaves negative radiance next to lights (down to −149
//! in studio.exr), and on a small cube one negative texel shifts every filtered level by tens
//! of percent. So right after loading, before any resampling, every colour value is made
//! finite, non-negative and at most a ceiling, and every change is counted for the report.

use serde::Serialize;

use super::Image;
use crate::{Error, Result};

/// What [`sanitize`] does with out-of-range values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SanitizeOptions {
    /// Ceiling for finite values; +Inf also becomes this. Default 1e8: far above any real
    /// radiance, far below where f32 sums over millions of taps would overflow.
    pub clamp_max: f32,
    /// Negative values are an error instead of being set to 0.
    pub strict: bool,
}

/// The largest value a bake accepts and the largest `clamp_max`: the GPU sums values times
/// solid angles times weights in f32, at most 4π times the largest value over the sphere, so
/// 1e30 keeps every sum 1e7 below f32's 3.4e38 (real radiance, a sun included, is below 1e6).
pub const MAX_VALUE: f32 = 1e30;

impl Default for SanitizeOptions {
    fn default() -> Self {
        Self {
            clamp_max: 1e8,
            strict: false,
        }
    }
}

impl SanitizeOptions {
    /// Checks the ceiling: positive and at most [`MAX_VALUE`].
    pub fn validate(&self) -> Result<()> {
        if !(self.clamp_max.is_finite() && self.clamp_max > 0.0 && self.clamp_max <= MAX_VALUE) {
            return Err(Error::Settings(format!(
                "clamp maximum {} must be positive and at most {MAX_VALUE:e} (f32 sums of larger values can overflow)",
                self.clamp_max
            )));
        }
        Ok(())
    }
}

/// What [`sanitize`] found, counted per colour value (a pixel with three negative channels
/// counts three). Each value is counted once, in the first category it matches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SanitizeStats {
    /// NaN, set to 0.
    pub nan: u64,
    /// +Inf, set to `clamp_max`.
    pub pos_inf: u64,
    /// −Inf, set to 0.
    pub neg_inf: u64,
    /// Finite negative values, set to 0.
    pub negative: u64,
    /// Finite values above `clamp_max`, set to it.
    pub clamped: u64,
    /// The most negative finite value seen (0 if none).
    pub most_negative: f32,
    /// The largest finite value seen before clamping (0 if none was finite).
    pub max_value: f32,
}

impl SanitizeStats {
    /// Whether any value was changed.
    pub fn changed_anything(&self) -> bool {
        self.nan + self.pos_inf + self.neg_inf + self.negative + self.clamped > 0
    }
}

/// Makes R, G and B finite and within [0, `clamp_max`] in place and sets alpha to 1 (the bake
/// carries no coverage; a stray alpha would only leak into the output). NaN → 0; +Inf and
/// values above `clamp_max` → `clamp_max`; −Inf and negatives → 0, or with `strict` an
/// [`Error::InvalidInput`] and the image untouched.
pub fn sanitize(image: &mut Image, opts: &SanitizeOptions) -> Result<SanitizeStats> {
    let mut sanitizer = Sanitizer::new(opts)?;
    if opts.strict {
        // A pre-pass, so that a refused image is left as it was.
        let mut check = Sanitizer::new(opts)?;
        image.pixels.iter().for_each(|p| check.count_negatives(p));
        check.finish()?;
    }
    for pixel in &mut image.pixels {
        *pixel = sanitizer.pixel(*pixel);
    }
    sanitizer.finish()
}

/// [`sanitize`] one pixel at a time, for readers that never hold the whole image: the stats
/// come out of [`Sanitizer::finish`], and so does the `strict` error (after the fact: the
/// pixels seen were already cleaned).
pub(crate) struct Sanitizer {
    opts: SanitizeOptions,
    stats: SanitizeStats,
    /// For `strict`: texels with a negative value (−Inf included), and the most negative.
    negative_texels: u64,
    most_negative: f32,
}

impl Sanitizer {
    /// A sanitizer with checked `opts`.
    pub(crate) fn new(opts: &SanitizeOptions) -> Result<Self> {
        opts.validate()?;
        Ok(Self {
            opts: *opts,
            stats: SanitizeStats {
                nan: 0,
                pos_inf: 0,
                neg_inf: 0,
                negative: 0,
                clamped: 0,
                most_negative: 0.0,
                max_value: f32::NEG_INFINITY,
            },
            negative_texels: 0,
            most_negative: 0.0,
        })
    }

    /// Counts `pixel` for the `strict` error if it has a negative value.
    #[inline]
    fn count_negatives(&mut self, pixel: &[f32; 4]) {
        // `v < 0.0` is false for NaN and true for −Inf, which is as negative as it gets.
        let mut any = false;
        for &v in pixel[..3].iter().filter(|&&v| v < 0.0) {
            any = true;
            self.most_negative = self.most_negative.min(v);
        }
        self.negative_texels += any as u64;
    }

    /// `pixel` made safe, and counted.
    #[inline]
    pub(crate) fn pixel(&mut self, mut pixel: [f32; 4]) -> [f32; 4] {
        if self.opts.strict {
            self.count_negatives(&pixel);
        }
        let opts = &self.opts;
        let stats = &mut self.stats;
        for value in &mut pixel[..3] {
            let v = *value;
            if v.is_finite() {
                stats.max_value = stats.max_value.max(v);
            }
            *value = if v.is_nan() {
                stats.nan += 1;
                0.0
            } else if v == f32::INFINITY {
                stats.pos_inf += 1;
                opts.clamp_max
            } else if v == f32::NEG_INFINITY {
                stats.neg_inf += 1;
                0.0
            } else if v < 0.0 {
                stats.negative += 1;
                stats.most_negative = stats.most_negative.min(v);
                0.0
            } else if v > opts.clamp_max {
                stats.clamped += 1;
                opts.clamp_max
            } else {
                v
            };
        }
        pixel[3] = 1.0;
        pixel
    }

    /// What was found; with `strict`, an error if any texel was negative.
    pub(crate) fn finish(mut self) -> Result<SanitizeStats> {
        if self.opts.strict && self.negative_texels > 0 {
            let texels = self.negative_texels;
            return Err(Error::InvalidInput(format!(
                "{texels} texel{} of the input {} negative (most negative value {}); \
                 drop --strict to set negative values to zero",
                if texels == 1 { "" } else { "s" },
                if texels == 1 { "is" } else { "are" },
                self.most_negative,
            )));
        }
        if self.stats.max_value == f32::NEG_INFINITY {
            self.stats.max_value = 0.0;
        }
        Ok(self.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image_of(values: &[[f32; 4]]) -> Image {
        Image {
            width: values.len() as u32,
            height: 1,
            pixels: values.to_vec(),
        }
    }

    #[test]
    fn counts_and_replaces_every_kind() {
        let nan = f32::NAN;
        let inf = f32::INFINITY;
        let mut image = image_of(&[
            [1.0, 2.0, 3.0, 0.5],
            [nan, -inf, inf, nan],
            [-0.5, -149.25, 2e8, 7.0],
            [1e8, 5e9, -1e-30, 1.0],
            [0.0, -0.0, 42.0, -1.0],
        ]);
        let stats = sanitize(&mut image, &SanitizeOptions::default()).unwrap();
        assert_eq!(
            stats,
            SanitizeStats {
                nan: 1,
                pos_inf: 1,
                neg_inf: 1,
                negative: 3,
                clamped: 2,
                most_negative: -149.25,
                max_value: 5e9,
            }
        );
        assert_eq!(
            image.pixels,
            vec![
                [1.0, 2.0, 3.0, 1.0],
                [0.0, 0.0, 1e8, 1.0],
                [0.0, 0.0, 1e8, 1.0],
                [1e8, 1e8, 0.0, 1.0],
                [0.0, 0.0, 42.0, 1.0],
            ]
        );
        assert!(image
            .pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0));
        assert!(stats.changed_anything());
        // And the stats serialise for the report.
        let json = serde_json::to_string(&stats).unwrap();
        assert!(json.contains("\"most_negative\":-149.25"), "{json}");
    }

    #[test]
    fn clean_image_is_untouched_apart_from_alpha() {
        let mut image = image_of(&[[0.0, 1.0, 65504.0, 0.0]]);
        let stats = sanitize(
            &mut image,
            &SanitizeOptions {
                clamp_max: 1e5,
                strict: true,
            },
        )
        .unwrap();
        assert!(!stats.changed_anything());
        assert_eq!(stats.max_value, 65504.0);
        assert_eq!(stats.most_negative, 0.0);
        assert_eq!(image.pixels, vec![[0.0, 1.0, 65504.0, 1.0]]);
    }

    #[test]
    fn strict_rejects_negatives_without_touching_the_image() {
        let original = image_of(&[
            [-1.0, -3.5, 1.0, 1.0],
            [1.0, 1.0, 1.0, 1.0],
            [0.0, f32::NAN, -0.25, 1.0],
        ]);
        let mut image = original.clone();
        let err = sanitize(
            &mut image,
            &SanitizeOptions {
                strict: true,
                ..Default::default()
            },
        )
        .unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::InvalidInput(_)));
        assert!(
            msg.contains("2 texels") && msg.contains("-3.5") && msg.contains("--strict"),
            "{msg}"
        );
        assert_eq!(
            format!("{:?}", image.pixels),
            format!("{:?}", original.pixels)
        );
    }

    #[test]
    fn rejects_a_nonsense_clamp() {
        let mut image = image_of(&[[1.0; 4]]);
        for clamp_max in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let err = sanitize(
                &mut image,
                &SanitizeOptions {
                    clamp_max,
                    strict: false,
                },
            )
            .unwrap_err();
            assert!(matches!(err, Error::Settings(_)), "{clamp_max}: {err:?}");
        }
    }
}
