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
//! The house, top to bottom (an import only ever points down): [`job`] (each command as
//! library calls) · [`pictures`] · the executors [`gpu`] and [`reference`](mod@reference), siblings behind
//! [`exec::Executor`] · [`report`] · [`plan`] (policy as data) · [`measure`] · [`io`] ·
//! [`geometry`] (conventions, directions, solid angles, regions, sampling).
//!
//! ```no_run
//! use cubefilter::job::{self, Backend, LoadOptions, OutputOptions};
//! use cubefilter::plan::Settings;
//!
//! # fn main() -> cubefilter::Result<()> {
//! let executor = job::executor(Backend::Auto, Default::default(), &mut |w| eprintln!("{w}"))?;
//! let load = LoadOptions { face_size: Some(256), ..LoadOptions::default() };
//! let outcome = job::bake_file(
//!     executor.as_ref(),
//!     "sky.exr".as_ref(),
//!     "sky.ktx2".as_ref(),
//!     &load,
//!     &Settings::cmft(),
//!     &OutputOptions::default(),
//! )?;
//! println!("{} levels in {:.0} ms", outcome.report.levels.len(), outcome.report.total_milliseconds);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

pub mod error;
pub mod exec;
pub mod geometry;
pub mod gpu;
pub mod io;
pub mod job;
pub mod measure;
pub mod pictures;
pub mod plan;
pub mod reference;
pub mod report;

pub use error::{Error, Result};
pub use geometry::cubemap::{CubeLevel, Cubemap};
