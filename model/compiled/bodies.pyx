"""Compiled kernels of the body groups (the numpy code is the reference):
``model.components.rigid_bodies`` (rigid buoys and socks, eq 15-24), ``point_bodies``
(point-mass buoys and socks) and ``touchdown`` (sock free end on the seabed).

Same formulas as the numpy modules, one loop over bodies instead of many small-array passes.
Arrays: B bodies; R (B,3,3) rotations body -> inertial (``model.rigid``); quaternions scalar
first; forces [N], torques [N m] in the body frame, velocities [m/s].
"""
from libc.math cimport sqrt, fabs

import numpy as np


cdef inline void rotation(const double[:, ::1] q, Py_ssize_t b, double[:, :, ::1] R) noexcept nogil:
    """R of the normalised quaternion q[b] (``model.rigid.rotation_matrices``)."""
    cdef double w = q[b, 0], x = q[b, 1], y = q[b, 2], z = q[b, 3]
    cdef double ww = w * w, xx = x * x, yy = y * y, zz = z * z
    cdef double n = ww + xx + yy + zz
    R[b, 0, 0] = (ww + xx - yy - zz) / n
    R[b, 0, 1] = (2.0 * x * y - 2.0 * w * z) / n
    R[b, 0, 2] = (2.0 * x * z + 2.0 * w * y) / n
    R[b, 1, 0] = (2.0 * x * y + 2.0 * w * z) / n
    R[b, 1, 1] = (ww - xx + yy - zz) / n
    R[b, 1, 2] = (2.0 * y * z - 2.0 * w * x) / n
    R[b, 2, 0] = (2.0 * x * z - 2.0 * w * y) / n
    R[b, 2, 1] = (2.0 * y * z + 2.0 * w * x) / n
    R[b, 2, 2] = (ww - xx - yy + zz) / n


cdef inline void cross3(const double* a, const double* c, double* out) noexcept nogil:
    out[0] = a[1] * c[2] - a[2] * c[1]
    out[1] = a[2] * c[0] - a[0] * c[2]
    out[2] = a[0] * c[1] - a[1] * c[0]


cdef inline void skew3(const double* v, double* S) noexcept nogil:
    """S (3x3 row major) with S @ c = v x c."""
    S[0], S[1], S[2] = 0.0, -v[2], v[1]
    S[3], S[4], S[5] = v[2], 0.0, -v[0]
    S[6], S[7], S[8] = -v[1], v[0], 0.0


cdef inline void cylinder_drag(const double* u, const double* t, double ct, double cn,
                               double* F) noexcept nogil:
    """F = ct |u_t| u_t + cn |u_n| u_n (``model.components.morison.drag_from_coefficients``)."""
    cdef double s = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
    cdef double n0 = u[0] - s * t[0], n1 = u[1] - s * t[1], n2 = u[2] - s * t[2]
    cdef double mag = sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    cdef double a = ct * fabs(s) * s, c = cn * mag
    F[0] = a * t[0] + c * n0
    F[1] = a * t[1] + c * n1
    F[2] = a * t[2] + c * n2


cdef inline void sphere_drag(const double* u, double c, double* F) noexcept nogil:
    """F = c |u| u."""
    cdef double m = c * sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    F[0], F[1], F[2] = m * u[0], m * u[1], m * u[2]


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
cdef void rigid_place_core(const double[:, ::1] quat, const double[:, ::1] rb, const double[:, ::1] vb,
                           const double[:, ::1] omega, const double[:, ::1] attach, double[:, :, ::1] R,
                           double[:, ::1] P, double[:, ::1] V) noexcept:
    cdef Py_ssize_t b, B = quat.shape[0], i
    cdef double ws[3]
    with nogil:
        for b in range(B):
            rotation(quat, b, R)
            cross3(&omega[b, 0], &attach[b, 0], ws)
            for i in range(3):
                P[b, i] = rb[b, i] + (R[b, i, 0] * attach[b, 0] + R[b, i, 1] * attach[b, 1]
                                      + R[b, i, 2] * attach[b, 2])
                V[b, i] = vb[b, i] + (R[b, i, 0] * ws[0] + R[b, i, 1] * ws[1] + R[b, i, 2] * ws[2])


def rigid_place(const double[:, ::1] quat, const double[:, ::1] rb, const double[:, ::1] vb,
                const double[:, ::1] omega, const double[:, ::1] attach, double[:, :, ::1] R,
                double[:, ::1] P, double[:, ::1] V) -> None:
    """Rotations R (B,3,3), attachment points P = r + R s [m] and their velocities
    V = v + R (w x s) [m/s] (``RigidBodies.place_points``)."""
    rigid_place_core(quat, rb, vb, omega, attach, R, P, V)


cdef void rigid_forces_core(const double[:, :, ::1] R, const double[:, ::1] F_line, const double[:, ::1] vb,
                            const double[:, ::1] uf, const double[:, ::1] af, const double[::1] ct,
                            const double[::1] cn, const double[::1] c_sphere, const unsigned char[::1] sphere,
                            const double[::1] weight, const double[:, ::1] fluid_inertia,
                            const double[:, ::1] attach, const double[::1] phi, const double[::1] rho_volume,
                            const double[::1] mass, double g, double[:, ::1] F, double[:, ::1] torque) noexcept:
    cdef Py_ssize_t b, B = R.shape[0], i
    cdef bint waves = af.shape[0] > 0, surface = phi.shape[0] > 0
    cdef double u[3]
    cdef double e3[3]
    cdef double Fd[3]
    cdef double ab[3]
    cdef double fb[3]
    cdef double ph
    with nogil:
        for b in range(B):
            for i in range(3):
                u[i] = uf[b, i] - vb[b, i]
                e3[i] = R[b, i, 2]
            if sphere[b]:
                sphere_drag(u, c_sphere[b], Fd)
            else:
                cylinder_drag(u, e3, ct[b], cn[b], Fd)
            for i in range(3):
                F[b, i] = F_line[b, i]
            ph = phi[b] if surface else 1.0
            if surface:
                F[b, 2] += (rho_volume[b] * ph - mass[b]) * g
                for i in range(3):
                    F[b, i] += ph * Fd[i]
            else:
                F[b, 2] += weight[b]
                for i in range(3):
                    F[b, i] += Fd[i]
            if waves:
                for i in range(3):       # body-frame fluid acceleration times (rho V + A)
                    ab[i] = (R[b, 0, i] * af[b, 0] + R[b, 1, i] * af[b, 1] + R[b, 2, i] * af[b, 2])
                    ab[i] = (ph * fluid_inertia[b, i] if surface else fluid_inertia[b, i]) * ab[i]
                for i in range(3):
                    F[b, i] += R[b, i, 0] * ab[0] + R[b, i, 1] * ab[1] + R[b, i, 2] * ab[2]
            for i in range(3):
                fb[i] = R[b, 0, i] * F_line[b, 0] + R[b, 1, i] * F_line[b, 1] + R[b, 2, i] * F_line[b, 2]
            cross3(&attach[b, 0], fb, &torque[b, 0])


def rigid_forces(const double[:, :, ::1] R, const double[:, ::1] F_line, const double[:, ::1] vb,
                 const double[:, ::1] uf, const double[:, ::1] af, const double[::1] ct,
                 const double[::1] cn, const double[::1] c_sphere, const unsigned char[::1] sphere,
                 const double[::1] weight, const double[:, ::1] fluid_inertia,
                 const double[:, ::1] attach, const double[::1] phi, const double[::1] rho_volume,
                 const double[::1] mass, double g, double[:, ::1] F, double[:, ::1] torque) -> None:
    """Total force F (B,3) [N] and body-frame torque of the line (B,3) [N m] on each body
    (``RigidBodies.add_forces``): line force at P, net weight, drag at the centre on u = u_f - v
    (cylinder about e3 or sphere), fluid inertia (rho V I + A) a_f. ``af`` empty: no waves.
    ``phi`` (B,) submerged fractions or empty (no free surface: fully wet, net weight
    ``weight``); with it the buoyancy rho_volume phi g, the drag and fluid inertia scale by phi."""
    rigid_forces_core(R, F_line, vb, uf, af, ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, phi,
                      rho_volume, mass, g, F, torque)


cdef void rigid_rates_core(const double[:, :, ::1] R, const double[:, ::1] F, const double[:, ::1] torque,
                           const double[:, ::1] inv_m, const double[:, ::1] inertia,
                           const double[:, ::1] quat, const double[:, ::1] omega, double[:, ::1] dv,
                           double[:, ::1] domega, double[:, ::1] dquat) noexcept:
    cdef Py_ssize_t b, B = R.shape[0], i
    cdef double fb[3]
    cdef double Jw[3]
    cdef double g[3]
    cdef double qw, qx, qy, qz, w0, w1, w2
    with nogil:
        for b in range(B):
            for i in range(3):
                fb[i] = (R[b, 0, i] * F[b, 0] + R[b, 1, i] * F[b, 1] + R[b, 2, i] * F[b, 2]) * inv_m[b, i]
            for i in range(3):
                dv[b, i] = R[b, i, 0] * fb[0] + R[b, i, 1] * fb[1] + R[b, i, 2] * fb[2]
                Jw[i] = inertia[b, i] * omega[b, i]
            cross3(&omega[b, 0], Jw, g)
            for i in range(3):
                domega[b, i] = (torque[b, i] - g[i]) / inertia[b, i]
            qw, qx, qy, qz = quat[b, 0], quat[b, 1], quat[b, 2], quat[b, 3]
            w0, w1, w2 = omega[b, 0], omega[b, 1], omega[b, 2]
            dquat[b, 0] = 0.5 * (-qx * w0 - qy * w1 - qz * w2)
            dquat[b, 1] = 0.5 * (qw * w0 + qy * w2 - qz * w1)
            dquat[b, 2] = 0.5 * (qw * w1 + qz * w0 - qx * w2)
            dquat[b, 3] = 0.5 * (qw * w2 + qx * w1 - qy * w0)


def rigid_rates(const double[:, :, ::1] R, const double[:, ::1] F, const double[:, ::1] torque,
                const double[:, ::1] inv_m, const double[:, ::1] inertia,
                const double[:, ::1] quat, const double[:, ::1] omega, double[:, ::1] dv,
                double[:, ::1] domega, double[:, ::1] dquat) -> None:
    """dv = R D^-1 R^T F (D = m + A, inv_m its inverse (B,3) [1/kg]), J dw/dt = tau - w x J w
    and dq/dt = 1/2 q ⊗ (0, w) (``RigidBodies.add_rates``)."""
    rigid_rates_core(R, F, torque, inv_m, inertia, quat, omega, dv, domega, dquat)



def rigid_point_maps(const double[:, :, ::1] R, const double[:, ::1] omega,
                     const double[:, ::1] attach, double[:, :, ::1] G, double[:, :, ::1] Gw) -> None:
    """Rotation columns of the attachment points' maps (B,3,w>=6): G[:, :, 3:] = -R [s]x,
    Gw[:, :, 3:] = -R [w x s]x (``RigidBodies.move_point_maps``)."""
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


def rigid_blocks(const double[:, :, ::1] R, const double[:, ::1] F_line, const double[:, ::1] vb,
                 const double[:, ::1] uf, const double[:, ::1] af, const double[:, ::1] acc,
                 const double[::1] ct, const double[::1] cn, const double[::1] c_sphere,
                 const unsigned char[::1] sphere, const double[:, ::1] fluid_inertia,
                 const double[:, ::1] added, const double[:, ::1] attach, const double[::1] phi,
                 const double[::1] dphi, const double[::1] rho_g_volume, double[:, :, ::1] Kd,
                 double[:, :, ::1] dFdu) -> None:
    """Diagonal blocks of each body (``RigidBodies.add_jacobian``): Kd (B,6,6) of dQ/dq (the drag
    axis' rotation, the line's rotating arm, with a free surface the waterplane stiffness and
    the drag's, fluid inertia's and wet added mass' dphi/dz) and dFdu (B,3,3) of the drag
    (the caller adds it with sign -1 as dQ/du). ``phi``, ``dphi`` (B,) or empty (no free
    surface); ``acc`` (B,3) the bodies' accelerations [m/s^2] (read with a free surface)."""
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


def rigid_body_rows(const long[::1] ci, const long[::1] brow, const long[::1] bdiag,
                    long n_nodes, const double[:, ::1] Jinv, double[:, :, ::1] Aq,
                    double[:, :, ::1] Au, const double[:, :, ::1] R, const double[:, ::1] Dinv,
                    const double[:, ::1] acc, const double[:, ::1] omega,
                    const double[:, ::1] inertia) -> None:
    """In place, the rows of the bodies in the generalised-force sums Aq, Au (U,6,6) -> dacc/dq,
    dacc/du (``RigidBodies.accelerations``): on the pairs ``brow`` (those of a body row,
    ``ci[p] - n_nodes`` the body) the translation rows times R D^-1 R^T (Dinv (B,3) [1/kg]),
    the rotation rows times Jinv (B,3) [1/(kg m^2)]; on each body's diagonal pair ``bdiag`` the
    rotation derivative of M^-1 F and the gyroscopic term. Other pairs are not touched."""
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
    cdef double[:, ::1] Minv = np.empty((B, 9))        # R D^-1 R^T per body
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
    taken once here: a call passes only what changes per evaluation (each array argument of a
    kernel call costs a buffer acquisition, which for these short loops costs more than the
    loop). Same arrays and meaning as those functions' arguments."""
    cdef const double[::1] ct, cn, c_sphere, weight, rho_volume, mass
    cdef const unsigned char[::1] sphere
    cdef const double[:, ::1] fluid_inertia, attach, inertia
    cdef double g

    def __init__(self, const double[::1] ct, const double[::1] cn, const double[::1] c_sphere,
                 const unsigned char[::1] sphere, const double[::1] weight,
                 const double[:, ::1] fluid_inertia, const double[:, ::1] attach,
                 const double[::1] rho_volume, const double[::1] mass, double g,
                 const double[:, ::1] inertia) -> None:
        self.ct, self.cn, self.c_sphere, self.sphere, self.weight = ct, cn, c_sphere, sphere, weight
        self.fluid_inertia, self.attach, self.rho_volume, self.mass = fluid_inertia, attach, rho_volume, mass
        self.g, self.inertia = g, inertia

    def place(self, const double[:, ::1] quat, const double[:, ::1] rb, const double[:, ::1] vb,
              const double[:, ::1] omega, double[:, :, ::1] R, double[:, ::1] P,
              double[:, ::1] V) -> None:
        """``rigid_place`` with this set's attachment points."""
        rigid_place_core(quat, rb, vb, omega, self.attach, R, P, V)

    def forces(self, const double[:, :, ::1] R, const double[:, ::1] F_line, const double[:, ::1] vb,
               const double[:, ::1] uf, const double[:, ::1] af, const double[::1] phi,
               double[:, ::1] F, double[:, ::1] torque) -> None:
        """``rigid_forces`` with this set's constants."""
        rigid_forces_core(R, F_line, vb, uf, af, self.ct, self.cn, self.c_sphere, self.sphere,
                          self.weight, self.fluid_inertia, self.attach, phi, self.rho_volume,
                          self.mass, self.g, F, torque)

    def rates(self, const double[:, :, ::1] R, const double[:, ::1] F, const double[:, ::1] torque,
              const double[:, ::1] inv_m, const double[:, ::1] quat, const double[:, ::1] omega,
              double[:, ::1] dv, double[:, ::1] domega, double[:, ::1] dquat) -> None:
        """``rigid_rates`` with this set's rotational inertia."""
        rigid_rates_core(R, F, torque, inv_m, self.inertia, quat, omega, dv, domega, dquat)


# ---------------------------------------------------------------------------- sock touchdown
cdef bint touchdown_forces_core(const double[:, :, ::1] R, const double[:, ::1] rb,
                                const double[:, ::1] bottom, const unsigned char[::1] sock, double kE,
                                double depth, double[::1] contact, double[:, ::1] F,
                                double[:, ::1] torque) noexcept:
    cdef Py_ssize_t b, B = R.shape[0], i
    cdef double h, Fc
    cdef double fb[3]
    cdef double tq[3]
    cdef bint any_touch = False
    with nogil:
        for b in range(B):
            contact[b] = 0.0
            if not sock[b]:
                continue
            h = rb[b, 2] + (R[b, 2, 0] * bottom[b, 0] + R[b, 2, 1] * bottom[b, 1]
                            + R[b, 2, 2] * bottom[b, 2]) + depth
            if h < 0:
                any_touch = True
                Fc = -kE * h
                contact[b] = Fc
                F[b, 2] += Fc
                for i in range(3):
                    fb[i] = Fc * R[b, 2, i]
                cross3(&bottom[b, 0], fb, tq)
                for i in range(3):
                    torque[b, i] += tq[i]
    return any_touch


def touchdown_forces(const double[:, :, ::1] R, const double[:, ::1] rb,
                     const double[:, ::1] bottom, const unsigned char[::1] sock, double kE,
                     double depth, double[::1] contact, double[:, ::1] F,
                     double[:, ::1] torque) -> bool:
    """Penalty reaction k_E max(0, -h) [N] of each sock's free end Q at height h above the seabed
    into ``contact`` (B,), added to F[:, 2] and as the body-frame torque Q x R^T F_c
    (``SockTouchdown.add_forces``); True when a sock touches."""
    return touchdown_forces_core(R, rb, bottom, sock, kE, depth, contact, F, torque)


cdef class TouchdownKernels:
    """``touchdown_forces`` with the socks' free ends, flags, k_E and depth taken once (see
    :class:`RigidKernels`)."""
    cdef const double[:, ::1] bottom
    cdef const unsigned char[::1] sock
    cdef double kE, depth

    def __init__(self, const double[:, ::1] bottom, const unsigned char[::1] sock, double kE,
                 double depth) -> None:
        self.bottom, self.sock, self.kE, self.depth = bottom, sock, kE, depth

    def forces(self, const double[:, :, ::1] R, const double[:, ::1] rb, double[::1] contact,
               double[:, ::1] F, double[:, ::1] torque) -> bool:
        """``touchdown_forces`` with this set's constants."""
        return touchdown_forces_core(R, rb, self.bottom, self.sock, self.kE, self.depth, contact, F,
                                     torque)


def touchdown_blocks(const double[:, :, ::1] R, const double[:, ::1] bottom,
                     const double[::1] contact, const long[::1] socks, double kE,
                     double[:, :, ::1] K) -> None:
    """Blocks (S,6,6) of the socks ``socks`` (``SockTouchdown.add_jacobian``):
    G_Q^T (-k_E e_z e_z^T) G_Q + [Q]x [R^T F_c]x where in contact, zero elsewhere."""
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


cdef void point_forces_core(const double[:, ::1] pos, const double[:, ::1] vel, const double[:, ::1] uf,
                            const long[::1] node, const long[::1] parent, const double[::1] ct,
                            const double[::1] cn, const double[::1] c_sphere, const unsigned char[::1] sphere,
                            const double[::1] wet, double[:, ::1] node_force) noexcept:
    cdef Py_ssize_t b, B = node.shape[0], i, n
    cdef bint surface = wet.shape[0] > 0
    cdef double u[3]
    cdef double t[3]
    cdef double F[3]
    with nogil:
        for b in range(B):
            n = node[b]
            for i in range(3):
                u[i] = uf[n, i] - vel[n, i]
            if sphere[b]:
                sphere_drag(u, c_sphere[b], F)
            else:
                axis_of(pos, n, parent[b], t)
                cylinder_drag(u, t, ct[b], cn[b], F)
            for i in range(3):
                node_force[n, i] += F[i] * wet[n] if surface else F[i]


def point_forces(const double[:, ::1] pos, const double[:, ::1] vel, const double[:, ::1] uf,
                 const long[::1] node, const long[::1] parent, const double[::1] ct,
                 const double[::1] cn, const double[::1] c_sphere, const unsigned char[::1] sphere,
                 const double[::1] wet, double[:, ::1] node_force) -> None:
    """Drag of each point body (on u = u_f - v at its node, about the parent -> node axis; a
    sphere isotropic), times the node's submerged fraction ``wet`` (N,) or empty (fully wet),
    added to ``node_force`` (N,3) [N] (``PointBodies.add_forces``)."""
    point_forces_core(pos, vel, uf, node, parent, ct, cn, c_sphere, sphere, wet, node_force)


def point_blocks(const double[:, ::1] pos, const double[:, ::1] vel, const double[:, ::1] uf,
                 const long[::1] node, const long[::1] parent, const double[::1] ct,
                 const double[::1] cn, const double[::1] c_sphere, const unsigned char[::1] sphere,
                 const double[::1] wet, const double[::1] dwet, double[:, :, ::1] dFdu,
                 double[:, :, ::1] K, double[:, :, ::1] Kwet) -> None:
    """Blocks of each point body (``PointBodies.add_jacobian``): dFdu (B,3,3) of the drag
    (added with sign -1 as dQ/du), K (B,3,3) = dF/dt (I - t t^T)/L of the axis' dependence on the
    node (-K on the parent; zero for a sphere) and, with ``wet``/``dwet`` (N,) given, Kwet
    (B,3,3) = F dphi/dz in the z column; dFdu and K are scaled by phi."""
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
def lumped_forces(const double[:, ::1] vel, const double[:, ::1] uf, const long[::1] node,
                  const double[::1] c, const double[::1] wet, double[:, ::1] node_force) -> None:
    """Isotropic drag c |u| u [N] of each lumped body on u = u_f - v at its node, times the
    node's submerged fraction ``wet`` (N,) or empty, added to ``node_force`` (N,3)
    (``LumpedBodies.add_forces``)."""
    cdef Py_ssize_t b, B = node.shape[0], i, n
    cdef bint surface = wet.shape[0] > 0
    cdef double u[3]
    cdef double F[3]
    with nogil:
        for b in range(B):
            n = node[b]
            for i in range(3):
                u[i] = uf[n, i] - vel[n, i]
            sphere_drag(u, c[b], F)
            for i in range(3):
                node_force[n, i] += F[i] * wet[n] if surface else F[i]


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
    cdef const long[::1] node, parent
    cdef const double[::1] ct, cn, c_sphere
    cdef const unsigned char[::1] sphere

    def __init__(self, const long[::1] node, const long[::1] parent, const double[::1] ct,
                 const double[::1] cn, const double[::1] c_sphere,
                 const unsigned char[::1] sphere) -> None:
        self.node, self.parent, self.ct, self.cn, self.c_sphere = node, parent, ct, cn, c_sphere
        self.sphere = sphere

    def forces(self, const double[:, ::1] pos, const double[:, ::1] vel, const double[:, ::1] uf,
               const double[::1] wet, double[:, ::1] node_force) -> None:
        """``point_forces`` with this set's constants."""
        point_forces_core(pos, vel, uf, self.node, self.parent, self.ct, self.cn, self.c_sphere,
                          self.sphere, wet, node_force)


# ---------------------------------------------------------------------------- paper-rule blocks
cdef void paper_place_core(const long[::1] idx, const long[::1] pts, const long[::1] node,
                           const double[:, ::1] home, const unsigned char[::1] slipped,
                           const double[:, ::1] pos, const double[:, ::1] vel, double[:, ::1] P,
                           double[:, ::1] V) noexcept:
    cdef Py_ssize_t k, K = idx.shape[0], b, p, n
    with nogil:
        for k in range(K):
            b, p = idx[k], pts[k]
            if slipped[b]:
                n = node[b]
                P[p, 0], P[p, 1], P[p, 2] = pos[n, 0], pos[n, 1], home[b, 2]
                V[p, 0], V[p, 1] = vel[n, 0], vel[n, 1]
            else:
                P[p, 0], P[p, 1], P[p, 2] = home[b, 0], home[b, 1], home[b, 2]
                V[p, 0], V[p, 1] = 0.0, 0.0
            V[p, 2] = 0.0


def paper_place(const long[::1] idx, const long[::1] pts, const long[::1] node,
                const double[:, ::1] home, const unsigned char[::1] slipped,
                const double[:, ::1] pos, const double[:, ::1] vel, double[:, ::1] P,
                double[:, ::1] V) -> None:
    """Block points ``pts`` of the blocks ``idx`` (indices into the block set's ``node``,
    ``home`` (K,3) [m] and ``slipped`` (K,)): at home while held, at the node's horizontal
    position over the home depth once slipped, moving with the node horizontally
    (``PaperBlocks.place_points``)."""
    paper_place_core(idx, pts, node, home, slipped, pos, vel, P, V)


cdef class PaperKernels:
    """``paper_place`` with the group's blocks, their points, nodes and homes taken once (see
    :class:`RigidKernels`); the slip flags, which change, are passed per call."""
    cdef const long[::1] idx, pts, node
    cdef const double[:, ::1] home

    def __init__(self, const long[::1] idx, const long[::1] pts, const long[::1] node,
                 const double[:, ::1] home) -> None:
        self.idx, self.pts, self.node, self.home = idx, pts, node, home

    def place(self, const unsigned char[::1] slipped, const double[:, ::1] pos,
              const double[:, ::1] vel, double[:, ::1] P, double[:, ::1] V) -> None:
        """``paper_place`` with this group's constants."""
        paper_place_core(self.idx, self.pts, self.node, self.home, slipped, pos, vel, P, V)
