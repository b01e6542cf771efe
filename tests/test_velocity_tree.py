"""The velocity-half block-tree solver (``model.solvers.velocity_tree.VelocityTreeLU``).

Against SuperLU (scipy's ``splu`` of ``I - a J``, assembled independently of the layout) and
the full-state ``BlockTreeLU`` on the Jacobians of the shipped longline scenes in waves, at
perturbed states (moving bodies: the quaternion rows' ``J_qq`` is not zero, so ``D != I``),
for several a; its compiled path against its numpy reference; random Jacobians of a
longline's layout whose kinematic rows are arbitrary within their component (the elimination
is exact for any ``J_qq``, ``J_qk``), against dense LAPACK; NotStructured and singular
matrices; the implicit integrator's choice, fallback and bitwise state round trip.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sps
from scipy.sparse.linalg import splu

from model import compiled
from model.kinds import make_system
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.solvers import make_solver
from model.solvers.base import OdeProblem
from model.solvers.blocktree import BlockTreeLU, NotStructured
from model.solvers.velocity_tree import VelocityTreeLU

TESTS = Path(__file__).resolve().parent
A_VALUES = [1e-4, 0.4359 * 0.01, 0.1]


def _rel(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(x - ref).max() / np.abs(ref).max())


# ---------------------------------------------------------------- the shipped longline scenes
def _raw(case: str) -> dict:
    base, *mods = case.split("+")
    path = TESTS / "scenes" / f"{base}.toml"
    d = tomllib.loads(path.read_text() if path.exists() else load_scene(base).source)
    d["current"] = {"speed": 0.3, "direction": 60.0}
    if d.get("wave", {}).get("theory", "none") == "none":
        d["wave"] = {"theory": "stokes2", "height": 2.0, "period": 7.0, "direction": 30.0}
    for m in mods:
        if m in ("coulomb", "lift"):          # the scene's blocks with another model
            for b in d["block"]:
                b["model"] = m
        elif m == "blocks":                   # a paper and a Coulomb block on the test problem
            d["mainline"]["waypoints"] = [[-5.5, 0, -10.0], [-2.5, 0, -6.0], [2.5, 0, -6.0], [5.5, 0, -10.0]]
            line = {"EA": 1e5, "diameter": 0.02, "mass_per_length": 0.25}
            d["block"] = [{"name": "p", "nodes": [1], "mass": 90, "density": 2400, "friction": 0.3, "line": line},
                          {"name": "c", "nodes": [2], "mass": 90, "density": 2400, "friction": 0.3,
                           "model": "coulomb", "line": dict(line)}]
        elif m == "point":
            for g in d.get("buoy", []) + d.get("sock", []):
                g["fidelity"] = "point"
    return d


CASES = ["cascapedia", "cascapedia+coulomb", "cascapedia+lift", "single_line", "surface_longline",
         "test_problem", "test_problem+blocks", "vessel_line", "casc_like", "casc_like+point"]


@pytest.fixture(scope="module", params=CASES)
def scene_jacobian(request):
    """(case, system, J) at a perturbed state in waves: nodes and bodies moved, every velocity
    and angular velocity (and block position) disturbed."""
    s = make_system(scene_from_dict(_raw(request.param)))
    lay, rng = s.layout, np.random.default_rng(7)
    x = s.initial_state()
    x[lay.s_pos] += 0.01 * rng.standard_normal(lay.s_pos.stop - lay.s_pos.start)
    x[lay.s_rb] += 0.01 * rng.standard_normal(lay.s_rb.stop - lay.s_rb.start)
    x[lay.n_q:] += 0.05 * rng.standard_normal(s.n - lay.n_q)
    return request.param, s, sps.csr_matrix(s.jac(2.0, x))


def test_the_cases_cover_every_leaf_kind():
    kinds = set()
    for case in CASES:
        s = make_system(scene_from_dict(_raw(case)))
        kinds |= {np.asarray(idx).shape[1] for idx, _ in s.linear_layout()["leaves"]}
    assert kinds >= {13, 6, 2}          # rigid bodies, point masses, Coulomb sliders


@pytest.mark.parametrize("a", A_VALUES)
def test_scene_jacobians_equal_superlu_and_the_block_tree(scene_jacobian, a):
    case, s, J = scene_jacobian
    lay = s.linear_layout()
    b = np.random.default_rng(3).standard_normal(s.n)
    x_lu = splu(sps.csc_matrix(sps.identity(s.n, format="csc") - a * J.tocsc())).solve(b)
    tree = BlockTreeLU(lay, s.n)
    tree.set_jacobian(J)
    x_tree = tree.factor(a).solve(b)
    modes = [False, True] if compiled.AVAILABLE else [False]
    sols = {}
    for comp in modes:
        vt = VelocityTreeLU(lay, s.n, compiled=comp)
        vt.set_jacobian(J)
        sols[comp] = vt.factor(a).solve(b)
        assert _rel(sols[comp], x_lu) <= 1e-10, (case, comp)
        assert _rel(sols[comp], x_tree) <= 1e-10, (case, comp)
    if True in sols:
        assert _rel(sols[True], sols[False]) <= 1e-12, case


def test_quaternion_rows_make_D_not_the_identity():
    """On Cascapedia the bodies rotate: their D = I - a J_qq is factored (not skipped)."""
    s = make_system(scene_from_dict(_raw("cascapedia")))
    x = s.initial_state()
    x[s.layout.s_omega] += 0.1
    vt = VelocityTreeLU(s.linear_layout(), s.n)
    vt.set_jacobian(s.jac(0.0, x))
    bodies = vt.classes[1]
    assert bodies["Q"].shape[1] == 7 and not bodies["ident"].any() and np.all(bodies["q0"] == 3)
    assert vt.classes[0]["ident"].all()          # main-line nodes: D = I


# ---------------------------------------------------------------- random Jacobians of the layout
def _random_case(rng, Nc: int, bw: int, leaves: list[tuple[int, int, int]]):
    """(layout, n, J) of a longline-like layout: Nc chain components with 3 q and 3 k states,
    leaf groups (count, dq, dk); random values on every allowed entry: a q row on its own
    component's states, a k row on every state of a component it is coupled to. States shuffled."""
    dims = [(3, 3)] * Nc + [(dq, dk) for G, dq, dk in leaves for _ in range(G)]
    n = sum(dq + dk for dq, dk in dims)
    perm = rng.permutation(n)
    states, o = [], 0
    for dq, dk in dims:
        states.append((perm[o:o + dq], perm[o + dq:o + dq + dk]))
        o += dq + dk
    parent = [None] * Nc + list(rng.integers(0, Nc, len(dims) - Nc))
    pairs = [(i, j) for i in range(Nc) for j in range(max(0, i - bw), min(Nc, i + bw + 1))]
    pairs += [(e, e) for e in range(Nc, len(dims))] + [(e, parent[e]) for e in range(Nc, len(dims))] \
        + [(parent[e], e) for e in range(Nc, len(dims))]
    D = np.zeros((n, n))
    for i, j in pairs:
        cols = np.r_[states[j][0], states[j][1]]
        D[np.ix_(states[i][1], cols)] = rng.standard_normal((states[i][1].size, cols.size))
    for q, k in states:
        D[np.ix_(q, np.r_[q, k])] = rng.standard_normal((q.size, q.size + k.size))
    core = np.array([np.r_[states[i][0], states[i][1]] for i in range(Nc)])
    lay_leaves, e = [], Nc
    for G, dq, dk in leaves:
        lay_leaves.append((np.array([np.r_[states[f][0], states[f][1]] for f in range(e, e + G)]).reshape(G, dq + dk),
                           np.array(parent[e:e + G], np.int64)))
        e += G
    kin = np.concatenate([q for q, _ in states])
    return {"core": core, "core_bandwidth": bw, "leaves": lay_leaves, "kinematic": kin}, n, sps.csr_matrix(D)


RANDOM = [dict(Nc=8, bw=1, leaves=[(4, 7, 6), (3, 3, 3), (2, 0, 2)]),     # a longline's leaves
          dict(Nc=6, bw=2, leaves=[(3, 2, 4), (2, 1, 1)]),                 # other sizes, wider band
          dict(Nc=1, bw=1, leaves=[(3, 7, 6)]),                            # one node
          dict(Nc=10, bw=1, leaves=[])]                                    # no leaves


@pytest.mark.parametrize("case", RANDOM)
@pytest.mark.parametrize("a", [1e-3, 0.05, 0.3])
def test_random_layouts_equal_dense_lapack(case, a):
    rng = np.random.default_rng(17)
    lay, n, J = _random_case(rng, **case)
    M = np.eye(n) - a * J.toarray()
    b = rng.standard_normal(n)
    ref = np.linalg.solve(M, b)
    tol = max(1e-12, 1e-15 * np.linalg.cond(M, np.inf))
    sols = []
    for comp in ([False, True] if compiled.AVAILABLE else [False]):
        vt = VelocityTreeLU(lay, n, compiled=comp)
        vt.set_jacobian(J)
        sols.append(vt.factor(a).solve(b))
        assert _rel(sols[-1], ref) <= tol
    assert _rel(sols[-1], sols[0]) <= tol


@pytest.mark.parametrize("comp", [False, True])
def test_refactor_and_new_values_of_the_same_pattern(comp):
    if comp and not compiled.AVAILABLE:
        pytest.skip(compiled.MISSING)
    rng = np.random.default_rng(4)
    lay, n, J = _random_case(rng, Nc=5, bw=1, leaves=[(2, 7, 6), (2, 0, 2)])
    J2 = J.copy()
    J2.data = rng.standard_normal(J2.nnz)
    b = rng.standard_normal(n)
    vt = VelocityTreeLU(lay, n, compiled=comp)
    for JJ, a in ((J, 0.1), (J, 0.02), (J2, 0.02), (J2.tocsc(), 0.2), (J.toarray(), 0.1)):
        vt.set_jacobian(JJ)
        x = vt.factor(a).solve(b)
        assert _rel(x, np.linalg.solve(np.eye(n) - a * sps.csr_matrix(JJ).toarray(), b)) <= 1e-11


# ---------------------------------------------------------------- NotStructured, singular
def _small():
    s = make_system(scene_from_dict(_raw("test_problem+blocks")))
    x = s.initial_state()
    x[s.layout.n_q:] += 0.05
    return s, sps.lil_matrix(s.jac(1.0, x))


@pytest.mark.parametrize("comp", [False, True])
def test_a_kinematic_row_coupled_elsewhere_is_not_structured(comp):
    if comp and not compiled.AVAILABLE:
        pytest.skip(compiled.MISSING)
    s, J = _small()
    lay = s.linear_layout()
    vel = s.layout.s_vel.start
    J[0, vel + 3 * 2] = 1.0             # node 0's position rate depends on node 2's velocity
    with pytest.raises(NotStructured):
        VelocityTreeLU(lay, s.n, compiled=comp).set_jacobian(J.tocsr())
    Jc = J.tocsr()                      # a stored zero is still an entry of another component
    Jc.data[Jc.indptr[0] + np.flatnonzero(Jc.indices[Jc.indptr[0]:Jc.indptr[1]] == vel + 6)] = 0.0
    with pytest.raises(NotStructured):
        VelocityTreeLU(lay, s.n, compiled=comp).set_jacobian(Jc)
    _, J = _small()
    J[vel, 3 * 3] = 1.0                 # node 0's velocity on node 3's position: beyond the tree
    with pytest.raises(NotStructured):
        VelocityTreeLU(lay, s.n, compiled=comp).set_jacobian(J.tocsr())


def test_layouts_it_does_not_fit():
    s = make_system(scene_from_dict(_raw("test_problem")))
    lay = dict(s.linear_layout())
    with pytest.raises(NotStructured):
        VelocityTreeLU({**lay, "kinematic": None}, s.n)
    # a node whose states split differently from the other nodes'
    kin = np.r_[np.asarray(lay["kinematic"])[1:], s.layout.s_vel.start]
    with pytest.raises(NotStructured):
        VelocityTreeLU({**lay, "kinematic": kin}, s.n)


@pytest.mark.parametrize("comp", [False, True])
def test_singular_D_and_S_raise_linalg_error(comp):
    if comp and not compiled.AVAILABLE:
        pytest.skip(compiled.MISSING)
    rng = np.random.default_rng(8)
    lay, n, J = _random_case(rng, Nc=4, bw=1, leaves=[(2, 7, 6), (2, 0, 2)])
    a = 0.25
    D = J.toarray()
    body = lay["leaves"][0][0][1]       # the second body's quaternion rows of D = I - a J_qq: zero
    D[np.ix_(body[3:7], body[:7])] = 0.0
    D[np.ix_(body[3:7], body[3:7])] = np.eye(4) / a
    vt = VelocityTreeLU(lay, n, compiled=comp)
    vt.set_jacobian(sps.csr_matrix(D))
    with pytest.raises(np.linalg.LinAlgError):
        vt.factor(a)
    D = J.toarray()
    k = lay["leaves"][1][0][0]          # a slider alone: its block of S is zero
    other = np.setdiff1d(np.arange(n), k)
    D[np.ix_(k, other)], D[np.ix_(other, k)], D[np.ix_(k, k)] = 0.0, 0.0, np.eye(2) / a
    vt.set_jacobian(sps.csr_matrix(D))
    with pytest.raises(np.linalg.LinAlgError):
        vt.factor(a)
    vt.set_jacobian(J)                  # a regular matrix again: factors
    assert _rel(vt.factor(a).solve(np.ones(n)), np.linalg.solve(np.eye(n) - a * J.toarray(), np.ones(n))) <= 1e-11


# ---------------------------------------------------------------- the implicit integrator
def _blocks_sim(backend: str, linear_solver: str = "auto") -> Simulator:
    d = _raw("test_problem+blocks")
    d["current"] = {"speed": 0.4, "direction": 30.0}
    d["wave"] = {"theory": "airy", "height": 1.0, "period": 3.0}
    d.setdefault("solver", {})["backend"] = backend
    sim = Simulator(scene_from_dict(d))
    sim.initialize(0.0)
    if linear_solver != "auto":
        sc = sim.scene.solver
        sim.solver = make_solver("sdirk", sim.system, sim.t, sim.solver.x, rtol=sc.rtol, atol=sc.atol,
                                 max_step=sc.max_step, newton_refresh=sc.newton_refresh,
                                 linear_solver=linear_solver)
    return sim


def test_sdirk_takes_the_velocity_tree_first():
    for backend in ("compiled", "numpy"):
        sim = _blocks_sim(backend)
        assert sim.solver.linear_solver == "velocity-tree"
        assert sim.solver._tree.compiled == (backend == "compiled")
    assert _blocks_sim("compiled", "block-tree").solver.linear_solver == "block-tree"


def test_sdirk_state_round_trip_is_bitwise_with_the_velocity_tree():
    sim = _blocks_sim("compiled")
    sim.advance(0.0, 0.3)
    state = sim.get_state()
    sim.advance(0.3, 0.3)
    ref = sim.outputs(), sim.x.copy()
    assert sim.solver.nlu > 1 and sim.solver.linear_solver == "velocity-tree"
    sim.set_state(state)
    sim.advance(0.3, 0.3)
    assert sim.outputs() == ref[0]
    np.testing.assert_array_equal(sim.x, ref[1])
    other = _blocks_sim("compiled")
    other.set_state(state)
    other.advance(0.3, 0.3)
    np.testing.assert_array_equal(other.x, ref[1])


def test_sdirk_velocity_tree_and_block_tree_give_the_same_trajectory():
    """Both solve I - a J exactly (to round-off): the trajectories agree far below the
    scene's rtol, with the compiled and the numpy velocity tree."""
    runs = [_blocks_sim("compiled", "block-tree"), _blocks_sim("compiled"), _blocks_sim("numpy")]
    for sim in runs:
        sim.advance(0.0, 0.5)
    for sim in runs[1:]:
        assert _rel(sim.x, runs[0].x) <= 1e-8


class _Oscillators(OdeProblem):
    """Chain of damped oscillators, x = [q (3 Nc) | v (3 Nc)], dv/dt = -K q - c v with K the
    chain's stiffness; ``bent``: q_0's rate also depends on v_1 (not a kinematic row)."""

    def __init__(self, Nc: int, bent: bool) -> None:
        self.n, m = 6 * Nc, 3 * Nc
        K = sps.diags([-np.ones(m - 3), 2 * np.ones(m), -np.ones(m - 3)], [-3, 0, 3]) * 100.0
        Jqv = sps.identity(m, format="lil")
        if bent:
            Jqv[0, 3] = 0.5
        self.J = sps.bmat([[None, Jqv], [-K, -0.3 * sps.identity(m)]]).tocsr()
        self.Nc = Nc

    def fun(self, t, x):
        return self.J @ x

    def jac(self, t, x):
        return self.J

    def linear_layout(self):
        i = np.arange(self.Nc)[:, None]
        core = np.concatenate([3 * i + np.arange(3), 3 * self.Nc + 3 * i + np.arange(3)], 1)
        return {"core": core, "core_bandwidth": 1, "leaves": [], "kinematic": np.arange(3 * self.Nc)}


def test_sdirk_falls_back_to_the_block_tree_when_J_does_not_fit():
    x0 = np.r_[np.linspace(0.1, 0.5, 15), np.zeros(15)]
    runs = {}
    for bent, ls in ((True, "auto"), (True, "block-tree"), (False, "auto"), (False, "superlu")):
        sol = make_solver("sdirk", _Oscillators(5, bent), 0.0, x0, rtol=1e-6, atol=1e-9, linear_solver=ls)
        sol.advance(1.0)
        runs[bent, ls] = sol
    assert runs[True, "auto"].linear_solver == "block-tree"
    np.testing.assert_array_equal(runs[True, "auto"].x, runs[True, "block-tree"].x)
    assert runs[False, "auto"].linear_solver == "velocity-tree"
    assert _rel(runs[False, "auto"].x, runs[False, "superlu"].x) <= 1e-9
