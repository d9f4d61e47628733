//! The interactive viewer: the logic, the presenter and the window apart.
//!
//! - [`logic`]: [`Viewer`], the state and [`Viewer::apply`], the only place it changes; it
//!   knows no widget, so tests drive it directly. Its parts, each an `impl Viewer` of its own:
//!   [`scene_loading`], [`presenter`] (the thread that hands the UI its frames),
//!   [`inspection`], [`heat_map`], [`shimmer`], [`reference`] and [`saving`].
//! - [`command`]: every change the window asks of it, as a [`Command`]; [`image_view`]: the
//!   image's zoom and pan, which a command carries.
//! - [`settings`]: what persists ([`ViewerSettings`], serde); [`export`]: PNG files with
//!   text metadata; [`dialogs`]: where file names come from, and [`file_browser`] the
//!   in-window dialog where no native one opens.
//! - [`ui`]: the window (egui and eframe), which reads the state, draws it and turns input
//!   into commands.
//!
//! Everything shown is computed by `footprint-core`: the renderer (which re-filters from its
//! G-buffer when only the filter changed), the sRGB encoding, the difference view, the
//! metrics, the inspector's view.

pub mod command;
pub mod dialogs;
pub mod export;
pub mod file_browser;
pub mod heat_map;
pub mod image_view;
pub mod inspection;
pub mod logic;
pub mod presenter;
pub mod reference;
pub mod saving;
pub mod scene_loading;
pub mod settings;
pub mod shimmer;
pub mod ui;

/// The window's module under the path the viewer's users know (`viewer::app::ViewerApp`).
pub use ui::app;

pub use command::Command;
pub use dialogs::{FileDialogs, FixedDialogs, NativeDialogs};
pub use file_browser::{BrowserEntry, DialogRequest, FileBrowser};
pub use footprint_core::inspect::view::{InspectionPicture, MAX_EXPORT_PX_PER_CELL};
pub use image_view::{ImageView, MAX_ZOOM, MIN_ZOOM};
pub use logic::{HeatMap, PendingOverwrite, ReferenceMetrics, Shimmer, ViewOptions, Viewer};
pub use presenter::{DisplayFrame, Rgba8Image};
pub use scene_loading::LoadedScene;
pub use settings::{CompareMode, RenderSize, ViewerSettings};
pub use ui::run_native;
