"""Block collection and cached sparse patterns for the longline's analytic Jacobian.

:class:`Blocks` gathers batches of small dense blocks between components (node: 3 reduced
DOFs, body: 6); :class:`Pattern` holds the index arrays that sum them into one 6x6 block per
coupled component pair and scatter those into CSR results, built once per pattern (see
:mod:`model.jacobian`). Also the quaternion maps Xi (dtheta = Xi dq) and d(qdot)/d(q, omega).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sps

if TYPE_CHECKING:
    from model.jacobian import LonglineJacobian

K_, C_ = 0, 1            # block kinds: dQ/dq (stiffness) and dQ/du (damping)
_MAX_PATTERNS = 8        # slip states seen in one run are few; bound the cache anyway


def _linear_map(rows: list[list[str]], names: str) -> np.ndarray:
    """Constant (k, r*c) tensor of a matrix whose entries are +-0.5/1 times one of ``names``
    (or 0), so that the batched matrix is one product ``v @ T`` (exact: +-1 and 0 weights)."""
    T = np.zeros((len(names), len(rows) * len(rows[0])))
    for e, name in enumerate(sum(rows, [])):
        if name != "0":
            T[names.index(name.lstrip("-")), e] = -1.0 if name.startswith("-") else 1.0
    return T


# dtheta = Xi dq (body-frame rotation increment of a quaternion increment), Xi = 2 [..]
_XI = _linear_map([["-x", "w", "z", "-y"], ["-y", "-z", "w", "x"], ["-z", "y", "-x", "w"]], "wxyz")
# qdot = 1/2 q ⊗ (0, w): d/dq = 1/2 Om(w), d/dw = 1/2 Qm(q)
_OM = _linear_map([["0", "-p", "-r", "-s"], ["p", "0", "s", "-r"], ["r", "-s", "0", "p"], ["s", "r", "-p", "0"]], "prs")
_QM = _linear_map([["-x", "-y", "-z"], ["w", "-z", "y"], ["z", "w", "-x"], ["-y", "x", "w"]], "wxyz")


def _xi(q: np.ndarray) -> np.ndarray:
    """(B,3,4): dtheta = Xi dq, body-frame rotation increment of a quaternion increment."""
    return (2.0 * q @ _XI).reshape(-1, 3, 4)


def _qrate_jac(q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(qdot)/dq (B,4,4) and d(qdot)/domega (B,4,3) for qdot = 1/2 q ⊗ (0, w)."""
    return (0.5 * w @ _OM).reshape(-1, 4, 4), (0.5 * q @ _QM).reshape(-1, 4, 3)


def _grid(*shape: int) -> list[np.ndarray]:
    """Flattened index grids of an array of ``shape`` (one array per axis)."""
    return [g.ravel() for g in np.indices(shape)]


class Blocks:
    """Jacobian blocks of one evaluation. ``add(kind, ci, cj, M, sign, r0, c0)`` puts
    ``sign * M[s]`` (S, a, b) at rows r0.., columns c0.. of the 6x6 block of the component
    pair (ci[s], cj[s]); entries of a fixed point (component -1) or on a node's padding DOFs
    3..5 are dropped. An array added several times (other signs or targets) is stored once."""

    def __init__(self) -> None:
        self.values: list[np.ndarray] = []     # also keeps the arrays alive: ids stay unique
        self._offset: dict[int, int] = {}
        self.size = 0
        self.meta: list[tuple] = []
        self.comps: list[np.ndarray] = []

    def add(self, kind: int, ci, cj, M: np.ndarray, sign: float = 1.0, r0: int = 0, c0: int = 0) -> None:
        off = self._offset.get(id(M))
        if off is None:
            off = self._offset[id(M)] = self.size
            self.values.append(M)
            self.size += M.size
        S, a, b = M.shape
        self.meta.append((kind, S, a, b, r0, c0, float(sign), off))
        for c in (ci, cj):
            c = np.asarray(c, np.int64)
            self.comps.append(c if c.shape == (S,) else np.broadcast_to(c, (S,)))

    def key(self) -> tuple:
        return tuple(self.meta), np.concatenate(self.comps).tobytes()

    def vector(self) -> np.ndarray:
        return np.concatenate([M.ravel() for M in self.values])


class Pattern:
    """Index arrays of one block pattern: the ``Blocks`` values -> one 6x6 sum per coupled
    component pair (``vsrc``, ``sign``, ``tgt``: a gather and a ``bincount``), and those sums
    -> the CSR entries of df/dx (``csr``) and of the reduced matrices (``reduced_csr``)."""

    def __init__(self, jac: "LonglineJacobian", blocks: Blocks) -> None:
        Nn, Nc, ndof = jac.Nn, jac.Nc, jac.ndof
        comps = np.concatenate(blocks.comps)
        K, P, R, C, V, G = [], [], [], [], [], []
        pos = 0
        for kind, S, a, b, r0, c0, sign, off in blocks.meta:
            ci, cj = comps[pos:pos + S], comps[pos + S:pos + 2 * S]
            pos += 2 * S
            s, r, c = _grid(S, a, b)
            i, j = ci[s], cj[s]
            ok = (i >= 0) & (j >= 0)
            ok &= (r + r0 < ndof[np.maximum(i, 0)]) & (c + c0 < ndof[np.maximum(j, 0)])
            K.append(np.full(ok.sum(), kind)); P.append(i[ok] * Nc + j[ok])
            R.append(r[ok] + r0); C.append(c[ok] + c0)
            V.append((off + (s * a + r) * b + c)[ok]); G.append(np.full(ok.sum(), sign))
        keys, pid = np.unique(np.concatenate(P), return_inverse=True)
        U = self.U = len(keys)
        tgt = ((np.concatenate(K) * U + pid) * 6 + np.concatenate(R)) * 6 + np.concatenate(C)
        order = np.argsort(tgt, kind="stable")      # ordered targets: cache-friendly sums
        self.tgt, self.vsrc = tgt[order], np.concatenate(V)[order]
        sign = np.concatenate(G)[order]
        self.sign = None if np.all(sign == 1.0) else sign
        self.nsum = 2 * U * 36
        self.ci, self.cj = keys // Nc, keys % Nc
        self.brow = np.flatnonzero(self.ci >= Nn); self.bi = self.ci[self.brow] - Nn
        self.bcol = np.flatnonzero(self.cj >= Nn); self.bj = self.cj[self.bcol] - Nn
        bodies = Nn + np.arange(jac.B)
        self.bdiag = np.searchsorted(keys, bodies * Nc + bodies)
        if jac.B and not np.array_equal(keys[self.bdiag], bodies * Nc + bodies):
            raise RuntimeError("a body without its diagonal block")
        self._state_csr(jac)
        self._reduced = None

    def _state_csr(self, jac: "LonglineJacobian") -> None:
        """CSR of df/dx: value sources in [Aq | Aq rot @ Xi | Au | Om | Qm | 1]."""
        asm, U, B = jac.sys.asm, self.U, jac.B
        rows_m, q_m, u_m = jac.state_maps()
        I, J, S = [], [], []
        p, r, c = _grid(U, 6, 3)                                     # position columns
        I.append(rows_m[self.ci[p], r]); J.append(q_m[self.cj[p], c]); S.append((p * 6 + r) * 6 + c)
        o = U * 36
        k, r, c = _grid(len(self.bcol), 6, 4)                        # quaternion columns
        I.append(rows_m[self.ci[self.bcol[k]], r]); J.append(q_m[self.cj[self.bcol[k]], 3 + c])
        S.append(o + (k * 6 + r) * 4 + c)
        o += len(self.bcol) * 24
        p, r, c = _grid(U, 6, 6)                                     # velocity columns
        I.append(rows_m[self.ci[p], r]); J.append(u_m[self.cj[p], c]); S.append(o + (p * 6 + r) * 6 + c)
        o += U * 36
        j, r, c = _grid(B, 4, 4)
        qs = asm.s_quat.start + 4 * j
        I.append(qs + r); J.append(qs + c); S.append(o + (j * 4 + r) * 4 + c)
        o += B * 16
        j, r, c = _grid(B, 4, 3)
        I.append(asm.s_quat.start + 4 * j + r); J.append(asm.s_omega.start + 3 * j + c)
        S.append(o + (j * 4 + r) * 3 + c)
        o += B * 12
        for a, b in ((asm.s_pos, asm.s_vel), (asm.s_rb, asm.s_vb)):   # kinematic rows: ones
            I.append(np.arange(a.start, a.stop)); J.append(np.arange(b.start, b.stop))
            S.append(np.full(a.stop - a.start, o))
        I, J, S = np.concatenate(I), np.concatenate(J), np.concatenate(S)
        ok = (I >= 0) & (J >= 0)                                     # node padding slots
        self.csr = csr_structure(I[ok], J[ok], S[ok], asm.n, asm.n)

    def reduced_csr(self, jac: "LonglineJacobian") -> tuple:
        """CSR (nr x nr) structure of the reduced matrices; sources in a (U,6,6) array."""
        if self._reduced is None:
            d = jac.dof_table()
            p, r, c = _grid(self.U, 6, 6)
            I, J = d[self.ci[p], r], d[self.cj[p], c]
            ok = (I >= 0) & (J >= 0)
            self._reduced = csr_structure(I[ok], J[ok], ((p * 6 + r) * 6 + c)[ok], jac.nr, jac.nr)
        return self._reduced


def csr_structure(I: np.ndarray, J: np.ndarray, S: np.ndarray, n: int, m: int | None = None) -> tuple:
    """(indices, indptr, source of each entry, shape (n, m or n)) in CSR order; entries must be
    unique. Shared by the longline's and the net's Jacobians."""
    order = np.lexsort((J, I))
    I, J = I[order], J[order]
    if np.any((I[1:] == I[:-1]) & (J[1:] == J[:-1])):
        raise RuntimeError("duplicate Jacobian entries")
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bincount(I, minlength=n), out=indptr[1:])
    return J.astype(np.int32), indptr, S[order], (n, n if m is None else m)


def csr_from_structure(structure: tuple, data: np.ndarray) -> sps.csr_matrix:
    """The CSR matrix of a :func:`csr_structure` with its values ``data`` (in CSR order)."""
    indices, indptr, _, shape = structure
    # copies: callers may change a matrix's structure in place (eliminate_zeros, sort ...)
    return sps.csr_matrix((data, indices.copy(), indptr.copy()), shape=shape)
