#!/usr/bin/env bash
# The soak test (not in CI): the viewer's logic under random commands for SECONDS
# (default 600), then a check that every render job ended and memory stayed flat.
#   scripts/soak.sh [SECONDS] [SCENE_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/footprint-target}"
cargo run --release --locked -p footprint --example soak -- "${1:-600}" "${2:-../shared/assets}"
