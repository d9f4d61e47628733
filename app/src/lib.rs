//! The `footprint` application: the viewer (egui) and the command line.
