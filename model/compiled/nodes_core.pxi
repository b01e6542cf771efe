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
    [1/m] into ``dwet`` (N,), from s = eta - z (eta (N,) [m] over the node, pos (N,3) [m]) and
    its shape code and size (N,) [m] (``wet_fraction``, surface_core.pxi)."""
    cdef Py_ssize_t i
    cdef double d
    for i in range(N):
        wet[i] = wet_fraction(shape[i], eta[i] - pos[3 * i + 2], size[i], &d)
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
