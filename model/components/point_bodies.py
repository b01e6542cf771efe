"""Buoys and socks as point masses (body rung "point"): a 3-DOF node on the attachment line.

The body's mass, volume and normal added mass sit on its own node (``model.longline.build``);
this group adds its Morison drag there: a cylinder about the axis from the parent main-line
node to the body's node (tangential Cdt pi d L, normal Cdn d L, fraction 1/2 as eq 23), a
sphere isotropic (1/2 rho Cd pi d^2/4 |u| u). Jacobian: exact in a uniform current, the axis
depending on both nodes. With a free surface the drag is scaled by the node's submerged
fraction ``ev.wet`` (``model.components.free_surface``).

Compiled kernels: ``model.compiled.bodies`` (the numpy code here is their reference).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import bodies as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.free_surface import wet_column
from model.components.morison import cylinder_drag_jacobian, drag_from_coefficients
from model.components.node_bodies import NodeBodyData
from model.jacobian_blocks import C_, K_
from model.rigid import norm_rows

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext
    from model.layout import Layout


def isotropic_drag_jacobian(u: np.ndarray, c: np.ndarray) -> np.ndarray:
    """d(c |u| u)/du = c (|u| I + u u^T/|u|), (S,3,3)."""
    mag = np.maximum(np.linalg.norm(u, axis=1), 1e-12)
    return c[:, None, None] * (mag[:, None, None] * np.eye(3) + u[:, :, None] * u[:, None, :] / mag[:, None, None])


class PointBodies(ElementGroup):
    """Drag of the point-mass bodies on their own nodes."""

    name = "point"
    has_compiled = True

    def __init__(self, data: NodeBodyData, rho: float, layout: "Layout") -> None:
        self.data, self.rho, self.layout = data, rho, layout
        self.scatter = (3 * data.node[:, None] + np.arange(3)).ravel()
        self.ct = 0.5 * rho * data.Cdt * np.pi * data.diameter * data.length
        self.cn = 0.5 * rho * data.Cdn * data.diameter * data.length
        self.c_sphere = 0.5 * rho * data.Cdn * np.pi * data.diameter ** 2 / 4.0
        self.cylinder = ~data.sphere
        self.sphere_u8 = np.ascontiguousarray(data.sphere, np.uint8)
        self.no_values = np.empty(0)        # "no free surface" kernel input
        #: the arguments of ``PointKernels`` (also the one-kernel f's, ``model.line_kernel``)
        self.kernel_args = (data.node, data.parent, self.ct, self.cn, self.c_sphere, self.sphere_u8)
        self.kernels = kernels.PointKernels(*self.kernel_args) if kernels is not None else None

    def _axis(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nb = self.data
        d = pos[nb.node] - pos[nb.parent]
        L = np.maximum(norm_rows(d), 1e-12)
        return d / L[:, None], L

    def drag(self, u: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """Drag (B,3) [N] of the whole bodies in relative flow u [m/s] about their axes."""
        F = drag_from_coefficients(u, axis, self.ct, self.cn)
        sph = self.data.sphere
        if sph.any():
            F[sph] = (self.c_sphere[sph] * norm_rows(u[sph]))[:, None] * u[sph]
        return F

    def add_forces(self, ev: Evaluation) -> None:
        nb = self.data
        if self.compiled:
            # ev.pos, ev.vel: C-contiguous views of the System's contiguous x
            self.kernels.forces(ev.pos, ev.vel, ev.uf, ev.wet if ev.wet is not None else self.no_values,
                                ev.node_force)
            return
        u = ev.uf[nb.node] - ev.vel[nb.node]
        F = self.drag(u, self._axis(ev.pos)[0])
        if ev.wet is not None:
            F *= ev.wet[nb.node][:, None]
        ev.node_force += np.bincount(self.scatter, F.ravel(), ev.node_force.size).reshape(-1, 3)

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        nb = self.data
        if self.compiled:
            self._add_jacobian_compiled(ev, jc)
            return
        u = ev.uf[nb.node] - ev.vel[nb.node]
        axis, L = self._axis(ev.pos)
        dFdu, dFdt, _ = cylinder_drag_jacobian(u, axis, nb.length, nb.diameter, nb.Cdt, nb.Cdn,
                                               self.rho, 0.5)
        sph = nb.sphere
        if sph.any():
            dFdu[sph] = isotropic_drag_jacobian(u[sph], self.c_sphere[sph])
        if ev.wet is not None:
            jc.blocks.add(K_, nb.node, nb.node, wet_column(self.drag(u, axis), ev.dwet[nb.node]))
            phi = ev.wet[nb.node][:, None, None]
            dFdu, dFdt = dFdu * phi, dFdt * phi
        jc.blocks.add(C_, nb.node, nb.node, dFdu, -1.0)
        cyl = self.cylinder
        if cyl.any():
            proj = np.eye(3)[None] - axis[cyl][:, :, None] * axis[cyl][:, None, :]
            K = dFdt[cyl] @ proj / L[cyl][:, None, None]          # d axis / d p_node = P / L
            jc.blocks.add(K_, nb.node[cyl], nb.node[cyl], K, 1.0)
            jc.blocks.add(K_, nb.node[cyl], nb.parent[cyl], K, -1.0)

    def _add_jacobian_compiled(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """The blocks of :meth:`add_jacobian` from ``model.compiled.bodies.PointBlocks``."""
        nb, B = self.data, len(self.data.node)
        wet = ev.wet is not None

        def make():
            out = np.empty((B, 3, 3)), np.empty((B, 3, 3)), np.empty((B, 3, 3)) if wet else np.empty((0, 3, 3))
            return kernels.PointBlocks(np.ascontiguousarray(ev.pos), np.ascontiguousarray(ev.vel), ev.uf,
                                       nb.node, nb.parent, self.ct, self.cn, self.c_sphere, self.sphere_u8,
                                       ev.wet if wet else np.empty(0), ev.dwet if wet else np.empty(0),
                                       *out), out
        dFdu, K, Kwet = self.bound_blocks(jc, make)
        if wet:
            jc.blocks.add(K_, nb.node, nb.node, Kwet)
        jc.blocks.add(C_, nb.node, nb.node, dFdu, -1.0)
        cyl = self.cylinder
        if cyl.any():
            node, parent = nb.node, nb.parent
            if not cyl.all():
                K, node, parent = K[cyl], node[cyl], parent[cyl]
                self.steps = None       # a copy of some rows: not the kernel's array
            jc.blocks.add(K_, node, node, K, 1.0)
            jc.blocks.add(K_, node, parent, K, -1.0)

    def couplings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(self.data.node, self.data.parent)]

    def tree_leaves(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each point body's node (position and velocity) hangs off its parent node."""
        k = self.data.node[:, None]
        ar3, lay = np.arange(3), self.layout
        return [(np.concatenate([lay.s_pos.start + 3 * k + ar3, lay.s_vel.start + 3 * k + ar3], 1),
                 self.data.parent.copy())]
