"""Cost of the analytic Jacobian and of its hand-over to the block-tree solver (not a test).

    .venv/bin/python benchmarks/jacobian_cost.py [--repeats 200] [--rounds 2]
                                                 [-o benchmarks/results/jacobian_cost.md]

On the shipped Cascapedia scene (``model/scenes/cascapedia.toml``) at its static equilibrium in
the scene's current (with the block-slip rounds, so the slipped blocks are in the pattern),
velocities perturbed by 0.05 m/s, rad/s so no drag term is trivially zero, this times

* ``f``: one evaluation of the right-hand side, for scale;
* ``jac``: ``System.jac(t, x)`` (``model.jacobian.Jacobian``) at a state whose evaluation the
  System already holds (``System.evaluation_at``, as after a solver's f at that state): without
  it, add one ``f``;
* ``acceleration``: its reduced-coordinate form, the static solver's Jacobian;
* ``as_csr``: the implicit solvers' conversion of it (``model.solvers.base.as_csr``);
* ``set_jacobian``: ``BlockTreeLU.set_jacobian`` of that CSR matrix;
* ``factor`` / ``solve``: ``BlockTreeLU.factor(a)`` and one ``solve``,

each the best of ``--repeats`` calls x ``--rounds`` rounds of ``time.process_time`` (the machine
is shared: the process's CPU time, best of N, is the least disturbed number). The current code
only; for a before/after comparison of two source trees (old modules cannot run on today's
System) see ``benchmarks/redesign_compare.py``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402
from model.solvers.base import as_csr  # noqa: E402
from model.solvers.blocktree import BlockTreeLU  # noqa: E402

sys.path.insert(0, str(REPO / "benchmarks"))
from common import best_ms, machine  # noqa: E402

T = 1.0       # [s] evaluation time


def measure(jac, tree_cls, s, x, repeats: int) -> dict[str, float]:
    J = jac(T, x)
    Jr = as_csr(J, s.n)
    tree = tree_cls(s.linear_layout(), s.n, compiled=s.backend == "compiled")
    tree.set_jacobian(Jr)
    tree.factor(0.01)
    rhs = np.random.default_rng(0).standard_normal(s.n)
    return {"f": best_ms(lambda: s.fun(T, x), repeats),
            "jac": best_ms(lambda: jac(T, x), repeats),
            "acceleration": best_ms(lambda: jac.acceleration(T, x), repeats),
            "as_csr": best_ms(lambda: as_csr(J, s.n), repeats),
            "set_jacobian": best_ms(lambda: tree.set_jacobian(Jr), repeats),
            "factor": best_ms(lambda: tree.factor(0.01), repeats),
            "solve": best_ms(lambda: tree.solve(rhs), repeats),
            "nnz": J.nnz, "format": J.format}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("-o", "--output", default=str(REPO / "benchmarks" / "results" / "jacobian_cost.md"))
    args = ap.parse_args()

    res, systems = {}, {}
    load0 = os.getloadavg()
    for backend in ("numpy", "compiled"):
        raw = tomllib.loads(load_scene("cascapedia").source)
        raw.setdefault("solver", {})["backend"] = backend
        sim = Simulator(scene_from_dict(raw))
        sim.initialize()
        systems[backend] = sim.system
        if backend == "numpy":
            lay = sim.system.layout
            x = sim.solver.x.copy()
            x[lay.n_q:lay.s_z.start] += 0.05 * np.random.default_rng(1).standard_normal(lay.s_z.start - lay.n_q)
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    for _ in range(args.rounds):       # the two backends alternate, round by round
        for backend, s in systems.items():
            m = measure(s.jacobian, BlockTreeLU, s, x, args.repeats)
            a = res.get(backend)
            res[backend] = m if not a else {k: min(v, a[k]) if isinstance(v, float) else v for k, v in m.items()}
    load1 = os.getloadavg()
    s, a = systems["compiled"], res["compiled"]

    keys = ["f", "jac", "acceleration", "as_csr", "set_jacobian", "factor", "solve"]
    def tot(r):
        return r["jac"] + r["as_csr"] + r["set_jacobian"]
    n_ = res["numpy"]
    st = s.structure
    lines = [
        "# Cost of the analytic Jacobian on the Cascapedia scene",
        "",
        f"Machine: {machine()}; 1/5/15-min load average "
        f"{load0[0]:.2f}/{load0[1]:.2f}/{load0[2]:.2f} before and {load1[0]:.2f}/{load1[1]:.2f}/"
        f"{load1[2]:.2f} after the timings (shared machine: other developers' jobs run beside it).",
        "",
        f"`python benchmarks/jacobian_cost.py --repeats {args.repeats} --rounds {args.rounds}` at "
        f"{head} plus the working tree: `model/scenes/cascapedia.toml`, {s.n} states "
        f"({st.builder.bodies.n} rigid socks, {lay.n_nodes} nodes of which {len(st.nodal.node)} "
        f"point-mass buoys, {int(st.blocks.slipped.sum())} slipped blocks), static equilibrium in the "
        f"scene's current, velocities perturbed. Process CPU time, best of {args.repeats} calls x "
        f"{args.rounds} rounds, in ms, the numpy reference and the compiled kernels (`solver.backend`) "
        "side by side, the two alternating. A before/after comparison across the "
        "component redesign is `benchmarks/redesign_compare.py` (`results/redesign.md`).",
        "",
        "| step | numpy [ms] | compiled [ms] | numpy / compiled |",
        "|---|---:|---:|---:|",
    ]
    for k in keys:
        lines.append(f"| `{k}` | {n_[k]:.3f} | {a[k]:.3f} | {n_[k] / a[k]:.1f} |")
    lines.append(f"| **jac + as_csr + set_jacobian** (per Jacobian update of the implicit solvers) | "
                 f"**{tot(n_):.3f}** | **{tot(a):.3f}** | {tot(n_) / tot(a):.1f} |")
    lines += [
        "",
        f"Result: {a['format'].upper()} with {a['nnz']} stored entries (the pattern keeps every "
        "entry of the coupled blocks, explicit zeros included, so it does not change with contacts).",
        "",
    ]
    Path(args.output).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
