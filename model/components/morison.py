"""Morison drag on slender elements, split into tangential and normal parts (eq 11-13, 22-23).

For a cylinder element of length ``L`` and diameter ``d`` whose axis is the unit vector ``t``,
with the fluid velocity relative to the element ``u``:

    F = fraction * rho * (Cdt*pi*d*L*|u_t| u_t + Cdn*d*L*|u_n| u_n)

where ``u_t = (u.t) t`` and ``u_n = u - u_t``. ``fraction`` is 1/4 for the half-segment at a
line node (eq 12: 1/2 rho C A over half the segment) and 1/2 for a whole body (eq 23).

The numpy functions are the reference; ``compiled_*`` are their compiled counterparts
(``model.compiled.drag``, same formulas in one loop) for the groups that run with the compiled
backend.
"""
from __future__ import annotations

import numpy as np

from model.compiled import drag as kernels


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


def compiled_drag_from_coefficients(u: np.ndarray, t: np.ndarray, ct: np.ndarray,
                                    cn: np.ndarray) -> np.ndarray:
    """:func:`drag_from_coefficients` by the compiled kernel: F (S, 3) [N]; ``u`` (S,3) [m/s],
    ``t`` (S,3) unit axes (a strided view is accepted), ``ct``, ``cn`` (S,) [kg/m]."""
    F = np.empty((len(u), 3))
    kernels.drag_forces(u, t, np.ascontiguousarray(ct, float), np.ascontiguousarray(cn, float), F)
    return F


def compiled_cylinder_drag_jacobian(u: np.ndarray, t: np.ndarray, ct: np.ndarray, cn: np.ndarray,
                                    L: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`cylinder_drag_jacobian` by the compiled kernel, with the element constants folded
    as in :func:`drag_from_coefficients` (``ct = fraction rho Cdt pi d L``,
    ``cn = fraction rho Cdn d L`` [kg/m], L (S,) [m] the lengths they include):
    ``(dF/du, dF/dt, F/L)``, (S,3,3), (S,3,3), (S,3)."""
    S = len(u)
    dFdu, dFdt, FL = np.empty((S, 3, 3)), np.empty((S, 3, 3)), np.empty((S, 3))
    kernels.cylinder_drag_blocks(u, t, np.ascontiguousarray(ct, float), np.ascontiguousarray(cn, float),
                                 np.ascontiguousarray(L, float), dFdu, dFdt, FL)
    return dFdu, dFdt, FL


def compiled_isotropic_drag_jacobian(u: np.ndarray, c: np.ndarray) -> np.ndarray:
    """d(c |u| u)/du = c (|u| I + u u^T/|u|) (S,3,3) [kg/s] by the compiled kernel (the numpy
    reference is ``model.components.point_bodies.isotropic_drag_jacobian``); c (S,) [kg/m]."""
    dFdu = np.empty((len(u), 3, 3))
    kernels.isotropic_drag_blocks(u, np.ascontiguousarray(c, float), dFdu)
    return dFdu


def compiled_body_drag(u: np.ndarray, t: np.ndarray, ct: np.ndarray, cn: np.ndarray,
                       c_sphere: np.ndarray | None = None, sphere: np.ndarray | None = None,
                       jacobian: bool = False) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Whole-body drag by the compiled kernel: cylinders (``ct``, ``cn`` [kg/m] as in
    :func:`drag_from_coefficients`, axes ``t``) and, where ``sphere`` (S,) bool, spheres
    ``c_sphere |u| u`` (c_sphere [kg/m]). Returns ``(F, dF/du, dF/dt)``, (S,3) [N] and, with
    ``jacobian``, (S,3,3) blocks (a sphere's dF/dt is zero; else None, None)."""
    S = len(u)
    F = np.empty((S, 3))
    dFdu, dFdt = (np.empty((S, 3, 3)), np.empty((S, 3, 3))) if jacobian else (_NO_BLOCKS, _NO_BLOCKS)
    mixed = sphere is not None and bool(np.any(sphere))
    if mixed and c_sphere is None:
        raise ValueError("compiled_body_drag: sphere flags given without c_sphere")
    kernels.body_drag(u, t, np.ascontiguousarray(ct, float), np.ascontiguousarray(cn, float),
                      np.ascontiguousarray(c_sphere, float) if mixed else _NO_VALUES,
                      np.ascontiguousarray(sphere, np.uint8) if mixed else _NO_FLAGS, F, dFdu, dFdt)
    return (F, dFdu, dFdt) if jacobian else (F, None, None)


# empty arguments of the kernels: all cylinders, the force only
_NO_VALUES, _NO_FLAGS, _NO_BLOCKS = np.empty(0), np.empty(0, np.uint8), np.empty((0, 3, 3))
