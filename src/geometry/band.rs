//! The fixup band (Isidoro & Mitchell 2005 §3, CubeMapGen's `FixupCubeEdges`): how far inward an
//! edge's change is blended and with what weight. Shared by both executors; mirrored by
//! `band_weight` in shaders/fixup.wgsl.

/// Texels inward from the edge that the change is blended into: d = min(width, N/2)
/// (CubeMapGen's `fixupDist`; texels 1..d−1 change, so width 1 touches only the border).
pub fn band_texels(width_texels: u32, face_size: u32) -> u32 {
    width_texels.min(face_size / 2)
}

/// Band weight of the texel `k` texels inward (1 ≤ k < d) from the edge, for a band of `d`
/// texels: f = (d − k)/d, linear f or (`hermite`) 3f² − 2f³.
pub fn band_weight(hermite: bool, k: u32, d: u32) -> f64 {
    let f = (d - k) as f64 / d as f64;
    if hermite {
        f * f * (3.0 - 2.0 * f)
    } else {
        f
    }
}
