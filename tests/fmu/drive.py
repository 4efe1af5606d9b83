"""Drives fmpy on the FMUs `bgc fmu` writes, for tests/fmu.rs.

  drive.py validate FMU                       problems fmpy finds, one a line
  drive.py simulate FMU me|cs T DT RTOL OUT.csv [NAME=VALUE ...]
                                              fmpy's run (outputs), NAME=VALUE as start values
  drive.py jacobian FMU X0,X1,...|all [NAME=VALUE ...]
                                              JSON: fmi2GetDirectionalDerivative of every
                                              derivative by every state at state X, and
                                              central differences of fmi2GetDerivatives there
  drive.py pair FMU T DT NAME=VALUE OUT_A.csv OUT_B.csv
                                              two Co-Simulation instances of one FMU in this
                                              process, stepped in turn; B gets NAME=VALUE
                                              before initialisation, A keeps the defaults
  drive.py state FMU me|cs T1 T2 DT NAME=VALUE
                                              JSON (last line): the outputs from T1 to T2
                                              after fmi2GetFMUstate at T1 ("a"); with
                                              NAME=VALUE set after it ("changed"); after
                                              setting the state back ("restored"); after
                                              a serialize/deserialize round trip
                                              ("deserialized"); whether a corrupt and a
                                              truncated buffer were refused; after the
                                              refusals, the saved state once more ("after")
"""

import json
import sys

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu, write_csv
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu


def start_values(items):
    return {k: float(v) for k, v in (item.split("=", 1) for item in items)}


def refs(md):
    by_name = {v.name: v for v in md.modelVariables}
    states = [d.variable.derivative for d in md.derivatives]
    return by_name, [s.valueReference for s in states], [d.variable.valueReference for d in md.derivatives]


def main(argv):
    command, fmu = argv[0], argv[1]
    if command == "validate":
        for problem in validate_fmu(fmu):
            print(problem)
        return
    if command == "simulate":
        kind, t_end, dt, rtol, out = argv[2], float(argv[3]), float(argv[4]), float(argv[5]), argv[6]
        result = simulate_fmu(
            fmu,
            fmi_type={"me": "ModelExchange", "cs": "CoSimulation"}[kind],
            stop_time=t_end,
            output_interval=dt,
            relative_tolerance=rtol,
            start_values=start_values(argv[7:]),
        )
        write_csv(out, result)
        return
    md = read_model_description(fmu)
    unzipped = extract(fmu)
    by_name, state_refs, derivative_refs = refs(md)
    if command == "jacobian":
        model = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="jacobian",
        )
        model.instantiate()
        for name, value in start_values(argv[3:]).items():
            model.setReal([by_name[name].valueReference], [value])
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        n = len(state_refs)
        full = np.zeros(n)
        model.getContinuousStates(full.ctypes.data_as(np.ctypeslib.ctypes.POINTER(np.ctypeslib.ctypes.c_double)), n)
        if argv[2] == "all":
            # Every state of the model (not the activity integrals), moved off the
            # initial state so that no factor is zero by accident.
            m = sum(1 for d in md.derivatives
                    if not d.variable.derivative.name.startswith(("activity.", "work.")))
            x = full[:m] * 1.01 + 0.01
        else:
            x = np.array([float(v) for v in argv[2].split(",")])
            m = len(x)
        rows = derivative_refs[:m]
        dependencies = [sorted(state_refs.index(v.valueReference) for v in d.dependencies)
                        for d in md.derivatives[:m]]

        def derivatives(point):
            state = full.copy()
            state[:m] = point
            model.setContinuousStates(state.ctypes.data_as(np.ctypeslib.ctypes.POINTER(np.ctypeslib.ctypes.c_double)), n)
            dx = np.zeros(n)
            model.getDerivatives(dx.ctypes.data_as(np.ctypeslib.ctypes.POINTER(np.ctypeslib.ctypes.c_double)), n)
            return dx[:m]

        directional = []
        differences = []
        for j in range(m):
            h = 1e-6 * max(1.0, abs(x[j]))
            plus, minus = x.copy(), x.copy()
            plus[j] += h
            minus[j] -= h
            differences.append(list((derivatives(plus) - derivatives(minus)) / (2 * h)))
            derivatives(x)
            seed = [0.0] * m
            seed[j] = 1.0
            directional.append(list(model.getDirectionalDerivative(rows, state_refs[:m], seed)))
        model.terminate()
        model.freeInstance()
        # Columns were gathered; report row-major J[i][j] = d dx_i / d x_j.
        print(json.dumps({
            "directional": np.array(directional).T.tolist(),
            "differences": np.array(differences).T.tolist(),
            "dependencies": dependencies,
        }))
        return
    if command == "pair":
        t_end, dt = float(argv[2]), float(argv[3])
        name, value = argv[4].split("=", 1)
        outs = argv[5:7]
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        slaves = []
        for instance in ("a", "b"):
            s = FMU2Slave(
                guid=md.guid,
                unzipDirectory=unzipped,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=instance,
            )
            s.instantiate()
            s.setupExperiment(tolerance=1e-10, startTime=0.0)
            slaves.append(s)
        slaves[1].setReal([by_name[name].valueReference], [float(value)])
        rows = [[], []]
        for s, r in zip(slaves, rows):
            s.enterInitializationMode()
            s.exitInitializationMode()
            r.append([0.0] + s.getReal([v.valueReference for v in outputs]))
        steps = int(round(t_end / dt))
        for i in range(steps):
            # In turn, so that any state shared between the instances would show.
            for s, r in zip(slaves, rows):
                s.doStep(currentCommunicationPoint=i * dt, communicationStepSize=dt)
                r.append([(i + 1) * dt] + s.getReal([v.valueReference for v in outputs]))
        for s in slaves:
            s.terminate()
            s.freeInstance()
        for out, r in zip(outs, rows):
            with open(out, "w") as f:
                f.write(",".join(["time"] + [v.name for v in outputs]) + "\n")
                for row in r:
                    f.write(",".join(repr(v) for v in row) + "\n")
        return
    if command == "state":
        kind, t1, t2, dt = argv[2], float(argv[3]), float(argv[4]), float(argv[5])
        name, value = argv[6].split("=", 1)
        print(json.dumps(state_round_trips(md, unzipped, by_name, kind, t1, t2, dt, name, float(value))))
        return
    raise SystemExit(f"unknown command {command}")


def state_round_trips(md, unzipped, by_name, kind, t1, t2, dt, name, value):
    from fmpy.fmi1 import FMICallException

    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    n = len(md.derivatives)
    if kind == "cs":
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="state")
    else:
        fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.modelExchange.modelIdentifier, instanceName="state")
    fmu.instantiate()
    fmu.setupExperiment(tolerance=1e-10, startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    if kind == "me":
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
    pointer = np.ctypeslib.ctypes.POINTER(np.ctypeslib.ctypes.c_double)

    def me_step(t, h):
        # Classical Runge-Kutta on fmi2GetDerivatives: deterministic, so a run from a
        # restored state repeats bit for bit.
        x = np.zeros(n)
        fmu.getContinuousStates(x.ctypes.data_as(pointer), n)

        def f(tt, xx):
            fmu.setTime(tt)
            xx = np.ascontiguousarray(xx)
            fmu.setContinuousStates(xx.ctypes.data_as(pointer), n)
            dx = np.zeros(n)
            fmu.getDerivatives(dx.ctypes.data_as(pointer), n)
            return dx
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        fmu.setTime(t + h)
        fmu.setContinuousStates(x.ctypes.data_as(pointer), n)

    def run(t_from, t_to):
        rows = []
        for i in range(int(round((t_to - t_from) / dt))):
            t = t_from + i * dt
            if kind == "cs":
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            else:
                me_step(t, dt)
            rows.append([t + dt] + fmu.getReal(outputs))
        return rows

    run(0.0, t1)
    saved = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(saved)
    result = {"size": len(serialized), "a": run(t1, t2)}
    fmu.setFMUstate(saved)
    fmu.setReal([by_name[name].valueReference], [value])
    result["changed"] = run(t1, t2)
    fmu.setFMUstate(saved)
    result["restored"] = run(t1, t2)
    loaded = fmu.deSerializeFMUstate(serialized)
    fmu.setFMUstate(loaded)
    result["deserialized"] = run(t1, t2)
    corrupt = bytearray(serialized)
    corrupt[len(corrupt) // 2] ^= 0x10
    for key, bad in (("corrupt_refused", bytes(corrupt)), ("truncated_refused", serialized[:-1])):
        try:
            fmu.deSerializeFMUstate(bad)
            result[key] = False
        except FMICallException:
            result[key] = True
    fmu.setFMUstate(saved)
    result["after"] = run(t1, t2)
    fmu.freeFMUstate(saved)
    fmu.freeFMUstate(loaded)
    fmu.terminate()
    fmu.freeInstance()
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
