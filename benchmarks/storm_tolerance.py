"""Speed against error in the design storm's sea: Cascapedia in JONSWAP at sdirk's tolerances,
against a tight reference of the same model. Writes ``results/storm_tolerance.md``.

    .venv/bin/python benchmarks/storm_tolerance.py [--duration 100] [--seed 1] [--repeats 2]

The sea of ``examples/design_storm.py`` (JONSWAP Hs 3 m, Tp 8.5 s, gamma 3.3, 67.5 deg, 200
components, ramped in over 30 s, the scene's 0.21 m/s current), 0.5 s communication steps as
there. Each setting records both anchor tensions every step; error = the largest |difference|
of each anchor's series after the ramp, and of its peak, against the reference (sdirk rtol
1e-5, atol 1e-7, the sums in double), relative to the reference's peak, the worse anchor. The
settings: three tolerances in double, two in single precision (``wave.precision``), and rtol 1e-3
and 1e-2 in single precision with the kinematics shared by a stage's Newton iterations
(``wave.reuse_phase`` 1e-3 to 0.1 rad). Process CPU of the ``advance`` loop (static solve
excluded), best of ``--repeats``; the reference runs once.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "examples"))

from common import machine  # noqa: E402
from design_storm import SEA, simulator  # noqa: E402  (the example's own sea, one source)
from model import compiled  # noqa: E402
COMM = 0.5
RAMP = SEA["ramp_time"]
REFERENCE = {"rtol": 1e-5, "atol": 1e-7}
RTOL2 = {"rtol": 1e-2, "atol": 1e-3}
# (label, solver, wave.precision, wave.reuse_phase): the sea's sums in double (the default) or
# single, its kinematics evaluated at every f (0, the default) or shared within a phase bound
SETTINGS = [("rtol 1e-3 (the scene's)", {}, "double", 0.0), ("rtol 1e-2", RTOL2, "double", 0.0),
            ("rtol 0.1, max_step 0.1", {"rtol": 0.1, "atol": 1e-2, "max_step": 0.1}, "double", 0.0),
            ("rtol 1e-3, single precision", {}, "single", 0.0),
            ("rtol 1e-2, single precision", RTOL2, "single", 0.0)] + [
            (f"rtol 1e-3, single precision, reuse_phase {p:g}", {}, "single", p) for p in (1e-3, 1e-2)] + [
            (f"rtol 1e-2, single precision, reuse_phase {p:g}", RTOL2, "single", p) for p in (1e-3, 1e-2, 3e-2, 0.1)]


def run(seed: int, duration: float, solver: dict, precision: str = "double", reuse_phase: float = 0.0) -> dict:
    sim = simulator("cascapedia", seed, solver, precision, reuse_phase or None)
    sim.initialize()
    n = int(round(duration / COMM))
    rows = np.empty((n + 1, 2))
    rows[0] = sim.get("anchor[1].tension"), sim.get("anchor[2].tension")
    c0 = time.process_time()
    for k in range(n):
        sim.advance(k * COMM, COMM)
        rows[k + 1] = sim.get("anchor[1].tension"), sim.get("anchor[2].tension")
    cpu = time.process_time() - c0
    s = sim.solver
    return {"cpu": cpu, "T": rows, "counts": (s.naccepted, s.nrejected, s.nfev, s.njev),
            "kinematics": sim.system.kinematics_counts, "k_max": sim.system.wave.k_max}


def errors(r: dict, ref: dict, first: int) -> tuple[float, float]:
    """(series error, peak error) after the ramp, relative to the reference's peak, worse anchor."""
    a, b = r["T"][first:], ref["T"][first:]
    peak = np.abs(b).max(axis=0)
    series = (np.abs(a - b).max(axis=0) / peak).max()
    peaks = (np.abs(a.max(axis=0) - b.max(axis=0)) / peak).max()
    return float(series), float(peaks)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=100.0, help="simulated seconds (the first 30 ramp the sea in)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" / "results" / "storm_tolerance.md"))
    a = ap.parse_args()
    if not a.duration > RAMP + COMM:
        ap.error(f"--duration {a.duration:g}: more than the {RAMP:g} s ramp and one {COMM:g} s step")
    load0 = os.getloadavg()
    ref = run(a.seed, a.duration, REFERENCE)
    ref_kmax = ref["k_max"]
    first = int(round(RAMP / COMM))
    rows, done = [], {}
    for label, solver, precision, reuse in SETTINGS:
        best = min((run(a.seed, a.duration, solver, precision, reuse) for _ in range(a.repeats)),
                   key=lambda r: r["cpu"])
        done[label] = (solver, precision, reuse, best)
        series, peak = errors(best, ref, first)
        acc, rej, f, j = best["counts"]
        n_kin, n_reused = best["kinematics"]
        rows.append(f"| {label} | {best['cpu']:.2f} | {a.duration / best['cpu']:.1f} | {peak:.1e} | {series:.1e} | "
                    f"{acc} ({rej}) | {f} | {j} | {n_reused / max(n_kin + n_reused, 1):.0%} |")
        print(rows[-1], flush=True)
    # single against double precision at the same tolerance: the tensions' difference, the speed
    pairs = []
    for label, (solver, precision, reuse, r) in done.items():
        if precision != "single" or reuse:
            continue
        d_label, (_, _, _, d) = next((k, v) for k, v in done.items() if v[0] == solver and v[1] == "double")
        diff = (np.abs(r["T"][first:] - d["T"][first:]).max(axis=0) / np.abs(ref["T"][first:]).max(axis=0)).max()
        pairs.append(f"- {d_label.split(' (')[0]}: single {d['cpu'] / r['cpu']:.2f}x the speed of double, "
                     f"{'the same' if r['counts'] == d['counts'] else 'other'} steps, anchor tensions "
                     f"within {diff:.1e} of double (relative to the reference's peak).")
    # the kinematics shared within a stage against the same tolerance and precision without
    reused = []
    for label, (solver, precision, reuse, r) in done.items():
        if not reuse:
            continue
        base_label, (_, _, _, base) = next((k, v) for k, v in done.items()
                                           if v[0] == solver and v[1] == precision and not v[2])
        diff = (np.abs(r["T"][first:] - base["T"][first:]).max(axis=0) / np.abs(ref["T"][first:]).max(axis=0)).max()
        dpeak = (np.abs(r["T"][first:].max(axis=0) - base["T"][first:].max(axis=0))
                 / np.abs(ref["T"][first:]).max(axis=0)).max()
        reused.append(f"- {label}: {base['cpu'] / r['cpu']:.2f}x the speed of {base_label}, "
                      f"{'the same' if r['counts'] == base['counts'] else 'other'} steps, its peak anchor "
                      f"tension within {dpeak:.1e} and its tensions within {diff:.1e} of that run's (relative "
                      f"to the reference's peak).")
    acc, rej, f, j = ref["counts"]
    peak_kN = ref["T"][first:].max() / 1e3
    load1 = os.getloadavg()
    text = f"""# Speed against error in the design storm's sea (Cascapedia)

Generated by `benchmarks/storm_tolerance.py` ({time.strftime('%Y-%m-%d %H:%M')}). Machine: {machine()}; wave kernels {compiled.waves.vector_isa()}; load average {load0[0]:.2f} / {load1[0]:.2f} at start / end (shared machine).

JONSWAP Hs 3 m, Tp 8.5 s, gamma 3.3, 67.5 deg, 200 components, seed {a.seed}, ramped in over {RAMP:g} s, with
the scene's current; {a.duration:g} s at {COMM:g} s communication steps (`examples/design_storm.py`'s
settings). Reference: sdirk rtol 1e-5, atol 1e-7, the sea's sums in double ({ref['cpu']:.0f} s CPU; {acc} steps ({rej} rejected), {f} f, {j}
Jacobians; peak anchor tension {peak_kN:.2f} kN after the ramp). Errors after the ramp, relative to the
reference's peak, the worse of the two anchors: of the peak tension, and the largest of the series.
CPU of the `advance` loop, best of {a.repeats}.

| setting | CPU [s] | RTF | peak-tension error | series error | steps (rejected) | f | J | f reusing the kinematics |
|---|---:|---:|---:|---:|---|---:|---:|---:|
{chr(10).join(rows)}

Single precision (`wave.precision = "single"`) against double at the same tolerance, from the rows above (run one after the other, not alternating: `wave_kernels.md` has the side-by-side ratio):

{chr(10).join(pairs)}

The kinematics shared by the f of one time (`wave.reuse_phase`: a stage's Newton iterations reuse
the sea's velocity, acceleration and elevation at the fluid points while no point has moved more
than reuse_phase / k_max from where they were evaluated, k_max = {ref_kmax:.3f} rad/m the sea's
largest wavenumber, so no component's phase moves by more than reuse_phase), against the same
setting without, from the rows above (one after the other, not alternating):

{chr(10).join(reused)}
"""
    Path(a.output).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
