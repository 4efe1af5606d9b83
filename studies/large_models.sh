#!/usr/bin/env bash
# Model size against build and run cost, in one run: for each MODEL:N given (`chain:N`,
# models/chain.bg with `--const n=N`; `beam:N`, models/beam.bg with `--const n_flex=N`),
# the model's equations (what `bgc simulate` decides its backend by), `bgc build` into a
# fresh crate (wall, CPU user + system of bgc and rustc, peak memory; the runtime is
# already built), then 1 s simulated with BDF by the compiled simulator and by
# `bgc simulate --interpret` (front end included). CPU is the number to compare on a
# loaded machine. SKIP_BUILD_ABOVE=N runs only the interpreter for models of more
# equations than N.
#   studies/large_models.sh chain:10 chain:100 chain:1000 beam:5 beam:20
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
timed() { /usr/bin/time -f '%e %U %S %M' -o "$work/time" "$@"; }
report() { read -r wall user sys peak_kb <"$work/time"; echo "$wall $(awk "BEGIN { print $user + $sys }") $((peak_kb / 1024))"; }
printf '%-12s %-7s %-10s %-10s | %-24s | %-20s | %s\n' model states equations source_KB \
    "build wall/cpu/MB" "compiled 1s wall/cpu/MB" "interpreted 1s wall/cpu/MB"
for spec in "$@"; do
    kind="${spec%%:*}" n="${spec#*:}"
    case "$kind" in
        chain) args=(models/chain.bg --const "n=$n") ;;
        beam) args=(models/beam.bg --const "n_flex=$n") ;;
        *) echo "unknown model $kind (chain:N or beam:N)" >&2; exit 2 ;;
    esac
    states=$("$BGC" check "${args[@]}" | sed -n 's/.* \([0-9]*\) states.*/\1/p')
    # One line per causal assignment in `bgc equations` (loops are rare in these models).
    equations=$("$BGC" equations "${args[@]}" | awk '/^equations:/ { on = 1; next } /^[a-z]+:/ { on = 0 } on' | wc -l)
    build="-" compiled="-" source_kb="-"
    if [ -z "${SKIP_BUILD_ABOVE:-}" ] || [ "$equations" -le "$SKIP_BUILD_ABOVE" ]; then
        timed "$BGC" build "${args[@]}" -o "$work/crate" >"$work/bin" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
        build=$(report)
        source_kb=$(( $(wc -c <"$work/crate/src/model.rs") / 1024 ))
        timed "$(cat "$work/bin")" simulate --t-end 1 -o "$work/out.csv" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
        compiled=$(report)
        rm -f "$(cat "$work/bin")"; rm -rf "$work/crate"
    fi
    timed "$BGC" simulate --interpret "${args[@]}" --t-end 1 -o "$work/out.csv" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
    interpreted=$(report)
    printf '%-12s %-7s %-10s %-10s | %-24s | %-20s | %s\n' "$spec" "$states" "$equations" \
        "$source_kb" "$build" "$compiled" "$interpreted"
done
