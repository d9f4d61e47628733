//! Where the file dialogs come from: rfd in the window, fixed answers in tests and headless
//! runs. The logic asks through [`FileDialogs`]; it never opens a window itself.

use std::path::PathBuf;

/// The file name extensions the window opens as a scene (dropped or from the open dialog):
/// glTF, and the images that open as the texture test scene. The loader then decides by the
/// file's content (`Scene::load`), so a misnamed file still gets its own message.
pub const SCENE_FILE_EXTENSIONS: &[&str] = &[
    "gltf", "glb", "png", "jpg", "jpeg", "webp", "tga", "exr", "hdr",
];

/// Where the file dialogs come from: rfd in the app, a fixed answer in tests and headless
/// runs (rfd returns `None` at once without a desktop portal).
pub trait FileDialogs: Send {
    /// A glTF file or an image to open, or `None` when cancelled.
    fn open_gltf(&mut self) -> Option<PathBuf>;
    /// A PNG path to save to (the dialog suggests `suggested_name`), or `None`.
    fn save_png(&mut self, suggested_name: &str) -> Option<PathBuf>;
    /// An OpenEXR path to export the values to (the dialog suggests `suggested_name`), or
    /// `None`.
    fn save_exr(&mut self, suggested_name: &str) -> Option<PathBuf>;
    /// Whether the last call answered `None` without showing a dialog at all (no portal or
    /// toolkit): the viewer then shows its own in-window dialog instead
    /// ([`super::file_browser::FileBrowser`]).
    fn unavailable(&self) -> bool;
}

/// A dialog that answers "cancelled" faster than this showed nothing: no person closes a
/// shown dialog within a fifth of a second, and rfd without an xdg-desktop-portal returns at
/// once (tried under Xvfb: well under a millisecond).
const SHOWN_DIALOG_MIN: std::time::Duration = std::time::Duration::from_millis(200);

/// The native dialogs (rfd).
#[derive(Default)]
pub struct NativeDialogs {
    /// Whether the last dialog returned `None` at once.
    unavailable: bool,
}

impl NativeDialogs {
    /// Runs one rfd dialog and records whether it showed anything.
    fn ask(&mut self, dialog: impl FnOnce() -> Option<PathBuf>) -> Option<PathBuf> {
        let start = std::time::Instant::now();
        let answer = dialog();
        self.unavailable = answer.is_none() && start.elapsed() < SHOWN_DIALOG_MIN;
        answer
    }
}

impl FileDialogs for NativeDialogs {
    fn open_gltf(&mut self) -> Option<PathBuf> {
        self.ask(|| {
            rfd::FileDialog::new()
                .add_filter("glTF 2.0 or image", SCENE_FILE_EXTENSIONS)
                .add_filter("glTF 2.0", &["gltf", "glb"])
                .pick_file()
        })
    }

    fn save_png(&mut self, suggested_name: &str) -> Option<PathBuf> {
        self.ask(|| {
            rfd::FileDialog::new()
                .add_filter("PNG image", &["png"])
                .set_file_name(suggested_name)
                .save_file()
        })
    }

    fn save_exr(&mut self, suggested_name: &str) -> Option<PathBuf> {
        self.ask(|| {
            rfd::FileDialog::new()
                .add_filter("OpenEXR image", &["exr"])
                .set_file_name(suggested_name)
                .save_file()
        })
    }

    fn unavailable(&self) -> bool {
        self.unavailable
    }
}

/// Dialogs that answer with fixed paths (tests, `--screenshot` runs).
#[derive(Default)]
pub struct FixedDialogs {
    /// What "open" answers.
    pub open: Option<PathBuf>,
    /// What "save" (and "export values") answers.
    pub save: Option<PathBuf>,
    /// Answer `None` as a desktop without a portal does, so that the viewer falls back to
    /// its in-window dialog.
    pub unavailable: bool,
}

impl FileDialogs for FixedDialogs {
    fn open_gltf(&mut self) -> Option<PathBuf> {
        if self.unavailable {
            return None;
        }
        self.open.clone()
    }

    fn save_png(&mut self, _suggested_name: &str) -> Option<PathBuf> {
        if self.unavailable {
            return None;
        }
        self.save.clone()
    }

    fn save_exr(&mut self, _suggested_name: &str) -> Option<PathBuf> {
        if self.unavailable {
            return None;
        }
        self.save.clone()
    }

    fn unavailable(&self) -> bool {
        self.unavailable
    }
}
