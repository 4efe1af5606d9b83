#!/usr/bin/env bash
# Thesis Fig. 6.6: range of validity of the rigid beam vehicle, max RA of the
# flexible modes over payload m_L 0.1 .. 300 kg (30 values) by road frequency
# omega 1 .. 12 rad/s (22 values): 660 points, 20 s each.
#
#   studies/beam_fig6_6.sh [OUT]        (default OUT: studies/results/beam_fig6_6)
#
# Writes OUT/points.csv, timing.csv, sweep.json, map_flexible.svg and prints the
# pivot table. Extra arguments after OUT go to `bgc sweep` (e.g. --jobs 1).
source "$(dirname "$0")/common.sh"
out="${1:-studies/results/beam_fig6_6}"
shift || true
exec "$BGC" sweep models/beam.bg \
    --grid m_L=0.1:300:30 --grid omega=1:12:22 \
    -o "$out" "$@"
