"""Buoys and socks as rigid bodies on their attachment lines (body rung "rigid", eq 15-24).

Translation in the inertial frame, (m I + R A R^T) a = F + (rho V I + R A R^T) a_f (eq 16,
24); rotation in the body frame, J dw/dt = tau - w x J w (gyroscopic term), orientation as a
unit quaternion (``model.rigid``). Forces: the attachment line at P (through the segment
forces on the body's attachment point), net weight, Morison drag at the centre on the velocity
relative to the fluid there (eq 22-23: a cylinder about its axis e3, a sphere isotropic), fluid
inertia (eq 24). Other groups add to ``ev.body_force`` / ``ev.body_torque`` between this
group's ``add_forces`` and ``add_rates`` (the sock touchdown, ``model.components.touchdown``).

Jacobian: exact for the line's rotating arm, the drag in a uniform current and the rotating
mass matrix; the fluid-inertia term's rotation is neglected.

Free surface (``surface = True``, ``model.components.free_surface``): the body's submerged
fraction phi (sphere cap, or a cylinder as a bar of its vertical extent at its current
orientation) scales its buoyancy, fluid inertia, added mass (m + phi A) and drag; the
Jacobian adds the waterplane stiffness rho g V dphi/dz (= -rho g A_wp), the drag's and
fluid inertia's dphi/dz and the mass matrix's, and uses m + phi A in the mass matrix; the
change of a cylinder's vertical extent with its orientation is neglected.

Compiled kernels (``solver.backend = "compiled"``): ``model.compiled.bodies``, the same formulas
one body at a time; the numpy code here is their reference.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from model.compiled import bodies as kernels
from model.components.base import ElementGroup, Evaluation
from model.components.free_surface import bar_fraction, cylinder_extent, sphere_fraction
from model.components.morison import cylinder_drag_jacobian, drag_from_coefficients
from model.jacobian_blocks import C_, K_
from model.rigid import cross, matTvec, matvec, norm_rows, quaternion_rate, rotation_matrices, skew

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext
    from model.jacobian_blocks import Pattern
    from model.layout import Layout


@dataclass
class RigidBodyData:
    node: np.ndarray         # (B,) main-line node index it hangs from
    kind: list[str]          # "buoy" | "sock"
    group: list[str]
    sphere: np.ndarray       # bool
    mass: np.ndarray         # [kg]
    volume: np.ndarray       # [m^3]
    diameter: np.ndarray     # [m]
    length: np.ndarray       # [m]
    Cdn: np.ndarray
    Cdt: np.ndarray
    added: np.ndarray        # (B,3) added mass, body frame diagonal [kg]
    inertia: np.ndarray      # (B,3) rigid + added rotational inertia, body diagonal [kg m^2]
    attach: np.ndarray       # (B,3) attachment point P, body frame [m]
    bottom: np.ndarray       # (B,3) free end Q, body frame [m]
    q0: np.ndarray           # (B,4) initial quaternions
    r0: np.ndarray           # (B,3) initial centres [m]

    @property
    def n(self) -> int:
        return len(self.node)


class RigidBodies(ElementGroup):
    """Rigid buoys and socks: state (centre, quaternion, velocity, angular velocity) each."""

    name = "rigid"
    has_compiled = True

    def __init__(self, data: RigidBodyData, layout: "Layout", first_point: int, first_fluid: int,
                 rho: float, g: float, surface: bool = False) -> None:
        b = self.data = data
        self.surface = surface
        self.g = g
        self.layout = layout
        self.B = B = b.n
        self.pts = slice(first_point, first_point + B)          # attachment points
        self.fluid_rows = slice(first_fluid, first_fluid + B)   # centres among the fluid points
        self.component0 = layout.n_nodes                        # first body component
        self.weight = (rho * b.volume - b.mass) * g
        self.inv_m = 1.0 / (b.mass[:, None] + b.added)
        self.inv_inertia = 1.0 / b.inertia                      # (B,3) [1/(kg m^2)]
        self.maps_cache: tuple | None = None     # the point maps' kernel, kept while bound
        self.map_steps: list = []                # it, when bound (point_map_steps)
        self.ct = 0.5 * rho * b.Cdt * np.pi * b.diameter * b.length
        self.cn = 0.5 * rho * b.Cdn * b.diameter * b.length
        self.c_sphere = 0.5 * rho * b.Cdn * np.pi * b.diameter ** 2 / 4.0
        self.fluid_inertia = rho * b.volume[:, None] + b.added
        self.any_sphere = bool(b.sphere.any())
        self.rho = rho
        # constants of the compiled kernels
        self.sphere_u8 = np.ascontiguousarray(b.sphere, np.uint8)
        self.rho_volume = rho * b.volume
        self.rho_g_volume = rho * g * b.volume
        self.skew_attach = skew(b.attach)       # (B,3,3) constant arm of the point maps
        # the compiled place / forces / rates holding the constants above (views of them)
        rows = (layout.n, layout.s_rb.start, layout.s_quat.start, layout.s_vb.start, layout.s_omega.start,
                first_point, first_fluid)
        #: the arguments of ``RigidKernels`` (also the one-kernel f's, ``model.line_kernel``)
        self.kernel_args = (self.ct, self.cn, self.c_sphere, self.sphere_u8, self.weight,
                            self.fluid_inertia, b.attach, self.rho_volume, b.mass, g, b.inertia, rows)
        self.kernels = kernels.RigidKernels(*self.kernel_args) if kernels is not None else None
        #: the free surface's arrays of the one-kernel f (``LineRhs.set_rigid_surface``): length,
        #: diameter (B,) [m], added mass (B,3) [kg] in the body frame
        self.length, self.diameter = (np.ascontiguousarray(a, float) for a in (b.length, b.diameter))
        self.surface_args = (self.length, self.diameter, np.ascontiguousarray(b.added, float))
        self.no_rows = np.empty((0, 3))         # "no waves" / "no free surface" kernel inputs
        self.no_values = np.empty(0)
        # the state's rows (centre, quaternion, velocity, angular velocity) of the latest x
        # (views of it: valid for as long as that x is, whatever it then holds)
        self._rows_of: tuple | None = None

    # ------------------------------------------------------------------ state
    def centres(self, x: np.ndarray) -> np.ndarray:
        return self.state_rows(x)[0]

    def rows(self, x: np.ndarray, part: slice, width: int) -> np.ndarray:
        """The state part ``x[part]`` as (B, width) rows, C-contiguous (the compiled kernels'
        layout; a copy only when x itself is strided)."""
        return np.ascontiguousarray(x[part]).reshape(self.B, width)

    def state_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(centres [m], quaternions, velocities [m/s], angular velocities [rad/s], body frame)
        of x as C-contiguous rows (B,3), (B,4), (B,3), (B,3). For a C-contiguous x they are
        views, kept for the next call with the same x (every hook of an evaluation reads them);
        a strided x gets fresh copies each call."""
        cached = self._rows_of
        if cached is not None and cached[0] is x:
            return cached[1]
        lay, B = self.layout, self.B
        if not x.flags.c_contiguous:
            return (self.rows(x, lay.s_rb, 3), self.rows(x, lay.s_quat, 4),
                    self.rows(x, lay.s_vb, 3), self.rows(x, lay.s_omega, 3))
        out = (x[lay.s_rb].reshape(B, 3), x[lay.s_quat].reshape(B, 4),
               x[lay.s_vb].reshape(B, 3), x[lay.s_omega].reshape(B, 3))
        self._rows_of = (x, out)
        return out

    def place_points(self, ev: Evaluation) -> None:
        if self.compiled:       # ev.x: the System's contiguous state
            ev.R = self.kernels.place(ev.x, ev.P, ev.V)
            return
        b = self.data
        rb, quat, vb, omega = self.state_rows(ev.x)
        ev.R = R = rotation_matrices(quat)
        ev.P[self.pts] = rb + matvec(R, b.attach)
        ev.V[self.pts] = vb + matvec(R, cross(omega, b.attach))

    # ------------------------------------------------------------------ forces
    def wet(self, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
        """(phi, dphi/dz [1/m]) (B,) of the bodies in the evaluation's surface ``ev.eta``."""
        b = self.data
        if self.compiled:
            phi, dphi = np.empty(self.B), np.empty(self.B)
            kernels.rigid_wet(np.ascontiguousarray(ev.R), np.ascontiguousarray(self.centres(ev.x)),
                              np.ascontiguousarray(ev.eta[self.fluid_rows]), self.length, self.diameter,
                              self.sphere_u8, phi, dphi)
            return phi, dphi
        s = ev.eta[self.fluid_rows] - self.centres(ev.x)[:, 2]
        ext = cylinder_extent(ev.R[:, 2, 2], b.length, b.diameter)
        phi, dphi = bar_fraction(s, ext)
        if self.any_sphere:
            sph = b.sphere
            phi[sph], dphi[sph] = sphere_fraction(s[sph], 0.5 * b.diameter[sph])
        return phi, -dphi

    def add_forces(self, ev: Evaluation) -> None:
        b, R = self.data, ev.R
        if self.compiled:
            phi = self.wet(ev)[0] if self.surface else self.no_values
            ev.body_mass = b.mass[:, None] + phi[:, None] * b.added if self.surface else None
            ev.body_force, ev.body_torque = self.kernels.forces(
                R, ev.x, ev.point_force, ev.uf, self.no_rows if ev.af is None else ev.af, phi)
            return
        F_line = ev.point_force[self.pts]
        vb = self.state_rows(ev.x)[2]
        F = F_line.copy()
        # drag at the centre on the velocity relative to the fluid there (eq 22-23)
        u = ev.uf[self.fluid_rows] - vb
        Fd = drag_from_coefficients(u, R[:, :, 2], self.ct, self.cn) \
            if not self.any_sphere else self._drag_mixed(u, R)
        if self.surface:        # the submerged part floats, carries water and feels drag
            phi, _ = self.wet(ev)
            F[:, 2] += (self.rho * b.volume * phi - b.mass) * self.g
            F += phi[:, None] * Fd
            ev.body_mass = b.mass[:, None] + phi[:, None] * b.added
            if ev.af is not None:
                F += matvec(R, phi[:, None] * self.fluid_inertia * matTvec(R, ev.af[self.fluid_rows]))
        else:
            F[:, 2] += self.weight
            F += Fd
            ev.body_mass = None
            # fluid inertia (eq 24): (rho V I + A) a_f, A in the body frame
            if ev.af is not None:
                F += matvec(R, self.fluid_inertia * matTvec(R, ev.af[self.fluid_rows]))
        # torque in the body frame of the attachment line at P (eq 19-21)
        ev.body_force = F
        ev.body_torque = cross(b.attach, matTvec(R, F_line))

    def _drag_mixed(self, u: np.ndarray, R: np.ndarray) -> np.ndarray:
        F = drag_from_coefficients(u, R[:, :, 2], self.ct, self.cn)
        s = self.data.sphere
        us = u[s]
        F[s] = (self.c_sphere[s] * norm_rows(us))[:, None] * us
        return F

    def add_rates(self, ev: Evaluation) -> None:
        lay, R, x, dx = self.layout, ev.R, ev.x, ev.dx
        F = ev.body_force
        # translation: M = m I + R A R^T  ->  M^-1 = R diag(1/(m + A_i)) R^T
        inv_m = self.inv_m if ev.body_mass is None else 1.0 / ev.body_mass
        if self.compiled:
            self.kernels.rates(R, F, ev.body_torque, inv_m, x, dx)
            return
        _, quat, _, omega = self.state_rows(x)
        dv = matvec(R, matTvec(R, F) * inv_m)
        J = self.data.inertia
        domega = (ev.body_torque - cross(omega, J * omega)) / J
        dx[lay.s_vb] = dv.ravel()
        dx[lay.s_omega] = domega.ravel()
        dx[lay.s_quat] = quaternion_rate(quat, omega).ravel()
        dx[lay.s_rb] = x[lay.s_vb]

    def project(self, x: np.ndarray) -> np.ndarray:
        """Renormalise the quaternions (the only constraint of the state)."""
        s = self.layout.s_quat
        q = x[s].reshape(-1, 4)
        x = x.copy()
        x[s] = (q / np.linalg.norm(q, axis=1)[:, None]).ravel()
        return x

    def tree_leaves(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each body (centre, quaternion, velocity, angular velocity) hangs off its node."""
        lay, ar3 = self.layout, np.arange(3)
        j = np.arange(self.B)[:, None]
        idx = np.concatenate([lay.s_rb.start + 3 * j + ar3, lay.s_quat.start + 4 * j + np.arange(4),
                              lay.s_vb.start + 3 * j + ar3, lay.s_omega.start + 3 * j + ar3], 1)
        return [(idx, self.data.node.copy())]

    # ------------------------------------------------------------------ Jacobian
    def own_points(self, owner: np.ndarray, G0: np.ndarray, plain: np.ndarray) -> None:
        owner[self.pts] = self.component0 + np.arange(self.B)
        G0[self.pts, :, :3] = np.eye(3)
        plain[self.pts] = False

    def move_point_maps(self, ev: Evaluation, G: np.ndarray, Gw: np.ndarray, bound: object = None) -> None:
        b = self.data
        omega = self.state_rows(ev.x)[3]
        if self.compiled:
            c = self.maps_cache
            if c is None or bound is None or c[0] is not bound or c[1] is not G:
                c = (bound, G, kernels.RigidPointMaps(ev.R, omega, b.attach, G[self.pts], Gw[self.pts]))
                self.maps_cache = c if bound is not None else None
            c[2].run()
            self.map_steps = [c[2]] if bound is not None else []
            return
        G[self.pts, :, 3:] = -ev.R @ self.skew_attach
        # velocity of the point depends on the rotation too: d(R (w x s))/dtheta
        Gw[self.pts, :, 3:] = -ev.R @ skew(np.cross(omega, b.attach))

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        b, B, R = self.data, self.B, ev.R
        vb = self.state_rows(ev.x)[2]
        comp = self.component0 + np.arange(B)
        if self.compiled:
            # with a free surface phi, dphi are this evaluation's arrays: bound each time (key)
            phi, dphi = self.wet(ev) if self.surface else (self.no_values, self.no_values)

            def make():
                af = ev.af[self.fluid_rows] if ev.af is not None else self.no_rows
                out = np.empty((B, 6, 6)), np.empty((B, 3, 3))
                return kernels.RigidBlocks(R, ev.point_force[self.pts], vb, ev.uf[self.fluid_rows], af,
                                           ev.dx[self.layout.s_vb].reshape(B, 3), self.ct, self.cn,
                                           self.c_sphere, self.sphere_u8, self.fluid_inertia, b.added,
                                           b.attach, phi, dphi, self.rho_g_volume, *out), out
            Kd, dFdu = self.bound_blocks(jc, make, key=phi)
            if self.surface:
                self.steps = None       # bound to this evaluation's phi: not a step to keep
            jc.blocks.add(K_, comp, comp, Kd)
            jc.blocks.add(C_, comp, comp, dFdu, -1.0)
            return
        u = ev.uf[self.fluid_rows] - vb
        dFdu, dFdt, _ = cylinder_drag_jacobian(u, R[:, :, 2], b.length, b.diameter, b.Cdt, b.Cdn,
                                               self.rho, 0.5)
        if self.any_sphere:         # c |u| u: d/du = c (|u| I + u u^T/|u|)
            s = b.sphere
            us = u[s]
            mag = np.maximum(np.linalg.norm(us, axis=1), 1e-12)
            dFdu[s] = self.c_sphere[s][:, None, None] * (mag[:, None, None] * np.eye(3)
                                                         + us[:, :, None] * us[:, None, :] / mag[:, None, None])
            dFdt[s] = 0.0
        Kd = np.zeros((B, 6, 6))
        de3 = np.zeros((B, 3, 3))                  # d e3 / dtheta = -R [e3]x
        de3[:, :, 0], de3[:, :, 1] = -R[:, :, 1], R[:, :, 0]
        if self.surface:
            phi, dphi = self.wet(ev)
            Fd = drag_from_coefficients(u, R[:, :, 2], self.ct, self.cn) \
                if not self.any_sphere else self._drag_mixed(u, R)
            # waterplane stiffness and the drag's / fluid inertia's change with phi
            Kd[:, :3, 2] = Fd * dphi[:, None]
            Kd[:, 2, 2] += self.rho * self.g * b.volume * dphi
            if ev.af is not None:
                Kd[:, :3, 2] += matvec(R, self.fluid_inertia * matTvec(R, ev.af[self.fluid_rows])) * dphi[:, None]
            # the wet added mass: d(M^-1 F)/dz = M^-1 (dF/dz - R diag(A dphi/dz) R^T a)
            acc = ev.dx[self.layout.s_vb].reshape(B, 3)
            Kd[:, :3, 2] -= matvec(R, b.added * dphi[:, None] * matTvec(R, acc))
            dFdu, dFdt = dFdu * phi[:, None, None], dFdt * phi[:, None, None]
        Kd[:, :3, 3:] = dFdt @ de3
        # rotating arm: tau = s x R^T F  ->  d/dtheta = [s]x [R^T F]x (F held fixed)
        FlB = (np.swapaxes(R, 1, 2) @ ev.point_force[self.pts][:, :, None])[:, :, 0]
        Kd[:, 3:, 3:] += self.skew_attach @ skew(FlB)
        jc.blocks.add(K_, comp, comp, Kd)
        jc.blocks.add(C_, comp, comp, dFdu, -1.0)

    def body_rows(self, ev: Evaluation, pat: "Pattern", Kb: np.ndarray, Cb: np.ndarray) -> None:
        """In place, compiled: the body rows of the generalised-force sums Kb, Cb (U,6,6)
        become those of dacc/dq, dacc/du (:meth:`accelerations`); node rows are not touched."""
        self.body_rows_kernel(ev, pat, Kb, Cb).run()

    def body_rows_kernel(self, ev: Evaluation, pat: "Pattern", Kb: np.ndarray, Cb: np.ndarray):
        """:meth:`body_rows` as a compiled kernel bound to these arrays (``run`` it)."""
        B = self.B
        Dinv = self.inv_m if ev.body_mass is None else 1.0 / ev.body_mass    # (B,3) [1/kg]
        return kernels.RigidBodyRows(pat.ci, pat.brow, pat.bdiag, self.component0, self.inv_inertia,
                                     Kb, Cb, ev.R, Dinv, ev.dx[self.layout.s_vb].reshape(B, 3),
                                     self.state_rows(ev.x)[3], self.data.inertia)

    def point_map_steps(self) -> list:
        return self.map_steps

    def accelerations(self, ev: Evaluation, pat: "Pattern", Kb: np.ndarray, Cb: np.ndarray,
                      scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dacc/dq, dacc/du) per component pair from the generalised-force sums Kb, Cb:
        M^-1 with the rotating mass matrix of the bodies, its rotation derivative and the
        gyroscopic term; ``scale`` (Nc, 6) holds the nodes' 1/m already."""
        b, B, R, lay = self.data, self.B, ev.R, self.layout
        if self.compiled:       # the node rows here, the body rows in the kernel
            sc = scale[pat.ci]
            sc[pat.brow] = 1.0
            Aq, Au = sc[:, :, None] * Kb, sc[:, :, None] * Cb
            self.body_rows(ev, pat, Aq, Au)
            return Aq, Au
        Jinv = 1.0 / b.inertia
        scale[self.component0:, 3:] = Jinv
        Dinv = self.inv_m if ev.body_mass is None else 1.0 / ev.body_mass    # (B,3) [1/kg]
        MinvB = (R * Dinv[:, None, :]) @ np.swapaxes(R, 1, 2)          # R D^-1 R^T
        sc = scale[pat.ci][:, :, None]
        Aq, Au = sc * Kb, sc * Cb
        Mb = MinvB[pat.bi]
        Aq[pat.brow, :3] = Mb @ Kb[pat.brow, :3]
        Au[pat.brow, :3] = Mb @ Cb[pat.brow, :3]
        # d(M^-1 F)/dtheta = R (D^-1 [f_b]x - [D^-1 f_b]x), f_b = R^T F (total force on the body)
        acc = ev.dx[lay.s_vb].reshape(B, 3)
        fb = (np.swapaxes(R, 1, 2) @ acc[:, :, None])[:, :, 0] / Dinv    # R^T M acc = D R^T acc
        Aq[pat.bdiag, :3, 3:] += R @ (Dinv[:, :, None] * skew(fb) - skew(Dinv * fb))
        # gyroscopic: d(-J^-1 w x J w)/dw = -J^-1 ([w]x J - [J w]x)
        w = ev.x[lay.s_omega].reshape(B, 3)
        Au[pat.bdiag, 3:, 3:] += -Jinv[:, :, None] * (skew(w) * b.inertia[:, None, :] - skew(b.inertia * w))
        return Aq, Au
