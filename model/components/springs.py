"""Tension-only axial springs with structural damping (paper eq 7-10).

A segment joins point a to point b with unstretched length ``L0`` [m], stiffness
``k = EA/L0`` [N/m] and damping ``c = zeta*2*sqrt(k*m)`` [N s/m]. Its tension is
``T = k*max(L - L0, 0) + c*rate`` while taut (``L > L0``) and zero while slack, where ``rate``
is the elongation rate (paper's Z_6 with the sign of Z_5). The damping term may make a taut
segment push for an instant, as in the paper; a slack segment carries nothing.

``cap_tension`` saturates chosen segments at a tension limit (a block that lifts off the seabed,
``model.components.block_lift``): a capped segment transmits its limit whatever its stretch, so its Jacobian
keeps only the geometric (turning) term (zero for a lift-off block's vertical line, whose lower
end follows its node horizontally).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from model.components.base import ElementGroup, Evaluation
from model.compiled import springs as kernels
from model.jacobian_blocks import C_, K_

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


@dataclass
class SpringState:
    """Per-segment quantities, arrays over segments S."""
    length: np.ndarray     # (S,) instantaneous length [m]
    tangent: np.ndarray    # (S, 3) unit vector from a to b
    taut: np.ndarray       # (S,) bool
    tension: np.ndarray    # (S,) axial force, positive in tension [N]
    rel_vel: np.ndarray    # (S, 3) velocity of b relative to a [m/s]
    capped: np.ndarray | None = None   # (S,) bool: tension held at a limit (cap_tension)
    #: (S,) uint8: the one-kernel f's buffer behind ``capped`` (all zero when it is None), which
    #: stays in place (``model.line_kernel.kernel_evaluation`` without copies); None elsewhere
    cap_flags: np.ndarray | None = None


def axial_springs(pa: np.ndarray, pb: np.ndarray, va: np.ndarray, vb: np.ndarray,
                  L0: np.ndarray, k: np.ndarray, c: np.ndarray) -> SpringState:
    """Tension of each segment; the force on end a is ``tension * tangent``, on b its opposite."""
    d = pb - pa
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    tangent = d / np.maximum(length, 1e-12)[:, None]
    dv = vb - va
    rate = np.einsum("ij,ij->i", tangent, dv)
    taut = length > L0
    tension = np.where(taut, k * (length - L0) + c * rate, 0.0)
    return SpringState(length, tangent, taut, tension, dv)


def cap_tension(s: SpringState, seg: np.ndarray, limit: np.ndarray) -> None:
    """Hold the tension of segments ``seg`` (M,) at most at ``limit`` (M,) [N], in place."""
    over = s.tension[seg] > limit
    if over.any():
        s.tension[seg[over]] = limit[over]
        capped = np.zeros(s.tension.shape, bool) if s.capped is None else s.capped
        capped[seg[over]] = True
        s.capped = capped


def axial_springs_jacobian(s: SpringState, k: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blocks ``dF_a/dp_b`` and ``dF_a/dv_b`` (S, 3, 3) of the force on end a.

    ``dF_a/dp_a = -dF_a/dp_b``, ``dF_b = -dF_a``. From F = T t, dL/dp_b = t,
    dt/dp_b = (I - t t^T)/L, d(rate)/dp_b = (dv^T (I - t t^T))/L. A capped segment's tension
    does not depend on the stretch or its rate (k, c -> 0): only the geometric term T/L remains.
    """
    if s.capped is not None:
        k, c = np.where(s.capped, 0.0, k), np.where(s.capped, 0.0, c)
    t = s.tangent
    L = np.maximum(s.length, 1e-12)
    tt = t[:, :, None] * t[:, None, :]
    proj = np.eye(3)[None] - tt
    dvP = np.einsum("si,sij->sj", s.rel_vel, proj) / L[:, None]
    dT_dpb = k[:, None] * t + c[:, None] * dvP
    Kp = t[:, :, None] * dT_dpb[:, None, :] + (s.tension / L)[:, None, None] * proj
    Kv = c[:, None, None] * tt
    m = s.taut[:, None, None]
    return np.where(m, Kp, 0.0), np.where(m, Kv, 0.0)


@dataclass
class Segments:
    """Every segment of a scene (main line, attachment lines, block lines, net twines)."""
    a: np.ndarray            # (S,) point index of end a
    b: np.ndarray            # (S,) point index of end b
    L0: np.ndarray           # unstretched length [m]
    k: np.ndarray            # EA/L0 [N/m]
    c: np.ndarray            # damping coefficient [N s/m]
    diameter: np.ndarray     # [m]
    Cdn: np.ndarray
    Cdt: np.ndarray
    drag: np.ndarray         # bool: Morison drag on the half segments at its node ends
    label: list[str]


class TensionCap(Protocol):
    """A law that limits some segments' tension (``model.components.block_lift``)."""

    def cap(self, springs: SpringState) -> None: ...


class AxialSprings(ElementGroup):
    """Tension-only springs on every segment; the segment forces on all points (eq 7-10)."""

    name = "springs"
    has_compiled = True

    def __init__(self, seg: Segments, n_points: int, caps: tuple[TensionCap, ...] = ()) -> None:
        self.seg, self.n_points, self.caps = seg, n_points, caps
        ar3 = np.arange(3)
        # scatter of the segment end forces onto the points: one bincount, both ends, 3 comps
        self._scatter = np.concatenate([(3 * seg.a[:, None] + ar3).ravel(),
                                        (3 * seg.b[:, None] + ar3).ravel()])
        self._jac_cache: tuple | None = None      # the compiled Jacobian's segment selection

    def add_forces(self, ev: Evaluation) -> None:
        sg, P, V = self.seg, ev.P, ev.V
        if self.compiled:
            self._compiled_forces(ev)
            return
        springs = axial_springs(P[sg.a], P[sg.b], V[sg.a], V[sg.b], sg.L0, sg.k, sg.c)
        for law in self.caps:
            law.cap(springs)
        ev.springs = springs
        f_a = springs.tension[:, None] * springs.tangent
        ev.point_force = np.bincount(self._scatter, np.concatenate([f_a.ravel(), -f_a.ravel()]),
                                     3 * self.n_points).reshape(-1, 3)

    def _compiled_forces(self, ev: Evaluation) -> None:
        """As the numpy path (state and end forces in one kernel call when no law caps a
        tension; the segments' arrays are read at each call: the static solver's stiffness
        continuation replaces ``seg.k``)."""
        sg = self.seg
        if not self.caps:
            *state, ev.point_force = kernels.segment_forces(ev.P, ev.V, sg.a, sg.b, sg.L0, sg.k, sg.c)
            ev.springs = SpringState(*state)
            return
        ev.springs = s = SpringState(*kernels.segment_state(ev.P, ev.V, sg.a, sg.b, sg.L0, sg.k, sg.c))
        for law in self.caps:
            law.cap(s)
        ev.point_force = np.zeros((self.n_points, 3))
        kernels.end_forces(s.tension, s.tangent, sg.a, sg.b, ev.point_force)

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """dF_a/dp_a = -K, dF_a/dp_b = K, dF_b/dp_a = K, dF_b/dp_b = -K, through each end's
        point map (a plain end, node or fixed point, needs no product)."""
        sg, plain, owner, G, Gw, blk = self.seg, jc.plain, jc.owner, jc.G, jc.Gw, jc.blocks
        if self.compiled:
            self._compiled_jacobian(ev, jc)
            return
        Kp, Kv = axial_springs_jacobian(ev.springs, sg.k, sg.c)
        pa, pb = plain[sg.a], plain[sg.b]
        for sel in (pa & pb, pa & ~pb, ~pa & pb, ~pa & ~pb):
            if not sel.any():
                continue
            every = sel.all()             # no copies when one case covers every segment
            K, C = (Kp, Kv) if every else (Kp[sel], Kv[sel])
            ends = []
            for p in ((sg.a, sg.b) if every else (sg.a[sel], sg.b[sel])):
                if plain[p[0]]:          # G^T M G = M on a plain end
                    ends.append((owner[p], None, K, C))
                else:
                    ends.append((owner[p], np.swapaxes(G[p], 1, 2), K @ G[p] + C @ Gw[p], C @ G[p]))
            for (oi, GiT, _, _), (oj, _, XK, XC), sgn in ((ends[0], ends[0], -1.0), (ends[0], ends[1], 1.0),
                                                            (ends[1], ends[0], 1.0), (ends[1], ends[1], -1.0)):
                blk.add(K_, oi, oj, XK if GiT is None else GiT @ XK, sgn)
                blk.add(C_, oi, oj, XC if GiT is None else GiT @ XC, sgn)

    def _compiled_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """As the numpy path: segments with two plain ends add +-K directly, the others their
        four end-pair blocks through the point maps, from one compiled loop; each set in one
        batched add per kind. Which segments are plain depends on the point maps' discrete
        state only: the selection, the components and, with a bound context, the kernel bound
        to the evaluation's buffers and its block arrays are kept while jc.plain is the same."""
        sg, s, S = self.seg, ev.springs, len(self.seg.L0)
        c = self._jac_cache
        if c is None or c[0] is not jc.plain or c[1] is not jc.owner:
            plain, owner = jc.plain, jc.owner
            both = plain[sg.a] & plain[sg.b]
            sel, rest = np.flatnonzero(both), np.flatnonzero(~both)
            pa, pb, ra, rb = owner[sg.a[sel]], owner[sg.b[sel]], owner[sg.a[rest]], owner[sg.b[rest]]
            c = self._jac_cache = (plain, owner, np.r_[sel, rest], len(sel),
                                   np.ascontiguousarray(plain, np.uint8),
                                   np.r_[pa, pa, pb, pb], np.r_[pa, pb, pa, pb],
                                   np.r_[ra, ra, rb, rb], np.r_[ra, rb, ra, rb])
        _, _, order, n_plain, plain_u8, pi, pj, ri, rj = c

        def make():
            w, M = jc.G.shape[2], S - n_plain
            out = np.empty((n_plain, 3, 3)), np.empty((n_plain, 3, 3)), np.empty((4 * M, w, w)), \
                np.empty((4 * M, w, w))
            capped = s.cap_flags if jc.bound is not None and s.cap_flags is not None else \
                s.capped.view(np.uint8) if s.capped is not None else _NO_CAP
            return kernels.SpringBlocks(s.length, s.tangent, s.taut.view(np.uint8), s.tension, s.rel_vel,
                                        sg.k, sg.c, capped, order, n_plain, sg.a, sg.b, plain_u8, jc.G,
                                        jc.Gw, out[0], out[1], out[2].reshape(4, M, w, w),
                                        out[3].reshape(4, M, w, w)), out
        # bound (jc.bound): the kernel and its block arrays kept while the selection is the same
        Kp, Kv, XK, XC = self.bound_blocks(jc, make, key=c)
        blk = jc.blocks
        if n_plain:     # dF_a/dp_a = -K, dF_a/dp_b = K, dF_b/dp_a = K, dF_b/dp_b = -K
            blk.add(K_, pi, pj, Kp, _PLAIN_SIGNS)
            blk.add(C_, pi, pj, Kv, _PLAIN_SIGNS)
        if len(XK):
            blk.add(K_, ri, rj, XK)
            blk.add(C_, ri, rj, XC)



_NO_CAP = np.empty(0, np.uint8)
_PLAIN_SIGNS = (-1.0, 1.0, 1.0, -1.0)     # end pairs aa, ab, ba, bb of a plain segment
