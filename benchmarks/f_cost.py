"""Cost of one right-hand side f (``System.fun``) per call, on three scenes (not a test).

    .venv/bin/python benchmarks/f_cost.py [--calls 2000] [--repeats 5] [--backend compiled]

* Cascapedia in Stokes-2 waves (``targets.py``'s sea: H 3 m, T 8.5 s, 67.5 deg, plus the
  scene's current), at the state after 10 s of simulation;
* the 20 x 20 net as shipped (``model/scenes/net_20x20.toml``, Stokes-2 waves and current),
  after 2 s;
* the single line as shipped (``model/scenes/single_line.toml``), after 10 s.

Each number is the best of ``--repeats`` rounds of ``--calls`` calls at one state, process CPU
time per call [us]; the load average is printed with it (the machine is shared). For a
before/after comparison run the script once per source tree (``PYTHONPATH`` to that tree).
"""
from __future__ import annotations

import argparse
import os
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from common import per_call_us  # noqa: E402
from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402

WAVE = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}


def scenes() -> dict[str, tuple[dict, float]]:
    casc = tomllib.loads((REPO / "model" / "scenes" / "cascapedia.toml").read_text())
    casc["wave"] = dict(WAVE)
    net = tomllib.loads(load_scene("net_20x20").source)
    line = tomllib.loads(load_scene("single_line").source)
    return {"cascapedia_waves": (casc, 10.0), "net_20x20": (net, 2.0), "single_line": (line, 10.0)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--backend", default="compiled")
    ap.add_argument("--only", nargs="*")
    a = ap.parse_args()
    import model
    print(f"# tree {Path(model.__file__).parents[1]}, backend {a.backend}, load {os.getloadavg()}")
    for name, (d, t_end) in scenes().items():
        if a.only and name not in a.only:
            continue
        d.setdefault("solver", {})["backend"] = a.backend
        d["experiment"] = {"start": 0.0, "stop": t_end, "step": 0.1}
        sim = Simulator(scene_from_dict(d))
        sim.initialize(0.0)
        sim.advance(0.0, t_end)
        s, x = sim.system, sim.x.copy()
        us = per_call_us(lambda: s.fun(t_end, x), a.calls, a.repeats)
        print(f"{name:18s} n {s.n:6d}  f {us:7.1f} us/call   load {os.getloadavg()[0]:.2f}", flush=True)


if __name__ == "__main__":
    main()
