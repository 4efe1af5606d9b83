#!/usr/bin/env bash
# The truck as an FMU against `bgc simulate`, in one run: exports models/truck.bg with
# `bgc fmu` (plain, and with --activity), runs it with fmpy in Model Exchange (fmpy's
# CVode) and Co-Simulation (fmi2DoStep, bgc's BDF inside), and times `bgc simulate`
# of the same model and the simulator binary `bgc build` makes, all over T_END
# seconds (default 60) at output interval DT (default 0.06) and rtol RTOL (default
# 1e-6), each REPEAT times (default 3, the median kept). Prints one line per way of
# running, with its time, its ratio to `bgc simulate`, and the largest difference of
# any output from `bgc simulate`'s relative to that output's largest magnitude.
#   BGC_FMPY_PYTHON=/path/to/venv/bin/python studies/fmu_truck.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
python="${BGC_FMPY_PYTHON:?set BGC_FMPY_PYTHON to a Python with fmpy}"
t_end="${T_END:-60}"
dt="${DT:-0.06}"
rtol="${RTOL:-1e-6}"
repeat="${REPEAT:-3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$BGC" fmu models/truck.bg -o "$work/truck.fmu" 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
"$BGC" fmu models/truck.bg --activity -o "$work/truck_activity.fmu" 2>"$work/log" || {
    cat "$work/log" >&2
    exit 1
}
"$BGC" build models/truck.bg -o "$work/truck-sim" >"$work/bin" 2>"$work/log" || {
    cat "$work/log" >&2
    exit 1
}
"$python" - "$BGC" "$(cat "$work/bin")" "$work" "$t_end" "$dt" "$rtol" "$repeat" <<'PY'
import csv, io, statistics, subprocess, sys, time
import numpy as np
from fmpy import simulate_fmu

bgc, simulator, work, t_end, dt, rtol, repeat = sys.argv[1:]
t_end, dt, rtol, repeat = float(t_end), float(dt), float(rtol), int(repeat)
flags = ["--t-end", str(t_end), "--dt", str(dt), "--rtol", str(rtol)]

def timed(run):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result

def columns(text):
    rows = list(csv.reader(io.StringIO(text)))
    return {name.split(" [")[0]: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}

def command(argv):
    return lambda: columns(subprocess.run(argv, check=True, capture_output=True, text=True).stdout)

def fmu(path, kind):
    def run():
        r = simulate_fmu(path, fmi_type=kind, stop_time=t_end, output_interval=dt,
                         relative_tolerance=rtol)
        return {name: np.asarray(r[name], dtype=float) for name in r.dtype.names}
    return run

ways = [
    ("bgc simulate", command([bgc, "simulate", "models/truck.bg", *flags])),
    ("simulator of bgc build", command([simulator, "simulate", *flags])),
    ("FMU, Model Exchange (fmpy CVode)", fmu(f"{work}/truck.fmu", "ModelExchange")),
    ("FMU, Co-Simulation (fmi2DoStep)", fmu(f"{work}/truck.fmu", "CoSimulation")),
    ("FMU --activity, Model Exchange", fmu(f"{work}/truck_activity.fmu", "ModelExchange")),
    ("FMU --activity, Co-Simulation", fmu(f"{work}/truck_activity.fmu", "CoSimulation")),
]
reference_time, reference = None, None
print(f"{'run':<36} {'median s':>9} {'/ bgc simulate':>15} {'max rel. diff':>14}")
for name, run in ways:
    seconds, result = timed(run)
    if reference is None:
        reference_time, reference = seconds, result
    diffs = []
    for column, values in result.items():
        if column == "time" or column not in reference or len(values) != len(reference[column]):
            continue
        scale = max(np.max(np.abs(reference[column])), 1e-300)
        diffs.append(np.max(np.abs(values - reference[column])) / scale)
    worst = f"{max(diffs):.1e}" if diffs else "-"
    print(f"{name:<36} {seconds:>9.3f} {seconds / reference_time:>15.2f} {worst:>14}")
PY
