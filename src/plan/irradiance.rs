//! The irradiance cube's plan (`bake --irradiance`).

use super::{
    cone_texels, source_size, Fixup, Kernel, Plan, Schedule, Settings, Source, SourcePolicy,
};
use crate::Result;

/// Diffuse irradiance as a gather (`bake --irradiance`): a `face_size`² cube of E/π, the
/// cosine lobe over the hemisphere, normalised by its integral π, gathered from `source` of a
/// `base_size`² base. The box of a pyramid source widens this lobe (σ ≈ 0.8 rad) by under
/// 0.1 % of its variance at 32² and is left as it is.
pub fn irradiance_plan(base_size: u32, face_size: u32, source: Source) -> Result<Plan> {
    let settings = Settings {
        schedule: Schedule::CubeMapGen {
            base_angle_deg: 180.0,
            mip_angle_deg: 180.0,
            mip_scale: 1.0,
        },
        kernel: Kernel::Cosine,
        levels: Some(1),
        fixup: Fixup::NONE,
        source: Some(SourcePolicy::Exact),
        ..Settings::cubemapgen()
    };
    let mut plan = Plan::new(base_size, &settings)?;
    let lp = &mut plan.levels[0];
    let source_size = source_size(base_size, source);
    lp.face_size = face_size.max(1);
    lp.source = source;
    lp.source_size = source_size;
    lp.box_radius_texels = lp.half_angle_rad / (2.0 / source_size as f64);
    lp.expected_taps = cone_texels(lp.half_angle_rad, source_size);
    Ok(plan)
}
