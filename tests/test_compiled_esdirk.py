"""The compiled Newton stage loop of sdirk (``model.compiled.esdirk``) against the Python loop
(``SDIRK.python_stages``, the reference), everything else equal (``stage_loop`` option):

- the closed-form and reference problems of tests/test_solvers.py (decay, oscillator, logistic,
  the stiff rotor with Jacobian refreshes, the stiff chain with analytic, coloured and
  second-order linear algebra, Robertson, the dragged pendulum chain): the same counters
  (f, J, LU, steps, rejections, Newton failures, refreshes), the same states to 1e-12, and the
  compiled run still on the closed form;
- the failure paths (a non-finite f, Newton not converging, Newton out of iterations, NaN
  norms from a zero error scale): the same StepFailure, naming the same component, after the
  same work;
- Cascapedia in Stokes-2 waves, 10 s: the same counters and states to 1e-12;
- the option: "auto" follows the problem's backend, bad values are refused.
(The Newton rules of tests/test_solvers_newton.py run with both loops there.)
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from model import compiled
from model.equilibrium import static_equilibrium
from model.errors import SceneError, StepFailure
from model.kinds import make_system
from model.scene import load_scene, scene_from_dict
from model.solvers import make_solver
from model.solvers.base import OdeProblem
from test_solvers import (Chain, Decay, DraggedPendulumChain, Logistic, NanAfter, Oscillator,
                          Robertson, SecondOrderChain, StiffRotor, x0_pendulum)

pytestmark = pytest.mark.skipif(compiled.esdirk is None, reason="compiled kernels not built")

LOOPS = ("python", "compiled")
COUNTERS = ("nfev", "njev", "nlu", "naccepted", "nrejected", "nnewton_fail", "nrefresh")


def counters(s) -> tuple[int, ...]:
    return tuple(int(getattr(s, c)) for c in COUNTERS)


def both(problem_factory, x0, times, **opts):
    """Each loop on a fresh problem: {loop: (solver, states at ``times``)}."""
    out = {}
    for loop in LOOPS:
        s = make_solver("sdirk", problem_factory(), 0.0, np.array(x0, dtype=float),
                        stage_loop=loop, **opts)
        assert s.stage_loop == loop
        xs = []
        for t in times:
            s.advance(t)
            xs.append(s.x.copy())
        out[loop] = (s, np.array(xs))
    return out


def assert_same(runs, rel=1e-12):
    (sp, xp), (sc, xc) = runs["python"], runs["compiled"]
    assert counters(sc) == counters(sp)
    np.testing.assert_allclose(xc, xp, rtol=0, atol=rel * np.abs(xp).max())


CASES = {
    "decay adaptive": (Decay, Decay.exact(0.0), dict(rtol=1e-7, atol=1e-10), 10.0,
                       lambda s: np.abs(s.x - Decay.exact(10.0)).max() < 50e-7),
    "oscillator adaptive": (Oscillator, Oscillator.exact(0.0), dict(rtol=1e-7, atol=1e-10), 10.0,
                            lambda s: np.abs(s.x - Oscillator.exact(10.0)).max() < 50e-7),
    "logistic fixed step": (Logistic, [0.1], dict(rtol=1e-10, atol=1e-12, fixed_step=0.05,
                                                  max_newton=12), 4.0,
                            lambda s: abs(s.x[0] - Logistic.exact(4.0)[0]) < 1e-5),
    # the segment turns 0.2 rad per step: Jacobians refreshed inside Newton
    "stiff rotor, refreshes": (StiffRotor, StiffRotor().exact(0.0),
                               dict(fixed_step=0.1, newton_refresh=3, rtol=1e-8, atol=1e-10),
                               np.pi / StiffRotor.w,
                               lambda s: abs(np.hypot(*s.x[:2]) - StiffRotor.r) < 1e-7),
    # Newton, not the error, limits h: failures, halvings and the step bound
    "stiff rotor, frozen J": (StiffRotor, StiffRotor().exact(0.0),
                              dict(rtol=1e-2, atol=1e-4, newton_refresh=0),
                              2 * np.pi / StiffRotor.w,
                              lambda s: abs(np.hypot(*s.x[:2]) - StiffRotor.r) < 1e-2 * StiffRotor.r),
    "chain analytic": (lambda: Chain("analytic"), Chain().exact(0.0), dict(rtol=1e-4, atol=1e-6),
                       10.0, lambda s: np.abs(s.x[:50] - Chain().exact(10.0)[:50]).max()
                       < 1e-3 * np.abs(Chain().X).max()),
    "chain coloured": (lambda: Chain("sparsity"), Chain().exact(0.0), dict(rtol=1e-4, atol=1e-6),
                       10.0, lambda s: np.abs(s.x[:50] - Chain().exact(10.0)[:50]).max()
                       < 1e-3 * np.abs(Chain().X).max()),
    "chain second-order LU": (lambda: SecondOrderChain("analytic"), Chain().exact(0.0),
                              dict(rtol=1e-4, atol=1e-6), 10.0,
                              lambda s: s.linear_solver == "second-order"
                              and np.abs(s.x[:50] - Chain().exact(10.0)[:50]).max()
                              < 1e-3 * np.abs(Chain().X).max()),
    "robertson": (Robertson, [1.0, 0.0, 0.0], dict(rtol=1e-6, atol=[1e-10, 1e-14, 1e-10]), 40.0,
                  lambda s: abs(s.x.sum() - 1.0) < 1e-12),
    "pendulum chain slope predictor": (DraggedPendulumChain, x0_pendulum(),
                                       dict(rtol=1e-5, atol=1e-8, predictor="slope"), 2.0,
                                       lambda s: np.all(np.isfinite(s.x))),
    "pendulum chain stage predictor": (DraggedPendulumChain, x0_pendulum(),
                                       dict(rtol=1e-5, atol=1e-8, predictor="stage"), 2.0,
                                       lambda s: np.all(np.isfinite(s.x))),
}


@pytest.mark.parametrize("case", list(CASES))
def test_both_loops_take_the_same_steps_to_the_same_states(case):
    factory, x0, opts, T, on_reference = CASES[case]
    runs = both(factory, x0, np.linspace(T / 10, T, 10), **opts)
    assert_same(runs)
    assert on_reference(runs["compiled"][0])
    if case.startswith("stiff rotor, refreshes"):
        assert runs["compiled"][0].nrefresh > 0
    if case.startswith("stiff rotor, frozen"):
        assert runs["compiled"][0].nnewton_fail > 0


class Chatter(OdeProblem):
    """x_b' = -1e3 sign(x_b) (J = 0 there) beside two decays: at x_b = 0 the stage equation has
    no solution, Newton oscillates at rate 1 for every h and the step falls below h_min."""
    n = 3

    def fun(self, t, x):
        return np.array([-x[0], -1e3 * np.sign(x[1]), -2.0 * x[2]])

    def jac(self, t, x):
        return np.diag([-1.0, 0.0, -2.0])

    def component_name(self, i):
        return ["node a", "node b", "node c"][i]


class ZeroScale(OdeProblem):
    """x' = (-x0, 0) from (1, 0) with atol = 0: the error scale of x1 is 0, so the scaled Newton
    increment 0/0 is NaN; Newton never sees its norm fall and the step fails."""
    n = 2

    def fun(self, t, x):
        return np.array([-x[0], 0.0])

    def jac(self, t, x):
        return np.diag([-1.0, 0.0])


FAILURES = {
    "non-finite f": (NanAfter, np.ones(3), {}, "sock Y_10", "non-finite Newton iterate"),
    "Newton not converging": (Chatter, np.ones(3), dict(rtol=1e-6, atol=1e-9), "node b",
                              "Newton not converging (rate 1.00)"),
    "Newton max iter": (Decay, np.ones(2), dict(max_newton=1, predictor="stage"), "x[0]",
                        "Newton max iter"),
    "NaN norms": (ZeroScale, [1.0, 0.0], dict(atol=0.0), None, "Newton max iter"),
}


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")   # NaN norms
@pytest.mark.parametrize("case", list(FAILURES))
def test_both_loops_fail_alike(case):
    factory, x0, opts, component, reason = FAILURES[case]
    msgs, work = {}, {}
    for loop in LOOPS:
        s = make_solver("sdirk", factory(), 0.0, np.array(x0, dtype=float), stage_loop=loop, **opts)
        with pytest.raises(StepFailure) as info:
            s.advance(2.0)
        msgs[loop], work[loop] = (str(info.value), info.value.component), counters(s)
        assert reason in str(info.value)
        if component is not None:
            assert info.value.component == component
    assert msgs["compiled"] == msgs["python"]
    assert work["compiled"] == work["python"]


WAVES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}


def test_cascapedia_in_waves_both_loops_alike():
    """Cascapedia in Stokes-2 waves (benchmarks/targets.py's case), rtol 1e-2, 10 s in 0.1 s
    steps from the static equilibrium (a new System for each loop: the blocks' discrete state
    changes during a run), with Jacobian refreshes and the velocity tree (the rejection paths
    are the reference problems' above)."""
    d = tomllib.loads(load_scene("cascapedia").source)
    d["wave"] = dict(WAVES)
    runs = {}
    for loop in LOOPS:
        system = make_system(scene_from_dict(d))
        x0, _ = static_equilibrium(system, 0.0, system.initial_state())
        s = make_solver("sdirk", system, 0.0, x0, rtol=1e-2, atol=1e-3, max_step=1.0,
                        stage_loop=loop)
        xs = []
        for k in range(1, 101):
            s.advance(0.1 * k)
            xs.append(s.x.copy())
        runs[loop] = (s, np.array(xs))
    s = runs["compiled"][0]
    assert s.linear_solver == "velocity-tree" and s.nrefresh > 0
    assert_same(runs)


def test_cascapedia_state_round_trip_is_bitwise_on_the_compiled_step():
    """Simulator.get_state mid-run in waves (the compiled loop, the velocity tree, a Jacobian
    and a factorization kept across steps), then a new Simulator resumed from it: the same
    states and outputs as the run that went on, bit for bit."""
    from model.simulator import Simulator
    d = tomllib.loads(load_scene("cascapedia").source)
    d["wave"] = dict(WAVES)
    d.setdefault("solver", {}).update(rtol=1e-2, atol=1e-3)
    a = Simulator(scene_from_dict(d))
    a.initialize(0.0)
    for k in range(30):
        a.advance(0.1 * k, 0.1)
    assert a.solver.stage_loop == "compiled" and a.solver.linear_solver == "velocity-tree"
    state = a.get_state()
    for k in range(30, 50):
        a.advance(0.1 * k, 0.1)
    b = Simulator(scene_from_dict(d))
    b.set_state(state)
    for k in range(30, 50):
        b.advance(0.1 * k, 0.1)
    assert a.solver.nrefresh > 0
    assert np.array_equal(a.x, b.x)
    assert a.outputs() == b.outputs()


class CompiledBackend(Decay):
    backend = "compiled"


def test_the_stage_loop_option():
    assert make_solver("sdirk", Decay(), 0.0, np.ones(2)).stage_loop == "python"
    assert make_solver("sdirk", CompiledBackend(), 0.0, np.ones(2)).stage_loop == "compiled"
    assert make_solver("sdirk", CompiledBackend(), 0.0, np.ones(2),
                       stage_loop="python").stage_loop == "python"
    with pytest.raises(SceneError, match="solver.stage_loop"):
        make_solver("sdirk", Decay(), 0.0, np.ones(2), stage_loop="fortran")


def test_round_trip_is_bitwise_with_the_compiled_loop():
    """get_state mid-run, then resume in a new solver: the same states and counters as the run
    that went on (the kernel's buffers carry nothing from step to step)."""
    P = StiffRotor()
    kw = dict(rtol=1e-2, atol=1e-4, newton_refresh=0, stage_loop="compiled")
    a = make_solver("sdirk", P, 0.0, P.exact(0.0), **kw)
    a.advance(0.3)
    state = a.get_state()
    a.advance(0.8)
    b = make_solver("sdirk", P, 0.0, P.exact(0.0) * 1.1, **kw)
    b.set_state(state)
    b.advance(0.8)
    assert np.array_equal(a.x, b.x) and counters(a) == counters(b)


def test_the_loops_nonfinite_search_equals_numpys():
    """The step loops' search for NaN / inf (an integer test of the exponent bits) against
    ``model.solvers.base.first_nonfinite`` (numpy's isfinite): every special value, at every
    position, among finite extremes (the largest double, subnormals, -0)."""
    from model.solvers.base import first_nonfinite
    rng = np.random.default_rng(11)
    extremes = [np.finfo(float).max, -np.finfo(float).max, 5e-324, -5e-324, -0.0, 0.0, 1.0]
    for n in (0, 1, 2, 3, 7, 64, 1001):
        with np.errstate(over="ignore"):        # (max * 1e300: inf, replaced below)
            v = rng.choice(extremes, n) * rng.choice([1.0, 1e-300, 1e300], n) if n else np.zeros(0)
        v[~np.isfinite(v)] = 1.0
        assert compiled.esdirk.nonfinite_at(v) == first_nonfinite(v) == -1
        for bad in (np.nan, np.inf, -np.inf, -np.nan):
            for j in {0, n // 2, n - 1} if n else ():
                w = v.copy()
                w[j] = bad
                w[min(n - 1, j + 1)] = bad if j + 1 < n else w[min(n - 1, j + 1)]
                assert compiled.esdirk.nonfinite_at(w) == first_nonfinite(w) == j
