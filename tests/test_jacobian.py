"""Analytic sparse Jacobian of the longline (model.jacobian) against finite differences.

- dense central differences on small scenes (test problem with bodies, single line, blocks
  slipped and not, Coulomb block, point/lumped rungs), in current and in waves;
- the coloured forward-difference Jacobian (model.solvers.jacobian, the fallback) on the
  Cascapedia-like line (3356 states, 206 rigid bodies) in current and waves;
- the analytic pattern lies inside ``jac_sparsity``; sparse == dense;
- the block-tree linear solver of the implicit integrator against SuperLU;
- the cached-pattern assembly against a dense entry-by-entry reference (contacts, slipped
  blocks, pattern switches) and the block tree's cached entry map.
States are static equilibria with velocity perturbations: every segment is away from its
slack/taut kink (|L - L0| >> the FD step), where differences are not meaningful.
"""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from model.scene import load_scene, scene_from_dict
from model.rigid import qrate_jacobian as qrate_jac, xi_matrix as xi
from model.rigid import skew
from model.solvers.jacobian import ColoredJacobian
from model.solvers.blocktree import BlockTreeLU
from model.solvers.static import StaticSolver
from model.kinds import make_system
from model.system import System

CASC = Path(__file__).resolve().parent / "scenes" / "casc_like.toml"
WAVE = {"theory": "airy", "height": 1.0, "period": 5.0}
T_EVAL = 1.3


def _raw(name: str) -> dict:
    if name == "casc_like":
        return tomllib.loads(CASC.read_text())
    return tomllib.loads(load_scene(name).source)


def _blocks(d: dict, coulomb: bool) -> dict:
    d["mainline"]["waypoints"] = [[-5.5, 0, -10.0], [-2.5, 0, -6.0], [2.5, 0, -6.0], [5.5, 0, -10.0]]
    line = {"EA": 1e5, "diameter": 0.02, "mass_per_length": 0.25}
    d["block"] = [{"name": "p", "nodes": [1], "mass": 90, "density": 2400, "friction": 0.3, "line": line}]
    if coulomb:
        d["block"].append({"name": "c", "nodes": [2], "mass": 90, "density": 2400, "friction": 0.3,
                           "model": "coulomb", "line": dict(line)})
    return d


def _scene(case: str) -> tuple[dict, bool]:
    """(raw scene, slip the paper blocks) for a case name."""
    base, *mods = case.split("+")
    d = _raw(base)
    slipped = False
    for m in mods:
        if m == "current":
            d["current"] = {"speed": 0.4, "direction": 30.0}
        elif m == "waves":
            d["wave"] = dict(WAVE)
        elif m in ("point", "lumped"):
            for g in d.get("buoy", []) + d.get("sock", []):
                g["fidelity"] = m
        elif m == "blocks":
            _blocks(d, coulomb="paper" not in mods)
        elif m == "slipped":
            slipped = True
        elif m == "lift":       # a light block on a short line: slipped, its line held at W
            d["block"][0].update(model="lift", mass=5.0)
            d["block"][0]["line"]["length"] = 3.5
    return d, slipped


def _state(case: str, seed: int = 0):
    d, slipped = _scene(case)
    s = make_system(scene_from_dict(d))
    if "lift" in case:      # equilibrium with the block lifted (its line stretched past the cap)
        s.structure.blocks.slipped[:] = True
    with s.steady():
        x = StaticSolver(s).solve(s.initial_state()).x
    if slipped:
        s.structure.blocks.slipped[:] = True
    rng = np.random.default_rng(seed)
    x = x.copy()
    x[s.layout.n_q:s.layout.s_z.start] += 0.05 * rng.standard_normal(s.layout.s_z.start - s.layout.n_q)
    ev = s.evaluate(T_EVAL, x)
    gap = np.abs(ev.springs.length - s.structure.seg.L0)
    assert gap.min() > 1e-5, "a segment sits on its slack/taut kink"
    pen = -s.depth - x[s.layout.s_pos].reshape(-1, 3)[s.structure.builder.seabed_nodes, 2]
    assert np.all(np.abs(pen) > 5e-5), "a node sits on the seabed's contact kink"
    if "lift" in case:      # the capped line is well past its cap (FD does not cross it)
        seg = s.structure.blocks.segment[np.array(s.structure.blocks.law) == "lift"]
        stretch = s.structure.seg.k[seg] * (ev.springs.length[seg] - s.structure.seg.L0[seg])
        assert ev.springs.capped[seg].all() and np.all(stretch > 1.5 * s.structure.blocks.weight[np.array(s.structure.blocks.law) == "lift"])
    return s, x


def _fd_dense(s: System, x: np.ndarray) -> np.ndarray:
    n = s.n
    J = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h; xm[j] -= h
        J[:, j] = (s.fun(T_EVAL, xp) - s.fun(T_EVAL, xm)) / (2 * h)
    return J


def _assert_close(J: np.ndarray, J_ref: np.ndarray, rtol: float) -> None:
    """Entry-wise, relative to the largest entry of the row and of the column."""
    scale = np.maximum(np.abs(J_ref).max(axis=1, keepdims=True), np.abs(J_ref).max(axis=0, keepdims=True))
    err = np.abs(J - J_ref) / np.maximum(scale, 1e-12)
    i, j = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < rtol, f"J[{i},{j}] = {J[i, j]:.6g}, FD {J_ref[i, j]:.6g}"


# Known gaps of the analytic Jacobian (measured here, kept as strict xfails so a fix shows):
# the wave kinematics' dependence on position (du_f/dx, da_f/dx: ~5 % of the body rows in
# waves) and the Coulomb block sliders (z states) are not differentiated.
GAP = {"waves": "wave kinematics gradient du_f/dx not in J",
       "blocks": "Coulomb block slider (z) not in J"}
SMALL = ["test_problem", "test_problem+current", "test_problem+current+blocks+paper",
         "test_problem+current+blocks+paper+slipped", "single_line", "single_line+waves",
         "vessel_line", "test_problem+current+waves", "test_problem+current+point",
         "test_problem+current+lumped", "test_problem+current+blocks",
         "test_problem+waves+blocks+slipped", "test_problem+current+blocks+paper+lift+slipped"]


def _param(case):
    mods = case.split("+")
    if "single_line" in mods or "vessel_line" in mods:
        gaps = []       # the lines have no bodies: the wave gradient acts on drag only, below tolerance
    else:
        gaps = [GAP[m] for m in mods if m in GAP and not ("blocks" == m and "paper" in mods)]
    return pytest.param(case, marks=pytest.mark.xfail(strict=True, reason="; ".join(gaps))) if gaps else case


@pytest.mark.parametrize("case", [_param(c) for c in SMALL])
def test_analytic_vs_central_differences(case):
    s, x = _state(case)
    J = s.jac(T_EVAL, x)
    assert sp.issparse(J) and J.shape == (s.n, s.n)
    Jd = J.toarray()
    _assert_close(Jd, _fd_dense(s, x), 2e-5)
    # the analytic pattern lies inside the declared structural pattern
    pattern = (sp.csr_matrix(s.jac_sparsity) != 0).toarray()
    assert not np.any((Jd != 0) & ~pattern)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["casc_like+current", pytest.param(
    "casc_like+current+waves", marks=pytest.mark.xfail(strict=True, reason=GAP["waves"]))])
def test_colored_fd_vs_analytic_on_the_long_line(case):
    s, x = _state(case)
    J = s.jac(T_EVAL, x).tocsr()
    col = ColoredJacobian(lambda t, y: s.fun(t, y), s.jac_sparsity)
    Jc = col(T_EVAL, x, None).tocsr()
    assert col.num_colors < 60               # a few dozen f evaluations, not n = 3356
    D = (J - Jc).tocoo()
    # relative to the largest entry of the row (forward differences: ~sqrt(eps) * curvature),
    # floored at 1e-3 1/s: rows that are ~0 (a body at rest about its axis) see only FD noise
    row_max = np.asarray(abs(J).max(axis=1).todense()).ravel()
    err = np.abs(D.data) / np.maximum(row_max[D.row], 1e-3)
    assert err.max() < 2e-4, s.component_name(int(D.row[np.argmax(err)]))


@pytest.mark.parametrize("case", ["test_problem+current+blocks",
                                  pytest.param("casc_like+current+waves", marks=pytest.mark.slow),
                                  "casc_like+current+point"])
def test_block_tree_solver_matches_superlu(case):
    s, x = _state(case)
    J = s.jac(T_EVAL, x)
    tree = BlockTreeLU(s.linear_layout(), s.n)
    tree.set_jacobian(J)
    rng = np.random.default_rng(3)
    for a in (1e-3, 0.05, 0.5):
        M = (sp.identity(s.n, format="csc") - a * J).tocsc()
        b = rng.standard_normal(s.n)
        x_ref = splu(M).solve(b)
        x_tree = tree.factor(a).solve(b)
        assert np.abs(x_tree - x_ref).max() <= 1e-9 * np.abs(x_ref).max()


# ---------------------------------------------------------------- assembly vs a dense reference
def _dense_reference(s: System, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(df/dx, dacc/dq_red, dacc/du) assembled densely, entry by entry, from the blocks of the
    general path (every point through its G maps): the slow, obvious assembly the cached
    pattern path of ``model.jacobian.Jacobian`` must reproduce."""
    jac, lay, b = s.jacobian, s.layout, s.structure.builder.bodies
    Nn, B, nr = jac.Nn, jac.B, jac.nr
    blk, ev = jac.collect(t, x, general=True)
    v, comps, d = blk.vector(), np.concatenate(blk.comps), jac.dof_table()
    KC, pos = np.zeros((2, nr, nr)), 0
    for kind, S, na, nb_, r0, c0, signs, off in blk.meta:     # each add: len(signs) times M
        n = S * len(signs)
        ci_all, cj_all = comps[pos:pos + n], comps[pos + n:pos + 2 * n]
        pos += 2 * n
        for q, sign in enumerate(signs):
            ci, cj = ci_all[q * S:(q + 1) * S], cj_all[q * S:(q + 1) * S]
            M = sign * v[off:off + S * na * nb_].reshape(S, na, nb_)
            for k in np.flatnonzero((ci >= 0) & (cj >= 0)):
                rr, cc = d[ci[k], r0:r0 + na], d[cj[k], c0:c0 + nb_]
                KC[kind][np.ix_(rr[rr >= 0], cc[cc >= 0])] += M[k][np.ix_(rr >= 0, cc >= 0)]
    Minv = np.diag(np.r_[np.repeat(1.0 / s.node_mass_eff, 3), np.zeros(6 * B)])
    Aq, Au = Minv @ KC[0], Minv @ KC[1]
    if B:
        R, n3 = ev.R, 3 * Nn
        Dinv = 1.0 / (b.mass[:, None] + b.added)
        w = x[lay.s_omega].reshape(B, 3)
        acc = ev.dx[lay.s_vb].reshape(B, 3)
        for j in range(B):
            t3, r3 = n3 + 3 * j + np.arange(3), n3 + 3 * B + 3 * j + np.arange(3)
            MB = R[j] @ np.diag(Dinv[j]) @ R[j].T
            Aq[t3], Au[t3] = MB @ KC[0][t3], MB @ KC[1][t3]
            Aq[r3], Au[r3] = KC[0][r3] / b.inertia[j][:, None], KC[1][r3] / b.inertia[j][:, None]
            fb = R[j].T @ np.linalg.solve(MB, acc[j])
            Aq[np.ix_(t3, r3)] += R[j] @ (Dinv[j][:, None] * skew(fb) - skew(Dinv[j] * fb))
            Jw = b.inertia[j] * w[j]
            Au[np.ix_(r3, r3)] += -(skew(w[j]) * b.inertia[j][None, :] - skew(Jw)) / b.inertia[j][:, None]
    n, J = s.n, np.zeros((s.n, s.n))
    T = np.zeros((nr, n))                         # reduced q -> state q
    qs = np.r_[np.arange(lay.s_pos.start, lay.s_pos.stop), np.arange(lay.s_rb.start, lay.s_rb.stop)]
    T[np.arange(len(qs)), qs] = 1.0
    quat = x[lay.s_quat].reshape(B, 4)
    for j in range(B):
        r = 3 * Nn + 3 * B + 3 * j + np.arange(3)
        T[np.ix_(r, lay.s_quat.start + 4 * j + np.arange(4))] = xi(quat[j:j + 1])[0]
    us = np.r_[np.arange(lay.s_vel.start, lay.s_vel.stop), np.arange(lay.s_vb.start, lay.s_vb.stop),
               np.arange(lay.s_omega.start, lay.s_omega.stop)]
    J[us] = Aq @ T
    J[np.ix_(us, us)] += Au
    J[np.arange(lay.s_pos.start, lay.s_pos.stop), np.arange(lay.s_vel.start, lay.s_vel.stop)] = 1.0
    J[np.arange(lay.s_rb.start, lay.s_rb.stop), np.arange(lay.s_vb.start, lay.s_vb.stop)] = 1.0
    Om, Qm = qrate_jac(quat, x[lay.s_omega].reshape(B, 3))
    for j in range(B):
        q4 = lay.s_quat.start + 4 * j + np.arange(4)
        J[np.ix_(q4, q4)] = Om[j]
        J[np.ix_(q4, lay.s_omega.start + 3 * j + np.arange(3))] = Qm[j]
    return J, Aq, Au


def _touchdown_state() -> tuple[System, np.ndarray]:
    """Test problem whose sock touches the seabed, two main-line nodes pushed into the seabed."""
    d = _raw("test_problem")
    d["sock"][0]["line"]["length"] = 2.4
    d["current"] = {"speed": 0.3, "direction": 20.0}
    s = make_system(scene_from_dict(d))
    with s.steady():
        x = StaticSolver(s).solve(s.initial_state()).x.copy()
    x[s.layout.n_q:] += 0.05 * np.random.default_rng(2).standard_normal(s.n - s.layout.n_q)
    k = s.structure.builder.seabed_nodes[[1, -2]]
    x[s.layout.s_pos.start + 3 * k + 2] = -s.depth - 0.05
    return s, x


def _same(A, A_ref) -> None:
    """Equal to rounding: 1e-13 of the largest entry of the row or column."""
    _assert_close(A.toarray() if sp.issparse(A) else A, A_ref, 1e-13)


@pytest.mark.parametrize("case", ["touchdown", "test_problem+current+blocks+paper+slipped",
                                  "test_problem+waves+blocks+slipped", "test_problem+current+blocks",
                                  "single_line+waves", "casc_like+current+point"])
def test_assembly_matches_dense_reference(case):
    s, x = _touchdown_state() if case == "touchdown" else _state(case)
    if case == "touchdown":
        ev = s.evaluate(T_EVAL, x)
        assert (ev.contact > 0).any(), "the sock touches down"
        assert (-s.depth - x[s.layout.s_pos].reshape(-1, 3)[s.structure.builder.seabed_nodes, 2] > 0).sum() == 2
    J_ref, Aq_ref, Au_ref = _dense_reference(s, T_EVAL, x)
    _same(s.jac(T_EVAL, x), J_ref)
    Aq, Au, _ = s.jacobian.acceleration(T_EVAL, x)
    _same(Aq, Aq_ref); _same(Au, Au_ref)
    Kq, Cu, _ = s.jacobian.reduced(T_EVAL, x)
    M = np.r_[np.repeat(s.node_mass_eff, 3), np.ones(6 * s.structure.builder.bodies.n)]   # node rows: Minv scaling
    n3 = 3 * s.layout.n_nodes
    _same(Kq.toarray()[:n3] / M[:n3, None], Aq_ref[:n3]); _same(Cu.toarray()[:n3] / M[:n3, None], Au_ref[:n3])


def test_pattern_cache_follows_slip_and_contact():
    """Slip states switch between cached patterns (values always those of the reference);
    contact on/off only changes values: the structure of J stays the same."""
    s, x = _state("test_problem+current+blocks+paper")
    for slipped in (False, True, False, True):
        s.structure.blocks.slipped[:] = slipped
        _same(s.jac(T_EVAL, x), _dense_reference(s, T_EVAL, x)[0])
    assert len(s.jacobian._patterns) == 2
    s, x = _touchdown_state()
    J1 = s.jac(T_EVAL, x)
    x2 = x.copy()
    x2[s.layout.s_pos.start + 2::3][: s.structure.chain] = 0.0     # every node off the seabed
    x2[s.layout.s_rb.start + 2::3] = 0.0                      # every sock off the seabed
    J2 = s.jac(T_EVAL, x2)
    assert np.array_equal(J1.indptr, J2.indptr) and np.array_equal(J1.indices, J2.indices)
    _same(J2, _dense_reference(s, T_EVAL, x2)[0])


def test_block_tree_reuses_its_map_and_accepts_any_format():
    s, x = _state("test_problem+current+blocks+paper")
    lay = s.linear_layout()
    rng = np.random.default_rng(5)
    b = rng.standard_normal(s.n)
    tree = BlockTreeLU(lay, s.n)
    for slipped in (False, True):
        s.structure.blocks.slipped[:] = slipped
        J = s.jac(T_EVAL, x)
        x_ref = splu((sp.identity(s.n, format="csc") - 0.05 * J).tocsc()).solve(b)
        for JJ in (J, J.tocsc(), J.tocoo(), J.toarray(), J):      # J twice: the cached map
            tree.set_jacobian(JJ)
            fresh = BlockTreeLU(lay, s.n)
            fresh.set_jacobian(sp.coo_matrix(JJ))
            assert np.array_equal(tree.J_band, fresh.J_band)
            assert np.abs(tree.factor(0.05).solve(b) - x_ref).max() <= 1e-9 * np.abs(x_ref).max()
