"""Block law "lift": the paper's rule, and a slipped block lifts off the seabed.

A slipped block's vertical line cannot hold its node down harder than the block's submerged
weight W: beyond it the block leaves the seabed, and the line's tension is held at W
(quasi-static lift-off: the block's inertia, drag and position once lifted are neglected).
The cap acts on the segment tensions (``model.components.springs.cap_tension``) before they
are applied; a capped line's Jacobian keeps only its turning term. ``enabled`` is switched off
while the static solver finds the paper-rule equilibrium first (``model.equilibrium``).
"""
from __future__ import annotations

import numpy as np

from model.components.block_paper import PaperBlocks
from model.components.blocks import BlockSet
from model.components.springs import SpringState, cap_tension


class LiftBlocks(PaperBlocks):
    """Blocks ``idx`` under the paper's rule with lift-off once slipped."""

    name = "lift"

    def __init__(self, blocks: BlockSet, idx: np.ndarray, depth: float) -> None:
        super().__init__(blocks, idx, depth)
        # one flag in an array: the one-kernel f reads it at each evaluation (model.line_kernel)
        self.enabled_flag = np.ones(1, np.uint8)
        #: the arguments of the one-kernel f's lift-off (``LineRhs.set_lift``)
        self.lift_args = (self.idx, blocks.segment, blocks.weight, self.enabled_flag)

    @property
    def enabled(self) -> bool:
        """Lift-off acts (off while the static solver finds the paper-rule equilibrium)."""
        return bool(self.enabled_flag[0])

    @enabled.setter
    def enabled(self, on: bool) -> None:
        self.enabled_flag[0] = bool(on)

    def cap(self, springs: SpringState) -> None:
        blk = self.blocks
        lifting = self.idx[blk.slipped[self.idx]]
        if self.enabled and len(lifting):
            cap_tension(springs, blk.segment[lifting], blk.weight[lifting])
