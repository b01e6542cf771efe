"""Direct solver for ``I - a J`` of a longline on the velocity half, by the block tree.

The states of each component (main-line node, rigid body, point mass, block slider) split into
kinematic rows q (positions, body centres, quaternions: dq/dt depends on the component's own
q and k only) and the kept unknowns k (velocities, angular velocities, first-order states such
as a Coulomb block's position). With D = I - a J_qq (per component: I for a node or a centre,
4 x 4 for a quaternion) the system ``(I - a J) [dq; dk] = [r_q; r_k]`` is, exactly,

    S dk = r_k + a J_kq D^-1 r_q,    S = I - a J_kk - a^2 J_kq D^-1 J_qk,
    dq = D^-1 (r_q + a J_qk dk).

S couples the same component pairs as J, with the k blocks only (a node 3 states instead of
6, a rigid body 6 instead of 13), so :class:`BlockTreeLU` factors it with core dimension 3.
Per factorization only S's values are formed: per component P = D^-1 J_qk, per coupled pair
X_ij = J_kk,ij + a J_kq,ij P_j (S = I - a X), written into the reduced tree's value buffer at
slots worked out once; where the entries of J sit in the blocks is worked out once per
sparsity pattern (as ``BlockTreeLU.set_jacobian``). ``compiled``: ``model.compiled.blocktree``'s
``VelocityTreeKernel`` does the products, the reduced factorization and the solve at C level;
False: the numpy reference below (batched per class of components and of pairs).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from model import compiled as kernels
from model.jacobian_blocks import index32
from model.solvers.base import SparsityMemo
from model.solvers.blocktree import BlockTreeLU, NativeFactor, NotStructured


class VelocityTreeLU:
    """``layout``: ``BlockTreeLU``'s (``core``, ``core_bandwidth``, ``leaves``) plus
    ``kinematic``: the indices of the q states (a System's ``linear_layout``). In each class
    of components (the core, each leaf group) every member must split its states alike.
    ``set_jacobian(J)`` raises :class:`NotStructured` where J leaves the layout (a q row
    coupled to another component, a coupling outside the tree), ``factor(a)`` [s]
    ``np.linalg.LinAlgError`` where D or S is singular, ``solve(rhs)``."""

    def __init__(self, layout: dict, n: int, *, compiled: bool = False) -> None:
        if compiled:
            kernels.require()
        if layout.get("kinematic") is None:
            raise NotStructured("no kinematic rows in the layout")
        self.compiled, self.n = bool(compiled), n
        kin = np.zeros(n, bool)
        kin[np.asarray(layout["kinematic"], np.int64)] = True
        core = np.asarray(layout["core"], np.int64)
        self.bw = bw = int(layout.get("core_bandwidth", 1))
        members = [(core, None)] + [(np.asarray(i, np.int64), np.asarray(p, np.int64))
                                    for i, p in layout["leaves"] if np.asarray(i).size]
        count = np.bincount(np.concatenate([s.ravel() for s, _ in members]), minlength=n)
        if count.size != n or np.any(count != 1):
            raise NotStructured("the components do not partition the states")
        # classes of components: q / k states (G, dq) / (G, dk), parent (leaves), first component
        self.classes, first = [], 0
        comp, isq, loc = np.zeros(n, np.int64), np.zeros(n, bool), np.zeros(n, np.int64)
        for states, parent in members:
            mask = kin[states]
            if np.any(mask != mask[0]):
                raise NotStructured("components of one class split their states differently")
            Q, K = states[:, mask[0]], states[:, ~mask[0]]
            if K.shape[1] == 0:
                raise NotStructured("a component without kept states")
            G = states.shape[0]
            comp[states] = first + np.arange(G)[:, None]
            isq[Q] = True
            loc[Q], loc[K] = np.arange(Q.shape[1]), np.arange(K.shape[1])
            self.classes.append(dict(Q=Q, K=K, parent=parent, first=first))
            first += G
        self.ncomp, self.Nc = first, core.shape[0]
        self._comp, self._isq, self._loc = comp, isq, loc
        self.kstates = np.flatnonzero(~kin)
        self.m = self.kstates.size
        kpos = -np.ones(n, np.int64)
        kpos[self.kstates] = np.arange(self.m)
        for c in self.classes:
            c["kc"] = kpos[c["K"]]
        self.qstates = np.concatenate([c["Q"].ravel() for c in self.classes])
        self.inner = BlockTreeLU({"core": self.classes[0]["kc"], "core_bandwidth": bw,
                                  "leaves": [(c["kc"], c["parent"]) for c in self.classes[1:]]},
                                 self.m, compiled=compiled)
        self._pairs = self._pair_classes()
        self._dst_slots()
        self._pattern = SparsityMemo()      # of the last J
        self._kernel = None
        self._native = NativeFactor()

    # ---- structure (once per layout) --------------------------------------------------------
    def _pair_classes(self) -> list[dict]:
        """Coupled component pairs in classes of equal shapes: the core's pairs at each chain
        offset, then each leaf group's own blocks, leaf-parent and parent-leaf pairs. Each with
        its row / column class (``rc``, ``cc``), member indices in them (``ri``, ``ci``) and its
        first pair id ``id0`` (ids numbered in this order)."""
        Nc, bw, pairs = self.Nc, self.bw, []
        for o in range(-bw, bw + 1):
            i = np.arange(max(0, -o), Nc - max(0, o))
            pairs.append(dict(rc=0, cc=0, ri=i, ci=i + o))
        for g in range(1, len(self.classes)):
            e, p = np.arange(self.classes[g]["Q"].shape[0]), self.classes[g]["parent"]
            pairs += [dict(rc=g, cc=g, ri=e, ci=e), dict(rc=g, cc=0, ri=e, ci=p), dict(rc=0, cc=g, ri=p, ci=e)]
        pid = 0
        for pc in pairs:
            pc["id0"] = pid
            pid += pc["ri"].size
        return pairs

    def _dst_slots(self) -> None:
        """Slot in the reduced tree's value buffer of every entry of every X_ij: the tree is
        given the pattern of all pair blocks once, each entry valued by its number."""
        rows, cols = [], []
        for pc in self._pairs:
            R, C = self.classes[pc["rc"]]["kc"][pc["ri"]], self.classes[pc["cc"]]["kc"][pc["ci"]]
            rows.append(np.broadcast_to(R[:, :, None], (R.shape[0], R.shape[1], C.shape[1])).ravel())
            cols.append(np.broadcast_to(C[:, None, :], (R.shape[0], R.shape[1], C.shape[1])).ravel())
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        number = np.arange(1, rows.size + 1, dtype=float)
        self.inner.set_jacobian(sps.csr_matrix((number, (rows, cols)), shape=(self.m, self.m)))
        vals = self.inner.values
        slots = np.flatnonzero(vals)
        dst = -np.ones(rows.size, np.int64)
        dst[vals[slots].astype(np.int64) - 1] = slots
        if np.any(dst < 0):
            raise NotStructured("pair blocks overlap")
        vals[:] = 0.0
        o = 0
        for pc in self._pairs:
            size = pc["ri"].size * self.classes[pc["rc"]]["K"].shape[1] * self.classes[pc["cc"]]["K"].shape[1]
            pc["dst"], o = dst[o:o + size], o + size
        self._dst = dst

    # ---- J -> blocks (once per Jacobian) ----------------------------------------------------
    def set_jacobian(self, J) -> None:
        """Take J (any scipy sparse or dense (n, n) matrix; duplicates are summed)."""
        J = J if sps.issparse(J) and J.format == "csr" else sps.csr_matrix(J)
        if not self._pattern.same(J):
            self._entry_map(J)
            self._pattern.remember(J)
        data = np.ascontiguousarray(J.data, dtype=float)
        if self.compiled:
            kernels.blocktree.scatter(self._target, data, self._jbuf)
        else:
            self._jbuf[:] = np.bincount(self._target, data, self._jbuf.size)

    def _entry_map(self, J: sps.csr_matrix) -> None:
        """Where each stored entry of J goes in the block buffer: per class of components J_qq
        (G, dq, dq) and J_qk (G, dq, dk), then per class of pairs J_kk (P, dk_i, dk_j) and J_kq
        (P, dk_i, dq_j); NotStructured for an entry outside them."""
        r = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(J.indptr))
        c = J.indices.astype(np.int64)
        comp, isq, loc = self._comp, self._isq, self._loc
        cr, cc, lr, lc, qc = comp[r], comp[c], loc[r], loc[c], isq[c]
        target = -np.ones(r.size, np.int64)
        o, views = 0, []
        kin = isq[r]
        if np.any(cr[kin] != cc[kin]):
            raise NotStructured("a kinematic row couples to another component")
        for cl in self.classes:                                 # component blocks
            G, dq, dk = cl["Q"].shape[0], cl["Q"].shape[1], cl["K"].shape[1]
            cl["qq"], cl["qk"] = qq, qk = o, o + G * dq * dq
            o = qk + G * dq * dk
            e = kin & (cr >= cl["first"]) & (cr < cl["first"] + G)
            i = cr[e] - cl["first"]
            target[e] = np.where(qc[e], qq + (i * dq + lr[e]) * dq + lc[e], qk + (i * dq + lr[e]) * dk + lc[e])
            # q0: J_qq has entries in rows and columns >= q0 only (D = diag(I, D22); dq: D = I)
            q0 = np.full(G, dq, np.int64)
            w = qc[e]
            np.minimum.at(q0, i[w], np.minimum(lr[e][w], lc[e][w]))
            cl["q0"], cl["ident"] = q0, q0 == dq
            views.append(((qq, (G, dq, dq)), (qk, (G, dq, dk))))
        # pair of each k-row entry: the pair ids sorted by (row, column) component
        keys = np.concatenate([(self.classes[pc["rc"]]["first"] + pc["ri"]) * self.ncomp
                               + self.classes[pc["cc"]]["first"] + pc["ci"] for pc in self._pairs])
        order = np.argsort(keys)
        key = cr[~kin] * self.ncomp + cc[~kin]
        at = np.minimum(np.searchsorted(keys[order], key), keys.size - 1)
        if np.any(keys[order][at] != key):
            raise NotStructured("a coupling outside the block tree")
        ids = order[at]                                         # pair ids are 0.. in _pairs order
        tk = np.empty(ids.size, np.int64)
        kr, kcol, kq = lr[~kin], lc[~kin], qc[~kin]
        for pc in self._pairs:                                  # pair blocks
            P = pc["ri"].size
            dki, dkj = self.classes[pc["rc"]]["K"].shape[1], self.classes[pc["cc"]]["K"].shape[1]
            dqj = self.classes[pc["cc"]]["Q"].shape[1]
            kk, kq_ = o, o + P * dki * dkj
            o = kq_ + P * dki * dqj
            e = (ids >= pc["id0"]) & (ids < pc["id0"] + P)
            j = ids[e] - pc["id0"]
            tk[e] = np.where(kq[e], kq_ + (j * dki + kr[e]) * dqj + kcol[e], kk + (j * dki + kr[e]) * dkj + kcol[e])
            pc["kk"], pc["kq"] = kk, kq_
            views.append(((kk, (P, dki, dkj)), (kq_, (P, dki, dqj))))
        target[~kin] = tk
        self._target, self._jbuf = index32(target), np.zeros(o)
        self._views = [tuple(self._jbuf[a:a + int(np.prod(sh))].reshape(sh) for a, sh in v) for v in views]
        self._kernel = self._build_kernel() if self.compiled else None

    def _build_kernel(self):
        """The compiled kernel's tables for the current entry map."""
        comp, pair, qoff, koff = [], [], [], []
        qo = ko = lo = po = 0
        for cl in self.classes:
            qoff.append(qo)
            koff.append(ko)
            G, dq, dk = cl["Q"].shape[0], cl["Q"].shape[1], cl["K"].shape[1]
            e = np.arange(G, dtype=np.int64)
            comp.append(np.stack([np.full(G, dq), np.full(G, dk), qo + e * dq, ko + e * dk,
                                  cl["qq"] + e * dq * dq, cl["qk"] + e * dq * dk, lo + e * dq * dq,
                                  po + e * dq * dk, cl["q0"]], 1))
            qo, ko, lo, po = qo + G * dq, ko + G * dk, lo + G * dq * dq, po + G * dq * dk
        o = 0
        for pc in self._pairs:
            P = pc["ri"].size
            rc, cc = self.classes[pc["rc"]], self.classes[pc["cc"]]
            dki, dkj, dqj = rc["K"].shape[1], cc["K"].shape[1], cc["Q"].shape[1]
            e = np.arange(P, dtype=np.int64)
            pair.append(np.stack([rc["first"] + pc["ri"], cc["first"] + pc["ci"], pc["kk"] + e * dki * dkj,
                                  pc["kq"] + e * dki * dqj, o + e * dki * dkj, np.full(P, dki),
                                  np.full(P, dqj), np.full(P, dkj), qoff[pc["cc"]] + pc["ci"] * dqj,
                                  koff[pc["rc"]] + pc["ri"] * dki], 1))
            o += P * dki * dkj
        arr = lambda x: np.ascontiguousarray(x, dtype=np.int64)   # noqa: E731
        nq = self.qstates.size
        return kernels.blocktree.VelocityTreeKernel(
            self.inner.kernel, self.n, arr(np.concatenate(comp)), arr(np.concatenate(pair)),
            arr(self.qstates), arr(self.kstates), arr(np.concatenate([c["kc"].ravel() for c in self.classes])),
            arr(self._dst), self._jbuf, self.inner.values, np.zeros(lo), np.zeros(po),
            np.zeros(nq, np.intc), np.zeros(2 * self.m, np.intc), np.zeros(self.ncomp, np.intc),
            np.zeros(nq), np.zeros(self.m),
            np.zeros(self.m))

    # ---- factor and solve ---------------------------------------------------------------------
    def factor(self, a: float) -> "VelocityTreeLU":
        """Factor ``I - a J`` (a [s]) of the last ``set_jacobian``; ``np.linalg.LinAlgError``
        for an exactly singular D, leaf block of S or banded Schur complement of S."""
        if self.compiled:
            what, which = self._kernel.factor(float(a))
            if what == 3:
                raise np.linalg.LinAlgError(f"singular kinematic block (component {which})")
            if what == 1:
                raise np.linalg.LinAlgError(f"singular leaf block (leaf {which} of the layout)")
            if what == 2:
                raise np.linalg.LinAlgError(f"singular banded Schur complement (info {which})")
            return self
        ncl = len(self.classes)
        self._D, self._P = [], []
        for cl, (Jqq, Jqk) in zip(self.classes, self._views[:ncl]):
            if cl["ident"].all():
                D, P = None, Jqk
            else:       # np.linalg.solve raises LinAlgError for a singular D
                D = np.eye(Jqq.shape[1]) - a * Jqq
                P = np.linalg.solve(D, Jqk)
            self._D.append(D)
            self._P.append(P)
        vals = self.inner.values        # the reduced tree's buffer: S = I - a X
        for pc, (Jkk, Jkq) in zip(self._pairs, self._views[ncl:]):
            vals[pc["dst"]] = (Jkk + a * (Jkq @ self._P[pc["cc"]][pc["ci"]])).ravel()
        self.inner.factor(a)
        self._a = a
        return self

    def native_factor(self, J, data: tuple) -> tuple | None:
        """For a compiled step loop (``model.jacobian_chain.NativeJacobian``): (the scatter of each
        of ``data``'s value arrays of J's pattern into the tree's buffer, as bound kernels;
        ``factor`` and ``solve`` at C level), valid while the tree's entry map is J's pattern;
        None on the numpy path or before the tree has taken that pattern (``set_jacobian``)."""
        if not self.compiled or self._kernel is None or not self._pattern.same(J):
            return None
        return self._native.get(self._kernel, self._target, self._jbuf, data)

    def native_solve(self) -> tuple | None:
        """``solve`` at C level for a compiled step loop (``model/compiled/native.pxi``), valid
        until the next ``set_jacobian``; None on the numpy path."""
        return self._kernel.native() if self.compiled and self._kernel is not None else None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``(I - a J)^-1 rhs`` with the last factorization."""
        rhs = np.ascontiguousarray(rhs, dtype=float)
        out = np.empty(self.n)
        if self.compiled:
            self._kernel.solve(rhs, out)
            return out
        a, ncl = self._a, len(self.classes)
        us = [rhs[cl["Q"]] if D is None else np.linalg.solve(D, rhs[cl["Q"]][:, :, None])[:, :, 0]
              for cl, D in zip(self.classes, self._D)]
        rk = rhs[self.kstates]
        for pc, (_, Jkq) in zip(self._pairs, self._views[ncl:]):
            t = (Jkq @ us[pc["cc"]][pc["ci"]][:, :, None])[:, :, 0]
            rk += np.bincount(self.classes[pc["rc"]]["kc"][pc["ri"]].ravel(), a * t.ravel(), self.m)
        dk = self.inner.solve(rk)
        out[self.kstates] = dk
        for cl, u, P in zip(self.classes, us, self._P):
            out[cl["Q"]] = u + a * (P @ dk[cl["kc"]][:, :, None])[:, :, 0]
        return out
