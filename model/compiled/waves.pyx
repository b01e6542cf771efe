"""Compiled kernels of ``model.waves`` and ``model.current`` (the numpy code there is the reference).

Regular waves (Airy, second-order Stokes) in one pass over the points, four at a time on AVX2
(two on any other x86-64: ``vector_isa``): phase, ramp, surface, Wheeler stretching or clip,
velocity and local acceleration, plus the current. Per point one sin/cos pair and one
exponential: cosh and sinh of k(z+h) come from e^{k(z+h)-kh} and e^{-k(z+h)-kh} =
e^{-2kh}/e^{k(z+h)-kh}, the second harmonic's from their squares, cos 2θ and sin 2θ from cos θ,
sin θ. The irregular sea (a sum of Airy components) takes each component's sin/cos once per
point, four components at a time. sin/cos and exp there are polynomials on reduced arguments
(``wave_kernels.h``), as accurate as libm to a few ulp.

NaN in a point propagates to its outputs (the comparisons are written so that NaN fails them),
as in the numpy reference, so the solver sees a non-finite state.
"""
from libc.math cimport cos, sin, exp, expm1, nearbyint, pow, M_PI

include "arrays.pxi"


include "waves_core.pxi"


def ramp(double t, double ramp_time):
    """(r, dr/dt [1/s]) of the wave ramp at time t [s] (``model.waves.base.Wave.ramp``)."""
    cdef double dr
    cdef double r = ramp_value(t, ramp_time, &dr)
    return r, dr


def regular(P, double t, wave, bint wheeler, bint add, double cx, double cy, vel, acc, eta) -> None:
    """Velocity [m/s] and local acceleration [m/s²] of a regular wave at the points P (M,3) [m]
    and time t [s] into ``vel`` and ``acc`` (M,3), the ramped surface elevation [m] above each
    point into ``eta`` (M,). ``vel`` gets the current: ``add`` True adds the wave to what is
    there (a depth-dependent current), False writes (cx, cy, 0) [m/s] plus the wave. Arrays
    float64, C-contiguous.

    ``wave`` (14,): k [rad/m], ω [rad/s], direction dx, dy, phase φ0 [rad], depth h [m], ramp
    time [s], then e1, e1t, e2, e2t, a1, a2, f2 (``Wave.kernel_constants``). The unramped wave
    (``model.waves.stokes2`` notation, θ = k (d·x) − ω t + φ0): η = e1 cos θ + e2 cos 2θ,
    ∂η/∂t = e1t sin θ + e2t sin 2θ, and along the direction d u = a1 C1 cos θ + a2 C2 cos 2θ,
    w = a1 S1 sin θ + a2 S2 sin 2θ with C1, S1 = cosh, sinh(kζ)/sinh(kh), C2, S2 = f2 cosh,
    sinh(2kζ)/sinh(2kh), ζ = z + h. Airy: e2 = e2t = a2 = 0. Per point one sin/cos pair and one
    exponential: e^{-kζ-kh} = e^{-2kh}/e^{kζ-kh}, the second harmonic's from their squares and
    cos 2θ, sin 2θ from cos θ, sin θ.
    """
    cdef Py_ssize_t M = nrows(P)
    cdef double prm[19]
    cdef const double* w = rd(wave, 14, 0, "wave (the 14 parameters k, omega, dx, dy, phase, depth, "
                                           "ramp_time, e1 .. f2)")
    cdef const double* p = rd(P, M, 3, "P")
    cdef double* v = wr(vel, M, 3, "vel")
    cdef double* a = wr(acc, M, 3, "acc")
    cdef double* e = wr(eta, M, 0, "eta")
    if M == 0:
        return
    regular_parameters(w, t, cx, cy, prm)
    with nogil:
        wv_regular(p, M, t, prm, wheeler, add, v, a, e)


cdef class RegularWave:
    """:func:`regular` for one wave (its 14 parameters copied once) and one stretching, with
    its outputs made here: the fluid call of an evaluation in one step."""
    cdef double wave[14]
    cdef bint wheeler

    def __init__(self, wave, bint wheeler) -> None:
        cdef const double* w = rd(wave, 14, 0, "wave")
        cdef int m
        for m in range(14):
            self.wave[m] = w[m]
        self.wheeler = wheeler

    def fluid(self, P, double t, current):
        """(velocity (M,3) [m/s], local acceleration (M,3) [m/s²], ramped elevation (M,) [m]) at
        the points P (M,3) [m] and time t [s], new arrays; ``current`` the (3,) velocity of a
        uniform current or the (M,3) one at the points (then added to in place and returned as
        the velocity)."""
        cdef Py_ssize_t M = nrows(P)
        cdef const double* p = rd(P, M, 3, "P")
        cdef const double* c
        cdef double prm[19]
        cdef cnp.ndarray vel, acc = empty_rows(M, 3), eta = empty_rows(M, 0)
        cdef bint add = nrows(current) == M and cnp.PyArray_NDIM(<cnp.ndarray>current) == 2
        if add:             # a depth-dependent current: the wave is added to it
            vel = checked(current, cnp.NPY_DOUBLE, M, 3, True, "current")
            regular_parameters(self.wave, t, 0.0, 0.0, prm)
        else:
            c = rd(current, 3, 0, "current (3,) or (M, 3)")
            vel = empty_rows(M, 3)
            regular_parameters(self.wave, t, c[0], c[1], prm)
        if M:
            with nogil:
                wv_regular(p, M, t, prm, self.wheeler, add, <double*>cnp.PyArray_DATA(vel),
                           <double*>cnp.PyArray_DATA(acc), <double*>cnp.PyArray_DATA(eta))
        return vel, acc, eta


def regular_surface(const double[:] x, const double[:] y, const double[:] t, double k,
                    double omega, double dx, double dy, double phase, double ramp_time, double e1,
                    double e2, double[::1] eta) -> None:
    """Ramped surface elevation η [m] of a regular wave at (x[i], y[i]) [m], time t[i] [s]
    (all (M,), any strides: columns and broadcast views; ``t`` of length 1: one time for every
    point) into ``eta`` (M,); η0 = e1 cos θ + e2 cos 2θ as in :func:`regular`."""
    cdef Py_ssize_t i, M = x.shape[0], it = 0 if t.shape[0] == 1 else 1
    cdef double th, c, s, r = 0.0, dr, t_last = 0.0, ti
    if y.shape[0] != M or eta.shape[0] != M or (it and t.shape[0] != M):
        raise ValueError("x, y, eta (M,) and t (M,) or (1,)")
    with nogil:
        for i in range(M):
            ti = t[i * it]
            if i == 0 or ti != t_last:        # one time for all points, usually
                t_last = ti
                r = ramp_value(ti, ramp_time, &dr)
            th = k * (dx * x[i] + dy * y[i]) - omega * ti + phase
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


def vector_sincos(const double[::1] x, double[::1] s, double[::1] c) -> None:
    """sin, cos of x by the wave kernels' vector polynomials, those of ``vector_isa`` (for the tests)."""
    if s.shape[0] != x.shape[0] or c.shape[0] != x.shape[0]:
        raise ValueError("x, s, c: one length")
    if x.shape[0]:
        wv_sincos_array(&x[0], &s[0], &c[0], x.shape[0])


def vector_exp(const double[::1] x, double[::1] e) -> None:
    """e^x for x <= 0 (clamped at -708) by the wave kernels' polynomial, that of ``vector_isa``
    (for the tests)."""
    if e.shape[0] != x.shape[0]:
        raise ValueError("x, e: one length")
    if x.shape[0]:
        wv_exp_array(&x[0], &e[0], x.shape[0])


def vector_sincos_single(const double[::1] x, float[::1] s, float[::1] c) -> None:
    """sin, cos of x in single precision as the single-precision sea takes them (x reduced to a
    quadrant in double, then float polynomials), those of ``vector_isa`` (for the tests)."""
    if s.shape[0] != x.shape[0] or c.shape[0] != x.shape[0]:
        raise ValueError("x, s, c: one length")
    if x.shape[0]:
        wv_fsincos_array(&x[0], &s[0], &c[0], x.shape[0])


def vector_exp_single(const float[::1] x, float[::1] e) -> None:
    """e^x in single precision for x <= 0 (clamped at -87), that of ``vector_isa`` (for the tests)."""
    if e.shape[0] != x.shape[0]:
        raise ValueError("x, e: one length")
    if x.shape[0]:
        wv_fexp_array(&x[0], &e[0], x.shape[0])


def irregular(const double[:, ::1] P, double t, const double[:, ::1] comp,
              double depth, double ramp_time, bint wheeler, bint add, double cx, double cy,
              double[:, ::1] vel, double[:, ::1] acc, double[::1] eta, double[:, ::1] work,
              const float[:, ::1] single=None) -> None:
    """Velocity [m/s] and local acceleration [m/s²] of a sum of Airy components at the points
    P (M,3) [m] and time t [s] into ``vel``, ``acc`` (M,3), the ramped elevation [m] above each
    point into ``eta`` (M,); the current as in :func:`regular`. Double precision throughout.

    ``comp`` (17, N), N a multiple of 4 (zero-amplitude components pad it): per component j
    the rows kx, ky [rad/m], φ, ω [rad/s], k [rad/m], a [m], a ω [m/s], e^{−2kh} (0 where k h
    is so large that e^{−k(z+2h)} is below round-off), then with A = a ω/(1 − e^{−2kh}) and the
    heading (dx, dy):
    A dx, A dy (cosh·cos), A (sinh·sin), A k dx, A k dy, −A ω (sinh·cos), A ω dx, A ω dy, A k
    (cosh·sin) — the columns of ``model.waves.irregular``'s products. Each component's sin/cos is
    taken once per point (kept in ``work`` (3, N)) for the surface (Wheeler) and the field;
    cosh, sinh(k(z+h))/sinh(kh) from e^{kz} and e^{−2kh}/e^{kz}.

    ``single`` (13, N) float32, N a multiple of 8 (``model.waves.irregular``'s single rows: a,
    a ω, k, e^{−2kh} and the nine field rows): the sums in single precision on twice the lanes,
    the phases still reduced in double (``wave.precision = "single"``); None: double.
    """
    cdef Py_ssize_t M = P.shape[0], N = comp.shape[1]
    cdef const float* sp = NULL
    if N % 4 or work.shape[1] != N or work.shape[0] < 3 or comp.shape[0] != 17:
        raise ValueError("comp (17, N) with N a multiple of 4 and work (3, N)")
    if single is not None:
        if single.shape[0] != 13 or single.shape[1] != N or N % 8:
            raise ValueError(f"single: the (13, {N}) float rows with N a multiple of 8, got "
                             f"({single.shape[0]}, {single.shape[1]})")
        sp = &single[0, 0] if N else NULL
    if vel.shape[0] != M or acc.shape[0] != M or eta.shape[0] != M:
        raise ValueError(f"vel, acc (M, 3) and eta (M,) for the M = {M} points")
    if M == 0 or N == 0:
        return
    with nogil:
        irregular_core(&P[0, 0], M, t, &comp[0, 0], sp, N, depth, ramp_time, wheeler, add, cx, cy,
                       &vel[0, 0], &acc[0, 0], &eta[0], &work[0, 0])


def irregular_surface(const double[:] x, const double[:] y, const double[:] t,
                      const double[:, ::1] comp, double ramp_time, double[::1] eta) -> None:
    """Ramped elevation η = r Σ a_j cos θ_j [m] at (x[i], y[i]) [m], time t[i] [s] (any strides;
    ``t`` of length 1: one time for every point) into ``eta`` (M,); ``comp`` as in
    :func:`irregular`."""
    cdef Py_ssize_t i, M = x.shape[0], N = comp.shape[1], it = 0 if t.shape[0] == 1 else 1
    cdef double r = 0.0, dr, t_last = 0.0, ti
    if y.shape[0] != M or eta.shape[0] != M or (it and t.shape[0] != M):
        raise ValueError("x, y, eta (M,) and t (M,) or (1,)")
    if N % 4:
        raise ValueError("comp (17, N) with N a multiple of 4")
    if M == 0 or N == 0:
        eta[:] = 0.0
        return
    with nogil:
        for i in range(M):
            ti = t[i * it]
            if i == 0 or ti != t_last:
                t_last = ti
                r = ramp_value(ti, ramp_time, &dr)
            eta[i] = r * wv_irregular_eta(x[i], y[i], ti, &comp[0, 0], N)
