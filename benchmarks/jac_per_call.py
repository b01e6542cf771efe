"""Cost of one ``System.jac`` call in waves, per scene, for one or more source trees (not a test).

    .venv/bin/python benchmarks/jac_per_call.py [--tree DIR ...] [--calls 300] [--repeats 5]
                                                [--rounds 2] [--backend compiled] [--cold]
                                                [-o results/FILE.md]

Each scene is advanced in its waves (the compiled backend unless ``--backend``), so the state is
a simulated one, not the equilibrium: Cascapedia (``model/scenes/cascapedia.toml``, Stokes-2
H 3 m, T 8.5 s, 67.5 deg, 3 s), the 20 x 20 net (Airy H 2 m, T 6 s, 2 s) and the single line
(the fairlead heaving 2 m / 10 s, 2 s). The System then holds the evaluation at that state (as after a
solver's f there: ``System.evaluation_at``), and ``System.jac(t, x)`` is timed: ``--calls``
calls in a row, the best of ``--repeats`` such batches, process CPU per call [us]. With several
``--tree`` each tree runs in its own subprocess (its own ``model`` package on ``sys.path``), the
trees alternating for ``--rounds`` rounds; the best of the rounds is reported, with the load
average before and after. ``--cold``: each call timed alone after a 64 MB sweep has evicted
the caches (a run's Jacobian finds f's and the solve's data there, not its own), the best of
``--calls`` x ``--repeats``; the hot figure is reported beside it. ``-o``: also write the table.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WAVES = {"cascapedia": {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5},
         "net_20x20": {"theory": "airy", "height": 2.0, "period": 6.0}}
SETTLE = {"cascapedia": 3.0, "net_20x20": 2.0, "single_line": 2.0}     # [s] simulated first


def child(tree: str, calls: int, repeats: int, backend: str, cold: bool) -> dict[str, float]:
    """Per-call CPU [us] of ``System.jac`` for each scene, with ``tree``'s model package (cold:
    also "<scene> cold", each call after the caches were evicted)."""
    sys.path.insert(0, tree)
    import tomllib

    import numpy as np

    from model.scene import load_scene, scene_from_dict
    from model.simulator import Simulator
    out = {}
    for name, T in SETTLE.items():
        raw = tomllib.loads(load_scene(name).source)
        if name in WAVES:
            raw["wave"] = dict(WAVES[name])
        raw.setdefault("solver", {}).update({"method": "sdirk", "rtol": 1e-2, "atol": 1e-3,
                                             "backend": backend})
        raw["experiment"] = {"start": 0.0, "stop": 100.0, "step": 0.1}
        if name == "single_line":       # the fairlead heaves 2 m / 10 s: a moving line
            raw["anchor"][1]["motion"] = {"amplitude": [0.0, 0.0, 2.0], "period": 10.0}
        sim = Simulator(scene_from_dict(raw))
        sim.initialize(0.0)
        t = 0.0
        while t < T - 1e-9:
            sim.advance(t, 0.1)
            t += 0.1
        s = sim.system
        x = sim.solver.x.copy()
        s.fun(t, x)                     # the evaluation the Jacobian reads
        jac = s.jac
        jac(t, x)
        best = np.inf
        for _ in range(repeats):
            c0 = time.process_time()
            for _ in range(calls):
                jac(t, x)
            best = min(best, (time.process_time() - c0) / calls)
        out[name] = 1e6 * best
        if cold:
            sweep = np.ones(8_000_000)      # 64 MB, more than the caches
            best = np.inf
            for _ in range(calls * repeats // 10):
                sweep.sum()
                c0 = time.process_time()
                jac(t, x)
                best = min(best, time.process_time() - c0)
            out[f"{name} cold"] = 1e6 * best
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tree", action="append", help="source tree (default: this one)")
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--backend", default="compiled")
    ap.add_argument("--cold", action="store_true")
    ap.add_argument("-o", "--output")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(a.child, a.calls, a.repeats, a.backend, a.cold)))
        return
    trees = a.tree or [str(REPO)]
    load0 = os.getloadavg()
    res: dict[str, dict[str, float]] = {}
    for _ in range(a.rounds):
        for tree in trees:
            p = subprocess.run([sys.executable, __file__, "--child", tree, "--calls", str(a.calls),
                                "--repeats", str(a.repeats), "--backend", a.backend]
                               + (["--cold"] if a.cold else []),
                               capture_output=True, text=True,
                               env={**os.environ, "PYTHONPATH": tree})
            if p.returncode:
                sys.exit(f"{tree}: {p.stderr}")
            r = json.loads(p.stdout.strip().splitlines()[-1])
            res[tree] = {k: min(v, res.get(tree, {}).get(k, v)) for k, v in r.items()}
    load1 = os.getloadavg()
    rev = lambda tree: subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree,  # noqa: E731
                                      capture_output=True, text=True).stdout.strip()
    lines = [f"Generated by `benchmarks/jac_per_call.py{' --cold' if a.cold else ''}` "
             f"({time.strftime('%Y-%m-%d %H:%M')}); load average {load0[0]:.2f}/{load0[1]:.2f}/"
             f"{load0[2]:.2f} before, {load1[0]:.2f}/{load1[1]:.2f}/{load1[2]:.2f} after; backend "
             f"{a.backend}; best of {a.repeats} x {a.calls} calls x {a.rounds} rounds (cold: each "
             "call alone after a 64 MB sweep), process CPU [us per call] of `System.jac`.", ""]
    names = list(next(iter(res.values())))
    lines += ["| tree | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for tree, r in res.items():
        lines.append(f"| {tree} (git {rev(tree)}) | " + " | ".join(f"{r[n]:.1f}" for n in names) + " |")
    print("\n".join(lines))
    if a.output:
        Path(a.output).write_text("# The Jacobian per call, hot and cold caches\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
