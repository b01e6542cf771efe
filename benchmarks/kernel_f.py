"""f as one compiled kernel (``System.compiled_rhs``, ``model.compiled.explicit``: node-only scenes and
longlines with rigid socks, point buoys and paper-rule, lift-off or Coulomb blocks, and a free surface) against f group by group (``System.kernel_f = False``: each group's compiled kernel called from
Python), everything else equal (not a test).

    .venv/bin/python benchmarks/kernel_f.py [--repeats 5] [-o results/kernel_f.md]

Cases: Cascapedia in ``targets.py``'s Stokes-2 sea, sdirk rtol 1e-2, 30 s at 0.1 s and 1 s, with
the paper's block rule, lift-off and Coulomb blocks; the 20 x 20 net in Airy waves H 2 m, T 6 s with its 2 m/s current (``targets.py``'s),
sdirk rtol 1e-2, 30 s at 0.1 s and 1 s communication steps; the single line of
``moordyn_compare.py`` (2 m / 10 s fairlead heave), sdirk rtol 1e-3 and rk45 rtol 1e-3, 20 s
at 0.05 s; the mooring line of ``vessel_line`` (its fairlead held where it is) in Stokes-2
waves with sdirk and rk45 and in a JONSWAP sea with rk45, 30 s at 0.1 s; the surface longline
(a free surface) in the design storm's JONSWAP sea and in Stokes-2 waves, its own sdirk
tolerance, 30 s. Each row: process CPU of the Simulator's ``advance`` calls (outputs included), the
two settings alternating in one process, best of ``--repeats``; the solver counters (equal in
both: the kernel gives the same f bit for bit, tests/test_compiled_explicit.py); the time per f
from a separate timing of ``System.fun`` at the final state.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "examples"))

import common  # noqa: E402
from design_storm import SEA  # noqa: E402
from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402


def net_scene(rtol: float, comm: float):
    raw = tomllib.loads(load_scene("net_20x20").source)
    raw["wave"] = {"theory": "airy", "height": 2.0, "period": 6.0}
    raw["solver"] = {**raw.get("solver", {}), "rtol": rtol, "atol": rtol * 1e-2, "max_step": 1.0}
    raw["experiment"] = {"start": 0.0, "stop": 30.0, "step": comm}
    return scene_from_dict(raw)


def line_scene(method: str, rtol: float):
    raw = tomllib.loads(load_scene("single_line").source)
    raw["anchor"][1]["motion"] = {"amplitude": [0.0, 0.0, 2.0], "period": [0.0, 0.0, 10.0]}
    raw["solver"] = {"method": method, "rtol": rtol, "atol": rtol * 1e-2}
    raw["experiment"] = {"start": 0.0, "stop": 20.0, "step": 0.05}
    return scene_from_dict(raw)


def mooring_scene(method: str, rtol: float, wave: dict):
    raw = tomllib.loads(load_scene("vessel_line").source)
    raw["wave"] = dict(wave)
    raw["solver"] = {"method": method, "rtol": rtol, "atol": rtol * 1e-2}
    raw["experiment"] = {"start": 0.0, "stop": 30.0, "step": 0.1}
    return scene_from_dict(raw)


STOKES = {"theory": "stokes2", "height": 3.0, "period": 8.0}
JONSWAP = {"theory": "jonswap", "Hs": 6.0, "Tp": 10.0, "seed": 1}

STORM = {**SEA, "seed": 1}     # examples/design_storm.py's sea (one source), its first seed


def surface_scene(wave: dict, comm: float = 0.5):
    raw = tomllib.loads(load_scene("surface_longline").source)
    raw["wave"] = dict(wave)
    raw["experiment"] = {"start": 0.0, "stop": 30.0, "step": comm}
    return scene_from_dict(raw)


def cascapedia_scene(comm: float, blocks: str | None = None):
    raw = tomllib.loads(load_scene("cascapedia").source)
    for b in raw["block"] if blocks else ():        # every block under this law
        b["model"] = blocks
    raw["wave"] = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
    raw["solver"] = {"method": "sdirk", "rtol": 1e-2, "atol": 1e-3}
    raw["experiment"] = {"start": 0.0, "stop": 30.0, "step": comm}
    return scene_from_dict(raw)


CASES = [("Cascapedia in Stokes-2 waves (targets.py's), sdirk rtol 1e-2, 30 s, 0.1 s steps",
          lambda: cascapedia_scene(0.1)),
         ("Cascapedia in Stokes-2 waves, sdirk rtol 1e-2, 30 s, 1 s steps", lambda: cascapedia_scene(1.0)),
         ("Cascapedia, lift-off blocks, sdirk rtol 1e-2, 30 s, 0.1 s steps", lambda: cascapedia_scene(0.1, "lift")),
         ("Cascapedia, lift-off blocks, sdirk rtol 1e-2, 30 s, 1 s steps", lambda: cascapedia_scene(1.0, "lift")),
         ("Cascapedia, Coulomb blocks, sdirk rtol 1e-2, 30 s, 0.1 s steps", lambda: cascapedia_scene(0.1, "coulomb")),
         ("Cascapedia, Coulomb blocks, sdirk rtol 1e-2, 30 s, 1 s steps", lambda: cascapedia_scene(1.0, "coulomb")),
         ("net 20x20 in waves, sdirk rtol 1e-2, 30 s, 0.1 s steps", lambda: net_scene(1e-2, 0.1)),
         ("net 20x20 in waves, sdirk rtol 1e-2, 30 s, 1 s steps", lambda: net_scene(1e-2, 1.0)),
         ("single line, heave, sdirk rtol 1e-3, 20 s, 0.05 s steps", lambda: line_scene("sdirk", 1e-3)),
         ("single line, heave, rk45 rtol 1e-3, 20 s, 0.05 s steps", lambda: line_scene("rk45", 1e-3)),
         ("vessel_line in Stokes-2 H 3 m T 8 s, sdirk rtol 1e-3, 30 s, 0.1 s steps",
          lambda: mooring_scene("sdirk", 1e-3, STOKES)),
         ("vessel_line in Stokes-2 H 3 m T 8 s, rk45 rtol 1e-3, 30 s, 0.1 s steps",
          lambda: mooring_scene("rk45", 1e-3, STOKES)),
         ("vessel_line in JONSWAP Hs 6 m Tp 10 s (200 components), rk45 rtol 1e-3, 30 s, 0.1 s steps",
          lambda: mooring_scene("rk45", 1e-3, JONSWAP)),
         ("surface_longline (free surface) in the design storm's sea, sdirk (scene's rtol), 30 s, 0.5 s steps",
          lambda: surface_scene(STORM)),
         ("surface_longline (free surface) in Stokes-2 H 3 m T 8 s, sdirk (scene's rtol), 30 s, 0.1 s steps",
          lambda: surface_scene(STOKES, 0.1))]


def one(scene, kernel: bool) -> dict:
    sim = Simulator(scene)
    sim.initialize(0.0)
    sim.system.kernel_f = kernel
    if sim.solver.name == "rk45":       # its loop follows the problem's kernel (made at init)
        from model.solvers import RK45
        s = sim.solver
        sim.solver = RK45(sim.system, s.t, s.x, rtol=s.rtol, atol=s.atol, max_step=s.max_step)
    exp = scene.experiment
    n = int(round((exp.stop - exp.start) / exp.step))
    c0 = time.process_time()
    for i in range(n):
        sim.advance(i * exp.step, exp.step)
    cpu = time.process_time() - c0
    s = sim.solver
    x = s.x.copy()
    f_us = common.best_ms(lambda: [sim.system.fun(s.t, x) for _ in range(200)], 3) * 1e3 / 200
    return {"cpu": cpu, "counters": {c: int(getattr(s, c)) for c in s.COUNTERS}, "f_us": f_us,
            "loop": getattr(s, "loop", "-"), "x": x}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" / "results" / "kernel_f.md"))
    a = ap.parse_args()
    load0 = os.getloadavg()
    rows = []
    for name, make in CASES:
        scene = make()
        best = {True: None, False: None}
        for _ in range(a.repeats):
            for kernel in (True, False):
                r = one(scene, kernel)
                if best[kernel] is None or r["cpu"] < best[kernel]["cpu"]:
                    best[kernel] = r
        k, g = best[True], best[False]
        assert k["counters"] == g["counters"] and np.array_equal(k["x"], g["x"]), name
        rows.append((name, k, g))
        print(name, f"{g['cpu']:.3f} -> {k['cpu']:.3f} s", k["counters"], flush=True)
    load = os.getloadavg()
    out = ["# f in one kernel call against f group by group\n",
           f"Generated by `benchmarks/kernel_f.py --repeats {a.repeats}`; {common.machine()}; load "
           f"average {load0[0]:.2f} at the start, {load[0]:.2f} at the end. Process CPU of the "
           "Simulator's `advance` calls (outputs included), the two settings alternating in one "
           f"process, best of {a.repeats}; same counters and final state in both (asserted).\n",
           "| case | f group by group: CPU [s] | one kernel: CPU [s] | speed-up | f group by group [us] "
           "| f kernel [us] | steps | f | Jacobians | rk45 loop (kernel / groups) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for name, k, g in rows:
        c = k["counters"]
        out.append(f"| {name} | {g['cpu']:.3f} | {k['cpu']:.3f} | {g['cpu'] / k['cpu']:.2f} | "
                   f"{g['f_us']:.1f} | {k['f_us']:.1f} | {c['naccepted']} | {c['nfev']} | {c['njev']} | "
                   f"{k['loop']} / {g['loop']} |")
    out.append("")
    Path(a.output).write_text("\n".join(out))
    print("\n".join(out))


if __name__ == "__main__":
    main()
