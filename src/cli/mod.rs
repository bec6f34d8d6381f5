//! The command line: flags (`args`) and their value types (`values`), binary only.

pub mod args;
pub mod values;
