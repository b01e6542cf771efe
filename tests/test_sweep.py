"""aquamoor sweep: parallel == serial, kill and resume, a failing case, the envelope report,
the statistics columns of a wave sweep against the FMU's own series, the example case files.

The test problem's FMU is built once (``python -m fmu_build`` in a subprocess); one 2-worker
``LocalCluster`` serves the in-process sweeps; the kill/resume test runs the CLI in a
subprocess and stops it with SIGTERM mid-sweep. Cases are short (2 s at 0.5 s steps).
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


from sweep import results as res  # noqa: E402
from sweep.cases import case_id, expand, load_analysis, load_cases  # noqa: E402
from sweep.runner import run_sweep  # noqa: E402
from sweep.stats import check_analysis  # noqa: E402
from sweep.worker import (FmuSource, output_columns, prepare, run_case, settable_types,  # noqa: E402
                          tension_quantities)

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "model" / "scenes" / "test_problem.toml"
DURATION, STEP = 2.0, 0.5
STEEP = {"wave.theory": "airy", "wave.height": 20.0, "wave.period": 3.0}   # H/L = 1.4: refused


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep_fmu") / "test_problem.fmu"
    r = subprocess.run([sys.executable, "-m", "fmu_build", str(SCENE), "-o", str(out)], cwd=REPO, env=_env(),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


TWELVE = """
[product]
"current.speed" = [0.05, 0.1, 0.2]
"current.direction" = [0, 30, 60, 90]
"""


def _outputs_equal(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# ---------------------------------------------------------------- case matrices
def test_case_ids_are_stable_and_typed(fmu):
    _, md, _ = prepare(FmuSource.from_path(fmu))
    types = settable_types(md)
    a = expand({"product": {"current.speed": [0.1], "current.direction": [0]}}, types, 2, 0.5)
    b = expand({"case": [{"current.direction": 0.0, "current.speed": 0.1}]}, types, 2.0, 0.5)
    c = expand({"product": {"current": {"speed": 0.1, "direction": [0]}}}, types, 2.0, 0.5)
    assert a[0].id == b[0].id == c[0].id == case_id({"current.speed": 0.1, "current.direction": 0.0}, 2.0, 0.5)
    assert a[0].inputs["current.direction"] == 0.0 and isinstance(a[0].inputs["current.direction"], float)
    assert expand({"case": [{"current.speed": 0.1}]}, types, 3.0, 0.5)[0].id != \
        expand({"case": [{"current.speed": 0.1}]}, types, 2.0, 0.5)[0].id
    m = expand({"fixed": {"wave.theory": "airy", "wave.period": 6.0},
                "product": {"wave.height": [0.5, 1.0], "wave.direction": [0, 45, 90]},
                "case": [{"wave.height": 0.5, "wave.direction": 0}, {"wave.height": 2.0}]}, types, 2.0, 0.5)
    assert len(m) == 7   # 2 x 3 product + 1 new explicit case (the other duplicates the product)
    assert all(x.inputs["wave.theory"] == "airy" for x in m)
    with pytest.raises(ValueError, match="not a parameter or input"):
        expand({"case": [{"current.speeed": 0.1}]}, types, 2.0, 0.5)
    with pytest.raises(ValueError, match="not a valid Real"):
        expand({"case": [{"current.speed": "fast"}]}, types, 2.0, 0.5)


TYPES = {"current.speed": "Real", "current.direction": "Real", "wave.height": "Real",
         "wave.theory": "String", "mainline.EA": "Real"}


def test_unknown_names_are_refused_with_their_table_and_the_closest_names(tmp_path):
    with pytest.raises(ValueError) as exc:
        expand({"fixed": {"wave.theroy": "airy"}, "product": {"current": {"sped": [0.1]}},
                "case": [{"wave.height": 1.0}, {"mainline.AE": 1e6}]}, TYPES, 2.0, 0.5)
    lines = str(exc.value).splitlines()
    assert len(lines) == 3, lines                              # all of them at once
    assert lines[0].startswith("[fixed] sets 'wave.theroy'") and "did you mean 'wave.theory'" in lines[0]
    assert lines[1].startswith("[product] sets 'current.sped'") and "'current.speed'" in lines[1]
    assert lines[2].startswith("[[case]] number 2 sets 'mainline.AE'") and "'mainline.EA'" in lines[2]
    assert all("not a parameter or input of the FMU" in ln for ln in lines)
    # nothing close: the names of the same group, else the first names
    with pytest.raises(ValueError, match="settable names include: current.direction, current.speed$"):
        expand({"case": [{"current.x9x9x9x9x9x9x9": 1.0}]}, TYPES, 2.0, 0.5)
    # through a file: the error names it; so does a TOML syntax error
    f = _write(tmp_path / "cases.toml", '[product]\n"current.sped" = [0.1, 0.2]\n')
    with pytest.raises(ValueError, match=r"cases\.toml: \[product\] sets 'current\.sped'"):
        load_cases(f, TYPES, 2.0, 0.5)
    f = _write(tmp_path / "broken.toml", '[product\n"current.speed" = [0.1]\n')
    with pytest.raises(ValueError, match=r"broken\.toml: not valid TOML: .*line 1, column 9"):
        load_cases(f, TYPES, 2.0, 0.5)


def test_cli_refuses_a_broken_case_file_before_building(tmp_path):
    cases = _write(tmp_path / "cases.toml", '[product\n"current.speed" = [0.1]\n')
    r = subprocess.run([sys.executable, "-m", "sweep", str(SCENE), str(cases), "-o", str(tmp_path / "r.csv")],
                       cwd=REPO, env=_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"{cases}: not valid TOML" in r.stderr and "line 1, column 9" in r.stderr, r.stderr
    assert not (tmp_path / "r.fmu").exists()


def test_cli_refuses_a_broken_analysis_table_before_building(tmp_path):
    cases = _write(tmp_path / "cases.toml", '[product]\n"current.speed" = [0.1]\n'
                   '[analysis.fatigue]\ncurve = "T-N"\na_D = 1000.0\nm = 0\nmbs = 1e5\n')
    r = subprocess.run([sys.executable, "-m", "sweep", str(SCENE), str(cases), "-o", str(tmp_path / "r.csv")],
                       cwd=REPO, env=_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"{cases}: [analysis.fatigue] m = 0 is refused: expected a finite number > 0" in r.stderr, r.stderr
    assert not (tmp_path / "r.fmu").exists()


def test_example_cases_file_loads(fmu):
    _, md, _ = prepare(FmuSource.from_path(fmu))
    cases = load_cases(REPO / "examples" / "sweep_cases.toml", settable_types(md), DURATION, STEP)
    assert len(cases) == 16 and len({c.id for c in cases}) == 16
    analysis = load_analysis(REPO / "examples" / "sweep_cases.toml")
    assert analysis.fatigue is not None and analysis.fatigue.curve == "T-N"


# the irregular-wave parameters of wave.theory = "jonswap" (issue 16); the FMU's own types win
# once it has them
IRREGULAR = {"wave.Hs": "Real", "wave.Tp": "Real", "wave.gamma": "Real", "wave.spreading": "Real",
             "wave.seed": "Integer"}


def test_storm_cases_file_expands_into_sea_states_and_seeds(fmu):
    _, md, outputs = prepare(FmuSource.from_path(fmu))
    types = {**IRREGULAR, **settable_types(md)}
    path = REPO / "examples" / "storm_cases.toml"
    cases = load_cases(path, types, 60.0, 0.1)
    states = {tuple(sorted((k, v) for k, v in c.inputs.items() if k != "wave.seed")) for c in cases}
    seeds = {c.inputs["wave.seed"] for c in cases}
    assert len(cases) == len(states) * len(seeds) and len(seeds) >= 5
    assert all(c.inputs["wave.theory"] == "jonswap" and c.duration == 10800.0 for c in cases)
    assert all(c.inputs["solver.rtol"] == 1e-2 and c.inputs["solver.atol"] == 1e-3 for c in cases)
    assert all(c.inputs["wave.precision"] == "single" and c.inputs["wave.reuse_phase"] == 0.01 for c in cases)
    assert {c.inputs["wave.direction"] for c in cases} >= {0.0, 90.0, 180.0, 270.0}
    analysis = load_analysis(path)
    check_analysis(analysis, [c.duration for c in cases], tension_quantities(outputs))
    assert analysis.mpm_duration == 10800.0 and analysis.curve("anchor[1].tension") is not None


def test_sea_state_names_on_todays_parameters(fmu):
    """heading -> wave.direction on the regular theories; seeds -> wave.seed, which every FMU of a
    scene without a measured record has (a host may switch the theory to a spectral one)."""
    _, md, _ = prepare(FmuSource.from_path(fmu))
    types = settable_types(md)
    cases = expand({"fixed": {"wave.theory": "stokes2", "wave.period": 6.0, "current_speed": 0.2},
                    "product": {"heading": [0, 45, 90], "wave.height": [0.5, 1.0]}}, types, 2.0, 0.5)
    assert len(cases) == 6
    assert {(c.inputs["wave.direction"], c.inputs["wave.height"]) for c in cases} == \
        {(d, h) for d in (0.0, 45.0, 90.0) for h in (0.5, 1.0)}
    assert all(c.inputs["current.speed"] == 0.2 for c in cases)
    seeded = expand({"fixed": {"seeds": [1, 2], "Hs": 1.0, "Tp": 6.0}, "product": {"heading": [0, 90]}},
                    types, 2.0, 0.5)
    assert sorted((c.inputs["wave.direction"], c.inputs["wave.seed"]) for c in seeded) == \
        [(0.0, 1), (0.0, 2), (90.0, 1), (90.0, 2)]
    assert all(c.inputs["wave.theory"] == "jonswap" and c.inputs["wave.Hs"] == 1.0 for c in seeded)


# ---------------------------------------------------------------- parallel == serial
@pytest.fixture(scope="module")
def twelve(fmu, client, tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep12")
    cases = _write(d / "cases.toml", TWELVE)
    out = d / "results.csv"
    summary = run_sweep(cases, out, fmu=fmu, client=client, duration=DURATION, step=STEP, progress=False)
    return cases, out, summary


def test_two_workers_equal_serial_runs_exactly(fmu, twelve):
    cases_file, out, summary = twelve
    assert summary["run"] == 12 and summary["failed"] == 0
    header, rows = res.read(out)
    assert len(rows) == 12
    assert len({r["worker"] for r in rows}) == 2, "both workers should have taken cases"
    _, md, outputs = prepare(FmuSource.from_path(fmu))
    cols = output_columns(outputs) + ["converged", "t_end", "error"]
    assert "anchor[2].force[3].peak" in cols and "mainline.tension_max.peak" in cols
    by_id = {r["case_id"]: r for r in rows}
    src = FmuSource.from_path(fmu)
    for c in load_cases(cases_file, settable_types(md), DURATION, STEP):
        serial = run_case(src, c.id, c.inputs, c.duration, c.step)   # in this process, no Dask
        par = by_id[c.id]
        assert par["converged"] is True and serial["converged"] is True, (par["error"], serial["error"])
        for k, v in c.inputs.items():
            assert par[k] == v
        diff = {k: (par[k], serial[k]) for k in cols if not _outputs_equal(par[k], serial[k])}
        assert not diff, f"case {c.inputs}: parallel != serial: {diff}"
    # physics sanity: the peak anchor load grows with the current speed at 0 deg
    at0 = sorted((r["current.speed"], r["anchor[1].force.peak"]) for r in rows if r["current.direction"] == 0.0)
    assert [f for _, f in at0] == sorted(f for _, f in at0)


def test_rerun_recomputes_nothing(fmu, client, twelve):
    cases_file, out, _ = twelve
    before = out.read_bytes()
    summary = run_sweep(cases_file, out, fmu=fmu, client=client, duration=DURATION, step=STEP, progress=False)
    assert summary["skipped"] == 12 and summary["run"] == 0
    assert out.read_bytes() == before


def test_report(twelve, tmp_path):
    from sweep.report import write_report
    _, out, _ = twelve
    files = write_report(out, tmp_path / "report")
    names = {f.name for f in files}
    assert {"envelope.md", "anchor_1_polar.png", "anchor_2_polar.png"} <= names
    assert all(f.stat().st_size > 1000 for f in files)
    _, rows = res.read(out)
    top = max(rows, key=lambda r: r["anchor[1].force.peak"])
    md = (tmp_path / "report" / "envelope.md").read_text()
    line = next(l for l in md.splitlines() if l.startswith("| `anchor[1].force.peak`"))
    assert top["case_id"] in line
    low = min(rows, key=lambda r: r["sock.clearance.min"])
    assert low["case_id"] in next(l for l in md.splitlines() if l.startswith("| `sock.clearance.min`"))
    # units: the quantities' from the outputs they summarize, the inputs' in the table head
    assert line.startswith("| `anchor[1].force.peak` | N | max |"), line
    assert "| `anchor[1].force[1].peak` | N | absmax |" in md
    assert "| `sock.clearance.min` | m | min |" in md
    assert "current.speed [m/s]" in md and "current.direction [deg]" in md


# ---------------------------------------------------------------- a failing case
def test_failing_case_is_recorded_and_the_others_complete(fmu, client, tmp_path):
    cases = _write(tmp_path / "cases.toml", f"""
[[case]]
"current.speed" = 0.1
[[case]]
"wave.theory" = "{STEEP['wave.theory']}"
"wave.height" = {STEEP['wave.height']}
"wave.period" = {STEEP['wave.period']}
[[case]]
"current.speed" = 0.2
"current.direction" = 45
""")
    out = tmp_path / "results.csv"
    summary = run_sweep(cases, out, fmu=fmu, client=client, duration=DURATION, step=STEP, progress=False)
    assert summary["run"] == 3 and summary["failed"] == 1
    _, rows = res.read(out)
    bad = [r for r in rows if r["wave.height"] == 20.0]
    good = [r for r in rows if r["wave.height"] != 20.0]
    assert len(bad) == 1 and len(good) == 2
    assert bad[0]["converged"] is False
    assert "wave.height = 20.0 is refused" in bad[0]["error"], bad[0]["error"]   # the model's own reason
    assert math.isnan(bad[0]["anchor[1].force.peak"])
    assert all(r["converged"] is True and r["error"] == "" and r["anchor[1].force.peak"] > 100 for r in good)
    # a resumed run skips every case and still reports the failure its file holds
    resumed = run_sweep(cases, out, fmu=fmu, client=client, duration=DURATION, step=STEP, progress=False)
    assert resumed["skipped"] == 3 and resumed["run"] == 0 and resumed["failed"] == 1
    # a failed case counts as finished; --retry-failed recomputes it (and only it)
    again = run_sweep(cases, out, fmu=fmu, client=client, duration=DURATION, step=STEP, progress=False,
                      retry_failed=True)
    assert again["skipped"] == 2 and again["run"] == 1 and again["failed"] == 1
    _, rows2 = res.read(out)
    assert sorted(r["case_id"] for r in rows2) == sorted(r["case_id"] for r in rows)


# ---------------------------------------------------------------- statistics of a wave sweep
WAVES = """
[fixed]
"wave.theory" = "airy"
"wave.period" = 4.0
duration = 6.0

[product]
heading = [0, 90]
"wave.height" = [0.2, 0.4]

[analysis]
transient = 2.0

[analysis.fatigue]
curve = "T-N"
a_D = 1000.0
m = 3.0
mbs = 2000.0
"""


@pytest.fixture(scope="module")
def waves(fmu, client, tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep_waves")
    cases = _write(d / "cases.toml", WAVES)
    out = d / "results.csv"
    summary = run_sweep(cases, out, fmu=fmu, client=client, step=0.2, progress=False)
    return cases, out, summary


@pytest.mark.slow
def test_statistics_columns_equal_the_fmus_own_series(fmu, waves):
    import numpy as np
    import rainflow
    from fmpy import simulate_fmu

    cases_file, out, summary = waves
    assert summary["run"] == 4 and summary["failed"] == 0
    _, rows = res.read(out)
    assert len(rows) == 4 and all(r["converged"] is True and r["duration"] == 6.0 for r in rows)
    r = max(rows, key=lambda r: (r["wave.height"], r["wave.direction"]))
    assert r["transient"] == 2.0
    # the FMU run by fmpy directly: |F| of anchor 1 after the transient, numpy and rainflow by hand
    inputs = {k: r[k] for k in ("wave.theory", "wave.period", "wave.height", "wave.direction")}
    run = simulate_fmu(str(fmu), stop_time=6.0, output_interval=0.2, start_values=inputs,
                       output=[f"anchor[1].force[{i}]" for i in (1, 2, 3)] + ["mainline.tension_max"])
    keep = run["time"] >= 2.0 - 1e-9
    t1 = np.sqrt(sum(run[f"anchor[1].force[{i}]"] ** 2 for i in (1, 2, 3)))[keep]
    assert r["anchor[1].tension.max"] == pytest.approx(t1.max(), rel=1e-12)
    assert r["anchor[1].tension.min"] == pytest.approx(t1.min(), rel=1e-12)
    assert r["anchor[1].tension.mean"] == pytest.approx(t1.sum() / t1.size, rel=1e-12)
    assert r["anchor[1].tension.std"] == pytest.approx(math.sqrt(((t1 - t1.mean()) ** 2).mean()), rel=1e-9)
    miner = sum(n * (rng / 2000.0) ** 3 / 1000.0 for rng, n in rainflow.count_cycles(t1))
    assert r["anchor[1].tension.damage"] == pytest.approx(miner, rel=1e-9) and miner > 0
    tm = run["mainline.tension_max"][keep]
    assert r["mainline.tension_max.max"] == pytest.approx(tm.max(), rel=1e-12)
    # the kept series: the analysed window of every quantity
    series = res.read_series(out, r["case_id"])
    assert series["time"][0] == pytest.approx(2.0) and series["time"][-1] == pytest.approx(6.0)
    assert np.allclose(series["anchor[1].tension"], t1, rtol=1e-6)
    assert float(series["sock[*].clearance"].min()) == pytest.approx(r["sock[*].clearance.min"], rel=1e-6)
    # a larger wave: more fatigue at the same heading
    same = [x for x in rows if x["wave.direction"] == r["wave.direction"]]
    assert max(same, key=lambda x: x["anchor[1].tension.damage"])["wave.height"] == 0.4


@pytest.mark.slow
def test_resume_refuses_other_analysis_settings(fmu, client, waves, tmp_path):
    cases_file, out, _ = waves
    import shutil
    copy = tmp_path / "results.csv"
    shutil.copy(out, copy)
    shutil.copy(res.analysis_path(out), res.analysis_path(copy))
    shutil.copy(res.units_path(out), res.units_path(copy))
    again = run_sweep(cases_file, copy, fmu=fmu, client=client, step=0.2, progress=False)
    assert again["skipped"] == 4 and again["run"] == 0
    other = _write(tmp_path / "cases.toml", WAVES.replace("mbs = 2000.0", "mbs = 3000.0"))
    with pytest.raises(ValueError, match=r"results.csv was computed with other \[analysis\] settings"):
        run_sweep(other, copy, fmu=fmu, client=client, step=0.2, progress=False)


@pytest.mark.slow
def test_report_of_a_wave_sweep(waves, tmp_path):
    from sweep.report import write_report
    _, out, _ = waves
    files = write_report(out, tmp_path / "report")
    names = {f.name for f in files}
    assert {"sea_states.csv", "anchor_1_mpm_polar.png", "anchor_2_mpm_polar.png",
            "anchor_1.tension_distribution.png", "mainline.tension_max_distribution.png"} <= names
    md = (tmp_path / "report" / "envelope.md").read_text()
    _, rows = res.read(out)
    top = max(rows, key=lambda r: r["anchor[1].tension.max"])
    line = next(ln for ln in md.splitlines() if ln.startswith("| `anchor[1].tension` | N |"))
    cells = [c.strip() for c in line.split("|")[1:-1]]
    # one seed per sea state today: the governing value is the largest maximum, marked so
    assert cells[2] == f"{top['anchor[1].tension.max']:.6g} (1 seed)"
    assert "| wave.direction [deg] |" in md and "mpm_polar" in md


SEEDS = """
[fixed]
Hs = 1.0
Tp = 6.0
seeds = [1, 2, 3]
duration = 12.0
"wave.ramp_time" = 2.0

[product]
heading = [0.0, 90.0]

[analysis]
transient = 2.0
mpm_duration = 10800.0
"""


@pytest.mark.slow
def test_a_seeded_jonswap_sweep_reports_the_gumbel_mpm_of_its_maxima(fmu, client, tmp_path):
    """End to end on the test problem's FMU (shipped with still water): 2 headings x 3 seeds of a
    JONSWAP sea set by parameters; the report's 3-hour MPM of each sea state is the method-of-
    moments Gumbel fit of its three per-seed maxima, computed here by hand."""
    from sweep.report import write_report
    cases = _write(tmp_path / "cases.toml", SEEDS)
    out = tmp_path / "results.csv"
    run_sweep(cases, out, fmu=fmu, client=client, step=0.2, progress=False)
    _, rows = res.read(out)
    assert len(rows) == 6 and all(r["converged"] for r in rows)
    write_report(out, tmp_path / "report")
    states = (tmp_path / "report" / "sea_states.csv").read_text().splitlines()
    header = states[0].split(",")
    for heading in (0.0, 90.0):
        maxima = [r["anchor[1].tension.max"] for r in rows if r["wave.direction"] == heading]
        assert len(set(maxima)) == 3                               # three different seas
        s_ = float(np.std(maxima, ddof=1))
        beta = math.sqrt(6.0) * s_ / math.pi
        mu = float(np.mean(maxima)) - 0.5772156649015329 * beta
        window = 12.0 - 2.0
        expect = mu + beta * math.log(10800.0 / window)
        row = next(dict(zip(header, ln.split(","))) for ln in states[1:]
                   if float(dict(zip(header, ln.split(",")))["wave.direction"]) == heading)
        got = float(next(v for k, v in row.items() if k.startswith("anchor[1].tension") and "mpm" in k.lower()))
        assert got == pytest.approx(expect, rel=1e-9)


# ---------------------------------------------------------------- kill and resume
@pytest.mark.slow
def test_killed_sweep_resumes_without_recomputing(fmu, tmp_path):
    cases = _write(tmp_path / "cases.toml", """
[product]
"current.speed" = [0.05, 0.1, 0.15, 0.2]
"current.direction" = [0, 30, 60, 90, 120, 150, 180, 210, 240, 270, 300, 330]
""")
    n_cases = 48     # enough that a fast machine cannot finish them all before the kill lands
    out = tmp_path / "results.csv"
    cmd = [sys.executable, "-m", "sweep", str(SCENE), str(cases), "-o", str(out), "--fmu", str(fmu),
           "--workers", "2", "--duration", str(DURATION), "--step", str(STEP), "--no-progress"]
    p = subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            if out.exists() and out.read_text().count("\n") >= 1 + 3:   # header + 3 rows
                break
            if p.poll() is not None:
                break
            time.sleep(0.05)
        assert p.poll() is None, "the sweep ended before it could be killed:\n" + p.communicate()[1][-2000:]
        p.send_signal(signal.SIGKILL)      # a hard kill: SIGTERM lets the cases in flight finish
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    header, first = res.read(out)
    n_first = len(first)
    assert 3 <= n_first < n_cases, f"{n_first} rows after the kill\n{err[-2000:]}"
    # a kill at the wrong moment can leave a cut-off last line: it must be dropped, not kept
    prefix = out.read_text()
    with open(out, "a") as f:
        f.write("deadbeefdeadbeef,0.1,0")
    r = subprocess.run(cmd, cwd=REPO, env=_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    import json
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["skipped"] == n_first and summary["run"] == n_cases - n_first
    text = out.read_text()
    assert text.startswith(prefix), "rows of the first run were rewritten"
    assert "deadbeef" not in text
    _, rows = res.read(out)
    ids = [r["case_id"] for r in rows]
    assert len(ids) == n_cases and len(set(ids)) == n_cases, "a case missing or computed twice"
    _, md, _ = prepare(FmuSource.from_path(fmu))
    assert set(ids) == {c.id for c in load_cases(cases, settable_types(md), DURATION, STEP)}
    assert all(r["converged"] is True for r in rows)
    # the first run's rows are untouched (same wall times and workers: not recomputed)
    assert all(a.keys() == b.keys() and all(_outputs_equal(a[k], b[k]) for k in a)
               for a, b in zip(rows[:n_first], first))
    assert len(list(res.series_dir(out).glob("*.npz"))) == n_cases   # every row has its series
