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
