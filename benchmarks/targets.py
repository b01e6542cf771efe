"""The speed issue's targets (issue 15), measured as the issue states them (not a test).

    .venv/bin/python benchmarks/targets.py [--quick] [--only CASE ...] [-o results/targets.md]

* Cascapedia in waves (``model/scenes/cascapedia.toml``, Stokes-2 H 3 m, T 8.5 s, 67.5 deg, and
  the scene's 0.21 m/s current, rigid socks, the paper's block rule), 100 s: real-time factor and
  peak anchor-tension error against a tight reference of the same model (sdirk rtol 1e-5), at
  0.1 s and 1 s communication steps, for the compiled and the numpy backend side by side;
  the same for the lift-off and the Coulomb block options (each against its own reference);
* the 20 x 20 net in waves (H 2 m, T 6 s), 30 s (``--quick``: 10 s);
* a freshly unpacked Cascapedia FMU: instantiate + initialize (static solve included), each in
  a new process (as fmpy and every Dask worker do), and the static equilibrium alone.

Times are process CPU seconds of ``Simulator.advance`` (``benchmarks/run_all.py`` ``run``), the
best of ``--repeats`` runs (default 3; the reference rows run once); the
FMU timings are wall and CPU of a fresh process. The scaling exponent, the FMU overhead and the
MoorDyn comparison have their own scripts (``scaling.py``, ``fmu_overhead.py``,
``moordyn_compare.py``); this report quotes their latest results.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402
from run_all import errors, raw_scene, run  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
REPEATS = 3     # each timed row: the best CPU of this many runs (counts and errors are deterministic)
WAVE = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}

FMU_PROBE = r"""
import sys, time, tempfile
c0, w0 = time.process_time(), time.perf_counter()
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
d = extract(sys.argv[1], tempfile.mkdtemp())
md = read_model_description(d)
c1, w1 = time.process_time(), time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="probe")
s.instantiate()
c2, w2 = time.process_time(), time.perf_counter()
s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
c3, w3 = time.process_time(), time.perf_counter()
print(c1 - c0, w1 - w0, c2 - c1, w2 - w1, c3 - c2, w3 - w2)
s.terminate(); s.freeInstance()
"""


def cascapedia(block_model: str | None) -> dict:
    d = raw_scene("casc_like")
    d["wave"] = dict(WAVE)
    if block_model:
        for g in d["block"]:
            g["model"] = block_model
    return d


def best(raw: dict, T: float, comm: float, solver: dict, budget: float) -> dict:
    """``run`` REPEATS times; the run with the least CPU (a shared machine's load only adds)."""
    return min((run(raw, T, comm, solver, budget=budget) for _ in range(REPEATS)), key=lambda r: r["cpu"])


def row(name: str, setting: str, r: dict, ref: dict | None) -> dict:
    e = errors(r, ref) if ref is not None else {"peak": 0.0, "rms": 0.0}
    c = r["counters"]
    return {"problem": name, "setting": setting, "comm": r["comm"], "cpu": r["cpu"], "rtf": r["rtf"],
            "init": r["cpu_init"], "peak": e["peak"], "rms": e["rms"], "steps": c["naccepted"],
            "rejected": c["nrejected"], "nfev": c["nfev"], "njev": c["njev"], "nlu": c["nlu"]}


def case_cascapedia(rows: list, quick: bool) -> None:
    T = 20.0 if quick else 100.0
    for model, label in ((None, "paper rule"), ("lift", "lift-off blocks"), ("coulomb", "Coulomb blocks")):
        base = cascapedia(model)
        name = f"Cascapedia in waves, {label}, {T:g} s"
        ref = run(base, T, 0.1, {"method": "sdirk", "rtol": 1e-5, "atol": 1e-7}, budget=20000)
        rows.append(row(name, "sdirk rtol 1e-5, compiled (reference)", ref, None))
        print(rows[-1], flush=True)
        # (backend, rtol, communication step [s], max_step [s]): rtol 0.1 with steps capped at
        # 0.1 s (85 per wave period) lets Newton, not the loose error estimate, set the steps
        grid = [("compiled", 1e-2, 0.1, 1.0), ("compiled", 1e-2, 1.0, 1.0), ("compiled", 1e-3, 0.1, 1.0),
                ("compiled", 1e-3, 1.0, 1.0), ("compiled", 1e-1, 0.1, 0.1), ("compiled", 1e-1, 1.0, 0.1)]
        if model is None:
            grid += [("numpy", 1e-2, 0.1, 1.0), ("numpy", 1e-2, 1.0, 1.0)]
        for backend, rtol, comm, max_step in grid:
            r = best(base, T, comm, {"method": "sdirk", "rtol": rtol, "atol": rtol * 0.1 if rtol >= 1e-2 else 1e-5,
                                     "max_step": max_step, "backend": backend}, budget=5000)
            cap = f", max_step {max_step:g}" if max_step != 1.0 else ""
            rows.append(row(name, f"sdirk rtol {rtol:g}{cap}, {backend}", r, ref))
            print(rows[-1], flush=True)


def case_net(rows: list, quick: bool) -> None:
    T = 10.0 if quick else 30.0     # 30 s: the compiled rows take ~0.1 s per 10 s, too short to time
    base = raw_scene("net_20x20")
    base["wave"] = {"theory": "airy", "height": 2.0, "period": 6.0}
    sol0 = dict(base.get("solver", {}))
    name = f"net 20x20 in waves H 2 m T 6 s + current, {T:g} s"
    ref = run(base, T, 0.1, {**sol0, "rtol": 1e-6, "atol": 1e-8, "max_step": 0.05}, budget=5000)
    rows.append(row(name, "sdirk rtol 1e-6, compiled (reference)", ref, None))
    for backend, rtol in (("compiled", 1e-2), ("compiled", 1e-1), ("numpy", 1e-2)):
        for comm in (0.1, 1.0):
            r = best(base, T, comm, {**sol0, "rtol": rtol, "atol": rtol * 1e-2, "max_step": 1.0,
                                     "backend": backend}, budget=3000)
            rows.append(row(name, f"sdirk rtol {rtol:g}, max_step 1, {backend}", r, ref))
            print(rows[-1], flush=True)


def case_fmu(rows: list, quick: bool) -> None:
    from model.equilibrium import static_equilibrium
    from model.kinds import make_system
    from model.scene import load_scene

    with tempfile.TemporaryDirectory() as tmp:
        fmu = Path(tmp) / "cascapedia.fmu"
        subprocess.run([sys.executable, "-m", "fmu_build", str(ROOT / "model" / "scenes" / "cascapedia.toml"),
                        "-o", str(fmu)], check=True, cwd=ROOT, capture_output=True)
        probes = []
        for _ in range(2 if quick else 4):
            out = subprocess.run([sys.executable, "-c", FMU_PROBE, str(fmu)], check=True, cwd=tmp,
                                 capture_output=True, text=True).stdout.split()
            probes.append([float(v) for v in out])
    best = [min(p[i] for p in probes) for i in range(6)]
    static = []
    sc = load_scene("cascapedia")
    for _ in range(3):
        s = make_system(sc)
        c0 = time.process_time()
        static_equilibrium(s, 0.0, s.initial_state())
        static.append(time.process_time() - c0)
    rows.append({"fmu": {"import_cpu": best[0], "import_wall": best[1], "instantiate_cpu": best[2],
                         "instantiate_wall": best[3], "initialize_cpu": best[4], "initialize_wall": best[5],
                         "static_cpu": min(static), "repeats": len(probes)}})
    print(rows[-1], flush=True)


CASES = {"cascapedia": case_cascapedia, "net": case_net, "fmu": case_fmu}


def write(rows: list, started: str, load0: tuple, out: Path) -> None:
    lines = ["# Issue 15 targets, measured", "",
             f"Generated by `benchmarks/targets.py` ({started}). Machine: {common.machine()}; load average "
             f"{load0[0]:.1f} / {os.getloadavg()[0]:.1f} at start / end (shared machine: times are process CPU "
             "seconds; read ratios between rows of one run).", "",
             "Peak error = relative error of the peak anchor tension (net: largest reaction) against the "
             "reference row of the same problem; RTF = simulated s / CPU s of `Simulator.advance`, "
             f"the best of {REPEATS} runs.", "",
             "| problem | setting | comm [s] | CPU [s] | RTF | peak err | RMS err | steps (rej) | f | J | LU |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "problem" in r:
            lines.append(f"| {r['problem']} | {r['setting']} | {r['comm']:g} | {r['cpu']:.2f} | {r['rtf']:.3g} | "
                         f"{r['peak']:.2e} | {r['rms']:.2e} | {r['steps']} ({r['rejected']}) | {r['nfev']} | "
                         f"{r['njev']} | {r['nlu']} |")
    for r in rows:
        if "fmu" in r:
            f = r["fmu"]
            lines += ["", "## A freshly unpacked Cascapedia FMU (new process each time, best of "
                      f"{f['repeats']})", "",
                      "| phase | CPU [s] | wall [s] |", "|---|---|---|",
                      f"| import fmpy, unpack, read modelDescription | {f['import_cpu']:.2f} | {f['import_wall']:.2f} |",
                      f"| instantiate (Python, numpy, the model, the scene) | {f['instantiate_cpu']:.2f} | {f['instantiate_wall']:.2f} |",
                      f"| initialize (static solve with block slip included) | {f['initialize_cpu']:.2f} | {f['initialize_wall']:.2f} |",
                      f"| **instantiate + initialize** | **{f['instantiate_cpu'] + f['initialize_cpu']:.2f}** | "
                      f"**{f['instantiate_wall'] + f['initialize_wall']:.2f}** |", "",
                      f"Static equilibrium alone (in process, best of 3): **{f['static_cpu']:.3f} s** CPU."]
    out.write_text("\n".join(lines) + "\n")
    (out.with_suffix(".json")).write_text(json.dumps(rows, indent=1))


def main() -> None:
    global REPEATS
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=REPEATS, help="runs per timed row (best CPU)")
    ap.add_argument("--only", nargs="*", choices=list(CASES))
    ap.add_argument("-o", "--output", default=str(OUT / "targets.md"))
    a = ap.parse_args()
    REPEATS = max(1, a.repeats)
    out = Path(a.output)
    started = time.strftime("%Y-%m-%d %H:%M") + " git " + subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    load0 = os.getloadavg()
    rows: list = []
    for name in a.only or list(CASES):
        CASES[name](rows, a.quick)
        write(rows, started, load0, out)
    print(out.read_text())


if __name__ == "__main__":
    main()
