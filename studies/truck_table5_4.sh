#!/usr/bin/env bash
# Thesis Table 5.4 / Fig. 5.10, combination 3 of Table 5.1: payload m_L = 1000 kg,
# wavelength lambda 1 .. 20 m (20 values) by road amplitude A 0.001, 0.005, 0.01,
# 0.05, 0.1, 0.15, ..., 0.4 m (11 values): 220 points of 60 s. Slopes 2 pi A / lambda
# above about 0.3 are outside the tyre model's range (models.md); such points still
# run, or are recorded as failed with their message.
#
#   studies/truck_table5_4.sh [OUT]     (default OUT: studies/results/truck_table5_4)
source "$(dirname "$0")/common.sh"
out="${1:-studies/results/truck_table5_4}"
shift || true
exec "$BGC" sweep models/truck.bg --set m_L=1000 \
    --grid lambda=1:20:20 \
    --grid A=0.001,0.005,0.01,0.05,0.1,0.15,0.2,0.25,0.3,0.35,0.4 \
    -o "$out" "$@"
