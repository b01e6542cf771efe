"""``wave.reuse_phase``: the sea's kinematics reused by the f evaluations of one time (a solver
stage's Newton iterations) while no fluid point has moved more than reuse_phase / k_max.

The distance against k_max from the dispersion relation solved here (irregular seas; a regular
wave takes the key and is evaluated at every f); the one-kernel f
(``LineRhs``) and the group-by-group path on both backends (``FluidEnvironment``) making the
same decisions: reused kinematics equal to a fresh evaluation at the positions they were made
at, recomputed ones equal to a fresh evaluation at the new positions (a scene without reuse is
the reference); every ``advance`` starting without kept kinematics (a restored state repeats its
run bit for bit); off by default; a short storm against the same run without reuse.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

from model import compiled
from model.errors import SceneError
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

JONSWAP = {"theory": "jonswap", "Hs": 2.0, "Tp": 6.0, "direction": 20.0, "seed": 3, "ramp_time": 2.0}
STOKES = {"theory": "stokes2", "height": 1.0, "period": 5.0, "direction": 10.0}
AIRY = {"theory": "airy", "height": 1.0, "period": 5.0}


def _sim(wave: dict, reuse: float = 0.0, backend: str = "compiled", kernel_f: bool = True,
         scene: str = "test_problem") -> Simulator:
    raw = tomllib.loads(load_scene(scene).source)
    raw["wave"] = dict(wave, **({"reuse_phase": reuse} if reuse else {}))
    raw["current"] = {"speed": 0.2, "direction": 30.0}
    raw.setdefault("solver", {}).update(backend=backend, rtol=1e-3)
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    sim.system.kernel_f = kernel_f        # False: f group by group (the system's reference)
    return sim


def _k(omega: float, depth: float, g: float = 9.81) -> float:
    """Wavenumber [rad/m] of omega [rad/s] from omega^2 = g k tanh(k depth)."""
    return brentq(lambda k: g * k * math.tanh(k * depth) - omega**2, 1e-9, 10 * omega**2 / g + 10)


def test_reuse_distance_is_the_phase_bound_over_the_largest_wavenumber():
    s = _sim(JONSWAP, reuse=0.02).system
    k_max = max(_k(om, s.depth) for om in s.wave.omegas)
    assert s.reuse_distance == pytest.approx(0.02 / k_max, rel=1e-9)
    assert _sim(JONSWAP).system.reuse_distance == 0.0


@pytest.mark.parametrize("wave", [AIRY, STOKES])
def test_a_regular_wave_takes_the_key_and_is_evaluated_at_every_f(wave):
    """One component takes the whole phase bound, and its kinematics are cheap: no reuse."""
    sim = _sim(wave, reuse=0.05)
    assert sim.scene.wave.reuse_phase == 0.05 and sim.system.reuse_distance == 0.0
    for k in range(5):
        sim.advance(0.1 * k, 0.1)
    n, reused = _counts(sim)
    assert n > 0 and reused == 0


def _fluid_rows(sim: Simulator) -> slice:
    """The state rows of the fluid points (the nodes, then the body centres)."""
    return slice(0, sim.system.layout.s_rb.stop)


def _counts(sim: Simulator) -> tuple[int, int]:
    return sim.system.kinematics_counts


@pytest.mark.parametrize("backend, kernel_f", [("compiled", True), ("compiled", False), ("numpy", False)])
def test_reused_kinematics_are_the_ones_made_where_the_points_were(backend, kernel_f):
    if backend == "compiled" and compiled.explicit is None:
        pytest.fail("compiled kernels not built")
    sim = _sim(JONSWAP, reuse=0.01, backend=backend, kernel_f=kernel_f)
    ref = _sim(JONSWAP, backend=backend, kernel_f=kernel_f)       # the sea at every f
    s, r = sim.system, ref.system
    assert (s.compiled_rhs() is not None) == kernel_f
    d = s.reuse_distance
    t, x = 3.0, sim.solver.x.copy()
    rows = _fluid_rows(sim)
    shift = np.array([2.0, -1.0, 2.0]) / 3.0          # a unit vector
    s.forget_evaluation()
    n0, r0 = _counts(sim)

    def fluid(system, t_, x_):
        system.forget_evaluation() if system is r else None
        system.fun(t_, x_)
        return system.evaluation_at(t_, x_).uf.copy()

    u0 = fluid(s, t, x)
    np.testing.assert_array_equal(u0, fluid(r, t, x))
    near = x.copy()
    near[rows] += np.tile(0.9 * d * shift, (rows.stop // 3))
    u_near = fluid(s, t, near)                        # within the distance: the kept sea
    np.testing.assert_array_equal(u_near, u0)
    assert _counts(sim) == (n0 + 1, r0 + 1)
    assert not np.array_equal(fluid(r, t, near), u0)  # (the points did move in the sea)
    far = x.copy()
    far[rows] += np.tile(1.1 * d * shift, (rows.stop // 3))
    np.testing.assert_array_equal(fluid(s, t, far), fluid(r, t, far))    # evaluated again
    assert _counts(sim) == (n0 + 2, r0 + 1)
    np.testing.assert_array_equal(fluid(s, t + 0.01, far), fluid(r, t + 0.01, far))   # another time
    assert _counts(sim) == (n0 + 3, r0 + 1)
    s.forget_evaluation()                             # every advance starts so
    np.testing.assert_array_equal(fluid(s, t + 0.01, far), fluid(r, t + 0.01, far))
    assert _counts(sim) == (n0 + 4, r0 + 1)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_a_sheared_current_is_taken_at_the_points_where_they_are_now(backend):
    """A power-law current varies with depth: the kept sea is the waves alone, and each f adds
    the current at the points' present positions."""
    def sheared(reuse):
        raw = tomllib.loads(load_scene("test_problem").source)
        raw["wave"] = dict(JONSWAP, **({"reuse_phase": reuse} if reuse else {}))
        raw["current"] = {"speed": 0.4, "direction": 30.0, "profile": "power", "exponent": 7.0}
        raw.setdefault("solver", {}).update(backend=backend)
        sim = Simulator(scene_from_dict(raw))
        sim.initialize(0.0)
        return sim
    sim, ref = sheared(0.01), sheared(0.0)
    s, r = sim.system, ref.system
    assert s.compiled_rhs() is None            # (the one-kernel f takes a uniform current only)
    t, x = 3.0, sim.solver.x.copy()
    rows = _fluid_rows(sim)
    near = x.copy()
    near[rows] += np.tile([0.0, 0.0, 0.9 * s.reuse_distance], rows.stop // 3)   # down the profile
    for system in (s, r):
        system.forget_evaluation()
        system.fun(t, x)
    n0 = s.n_reused
    s.fun(t, near)
    assert s.n_reused == n0 + 1
    u_kept = r.evaluation_at(t, x).uf
    cur = lambda y: r.current.velocity(np.ascontiguousarray(y[rows].reshape(-1, 3)))
    assert not np.allclose(cur(near), cur(x), rtol=0, atol=1e-9)     # the current does vary there
    np.testing.assert_allclose(s.evaluation_at(t, near).uf, u_kept - cur(x) + cur(near), rtol=1e-12, atol=1e-12)


def test_rk45_shares_the_sea_between_its_two_stages_at_the_step_end():
    """Dormand-Prince evaluates f twice at t + h (its sixth and seventh stages): the rule takes
    them as any two f of one time, and the line's tensions stay within 1e-4 of the run without."""
    runs = []
    for reuse in (0.0, 0.01):
        raw = tomllib.loads(load_scene("single_line").source)
        raw["wave"] = dict(JONSWAP, **({"reuse_phase": reuse} if reuse else {}))
        raw.setdefault("solver", {}).update(method="rk45", rtol=1e-4, atol=1e-6)
        sim = Simulator(scene_from_dict(raw))
        sim.initialize(0.0)
        T = []
        for k in range(20):
            sim.advance(0.1 * k, 0.1)
            T.append(sim.get("anchor[1].tension"))
        runs.append((np.array(T), _counts(sim)))
    (T0, (_, r0)), (T1, (n1, r1)) = runs
    assert r0 == 0 and 0 < r1 < n1
    assert np.abs(T1 - T0).max() <= 1e-4 * np.abs(T0).max()


def test_no_reuse_by_default():
    sim = _sim(JONSWAP)
    for k in range(10):
        sim.advance(0.1 * k, 0.1)
    n, reused = _counts(sim)
    assert n > 0 and reused == 0


@pytest.mark.parametrize("scene, output", [("test_problem", "anchor[1].tension"),
                                           ("net_20x20", "net.drag[1]")])     # a net's drag reads the sea
def test_a_restored_state_repeats_its_run_bit_for_bit(scene, output):
    """Each advance starts without kept kinematics and its outputs are made from the sea at its
    final state itself, so the outputs after a restore are the ones saved and the run after it
    does not take the sea kept by the run it replaces."""
    sim = _sim(JONSWAP, reuse=0.01, scene=scene)
    for k in range(10):
        sim.advance(0.1 * k, 0.1)
    state, outputs = sim.get_state(), sim.outputs()
    first = []
    for k in range(10, 15):
        sim.advance(0.1 * k, 0.1)
        first.append(sim.get(output))
    assert _counts(sim)[1] > 0
    sim.set_state(state)
    assert sim.outputs() == outputs
    again = []
    for k in range(10, 15):
        sim.advance(0.1 * k, 0.1)
        again.append(sim.get(output))
    assert again == first


def test_a_nan_position_takes_no_kept_sea():
    """Both paths evaluate the sea again at a non-finite point (its kinematics then non-finite
    alike), rather than hand out the kept one."""
    for kernel_f in (True, False):
        sim = _sim(JONSWAP, reuse=0.01, kernel_f=kernel_f)
        s, t, x = sim.system, 3.0, sim.solver.x.copy()
        s.forget_evaluation()
        s.fun(t, x)
        n0 = _counts(sim)
        bad = x.copy()
        bad[0] = np.nan
        s.fun(t, bad)
        assert _counts(sim) == (n0[0] + 1, n0[1])


def test_a_short_storm_with_reuse_stays_with_the_storm_without():
    """Cascapedia in a JONSWAP sea, 20 s at 0.5 s steps: reuse_phase 0.01 reuses the sea in a
    good share of f and the anchor tensions stay within 1 % of the run without reuse (their
    difference at the solver's rtol 1e-2, whose steps differ: the bound on the phases is far
    tighter, benchmarks/results/storm_tolerance.md)."""
    sea = {"theory": "jonswap", "Hs": 3.0, "Tp": 8.5, "direction": 67.5, "seed": 1, "ramp_time": 5.0,
           "precision": "single"}
    runs = []
    for reuse in (0.0, 0.01):
        raw = tomllib.loads(load_scene("cascapedia").source)
        raw["wave"] = dict(sea, **({"reuse_phase": reuse} if reuse else {}))
        raw["solver"].update(rtol=1e-2, atol=1e-3)
        sim = Simulator(scene_from_dict(raw))
        sim.initialize(0.0)
        T = []
        for k in range(40):
            sim.advance(0.5 * k, 0.5)
            T.append([sim.get("anchor[1].tension"), sim.get("anchor[2].tension")])
        runs.append((np.array(T), _counts(sim)))
    (T0, (n0, r0)), (T1, (n1, r1)) = runs
    assert r0 == 0 and r1 > 0.3 * (n1 + r1)
    assert np.abs(T1 - T0).max() < 0.01 * np.abs(T0).max()


@pytest.mark.parametrize("value", [-0.01, 0.2, float("nan")])
def test_a_reuse_phase_outside_its_range_is_refused(value):
    raw = tomllib.loads(load_scene("test_problem").source)
    raw["wave"] = dict(JONSWAP, reuse_phase=value)
    with pytest.raises(SceneError, match=r"wave\.reuse_phase = .* is refused: accepted a (finite )?real number in \[0, 0\.1\]"):
        scene_from_dict(raw)
