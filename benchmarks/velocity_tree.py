"""Velocity-half block tree (``VelocityTreeLU``) against the full-state ``BlockTreeLU`` (not a test).

    .venv/bin/python benchmarks/velocity_tree.py [--calls 200] [--rounds 5] [--runs 3] [--T 100]
                                                 [-o benchmarks/results/velocity_tree.md]

Per call: ``set_jacobian``, ``factor(a)`` (a = 0.4359 x 0.05 s) and one ``solve`` of both solvers,
compiled, on Cascapedia's Jacobian (``model/scenes/cascapedia.toml`` in Stokes-2 waves H 3 m,
T 8.5 s, 67.5 deg, at its static equilibrium, velocities perturbed by 0.05 m/s, rad/s); each the
best of ``--rounds`` rounds of the mean over ``--calls`` calls (process CPU), the two solvers
alternating round by round. End to end: the same scene for ``--T`` s at 0.1 s communication
steps, sdirk rtol 1e-2, atol 1e-3, max_step 1 s (``/work/wt/prompts/prof.py``'s settings), with
``linear_solver`` "block-tree" (old) and "auto" (the velocity tree, new), ``--runs`` runs of each,
alternating; CPU of ``advance`` only.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import scipy.sparse as sps

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402
from model.solvers import make_solver  # noqa: E402
from model.solvers.blocktree import BlockTreeLU  # noqa: E402
from model.solvers.velocity_tree import VelocityTreeLU  # noqa: E402

sys.path.insert(0, str(REPO / "benchmarks"))
from common import machine  # noqa: E402

WAVE = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
SOLVER = {"method": "sdirk", "rtol": 1e-2, "atol": 1e-3, "max_step": 1.0}


def scene(T: float = 10.0) -> Simulator:
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["wave"] = dict(WAVE)
    raw["solver"] = dict(SOLVER)
    raw["experiment"] = {"start": 0.0, "stop": T, "step": 0.1}
    return Simulator(scene_from_dict(raw))


def mean_us(f, calls: int) -> float:
    t0 = time.process_time()
    for _ in range(calls):
        f()
    return 1e6 * (time.process_time() - t0) / calls


def per_call(calls: int, rounds: int) -> dict:
    sim = scene()
    sim.initialize(0.0)
    s = sim.system
    x = sim.solver.x.copy()
    x[s.layout.n_q:] += 0.05 * np.random.default_rng(1).standard_normal(s.n - s.layout.n_q)
    J = sps.csr_matrix(s.jac(3.0, x))
    a, b = 0.4359 * 0.05, np.random.default_rng(0).standard_normal(s.n)
    solvers = {}
    for name, cls in (("block-tree", BlockTreeLU), ("velocity-tree", VelocityTreeLU)):
        t = cls(s.linear_layout(), s.n, compiled=True)
        t.set_jacobian(J)
        t.factor(a).solve(b)
        solvers[name] = t
    best = {(n, op): np.inf for n in solvers for op in ("set_jacobian", "factor", "solve")}
    for _ in range(rounds):
        for name, t in solvers.items():
            for op, f in (("set_jacobian", lambda: t.set_jacobian(J)), ("factor", lambda: t.factor(a)),
                          ("solve", lambda: t.solve(b))):
                best[name, op] = min(best[name, op], mean_us(f, calls))
    x_bt, x_vt = solvers["block-tree"].solve(b), solvers["velocity-tree"].solve(b)
    return {"best": best, "n": s.n, "m": solvers["velocity-tree"].m, "nnz": J.nnz,
            "diff": float(np.abs(x_vt - x_bt).max() / np.abs(x_bt).max())}


def end_to_end(T: float, runs: int) -> list[dict]:
    out = []
    for _ in range(runs):
        for ls in ("block-tree", "auto"):
            sim = scene(T)
            sim.initialize(0.0)
            sc = sim.scene.solver
            sim.solver = make_solver("sdirk", sim.system, sim.t, sim.solver.x, rtol=sc.rtol, atol=sc.atol,
                                     max_step=sc.max_step, newton_refresh=sc.newton_refresh, linear_solver=ls)
            cpu, t, tension = 0.0, 0.0, []
            for i in range(int(round(T / 0.1))):
                c0 = time.process_time()
                sim.advance(t, 0.1)
                cpu += time.process_time() - c0
                t = (i + 1) * 0.1
                tension.append(sim.outputs()["anchor[1].tension"])
            s = sim.solver
            out.append({"solver": s.linear_solver, "cpu": cpu, "tension": np.array(tension),
                        **{c: int(getattr(s, c)) for c in s.COUNTERS}, "nrefresh": s.nrefresh})
            print(out[-1]["solver"], f"{cpu:.2f} s", {c: out[-1][c] for c in s.COUNTERS}, flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--T", type=float, default=100.0)
    ap.add_argument("-o", "--output", default=str(REPO / "benchmarks" / "results" / "velocity_tree.md"))
    args = ap.parse_args()
    load0 = os.getloadavg()
    pc = per_call(args.calls, args.rounds)
    load1 = os.getloadavg()
    e2e = end_to_end(args.T, args.runs)
    load2 = os.getloadavg()
    B = pc["best"]
    lines = [f"# Velocity-half block tree against the full-state block tree (`benchmarks/velocity_tree.py`)",
             "", f"Machine: {machine()}.", "",
             f"## Per call (Cascapedia's J in waves: n = {pc['n']}, {pc['nnz']} stored entries; "
             f"velocity half m = {pc['m']}; compiled)", "",
             f"Best of {args.rounds} rounds of the mean over {args.calls} calls, process CPU [us]; load average "
             f"{load0[0]:.2f} before, {load1[0]:.2f} after. The two solutions differ by {pc['diff']:.1e} (relative).", "",
             "| call | BlockTreeLU | VelocityTreeLU | ratio |", "|---|---|---|---|"]
    for op in ("set_jacobian", "factor", "solve"):
        o, n = B["block-tree", op], B["velocity-tree", op]
        lines.append(f"| {op} | {o:.1f} | {n:.1f} | {o / n:.2f}x |")
    lines += ["", f"## Cascapedia in waves, {args.T:g} s end to end (sdirk rtol 1e-2, 0.1 s steps; runs alternating)", "",
              f"Load average {load1[0]:.2f} before, {load2[0]:.2f} after.", "",
              "| linear solver | CPU [s] | RTF | steps | rejected | f | J | LU | refreshes |", "|---|---|---|---|---|---|---|---|---|"]
    for r in e2e:
        lines.append(f"| {r['solver']} | {r['cpu']:.2f} | {args.T / r['cpu']:.1f} | {r['naccepted']} | {r['nrejected']} "
                     f"| {r['nfev']} | {r['njev']} | {r['nlu']} | {r['nrefresh']} |")
    old = [r for r in e2e if r["solver"] == "block-tree"]
    new = [r for r in e2e if r["solver"] == "velocity-tree"]
    best_old, best_new = min(r["cpu"] for r in old), min(r["cpu"] for r in new)
    peak = max(np.abs(r["tension"]).max() for r in old)
    dev = max(np.abs(n["tension"] - old[0]["tension"]).max() for n in new) / peak
    lines += ["", f"Best CPU: block tree {best_old:.2f} s, velocity tree {best_new:.2f} s ({best_old / best_new:.2f}x). "
              f"Anchor 1 tension series, velocity tree against block tree: largest difference {dev:.1e} of the peak."]
    Path(args.output).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
