"""The ``aquamoor`` command line: run to CSV / netCDF / ParaView / GIF against an in-process
Simulator run, the variables table, refused arguments, --version and the delegated commands."""
from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

from aquamoor import __version__
from aquamoor.cli import communication_points, main
from model.errors import SceneError, StepFailure
from model.scene import load_scene
from model.simulator import Simulator

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "model" / "scenes" / "test_problem.toml"
SPEED = 0.5              # a current, so that the run is not at rest
DT, N_STEPS = 0.1, 5


def in_process(scene=SCENE, settings=None, n=N_STEPS, dt=DT):
    """Times and outputs of the same run through the Simulator API (README's "without FMI")."""
    sim = Simulator(load_scene(scene))
    for k, v in (settings or {}).items():
        sim.set(k, v)
    sim.initialize()
    times, rows = [sim.t], [sim.outputs()]
    for k in range(n):
        sim.advance(k * dt, (k + 1) * dt - k * dt)
        times.append(sim.t)
        rows.append(sim.outputs())
    return sim, np.array(times), rows


@pytest.fixture(scope="module")
def reference():
    return in_process(settings={"current.speed": SPEED})


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], float)


def run_cli(*args: str) -> int:
    return main(["run", str(SCENE), "--set", f"current.speed={SPEED}", "--duration", f"{N_STEPS * DT:g}",
                 "--step", f"{DT:g}", "--no-progress", *args])


def test_run_to_csv_equals_the_in_process_run(tmp_path, reference, capsys):
    sim, times, rows = reference
    out = tmp_path / "r.csv"
    assert run_cli("-o", str(out)) == 0
    header, data = read_csv(out)
    outputs = [v.name for v in sim.variables() if v.causality == "output"]
    assert header == ["t"] + outputs
    np.testing.assert_array_equal(data[:, 0], times)
    expected = np.array([[float(r[n]) for n in outputs] for r in rows])
    np.testing.assert_array_equal(data[:, 1:], expected)
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed
    # which code ran, by the kernels' own word
    from model import compiled
    assert f"; compiled backend, {compiled.waves.vector_isa()} wave kernels)" in printed


def test_run_to_netcdf_has_values_units_scene_and_parameters(tmp_path, reference):
    import xarray as xr
    sim, times, rows = reference
    out = tmp_path / "r.nc"
    assert run_cli("-o", str(out), "--set", "mainline.damping_ratio=0.1") == 0
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["time"].values, times)
        assert ds["time"].attrs["units"] == "s"
        for spec in (v for v in sim.variables() if v.causality == "output"):
            assert ds[spec.name].attrs["description"] == spec.description
            assert ds[spec.name].attrs.get("units", "") == spec.unit
        # damping changes the dynamics but not the static start
        assert ds["anchor[1].tension"].values[0] == rows[0]["anchor[1].tension"]
        assert ds["anchor[1].tension"].values[-1] != rows[-1]["anchor[1].tension"]
        a = ds.attrs
        assert a["scene_toml"] == SCENE.read_text()
        assert a["parameter:current.speed"] == SPEED
        assert a["parameter:mainline.damping_ratio"] == 0.1
        assert a["parameter:mainline.EA"] == pytest.approx(1.0e6 * math.pi * 0.01 ** 2)
        assert a["parameter:wave.theory"] == "none"
        assert a["parameter:init.static"] == 1
        assert json.loads(a["solver"])["rtol"] == 1e-5           # the scene's [solver]
        assert json.loads(a["overrides"]) == {"current.speed": SPEED, "mainline.damping_ratio": 0.1}
        assert a["aquamoor_version"] == __version__
        assert a["wall_time_s"] > 0 and a["completed"] == 1
        assert a["run_started_utc"].startswith("20")


def test_netcdf_values_equal_the_in_process_run(tmp_path, reference):
    import xarray as xr
    sim, times, rows = reference
    out = tmp_path / "r.nc"
    assert run_cli("-o", str(out)) == 0
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        for name in ("anchor[1].tension", "node[1].position[3]", "sock[2].axis[1]", "mainline.tension_max"):
            np.testing.assert_array_equal(ds[name].values, [r[name] for r in rows])


def _pvd(path: Path) -> list[tuple[float, str]]:
    return [(float(d.get("timestep")), d.get("file")) for d in ET.parse(path).getroot().iter("DataSet")]


def test_vtk_series_reads_back_with_the_run_positions_and_tensions(tmp_path):
    out, vtk = tmp_path / "r.csv", tmp_path / "vtk"
    assert run_cli("-o", str(out), "--vtk", str(vtk)) == 0
    header, data = read_csv(out)
    col = {n: i for i, n in enumerate(header)}
    raw = tomllib.loads(SCENE.read_text())
    sec = raw["mainline"]["section"][0]
    EA = sec["E"] * math.pi * sec["diameter"] ** 2 / 4
    L0 = sec["length"] / sec["segments"]
    rho, g = raw["environment"]["density"], raw["environment"]["gravity"]
    # submerged weight of the half segment resting on each anchor (README: anchor force)
    half_w = (sec["mass_per_length"] - rho * math.pi * sec["diameter"] ** 2 / 4) * g * 0.5 * L0
    lines, bodies = _pvd(vtk / "lines.pvd"), _pvd(vtk / "bodies.pvd")
    assert [t for t, _ in lines] == pytest.approx(list(data[:, 0]), abs=1e-12)
    assert len(bodies) == len(lines)
    for row, ((_, lf), (_, bf)) in zip(data, zip(lines, bodies)):
        m = meshio.read(vtk / lf)
        pts, node = m.points, m.point_data["node"]
        for k in (1, 2):
            got = pts[node == k]
            assert len(got) == 1
            np.testing.assert_allclose(got[0], [row[col[f"node[{k}].position[{i}]"]] for i in (1, 2, 3)],
                                       rtol=0, atol=1e-12)
        seg = m.cells_dict["line"]
        tension, kind = m.cell_data["tension"][0], m.cell_data["kind"][0]
        assert (kind == 0).sum() == 3 and (kind == 1).sum() == 2 and (kind == 2).sum() == 2
        for i, (anchor, nxt) in enumerate(((0, 1), (3, 2)), start=1):
            s = next(j for j, (p, q) in enumerate(seg) if {node[p], node[q]} == {anchor, nxt})
            pa, pn = pts[node == anchor][0], pts[node == nxt][0]
            u = (pn - pa) / np.linalg.norm(pn - pa)
            F = tension[s] * u - np.array([0.0, 0.0, half_w])
            assert np.linalg.norm(F) == pytest.approx(row[col[f"anchor[{i}].tension"]], rel=1e-9)
            if row[0] == 0.0:    # static equilibrium: at rest, no damping force
                assert tension[s] == pytest.approx(EA * (np.linalg.norm(pn - pa) - L0) / L0, rel=1e-9)
        b = meshio.read(vtk / bf)
        ends = b.points[b.cells_dict["line"]]           # (4, 2, 3): attachment end, free end
        axis, bnode, sock = b.cell_data["axis"][0], b.cell_data["node"][0], b.cell_data["sock"][0]
        np.testing.assert_allclose(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose((ends[:, 1] - ends[:, 0]), axis, atol=1e-12)   # length 1 m
        for j in range(4):
            k = int(bnode[j])
            if sock[j]:
                np.testing.assert_allclose(axis[j], [row[col[f"sock[{k}].axis[{i}]"]] for i in (1, 2, 3)],
                                           atol=1e-12)
            else:
                np.testing.assert_allclose(ends[j].mean(axis=0),
                                           [row[col[f"buoy[{k}].position[{i}]"]] for i in (1, 2, 3)], atol=1e-12)


def test_net_vtk_is_a_quad_surface_on_the_knots(tmp_path):
    text = (REPO / "model" / "scenes" / "net_20x20.toml").read_text().replace("knots = false", "knots = true")
    scene = tmp_path / "net.toml"
    scene.write_text(text)
    out, vtk = tmp_path / "r.csv", tmp_path / "vtk"
    assert main(["run", str(scene), "--duration", "0.1", "--step", "0.05", "--no-progress",
                 "-o", str(out), "--vtk", str(vtk)]) == 0
    header, data = read_csv(out)
    col = {n: i for i, n in enumerate(header)}
    frames = _pvd(vtk / "net.pvd")
    assert len(frames) == 3
    net = meshio.read(vtk / frames[-1][1])
    lines = meshio.read(vtk / _pvd(vtk / "lines.pvd")[-1][1])
    quads = net.cells_dict["quad"]
    assert len(quads) == 21 * 21 - 4      # 20 x 20 knots and the frame, without the four corners
    kk, aa = net.point_data["knot_k"], net.point_data["knot_alpha"]
    for k, a in ((1, 1), (7, 13), (20, 20)):
        j = np.flatnonzero((kk == k) & (aa == a))[0]
        np.testing.assert_allclose(net.points[j], [data[-1, col[f"knot[{k},{a}].position[{i}]"]] for i in (1, 2, 3)],
                                   atol=1e-12)
    assert (lines.cell_data["kind"][0] == 4).all() and len(lines.cells_dict["line"]) == 2 * 20 * 21
    assert lines.cell_data["tension"][0].max() == pytest.approx(data[-1, col["net.tension_max"]], rel=1e-12)
    # an interior panel carries the mean tension of its four twines
    twine = {frozenset(map(int, s)): t for s, t in zip(lines.cells_dict["line"], lines.cell_data["tension"][0])}
    inner = next(i for i, q in enumerate(quads) if (kk[q] > 0).all() and (kk[q] == kk[q].max()).sum() == 2
                 and kk[q].min() == 5 and aa[q].min() == 5)
    q = quads[inner]
    sides = [twine[frozenset((int(q[e]), int(q[(e + 1) % 4])))] for e in range(4)]
    assert net.cell_data["tension"][0][inner] == pytest.approx(np.mean(sides), rel=1e-12)


def test_animation_has_one_frame_per_communication_point(tmp_path):
    from PIL import Image
    gif = tmp_path / "a.gif"
    assert main(["run", str(SCENE), "--duration", "0.3", "--step", "0.1", "--no-progress", "--animate", str(gif)]) == 0
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 4


def test_mp4_without_ffmpeg_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    import aquamoor.animate
    monkeypatch.setattr(aquamoor.animate.shutil, "which", lambda name: None)
    assert main(["run", str(SCENE), "--animate", str(tmp_path / "a.mp4")]) == 1
    err = capsys.readouterr().err.strip()
    assert "ffmpeg" in err and len(err.splitlines()) == 1


def test_vars_table_lists_every_variable(capsys):
    sim = Simulator(load_scene(SCENE))
    assert main(["vars", str(SCENE)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:7] == ["name", "type", "causality", "unit", "range", "start", "description"]
    assert [ln.split()[0] for ln in lines[1:]] == [v.name for v in sim.variables()]
    for ln, v in zip(lines[1:], sim.variables()):
        assert ln.split()[1:3] == [v.type, v.causality]
        assert ln.rstrip().endswith(v.description)


def test_vars_markdown_rows_match_the_simulator(capsys):
    sim = Simulator(load_scene(SCENE))
    assert main(["vars", str(SCENE), "--markdown", "--causality", "parameter"]) == 0
    rows = [[c.strip() for c in ln.strip("|").split(" | ")] for ln in capsys.readouterr().out.splitlines()
            if ln.startswith("| `")]
    specs = [v for v in sim.variables() if v.causality == "parameter"]
    assert len(rows) == len(specs) == 42        # 34 + the spectral wave parameters (wave.Hs, Tp, gamma,
    #                                 spreading, seed) + solver.backend + wave.precision, wave.reuse_phase
    for r, v in zip(rows, specs):
        name, type_, unit, rng, start, desc = r
        assert (name, type_, unit, desc) == (f"`{v.name}`", v.type, v.unit, v.description)
        if v.type == "Real":
            assert float(start) == pytest.approx(v.start, rel=1e-9)
            lo, hi = rng[1:-1].split(", ")
            r_ = v.range
            assert float(lo) == (-math.inf if r_.lo is None else r_.lo)
            assert float(hi) == (math.inf if r_.hi is None else r_.hi)
            assert rng[0] == ("(" if r_.lo is None or r_.lo_open else "[")
    ea = next(r for r in rows if r[0] == "`mainline.EA`")
    assert ea[2:5] == ["N", "(0, inf)", f"{1.0e6 * math.pi * 0.01 ** 2:.10g}"]


def test_unknown_set_name_is_refused_with_the_closest_names(capsys):
    assert main(["run", str(SCENE), "--set", "current.sped=1"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "current.sped" in err and "did you mean current.speed" in err


def test_setting_an_output_is_refused(capsys):
    assert main(["run", str(SCENE), "--set", "anchor[1].tension=3"]) == 1
    assert "is an output" in capsys.readouterr().err


@pytest.mark.parametrize("text,value", [("-1", -1.0), ("abc", "abc"), ("inf", math.inf)])
def test_bad_value_gets_the_simulators_message(text, value, capsys):
    with pytest.raises(SceneError) as exc:
        Simulator(load_scene(SCENE)).set("current.speed", value)
    assert main(["run", str(SCENE), "--set", f"current.speed={text}"]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"aquamoor run: error: {exc.value}"


def test_bad_boolean_and_options_are_refused(capsys):
    assert main(["run", str(SCENE), "--set", "init.static=maybe"]) == 1
    assert "init.static = 'maybe' is refused: accepted true or false" in capsys.readouterr().err
    assert main(["run", str(SCENE), "--duration", "-2"]) == 1
    assert "--duration = -2.0 is refused" in capsys.readouterr().err
    assert main(["run", str(SCENE), "-o", "x.txt"]) == 1
    assert "accepted .csv or .nc" in capsys.readouterr().err
    assert main(["run", "no_such_scene"]) == 1
    assert "test_problem" in capsys.readouterr().err      # the shipped scenes are listed


def test_step_failure_is_one_line_and_keeps_the_rows_so_far(tmp_path, monkeypatch, capsys):
    real = Simulator.advance

    def failing(self, t, dt):
        if t >= 0.2 - 1e-12:
            raise StepFailure(t, "node A_1", "did not converge (test)")
        real(self, t, dt)

    monkeypatch.setattr(Simulator, "advance", failing)
    out = tmp_path / "r.csv"
    assert run_cli("-o", str(out)) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "step failed at t = 0.2 s near node A_1" in err and str(out) in err
    _, data = read_csv(out)
    np.testing.assert_allclose(data[:, 0], [0.0, 0.1, 0.2])


def test_a_cross_field_refusal_at_initialization_is_one_line_and_leaves_no_file(tmp_path, capsys):
    out = tmp_path / "r.csv"
    sim = Simulator(load_scene(SCENE))
    sim.set("wave.theory", "airy")          # the scene has no wave height: refused at initialize
    with pytest.raises(SceneError) as exc:
        sim.initialize()
    assert main(["run", str(SCENE), "--set", "wave.theory=airy", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.strip() == f"aquamoor run: error: {exc.value}" and not out.exists()


def test_outputs_patterns_select_the_columns(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert run_cli("-o", str(out), "--outputs", "anchors", "--outputs", "sock[*].tilt") == 0
    header, _ = read_csv(out)
    assert header == ["t"] + [f"anchor[{i}].{q}" for i in (1, 2) for q in ("force[1]", "force[2]", "force[3]", "tension")] \
        + ["mainline.tension_max", "sock[1].tilt", "sock[2].tilt"]
    assert run_cli("-o", str(out), "--outputs", "sock[*].tlt") == 1
    err = capsys.readouterr().err
    assert "--outputs sock[*].tlt: matches no output" in err and "sock[1].tilt" in err


def test_run_says_the_numpy_backend(capsys):
    assert run_cli("--set", "solver.backend=numpy") == 0
    assert "; numpy backend)" in capsys.readouterr().out


def test_run_says_a_single_precision_sea(capsys):
    from model import compiled
    sea = ("--set", "wave.theory=jonswap", "--set", "wave.Hs=1.5", "--set", "wave.Tp=6")
    assert run_cli(*sea, "--set", "wave.precision=single") == 0
    assert f"; compiled backend, {compiled.waves.vector_isa()} wave kernels, single-precision sea)" \
        in capsys.readouterr().out
    assert run_cli(*sea, "--set", "solver.backend=numpy", "--set", "wave.precision=single") == 0
    assert "; numpy backend, single-precision sea)" in capsys.readouterr().out
    assert run_cli(*sea) == 0
    assert "single-precision" not in capsys.readouterr().out


def test_run_says_kinematics_reused_within_a_stage(capsys):
    sea = ("--set", "wave.theory=jonswap", "--set", "wave.Hs=1.5", "--set", "wave.Tp=6")
    assert run_cli(*sea, "--set", "wave.reuse_phase=0.01") == 0
    assert ", kinematics reused within 0.01 rad)" in capsys.readouterr().out
    assert run_cli(*sea) == 0
    assert "reused" not in capsys.readouterr().out


def test_communication_points_end_at_stop():
    assert communication_points(0.0, 1.0, 0.25) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert communication_points(0.0, 1.0, 0.3) == pytest.approx([0.0, 0.3, 0.6, 0.9, 1.0])
    assert communication_points(2.0, 2.5, 1.0) == [2.0, 2.5]


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    assert capsys.readouterr().out.strip() == f"aquamoor {pyproject}" == f"aquamoor {__version__}"


def test_python_m_aquamoor_runs(tmp_path):
    r = subprocess.run([sys.executable, "-m", "aquamoor", "--version"], capture_output=True, text=True,
                       cwd=REPO, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"aquamoor {__version__}"


def test_build_sweep_and_report_are_delegated(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["build", "--help"])
    assert exc.value.code == 0 and "FMU" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    assert "usage: aquamoor sweep" in capsys.readouterr().out
    assert main(["report", "no_such_results.csv", "-o", "x"]) == 1
    assert capsys.readouterr().err.startswith("aquamoor report: error:")


def test_sweep_without_its_optional_packages_names_the_extra(monkeypatch, capsys):
    import sweep.cli

    def missing(argv):
        raise ModuleNotFoundError("No module named 'distributed'", name="distributed")

    monkeypatch.setattr(sweep.cli, "sweep_main", missing)
    assert main(["sweep", "a.toml", "b.toml", "-o", "r.csv"]) == 1
    assert capsys.readouterr().err.strip() == ("aquamoor sweep: error: needs the package distributed: "
                                               "pip install 'aquamoor[sweep]'")
