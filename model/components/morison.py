"""Morison drag on slender elements, split into tangential and normal parts (eq 11-13, 22-23).

For a cylinder element of length ``L`` and diameter ``d`` whose axis is the unit vector ``t``,
with the fluid velocity relative to the element ``u``:

    F = fraction * rho * (Cdt*pi*d*L*|u_t| u_t + Cdn*d*L*|u_n| u_n)

where ``u_t = (u.t) t`` and ``u_n = u - u_t``. ``fraction`` is 1/4 for the half-segment at a
line node (eq 12: 1/2 rho C A over half the segment) and 1/2 for a whole body (eq 23).

These numpy functions are the reference of the compiled groups' drag (``model.compiled.drag``
and ``model.compiled.bodies`` inline the same formulas in their loops).
"""
from __future__ import annotations

import numpy as np



def cylinder_drag(u: np.ndarray, t: np.ndarray, L: np.ndarray, d: np.ndarray, Cdt: np.ndarray,
                  Cdn: np.ndarray, rho: float, fraction: float | np.ndarray) -> np.ndarray:
    """Drag force (S, 3) [N] on elements with axis t (S, 3) in relative flow u (S, 3)."""
    s = np.einsum("ij,ij->i", u, t)
    un = u - s[:, None] * t
    un_mag = np.sqrt(np.einsum("ij,ij->i", un, un))
    ct = fraction * rho * Cdt * np.pi * d * L
    cn = fraction * rho * Cdn * d * L
    return (ct * np.abs(s) * s)[:, None] * t + (cn * un_mag)[:, None] * un


def cylinder_drag_jacobian(u: np.ndarray, t: np.ndarray, L: np.ndarray, d: np.ndarray,
                           Cdt: np.ndarray, Cdn: np.ndarray, rho: float,
                           fraction: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(dF/du, dF/dt, F/L)``: (S,3,3), (S,3,3) blocks and (S,3) for the dependence on L."""
    s = np.einsum("ij,ij->i", u, t)
    un = u - s[:, None] * t
    un_mag = np.sqrt(np.einsum("ij,ij->i", un, un))
    ct = fraction * rho * Cdt * np.pi * d * L
    cn = fraction * rho * Cdn * d * L
    eye = np.eye(3)[None]
    tt = t[:, :, None] * t[:, None, :]
    safe = np.maximum(un_mag, 1e-12)
    # d(|u_n| u_n)/du_n = |u_n| I + u_n u_n^T/|u_n|
    Dn = un_mag[:, None, None] * eye + un[:, :, None] * un[:, None, :] / safe[:, None, None]
    proj = eye - tt
    dF_du = (2.0 * ct * np.abs(s))[:, None, None] * tt + cn[:, None, None] * (Dn @ proj)
    # tangential: |s| s t -> |s| s I + 2|s| t u^T ; normal: du_n/dt = -(s I + t u^T)
    tuT = t[:, :, None] * u[:, None, :]
    dF_dt = (ct * np.abs(s))[:, None, None] * (s[:, None, None] * eye + 2.0 * tuT) \
        - cn[:, None, None] * (Dn @ (s[:, None, None] * eye + tuT))
    F = (ct * np.abs(s) * s)[:, None] * t + (cn * un_mag)[:, None] * un
    return dF_du, dF_dt, F / np.maximum(L, 1e-12)[:, None]


def sphere_drag(u: np.ndarray, diameter: np.ndarray, Cd: np.ndarray, rho: float) -> np.ndarray:
    """Drag (S, 3) [N] on spheres: 1/2 rho Cd (pi d^2/4) |u| u."""
    mag = np.sqrt(np.einsum("ij,ij->i", u, u))
    return (0.5 * rho * Cd * np.pi * diameter ** 2 / 4.0 * mag)[:, None] * u


def drag_from_coefficients(u: np.ndarray, t: np.ndarray, ct: np.ndarray,
                           cn: np.ndarray) -> np.ndarray:
    """``cylinder_drag`` with the element constants folded in: ``ct = fraction rho Cdt pi d L``,
    ``cn = fraction rho Cdn d L`` (S,); F = ct |u_t| u_t + cn |u_n| u_n (S, 3) [N]."""
    s = u[:, 0] * t[:, 0] + u[:, 1] * t[:, 1] + u[:, 2] * t[:, 2]
    un = u - s[:, None] * t
    un_mag = np.sqrt(un[:, 0] * un[:, 0] + un[:, 1] * un[:, 1] + un[:, 2] * un[:, 2])
    return (ct * np.abs(s) * s)[:, None] * t + (cn * un_mag)[:, None] * un
