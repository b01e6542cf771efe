"""The Jacobian as one compiled call (``model.jacobian_chain.StepChainPlan``): the groups' kernels, the
pair sums, the body rows and the quaternion columns bound once to the one-kernel f's buffers and
run by ``model.compiled.assembly.StepChain``, against the same Jacobian assembled through the
groups' Python (bit for bit: the same kernels on the same values) and against the numpy backend
(1e-10, as tests/test_compiled.py); in use by default, rebuilt when the discrete state changes,
and not used where the scene needs the Python (a free surface's wet masses).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from model import compiled
from model.components.block_paper import PaperBlocks
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

WAVES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}


def _sim(raw: dict, backend: str = "compiled", T: float = 1.0) -> Simulator:
    raw = dict(raw)
    raw["solver"] = {**raw.get("solver", {}), "method": "sdirk", "rtol": 1e-2, "atol": 1e-3,
                     "backend": backend}
    raw["experiment"] = {"start": 0.0, "stop": 100.0, "step": 0.1}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    t = 0.0
    while t < T - 1e-9:
        sim.advance(t, 0.1)
        t += 0.1
    return sim


def _raw(name: str, waves: bool = True) -> dict:
    raw = tomllib.loads(load_scene(name).source)
    if waves and raw.get("wave", {}).get("theory") != "measured":
        raw["wave"] = {**WAVES, **({"ramp_time": 0.0} if "ramp_time" in raw.get("wave", {}) else {})}
    return raw


def _chained_and_assembled(sim: Simulator, t: float, x: np.ndarray):
    """(J by the chain, J through the groups) at (t, x), f evaluated there first (as a solver
    refreshes J at the iterate it has just evaluated)."""
    sysm, jac = sim.system, sim.system.jacobian
    sysm.fun(t, x)
    if jac.chain is None or jac.chain.key != sysm.discrete_key():
        sysm.jac(t, x)                          # assembled: the chain of this discrete state
    n = jac.n_chained
    Jc = sysm.jac(t, x)
    assert jac.n_chained == n + 1, "the chain was not used"
    kept, jac.chain = jac.chain, None
    try:
        n = jac.n_assembled
        Ja = sysm.jac(t, x)
        assert jac.n_assembled == n + 1
    finally:
        jac.chain = kept
    return Jc, Ja


def _states(sim: Simulator, rng: np.random.Generator, k: int = 2):
    lay = sim.system.layout
    x0 = sim.solver.x.copy()
    yield x0
    for _ in range(k):
        x = x0.copy()
        x[lay.s_pos] += 0.02 * rng.standard_normal(lay.s_pos.stop - lay.s_pos.start)
        x[lay.n_q:lay.s_z.start] += 0.1 * rng.standard_normal(lay.s_z.start - lay.n_q)
        yield sim.system.project(x)


def _same(Jc, Ja) -> None:
    np.testing.assert_array_equal(Jc.indptr, Ja.indptr)
    np.testing.assert_array_equal(Jc.indices, Ja.indices)
    np.testing.assert_array_equal(Jc.data, Ja.data)


@pytest.mark.parametrize("name", ["cascapedia", "single_line", "net_20x20", "test_problem", "vessel_line"])
def test_the_chain_equals_the_assembled_jacobian_bit_for_bit(name: str) -> None:
    sim = _sim(_raw(name))
    rng = np.random.default_rng(3)
    for i, x in enumerate(_states(sim, rng)):
        Jc, Ja = _chained_and_assembled(sim, 1.3 + i, x)
        _same(Jc, Ja)


@pytest.mark.parametrize("name", ["cascapedia", "net_20x20"])
def test_the_chain_equals_the_numpy_jacobian(name: str) -> None:
    fast, ref = _sim(_raw(name)), _sim(_raw(name), "numpy", T=0.0)
    rng = np.random.default_rng(5)
    for i, x in enumerate(_states(fast, rng)):
        t = 2.1 + i
        Jc, _ = _chained_and_assembled(fast, t, x)
        ref.system.fun(t, x)
        J0 = ref.system.jac(t, x).toarray()
        assert np.abs(Jc.toarray() - J0).max() <= 1e-10 * np.abs(J0).max(), i


def test_a_run_in_waves_takes_nearly_every_jacobian_from_the_chain() -> None:
    # sdirk refreshes J at the Newton iterate it has just evaluated: the chain's buffers hold
    # it; only a step-start Jacobian after the outputs' evaluation goes through the groups
    sim = _sim(_raw("cascapedia"), T=3.0)
    jac = sim.system.jacobian
    # the compiled step loop makes them through the chain at C level (tests/test_native_jacobian.py)
    assert jac.n_chained + sim.solver.nnative > 10 * jac.n_assembled > 0


def test_the_chain_follows_the_blocks_slip() -> None:
    sim = _sim(_raw("cascapedia"))
    sysm = sim.system
    blk = next(g for g in sysm.groups if isinstance(g, PaperBlocks)).blocks
    saved = blk.slipped.copy()
    x, t = sim.solver.x.copy(), 1.7
    try:
        for pattern in (slice(0, None, 2), slice(1, None, 2)):
            blk.slipped[:] = False
            blk.slipped[pattern] = True          # another discrete state: another pattern
            sysm.forget_evaluation()
            key = sysm.discrete_key()
            sysm.fun(t, x)
            n = sysm.jacobian.n_assembled
            first = sysm.jac(t, x)               # assembled, and the chain made for this state
            assert sysm.jacobian.n_assembled == n + 1 and sysm.jacobian.chain.key == key
            Jc, Ja = _chained_and_assembled(sim, t, x)
            _same(Jc, Ja)
            _same(first, Ja)
    finally:
        blk.slipped[:] = saved
        sysm.forget_evaluation()


def test_held_lift_lines_in_the_chain() -> None:
    # the lift-off rule holds a slipped block's line at its weight W (its segment "capped"):
    # the springs' kernel reads the one-kernel f's flags, which change from one f to the next
    raw = _raw("cascapedia")
    for g in raw["block"]:
        g["model"] = "lift"
    sim = _sim(raw, T=0.0)
    blk = next(g for g in sim.system.groups if isinstance(g, PaperBlocks)).blocks
    blk.slipped[:] = True           # every block slipped: its line vertical under the node
    sim.system.forget_evaluation()
    t, held, free = 0.0, [], []
    while t < 10.0 - 1e-9 and len(held) < 2:
        sim.advance(t, 0.1)
        t += 0.1
        capped = sim.system.evaluate(t, sim.solver.x).springs.capped
        (held if capped is not None else free).append((t, sim.solver.x.copy()))
    assert held and free, "no lift-off line held in 10 s of waves, or no state without"
    ref = _sim(raw, "numpy", T=0.0)
    next(g for g in ref.system.groups if isinstance(g, PaperBlocks)).blocks.slipped[:] = True
    ref.system.forget_evaluation()
    for t, x in held[:2] + free[-1:]:
        Jc, Ja = _chained_and_assembled(sim, t, x)
        _same(Jc, Ja)
        assert (ref.system.evaluate(t, x).springs.capped is not None) == ((t, x) in held[:2])
        J0 = ref.system.jac(t, x).toarray()
        assert np.abs(Jc.toarray() - J0).max() <= 1e-10 * np.abs(J0).max()


def test_a_free_surface_scene_assembles_through_the_groups() -> None:
    # the wet added mass changes the node masses (the final gather's row scale) at every f
    sim = _sim(_raw("surface_longline", waves=False))
    assert sim.system.jacobian.chain is None and sim.system.jacobian.n_chained == 0
    assert sim.system.jacobian.n_assembled > 0


def test_bound_pair_sums_in_a_step_chain_redo_the_sums() -> None:
    asm = compiled.assembly
    rng = np.random.default_rng(11)
    arrays = [rng.standard_normal(7), rng.standard_normal(5)]
    src = np.array([0, 3, (1 << asm.SRC_SHIFT) | 4, 6, (1 << asm.SRC_SHIFT) | 0], np.int32)
    tgt = np.array([2, 0, 5, 2, 0], np.int32)
    neg = np.array([0, 1, 0, 1, 0], np.int8)
    sums = asm.PairSums(src, neg, tgt, 3)
    out = np.full(6, 9.0)
    chain = asm.StepChain([sums.bind(arrays, out)])
    for _ in range(2):
        arrays[0][:] = rng.standard_normal(7)       # new values in the bound arrays
        arrays[1][:] = rng.standard_normal(5)
        chain()
        v = np.concatenate(arrays)
        expect = np.full(6, 9.0)                    # slots no entry targets: left alone
        expect[2] = v[0] - v[6]
        expect[0] = -v[3] + v[7]
        expect[5] = v[7 + 4]
        np.testing.assert_array_equal(out, expect)


def test_a_step_chain_runs_its_kernels_in_order() -> None:
    # the second kernel reads what the first wrote: seabed blocks into arrays the pair sums read
    asm, drag = compiled.assembly, compiled.drag
    pos = np.array([[0.0, 0.0, -21.0], [1.0, 0.0, -19.0]])
    nodes = np.array([0, 1])
    kz, cz = np.zeros((2, 1, 1)), np.zeros((2, 1, 1))
    bed = drag.SeabedBlocks(pos, nodes, np.array([5.0, 6.0]), np.array([0.5, 0.6]), 20.0, kz, cz)
    sums = asm.PairSums(np.array([0, 1 << asm.SRC_SHIFT], np.int32), np.zeros(0, np.int8),
                        np.array([0, 1], np.int32), 2)
    out = np.zeros(2)
    chain = asm.StepChain([bed, sums.bind([kz, cz], out)])
    chain()
    np.testing.assert_array_equal(out, [-5.0, -0.5])     # node 0 below the seabed at -20 m
    pos[0, 2], pos[1, 2] = -19.0, -20.5                  # the bound positions move
    chain()
    np.testing.assert_array_equal(out, [0.0, 0.0])
    np.testing.assert_array_equal(kz.ravel(), [0.0, -6.0])


def test_a_step_chain_refuses_an_object_without_its_own_step() -> None:
    class Foreign:
        def native(self):
            return compiled.drag.SeabedBlocks(np.zeros((1, 3)), np.zeros(1, np.int64), np.ones(1),
                                              np.ones(1), 1.0, np.zeros((1, 1, 1)),
                                              np.zeros((1, 1, 1))).native()
    with pytest.raises(ValueError, match="another object"):
        compiled.assembly.StepChain([Foreign()])
