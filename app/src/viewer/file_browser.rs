//! The in-window file dialog: where the native dialog cannot open (rfd without an
//! xdg-desktop-portal or a toolkit returns at once, showing nothing), the viewer lists a
//! folder itself and the window draws it (`ui/windows.rs`), so that open, save and export
//! never silently do nothing. This file holds its state and the folder listing; the window
//! only draws it and sends commands.

use std::path::{Path, PathBuf};

use super::dialogs::SCENE_FILE_EXTENSIONS;

/// What a file dialog was asked for: where its answer goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogRequest {
    /// A scene to open (glTF or an image).
    Open,
    /// Filter A's image (`view` false) or the view as shown, as PNG.
    SaveImage {
        /// The view as shown rather than filter A's image.
        view: bool,
    },
    /// The heat map alone, as PNG.
    SaveHeatMap,
    /// The values, as OpenEXR.
    ExportValues,
    /// The inspector's view (PNG, and its JSON beside it).
    SaveInspection,
}

impl DialogRequest {
    /// The window's title.
    pub fn title(self) -> &'static str {
        match self {
            DialogRequest::Open => "Open a glTF file or an image",
            DialogRequest::SaveImage { view: false } => "Save filter A's image (PNG)",
            DialogRequest::SaveImage { view: true } => "Save the view as shown (PNG)",
            DialogRequest::SaveHeatMap => "Save the heat map (PNG)",
            DialogRequest::ExportValues => "Export the values (OpenEXR)",
            DialogRequest::SaveInspection => "Save the inspector's view (PNG and JSON)",
        }
    }

    /// The file name extensions it lists (and, for a save, the one it appends).
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            DialogRequest::Open => SCENE_FILE_EXTENSIONS,
            DialogRequest::ExportValues => &["exr"],
            _ => &["png"],
        }
    }

    /// Whether it picks an existing file (else it names one to write).
    pub fn is_open(self) -> bool {
        self == DialogRequest::Open
    }
}

/// One entry of the listed folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BrowserEntry {
    /// The file or folder name.
    pub name: String,
    /// Whether it is a folder.
    pub is_dir: bool,
}

/// The in-window dialog's state: the folder shown, its entries (folders first, then the
/// files with one of the request's extensions, each sorted by name) and the file name typed
/// or picked.
#[derive(Clone, Debug, PartialEq)]
pub struct FileBrowser {
    /// What it was opened for.
    pub request: DialogRequest,
    /// The folder listed (absolute where the current folder can be read).
    pub folder: PathBuf,
    /// The file name in the name field.
    pub name: String,
    /// The folder's entries.
    pub entries: Vec<BrowserEntry>,
    /// Why the folder could not be listed, if it could not.
    pub error: Option<String>,
}

impl FileBrowser {
    /// A dialog for `request` on `folder`, with `name` in the name field.
    pub fn new(request: DialogRequest, folder: &Path, name: &str) -> Self {
        let mut b = Self {
            request,
            folder: folder.to_owned(),
            name: name.to_owned(),
            entries: Vec::new(),
            error: None,
        };
        b.open_folder(folder);
        b
    }

    /// Lists `folder` (relative to the one shown); an unreadable folder keeps the listing
    /// and says why.
    pub fn open_folder(&mut self, folder: &Path) {
        let folder = self.folder.join(folder);
        let folder = std::fs::canonicalize(&folder).unwrap_or(folder);
        match list(&folder, self.request.extensions()) {
            Ok(entries) => {
                self.folder = folder;
                self.entries = entries;
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot list {}: {e}", folder.display())),
        }
    }

    /// The folder above the one shown.
    pub fn up(&mut self) {
        if let Some(parent) = self.folder.parent().map(Path::to_owned) {
            self.open_folder(&parent);
        }
    }

    /// The answer: the name field in the folder shown (a save gets the request's extension
    /// when the name has none of its own); `None` for an empty name, or for an open whose
    /// file does not exist.
    pub fn chosen(&self) -> Option<PathBuf> {
        let name = self.name.trim();
        if name.is_empty() {
            return None;
        }
        let mut path = self.folder.join(name);
        if self.request.is_open() {
            return path.is_file().then_some(path);
        }
        let extensions = self.request.extensions();
        let has = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| extensions.iter().any(|x| e.eq_ignore_ascii_case(x)));
        if !has {
            path.set_extension(extensions[0]);
        }
        Some(path)
    }
}

/// The entries of `folder`: sub-folders (not hidden ones), then the files whose extension is
/// one of `extensions`, each group sorted by name.
fn list(folder: &Path, extensions: &[&str]) -> std::io::Result<Vec<BrowserEntry>> {
    let mut dirs = Vec::new();
    let mut files = Vec::new();
    for entry in std::fs::read_dir(folder)? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        // A link to a folder is a folder (`metadata` follows links).
        let is_dir = entry.path().is_dir();
        let wanted = Path::new(&name)
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| extensions.iter().any(|x| e.eq_ignore_ascii_case(x)));
        if is_dir {
            dirs.push(name);
        } else if wanted {
            files.push(name);
        }
    }
    dirs.sort();
    files.sort();
    Ok(dirs
        .into_iter()
        .map(|name| BrowserEntry { name, is_dir: true })
        .chain(files.into_iter().map(|name| BrowserEntry {
            name,
            is_dir: false,
        }))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("footprint-browser-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::create_dir_all(dir.join(".hidden")).unwrap();
        for f in ["b.png", "a.GLB", "notes.txt", "v.exr"] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        dir
    }

    #[test]
    fn the_listing_has_folders_then_the_request_s_files() {
        let dir = scratch("list");
        let open = FileBrowser::new(DialogRequest::Open, &dir, "");
        let names: Vec<(&str, bool)> = open
            .entries
            .iter()
            .map(|e| (e.name.as_str(), e.is_dir))
            .collect();
        assert_eq!(
            names,
            [
                ("sub", true),
                ("a.GLB", false),
                ("b.png", false),
                ("v.exr", false)
            ]
        );
        let values = FileBrowser::new(DialogRequest::ExportValues, &dir, "");
        let names: Vec<&str> = values.entries.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["sub", "v.exr"]);
    }

    #[test]
    fn folders_open_and_the_answer_follows_the_request() {
        let dir = scratch("answer");
        let mut b = FileBrowser::new(DialogRequest::SaveImage { view: false }, &dir, "out");
        assert_eq!(
            b.chosen(),
            Some(std::fs::canonicalize(&dir).unwrap().join("out.png"))
        );
        b.open_folder(Path::new("sub"));
        assert!(b.folder.ends_with("sub") && b.entries.is_empty());
        b.up();
        assert_eq!(b.folder, std::fs::canonicalize(&dir).unwrap());
        b.open_folder(Path::new("missing"));
        assert!(b.error.as_deref().unwrap().contains("cannot list"));
        assert_eq!(b.folder, std::fs::canonicalize(&dir).unwrap(), "kept");
        b.name = "  ".into();
        assert_eq!(b.chosen(), None);
        let mut open = FileBrowser::new(DialogRequest::Open, &dir, "nope.png");
        assert_eq!(open.chosen(), None, "an open needs an existing file");
        open.name = "b.png".into();
        assert_eq!(open.chosen(), Some(open.folder.join("b.png")));
        let mut exr = FileBrowser::new(DialogRequest::ExportValues, &dir, "x.EXR");
        assert!(exr.chosen().unwrap().ends_with("x.EXR"));
        exr.name = "x.png".into();
        assert!(exr.chosen().unwrap().ends_with("x.exr"));
    }
}
