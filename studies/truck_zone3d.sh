#!/usr/bin/env bash
# The truck's validity zone in three parameters (issue 17): where the flexible frame's
# max RA stays below 0.05 over road amplitude A 0.001 .. 0.4 m, wavelength lambda
# 1 .. 20 m and payload m_L 10 .. 1500 kg (the union of the ranges of Table 5.1's
# three combinations), found by `bgc zone --strategy adaptive` and scored against a
# coarse full grid made with `bgc sweep` (7 x 7 x 7 = 343 points, 60 s each). The
# search's lattice (3 coarse cells per factor, one level of refinement: 6 steps) has
# the grid's values as its nodes, so the search can at most run the grid.
#
#   studies/truck_zone3d.sh [OUT]       (default OUT: studies/results/truck_zone3d)
#
# Writes OUT/grid (the sweep), OUT/zone (points.csv, boundary.csv, zone.svg of the
# search) and OUT/classified.csv (the grid's points with the zone's `inside`), and
# prints the runs of each and how many grid points the zone classifies otherwise
# than the grid's own runs.
source "$(dirname "$0")/common.sh"
out="${1:-studies/results/truck_zone3d}"
mkdir -p "$out"
ranges=(--range A=0.001:0.4 --range lambda=1:20 --range m_L=10:1500)
[ -f "$out/grid/sweep.json" ] && resume=--resume || resume=
# Exit code 1: some points failed (they are in points.csv); the study goes on.
"$BGC" sweep models/truck.bg \
    --grid A=0.001:0.4:7 --grid lambda=1:20:7 --grid m_L=10:1500:7 \
    --quiet -o "$out/grid" $resume > /dev/null || [ $? -eq 1 ]
"$BGC" zone models/truck.bg "${ranges[@]}" --group flexible --threshold 0.05 \
    --strategy adaptive --cells 3 --depth 1 -o "$out/zone"
"$BGC" zone models/truck.bg "${ranges[@]}" --group flexible --threshold 0.05 \
    --strategy adaptive --cells 3 --depth 1 \
    --reuse "$out/zone/points.csv" --classify "$out/grid/points.csv" \
    > "$out/classified.csv" 2> /dev/null
# Columns by name: the grid's verdict `flexible.valid`, the zone's `inside`.
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "flexible.valid") v = i; if ($i == "inside") z = i }; next }
         { n++; if ($v != $z) wrong++ }
         END { printf "grid: %d runs; zone: %d runs; grid points classified otherwise: %d of %d (%.2f%%)\n",
               n, runs, wrong, n, 100 * wrong / n }' \
    runs="$(($(wc -l < "$out/zone/points.csv") - 1))" "$out/classified.csv"
