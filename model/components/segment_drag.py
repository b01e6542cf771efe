"""Morison drag on the half segments at each node (eq 11-13), for lines and net twines.

Each segment with drag gives a quarter of 1/2 rho C A (the half segment of eq 12) to each of
its ends that is a node, on the velocity of that node relative to the fluid there, split into
tangential (Cdt pi d L) and normal (Cdn d L) parts about the segment's instantaneous axis; a
half segment at a support is carried by the support and not applied. The length L is the
stretched one. Jacobian: exact in a uniform current (the axis and the length depend on both
end positions); the spatial gradient of the wave kinematics is neglected. With a free surface
each half segment's drag is scaled by its node's submerged fraction ``ev.wet``
(``model.components.free_surface``), its stiffness by the same and by F dphi/dz. The compiled
backend computes the force and the blocks in one loop over the half segments
(``model.compiled.drag``); the numpy code here is the reference.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model.compiled import drag as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.free_surface import wet_column
from model.components.morison import cylinder_drag_jacobian, drag_from_coefficients
from model.components.springs import Segments
from model.jacobian_blocks import C_, K_

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class SegmentDrag(ElementGroup):
    """Drag on the half segments at their node ends. ``record_hydro``: also sum the force into
    ``ev.hydro`` (a net's drag output)."""

    name = "segment_drag"
    has_compiled = True

    def __init__(self, seg: Segments, n_nodes: int, rho: float, record_hydro: bool = False) -> None:
        self.seg, self.rho, self.record = seg, rho, record_hydro
        self.ends = [seg.drag & (seg.a < n_nodes), seg.drag & (seg.b < n_nodes)]
        ma, mb = (np.flatnonzero(m) for m in self.ends)
        self.sel = np.concatenate([ma, mb])                        # segment of each end (a, then b)
        self.node = np.concatenate([seg.a[ma], seg.b[mb]])         # node of each end
        self.scatter = (3 * self.node[:, None] + np.arange(3)).ravel()
        self.ends_b, self.ends_a = seg.b[self.sel], seg.a[self.sel]    # both ends of each one's segment
        s = self.sel
        self.ct = 0.25 * rho * seg.Cdt[s] * np.pi * seg.diameter[s]     # x length
        self.cn = 0.25 * rho * seg.Cdn[s] * seg.diameter[s]

    def add_forces(self, ev: Evaluation) -> None:
        if not len(self.sel):
            return
        springs, s, nodes = ev.springs, self.sel, self.node
        if self.compiled:
            kernels.segment_drag_forces(np.ascontiguousarray(ev.uf), ev.vel, nodes, s, springs.length,
                                        springs.tangent, self.ct, self.cn,
                                        _NONE if ev.wet is None else ev.wet, ev.node_force,
                                        ev.hydro if self.record else _NONE2)
            return
        u = np.take(ev.uf, nodes, axis=0) - np.take(ev.vel, nodes, axis=0)
        L = np.take(springs.length, s)
        F = drag_from_coefficients(u, np.take(springs.tangent, s, axis=0), self.ct * L, self.cn * L)
        if ev.wet is not None:
            F *= ev.wet[nodes][:, None]
        Fn = np.bincount(self.scatter, F.ravel(), ev.node_force.size).reshape(-1, 3)
        ev.node_force += Fn
        if self.record:
            ev.hydro += Fn

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """All half segments in one batch: t and L as functions of p_b, so d/dp_a = -d/dp_b
        whichever end the node is."""
        if not len(self.sel):
            return
        sg, springs, blk, s, nodes = self.seg, ev.springs, jc.blocks, self.sel, self.node
        if self.compiled:
            surface = ev.wet is not None

            def make():
                E = len(s)
                out = np.empty((E, 3, 3)), np.empty((E, 3, 3)), np.empty((E, 3, 3)) if surface else _NONE3
                return kernels.SegmentDragBlocks(
                    np.ascontiguousarray(ev.uf), ev.vel, nodes, s, springs.length, springs.tangent,
                    self.ct, self.cn, ev.wet if surface else _NONE, ev.dwet if surface else _NONE,
                    *out), out
            dF_dpb, dFdu, Kw = self.bound_blocks(jc, make)
            if surface:
                blk.add(K_, nodes, nodes, Kw)
        else:
            t_ = springs.tangent[s]
            u = ev.uf[nodes] - ev.vel[nodes]
            dFdu, dFdt, FL = cylinder_drag_jacobian(u, t_, springs.length[s], sg.diameter[s], sg.Cdt[s],
                                                    sg.Cdn[s], self.rho, 0.25)
            L = np.maximum(springs.length[s], 1e-12)
            proj = np.eye(3)[None] - t_[:, :, None] * t_[:, None, :]
            dF_dpb = dFdt @ proj / L[:, None, None] + FL[:, :, None] * t_[:, None, :]
            if ev.wet is not None:          # drag on the wet part only (model.components.free_surface)
                phi = ev.wet[nodes][:, None, None]
                blk.add(K_, nodes, nodes, wet_column(FL * springs.length[s][:, None], ev.dwet[nodes]))
                dF_dpb, dFdu = dF_dpb * phi, dFdu * phi
        for pts, sgn in ((self.ends_b, 1.0), (self.ends_a, -1.0)):
            plain = jc.plain[pts]
            if plain.all():               # nodes and fixed points: no map product
                blk.add(K_, nodes, jc.owner[pts], dF_dpb, sgn)
                continue
            if plain.any():
                blk.add(K_, nodes[plain], jc.owner[pts[plain]], dF_dpb[plain], sgn)
            o = ~plain
            blk.add(K_, nodes[o], jc.owner[pts[o]], dF_dpb[o] @ jc.G[pts[o]], sgn)
            self.steps = None       # a product in numpy: not a compiled step
        blk.add(C_, nodes, nodes, dFdu, -1.0)


# empty arguments of the kernels: no free surface, no drag output
_NONE, _NONE2, _NONE3 = np.empty(0), np.empty((0, 3)), np.empty((0, 3, 3))
