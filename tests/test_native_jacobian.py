"""The Jacobian refresh at C level in sdirk's compiled steps (``model.jacobian_chain.NativeJacobian``,
``StageLoop.set_jacobian`` of ``model.compiled.esdirk``): the chain's kernels and the CSR gather
into one of two value buffers, the scatter into the block tree, its factorization and solve,
called by the step loop without Python.

- its Jacobian equals the System's (``Jacobian.__call__``) bit for bit, and the bound gather
  and scatter equal ``row_gather`` and ``scatter``;
- a run in waves makes its Jacobians and factorizations there, with no call of the solver's
  Python Jacobian or factorization methods (nor of ``after_step`` once every block has
  slipped: ``after_step_needed``), and every Jacobian is counted once;
- a singular factorization goes to the Python ``_factor`` (the tree again, then SuperLU this
  once): the same steps as the Python step loop, bit for bit;
- the net's second-order LU alike (``ReducedTake``, ``ReducedLU``): its take equals
  ``set_jacobian``'s, a J whose kinematic rows are not dq/dt = v is refused by its C factor,
  and a run in waves makes every Jacobian and factorization at C level.

The steps' agreement with the Python steps in every other case is tests/test_compiled_steps.py
(which now runs this path) and the state round trip tests/test_compiled_esdirk.py.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
import scipy.sparse as sps

from model import compiled
from model.equilibrium import static_equilibrium
from model.kinds import make_system
from model.scene import load_scene, scene_from_dict
from model.solvers import make_solver
from model.jacobian_blocks import csr_from_structure
from model.solvers.blocktree import BlockTreeLU, NotStructured

pytestmark = pytest.mark.skipif(compiled.esdirk is None, reason="compiled kernels not built")

COUNTERS = ("nfev", "njev", "nlu", "naccepted", "nrejected", "nnewton_fail", "nrefresh")
WAVES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
OPTS = dict(rtol=1e-2, atol=1e-3, max_step=1.0)


def _solver(step_loop: str = "compiled"):
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["wave"] = dict(WAVES)
    system = make_system(scene_from_dict(raw))
    x0, _ = static_equilibrium(system, 0.0, system.initial_state())
    return make_solver("sdirk", system, 0.0, x0, step_loop=step_loop, **OPTS)


def _states(s, times) -> np.ndarray:
    """The states after advancing ``s`` to each of ``times`` [s]."""
    xs = []
    for T in times:
        s.advance(T)
        xs.append(s.x.copy())
    return np.array(xs)


def _assert_same_steps(runs: dict) -> None:
    """The compiled steps' run equals the Python steps' run: counters and states, bit for bit."""
    (a, xa), (b, xb) = runs["python"], runs["compiled"]
    assert tuple(getattr(b, c) for c in COUNTERS) == tuple(getattr(a, c) for c in COUNTERS)
    assert np.array_equal(xa, xb) and np.array_equal(a.f, b.f)
    assert b.nnative > 0


def test_the_native_jacobian_equals_the_systems_bit_for_bit():
    s = _solver()
    s.advance(0.5)
    sysm = s.problem
    assert s.native_jacobian() is not None
    nat = s._native
    assert nat.plan is sysm.compiled_jacobian() and nat.rhs is sysm.compiled_rhs()
    rng = np.random.default_rng(3)
    x = s.x + 1e-3 * rng.standard_normal(s.n) * (np.abs(s.x) + 1e-2)
    t = s.t + 0.05
    J = sysm.jac(t, x)                  # the Python call: f there, then the chain, then the gather
    before = nat.runs
    for k in (0, 1):
        nat.assemble[k].run()           # the buffers hold (t, x) now: the same J
        assert np.array_equal(nat.data[k], J.data)
        assert nat.matrices[k].data is nat.data[k]
        assert np.array_equal(nat.matrices[k].indices, J.indices)
        assert np.array_equal(nat.matrices[k].indptr, J.indptr)
    assert nat.runs == before + 2
    s.native_jacobian()
    assert s._native is nat                         # made once per chain


def test_the_bound_gather_and_scatter_equal_their_one_call_kernels():
    rng = np.random.default_rng(4)
    n, V, E = 7, 40, 23
    indptr = np.sort(rng.integers(0, E + 1, n - 1))
    indptr = np.r_[0, indptr, E].astype(np.int32)
    src = rng.integers(0, V, E).astype(np.int32)
    values, scale = rng.standard_normal(V), rng.standard_normal(n)
    ref, out = np.empty(E), np.empty(E)
    compiled.assembly.row_gather(values, scale, indptr, src, ref)
    g = compiled.assembly.RowGather(values, scale, indptr, src, out)
    g.run()
    assert np.array_equal(out, ref)
    values[:] = rng.standard_normal(V)          # the present values, read again
    g.run()
    compiled.assembly.row_gather(values, scale, indptr, src, ref)
    assert np.array_equal(out, ref)
    with pytest.raises(ValueError, match="sources must lie in"):
        compiled.assembly.RowGather(values, scale, indptr, np.r_[src[:-1], V].astype(np.int32), out)
    with pytest.raises(ValueError, match="row pointer"):
        compiled.assembly.RowGather(values, scale, indptr[:-1], src, out)
    target = rng.integers(0, 11, E).astype(np.int32)
    buf_ref, buf = np.full(11, 5.0), np.full(11, 5.0)
    compiled.blocktree.scatter(target, out, buf_ref)
    compiled.blocktree.Scatter(target, out, buf).run()
    assert np.array_equal(buf, buf_ref)
    assert np.array_equal(buf, np.bincount(target, out, 11))
    with pytest.raises(ValueError, match="targets must lie in"):
        compiled.blocktree.Scatter(np.r_[target[:-1], 11].astype(np.int32), out, buf)


def test_a_run_refreshes_its_jacobians_without_python():
    """Between communication points the compiled steps call none of the solver's Python
    Jacobian or factorization methods, and not the System's ``after_step`` once every block
    has slipped (Cascapedia's 18, in the static solve)."""
    s = _solver()
    s.advance(0.5)          # the first Jacobians through Python: they make the chain
    sysm = s.problem
    jac = sysm.jacobian
    assert sysm.after_step_needed() is False and sysm.structure.blocks.slipped.all()
    calls = []

    def forbid(name):
        def f(*a, **k):
            calls.append(name)
            raise AssertionError(f"{name} called")
        return f
    for name in ("refresh_jacobian", "_update_jacobian", "_factor"):
        setattr(s, name, forbid(name))
    sysm.jac = forbid("jac")
    sysm.after_step = forbid("after_step")
    njev, nlu, nrefresh, native = s.njev, s.nlu, s.nrefresh, s.nnative
    s.advance(3.0)
    assert calls == []
    assert s.nrefresh > nrefresh and s.nlu > nlu
    assert s.nnative - native == s.njev - njev > 10      # each Jacobian counted once
    assert jac.n_chained + jac.n_assembled > 0           # (the first ones, through Python)


def test_a_singular_factorization_goes_to_python_and_takes_the_same_steps():
    """The tree's C factorization replaced by one that always finds a singular band: each
    factorization then goes to ``_factor`` (which factors the same J by the tree's Python
    entry), and the steps are the Python step loop's, bit for bit."""
    # a 2-state core whose I - a J is exactly singular for any a in the steps' range:
    # a J = 1e300 a everywhere absorbs the identity
    lay = {"core": np.array([[0, 1]]), "core_bandwidth": 1, "leaves": []}
    bad = BlockTreeLU(lay, 2, compiled=True)
    bad.set_jacobian(sps.csr_matrix(np.full((2, 2), 1e300)))
    with pytest.raises(np.linalg.LinAlgError):
        bad.factor(1e-3)
    runs, fallbacks = {}, []
    for loop in ("python", "compiled"):
        s = _solver(loop)
        if loop == "compiled":
            tree, real = s._tree, s._tree.native_factor
            tree.native_factor = lambda J, data: None if real(J, data) is None else \
                (real(J, data)[0], bad.kernel.native_factor(), real(J, data)[2])
            real_factor = s._factor

            def counted(h, f=real_factor):
                fallbacks.append(h)
                f(h)
            s._factor = counted
        runs[loop] = (s, _states(s, 0.1 * np.arange(1, 16)))
    assert len(fallbacks) > 0 and runs["compiled"][0].linear_solver == "velocity-tree"
    _assert_same_steps(runs)


def _net_solver():
    raw = tomllib.loads(load_scene("net_20x20").source)
    raw["wave"] = {"theory": "airy", "height": 2.0, "period": 6.0}
    system = make_system(scene_from_dict(raw))
    x0, _ = static_equilibrium(system, 0.0, system.initial_state())
    return make_solver("sdirk", system, 0.0, x0, **OPTS)


def test_the_net_refreshes_its_jacobians_without_python():
    s = _net_solver()
    s.advance(0.5)
    assert s.linear_solver == "second-order"
    calls = []
    for name in ("refresh_jacobian", "_update_jacobian", "_factor"):
        setattr(s, name, lambda *a, name=name: calls.append(name))
    njev, nlu, native = s.njev, s.nlu, s.nnative
    s.advance(8.0)
    assert calls == [] and s.nlu > nlu
    assert s.nnative - native == s.njev - njev > 3


def test_the_nets_take_equals_set_jacobian_and_refuses_other_kinematic_rows():
    s = _net_solver()
    s.advance(0.3)
    s.native_jacobian()
    lu, nat = s._tree, s._native
    takes, factor, solve = lu.native_factor(nat.matrices[0], nat.data)
    rng = np.random.default_rng(5)
    x = s.x + 1e-4 * rng.standard_normal(s.n)
    J = s.problem.jac(0.3, x)
    nat.assemble[1].run()                       # the buffers hold (0.3, x): J's values
    assert np.array_equal(nat.data[1], J.data)
    lu.set_jacobian(J)
    want = (lu._aq_vals.copy(), lu._av_vals.copy(), lu._Aq.data.copy())
    lu._aq_vals[:], lu._av_vals[:], lu._Aq.data[:] = 0.0, 0.0, 0.0
    takes[1].run()
    assert all(np.array_equal(a, b) for a, b in zip((lu._aq_vals, lu._av_vals, lu._Aq.data), want))
    a = 0.02
    assert lu._rlu.factor(a) == 0 and lu._rlu.ok
    b = rng.standard_normal(s.n)
    out = np.empty(s.n)
    lu._rlu.solve(b, out)
    M = np.eye(s.n) - a * J.toarray()
    assert np.abs(M @ out - b).max() <= 1e-10 * np.abs(b).max()
    # a J whose position rows are not dq/dt = v: set_jacobian raises, the take's C factor refuses
    k = lu._kin_pos[np.flatnonzero(lu._kin_expected)[0]]
    nat.data[1][k] = 2.0
    takes[1].run()
    assert lu._rlu.kin_bad and lu._rlu.factor(a) == 2 and not lu._rlu.ok
    with pytest.raises(NotStructured):
        lu.set_jacobian(csr_from_structure(nat.plan.pattern.csr, nat.data[1].copy()))
    nat.data[1][k] = 1.0
    takes[1].run()
    assert not lu._rlu.kin_bad and lu._rlu.factor(a) == 0


def test_a_restored_state_without_a_factorization_takes_the_python_steps():
    """A state saved while no factorization was held (``h_lu`` NaN: after a failed one, or
    edited) and restored later in the run: the solver's J is then in neither value buffer, and
    the tree last took one of them; the next Jacobian written there must be taken again."""
    runs = {}
    for loop in ("python", "compiled"):
        s = _solver(loop)
        s.advance(1.0)
        state = s.get_state()
        state["h_lu"], state["need_jac"] = np.nan, 1.0
        s.advance(2.6)
        s.set_state(state)
        runs[loop] = (s, _states(s, 0.1 * np.arange(11, 31)))
    _assert_same_steps(runs)


def test_two_solvers_on_one_system_keep_their_own_jacobians():
    """Each solver's Jacobian buffers are its own: a second solver on the same System leaves
    the first one's matrix as it was (``OdeProblem.jac``), and the first then goes on as a
    solver alone would."""
    a = _solver()
    x0 = a.x.copy()
    a.advance(1.0)
    J = a._J.data.copy()
    b = make_solver("sdirk", a.problem, 0.0, x0, **OPTS)
    b.advance(0.3)
    assert b.nnative > 0 and b._native is not a._native
    assert np.array_equal(a._J.data, J)
    alone = _solver()
    alone.advance(1.0)
    for T in (1.5, 2.0):
        a.advance(T)
        alone.advance(T)
    assert np.array_equal(a.x, alone.x)
    assert tuple(getattr(a, c) for c in COUNTERS) == tuple(getattr(alone, c) for c in COUNTERS)


def test_the_block_tree_takes_the_same_steps_at_c_level():
    """The whole-state block tree (``linear_solver = "block-tree"``) through its own scatter and
    factor capsules: the Python step loop's steps, bit for bit."""
    runs = {}
    for loop in ("python", "compiled"):
        raw = tomllib.loads(load_scene("cascapedia").source)
        raw["wave"] = dict(WAVES)
        system = make_system(scene_from_dict(raw))
        x0, _ = static_equilibrium(system, 0.0, system.initial_state())
        s = make_solver("sdirk", system, 0.0, x0, step_loop=loop, linear_solver="block-tree", **OPTS)
        runs[loop] = (s, _states(s, 0.1 * np.arange(1, 16)))
    assert runs["compiled"][0].linear_solver == "block-tree"
    _assert_same_steps(runs)
