"""Direct solver for ``I - a J`` of a second-order system, on half the unknowns.

When the state is (q, v) with dq/dt = v exactly (a net's knot positions and velocities), the
Jacobian is J = [[0, I], [A_q, A_v]] and

    (I - a J) [dq; dv] = [r_q; r_v]   <=>   (I - a A_v - a^2 A_q) dv = r_v + a A_q r_q,
                                             dq = r_q + a dv.

The reduced matrix has a quarter of the entries and far less fill: on the 20x20 net (2400
states) SuperLU's factors hold 88k entries instead of 411k, a factorization costs 4.7 ms
instead of 28 ms and a solve 0.20 ms instead of 0.54 ms (idle machine).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from model.solvers.blocktree import NotStructured


class SecondOrderLU:
    """``layout``: dict with ``q`` and ``v`` (index arrays of equal length m, together a
    partition of the n states) such that d(q)/dt = v. ``set_jacobian(J)`` checks the kinematic
    rows (raises :class:`NotStructured` otherwise), ``factor(a)`` [s], ``solve(rhs)``."""

    def __init__(self, layout: dict, n: int) -> None:
        q = np.asarray(layout["q"], dtype=np.int64)
        v = np.asarray(layout["v"], dtype=np.int64)
        if q.shape != v.shape or q.size * 2 != n or \
                not np.array_equal(np.sort(np.r_[q, v]), np.arange(n)):
            raise NotStructured("q and v do not partition the state")
        self.q, self.v, self.n = q, v, n
        self._Aq = self._Av = None

    def set_jacobian(self, J) -> None:
        J = sp.csr_matrix(J)
        # the kinematic rows are dq/dt = v by the layout's promise; a Jacobian that says
        # otherwise (beyond finite-difference round-off) does not belong to this layout
        m = self.q.size
        kin = sp.csr_matrix((np.ones(m), (np.arange(m), self.v)), shape=(m, self.n))
        off = J[self.q] - kin
        if off.nnz and abs(off).max() > 1e-6:
            raise NotStructured("position rows are not dq/dt = v")
        low = J[self.v]
        self._Aq, self._Av = low[:, self.q].tocsr(), low[:, self.v].tocsr()

    def factor(self, a: float) -> "SecondOrderLU":
        m = self.q.size
        S = sp.identity(m, format="csc") - a * self._Av.tocsc() - (a * a) * self._Aq.tocsc()
        # minimum degree on A^T + A: the reduced matrix is structurally symmetric (knot pairs);
        # on the 20x20 net 63k factor entries instead of COLAMD's 88k, 2.1 instead of 2.7 ms
        self._lu, self._a = splu(sp.csc_matrix(S), permc_spec="MMD_AT_PLUS_A"), a
        return self

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        rq, rv = rhs[self.q], rhs[self.v]
        dv = self._lu.solve(rv + self._a * (self._Aq @ rq))
        out = np.empty(self.n)
        out[self.q] = rq + self._a * dv
        out[self.v] = dv
        return out
