//! # cubefilter
//!
//! Bakes HDR environment maps into prefiltered cubemaps with a full mip chain, on the GPU
//! through wgpu compute shaders, with an f64 CPU reference that executes the same plan.
//!
//! The method is Isidoro & Mitchell's angular extent filtering (SIGGRAPH 2005, the algorithm
//! inside CubeMapGen): every output texel is the solid-angle-weighted average of all source
//! texels whose centre lies inside a cone around its direction, across faces, under a
//! fall-off (disc, cone, cosine, angular Gaussian, cosine power). Per-face regions of the cone
//! (exact row spans of the cone's conic on each face) keep the walk to the texels that matter,
//! each visited once; the inside test is a squared chord length, exact at any angle.
//!
//! ```no_run
//! use cubefilter::{bake, gpu::{Gpu, GpuOptions}, io::SanitizeOptions, plan::{Plan, Settings}};
//!
//! # fn main() -> cubefilter::Result<()> {
//! let (cube, _input) = bake::load_input("sky.exr".as_ref(), Some(256), &SanitizeOptions::default())?;
//! let plan = Plan::new(cube.face_size, &Settings::cmft())?;
//! let gpu = Gpu::new()?; // or Gpu::from_device(device, queue, adapter_info) inside an engine
//! let (mips, report) = gpu.bake(&cube, &plan, &GpuOptions::default(), &mut |_| {})?;
//! cubefilter::io::write_ktx2("sky.ktx2".as_ref(), &mips, cubefilter::io::OutputFormat::Rgba16Float, &[])?;
//! # let _ = report; Ok(()) }
//! ```

pub mod cube;
pub mod cubemap;
pub mod error;
pub mod io;

pub use cubemap::{CubeLevel, Cubemap};
pub use error::{Error, Result};
pub mod bake;
pub mod gpu;
pub mod plan;
pub mod preview;
pub mod reference;
pub mod report;
pub mod seam;
pub mod sh;
pub mod spheres;
pub mod tradeoff;
