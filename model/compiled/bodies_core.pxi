# The body kernels of the f path (rigid bodies: placing the attachment points, forces,
# Newton-Euler rates; point bodies' drag; paper-rule blocks' points; sock touchdown), included
# by bodies.pyx and explicit.pyx: one source for both (the numpy references are
# model.components.rigid_bodies, .point_bodies, .block_paper and .touchdown).

from libc.math cimport sqrt, fabs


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


cdef inline void rotation_of(const double* q, double* R) noexcept nogil:
    """R (3x3 row major) of the normalised quaternion q (4) (``model.rigid.rotation_matrices``)."""
    cdef double w = q[0], x = q[1], y = q[2], z = q[3]
    cdef double ww = w * w, xx = x * x, yy = y * y, zz = z * z
    cdef double n = ww + xx + yy + zz
    R[0] = (ww + xx - yy - zz) / n
    R[1] = (2.0 * x * y - 2.0 * w * z) / n
    R[2] = (2.0 * x * z + 2.0 * w * y) / n
    R[3] = (2.0 * x * y + 2.0 * w * z) / n
    R[4] = (ww - xx + yy - zz) / n
    R[5] = (2.0 * y * z - 2.0 * w * x) / n
    R[6] = (2.0 * x * z - 2.0 * w * y) / n
    R[7] = (2.0 * y * z + 2.0 * w * x) / n
    R[8] = (ww - xx - yy + zz) / n


cdef void rigid_place_core(const double* quat, const double* rb, const double* vb, const double* omega,
                           const double* attach, Py_ssize_t B, double* R, double* P,
                           double* V) noexcept nogil:
    cdef Py_ssize_t b, i
    cdef double ws[3]
    cdef double* Rb
    cdef const double* s
    for b in range(B):
        Rb, s = R + 9 * b, attach + 3 * b
        rotation_of(quat + 4 * b, Rb)
        cross3(omega + 3 * b, s, ws)
        for i in range(3):
            P[3 * b + i] = rb[3 * b + i] + (Rb[3 * i] * s[0] + Rb[3 * i + 1] * s[1] + Rb[3 * i + 2] * s[2])
            V[3 * b + i] = vb[3 * b + i] + (Rb[3 * i] * ws[0] + Rb[3 * i + 1] * ws[1] + Rb[3 * i + 2] * ws[2])


cdef void rigid_forces_core(const double* R, const double* F_line, const double* vb, const double* uf,
                            const double* af, const double* ct, const double* cn, const double* c_sphere,
                            const unsigned char* sphere, const double* weight,
                            const double* fluid_inertia, const double* attach, const double* phi,
                            const double* rho_volume, const double* mass, double g, Py_ssize_t B,
                            bint waves, bint surface, double* F, double* torque) noexcept nogil:
    cdef Py_ssize_t b, i
    cdef double u[3]
    cdef double e3[3]
    cdef double Fd[3]
    cdef double ab[3]
    cdef double fb[3]
    cdef double ph
    cdef const double* Rb
    cdef const double* Fl
    cdef const double* a
    cdef double* Fo
    for b in range(B):
        Rb, Fl, Fo = R + 9 * b, F_line + 3 * b, F + 3 * b
        for i in range(3):
            u[i] = uf[3 * b + i] - vb[3 * b + i]
            e3[i] = Rb[3 * i + 2]
        if sphere[b]:
            sphere_drag(u, c_sphere[b], Fd)
        else:
            cylinder_drag(u, e3, ct[b], cn[b], Fd)
        for i in range(3):
            Fo[i] = Fl[i]
        ph = phi[b] if surface else 1.0
        if surface:
            Fo[2] += (rho_volume[b] * ph - mass[b]) * g
            for i in range(3):
                Fo[i] += ph * Fd[i]
        else:
            Fo[2] += weight[b]
            for i in range(3):
                Fo[i] += Fd[i]
        if waves:
            a = af + 3 * b
            for i in range(3):       # body-frame fluid acceleration times (rho V + A)
                ab[i] = Rb[i] * a[0] + Rb[3 + i] * a[1] + Rb[6 + i] * a[2]
                ab[i] = (ph * fluid_inertia[3 * b + i] if surface else fluid_inertia[3 * b + i]) * ab[i]
            for i in range(3):
                Fo[i] += Rb[3 * i] * ab[0] + Rb[3 * i + 1] * ab[1] + Rb[3 * i + 2] * ab[2]
        for i in range(3):
            fb[i] = Rb[i] * Fl[0] + Rb[3 + i] * Fl[1] + Rb[6 + i] * Fl[2]
        cross3(attach + 3 * b, fb, torque + 3 * b)


cdef void rigid_rates_core(const double* R, const double* F, const double* torque, const double* inv_m,
                           const double* inertia, const double* quat, const double* omega, Py_ssize_t B,
                           double* dv, double* domega, double* dquat) noexcept nogil:
    cdef Py_ssize_t b, i
    cdef double fb[3]
    cdef double Jw[3]
    cdef double g[3]
    cdef double qw, qx, qy, qz, w0, w1, w2
    cdef const double* Rb
    cdef const double* Fb
    cdef const double* w
    for b in range(B):
        Rb, Fb, w = R + 9 * b, F + 3 * b, omega + 3 * b
        for i in range(3):
            fb[i] = (Rb[i] * Fb[0] + Rb[3 + i] * Fb[1] + Rb[6 + i] * Fb[2]) * inv_m[3 * b + i]
        for i in range(3):
            dv[3 * b + i] = Rb[3 * i] * fb[0] + Rb[3 * i + 1] * fb[1] + Rb[3 * i + 2] * fb[2]
            Jw[i] = inertia[3 * b + i] * w[i]
        cross3(w, Jw, g)
        for i in range(3):
            domega[3 * b + i] = (torque[3 * b + i] - g[i]) / inertia[3 * b + i]
        qw, qx, qy, qz = quat[4 * b], quat[4 * b + 1], quat[4 * b + 2], quat[4 * b + 3]
        w0, w1, w2 = w[0], w[1], w[2]
        dquat[4 * b] = 0.5 * (-qx * w0 - qy * w1 - qz * w2)
        dquat[4 * b + 1] = 0.5 * (qw * w0 + qy * w2 - qz * w1)
        dquat[4 * b + 2] = 0.5 * (qw * w1 + qz * w0 - qx * w2)
        dquat[4 * b + 3] = 0.5 * (qw * w2 + qx * w1 - qy * w0)


cdef bint touchdown_forces_core(const double* R, const double* rb, const double* bottom,
                                const unsigned char* sock, double kE, double depth, Py_ssize_t B,
                                double* contact, double* F, double* torque) noexcept nogil:
    cdef Py_ssize_t b, i
    cdef double h, Fc
    cdef double fb[3]
    cdef double tq[3]
    cdef bint any_touch = False
    cdef const double* Rb
    cdef const double* q
    for b in range(B):
        contact[b] = 0.0
        if not sock[b]:
            continue
        Rb, q = R + 9 * b, bottom + 3 * b
        h = rb[3 * b + 2] + (Rb[6] * q[0] + Rb[7] * q[1] + Rb[8] * q[2]) + depth
        if h < 0:
            any_touch = True
            Fc = -kE * h
            contact[b] = Fc
            F[3 * b + 2] += Fc
            for i in range(3):
                fb[i] = Fc * Rb[6 + i]
            cross3(q, fb, tq)
            for i in range(3):
                torque[3 * b + i] += tq[i]
    return any_touch


cdef void point_forces_core(const double* pos, const double* vel, const double* uf, const index_t* node,
                            const index_t* parent, const double* ct, const double* cn,
                            const double* c_sphere, const unsigned char* sphere, const double* wet,
                            Py_ssize_t B, bint surface, double* node_force) noexcept nogil:
    cdef Py_ssize_t b, i, n, j
    cdef double u[3]
    cdef double t[3]
    cdef double F[3]
    cdef double d0, d1, d2, L
    for b in range(B):
        n = node[b]
        for i in range(3):
            u[i] = uf[3 * n + i] - vel[3 * n + i]
        if sphere[b]:
            sphere_drag(u, c_sphere[b], F)
        else:               # unit axis from the parent node to the body's node (``axis_of``)
            j = parent[b]
            d0, d1, d2 = pos[3 * n] - pos[3 * j], pos[3 * n + 1] - pos[3 * j + 1], pos[3 * n + 2] - pos[3 * j + 2]
            L = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if L < 1e-12:
                L = 1e-12
            t[0], t[1], t[2] = d0 / L, d1 / L, d2 / L
            cylinder_drag(u, t, ct[b], cn[b], F)
        for i in range(3):
            node_force[3 * n + i] += F[i] * wet[n] if surface else F[i]


cdef void paper_place_core(const index_t* idx, const index_t* pts, const index_t* node, const double* home,
                           const unsigned char* slipped, const double* pos, const double* vel,
                           Py_ssize_t K, double* P, double* V) noexcept nogil:
    cdef Py_ssize_t k, b, p, n
    for k in range(K):
        b, p = idx[k], 3 * pts[k]
        if slipped[b]:
            n = 3 * node[b]
            P[p], P[p + 1], P[p + 2] = pos[n], pos[n + 1], home[3 * b + 2]
            V[p], V[p + 1] = vel[n], vel[n + 1]
        else:
            P[p], P[p + 1], P[p + 2] = home[3 * b], home[3 * b + 1], home[3 * b + 2]
            V[p], V[p + 1] = 0.0, 0.0
        V[p + 2] = 0.0


cdef inline double np_max(double a, double b) noexcept nogil:
    """``np.maximum(a, b)``: a where a >= b or a is NaN."""
    return a if (a >= b or a != a) else b


cdef void coulomb_place_core(const index_t* idx, const index_t* pts, const double* home,
                             const double* z, Py_ssize_t K, double* P, double* V) noexcept nogil:
    """``CoulombBlocks.place_points``: a block point at its horizontal position z (K,2) [m]
    and its home height, at rest."""
    cdef Py_ssize_t k, p
    for k in range(K):
        p = 3 * pts[k]
        P[p], P[p + 1], P[p + 2] = z[2 * k], z[2 * k + 1], home[3 * idx[k] + 2]
        V[p], V[p + 1], V[p + 2] = 0.0, 0.0, 0.0


cdef void coulomb_rates_core(const index_t* idx, const index_t* segment, const double* friction,
                             const double* weight, const double* c_s, const double* tension,
                             const double* tangent, Py_ssize_t K, double* dz) noexcept nogil:
    """``CoulombBlocks.add_rates``: dz/dt = (T_H - mu (W - T_V))+ / c_s along the pull, the same
    operations in the same order as its numpy code."""
    cdef Py_ssize_t k, b, sg
    cdef double f0, f1, f2, TH, cap, excess, inv, rate
    for k in range(K):
        b = idx[k]
        sg = segment[b]
        f0 = -(tension[sg] * tangent[3 * sg])           # the line pulls the block toward the node
        f1 = -(tension[sg] * tangent[3 * sg + 1])
        f2 = -(tension[sg] * tangent[3 * sg + 2])
        TH = sqrt(f0 * f0 + f1 * f1)
        cap = friction[b] * np_max(weight[b] - f2, 0.0)
        excess = np_max(TH - cap, 0.0)
        inv = np_max(TH, 1e-12)
        rate = excess / c_s[k]
        dz[2 * k] = rate * (f0 / inv)
        dz[2 * k + 1] = rate * (f1 / inv)


cdef void rigid_wet_core(const double* R, const double* rb, const double* eta, const double* length,
                         const double* diameter, const unsigned char* sphere, Py_ssize_t B,
                         double* phi, double* dphi) noexcept nogil:
    """``RigidBodies.wet``: per body its submerged fraction and dphi/dz [1/m] (B,) from s = eta
    - z_centre (eta (B,) [m] over the centres, rb (B,3) [m]): a sphere's cap of radius d/2, else
    a bar over the cylinder's vertical extent L |t_z| + d sqrt(1 - t_z^2) (R (B,3,3): t_z = R22)."""
    cdef Py_ssize_t b
    cdef double s, az, ext, d
    for b in range(B):
        s = eta[b] - rb[3 * b + 2]
        if sphere[b]:
            phi[b] = wet_fraction(1, s, 0.5 * diameter[b], &d)
        else:
            az = R[9 * b + 8]
            ext = length[b] * fabs(az) + diameter[b] * sqrt(max(1.0 - az * az, 0.0))
            phi[b] = wet_fraction(2, s, ext, &d)
        dphi[b] = -d
