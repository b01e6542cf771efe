"""Block law "coulomb": a block that slides on the seabed with regularised Coulomb friction.

Each block has a first-order state, its horizontal position z (2,) [m]; it moves only while
the line's horizontal pull T_H exceeds mu (W - T_V), with a slide velocity proportional to the
excess: dz/dt = (T_H - mu (W - T_V))+ / c_s along the pull, c_s = mu W / v_ref with v_ref =
0.1 m/s (a regularisation: a stiff but finite sliding resistance instead of a set-valued
law). The sliding law is left out of the analytic Jacobian (Newton converges without it).
"""
from __future__ import annotations

import numpy as np

from model.components.base import ElementGroup, Evaluation
from model.components.blocks import BlockSet


class CoulombBlocks(ElementGroup):
    """Blocks ``idx`` of ``blocks`` sliding by Coulomb friction; state slice ``s_z``."""

    name = "coulomb"

    def __init__(self, blocks: BlockSet, idx: np.ndarray, s_z: slice, depth: float,
                 component0: int) -> None:
        self.blocks, self.idx, self.s_z, self.depth = blocks, np.asarray(idx, np.int64), s_z, depth
        self.pts = blocks.point[self.idx]
        self.component0 = component0          # first slider component (Jacobian sparsity)
        self.c_s = np.maximum(blocks.friction[self.idx] * blocks.weight[self.idx], 1.0) / 0.1
        #: the arguments of the one-kernel f's sliders (``LineRhs.set_coulomb``, model.line_kernel)
        self.kernel_args = (self.idx, np.ascontiguousarray(self.pts, np.int64), blocks.home, blocks.segment,
                            blocks.friction, blocks.weight, self.c_s, s_z.start)

    def initial_state(self) -> np.ndarray:
        return self.blocks.home[self.idx, :2].ravel()

    def positions(self, x: np.ndarray) -> np.ndarray:
        """(K, 2) horizontal block positions [m]."""
        return x[self.s_z].reshape(-1, 2)

    def place_points(self, ev: Evaluation) -> None:
        bp = self.blocks.home[self.idx].copy()
        bp[:, :2] = self.positions(ev.x)
        ev.P[self.pts], ev.V[self.pts] = bp, 0.0

    def add_rates(self, ev: Evaluation) -> None:
        blk, i, springs = self.blocks, self.idx, ev.springs
        seg = blk.segment[i]
        f_on_block = -(springs.tension[seg][:, None] * springs.tangent[seg])   # line pulls block toward node
        TH = np.linalg.norm(f_on_block[:, :2], axis=1)
        TV = f_on_block[:, 2]
        cap = blk.friction[i] * np.maximum(blk.weight[i] - TV, 0.0)
        excess = np.maximum(TH - cap, 0.0)
        dirn = f_on_block[:, :2] / np.maximum(TH, 1e-12)[:, None]
        ev.dx[self.s_z] = ((excess / self.c_s)[:, None] * dirn).ravel()

    def couplings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(self.component0 + np.arange(len(self.idx)), self.blocks.node[self.idx])]

    def jacobian_steps(self) -> list:
        return []           # no Jacobian blocks (the sliding law is neglected there)

    def tree_leaves(self) -> list[tuple[np.ndarray, np.ndarray]]:
        m = np.arange(len(self.idx))[:, None]
        return [(self.s_z.start + 2 * m + np.arange(2), self.blocks.node[self.idx].copy())]

    def moved(self, x: np.ndarray) -> np.ndarray:
        """(K,) bool: the block has slid more than 1 mm from home."""
        return np.linalg.norm(self.positions(x) - self.blocks.home[self.idx, :2], axis=1) > 1e-3
