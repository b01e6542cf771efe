"""Speed against error (issue 4): every solver x tolerance/step x fidelity x communication step.

Runs through ``model.simulator.Simulator`` (the FMU's physics object, FMI excluded), times only
``advance`` with ``time.process_time`` (CPU seconds of this process: the benchmark machine is
shared, wall time would measure the other jobs) and compares the anchor tension series
(peak and RMS) and the main-line node positions at the communication points with a
tight-tolerance reference run of the same scene.

    .venv/bin/python benchmarks/run_all.py [--quick] [--only NAME ...]

Writes benchmarks/results/speed_vs_error.md, speed_vs_error.png and results.json.
Not a test: nothing is asserted.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402
from model.solvers import make_solver  # noqa: E402
from model.equilibrium import static_equilibrium  # noqa: E402
from model.kinds import make_system  # noqa: E402
from model.outputs import compute_outputs  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
import common  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
CASC = ROOT / "tests" / "scenes" / "casc_like.toml"


class Budget(Exception):
    pass


def raw_scene(name: str) -> dict:
    if name == "casc_like":
        p = ROOT / "model" / "scenes" / "cascapedia.toml"
        return tomllib.loads((p if p.exists() and not os.environ.get("AQ_CASC_LIKE") else CASC).read_text())
    return tomllib.loads(load_scene(name).source)


def with_fidelity(d: dict, fid: str) -> dict:
    d = copy.deepcopy(d)
    for g in d.get("buoy", []) + d.get("sock", []):
        g["fidelity"] = fid
    return d


def run(raw: dict, T: float, comm: float, solver: dict, budget: float = 600.0) -> dict:
    """One simulation; returns CPU time, RTF, anchor tension series and final node positions."""
    d = copy.deepcopy(raw)
    d["solver"] = dict(solver)
    d.setdefault("solver", {}).setdefault("max_step", 1.0)
    d["experiment"] = {"start": 0.0, "stop": T, "step": comm}
    sim = Simulator(scene_from_dict(d))
    c0 = time.process_time()
    sim.initialize(0.0)
    c_init = time.process_time() - c0
    out = sim.outputs()
    key = next((k for k in ("anchor[1].tension", "net.reaction_max", "net.tension_max") if k in out),
               next(k for k in out if "tension" in k))
    tension, cpu, t = [out[key]], 0.0, 0.0
    n_main = sim.system.structure.chain          # main-line nodes (0 for a net)
    s_pos = sim.system.layout.s_pos
    pos = []
    nsteps = int(round(T / comm))
    for i in range(nsteps):
        c0 = time.process_time()
        sim.advance(t, comm)
        cpu += time.process_time() - c0
        t = (i + 1) * comm
        tension.append(sim.outputs()[key])
        if n_main:
            pos.append(sim.x[s_pos][:3 * n_main].copy())
        if cpu > budget:
            raise Budget(f"CPU budget {budget:.0f} s exceeded at t = {t:.2f} s")
    s = sim.solver
    return {"comm": comm, "cpu": cpu, "cpu_init": c_init, "rtf": T / max(cpu, 1e-12), "key": key,
            "tension": np.array(tension), "pos": np.array(pos) if pos else None,
            "counters": {c: int(getattr(s, c)) for c in s.COUNTERS},
            "linear_solver": getattr(s, "linear_solver", "-"), "n": int(sim.system.n)}


def errors(r: dict, ref: dict) -> dict:
    """Errors at the communication points both runs share (the coarser grid)."""
    ka = max(1, int(round(ref["comm"] / r["comm"])))
    kb = max(1, int(round(r["comm"] / ref["comm"])))
    a, b = r["tension"][::ka], ref["tension"][::kb]
    m = min(len(a), len(b))
    a, b = a[:m], b[:m]
    e = {"peak": abs(a.max() - b.max()) / abs(b.max()),
         "rms": float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))}
    if r["pos"] is not None and ref["pos"] is not None:
        pa, pb = r["pos"][ka - 1::ka], ref["pos"][kb - 1::kb]
        m = min(len(pa), len(pb))
        e["pos"] = float(np.abs(pa[:m] - pb[:m]).max())
    return e


def machine() -> str:
    return (f"{common.machine()}; load average at start {os.getloadavg()[0]:.1f} "
            "(machine shared with other developers' jobs: times are process CPU seconds)")


# --------------------------------------------------------------------------------------- cases
def case_test_problem(rows, quick):
    base = raw_scene("test_problem")
    base["current"] = {"speed": 0.2, "direction": 0.0}
    base["wave"] = {"theory": "airy", "height": 1.0, "period": 5.0}
    T = 10.0 if quick else 30.0
    ref = run(base, T, 0.1, {"method": "rk45", "rtol": 1e-9, "atol": 1e-11})
    name = f"test problem, waves H 1 m T 5 s + 0.2 m/s, {T:g} s"
    grid = [("rigid", "rk45", {"rtol": 1e-4, "atol": 1e-6}, 0.1), ("rigid", "rk45", {"rtol": 1e-6, "atol": 1e-8}, 0.1),
            ("rigid", "sdirk", {"rtol": 1e-3, "atol": 1e-5}, 0.1), ("rigid", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1),
            ("rigid", "sdirk", {"rtol": 1e-5, "atol": 1e-7}, 0.1), ("rigid", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 1.0),
            ("rigid", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.05),
            ("rigid", "sdirk", {"fixed_step": 0.01}, 0.1), ("rigid", "sdirk", {"fixed_step": 0.05}, 0.1),
            ("rigid", "sdirk", {"fixed_step": 0.1}, 0.1),
            ("point", "sdirk", {"rtol": 1e-5, "atol": 1e-7}, 0.1), ("lumped", "sdirk", {"rtol": 1e-5, "atol": 1e-7}, 0.1),
            ("point", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1), ("lumped", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1)]
    for fid, method, opts, comm in grid:
        add(rows, name, base, fid, method, opts, comm, T, ref, rigid_pos=True)


def add(rows, name, base, fid, method, opts, comm, T, ref, rigid_pos=True, budget=600.0, label=None):
    raw = with_fidelity(base, fid) if fid != "rigid" else base
    fid = label or fid
    label = ", ".join(f"{k} {v:g}" for k, v in opts.items() if k != "atol")
    try:
        r = run(raw, T, comm, {"method": method, **opts}, budget=budget)
        e = errors(r, ref)
        rows.append({"problem": name, "fidelity": fid, "solver": method, "setting": label, "comm": comm,
                     "cpu": r["cpu"], "rtf": r["rtf"], "init": r["cpu_init"], "n": r["n"],
                     "counters": r["counters"], "linsolve": r["linear_solver"], **e})
    except Exception as exc:   # a failure or a budget overrun is a result too
        rows.append({"problem": name, "fidelity": fid, "solver": method, "setting": label, "comm": comm,
                     "failed": f"{type(exc).__name__}: {exc}"[:160]})
    print(rows[-1], flush=True)


CASC_LABEL = ("Cascapedia-like stand-in (tests/scenes/casc_like.toml)" if os.environ.get("AQ_CASC_LIKE")
              else "Cascapedia (model/scenes/cascapedia.toml)")


def case_cascapedia(rows, quick):
    base = raw_scene("casc_like")
    base["current"] = {"speed": 0.21, "direction": 90.0}
    base["wave"] = {"theory": "airy", "height": 3.0, "period": 8.5, "direction": 90.0}
    T = 2.0 if quick else 20.0
    name = f"{CASC_LABEL}, waves H 3 m T 8.5 s + 0.21 m/s, {T:g} s"
    ref = run(base, T, 0.1, {"method": "sdirk", "rtol": 1e-5, "atol": 1e-7}, budget=5000)
    rows.append({"problem": name, "fidelity": "rigid", "solver": "sdirk", "setting": "rtol 1e-05 (reference)",
                 "comm": 0.1, "cpu": ref["cpu"], "rtf": ref["rtf"], "init": ref["cpu_init"], "n": ref["n"],
                 "counters": ref["counters"], "linsolve": ref["linear_solver"], "peak": 0.0, "rms": 0.0, "pos": 0.0})
    for fid, method, opts, comm in [("rigid", "sdirk", {"rtol": 1e-2, "atol": 1e-3}, 0.1),
                                    ("rigid", "sdirk", {"rtol": 1e-2, "atol": 1e-3}, 1.0),
                                    ("rigid", "sdirk", {"rtol": 1e-3, "atol": 1e-5, "newton_refresh": 0}, 0.1),
                                    ("rigid", "sdirk", {"rtol": 1e-3, "atol": 1e-5}, 0.1),
                                    ("rigid", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1),
                                    ("rigid", "sdirk", {"rtol": 1e-3, "atol": 1e-3}, 1.0),
                                    ("point", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1),
                                    ("lumped", "sdirk", {"rtol": 1e-4, "atol": 1e-6}, 0.1),
                                    ("lumped", "sdirk", {"rtol": 1e-3, "atol": 1e-5}, 0.1)]:
        add(rows, name, base, fid, method, opts, comm, T, ref, budget=3000)
    # block models (errors = model difference from the paper's rule, not numerical error)
    coulomb = copy.deepcopy(base)
    for g in coulomb["block"]:
        g["model"] = "coulomb"
    add(rows, name, coulomb, "rigid", "sdirk", {"rtol": 1e-2, "atol": 1e-3}, 0.1, T, ref, budget=3000,
        label="rigid, Coulomb blocks")
    no_blocks = copy.deepcopy(base)
    no_blocks.pop("block")
    add(rows, name, no_blocks, "rigid", "sdirk", {"rtol": 1e-2, "atol": 1e-3}, 0.1, T, ref, budget=3000,
        label="rigid, no blocks")
    # blocks that lift off once slipped (model "lift"): numerical errors against their own
    # tight reference; the reference's difference from the paper's rule is a model difference
    lift = copy.deepcopy(base)
    for g in lift["block"]:
        g["model"] = "lift"
    name_l = name.replace(", waves", ", lift-off blocks, waves")
    ref_l = run(lift, T, 0.1, {"method": "sdirk", "rtol": 1e-5, "atol": 1e-7}, budget=5000)
    rows.append({"problem": name_l, "fidelity": "rigid", "solver": "sdirk", "setting": "rtol 1e-05 (reference)",
                 "comm": 0.1, "cpu": ref_l["cpu"], "rtf": ref_l["rtf"], "init": ref_l["cpu_init"], "n": ref_l["n"],
                 "counters": ref_l["counters"], "linsolve": ref_l["linear_solver"], "peak": 0.0, "rms": 0.0, "pos": 0.0})
    e = errors(ref_l, ref)
    rows.append({"problem": name_l, "fidelity": "rigid, lift-off vs paper rule", "solver": "sdirk",
                 "setting": "rtol 1e-05 (model difference)", "comm": 0.1, "cpu": ref_l["cpu"], "rtf": ref_l["rtf"],
                 "init": ref_l["cpu_init"], "n": ref_l["n"], "counters": ref_l["counters"],
                 "linsolve": ref_l["linear_solver"], **e})
    for opts in ({"rtol": 1e-2, "atol": 1e-3}, {"rtol": 1e-3, "atol": 1e-5}):
        add(rows, name_l, lift, "rigid", "sdirk", opts, 0.1, T, ref_l, budget=3000)
    # explicit baseline: stability-limited, a short sample gives its real-time factor
    add(rows, name, base, "rigid", "rk45", {"rtol": 1e-4, "atol": 1e-6}, 0.05, 0.2, ref, budget=600)


def static_check(rows, quick):
    """Cascapedia-like static equilibrium in 0.21 m/s current vs the dynamic steady state."""
    base = raw_scene("casc_like")
    base["current"] = {"speed": 0.21, "direction": 90.0}
    res = {}
    for fid in ("rigid", "point", "lumped"):
        s = make_system(scene_from_dict(with_fidelity(base, fid)))
        c0 = time.process_time()
        x_static, st = static_equilibrium(s, 0.0, s.initial_state())   # as Simulator.initialize
        cpu = time.process_time() - c0
        slipped = s.structure.blocks.slipped
        slipped_static = int(slipped.sum())
        T_static = compute_outputs(s, x_static, 0.0)["anchor[1].tension"]
        # dynamic run from the static state: it must stay there (the static state is a steady
        # state of the dynamic model, blocks not slipped); the drift over 30 s is the check
        sol = make_solver("sdirk", s, 0.0, x_static, rtol=1e-4, atol=1e-6, max_step=5.0)
        c1 = time.process_time()
        sol.advance(30.0)
        T_dyn = compute_outputs(s, sol.x, sol.t)["anchor[1].tension"]
        res[fid] = {"static_cpu": cpu, "converged": bool(st.converged), "iterations": st.iterations,
                    "T_static": T_static, "T_dynamic": T_dyn, "slipped": f"{slipped_static} -> {int(slipped.sum())}",
                    "rel_diff": abs(T_static - T_dyn) / T_dyn, "dyn_cpu": time.process_time() - c1,
                    "dyn_steps": sol.naccepted}
        print("static", fid, res[fid], flush=True)
    rows.append({"static": res})


def case_net(rows, quick):
    base = raw_scene("net_20x20")
    T = 5.0 if quick else 10.0
    for wave in ({"theory": "none"}, {"theory": "airy", "height": 2.0, "period": 6.0}):
        b = copy.deepcopy(base)
        b["wave"] = wave
        sol0 = dict(b.get("solver", {}))
        name = f"net 20x20, {'waves H 2 m T 6 s + ' if wave['theory'] != 'none' else ''}current, {T:g} s"
        ref = run(b, T, 0.1, {**sol0, "rtol": 1e-6, "atol": 1e-8, "max_step": 0.05}, budget=3000)
        for opts, comm in (({**sol0}, 0.1), ({**sol0, "rtol": 1e-3, "atol": 1e-5}, 0.1),
                           ({**sol0, "max_step": 1.0}, 0.1), ({**sol0, "max_step": 1.0}, 1.0),
                           ({**sol0, "rtol": 1e-2, "atol": 1e-4, "max_step": 1.0}, 0.1),
                           ({**sol0, "rtol": 1e-2, "atol": 1e-4, "max_step": 1.0}, 1.0)):
            method = opts.pop("method", "sdirk")
            add(rows, name, b, "-", method, opts, comm, T, ref, budget=2000)


def case_fmu_overhead(rows, quick):
    """Simulator.advance (what the FMU's doStep calls) vs the bare solver, 0.1 s steps."""
    base = raw_scene("test_problem")
    base["wave"] = {"theory": "airy", "height": 1.0, "period": 5.0}
    d = copy.deepcopy(base); d["solver"] = {"method": "sdirk", "rtol": 1e-4, "atol": 1e-6}
    sim = Simulator(scene_from_dict(d)); sim.initialize(0.0)
    x0 = sim.x.copy()
    c0 = time.process_time()
    for i in range(200):
        sim.advance(0.1 * i, 0.1)
    c_sim = time.process_time() - c0
    s = make_system(scene_from_dict(d))
    sol = make_solver("sdirk", s, 0.0, x0, rtol=1e-4, atol=1e-6, max_step=1.0)
    c0 = time.process_time()
    for i in range(200):
        sol.advance(0.1 * (i + 1))
    c_bare = time.process_time() - c0
    rows.append({"fmu_overhead": {"simulator_cpu": c_sim, "bare_cpu": c_bare, "ratio": c_sim / c_bare,
                                  "note": "Simulator (outputs every step) vs solver.advance; fmpy not run"}})
    print(rows[-1], flush=True)


CASES = {"test_problem": case_test_problem, "static": static_check,
         "fmu": case_fmu_overhead, "net": case_net, "cascapedia": case_cascapedia}


# --------------------------------------------------------------------------------------- report
def fmt(v, f="{:.2e}"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f.format(v)


def write_report(rows: list, started: str, total_cpu: float) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    runs = [r for r in rows if "problem" in r]
    lines = ["# Speed against error (issue 4)", "",
             f"Generated by `benchmarks/run_all.py` ({started}). Machine: {machine()}.", "",
             "CPU = process CPU seconds in `Simulator.advance` (FMU doStep path, FMI excluded); "
             "RTF = simulated s / CPU s. Errors against the tight-tolerance reference of the same "
             "scene (first row of each problem or rk45 rtol 1e-9): relative error of the peak "
             "anchor tension, RMS error of the anchor-tension series / its RMS, max node-position "
             "error [m] at the communication points. Fidelity rows are compared with the "
             "rigid-body reference.", "",
             "| problem | fidelity | solver | setting | comm [s] | states | CPU [s] | RTF | peak T err | RMS T err | pos err [m] | steps (rej) | f evals | J | LU | linear solver |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        if "failed" in r:
            lines.append(f"| {r['problem']} | {r['fidelity']} | {r['solver']} | {r['setting']} | {r['comm']:g} | | | | | | | failed: {r['failed']} | | | | |")
            continue
        c = r["counters"]
        lines.append(f"| {r['problem']} | {r['fidelity']} | {r['solver']} | {r['setting']} | {r['comm']:g} | {r['n']} | "
                     f"{r['cpu']:.2f} | {r['rtf']:.3g} | {fmt(r.get('peak'))} | {fmt(r.get('rms'))} | "
                     f"{fmt(r.get('pos'), '{:.2e}')} | {c['naccepted']} ({c['nrejected']}) | {c['nfev']} | "
                     f"{c['njev']} | {c['nlu']} | {r['linsolve']} |")
    for r in rows:
        if "static" in r:
            lines += ["", f"## {CASC_LABEL}: static equilibrium in 0.21 m/s current", "",
                      "Dynamic: sdirk rtol 1e-4 started at the static state, 30 s later.", "",
                      "| fidelity | static CPU [s] | iterations | converged | blocks slipped | anchor T static [N] | dynamic after 30 s [N] | diff | dynamic CPU [s] (steps) |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for fid, s in r["static"].items():
                lines.append(f"| {fid} | {s['static_cpu']:.2f} | {s['iterations']} | {s['converged']} | {s.get('slipped', '-')} | {s['T_static']:.2f} | "
                             f"{s['T_dynamic']:.2f} | {s['rel_diff'] * 100:.4f} % | {s['dyn_cpu']:.1f} ({s['dyn_steps']}) |")
        if "fmu_overhead" in r:
            o = r["fmu_overhead"]
            lines += ["", "## Host overhead", "", f"Simulator.advance with outputs, 0.1 s steps, test problem in waves: "
                      f"{o['simulator_cpu']:.2f} s vs bare solver {o['bare_cpu']:.2f} s: ratio **{o['ratio']:.2f}** ({o['note']})."]
    lines += ["", "Cost against the number of nodes: `scaling.md` (benchmarks/scaling.py); Jacobian "
              "assembly cost: `jacobian_cost.md`; FMU overhead through fmpy: `fmu_overhead.md`; "
              "MoorDyn side by side: `moordyn.md`.", "",
              f"Total benchmark CPU: {total_cpu:.0f} s.", "", "See benchmarks/README.md for the analysis."]
    (OUT / "speed_vs_error.md").write_text("\n".join(lines) + "\n")
    js = json.loads(json.dumps(rows, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))
    (OUT / "results.json").write_text(json.dumps(js, indent=1))
    plot(runs)


def plot(runs: list) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(13, 6))
    probs = sorted({r["problem"] for r in runs})
    markers = {"rk45": "s", "sdirk": "o"}
    colors = {"rigid": "C0", "point": "C1", "lumped": "C2", "-": "C3"}
    for pi, p in enumerate(probs):
        for r in runs:
            if r["problem"] != p or "failed" in r or not r.get("peak"):
                continue
            ax.loglog(r["cpu"], max(r["peak"], 1e-8), markers.get(r["solver"], "^"), color=colors.get(r["fidelity"], "k"),
                      mfc="none" if pi % 2 else None, ms=7)
            ax.annotate(f"{pi + 1}", (r["cpu"], max(r["peak"], 1e-8)), fontsize=7)
    ax.set_xlabel("CPU time [s]")
    ax.set_ylabel("relative error of the peak anchor tension")
    ax.set_title("Speed against error (numbers: problem index in the legend)")
    from matplotlib.lines import Line2D
    h = [Line2D([], [], marker=m, ls="", color="k", label=k) for k, m in markers.items()]
    h += [Line2D([], [], marker="o", ls="", color=c, label=f"fidelity {k}") for k, c in colors.items()]
    h += [Line2D([], [], ls="", label=f"{i + 1}: {p[:60]}") for i, p in enumerate(probs)]
    ax.legend(handles=h, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "speed_vs_error.png", dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter simulated times")
    ap.add_argument("--only", nargs="*", default=None, choices=list(CASES))
    ap.add_argument("--merge", action="store_true", help="keep the other cases of results.json")
    a = ap.parse_args()
    started = time.strftime("%Y-%m-%d %H:%M") + " git " + subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    rows: list = []
    c0 = time.process_time()
    if a.merge and (OUT / "results.json").exists():
        rows = [r for r in json.loads((OUT / "results.json").read_text())
                if r.get("case") not in set(a.only or CASES)]
    for name in (a.only or list(CASES)):
        n0 = len(rows)
        try:
            CASES[name](rows, a.quick)
        except Exception as exc:
            rows.append({"problem": name, "fidelity": "-", "solver": "-", "setting": "-", "comm": 0.0,
                         "failed": f"{type(exc).__name__}: {exc}"[:160]})
            print("FAILED", name, exc, flush=True)
        for r in rows[n0:]:
            r["case"] = name
        write_report(rows, started, time.process_time() - c0)   # partial results survive
    print((OUT / "speed_vs_error.md").read_text())


if __name__ == "__main__":
    main()
