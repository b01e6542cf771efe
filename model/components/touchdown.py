"""Sock touchdown: the free end Q of a rigid sock pressed onto the seabed (paper §3).

A frictionless penalty contact, F_c = k_E max(0, -h) e_z at Q with h the height of Q above
the seabed and k_E the scene's ``environment.seabed_stiffness`` [N/m]; it acts on the body's
centre and, through the arm Q, as a torque (body frame). Added between the rigid bodies' own
forces and their accelerations (``model.components.rigid_bodies``).

Compiled kernels: ``model.compiled.bodies`` (the numpy code here is their reference).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import bodies as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.rigid_bodies import RigidBodies
from model.jacobian_blocks import K_
from model.rigid import cross, matvec, skew

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class SockTouchdown(ElementGroup):
    """Seabed contact of the rigid socks' free ends."""

    name = "touchdown"
    has_compiled = True

    def __init__(self, bodies: RigidBodies, stiffness: float, depth: float) -> None:
        self.bodies, self.kE, self.depth = bodies, stiffness, depth
        self.sock = np.array([k == "sock" for k in bodies.data.kind], bool)
        self.any_sock = bool(self.sock.any())
        self.sock_u8 = self.sock.astype(np.uint8)
        self.socks = np.flatnonzero(self.sock)
        #: the arguments of ``TouchdownKernels`` (also the one-kernel f's, ``model.line_kernel``)
        self.kernel_args = (bodies.data.bottom, self.sock_u8, stiffness, depth)
        self.kernels = kernels.TouchdownKernels(*self.kernel_args) if kernels is not None else None

    def add_forces(self, ev: Evaluation) -> None:
        b = self.bodies
        if self.compiled:
            ev.contact = np.empty(b.B)
            self.kernels.forces(ev.R, b.centres(ev.x), ev.contact, ev.body_force, ev.body_torque)
            return
        contact = np.zeros(b.B)
        if self.any_sock:
            R = ev.R
            h = b.centres(ev.x)[:, 2] + matvec(R, b.data.bottom)[:, 2] + self.depth
            touch = (h < 0) & self.sock
            if touch.any():
                contact[touch] = -self.kE * h[touch]
                ev.body_force[:, 2] += contact
                # body-frame components of the vertical contact force: contact * R[2, :]
                ev.body_torque += cross(b.data.bottom, contact[:, None] * R[:, 2, :])
        ev.contact = contact

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """F_c = k_E max(0, -h) e_z at Q: G_Q^T (-k_E e_z e_z^T) G_Q and the arm's rotation
        term, on every sock (zero off the seabed, so the pattern does not change)."""
        b = self.bodies
        if not self.any_sock:
            return
        B, R, bottom = b.B, ev.R, b.data.bottom
        socks = self.socks
        if self.compiled:
            def make():
                K = np.empty((len(socks), 6, 6))
                return kernels.TouchdownBlocks(R, bottom, ev.contact, socks, self.kE, K), K
            K = self.bound_blocks(jc, make)
            jc.blocks.add(K_, b.component0 + socks, b.component0 + socks, K)
            return
        on = ev.contact > 0
        Kc = np.zeros((B, 6, 6))
        if on.any():
            RB = R[on] @ skew(bottom[on])
            GQ = np.zeros((on.sum(), 3, 6)); GQ[:, :, :3] = np.eye(3); GQ[:, :, 3:] = -RB
            ez = np.zeros((on.sum(), 3, 3)); ez[:, 2, 2] = -self.kE
            K = np.swapaxes(GQ, 1, 2) @ ez @ GQ
            Fc = np.zeros((on.sum(), 3)); Fc[:, 2] = ev.contact[on]
            K[:, 3:, 3:] += skew(bottom[on]) @ skew(np.einsum("bji,bj->bi", R[on], Fc))
            Kc[on] = K
        jc.blocks.add(K_, b.component0 + socks, b.component0 + socks, Kc[socks])
