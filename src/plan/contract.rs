//! What a bake promises its users: the printed plan and the roughness→level contract a shader
//! needs to pick a level (stored as the KTX2 key `cubefilter.roughness`).

use serde::Serialize;

use super::{Kernel, Plan, RoughnessMapping, Schedule, Source};

impl Plan {
    /// A human-readable table of the plan (what `--dry-run` prints).
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:>5} {:>6} {:>13} {:>11} {:>11} {:>10} {:>16} {:>9} {:>10} {:>10}",
            "level",
            "size",
            "kernel",
            "half-angle°",
            "requested°",
            "power/α²",
            "source",
            "box r(tx)",
            "taps/texel",
            "pred. err"
        );
        for l in &self.levels {
            let src = match l.source {
                Source::Base => "base".to_string(),
                Source::Level(k) => format!("L{k}"),
                Source::Pyramid(p) if l.moments => format!("P{p} {}² moments", l.source_size),
                Source::Pyramid(p) => format!("P{p} {}²", l.source_size),
            };
            let _ = writeln!(
                s,
                "{:>5} {:>6} {:>13} {:>11.4} {:>11.4} {:>10} {:>16} {:>9.2} {:>10.0} {:>10.2e}{}",
                l.level,
                l.face_size,
                l.kernel.name(),
                l.half_angle_rad.to_degrees(),
                l.requested_half_angle_rad.to_degrees(),
                // GGX: the α² gathered with (after any pyramid narrowing), which spans decades.
                if l.kernel == Kernel::Ggx {
                    format!("{:.3e}", l.cosine_power)
                } else {
                    format!("{:.3}", l.cosine_power)
                },
                src,
                l.box_radius_texels,
                l.expected_taps,
                l.predicted_error,
                if l.copy_source {
                    "  (copy of the source)".to_string()
                } else if l.average_faces {
                    "  (then mean of six)".to_string()
                } else if let Some(size) = l.upsample_from {
                    format!("  (gathered at {size}², upsampled)")
                } else if let (Some(split), Some(tail)) = (l.split, l.tail_gathered()) {
                    let halved = match split.tail_halved {
                        true => format!(", gathered at {}² and upsampled", tail.face_size),
                        false => String::new(),
                    };
                    format!(
                        "  (core to {:.1}°, tail from {}² past {:.1}°{halved})",
                        split.to_rad.to_degrees(),
                        tail.source_size,
                        split.from_rad.to_degrees(),
                    )
                } else {
                    String::new()
                }
            );
        }
        let _ = writeln!(
            s,
            "expected inside-cone taps in total: {:.3e}",
            self.expected_taps()
        );
        if let Schedule::Ggx { mapping, epsilon } = self.settings.schedule {
            let _ = writeln!(
                s,
                "roughness per level ({} mapping, cut-off {epsilon:e} of the peak):",
                mapping.name()
            );
            let _ = writeln!(s, "{:>5} {:>22} {:>22}", "level", "roughness", "alpha");
            for l in &self.levels {
                let r = l.roughness.unwrap_or(0.0);
                let _ = writeln!(s, "{:>5} {:>22} {:>22}", l.level, r, r * r);
            }
        }
        s
    }

    /// The roughness→level contract of this bake: what a material shader needs to pick a level
    /// (stored as the KTX2 key `cubefilter.roughness` and in the JSON report).
    pub fn roughness_contract(&self) -> RoughnessContract {
        let count = self.levels.len() as u32;
        let max_level = count.saturating_sub(1);
        let (preset, mapping, lighting_model, lookup) = match self.settings.schedule {
            Schedule::Ggx { mapping, .. } => (
                "ggx",
                Some(mapping),
                "ggx-n-dot-l".to_string(),
                match mapping {
                    RoughnessMapping::Linear => format!("level = roughness * {max_level}"),
                    RoughnessMapping::Filament => {
                        format!("level = roughness * (2 - roughness) * {max_level}")
                    }
                },
            ),
            Schedule::Cmft { lighting, .. } => (
                "cmft",
                None,
                lighting.name().to_string(),
                format!("level = (1 - gloss) * {max_level}"),
            ),
            Schedule::CubeMapGen { .. } => (
                "cubemapgen",
                None,
                self.settings.kernel.name().to_string(),
                "level = the level whose half_angle_deg matches the material's lobe".to_string(),
            ),
        };
        let levels = self
            .levels
            .iter()
            .map(|l| {
                let (gloss, specular_power) = match self.settings.schedule {
                    Schedule::Cmft {
                        gloss_scale,
                        gloss_bias,
                        ..
                    } => {
                        let g = if count > 1 {
                            1.0 - l.level as f64 / (count - 1) as f64
                        } else {
                            1.0
                        };
                        (Some(g), Some(2f64.powf(gloss_scale * g + gloss_bias)))
                    }
                    _ => (None, None),
                };
                ContractLevel {
                    level: l.level,
                    face_size: l.face_size,
                    roughness: l.roughness,
                    alpha: l.roughness.map(|r| r * r),
                    gloss,
                    specular_power,
                    lobe_power: (l.kernel == Kernel::CosinePower).then_some(l.cosine_power),
                    half_angle_deg: l.half_angle_rad.to_degrees(),
                }
            })
            .collect();
        RoughnessContract {
            preset,
            mapping,
            lighting_model,
            epsilon: match self.settings.schedule {
                Schedule::Ggx { epsilon, .. } | Schedule::Cmft { epsilon, .. } => Some(epsilon),
                Schedule::CubeMapGen { .. } => None,
            },
            level_count: count,
            lookup,
            levels,
        }
    }
}

/// The roughness→level contract a bake wrote for (see `Plan::roughness_contract`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RoughnessContract {
    /// "ggx", "cmft" or "cubemapgen".
    pub preset: &'static str,
    /// GGX: how roughness maps to levels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mapping: Option<RoughnessMapping>,
    /// "ggx-n-dot-l" (GGX with n = v = r, weighted by N·L), the cmft lighting model, or the
    /// CubeMapGen kernel.
    pub lighting_model: String,
    /// Cut-off of the lobe, relative to its peak.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
    /// Levels in the chain, M.
    pub level_count: u32,
    /// The shader's level for a material, in words.
    pub lookup: String,
    /// What each level holds, level 0 first.
    pub levels: Vec<ContractLevel>,
}

/// One level of the contract.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContractLevel {
    /// The mip level m.
    pub level: u32,
    /// Its face size.
    pub face_size: u32,
    /// GGX perceptual roughness r.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughness: Option<f64>,
    /// GGX α = r².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// cmft gloss 1 − m/(M−1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gloss: Option<f64>,
    /// cmft specular power 2^(scale·gloss + bias), before the lighting model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specular_power: Option<f64>,
    /// The cosine-power exponent the level was filtered with.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lobe_power: Option<f64>,
    /// The half-angle of the cone the level gathers, in degrees.
    pub half_angle_deg: f64,
}
