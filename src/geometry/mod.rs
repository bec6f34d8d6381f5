//! The ground of the house: cube conventions (DESIGN.md §3), texel directions and solid angles,
//! the `CubeLevel` / `Cubemap` data types, cone regions, cube edges and fixup bands, cube
//! sampling, the source pyramid on the host and the spherical-harmonic basis. Nothing here
//! imports anything above it.

pub mod band;
pub mod cube;
pub mod cubemap;
pub mod edges;
pub mod pyramid;
pub mod region;
pub mod sample;
pub mod sh;
pub mod upsample;

pub use upsample::upsample;
