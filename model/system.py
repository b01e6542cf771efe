"""The longline's equations of motion in first-order form, ``dx/dt = f(t, x)``.

Formulation: Newton-Euler for every node and body (equivalent to the paper's Kane equations
for the same generalised coordinates). Nodes: m a = F (eq 4-13). Rigid bodies: translation in
the inertial frame, (m I + R A R^T) a = F + (rho V I + R A R^T) a_f (eq 16, 24); rotation in
the body frame, J dw/dt = tau - w x J w (gyroscopic term), orientation as a unit quaternion.
No Python loop over nodes or bodies: every force is evaluated over arrays of elements.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.assembly import Assembly
from model.environment import FluidEnvironment
from model.forces.drag import drag_from_coefficients
from model.forces.springs import SpringState, axial_springs, cap_tension
from model.rigid import cross, matTvec, matvec, norm_rows, quaternion_rate, rotation_matrices
from model.scene.types import Scene


@dataclass
class Evaluation:
    """Everything computed in one right-hand-side evaluation (outputs read from it)."""
    t: float
    dx: np.ndarray
    springs: SpringState
    point_force: np.ndarray      # (P,3) force of all segments on each point [N]
    P: np.ndarray                # (P,3) point positions
    R: np.ndarray                # (B,3,3) body rotation matrices
    contact: np.ndarray          # (B,) sock touchdown reactions [N]


class LonglineSystem(FluidEnvironment):
    """Owns the assembly, the environment and the discrete state (block slip)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.asm = asm = Assembly(scene)
        self._init_fluid(scene)
        self.n = asm.n
        # discrete state: block slipped flags (paper rule), kept outside x
        self.slipped = np.zeros(len(asm.blocks.node), bool)
        # lift-off of slipped "lift" blocks (a force law; off only while the static solve
        # finds the paper-rule equilibrium first, see Simulator.initialize)
        self.lift_enabled = True
        # support-point motion: driven values come from inputs, prescribed from the scene
        self.anchor_pos = np.array([a.position for a in asm.anchors], float)
        self.anchor_vel = np.zeros_like(self.anchor_pos)
        self._anchor_home = self.anchor_pos.copy()
        self._amp = np.array([a.motion_amplitude for a in asm.anchors], float)
        self._omega_m = np.array([2 * np.pi / a.motion_period if a.motion_period > 0 else 0.0
                                  for a in asm.anchors])
        self._prescribed = self._omega_m > 0
        # driven points (FMI inputs) move on with their input velocity during a step
        # (first-order hold from the communication point t_ref), as the vessel does
        self._driven = np.array([a.driven for a in asm.anchors], bool)
        self.driven_ref = (self.anchor_pos.copy(), np.zeros_like(self.anchor_pos), 0.0)
        # constant per-node arrays
        self.node_mass_eff = asm.node_mass + asm.node_added
        self.node_weight = (self.rho * asm.node_volume - asm.node_mass) * self.g
        self.node_fluid_inertia = self.rho * asm.node_volume + asm.node_added
        b = asm.bodies
        self.body_weight = (self.rho * b.volume - b.mass) * self.g
        self.jac_sparsity = coupling_sparsity(self)
        from model.jacobian import LonglineJacobian
        self.jacobian = LonglineJacobian(self)
        env = scene.environment
        kseabed = env.seabed_line_stiffness * asm.node_length[asm.seabed_nodes]
        self.k_seabed = kseabed
        self.c_seabed = 2 * env.seabed_damping_ratio * np.sqrt(kseabed * asm.node_mass[asm.seabed_nodes])
        self._prepare()

    def set_driven(self, i: int, position, velocity, t_ref: float) -> None:
        """Input position [m] and velocity [m/s] of driven support i at time t_ref [s]."""
        p0, v0, _ = self.driven_ref
        p0, v0 = p0.copy(), v0.copy()
        p0[i], v0[i] = position, velocity
        self.driven_ref = (p0, v0, float(t_ref))

    def update_supports(self, t: float) -> None:
        pr = self._prescribed
        if pr.any():
            ph = self._omega_m[pr, None] * t
            self.anchor_pos[pr] = self._anchor_home[pr] + self._amp[pr] * np.sin(ph)
            self.anchor_vel[pr] = self._amp[pr] * self._omega_m[pr, None] * np.cos(ph)
        d = self._driven
        if d.any():
            p0, v0, t0 = self.driven_ref
            self.anchor_pos[d] = p0[d] + v0[d] * (t - t0)
            self.anchor_vel[d] = v0[d]

    # ------------------------------------------------------------------ precomputation
    def _prepare(self) -> None:
        """Index arrays and constant coefficients of f, computed once (f is called ~1e4 times
        per simulated minute: every numpy call saved counts, see benchmarks/README.md)."""
        asm, rho = self.asm, self.rho
        sg, b, nb = asm.seg, asm.bodies, asm.nodal
        Nn, B, npt = asm.n_nodes, b.n, asm.n_points
        ar3 = np.arange(3)
        # scatter of the segment end forces onto the points: one bincount, both ends, 3 comps
        self._sc_idx = np.concatenate([(3 * sg.a[:, None] + ar3).ravel(),
                                       (3 * sg.b[:, None] + ar3).ravel()])
        self._sc_n = 3 * npt
        # half-segment drag at node ends (a ends, then b ends)
        ma = np.flatnonzero(sg.drag & (sg.a < Nn))
        mb = np.flatnonzero(sg.drag & (sg.b < Nn))
        self._dr_seg = np.concatenate([ma, mb])
        self._dr_node = np.concatenate([sg.a[ma], sg.b[mb]])
        self._dr_sc = (3 * self._dr_node[:, None] + ar3).ravel()
        dseg = self._dr_seg
        self._dr_ct = 0.25 * rho * sg.Cdt[dseg] * np.pi * sg.diameter[dseg]    # x length
        self._dr_cn = 0.25 * rho * sg.Cdn[dseg] * sg.diameter[dseg]
        # nodal bodies (point / lumped rungs)
        if len(nb.node):
            self._nb_sc = (3 * nb.node[:, None] + ar3).ravel()
            self._nb_ct = 0.5 * rho * nb.Cdt * np.pi * nb.diameter * nb.length
            self._nb_cn = 0.5 * rho * nb.Cdn * nb.diameter * nb.length
            self._nb_sph = 0.5 * rho * nb.Cdn * np.pi * nb.diameter ** 2 / 4.0
        # rigid bodies
        self._body_sock = np.array([k == "sock" for k in b.kind], bool)
        self._body_inv_m = 1.0 / (b.mass[:, None] + b.added) if B else np.zeros((0, 3))
        self._body_ct = 0.5 * rho * b.Cdt * np.pi * b.diameter * b.length
        self._body_cn = 0.5 * rho * b.Cdn * b.diameter * b.length
        self._body_sph = 0.5 * rho * b.Cdn * np.pi * b.diameter ** 2 / 4.0
        self._body_fi = rho * b.volume[:, None] + b.added if B else np.zeros((0, 3))
        self._any_sphere = bool(b.sphere.any()) if B else False
        self._any_sock = bool(self._body_sock.any())
        self._P = np.empty((npt, 3))
        self._V = np.zeros((npt, 3))
        self._fluid_pts = np.empty((Nn + B, 3))

    # ------------------------------------------------------------------ right-hand side
    def fun(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.evaluate(t, x).dx

    def jac(self, t: float, x: np.ndarray):
        """Analytic sparse Jacobian df/dx (CSC), see ``model.jacobian``."""
        return self.jacobian(t, x)

    def evaluate(self, t: float, x: np.ndarray) -> Evaluation:
        asm = self.asm
        b, sg = asm.bodies, asm.seg
        Nn, B = asm.n_nodes, b.n
        pos = x[asm.s_pos].reshape(Nn, 3)
        vel = x[asm.s_vel].reshape(Nn, 3)
        rb = x[asm.s_rb].reshape(B, 3)
        vb = x[asm.s_vb].reshape(B, 3)
        quat = x[asm.s_quat].reshape(B, 4)
        omega = x[asm.s_omega].reshape(B, 3)
        R = rotation_matrices(quat)
        self.update_supports(t)
        # ---- points: nodes | supports | body attachment points | blocks
        P, V = self._P.copy(), self._V.copy()
        na, pb = asm.P_anchor, asm.P_body
        P[:Nn], V[:Nn] = pos, vel
        P[na:pb], V[na:pb] = self.anchor_pos, self.anchor_vel
        if B:
            P[pb:pb + B] = rb + matvec(R, b.attach)
            V[pb:pb + B] = vb + matvec(R, cross(omega, b.attach))
        if len(asm.blocks.node):
            bp, bv = self._block_points(pos, vel, x)
            P[asm.P_block:], V[asm.P_block:] = bp, bv
        # ---- fluid at nodes and body centres (one call)
        fp = self._fluid_pts
        fp[:Nn], fp[Nn:] = pos, rb
        uf, af = self._fluid(fp, t)
        # ---- axial springs on every segment (eq 7-10)
        sp = axial_springs(P[sg.a], P[sg.b], V[sg.a], V[sg.b], sg.L0, sg.k, sg.c)
        lifting = self.slipped & asm.blocks.lift
        if self.lift_enabled and lifting.any():
            # a slipped block's vertical line cannot hold its node down harder than the block's
            # submerged weight: beyond it the block leaves the seabed (quasi-static lift-off)
            cap_tension(sp, asm.blocks.segment[lifting], asm.blocks.weight[lifting])
        f_a = sp.tension[:, None] * sp.tangent
        Fp = np.bincount(self._sc_idx, np.concatenate([f_a.ravel(), -f_a.ravel()]),
                         self._sc_n).reshape(-1, 3)
        # ---- node forces
        Fn = Fp[:Nn].copy()
        Fn[:, 2] += self.node_weight
        if af is not None:
            Fn += self.node_fluid_inertia[:, None] * af[:Nn]
        self._segment_drag_into(Fn, sp, uf, vel)
        if len(asm.nodal.node):
            self._nodal_body_drag_into(Fn, pos, vel, uf)
        self._seabed_nodes(pos, vel, Fn)
        Fn /= self.node_mass_eff[:, None]
        # ---- rigid bodies
        dx = np.empty_like(x)
        if B:
            dv_b, domega, contact = self._rigid_bodies(Fp[pb:pb + B], R, rb, vb, omega,
                                                       uf[Nn:], None if af is None else af[Nn:])
            dx[asm.s_vb] = dv_b.ravel()
            dx[asm.s_omega] = domega.ravel()
            dx[asm.s_quat] = quaternion_rate(quat, omega).ravel()
        else:
            contact = np.zeros(0)
        dx[asm.s_pos] = x[asm.s_vel]
        dx[asm.s_rb] = x[asm.s_vb]
        dx[asm.s_vel] = Fn.ravel()
        if asm.s_z.stop > asm.s_z.start:
            dx[asm.s_z] = self._coulomb_rate(sp, x)
        return Evaluation(t, dx, sp, Fp, P, R, contact)

    def _segment_drag_into(self, Fn: np.ndarray, sp: SpringState, uf: np.ndarray,
                           vel: np.ndarray) -> None:
        """Eq 11-13: drag on the half segments at each node, on the velocity relative to the
        fluid; added to the node forces Fn (Nn,3)."""
        seg, nodes = self._dr_seg, self._dr_node
        if not len(seg):
            return
        u = np.take(uf, nodes, axis=0) - np.take(vel, nodes, axis=0)
        L = np.take(sp.length, seg)
        F = drag_from_coefficients(u, np.take(sp.tangent, seg, axis=0), self._dr_ct * L,
                                   self._dr_cn * L)
        Fn += np.bincount(self._dr_sc, F.ravel(), Fn.size).reshape(-1, 3)

    def _segment_drag(self, sp: SpringState, uf_n: np.ndarray, vel: np.ndarray, Nn: int) -> np.ndarray:
        out = np.zeros((Nn, 3))
        self._segment_drag_into(out, sp, uf_n, vel)
        return out

    def _nodal_body_drag_into(self, Fn: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                              uf: np.ndarray) -> None:
        """Drag of bodies modelled as point masses (axis from the parent node) or lumped."""
        nb = self.asm.nodal
        u = uf[nb.node] - vel[nb.node]
        axis = pos[nb.node] - pos[nb.parent]
        axis /= np.maximum(norm_rows(axis), 1e-12)[:, None]
        F = drag_from_coefficients(u, axis, self._nb_ct, self._nb_cn)
        umag = norm_rows(u)
        # lumped: no axis; normal drag in every direction (flow across the hanging body)
        iso = (self._nb_cn * umag)[:, None] * u
        F = np.where(nb.point[:, None], F, iso)
        sph = nb.sphere
        if sph.any():
            F[sph] = (self._nb_sph[sph] * umag[sph])[:, None] * u[sph]
        Fn += np.bincount(self._nb_sc, F.ravel(), Fn.size).reshape(-1, 3)

    def _seabed_nodes(self, pos: np.ndarray, vel: np.ndarray, Fn: np.ndarray) -> None:
        """Frictionless penalty seabed under the line nodes (needed for lines lying on the bottom)."""
        idx = self.asm.seabed_nodes
        pen = -self.depth - pos[idx, 2]
        on = pen > 0
        if on.any():
            Fn[idx[on], 2] += self.k_seabed[on] * pen[on] - self.c_seabed[on] * vel[idx[on], 2]

    def _rigid_bodies(self, F_line, R, rb, vb, omega, uf_b, af_b):
        b = self.asm.bodies
        F = F_line.copy()
        F[:, 2] += self.body_weight
        # drag at the centre on the velocity relative to the fluid there (eq 22-23)
        u = uf_b - vb
        F += drag_from_coefficients(u, R[:, :, 2], self._body_ct, self._body_cn) \
            if not self._any_sphere else self._body_drag_mixed(u, R)
        # fluid inertia (eq 24): (rho V I + A) a_f, A in the body frame
        if af_b is not None:
            F += matvec(R, self._body_fi * matTvec(R, af_b))
        # torques in the body frame: attachment line at P, seabed touchdown at Q (eq 19-21)
        tau = cross(b.attach, matTvec(R, F_line))
        contact = np.zeros(len(F))
        if self._any_sock:
            h = rb[:, 2] + matvec(R, b.bottom)[:, 2] + self.depth
            touch = (h < 0) & self._body_sock
            if touch.any():
                contact[touch] = -self.scene.environment.seabed_stiffness * h[touch]
                F[:, 2] += contact
                # body-frame components of the vertical contact force: contact * R[2, :]
                tau += cross(b.bottom, contact[:, None] * R[:, 2, :])
        # translation: M = m I + R A R^T  ->  M^-1 = R diag(1/(m + A_i)) R^T
        dv = matvec(R, matTvec(R, F) * self._body_inv_m)
        J = b.inertia
        domega = (tau - cross(omega, J * omega)) / J
        return dv, domega, contact

    def _body_drag_mixed(self, u, R):
        F = drag_from_coefficients(u, R[:, :, 2], self._body_ct, self._body_cn)
        s = self.asm.bodies.sphere
        us = u[s]
        F[s] = (self._body_sph[s] * norm_rows(us))[:, None] * us
        return F

    # ------------------------------------------------------------------ blocks (eq 14)
    def _block_points(self, pos, vel, x):
        blk = self.asm.blocks
        K = len(blk.node)
        if not K:
            return np.zeros((0, 3)), np.zeros((0, 3))
        bp = blk.home.copy()
        bv = np.zeros((K, 3))
        if self.slipped.any():
            # paper's rule after slip: the line is directed vertically down from the node
            s = self.slipped & ~blk.coulomb
            bp[s, :2] = pos[blk.node[s], :2]
            bv[s, :2] = vel[blk.node[s], :2]
        if blk.coulomb.any():
            bp[blk.coulomb, :2] = x[self.asm.s_z].reshape(-1, 2)
        return bp, bv

    def block_loads(self, sp: SpringState) -> tuple[np.ndarray, np.ndarray]:
        """Horizontal and vertical tension components (K,) of each block line on its block [N]."""
        blk = self.asm.blocks
        T = sp.tension[blk.segment][:, None] * sp.tangent[blk.segment]   # on the node end (a): toward block
        return np.linalg.norm(T[:, :2], axis=1), -T[:, 2]

    def _coulomb_rate(self, sp: SpringState, x: np.ndarray) -> np.ndarray:
        """Regularised Coulomb sliding: the block moves only while T_H exceeds mu (W - T_V)."""
        blk = self.asm.blocks
        co = blk.coulomb
        seg = blk.segment[co]
        f_on_block = -(sp.tension[seg][:, None] * sp.tangent[seg])   # line pulls block toward node
        TH = np.linalg.norm(f_on_block[:, :2], axis=1)
        TV = f_on_block[:, 2]
        cap = blk.friction[co] * np.maximum(blk.weight[co] - TV, 0.0)
        excess = np.maximum(TH - cap, 0.0)
        # slide velocity proportional to the excess: c_s = mu W / v_ref, v_ref = 0.1 m/s
        c_s = np.maximum(blk.friction[co] * blk.weight[co], 1.0) / 0.1
        dirn = f_on_block[:, :2] / np.maximum(TH, 1e-12)[:, None]
        return ((excess / c_s)[:, None] * dirn).ravel()

    def after_step(self, t: float, x: np.ndarray) -> bool:
        """Discrete update: a block slips when T_H + mu T_V >= mu W (eq 14); it stays slipped."""
        blk = self.asm.blocks
        if not len(blk.node) or self.slipped[~blk.coulomb].all():
            return False
        ev = self.evaluate(t, x)
        TH, TV = self.block_loads(ev.springs)
        crit = TH + blk.friction * TV >= blk.friction * blk.weight
        new = crit & ~self.slipped & ~blk.coulomb
        if new.any():
            self.slipped |= new
            return True
        return False

    def project(self, x: np.ndarray) -> np.ndarray:
        """Renormalise the quaternions (the only constraint of the state)."""
        s = self.asm.s_quat
        if s.stop > s.start:
            q = x[s].reshape(-1, 4)
            x = x.copy()
            x[s] = (q / np.linalg.norm(q, axis=1)[:, None]).ravel()
        return x

    def component_name(self, i: int) -> str:
        return self.asm.component_name(i)

    def linear_layout(self) -> dict | None:
        """Block-tree structure of df/dx for ``model.solvers.blocktree.BlockTreeLU``: the main-line
        nodes form a chain (core, position and velocity of each node, coupled to the next node
        only), every rigid body, point-mass body and Coulomb block is a leaf coupled to one node."""
        asm = self.asm
        nm = asm.n_main
        i = np.arange(nm)[:, None]
        ar3 = np.arange(3)
        core = np.concatenate([asm.s_pos.start + 3 * i + ar3, asm.s_vel.start + 3 * i + ar3], 1)
        leaves = []
        b = asm.bodies
        if b.n:
            j = np.arange(b.n)[:, None]
            idx = np.concatenate([asm.s_rb.start + 3 * j + ar3, asm.s_quat.start + 4 * j + np.arange(4),
                                  asm.s_vb.start + 3 * j + ar3, asm.s_omega.start + 3 * j + ar3], 1)
            leaves.append((idx, b.node.copy()))
        nb = asm.nodal
        own = nb.node >= nm
        if own.any():
            k = nb.node[own][:, None]
            leaves.append((np.concatenate([asm.s_pos.start + 3 * k + ar3, asm.s_vel.start + 3 * k + ar3], 1),
                           nb.parent[own].copy()))
        co = np.flatnonzero(asm.blocks.coulomb)
        if len(co):
            m = np.arange(len(co))[:, None]
            leaves.append((asm.s_z.start + 2 * m + np.arange(2), asm.blocks.node[co].copy()))
        return {"core": core, "core_bandwidth": 1, "leaves": leaves}


def coupling_sparsity(system: LonglineSystem):
    """Structural Jacobian pattern of f: components coupled by a segment, a node-body drag axis
    or a block line get dense blocks between all their state entries."""
    import scipy.sparse as sps
    asm = system.asm
    Nn, B = asm.n_nodes, asm.bodies.n
    idx: list[np.ndarray] = []
    for i in range(Nn):
        idx.append(np.r_[asm.s_pos.start + 3 * i: asm.s_pos.start + 3 * i + 3,
                         asm.s_vel.start + 3 * i: asm.s_vel.start + 3 * i + 3])
    for j in range(B):
        idx.append(np.r_[asm.s_rb.start + 3 * j: asm.s_rb.start + 3 * j + 3,
                         asm.s_quat.start + 4 * j: asm.s_quat.start + 4 * j + 4,
                         asm.s_vb.start + 3 * j: asm.s_vb.start + 3 * j + 3,
                         asm.s_omega.start + 3 * j: asm.s_omega.start + 3 * j + 3])
    co = np.nonzero(asm.blocks.coulomb)[0]
    for m, _ in enumerate(co):
        idx.append(np.arange(asm.s_z.start + 2 * m, asm.s_z.start + 2 * m + 2))
    n_comp = len(idx)

    def owner(p: int) -> int | None:
        if p < Nn:
            return p
        if asm.P_body <= p < asm.P_body + B:
            return Nn + p - asm.P_body
        return None

    pairs = {(c, c) for c in range(n_comp)}
    for a, b in zip(asm.seg.a, asm.seg.b):
        oa, ob = owner(int(a)), owner(int(b))
        if oa is not None and ob is not None:
            pairs |= {(oa, ob), (ob, oa)}
    for node, parent in zip(asm.nodal.node, asm.nodal.parent):
        pairs |= {(int(node), int(parent)), (int(parent), int(node))}
    for m, kb in enumerate(co):
        zc, nc = Nn + B + m, int(asm.blocks.node[kb])
        pairs |= {(zc, nc), (nc, zc)}
    rows, cols = [], []
    for r, c in pairs:
        rr, cc = np.meshgrid(idx[r], idx[c], indexing="ij")
        rows.append(rr.ravel()); cols.append(cc.ravel())
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    return sps.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(asm.n, asm.n))
