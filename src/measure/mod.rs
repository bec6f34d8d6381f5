//! Measuring results: seam visibility across cube edges, and error metrics against the exact
//! result. Reads cube levels only (geometry); every layer above may use it.

pub mod metrics;
pub mod scenes;
pub mod seam;
