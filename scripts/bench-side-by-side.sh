#!/usr/bin/env bash
# Times two `footprint` binaries against each other on a shared, noisy machine: both run
# `footprint bench` at the same time, each on one thread (RAYON_NUM_THREADS=1), so whatever
# else the machine does slows both alike; the start order alternates between rounds. Prints
# NEW/OLD per scene, filter and round, and the median ratio.
#
#   scripts/bench-side-by-side.sh OLD NEW [ROUNDS] [-- extra bench arguments]
#
# Two alternated runs of the whole machine (`footprint bench` with both threads) moved by up
# to 25 % between rounds here; this moves by about ±4 %. It does not see what depends on the
# second thread (locks, the tiles' hand-out): check that with alternated full runs.
set -euo pipefail
old=$1 new=$2 rounds=${3:-3}
shift $(( $# >= 3 ? 3 : $# ))
[ "${1:-}" = "--" ] && shift
extra=("$@")
[ ${#extra[@]} -eq 0 ] && extra=(--scenes builtin:checker,builtin:room)
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
args=(bench --frames 0 --reference-samples 1 --gauss-reference-samples 1 --repeats 3 "${extra[@]}")
for r in $(seq 1 "$rounds"); do
    if (( r % 2 )); then first=("$old" old) second=("$new" new); else first=("$new" new) second=("$old" old); fi
    RAYON_NUM_THREADS=1 "${first[0]}" "${args[@]}" --csv "$dir/${first[1]}.csv" >/dev/null 2>&1 &
    RAYON_NUM_THREADS=1 "${second[0]}" "${args[@]}" --csv "$dir/${second[1]}.csv" >/dev/null 2>&1 &
    wait
    paste -d, <(cut -d, -f1-3 "$dir/old.csv") <(cut -d, -f3 "$dir/new.csv") | tail -n +2 \
        | sed "s/^/$r,/" >> "$dir/all.csv"
done
python3 - "$dir/all.csv" <<'PY'
import collections, sys
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    r, scene, flt, old, new = line.strip().split(",")
    rows[(scene, flt)].append((float(old), float(new)))
print("| scene | filter | old ns/px (min) | new ns/px (min) | new/old per round | median |")
print("|---|---|---|---|---|---|")
for (scene, flt), v in rows.items():
    ratios = sorted(n / o for o, n in v)
    per = " ".join(f"{n / o:.3f}" for o, n in v)
    print(f"| {scene} | {flt} | {min(o for o, _ in v):.1f} | {min(n for _, n in v):.1f} | {per} | {ratios[len(ratios) // 2]:.3f} |")
PY
