"""FMU overhead: the FMU driven through fmpy against the bare ``Simulator.advance`` loop, in
this process. Writes benchmarks/results/fmu_overhead.md.

    python benchmarks/fmu_overhead.py [--dt 0.1] [--repeats 5]

Per communication step (the issue's target): one bare ``Simulator`` and one instance of the FMU
(fmpy's ``FMU2Slave``, the same scene and parameters) advance side by side, step by step, each
step timed in process CPU (fmpy loads the FMU's binary into this process, so its Python runs
here): ``advance`` for the bare model (it computes every output), ``fmi2DoStep`` plus
``fmi2GetReal`` / ``fmi2GetBoolean`` of the recorded outputs for the FMU, through fmpy's
methods and, for a second instance, through the C functions with the arrays built once (as a
C master calls them), the three taking turns going first. Interleaving step by
step keeps the machine's drifting speed (shared, 2 cores) out of the ratio; the ratio is the
median of ``--repeats`` runs. Then the whole of ``fmpy.simulate_fmu`` (unpacking, loading,
initialization and fmpy's own recorder included) against the whole bare run, best of
``--repeats``, as the figure a one-off ``fmpy simulate`` sees.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

STOKES = {"wave.theory": "stokes2", "wave.height": 3.0, "wave.period": 8.5, "wave.direction": 67.5,
          "solver.rtol": 1e-2, "solver.atol": 1e-3}
LINE = {"wave.theory": "stokes2", "wave.height": 3.0, "wave.period": 8.0, "solver.method": "rk45",
        "solver.rtol": 1e-3, "solver.atol": 1e-5}
# (label, scene, parameters, simulated [s], recorded outputs: None = all of them, fmpy's default)
CASES = [
    ("test problem, all outputs", "test_problem", {"wave.theory": "airy", "wave.height": 1.0, "wave.period": 5.0,
                                                   "current.speed": 0.2, "solver.rtol": 1e-4}, 30.0, None),
    # issue 15's case: Stokes-2 H 3 m, T 8.5 s, 67.5 deg plus the scene's current, rtol 1e-2
    ("Cascapedia, all outputs", "cascapedia", STOKES, 20.0, None),
    ("Cascapedia, anchor and line tensions", "cascapedia", STOKES, 20.0,
     ["anchor[1].tension", "anchor[2].tension", "mainline.tension_max"]),
    # a node-only line: rk45's whole step in C, so the FMU's fixed cost per step shows most
    ("single line in Stokes-2, rk45, all outputs", "single_line", LINE, 30.0, None),
    ("single line in Stokes-2, rk45, anchor tensions", "single_line", LINE, 30.0,
     ["anchor[1].tension", "anchor[2].tension"]),
]


def bare_simulator(scene: str, params: dict):
    from model.scene import load_scene
    from model.simulator import Simulator
    sim = Simulator(load_scene(scene))
    for k, v in params.items():
        sim.set(k, v)
    sim.initialize()
    return sim


def fmu_instance(unzipped: str, params: dict):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.simulation import apply_start_values
    md = read_model_description(unzipped)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="overhead")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    apply_start_values(fmu, md, dict(params))
    fmu.exitInitializationMode()
    return fmu, md


def per_step(scene: str, params: dict, unzipped: str, stop: float, dt: float, outputs: list | None):
    """(CPU of the bare steps, of the FMU's steps and reads through fmpy's methods, of a second
    instance's through the FMI C functions alone [s], steps)."""
    from fmpy.fmi2 import fmi2Boolean, fmi2Real, fmi2True, fmi2ValueReference
    sim = bare_simulator(scene, params)
    fmu, md = fmu_instance(unzipped, params)
    host, _ = fmu_instance(unzipped, params)    # driven as a C master drives it (below)
    rec = [v for v in md.modelVariables if v.causality == "output" and (outputs is None or v.name in outputs)]
    reals = [v.valueReference for v in rec if v.type == "Real"]
    bools = [v.valueReference for v in rec if v.type == "Boolean"]
    # a C master (libcosim, the Open Simulation Platform's master) keeps its value-reference and value
    # arrays from step to step; fmpy's getReal builds both from Python lists at every call
    nr, nb = len(reals), len(bools)
    vr_r, val_r = (fmi2ValueReference * nr)(*reals), (fmi2Real * nr)()
    vr_b, val_b = (fmi2ValueReference * nb)(*bools), (fmi2Boolean * nb)()

    def bare(t):
        sim.advance(t, dt)

    def methods(t):
        fmu.doStep(t, dt)
        fmu.getReal(reals)
        if bools:
            fmu.getBoolean(bools)

    def c_calls(t):
        host.fmi2DoStep(host.component, t, dt, fmi2True)
        host.fmi2GetReal(host.component, vr_r, nr, val_r)
        if nb:
            host.fmi2GetBoolean(host.component, vr_b, nb, val_b)

    cpu = [0.0, 0.0, 0.0]
    order = [0, 1, 2]
    n = int(round(stop / dt))
    for k in range(n):
        t = k * dt
        for i in order:         # which goes first (after the others' data) turns each step
            c0 = time.process_time()
            (bare, methods, c_calls)[i](t)
            cpu[i] += time.process_time() - c0
        order = order[1:] + order[:1]
    tb, tf, th = cpu
    # the same work: both instances and the bare model end on the same values
    bare_values = sim.outputs()
    bare_r = [bare_values[v.name] for v in rec if v.type == "Real"]
    bare_b = [bool(bare_values[v.name]) for v in rec if v.type == "Boolean"]
    if list(val_r) != fmu.getReal(reals) or bare_r != list(val_r) or \
            [bool(b) for b in val_b] != [bool(b) for b in (fmu.getBoolean(bools) if nb else [])] or \
            bare_b != [bool(b) for b in val_b]:
        raise RuntimeError("the bare model and the two FMU instances disagree")
    for f in (fmu, host):
        f.terminate()
        f.freeInstance()
    return tb, tf, th, n


def whole_runs(scene: str, params: dict, fmu: Path, stop: float, dt: float, outputs: list | None):
    from fmpy import simulate_fmu
    c0 = time.process_time()
    sim = bare_simulator(scene, params)
    for k in range(int(round(stop / dt))):
        sim.advance(k * dt, dt)
    c1 = time.process_time()
    simulate_fmu(str(fmu), stop_time=stop, step_size=dt, output_interval=dt, start_values=params, output=outputs)
    return c1 - c0, time.process_time() - c1


def main() -> None:
    from fmpy import extract
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dt", type=float, default=0.1)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows, wrows = [], []
    with tempfile.TemporaryDirectory() as tmp:
        built: dict = {}
        for label, scene, params, stop, outputs in CASES:
            if scene not in built:
                fmu = Path(tmp) / f"{scene}.fmu"
                subprocess.run([sys.executable, "-m", "fmu_build", f"model/scenes/{scene}.toml", "-o", str(fmu)],
                               cwd=REPO, check=True, capture_output=True)
                built[scene] = (fmu, extract(str(fmu), str(Path(tmp) / scene)))
            fmu, unzipped = built[scene]
            runs = [per_step(scene, params, unzipped, stop, a.dt, outputs) for _ in range(a.repeats)]
            ratios = [tf / tb for tb, tf, _, _ in runs]
            host = [th / tb for tb, _, th, _ in runs]
            tb, tf, th, n = min(runs, key=lambda r: r[0])
            rows.append(f"| {label} | {stop:g} | {1e3 * tb / n:.3f} | {1e3 * (tf - tb) / n:.3f} | "
                        f"**{statistics.median(ratios):.2f}** | {', '.join(f'{r:.2f}' for r in ratios)} | "
                        f"{1e3 * (th - tb) / n:.3f} | **{statistics.median(host):.2f}** | "
                        f"{', '.join(f'{r:.2f}' for r in host)} |")
            whole = [whole_runs(scene, params, fmu, stop, a.dt, outputs) for _ in range(a.repeats)]
            b, f = min(w[0] for w in whole), min(w[1] for w in whole)
            wrows.append(f"| {label} | {stop:g} | {b:.2f} | {f:.2f} | {f / b:.2f} |")
            print(rows[-1], wrows[-1], flush=True)
    text = f"""# FMU overhead (issue 15 target: through fmpy at a 0.1 s communication step ≤ 1.2 × the bare model)

Generated by `benchmarks/fmu_overhead.py` ({time.strftime('%Y-%m-%d %H:%M')}); machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores,
Python {platform.python_version()}; load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end
(machine shared with other developers' jobs).

The test problem in a 1 m / 5 s Airy wave and 0.2 m/s current (64 states, sdirk rtol 1e-4) and
Cascapedia in the issue's Stokes-2 sea (2647 states, rtol 1e-2), communication step {a.dt:g} s.

**Per communication step**: a bare `Simulator` and two instances of the FMU advance side by
side, step by step, each step timed in process CPU: `advance` (which computes every output)
against, for the first instance, fmpy's `FMU2Slave.doStep` + `getReal`/`getBoolean` of the
recorded outputs (the issue's "through fmpy": fmpy's Python methods, which build a ctypes array
of the value references and a list of the values at every call), and for the second the same
FMI C functions called through ctypes with those arrays built once, as a C master (libcosim,
the Open Simulation Platform's master) calls them: what the FMU itself costs a host. Both instances end
on the same values as the bare model; the three take turns going first at each step. Ratios: median of {a.repeats} runs (all listed); per-step costs from the
run with the cheapest bare steps.

| case | simulated [s] | bare step [ms] | FMI per step, fmpy's methods [ms] | FMU / bare, fmpy's methods | all runs | FMI per step, C calls [ms] | FMU / bare, C calls | all runs |
|---|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

**Whole runs** (a one-off `fmpy simulate`): `fmpy.simulate_fmu` (unpacking the FMU, loading its
binary and its Python, initialization and fmpy's own recorder included) against the bare
run from `Simulator` construction on, process CPU, best of {a.repeats}. With every output
recorded, fmpy's recorder (Python, per value) costs Cascapedia more per step than the FMU's
own calls; a run that records the tensions only does not pay it.

| case | simulated [s] | bare [s] | `simulate_fmu` [s] | ratio |
|---|---|---|---|---|
{chr(10).join(wrows)}
"""
    out = REPO / "benchmarks" / "results" / "fmu_overhead.md"
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
