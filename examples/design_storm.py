"""A design storm: the Cascapedia longline and the surface longline in a JONSWAP sea with current.

    .venv/bin/python examples/design_storm.py [--duration 10800] [--seeds 3] [--step 0.5]
                                              [--scenes cascapedia surface_longline] [--out DIR]
                                              [--rtol R --atol A] [--precision single]
                                              [--reuse-phase 0.01]

Sea state: JONSWAP Hs 3 m, Tp 8.5 s, gamma 3.3, long-crested from 67.5 deg (the paper's wave
heading), ramped in over 30 s, with each scene's own current (Cascapedia 0.21 m/s along +y, the
surface longline 0.1 m/s). Each seed is one realisation of the sea (``wave.seed``); the anchor
tensions are recorded every ``--step`` after a 60 s transient. Per scene and anchor it prints
the largest tension of each seed, the Gumbel fit (method of moments) to those maxima, and the
most probable maximum (MPM) and 90 % value of a 3-hour storm: with runs shorter than 3 h the
per-seed maxima are maxima of one window and the 3-hour MPM is mu + beta ln(3 h / window)
(independent, identically distributed windows of a stationary sea; ``sweep.stats``). At least
two seeds are needed for the fit. Writes ``DIR/<scene>_storm.png``: the first seed's anchor
tensions, and the per-seed maxima against the fitted Gumbel.

The 3-hour storm is long: the run times per simulated hour are in the README (Design storms).
``--rtol`` / ``--atol`` set sdirk's tolerances (default: each scene's own): in this sea, on
Cascapedia, rtol 1e-2 with atol 1e-3 is 3.3x faster than the scene's 1e-3 and within 0.11 % of
a tight reference's peak anchor tension (``benchmarks/results/storm_tolerance.md``).
``--precision single`` sums the sea's kinematics in float32 (``wave.precision``), ``--reuse-phase``
lets a solver stage's Newton iterations share them (``wave.reuse_phase`` [rad]); both measured there too.
"""
from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from model.errors import SceneError  # noqa: E402
from model.scene import scene_from_dict  # noqa: E402
from model.scene.loader import SCENE_DIR  # noqa: E402
from model.simulator import Simulator  # noqa: E402
from sweep.stats import gumbel_moments, gumbel_quantile, mpm  # noqa: E402

SEA = {"theory": "jonswap", "Hs": 3.0, "Tp": 8.5, "gamma": 3.3, "direction": 67.5, "ramp_time": 30.0}
TRANSIENT = 60.0          # [s] left out of the statistics: the ramp and the start-up
STORM = 3 * 3600.0        # [s] the design storm's duration


def simulator(scene: str, seed: int, solver: dict | None = None, precision: str | None = None,
              reuse_phase: float | None = None) -> Simulator:
    """The scene in the storm's sea (realisation ``seed``), ``solver`` entries over its own;
    ``precision``, ``reuse_phase``: the sea's ``wave.precision`` and ``wave.reuse_phase`` (None:
    the defaults, double and 0)."""
    d = tomllib.loads((SCENE_DIR / f"{scene}.toml").read_text())
    d["wave"] = {**SEA, "seed": seed}
    if precision is not None:
        d["wave"]["precision"] = precision
    if reuse_phase is not None:
        d["wave"]["reuse_phase"] = reuse_phase
    d.setdefault("solver", {}).update(solver or {})
    return Simulator(scene_from_dict(d))


def run(scene: str, seed: int, duration: float, step: float, progress: bool,
        solver: dict | None = None, precision: str | None = None,
        reuse_phase: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(times [s], anchor tensions (n, 2) [N], CPU seconds) of one seed."""
    sim = simulator(scene, seed, solver, precision, reuse_phase)
    c0 = time.process_time()
    sim.initialize()
    n = int(round(duration / step))
    t, rows = np.arange(n + 1) * step, [[sim.get("anchor[1].tension"), sim.get("anchor[2].tension")]]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=duration, unit="s", desc=f"{scene} seed {seed}", delay=2.0,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}<{remaining}]")
    for k in range(n):
        sim.advance(k * step, step)
        rows.append([sim.get("anchor[1].tension"), sim.get("anchor[2].tension")])
        if bar is not None:
            bar.update(step)
    if bar is not None:
        bar.close()
    return t, np.array(rows), time.process_time() - c0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=STORM, help="simulated time per seed [s]")
    ap.add_argument("--seeds", type=int, default=3, help="realisations of the sea (>= 2 for the fit)")
    ap.add_argument("--step", type=float, default=0.5, help="communication step [s]")
    ap.add_argument("--scenes", nargs="+", default=["cascapedia", "surface_longline"])
    ap.add_argument("--out", type=Path, default=REPO / "build" / "design_storm")
    ap.add_argument("--transient", type=float, default=TRANSIENT, help="start left out of the statistics [s]")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--rtol", type=float, help="sdirk's relative tolerance (default: the scene's)")
    ap.add_argument("--atol", type=float, help="sdirk's absolute tolerance (default: the scene's)")
    ap.add_argument("--precision", help="the sea's wave.precision: double (the default) or single "
                    "(float32 kinematics sums, ~1.5x faster in this sea; benchmarks/results/storm_tolerance.md)")
    ap.add_argument("--reuse-phase", type=float, help="the sea's wave.reuse_phase [rad]: a solver stage's "
                    "Newton iterations share the kinematics within this phase bound (default 0: never; "
                    "benchmarks/results/storm_tolerance.md)")
    a = ap.parse_args(argv)
    solver = {k: v for k, v in (("rtol", a.rtol), ("atol", a.atol)) if v is not None}
    try:                    # a tolerance or precision the scene refuses: its message, before any run
        for scene in a.scenes:
            simulator(scene, 1, solver, a.precision, a.reuse_phase)
    except SceneError as e:
        ap.error(str(e))
    if a.duration <= a.transient + a.step:
        ap.error(f"--duration must exceed the {a.transient:g} s transient")
    if a.seeds < 2:
        ap.error("--seeds must be >= 2 (a Gumbel fit to the per-seed maxima)")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    a.out.mkdir(parents=True, exist_ok=True)
    window = a.duration - a.transient
    case = (f"JONSWAP Hs {SEA['Hs']:g} m, Tp {SEA['Tp']:g} s, gamma {SEA['gamma']:g}, "
            f"{SEA['direction']:g} deg, with the scene's current")
    tol = "".join(f", {k} {v:g}" for k, v in solver.items()) + (f", {a.precision} precision" if a.precision else "") \
        + (f", reuse_phase {a.reuse_phase:g}" if a.reuse_phase else "")
    print(f"{case}; {a.seeds} seeds x {a.duration:g} s (statistics after {a.transient:g} s){tol}")
    for scene in a.scenes:
        maxima, cpu, first = [], 0.0, None
        for seed in range(1, a.seeds + 1):
            t, T, c = run(scene, seed, a.duration, a.step, not a.no_progress, solver, a.precision,
                          a.reuse_phase)
            cpu += c
            keep = t >= a.transient
            maxima.append(T[keep].max(axis=0))
            first = first or (t, T)
        maxima = np.array(maxima)
        print(f"\n{scene}: {cpu:.0f} s CPU for {a.seeds * a.duration:g} s simulated "
              f"(real-time factor {a.seeds * a.duration / cpu:.2f})")
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
        for i, style in ((0, dict(color="tab:blue", ls="-")), (1, dict(color="tab:red", ls="--"))):
            mu, beta = gumbel_moments(maxima[:, i])
            n = STORM / window
            m3, p90 = mpm(mu, beta, n), gumbel_quantile(mu + beta * np.log(n), beta, 0.9)
            print(f"  anchor {i + 1}: per-seed maxima {', '.join(f'{v / 1e3:.2f}' for v in maxima[:, i])} kN; "
                  f"Gumbel mu {mu / 1e3:.2f} kN, beta {beta / 1e3:.3f} kN; 3-hour MPM {m3 / 1e3:.2f} kN, "
                  f"90 % value {p90 / 1e3:.2f} kN")
            ax[0].plot(first[0], first[1][:, i] / 1e3, lw=0.8, label=f"anchor {i + 1}", **style)
            x = np.sort(maxima[:, i])
            ax[1].plot(x / 1e3, (np.arange(1, len(x) + 1) - 0.44) / (len(x) + 0.12), "o",
                       color=style["color"], label=f"anchor {i + 1}: per-seed maxima (Gringorten)")
            grid = np.linspace(x.min() - 3 * beta, x.max() + 3 * beta, 200)
            ax[1].plot(grid / 1e3, np.exp(-np.exp(-(grid - mu) / beta)), **style,
                       label=f"anchor {i + 1}: Gumbel fit, 3-h MPM {m3 / 1e3:.2f} kN")
        ax[0].axvline(a.transient, color="0.6", lw=0.8)
        ax[0].set(xlabel="t [s]", ylabel="anchor tension [kN]", title=f"{scene}, seed 1")
        ax[1].set(xlabel="maximum anchor tension per seed [kN]", ylabel="non-exceedance probability",
                  title=f"{a.seeds} seeds x {window:g} s windows")
        for x_ in ax:
            x_.grid(alpha=0.3)
            x_.legend(fontsize=8)
        fig.suptitle(f"{scene}: {case}")
        fig.savefig(a.out / f"{scene}_storm.png", dpi=110)
        plt.close(fig)
    print(f"\nwrote {a.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
