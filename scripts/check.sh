#!/usr/bin/env bash
# What CI runs, locally: formatting, clippy with warnings as errors, core's docs without
# broken links, then every test.
# The build cache lives outside the clone so a fresh checkout (CI) reuses earlier builds;
# cargo's fingerprints still rebuild whatever changed.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/footprint-target}"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc -p footprint-core --no-deps --locked
cargo test --workspace --locked
