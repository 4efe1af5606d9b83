#!/usr/bin/env bash
# Thesis Table 5.2 / Fig. 5.8, combination 1 of Table 5.1: road amplitude A = 0.05 m,
# wavelength lambda 1 .. 20 m (10 values: 1, 3.11, 5.22, ..., 20) by payload m_L
# 10, 100, 200, ..., 1500 kg (16 values): 160 points of 60 s.
#
#   studies/truck_table5_2.sh [OUT]     (default OUT: studies/results/truck_table5_2)
source "$(dirname "$0")/common.sh"
out="${1:-studies/results/truck_table5_2}"
shift || true
exec "$BGC" sweep models/truck.bg --set A=0.05 \
    --grid lambda=1:20:10 \
    --grid m_L=10,100,200,300,400,500,600,700,800,900,1000,1100,1200,1300,1400,1500 \
    -o "$out" "$@"
