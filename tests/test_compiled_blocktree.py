"""The compiled block-tree factorization (``model.compiled.blocktree``) against the numpy
reference of ``model.solvers.blocktree.BlockTreeLU``, and both against dense LAPACK.

The compiled path factors each leaf by its own LU instead of inverting it, so it agrees with the
numpy path to round-off amplified by the conditioning of ``I - a J``: the tests hold both to the
backward error of a direct solve (``|M x - b| <= 1e-14 |M| |x|``, independent of conditioning)
and to each other at 1e-11 relative on the Cascapedia Jacobian (1e-12 on the random layouts).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
import scipy.sparse as sps

from model import compiled
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.solvers import make_solver
from model.solvers.blocktree import BlockTreeLU, NotStructured

MODES = [dict(compiled=False), dict(compiled=True)]
IDS = ["numpy", "compiled"]


def _backward_error(M: np.ndarray, x: np.ndarray, b: np.ndarray) -> float:
    """|M x - b|_inf / (|M|_inf |x|_inf): round-off of a stable solve, whatever M's condition."""
    return float(np.abs(M @ x - b).max() / (np.abs(M).sum(1).max() * np.abs(x).max()))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _assert_solves(M: np.ndarray, x: np.ndarray, b: np.ndarray) -> None:
    """x solves M x = b as a stable direct solver does: backward error at round-off, and the
    forward error against dense LAPACK within the condition number times round-off."""
    assert _backward_error(M, x, b) <= 1e-14
    cond = np.linalg.cond(M, np.inf)
    assert _rel(x, np.linalg.solve(M, b)) <= max(1e-12, 1e-15 * cond)


def test_the_kernel_is_built():
    assert compiled.blocktree is not None, compiled.MISSING
    assert "blocktree" in compiled.KERNELS


# ---------------------------------------------------------------- random matrices of a layout
def _random_case(rng, Nc: int, dc: int, bw: int, leaf_dims: list[int], per_group: int,
                 shuffle: bool = True):
    """(layout, n, J) with random values on every structurally allowed entry: the chain's
    band, each leaf's own block and its couplings to its parent (a random core component)."""
    n = Nc * dc + per_group * sum(leaf_dims)
    perm = rng.permutation(n) if shuffle else np.arange(n)
    core = perm[:Nc * dc].reshape(Nc, dc)
    o, leaves = Nc * dc, []
    for dl in leaf_dims:
        idx = perm[o:o + per_group * dl].reshape(per_group, dl)
        o += per_group * dl
        leaves.append((idx, rng.integers(0, Nc, per_group)))
    D = np.zeros((n, n))
    for i in range(Nc):
        for j in range(max(0, i - bw), min(Nc, i + bw + 1)):
            D[np.ix_(core[i], core[j])] = rng.standard_normal((dc, dc))
    for idx, parent in leaves:
        for e, p in enumerate(parent):
            D[np.ix_(idx[e], idx[e])] = rng.standard_normal((idx.shape[1],) * 2)
            D[np.ix_(idx[e], core[p])] = rng.standard_normal((idx.shape[1], dc))
            D[np.ix_(core[p], idx[e])] = rng.standard_normal((dc, idx.shape[1]))
    return {"core": core, "core_bandwidth": bw, "leaves": leaves}, n, sps.csr_matrix(D)


@pytest.mark.parametrize("case", [
    dict(Nc=9, dc=6, bw=1, leaf_dims=[13, 6, 2], per_group=5),      # a longline's leaves
    dict(Nc=7, dc=3, bw=2, leaf_dims=[4, 1], per_group=4),          # generic sizes, wider band
    dict(Nc=1, dc=6, bw=1, leaf_dims=[13], per_group=3),            # one node, leaves on it
    dict(Nc=12, dc=6, bw=1, leaf_dims=[], per_group=0),             # no leaves at all
    dict(Nc=5, dc=6, bw=1, leaf_dims=[6, 13], per_group=0),         # empty leaf groups
    dict(Nc=10, dc=12, bw=5, leaf_dims=[3], per_group=3),           # band wider than the stack copy
])
@pytest.mark.parametrize("a", [1e-3, 0.3, 2.0])
def test_random_layouts_equal_the_numpy_reference_and_dense_lapack(case, a):
    rng = np.random.default_rng(11)
    lay, n, J = _random_case(rng, **case)
    M = np.eye(n) - a * J.toarray()
    B = rng.standard_normal((n, 3))
    x_dense = np.linalg.solve(M, B)
    sols = {}
    for mode, name in zip(MODES, IDS):
        tree = BlockTreeLU(lay, n, **mode)
        tree.set_jacobian(J)
        tree.factor(a)
        sols[name] = np.stack([tree.solve(B[:, k]) for k in range(3)], 1)
        assert _backward_error(M, sols[name], B) <= 1e-14, name
    cond = np.linalg.cond(M, np.inf)
    for name in IDS[1:]:        # forward error bounded by the condition times round-off
        assert _rel(sols[name], sols["numpy"]) <= max(1e-12, 1e-15 * cond), name
        assert _rel(sols[name], x_dense) <= max(1e-12, 1e-15 * cond), name


def test_refactor_for_another_a_and_new_values_of_the_same_pattern():
    """The compiled kernel keeps its arrays between calls: a second factor (other a) and a new
    Jacobian with the same pattern must not see anything of the first."""
    rng = np.random.default_rng(2)
    lay, n, J = _random_case(rng, Nc=6, dc=6, bw=1, leaf_dims=[13, 6], per_group=3)
    J2 = J.copy()
    J2.data = rng.standard_normal(J2.nnz)
    b = rng.standard_normal(n)
    tree = BlockTreeLU(lay, n, compiled=True)
    for JJ, a in ((J, 0.1), (J, 0.7), (J2, 0.7), (J2.tocsc(), 0.05), (J.toarray(), 0.1)):
        tree.set_jacobian(JJ)
        x = tree.factor(a).solve(b)
        _assert_solves(np.eye(n) - a * sps.csr_matrix(JJ).toarray(), x, b)
    # a factorization belongs to the matrix it was made from, not to the next set_jacobian
    for mode in MODES:
        tree = BlockTreeLU(lay, n, **mode)
        tree.set_jacobian(J)
        tree.factor(0.3)
        tree.set_jacobian(J2)
        _assert_solves(np.eye(n) - 0.3 * J.toarray(), tree.solve(b), b)


def test_pivoting_inside_a_leaf():
    """A leaf whose M = I - a LL has zero diagonal entries (nonsingular): without row
    interchanges its LU divides by zero."""
    rng = np.random.default_rng(4)
    lay, n, J = _random_case(rng, Nc=3, dc=6, bw=1, leaf_dims=[6], per_group=2, shuffle=False)
    a, D = 0.5, J.toarray()
    first = lay["leaves"][0][0][0]
    D[first, first] = 1.0 / a                  # M's diagonal of the first leaf exactly 0
    J = sps.csr_matrix(D)
    M = np.eye(n) - a * D
    assert np.all(np.diag(M)[first] == 0.0)
    b = rng.standard_normal(n)
    for mode in MODES:
        tree = BlockTreeLU(lay, n, **mode)
        tree.set_jacobian(J)
        _assert_solves(M, tree.factor(a).solve(b), b)


@pytest.mark.parametrize("where", ["leaf", "band"])
def test_singular_leaf_or_band_raises_linalgerror_like_numpy(where):
    """An exactly singular leaf block or Schur band: every path raises LinAlgError (sdirk then
    falls back to SuperLU for this matrix), and the same tree factors the next matrix."""
    rng = np.random.default_rng(6)
    lay, n, J = _random_case(rng, Nc=4, dc=6, bw=1, leaf_dims=[13, 6], per_group=2, shuffle=False)
    a, D = 0.5, J.toarray()
    rows = lay["leaves"][1][0][1] if where == "leaf" else lay["core"][2]
    rows = rows[:1] if where == "leaf" else rows
    # a row of M = I - a J that is exactly zero: J's row = e_i / a there, nothing else
    for i in rows:
        D[i, :] = 0.0
        D[i, i] = 1.0 / a
    Js = sps.csr_matrix(D)
    b = rng.standard_normal(n)
    for mode in MODES:
        tree = BlockTreeLU(lay, n, **mode)
        tree.set_jacobian(Js)
        with pytest.raises(np.linalg.LinAlgError):
            tree.factor(a)
        tree.set_jacobian(J)
        _assert_solves(np.eye(n) - a * J.toarray(), tree.factor(a).solve(b), b)


def test_non_finite_jacobian_gives_a_non_finite_solution_in_every_path():
    """A NaN entry is not a zero pivot: no path raises, every path returns non-finite numbers
    (the caller checks finiteness; sdirk rejects a non-finite Jacobian before factoring)."""
    rng = np.random.default_rng(8)
    lay, n, J = _random_case(rng, Nc=4, dc=6, bw=1, leaf_dims=[13, 6], per_group=2, shuffle=False)
    J = J.copy()
    J.data[J.nnz // 2] = np.nan
    b = rng.standard_normal(n)
    for mode, name in zip(MODES, IDS):
        tree = BlockTreeLU(lay, n, **mode)
        tree.set_jacobian(J)
        assert not np.all(np.isfinite(tree.factor(0.2).solve(b))), name


def test_outside_the_layout_is_not_structured_in_both_paths():
    rng = np.random.default_rng(9)
    lay, n, J = _random_case(rng, Nc=4, dc=6, bw=1, leaf_dims=[6], per_group=2)
    D = J.toarray()
    l0, l1 = lay["leaves"][0][0]
    D[l0[0], l1[0]] = 1.0                      # leaf-leaf coupling
    for mode in MODES:
        with pytest.raises(NotStructured):
            BlockTreeLU(lay, n, **mode).set_jacobian(sps.csr_matrix(D))


# ---------------------------------------------------------------- the real Cascapedia Jacobian
@pytest.fixture(scope="module")
def cascapedia():
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["current"] = {"speed": 0.21, "direction": 90.0}
    raw["wave"] = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    s = sim.system
    rng = np.random.default_rng(1)
    x = sim.solver.x.copy()
    v = slice(s.layout.n_q, s.layout.s_z.start)
    x[v] += 0.05 * rng.standard_normal(x[v].size)        # moving, not at rest
    return s, sps.csr_matrix(s.jac(3.0, x))


@pytest.mark.parametrize("a", [1e-4, 0.4359 * 0.01, 0.4359 * 0.1])
def test_cascapedia_jacobian_compiled_equals_numpy(cascapedia, a):
    s, J = cascapedia
    lay = s.linear_layout()
    assert {np.asarray(idx).shape[1] for idx, _ in lay["leaves"]} >= {13, 6}   # rigid socks, point buoys
    M = (sps.identity(s.n, format="csr") - a * J)
    rng = np.random.default_rng(3)
    b = rng.standard_normal(s.n)
    ref = BlockTreeLU(lay, s.n, compiled=False)
    ref.set_jacobian(J)
    x_ref = ref.factor(a).solve(b)
    for mode, name in zip(MODES[1:], IDS[1:]):
        tree = BlockTreeLU(lay, s.n, **mode)
        tree.set_jacobian(J)
        assert np.array_equal(tree.J_band, ref.J_band)           # the same scatter
        x = tree.factor(a).solve(b)
        res = np.abs(M @ x - b).max() / (abs(M).sum(1).max() * np.abs(x).max())
        assert res <= 1e-15, name
        assert _rel(x, x_ref) <= 1e-11, name


# ---------------------------------------------------------------- sdirk with the compiled tree
def _blocks_scene(backend: str, linear_solver: str = "block-tree") -> Simulator:
    """The test problem with a paper and a Coulomb block, moving; sdirk's solver made again
    with ``linear_solver`` ("block-tree": this module's solver, not the velocity tree that
    "auto" takes first, tests/test_velocity_tree.py)."""
    d = tomllib.loads(load_scene("test_problem").source)
    d["current"] = {"speed": 0.4, "direction": 30.0}
    d["wave"] = {"theory": "airy", "height": 1.0, "period": 3.0}   # moving: Jacobians refreshed
    d["mainline"]["waypoints"] = [[-5.5, 0, -10.0], [-2.5, 0, -6.0], [2.5, 0, -6.0], [5.5, 0, -10.0]]
    line = {"EA": 1e5, "diameter": 0.02, "mass_per_length": 0.25}
    d["block"] = [{"name": "p", "nodes": [1], "mass": 90, "density": 2400, "friction": 0.3, "line": line},
                  {"name": "c", "nodes": [2], "mass": 90, "density": 2400, "friction": 0.3,
                   "model": "coulomb", "line": dict(line)}]
    d.setdefault("solver", {})["backend"] = backend
    sim = Simulator(scene_from_dict(d))
    sim.initialize(0.0)
    sc = sim.scene.solver
    sim.solver = make_solver("sdirk", sim.system, sim.t, sim.solver.x, rtol=sc.rtol, atol=sc.atol,
                             max_step=sc.max_step, newton_refresh=sc.newton_refresh,
                             linear_solver=linear_solver)
    return sim


def test_sdirk_uses_the_compiled_tree_by_backend():
    for backend in ("compiled", "numpy"):
        sim = _blocks_scene(backend)
        assert sim.system.backend == backend
        assert sim.solver.linear_solver == "block-tree"
        assert sim.solver._tree.compiled == (backend == "compiled")


def test_sdirk_state_round_trip_is_bitwise_with_the_compiled_tree():
    sim = _blocks_scene("compiled")
    sim.advance(0.0, 0.3)
    state = sim.get_state()
    sim.advance(0.3, 0.3)
    ref = sim.outputs(), sim.x.copy(), sim.solver.nlu
    assert sim.solver.nlu > 1 and sim.solver.linear_solver == "block-tree"
    sim.set_state(state)
    sim.advance(0.3, 0.3)
    assert sim.outputs() == ref[0]
    np.testing.assert_array_equal(sim.x, ref[1])
    other = _blocks_scene("compiled")                 # a fresh instance restored from the bytes
    other.set_state(state)
    other.advance(0.3, 0.3)
    np.testing.assert_array_equal(other.x, ref[1])


def test_sdirk_compiled_and_numpy_trees_give_the_same_trajectory():
    """Same scene, same steps: the two linear solvers differ by round-off only, so the
    trajectories agree far below the solver tolerance (rtol of the scene)."""
    a, b = _blocks_scene("compiled"), _blocks_scene("numpy")
    for sim in (a, b):
        sim.advance(0.0, 0.5)
    assert (a.solver.naccepted, a.solver.nrejected) == (b.solver.naccepted, b.solver.nrejected)
    assert _rel(a.x, b.x) <= 1e-8


# ---------------------------------------------------------------- the net's second-order solver
def _second_order_case(rng, m: int, density: float, interleave: bool):
    """A second-order Jacobian [[0, I], [A_q, A_v]] (structurally symmetric A's, as a net's
    knot pairs), states interleaved or not; (layout, J)."""
    R = sps.random(m, m, density=density, random_state=rng)
    pattern = ((R + R.T) != 0).astype(float)
    Aq = pattern.multiply(rng.standard_normal((m, m))) * 1e4 - 3e4 * sps.identity(m)
    Av = pattern.multiply(rng.standard_normal((m, m))) * 10.0 - 5.0 * sps.identity(m)
    J = sps.bmat([[None, sps.identity(m)], [Aq, Av]]).tocsr()
    if not interleave:
        return {"q": np.arange(m), "v": np.arange(m, 2 * m)}, J
    perm = np.r_[np.arange(0, 2 * m, 2), np.arange(1, 2 * m, 2)]
    P = sps.csr_matrix((np.ones(2 * m), (perm, np.arange(2 * m))), shape=(2 * m, 2 * m))
    return {"q": perm[:m], "v": perm[m:]}, (P @ J @ P.T).tocsr()


@pytest.mark.parametrize("interleave", [False, True])
@pytest.mark.parametrize("a", [1e-3, 0.02, 0.1])
def test_second_order_compiled_lu_equals_superlu_and_dense(interleave, a):
    from model.solvers.second_order import SecondOrderLU
    rng = np.random.default_rng(21)
    lay, J = _second_order_case(rng, 60, 0.08, interleave)
    n = J.shape[0]
    M = np.eye(n) - a * J.toarray()
    b = rng.standard_normal(n)
    sols = []
    for comp in (False, True):
        lu = SecondOrderLU(lay, n, compiled=comp)
        lu.set_jacobian(J)
        x = lu.factor(a).solve(b)
        _assert_solves(M, x, b)
        sols.append(x)
    assert _rel(sols[1], sols[0]) <= max(1e-12, 1e-15 * np.linalg.cond(M, np.inf))
    assert lu.pivot_fallbacks == 0


@pytest.fixture(scope="module")
def net():
    sim = Simulator(load_scene("net_20x20"))
    sim.initialize(0.0)
    s = sim.system
    x = sim.solver.x.copy()
    v = slice(s.layout.s_vel.start, s.layout.s_vel.stop)
    x[v] += 0.05 * np.random.default_rng(2).standard_normal(x[v].size)
    return sim, sps.csr_matrix(s.jac(1.0, x))


@pytest.mark.parametrize("a", [1e-3, 0.4359 * 0.01, 0.4359 * 0.1])
def test_net_reduced_matrix_compiled_equals_superlu(net, a):
    from model.solvers.second_order import SecondOrderLU
    sim, J = net
    s = sim.system
    assert sim.solver.linear_solver == "second-order" and sim.solver._tree.compiled
    b = np.random.default_rng(5).standard_normal(s.n)
    M = sps.identity(s.n, format="csr") - a * J
    sols = []
    for comp in (False, True):
        lu = SecondOrderLU(s.second_order_layout(), s.n, compiled=comp)
        lu.set_jacobian(J)
        x = lu.factor(a).solve(b)
        assert np.abs(M @ x - b).max() / (abs(M).sum(1).max() * np.abs(x).max()) <= 1e-15
        sols.append(x)
    assert lu.pivot_fallbacks == 0
    assert _rel(sols[1], sols[0]) <= 1e-11
