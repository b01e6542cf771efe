"""Driven supports: one first-order hold for the longline's anchors and the net's edges.

Both kinds get the same scripted input history at the communication points t_k (a position
offset d_k from the support's home and a velocity v_k); every time the model evaluates the
forces inside the step (t_k, t_k + dt], the support points must sit at home + d_k + v_k (t - t_k)
and move with v_k (the analytic hold), whatever the scene kind. The longline's inputs are
absolute positions (home + d_k), the net's offsets (d_k).
"""
from __future__ import annotations

import numpy as np
import pytest

from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator


def _history(k: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Scripted offset [m] and velocity [m/s] at t_k = k dt: a slow surge-heave drift whose
    velocity input is not the derivative of the positions (a host may send any pair)."""
    t = k * dt
    d = np.array([0.2 * np.sin(0.7 * t), 0.05 * t, 0.1 * np.cos(1.3 * t) - 0.1])
    v = np.array([0.3, -0.1, 0.05 * k])
    return d, v


def _net_scene():
    import tomllib
    from model.scene.loader import SCENE_DIR
    d = tomllib.loads((SCENE_DIR / "net_20x20.toml").read_text())
    d["net"]["edge"]["top"] = {"support": "driven"}
    d["net"]["longitudinal_lines"] = d["net"]["transverse_lines"] = 6     # small: the hold is the point
    d["wave"] = {"theory": "none"}
    d["init"] = {"static": False}
    return scene_from_dict(d)


def _drive(sim: Simulator, set_index: int, absolute: bool, steps: int = 6, dt: float = 0.05):
    """Advance through the history; (t, points, velocities, t_k, d_k, v_k) of every support
    evaluation inside the steps."""
    sup = sim.system.supports
    home = sup.sets[set_index].home
    name = sup.sets[set_index].name
    seen: list = []
    inner = sup.points_at

    def spy(t):
        P, V = inner(t)
        seen.append((t, P.copy(), V.copy()))
        return P, V

    sup.points_at = spy
    rows = []
    for k in range(steps):
        d, v = _history(k, dt)
        pos = home[0] + d if absolute else d
        for c in range(3):
            sim.set(f"{name}.position[{c + 1}]", float(pos[c]))
            sim.set(f"{name}.velocity[{c + 1}]", float(v[c]))
        seen.clear()
        sim.advance(k * dt, dt)
        rows += [(t, P, V, k * dt, d, v) for t, P, V in seen if k * dt < t <= (k + 1) * dt + 1e-12]
    sup.points_at = inner
    return rows


@pytest.mark.parametrize("kind", ["longline", "net"])
def test_driven_support_follows_the_first_order_hold(kind):
    if kind == "longline":
        sim = Simulator(load_scene("vessel_line"))
        sim.set("init.static", False)
        i, absolute = 1, True          # the fairlead (the anchor is set 0)
    else:
        sim = Simulator(_net_scene())
        i, absolute = 0, False         # the top edge
    sim.initialize()
    # the groups one by one, so that the spy sees every evaluation's support points (the
    # one-kernel f of these node-only scenes places them in C, equal to this bit for bit:
    # tests/test_compiled_explicit.py)
    sim.system.kernel_f = False
    sup = sim.system.supports
    pts = sup.sets[i].points
    rows = _drive(sim, i, absolute)
    assert len(rows) > 20                                  # the solver evaluated inside the steps
    sel = np.searchsorted(sup.points, pts)                 # rows of this set in points_at
    for t, P, V, tk, d, v in rows:
        expect = sup.sets[i].home + d + v * (t - tk)
        np.testing.assert_allclose(P[sel], expect, rtol=0, atol=1e-12)
        np.testing.assert_allclose(V[sel], np.broadcast_to(v, V[sel].shape), rtol=0, atol=0)


def test_a_longline_anchor_and_a_net_edge_see_the_same_hold():
    """The same history gives the same support displacement in both kinds, to round-off."""
    a = Simulator(load_scene("vessel_line")); a.set("init.static", False); a.initialize()
    b = Simulator(_net_scene()); b.initialize()
    for s, i, absolute in ((a, 1, True), (b, 0, False)):
        d, v = _history(3, 0.05)
        home = s.system.supports.sets[i].home[0]
        s.system.set_driven(i, home + d if absolute else d, v, 0.15)
        s.system.supports.update(0.19)
    np.testing.assert_allclose(a.system.supports.displacement[1], b.system.supports.displacement[0],
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.system.supports.velocity[1], b.system.supports.velocity[0])


def test_static_equilibrium_is_solved_at_the_start_time():
    """A driven fairlead moving at 0.5 m/s, initialized at t0 = 10 s: the static solve sees the
    support where the run starts (its input position at t0, not the hold extrapolated back to
    t = 0), so the initial state is at rest: the accelerations at t0 vanish."""
    sim = Simulator(load_scene("vessel_line"))
    sim.set("fairlead.velocity[1]", 0.5)
    sim.initialize(10.0)
    lay = sim.system.layout
    P, _ = sim.system.supports.points_at(10.0)
    assert P[1, 0] == pytest.approx(110.0, abs=1e-12)          # the input position, at t0
    acc = sim.system.evaluate(10.0, sim.x).dx[lay.s_vel]
    assert np.abs(acc).max() < 1e-6
