"""Analytic sparse Jacobian of the longline's equations of motion.

Generalised coordinates for the Jacobian are node positions, body centres and small body
rotations dtheta in the body frame (R -> R (I + [dtheta]x)); velocities are node velocities,
body centre velocities and body angular velocities. Every point a force acts on (node, body
attachment point, sock bottom, block) has a position p = G q and velocity map; the generalised
force of a point force F is G^T F (for a body: F and s x R^T F), so the stiffness is
G^T (dF/dp) G plus the geometric term of the rotating arm. The result is expressed in the
solver's state (quaternions) through dtheta = 2 vec(q* ⊗ dq).

Exact for springs (a lift-off block's line on its cap: no stiffness along it), damping, seabed
contact, drag of the line and of the bodies in a uniform current, gravity and the bodies'
rotating mass matrix. Neglected (they only slow Newton's
convergence, never change the solution): spatial gradients of the wave kinematics and of a
sheared current, the fluid-inertia term's rotation, and the Coulomb blocks' sliding law.

Assembly (block collection and patterns in :mod:`model.jacobian_blocks`): the force terms are
batches of small dense blocks between components (node: 3 reduced DOFs, body: 6) collected in
:class:`Blocks`. The index arrays that sum them into one
6x6 block per coupled component pair and scatter those into the result (:class:`Pattern`) are
built once per pattern and reused while it holds: contacts only change values, the pattern
changes when blocks slip. The mass matrix and the quaternion map act on the summed blocks as
batched 3x3 / 3x4 products, not as sparse-matrix products.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from model.forces.drag import cylinder_drag_jacobian
from model.forces.springs import axial_springs_jacobian
from model.jacobian_blocks import (_MAX_PATTERNS, C_, K_, Blocks, Pattern, _qrate_jac, _xi,
                                    csr_from_structure)
from model.rigid import skew


class LonglineJacobian:
    """``jac(t, x)`` for a ``LonglineSystem`` as a CSR matrix (n x n) of the state."""

    def __init__(self, system) -> None:
        self.sys = system
        asm = system.asm
        self.Nn, self.B = asm.n_nodes, asm.bodies.n
        self.Nc = self.Nn + self.B
        # reduced generalised-coordinate layout: node pos (3Nn) | body pos (3B) | body rot (3B)
        self.nr = 3 * self.Nn + 6 * self.B
        self.ndof = np.r_[np.full(self.Nn, 3), np.full(self.B, 6)]
        self._patterns: dict[tuple, Pattern] = {}

    # ---------------------------------------------------------------- layout tables
    def dof_table(self) -> np.ndarray:
        """(components, 6) reduced DOF indices; -1 pads the 3-DOF nodes."""
        if not hasattr(self, "_dof"):
            Nn, B = self.Nn, self.B
            d = -np.ones((Nn + B, 6), np.int64)
            d[:Nn, :3] = np.arange(3 * Nn).reshape(Nn, 3)
            j = np.arange(B)
            d[Nn:, :3] = 3 * Nn + 3 * j[:, None] + np.arange(3)
            d[Nn:, 3:] = 3 * Nn + 3 * B + 3 * j[:, None] + np.arange(3)
            self._dof = d
        return self._dof

    def state_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State indices per component (-1 pads): acceleration rows (Nc,6), q columns (Nc,7:
        position, then quaternion), u columns (Nc,6)."""
        asm, Nn, B = self.sys.asm, self.Nn, self.B
        rows, q, u = -np.ones((self.Nc, 6), np.int64), -np.ones((self.Nc, 7), np.int64), -np.ones((self.Nc, 6), np.int64)
        i3, j3, j4 = 3 * np.arange(Nn)[:, None] + np.arange(3), 3 * np.arange(B)[:, None] + np.arange(3), \
            4 * np.arange(B)[:, None] + np.arange(4)
        rows[:Nn, :3] = u[:Nn, :3] = asm.s_vel.start + i3
        q[:Nn, :3] = asm.s_pos.start + i3
        rows[Nn:, :3] = u[Nn:, :3] = asm.s_vb.start + j3
        rows[Nn:, 3:] = u[Nn:, 3:] = asm.s_omega.start + j3
        q[Nn:, :3], q[Nn:, 3:] = asm.s_rb.start + j3, asm.s_quat.start + j4
        return rows, q, u

    # ---------------------------------------------------------------- point maps
    def _point_maps(self, x, ev):
        """For every point: owner component, position map G (P,3,6) (also the velocity map),
        rotation term of the velocity map Gw (P,3,6), and whether the point is "plain" (a node
        or a fixed point: G = [I 0], Gw = 0, no product needed)."""
        asm, b = self.sys.asm, self.sys.asm.bodies
        Nn, B = self.Nn, self.B
        blk = asm.blocks
        slipped = self.sys.slipped & ~blk.coulomb
        key = slipped.tobytes()
        if getattr(self, "_maps_key", None) != key:       # depends on the slip state only
            P = asm.n_points
            owner = -np.ones(P, np.int64)       # -1: fixed point
            owner[:Nn] = np.arange(Nn)
            owner[asm.P_body:asm.P_body + B] = Nn + np.arange(B)
            G0 = np.zeros((P, 3, 6))
            G0[:Nn, :, :3] = np.eye(3); G0[asm.P_body:asm.P_body + B, :, :3] = np.eye(3)
            pts = blk.point[slipped]           # paper rule: block point follows the node horizontally
            owner[pts] = blk.node[slipped]
            G0[pts, :, :3] = np.diag([1.0, 1.0, 0.0])
            plain = owner < Nn
            plain[pts] = False
            self._maps_key, self._maps = key, (owner, G0, plain)
        owner, G0, plain = self._maps
        G, Gw = G0.copy(), np.zeros_like(G0)
        if B:
            sl = slice(asm.P_body, asm.P_body + B)
            R, omega = ev.R, x[asm.s_omega].reshape(B, 3)
            G[sl, :, 3:] = -R @ skew(b.attach)
            # velocity of the point depends on the rotation too: d(R (w x s))/dtheta
            Gw[sl, :, 3:] = -R @ skew(np.cross(omega, b.attach))
        return owner, G, Gw, plain

    # ---------------------------------------------------------------- force blocks
    def collect(self, t: float, x: np.ndarray, ev=None, general: bool = False):
        """(Blocks of dQ/dq and dQ/du in reduced coordinates, evaluation). ``general``: every
        point through its G maps, no shortcut for plain nodes (reference for the tests)."""
        sysm, asm = self.sys, self.sys.asm
        if ev is None:
            ev = sysm.evaluate(t, x)
        sg, sp = asm.seg, ev.springs
        owner, G, Gw, plain = self._point_maps(x, ev)
        if general:
            plain = np.zeros_like(plain)
        Nn, blk = self.Nn, Blocks()
        # -- springs: dF_a/dp_a = -K, dF_a/dp_b = K, dF_b/dp_a = K, dF_b/dp_b = -K
        Kp, Kv = axial_springs_jacobian(sp, sg.k, sg.c)
        pa, pb = plain[sg.a], plain[sg.b]
        for sel in (pa & pb, pa & ~pb, ~pa & pb, ~pa & ~pb):
            if not sel.any():
                continue
            K, C = Kp[sel], Kv[sel]
            ends = []
            for p in (sg.a[sel], sg.b[sel]):
                if plain[p[0]]:          # G^T M G = M on a plain end
                    ends.append((owner[p], None, K, C))
                else:
                    ends.append((owner[p], np.swapaxes(G[p], 1, 2), K @ G[p] + C @ Gw[p], C @ G[p]))
            for (oi, GiT, _, _), (oj, _, XK, XC), sgn in ((ends[0], ends[0], -1.0), (ends[0], ends[1], 1.0),
                                                            (ends[1], ends[0], 1.0), (ends[1], ends[1], -1.0)):
                blk.add(K_, oi, oj, XK if GiT is None else GiT @ XK, sgn)
                blk.add(C_, oi, oj, XC if GiT is None else GiT @ XC, sgn)
        # -- drag: line halves at node ends, nodal bodies and rigid bodies in one call
        V, pos = x[asm.s_vel].reshape(-1, 3), x[asm.s_pos].reshape(-1, 3)
        rb, vb = x[asm.s_rb].reshape(-1, 3), x[asm.s_vb].reshape(-1, 3)
        uf = sysm.fluid(np.concatenate([pos, rb]), t)[0]
        drag = self._drag_jacobians(ev, pos, V, uf[:Nn], vb, uf[Nn:])
        for end, m, (dFdu, dFdt, FL) in zip((sg.a, sg.b), self._drag_m, drag[:2]):
            if not m.any():
                continue
            nodes, t_ = end[m], sp.tangent[m]
            L = np.maximum(sp.length[m], 1e-12)
            proj = np.eye(3)[None] - t_[:, :, None] * t_[:, None, :]
            # t and L as functions of p_b; d/dp_a = -d/dp_b whichever end the node is
            dF_dpb = dFdt @ proj / L[:, None, None] + FL[:, :, None] * t_[:, None, :]
            for pts, sgn in ((sg.b[m], 1.0), (sg.a[m], -1.0)):
                s_ = plain[pts]
                if s_.any():
                    blk.add(K_, nodes[s_], owner[pts[s_]], dF_dpb[s_], sgn)
                if not s_.all():
                    o = ~s_
                    blk.add(K_, nodes[o], owner[pts[o]], dF_dpb[o] @ G[pts[o]], sgn)
            blk.add(C_, nodes, nodes, dFdu, -1.0)
        if len(asm.nodal.node):
            self._nodal_drag_blocks(pos, *drag[2], blk)
        # -- seabed under nodes (all of them, zero when off: the pattern does not change)
        idx = asm.seabed_nodes
        if len(idx):
            on = -sysm.depth - pos[idx, 2] > 0
            kz = np.where(on, -np.broadcast_to(sysm.k_seabed, on.shape), 0.0)[:, None, None]
            cz = np.where(on, -np.broadcast_to(sysm.c_seabed, on.shape), 0.0)[:, None, None]
            blk.add(K_, idx, idx, kz, 1.0, 2, 2); blk.add(C_, idx, idx, cz, 1.0, 2, 2)
        if self.B:
            self._body_blocks(ev, *drag[3], blk)
        return blk, ev

    def _drag_setup(self) -> None:
        """Constant inputs of the batched drag Jacobian (see ``_drag_jacobians``)."""
        asm = self.sys.asm
        sg, nb, b, Nn = asm.seg, asm.nodal, asm.bodies, self.Nn
        self._drag_m = [sg.drag & (sg.a < Nn), sg.drag & (sg.b < Nn)]
        ma, mb = self._drag_m
        groups = [(sg.a[ma], sg.diameter[ma], sg.Cdt[ma], sg.Cdn[ma], 0.25),
                  (sg.b[mb], sg.diameter[mb], sg.Cdt[mb], sg.Cdn[mb], 0.25),
                  (nb.node, nb.diameter, nb.Cdt, nb.Cdn, 0.5),
                  (np.zeros(0, np.int64), b.diameter, b.Cdt, b.Cdn, 0.5)]
        n = [len(g[1]) for g in groups]
        self._drag_cut = np.r_[0, np.cumsum(n)]
        self._drag_nodes = np.concatenate([g[0] for g in groups[:3]])
        self._drag_const = [np.concatenate([g[k] for g in groups]) for k in (1, 2, 3)] + \
            [np.repeat([g[4] for g in groups], n)]

    def _drag_jacobians(self, ev, pos, V, uf, vb, ufb) -> list:
        """``cylinder_drag_jacobian`` of the line halves at the a and b ends (fraction 1/4),
        of the nodal bodies (1/2, axis parent to node) and of the rigid bodies (1/2, axis e3),
        batched into one call (the per-call overhead dominates at these sizes); spheres:
        isotropic c |u| u drag, c = 1/2 rho Cd pi d^2/4 [kg/m]."""
        asm = self.sys.asm
        sg, sp, nb, b = asm.seg, ev.springs, asm.nodal, asm.bodies
        rho = self.sys.rho
        if not hasattr(self, "_drag_cut"):
            self._drag_setup()
        ma, mb = self._drag_m
        d = pos[nb.node] - pos[nb.parent]
        Ln = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
        axis_n = d / Ln[:, None]
        u = np.concatenate([(uf - V)[self._drag_nodes], ufb - vb])
        axis = np.concatenate([sp.tangent[ma], sp.tangent[mb], axis_n, ev.R[:, :, 2]])
        L = np.concatenate([sp.length[ma], sp.length[mb], nb.length, b.length])
        res = cylinder_drag_jacobian(u, axis, L, *self._drag_const[:3], rho, self._drag_const[3])
        cut = self._drag_cut
        out = [[a[cut[k]:cut[k + 1]] for a in res] for k in range(4)]
        for k, sel in ((2, ~nb.point | nb.sphere), (3, b.sphere)):
            if sel.any():   # c |u| u: d/du = c (|u| I + u u^T/|u|)
                us, dia, Cdn = u[cut[k]:cut[k + 1]][sel], self._drag_const[0][cut[k]:cut[k + 1]][sel], \
                    self._drag_const[2][cut[k]:cut[k + 1]][sel]
                mag = np.maximum(np.linalg.norm(us, axis=1), 1e-12)
                sph = nb.sphere[sel] if k == 2 else np.ones(sel.sum(), bool)
                c = np.where(sph, 0.5 * rho * Cdn * np.pi * dia ** 2 / 4.0,
                             0.5 * rho * Cdn * dia * L[cut[k]:cut[k + 1]][sel])
                out[k][0][sel] = c[:, None, None] * (mag[:, None, None] * np.eye(3)
                                                     + us[:, :, None] * us[:, None, :] / mag[:, None, None])
                out[k][1][sel] = 0.0
        out[2].append((axis_n, Ln))
        return out

    def _nodal_drag_blocks(self, pos, dFdu, dFdt, FL, axis_len, blk: Blocks) -> None:
        """Point rung: cylinder drag about the parent-to-node axis (depends on both positions
        through the axis); lumped rung and spheres: isotropic |u| u drag."""
        nb = self.sys.asm.nodal
        blk.add(C_, nb.node, nb.node, dFdu, -1.0)
        pt = nb.point & ~nb.sphere
        if pt.any():
            axis, L = axis_len
            proj = np.eye(3)[None] - axis[pt][:, :, None] * axis[pt][:, None, :]
            K = dFdt[pt] @ proj / L[pt][:, None, None]          # d axis / d p_node = P / L
            blk.add(K_, nb.node[pt], nb.node[pt], K, 1.0)
            blk.add(K_, nb.node[pt], nb.parent[pt], K, -1.0)

    def _body_blocks(self, ev, dFdu, dFdt, FL, blk: Blocks) -> None:
        sysm, asm = self.sys, self.sys.asm
        b = asm.bodies
        Nn, B = self.Nn, self.B
        R = ev.R
        comp = Nn + np.arange(B)
        Kd = np.zeros((B, 6, 6))
        de3 = np.zeros((B, 3, 3))                  # d e3 / dtheta = -R [e3]x
        de3[:, :, 0], de3[:, :, 1] = -R[:, :, 1], R[:, :, 0]
        Kd[:, :3, 3:] = dFdt @ de3
        # rotating arm: tau = s x R^T F  ->  d/dtheta = [s]x [R^T F]x (F held fixed)
        F_line = ev.point_force[asm.P_body:asm.P_body + B]
        FlB = (np.swapaxes(R, 1, 2) @ F_line[:, :, None])[:, :, 0]
        Kd[:, 3:, 3:] += skew(b.attach) @ skew(FlB)
        # sock bottom touchdown: F_c = k_E max(0, -h) e_z at Q (values only: Kd is dense)
        on = ev.contact > 0
        if on.any():
            kE = sysm.scene.environment.seabed_stiffness
            RB = R[on] @ skew(b.bottom[on])
            GQ = np.zeros((on.sum(), 3, 6)); GQ[:, :, :3] = np.eye(3); GQ[:, :, 3:] = -RB
            ez = np.zeros((on.sum(), 3, 3)); ez[:, 2, 2] = -kE
            Kc = np.swapaxes(GQ, 1, 2) @ ez @ GQ
            Fc = np.zeros((on.sum(), 3)); Fc[:, 2] = ev.contact[on]
            Kc[:, 3:, 3:] += skew(b.bottom[on]) @ skew(np.einsum("bji,bj->bi", R[on], Fc))
            Kd[on] += Kc
        blk.add(K_, comp, comp, Kd); blk.add(C_, comp, comp, dFdu, -1.0)

    # ---------------------------------------------------------------- summed blocks
    def _pattern(self, blk: Blocks) -> Pattern:
        key = blk.key()
        pat = self._patterns.get(key)
        if pat is None:
            if len(self._patterns) >= _MAX_PATTERNS:
                self._patterns.pop(next(iter(self._patterns)))
            pat = self._patterns[key] = Pattern(self, blk)
        return pat

    def _sums(self, t: float, x: np.ndarray, ev=None):
        """(pattern, dQ/dq and dQ/du summed per component pair (U,6,6) each, evaluation)."""
        blk, ev = self.collect(t, x, ev)
        pat = self._pattern(blk)
        w = blk.vector()[pat.vsrc]
        if pat.sign is not None:
            w *= pat.sign
        KC = np.bincount(pat.tgt, w, pat.nsum).reshape(2, pat.U, 6, 6)
        return pat, KC[0], KC[1], ev

    def reduced(self, t: float, x: np.ndarray, ev=None):
        """(dQ/dq, dQ/du): generalised-force Jacobians (nr x nr, CSR) in reduced coordinates."""
        pat, Kb, Cb, ev = self._sums(t, x, ev)
        st = pat.reduced_csr(self)
        return (csr_from_structure(st, Kb.ravel()[st[2]]), csr_from_structure(st, Cb.ravel()[st[2]]),
                ev)

    def _accelerations(self, t: float, x: np.ndarray):
        """(pattern, dacc/dq_red and dacc/du per component pair (U,6,6), evaluation) with
        acc = M^-1 Q, the rotating mass matrix included."""
        sysm, asm = self.sys, self.sys.asm
        pat, Kb, Cb, ev = self._sums(t, x)
        Nn, B = self.Nn, self.B
        scale = np.zeros((self.Nc, 6))          # diagonal of M^-1 (body translations below)
        scale[:Nn, :3] = 1.0 / sysm.node_mass_eff[:, None]
        if not B:
            return pat, scale[pat.ci][:, :, None] * Kb, scale[pat.ci][:, :, None] * Cb, ev
        b, R = asm.bodies, ev.R
        Jinv = 1.0 / b.inertia
        scale[Nn:, 3:] = Jinv
        Dinv = 1.0 / (b.mass[:, None] + b.added)                     # (B,3)
        MinvB = (R * Dinv[:, None, :]) @ np.swapaxes(R, 1, 2)          # R D^-1 R^T
        sc = scale[pat.ci][:, :, None]
        Aq, Au = sc * Kb, sc * Cb
        Mb = MinvB[pat.bi]
        Aq[pat.brow, :3] = Mb @ Kb[pat.brow, :3]
        Au[pat.brow, :3] = Mb @ Cb[pat.brow, :3]
        # d(M^-1 F)/dtheta = R (D^-1 [f_b]x - [D^-1 f_b]x), f_b = R^T F (total force on the body)
        acc = ev.dx[asm.s_vb].reshape(B, 3)
        fb = (np.swapaxes(R, 1, 2) @ acc[:, :, None])[:, :, 0] / Dinv    # R^T M acc = D R^T acc
        Aq[pat.bdiag, :3, 3:] += R @ (Dinv[:, :, None] * skew(fb) - skew(Dinv * fb))
        # gyroscopic: d(-J^-1 w x J w)/dw = -J^-1 ([w]x J - [J w]x)
        w = x[asm.s_omega].reshape(B, 3)
        Au[pat.bdiag, 3:, 3:] += -Jinv[:, :, None] * (skew(w) * b.inertia[:, None, :] - skew(b.inertia * w))
        return pat, Aq, Au, ev

    def acceleration(self, t: float, x: np.ndarray):
        """(dacc/dq_red, dacc/du) (nr x nr, CSR) with acc = M^-1 Q and the evaluation."""
        pat, Aq, Au, ev = self._accelerations(t, x)
        st = pat.reduced_csr(self)
        return (csr_from_structure(st, Aq.ravel()[st[2]]), csr_from_structure(st, Au.ravel()[st[2]]),
                ev)

    def __call__(self, t: float, x: np.ndarray) -> sps.csr_matrix:
        """Jacobian of f in the solver's state (quaternions), CSR (n x n)."""
        asm, B = self.sys.asm, self.B
        pat, Aq, Au, ev = self._accelerations(t, x)
        parts = [Aq.ravel()]
        if B:
            quat = x[asm.s_quat].reshape(B, 4)
            # rotation columns to quaternion columns: dtheta = Xi dq
            parts.append((Aq[pat.bcol, :, 3:] @ _xi(quat)[pat.bj]).ravel())
            parts.append(Au.ravel())
            parts += [M.ravel() for M in _qrate_jac(quat, x[asm.s_omega].reshape(B, 3))]
        else:
            parts.append(Au.ravel())
        parts.append(np.ones(1))
        return csr_from_structure(pat.csr, np.concatenate(parts)[pat.csr[2]])
