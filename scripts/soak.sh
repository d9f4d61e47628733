#!/usr/bin/env bash
# The soak test (not in CI): the viewer's logic under random commands for SECONDS
# (default 600), then a check that every render job ended and memory stayed flat.
#   scripts/soak.sh [SECONDS] [SCENE_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/footprint-target}"
# The test profile with the workspace's features (the build `cargo test --workspace` already
# made) keeps this from compiling the whole GUI stack a second time; `cargo run` cannot take
# --workspace, so the example is built, then run.
cargo build --profile test --locked --workspace --example soak
"$CARGO_TARGET_DIR/debug/examples/soak" "${1:-600}" "${2:-../shared/assets}"
