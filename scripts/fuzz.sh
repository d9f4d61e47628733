#!/usr/bin/env bash
# Runs each fuzz target for a set time (libFuzzer through cargo-fuzz, no sanitizer: the
# stable toolchain has none; set SANITIZER=address with RUSTC_BOOTSTRAP=1 for ASan).
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default: 300 s, every target)
#
# Seeds: scripts/fuzz-corpus.py (run first if fuzz/corpus is missing). A crash is copied to
# tests/regression/<target>/ as crash-<hash>: rename it after the bug, fix the bug, and
# `cargo test` replays it from then on (core/tests/regression.rs). One line per run, with the
# CPU seconds and the corpus size, is appended to fuzz/runs.log for docs/robustness.md.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-300}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(gltf texture integrate filters)
export CARGO_TARGET_DIR="${FUZZ_TARGET_DIR:-$HOME/.cache/footprint-fuzz-target}"
sanitizer="${SANITIZER:-none}"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
[ -d fuzz/corpus ] || python3 scripts/fuzz-corpus.py
cd fuzz
for target in "${targets[@]}"; do
    mkdir -p "corpus/$target" "artifacts/$target"
    log="artifacts/$target/last-run.log"
    start=$(date +%s)
    status=0
    # -rss_limit_mb: a target that allocates gigabytes on a small input is a bug too.
    cargo fuzz run --sanitizer "$sanitizer" "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 -print_final_stats=1 \
        >"$log" 2>&1 || status=$?
    end=$(date +%s)
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
    corpus=$(find "corpus/$target" -type f | wc -l)
    crashes=0
    for crash in artifacts/"$target"/crash-* artifacts/"$target"/oom-* artifacts/"$target"/timeout-*; do
        [ -e "$crash" ] || continue
        crashes=$((crashes + 1))
        cp "$crash" "../tests/regression/$target/"
        echo "$target: $(basename "$crash") copied to tests/regression/$target/" >&2
    done
    line="$(date -u +%FT%TZ) target=$target sanitizer=$sanitizer secs=$((end - start)) execs=$execs corpus=$corpus crashes=$crashes exit=$status"
    echo "$line" | tee -a runs.log
done
