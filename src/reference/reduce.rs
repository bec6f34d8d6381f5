//! One level of the source pyramid in f64, the CPU executor's reduce and moments passes.
//! Mirrors shaders/reduce.wgsl; the functions live on the ground floor
//! ([`geometry::pyramid`](crate::geometry::pyramid)), where the GPU executor's probes by moments
//! make their sources with them too.

pub use crate::geometry::pyramid::*;
