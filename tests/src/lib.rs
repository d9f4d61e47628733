//! Shared helpers for Footprint's integration tests: finding the real `footprint` binary,
//! running it, and making scratch files.

pub mod hostile;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `footprint` binary built by this `cargo test` run (it sits beside the `deps` folder
/// that holds the test executables; the `footprint` package's own integration test makes
/// cargo build it).
pub fn footprint_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile folder");
    let bin = dir.join(format!("footprint{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: run the tests with `cargo test --workspace` so the binary is built",
        bin.display()
    );
    bin
}

/// Runs `footprint` with `args` and returns its output.
pub fn run(args: &[&str]) -> Output {
    Command::new(footprint_bin())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("run footprint")
}

/// The folder of this crate: `CARGO_MANIFEST_DIR` as cargo sets it when it runs the test,
/// else the one this crate was compiled in. Read at run time first because a build cache
/// shared between checkouts (CI's clean clone and a developer's tree) can reuse a compiled
/// test helper whose baked-in path belongs to another, since-deleted checkout
/// (`regression: shared cache baked a deleted checkout's path`).
pub fn crate_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .filter(|p| p.join("Cargo.toml").exists())
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The workspace root (the parent of this crate).
pub fn workspace_root() -> PathBuf {
    crate_dir().parent().expect("workspace root").to_owned()
}

/// The shared sample models folder (`../shared/assets` beside the repository).
pub fn shared_assets() -> PathBuf {
    workspace_root().join("../shared/assets")
}

pub use footprint_core::testing::REQUIRE_SAMPLES_VAR;

/// The sample models folder if it exists, else a visible "skipped" line, or a failure when
/// [`REQUIRE_SAMPLES_VAR`] is set (core's `testing::sample_models_at`, shared with core's
/// own tests).
pub fn sample_models(test_name: &str) -> Option<PathBuf> {
    footprint_core::testing::sample_models_at(&shared_assets(), test_name)
}

/// A fresh scratch folder for one test.
pub fn scratch_dir(test_name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "footprint-tests-{}-{test_name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Writes a `side_px × side_px` 8-bit RGBA checkerboard of black and white texels (texel
/// (0, 0) black) as `checker.png` in `dir`; 8-bit sRGB 0 and 255 are linear 0 and 1.
pub fn checker_png(dir: &Path, side_px: u32) -> PathBuf {
    let img = image::RgbaImage::from_fn(side_px, side_px, |x, y| {
        if (x + y) % 2 == 0 {
            image::Rgba([0, 0, 0, 255])
        } else {
            image::Rgba([255, 255, 255, 255])
        }
    });
    let path = dir.join("checker.png");
    img.save(&path).expect("write the checkerboard");
    path
}
