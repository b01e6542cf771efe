"""The fish net of §4 (scene kind "net"): loads against hand formulas, statics against closed
forms, moving supports against the quasi-static limit, long runs, the screen model, the scene.

Reference numbers are computed here from the scene's input values with scalar formulas, not
with the model's force functions.
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from model.errors import SceneError, WaveError
from model.net.grid import knot_index
from model.components.screen import ScreenPanels
from model.kinds import make_system
from model.system import System
from model.scene import load_scene
from model.simulator import Simulator
from model.solvers import make_solver
from model.solvers.static import StaticSolver

ROOT = Path(__file__).resolve().parent.parent
RHO, G_ACC = 1025.0, 9.81


# ----------------------------------------------------------------------------- scene text
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def _toml(d: dict, prefix: str = "") -> str:
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        name = f"{prefix}.{k}" if prefix else k
        out += f"\n[{name}]\n" + _toml(v, name)
    return out


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


BASE = {
    "name": "test_net", "kind": "net",
    "environment": {"depth": 50.0, "density": RHO, "gravity": G_ACC},
    "current": {"speed": 0.0},
    "wave": {"theory": "none"},
    "net": {
        "longitudinal_lines": 4, "transverse_lines": 5, "mesh_size": [0.02, 0.025],
        "mesh_grouping": 10.0, "hydrodynamics": "morison",
        "twine": {"EA": 2000.0, "diameter": 0.002, "mass_per_length": 0.004, "Cdn": 1.2,
                  "Cdt": 0.1, "damping_ratio": 0.2},
        "knot": {"diameter": 0.004, "mass": 4e-5, "Cd": 0.5, "Ca": 0.5},
        "placement": {"origin": [0.0, 0.0, -1.0], "alpha_direction": [0.0, 1.0, 0.0],
                      "k_direction": [0.0, 0.0, -1.0]},
        "edge": {"top": {"support": "fixed"}, "bottom": {"support": "free"},
                 "left": {"support": "free"}, "right": {"support": "free"}},
    },
    "solver": {"method": "sdirk", "rtol": 1e-5, "atol": 1e-7, "max_step": 0.05},
}


def scene_text(**over) -> str:
    return _toml(_merge(BASE, over))


def make(**over):
    return load_scene(scene_text(**over))


FREE = {"top": {"support": "free"}, "bottom": {"support": "free"}, "left": {"support": "free"},
        "right": {"support": "free"}}
FRAME = {e: {"support": "fixed"} for e in ("top", "bottom", "left", "right")}


def static(system, tol=1e-8):
    res = StaticSolver(system, tol=tol).solve(system.initial_state())
    assert res.converged, res.residual
    return res.x


# ----------------------------------------------------------------------------- layout
def test_knot_numbering_is_eq_38():
    sc = make()
    s = make_system(sc)
    net = sc.net
    n, nu = net.n, net.nu
    sa, sk = net.spacing
    x0 = s.initial_state()
    for k in (1, 3, n):
        for a in (1, 2, nu):
            for i in (1, 2, 3):
                q = x0[3 * n * (a - 1) + 3 * (k - 1) + i - 1]
                expect = [0.0, a * sa, -1.0 - k * sk][i - 1]
                assert q == pytest.approx(expect, abs=1e-12)
            assert knot_index(net, k, a) == n * (a - 1) + k - 1
    assert s.component_name(3 * knot_index(net, 3, 2) + 1) == "knot A^{3,2}"
    assert s.component_name(3 * n * nu + 3 * knot_index(net, n, nu)) == f"knot A^{{{n},{nu}}}"
    assert s.after_step(0.0, x0) is False
    assert s.jac_sparsity.shape == (s.n, s.n)


# ----------------------------------------------------------------------------- Morison loads
def _panel_counts(sc):
    net = sc.net
    n, nu = net.n, net.nu
    return n * (nu - 1), nu * (n - 1)          # segments along alpha, along k (free edges)


@pytest.mark.parametrize("direction", [0.0, 30.0])
def test_flat_panel_morison_drag_equals_hand_formula(direction):
    """Flat panel, all edges free, at rest in a uniform current: twines + knots by hand."""
    U = 1.5
    sc = make(current={"speed": U, "direction": direction}, net={"edge": FREE})
    s = make_system(sc)
    F = s.evaluate(0.0, s.initial_state()).hydro.sum(axis=0)
    G, d, a_al, a_k = 10.0, 0.002, 0.02, 0.025
    n_al, n_k = _panel_counts(sc)
    L_al, L_k = G * a_al, G * a_k                 # numerical segment lengths
    D = G * d                                     # drag diameter of G twines
    b = math.radians(direction)
    u = U * np.array([math.cos(b), math.sin(b), 0.0])
    ref = np.zeros(3)
    # twines along alpha (y): tangential part u_y, normal part u_x
    ref += n_al * np.array([0.5 * RHO * 1.2 * D * L_al * u[0] * abs(u[0]),
                            0.5 * RHO * 0.1 * math.pi * D * L_al * u[1] * abs(u[1]), 0.0])
    # twines along k (z): all normal
    ref += n_k * 0.5 * RHO * 1.2 * D * L_k * U * u
    # knots: G^2 spheres each
    n_knots = sc.net.n * sc.net.nu
    ref += n_knots * G * G * 0.5 * RHO * 0.5 * math.pi * 0.004 ** 2 / 4 * U * u
    np.testing.assert_allclose(F, ref, rtol=1e-12, atol=1e-9)


def test_framed_stiff_panel_reactions_carry_the_knot_drag():
    """Very stiff panel in a frame, static under current: the supports carry the drag applied
    to the knots, which is the twine drag of the knot halves of every segment (the halves at
    the supports go to the supports directly) plus the knot drag."""
    U = 1.0
    sc = make(current={"speed": U}, net={"edge": FRAME, "twine": {"EA": 1e6},
                                         "knot": {"mass": 0.0, "diameter": 0.0}})
    s = make_system(sc)
    # the residual is an acceleration: with k/m ~ 3e9 1/s^2 its round-off floor is ~1e-6 m/s^2
    x = static(s, tol=1e-5)
    ev = s.evaluate(0.0, x)
    G, d = 10.0, 0.002
    n, nu = sc.net.n, sc.net.nu
    L_al, L_k = G * 0.02, G * 0.025
    # knot-to-knot segments count whole, knot-to-support segments half
    length = (n * (nu - 1) + n) * L_al + (nu * (n - 1) + nu) * L_k
    ref = 0.5 * RHO * 1.2 * G * d * length * U ** 2
    R = ev.point_force[s.layout.n_nodes:].sum(axis=0)
    bulge = np.abs(x[s.layout.s_pos].reshape(-1, 3)[:, 0]).max()
    assert bulge < 0.01 * G * 0.02 * (nu + 1)            # stiff: the panel stays nearly flat
    # twines tilt by ~4 bulge/width: drag within 1e-3 of the flat panel's
    assert R[0] == pytest.approx(ref, rel=1e-3)
    np.testing.assert_allclose(R, ev.hydro.sum(axis=0) + [0, 0, s.node_weight.sum()], rtol=1e-7, atol=1e-6)
    # vertical balance: the supports carry the knots' submerged weight
    w = G * (0.004 - RHO * math.pi * d ** 2 / 4) * G_ACC
    assert R[2] == pytest.approx(-w * length, rel=1e-3)


# ----------------------------------------------------------------------------- statics
def test_single_hanging_line_matches_elastic_chain_closed_form():
    """ν = 1 line of n knots hanging from A^{0,1}: node heights vs the elastic hanging chain
    z(s) = -[s + w (L s - s²/2) / EA] (exact at the nodes for the lumped chain: each segment's
    tension is the continuous one at its midpoint and the strain is linear in s)."""
    n, G, a, EA, d, mpl = 10, 2.0, 0.5, 50.0, 0.002, 0.05
    sc = make(net={"longitudinal_lines": 1, "transverse_lines": n, "mesh_size": [0.5, a],
                   "mesh_grouping": G, "twine": {"EA": EA, "diameter": d, "mass_per_length": mpl},
                   "knot": {"mass": 0.0, "diameter": 0.0},
                   "placement": {"origin": [0.0, 0.0, 0.0]}})
    s = make_system(sc)
    x = static(s)
    z = x[s.layout.s_pos].reshape(-1, 3)[:, 2] - 0.0
    L0 = G * a
    Ltot = n * L0
    w = G * (mpl - RHO * math.pi * d ** 2 / 4) * G_ACC       # submerged weight per length [N/m]
    s_k = L0 * np.arange(1, n + 1)
    z_ref = -(s_k + w * (Ltot * s_k - s_k ** 2 / 2) / (G * EA))
    np.testing.assert_allclose(z, z_ref, rtol=0, atol=1e-7)
    assert -z_ref[-1] - Ltot > 0.03 * Ltot                     # the stretch is significant
    # horizontal positions unchanged
    np.testing.assert_allclose(x[s.layout.s_pos].reshape(-1, 3)[:, :2], s.structure.builder.x0_knots[:, :2], atol=1e-9)


def test_free_bottom_net_top_reaction_is_its_submerged_weight():
    """The top edge output carries the whole net: knots, twines between knots and the half
    segments lumped at the supports (whose weight the outputs add, as for the longline)."""
    sc = make()
    s = make_system(sc)
    x = static(s)
    out = Simulator(sc).kind.compute_outputs(s, x, 0.0)
    G, d, mpl = 10.0, 0.002, 0.004
    n, nu = sc.net.n, sc.net.nu
    L_al, L_k = G * 0.02, G * 0.025
    twine = (n * (nu - 1)) * L_al + nu * n * L_k                      # every twine
    w_tw = G * (mpl - RHO * math.pi * d ** 2 / 4) * G_ACC
    knot = n * nu * G * G * (4e-5 - RHO * math.pi * 0.004 ** 3 / 6) * G_ACC
    W = w_tw * twine + knot
    assert out["edge.top.force[3]"] == pytest.approx(-W, rel=1e-7)
    assert out["net.force[3]"] == pytest.approx(-W, rel=1e-7)
    assert abs(out["edge.top.force[1]"]) < 1e-6 and abs(out["edge.top.force[2]"]) < 1e-6
    # the knots hang straight below their supports
    pos = x[s.layout.s_pos].reshape(-1, 3)
    np.testing.assert_allclose(pos[:, :2], s.structure.builder.x0_knots[:, :2], atol=1e-8)
    assert np.all(pos[:, 2] < s.structure.builder.x0_knots[:, 2])


# ----------------------------------------------------------------------------- moving supports
@pytest.mark.slow
def test_sinusoidal_top_edge_reaction_follows_quasi_static_limit():
    """Top edge moved vertically, A sin(ωt + 90°), in still water with no drag: at a period far
    above the axial natural periods the net moves rigidly and the top reaction is
    R_z = -W + M_eff A ω² sin(ωt + φ) (in phase with the displacement, the 1-DOF lag
    2ζ ω/ω_n ~ 1e-4 rad is below the tolerance)."""
    A, T, phase = 0.05, 2.0, 90.0
    over = dict(net={"longitudinal_lines": 3, "transverse_lines": 3,
                     "twine": {"Cdn": 0.0, "Cdt": 0.0, "mass_per_length": 0.05},
                     "knot": {"Cd": 0.0},
                     "edge": {"top": {"support": "sinusoid", "amplitude": [0.0, 0.0, A],
                                      "period": T, "phase": phase}}},
                # the solver's error must sit well below what is asserted: at rtol 1e-5 the phase
                # lag is 0.54 deg; at 1e-6 0.04-0.1 deg and the amplitude 1.2e-3 to 2.1e-3 off
                # depending on the step sequence; at 1e-7 0.006 deg and 9e-5
                solver={"method": "sdirk", "rtol": 1e-7, "atol": 1e-9, "max_step": 0.05})
    sc = make(**over)
    sim = Simulator(sc)
    sim.initialize()
    s = sim.system
    w = 2 * math.pi / T
    ts, R = [], []
    t = 0.0
    dt = 0.02
    while t < 3 * T - 1e-9:
        sim.advance(t, dt)
        t += dt
        ts.append(t); R.append(sim.get("edge.top.force[3]"))
    ts, R = np.array(ts), np.array(R)
    m = ts > T                                            # after the start transient
    X = np.column_stack([np.ones(m.sum()), np.sin(w * ts[m] + math.radians(phase)),
                         np.cos(w * ts[m] + math.radians(phase))])
    c, *_ = np.linalg.lstsq(X, R[m], rcond=None)
    # hand values: knots' mass, added mass and submerged weight
    G, d, mpl = 10.0, 0.002, 0.05
    n, nu = 3, 3
    L_al, L_k = G * 0.02, G * 0.025
    twine = (n * (nu - 1)) * L_al + (nu * (n - 1) + 0.5 * nu) * L_k    # knot shares (moving mass)
    Vk = math.pi * 0.004 ** 3 / 6
    M = G * mpl * twine + n * nu * G * G * (4e-5 + 0.5 * RHO * Vk)
    twine_all = twine + 0.5 * nu * L_k                                   # + halves at the supports
    W = (G * (mpl - RHO * math.pi * d ** 2 / 4) * twine_all + n * nu * G * G * (4e-5 - RHO * Vk)) * G_ACC
    assert c[0] == pytest.approx(-W, rel=1e-4)
    amp, lag = math.hypot(c[1], c[2]), math.atan2(-c[2], c[1])
    assert amp == pytest.approx(M * A * w ** 2, rel=2e-3)
    assert abs(math.degrees(lag)) < 0.5
    # the support points where the f of the last state put them (the one-kernel f moves them
    # in C: the Python supports' displacement is the group-by-group f's)
    ev = s.evaluation_view(t, sim.x)
    top = s.supports.sets[0].points
    np.testing.assert_allclose(ev.P[top, 2] - s.supports.sets[0].home[:, 2],
                               A * math.sin(w * t + math.radians(phase)), rtol=0, atol=1e-12)


def test_table_and_driven_edges():
    sc = make(net={"edge": {"top": {"support": "table", "times": [0.0, 1.0, 3.0],
                                    "displacements": [[0, 0, 0], [0.1, 0, 0], [0.1, 0.2, 0]]},
                            "bottom": {"support": "driven"}}})
    s = make_system(sc)
    top = s.supports.sets[0]
    P, V = s.supports.points_at(2.0)
    i = top.points - s.layout.n_nodes
    np.testing.assert_allclose(P[i] - top.home, [[0.1, 0.1, 0.0]] * len(i), atol=1e-12)
    # shape-preserving cubic: zero slope at the knot t = 1 (the x offset stops there, the y offset
    # starts) and at the end t = 3, so y is 3s^2 - 2s^3 over [1, 3]: y' = 1.5 * 0.2 / 2 mid-way
    np.testing.assert_allclose(V[i], [[0.0, 0.15, 0.0]] * len(i), atol=1e-12)
    P, V = s.supports.points_at(5.0)
    np.testing.assert_allclose(P[i] - top.home, [[0.1, 0.2, 0.0]] * len(i), atol=1e-12)
    assert np.all(V[i] == 0)
    # driven bottom edge through the Simulator's inputs
    sim = Simulator(sc)
    names = {v.name for v in sim.variables() if v.causality == "input"}
    assert {"bottom.position[1]", "bottom.velocity[3]"} <= names
    sim.set("init.static", False)
    sim.initialize()
    sim.set("bottom.position[1]", 0.3)
    sim.set("bottom.velocity[1]", 0.1)
    P, V = sim.system.supports.points_at(0.0)
    j = sim.system.supports.sets[1].points - sim.system.layout.n_nodes
    np.testing.assert_allclose(P[j] - sim.system.supports.sets[1].home, [[0.3, 0, 0]] * len(j))
    np.testing.assert_allclose(V[j], [[0.1, 0, 0]] * len(j))


# ----------------------------------------------------------------------------- screen model
def _loland(Sn, th):
    cd = 0.04 + (-0.04 + 0.33 * Sn + 6.54 * Sn ** 2 - 4.88 * Sn ** 3) * math.cos(th)
    cl = (-0.05 * Sn + 2.3 * Sn ** 2 - 1.76 * Sn ** 3) * math.sin(2 * th)
    return cd, cl


@pytest.mark.parametrize("direction", [0.0, 30.0, 60.0])
def test_screen_panel_against_loland_and_morison(direction):
    U = 1.0
    common = dict(current={"speed": U, "direction": direction},
                  net={"edge": FREE, "longitudinal_lines": 8, "transverse_lines": 8,
                       "mesh_size": [0.025, 0.025], "twine": {"diameter": 0.0025}})
    scr = make(**_merge(common, {"net": {"hydrodynamics": "screen"}}))
    mor = make(**common)
    s_s, s_m = make_system(scr), make_system(mor)
    Fs = s_s.evaluate(0.0, s_s.initial_state()).hydro.sum(axis=0)
    Fm = s_m.evaluate(0.0, s_m.initial_state()).hydro.sum(axis=0)
    # screen by hand: (n-1)(nu-1) panels of (G a)^2, normal x, flow at theta from the normal
    Sn = 2 * 0.0025 / 0.025 - (0.0025 / 0.025) ** 2
    A = 7 * 7 * (10 * 0.025) ** 2
    th = math.radians(direction)
    cd, cl = _loland(Sn, th)
    e_u = np.array([math.cos(th), math.sin(th), 0.0])
    e_l = np.array([math.sin(th), -math.cos(th), 0.0])      # toward the normal, across the flow
    ref = 0.5 * RHO * A * U ** 2 * (cd * e_u + cl * e_l)
    np.testing.assert_allclose(Fs, ref, rtol=1e-12, atol=1e-9)
    # both load the panel mostly along its normal; per unit panel area they agree to ~20 %
    # (Løland's C_D(Sn = 0.19) = 0.265 vs Morison Cdn Sn + knots ~ 0.25 at theta = 0)
    # at 60° the screen load along x is ~25 % above Morison's (cross-flow on the twines)
    interior = 7 * 7 / (8 * 7)      # Morison counts the edge twines of the free panel too
    assert Fs[0] == pytest.approx(Fm[0] * interior, rel=0.2 if direction <= 30 else 0.35)
    if direction > 0:
        assert Fs[1] / Fs[0] < math.tan(th) and Fm[1] / Fm[0] < math.tan(th)


def test_screen_model_runs_dynamically_in_a_frame():
    sc = make(current={"speed": 1.0}, net={"edge": FRAME, "hydrodynamics": "screen"})
    sim = Simulator(sc)
    sim.initialize()
    sim.advance(0.0, 1.0)
    out = sim.outputs()
    assert out["net.force[1]"] == pytest.approx(out["net.drag[1]"], rel=1e-3)
    assert out["net.drag[1]"] > 0


# ----------------------------------------------------------------------------- the scene
def _shipped_with(**over) -> str:
    import tomllib
    raw = tomllib.loads((ROOT / "model/scenes/net_20x20.toml").read_text())
    return _toml(_merge(raw, over))


def test_paper_wave_is_refused_as_breaking():
    text = _shipped_with(wave={"height": 2.0, "wavelength": 3.0})
    with pytest.raises(WaveError) as ei:
        load_scene(text)
    msg = str(ei.value)
    assert "wave.height" in msg and "breaking limit" in msg
    assert "4.69 times" in msg and "H <= 0.426 m" in msg


def test_shipped_scene_and_variables():
    sc = load_scene("net_20x20")
    assert sc.kind == "net" and sc.net.n == 20 and sc.net.nu == 20
    assert sc.wave.period == pytest.approx(2 * math.pi / math.sqrt(G_ACC * 2 * math.pi / 3.0), rel=1e-6)
    sim = Simulator(sc)
    names = [v.name for v in sim.variables()]
    for p in ("env.depth", "current.speed", "wave.height", "wave.wavelength", "net.EA", "net.diameter",
              "net.mass_per_length", "solver.rtol", "init.static"):
        assert p in names
    for o in ("edge.top.force[1]", "edge.right.force[3]", "net.force[2]", "net.tension_max", "net.drag[1]"):
        assert o in names
    assert not any(n.startswith("knot[") for n in names)
    sim.set("net.EA", 7000.0)
    assert sim.scene.net.twine.EA == 7000.0
    sim.set("wave.height", 1.0)               # above the breaking limit for L = 3 m: the wave
    with pytest.raises(SceneError) as ei:     # rule is cross-field, checked at initialization
        sim.initialize()
    assert ei.value.path == "wave.height" and "H <= 0.426 m" in str(ei.value)
    knots = Simulator(load_scene(_shipped_with(outputs={"knots": True})))
    kn = [v.name for v in knots.variables() if v.name.startswith("knot[")]
    assert len(kn) == 3 * 400 and "knot[20,20].position[3]" in kn


@pytest.mark.parametrize("over, path", [
    ({"net": {"edge": {"top": {"support": "glued"}}}}, "net.edge.top.support"),
    ({"net": {"edge": {"top": {"support": "table", "times": [0.0, 0.0], "displacements": [[0, 0, 0], [0, 0, 1]]}}}},
     "net.edge.top.times"),
    ({"net": {"mesh_size": [0.02, -1.0]}}, "net.mesh_size[2]"),   # 1-based
    ({"net": {"placement": {"k_direction": [0.0, 1.0, 1.0]}}}, "net.placement.k_direction"),
    ({"net": {"hydrodynamics": "potential"}}, "net.hydrodynamics"),
    ({"net": {"knot": {"mass": 1e-4, "colour": "red"}}}, "net.knot.colour"),
    ({"net": {"placement": {"origin": [0.0, 0.0, -49.0]}}}, "net.placement.origin"),
])
def test_bad_scene_values_name_the_key(over, path):
    with pytest.raises(SceneError) as ei:
        make(**over)
    assert ei.value.path == path


# ----------------------------------------------------------------------------- long runs
@pytest.mark.slow
def test_coarse_net_100_s_in_current_and_waves():
    text = _shipped_with(net={"longitudinal_lines": 6, "transverse_lines": 6, "mesh_grouping": 60.0})
    sim = Simulator(load_scene(text))
    sim.initialize()
    t = 0.0
    drag = []
    while t < 100.0 - 1e-9:
        sim.advance(t, 1.0)
        t += 1.0
        drag.append(sim.get("net.drag[1]"))
        assert all(np.isfinite(v) for v in sim.outputs().values())
    assert np.all(np.isfinite(sim.x))
    drag = np.array(drag)
    assert drag.min() > 0.9 * drag.mean() and drag.max() < 1.1 * drag.mean()


@pytest.mark.slow
def test_net_20x20_runs_in_current_and_waves():
    sim = Simulator(load_scene("net_20x20"))
    sim.initialize()
    t0 = time.perf_counter()
    t = 0.0
    while t < 4.0 - 1e-9:
        sim.advance(t, 0.1)
        t += 0.1
    assert time.perf_counter() - t0 < 60.0
    out = sim.outputs()
    assert all(np.isfinite(v) for v in out.values())
    # 2 m/s on a 10.5 m panel of solidity 0.19: ~5e4 N, carried by the frame
    assert 4e4 < out["net.drag[1]"] < 6e4
    assert out["net.force[1]"] == pytest.approx(out["net.drag[1]"], rel=0.05)


# ----------------------------------------------------------------------------- the example
def test_example_writes_the_profile_png(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples/net.py"), "--out", str(tmp_path),
                        "--duration", "0.5", "--lines", "6"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr
    png = tmp_path / "net_profile.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------------------- Jacobian
@pytest.mark.parametrize("hyd", ["morison", "screen"])
def test_analytic_jacobian_matches_finite_differences(hyd):
    from model.solvers.jacobian import ColoredJacobian
    s = make_system(make(current={"speed": 1.0, "direction": 20.0},
                       net={"edge": FRAME, "hydrodynamics": hyd}))
    rng = np.random.default_rng(1)
    x = s.initial_state()
    n = s.n // 2
    x[:n] += 0.01 * rng.standard_normal(n)
    x[n:] = 0.1 * rng.standard_normal(n)
    Ja = s.jacobian(0.3, x).toarray()
    Jf = ColoredJacobian(s.fun, s.jac_sparsity)(0.3, x).toarray()
    # screen: panel normals held fixed in the analytic position block (documented)
    tol_q = 1e-7 if hyd == "morison" else 1e-4
    assert np.abs(Ja[n:, :n] - Jf[n:, :n]).max() < tol_q * np.abs(Jf[n:, :n]).max()
    assert np.abs(Ja[n:, n:] - Jf[n:, n:]).max() < 1e-5 * np.abs(Jf[n:, n:]).max()
    np.testing.assert_array_equal(Ja[:n], Jf[:n])
    assert np.all(s.jac_sparsity.toarray()[Ja != 0] != 0)     # within the declared pattern


@pytest.mark.slow
def test_state_round_trip_is_bitwise():
    sc = make(current={"speed": 0.5}, net={"edge": {"top": {"support": "sinusoid", "amplitude": [0.1, 0, 0],
                                                             "period": 3.0}}})
    sim = Simulator(sc)
    sim.initialize()
    sim.advance(0.0, 0.5)
    state = sim.get_state()
    sim.advance(0.5, 0.5)
    ref = sim.outputs(), sim.x.copy()
    sim.set_state(state)
    sim.advance(0.5, 0.5)
    assert sim.outputs() == ref[0]
    np.testing.assert_array_equal(sim.x, ref[1])


def _dense_jacobian(s: System, t: float, x: np.ndarray) -> np.ndarray:
    """df/dx assembled densely, segment by segment and knot by knot, from the force functions'
    blocks (Morison) or central differences of the panel forces in the knot velocities (screen):
    the obvious assembly the cached-pattern ``model.jacobian.Jacobian`` must reproduce."""
    from model.components.morison import cylinder_drag_jacobian
    from model.components.springs import axial_springs, axial_springs_jacobian
    N, sg = s.layout.n_nodes, s.structure.seg
    n3 = 3 * N
    pos, vel = x[:n3].reshape(N, 3), x[n3:].reshape(N, 3)
    Ps, Vs = s.supports.points_at(t)
    P, V = np.vstack([pos, Ps]), np.vstack([vel, Vs])
    sp = axial_springs(P[sg.a], P[sg.b], V[sg.a], V[sg.b], sg.L0, sg.k, sg.c)
    Kp, Kv = axial_springs_jacobian(sp, sg.k, sg.c)
    K, C = np.zeros((n3, n3)), np.zeros((n3, n3))

    def add(M, i, j, B):
        if i < N and j < N:
            M[3 * i:3 * i + 3, 3 * j:3 * j + 3] += B

    for e, (a, b) in enumerate(zip(sg.a, sg.b)):
        for i, j, sgn in ((a, a, -1), (a, b, 1), (b, a, 1), (b, b, -1)):
            add(K, i, j, sgn * Kp[e]); add(C, i, j, sgn * Kv[e])
    if s.scene.net.hydrodynamics == "screen":
        screen = next(g for g in s.groups if isinstance(g, ScreenPanels))
        uf = s.fluid(P, t)[0]
        for j in range(n3):       # the panel force is quadratic in u: central differences
            h = 1e-6
            Vp, Vm = V.copy(), V.copy()
            Vp[j // 3, j % 3] += h; Vm[j // 3, j % 3] -= h
            C[:, j] += (screen.knot_forces(P, Vp, uf) - screen.knot_forces(P, Vm, uf)).ravel() / (2 * h)
    else:
        u = s.fluid(pos, t)[0] - vel
        for e, (a, b) in enumerate(zip(sg.a, sg.b)):
            for k in (a, b):
                if k >= N:
                    continue
                tt, L = sp.tangent[e], sp.length[e]
                dFdu, dFdt, FL = (m[0] for m in cylinder_drag_jacobian(
                    u[k][None], tt[None], np.array([L]), sg.diameter[e:e + 1], sg.Cdt[e:e + 1],
                    sg.Cdn[e:e + 1], s.rho, 0.25))
                dF_dpb = dFdt @ (np.eye(3) - np.outer(tt, tt)) / L + np.outer(FL, tt)
                add(K, k, b, dF_dpb); add(K, k, a, -dF_dpb); add(C, k, k, -dFdu)
        c = 0.5 * s.rho * s.scene.net.knot.Cd * math.pi * s.structure.builder.knot_drag_diameter ** 2 / 4
        for k in range(N):
            m = np.linalg.norm(u[k])
            add(C, k, k, -c * (m * np.eye(3) + np.outer(u[k], u[k]) / m))
    minv = np.repeat(1.0 / (s.structure.node_mass + s.structure.node_added), 3)[:, None]
    J = np.zeros((2 * n3, 2 * n3))
    J[:n3, n3:] = np.eye(n3)
    J[n3:, :n3], J[n3:, n3:] = minv * K, minv * C
    return J


@pytest.mark.parametrize("case", ["current, frame", "waves, driven + sinusoid + free",
                                  "screen, waves, free sides"])
def test_cached_pattern_jacobian_equals_dense_assembly(case):
    """The fixed-pattern assembly (one bincount, CSR filled in place) against the dense
    reference, at states with slack and taut segments; its structure is the same at every
    state and inside ``jac_sparsity``; ``acceleration`` is its lower half."""
    waves = {"theory": "airy", "height": 1.0, "period": 4.0}
    edges = {"current, frame": FRAME,
             "waves, driven + sinusoid + free": {
                 "top": {"support": "driven"}, "bottom": {"support": "free"},
                 "left": {"support": "sinusoid", "amplitude": [0.1, 0.0, 0.05], "period": 3.0},
                 "right": {"support": "fixed"}},
             "screen, waves, free sides": {"top": {"support": "fixed"}, "bottom": {"support": "fixed"},
                                           "left": {"support": "free"}, "right": {"support": "free"}}}[case]
    net = {"edge": edges, "hydrodynamics": "screen" if case.startswith("screen") else "morison"}
    s = make_system(make(current={"speed": 1.0, "direction": 20.0}, net=net,
                       wave=waves if "waves" in case else {"theory": "none"}))
    s.supports.set_driven(0, [0.05, -0.02, 0.03], [0.2, 0.1, -0.1], 0.0)   # the driven top edge
    rng = np.random.default_rng(7)
    n = s.n // 2
    structure = None
    for t in (0.7, 1.9):
        x = s.initial_state()
        x[:n] += 0.01 * rng.standard_normal(n)
        x[n:] = 0.1 * rng.standard_normal(n)
        L = s.evaluate(t, x).springs
        assert 0 < L.taut.sum() < len(L.taut)            # both branches of tension-only springs
        J = s.jacobian(t, x)
        assert J.format == "csr" and J.has_sorted_indices
        Jref = _dense_jacobian(s, t, x)
        tol = 1e-7 if s.scene.net.hydrodynamics == "screen" else 1e-13               # screen: central differences
        assert np.abs(J.toarray() - Jref).max() <= tol * np.abs(Jref).max()
        Aq, Au, _ = s.jacobian.acceleration(t, x)
        np.testing.assert_array_equal(Aq.toarray(), J.toarray()[n:, :n])
        np.testing.assert_array_equal(Au.toarray(), J.toarray()[n:, n:])
        if structure is None:
            structure = (J.indices.copy(), J.indptr.copy())
        np.testing.assert_array_equal(J.indices, structure[0])
        np.testing.assert_array_equal(J.indptr, structure[1])
    assert np.all(s.jac_sparsity.toarray()[J.toarray() != 0] != 0)


def test_fixed_supports_are_computed_once_driven_ones_every_call():
    s = make_system(make(net={"edge": FRAME}))
    P1, _ = s.supports.points_at(0.0)
    assert s.supports.points_at(5.0)[0] is P1 and not P1.flags.writeable
    sd = make_system(make(net={"edge": {**FRAME, "bottom": {"support": "driven"}}}))
    sd.supports.set_driven(1, [0.3, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0)
    P, _ = sd.supports.points_at(0.0)
    j = sd.supports.sets[1].points - sd.layout.n_nodes
    np.testing.assert_allclose(P[j] - sd.supports.sets[1].home, [[0.3, 0.0, 0.0]] * len(j))
    sd.supports.set_driven(1, [0.0, 0.0, 0.1], [0.0, 0.0, 0.0], 0.0)
    P, _ = sd.supports.points_at(0.0)
    np.testing.assert_allclose(P[j] - sd.supports.sets[1].home, [[0.0, 0.0, 0.1]] * len(j))
