"""Speed of the component redesign against the code before it, side by side in one run (or of
any change: ``--before`` the tree before it, ``--title`` and ``-o`` its report).

Each measurement runs in a fresh subprocess on one source tree (``--before DIR``: a checkout of
the commit before the redesign, e.g. ``git worktree add /tmp/before 75a435e``; the current tree
is the other), the trees alternate, and every figure is the best of ``--repeats`` rounds in
process CPU time, so machine load biases neither side. Measured per scene: one right-hand side
f and one analytic Jacobian J at a perturbed state (best of many calls), the static
initialization, and the dynamics of the scene's hardest default-like case. Writes
``benchmarks/results/redesign.md``.

    .venv/bin/python benchmarks/redesign_compare.py --before /tmp/before
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "benchmarks" / "results" / "redesign.md"
sys.path.insert(0, str(REPO / "benchmarks"))
from common import machine  # noqa: E402

WAVE = {"wave.theory": "stokes2", "wave.height": 3.0, "wave.period": 8.5, "wave.direction": 67.5}
CASES = {   # scene, parameters, simulated duration [s], communication step [s]
    "cascapedia, waves, rtol 1e-2": ("cascapedia", {**WAVE, "solver.rtol": 1e-2}, 10.0, 0.1),
    "net_20x20, waves": ("net_20x20", {}, 5.0, 0.05),
    "single_line": ("single_line", {}, 10.0, 0.1),
    "vessel_line": ("vessel_line", {}, 10.0, 0.05),
    "test_problem": ("test_problem", {}, 10.0, 0.1),
}

CHILD = r'''
import json, sys, time
import numpy as np
from model.scene import load_scene
from model.simulator import Simulator
scene, params, duration, step, what = json.loads(sys.argv[1])
sim = Simulator(load_scene(scene))
for k, v in params.items():
    sim.set(k, v)
t0 = time.process_time()
sim.initialize()
t_init = time.process_time() - t0
out = {"init": t_init}
if what == "kernels":
    rng = np.random.default_rng(0)
    x = sim.x.copy()
    x += 1e-3 * rng.standard_normal(x.size) * (np.abs(x) + 1e-3)
    s = sim.system
    for name, call, n in (("f", lambda: s.fun(1.3, x), 200), ("J", lambda: s.jac(1.3, x), 40)):
        call()
        best = np.inf
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(n):
                call()
            best = min(best, (time.process_time() - t0) / n)
        out[name] = best
else:
    t0 = time.process_time()
    t = 0.0
    while t < duration - 1e-9:
        sim.advance(t, step)
        t += step
    out["run"] = time.process_time() - t0
    out["tension"] = max(abs(v) for k, v in sim.outputs().items() if k.endswith("tension") or k.endswith("tension_max"))
print(json.dumps(out))
'''


def measure(tree: Path, case: tuple, what: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-c", CHILD, json.dumps([*case, what])], env=env, cwd=tree,
                       capture_output=True, text=True, timeout=3600)
    if r.returncode:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", type=Path, required=True, help="checkout of the code before the redesign")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--title", default="Component redesign: speed against the code before it")
    ap.add_argument("-o", "--output", type=Path, default=OUT)
    a = ap.parse_args()
    trees = {"before": a.before.resolve(), "after": REPO}
    load0 = os.getloadavg()
    best: dict = {}
    for r in range(a.repeats):
        for label, case in CASES.items():
            for what in ("kernels", "run"):
                for side in (("before", "after") if r % 2 == 0 else ("after", "before")):
                    m = measure(trees[side], case, what)
                    for k, v in m.items():
                        key = (label, side, k)
                        best[key] = v if k == "tension" else min(best.get(key, float("inf")), v)
                print(f"round {r + 1}: {label} done", flush=True)
    rev = lambda tree: subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree,  # noqa: E731
                                      capture_output=True, text=True).stdout.strip()
    lines = [f"# {a.title}\n", f"Before: git {rev(trees['before'])}; after: git {rev(REPO)}.\n",
             f"Side by side in one run, alternating trees, best of {a.repeats} rounds in process CPU time "
             f"({machine()}; load average {load0[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end). f and J per call at a perturbed state (best of 5 x 200 / 5 x 40 calls); init = "
             "static initialization (`Simulator.initialize`); run = the dynamics over the stated duration "
             "at the stated communication step. Ratio = after / before (< 1: faster now). `tension`: the "
             "largest tension output at the end of the run, both trees (the behaviour test holds them equal "
             "to the solver tolerance).\n",
             "| case | quantity | before | after | after / before |", "|---|---|---|---|---|"]
    for label, (scene, _, dur, step) in CASES.items():
        for k, unit, scale in (("f", "ms", 1e3), ("J", "ms", 1e3), ("init", "s", 1.0), ("run", "s", 1.0)):
            b, f = best[(label, "before", k)], best[(label, "after", k)]
            name = k if k != "run" else f"run {dur:g} s at {step:g} s steps"
            lines.append(f"| {label} | {name} [{unit}] | {b * scale:.3g} | {f * scale:.3g} | {f / b:.2f} |")
        lines.append(f"| {label} | tension at the end [N] | {best[(label, 'before', 'tension')]:.6g} | "
                     f"{best[(label, 'after', 'tension')]:.6g} | |")
    a.output.write_text("\n".join(lines) + "\n")
    print(a.output.read_text())


if __name__ == "__main__":
    main()
