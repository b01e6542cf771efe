"""sdirk's Newton stage loop in Python (the reference) against the compiled one
(``model.compiled.esdirk``), and the steps themselves in C (``step_loop`` "compiled": every step
of an ``advance`` in one call, f and the solve called at C level), everything else equal (not a
test).

    .venv/bin/python benchmarks/stage_loop.py [--T 100] [--repeats 3] [-o results/stage_loop.md]

Cascapedia in Stokes-2 waves (``targets.py``'s case), sdirk rtol 1e-2, atol 1e-3, max_step 1 s,
from its static equilibrium, advanced in 0.1 s communication steps by the solver alone (no
Simulator, so no outputs are computed). Rows:

* process CPU of the run, the three settings alternating, best of ``--repeats``: "python" (both
  loops in Python), "compiled" (the compiled stage loop, the Python steps), "compiled steps"
  (the default: the compiled stage loop inside the compiled steps);
* one instrumented run per stage loop with the Python steps (the compiled steps call f and the
  solve without the Python wrappers the instrumentation times): the main thread's CPU (``time.thread_time``: OpenBLAS worker
  threads excluded) in f, the Jacobian, its hand-over to the block tree, the factorizations and
  the solves (the velocity tree's), timed around each call; the rest of the run's main-thread CPU, per Newton
  iteration, is the Python glue (stage loop, norms, step bookkeeping), including the
  instrumentation's own call overhead (on both loops alike).

Newton iterations = linear solves - error-estimate solves (one per attempt whose stages
converged: accepted + rejected - Newton failures).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402
from targets import cascapedia  # noqa: E402
from model.equilibrium import static_equilibrium  # noqa: E402
from model.kinds import make_system  # noqa: E402
from model.scene import scene_from_dict  # noqa: E402
from model.solvers import make_solver  # noqa: E402
from model.solvers.velocity_tree import VelocityTreeLU  # noqa: E402

OPTS = {"rtol": 1e-2, "atol": 1e-3, "max_step": 1.0}
COMM = 0.1


def timed(fn, acc: dict, key: str):
    def call(*a, **k):
        t0 = time.thread_time()
        try:
            return fn(*a, **k)
        finally:
            acc[key] = acc.get(key, 0.0) + time.thread_time() - t0
            acc["n_" + key] = acc.get("n_" + key, 0) + 1
    return call


def run(T: float, loop: str, acc: dict | None = None) -> dict:
    d = cascapedia(None)
    d["solver"] = {"method": "sdirk", **OPTS}
    system = make_system(scene_from_dict(d))
    x0, _ = static_equilibrium(system, 0.0, system.initial_state())
    saved = {}
    if acc is not None:     # wrap before the solver takes f and J
        system.fun = timed(system.fun, acc, "f")
        system.jac = timed(system.jac, acc, "J")
        for name in ("set_jacobian", "factor", "solve"):
            saved[name] = getattr(VelocityTreeLU, name)
            setattr(VelocityTreeLU, name, timed(saved[name], acc, name))
    try:
        stage, step = {"python": ("python", "python"), "compiled": ("compiled", "python"),
                       "compiled steps": ("compiled", "compiled")}[loop]
        s = make_solver("sdirk", system, 0.0, x0, stage_loop=stage, step_loop=step, **OPTS)
        if acc is not None:     # where inside the step each refreshed Jacobian is taken (c of the stage)
            refresh = s.refresh_jacobian

            def at_stage(t, Y, h):
                c = f"{(t - s.t) / h:.3f}"
                acc["c " + c] = acc.get("c " + c, 0) + 1
                return refresh(t, Y, h)
            s.refresh_jacobian = at_stage
        c0, w0 = time.process_time(), time.thread_time()
        for k in range(1, int(round(T / COMM)) + 1):
            s.advance(k * COMM)
        cpu, thread = time.process_time() - c0, time.thread_time() - w0
    finally:
        for name, fn in saved.items():
            setattr(VelocityTreeLU, name, fn)
    c = {k: int(getattr(s, k)) for k in ("nfev", "njev", "nlu", "naccepted", "nrejected",
                                         "nnewton_fail", "nrefresh")}
    return {"cpu": cpu, "thread": thread, "counters": c, "x": s.x.copy()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--T", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" / "results" / "stage_loop.md"))
    a = ap.parse_args()
    loops = ("python", "compiled", "compiled steps")
    load0 = os.getloadavg()
    best = {lp: None for lp in loops}
    for _ in range(a.repeats):
        for lp in loops:
            r = run(a.T, lp)
            if best[lp] is None or r["cpu"] < best[lp]["cpu"]:
                best[lp] = r
            print(lp, f"{r['cpu']:.3f}", r["counters"], flush=True)
    prof = {}
    for lp in loops[:2]:
        acc: dict = {}
        r = run(a.T, lp, acc)
        c = r["counters"]
        iters = acc["n_solve"] - (c["naccepted"] + c["nrejected"] - c["nnewton_fail"])
        inner = sum(acc[k] for k in ("f", "J", "set_jacobian", "factor", "solve"))
        prof[lp] = {"thread": r["thread"], "acc": acc, "iters": iters, "glue": r["thread"] - inner}
        print(lp, prof[lp], flush=True)
    xa = best["python"]["x"]
    same = all(best[lp]["counters"] == best["python"]["counters"] for lp in loops)
    bitwise = all(np.array_equal(best[lp]["x"], xa) for lp in loops)
    xb = next((best[lp]["x"] for lp in loops if not np.array_equal(best[lp]["x"], xa)), xa)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    lines = ["# sdirk stage loop and steps: Python against compiled", "",
             f"Generated by `benchmarks/stage_loop.py` ({time.strftime('%Y-%m-%d %H:%M')}, git {head}). "
             f"Machine: {common.machine()}; load average {load0[0]:.1f} / {os.getloadavg()[0]:.1f} at "
             "start / end.", "",
             f"Cascapedia in Stokes-2 waves, {a.T:g} s, sdirk rtol 1e-2, {COMM:g} s communication steps "
             f"(solver only). Counters identical: {same}; final states "
             f"{'bitwise equal' if bitwise else f'differ by {np.abs(xa - xb).max() / np.abs(xa).max():.1e} (relative)'}.",
             "", "| setting | CPU [s], best of %d | steps (rej) | f | J | LU |" % a.repeats, "|---|---|---|---|---|---|"]
    for lp in loops:
        r, c = best[lp], best[lp]["counters"]
        lines.append(f"| {lp} | {r['cpu']:.3f} | {c['naccepted']} ({c['nrejected']}) | {c['nfev']} | "
                     f"{c['njev']} | {c['nlu']} |")
    lines += ["", "Instrumented run (CPU of the main thread, `time.thread_time` around each call) [us per call]:", "",
              "| stage loop | Newton iterations | f | J | factor | solve | glue per iteration [us] |",
              "|---|---|---|---|---|---|---|"]
    for lp in loops[:2]:
        p, acc = prof[lp], prof[lp]["acc"]
        per = {k: 1e6 * acc[k] / acc["n_" + k] for k in ("f", "J", "factor", "solve")}
        lines.append(f"| {lp} | {p['iters']} | {per['f']:.1f} | {per['J']:.0f} | {per['factor']:.0f} | "
                     f"{per['solve']:.1f} | {1e6 * p['glue'] / p['iters']:.1f} |")
    acc, c = prof["compiled"]["acc"], best["compiled"]["counters"]
    stages = ", ".join(f"{acc[k]} at c = {k[2:]}" for k in sorted(k for k in acc if k.startswith("c ")))
    lines += ["", f"Jacobians: {c['njev']} = 1 initial + {c['njev'] - 1 - c['nrefresh']} at a step start "
              f"+ {c['nrefresh']} refreshed at a Newton iterate inside a stage ({stages}; the stages' "
              f"c are 0.872, 0.6, 1), for {c['naccepted']} steps."]
    d_cpu = best["python"]["cpu"] - best["compiled"]["cpu"]
    lines += ["", f"CPU saved per Newton iteration (best of {a.repeats}): "
              f"{1e6 * d_cpu / prof['compiled']['iters']:.1f} us."]
    c = best["compiled steps"]["counters"]
    d_cpu = best["compiled"]["cpu"] - best["compiled steps"]["cpu"]
    lines += [f"CPU saved per step by the compiled steps (best of {a.repeats}): "
              f"{1e6 * d_cpu / (c['naccepted'] + c['nrejected']):.0f} us of "
              f"{1e6 * best['compiled']['cpu'] / (c['naccepted'] + c['nrejected']):.0f} "
              f"({best['compiled']['cpu'] / best['compiled steps']['cpu']:.2f}x), RTF "
              f"{a.T / best['compiled']['cpu']:.1f} -> {a.T / best['compiled steps']['cpu']:.1f}."]
    Path(a.output).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
