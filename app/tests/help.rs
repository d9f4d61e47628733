//! The binary's help names every subcommand. (Having an integration test here also makes
//! `cargo test --workspace` build the `footprint` binary that the `tests/` crate runs.)

use std::process::Command;

/// Every public subcommand; each must appear in `footprint --help`.
const SUBCOMMANDS: &[&str] = &[
    "integrate",
    "render",
    "lookup",
    "inspect",
    "compare",
    "bench",
];

#[test]
fn help_lists_the_subcommands() {
    let out = Command::new(env!("CARGO_BIN_EXE_footprint"))
        .arg("--help")
        .output()
        .expect("run footprint --help");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for sub in SUBCOMMANDS {
        assert!(text.contains(sub), "--help does not mention {sub}:\n{text}");
    }
}
