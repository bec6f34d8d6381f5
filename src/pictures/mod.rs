//! Pictures for people: the seam preview (the paper's figure), the spheres demo of per-pixel
//! selective blurring, the trade plot, and the one tone-mapping path they and `--png` share.
//! Above geometry and io; nothing below imports it.

pub mod picture;
pub mod plot;
pub mod preview;
pub mod spheres;
pub mod tone;
