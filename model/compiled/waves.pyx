"""Compiled kernels of ``model.waves`` and ``model.current`` (the numpy code there is the reference).

Regular waves (Airy, second-order Stokes) in one loop over the points: phase, ramp, surface,
Wheeler stretching or clip, velocity and local acceleration, plus the current. Per point one
sin/cos pair and two exponentials: cosh and sinh of k(z+h) come from e^{k(z+h)-kh} and
e^{-k(z+h)-kh}, the second harmonic's from their squares, cos 2θ and sin 2θ from cos θ, sin θ.
The irregular sea (a sum of Airy components) takes each component's sin/cos once per point.

NaN in a point propagates to its outputs (the comparisons are written so that NaN fails them),
as in the numpy reference, so the solver sees a non-finite state.
"""
from libc.math cimport cos, sin, exp, expm1, nearbyint, pow, M_PI


cdef inline double ramp_value(double t, double T, double *dr) noexcept nogil:
    """r = ½(1 − cos(π t/T)) on 0 < t < T, 0 before, 1 after (1 for T = 0); dr/dt [1/s] into dr."""
    cdef double s
    if T == 0.0:
        dr[0] = 0.0
        return 1.0
    s = t / T
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    if t > 0.0 and t < T:
        dr[0] = 0.5 * M_PI / T * sin(M_PI * s)
    else:
        dr[0] = 0.0
    return 0.5 * (1.0 - cos(M_PI * s))


def ramp(double t, double ramp_time):
    """(r, dr/dt [1/s]) of the wave ramp at time t [s] (``model.waves.base.Wave.ramp``)."""
    cdef double dr
    cdef double r = ramp_value(t, ramp_time, &dr)
    return r, dr


def regular(const double[:, ::1] P, double t, double k, double omega, double dx, double dy,
            double phase, double depth, double ramp_time, double e1, double e1t, double e2,
            double e2t, double a1, double a2, double f2, bint wheeler, bint add, double cx,
            double cy, double[:, ::1] vel, double[:, ::1] acc, double[::1] eta) -> None:
    """Velocity [m/s] and local acceleration [m/s²] of a regular wave at the points P (M,3) [m]
    and time t [s] into ``vel`` and ``acc`` (M,3), the ramped surface elevation [m] above each
    point into ``eta`` (M,). ``vel`` gets the current: ``add`` True adds the wave to what is
    there (a depth-dependent current), False writes (cx, cy, 0) [m/s] plus the wave.

    The unramped wave (``model.waves.stokes2`` notation, θ = k (d·x) − ω t + φ0):
    η = e1 cos θ + e2 cos 2θ, ∂η/∂t = e1t sin θ + e2t sin 2θ, and along the direction d
    u = a1 C1 cos θ + a2 C2 cos 2θ, w = a1 S1 sin θ + a2 S2 sin 2θ with C1, S1 = cosh, sinh(kζ)/sinh(kh),
    C2, S2 = f2 cosh, sinh(2kζ)/sinh(2kh), ζ = z + h. Airy: e2 = e2t = a2 = 0.
    """
    cdef Py_ssize_t i, M = P.shape[0]
    cdef double h = depth, kh = k * depth, r, dr
    # 1/sinh(kh) and f2/sinh(2kh) with the factors e^{-kh}, e^{-2kh} moved into the exponentials
    cdef double inv1 = 1.0 / -expm1(-2.0 * kh), inv2 = f2 / -expm1(-4.0 * kh), inv_he
    cdef double e2kh = exp(-2.0 * kh)      # e^{kζ-kh} e^{-kζ-kh}
    cdef double th, c, s, c2, s2, eta0, eta0t, et, ett, z, zs, dzs, q, ep, em, ep2, em2
    cdef double C1, S1, C2, S2, u, w, ut, wt, uz, wz, du, dw
    cdef bint second = a2 != 0.0 or e2 != 0.0
    with nogil:
        r = ramp_value(t, ramp_time, &dr)
        for i in range(M):
            th = k * (dx * P[i, 0] + dy * P[i, 1]) - omega * t + phase
            c = cos(th)
            s = sin(th)
            if second:
                c2 = c * c - s * s
                s2 = 2.0 * s * c
                eta0 = e1 * c + e2 * c2
                eta0t = e1t * s + e2t * s2
            else:
                c2 = s2 = 0.0
                eta0 = e1 * c
                eta0t = e1t * s
            et = r * eta0
            eta[i] = et
            z = P[i, 2]
            if z < -h:
                z = -h
            if wheeler:
                ett = dr * eta0 + r * eta0t
                inv_he = 1.0 / (h + et)
                zs = h * (z + h) * inv_he - h
                if zs > 0.0:
                    zs = 0.0
                if z < et and z > -h:
                    dzs = -(zs + h) * inv_he * ett
                else:
                    dzs = 0.0
            else:
                zs = z
                if zs > 0.0:
                    zs = 0.0
                dzs = 0.0
            q = k * (zs + h)
            ep = exp(q - kh)
            em = e2kh / ep if ep > 1e-290 else exp(-q - kh)     # deep water: ep underflows
            C1 = (ep + em) * inv1
            S1 = (ep - em) * inv1
            u = a1 * C1 * c
            w = a1 * S1 * s
            ut = a1 * C1 * s
            wt = a1 * S1 * c
            uz = wt
            wz = ut
            if second:
                ep2 = ep * ep
                em2 = em * em
                C2 = (ep2 + em2) * inv2
                S2 = (ep2 - em2) * inv2
                u = u + a2 * C2 * c2
                w = w + a2 * S2 * s2
                ut = ut + 2.0 * a2 * C2 * s2
                wt = wt + 2.0 * a2 * S2 * c2
                uz = wt
                wz = ut
            ut = omega * ut
            wt = -omega * wt
            uz = k * uz
            wz = k * wz
            du = r * (ut + uz * dzs) + dr * u
            dw = r * (wt + wz * dzs) + dr * w
            if add:
                vel[i, 0] += r * u * dx
                vel[i, 1] += r * u * dy
                vel[i, 2] += r * w
            else:
                vel[i, 0] = cx + r * u * dx
                vel[i, 1] = cy + r * u * dy
                vel[i, 2] = r * w
            acc[i, 0] = du * dx
            acc[i, 1] = du * dy
            acc[i, 2] = dw


def regular_surface(const double[:] x, const double[:] y, const double[:] t, double k,
                    double omega, double dx, double dy, double phase, double ramp_time, double e1,
                    double e2, double[::1] eta) -> None:
    """Ramped surface elevation η [m] of a regular wave at (x[i], y[i]) [m], time t[i] [s]
    (all (M,), any strides: columns and broadcast views) into ``eta`` (M,);
    η0 = e1 cos θ + e2 cos 2θ as in :func:`regular`."""
    cdef Py_ssize_t i, M = x.shape[0]
    cdef double th, c, s, r = 0.0, dr, t_last = 0.0
    with nogil:
        for i in range(M):
            if i == 0 or t[i] != t_last:        # one time for all points, usually
                t_last = t[i]
                r = ramp_value(t_last, ramp_time, &dr)
            th = k * (dx * x[i] + dy * y[i]) - omega * t[i] + phase
            if e2 != 0.0:
                c = cos(th)
                s = sin(th)
                eta[i] = r * (e1 * c + e2 * (c * c - s * s))
            else:
                eta[i] = r * (e1 * cos(th))


def current_power(const double[:, ::1] P, double speed, double dx, double dy, double depth,
                  double inv_exponent, double[:, ::1] vel) -> None:
    """Power-law current u = U ((z+h)/h)^(1/α) along (dx, dy), (z+h)/h clipped to [0, 1], into
    ``vel`` (M,3) [m/s] at the points P (M,3) [m] (``model.current.Current``)."""
    cdef Py_ssize_t i, M = P.shape[0]
    cdef double s, u
    with nogil:
        for i in range(M):
            s = (P[i, 2] + depth) / depth
            if s < 0.0:
                s = 0.0
            elif s > 1.0:
                s = 1.0
            u = speed * pow(s, inv_exponent)
            vel[i, 0] = u * dx
            vel[i, 1] = u * dy
            vel[i, 2] = 0.0


def current_table(const double[:, ::1] P, const double[::1] zr, const double[::1] speed,
                  const double[::1] direction_rad, double[:, ::1] vel) -> None:
    """Depth-table current into ``vel`` (M,3) [m/s] at the points P (M,3) [m]: speed [m/s] and
    direction [rad] interpolated linearly in z between the rows ``zr`` (increasing) [m], the end
    rows held beyond (as ``numpy.interp``)."""
    cdef Py_ssize_t i, j, M = P.shape[0], R = zr.shape[0]
    cdef double z, f, u, b
    with nogil:
        for i in range(M):
            z = P[i, 2]
            if z <= zr[0]:
                u, b = speed[0], direction_rad[0]
            elif z >= zr[R - 1]:
                u, b = speed[R - 1], direction_rad[R - 1]
            elif z == z:
                j = 0
                while zr[j + 1] <= z:
                    j += 1
                f = (z - zr[j]) / (zr[j + 1] - zr[j])
                u = speed[j] + f * (speed[j + 1] - speed[j])
                b = direction_rad[j] + f * (direction_rad[j + 1] - direction_rad[j])
            else:               # NaN
                u = b = z
            vel[i, 0] = u * cos(b)
            vel[i, 1] = u * sin(b)
            vel[i, 2] = 0.0


def irregular(const double[:, ::1] P, double t, const double[:, ::1] comp, Py_ssize_t n_shallow,
              double depth, double ramp_time, bint wheeler, bint add, double cx, double cy,
              double[:, ::1] vel, double[:, ::1] acc, double[::1] eta, double[:, ::1] work) -> None:
    """Velocity [m/s] and local acceleration [m/s²] of a sum of Airy components at the points
    P (M,3) [m] and time t [s] into ``vel``, ``acc`` (M,3), the ramped elevation [m] above each
    point into ``eta`` (M,); the current as in :func:`regular`. Double precision throughout.

    ``comp`` (17, N): per component j the rows kx, ky [rad/m], φ, ω [rad/s], k [rad/m], a [m],
    a ω [m/s], e^{−2kh} (0 for the deep ones j >= ``n_shallow``), then with A = a ω/(1 − e^{−2kh})
    and the heading (dx, dy): A dx, A dy (cosh·cos), A (sinh·sin), A k dx, A k dy, −A ω (sinh·cos),
    A ω dx, A ω dy, A k (cosh·sin) — the columns of ``model.waves.irregular``'s products.
    Each component's sin/cos is taken once per point (kept in ``work`` (3, N)), for the surface
    (Wheeler) and the field; cosh, sinh(k(z+h))/sinh(kh) from e^{kz} and e^{−2kh}/e^{kz}.
    """
    cdef Py_ssize_t i, j, M = P.shape[0], N = comp.shape[1]
    cdef double h = depth, r, dr, x, y, z, zs, dzs, et, ett, eta0, eta0t, inv_he, th, c, s
    cdef double e1, e2, ch, sh, vx, vy, vz, axx, ayy, azz, zx, zy, zz, du
    cdef double two_pi = 2.0 * M_PI
    cdef const double[::1] kx = comp[0], ky = comp[1], phi = comp[2], om = comp[3], kk = comp[4]
    cdef const double[::1] amp = comp[5], aws = comp[6], e2h = comp[7]
    cdef const double[::1] cc_x = comp[8], cc_y = comp[9], ss_z = comp[10]
    cdef const double[::1] sc_x = comp[11], sc_y = comp[12], sc_z = comp[13]
    cdef const double[::1] cs_x = comp[14], cs_y = comp[15], cs_z = comp[16]
    cdef double[::1] b = work[0], cw = work[1], sw = work[2]
    with nogil:
        r = ramp_value(t, ramp_time, &dr)
        for j in range(N):              # time part of the phase, reduced to [−π, π]
            th = phi[j] - om[j] * t
            b[j] = th - two_pi * nearbyint(th / two_pi)
        for i in range(M):
            x, y = P[i, 0], P[i, 1]
            eta0 = eta0t = 0.0
            for j in range(N):
                th = kx[j] * x + ky[j] * y + b[j]
                c = cos(th)
                s = sin(th)
                cw[j] = c
                sw[j] = s
                eta0 = eta0 + amp[j] * c
                eta0t = eta0t + aws[j] * s
            et = r * eta0
            eta[i] = et
            z = P[i, 2]
            if z < -h:
                z = -h
            if wheeler:
                ett = dr * eta0 + r * eta0t
                inv_he = 1.0 / (h + et)
                zs = h * (z + h) * inv_he - h
                if zs > 0.0:
                    zs = 0.0
                if z < et and z > -h:
                    dzs = -(zs + h) * inv_he * ett
                else:
                    dzs = 0.0
            else:
                zs = z
                if zs > 0.0:
                    zs = 0.0
                dzs = 0.0
            vx = vy = vz = axx = ayy = azz = zx = zy = zz = 0.0
            for j in range(N):
                e1 = exp(kk[j] * zs)
                if j < n_shallow:
                    e2 = e2h[j] / e1
                    ch = e1 + e2
                    sh = e1 - e2
                else:
                    ch = sh = e1
                c = cw[j]
                s = sw[j]
                vx = vx + cc_x[j] * (ch * c)
                vy = vy + cc_y[j] * (ch * c)
                vz = vz + ss_z[j] * (sh * s)
                zx = zx + sc_x[j] * (sh * c)
                zy = zy + sc_y[j] * (sh * c)
                azz = azz + sc_z[j] * (sh * c)
                axx = axx + cs_x[j] * (ch * s)
                ayy = ayy + cs_y[j] * (ch * s)
                zz = zz + cs_z[j] * (ch * s)
            # acceleration r (∂u/∂t + ∂u/∂z dzs/dt) + r' u; velocity r u
            acc[i, 0] = r * (axx + zx * dzs) + dr * vx
            acc[i, 1] = r * (ayy + zy * dzs) + dr * vy
            acc[i, 2] = r * (azz + zz * dzs) + dr * vz
            if add:
                vel[i, 0] += r * vx
                vel[i, 1] += r * vy
                vel[i, 2] += r * vz
            else:
                vel[i, 0] = cx + r * vx
                vel[i, 1] = cy + r * vy
                vel[i, 2] = r * vz


def irregular_surface(const double[:] x, const double[:] y, const double[:] t,
                      const double[:, ::1] comp, double ramp_time, double[::1] eta) -> None:
    """Ramped elevation η = r Σ a_j cos θ_j [m] at (x[i], y[i]) [m], time t[i] [s] (any strides)
    into ``eta`` (M,); ``comp`` as in :func:`irregular`."""
    cdef Py_ssize_t i, j, M = x.shape[0], N = comp.shape[1]
    cdef double r = 0.0, dr, t_last = 0.0, e, xi, yi, ti
    cdef const double[::1] kx = comp[0], ky = comp[1], phi = comp[2], om = comp[3], amp = comp[5]
    with nogil:
        for i in range(M):
            xi, yi, ti = x[i], y[i], t[i]
            if i == 0 or ti != t_last:
                t_last = ti
                r = ramp_value(ti, ramp_time, &dr)
            e = 0.0
            for j in range(N):
                e = e + amp[j] * cos(kx[j] * xi + ky[j] * yi - om[j] * ti + phi[j])
            eta[i] = r * e
