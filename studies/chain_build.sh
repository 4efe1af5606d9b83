#!/usr/bin/env bash
# Compile time of generated simulators against model size: `bgc build` of the chain of
# n masses (models/chain.bg, `--const n=N`) for each N given (default 10 100 1000),
# each into a fresh crate directory so that the model is really compiled. Prints one
# line per model: n, states, generated source bytes, wall seconds, CPU seconds (user +
# system, bgc and every process it waited for: the number to compare on a loaded
# machine) and peak memory of the whole `bgc build` (front end, generation and rustc;
# the runtime is already built).
#   studies/chain_build.sh 100 1000
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(10 100 1000)
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
printf '%-8s %-8s %-12s %-8s %-8s %s\n' n states source_bytes wall_s cpu_s peak_MB
for n in "${sizes[@]}"; do
    dir="$work/chain-$n"
    /usr/bin/time -f '%e %U %S %M' -o "$work/time" \
        "$BGC" build models/chain.bg --const "n=$n" -o "$dir" >"$work/bin" 2>"$work/log" || {
        cat "$work/log" >&2
        exit 1
    }
    read -r wall user sys peak_kb <"$work/time"
    states=$("$BGC" check models/chain.bg --const "n=$n" | sed -n 's/.* \([0-9]*\) states.*/\1/p')
    printf '%-8s %-8s %-12s %-8s %-8s %s\n' "$n" "$states" "$(wc -c <"$dir/src/model.rs")" \
        "$wall" "$(awk "BEGIN { print $user + $sys }")" "$((peak_kb / 1024))"
    rm -f "$(cat "$work/bin")"
done
