"""Static solver on long lines: the round-off-aware convergence test (issue 4, scaling).

The single-line scene (L = 100 m, EA = 1 MN, 2 kg/m, 40 mm, span 90 m so the line hangs free;
see tests/test_catenary.py) with many segments: the accelerations of a node carry round-off of
about eps |p| EA / (L0 m_node) [m/s^2] (eps |p| on each segment length), which grows as N^2 and
exceeds the old absolute tolerance 1e-8 m/s^2 beyond ~100 segments. The solver must stop there,
and the equilibrium it stops at must still be the elastic catenary.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import model.solvers.static as static
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.solvers.static import StaticSolver
from model.kinds import make_system
from model.system import System
from tests.references import catenary as cat

L, EA, MPL, DIAM, RHO, G = 100.0, 1.0e6, 2.0, 0.04, 1025.0, 9.81
W = (MPL - RHO * math.pi * DIAM ** 2 / 4) * G          # submerged weight per metre [N/m]
Z_ANCHOR, Z_FAIR, SPAN = -50.0, -10.0, 90.0

_CACHE: dict = {}


def _line(N: int) -> dict:
    d = tomllib.loads(load_scene("single_line").source)
    d["anchor"][1]["position"] = [SPAN, 0.0, Z_FAIR]
    d["mainline"]["section"][0]["segments"] = N
    return d


def _solve(N: int):
    if N not in _CACHE:
        sim = Simulator(scene_from_dict(_line(N)))
        sim.initialize()
        o = sim.outputs()
        p = np.array([[o[f"node[{k}].position[{c}]"] for c in (1, 2, 3)] for k in range(1, N)])
        _CACHE[N] = (sim.static_result, p, o["anchor[1].force[1]"])
    return _CACHE[N]


def _shape_error(p: np.ndarray, N: int) -> float:
    ref = cat.elastic_catenary(SPAN, Z_FAIR - Z_ANCHOR, L, EA, W)
    xr, zr = ref.profile(np.arange(1, N) * L / N)
    return float(np.hypot(p[:, 0] - xr, p[:, 2] - Z_ANCHOR - zr).max())


def test_300_segment_line_converges_to_the_catenary():
    res, p, H = _solve(300)
    assert res.converged
    # the case needs the round-off floor: above the absolute tolerance, yet ~1e-8 of g
    assert res.floor > 1e-8
    assert res.residual <= res.floor < 1e-6
    ref = cat.elastic_catenary(SPAN, Z_FAIR - Z_ANCHOR, L, EA, W)
    # lumped-mass error is O(1/N^2): at N = 50, 1.5e-5 L in shape and 1.9e-4 in H
    # (measured), so at N = 300 36x less (measured 4.3e-7 L, 5.3e-6); the bounds are 2x that
    assert _shape_error(p, 300) < 2 * 1.5e-5 * L / 36
    assert H == pytest.approx(ref.H, rel=2 * 1.9e-4 / 36)


def test_300_segment_line_discretisation_error_still_falls_as_one_over_N_squared():
    """A solve stopped too early would show as an error that no longer falls 4x per halving
    of the segment length: N = 150 against N = 300."""
    e = [_shape_error(_solve(N)[1], N) for N in (150, 300)]
    assert 3.5 < e[0] / e[1] < 4.5


def test_roundoff_floor_grows_as_N_squared():
    """floor ~ eps |p| EA / (L0 m_node) with L0 and m_node both ~ 1/N (the geometry is the
    same at any N, so |p| is too)."""
    floors = {N: _solve(N)[0].floor for N in (50, 300)}
    assert floors[300] / floors[50] == pytest.approx((300 / 50) ** 2, rel=0.15)
    # and its size: one ulp of the 90 m coordinate on a 1/3 m segment, per node mass
    s = make_system(scene_from_dict(_line(300)))
    k, m = EA / (L / 300), float(np.median(s.node_mass_eff))
    assert np.finfo(float).eps * SPAN * k / m < floors[300] < 8 * np.finfo(float).eps * SPAN * k / m


def test_warm_start_after_block_slip_finds_the_cold_start_equilibrium():
    """Cascapedia in its 0.21 m/s current: the re-solve after the blocks slip starts from the
    first equilibrium with little damping; a cold start from the same state must agree."""
    sim = Simulator(load_scene("cascapedia"))
    sim.initialize(0.0)
    s = sim.system
    assert s.structure.blocks.slipped.any()
    x_warm = sim.x.copy()
    # the state the re-solve started from: the equilibrium with the blocks held
    s.structure.blocks.slipped[:] = False
    held = StaticSolver(s).solve(s.initial_state())
    while s.after_step(0.0, held.x):
        static._LAST.clear()                     # forget it: a cold start
        cold = StaticSolver(s).solve(held.x)
        held = cold
    assert cold.converged
    n = 3 * s.layout.n_nodes
    assert np.abs(cold.x[:n] - x_warm[:n]).max() < 1e-6      # [m]


def _taut_line(X0: float) -> tuple[System, np.ndarray]:
    """A nearly neutral (1.29 kg/m, 40 mm) 100 m line of EA 1 GN between supports 100.0001 m
    apart at z = -20 m, the whole scene shifted X0 [m] along x; static node positions relative
    to the first support."""
    d = tomllib.loads(load_scene("single_line").source)
    d["anchor"][0]["position"] = [X0, 0.0, -20.0]
    d["anchor"][1]["position"] = [X0 + 100.0 * (1 + 1e-6), 0.0, -20.0]
    d["mainline"]["section"][0].update(segments=100, length=100.0, EA=1e9, mass_per_length=1.29)
    s = make_system(scene_from_dict(d))
    static._LAST.clear()            # no warm start from another test's solve
    with s.steady():
        res = StaticSolver(s).solve(s.initial_state())
    assert res.converged
    p = res.x[s.layout.s_pos].reshape(-1, 3).copy()
    p[:, 0] -= X0
    return s, p


@pytest.mark.parametrize("X0", [1e5, 1e6])
def test_far_from_the_origin_the_sag_of_a_taut_line_is_converged(X0):
    """The axial round-off of a taut line (eps |p| EA / L0 per node, large at large |p|) must
    not end the solve while its transverse rows are still out of balance: the sag of the same
    line solved at the origin (~21 mm; its own transverse residual below tol) is reproduced
    within 0.1 mm (a shared per-node floor stopped at 4.5 mm sag at X0 = 1e6 m)."""
    _, p0 = _taut_line(0.0)
    _, p = _taut_line(X0)
    sag0 = -20.0 - p0[:, 2].min()
    assert 0.015 < sag0 < 0.03
    assert np.abs(p[:, 2] - p0[:, 2]).max() < 1e-4


def test_block_tree_and_superlu_find_the_same_cascapedia_equilibrium():
    """The static solver factors mu I - J with the block tree on the reduced unknowns where the
    structure has a chain (main line, its buoys and socks as leaves); SuperLU on the same
    iteration must land on the same equilibrium (to the solver's convergence, not bitwise)."""
    sc = load_scene("cascapedia")
    res = {}
    for ls in ("auto", "superlu"):
        s = make_system(sc)
        solver = StaticSolver(s, linear_solver=ls)
        assert (solver.tree is not None) == (ls == "auto")
        res[ls] = solver.solve(s.initial_state())
        assert res[ls].converged
    n = 3 * s.layout.n_nodes + 3 * s.layout.n_bodies
    assert np.abs(res["auto"].x[:n] - res["superlu"].x[:n]).max() < 1e-6      # [m]
    with pytest.raises(ValueError, match="linear_solver"):
        StaticSolver(s, linear_solver="dense")
