"""The free surface (model.components.free_surface) against closed forms.

- a free buoy (its line slack) floats at the draft where the displaced water equals its mass:
  the sphere cap pi h^2 (3r - h)/3 = m/rho (rigid and point rungs), a vertical cylinder
  pi r^2 h = m/rho;
- its small heave oscillation has the period 2 pi sqrt((m + A)/(rho g A_wp)), A_wp = pi h (2r - h)
  the waterplane area at the draft and A = Ca rho V_submerged the added mass of the model;
- a line node raised through the surface loses its half segments' buoyancy continuously:
  f with the surface minus f without is -(1 - smoothstep) rho g V / m, sampled finely;
- the analytic Jacobian of the new terms against central differences.
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from model.kinds import make_system
from model.scene import scene_from_dict
from model.solvers import make_solver
from model.solvers.static import StaticSolver

RHO, G = 1025.0, 9.81
LINE = {"EA": 1e5, "diameter": 0.01, "mass_per_length": 0.05}


def _free_buoy(shape: str = "sphere", fidelity: str = "rigid", Cd: float = 0.7) -> dict:
    """A buoy of 10 kg on a 15 m line to a main-line node resting on the seabed 10 m down:
    the line is slack, so the buoy floats freely."""
    buoy = {"name": "b", "nodes": [1], "shape": shape, "diameter": 0.4, "mass": 10.0,
            "fidelity": fidelity, "line": dict(LINE, length=15.0)}
    if shape == "cylinder":
        buoy.update(length=1.0, Cdn=Cd, Cdt=0.0)
    else:
        buoy["Cd"] = Cd
    return {"name": "free", "environment": {"depth": 10.0, "free_surface": True},
            "anchor": [{"name": "a", "position": [-5, 0, -10]}, {"name": "b", "position": [5, 0, -10]}],
            "mainline": {"start": "a", "end": "b", "section": [dict(LINE, segments=2, length=10.0)]},
            "buoy": [buoy]}


def _buoy_z_index(s) -> int:
    lay = s.layout
    return lay.s_rb.start + 2 if lay.n_bodies else lay.s_pos.start + 3 * 1 + 2


def _float(d: dict):
    s = make_system(scene_from_dict(d))
    x = s.initial_state()
    x[_buoy_z_index(s)] = 0.0            # start at the surface (the scene puts it 5 m above)
    res = StaticSolver(s).solve(x)
    assert res.converged
    return s, res.x


def _sphere_draft(m: float, r: float) -> float:
    """Submerged height h of a sphere: pi h^2 (3r - h)/3 = m / rho, the root in (0, 2r)."""
    roots = np.roots([-math.pi / 3.0, math.pi * r, 0.0, -m / RHO])
    return float(next(h.real for h in roots if abs(h.imag) < 1e-12 and 0.0 < h.real < 2 * r))


@pytest.mark.parametrize("fidelity", ["rigid", "point"])
def test_sphere_floats_at_its_cap_draft(fidelity):
    s, x = _float(_free_buoy("sphere", fidelity))
    h = _sphere_draft(10.0, 0.2)
    z_centre = x[_buoy_z_index(s)]
    assert z_centre == pytest.approx(0.2 - h, abs=1e-6)      # centre r - h above the SWL
    # and it floats: the line to the node on the seabed is slack
    assert abs(z_centre) < 0.2


@pytest.mark.parametrize("fidelity", ["rigid", "point"])
def test_vertical_cylinder_floats_at_its_draft(fidelity):
    s, x = _float(_free_buoy("cylinder", fidelity))
    h = 10.0 / (RHO * math.pi * 0.2 ** 2)                     # pi r^2 h = m / rho
    assert x[_buoy_z_index(s)] == pytest.approx(0.5 - h, abs=1e-6)   # centre L/2 - h up


def _zero_crossing_period(t: np.ndarray, y: np.ndarray) -> float:
    """Mean period from the upward zero crossings of y(t) (linear interpolation)."""
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    assert len(tc) >= 3
    return float(np.mean(np.diff(tc)))


@pytest.mark.slow
def test_heave_period_of_a_floating_sphere():
    d = _free_buoy("sphere", "rigid", Cd=0.0)     # no drag: the free heave oscillation
    s, x = _float(d)
    iz = _buoy_z_index(s)
    z_eq = x[iz]
    x = x.copy()
    x[iz] += 0.005                                 # 5 mm up, small against r = 0.2 m
    sol = make_solver("sdirk", s, 0.0, x, rtol=1e-6, atol=1e-9, max_step=0.01)
    ts = np.arange(1, 301) * 0.01                  # about four periods
    zs = []
    for t in ts:
        sol.advance(t)
        zs.append(sol.x[iz] - z_eq)
    r, m = 0.2, 10.0
    h = _sphere_draft(m, r)
    A_wp = math.pi * h * (2 * r - h)
    added = 0.5 * m                                # Ca = 0.5 on the submerged volume m / rho
    T = 2 * math.pi * math.sqrt((m + added) / (RHO * G * A_wp))
    assert _zero_crossing_period(ts, np.array(zs)) == pytest.approx(T, rel=2e-3)


def _line_scene(free: bool) -> dict:
    line = {"EA": 1e6, "diameter": 0.05, "mass_per_length": 1.5}
    return {"name": "pierce", "environment": {"depth": 10.0, "free_surface": free},
            "anchor": [{"name": "a", "position": [-10, 0, -1]}, {"name": "b", "position": [10, 0, -1]}],
            "mainline": {"start": "a", "end": "b", "section": [dict(line, segments=2, length=20.2)]}}


def test_a_line_node_rising_through_the_surface_loses_its_buoyancy_continuously():
    on, off = make_system(scene_from_dict(_line_scene(True))), make_system(scene_from_dict(_line_scene(False)))
    x = on.initial_state()
    iz = on.layout.s_vel.start + 2              # the node's vertical acceleration
    d = 0.05
    V = math.pi * d * d / 4.0 * 10.1            # the node lumps two half segments of 10.1 m
    m = 1.5 * 10.1
    zs = np.linspace(-0.1, 0.1, 4001)
    df = []
    for z in zs:
        x[on.layout.s_pos.start + 2] = z
        df.append(on.fun(0.0, x)[iz] - off.fun(0.0, x)[iz])
    df = np.array(df)
    w = np.clip(-zs / d + 0.5, 0.0, 1.0)
    expected = -(1.0 - w * w * (3 - 2 * w)) * RHO * G * V / m
    assert np.allclose(df, expected, atol=1e-9 * RHO * G * V / m)
    assert df[0] == pytest.approx(0.0, abs=1e-12)                     # fully under water
    assert df[-1] == pytest.approx(-RHO * G * V / m, rel=1e-12)        # fully dry
    # no jump: neighbouring samples differ by at most the ramp's slope times the step
    assert np.abs(np.diff(df)).max() <= 1.5 / d * RHO * G * V / m * (zs[1] - zs[0]) * 1.001


def _jacobian_scene() -> dict:
    """A short line at the surface with a piercing rigid sphere, a piercing point cylinder, a
    lumped sphere and line nodes across the surface, in a current."""
    d = _line_scene(True)
    d["mainline"]["section"] = [dict(d["mainline"]["section"][0], segments=5, length=20.5)]
    d["current"] = {"speed": 0.4, "direction": 30.0}
    bl = dict(LINE, length=0.6)
    d["buoy"] = [{"name": "s", "nodes": [1], "diameter": 0.4, "mass": 8.0, "line": bl},
                 {"name": "c", "nodes": [3], "shape": "cylinder", "diameter": 0.3, "length": 0.8,
                  "mass": 8.0, "fidelity": "point", "line": dict(bl)},
                 {"name": "l", "nodes": [4], "diameter": 0.3, "mass": 3.0, "fidelity": "lumped",
                  "line": dict(bl)}]
    return d


def test_jacobian_of_the_free_surface_terms_against_central_differences():
    s = make_system(scene_from_dict(_jacobian_scene()))
    x = s.initial_state()
    lay = s.layout
    rng = np.random.default_rng(1)
    # positions near the surface: every node and body partly wet (away from the kinks)
    pos = x[lay.s_pos].reshape(-1, 3)
    pos[:, 2] = rng.uniform(-0.012, 0.012, len(pos))
    pos[-1, 2] = 0.05                             # the point cylinder's own node (extent 0.8 m)
    x[lay.s_pos] = pos.ravel()
    x[lay.s_rb.start + 2] = 0.07                  # the sphere's centre, 0.13 m under its top
    x[lay.n_q:] = 0.05 * rng.standard_normal(lay.n - lay.n_q)
    ev = s.evaluate(0.0, x)
    assert np.all((ev.wet > 0.05) & (ev.wet < 0.95)), ev.wet
    J = s.jac(0.0, x).toarray()
    n = s.n
    Jd = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h; xm[j] -= h
        Jd[:, j] = (s.fun(0.0, xp) - s.fun(0.0, xm)) / (2 * h)
    scale = np.maximum(np.abs(Jd).max(axis=1, keepdims=True), np.abs(Jd).max(axis=0, keepdims=True))
    err = np.abs(J - Jd) / np.maximum(scale, 1e-12)
    i, j = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 2e-5, f"J[{i},{j}] = {J[i, j]:.6g}, FD {Jd[i, j]:.6g}"


def test_free_surface_off_by_default_and_named_in_errors():
    from model.errors import SceneError
    d = _line_scene(True)
    del d["environment"]["free_surface"]
    assert scene_from_dict(d).environment.free_surface is False
    bad = copy.deepcopy(d)
    bad["environment"]["free_surface"] = "yes"
    with pytest.raises(SceneError, match="environment.free_surface"):
        scene_from_dict(bad)


@pytest.mark.slow
def test_surface_longline_floats_at_its_draft_and_heaves_in_the_wave():
    from model.equilibrium import static_equilibrium
    from model.scene import load_scene
    s = make_system(load_scene("surface_longline"))
    x, res = static_equilibrium(s, 0.0, s.initial_state())
    assert res.converged
    ev = s.evaluate(0.0, x)
    nb = s.structure.nodal
    floats = nb.node[np.array(nb.kind) == "buoy"]
    assert np.all((ev.wet[floats] > 0.1) & (ev.wet[floats] < 0.9))      # afloat, not under
    main = x[s.layout.s_pos].reshape(-1, 3)[:s.structure.chain]
    assert np.all(main[8:31, 2] > -1.5) and np.all(main[8:31, 2] < 0.0)  # backbone just under
    mid = floats[len(floats) // 2]
    iz = s.layout.s_pos.start + 3 * mid + 2
    z_eq = x[iz]
    sol = make_solver("sdirk", s, 0.0, x, rtol=1e-4, atol=1e-6, max_step=0.5)
    dev, eta_max = [], 0.0
    for t in np.arange(12.0, 20.01, 0.5):             # after the 12 s ramp
        sol.advance(t)
        p = sol.x[s.layout.s_pos].reshape(-1, 3)[mid:mid + 1]
        eta = float(s.surface_elevation(p, t)[0])
        eta_max = max(eta_max, abs(eta))
        dev.append(sol.x[iz] - z_eq - eta)
    assert eta_max > 0.4                               # the 1 m wave is there
    assert np.abs(dev).max() < 0.15                    # the float rides on it


def _small_net(hydrodynamics: str = "morison", z0: float = 0.8) -> dict:
    import tomllib
    from model.scene import load_scene
    d = tomllib.loads(load_scene("net_20x20").source)
    d["environment"]["free_surface"] = True
    d["net"].update(longitudinal_lines=3, transverse_lines=3, hydrodynamics=hydrodynamics)
    d["net"]["placement"]["origin"] = [0.0, -1.0, z0]       # rows 0.5 m apart below z0
    d["wave"] = {"theory": "none"}
    return d


def test_net_knots_at_the_surface_dry_out_and_the_jacobian_holds():
    s = make_system(scene_from_dict(_small_net()))
    x = s.initial_state()
    rng = np.random.default_rng(3)
    pos = x[s.layout.s_pos].reshape(-1, 3)
    pos += rng.uniform(-0.003, 0.003, pos.shape)      # off the twines' slack/taut kink
    x[s.layout.s_pos] = pos.ravel()
    x[s.layout.s_vel] = 0.05 * rng.standard_normal(s.layout.s_vel.stop - s.layout.s_vel.start)
    ev = s.evaluate(0.0, x)
    assert np.abs(ev.springs.length - s.structure.seg.L0).min() > 1e-5
    z = pos[:, 2]
    width = s.surface.size[0]
    assert np.all(ev.wet[z > width / 2] == 0.0) and np.all(ev.wet[z < -width / 2] == 1.0)
    assert np.any(z > width / 2) and np.any(z < -width / 2)
    # a dry knot feels no fluid: its acceleration is its weight over its mass plus the twines
    off = copy.deepcopy(_small_net())
    off["environment"]["free_surface"] = False
    s_off = make_system(scene_from_dict(off))
    dry = np.flatnonzero(z > width / 2)
    a_on = s.fun(0.0, x)[s.layout.s_vel].reshape(-1, 3)[dry]
    a_off = s_off.fun(0.0, x)[s.layout.s_vel].reshape(-1, 3)[dry]
    ev_off = s_off.evaluate(0.0, x)
    m = s.structure.node_mass[dry]
    expected = a_off * (s_off.node_mass_eff[dry] / m)[:, None] - ev_off.hydro[dry] / m[:, None]
    expected[:, 2] -= s.rho * s.structure.node_volume[dry] * s.g / m
    np.testing.assert_allclose(a_on, expected, rtol=1e-9, atol=1e-9)
    # the Jacobian with the top row inside the surface ramp (partly wet)
    s = make_system(scene_from_dict(_small_net(z0=0.51)))
    x = s.initial_state()
    pos = x[s.layout.s_pos].reshape(-1, 3)
    pos += rng.uniform(-0.003, 0.003, pos.shape)
    x[s.layout.s_pos] = pos.ravel()
    x[s.layout.s_vel] = 0.05 * rng.standard_normal(s.layout.s_vel.stop - s.layout.s_vel.start)
    ev = s.evaluate(0.0, x)
    assert np.abs(ev.springs.length - s.structure.seg.L0).min() > 1e-5
    assert np.sum((ev.wet > 0.05) & (ev.wet < 0.95)) >= 3
    J = s.jac(0.0, x).toarray()
    Jd = np.empty_like(J)
    for j in range(s.n):
        xp, xm = x.copy(), x.copy()
        xp[j] += 1e-7; xm[j] -= 1e-7
        Jd[:, j] = (s.fun(0.0, xp) - s.fun(0.0, xm)) / 2e-7
    scale = np.maximum(np.abs(Jd).max(axis=1, keepdims=True), np.abs(Jd).max(axis=0, keepdims=True))
    assert (np.abs(J - Jd) / np.maximum(scale, 1e-12)).max() < 1e-4


def test_compiled_wet_fractions_and_loads_equal_numpy():
    """``model.compiled.nodes.wet_fractions`` / ``wet_loads`` (the free surface in the compiled
    f) against the numpy reference ``FreeSurface.wet_nodes`` / ``add_node_loads``: the three
    shapes over dry, partly wet and submerged nodes, the kinks (s = +-size/2, -r, r) included,
    to 1e-14; in still water (af None) and in a wave."""
    from types import SimpleNamespace

    from model import compiled
    from model.components.free_surface import FreeSurface
    if compiled.nodes is None:
        pytest.fail("compiled kernels not built")
    rng = np.random.default_rng(3)
    N = 300
    shape = rng.integers(0, 3, N)
    size = rng.uniform(0.02, 1.5, N)
    s = rng.uniform(-2.0, 2.0, N)
    s[:6] = [size[0] / 2, -size[1] / 2, -size[2], size[3], 0.0, 5.0]
    shape[:4] = [0, 2, 1, 1]
    pos = np.column_stack((rng.normal(size=N), rng.normal(size=N), rng.uniform(-3, 1, N)))
    eta = pos[:, 2] + s
    mass, volume, added = rng.uniform(1, 50, N), rng.uniform(0.001, 0.5, N), rng.uniform(0, 30, N)
    pf = rng.normal(size=(N + 7, 3)) * 100.0
    for af in (None, rng.normal(size=(N + 4, 3))):
        got = {}
        for on in (False, True):
            fs = FreeSurface(shape, size, mass, volume, added, 1025.0, 9.81)
            fs.compiled = on
            ev = SimpleNamespace(eta=eta, pos=pos, af=af)
            fs.wet_nodes(ev)
            Fn = pf[:N].copy()
            fs.add_node_loads(ev, Fn)
            got[on] = (ev.wet, ev.dwet, Fn, ev.mass)
        for a, b in zip(got[False], got[True]):
            assert np.allclose(b, a, rtol=1e-14, atol=1e-14 * np.abs(a).max())
        wet = got[True][0]
        # dry, submerged (a full sphere's cap sums to 1 within an ulp) and partly wet nodes
        assert wet.min() == 0.0 and abs(wet.max() - 1.0) < 1e-15 and np.sum((wet > 1e-9) & (wet < 1 - 1e-9)) > 50
