//! Pictures for people: the seam preview (the paper's figure), the spheres demo of per-pixel
//! selective blurring, the trade plot, the `--png` level previews, and the one tone-mapping
//! path and the one font they share. Above geometry, io and plan; nothing below imports it.

pub mod backend;
pub mod font;
pub mod level;
pub mod picture;
pub mod plot;
pub mod preview;
pub mod spheres;
pub mod tone;
