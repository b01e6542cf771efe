"""Direct solver for ``I - a J`` of a second-order system, on half the unknowns.

When the state is (q, v) with dq/dt = v exactly (a net's knot positions and velocities), the
Jacobian is J = [[0, I], [A_q, A_v]] and

    (I - a J) [dq; dv] = [r_q; r_v]   <=>   (I - a A_v - a^2 A_q) dv = r_v + a A_q r_q,
                                             dq = r_q + a dv.

The reduced matrix has a quarter of the entries and far less fill (factor sizes and times on
the 20x20 net in ``benchmarks/results/net_cost.md``).

The Jacobian's sparsity pattern rarely changes (a net's never does): where each entry of A_q,
A_v, of the kinematic rows and of the reduced matrix sits in ``J.data`` is worked out once per
pattern, so ``set_jacobian`` and ``factor`` are gathers into fixed arrays, not sparse slicing
and sparse sums.

``compiled=True`` goes one step further when m is a multiple of 3 (a net: three velocity
components per knot, consecutive in ``v``): the unknowns are taken in 3 x 3 blocks, ordered once
by minimum degree on the block graph (asked of SuperLU), the filled block pattern is worked out
once, and ``model.compiled.net``'s block LU (each diagonal block inverted by cofactors, no
interchanges between blocks) and fused solve do the numeric work, instead of SuperLU's ordering,
symbolic analysis and pivoting at every factorization. The reduced matrix of a net is close to ``I + a^2 K/m``
(tension stiffness: positive definite); a nearly singular diagonal block (``PIVOT_TOL``) hands
that matrix to SuperLU. (A scalar fixed-pattern LU for any m was measured 2.8x slower than the
block LU on the net and removed: every second-order layout here has m = 3 x knots.)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from scipy.sparse.linalg import splu

from model import compiled as kernels
from model.solvers.base import SparsityMemo
from model.solvers.blocktree import NotStructured


def _index(idx: np.ndarray) -> np.ndarray | slice:
    """A contiguous ascending index array as a slice (a view instead of a gather)."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class SecondOrderLU:
    """``layout``: dict with ``q`` and ``v`` (index arrays of equal length m, together a
    partition of the n states) such that d(q)/dt = v. ``set_jacobian(J)`` checks the kinematic
    rows (raises :class:`NotStructured` otherwise), ``factor(a)`` [s], ``solve(rhs)``."""

    KIN_TOL = 1e-6      # finite-difference round-off allowed on the kinematic rows
    PIVOT_TOL = 1e-6    # compiled block LU: smallest pivot of a diagonal block, relative to its row

    def __init__(self, layout: dict, n: int, *, compiled: bool = False) -> None:
        if compiled:
            kernels.require()
        self.compiled = bool(compiled)
        self.pivot_fallbacks = 0     # compiled block LU: factorizations handed to SuperLU (diagnostic)
        q = np.asarray(layout["q"], dtype=np.int64)
        v = np.asarray(layout["v"], dtype=np.int64)
        if q.shape != v.shape or q.size * 2 != n or \
                not np.array_equal(np.sort(np.r_[q, v]), np.arange(n)):
            raise NotStructured("q and v do not partition the state")
        self.q, self.v, self.n = q, v, n
        self._qs, self._vs = _index(q), _index(v)
        self._pattern = SparsityMemo()      # of the last J
        self._block = False     # compiled 3 x 3 block LU (set with the pattern maps)

    # ---- pattern maps (once per sparsity pattern) -----------------------------------------
    def _build_maps(self, J: sps.csr_matrix) -> None:
        m = self.q.size
        # J with each entry's position in J.data (+1, so that none is an implicit zero)
        P = sps.csr_matrix((np.arange(1, J.nnz + 1, dtype=float), J.indices, J.indptr), shape=J.shape)
        kin = P[self.q].tocoo()
        self._kin_pos = kin.data.astype(np.int64) - 1
        self._kin_expected = (kin.col == self.v[kin.row]).astype(float)
        if np.count_nonzero(self._kin_expected) != m:     # some dq_i/dt lacks its v_i entry
            raise NotStructured("position rows are not dq/dt = v")
        low = P[self.v]
        Aq, Av = low[:, self.q].tocsr(), low[:, self.v].tocsr()
        self._aq_pos = Aq.data.astype(np.int64) - 1
        self._av_pos = Av.data.astype(np.int64) - 1
        self._Aq = sps.csr_matrix((np.zeros(Aq.nnz), Aq.indices, Aq.indptr), shape=(m, m))
        self._aq_csr = (Aq.indptr.astype(np.int64), Aq.indices.astype(np.int64))   # the kernel's index type
        # J's values of A_q and A_v, in place (the compiled LU reads these arrays)
        self._aq_vals, self._av_vals = np.zeros(Aq.nnz), np.zeros(Av.nnz)
        # reduced matrix S = I - a A_v - a^2 A_q on the union pattern, CSC for SuperLU
        aq, av = Aq.tocoo(), Av.tocoo()
        diag = np.arange(m)
        rows = np.concatenate([diag, aq.row, av.row])
        cols = np.concatenate([diag, aq.col, av.col])
        S = sps.csc_matrix((np.ones(rows.size), (rows, cols)), shape=(m, m))
        S.sum_duplicates()
        S.sort_indices()
        key = np.repeat(np.arange(m, dtype=np.int64), np.diff(S.indptr)) * m + S.indices
        where = lambda r, c: np.searchsorted(key, c.astype(np.int64) * m + r)   # noqa: E731
        # gathers below follow aq/av's COO order, which matches Aq.data / Av.data (CSR order)
        self._s_diag, self._s_aq, self._s_av = where(diag, diag), where(aq.row, aq.col), where(av.row, av.col)
        self._S = S
        self._pattern.remember(J)
        self._block = self.compiled and m % 3 == 0
        if self._block:
            self._build_block_fill(S)
            slot = self._slot           # S's stored entries -> Bv: compose with S's maps
            self._bslots = ((slot[self._s_diag], slot[self._s_av]), slot[self._s_aq])
            self._rlu = kernels.net.ReducedLU(
                self.n, self.q, self.v, *self._bslots[0], self._av_vals, self._bslots[1],
                self._aq_vals, *self._aq_csr, self._Aq.data, self._perm, *self._bfill, self._Bv,
                self._Dinv, self._W, self._x, self.PIVOT_TOL)
            self._native = None

    def _build_block_fill(self, S: sps.csc_matrix) -> None:
        """Order of the 3 x 3 blocks (unknowns 3b, 3b+1, 3b+2; SuperLU's minimum degree on
        A^T + A, asked once on a diagonally dominant matrix of the block graph), the filled block
        pattern, and the slot in ``Bv.ravel()`` of each of S's stored entries."""
        m = S.shape[0]
        mb = m // 3
        col = np.repeat(np.arange(m, dtype=np.int64), np.diff(S.indptr))      # S is CSC
        row = S.indices.astype(np.int64)
        B = sps.csr_matrix((np.ones(row.size), (row // 3, col // 3)), shape=(mb, mb))
        B.sum_duplicates()
        B.data[:] = 1.0
        D = sps.csc_matrix(B + sps.diags(np.asarray(B.sum(axis=1)).ravel() + 1.0))
        perm = np.argsort(splu(D, permc_spec="MMD_AT_PLUS_A").perm_c).astype(np.int64)
        inv = np.empty(mb, np.int64)
        inv[perm] = np.arange(mb)
        Bp_ = sps.csr_matrix(B)[perm][:, perm]
        Bp_.sort_indices()
        Fp, Fi, dpos = kernels.blocktree.symbolic_fill(mb, Bp_.indptr.astype(np.int64),
                                                       Bp_.indices.astype(np.int64))
        keys = np.repeat(np.arange(mb, dtype=np.int64), np.diff(Fp)) * mb + Fi
        blk = np.searchsorted(keys, inv[row // 3] * mb + inv[col // 3])
        self._slot = blk * 9 + (row % 3) * 3 + col % 3
        self._bfill = (Fp, Fi, dpos)
        self._perm = perm
        self._Bv = np.zeros((Fi.size, 3, 3))
        self._Dinv, self._W, self._x = np.zeros((mb, 3, 3)), np.zeros((mb, 3, 3)), np.zeros(m)

    def set_jacobian(self, J) -> None:
        J = J if sps.issparse(J) and J.format == "csr" else sps.csr_matrix(J)
        if not J.has_canonical_format:
            J = J.copy()
            J.sum_duplicates()
        if not self._pattern.same(J):
            self._build_maps(J)
        d = J.data
        # the kinematic rows are dq/dt = v by the layout's promise; a Jacobian that says
        # otherwise (beyond finite-difference round-off) does not belong to this layout
        if self._kin_pos.size and np.abs(d[self._kin_pos] - self._kin_expected).max() > self.KIN_TOL:
            raise NotStructured("position rows are not dq/dt = v")
        np.take(d, self._aq_pos, out=self._aq_vals)
        np.take(d, self._av_pos, out=self._av_vals)
        self._Aq.data[:] = self._aq_vals
        if self._block:
            self._rlu.kin_bad = False

    def factor(self, a: float) -> "SecondOrderLU":
        self._a = a
        if self._block:
            if self._rlu.factor(a) == 0:
                self._lu = None
                return self
            self.pivot_fallbacks += 1       # nearly singular diagonal block: SuperLU
        S = self._S
        S.data[:] = 0.0
        S.data[self._s_diag] = 1.0
        S.data[self._s_av] -= a * self._av_vals        # each index once per array: no np.add.at
        S.data[self._s_aq] -= (a * a) * self._aq_vals
        # minimum degree on A^T + A: the reduced matrix is structurally symmetric (knot pairs),
        # and it fills less than COLAMD on the net (benchmarks/README.md)
        self._lu = splu(S, permc_spec="MMD_AT_PLUS_A")
        return self

    def native_factor(self, J, data: tuple) -> tuple | None:
        """For a compiled step loop (``model.jacobian_chain.NativeJacobian``): (the take of
        A_q and A_v from each of ``data``'s value arrays of J's pattern, as bound kernels;
        ``factor`` and ``solve`` of the compiled block LU at C level), valid while the maps are
        J's pattern's; None without the block LU or before ``set_jacobian`` took that pattern.
        A nearly singular block (SuperLU's case) or J's kinematic rows not dq/dt = v make the
        C ``factor`` fail: the loop then calls ``factor`` through ``_factor``."""
        if not self._block or not self._pattern.same(J):
            return None
        got = self._native
        if got is None or got[0] is not data:
            takes = tuple(kernels.net.ReducedTake(self._rlu, d, self._kin_pos, self._kin_expected,
                                                  self.KIN_TOL, self._aq_pos, self._av_pos,
                                                  self._aq_vals, self._av_vals, self._Aq.data)
                          for d in data)
            got = self._native = (data, (takes, self._rlu.native_factor(), self._rlu.native()))
        return got[1]

    def native_solve(self) -> tuple | None:
        """``solve`` at C level for a compiled step loop (``model/compiled/native.pxi``) when the
        last factorization is the compiled block LU, valid until the next ``factor``; None when
        it is SuperLU's (the loop then calls ``solve``)."""
        if not (self._block and self._rlu.ok):
            return None
        return self._rlu.native()

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self._block and self._rlu.ok:          # compiled block LU: one fused kernel
            out = np.empty(self.n)
            self._rlu.solve(np.ascontiguousarray(rhs, dtype=float), out)
            return out
        rq, rv = rhs[self._qs], rhs[self._vs]
        r = rv + self._a * (self._Aq @ rq)
        dv = self._lu.solve(r)
        out = np.empty(self.n)
        out[self._qs] = rq + self._a * dv
        out[self._vs] = dv
        return out
