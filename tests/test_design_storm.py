"""examples/design_storm.py runs, and its 3-hour MPM is the Gumbel fit's, computed here by hand."""
from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_design_storm_example_prints_the_mpm_of_its_own_maxima(tmp_path):
    r = subprocess.run([sys.executable, str(REPO / "examples" / "design_storm.py"), "--scenes", "test_problem",
                        "--duration", "14", "--transient", "4", "--seeds", "2", "--step", "0.5",
                        "--no-progress", "--out", str(tmp_path)],
                       cwd=REPO, capture_output=True, text=True, timeout=600,
                       env={**__import__("os").environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "test_problem_storm.png").stat().st_size > 10_000
    for line in (ln for ln in r.stdout.splitlines() if ln.strip().startswith("anchor")):
        m = [float(v) for v in re.findall(r"maxima ([\d.]+), ([\d.]+) kN", line)[0]]
        mu, beta, mpm = (float(re.search(rf"{k} ([\d.]+) kN", line).group(1)) for k in ("mu", "beta", "MPM"))
        # method of moments by hand on the printed maxima (rounded to 10 N: tolerance 0.02 kN)
        s = abs(m[0] - m[1]) / math.sqrt(2.0)
        beta_h = math.sqrt(6.0) * s / math.pi
        mu_h = 0.5 * (m[0] + m[1]) - 0.5772156649 * beta_h
        assert beta == pytest.approx(beta_h, abs=0.02) and mu == pytest.approx(mu_h, abs=0.02)
        assert mpm == pytest.approx(mu_h + beta_h * math.log(3 * 3600.0 / 10.0), abs=0.05)


def _example():
    """examples/design_storm.py as a module (its ``simulator``)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("design_storm", REPO / "examples" / "design_storm.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    return example


def _refused(*option: str) -> str:
    """The stderr of a short run with ``option``, which the example must refuse (exit 2)."""
    r = subprocess.run([sys.executable, str(REPO / "examples" / "design_storm.py"), "--scenes", "test_problem",
                        "--duration", "6", "--transient", "2", "--seeds", "2", *option, "--no-progress"],
                       cwd=REPO, capture_output=True, text=True, timeout=300,
                       env={**__import__("os").environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"})
    assert r.returncode == 2
    return r.stderr


def test_design_storm_tolerances_reach_the_solver_and_bad_ones_are_refused():
    """``--rtol`` / ``--atol`` go to the scene's solver; one the scene refuses stops the example
    before any run with the scene's message (field, value, accepted range)."""
    example = _example()
    sim = example.simulator("test_problem", 1, {"rtol": 1e-2, "atol": 1e-3})
    sim.initialize()
    assert (sim.solver.rtol, sim.solver.atol) == (1e-2, 1e-3)
    own = example.simulator("test_problem", 1)
    own.initialize()
    assert own.solver.rtol != 1e-2
    assert "solver.rtol = 2.0 is refused: accepted a real number in [1e-12, 0.1]" in _refused("--rtol", "2")


def test_design_storm_precision_reaches_the_sea_and_a_bad_one_is_refused():
    """``--precision`` sets the sea's ``wave.precision``; one the scene refuses stops the example
    before any run with the scene's message."""
    example = _example()
    assert example.simulator("test_problem", 1, None, "single").scene.wave.precision == "single"
    assert example.simulator("test_problem", 1).scene.wave.precision == "double"
    assert "wave.precision = 'half' is refused: accepted one of 'double', 'single'" in \
        _refused("--precision", "half")


def test_design_storm_reuse_phase_reaches_the_sea_and_a_bad_one_is_refused():
    """``--reuse-phase`` sets the sea's ``wave.reuse_phase``; one outside its range stops the
    example before any run with the scene's message."""
    example = _example()
    assert example.simulator("test_problem", 1, None, None, 0.01).scene.wave.reuse_phase == 0.01
    assert example.simulator("test_problem", 1).scene.wave.reuse_phase == 0.0
    assert "wave.reuse_phase = 1.0 is refused: accepted a real number in [0, 0.1]" in \
        _refused("--reuse-phase", "1")
