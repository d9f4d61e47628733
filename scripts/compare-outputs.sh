#!/usr/bin/env bash
# Runs every CLI output of `footprint` on the built-in scenes with every filter, once with
# OLD_BIN and once with NEW_BIN, and compares the outputs byte for byte: the check that a
# change which promises to change no behaviour (a restructure, a speed-up) changed none.
#
#   scripts/compare-outputs.sh OLD_BIN NEW_BIN [WORK_DIR]
#
# Compared: `render` PNGs and `--stats` JSON (every scene × filter, the pixel kernels, the
# fragment covers, the reconstructions, k, passes, Lambert, heat maps, --compare-to), `inspect`
# JSON (several pixels per scene × filter × kernel), `lookup` CSV (every filter and wrap on
# a texture of each scene, with gauss-free options and the covers), `integrate` JSON (with and
# without --trace, every wrap), `export-scene` files and `compare` JSON. Wall-clock figures are
# not behaviour: the `*_secs` and `rays_per_sec` keys of the stats JSON and the timings in the
# one-line summaries, and `render`'s progress lines, are masked before comparing; everything
# else must be equal.
#
# Prints one line per difference and a summary; exits 0 when all outputs are identical, 1
# when any differs, 2 on a usage error. `bench` is not run (its outputs are timings and
# plots; docs/benchmarks.md says how to compare it side by side).
set -uo pipefail

if [[ $# -lt 2 || $# -gt 3 ]]; then
    echo "usage: $0 OLD_BIN NEW_BIN [WORK_DIR]" >&2
    exit 2
fi
old_bin=$(realpath "$1")
new_bin=$(realpath "$2")
work=${3:-$(mktemp -d /tmp/compare-outputs.XXXXXX)}
repo=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$work/old" "$work/new"
size=${COMPARE_SIZE:-320x180}

scenes=(builtin:checker builtin:sweep builtin:room builtin:grazing)
filters=(bilinear nearest quadtree trilinear ewa sat closed-form reference)
cases=0
differences=0

# Masks what is wall-clock time in a command's stdout and stderr: durations, rates, and the
# progress lines `render` prints while it waits (which passes and percentages a poll sees
# depends on the machine's speed).
mask_times() {
    sed -E -e '/^render: pass [0-9]+\/[0-9]+ .*%$/d' \
        -e 's/[0-9]+(\.[0-9]+)? (s|ms|ns per lookup|M rays\/s)\b/<time> \2/g'
}

# Drops the wall-clock keys of a render stats file, keeping the rest in its order.
mask_stats() {
    jq -S 'walk(if type == "object" then with_entries(select((.key | test("_secs$|rays_per_sec")) | not)) else . end)' "$1"
}

# run NAME ARGS...: runs `BIN ARGS...` for both binaries in their own output folder (the
# arguments may name output files relative to it), keeping stdout, stderr and exit code.
run() {
    local name=$1
    shift
    local side
    for side in old new; do
        local bin=$old_bin
        [[ $side == new ]] && bin=$new_bin
        mkdir -p "$work/$side/$name"
        (
            cd "$work/$side/$name" || exit 1
            "$bin" "$@" >stdout.raw 2>stderr.raw
            echo $? >exit_code
            mask_times <stdout.raw >stdout
            mask_times <stderr.raw >stderr
            rm -f stdout.raw stderr.raw
            for s in *.stats.json; do
                [[ -e $s ]] || continue
                mask_stats "$s" >"$s.masked" && rm "$s"
            done
        )
    done
    cases=$((cases + 1))
    if ! diff -r -q "$work/old/$name" "$work/new/$name" >"$work/diff.tmp" 2>&1; then
        differences=$((differences + 1))
        echo "DIFFERS: $name ($*)"
        sed 's/^/    /' "$work/diff.tmp"
    fi
}

# Textures for `lookup` and `integrate`: the exported built-in scenes' own PNGs.
for scene in "${scenes[@]}"; do
    short=${scene#builtin:}
    run "export-$short" export-scene "$scene" -o "$short.gltf"
done
tex_dir="$work/old/export-checker"
textures=("$work/old/export-checker/checker_texture0.png" "$work/old/export-room/room_texture0.png"
    "$work/old/export-sweep/sweep_texture1.png" "$work/old/export-grazing/grazing_texture0.png")
for t in "${textures[@]}"; do
    [[ -e $t ]] || { echo "missing texture $t (export-scene failed?)" >&2; exit 2; }
done
: "$tex_dir"

# render: every scene × filter with the defaults, then the option variants.
for scene in "${scenes[@]}"; do
    short=${scene#builtin:}
    for f in "${filters[@]}"; do
        run "render-$short-$f" render "$scene" --filter "$f" --size "$size" -o out.png --stats out.stats.json
    done
    for f in quadtree sat closed-form reference; do
        run "render-$short-$f-gauss" render "$scene" --filter "$f" --pixel-filter gauss --size "$size" -o out.png --stats out.stats.json
    done
    for f in quadtree sat; do
        for frag in bbox slabs:8 cells; do
            run "render-$short-$f-$frag" render "$scene" --filter "$f" --fragments "$frag" --size "$size" -o out.png --stats out.stats.json
        done
        run "render-$short-$f-k3" render "$scene" --filter "$f" --k 3 --size "$size" -o out.png --stats out.stats.json
        run "render-$short-$f-bias" render "$scene" --filter "$f" --k bias:1 --size "$size" -o out.png --stats out.stats.json
    done
    for f in quadtree sat closed-form; do
        run "render-$short-$f-nearest-rec" render "$scene" --filter "$f" --reconstruction nearest --size "$size" -o out.png --stats out.stats.json
    done
    run "render-$short-passes" render "$scene" --filter quadtree --passes 3 --seed 7 --size "$size" -o out.png --stats out.stats.json
    run "render-$short-lambert" render "$scene" --filter ewa --lambert --size "$size" -o out.png --stats out.stats.json
    run "render-$short-refsamples" render "$scene" --filter reference --reference-samples 3 --size "$size" -o out.png --stats out.stats.json
    for aov in k fragments cells cells:5; do
        run "render-$short-aov-${aov/:/_}" render "$scene" --filter quadtree --aov "$aov" --size "$size" -o out.png --stats out.stats.json
    done
    run "render-$short-compare-to" render "$scene" --filter trilinear --compare-to bilinear --size "$size" -o out.png --stats out.stats.json
done

# inspect: a few pixels per scene (centre, near the horizon, a corner) with every filter.
w=${size%x*}
h=${size#*x}
pixels=("$((w / 2)),$((h / 2))" "$((w / 3)),$((h * 2 / 5))" "$((w - 1)),$((h - 1))" "3,$((h * 3 / 4))")
for scene in "${scenes[@]}"; do
    short=${scene#builtin:}
    for f in "${filters[@]}"; do
        for p in "${pixels[@]}"; do
            run "inspect-$short-$f-${p/,/_}" inspect "$scene" --filter "$f" --size "$size" --pixel "$p" --reference-samples 4
        done
    done
    for f in quadtree sat closed-form; do
        run "inspect-$short-$f-gauss" inspect "$scene" --filter "$f" --pixel-filter gauss --size "$size" --pixel "${pixels[0]}" --reference-samples 4
        run "inspect-$short-$f-slabs" inspect "$scene" --filter "$f" --fragments slabs:4 --size "$size" --pixel "${pixels[1]}" --reference-samples 4
    done
done

# lookup: every filter and wrap on each texture, with footprints from magnified to minified,
# anisotropic, rotated, reaching outside [0,1), and degenerate.
queries="$work/queries.csv"
{
    echo "s,t,dsdx,dtdx,dsdy,dtdy"
    echo "0.5,0.5,0.001,0,0,0.001"
    echo "0.25,0.75,0.02,0.003,-0.004,0.03"
    echo "0.1,0.9,0.2,0.05,0.01,0.002"
    echo "-0.3,1.7,0.05,0.05,-0.05,0.05"
    echo "0.999,0.001,0.3,0,0,0.3"
    echo "0.5,0.5,0,0,0,0"
    echo "0.123,0.456,0.0005,0.0001,0.00002,0.0004"
    echo "3.5,-2.25,0.5,0.25,0.125,0.6"
} >"$queries"
wraps=(repeat mirror clamp)
for t in "${textures[@]}"; do
    tname=$(basename "$t" .png)
    for f in "${filters[@]}"; do
        for wrap in "${wraps[@]}"; do
            run "lookup-$tname-$f-$wrap" lookup --texture "$t" --queries "$queries" --filter "$f" --wrap "$wrap" -o out.csv
        done
    done
    for f in quadtree sat; do
        for frag in bbox slabs:8 cells; do
            run "lookup-$tname-$f-$frag" lookup --texture "$t" --queries "$queries" --filter "$f" --fragments "$frag" -o out.csv
        done
        run "lookup-$tname-$f-nearest-rec-k2" lookup --texture "$t" --queries "$queries" --filter "$f" --reconstruction nearest --k 2 -o out.csv
    done
    run "lookup-$tname-closed-form-nearest-rec" lookup --texture "$t" --queries "$queries" --filter closed-form --reconstruction nearest -o out.csv
    run "lookup-$tname-linear" lookup --texture "$t" --queries "$queries" --filter quadtree --linear -o out.csv
done

# integrate: rectangles inside, across the edge and far outside, on every level, every wrap.
rects=("0.1,0.2,0.6,0.7" "0.3,0.3,0.3001,0.9" "-0.25,0.8,0.4,1.3" "2.1,-3.7,2.9,-3.1" "0,0,1,1" "0.5,0.5,0.5,0.5")
for t in "${textures[@]}"; do
    tname=$(basename "$t" .png)
    for r in "${rects[@]}"; do
        for k in 0 2 5 8; do
            for wrap in "${wraps[@]}"; do
                run "integrate-$tname-${r//,/_}-k$k-$wrap" integrate --texture "$t" --rect="$r" --k "$k" --wrap "$wrap"
            done
        done
        run "integrate-$tname-${r//,/_}-trace" integrate --texture "$t" --rect="$r" --k 4 --trace
    done
done

# compare: two renders of the same view.
a="$work/old/render-checker-quadtree/out.png"
b="$work/old/render-checker-bilinear/out.png"
run "compare-checker" compare "$a" "$b" --diff diff.png --flip-map flip.png
run "compare-checker-json" compare "$a" "$b"

echo "compare-outputs: $cases cases, $differences differ (outputs in $work)"
[[ $differences -eq 0 ]]
