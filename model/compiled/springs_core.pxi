# The segment kernels of the f path (tension-only springs, paper eq 7-10), included by
# springs.pyx and explicit.pyx: one source for both (the numpy reference is
# model.components.springs.axial_springs).

from libc.math cimport sqrt


cdef void state_core(const double* P, const double* V, const index_t* a, const index_t* b,
                     const double* L0, const double* k, const double* c, Py_ssize_t S,
                     double* length, double* tangent, unsigned char* taut, double* tension,
                     double* rel_vel) noexcept nogil:
    cdef Py_ssize_t s, i, j
    cdef double d0, d1, d2, L, inv, t0, t1, t2, v0, v1, v2, rate
    for s in range(S):
        i, j = 3 * a[s], 3 * b[s]
        d0 = P[j] - P[i]
        d1 = P[j + 1] - P[i + 1]
        d2 = P[j + 2] - P[i + 2]
        L = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / (L if L > 1e-12 else 1e-12)
        t0, t1, t2 = d0 * inv, d1 * inv, d2 * inv
        v0 = V[j] - V[i]
        v1 = V[j + 1] - V[i + 1]
        v2 = V[j + 2] - V[i + 2]
        length[s] = L
        tangent[3 * s], tangent[3 * s + 1], tangent[3 * s + 2] = t0, t1, t2
        rel_vel[3 * s], rel_vel[3 * s + 1], rel_vel[3 * s + 2] = v0, v1, v2
        if L > L0[s]:
            rate = t0 * v0 + t1 * v1 + t2 * v2
            taut[s] = 1
            tension[s] = k[s] * (L - L0[s]) + c[s] * rate
        else:
            taut[s] = 0
            tension[s] = 0.0


cdef void end_forces_core(const double* tension, const double* tangent, const index_t* a,
                          const index_t* b, Py_ssize_t S, double* point_force) noexcept nogil:
    cdef Py_ssize_t s, i, j, m
    cdef double f
    for s in range(S):
        i, j = 3 * a[s], 3 * b[s]
        for m in range(3):
            f = tension[s] * tangent[3 * s + m]
            point_force[i + m] += f
            point_force[j + m] -= f
