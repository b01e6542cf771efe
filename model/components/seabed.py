"""Line-seabed contact: a frictionless penalty seabed under the line nodes.

Needed for lines lying on the bottom (the paper's anchor lines touch down). Vertical force
k (-depth - z) - c z' on a node below the seabed, with k = ``seabed_line_stiffness`` [N/m per
m of line] times the node's length of line and c from ``seabed_damping_ratio`` and the node's
mass (critical damping fraction). Compiled kernels: ``model.compiled.drag`` (the numpy code
here is the reference).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import drag as kernels
from model.components.base import ElementGroup, Evaluation
from model.jacobian_blocks import C_, K_

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class SeabedContact(ElementGroup):
    """Penalty contact of nodes ``nodes`` with the seabed at z = -depth."""

    name = "seabed"
    has_compiled = True

    def __init__(self, nodes: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                 depth: float) -> None:
        self.nodes, self.k, self.c, self.depth = nodes, stiffness, damping, depth

    def add_forces(self, ev: Evaluation) -> None:
        idx = self.nodes
        if self.compiled:
            kernels.seabed_forces(ev.pos, ev.vel, idx, self.k, self.c, self.depth, ev.node_force)
            return
        pen = -self.depth - ev.pos[idx, 2]
        on = pen > 0
        if on.any():
            ev.node_force[idx[on], 2] += self.k[on] * pen[on] - self.c[on] * ev.vel[idx[on], 2]

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """On every node (zero when off the seabed: the pattern does not change)."""
        idx = self.nodes
        if not len(idx):
            return
        if self.compiled:
            def make():
                out = np.empty((len(idx), 1, 1)), np.empty((len(idx), 1, 1))
                return kernels.SeabedBlocks(ev.pos, idx, self.k, self.c, self.depth, *out), out
            kz, cz = self.bound_blocks(jc, make)
        else:
            on = -self.depth - ev.pos[idx, 2] > 0
            kz = np.where(on, -self.k, 0.0)[:, None, None]
            cz = np.where(on, -self.c, 0.0)[:, None, None]
        jc.blocks.add(K_, idx, idx, kz, 1.0, 2, 2)
        jc.blocks.add(C_, idx, idx, cz, 1.0, 2, 2)
