#!/usr/bin/env bash
# Model size against build and run cost, in one run. For each MODEL[:N] given
# (`chain:N`, models/chain.bg with `--const n=N`; `beam:N`, models/beam.bg with
# `--const n_flex=N`; `truck` or `truck:N`, models/truck.bg, with `--const n_flex=N`):
# - the model's states and equations (what `bgc simulate` decides its backend by);
# - `bgc build` into a fresh crate: wall, CPU (user + system of bgc and rustc), peak
#   memory (the runtime is already built);
# - 1 s simulated with BDF by the compiled simulator and by `bgc simulate --interpret`,
#   each with `--stats`: the run's own CPU time, its accepted steps, and the CPU time of
#   one right-hand side and one Jacobian (the one the solver uses) at the initial
#   state; peak memory of the process;
# - from a changed model to its first result: a parameter default of a copy of the
#   model edited (a damping coefficient, to a value not built before), then
#   `bgc simulate --t-end 1` once, as a user would run it (compiled and cached up to
#   20,000 equations, interpreted above): wall and CPU, build included.
# CPU is the number to compare on a loaded machine. SKIP_BUILD_ABOVE=N builds and runs
# no compiled simulator for models of more equations than N (the changed-model run
# then takes the interpreter only if bgc would choose it).
#   studies/large_models.sh chain:10 chain:100 chain:1000 beam:5 beam:20 truck
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
timed() { /usr/bin/time -f '%e %U %S %M' -o "$work/time" "$@"; }
report() { read -r wall user sys peak_kb <"$work/time"; echo "$wall $(awk "BEGIN { print $user + $sys }") $((peak_kb / 1024))"; }
cpu_and_peak() { read -r _ user sys peak_kb <"$work/time"; echo "$(awk "BEGIN { print $user + $sys }") $((peak_kb / 1024))"; }
# The `--stats` block in FILE as "run-CPU steps RHS-CPU Jacobian-CPU".
stats_of() {
    awk '
        function cpu_of(line,   w, i, n) { n = split(line, w, " "); for (i = 1; i < n; i++) if (w[i] == "cpu") return w[i + 1]; return "-" }
        /^  run / { run = cpu_of($0) }
        /^  accepted steps/ { steps = $3 }
        /^  per right-hand side/ { rhs = cpu_of($0) }
        /^  per Jacobian/ { jac = cpu_of($0) }
        END { gsub(",", "", rhs); gsub(",", "", jac); gsub(",", "", run); print run, steps, rhs, jac }
    ' "$1"
}
# The copy of models/ whose parameter defaults are edited (imports and tables resolve).
cp -r models "$work/models"
printf '%-11s %-6s %-9s %-6s | %-18s | %-36s | %-36s | %s\n' model states equations src_KB \
    "build wall/cpu/MB" "compiled 1s: cpu steps rhs jac MB" "interpreted 1s: cpu steps rhs jac MB" \
    "changed->result wall/cpu"
for spec in "$@"; do
    kind="${spec%%:*}" n="${spec#*:}"
    [ "$n" = "$spec" ] && n=""
    case "$kind" in
        # The parameter edited: `param NAME = MANTISSA[EXPONENT]`.
        chain) file=chain.bg const=(--const "n=$n") name=c mantissa=0.5 exponent= ;;
        beam) file=beam.bg const=(--const "n_flex=$n") name=c_L mantissa=2.3 exponent=e3 ;;
        truck) file=truck.bg const=(${n:+--const "n_flex=$n"}) name=c_L mantissa=2.3 exponent=e3 ;;
        *) echo "unknown model $kind (chain:N, beam:N, truck or truck:N)" >&2; exit 2 ;;
    esac
    args=("models/$file" "${const[@]}")
    states=$("$BGC" check "${args[@]}" | sed -n 's/.* \([0-9]*\) states.*/\1/p')
    # One line per causal assignment in `bgc equations` (loops are rare in these models).
    equations=$("$BGC" equations "${args[@]}" | awk '/^equations:/ { on = 1; next } /^[a-z]+:/ { on = 0 } on' | wc -l)
    build="-" compiled="-" source_kb="-"
    if [ -z "${SKIP_BUILD_ABOVE:-}" ] || [ "$equations" -le "$SKIP_BUILD_ABOVE" ]; then
        timed "$BGC" build "${args[@]}" -o "$work/crate" >"$work/bin" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
        build=$(report)
        source_kb=$(( $(wc -c <"$work/crate/src/model.rs") / 1024 ))
        timed "$(cat "$work/bin")" simulate --t-end 1 --stats -o "$work/out.csv" 2>"$work/stats" || { cat "$work/stats" >&2; exit 1; }
        read -r _ peak <<<"$(cpu_and_peak)"
        compiled="$(stats_of "$work/stats") $peak"
        rm -f "$(cat "$work/bin")"; rm -rf "$work/crate"
    fi
    timed "$BGC" simulate --interpret "${args[@]}" --t-end 1 --stats -o "$work/out.csv" 2>"$work/stats" || { cat "$work/stats" >&2; exit 1; }
    read -r _ peak <<<"$(cpu_and_peak)"
    interpreted="$(stats_of "$work/stats") $peak"
    # A value of the parameter no earlier run has built (digits appended to its
    # mantissa): the simulator is compiled anew.
    old="param $name = $mantissa$exponent " new="param $name = $mantissa$(printf '%05d' $((RANDOM % 100000)))$exponent "
    grep -q "$old" "$work/models/$file" || { echo "no \`$old\` in models/$file" >&2; exit 1; }
    sed -i "s/$old/$new/" "$work/models/$file"
    timed "$BGC" simulate "$work/models/$file" "${const[@]}" --t-end 1 -o "$work/out.csv" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
    read -r wall cpu _ <<<"$(report)"
    # What bgc said on stderr: the interpreter's note, or the compilation.
    if grep -q "running it with the interpreter" "$work/log"; then backend=interpreted
    elif grep -q "compiling the simulator" "$work/log"; then backend=compiled
    else backend="cached: not a first result"; fi
    sed -i "s/$new/$old/" "$work/models/$file"
    printf '%-11s %-6s %-9s %-6s | %-18s | %-36s | %-36s | %s\n' "$spec" "$states" "$equations" \
        "$source_kb" "$build" "$compiled" "$interpreted" "$wall $cpu ($backend)"
done
