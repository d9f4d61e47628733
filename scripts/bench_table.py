#!/usr/bin/env python3
"""Turns criterion's estimates from `cargo bench -p footprint-core --bench integrate` into
the markdown table of docs/benchmarks.md: ns per fragment for the quadtree walk, brute force
and the summed-area table, their ratios (measured side by side in one run), and the cells read
printed by the benchmark (pass its stderr log as the first argument)."""
import json
import os
import re
import sys

FRAGMENTS = 32  # fragments per criterion iteration, as in core/benches/integrate.rs
target = os.environ.get("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/footprint-target"))
root = os.path.join(target, "criterion", "fragment")


def ns(method, k, cells):
    path = os.path.join(root, method, f"k{k}_cells{cells}", "new", "estimates.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"] / FRAGMENTS


reads = {}
if len(sys.argv) > 1:
    for line in open(sys.argv[1]):
        m = re.match(r"^(\d+)\t(\d+)\t(\d+)\t([\d.]+)\t(\d+)$", line.strip())
        if m:
            reads[(int(m[1]), int(m[2]))] = (float(m[3]), float(m[4]), float(m[5]))

print("| k | cells/side | quadtree ns | SAT ns | brute ns | brute / quadtree | quadtree / SAT | cells read | bound 3P+4 |")
print("|---|---|---|---|---|---|---|---|---|")
for k in [4, 6, 8, 10, 12]:
    for cells in [1, 4, 16, 64, 256, 1024]:
        q = ns("quadtree", k, cells)
        if q is None:
            continue
        s = ns("sat", k, cells)
        b = ns("brute", k, cells)
        per, rd, bound = reads.get((k, cells), (0, 0, 0))
        fmt = lambda x: "–" if x is None else f"{x:,.0f}"
        ratio_b = "–" if b is None else f"{b / q:.1f}×"
        print(f"| {k} | {cells} | {fmt(q)} | {fmt(s)} | {fmt(b)} | {ratio_b} | {q / s:.1f}× | {rd:.1f} | {bound:.0f} |")
