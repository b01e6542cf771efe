"""sdirk's steps in C (``step_loop`` "compiled": ``StageLoop.advance`` of ``model.compiled.esdirk``
with the compiled f and the block tree's solve called at C level) against the Python steps
(``step_loop`` "python": ``Solver.advance`` -> ``SDIRK._step_impl``, the reference), the compiled
stage loop in both:

- Cascapedia in Stokes-2 waves with each block law (the paper's rule, lift-off, Coulomb), the
  20 x 20 net in waves (its block LU's solve at C level), Cascapedia on SuperLU (no C entry:
  the compiled steps call its Python solve) and a fixed-step run: the same counters, the same states at every
  communication step, FSAL slope, next step and Newton memory, bit for bit;
- a block that slips during the run (the problem's ``after_step`` changes the discrete state):
  the same slip, states and outputs;
- the failure paths (the step below the minimum, f not finite after ``after_step``): the same
  StepFailure after the same work;
- the compiled steps are what runs by default, and call neither ``_step_impl`` nor the
  problem's Python f; bad option values are refused.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from model import compiled
from model.equilibrium import static_equilibrium
from model.errors import SceneError, StepFailure
from model.kinds import make_system
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.solvers import make_solver

pytestmark = pytest.mark.skipif(compiled.esdirk is None, reason="compiled kernels not built")

COUNTERS = ("nfev", "njev", "nlu", "naccepted", "nrejected", "nnewton_fail", "nrefresh")
WAVES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
HERE = Path(__file__).parent
OPTS = dict(rtol=1e-2, atol=1e-3, max_step=1.0)


def cascapedia(block_model: str | None = None) -> dict:
    d = tomllib.loads(load_scene("cascapedia").source)
    d["wave"] = dict(WAVES)
    if block_model:
        for g in d["block"]:
            g["model"] = block_model
    return d


def run(raw: dict, step_loop: str, T: float, comm: float = 0.1, **opts):
    """(solver, states after each communication step) from the static equilibrium."""
    system = make_system(scene_from_dict(raw))
    x0, _ = static_equilibrium(system, 0.0, system.initial_state())
    s = make_solver("sdirk", system, 0.0, x0, step_loop=step_loop, **{**OPTS, **opts})
    assert s.stage_loop == "compiled" and s.step_loop == step_loop
    xs = []
    for k in range(1, int(round(T / comm)) + 1):
        s.advance(k * comm)
        xs.append(s.x.copy())
    return s, np.array(xs)


def assert_bitwise(a, b) -> None:
    (sp, xp), (sc, xc) = a, b
    assert tuple(getattr(sc, c) for c in COUNTERS) == tuple(getattr(sp, c) for c in COUNTERS)
    assert np.array_equal(xc, xp)
    assert np.array_equal(sc.f, sp.f)
    assert (sc.t, sc.h_abs, sc._eta, sc.err_norm, sc._h_newton, sc._need_jac) == \
        (sp.t, sp.h_abs, sp._eta, sp.err_norm, sp._h_newton, sp._need_jac)


@pytest.mark.parametrize("block_model", [None, "lift", "coulomb"])
def test_cascapedia_in_waves_same_steps_bit_for_bit(block_model):
    """4 s of each block law in waves at 0.1 s communication steps (Jacobian refreshes inside
    Newton, the velocity tree, 103 quaternions renormalised per step)."""
    raw = cascapedia(block_model)
    py, c = run(raw, "python", 4.0), run(raw, "compiled", 4.0)
    assert c[0].linear_solver == "velocity-tree" and c[0].nrefresh > 0
    assert_bitwise(py, c)
    # the quaternions are unit after every step (the C renormalisation ran)
    q = c[1][:, c[0].problem.quaternion_rows()].reshape(len(c[1]), -1, 4)
    assert np.allclose(np.linalg.norm(q, axis=2), 1.0, rtol=0, atol=4 * np.finfo(float).eps)


def test_long_communication_steps_and_fixed_steps_bit_for_bit():
    raw = cascapedia()
    assert_bitwise(run(raw, "python", 3.0, comm=1.0), run(raw, "compiled", 3.0, comm=1.0))
    assert_bitwise(run(raw, "python", 1.0, fixed_step=0.05), run(raw, "compiled", 1.0, fixed_step=0.05))


def test_net_in_waves_same_steps_bit_for_bit():
    """The 20 x 20 net in waves: its block LU's factorization and solve at C level (``ReducedLU``)."""
    raw = tomllib.loads(load_scene("net_20x20").source)
    raw["wave"] = {"theory": "airy", "height": 2.0, "period": 6.0}
    py, c = run(raw, "python", 2.0), run(raw, "compiled", 2.0)
    s = c[0]
    assert s.linear_solver == "second-order" and s.native_f() is not None
    assert s.native_solve() is not None
    assert_bitwise(py, c)
    # the C entry solves as the Python method does, bit for bit
    rhs = np.random.default_rng(2).normal(size=s.n)
    out = np.empty(s.n)
    s.native_solve()[1].solve(rhs, out)
    assert np.array_equal(out, s.lu.solve(rhs))


def test_the_python_solve_fallback_takes_the_same_steps():
    """A linear solver without a C entry (SuperLU here): the compiled steps call its Python
    ``solve``, the same steps bit for bit."""
    raw = cascapedia()
    py, c = run(raw, "python", 1.0, linear_solver="superlu"), run(raw, "compiled", 1.0, linear_solver="superlu")
    assert c[0].linear_solver == "superlu" and c[0].native_solve() is None
    assert c[0].native_f() is not None
    assert_bitwise(py, c)


def test_a_block_slip_during_the_run_is_taken_alike():
    """The sliding-block scene with the paper's rule in a 3 m/s current: a block slips during
    the dynamics (``after_step`` True: new discrete state, fresh Jacobian, FSAL f again)."""
    text = (HERE / "hard_cases" / "sliding_block.toml").read_text().replace(
        'model = "coulomb"', 'model = "paper"')
    runs = {}
    for loop in ("python", "compiled"):
        sim = Simulator(scene_from_dict(tomllib.loads(text)))
        sim.initialize(0.0)
        sim.solver.step_loop = loop
        sim.set("current.speed", 3.0)
        slipped, outs = [], []
        for k in range(40):
            sim.advance(0.5 * k, 0.5)
            slipped.append(tuple(sim.system.structure.blocks.slipped))
            outs.append(sim.outputs())
        runs[loop] = (sim, slipped, outs)
    (a, sa, oa), (b, sb, ob) = runs["python"], runs["compiled"]
    assert sa[0] != sa[-1], "no block slipped during the run"
    assert sb == sa and ob == oa
    assert np.array_equal(b.x, a.x)
    assert tuple(getattr(b.solver, c) for c in COUNTERS) == tuple(getattr(a.solver, c) for c in COUNTERS)


def test_failures_alike():
    """Newton allowed one iteration and no refresh never converges from the last stage value:
    h halves below the minimum. And a discrete update (``after_step``) that leaves a NaN in the
    state: f is not finite at the accepted state; one that does so without saying it changed
    anything: the next step's Newton iterates are not finite (a StepFailure, not a crash in the
    Jacobian). The same StepFailure after the same work on both paths."""
    raw = cascapedia()
    for case in ("h_min", "nan", "silent nan"):
        got = {}
        for loop in ("python", "compiled"):
            system = make_system(scene_from_dict(raw))
            x0, _ = static_equilibrium(system, 0.0, system.initial_state())
            opts = dict(max_newton=1, newton_refresh=0) if case == "h_min" else {}
            s = make_solver("sdirk", system, 0.0, x0, step_loop=loop, **{**OPTS, **opts})
            if case != "h_min":
                def poison(t, x, s=s):
                    if s.naccepted == 3:
                        x[7] = np.nan
                        return case == "nan"      # changed: f at the new discrete state
                    return False
                system.after_step = poison
                system.after_step_needed = lambda: True     # (every block slipped already)
            with pytest.raises(StepFailure) as info:
                s.advance(1.0)
            got[loop] = (str(info.value), tuple(getattr(s, c) for c in COUNTERS), s.t)
        assert got["compiled"] == got["python"]
        assert {"h_min": "below the minimum", "nan": "not finite",
                "silent nan": "non-finite Newton iterate"}[case] in got["python"][0]


def test_the_compiled_steps_run_by_default_without_python_steps_or_f():
    system = make_system(scene_from_dict(cascapedia()))
    x0, _ = static_equilibrium(system, 0.0, system.initial_state())
    s = make_solver("sdirk", system, 0.0, x0, **OPTS)
    assert s.step_loop == "compiled"
    calls = {"step": 0, "fun": 0}

    def no_step(*a):
        calls["step"] += 1
        raise AssertionError("the Python step ran")

    def counted_fun(t, x, f=s._fun_raw):
        calls["fun"] += 1
        return f(t, x)
    s._step_impl, s._fun_raw = no_step, counted_fun
    nfev = s.nfev
    s.advance(1.0)
    assert calls == {"step": 0, "fun": 0} and s.naccepted >= 10 and s.nfev > nfev + 30
    with pytest.raises(SceneError, match="solver.t_end"):     # backwards: refused, not run
        s.advance(0.5)
    assert s.t == 1.0


def test_the_step_loop_option():
    system = make_system(scene_from_dict(cascapedia()))
    x0 = system.initial_state()
    assert make_solver("sdirk", system, 0.0, x0, stage_loop="python").step_loop == "python"
    with pytest.raises(SceneError, match="solver.step_loop"):
        make_solver("sdirk", system, 0.0, x0, step_loop="fortran")
    with pytest.raises(SceneError, match="solver.step_loop"):
        make_solver("sdirk", system, 0.0, x0, stage_loop="python", step_loop="compiled")
