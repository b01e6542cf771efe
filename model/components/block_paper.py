"""The paper's block rule (eq 14): a block holds until its line pulls T_H + mu T_V >= mu W.

Before slip the block is a fixed point on the seabed. Once slipped it stays slipped (a
discrete state, updated after each accepted step) and its line is directed vertically down
from the node: the block point follows the node horizontally, so the line then carries only
vertical load and holds the node down (with no upper limit; see ``block_lift``).

Compiled kernel: ``model.compiled.bodies.paper_place`` (the numpy code here is its reference).
"""
from __future__ import annotations

import numpy as np

from model.compiled import bodies as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.blocks import BlockSet


class PaperBlocks(ElementGroup):
    """Blocks ``idx`` of ``blocks`` under the paper's rule."""

    name = "paper"
    has_compiled = True

    def __init__(self, blocks: BlockSet, idx: np.ndarray, depth: float) -> None:
        self.blocks, self.idx, self.depth = blocks, np.asarray(idx, np.int64), depth
        self.pts = np.ascontiguousarray(blocks.point[self.idx], np.int64)
        # views of the set's arrays (never copies: the kernel reads what the set holds)
        #: the arguments of ``PaperKernels`` (also the one-kernel f's, ``model.line_kernel``)
        self.kernel_args = (self.idx, self.pts, blocks.node, blocks.home)
        self.kernels = kernels.PaperKernels(*self.kernel_args) if kernels is not None else None

    def place_points(self, ev: Evaluation) -> None:
        blk, i = self.blocks, self.idx
        if self.compiled:
            self.kernels.place(blk.slipped.view(np.uint8), ev.pos, ev.vel, ev.P, ev.V)
            return
        bp = blk.home[i].copy()
        bv = np.zeros((len(i), 3))
        s = blk.slipped[i]
        if s.any():
            nodes = blk.node[i[s]]
            bp[s, :2] = ev.pos[nodes, :2]
            bv[s, :2] = ev.vel[nodes, :2]
        ev.P[self.pts], ev.V[self.pts] = bp, bv

    def may_change(self) -> bool:
        return not self.blocks.slipped[self.idx].all()

    def after_step(self, ev: Evaluation) -> bool:
        """A block slips when T_H + mu T_V >= mu W (eq 14); it stays slipped."""
        blk, i = self.blocks, self.idx
        TH, TV = blk.loads(ev.springs)
        crit = TH[i] + blk.friction[i] * TV[i] >= blk.friction[i] * blk.weight[i]
        new = crit & ~blk.slipped[i]
        if new.any():
            blk.slipped[i[new]] = True
            return True
        return False

    def own_points(self, owner: np.ndarray, G0: np.ndarray, plain: np.ndarray) -> None:
        """A slipped block point follows its node horizontally: p = diag(1, 1, 0) p_node."""
        blk = self.blocks
        s = self.idx[blk.slipped[self.idx]]
        pts = blk.point[s]
        owner[pts] = blk.node[s]
        G0[pts, :, :3] = np.diag([1.0, 1.0, 0.0])
        plain[pts] = False

    def pattern_key(self) -> bytes:
        return self.blocks.slipped[self.idx].tobytes()

    def jacobian_steps(self) -> list:
        return []           # no Jacobian blocks

    def discrete_state(self) -> dict[str, np.ndarray]:
        return {f"{self.name}.slipped": self.blocks.slipped[self.idx].copy()}

    def set_discrete_state(self, state: dict[str, np.ndarray]) -> None:
        self.blocks.slipped[self.idx] = state[f"{self.name}.slipped"]
