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
pub mod tradeoff;
