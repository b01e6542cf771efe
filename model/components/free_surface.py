"""The free surface: buoyancy, fluid inertia, added mass and drag on the submerged part only.

Switched on by ``[environment] free_surface = true`` (default false: every node and body is
fully submerged, as in the paper). The surface is the wave's instantaneous elevation
eta(t, x, y) above the still-water level (0 in still water and in the static solve, which runs
in the steady current alone); the System evaluates it at the nodes and the rigid-body centres
(``ev.eta``). Each node and rigid body has a submerged fraction phi in [0, 1] of its
displaced volume, a function of s = eta - z (how far its centre is below the surface):

- a sphere of radius r: the exact cap, h = clip(r + s, 0, 2r) submerged,
  phi = h^2 (3r - h) / (4 r^3), dphi/ds = 3 h (2r - h) / (4 r^3) (so rho g V dphi/ds is the
  waterplane stiffness rho g pi h (2r - h) = rho g A_wp);
- a cylinder of length L, diameter d, axis t (any orientation): approximated as a bar of
  vertical extent e = L |t_z| + d sqrt(1 - t_z^2) centred on the body centre, submerged
  linearly over it, phi = clip(s / e + 1/2, 0, 1). Exact for a vertical cylinder
  (A_wp = pi d^2/4); a horizontal one gets the linear fraction over its diameter instead of
  the circular segment's (equal at empty, half and full). A body on a node (fidelity "point"
  or "lumped") is taken upright (|t_z| = 1): its line holds it so;
- a line node: a smooth ramp over the line's diameter d,
  phi = smoothstep(s / d + 1/2) = 3 w^2 - 2 w^3 with w = clip(s / d + 1/2, 0, 1), so a node
  rising through the surface loses its half segments' buoyancy continuously (C1).

The fraction multiplies, on that node or body, the buoyancy (rho V phi g), the fluid inertia
((rho V + A) a_f phi), the added mass (m + phi A in the mass matrix) and the drag (every drag
group reads ``ev.wet``). A node carrying a body (point or lumped rung) takes the body's
geometry for all its volume. Buoyancy acts at the body centre: the shift of the centre of
buoyancy of a partly dry body (its righting moment) is neglected.

Jacobian (``add_jacobian``, next to the node loads it differentiates): the hydrostatic
stiffness rho g V dphi/dz (= -rho g A_wp), the fluid inertia's dphi/dz and the change of the
wet added mass in the mass matrix (-a A dphi/dz, a the acceleration); the drag groups add their
own F dphi/dz. Neglected: the wave slope (d eta/dx, d eta/dy), for a rigid cylinder the
change of its vertical extent with the orientation, and the dphi/dz of the axial part of a split
line added mass (``model.components.line_added_mass``).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from model import compiled as kernels
from model.components.base import ElementGroup, Evaluation
from model.jacobian_blocks import K_

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext

#: node geometry codes of :class:`FreeSurface`
LINE, SPHERE, BAR = 0, 1, 2


def sphere_fraction(s: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi, dphi/ds [1/m]) of a sphere of radius r [m] whose centre is s [m] below the surface."""
    h = np.clip(r + s, 0.0, 2.0 * r)
    r3 = 4.0 * r ** 3
    return h * h * (3.0 * r - h) / r3, 3.0 * h * (2.0 * r - h) / r3


def bar_fraction(s: np.ndarray, extent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi, dphi/ds [1/m]) of a bar of vertical extent [m] centred s [m] below the surface."""
    w = s / extent + 0.5
    inside = (w > 0.0) & (w < 1.0)
    return np.clip(w, 0.0, 1.0), np.where(inside, 1.0 / extent, 0.0)


def ramp_fraction(s: np.ndarray, width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi, dphi/ds [1/m]): smoothstep over ``width`` [m] (a line's diameter) centred on the
    surface; C1, 0 above s = -width/2, 1 below s = width/2."""
    w = np.clip(s / width + 0.5, 0.0, 1.0)
    return w * w * (3.0 - 2.0 * w), 6.0 * w * (1.0 - w) / width


def cylinder_extent(axis_z: np.ndarray, length: np.ndarray, diameter: np.ndarray) -> np.ndarray:
    """Vertical extent [m] of a cylinder whose unit axis has vertical component axis_z."""
    return length * np.abs(axis_z) + diameter * np.sqrt(np.maximum(1.0 - axis_z * axis_z, 0.0))


class FreeSurface(ElementGroup):
    """Submerged fractions of the nodes and their node loads (see the module docstring).

    ``shape`` (N,) LINE | SPHERE | BAR per node, ``size`` (N,) [m] the line diameter, sphere
    radius or bar extent; ``volume`` (N,) [m^3], ``added`` (N,) [kg], ``mass`` (N,) [kg] the
    node's lumped arrays."""

    name = "free_surface"
    has_compiled = True     # model.compiled.nodes.wet_fractions, wet_loads

    def __init__(self, shape: np.ndarray, size: np.ndarray, mass: np.ndarray, volume: np.ndarray,
                 added: np.ndarray, rho: float, g: float) -> None:
        self.shape = np.ascontiguousarray(shape, np.int64)
        self.size = np.maximum(np.asarray(size, float), 1e-9)
        self.mass, self.volume, self.added = (np.ascontiguousarray(a, float) for a in (mass, volume, added))
        self.rho, self.g = float(rho), float(g)
        self.groups = [(code, np.flatnonzero(self.shape == code)) for code in (LINE, SPHERE, BAR)]

    @property
    def kernel_args(self) -> tuple:
        """The arguments of ``LineRhs.set_free_surface``: shape, size, volume, added mass, mass
        (N,) and rho [kg/m^3], g [m/s^2]."""
        return self.shape, self.size, self.volume, self.added, self.mass, self.rho, self.g

    def wet_nodes(self, ev: Evaluation) -> None:
        """``ev.wet`` phi and ``ev.dwet`` dphi/dz [1/m] (N,) from ``ev.eta`` and the node heights."""
        N = len(self.shape)
        if self.compiled:
            ev.wet, ev.dwet = np.empty(N), np.empty(N)
            kernels.nodes.wet_fractions(self.shape, self.size, np.ascontiguousarray(ev.eta, dtype=float),
                                        np.ascontiguousarray(ev.pos), ev.wet, ev.dwet)
            return
        s = ev.eta[:N] - ev.pos[:, 2]
        phi, dphi = np.empty(N), np.empty(N)
        for code, idx in self.groups:
            if len(idx):
                fn = (ramp_fraction, sphere_fraction, bar_fraction)[code]
                phi[idx], dphi[idx] = fn(s[idx], self.size[idx])
        ev.wet, ev.dwet = phi, -dphi

    def add_node_loads(self, ev: Evaluation, Fn: np.ndarray) -> None:
        """Net weight and fluid inertia of the wet part of each node into Fn (N,3) [N]; the
        effective node mass m + phi A into ``ev.mass`` [kg]."""
        if self.compiled:       # Fn holds the segments' forces on the nodes here (System)
            ev.mass = np.empty(len(self.shape))
            kernels.nodes.wet_loads(Fn, ev.wet, self.volume, self.added, self.mass, self.rho, self.g,
                                    ev.af, Fn, ev.mass)
            return
        phi = ev.wet
        Fn[:, 2] += (self.rho * self.volume * phi - self.mass) * self.g
        if ev.af is not None:
            Fn += ((self.rho * self.volume + self.added) * phi)[:, None] * ev.af[:len(phi)]
        ev.mass = self.mass + phi * self.added

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        N = len(self.shape)
        K = np.zeros((N, 3, 3))
        K[:, 2, 2] = self.rho * self.g * self.volume * ev.dwet
        if ev.af is not None:
            K[:, :, 2] += ((self.rho * self.volume + self.added) * ev.dwet)[:, None] * ev.af[:N]
        # the wet added mass: d(F / (m + phi A))/dz = (dF/dz - a A dphi/dz) / (m + phi A)
        acc = ev.node_force / ev.mass[:, None] if ev.node_mass_inv is None else \
            (ev.node_mass_inv @ ev.node_force[:, :, None])[:, :, 0]     # this evaluation's
        K[:, :, 2] -= acc * (self.added * ev.dwet)[:, None]
        nodes = np.arange(N)
        jc.blocks.add(K_, nodes, nodes, K)


def wet_column(F: np.ndarray, dwet: np.ndarray) -> np.ndarray:
    """d(phi F)/dz part of a drag group's stiffness block: F dphi/dz in the z column (S,3,3)."""
    K = np.zeros((len(F), 3, 3))
    K[:, :, 2] = F * dwet[:, None]
    return K
