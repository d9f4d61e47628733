#!/usr/bin/env bash
# Counts the instructions of one `footprint render` per scene and filter under callgrind:
# a cost figure that does not depend on the machine's load (this machine is shared, and its
# timings move by up to 1.7x within an hour). Prints a markdown table in millions of
# instructions, the whole process (scene, BVH, one full-resolution pass, PNG), with the
# filter's share above bilinear's frame when bilinear is among the filters.
#
#   scripts/instructions.sh [BINARY] [SIZE] [SCENES] [FILTERS] [-- extra render arguments]
#
# Defaults: the release build in the cache, 1280x720, builtin:sweep,builtin:checker,
# builtin:room, bilinear,ewa,quadtree. Each run takes ~10-60 s under valgrind.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/footprint-target}"
bin=${1:-}
if [ -z "$bin" ]; then
    cargo build --release --locked --bin footprint >&2
    bin="$CARGO_TARGET_DIR/release/footprint"
fi
size=${2:-1280x720}
scenes=${3:-builtin:sweep,builtin:checker,builtin:room}
filters=${4:-bilinear,ewa,quadtree}
shift $(( $# >= 4 ? 4 : $# ))
[ "${1:-}" = "--" ] && shift
extra=("$@")
command -v valgrind >/dev/null || { echo "instructions.sh: valgrind is not installed" >&2; exit 2; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
IFS=, read -r -a scene_list <<< "$scenes"
IFS=, read -r -a filter_list <<< "$filters"
for scene in "${scene_list[@]}"; do
    for filter in "${filter_list[@]}"; do
        log="$dir/log"
        valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" render "$scene" \
            --size "$size" --passes 1 --filter "$filter" "${extra[@]}" \
            -o "$dir/out.png" --force >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
        count=$(grep -o 'Collected : [0-9]*' "$log" | grep -o '[0-9]*$')
        echo "$scene,$filter,$count" >> "$dir/counts.csv"
    done
done
python3 - "$dir/counts.csv" "$size" <<'PY'
import collections, sys
counts = collections.OrderedDict()
for line in open(sys.argv[1]):
    scene, filt, n = line.strip().split(",")
    counts.setdefault(scene, collections.OrderedDict())[filt] = int(n)
filters = list(next(iter(counts.values())).keys())
print(f"Instructions (M) of `footprint render SCENE --size {sys.argv[2]} --passes 1 --filter F`:")
print()
print("| scene | " + " | ".join(filters) + " |")
print("|---|" + "---|" * len(filters))
for scene, row in counts.items():
    cells = []
    for f in filters:
        cell = f"{row[f] / 1e6:,.0f}"
        if "bilinear" in row and f != "bilinear":
            cell += f" ({(row[f] - row['bilinear']) / 1e6:,.0f} above bilinear)"
        cells.append(cell)
    print(f"| {scene} | " + " | ".join(cells) + " |")
PY
