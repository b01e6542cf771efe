"""The compiled 3 x 3 block LU of ``SecondOrderLU`` (``model.compiled.net``) against SuperLU (the
numpy path) and dense LAPACK, on random second-order Jacobians and on the 20 x 20 net's own.

Each solution is held to the backward error of a stable direct solve (|M x - b| <= 1e-14 |M| |x|,
whatever M's condition) and to SuperLU's within round-off times the condition number.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from model import compiled
from model.scene import load_scene
from model.simulator import Simulator
from model.solvers.second_order import SecondOrderLU

pytestmark = pytest.mark.skipif(compiled.net is None, reason="build the compiled kernels: make")


def _backward_error(M: np.ndarray, x: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(M @ x - b).max() / (np.abs(M).sum(1).max() * np.abs(x).max()))


def _case(rng: np.random.Generator, mb: int, density: float) -> tuple[dict, sps.csr_matrix]:
    """J = [[0, I], [A_q, A_v]] whose A's have a pattern of full 3 x 3 blocks on a random
    symmetric block graph (as a net's knot pairs), q and v interleaved; -A_q symmetric and
    diagonally dominant (a tension stiffness over the knot mass), A_v random (drag)."""
    R = sps.random(mb, mb, density=density, random_state=rng)
    blocks = ((R + R.T + sps.identity(mb)) != 0).astype(float)
    pattern = sps.kron(blocks, np.ones((3, 3))).tocsr()
    m = 3 * mb
    K = pattern.multiply(rng.standard_normal((m, m)))
    K = K + K.T
    Aq = -1e4 * (K + sps.diags(np.asarray(abs(K).sum(axis=1)).ravel() + 1.0))
    Av = pattern.multiply(rng.standard_normal((m, m))) * 10.0 - 5.0 * sps.identity(m)
    J = sps.bmat([[None, sps.identity(m)], [Aq, Av]]).tocsr()
    perm = np.r_[np.arange(0, 2 * m, 2), np.arange(1, 2 * m, 2)]
    P = sps.csr_matrix((np.ones(2 * m), (perm, np.arange(2 * m))), shape=(2 * m, 2 * m))
    return {"q": perm[:m], "v": perm[m:]}, (P @ J @ P.T).tocsr()


def _solve_both(lay: dict, J: sps.csr_matrix, a: float, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, SecondOrderLU]:
    n = J.shape[0]
    ref = SecondOrderLU(lay, n, compiled=False)
    ref.set_jacobian(J)
    lu = SecondOrderLU(lay, n, compiled=True)
    lu.set_jacobian(J)
    return ref.factor(a).solve(b), lu.factor(a).solve(b), lu


@pytest.mark.parametrize("a", [1e-4, 0.02, 0.1, 0.5])
@pytest.mark.parametrize("mb,density", [(1, 1.0), (2, 0.5), (40, 0.06), (120, 0.02)])
def test_block_lu_equals_superlu_and_dense(mb, density, a):
    rng = np.random.default_rng(mb)
    lay, J = _case(rng, mb, density)
    n = J.shape[0]
    b = rng.standard_normal(n)
    x_ref, x, lu = _solve_both(lay, J, a, b)
    assert lu._block and lu._lu is None          # the block kernel did the work, not SuperLU
    M = np.eye(n) - a * J.toarray()
    assert _backward_error(M, x, b) <= 1e-14
    cond = np.linalg.cond(M, np.inf)
    assert np.abs(x - x_ref).max() / np.abs(x_ref).max() <= max(1e-12, 1e-15 * cond)
    assert np.abs(x - np.linalg.solve(M, b)).max() / np.abs(x).max() <= max(1e-12, 1e-15 * cond)


def test_block_lu_refactors_for_a_new_step_size_and_zero_rhs():
    rng = np.random.default_rng(3)
    lay, J = _case(rng, 30, 0.1)
    n = J.shape[0]
    lu = SecondOrderLU(lay, n, compiled=True)
    lu.set_jacobian(J)
    assert np.array_equal(lu.factor(0.1).solve(np.zeros(n)), np.zeros(n))
    b = rng.standard_normal(n)
    for a in (0.3, 0.01):           # the same pattern maps, new values each time
        x = lu.factor(a).solve(b)
        assert _backward_error(np.eye(n) - a * J.toarray(), x, b) <= 1e-14


def test_block_lu_pivots_inside_a_block():
    """A diagonal block with zero diagonal entries but well conditioned (a permutation) is
    inverted whole: the scalar LU without interchanges would have needed SuperLU."""
    m, a = 6, 0.5
    S = np.zeros((m, m))
    S[:3, :3] = [[0.0, 1, 0], [1, 0, 0], [0, 0, 2]]
    S[3:, 3:] = [[2.0, 1, 0], [1, 2, 0], [0, 0, 1]]
    S[:3, 3:] = 0.1
    S[3:, :3] = 0.1
    Av = (np.eye(m) - S) / a                  # A_q = 0: S = I - a A_v exactly
    J = sps.bmat([[None, sps.identity(m)], [sps.csr_matrix((m, m)), sps.csr_matrix(Av)]]).tocsr()
    lay = {"q": np.arange(m), "v": np.arange(m, 2 * m)}
    b = np.arange(1.0, 2 * m + 1)
    x_ref, x, lu = _solve_both(lay, J, a, b)
    assert lu.pivot_fallbacks == 0 and lu._lu is None
    np.testing.assert_allclose(x, np.linalg.solve(np.eye(2 * m) - a * J.toarray(), b), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(x, x_ref, rtol=1e-13, atol=1e-13)


def test_block_lu_hands_a_singular_block_to_superlu():
    """A singular diagonal block (of a nonsingular matrix) is refused by the block LU:
    that factorization goes to SuperLU (counted) and the solution is still right."""
    m, a = 6, 0.5
    S = np.zeros((m, m))                    # both diagonal blocks zero, S a permutation
    S[:3, 3:] = np.eye(3)
    S[3:, :3] = np.eye(3)
    Av = (np.eye(m) - S) / a
    J = sps.bmat([[None, sps.identity(m)], [sps.csr_matrix((m, m)), sps.csr_matrix(Av)]]).tocsr()
    lay = {"q": np.arange(m), "v": np.arange(m, 2 * m)}
    b = np.arange(1.0, 2 * m + 1)
    _, x, lu = _solve_both(lay, J, a, b)
    assert lu.pivot_fallbacks == 1 and lu._lu is not None
    np.testing.assert_allclose(x, np.linalg.solve(np.eye(2 * m) - a * J.toarray(), b), rtol=1e-12)


def test_net_20x20_uses_the_block_lu_and_matches_superlu():
    sim = Simulator(load_scene("net_20x20"))
    sim.initialize(0.0)
    sim.advance(0.0, 0.05)
    s = sim.system
    assert sim.solver._tree._block          # the default (compiled) backend takes the block path
    x0 = sim.solver.x.copy()
    x0[s.layout.s_vel] += 0.05 * np.random.default_rng(2).standard_normal(x0[s.layout.s_vel].size)
    J = sps.csr_matrix(s.jac(1.0, x0))
    b = np.random.default_rng(5).standard_normal(s.n)
    for a in (1e-3, 0.4359 * 0.1, 0.4359 * 1.0):
        x_ref, x, lu = _solve_both(s.second_order_layout(), J, a, b)
        M = sps.identity(s.n, format="csr") - a * J
        assert np.abs(M @ x - b).max() / (abs(M).sum(1).max() * np.abs(x).max()) <= 1e-15
        assert np.abs(x - x_ref).max() / np.abs(x_ref).max() <= 1e-11
        assert lu.pivot_fallbacks == 0
