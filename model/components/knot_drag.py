"""Net knots as small spheres in the flow (part of the net's "morison" hydrodynamics).

Drag 1/2 rho Cd (pi d^2/4) |u| u on each knot, d the knot's diameter times the grouping
factor G (a model knot stands for G x G real knots; its drag diameter G d keeps the area per
mesh), on the knot's velocity relative to the fluid. The twines' drag is the line's
(``model.components.segment_drag``). Compiled kernels: ``model.compiled.drag`` (the numpy
code here is the reference).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import drag as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.free_surface import wet_column
from model.components.morison import sphere_drag
from model.components.point_bodies import isotropic_drag_jacobian
from model.jacobian_blocks import C_, K_

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class KnotDrag(ElementGroup):
    """Sphere drag on nodes 0..N-1 with drag diameter ``diameter`` [m] and ``Cd``."""

    name = "knot_drag"
    has_compiled = True

    def __init__(self, n_nodes: int, diameter: float, Cd: float, rho: float) -> None:
        self.N, self.rho = n_nodes, rho
        self.d, self.Cd = np.full(n_nodes, diameter), np.full(n_nodes, Cd)
        self.c = 0.5 * rho * self.Cd * np.pi * self.d ** 2 / 4.0
        self.nodes = np.arange(n_nodes)

    def add_forces(self, ev: Evaluation) -> None:
        if self.compiled:
            kernels.knot_drag_forces(np.ascontiguousarray(ev.uf), ev.vel, self.c,
                                     _NONE if ev.wet is None else ev.wet, ev.node_force, ev.hydro)
            return
        F = sphere_drag(ev.uf[:self.N] - ev.vel, self.d, self.Cd, self.rho)
        if ev.wet is not None:          # free surface: the wet part of each knot
            F *= ev.wet[:, None]
        ev.node_force += F
        ev.hydro += F

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        nodes = self.nodes
        if self.compiled:
            surface = ev.wet is not None

            def make():
                out = np.empty((self.N, 3, 3)), np.empty((self.N, 3, 3)) if surface else _NONE3
                return kernels.KnotDragBlocks(np.ascontiguousarray(ev.uf), ev.vel, self.c,
                                              ev.wet if surface else _NONE,
                                              ev.dwet if surface else _NONE, *out), out
            dFdu, Kw = self.bound_blocks(jc, make)
            if surface:
                jc.blocks.add(K_, nodes, nodes, Kw)
            jc.blocks.add(C_, nodes, nodes, dFdu, -1.0)
            return
        u = ev.uf[:self.N] - ev.vel
        dFdu = isotropic_drag_jacobian(u, self.c)
        if ev.wet is not None:
            jc.blocks.add(K_, nodes, nodes, wet_column(sphere_drag(u, self.d, self.Cd, self.rho), ev.dwet))
            dFdu = dFdu * ev.wet[:, None, None]
        jc.blocks.add(C_, nodes, nodes, dFdu, -1.0)


# empty arguments of the kernels: no free surface
_NONE, _NONE3 = np.empty(0), np.empty((0, 3, 3))
