"""Compiled kernels of the body groups (the numpy code is the reference):
``model.components.rigid_bodies`` (rigid buoys and socks, eq 15-24), ``point_bodies``
(point-mass buoys and socks) and ``touchdown`` (sock free end on the seabed).

Same formulas as the numpy modules, one loop over bodies instead of many small-array passes.
Arrays: B bodies; R (B,3,3) rotations body -> inertial (``model.rigid``); quaternions scalar
first; forces [N], torques [N m] in the body frame, velocities [m/s].
"""
from libc.math cimport sqrt, fabs

import numpy as np

include "arrays.pxi"
include "surface_core.pxi"
include "bodies_core.pxi"
include "native.pxi"
include "bound.pxi"


cdef inline void cylinder_drag_jacobian(const double* u, const double* t, double ct, double cn,
                                        double* dFdu, double* dFdt) noexcept nogil:
    """dF/du, dF/dt (3x3 row major) of ``cylinder_drag`` (``model.components.morison``)."""
    cdef double s = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
    cdef double un[3]
    cdef double Dn[9]
    cdef double proj[9]
    cdef double A[9]
    cdef double mag, safe, acc, acc2, e
    cdef int i, j, k
    for i in range(3):
        un[i] = u[i] - s * t[i]
    mag = sqrt(un[0] * un[0] + un[1] * un[1] + un[2] * un[2])
    safe = mag if mag > 1e-12 else 1e-12
    for i in range(3):
        for j in range(3):
            e = 1.0 if i == j else 0.0
            Dn[3 * i + j] = mag * e + un[i] * un[j] / safe
            proj[3 * i + j] = e - t[i] * t[j]
            A[3 * i + j] = s * e + t[i] * u[j]          # s I + t u^T
    for i in range(3):
        for j in range(3):
            acc = 0.0
            acc2 = 0.0
            for k in range(3):
                acc += Dn[3 * i + k] * proj[3 * k + j]
                acc2 += Dn[3 * i + k] * A[3 * k + j]
            e = 1.0 if i == j else 0.0
            dFdu[3 * i + j] = 2.0 * ct * fabs(s) * t[i] * t[j] + cn * acc
            dFdt[3 * i + j] = ct * fabs(s) * (s * e + 2.0 * t[i] * u[j]) - cn * acc2


cdef inline void isotropic_drag_jacobian(const double* u, double c, double* dFdu) noexcept nogil:
    """d(c |u| u)/du = c (|u| I + u u^T/|u|), |u| floored at 1e-12."""
    cdef double mag = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    cdef int i, j
    if mag < 1e-12:
        mag = 1e-12
    for i in range(3):
        for j in range(3):
            dFdu[3 * i + j] = c * ((mag if i == j else 0.0) + u[i] * u[j] / mag)


# ---------------------------------------------------------------------------- rigid bodies


def rigid_place(quat, rb, vb, omega, attach, R, P, V) -> None:
    """Rotations R (B,3,3), attachment points P = r + R s [m] and their velocities
    V = v + R (w x s) [m/s] (``RigidBodies.place_points``); quat (B,4), rb, vb, omega,
    attach (B,3)."""
    cdef Py_ssize_t B = nrows(quat)
    cdef const double* q = rd(quat, B, 4, "quat")
    cdef const double* r = rd(rb, B, 3, "rb")
    cdef const double* v = rd(vb, B, 3, "vb")
    cdef const double* w = rd(omega, B, 3, "omega")
    cdef const double* s = rd(attach, B, 3, "attach")
    cdef double* Ro = wr3(R, B, "R")
    cdef double* Po = wr(P, B, 3, "P")
    cdef double* Vo = wr(V, B, 3, "V")
    with nogil:
        rigid_place_core(q, r, v, w, s, B, Ro, Po, Vo)


def rigid_forces(R, F_line, vb, uf, af, ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, phi,
                 rho_volume, mass, double g, F, torque) -> None:
    """Total force F (B,3) [N] and body-frame torque of the line (B,3) [N m] on each body
    (``RigidBodies.add_forces``): line force at P, net weight, drag at the centre on u = u_f - v
    (cylinder about e3 or sphere), fluid inertia (rho V I + A) a_f. ``af`` empty: no waves.
    ``phi`` (B,) submerged fractions or empty (no free surface: fully wet, net weight
    ``weight``); with it the buoyancy rho_volume phi g, the drag and fluid inertia scale by phi."""
    cdef Py_ssize_t B = nrows(R)
    cdef bint waves = none_or(af, B, "af") > 0, surface = none_or(phi, B, "phi") > 0
    cdef const double* Rp = rd3(R, B, "R")
    cdef const double* Fl = rd(F_line, B, 3, "F_line")
    cdef const double* v = rd(vb, B, 3, "vb")
    cdef const double* u = rd(uf, B, 3, "uf")
    cdef const double* a = rd(af, -1, 3, "af")
    cdef const double* t = rd(ct, B, 0, "ct")
    cdef const double* n = rd(cn, B, 0, "cn")
    cdef const double* cs = rd(c_sphere, B, 0, "c_sphere")
    cdef const unsigned char* sp = ru8(sphere, B, "sphere")
    cdef const double* w = rd(weight, B, 0, "weight")
    cdef const double* fi = rd(fluid_inertia, B, 3, "fluid_inertia")
    cdef const double* s = rd(attach, B, 3, "attach")
    cdef const double* ph = rd(phi, -1, 0, "phi")
    cdef const double* rv = rd(rho_volume, B, 0, "rho_volume")
    cdef const double* m = rd(mass, B, 0, "mass")
    cdef double* Fo = wr(F, B, 3, "F")
    cdef double* To = wr(torque, B, 3, "torque")
    with nogil:
        rigid_forces_core(Rp, Fl, v, u, a, t, n, cs, sp, w, fi, s, ph, rv, m, g, B, waves, surface, Fo, To)


def rigid_rates(R, F, torque, inv_m, inertia, quat, omega, dv, domega, dquat) -> None:
    """dv = R D^-1 R^T F (D = m + A, inv_m its inverse (B,3) [1/kg]), J dw/dt = tau - w x J w
    and dq/dt = 1/2 q ⊗ (0, w) (``RigidBodies.add_rates``)."""
    cdef Py_ssize_t B = nrows(R)
    cdef const double* Rp = rd3(R, B, "R")
    cdef const double* f = rd(F, B, 3, "F")
    cdef const double* t = rd(torque, B, 3, "torque")
    cdef const double* im = rd(inv_m, B, 3, "inv_m")
    cdef const double* J = rd(inertia, B, 3, "inertia")
    cdef const double* q = rd(quat, B, 4, "quat")
    cdef const double* w = rd(omega, B, 3, "omega")
    cdef double* a = wr(dv, B, 3, "dv")
    cdef double* dw = wr(domega, B, 3, "domega")
    cdef double* dq = wr(dquat, B, 4, "dquat")
    with nogil:
        rigid_rates_core(Rp, f, t, im, J, q, w, B, a, dw, dq)


def rigid_point_maps(R, omega, attach, G, Gw) -> None:
    """``RigidPointMaps(...).run()``: once, on arrays bound for this call."""
    RigidPointMaps(R, omega, attach, G, Gw).run()


cdef class RigidPointMaps(BoundKernel):
    """Rotation columns of the attachment points' maps (B,3,w>=6): G[:, :, 3:] = -R [s]x,
    Gw[:, :, 3:] = -R [w x s]x (``RigidBodies.move_point_maps``).

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, :, ::1] R
    cdef const double[:, ::1] omega
    cdef const double[:, ::1] attach
    cdef double[:, :, ::1] G
    cdef double[:, :, ::1] Gw

    def __init__(self, const double[:, :, ::1] R, const double[:, ::1] omega,
                     const double[:, ::1] attach, double[:, :, ::1] G,
                     double[:, :, ::1] Gw) -> None:
        self.R = R
        self.omega = omega
        self.attach = attach
        self.G = G
        self.Gw = Gw


    cdef void run_c(self) noexcept:
        cdef const double[:, :, ::1] R = self.R
        cdef const double[:, ::1] omega = self.omega
        cdef const double[:, ::1] attach = self.attach
        cdef double[:, :, ::1] G = self.G
        cdef double[:, :, ::1] Gw = self.Gw
        cdef Py_ssize_t b, B = R.shape[0], i, j, k
        cdef double ws[3]
        cdef double S[9]
        cdef double Sw[9]
        cdef double a, c
        with nogil:
            for b in range(B):
                cross3(&omega[b, 0], &attach[b, 0], ws)
                skew3(&attach[b, 0], S)
                skew3(ws, Sw)
                for i in range(3):
                    for k in range(3):
                        a = 0.0
                        c = 0.0
                        for j in range(3):
                            a += R[b, i, j] * S[3 * j + k]
                            c += R[b, i, j] * Sw[3 * j + k]
                        G[b, i, 3 + k] = -a
                        Gw[b, i, 3 + k] = -c


def rigid_blocks(R, F_line, vb, uf, af, acc, ct, cn, c_sphere, sphere, fluid_inertia, added, attach,
                 phi, dphi, rho_g_volume, Kd, dFdu) -> None:
    """``RigidBlocks(...).run()``: once, on arrays bound for this call."""
    RigidBlocks(R, F_line, vb, uf, af, acc, ct, cn, c_sphere, sphere, fluid_inertia, added, attach,
                phi, dphi, rho_g_volume, Kd, dFdu).run()


cdef class RigidBlocks(BoundKernel):
    """Diagonal blocks of each body (``RigidBodies.add_jacobian``): Kd (B,6,6) of dQ/dq (the drag
    axis' rotation, the line's rotating arm, with a free surface the waterplane stiffness and
    the drag's, fluid inertia's and wet added mass' dphi/dz) and dFdu (B,3,3) of the drag
    (the caller adds it with sign -1 as dQ/du). ``phi``, ``dphi`` (B,) or empty (no free
    surface); ``acc`` (B,3) the bodies' accelerations [m/s^2] (read with a free surface).

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, :, ::1] R
    cdef const double[:, ::1] F_line
    cdef const double[:, ::1] vb
    cdef const double[:, ::1] uf
    cdef const double[:, ::1] af
    cdef const double[:, ::1] acc
    cdef const double[::1] ct
    cdef const double[::1] cn
    cdef const double[::1] c_sphere
    cdef const unsigned char[::1] sphere
    cdef const double[:, ::1] fluid_inertia
    cdef const double[:, ::1] added
    cdef const double[:, ::1] attach
    cdef const double[::1] phi
    cdef const double[::1] dphi
    cdef const double[::1] rho_g_volume
    cdef double[:, :, ::1] Kd
    cdef double[:, :, ::1] dFdu

    def __init__(self, const double[:, :, ::1] R, const double[:, ::1] F_line,
                     const double[:, ::1] vb, const double[:, ::1] uf, const double[:, ::1] af,
                     const double[:, ::1] acc, const double[::1] ct, const double[::1] cn,
                     const double[::1] c_sphere, const unsigned char[::1] sphere,
                     const double[:, ::1] fluid_inertia, const double[:, ::1] added,
                     const double[:, ::1] attach, const double[::1] phi, const double[::1] dphi,
                     const double[::1] rho_g_volume, double[:, :, ::1] Kd,
                     double[:, :, ::1] dFdu) -> None:
        self.R = R
        self.F_line = F_line
        self.vb = vb
        self.uf = uf
        self.af = af
        self.acc = acc
        self.ct = ct
        self.cn = cn
        self.c_sphere = c_sphere
        self.sphere = sphere
        self.fluid_inertia = fluid_inertia
        self.added = added
        self.attach = attach
        self.phi = phi
        self.dphi = dphi
        self.rho_g_volume = rho_g_volume
        self.Kd = Kd
        self.dFdu = dFdu


    cdef void run_c(self) noexcept:
        cdef const double[:, :, ::1] R = self.R
        cdef const double[:, ::1] F_line = self.F_line
        cdef const double[:, ::1] vb = self.vb
        cdef const double[:, ::1] uf = self.uf
        cdef const double[:, ::1] af = self.af
        cdef const double[:, ::1] acc = self.acc
        cdef const double[::1] ct = self.ct
        cdef const double[::1] cn = self.cn
        cdef const double[::1] c_sphere = self.c_sphere
        cdef const unsigned char[::1] sphere = self.sphere
        cdef const double[:, ::1] fluid_inertia = self.fluid_inertia
        cdef const double[:, ::1] added = self.added
        cdef const double[:, ::1] attach = self.attach
        cdef const double[::1] phi = self.phi
        cdef const double[::1] dphi = self.dphi
        cdef const double[::1] rho_g_volume = self.rho_g_volume
        cdef double[:, :, ::1] Kd = self.Kd
        cdef double[:, :, ::1] dFdu = self.dFdu
        cdef Py_ssize_t b, B = R.shape[0], i, j, k
        cdef bint waves = af.shape[0] > 0, surface = phi.shape[0] > 0
        cdef double u[3]
        cdef double e3[3]
        cdef double Fd[3]
        cdef double ab[3]
        cdef double fb[3]
        cdef double Du[9]
        cdef double Dt[9]
        cdef double Sa[9]
        cdef double Sf[9]
        cdef double de3[9]
        cdef double ph, dp, s
        with nogil:
            for b in range(B):
                for i in range(6):
                    for j in range(6):
                        Kd[b, i, j] = 0.0
                for i in range(3):
                    u[i] = uf[b, i] - vb[b, i]
                    e3[i] = R[b, i, 2]
                if sphere[b]:
                    isotropic_drag_jacobian(u, c_sphere[b], Du)
                    for i in range(9):
                        Dt[i] = 0.0
                else:
                    cylinder_drag_jacobian(u, e3, ct[b], cn[b], Du, Dt)
                if surface:
                    ph, dp = phi[b], dphi[b]
                    if sphere[b]:
                        sphere_drag(u, c_sphere[b], Fd)
                    else:
                        cylinder_drag(u, e3, ct[b], cn[b], Fd)
                    for i in range(3):
                        Kd[b, i, 2] = Fd[i] * dp
                    Kd[b, 2, 2] += rho_g_volume[b] * dp
                    if waves:
                        for i in range(3):
                            ab[i] = fluid_inertia[b, i] * (R[b, 0, i] * af[b, 0] + R[b, 1, i] * af[b, 1]
                                                           + R[b, 2, i] * af[b, 2])
                        for i in range(3):
                            Kd[b, i, 2] += (R[b, i, 0] * ab[0] + R[b, i, 1] * ab[1] + R[b, i, 2] * ab[2]) * dp
                    for i in range(3):       # the wet added mass: -R diag(A dphi/dz) R^T acc
                        ab[i] = added[b, i] * dp * (R[b, 0, i] * acc[b, 0] + R[b, 1, i] * acc[b, 1]
                                                    + R[b, 2, i] * acc[b, 2])
                    for i in range(3):
                        Kd[b, i, 2] -= R[b, i, 0] * ab[0] + R[b, i, 1] * ab[1] + R[b, i, 2] * ab[2]
                    for i in range(9):
                        Du[i] = Du[i] * ph
                        Dt[i] = Dt[i] * ph
                for i in range(3):
                    for j in range(3):
                        dFdu[b, i, j] = Du[3 * i + j]
                # d e3 / dtheta = -R [e3]x: columns -R[:, 1], R[:, 0], 0
                for i in range(3):
                    de3[3 * i + 0] = -R[b, i, 1]
                    de3[3 * i + 1] = R[b, i, 0]
                    de3[3 * i + 2] = 0.0
                for i in range(3):
                    for j in range(3):
                        s = 0.0
                        for k in range(3):
                            s += Dt[3 * i + k] * de3[3 * k + j]
                        Kd[b, i, 3 + j] = s
                # rotating arm: d(s x R^T F)/dtheta = [s]x [R^T F]x, F held fixed
                for i in range(3):
                    fb[i] = R[b, 0, i] * F_line[b, 0] + R[b, 1, i] * F_line[b, 1] + R[b, 2, i] * F_line[b, 2]
                skew3(&attach[b, 0], Sa)
                skew3(fb, Sf)
                for i in range(3):
                    for j in range(3):
                        s = 0.0
                        for k in range(3):
                            s += Sa[3 * i + k] * Sf[3 * k + j]
                        Kd[b, 3 + i, 3 + j] += s


def rigid_body_rows(ci, brow, bdiag, n_nodes, Jinv, Aq, Au, R, Dinv, acc, omega, inertia) -> None:
    """``RigidBodyRows(...).run()``: once, on arrays bound for this call."""
    RigidBodyRows(ci, brow, bdiag, n_nodes, Jinv, Aq, Au, R, Dinv, acc, omega, inertia).run()


cdef class RigidBodyRows(BoundKernel):
    """In place, the rows of the bodies in the generalised-force sums Aq, Au (U,6,6) -> dacc/dq,
    dacc/du (``RigidBodies.accelerations``): on the pairs ``brow`` (those of a body row,
    ``ci[p] - n_nodes`` the body) the translation rows times R D^-1 R^T (Dinv (B,3) [1/kg]),
    the rotation rows times Jinv (B,3) [1/(kg m^2)]; on each body's diagonal pair ``bdiag`` the
    rotation derivative of M^-1 F and the gyroscopic term. Other pairs are not touched.

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const long[::1] ci
    cdef const long[::1] brow
    cdef const long[::1] bdiag
    cdef long n_nodes
    cdef const double[:, ::1] Jinv
    cdef double[:, :, ::1] Aq
    cdef double[:, :, ::1] Au
    cdef const double[:, :, ::1] R
    cdef const double[:, ::1] Dinv
    cdef const double[:, ::1] acc
    cdef const double[:, ::1] omega
    cdef const double[:, ::1] inertia
    cdef double[:, ::1] Minv

    def __init__(self, const long[::1] ci, const long[::1] brow, const long[::1] bdiag,
                     long n_nodes, const double[:, ::1] Jinv, double[:, :, ::1] Aq,
                     double[:, :, ::1] Au, const double[:, :, ::1] R, const double[:, ::1] Dinv,
                     const double[:, ::1] acc, const double[:, ::1] omega,
                     const double[:, ::1] inertia) -> None:
        cdef Py_ssize_t U = ci.shape[0], B = R.shape[0], P = brow.shape[0], b, q
        if Aq.shape[0] != U or Au.shape[0] != U or (U and (Aq.shape[1] != 6 or Aq.shape[2] != 6
                                                          or Au.shape[1] != 6 or Au.shape[2] != 6)):
            raise ValueError("rigid_body_rows: Aq and Au must be (U, 6, 6), one per pair of ci")
        if bdiag.shape[0] != B or Jinv.shape[0] != B or Dinv.shape[0] != B:
            raise ValueError("rigid_body_rows: bdiag, Jinv and Dinv need one row per body")
        for q in range(P):
            if not (0 <= brow[q] < U and 0 <= ci[brow[q]] - n_nodes < B):
                raise ValueError(f"rigid_body_rows: pair {brow[q]} is not a body row")
        for b in range(B):
            if not (0 <= bdiag[b] < U and ci[bdiag[b]] == n_nodes + b):
                raise ValueError(f"rigid_body_rows: bdiag[{b}] is not body {b}'s diagonal pair")
        self.ci = ci
        self.brow = brow
        self.bdiag = bdiag
        self.n_nodes = n_nodes
        self.Jinv = Jinv
        self.Aq = Aq
        self.Au = Au
        self.R = R
        self.Dinv = Dinv
        self.acc = acc
        self.omega = omega
        self.inertia = inertia
        self.Minv = np.empty((B, 9))


    cdef void run_c(self) noexcept:
        cdef const long[::1] ci = self.ci
        cdef const long[::1] brow = self.brow
        cdef const long[::1] bdiag = self.bdiag
        cdef long n_nodes = self.n_nodes
        cdef const double[:, ::1] Jinv = self.Jinv
        cdef double[:, :, ::1] Aq = self.Aq
        cdef double[:, :, ::1] Au = self.Au
        cdef const double[:, :, ::1] R = self.R
        cdef const double[:, ::1] Dinv = self.Dinv
        cdef const double[:, ::1] acc = self.acc
        cdef const double[:, ::1] omega = self.omega
        cdef const double[:, ::1] inertia = self.inertia
        cdef Py_ssize_t U = ci.shape[0], B = R.shape[0], P = brow.shape[0], b, p, q, i, j, k
        cdef double fb[3]
        cdef double Sf[9]
        cdef double Sd[9]
        cdef double T[9]
        cdef double d[3]
        cdef double Sw[9]
        cdef double SJ[9]
        cdef double Jw[3]
        cdef double kt[18]
        cdef double ct[18]
        cdef double s, t, m
        cdef double* aq
        cdef double* au
        cdef const double* M
        cdef double[:, ::1] Minv = self.Minv        # R D^-1 R^T per body
        with nogil:
            for b in range(B):
                for i in range(3):
                    for k in range(3):
                        s = 0.0
                        for j in range(3):
                            s += R[b, i, j] * Dinv[b, j] * R[b, k, j]
                        Minv[b, 3 * i + k] = s
            for q in range(P):
                p = brow[q]
                b = ci[p] - n_nodes
                aq, au = &Aq[p, 0, 0], &Au[p, 0, 0]
                M = &Minv[b, 0]
                for j in range(18):
                    kt[j] = aq[j]
                    ct[j] = au[j]
                for i in range(3):
                    for j in range(6):
                        s = 0.0
                        t = 0.0
                        for k in range(3):
                            s += M[3 * i + k] * kt[6 * k + j]
                            t += M[3 * i + k] * ct[6 * k + j]
                        aq[6 * i + j] = s
                        au[6 * i + j] = t
                for i in range(3, 6):
                    m = Jinv[b, i - 3]
                    for j in range(6 * i, 6 * i + 6):
                        aq[j] = m * aq[j]
                        au[j] = m * au[j]
            for b in range(B):
                p = bdiag[b]
                # d(M^-1 F)/dtheta = R (D^-1 [f_b]x - [D^-1 f_b]x), f_b = D R^T acc
                for i in range(3):
                    fb[i] = (R[b, 0, i] * acc[b, 0] + R[b, 1, i] * acc[b, 1]
                             + R[b, 2, i] * acc[b, 2]) / Dinv[b, i]
                    d[i] = Dinv[b, i] * fb[i]
                skew3(fb, Sf)
                skew3(d, Sd)
                for i in range(3):
                    for j in range(3):
                        T[3 * i + j] = Dinv[b, i] * Sf[3 * i + j] - Sd[3 * i + j]
                for i in range(3):
                    for j in range(3):
                        s = 0.0
                        for k in range(3):
                            s += R[b, i, k] * T[3 * k + j]
                        Aq[p, i, 3 + j] += s
                # gyroscopic: d(-J^-1 w x J w)/dw = -J^-1 ([w]x J - [J w]x)
                for i in range(3):
                    Jw[i] = inertia[b, i] * omega[b, i]
                skew3(&omega[b, 0], Sw)
                skew3(Jw, SJ)
                for i in range(3):
                    for j in range(3):
                        Au[p, 3 + i, 3 + j] += -(1.0 / inertia[b, i]) * (Sw[3 * i + j] * inertia[b, j]
                                                                          - SJ[3 * i + j])


cdef class RigidKernels:
    """``rigid_place``, ``rigid_forces`` and ``rigid_rates`` with the bodies' constant arrays
    taken once here (held, not copied) and the bodies' place in the state x, the points and the
    fluid points: a call passes the evaluation's whole arrays, reads and writes its bodies' rows
    there and makes its outputs. Same arrays and meaning as those functions' arguments; ``rows``
    = (n, rb0, quat0, vb0, omega0, first_point, first_fluid): the length of x, the first index
    in x of the centres, quaternions, velocities and angular velocities, the first attachment
    point and the first body centre among the fluid points."""
    cdef object keep
    cdef const double* ct
    cdef const double* cn
    cdef const double* c_sphere
    cdef const double* weight
    cdef const double* rho_volume
    cdef const double* mass
    cdef const unsigned char* sphere
    cdef const double* fluid_inertia
    cdef const double* attach
    cdef const double* inertia
    cdef double g
    cdef Py_ssize_t B, n, rb0, quat0, vb0, omega0, point0, fluid0

    def __init__(self, ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, rho_volume, mass,
                 double g, inertia, tuple rows) -> None:
        cdef Py_ssize_t B = nrows(ct)
        self.keep = (ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, rho_volume, mass, inertia)
        self.ct, self.cn, self.c_sphere = rd(ct, B, 0, "ct"), rd(cn, B, 0, "cn"), rd(c_sphere, B, 0, "c_sphere")
        self.sphere, self.weight = ru8(sphere, B, "sphere"), rd(weight, B, 0, "weight")
        self.fluid_inertia, self.attach = rd(fluid_inertia, B, 3, "fluid_inertia"), rd(attach, B, 3, "attach")
        self.rho_volume, self.mass = rd(rho_volume, B, 0, "rho_volume"), rd(mass, B, 0, "mass")
        self.g, self.inertia, self.B = g, rd(inertia, B, 3, "inertia"), B
        self.n, self.rb0, self.quat0, self.vb0, self.omega0, self.point0, self.fluid0 = rows
        if min(rows) < 0 or max(self.rb0 + 3 * B, self.quat0 + 4 * B, self.vb0 + 3 * B,
                                self.omega0 + 3 * B) > self.n:
            raise ValueError("rows: the bodies' state outside x")

    cdef const double* state(self, x) except? NULL:
        return rd(x, self.n, 0, "x")

    cdef Py_ssize_t at_least(self, a, Py_ssize_t rows, str name) except -1:
        if nrows(a) < rows:
            raise ValueError(f"{name}: at least {rows} rows")
        return 0

    def place(self, x, P, V):
        """``rigid_place`` from the state x into the attachment points' rows of P, V (points,
        3); returns the new rotations R (B,3,3)."""
        cdef Py_ssize_t B = self.B
        cdef const double* xs = self.state(x)
        cdef double* Po = wr(P, -1, 3, "P")
        cdef double* Vo = wr(V, nrows(P), 3, "V")
        cdef cnp.npy_intp dims[3]
        dims[0], dims[1], dims[2] = B, 3, 3
        cdef cnp.ndarray R = cnp.PyArray_EMPTY(3, dims, cnp.NPY_DOUBLE, 0)
        self.at_least(P, self.point0 + B, "P")
        with nogil:
            rigid_place_core(xs + self.quat0, xs + self.rb0, xs + self.vb0, xs + self.omega0, self.attach, B,
                             <double*>cnp.PyArray_DATA(R), Po + 3 * self.point0, Vo + 3 * self.point0)
        return R

    def forces(self, R, x, point_force, uf, af, phi):
        """``rigid_forces`` on the line forces at the attachment points (rows of
        ``point_force``), the body velocities of x, the fluid at the centres (rows of ``uf``,
        ``af``; ``af`` empty: no waves); returns new (F, torque) (B,3)."""
        cdef Py_ssize_t B = self.B
        cdef bint waves = nrows(af) > 0, surface = none_or(phi, B, "phi") > 0
        cdef const double* Rp = rd3(R, B, "R")
        cdef const double* xs = self.state(x)
        cdef const double* Fl = rd(point_force, -1, 3, "point_force")
        cdef const double* u = rd(uf, -1, 3, "uf")
        cdef const double* a = rd(af, -1, 3, "af")
        cdef const double* ph = rd(phi, -1, 0, "phi")
        cdef cnp.ndarray F = empty_rows(B, 3), torque = empty_rows(B, 3)
        self.at_least(point_force, self.point0 + B, "point_force")
        self.at_least(uf, self.fluid0 + B, "uf")
        if waves:
            self.at_least(af, self.fluid0 + B, "af")
        with nogil:
            rigid_forces_core(Rp, Fl + 3 * self.point0, xs + self.vb0, u + 3 * self.fluid0,
                              a + 3 * self.fluid0, self.ct, self.cn, self.c_sphere, self.sphere, self.weight,
                              self.fluid_inertia, self.attach, ph, self.rho_volume, self.mass, self.g, B,
                              waves, surface, <double*>cnp.PyArray_DATA(F), <double*>cnp.PyArray_DATA(torque))
        return F, torque

    def rates(self, R, F, torque, inv_m, x, dx) -> None:
        """``rigid_rates`` from the quaternions and angular velocities of x into the bodies'
        rows of dx (n,), with their centres' rates (the velocities of x)."""
        cdef Py_ssize_t B = self.B, m
        cdef const double* Rp = rd3(R, B, "R")
        cdef const double* f = rd(F, B, 3, "F")
        cdef const double* t = rd(torque, B, 3, "torque")
        cdef const double* im = rd(inv_m, B, 3, "inv_m")
        cdef const double* xs = self.state(x)
        cdef double* d = wr(dx, self.n, 0, "dx")
        with nogil:
            rigid_rates_core(Rp, f, t, im, self.inertia, xs + self.quat0, xs + self.omega0, B, d + self.vb0,
                             d + self.omega0, d + self.quat0)
            for m in range(3 * B):
                d[self.rb0 + m] = xs[self.vb0 + m]


# ---------------------------------------------------------------------------- sock touchdown


def touchdown_forces(R, rb, bottom, sock, double kE, double depth, contact, F, torque) -> bool:
    """Penalty reaction k_E max(0, -h) [N] of each sock's free end Q at height h above the seabed
    into ``contact`` (B,), added to F[:, 2] and as the body-frame torque Q x R^T F_c
    (``SockTouchdown.add_forces``); True when a sock touches."""
    cdef Py_ssize_t B = nrows(R)
    cdef const double* Rp = rd3(R, B, "R")
    cdef const double* r = rd(rb, B, 3, "rb")
    cdef const double* q = rd(bottom, B, 3, "bottom")
    cdef const unsigned char* s = ru8(sock, B, "sock")
    cdef double* c = wr(contact, B, 0, "contact")
    cdef double* f = wr(F, B, 3, "F")
    cdef double* t = wr(torque, B, 3, "torque")
    cdef bint touched
    with nogil:
        touched = touchdown_forces_core(Rp, r, q, s, kE, depth, B, c, f, t)
    return touched


cdef class TouchdownKernels:
    """``touchdown_forces`` with the socks' free ends, flags, k_E and depth taken once (see
    :class:`RigidKernels`)."""
    cdef object keep
    cdef const double* bottom
    cdef const unsigned char* sock
    cdef double kE, depth
    cdef Py_ssize_t B

    def __init__(self, bottom, sock, double kE, double depth) -> None:
        self.B = nrows(bottom)
        self.keep = (bottom, sock)
        self.bottom, self.sock = rd(bottom, self.B, 3, "bottom"), ru8(sock, self.B, "sock")
        self.kE, self.depth = kE, depth

    def forces(self, R, rb, contact, F, torque) -> bool:
        """``touchdown_forces`` with this set's constants."""
        cdef Py_ssize_t B = self.B
        cdef const double* Rp = rd3(R, B, "R")
        cdef const double* r = rd(rb, B, 3, "rb")
        cdef double* c = wr(contact, B, 0, "contact")
        cdef double* f = wr(F, B, 3, "F")
        cdef double* t = wr(torque, B, 3, "torque")
        cdef bint touched
        with nogil:
            touched = touchdown_forces_core(Rp, r, self.bottom, self.sock, self.kE, self.depth, B, c, f, t)
        return touched


def touchdown_blocks(R, bottom, contact, socks, kE, K) -> None:
    """``TouchdownBlocks(...).run()``: once, on arrays bound for this call."""
    TouchdownBlocks(R, bottom, contact, socks, kE, K).run()


cdef class TouchdownBlocks(BoundKernel):
    """Blocks (S,6,6) of the socks ``socks`` (``SockTouchdown.add_jacobian``):
    G_Q^T (-k_E e_z e_z^T) G_Q + [Q]x [R^T F_c]x where in contact, zero elsewhere.

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, :, ::1] R
    cdef const double[:, ::1] bottom
    cdef const double[::1] contact
    cdef const long[::1] socks
    cdef double kE
    cdef double[:, :, ::1] K

    def __init__(self, const double[:, :, ::1] R, const double[:, ::1] bottom,
                     const double[::1] contact, const long[::1] socks, double kE,
                     double[:, :, ::1] K) -> None:
        self.R = R
        self.bottom = bottom
        self.contact = contact
        self.socks = socks
        self.kE = kE
        self.K = K


    cdef void run_c(self) noexcept:
        cdef const double[:, :, ::1] R = self.R
        cdef const double[:, ::1] bottom = self.bottom
        cdef const double[::1] contact = self.contact
        cdef const long[::1] socks = self.socks
        cdef double kE = self.kE
        cdef double[:, :, ::1] K = self.K
        cdef Py_ssize_t n, S = socks.shape[0], b, i, j, k
        cdef double g[6]
        cdef double RB[9]
        cdef double Sq[9]
        cdef double Sf[9]
        cdef double fb[3]
        cdef double s
        with nogil:
            for n in range(S):
                b = socks[n]
                for i in range(6):
                    for j in range(6):
                        K[n, i, j] = 0.0
                if not contact[b] > 0:
                    continue
                skew3(&bottom[b, 0], Sq)
                # row z of G_Q = [e_z^T, -(R [Q]x)[2, :]]
                g[0], g[1], g[2] = 0.0, 0.0, 1.0
                for j in range(3):
                    s = 0.0
                    for k in range(3):
                        s += R[b, 2, k] * Sq[3 * k + j]
                    g[3 + j] = -s
                for i in range(6):
                    for j in range(6):
                        K[n, i, j] = -kE * g[i] * g[j]
                for i in range(3):
                    fb[i] = R[b, 2, i] * contact[b]
                skew3(fb, Sf)
                for i in range(3):
                    for j in range(3):
                        s = 0.0
                        for k in range(3):
                            s += Sq[3 * i + k] * Sf[3 * k + j]
                        K[n, 3 + i, 3 + j] += s


# ---------------------------------------------------------------------------- point bodies
cdef inline double axis_of(const double[:, ::1] pos, Py_ssize_t i, Py_ssize_t j, double* t) noexcept nogil:
    """Unit axis from node j (parent) to node i, and the distance |p_i - p_j| floored at 1e-12."""
    cdef double d0 = pos[i, 0] - pos[j, 0], d1 = pos[i, 1] - pos[j, 1], d2 = pos[i, 2] - pos[j, 2]
    cdef double L = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if L < 1e-12:
        L = 1e-12
    t[0], t[1], t[2] = d0 / L, d1 / L, d2 / L
    return L


def point_forces(pos, vel, uf, node, parent, ct, cn, c_sphere, sphere, wet, node_force) -> None:
    """Drag of each point body (on u = u_f - v at its node, about the parent -> node axis; a
    sphere isotropic), times the node's submerged fraction ``wet`` (N,) or empty (fully wet),
    added to ``node_force`` (N,3) [N] (``PointBodies.add_forces``); ``uf`` has at least N rows
    (the fluid points: nodes, then body centres)."""
    cdef Py_ssize_t B = nrows(node), N = nrows(pos)
    cdef bint surface = none_or(wet, N, "wet") > 0
    cdef const double* p = rd(pos, N, 3, "pos")
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef const double* u = rd(uf, -1, 3, "uf")
    cdef const index_t* nd = ri(node, B, "node")
    cdef const index_t* pa = ri(parent, B, "parent")
    cdef const double* t = rd(ct, B, 0, "ct")
    cdef const double* n = rd(cn, B, 0, "cn")
    cdef const double* cs = rd(c_sphere, B, 0, "c_sphere")
    cdef const unsigned char* sp = ru8(sphere, B, "sphere")
    cdef const double* w = rd(wet, -1, 0, "wet")
    cdef double* f = wr(node_force, N, 3, "node_force")
    if nrows(uf) < N:
        raise ValueError("uf: at least a row per node")
    with nogil:
        point_forces_core(p, v, u, nd, pa, t, n, cs, sp, w, B, surface, f)


def point_blocks(pos, vel, uf, node, parent, ct, cn, c_sphere, sphere, wet, dwet, dFdu, K,
                 Kwet) -> None:
    """``PointBlocks(...).run()``: once, on arrays bound for this call."""
    PointBlocks(pos, vel, uf, node, parent, ct, cn, c_sphere, sphere, wet, dwet, dFdu, K,
                Kwet).run()


cdef class PointBlocks(BoundKernel):
    """Blocks of each point body (``PointBodies.add_jacobian``): dFdu (B,3,3) of the drag
    (added with sign -1 as dQ/du), K (B,3,3) = dF/dt (I - t t^T)/L of the axis' dependence on the
    node (-K on the parent; zero for a sphere) and, with ``wet``/``dwet`` (N,) given, Kwet
    (B,3,3) = F dphi/dz in the z column; dFdu and K are scaled by phi.

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, ::1] pos
    cdef const double[:, ::1] vel
    cdef const double[:, ::1] uf
    cdef const long[::1] node
    cdef const long[::1] parent
    cdef const double[::1] ct
    cdef const double[::1] cn
    cdef const double[::1] c_sphere
    cdef const unsigned char[::1] sphere
    cdef const double[::1] wet
    cdef const double[::1] dwet
    cdef double[:, :, ::1] dFdu
    cdef double[:, :, ::1] K
    cdef double[:, :, ::1] Kwet

    def __init__(self, const double[:, ::1] pos, const double[:, ::1] vel, const double[:, ::1] uf,
                     const long[::1] node, const long[::1] parent, const double[::1] ct,
                     const double[::1] cn, const double[::1] c_sphere,
                     const unsigned char[::1] sphere, const double[::1] wet, const double[::1] dwet,
                     double[:, :, ::1] dFdu, double[:, :, ::1] K, double[:, :, ::1] Kwet) -> None:
        self.pos = pos
        self.vel = vel
        self.uf = uf
        self.node = node
        self.parent = parent
        self.ct = ct
        self.cn = cn
        self.c_sphere = c_sphere
        self.sphere = sphere
        self.wet = wet
        self.dwet = dwet
        self.dFdu = dFdu
        self.K = K
        self.Kwet = Kwet


    cdef void run_c(self) noexcept:
        cdef const double[:, ::1] pos = self.pos
        cdef const double[:, ::1] vel = self.vel
        cdef const double[:, ::1] uf = self.uf
        cdef const long[::1] node = self.node
        cdef const long[::1] parent = self.parent
        cdef const double[::1] ct = self.ct
        cdef const double[::1] cn = self.cn
        cdef const double[::1] c_sphere = self.c_sphere
        cdef const unsigned char[::1] sphere = self.sphere
        cdef const double[::1] wet = self.wet
        cdef const double[::1] dwet = self.dwet
        cdef double[:, :, ::1] dFdu = self.dFdu
        cdef double[:, :, ::1] K = self.K
        cdef double[:, :, ::1] Kwet = self.Kwet
        cdef Py_ssize_t b, B = node.shape[0], i, j, k, n
        cdef bint surface = wet.shape[0] > 0
        cdef double u[3]
        cdef double t[3]
        cdef double F[3]
        cdef double Du[9]
        cdef double Dt[9]
        cdef double L, ph, s
        with nogil:
            for b in range(B):
                n = node[b]
                for i in range(3):
                    u[i] = uf[n, i] - vel[n, i]
                L = axis_of(pos, n, parent[b], t)
                if sphere[b]:
                    isotropic_drag_jacobian(u, c_sphere[b], Du)
                    for i in range(9):
                        Dt[i] = 0.0
                else:
                    cylinder_drag_jacobian(u, t, ct[b], cn[b], Du, Dt)
                ph = 1.0
                if surface:
                    ph = wet[n]
                    if sphere[b]:
                        sphere_drag(u, c_sphere[b], F)
                    else:
                        cylinder_drag(u, t, ct[b], cn[b], F)
                    for i in range(3):
                        Kwet[b, i, 0] = 0.0
                        Kwet[b, i, 1] = 0.0
                        Kwet[b, i, 2] = F[i] * dwet[n]
                    for i in range(9):
                        Du[i] = Du[i] * ph
                        Dt[i] = Dt[i] * ph
                for i in range(3):
                    for j in range(3):
                        dFdu[b, i, j] = Du[3 * i + j]
                        s = 0.0
                        for k in range(3):
                            s += Dt[3 * i + k] * ((1.0 if k == j else 0.0) - t[k] * t[j])
                        K[b, i, j] = s / L


# ---------------------------------------------------------------------------- lumped bodies
def lumped_forces(vel, uf, node, c, wet, node_force) -> None:
    """Isotropic drag c |u| u [N] of each lumped body on u = u_f - v at its node, times the
    node's submerged fraction ``wet`` (N,) or empty, added to ``node_force`` (N,3)
    (``LumpedBodies.add_forces``); ``uf`` has at least N rows."""
    cdef Py_ssize_t B = nrows(node), N = nrows(vel), b, i, n
    cdef bint surface = none_or(wet, N, "wet") > 0
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef const double* U = rd(uf, -1, 3, "uf")
    cdef const index_t* nd = ri(node, B, "node")
    cdef const double* cc = rd(c, B, 0, "c")
    cdef const double* w = rd(wet, -1, 0, "wet")
    cdef double* f = wr(node_force, N, 3, "node_force")
    cdef double u[3]
    cdef double F[3]
    if nrows(uf) < N:
        raise ValueError("uf: at least a row per node")
    with nogil:
        for b in range(B):
            n = nd[b]
            for i in range(3):
                u[i] = U[3 * n + i] - v[3 * n + i]
            sphere_drag(u, cc[b], F)
            for i in range(3):
                f[3 * n + i] += F[i] * w[n] if surface else F[i]


def lumped_blocks(const double[:, ::1] vel, const double[:, ::1] uf, const long[::1] node,
                  const double[::1] c, const double[::1] wet, const double[::1] dwet,
                  double[:, :, ::1] dFdu, double[:, :, ::1] Kwet) -> None:
    """dFdu (B,3,3) of each lumped body's drag (added with sign -1 as dQ/du), scaled by the
    node's ``wet`` fraction, and with ``wet``/``dwet`` (N,) given Kwet (B,3,3) = F dphi/dz in
    the z column (``LumpedBodies.add_jacobian``)."""
    cdef Py_ssize_t b, B = node.shape[0], i, j, n
    cdef bint surface = wet.shape[0] > 0
    cdef double u[3]
    cdef double F[3]
    cdef double Du[9]
    cdef double ph
    with nogil:
        for b in range(B):
            n = node[b]
            for i in range(3):
                u[i] = uf[n, i] - vel[n, i]
            isotropic_drag_jacobian(u, c[b], Du)
            ph = 1.0
            if surface:
                ph = wet[n]
                sphere_drag(u, c[b], F)
                for i in range(3):
                    Kwet[b, i, 0] = 0.0
                    Kwet[b, i, 1] = 0.0
                    Kwet[b, i, 2] = F[i] * dwet[n]
            for i in range(3):
                for j in range(3):
                    dFdu[b, i, j] = Du[3 * i + j] * ph if surface else Du[3 * i + j]


# ---------------------------------------------------------------------------- quaternion columns


cdef class PointKernels:
    """``point_forces`` with the point bodies' constant arrays taken once (see
    :class:`RigidKernels`)."""
    cdef object keep
    cdef const index_t* node
    cdef const index_t* parent
    cdef const double* ct
    cdef const double* cn
    cdef const double* c_sphere
    cdef const unsigned char* sphere
    cdef Py_ssize_t B

    def __init__(self, node, parent, ct, cn, c_sphere, sphere) -> None:
        cdef Py_ssize_t B = nrows(node)
        self.keep = (node, parent, ct, cn, c_sphere, sphere)
        self.node, self.parent = ri(node, B, "node"), ri(parent, B, "parent")
        self.ct, self.cn, self.c_sphere = rd(ct, B, 0, "ct"), rd(cn, B, 0, "cn"), rd(c_sphere, B, 0, "c_sphere")
        self.sphere, self.B = ru8(sphere, B, "sphere"), B

    def forces(self, pos, vel, uf, wet, node_force) -> None:
        """``point_forces`` with this set's constants."""
        cdef Py_ssize_t N = nrows(pos)
        cdef bint surface = none_or(wet, N, "wet") > 0
        cdef const double* p = rd(pos, N, 3, "pos")
        cdef const double* v = rd(vel, N, 3, "vel")
        cdef const double* u = rd(uf, -1, 3, "uf")
        cdef const double* w = rd(wet, -1, 0, "wet")
        cdef double* f = wr(node_force, N, 3, "node_force")
        if nrows(uf) < N:
            raise ValueError("uf: at least a row per node")
        with nogil:
            point_forces_core(p, v, u, self.node, self.parent, self.ct, self.cn, self.c_sphere, self.sphere,
                              w, self.B, surface, f)


# ---------------------------------------------------------------------------- paper-rule blocks


def paper_place(idx, pts, node, home, slipped, pos, vel, P, V) -> None:
    """Block points ``pts`` of the blocks ``idx`` (indices into the block set's ``node``,
    ``home`` (K,3) [m] and ``slipped`` (K,), uint8 or bool): at home while held, at the node's
    horizontal position over the home depth once slipped, moving with the node horizontally
    (``PaperBlocks.place_points``)."""
    cdef Py_ssize_t K = nrows(idx), Ks = nrows(node), N = nrows(pos)
    cdef const index_t* i = ri(idx, K, "idx")
    cdef const index_t* p = ri(pts, K, "pts")
    cdef const index_t* nd = ri(node, Ks, "node")
    cdef const double* h = rd(home, Ks, 3, "home")
    cdef const unsigned char* s = ru8(slipped, Ks, "slipped")
    cdef const double* x = rd(pos, N, 3, "pos")
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef double* Po = wr(P, -1, 3, "P")
    cdef double* Vo = wr(V, nrows(P), 3, "V")
    with nogil:
        paper_place_core(i, p, nd, h, s, x, v, K, Po, Vo)


cdef class PaperKernels:
    """``paper_place`` with the group's blocks, their points, nodes and homes taken once (see
    :class:`RigidKernels`); the slip flags, which change, are passed per call."""
    cdef object keep
    cdef const index_t* idx
    cdef const index_t* pts
    cdef const index_t* node
    cdef const double* home
    cdef Py_ssize_t K, Ks

    def __init__(self, idx, pts, node, home) -> None:
        self.K, self.Ks = nrows(idx), nrows(node)
        self.keep = (idx, pts, node, home)
        self.idx, self.pts = ri(idx, self.K, "idx"), ri(pts, self.K, "pts")
        self.node, self.home = ri(node, self.Ks, "node"), rd(home, self.Ks, 3, "home")

    def place(self, slipped, pos, vel, P, V) -> None:
        """``paper_place`` with this group's constants."""
        cdef Py_ssize_t N = nrows(pos)
        cdef const unsigned char* s = ru8(slipped, self.Ks, "slipped")
        cdef const double* x = rd(pos, N, 3, "pos")
        cdef const double* v = rd(vel, N, 3, "vel")
        cdef double* Po = wr(P, -1, 3, "P")
        cdef double* Vo = wr(V, nrows(P), 3, "V")
        with nogil:
            paper_place_core(self.idx, self.pts, self.node, self.home, s, x, v, self.K, Po, Vo)


def rigid_wet(R, rb, eta, length, diameter, sphere, phi, dphi) -> None:
    """``RigidBodies.wet`` (``model.components.rigid_bodies``, the numpy reference): per body the
    submerged fraction into ``phi`` and dphi/dz [1/m] into ``dphi`` (B,), from the rotations R
    (B,3,3), the centres rb (B,3) [m], the elevation over them ``eta`` (B,) [m], the length and
    diameter (B,) [m] and the sphere flags (B,)."""
    cdef Py_ssize_t B = nrows(length)
    cdef const double* r = rd3(R, B, "R")
    cdef const double* c = rd(rb, B, 3, "rb")
    cdef const double* e = rd(eta, B, 0, "eta")
    cdef const double* L = rd(length, B, 0, "length")
    cdef const double* d = rd(diameter, B, 0, "diameter")
    cdef const unsigned char* sp = ru8(sphere, B, "sphere")
    cdef double* p = wr(phi, B, 0, "phi")
    cdef double* dp = wr(dphi, B, 0, "dphi")
    with nogil:
        rigid_wet_core(r, c, e, L, d, sp, B, p, dp)
