#!/usr/bin/env bash
# Run time of the implicit solve against model size, dense against sparse linear
# algebra, in one run: the chain of n masses (models/chain.bg, `--const n=N`) for each N
# given (default 100 200 400 800), built once each, then 1 s simulated with BDF (and
# any other method given in METHODS, e.g. METHODS="bdf esdirk") under
# BGC_LINEAR_ALGEBRA=dense and =sparse. Prints one line per run: n, states, method,
# linear algebra, wall and CPU seconds, peak memory. With INTERPRET=1 the runs use
# `bgc simulate --interpret` (no simulator is compiled).
#   studies/chain_solve.sh 100 400 1000
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(100 200 400 800)
read -r -a methods <<<"${METHODS:-bdf}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
printf '%-8s %-8s %-8s %-8s %-8s %-8s %s\n' n states method algebra wall_s cpu_s peak_MB
for n in "${sizes[@]}"; do
    states=$("$BGC" check models/chain.bg --const "n=$n" | sed -n 's/.* \([0-9]*\) states.*/\1/p')
    if [ -z "${INTERPRET:-}" ]; then
        "$BGC" build models/chain.bg --const "n=$n" -o "$work/chain-$n" >"$work/bin" 2>"$work/log" || {
            cat "$work/log" >&2
            exit 1
        }
        run=("$(cat "$work/bin")" simulate)
    else
        run=("$BGC" simulate --interpret models/chain.bg --const "n=$n")
    fi
    for method in "${methods[@]}"; do
        for algebra in dense sparse; do
            BGC_LINEAR_ALGEBRA=$algebra /usr/bin/time -f '%e %U %S %M' -o "$work/time" \
                "${run[@]}" --t-end 1 --method "$method" -o "$work/out.csv" 2>"$work/log" || {
                cat "$work/log" >&2
                exit 1
            }
            read -r wall user sys peak_kb <"$work/time"
            printf '%-8s %-8s %-8s %-8s %-8s %-8s %s\n' "$n" "$states" "$method" "$algebra" \
                "$wall" "$(awk "BEGIN { print $user + $sys }")" "$((peak_kb / 1024))"
        done
    done
    [ -n "${INTERPRET:-}" ] || rm -f "$(cat "$work/bin")"
done
