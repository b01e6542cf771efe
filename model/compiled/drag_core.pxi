# The drag and seabed kernels of the f path, included by drag.pyx and explicit.pyx: one source
# for both (the numpy references are model.components.morison, .segment_drag and .seabed).

from libc.math cimport fabs, sqrt


cdef inline void cylinder_local(const double* u, const double* t, double ct, double cn,
                                double* F, double* dFdu, double* dFdt) noexcept nogil:
    """Force F (3) [N] and, if dFdu is not NULL, the row-major blocks dF/du, dF/dt (3x3) of one
    element (``model.components.morison.cylinder_drag_jacobian``)."""
    cdef double s = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
    cdef double un[3]
    cdef double Dn[9]
    cdef double Dt_[3]
    cdef double mag, inv, cta
    cdef int r, q
    un[0] = u[0] - s * t[0]
    un[1] = u[1] - s * t[1]
    un[2] = u[2] - s * t[2]
    mag = sqrt(un[0] * un[0] + un[1] * un[1] + un[2] * un[2])
    cta = ct * fabs(s)
    for r in range(3):
        F[r] = cta * s * t[r] + cn * mag * un[r]
    if dFdu == NULL:
        return
    inv = 1.0 / (mag if mag > 1e-12 else 1e-12)
    # Dn = d(|u_n| u_n)/du_n = |u_n| I + u_n u_n^T/|u_n|, and Dn t
    for r in range(3):
        for q in range(3):
            Dn[3 * r + q] = (mag if r == q else 0.0) + un[r] * un[q] * inv
    for r in range(3):
        Dt_[r] = Dn[3 * r] * t[0] + Dn[3 * r + 1] * t[1] + Dn[3 * r + 2] * t[2]
    # dF/du = 2 ct |s| t t^T + cn Dn (I - t t^T);
    # dF/dt = ct |s| (s I + 2 t u^T) - cn Dn (s I + t u^T)
    for r in range(3):
        for q in range(3):
            dFdu[3 * r + q] = 2.0 * cta * t[r] * t[q] + cn * (Dn[3 * r + q] - Dt_[r] * t[q])
            dFdt[3 * r + q] = cta * ((s if r == q else 0.0) + 2.0 * t[r] * u[q]) \
                - cn * (s * Dn[3 * r + q] + Dt_[r] * u[q])


cdef inline void segment_drag_core(const double* U, const double* v, const index_t* nd,
                                   const index_t* sl, const double* ln, const double* tg,
                                   const double* t, const double* c, Py_ssize_t E,
                                   const double* w, double* f_out, double* h_out) noexcept nogil:
    """Half-segment drag of ends 0..E-1 added to f_out (and h_out unless NULL), scaled by the
    node's wet fraction unless w is NULL (``segment_drag_forces``)."""
    cdef double uu[3]
    cdef double f[3]
    cdef double phi, L
    cdef Py_ssize_t e, n, s
    cdef int r
    for e in range(E):
        n, s = nd[e], sl[e]
        for r in range(3):
            uu[r] = U[3 * n + r] - v[3 * n + r]
        L = ln[s]
        cylinder_local(uu, tg + 3 * s, t[e] * L, c[e] * L, f, NULL, NULL)
        phi = w[n] if w != NULL else 1.0
        for r in range(3):
            if w != NULL:
                f[r] = f[r] * phi
            f_out[3 * n + r] += f[r]
            if h_out != NULL:
                h_out[3 * n + r] += f[r]


cdef inline void seabed_core(const double* p, const double* v, const index_t* nd, const double* kk,
                             const double* cc, Py_ssize_t M, double depth, double* f) noexcept nogil:
    """k pen - c z' on the z of each node nd[i] below z = -depth (``seabed_forces``)."""
    cdef Py_ssize_t i, n
    cdef double pen
    for i in range(M):
        n = nd[i]
        pen = -depth - p[3 * n + 2]
        if pen > 0:
            f[3 * n + 2] += kk[i] * pen - cc[i] * v[3 * n + 2]


cdef inline void knot_drag_core(const double* U, const double* v, const double* cc, Py_ssize_t N,
                                const double* w, double* f, double* h) noexcept nogil:
    """Sphere drag c |u| u, u = U - v, on nodes 0..N-1 times their wet fraction unless w is
    NULL, added to f (and h unless NULL) (``knot_drag_forces``)."""
    cdef Py_ssize_t n
    cdef double u0, u1, u2, cm
    for n in range(N):
        u0 = U[3 * n] - v[3 * n]
        u1 = U[3 * n + 1] - v[3 * n + 1]
        u2 = U[3 * n + 2] - v[3 * n + 2]
        cm = cc[n] * sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if w != NULL:
            u0, u1, u2 = cm * u0 * w[n], cm * u1 * w[n], cm * u2 * w[n]
        else:
            u0, u1, u2 = cm * u0, cm * u1, cm * u2
        f[3 * n] += u0
        f[3 * n + 1] += u1
        f[3 * n + 2] += u2
        if h != NULL:
            h[3 * n] += u0
            h[3 * n + 1] += u1
            h[3 * n + 2] += u2
