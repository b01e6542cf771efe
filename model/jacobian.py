"""Analytic sparse Jacobian of a System: the element groups' blocks, summed and scaled.

Generalised coordinates for the Jacobian are node positions, body centres and small body
rotations dtheta in the body frame (R -> R (I + [dtheta]x)); velocities are node velocities,
body centre velocities and body angular velocities. Every point a force acts on (node, body
attachment point, sock bottom, block) has a position p = G q and velocity map; the generalised
force of a point force F is G^T F (for a body: F and s x R^T F), so the stiffness is
G^T (dF/dp) G plus the geometric term of the rotating arm. The result is expressed in the
solver's state (quaternions) through dtheta = 2 vec(q* ⊗ dq).

Each element group adds the blocks of its own force (``add_jacobian`` next to its
``add_forces``); this module owns what they share: the point maps, the block collector, the
mass matrix (nodes here, rigid bodies' rotating mass matrix in
:mod:`model.components.rigid_bodies`) and the change to quaternion columns. The groups state
what their blocks neglect (spatial gradients of the wave kinematics and of a sheared current,
the fluid-inertia term's rotation, the Coulomb blocks' sliding law); neglected terms only slow
Newton's convergence, never change the solution.

Assembly (block collection and patterns in :mod:`model.jacobian_blocks`): the force terms are
batches of small dense blocks between components (node: 3 reduced DOFs, body: 6) collected in
:class:`Blocks`. The index arrays that sum them into one w x w block per coupled component pair
(w = 6 with rigid bodies, 3 without) and scatter those into the result (:class:`Pattern`) are
built once per pattern and reused while it holds: contacts only change values, the pattern
changes when blocks slip. With ``solver.backend = "compiled"`` the block sums, the rigid
bodies' M^-1 (``RigidBodies.body_rows``, in place) and the CSR data of df/dx run in
:mod:`model.compiled.assembly` in one buffer per pattern (the nodes' 1/m is applied row by
row in the final gather; the CSR matrix is built from the pattern's checked template, sharing
its read-only structure); the numpy code is their reference. On a scene with the one-kernel
f, the evaluation a Jacobian reads is that f's, as read-only views of its buffers, not copies
(an f there first where they do not hold the state: sdirk refreshes J at the Newton iterate it
has just evaluated, so they mostly do); else :meth:`model.system.System.evaluation_view`.

The groups bind their compiled kernels to those buffers and to block arrays they keep
(``JacobianContext.bound``, ``ElementGroup.bound_blocks``), and the next Jacobian is one
compiled call (:class:`model.jacobian_chain.StepChainPlan`): the point maps', the groups', the
pair sums', the body rows' and the quaternion columns' kernels run in order from C
(``model.compiled.assembly.StepChain``), then the CSR gather; sdirk's compiled steps take all of
it, the gather included, without Python (:meth:`Jacobian.current_chain`). It is made again when the discrete
state or the one-kernel f changes. A group whose blocks need its Python (a numpy
product, a free surface's wet fractions) gives no steps (``jacobian_steps`` None), and so does
a scene whose node masses change with the state: those assemble through the groups every time.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sps

from model import compiled
from model.components.base import Evaluation
from model.jacobian_blocks import MAX_PATTERNS, Blocks, JacobianContext, Pattern, csr_from_structure
from model.jacobian_chain import StepChainPlan
from model.line_kernel import kernel_evaluation
from model.rigid import qrate_jacobian, xi_matrix


class Jacobian:
    """``jac(t, x)`` for a :class:`model.system.System` as a CSR matrix (n x n) of the state."""

    def __init__(self, system: Any) -> None:   # a model.system.System
        self.sys = system
        lay = system.layout
        self.Nn, self.B = lay.n_nodes, lay.n_bodies
        self.Nc = self.Nn + self.B
        self.w = 6 if self.B else 3               # block width per component
        # reduced generalised-coordinate layout: node pos (3Nn) | body pos (3B) | body rot (3B)
        self.nr = 3 * self.Nn + 6 * self.B
        self.ndof = np.r_[np.full(self.Nn, 3), np.full(self.B, 6)]
        self._patterns: dict[tuple, Pattern] = {}
        self._maps_key: bytes | None = None
        self._row_scale_cache: tuple | None = None
        self._dof = self._dof_table()
        self._state_maps = self._maps_of_state()
        #: the compiled block sums, body accelerations and CSR gather, else numpy
        self.compiled = system.backend == "compiled" and compiled.assembly is not None
        #: the Jacobian as one compiled call, where the scene allows (:meth:`_chain_of`)
        self.chain: StepChainPlan | None = None
        #: Jacobians made by that one call / through the groups' Python (``__call__``)
        self.n_chained = self.n_assembled = 0

    # ---------------------------------------------------------------- layout tables
    def _dof_table(self) -> np.ndarray:
        """(components, w) reduced DOF indices; -1 pads the 3-DOF nodes."""
        Nn, B = self.Nn, self.B
        d = -np.ones((Nn + B, self.w), np.int64)
        d[:Nn, :3] = np.arange(3 * Nn).reshape(Nn, 3)
        if B:
            j = np.arange(B)
            d[Nn:, :3] = 3 * Nn + 3 * j[:, None] + np.arange(3)
            d[Nn:, 3:] = 3 * Nn + 3 * B + 3 * j[:, None] + np.arange(3)
        return d

    def dof_table(self) -> np.ndarray:
        return self._dof

    def _maps_of_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lay, Nn, B, w = self.sys.layout, self.Nn, self.B, self.w
        rows, q, u = -np.ones((self.Nc, w), np.int64), -np.ones((self.Nc, w + 1), np.int64), \
            -np.ones((self.Nc, w), np.int64)
        i3, j3, j4 = 3 * np.arange(Nn)[:, None] + np.arange(3), 3 * np.arange(B)[:, None] + np.arange(3), \
            4 * np.arange(B)[:, None] + np.arange(4)
        rows[:Nn, :3] = u[:Nn, :3] = lay.s_vel.start + i3
        q[:Nn, :3] = lay.s_pos.start + i3
        if B:
            rows[Nn:, :3] = u[Nn:, :3] = lay.s_vb.start + j3
            rows[Nn:, 3:] = u[Nn:, 3:] = lay.s_omega.start + j3
            q[Nn:, :3], q[Nn:, 3:] = lay.s_rb.start + j3, lay.s_quat.start + j4
        return rows, q, u

    def state_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State indices per component (-1 pads): acceleration rows (Nc,w), q columns (Nc,w+1:
        position, then quaternion), u columns (Nc,w)."""
        return self._state_maps

    # ---------------------------------------------------------------- point maps
    def _point_maps(self, ev: Evaluation, key: bytes | None = None, bound: Any = None) -> JacobianContext:
        """The point maps at ``ev``; ``bound`` (``JacobianContext.bound``): in the maps kept for
        this discrete state, which the groups' bound kernels read (else new arrays)."""
        sysm = self.sys
        if key is None:
            key = sysm.discrete_key()
        if self._maps_key != key:       # point ownership depends on the discrete state only
            P, Nn = sysm.n_points, self.Nn
            owner = -np.ones(P, np.int64)       # -1: fixed point
            owner[:Nn] = np.arange(Nn)
            G0 = np.zeros((P, 3, self.w))
            G0[:Nn, :, :3] = np.eye(3)
            plain = np.ones(P, bool)
            for g in sysm.groups:
                g.own_points(owner, G0, plain)
            # the state-dependent entries (move_point_maps) are rewritten at every call
            self._maps_key, self._maps = key, (owner, G0, plain, G0.copy(), np.zeros_like(G0))
        owner, G0, plain, G, Gw = self._maps
        if bound is None:
            G, Gw = G0.copy(), np.zeros_like(G0)
        for g in sysm.groups:
            g.move_point_maps(ev, G, Gw, bound)
        return JacobianContext(owner, G, Gw, plain, Blocks(key), bound)

    def _evaluation(self, t: float, x: np.ndarray) -> tuple[Evaluation, Any]:
        """(the evaluation at (t [s], x) a Jacobian reads, the one-kernel f whose buffers its
        arrays are, or None): those buffers, after a new f there unless they hold (t, x)
        already (the solver's latest f is often at this very state; an evaluation the System
        kept there would save that f, but its copies are not the buffers the groups' kernels
        and the chain stay bound to); without the one-kernel f, ``System.evaluation_view``."""
        sysm = self.sys
        rhs = sysm.compiled_rhs() if self.compiled else None
        if rhs is None:
            return sysm.evaluation_view(t, x), None
        x = np.ascontiguousarray(x, dtype=float)
        if not rhs.holds(t, x):
            rhs.fun(t, x)
        return kernel_evaluation(rhs, t, x, sysm.layout, sysm.node_mass_eff, copy=False), rhs

    def collect(self, t: float, x: np.ndarray, ev: Evaluation | None = None,
                general: bool = False) -> tuple[Blocks, Evaluation]:
        """(Blocks of dQ/dq and dQ/du in reduced coordinates, evaluation). ``general``: every
        point through its G maps, no shortcut for plain nodes (reference for the tests).
        Without ``ev``, on a scene with the one-kernel f, the block arrays are the groups' bound
        ones: valid until the next Jacobian (copy them to keep them)."""
        return self._collect(t, x, ev, general)[:2]

    def _collect(self, t: float, x: np.ndarray, ev: Evaluation | None = None,
                 general: bool = False) -> tuple[Blocks, Evaluation, Any]:
        bound = None
        if ev is None:
            ev, bound = self._evaluation(t, x)
        if general:
            bound = None
        jc = self._point_maps(ev, self.sys.discrete_key(), bound)
        if general:
            jc.plain = np.zeros_like(jc.plain)
        for g in self.sys.groups:
            g.add_jacobian(ev, jc)
        return jc.blocks, ev, bound

    # ---------------------------------------------------------------- summed blocks
    def _pattern(self, blk: Blocks) -> Pattern:
        # a group's blocks (how many, between which components) depend on the discrete state
        # only (model.components.base), so that state identifies the pattern; the block layout
        # is compared, not hashed (a list compare), without reading every component index
        pat = self._patterns.get(blk.discrete_key)
        if pat is None or pat.meta != blk.meta:
            if pat is None and len(self._patterns) >= MAX_PATTERNS:
                self._patterns.pop(next(iter(self._patterns)))
            pat = self._patterns[blk.discrete_key] = Pattern(self, blk)
        return pat

    def _sums(self, t: float, x: np.ndarray, ev: Evaluation | None = None):
        """(pattern, dQ/dq and dQ/du summed per component pair (U,w,w) each, evaluation).
        Compiled: views of the pattern's buffer ``work``, valid until the next call."""
        return self._sums_of(t, x, ev)[:4]

    def _sums_of(self, t: float, x: np.ndarray, ev: Evaluation | None = None):
        """``_sums`` and the Blocks and bound f (``_collect``) they came from."""
        blk, ev, bound = self._collect(t, x, ev)
        pat = self._pattern(blk)
        w = self.w
        if self.compiled:
            KC = pat.work[:pat.nsum]
            pat.sums(blk.values, KC)
        else:
            v = blk.vector()[pat.vsrc]
            if pat.sign is not None:
                v *= pat.sign
            KC = np.bincount(pat.tgt, v, pat.nsum)
        KC = KC.reshape(2, pat.U, w, w)
        return pat, KC[0], KC[1], ev, blk, bound

    def reduced(self, t: float, x: np.ndarray, ev: Evaluation | None = None):
        """(dQ/dq, dQ/du): generalised-force Jacobians (nr x nr, CSR) in reduced coordinates."""
        pat, Kb, Cb, ev = self._sums(t, x, ev)
        st = pat.reduced_csr(self)
        return (csr_from_structure(st, Kb.ravel()[st[2]]), csr_from_structure(st, Cb.ravel()[st[2]]),
                ev)

    def _accelerations(self, t: float, x: np.ndarray):
        """(pattern, dacc/dq_red and dacc/du per component pair (U,w,w), evaluation) with
        acc = M^-1 Q, the rotating mass matrix included."""
        return self._accelerations_of(*self._sums(t, x))

    def _accelerations_of(self, pat: Pattern, Kb: np.ndarray, Cb: np.ndarray, ev: Evaluation):
        sysm = self.sys
        if not self.B and ev.mass is sysm.node_mass_eff and ev.node_mass_inv is None:
            # constant node masses: a row scale by 1/m per pair, cached, in place
            inv = pat.row_scale
            if inv is None:
                inv = pat.row_scale = (1.0 / sysm.node_mass_eff)[pat.ci][:, None, None]
            Kb *= inv
            Cb *= inv
            return pat, Kb, Cb, ev
        scale = np.zeros((self.Nc, self.w))     # diagonal of M^-1 (body translations: rigid)
        scale[:self.Nn, :3] = 1.0 / ev.mass[:, None]     # this state's (wet added mass)
        if not self.B:
            Aq, Au = scale[pat.ci][:, :, None] * Kb, scale[pat.ci][:, :, None] * Cb
        else:       # the bodies' rotating mass matrix (compiled under the compiled backend)
            Aq, Au = sysm.rigid.accelerations(ev, pat, Kb, Cb, scale)
        if ev.node_mass_inv is not None:       # split line added mass: 3x3 M^-1 per node
            rows = np.flatnonzero(pat.ci < self.Nn)
            Minv = ev.node_mass_inv[pat.ci[rows]]
            Aq[rows, :3] = Minv @ Kb[rows, :3]
            Au[rows, :3] = Minv @ Cb[rows, :3]
        return pat, Aq, Au, ev

    def _row_scale(self, ev: Evaluation) -> np.ndarray:
        """(n,) scale of each row of df/dx in the compiled assembly: 1/m [1/kg] on the node
        velocity rows, 1 elsewhere (cached while the node masses are the constant ones)."""
        cached = self._row_scale_cache
        if cached is not None and cached[0] is ev.mass:
            return cached[1]
        lay = self.sys.layout
        rs = np.ones(lay.n)
        rs[lay.s_vel] = np.repeat(1.0 / ev.mass, 3)
        if ev.mass is self.sys.node_mass_eff:
            self._row_scale_cache = (ev.mass, rs)
        return rs

    def acceleration(self, t: float, x: np.ndarray):
        """(dacc/dq_red, dacc/du) (nr x nr, CSR) with acc = M^-1 Q and the evaluation."""
        pat, Aq, Au, ev = self._accelerations(t, x)
        st = pat.reduced_csr(self)
        return (csr_from_structure(st, Aq.ravel()[st[2]]), csr_from_structure(st, Au.ravel()[st[2]]),
                ev)

    def __call__(self, t: float, x: np.ndarray) -> sps.csr_matrix:
        """Jacobian of f in the solver's state (quaternions), CSR (n x n)."""
        lay, B = self.sys.layout, self.B
        if self.compiled:
            return self._compiled_call(t, x)
        pat, Aq, Au, ev = self._accelerations(t, x)
        parts = [Aq.ravel(), Au.ravel()]
        if B:
            quat = x[lay.s_quat].reshape(B, 4)
            # rotation columns to quaternion columns: dtheta = Xi dq
            parts.append((Aq[pat.bcol, :, 3:] @ xi_matrix(quat)[pat.bj]).ravel())
            parts += [M.ravel() for M in qrate_jacobian(quat, x[lay.s_omega].reshape(B, 3))]
        parts.append(np.ones(1))
        return csr_from_structure(pat.csr, np.concatenate(parts)[pat.csr[2]])

    def _compiled_call(self, t: float, x: np.ndarray) -> sps.csr_matrix:
        """``__call__`` on the compiled kernels, in the pattern's buffer ``work`` ([sums of
        dQ/dq | of dQ/du | quaternion columns | Om | Qm | 1]): the body rows made accelerations
        in place, the node rows' 1/m applied in the final gather, row by row. Where the scene
        allows, all of it but the gather is one compiled call (``chain``), bound by the call
        before through the groups to the one-kernel f's buffers."""
        sysm, B, ch = self.sys, self.B, self.chain
        lay = sysm.layout
        x = np.ascontiguousarray(x, dtype=float)        # (a strided state: its copy)
        if ch is not None and ch.rhs is sysm.compiled_rhs() and ch.key == sysm.discrete_key():
            if not ch.rhs.holds(t, x):
                ch.rhs.fun(t, x)        # the f there, as ``_evaluation`` makes it
            if ch.rhs.holds(t, x):
                ch.chain()
                self.n_chained += 1
                return self._gather(ch.pattern, ch.row_scale)
        self.n_assembled += 1
        pat, Kb, Cb, ev, blk, bound = self._sums_of(t, x)
        if bound is not None:       # bound before the sums are made accelerations in place
            self.chain = self._chain_of(pat, Kb, Cb, ev, blk, bound)
        if ev.node_mass_inv is None:
            if B:
                self.sys.rigid.body_rows(ev, pat, Kb, Cb)
            rs = self._row_scale(ev)
        else:           # split line added mass: a 3x3 M^-1 per node (numpy)
            _, Aq, Au, _ = self._accelerations_of(pat, Kb, Cb, ev)
            Kb[...], Cb[...] = Aq, Au
            rs = np.ones(lay.n)
        if B:
            quat = np.ascontiguousarray(x[lay.s_quat]).reshape(B, 4)
            omega = np.ascontiguousarray(x[lay.s_omega]).reshape(B, 3)
            compiled.assembly.quaternion_terms(Kb, quat, omega, pat.bcol, pat.bj,
                                               pat.work[pat.nsum:])
        return self._gather(pat, rs)

    def current_chain(self) -> StepChainPlan | None:
        """The chain if it holds for the System's present kernel f and discrete state, else None
        (the next ``__call__`` makes one, where the scene allows): what a compiled step loop
        binds its :class:`model.jacobian_chain.NativeJacobian` to."""
        sysm, ch = self.sys, self.chain
        if ch is None or ch.rhs is not sysm.compiled_rhs() or ch.key != sysm.discrete_key():
            return None
        return ch

    @staticmethod
    def _gather(pat: Pattern, rs: np.ndarray) -> sps.csr_matrix:
        indices, indptr, src = pat.csr[:3]
        data = np.empty(len(src))
        compiled.assembly.row_gather(pat.work, rs, indptr, src, data)
        return csr_from_structure(pat.csr, data)

    def _chain_of(self, pat: Pattern, Kb: np.ndarray, Cb: np.ndarray, ev: Evaluation, blk: Blocks,
                  rhs: Any) -> StepChainPlan | None:
        """The Jacobian just made, as one compiled call bound to the one-kernel f ``rhs``'s
        buffers, or None where it cannot be: a group's blocks need its Python (its
        ``jacobian_steps`` None), a block array was copied, the node masses change with the
        state (a free surface's wet added mass: the row scale) or are split."""
        sysm, B = self.sys, self.B
        if ev.node_mass_inv is not None or ev.mass is not sysm.node_mass_eff or pat.sums is None \
                or blk.copied or (B and ev.body_mass is not None):
            return None
        steps: list = []
        for g in sysm.groups:
            steps += g.point_map_steps()
        for g in sysm.groups:
            s = g.jacobian_steps()
            if s is None:
                return None
            steps += s
        steps.append(pat.sums.bind(blk.values, pat.work[:pat.nsum]))
        if B:
            lay = sysm.layout
            steps.append(sysm.rigid.body_rows_kernel(ev, pat, Kb, Cb))
            steps.append(compiled.assembly.QuaternionTerms(
                Kb, ev.x[lay.s_quat].reshape(B, 4), ev.x[lay.s_omega].reshape(B, 3), pat.bcol, pat.bj,
                pat.work[pat.nsum:]))
        return StepChainPlan(rhs, blk.discrete_key, pat, compiled.assembly.StepChain(steps),
                             self._row_scale(ev))
