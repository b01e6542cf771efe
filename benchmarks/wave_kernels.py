"""The wave kernels on two lanes (SSE2, any x86-64) against four (AVX2, where the CPU has it),
and an irregular sea's sums in double against single precision (``wave.precision``: eight float
lanes on AVX2, four on SSE2), side by side in one process (``model.compiled.*.vector_isa``
switches a module's kernels; the builds agree to round-off, single to double within 1e-6,
``tests/test_compiled_waves.py``). Writes ``results/wave_kernels.md``.

    .venv/bin/python benchmarks/wave_kernels.py [--repeats 5] [--storm 60] [--regular 100]

At Cascapedia's 321 fluid points (the main-line nodes and buoys, the sock centres) of a state
in its current: the kinematics of the issue's Stokes-2 wave (H 3 m, T 8.5 s, 67.5 deg) and of
the design storm's JONSWAP sea (Hs 3 m, Tp 8.5 s, gamma 3.3, 67.5 deg, 200 components,
``examples/design_storm.py``, ramped in over its first 30 s), per call; the whole f (``System.fun``,
the one-kernel f) in each; then whole runs, the kernels alternating: the design storm's sea for
``--storm`` s (the scene's sdirk rtol 1e-3, 0.5 s communication steps, as
``examples/design_storm.py``) in double and in single precision, and the Stokes-2 wave for
``--regular`` s (rtol 1e-2, 0.1 s steps, the targets' case). Process CPU, best of ``--repeats``;
the step counts are reported (equal across the builds of one precision; single precision's
round-off moves a few step decisions).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "examples"))

from common import machine, per_call_us  # noqa: E402
from design_storm import SEA  # noqa: E402
from model import compiled  # noqa: E402
from model.scene import scene_from_dict  # noqa: E402
from model.scene.loader import SCENE_DIR  # noqa: E402
from model.simulator import Simulator  # noqa: E402

STOKES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
STORM = {**SEA, "seed": 1}    # the sea of examples/design_storm.py, its first seed
ISAS = ("base", "avx2")


def simulator(wave: dict, solver: dict | None = None) -> Simulator:
    d = tomllib.loads((SCENE_DIR / "cascapedia.toml").read_text())
    d["wave"] = dict(wave)
    if solver:
        d.setdefault("solver", {}).update(solver)
    return Simulator(scene_from_dict(d))


def use(isa: str) -> None:
    for module in (compiled.waves, compiled.explicit):
        if module.vector_isa(isa) != isa:
            raise SystemExit(f"the CPU cannot run the {isa} kernels")


def per_call(repeats: int) -> list[str]:
    rows = []
    for label, wave, prec in (("Stokes-2 H 3 m, T 8.5 s", STOKES, "double"),
                              ("JONSWAP Hs 3 m, 200 components", STORM, "double"),
                              ("JONSWAP Hs 3 m, 200 components", {**STORM, "precision": "single"}, "single")):
        sim = simulator(wave)
        sim.initialize()
        s, x, t = sim.system, sim.solver.x.copy(), 40.0
        lay = s.layout
        pts = np.vstack((x[lay.s_pos].reshape(-1, 3), x[lay.s_rb].reshape(-1, 3)))
        w = s.wave
        w.use_compiled(True)
        cur = np.array([0.0, 0.21, 0.0])
        out = {}
        for _ in range(2):                  # the two kernels alternating, best of both rounds
            for isa in ISAS:
                use(isa)
                k = per_call_us(lambda: w.fluid_kinematics(pts, t, cur, True), 200, repeats)
                f = per_call_us(lambda: s.fun(t, x), 200, repeats)
                out[isa] = min(out.get(isa, (np.inf, np.inf)), (k, f))
        (kb, fb), (ka, fa) = out["base"], out["avx2"]
        rows.append(f"| {label} | {prec} | {len(pts)} | {kb:.1f} | {ka:.1f} | {kb / ka:.2f} | {fb:.1f} | "
                    f"{fa:.1f} | {fb / fa:.2f} |")
    return rows


def runs(storm: float, regular: float, repeats: int) -> tuple[list[str], dict]:
    rows, avx2 = [], {}
    for label, wave, solver, T, comm in (
            (f"design-storm sea, rtol 1e-3 (the scene's), {storm:g} s, 0.5 s steps", STORM, None, storm, 0.5),
            (f"the same, wave.precision = \"single\"", {**STORM, "precision": "single"}, None, storm, 0.5),
            (f"Stokes-2, rtol 1e-2, {regular:g} s, 0.1 s steps", STOKES, {"rtol": 1e-2, "atol": 1e-3},
             regular, 0.1)):
        best, counts = {}, {}
        for _ in range(repeats):
            for isa in ISAS:
                use(isa)
                sim = simulator(wave, solver)
                sim.initialize()
                c0 = time.process_time()
                for k in range(int(round(T / comm))):
                    sim.advance(k * comm, comm)
                cpu = time.process_time() - c0
                best[isa] = min(best.get(isa, np.inf), cpu)
                sol = sim.solver
                counts[isa] = (sol.nfev, sol.njev, sol.naccepted, sol.nrejected)
        same = counts["base"] == counts["avx2"]
        f, j, acc, rej = counts["avx2"]
        avx2[label] = (best["avx2"], f)
        rows.append(f"| {label} | {best['base']:.2f} | {best['avx2']:.2f} | {best['base'] / best['avx2']:.2f} | "
                    f"{T / best['base']:.1f} | {T / best['avx2']:.1f} | {acc} ({rej}), {f} f, {j} J"
                    f"{'' if same else ' (counts differ between the builds)'} |")
    return rows, avx2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--storm", type=float, default=60.0,
                    help="simulated seconds in the design-storm sea (its first 30 s ramp the sea in)")
    ap.add_argument("--regular", type=float, default=100.0, help="simulated seconds in the Stokes-2 wave")
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" / "results" / "wave_kernels.md"))
    a = ap.parse_args()
    if compiled.waves is None:
        raise SystemExit("the compiled kernels are not built (make)")
    load0 = os.getloadavg()
    calls = per_call(a.repeats)
    whole, avx2 = runs(a.storm, a.regular, a.repeats)
    use("avx2")
    load1 = os.getloadavg()
    (t_d, f_d), (t_s, f_s) = list(avx2.values())[:2]
    text = f"""# Wave kernels: two lanes (SSE2) against four (AVX2); double against single precision

Generated by `benchmarks/wave_kernels.py` ({time.strftime('%Y-%m-%d %H:%M')}). Machine: {machine()}; load average {load0[0]:.2f} / {load1[0]:.2f} at start / end (shared machine: compare the ratios).

Both builds come from `model/compiled/wave_kernels.h` and agree to round-off (the AVX2
build's fused multiply-adds); the CPU decides which runs (AVX2 here). An irregular sea's sums in
single precision (`wave.precision = "single"`: eight float lanes on AVX2, four on SSE2, the
phases reduced in double) are within 1e-6 of the double ones. Process CPU, best of {a.repeats}, the kernels alternating.

Per call at Cascapedia's fluid points (a state in its current, t = 40 s) [us]: the kinematics
(`Wave.fluid_kinematics`, velocity, acceleration and elevation with the current) and the whole
one-kernel f (`System.fun`).

| wave | precision | points | kinematics SSE2 | AVX2 | ratio | f SSE2 | AVX2 | ratio |
|---|---|---:|---:|---:|---:|---:|---:|---:|
{chr(10).join(calls)}

Whole runs of Cascapedia (solver, outputs included), CPU [s] and real-time factor:

| run | SSE2 [s] | AVX2 [s] | ratio | RTF SSE2 | RTF AVX2 | steps (rejected), f, J |
|---|---:|---:|---:|---:|---:|---|
{chr(10).join(whole)}

Single against double precision in the storm's sea on AVX2: {t_d / t_s:.2f}x the run, {t_d / f_d * 1e6:.0f} against {t_s / f_s * 1e6:.0f} us per f (the whole step's cost over its f count). What it does to the tensions: `results/storm_tolerance.md`.
"""
    Path(a.output).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
