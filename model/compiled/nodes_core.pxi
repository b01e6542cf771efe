# The node phases of the f path (``model.system.System.evaluate``: node loads, Newton's law at
# the nodes), included by nodes.pyx and explicit.pyx: one source for both.


cdef inline void node_loads_core(const double* pf, const double* weight, const double* inertia,
                                 const double* a, Py_ssize_t M, double* f) noexcept nogil:
    """f = pf + weight (+ inertia * a unless a is NULL) over the M = 3N node entries [N]."""
    cdef Py_ssize_t m
    for m in range(M):
        f[m] = pf[m] + weight[m]
    if a != NULL:
        for m in range(M):
            f[m] = f[m] + inertia[m] * a[m]


cdef inline void node_rates_core(const double* xs, const double* f, const double* mass,
                                 Py_ssize_t pos0, Py_ssize_t vel0, Py_ssize_t M,
                                 double* d) noexcept nogil:
    """The node rows of dx: position rates = the velocities of x, accelerations f / mass."""
    cdef Py_ssize_t m
    for m in range(M):
        d[pos0 + m] = xs[vel0 + m]
        d[vel0 + m] = f[m] / mass[m]


cdef inline void wet_fractions_core(const index_t* shape, const double* size, const double* eta,
                                    const double* pos, Py_ssize_t N, double* wet,
                                    double* dwet) noexcept nogil:
    """``FreeSurface.wet_nodes``: per node its submerged fraction phi into ``wet`` and dphi/dz
    [1/m] into ``dwet`` (N,), from s = eta - z (eta (N,) [m] over the node, pos (N,3) [m]):
    shape 0 a line's smoothstep over its diameter, 1 a sphere's cap, 2 a bar's linear fraction
    (``size`` (N,) [m]: diameter, radius, vertical extent)."""
    cdef Py_ssize_t i
    cdef double s, r, w, h, r3, phi, d
    for i in range(N):
        s = eta[i] - pos[3 * i + 2]
        r = size[i]
        if shape[i] == 1:               # sphere: h = clip(r + s, 0, 2r)
            h = r + s
            if h < 0.0:
                h = 0.0
            elif h > 2.0 * r:
                h = 2.0 * r
            r3 = 4.0 * (r * r * r)
            phi = h * h * (3.0 * r - h) / r3
            d = 3.0 * h * (2.0 * r - h) / r3
        elif shape[i] == 2:             # bar: linear over its extent
            w = s / r + 0.5
            d = 1.0 / r if w > 0.0 and w < 1.0 else 0.0
            phi = 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
        else:                           # line: smoothstep over its diameter
            w = s / r + 0.5
            if w < 0.0:
                w = 0.0
            elif w > 1.0:
                w = 1.0
            phi = w * w * (3.0 - 2.0 * w)
            d = 6.0 * w * (1.0 - w) / r
        wet[i] = phi
        dwet[i] = -d


cdef inline void wet_loads_core(const double* pf, const double* wet, const double* volume,
                                const double* added, const double* mass, double rho, double g,
                                const double* a, Py_ssize_t N, double* f,
                                double* mass_eff) noexcept nogil:
    """``FreeSurface.add_node_loads`` on the segments' forces pf (nodes' rows): f = pf plus the
    wet part's net weight (rho V phi - m) g in z and fluid inertia (rho V + A) phi a (unless a
    is NULL), and the effective node mass m + phi A [kg] into ``mass_eff`` (N,)."""
    cdef Py_ssize_t i, k
    cdef double phi, c
    for i in range(N):
        phi = wet[i]
        f[3 * i] = pf[3 * i]
        f[3 * i + 1] = pf[3 * i + 1]
        f[3 * i + 2] = pf[3 * i + 2] + (rho * volume[i] * phi - mass[i]) * g
        if a != NULL:
            c = (rho * volume[i] + added[i]) * phi
            for k in range(3):
                f[3 * i + k] = f[3 * i + k] + c * a[3 * i + k]
        mass_eff[i] = mass[i] + phi * added[i]


cdef inline void node_rates_wet_core(const double* xs, const double* f, const double* mass_eff,
                                     Py_ssize_t pos0, Py_ssize_t vel0, Py_ssize_t N,
                                     double* d) noexcept nogil:
    """``node_rates_core`` with one mass per node (N,) [kg] (a free surface's m + phi A)."""
    cdef Py_ssize_t i, k
    for i in range(N):
        for k in range(3):
            d[pos0 + 3 * i + k] = xs[vel0 + 3 * i + k]
            d[vel0 + 3 * i + k] = f[3 * i + k] / mass_eff[i]
