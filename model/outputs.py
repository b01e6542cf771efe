"""Output quantities read off one evaluation: anchor forces, positions, sock axes and clearance."""
from __future__ import annotations

import math
import weakref

import numpy as np

from model.components.block_coulomb import CoulombBlocks

from model.components.base import Evaluation
from model.system import System
from model.variables import OutputValues, output_index


# names and gather indices of the body outputs, per system (its bodies do not change)
_LAYOUTS: "weakref.WeakKeyDictionary[System, tuple]" = weakref.WeakKeyDictionary()


class _BodyTables:
    """The per-system constants of :func:`body_arrays` (its bodies do not change): kinds and
    node numbers in output order, and the point-mass / lumped bodies' index arrays."""

    def __init__(self, system: System) -> None:
        st = system.structure
        b, nb = st.builder.bodies, st.nodal
        kinds, ks = [], []
        if b.n:
            kinds.append(np.asarray(b.kind)); ks.append(np.asarray(b.node) + 1)
        self.nodal = len(nb.node) > 0
        if self.nodal:
            self.node = np.asarray(nb.node)
            self.parent = np.asarray(nb.parent)
            self.half = 0.5 * np.asarray(nb.length)
            self.point = np.asarray(nb.point)[:, None]
            down = np.where(np.asarray(nb.kind) == "sock", -1.0, 1.0)
            self.hanging = np.column_stack([np.zeros_like(down), np.zeros_like(down), down])
            self.reach = (np.asarray(nb.line_length) + self.half)[:, None]
            kinds.append(np.asarray(nb.kind)); ks.append(self.parent + 1)
        self.any = bool(kinds)
        if self.any:
            self.kinds, self.ks = np.concatenate(kinds), np.concatenate(ks).astype(int)
        self.n_rigid = b.n
        if b.n:
            self.bottom = np.asarray(b.bottom, float)
        #: (B, 8) [centre, axis, clearance, tilt] of every body, rewritten by each body_rows
        self.rows = np.zeros((len(self.ks) if self.any else 0, 8))


_TABLES: "weakref.WeakKeyDictionary[System, _BodyTables]" = weakref.WeakKeyDictionary()


def body_arrays(system: System, x: np.ndarray, ev: Evaluation):
    """Every body (rigid first, then point-mass / lumped) as arrays: kinds (B,), node numbers
    k (B,), centres (B, 3) [m], unit axes (B, 3) from the attachment end toward the free end
    (down for a hanging sock) and bottom heights above the seabed (B,) [m]."""
    tab = _tables(system)
    if not tab.any:
        return np.zeros(0, str), np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    rows = body_rows(system, x, ev).copy()
    return tab.kinds, tab.ks, rows[:, :3], rows[:, 3:6], rows[:, 6]


def _tables(system: System) -> _BodyTables:
    tab = _TABLES.get(system)
    if tab is None:
        tab = _TABLES[system] = _BodyTables(system)
    return tab


def body_rows(system: System, x: np.ndarray, ev: Evaluation) -> np.ndarray:
    """(B, 8) per body, in :func:`body_arrays`'s order: centre [m], axis, bottom height above
    the seabed [m] and tilt from the vertical [deg]; one buffer per system, rewritten by each
    call (read it before the next)."""
    tab = _tables(system)
    rows, Br = tab.rows, tab.n_rigid
    if Br:
        rb = x[system.layout.s_rb].reshape(-1, 3)
        rows[:Br, :3] = rb
        rows[:Br, 3:6] = ev.R[:, :, 2]
        # bottom height: the centre's plus the third row of R times the body-frame bottom
        rows[:Br, 6] = rb[:, 2] + np.einsum("bj,bj->b", ev.R[:, 2, :], tab.bottom) + system.depth
    if tab.nodal:
        pos = x[system.layout.s_pos].reshape(-1, 3)
        d = pos[tab.node] - pos[tab.parent]
        ax = np.where(tab.point, d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None], tab.hanging)
        # point mass: at its own node; lumped: hangs straight from its node
        c = np.where(tab.point, pos[tab.node], pos[tab.parent] + ax * tab.reach)
        rows[Br:, :3], rows[Br:, 3:6] = c, ax
        rows[Br:, 6] = c[:, 2] + tab.half * ax[:, 2] + system.depth
    np.degrees(np.arccos(np.clip(-rows[:, 5], -1.0, 1.0)), out=rows[:, 7])
    return rows


def body_frames(system: System, x: np.ndarray, ev: Evaluation) -> dict[tuple[str, int], tuple]:
    """(kind, node number k) -> (centre (3,), axis (3,), bottom height above seabed) for every body
    (see :func:`body_arrays`)."""
    kinds, ks, cs, axs, cl = body_arrays(system, x, ev)
    return {(str(kinds[j]), int(ks[j])): (cs[j], axs[j], float(cl[j])) for j in range(len(ks))}


def support_half_weights(system: System, x: np.ndarray) -> np.ndarray:
    """Submerged weight [N] of the half main-line segment next to each support (A_0, A_{n+1}).

    Zero where the neighbouring node rests on the seabed: that half segment then lies on the
    seabed, not on the support.
    """
    c = _constants(system)
    z = x[system.layout.s_pos][3 * c.half_nodes + 2]
    return np.where(z <= -system.depth, 0.0, c.half_weights)


def compute_outputs(system: System, x: np.ndarray, t: float) -> OutputValues:
    """All output variables (names as in ``model.variables.output_specs``), in the order of
    the system's output index (``_OutputConstants.index``)."""
    line = system.structure.builder
    ev = system.evaluation_view(t, x)     # the same values as a fresh evaluate(t, x), read now
    c = _constants(system)
    vals: list = []
    half_w = support_half_weights(system, x)
    for i, (_, tension) in enumerate(c.anchors):
        # the support carries the end segment's force and the submerged weight of the half
        # segment next to it (lumped masses sit at interior nodes only)
        F = ev.point_force[line.P_anchor + i] - np.array([0.0, 0.0, half_w[i]])
        vals += F.tolist()
        if tension is not None:
            vals.append(math.sqrt(F.dot(F)))   # = np.linalg.norm, bitwise
    vals.append(float(ev.springs.tension[:line.n_mainline_segments].max()))
    body_names, gather = _output_layout(system, x, ev)
    pos = ev.pos[:line.n_main]
    if len(gather):
        vals += pos.ravel().tolist()
        vals += body_rows(system, x, ev).ravel()[gather].tolist()
    else:       # a line without bodies: the node positions only
        vals += pos.ravel().tolist()
    blk = line.blocks
    if c.slipped:
        slipped = blk.slipped.copy()
        for g in c.coulomb:
            slipped[g.idx] |= g.moved(x)
        vals += slipped.tolist()
        capped = ev.springs.capped
        for j, _ in c.lifted:        # off the seabed: held at W
            vals.append(bool(blk.slipped[j] and capped is not None and capped[blk.segment[j]]))
    vals.append(system.elevation(t))
    if c.index is None:         # the names in the order of the values, once per system
        names = [n for force, tension in c.anchors for n in (*force, *((tension,) if tension else ()))]
        names += ["mainline.tension_max", *body_names, *c.slipped, *(n for _, n in c.lifted),
                  "wave.elevation"]
        c.index = output_index(names)
    return OutputValues(c.index, vals)


class _OutputConstants:
    """The per-system constants of the anchor and block outputs (its supports and blocks do not
    change): per support its force names and tension name (None for a driven one), the nodes
    next to the two supports and the submerged weights [N] of their half segments, the blocks'
    ``slipped`` names, (block, name) of the lift-rule blocks' ``lifted``, and the Coulomb groups
    (their slider moves count as slipped)."""

    def __init__(self, system: System) -> None:
        line = system.structure.builder
        self.anchors, i_anchor = [], 0
        for a in line.anchors:
            if a.driven:
                self.anchors.append(([f"{a.name}.force[{c + 1}]" for c in range(3)], None))
            else:
                i_anchor += 1
                self.anchors.append(([f"anchor[{i_anchor}].force[{c + 1}]" for c in range(3)],
                                     f"anchor[{i_anchor}].tension"))
        props = line.segment_props
        self.half_nodes, self.half_weights = np.array([0, line.n_main - 1]), np.zeros(2)
        for i, seg in enumerate((0, line.n_mainline_segments - 1)):
            p = props[seg]
            self.half_weights[i] = (p.mass_per_length - system.rho * p.volume_per_length(system.rho)) \
                * system.g * 0.5 * line.seg.L0[seg]
        blk = line.blocks
        self.slipped = [f"block[{int(k) + 1}].slipped" for k in blk.node]
        self.lifted = [(j, f"block[{int(blk.node[j]) + 1}].lifted")
                       for j, law in enumerate(blk.law) if law == "lift"]
        self.coulomb = [g for g in system.groups if isinstance(g, CoulombBlocks)]
        #: output name -> position in ``compute_outputs``'s values (built by its first call)
        self.index: dict[str, int] | None = None


def _constants(system: System) -> _OutputConstants:
    c = _CONSTANTS.get(system)
    if c is None:
        c = _CONSTANTS[system] = _OutputConstants(system)
    return c


_CONSTANTS: "weakref.WeakKeyDictionary[System, _OutputConstants]" = weakref.WeakKeyDictionary()


def _output_layout(system: System, x: np.ndarray, ev: Evaluation):
    """Names of the node, buoy and sock outputs in output order, and where each body value sits
    in the (B, 8) rows [centre, axis, clearance, tilt] of :func:`body_arrays`; built once per
    system (its bodies do not change)."""
    cache = _LAYOUTS.get(system)
    if cache is None:
        kinds, ks, *_ = body_arrays(system, x, ev)
        names = [f"node[{k + 1}].position[{c + 1}]" for k in range(system.structure.chain) for c in range(3)]
        gather: list[int] = []
        for j, (kind, k) in enumerate(zip(kinds, ks)):
            if kind == "buoy":
                names += [f"buoy[{k}].position[{c + 1}]" for c in range(3)]
                gather += [8 * j + c for c in range(3)]
            else:
                names += [f"sock[{k}].axis[{c + 1}]" for c in range(3)]
                names += [f"sock[{k}].clearance", f"sock[{k}].tilt"]
                gather += [8 * j + 3, 8 * j + 4, 8 * j + 5, 8 * j + 6, 8 * j + 7]
        cache = (names, np.array(gather, dtype=np.int64))
        _LAYOUTS[system] = cache
    return cache
