"""Analytic sparse Jacobian of the net's equations of motion (the longline's force Jacobians).

Built from ``model.forces.springs.axial_springs_jacobian`` and
``model.forces.drag.cylinder_drag_jacobian``, as ``model.jacobian`` does for the longline, in the
net's state [knot positions | knot velocities]. Exact for springs (taut side at L = L0: a
tension-only segment exactly at its length contributes nothing, which is what lets Newton land
on a hanging net whose transverse lines sit exactly at their unstretched length), damping,
Morison twine drag and knot drag in a uniform current, and gravity. Neglected, as for the
longline (they slow Newton, never change the solution): spatial gradients of the wave
kinematics and of a sheared current. The screen model's panel force enters through its
velocity derivative only (panel normals and areas held fixed), so for ``hydrodynamics =
"screen"`` ``NetSystem.jac`` uses a coloured finite-difference Jacobian instead.

Assembly (the technique of ``model.jacobian``): the force terms are batches of 3x3 blocks
between knots. A net has no discrete state, so the sparsity pattern is fixed per scene: the
knot pairs coupled by a segment (screen model: by a panel) and the diagonal. The index arrays
that sum all blocks into one 3x3 block per pair and place those into the CSR matrices are built
once in ``__init__``; an evaluation is a gather, one ``np.bincount``, a row scaling by 1/m and a
gather into the stored CSR order. Blocks of slack segments are stored as explicit zeros.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from model.forces.drag import cylinder_drag_jacobian
from model.forces.springs import axial_springs_jacobian
from model.jacobian_blocks import C_, K_, csr_from_structure, csr_structure
from model.net.screen import loland_drag_poly, loland_lift_poly

class NetJacobian:
    """``acceleration(t, x) -> (dacc/dq, dacc/du, ev)`` (3N x 3N CSR) and ``__call__``
    (6N x 6N CSR): acc = F / (m + m_a) per knot, F in N, q in m, u in m/s."""

    def __init__(self, system) -> None:
        self.sys = system
        self.N = N = system.N
        self.nr = 3 * N
        sg = system.asm.seg
        # ---- knot pairs of the pattern (both orders) and the diagonal
        pi, pj = [np.arange(N)], [np.arange(N)]
        for a, b in self._couplings():
            pi += [a, b]; pj += [b, a]
        pi, pj = np.concatenate(pi), np.concatenate(pj)
        ok = (pi < N) & (pj < N)
        self._keys = keys = np.unique(pi[ok] * N + pj[ok])
        self.U = U = len(keys)
        self.ci, self.cj = keys // N, keys % N
        # ---- block sources, in the order _values concatenates them: (kind, i, j, sign, array)
        S, E = len(sg.a), len(system._end_seg)
        kn, s = system._end_knot, system._end_seg
        srcs = [(K_, sg.a, sg.a, -1.0, 0), (K_, sg.a, sg.b, 1.0, 0),      # Kp (S)
                (K_, sg.b, sg.a, 1.0, 0), (K_, sg.b, sg.b, -1.0, 0),
                (C_, sg.a, sg.a, -1.0, 1), (C_, sg.a, sg.b, 1.0, 1),      # Kv (S)
                (C_, sg.b, sg.a, 1.0, 1), (C_, sg.b, sg.b, -1.0, 1)]
        sizes = [S, S]
        if system.screen:
            c = system._cells
            srcs += [(C_, c[i], c[j], 1.0, 2) for i in range(4) for j in range(4)]
            sizes.append(c.shape[1])
        else:
            srcs += [(K_, kn, sg.b[s], 1.0, 2), (K_, kn, sg.a[s], -1.0, 2),  # drag dF/dp_b (E)
                     (C_, kn, kn, -1.0, 3)]                                   # drag dF/du (E)
            sizes += [E, E]
            if system._has_knot_drag:
                srcs.append((C_, np.arange(N), np.arange(N), -1.0, 4))       # knot drag (N)
                sizes.append(N)
        off = np.r_[0, np.cumsum(9 * np.asarray(sizes))]
        T, V, G = [], [], []
        rc = np.arange(9)
        for kind, i, j, sign, arr in srcs:
            m = (i < N) & (j < N)
            p = np.searchsorted(keys, i[m] * N + j[m])
            e = np.flatnonzero(m)
            T.append(((kind * U + p)[:, None] * 9 + rc).ravel())
            V.append((off[arr] + e[:, None] * 9 + rc).ravel())
            G.append(np.full(9 * len(e), sign))
        tgt = np.concatenate(T)
        order = np.argsort(tgt, kind="stable")        # ordered targets: cache-friendly sums
        self._tgt, self._vsrc = tgt[order], np.concatenate(V)[order]
        self._sign = np.concatenate(G)[order]
        self._nsum = 2 * U * 9
        self._inv_m = (1.0 / system.node_mass_eff)[self.ci][:, None]     # row scale per pair
        # ---- CSR structures: reduced (3N x 3N) and the state's (6N x 6N)
        p, r, c_ = (g.ravel() for g in np.indices((U, 3, 3)))
        Ir, Jr, Sr = 3 * self.ci[p] + r, 3 * self.cj[p] + c_, (p * 3 + r) * 3 + c_
        self._reduced = csr_structure(Ir, Jr, Sr, self.nr)
        n3 = self.nr
        I = np.concatenate([np.arange(n3), n3 + Ir, n3 + Ir])
        J = np.concatenate([n3 + np.arange(n3), Jr, n3 + Jr])
        Ssrc = np.concatenate([np.full(n3, 2 * U * 9), Sr, U * 9 + Sr])   # last source: the 1
        self._state = csr_structure(I, J, Ssrc, 2 * n3)

    def _couplings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Point pairs whose knots' forces depend on each other: segment ends (screen: every
        two corners of a panel)."""
        sg = self.sys.asm.seg
        pairs = [(sg.a, sg.b)]
        if self.sys.screen:
            c = self.sys._cells
            pairs += [(c[i], c[j]) for i in range(4) for j in range(i + 1, 4)]
        return pairs

    def _values(self, t: float, x: np.ndarray, ev) -> list[np.ndarray]:
        """The block arrays (each (·, 3, 3)) in the order of the sources of ``__init__``."""
        sysm, asm, N = self.sys, self.sys.asm, self.N
        sg, sp = asm.seg, ev.springs
        # -- springs: F_a = T t; dF_a/dp_b = Kp, dF_a/dp_a = -Kp, F_b = -F_a
        Kp, Kv = axial_springs_jacobian(sp, sg.k, sg.c)
        out = [Kp, Kv]
        if sysm.screen:
            out.append(self._screen_velocity(ev, t))
            return out
        u = ev.uf - ev.V[:N]
        s, kn = sysm._end_seg, sysm._end_knot
        t_ = sp.tangent[s]
        dFdu, dFdt, FL = cylinder_drag_jacobian(u[kn], t_, sp.length[s], sg.diameter[s], sg.Cdt[s],
                                                sg.Cdn[s], sysm.rho, 0.25)
        L = np.maximum(sp.length[s], 1e-12)
        proj = np.eye(3)[None] - t_[:, :, None] * t_[:, None, :]
        # t and L as functions of p_b; d/dp_a = -d/dp_b whichever end the knot is
        out += [dFdt @ proj / L[:, None, None] + FL[:, :, None] * t_[:, None, :], dFdu]
        if sysm._has_knot_drag:   # c |u| u: d/du = c (|u| I + u u^T / |u|)
            mag = np.maximum(np.sqrt(np.einsum("ij,ij->i", u, u)), 1e-12)
            c = 0.5 * sysm.rho * sysm._knot_cd * np.pi * sysm._knot_d ** 2 / 4.0
            out.append(c[:, None, None] * (mag[:, None, None] * np.eye(3)
                                           + u[:, :, None] * u[:, None, :] / mag[:, None, None]))
        return out

    def _screen_velocity(self, ev, t: float) -> np.ndarray:
        """(cells, 3, 3) d(corner's force share)/d(corner velocity), the same for all 16 corner
        pairs of a panel; normals and areas held fixed."""
        sysm = self.sys
        c = sysm._cells
        P = ev.P
        nrm = np.cross(P[c[3]] - P[c[0]], P[c[2]] - P[c[1]])
        two_area = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
        n = nrm / np.maximum(two_area, 1e-300)[:, None]
        # relative velocity of the panel, as in NetSystem._screen
        V = ev.V
        uf_all = ev.uf
        u = 0.25 * sum(uf_all[c[i]] - V[c[i]] for i in range(4))
        q = 0.5 * sysm.rho * 0.5 * two_area
        Pp, Lp = loland_drag_poly(sysm.solidity), loland_lift_poly(sysm.solidity)
        um = np.maximum(np.sqrt(np.einsum("ij,ij->i", u, u)), 1e-12)
        uh = u / um[:, None]
        cc = np.einsum("ij,ij->i", n, u)
        I3 = np.eye(3)[None]

        def outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return a[:, :, None] * b[:, None, :]

        dD = 0.04 * (um[:, None, None] * I3 + outer(u, uh)) \
            + Pp * (np.abs(cc)[:, None, None] * I3 + np.sign(cc)[:, None, None] * outer(u, n))
        # lift 2L (c|u| n - c^2 u/|u|)
        dLft = 2 * Lp * (outer(n, um[:, None] * n + cc[:, None] * uh)
                         - (cc ** 2 / um)[:, None, None] * I3
                         - outer(u, 2 * cc[:, None] * n / um[:, None] - (cc ** 2 / um ** 2)[:, None] * uh))
        dF = q[:, None, None] * (dD + dLft)          # dF_cell/du_cell
        return -(0.25 * 0.25) * dF                   # share 1/4 of F, u = mean of 4 corners

    def _sums(self, t: float, x: np.ndarray):
        """(dacc/dq and dacc/du per knot pair (U, 9) each, evaluation)."""
        ev = self.sys.evaluate(t, x)
        v = np.concatenate([M.ravel() for M in self._values(t, x, ev)])
        KC = np.bincount(self._tgt, v[self._vsrc] * self._sign, self._nsum).reshape(2, self.U, 9)
        KC *= self._inv_m[None]
        return KC, ev

    def acceleration(self, t: float, x: np.ndarray):
        """(dacc/dq [1/s^2], dacc/du [1/s], ev): 3N x 3N CSR each, sharing one structure."""
        KC, ev = self._sums(t, x)
        src = self._reduced[2]
        return (csr_from_structure(self._reduced, KC[0].ravel()[src]),
                csr_from_structure(self._reduced, KC[1].ravel()[src]), ev)

    def __call__(self, t: float, x: np.ndarray) -> sps.csr_matrix:
        """df/dx (6N x 6N, CSR): [[0, I], [dacc/dq, dacc/du]]."""
        KC, _ = self._sums(t, x)
        return csr_from_structure(self._state, np.append(KC.ravel(), 1.0)[self._state[2]])
