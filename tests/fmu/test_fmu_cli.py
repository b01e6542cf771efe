"""fmpy's command line can inspect and simulate the FMU (a separate process each time)."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

FMPY = Path(sys.executable).with_name("fmpy")


def test_fmpy_info_lists_units_and_descriptions(test_problem_fmu):
    r = subprocess.run([str(FMPY), "info", str(test_problem_fmu)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "Co-Simulation" in out and "Unit" in out and "Description" in out
    line = next(l for l in out.splitlines() if l.strip().startswith("anchor[1].tension"))
    assert " N " in line + " " and len(line.split()) >= 4  # name, causality, unit, description
    assert "test_problem" in out


def test_fmpy_simulate_cli_runs(test_problem_fmu, tmp_path):
    out = tmp_path / "result.csv"
    r = subprocess.run([str(FMPY), "simulate", str(test_problem_fmu), "--stop-time", "0.5",
                        "--output-variables", "anchor[1].tension", "anchor[2].tension",
                        "--output-file", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = list(csv.reader(out.open()))
    assert rows[0][:3] == ["time", "anchor[1].tension", "anchor[2].tension"]
    assert len(rows) >= 3
    for row in rows[1:]:
        assert all(math.isfinite(float(x)) for x in row)
    assert float(rows[-1][1]) > 0.0


def test_run_fmpy_example_refuses_unknown_start_values(test_problem_fmu):
    """fmpy skips a start value it has no variable for; the example refuses it with the closest names."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
    import run_fmpy
    from fmpy import read_model_description

    md = read_model_description(str(test_problem_fmu))
    with pytest.raises(ValueError) as exc:
        run_fmpy.check_start_values(md, {"current.sped": 0.2, "current.speed": 0.2})
    assert str(exc.value) == ("start value 'current.sped' is not a parameter or input of test_problem; "
                              "did you mean 'current.speed' or 'current.direction'?")
    assert run_fmpy.parse_start_values(md, ["current.speed=0.5", "solver.method = rk45"]) == \
        {"current.speed": 0.5, "solver.method": "rk45"}
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        run_fmpy.parse_start_values(md, ["current.speed"])
    with pytest.raises(ValueError, match="accepted a Real"):
        run_fmpy.parse_start_values(md, ["current.speed=fast"])
    # a known start value is used: a current loads anchor 1 more than still water does
    still = run_fmpy.simulate(str(test_problem_fmu), stop_time=0.1)
    current = run_fmpy.simulate(str(test_problem_fmu), stop_time=0.1, start_values={"current.speed": 0.5})
    assert current["anchor[1].tension"][-1] > still["anchor[1].tension"][-1] + 10.0


def test_wave_precision_is_a_string_parameter_of_the_fmu(test_problem_fmu):
    """``wave.precision`` set through fmpy reaches the sea: a JONSWAP sea summed in single
    precision gives the double run's anchor tensions to float32's 1e-6 (not bit for bit), and a
    bad value is refused (the FMU reports an error: fmpy raises)."""
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(test_problem_fmu))
    var = next(v for v in md.modelVariables if v.name == "wave.precision")
    assert var.type == "String" and var.causality == "parameter" and var.start == "double"
    sea = {"wave.theory": "jonswap", "wave.Hs": 2.0, "wave.Tp": 7.0, "wave.seed": 3}
    runs = {p: simulate_fmu(str(test_problem_fmu), stop_time=3.0, output_interval=0.5,
                            start_values={**sea, "wave.precision": p}, output=["anchor[1].tension"])
            for p in ("double", "single")}
    d, s = (runs[p]["anchor[1].tension"] for p in ("double", "single"))
    assert abs(d).max() > 100.0
    assert 0.0 < abs(s - d).max() <= 1e-6 * abs(d).max()
    with pytest.raises(Exception):
        simulate_fmu(str(test_problem_fmu), stop_time=0.5, start_values={**sea, "wave.precision": "half"})


def test_wave_reuse_phase_is_a_real_parameter_of_the_fmu(test_problem_fmu):
    """``wave.reuse_phase`` is declared with the loader's unit and range (one source: the
    schema's), reaches the sea through fmpy (a JONSWAP run within 1e-3 of the run without, not
    identical), and a value outside the range is refused."""
    from fmpy import read_model_description, simulate_fmu

    from model.scene.schema import WAVE
    md = read_model_description(str(test_problem_fmu))
    var = next(v for v in md.modelVariables if v.name == "wave.reuse_phase")
    field = next(f for f in WAVE.fields if f.name == "reuse_phase")
    assert var.type == "Real" and var.causality == "parameter" and float(var.start) == 0.0
    assert var.unit == "rad" == field.unit
    assert (float(var.min), float(var.max)) == (field.range.lo, field.range.hi) == (0.0, 0.1)
    sea = {"wave.theory": "jonswap", "wave.Hs": 2.0, "wave.Tp": 7.0, "wave.seed": 3}
    runs = {p: simulate_fmu(str(test_problem_fmu), stop_time=3.0, output_interval=0.5,
                            start_values={**sea, "wave.reuse_phase": p}, output=["anchor[1].tension"])
            for p in (0.0, 0.05)}
    a, b = (runs[p]["anchor[1].tension"] for p in (0.0, 0.05))
    assert abs(a).max() > 100.0
    assert 0.0 < abs(b - a).max() <= 1e-3 * abs(a).max()
    with pytest.raises(Exception):
        simulate_fmu(str(test_problem_fmu), stop_time=0.5, start_values={**sea, "wave.reuse_phase": 0.5})
