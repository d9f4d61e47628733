//! The `footprint` application: the egui viewer (`viewer`) and the command line (`cli`).
//!
//! The app draws and sends commands; everything it shows is computed by `footprint-core`.

pub mod cli;
pub mod viewer;
