#!/usr/bin/env bash
# Thesis Table 5.3 / Fig. 5.9, combination 2 of Table 5.1: wavelength lambda = 3 m,
# payload m_L 100 .. 1500 kg (15 values) by road amplitude A 0.001, 0.005, 0.01,
# 0.02, 0.03 m: 75 points of 60 s.
#
#   studies/truck_table5_3.sh [OUT]     (default OUT: studies/results/truck_table5_3)
source "$(dirname "$0")/common.sh"
out="${1:-studies/results/truck_table5_3}"
shift || true
exec "$BGC" sweep models/truck.bg --set lambda=3 \
    --grid m_L=100:1500:15 \
    --grid A=0.001,0.005,0.01,0.02,0.03 \
    -o "$out" "$@"
