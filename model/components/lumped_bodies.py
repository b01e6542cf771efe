"""Buoys and socks lumped into their main-line node (body rung "lumped").

The body's mass, volume and normal added mass are added to the node (``model.longline.build``);
this group adds its drag there with no axis: a sphere 1/2 rho Cd pi d^2/4 |u| u, a cylinder
its normal drag Cdn d L |u| u in every direction (the flow across a hanging body). With a free
surface the drag is scaled by the node's submerged fraction ``ev.wet``
(``model.components.free_surface``).

Compiled kernels: ``model.compiled.bodies`` (the numpy code here is their reference).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import bodies as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.free_surface import wet_column
from model.components.node_bodies import NodeBodyData
from model.components.point_bodies import isotropic_drag_jacobian
from model.jacobian_blocks import C_, K_
from model.rigid import norm_rows

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class LumpedBodies(ElementGroup):
    """Isotropic drag of the bodies lumped into main-line nodes."""

    name = "lumped"
    has_compiled = True

    def __init__(self, data: NodeBodyData, rho: float) -> None:
        self.data = data
        self.scatter = (3 * data.node[:, None] + np.arange(3)).ravel()
        self.c = np.where(data.sphere, 0.5 * rho * data.Cdn * np.pi * data.diameter ** 2 / 4.0,
                          0.5 * rho * data.Cdn * data.diameter * data.length)

    def drag(self, u: np.ndarray) -> np.ndarray:
        """Isotropic drag (B,3) [N] c |u| u of the whole bodies in relative flow u [m/s]."""
        return (self.c * norm_rows(u))[:, None] * u

    def add_forces(self, ev: Evaluation) -> None:
        nb = self.data
        if self.compiled:
            kernels.lumped_forces(np.ascontiguousarray(ev.vel), ev.uf, nb.node, self.c,
                                  ev.wet if ev.wet is not None else np.empty(0), ev.node_force)
            return
        u = ev.uf[nb.node] - ev.vel[nb.node]
        F = self.drag(u)
        if ev.wet is not None:
            F *= ev.wet[nb.node][:, None]
        ev.node_force += np.bincount(self.scatter, F.ravel(), ev.node_force.size).reshape(-1, 3)

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        nb = self.data
        if self.compiled:
            wet, B = ev.wet is not None, len(nb.node)
            dFdu = np.empty((B, 3, 3))
            Kwet = np.empty((B, 3, 3)) if wet else np.empty((0, 3, 3))
            kernels.lumped_blocks(np.ascontiguousarray(ev.vel), ev.uf, nb.node, self.c,
                                  ev.wet if wet else np.empty(0), ev.dwet if wet else np.empty(0),
                                  dFdu, Kwet)
            if wet:
                jc.blocks.add(K_, nb.node, nb.node, Kwet)
            jc.blocks.add(C_, nb.node, nb.node, dFdu, -1.0)
            return
        u = ev.uf[nb.node] - ev.vel[nb.node]
        dFdu = isotropic_drag_jacobian(u, self.c)
        if ev.wet is not None:
            jc.blocks.add(K_, nb.node, nb.node, wet_column(self.drag(u), ev.dwet[nb.node]))
            dFdu = dFdu * ev.wet[nb.node][:, None, None]
        jc.blocks.add(C_, nb.node, nb.node, dFdu, -1.0)
