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

/// The variable `.ci/run` sets so that missing sample models fail the run instead of
/// skipping the tests that need them.
pub const REQUIRE_SAMPLES_VAR: &str = "FOOTPRINT_REQUIRE_SAMPLE_MODELS";

/// The sample models folder if it exists. A clone of the repository alone has none: then the
/// calling test prints a visible "skipped" line and returns, unless
/// [`REQUIRE_SAMPLES_VAR`] is set (as CI sets it), when their absence fails the test.
pub fn sample_models(test_name: &str) -> Option<PathBuf> {
    let dir = shared_assets();
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os(REQUIRE_SAMPLES_VAR).is_some() {
        panic!(
            "{test_name}: the sample models are missing at {} and {REQUIRE_SAMPLES_VAR} is set",
            dir.display()
        );
    }
    // Written to stderr directly, not with `eprintln!`: the test harness captures the
    // macros' output of passing tests, and this line must be seen.
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr(),
        "skipped: no sample models ({test_name}: {} is absent)",
        dir.display()
    );
    None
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
