"""Direct solver for ``I - a J`` of a chain with leaves (a longline's Jacobian), vectorised.

Used by the implicit solver (:mod:`model.solvers.sdirk`) when
the problem describes its Jacobian with a ``linear_layout``; anything outside the layout raises
:class:`NotStructured` and the caller falls back to SuperLU.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sps
from scipy.linalg.lapack import dgbtrf, dgbtrs

from model import compiled as kernels
from model.jacobian_blocks import index32
from model.solvers.base import SparsityMemo


class NotStructured(Exception):
    """The matrix has an entry outside the block-tree layout (fall back to SuperLU)."""


class NativeFactor:
    """A compiled tree's ``native_factor`` result, made once per (kernel, value arrays): the
    bound scatter of each value array into the kernel's buffer (its ``target`` map), the
    kernel's C-level factor and solve."""

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._got: tuple | None = None

    def get(self, kernel: Any, target: np.ndarray, buf: np.ndarray, data: tuple) -> tuple:
        key = self._key
        if key is None or key[0] is not kernel or key[1] is not data:
            self._got = (tuple(kernels.blocktree.Scatter(target, d, buf) for d in data),
                         kernel.native_factor(), kernel.native())
            self._key = (kernel, data)
        return self._got


class BlockTreeLU:
    """Direct solver for ``I - a J`` on a chain of core blocks with leaf blocks hanging off it.

    Layout (from the problem's ``linear_layout``): ``core`` (Nc, dc) state indices of the chain
    components in chain order (a main line's nodes: position and velocity), coupled only to
    chain neighbours within ``core_bandwidth`` components; ``leaves``: groups of components
    (rigid bodies, point masses, block sliders), each coupled only to itself and to one
    ``parent`` core component. Eliminating the leaves (batched dense inverses) leaves the
    Schur complement on the chain, which is banded (bandwidth ``(bw + 1) dc - 1``) and is
    factored by LAPACK ``dgbtrf``. No fill beyond the band, and every operation is vectorised
    over the leaves (measured against SuperLU in ``benchmarks/results/jacobian_cost.md``).

    ``compiled``: scatter, factor and solve by ``model.compiled.blocktree`` (one LU with
    partial pivoting per leaf instead of its explicit inverse, loops instead of batched
    arrays, the band by the same banded LU as ``dgbtrf``); False: the numpy reference below.
    """

    def __init__(self, layout: dict, n: int, *, compiled: bool = False) -> None:
        if compiled:
            kernels.require()
        self.compiled = bool(compiled)
        core = np.asarray(layout["core"], dtype=np.int64)
        self.n = n
        self.Nc, self.dc = core.shape
        self.core = core.ravel()
        self.nc = self.core.size
        bw = int(layout.get("core_bandwidth", 1))
        self.kl = self.ku = (bw + 1) * self.dc - 1
        kind = -np.ones(n, np.int64)
        elem = np.zeros(n, np.int64)
        loc = np.zeros(n, np.int64)
        kind[self.core] = 0
        elem[self.core] = np.repeat(np.arange(self.Nc), self.dc)
        loc[self.core] = np.tile(np.arange(self.dc), self.Nc)
        self.groups = []
        for g, (idx, parent) in enumerate(layout["leaves"]):
            idx = np.asarray(idx, dtype=np.int64)
            if idx.size == 0:
                continue
            G, dl = idx.shape
            if np.any(kind[idx.ravel()] >= 0):
                raise NotStructured("a state belongs to two components")
            kind[idx.ravel()] = len(self.groups) + 1
            elem[idx.ravel()] = np.repeat(np.arange(G), dl)
            loc[idx.ravel()] = np.tile(np.arange(dl), G)
            self.groups.append((idx, np.asarray(parent, dtype=np.int64)))
        if np.any(kind < 0):
            raise NotStructured("states outside the layout")
        self._kind, self._elem, self._loc = kind, elem, loc
        self._cpos = elem * self.dc + loc          # position in the core vector (core states)
        # Schur contributions land on the parents' diagonal blocks of the band
        r, s = np.meshgrid(np.arange(self.dc), np.arange(self.dc), indexing="ij")
        self._diag_rows = (self.kl + self.ku + r - s)
        self._diag_cols = s
        self.J_band = None
        #: the value buffer ``factor`` reads (band (kl+ku+1, nc) row-major, then each group's
        #: LL, LC, CL), of the last ``set_jacobian``; ``J_band`` and ``J_leaf`` are views of it,
        #: so a caller may overwrite its values in place between factorizations
        #: (``model.solvers.velocity_tree`` does)
        self.values = np.zeros(0)
        self._map = None           # entry map of the last J
        self._pattern = SparsityMemo()     # of the last J
        self.kernel = None         # compiled kernel of the current map (compiled only)
        self._buf = np.zeros(0)
        self._native = NativeFactor()

    # ---- J -> blocks (once per Jacobian) -------------------------------------------------
    def set_jacobian(self, J) -> None:
        """Take J (any scipy sparse or dense (n, n) matrix; duplicates are summed). The map from
        stored entries to band / leaf positions is built once per sparsity structure and then
        only the values are scattered (one ``bincount``)."""
        if not (sps.issparse(J) and J.format in ("csr", "csc")):
            J = sps.csr_matrix(J)
        m = self._map
        if m is None or not self._pattern.same(J):
            self._map = m = self._entry_map(J)
            if self.compiled:
                self.kernel = self._build_kernel(*m)
            self._pattern.remember(J)
        target, size, views = m
        if self.compiled:
            buf = self._buf
            kernels.blocktree.scatter(target, np.ascontiguousarray(J.data, dtype=float), buf)
        else:
            buf = np.bincount(target, J.data, size)
        self.values = buf
        self.J_band = buf[views[0][0]:views[0][1]].reshape(views[0][2])
        self.J_leaf = [tuple(buf[a:b].reshape(shape) for a, b, shape in g) for g in views[1:]]

    def _entry_map(self, J) -> tuple[np.ndarray, int, list]:
        """(flat target of every stored entry in [band | LL, LC, CL of each group], buffer
        size, (start, stop, shape) of each array); NotStructured if J leaves the layout."""
        major = np.repeat(np.arange(J.shape[0] if J.format == "csr" else J.shape[1]), np.diff(J.indptr))
        r, c = (major, J.indices.astype(np.int64)) if J.format == "csr" else (J.indices.astype(np.int64), major)
        kr, kc = self._kind[r], self._kind[c]
        er, ec, lr, lc = self._elem[r], self._elem[c], self._loc[r], self._loc[c]
        target = -np.ones(len(r), np.int64)
        kl, ku, nc, dc = self.kl, self.ku, self.nc, self.dc
        m = (kr == 0) & (kc == 0)
        ci, cj = self._cpos[r[m]], self._cpos[c[m]]
        if np.any(np.abs(ci - cj) > kl):
            raise NotStructured("core coupling beyond the band")
        target[m] = (ku + ci - cj) * nc + cj
        views = [(0, (kl + ku + 1) * nc, (kl + ku + 1, nc))]
        o = views[0][1]
        for g, (idx, parent) in enumerate(self.groups):
            G, dl = idx.shape
            gk, group = g + 1, []
            m = (kr == gk) & (kc == gk)
            if np.any(er[m] != ec[m]):
                raise NotStructured("leaf-leaf coupling")
            target[m] = o + (er[m] * dl + lr[m]) * dl + lc[m]
            group.append((o, o + G * dl * dl, (G, dl, dl))); o += G * dl * dl
            m = (kr == gk) & (kc == 0)
            if np.any(parent[er[m]] != ec[m]):
                raise NotStructured("leaf coupled to a core component other than its parent")
            target[m] = o + (er[m] * dl + lr[m]) * dc + lc[m]
            group.append((o, o + G * dl * dc, (G, dl, dc))); o += G * dl * dc
            m = (kr == 0) & (kc == gk)
            if np.any(parent[ec[m]] != er[m]):
                raise NotStructured("core component coupled to a leaf not its child")
            target[m] = o + (ec[m] * dc + lr[m]) * dl + lc[m]
            group.append((o, o + G * dc * dl, (G, dc, dl))); o += G * dc * dl
            views.append(group)
        if np.any(target < 0):
            raise NotStructured("coupling between leaves")
        return index32(target), o, views

    def _build_kernel(self, target: np.ndarray, size: int, views: list):
        """The compiled kernel's arrays for one entry map: per leaf (all groups in turn) its
        dimension, parent, block offsets in the value buffer and state indices."""
        dims, parents, ll, lc, cl, states = [], [], [], [], [], []
        dc = self.dc
        for (idx, parent), ((oll, _, _), (olc, _, _), (ocl, _, _)) in zip(self.groups, views[1:]):
            G, dl = idx.shape
            e = np.arange(G, dtype=np.int64)
            dims.append(np.full(G, dl, np.int64))
            parents.append(parent)
            ll.append(oll + e * dl * dl)
            lc.append(olc + e * dl * dc)
            cl.append(ocl + e * dc * dl)
            states.append(idx.ravel())
        cat = lambda parts: np.ascontiguousarray(np.concatenate(parts) if parts else   # noqa: E731
                                                 np.zeros(0, np.int64), dtype=np.int64)
        dim = cat(dims)
        offsets = lambda sizes: np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)  # noqa: E731
        st_off, lu_off, w_off = offsets(dim), offsets(dim * dim), offsets(dim * dc)
        nc, ldab = self.nc, 2 * self.kl + self.ku + 1
        self._buf = np.zeros(size)
        return kernels.blocktree.BlockTreeKernel(
            self.n, np.ascontiguousarray(self.core), dc, self.kl, self.ku, dim, cat(parents),
            cat(ll), cat(lc), cat(cl), cat(states), st_off, lu_off, w_off, self._buf,
            np.zeros(ldab * nc), np.zeros(lu_off[-1]), np.zeros(w_off[-1]), np.zeros(w_off[-1]),
            np.zeros(st_off[-1], np.intc), np.zeros(nc, np.intc), np.zeros(nc), np.zeros(st_off[-1]))

    # ---- factor I - a J ------------------------------------------------------------------
    def factor(self, a: float) -> "BlockTreeLU":
        """Factor ``I - a J`` (a [s]) of the last ``set_jacobian``; ``np.linalg.LinAlgError``
        for an exactly singular leaf block or banded Schur complement."""
        if self.compiled:
            what, which = self.kernel.factor(float(a))
            if what == 1:
                raise np.linalg.LinAlgError(f"singular leaf block (leaf {which} of the layout)")
            if what == 2:
                raise np.linalg.LinAlgError(f"singular banded Schur complement (info {which})")
            return self
        kl, ku, nc, dc = self.kl, self.ku, self.nc, self.dc
        ab = np.zeros((2 * kl + ku + 1, nc))
        ab[kl:] = -a * self.J_band
        ab[kl + ku] += 1.0
        self._leaf = []
        for (idx, parent), (LL, LC, CL) in zip(self.groups, self.J_leaf):
            G, dl = idx.shape
            M = -a * LL
            M[:, np.arange(dl), np.arange(dl)] += 1.0
            Linv = np.linalg.inv(M)
            MCL = -a * CL
            W = Linv @ (-a * LC)                         # (G, dl, dc)
            S = MCL @ W                                  # (G, dc, dc) onto the parent's block
            flat = (self._diag_rows[None] * nc + parent[:, None, None] * dc
                    + self._diag_cols[None]).ravel()
            ab.ravel()[:] -= np.bincount(flat, S.ravel(), ab.size)
            self._leaf.append((idx, parent, Linv, MCL, W))
        lu, piv, info = dgbtrf(ab, kl, ku)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular banded Schur complement (info {info})")
        self._ab, self._piv = lu, piv
        return self

    def native_factor(self, J, data: tuple) -> tuple | None:
        """For a compiled step loop (``model.jacobian_chain.NativeJacobian``): (the scatter of each
        of ``data``'s value arrays of J's pattern into the tree's buffer, as bound kernels;
        ``factor`` and ``solve`` at C level), valid while the tree's entry map is J's pattern;
        None on the numpy path or before the tree has taken that pattern (``set_jacobian``)."""
        if not self.compiled or self.kernel is None or not self._pattern.same(J):
            return None
        return self._native.get(self.kernel, self._map[0], self._buf, data)

    def native_solve(self) -> tuple | None:
        """``solve`` at C level for a compiled step loop (``model/compiled/native.pxi``), valid
        until the next ``set_jacobian``; None on the numpy path."""
        return self.kernel.native() if self.compiled and self.kernel is not None else None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``(I - a J)^-1 rhs`` with the last factorization."""
        if self.compiled:
            out = np.empty(self.n)
            self.kernel.solve(np.ascontiguousarray(rhs, dtype=float), out)
            return out
        rC = rhs[self.core].copy()
        ys = []
        for idx, parent, Linv, MCL, W in self._leaf:
            y = (Linv @ rhs[idx][:, :, None])[:, :, 0]
            t = (MCL @ y[:, :, None])[:, :, 0]
            rC -= np.bincount((parent[:, None] * self.dc + np.arange(self.dc)).ravel(),
                              t.ravel(), self.nc)
            ys.append(y)
        xC, info = dgbtrs(self._ab, self.kl, self.ku, rC, self._piv)
        out = np.empty(self.n)
        out[self.core] = xC
        XC = xC.reshape(self.Nc, self.dc)
        for (idx, parent, Linv, MCL, W), y in zip(self._leaf, ys):
            out[idx] = y - (W @ XC[parent][:, :, None])[:, :, 0]
        return out
