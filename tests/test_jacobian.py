"""Analytic sparse Jacobian of the longline (model.jacobian) against finite differences.

- dense central differences on small scenes (test problem with bodies, single line, blocks
  slipped and not, Coulomb block, point/lumped rungs), in current and in waves;
- the coloured forward-difference Jacobian (model.solvers.jacobian, the fallback) on the
  Cascapedia-like line (3356 states, 206 rigid bodies) in current and waves;
- the analytic pattern lies inside ``jac_sparsity``; sparse == dense;
- the block-tree linear solver of the implicit integrator against SuperLU.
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
from model.solvers.jacobian import ColoredJacobian
from model.solvers.blocktree import BlockTreeLU
from model.solvers.static import StaticSolver
from model.system import LonglineSystem

CASC = Path(__file__).resolve().parents[1] / "benchmarks" / "scenes" / "casc_like.toml"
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
    return d, slipped


def _state(case: str, seed: int = 0):
    d, slipped = _scene(case)
    s = LonglineSystem(scene_from_dict(d))
    with s.steady():
        x = StaticSolver(s).solve(s.asm.initial_state()).x
    if slipped:
        s.slipped[:] = True
    rng = np.random.default_rng(seed)
    x = x.copy()
    x[s.asm.n_q:s.asm.s_z.start] += 0.05 * rng.standard_normal(s.asm.s_z.start - s.asm.n_q)
    ev = s.evaluate(T_EVAL, x)
    gap = np.abs(ev.springs.length - s.asm.seg.L0)
    assert gap.min() > 1e-5, "a segment sits on its slack/taut kink"
    pen = -s.depth - x[s.asm.s_pos].reshape(-1, 3)[s.asm.seabed_nodes, 2]
    assert np.all(np.abs(pen) > 5e-5), "a node sits on the seabed's contact kink"
    return s, x


def _fd_dense(s: LonglineSystem, x: np.ndarray) -> np.ndarray:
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
         "test_problem+waves+blocks+slipped"]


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


@pytest.mark.parametrize("case", ["test_problem+current+blocks", "casc_like+current+waves",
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
