"""Tension-only axial springs with structural damping (paper eq 7-10).

A segment joins point a to point b with unstretched length ``L0`` [m], stiffness
``k = EA/L0`` [N/m] and damping ``c = zeta*2*sqrt(k*m)`` [N s/m]. Its tension is
``T = k*max(L - L0, 0) + c*rate`` while taut (``L > L0``) and zero while slack, where ``rate``
is the elongation rate (paper's Z_6 with the sign of Z_5). The damping term may make a taut
segment push for an instant, as in the paper; a slack segment carries nothing.

``cap_tension`` saturates chosen segments at a tension limit (a block that lifts off the seabed,
``model.system``): a capped segment transmits its limit whatever its stretch, so its Jacobian
keeps only the geometric (turning) term (zero for a lift-off block's vertical line, whose lower
end follows its node horizontally).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SpringState:
    """Per-segment quantities, arrays over segments S."""
    length: np.ndarray     # (S,) instantaneous length [m]
    tangent: np.ndarray    # (S, 3) unit vector from a to b
    taut: np.ndarray       # (S,) bool
    tension: np.ndarray    # (S,) axial force, positive in tension [N]
    rel_vel: np.ndarray    # (S, 3) velocity of b relative to a [m/s]
    capped: np.ndarray | None = None   # (S,) bool: tension held at a limit (cap_tension)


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
