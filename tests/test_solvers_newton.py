"""sdirk's Newton: Jacobian reuse judged by the current Jacobian's rate, and the step bound
after a Newton failure (model/solvers/sdirk.py), against closed forms."""
from __future__ import annotations

import numpy as np
import pytest

from model.errors import SceneError
from model.scene import load_scene
from model.simulator import Simulator
from model.solvers import make_solver
from model.solvers.base import OdeProblem
from model.solvers.sdirk import ESDIRK32
from test_solvers import StiffRotor

LAM = -1000.0       # [1/s] decay rate of the scalar test problem
H = 0.01            # [s] fixed step: lambda h = -10, far outside any explicit stability region


def stability_function(z: float) -> float:
    """R(z) = 1 + z b^T (I - z A)^-1 1 of the tableau: one exact step of x' = lambda x."""
    A, b = ESDIRK32.A, ESDIRK32.b
    return float(1 + z * b @ np.linalg.solve(np.eye(len(b)) - z * A, np.ones(len(b))))


def wrong_lambda(rate: float, h: float = H) -> float:
    """The Jacobian lambda_b [1/s] whose simplified Newton on x' = LAM x contracts at ``rate``:
    the iteration error is multiplied by h g (lambda_b - LAM) / (1 - h g lambda_b) per step."""
    hg = h * ESDIRK32.A[-1, -1]
    return (rate + hg * LAM) / (hg * (1 + rate))


class WrongFirstJacobian(OdeProblem):
    """x' = LAM x whose Jacobian is exact everywhere except at the start time t0, where it is
    ``lam_t0`` [1/s]: the solver's first Jacobian is wrong, every later one is exact."""
    n = 1

    def __init__(self, lam_t0: float, everywhere: bool = False) -> None:
        self.lam_t0, self.everywhere = lam_t0, everywhere

    def fun(self, t, x):
        return LAM * x

    def jac(self, t, x):
        return np.array([[self.lam_t0 if (t == 0.0 or self.everywhere) else LAM]])


def run_fixed(problem: OdeProblem, steps: int = 20, rtol: float = 1e-10, atol: float = 1e-14,
              **kw):
    s = make_solver("sdirk", problem, 0.0, np.array([1.0]), fixed_step=H, rtol=rtol,
                    atol=atol, **kw)
    s.advance(steps * H)
    return s


def test_the_closed_form_rate_of_the_wrong_jacobian():
    """wrong_lambda is right: one simplified Newton iteration on the linear stage equation
    (1 - h g LAM) Y = r with the matrix (1 - h g lambda_b) shrinks the error by the rate."""
    hg = H * ESDIRK32.A[-1, -1]
    for rate in (0.3, 0.8):
        lb = wrong_lambda(rate)
        r, y, y_exact = 1.0, 0.0, 1.0 / (1 - hg * LAM)
        y_next = y + (r - (1 - hg * LAM) * y) / (1 - hg * lb)
        assert abs(y_next - y_exact) == pytest.approx(rate * abs(y - y_exact), rel=1e-12)


def test_a_jacobian_refreshed_inside_the_first_step_is_kept_for_the_next_ones():
    """The first Jacobian contracts at 0.8 (> jac_rate 0.5): the first stage refreshes it at its
    iterate (t > 0: exact), Newton then converges at once, and that Jacobian is kept for every
    later step: 2 evaluations in 20 steps (judging reuse by the rate seen before the refresh
    would take a third at step 2). The solution is R(LAM h)^20 x0 to the Newton tolerance."""
    s = run_fixed(WrongFirstJacobian(wrong_lambda(0.8)))
    assert s.nrefresh == 1
    assert s.njev == 2
    assert s.naccepted == 20 and s.nrejected == 0
    exact = stability_function(LAM * H) ** 20
    assert abs(s.x[0] - exact) < 1e-9 * abs(stability_function(LAM * H))


def test_a_jacobian_that_contracts_fast_enough_is_kept_even_though_it_is_wrong():
    """A Jacobian wrong everywhere but contracting at 0.3 (< jac_rate), with the iterations
    to reach the tolerance from the explicit predictor (0.3^40 ~ 1e-21): never re-evaluated
    (one evaluation, no refresh), and Newton still reaches the exact stage values."""
    s = run_fixed(WrongFirstJacobian(wrong_lambda(0.3), everywhere=True), max_newton=40)
    assert s.njev == 1 and s.nrefresh == 0
    exact = stability_function(LAM * H) ** 20
    assert abs(s.x[0] - exact) < 1e-9 * abs(stability_function(LAM * H))


def test_a_slow_jacobian_at_the_step_start_is_replaced_at_the_next_step():
    """Contracting at 0.8 everywhere with refreshes disabled: every stage converges slowly
    (rate > jac_rate), so each step ends by asking for a new Jacobian: one per step (the
    tolerance is loose enough that 200 iterations at 0.8 reach it above round-off)."""
    s = run_fixed(WrongFirstJacobian(wrong_lambda(0.8), everywhere=True), steps=5,
                  rtol=1e-6, atol=1e-9, newton_refresh=0, max_newton=200)
    assert s.nrefresh == 0 and s.naccepted == 5
    assert s.njev == 1 + 5 - 1      # the initial one, then one at the start of steps 2..5


def test_after_a_step_cut_for_newton_no_step_is_longer_without_growth():
    """Stiff rotor with the Jacobian frozen over each step (newton_refresh 0), loose tolerance:
    Newton, not the error, limits h. With newton_growth 1 the bound never grows: once a step
    was cut because Newton failed, no later step is longer than that cut step, and Newton fails
    far less often than with no bound (newton_growth inf), where h walks back up each time."""
    P = StiffRotor()
    T = 2 * np.pi / P.w
    runs = {}
    for growth in (1.0, np.inf):
        s = make_solver("sdirk", P, 0.0, P.exact(0.0), rtol=1e-2, atol=1e-4, newton_refresh=0,
                        newton_growth=growth)
        h_cut, later = np.inf, []
        while s.t < T:          # step() without a target: h is the proposal, not split
            t0, fails, h_try = s.t, s.nnewton_fail, s.h_abs
            s.step()
            h = s.t - t0
            if np.isfinite(h_cut):
                later.append(h)
            elif s.nnewton_fail > fails and h < h_try * (1 - 1e-12):
                h_cut = h
        runs[growth] = (s, h_cut, later)
    s1, h_cut, later = runs[1.0]
    assert np.isfinite(h_cut) and len(later) > 10
    assert max(later) <= h_cut * (1 + 1e-12)
    assert s1.nnewton_fail * 2 <= runs[np.inf][0].nnewton_fail
    for s, _, _ in runs.values():
        assert abs(np.hypot(*s.x[:2]) - P.r) < 1e-2 * P.r     # rtol: on the circle


def test_state_round_trip_carries_the_newton_step_bound():
    """get_state/set_state mid-run while the bound is active resume bitwise."""
    P = StiffRotor()
    kw = dict(rtol=1e-2, atol=1e-4, newton_refresh=0)
    a = make_solver("sdirk", P, 0.0, P.exact(0.0), **kw)
    a.advance(0.3)
    state = a.get_state()
    assert np.isfinite(state["h_newton"])     # the bound is active at the save point
    a.advance(0.8)
    b = make_solver("sdirk", P, 0.0, P.exact(0.0), **kw)
    b.set_state(state)
    b.advance(0.8)
    assert np.array_equal(a.x, b.x)
    assert (a.nfev, a.njev, a.nlu, a.naccepted, a.nrejected, a.nnewton_fail) == \
        (b.nfev, b.njev, b.nlu, b.naccepted, b.nrejected, b.nnewton_fail)


@pytest.mark.parametrize("bad", [0.5, -1.0, np.nan, "fast"])
def test_newton_growth_is_checked(bad):
    with pytest.raises(SceneError, match="solver.newton_growth"):
        make_solver("sdirk", StiffRotor(), 0.0, StiffRotor().exact(0.0), newton_growth=bad)


class Drift(OdeProblem):
    """x' = (1, 2): constant slope, so the slope extrapolation of every stage is exact."""
    n = 2

    def fun(self, t, x):
        return np.array([1.0, 2.0])

    def jac(self, t, x):
        return np.zeros((2, 2))


def test_the_predictor_is_the_slope_extrapolation_or_the_last_stage_value():
    """On x' = const the slope predictor is the exact stage value: Newton stops at its first
    correction (dY = 0), one f per stage; started from the last stage value it needs a
    correction and a second iteration in every stage (a stage started from the last stage
    value does not accept its first correction), two f per stage; the exact step either way."""
    fev = {}
    for pred in ("slope", "stage"):
        s = make_solver("sdirk", Drift(), 0.0, np.zeros(2), fixed_step=0.1, predictor=pred)
        n0 = s.nfev
        s.advance(0.1)
        fev[pred] = s.nfev - n0
        np.testing.assert_allclose(s.x, [0.1, 0.2], rtol=1e-14)
    assert fev["slope"] == 3 and fev["stage"] == 6


def test_auto_predictor_follows_the_problem_structure():
    """"stage" for a longline (a chain layout: the shipped test problem), "slope" for a net and
    for a problem without layouts."""
    for scene, predictor in (("test_problem", "stage"), ("net_20x20", "slope")):
        sim = Simulator(load_scene(scene))
        sim.initialize(0.0)
        assert sim.solver.predictor == predictor
    assert make_solver("sdirk", Drift(), 0.0, np.zeros(2)).predictor == "slope"
    with pytest.raises(SceneError, match="solver.predictor"):
        make_solver("sdirk", Drift(), 0.0, np.zeros(2), predictor="euler")


@pytest.mark.parametrize("rtol, expected", [(1e-2, 0.1), (1e-4, 1e-2), (1e-8, 1e-4), (1e-12, 10 * np.finfo(float).eps / 1e-12)])
def test_newton_tolerance_rule_and_scene_key(rtol, expected):
    """Default Newton tolerance max(10 eps/rtol, min(0.1, sqrt(rtol))) (RADAU5's rule with CVODE's
    0.1 as the cap); ``solver.newton_tol`` > 0 replaces it."""
    sim = Simulator(load_scene("single_line"))
    sim.set("solver.rtol", rtol)
    sim.initialize(0.0)
    assert sim.solver.newton_tol == pytest.approx(expected, rel=1e-12)
    sc = load_scene("single_line")
    from dataclasses import replace
    sim = Simulator(replace(sc, solver=replace(sc.solver, newton_tol=0.25)))
    sim.initialize(0.0)
    assert sim.solver.newton_tol == 0.25
