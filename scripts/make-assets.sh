#!/usr/bin/env bash
# Writes everything in assets/ from the project's own code: the window icon
# (scripts/make_icon.py) and the built-in scenes as glTF 2.0 (`footprint export-scene`).
# Run after changing a built-in scene; tests/tests/assets_cli.rs checks that the files in
# assets/ still render as their built-ins.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 scripts/make_icon.py
mkdir -p assets/scenes
for name in checker sweep room grazing; do
    cargo run --release --quiet -- export-scene "builtin:$name" -o "assets/scenes/$name.gltf" --force
done
