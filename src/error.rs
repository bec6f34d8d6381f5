//! The library's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in a bake, each with a message a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input file could not be read or decoded.
    #[error("cannot read {path}: {reason}")]
    Input {
        /// The file that was being read.
        path: PathBuf,
        /// What failed, as the decoder or the file system said it.
        reason: String,
    },

    /// The input decoded but its shape or content is not something we can bake.
    #[error("{0}")]
    InvalidInput(String),

    /// The settings contradict each other or are out of range.
    #[error("invalid settings: {0}")]
    Settings(String),

    /// The output could not be written.
    #[error("cannot write {path}: {reason}")]
    Output {
        /// The file that was being written.
        path: PathBuf,
        /// What failed, as the encoder or the file system said it.
        reason: String,
    },

    /// No GPU adapter (not even a software one such as lavapipe) was found.
    #[error("no GPU adapter found ({0}); install a Vulkan driver (e.g. mesa-vulkan-drivers for lavapipe) or use --backend cpu")]
    NoAdapter(String),

    /// The device refused, lost, or ran out of memory during the bake.
    #[error("GPU error: {0}")]
    Gpu(String),

    /// A file-system error outside reading the input or writing an output.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// The library's result, [`Error`] unless said otherwise.
pub type Result<T, E = Error> = std::result::Result<T, E>;
