"""The compiled f of node-only scenes and the compiled explicit loop (``model.compiled.explicit``)
against their references.

``LineRhs.fun`` against ``System.evaluate`` (the compiled backend's kernels called group by
group from Python) and the numpy backend, in still water, a current and regular waves, for lines
and the net; ``RK45`` with ``loop="compiled"`` against ``loop="python"`` (its ``_step_impl``,
the reference): the same counters and the same states bit for bit, in fixed, harmonic and driven
support motion; its failure report; evaluations read back from the kernel (outputs, Jacobians)
equal to fresh ones; sdirk on the net with and without the kernel f, bit for bit; and which
scenes have the kernel.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from model import compiled
from model.errors import SceneError, StepFailure
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.solvers import RK45, make_solver

pytestmark = pytest.mark.skipif(compiled.explicit is None, reason="compiled kernels not built "
                                "(test_compiled.py fails the build)")

HEAVE = {"amplitude": [0.5, 0.0, 2.0], "period": [7.0, 0.0, 10.0], "phase": [30.0, 0.0, 0.0]}
STOKES = {"theory": "stokes2", "height": 3.0, "period": 8.0, "direction": 30.0, "ramp_time": 4.0}
JONSWAP = {"theory": "jonswap", "Hs": 2.5, "Tp": 8.0, "direction": 20.0, "seed": 4, "ramp_time": 5.0}


def _sim(name: str = "single_line", heave: bool = False, current: float = 0.0,
         backend: str = "compiled", method: str = "rk45", wave: dict | None = None,
         blocks: str | None = None, surface: bool = False, rigid: bool = False) -> Simulator:
    raw = tomllib.loads(load_scene(name).source)
    for body in (raw.get("buoy", []) + raw.get("sock", [])) if rigid else ():
        body["fidelity"] = "rigid"      # rigid bodies (spheres and cylinders) for every body
    if surface:         # [environment] free_surface: the nodes' wet fractions
        raw.setdefault("environment", {})["free_surface"] = True
    if blocks:          # every block under this law ("lift", "coulomb")
        for b in raw["block"]:
            b["model"] = blocks
    if heave:
        raw["anchor"][1]["motion"] = dict(HEAVE)
    if current:
        raw["current"] = {"speed": current, "direction": 20.0}
    if wave:
        raw["wave"] = dict(wave)
    raw.setdefault("solver", {}).update(backend=backend, method=method, rtol=1e-3, atol=1e-5)
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    return sim


def _states(sim: Simulator, k: int = 4, seed: int = 3) -> list[np.ndarray]:
    """Random states near the static one (positions and velocities perturbed: at the static
    state f is round-off)."""
    rng = np.random.default_rng(seed)
    x = sim.solver.x
    return [x + rng.normal(0.0, 0.05, x.shape) for _ in range(k)]


@pytest.mark.parametrize("case", [
    dict(), dict(heave=True), dict(current=0.4), dict(heave=True, current=0.4),
    dict(wave=STOKES, current=0.4), dict(wave={**STOKES, "stretching": "clip"}),
    dict(name="vessel_line", wave={**STOKES, "theory": "airy"}),
    dict(name="net_20x20", method="sdirk"),                     # its Airy wave and 2 m/s current
    dict(name="net_20x20", method="sdirk", wave=STOKES),
    dict(heave=True, current=0.3, wave=JONSWAP), dict(name="vessel_line", wave={**JONSWAP, "stretching": "clip"}),
    dict(name="net_20x20", method="sdirk", wave=JONSWAP),
    # longlines with rigid socks, point buoys, paper-rule blocks and sock touchdown
    dict(name="cascapedia", method="sdirk"), dict(name="cascapedia", method="sdirk", wave=STOKES),
    dict(name="cascapedia", method="sdirk", wave=JONSWAP), dict(name="test_problem", method="sdirk", wave=STOKES),
    dict(name="cascapedia", method="sdirk", wave={**JONSWAP, "precision": "single"}),   # float sums
    # a free surface (buoys floating at their draft, point bodies): the nodes' wet fractions
    dict(name="surface_longline", method="sdirk"), dict(name="surface_longline", method="sdirk", wave=STOKES),
    dict(name="surface_longline", method="sdirk", wave={**JONSWAP, "precision": "single"}, current=0.3),
    dict(name="vessel_line", wave={**STOKES, "theory": "airy"}, surface=True),     # knots, lines only
    # rigid floats (spheres) and socks (cylinders) under the free surface: their wet fractions
    dict(name="surface_longline", method="sdirk", wave=STOKES, rigid=True),
    dict(name="surface_longline", method="sdirk", rigid=True),
    dict(name="net_20x20", method="sdirk", wave=STOKES, surface=True),
    dict(heave=True, current=0.3, wave={**JONSWAP, "precision": "single", "stretching": "clip"}),
    dict(name="cascapedia", method="sdirk", wave=STOKES, blocks="lift"),        # lift-off blocks
    dict(name="cascapedia", method="sdirk", wave=STOKES, blocks="coulomb")])    # Coulomb sliders
def test_line_rhs_is_the_systems_f(case):
    sim = _sim(**case)
    ref = _sim(backend="numpy", **case)
    rhs = sim.system.compiled_rhs()
    assert rhs is not None and ref.system.compiled_rhs() is None      # numpy: the reference only
    for j, x in enumerate(_states(sim)):
        t = 0.37 + 2.9 * j
        f = rhs.fun(t, x)
        # the same kernels in the same order: equal to the groups' f bit for bit ...
        assert np.array_equal(f, sim.system.evaluate(t, x).dx)
        assert np.array_equal(f, sim.system.fun(t, x))
        # ... and to the numpy reference to round-off; a sea summed in single precision
        # (wave.precision) to float32's 1e-6, against the numpy kernel in double
        if (case.get("wave") or {}).get("precision") == "single":
            ref.system.wave.precision = "double"
            tol = 1e-6
        else:
            tol = 1e-10
        f_ref = ref.system.fun(t, x)
        assert np.abs(f - f_ref).max() <= tol * np.abs(f_ref).max()
        if tol > 1e-10:          # the float sums ran, not the double ones: the fluid at the nodes
            uf, uf_ref = sim.system.evaluate(t, x).uf, ref.system.evaluate(t, x).uf
            assert 1e-12 < np.abs(uf - uf_ref).max() / np.abs(uf_ref).max() <= 1e-6
        if case.get("blocks") == "coulomb":     # the sliders move in these states: their law ran
            assert np.count_nonzero(f[sim.system.layout.s_z]) > 0


def test_line_rhs_follows_the_driven_inputs():
    sim = _sim("vessel_line")
    sy = sim.system
    first = sy.compiled_rhs()
    assert sy.compiled_rhs() is first           # same inputs: the same kernel
    x0 = next(iter(_states(sim)))
    first.fun(2.0, x0)
    assert first.holds(2.0, x0)
    sy.set_driven(0 if sy.supports.sets[0].driven else 1, [111.5, 0.8, -1.6], [0.4, -0.2, 0.3], 2.0)
    rhs = sy.compiled_rhs()
    # a new hold goes into the same kernel (whose Jacobian chain stays bound), which forgets
    # the evaluation it made with the old one
    assert rhs is first and not rhs.holds(2.0, x0)
    for j, x in enumerate(_states(sim)):
        t = 2.0 + 0.3 * j
        assert np.array_equal(rhs.fun(t, x), sy.evaluate(t, x).dx)


def _run_both(sim: Simulator, times, inputs=None):
    out = []
    start = sim.system.discrete_state()        # the driven supports' hold: both runs from it
    for loop in ("python", "compiled"):
        sim.system.set_discrete_state(start)
        s = make_solver("rk45", sim.system, 0.0, sim.solver.x, rtol=1e-3, atol=1e-5, loop=loop)
        assert s.loop == loop
        trace = []
        for i, t in enumerate(times):
            if inputs is not None:
                inputs(i, t)
            s.advance(t)
            trace.append((s.t, s.x.copy(), s.f.copy(), s.h_abs,
                          tuple(getattr(s, c) for c in s.COUNTERS)))
        out.append(trace)
    return out


@pytest.mark.parametrize("case", [dict(), dict(heave=True), dict(heave=True, current=0.4),
                                  dict(name="vessel_line", wave={**STOKES, "theory": "airy"}, surface=True)])
def test_compiled_loop_takes_the_python_loops_steps_bit_for_bit(case):
    sim = _sim(**case)
    py, cc = _run_both(sim, np.arange(1, 61) * 0.05)
    for (t1, x1, f1, h1, c1), (t2, x2, f2, h2, c2) in zip(py, cc):
        assert t1 == t2 and h1 == h2 and c1 == c2
        assert np.array_equal(x1, x2) and np.array_equal(f1, f2)
    assert py[-1][4][3] > 100 and py[-1][4][4] > 0      # steps taken, and some rejected


def test_compiled_loop_with_driven_inputs_changing_every_step():
    sim = _sim("vessel_line")
    sy = sim.system
    i_drv = next(i for i, s in enumerate(sy.supports.sets) if s.driven)
    home = sy.supports.sets[i_drv].home[0]

    def inputs(i, t):       # a fairlead surging 1 m at 0.1 Hz, held first-order over each step
        w = 2 * np.pi * 0.1
        sy.set_driven(i_drv, home + [np.sin(w * (t - 0.1)), 0.0, 0.0], [w * np.cos(w * (t - 0.1)), 0, 0],
                      t - 0.1)

    py, cc = _run_both(sim, np.arange(1, 31) * 0.1, inputs)
    for a, b in zip(py, cc):
        assert a[0] == b[0] and a[3] == b[3] and a[4] == b[4] and np.array_equal(a[1], b[1])


def test_state_round_trip_is_bitwise():
    sim = _sim(heave=True)
    x0 = sim.solver.x
    a = make_solver("rk45", sim.system, 0.0, x0, rtol=1e-3, atol=1e-5, loop="compiled")
    a.advance(1.0)
    saved = a.get_state()
    a.advance(2.0)
    b = make_solver("rk45", sim.system, 0.0, x0, rtol=1e-3, atol=1e-5, loop="compiled")
    b.set_state(saved)
    b.advance(2.0)
    assert np.array_equal(a.x, b.x) and a.h_abs == b.h_abs and a.nfev == b.nfev


class _Tight(RK45):
    H_MIN_REL = 2e-3        # a minimum step the heave's snatch goes below: a failure to report


def test_failure_is_reported_as_by_the_python_loop():
    sim = _sim(heave=True)
    got = []
    for loop in ("python", "compiled"):
        s = _Tight(sim.system, 0.0, sim.solver.x, rtol=1e-6, atol=1e-8, loop=loop)
        with pytest.raises(StepFailure) as exc:
            s.advance(5.0)
        got.append((str(exc.value), s.t, s.x.copy(), s.naccepted, s.nrejected, s.nfev))
    (m1, t1, x1, *c1), (m2, t2, x2, *c2) = got
    assert "below the minimum" in m1 and m1 == m2
    assert t1 == t2 and c1 == c2 and np.array_equal(x1, x2)


def test_which_scenes_run_the_compiled_loop():
    # node-only lines: by default, the whole advance in one call
    for name in ("single_line", "vessel_line"):
        sim = _sim(name)
        assert sim.solver.name == "rk45" and sim.solver.loop == "compiled", name
        sim.advance(0.0, 0.2)
        assert sim.solver.naccepted > 0
    # bodies and blocks, also under a free surface (the kernel f, but their projection and
    # slips in Python): rk45's Python loop, and "compiled" refused
    for name, wave, blocks, kernel in (("cascapedia", None, None, True), ("test_problem", None, None, True),
                                       ("cascapedia", JONSWAP, None, True), ("surface_longline", None, None, True),
                                       ("cascapedia", None, "lift", True), ("cascapedia", None, "coulomb", True)):
        sim = _sim(name, method="sdirk", wave=wave, blocks=blocks)
        rhs = sim.system.compiled_rhs()
        assert (rhs is not None) == kernel and (rhs is None or not rhs.node_only), name
        assert make_solver("rk45", sim.system, 0.0, sim.solver.x).loop == "python"
        with pytest.raises(SceneError, match="solver.loop"):
            make_solver("rk45", sim.system, 0.0, sim.solver.x, loop="compiled")
    with pytest.raises(SceneError, match="solver.loop"):
        make_solver("rk45", _sim().system, 0.0, _sim().solver.x, loop="fortran")


def test_outputs_read_the_loops_last_evaluation():
    sim = _sim(heave=True)
    sy = sim.system
    calls = []
    evaluate = sy.evaluate
    sy.evaluate = lambda t, x: calls.append(t) or evaluate(t, x)      # counts the Python f
    sim.advance(0.0, 0.5)
    assert calls == []          # the outputs came from the kernel's FSAL evaluation
    t, x = sim.t, sim.solver.x
    ev = sy.evaluation_at(t, x)
    assert calls == []
    fresh = evaluate(t, x)
    for name in ("dx", "pos", "vel", "P", "V", "uf", "point_force", "node_force", "mass"):
        assert np.array_equal(getattr(ev, name), getattr(fresh, name)), name
    for name in ("length", "tangent", "taut", "tension", "rel_vel"):
        assert np.array_equal(getattr(ev.springs, name), getattr(fresh.springs, name)), name
    assert ev.af is None and fresh.af is None
    out = sim.outputs()
    rhs = sy.compiled_rhs()
    sy.forget_evaluation()          # forgotten: a new f (the kernel's), and the same outputs
    assert rhs.last_evaluation(t, x) is None
    assert sim.kind.compute_outputs(sy, x, t) == out and calls == []
    assert rhs.last_evaluation(t, x) is not None
    # another state: a new kernel f there, equal to the groups' f
    x2 = x + 1e-9
    ev2, fresh2 = sy.evaluation_at(t, x2), evaluate(t, x2)
    assert rhs.last_evaluation(t, x2) is not None and np.array_equal(ev2.dx, fresh2.dx)
    assert np.array_equal(ev2.springs.tension, fresh2.springs.tension) and len(calls) == 0


def test_kernel_evaluations_of_the_net_in_waves():
    # the hydrodynamic force (the net's drag output) and the wave's acceleration read back too
    sim = _sim("net_20x20", method="sdirk")
    sy = sim.system
    x = _states(sim, 1)[0]
    f = sy.fun(1.7, x)                  # the kernel
    ev, fresh = sy.evaluation_at(1.7, x), sy.evaluate(1.7, x)
    assert np.array_equal(f, fresh.dx)
    for name in ("dx", "uf", "af", "hydro", "point_force", "node_force", "P", "V"):
        assert np.array_equal(getattr(ev, name), getattr(fresh, name)), name


@pytest.mark.parametrize("name,wave,blocks", [("net_20x20", None, None), ("cascapedia", STOKES, None),
                                               ("cascapedia", STOKES, "lift"), ("cascapedia", STOKES, "coulomb")])
def test_sdirk_with_the_kernel_f_takes_the_same_steps(name, wave, blocks):
    # the net in its Airy wave, Cascapedia in Stokes-2 (paper-rule and lift-off blocks): f in
    # one kernel call, the Jacobians at the Newton iterates and the outputs from the kernel's
    # evaluations, against f group by group, bit for bit
    runs = []
    for kernel in (True, False):
        sim = _sim(name, method="sdirk", wave=wave, blocks=blocks)
        sim.system.kernel_f = kernel            # False: the groups one by one
        for i in range(10):
            sim.advance(0.1 * i, 0.1)
        s = sim.solver
        runs.append((s.x.copy(), tuple(getattr(s, c) for c in s.COUNTERS), sim.outputs()))
    (x1, c1, o1), (x2, c2, o2) = runs
    assert c1 == c2 and np.array_equal(x1, x2) and o1 == o2
    assert c1[1] > 0            # Jacobians were taken


def test_simulator_state_round_trip_with_the_compiled_loop():
    # a Simulator saved mid-run and resumed in a new one: the same states and outputs, bit for
    # bit (the compiled loop, its kernel's evaluation read back for the outputs)
    a = _sim(heave=True, wave=JONSWAP)
    for i in range(5):
        a.advance(0.1 * i, 0.1)
    saved = a.get_state()
    for i in range(5, 10):
        a.advance(0.1 * i, 0.1)
    b = _sim(heave=True, wave=JONSWAP)
    b.set_state(saved)
    for i in range(5, 10):
        b.advance(0.1 * i, 0.1)
    assert b.solver.loop == "compiled"
    assert np.array_equal(a.solver.x, b.solver.x) and a.outputs() == b.outputs()


def test_the_kernel_places_held_and_slipped_blocks():
    # the paper rule's block points: at home while held, under the node once slipped; the
    # kernel reads the set's slip flags at every evaluation
    sim = _sim("cascapedia", method="sdirk", wave=STOKES)
    sy = sim.system
    rhs = sy.compiled_rhs()
    slipped = sy.structure.blocks.slipped
    for pattern in (np.arange(len(slipped)) % 3 == 0, np.zeros(len(slipped), bool)):
        slipped[:] = pattern
        for j, x in enumerate(_states(sim, 2, seed=7)):
            assert np.array_equal(rhs.fun(1.1 + j, x), sy.evaluate(1.1 + j, x).dx)


def test_the_kernel_holds_lifted_blocks_at_their_weight():
    # lift-off: a slipped block's line tension held at the block's submerged weight W, read at
    # every evaluation from the set's slip flags and the group's switch; the held segments
    # read back from the kernel as the groups' f marks them
    sim = _sim("cascapedia", method="sdirk", wave=STOKES, blocks="lift")
    sy = sim.system
    rhs = sy.compiled_rhs()
    blk = sy.structure.blocks
    lift = next(g for g in sy.groups if g.name == "lift")
    blk.slipped[:] = True
    held = 0
    for on in (True, False):
        sy.set_lift_off(on)
        for j, x in enumerate(_states(sim, 2, seed=11)):
            t = 2.3 + j
            f = rhs.fun(t, x)
            ev, fresh = sy.evaluation_at(t, x), sy.evaluate(t, x)
            assert np.array_equal(f, fresh.dx)
            assert np.array_equal(ev.springs.tension, fresh.springs.tension)
            if fresh.springs.capped is None:
                assert ev.springs.capped is None
                continue
            assert np.array_equal(ev.springs.capped, fresh.springs.capped)
            seg = blk.segment[fresh.springs.capped[blk.segment]]
            # independent of both: a held line carries exactly W of its block
            assert np.array_equal(fresh.springs.tension[seg], blk.weight[np.isin(blk.segment, seg)])
            held += int(on)
    assert lift.enabled is False and held > 0      # the states did lift blocks while on


@pytest.mark.parametrize("rigid", [False, True])
def test_jacobian_on_the_kernels_free_surface_evaluation(rigid):
    """Under a free surface the kernel's evaluation carries the wet fractions, their dphi/dz,
    the elevation and the masses m + phi A (nodes; rigid bodies' (B,3)): a Jacobian read from
    it equals, bit for bit, the one from a group-by-group evaluation at the same state."""
    sim = _sim("surface_longline", method="sdirk", wave=STOKES, rigid=rigid)
    sy = sim.system
    rhs = sy.compiled_rhs()
    assert rhs is not None
    for j, x in enumerate(_states(sim, 2)):
        t = 1.3 + 0.7 * j
        sy.forget_evaluation()
        rhs.fun(t, x)
        ev = sy.evaluation_view(t, x)
        assert (getattr(ev, "body_mass", None) is not None) == rigid
        if rigid:       # the floats are rigid spheres, partly wet: m + phi A below m + A
            fully = next(g for g in sy.groups if type(g).__name__ == "RigidBodies").inv_m
            assert np.any(1.0 / ev.body_mass > fully * (1 + 1e-6))
        else:           # the floats are nodes, partly wet
            assert np.any((ev.wet > 0) & (ev.wet < 1))
        J_kernel = sy.jac(t, x)
        sy.kernel_f = False
        sy.forget_evaluation()
        fresh = sy.evaluate(t, x)
        for name in ("wet", "dwet", "mass", "body_mass"):
            a, b = getattr(ev, name, None), getattr(fresh, name, None)
            assert (a is None and b is None) or np.array_equal(a, b), name
        J_groups = sy.jac(t, x)
        sy.kernel_f = True
        assert np.array_equal(J_kernel.indices, J_groups.indices)
        assert np.array_equal(J_kernel.data, J_groups.data)
