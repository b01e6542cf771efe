"""Acceptance: malformed scenes and values are refused with a ``SceneError`` that names the
field (dotted key path) and the offending value.

Every case starts from the shipped ``test_problem`` (TOML parsed with tomllib), breaks one thing
and expects ``model.errors.SceneError`` from ``scene_from_dict`` whose message contains the key
path and the value as written in the message (``repr`` of the value after number conversion).
"""
from __future__ import annotations

import copy
import math
import tomllib

import pytest

from model.errors import SceneError, WaveError
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

BASE = tomllib.loads(load_scene("test_problem").source)
NAN, INF = float("nan"), float("inf")


def _sec(d):
    return d["mainline"]["section"][0]


def _set(path, value):
    """Mutation setting d[path...] = value (path: tuple of keys / indices)."""
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return f


def _del_set(path, drop, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node.pop(drop)
        node[path[-1]] = value
    return f


def _add_block(d):
    d["block"] = [{"name": "blk", "nodes": [1], "mass": 0.0, "density": 2400.0,
                   "line": dict(d["buoy"][0]["line"])}]
    d["block"][0]["line"].pop("length")


M, S = "mainline.section[1]", ("mainline", "section", 0)   # error labels are 1-based

# (id, mutation, expected key path, expected value text in the message)
CASES = [
    # zero / negative / non-finite material and geometry
    ("E_zero", _set(S + ("E",), 0), f"{M}.E", "0.0"),
    ("E_negative", _set(S + ("E",), -1.0e6), f"{M}.E", "-1000000.0"),
    ("EA_negative", _del_set(S + ("EA",), "E", -5.0), f"{M}.EA", "-5.0"),
    ("E_and_EA_both", _set(S + ("EA",), 1.0e3), f"{M}.EA", "1000.0"),
    ("length_zero", _set(S + ("length",), 0.0), f"{M}.length", "0.0"),
    ("length_negative", _set(S + ("length",), -10.0), f"{M}.length", "-10.0"),
    ("mass_zero", _set(S + ("mass_per_length",), 0.0), f"{M}.mass_per_length", "0.0"),
    ("mass_nan", _set(S + ("mass_per_length",), NAN), f"{M}.mass_per_length", "nan"),
    ("diameter_negative", _set(S + ("diameter",), -0.02), f"{M}.diameter", "-0.02"),
    ("diameter_inf", _set(S + ("diameter",), INF), f"{M}.diameter", "inf"),
    ("E_minus_inf", _set(S + ("E",), -INF), f"{M}.E", "-inf"),
    ("damping_too_large", _set(S + ("damping_ratio",), 5.0), f"{M}.damping_ratio", "5.0"),
    ("Cdn_negative", _set(S + ("Cdn",), -1.2), f"{M}.Cdn", "-1.2"),
    ("segments_zero", _set(S + ("segments",), 0), f"{M}.segments", "0"),
    ("buoy_diameter_zero", _set(("buoy", 0, "diameter"), 0.0), "buoy[1].diameter", "0.0"),
    ("buoy_length_negative", _set(("buoy", 0, "length"), -1.0), "buoy[1].length", "-1.0"),
    ("sock_density_nan", _set(("sock", 0, "density"), NAN), "sock[1].density", "nan"),
    ("buoy_line_E_negative", _set(("buoy", 0, "line", "E"), -1.0), "buoy[1].line.E", "-1.0"),
    ("sock_line_length_zero", _set(("sock", 0, "line", "length"), 0.0), "sock[1].line.length", "0.0"),
    ("block_mass_zero", _add_block, "block[1].mass", "0.0"),
    ("depth_negative", _set(("environment", "depth"), -10.0), "environment.depth", "-10.0"),
    ("density_nan", _set(("environment", "density"), NAN), "environment.density", "nan"),
    ("gravity_inf", _set(("environment", "gravity"), INF), "environment.gravity", "inf"),
    ("current_negative", _set(("current", "speed"), -1.0), "current.speed", "-1.0"),
    ("current_nan", _set(("current", "speed"), NAN), "current.speed", "nan"),
    ("waypoint_nan", _set(("mainline", "waypoints", 1), [-2.25, NAN, -6.0]),
     "mainline.waypoints[2][2]", "nan"),
    # unknown keys at several levels
    ("unknown_top", _set(("colour",), "red"), "colour", "'red'"),
    ("unknown_environment", _set(("environment", "salinity"), 35.0), "environment.salinity", "35.0"),
    ("unknown_section", _set(S + ("Cd",), 1.0), f"{M}.Cd", "1.0"),
    ("unknown_body_line", _set(("buoy", 0, "line", "colour"), "red"), "buoy[1].line.colour", "'red'"),
    ("unknown_anchor_key", _set(("anchor", 0, "mass"), 3.0), "anchor[1].mass", "3.0"),
    # wrong types
    ("segments_float", _set(S + ("segments",), 3.5), f"{M}.segments", "3.5"),
    ("segments_string", _set(S + ("segments",), "3"), f"{M}.segments", "'3'"),
    ("segments_bool", _set(S + ("segments",), True), f"{M}.segments", "True"),
    ("diameter_string", _set(S + ("diameter",), "0.02"), f"{M}.diameter", "'0.02'"),
    ("position_short", _set(("anchor", 0, "position"), [1.0, 2.0]), "anchor[1].position", "[1.0, 2.0]"),
    ("position_string", _set(("anchor", 0, "position"), "origin"), "anchor[1].position", "'origin'"),
    ("init_static_string", _set(("init", "static"), "yes"), "init.static", "'yes'"),
    ("environment_not_table", _set(("environment",), 10.0), "environment", "10.0"),
    ("solver_method", _set(("solver", "method"), "euler"), "solver.method", "'euler'"),
    ("rtol_zero", _set(("solver", "rtol"), 0.0), "solver.rtol", "0.0"),
    ("newton_refresh_negative", _set(("solver", "newton_refresh"), -1), "solver.newton_refresh", "-1"),
    ("newton_tol_above_one", _set(("solver", "newton_tol"), 2.0), "solver.newton_tol", "2.0"),
    ("wave_theory", _set(("wave", "theory"), "cnoidal"), "wave.theory", "'cnoidal'"),
    # names and node selections
    ("unknown_anchor", _set(("mainline", "start"), "middle"), "mainline.start", "'middle'"),
    ("nodes_out_of_range", _set(("sock", 0, "nodes"), [1, 3]), "sock[1].nodes", "[1, 3]"),
    ("nodes_zero", _set(("buoy", 0, "nodes"), [0, 1]), "buoy[1].nodes", "[0, 1]"),
    ("nodes_reversed", _set(("sock", 0, "nodes"), "2-1"), "sock[1].nodes", "'2-1'"),
    ("nodes_duplicated", _set(("buoy", 0, "nodes"), [1, 1]), "buoy[1].nodes", "[1, 1]"),
    ("nodes_bad_string", _set(("buoy", 0, "nodes"), "1-x"), "buoy[1].nodes", "'1-x'"),
    # structure below the seabed (seabed at z = -10 m)
    ("waypoint_below_seabed", _set(("mainline", "waypoints", 1), [-2.25, 0.0, -12.0]),
     "mainline.waypoints[2]", "[-2.25, 0.0, -12.0]"),
    ("anchor_below_seabed", _set(("anchor", 0, "position"), [-5.5, 0.0, -11.0]),
     "mainline.start", "[-5.5, 0.0, -11.0]"),
    ("buoy_names_duplicated", lambda d: d["buoy"].append(dict(d["buoy"][0])), "buoy",
     "['cylinder', 'cylinder']"),
    ("experiment_reversed", _set(("experiment", "stop"), -1.0), "experiment.stop", "-1.0"),
]


@pytest.mark.parametrize("mutate, path, value", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scene(mutate, path, value):
    d = copy.deepcopy(BASE)
    mutate(d)
    with pytest.raises(SceneError) as exc:
        scene_from_dict(d)
    msg = str(exc.value)
    assert path in msg, msg
    assert value in msg, msg
    assert exc.value.path == path


def test_sock_names_duplicated_path():
    d = copy.deepcopy(BASE)
    d["sock"].append(dict(d["sock"][0]))
    with pytest.raises(SceneError) as exc:
        scene_from_dict(d)
    assert exc.value.path == "sock"


def test_enough_cases():
    assert len(CASES) >= 30


def test_bad_toml_text():
    with pytest.raises(SceneError) as exc:
        load_scene("name = 'x'\n[environment\n")
    assert "<scene>" in str(exc.value)


# ---------------------------------------------------------------------- breaking wave
def _breaking_limit(T: float, h: float, g: float = 9.81) -> float:
    """Miche: H_max = 0.142 L tanh(k h), k from w^2 = g k tanh(k h) (Newton, by hand)."""
    w = 2 * math.pi / T
    k = w * w / g
    for _ in range(50):
        f = g * k * math.tanh(k * h) - w * w
        df = g * math.tanh(k * h) + g * k * h / math.cosh(k * h) ** 2
        k -= f / df
    return 0.142 * math.tanh(k * h) * 2 * math.pi / k


def _wave_scene(height: float):
    d = copy.deepcopy(BASE)
    d["wave"] = {"theory": "airy", "height": height, "period": 2.0}
    return d


def test_breaking_wave_refused_at_load():
    Hmax = _breaking_limit(2.0, 10.0)
    assert Hmax == pytest.approx(0.142 * 9.81 * 4 / (2 * math.pi), rel=1e-3)   # deep water
    with pytest.raises(WaveError) as exc:
        scene_from_dict(_wave_scene(3.0))
    msg = str(exc.value)
    assert isinstance(exc.value, SceneError)
    assert "wave.height" in msg and "3.0" in msg
    assert f"{Hmax:.4g}" in msg, msg             # the height limit for this period and depth
    assert "0.142" in msg


def test_wave_below_limit_accepted():
    d = _wave_scene(0.8 * _breaking_limit(2.0, 10.0))
    d["init"] = {"static": False}
    sim = Simulator(scene_from_dict(d))
    sim.initialize()


def test_breaking_wave_refused_by_scene():
    d = copy.deepcopy(BASE)
    d["wave"] = {"theory": "airy", "height": 3.0, "period": 2.0}
    with pytest.raises(WaveError) as exc:
        scene_from_dict(d)
    assert "wave.height" in str(exc.value) and "3.0" in str(exc.value)


def test_breaking_wave_set_refused_at_initialization():
    """Hosts set parameters in any order (a longer period may follow), so the steepness
    check on a set wave runs when the parameters are complete: at initialize()."""
    d = copy.deepcopy(BASE)
    d["wave"] = {"theory": "airy", "height": 0.5, "period": 2.0}
    sim = Simulator(scene_from_dict(d, source=_toml(d)))
    sim.set("wave.height", 3.0)
    with pytest.raises(SceneError) as exc:
        sim.initialize()
    assert "wave.height" in str(exc.value) and "3.0" in str(exc.value)
    assert "0.142" in str(exc.value) or "breaking" in str(exc.value)


def _toml(d: dict) -> str:
    """Minimal TOML writer for the scene dicts used here (Simulator.set needs scene.source)."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v == INF else repr(v))
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    out: list[str] = []

    def table(prefix, t, array=False):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)
                   and not (isinstance(v, list) and v and isinstance(v[0], dict))}
        out.append(f"[[{prefix}]]" if array else f"[{prefix}]" if prefix else "")
        out.extend(f"{k} = {val(v)}" for k, v in scalars.items())
        for k, v in t.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                table(name, v)
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    table(name, item, array=True)

    table("", d)
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------- Simulator.set
SET_CASES = [
    ("EA_negative", "mainline.EA", -1.0, "-1.0"),
    ("EA_nan", "mainline.EA", NAN, "nan"),
    ("EA_inf", "mainline.EA", INF, "inf"),
    ("EA_string", "mainline.EA", "stiff", "'stiff'"),
    ("current_bool", "current.speed", True, "True"),
    ("current_too_fast", "current.speed", 25.0, "25.0"),
    ("unknown_name", "mainline.colour", 1.0, "1.0"),
    ("output_not_settable", "anchor[1].force[1]", 1.0, "1.0"),
    ("buoy_mass_negative", "buoy.cylinder.mass", -2.0, "-2.0"),
    ("diameter_zero", "mainline.diameter", 0.0, "0.0"),       # passes the range, refused by the scene
    ("sock_length_zero", "sock.cylinder.length", 0.0, "0.0"),
    ("solver_method", "solver.method", "euler", "'euler'"),
    ("method_not_string", "solver.method", 3, "3"),
]


@pytest.mark.parametrize("name, value, text", [c[1:] for c in SET_CASES], ids=[c[0] for c in SET_CASES])
def test_simulator_set_bad_value(name, value, text):
    sim = Simulator(load_scene("test_problem"))
    with pytest.raises(SceneError) as exc:
        sim.set(name, value)
    msg = str(exc.value)
    assert name in msg and text in msg, msg
    # the refused value left the simulator unchanged and usable
    assert sim.scene is sim.base_scene


def test_simulator_set_after_initialize_refused():
    sim = Simulator(load_scene("test_problem"))
    sim.set("init.static", False)
    sim.initialize()
    with pytest.raises(SceneError) as exc:
        sim.set("mainline.EA", 500.0)
    assert "mainline.EA" in str(exc.value) and "500.0" in str(exc.value)


def test_simulator_set_boolean_wrong_type():
    sim = Simulator(load_scene("test_problem"))
    with pytest.raises(SceneError) as exc:
        sim.set("init.static", "no")
    assert "init.static" in str(exc.value) and "'no'" in str(exc.value)


def test_a_body_parameter_replaces_the_scenes_alternative_keys():
    """Setting ``buoy.<g>.buoyancy`` on a buoy given by its density keeps its mass and sets its
    volume to buoyancy / rho (the spec's ``replaces``/``fills``); ``mainline.EA`` on a line
    given by E replaces E."""
    import tomllib
    from model.scene.loader import SCENE_DIR
    from model.simulator import Simulator
    d = tomllib.loads((SCENE_DIR / "test_problem.toml").read_text())
    buoy = d["buoy"][0] if isinstance(d["buoy"], list) else d["buoy"]
    mass = 30.0
    for alt in ("volume", "buoyancy", "weight_factor"):
        buoy.pop(alt, None)
    buoy["mass"], buoy["density"] = mass, 300.0            # volume = 0.1 m^3 from the density
    sec = d["mainline"]["section"][0] if isinstance(d["mainline"]["section"], list) else d["mainline"]["section"]
    sec.pop("EA", None)
    sec["E"] = 1.0e9                                         # EA from E and the diameter
    text = _toml(d)
    sim = Simulator(load_scene(text))
    name = buoy["name"]
    sim.set(f"buoy.{name}.buoyancy", 150.0)                # kg of displaced water
    sim.set("mainline.EA", 2.5e6)
    g = next(b for b in sim.scene.buoys if b.name == name)
    assert g.mass == mass
    assert g.volume == pytest.approx(150.0 / sim.scene.environment.density, rel=1e-12)
    assert sim.scene.mainline.sections[0].props.EA == 2.5e6
