# The norms and searches of the solvers' compiled loops (esdirk.pyx: sdirk's stages,
# explicit.pyx: rk45's steps), as model.solvers.base computes them: one source for both.

from libc.math cimport sqrt, fabs, isfinite, isnan
from libc.stdint cimport uint64_t
from libc.string cimport memcpy
from scipy.linalg.cython_blas cimport ddot


cdef inline double rms(const double* w, int n) noexcept nogil:
    """rms_norm of model.solvers.base: sqrt(w . w) / sqrt(n) (w . w by BLAS, as numpy's)."""
    cdef int inc = 1
    return sqrt(ddot(&n, <double*>w, &inc, <double*>w, &inc)) / sqrt(<double>n)


cdef inline bint all_finite(const double* v, Py_ssize_t n) noexcept nogil:
    """No NaN or inf among v's n entries. Those are the doubles whose exponent bits are all
    ones; adding one to the exponent field carries into the sign bit for them only, so one OR
    over the n sums tells: integer operations, which the compiler vectorizes (isfinite's float
    compares, one branch per entry, were 7 instructions an entry)."""
    cdef uint64_t acc = 0, b
    cdef uint64_t exponent = (<uint64_t>0x7FF) << 52, one = (<uint64_t>1) << 52
    cdef Py_ssize_t j
    for j in range(n):
        memcpy(&b, &v[j], sizeof(double))
        acc |= (b & exponent) + one
    return (acc >> 63) == 0


cdef inline Py_ssize_t first_nonfinite(const double* v, Py_ssize_t n) noexcept nogil:
    """model.solvers.base.first_nonfinite: the first NaN/inf entry of v (n), -1 if none."""
    cdef Py_ssize_t j
    if all_finite(v, n):
        return -1
    for j in range(n):
        if not isfinite(v[j]):
            return j
    return -1


cdef inline Py_ssize_t argmax_ratio(const double* v, const double* scale, Py_ssize_t n) noexcept nogil:
    """np.argmax(np.abs(v) / scale) (scale NULL: np.argmax(np.abs(v))) over n entries: the first
    largest, or the first NaN."""
    cdef Py_ssize_t j, best = 0
    cdef double r, m = fabs(v[0]) / (scale[0] if scale != NULL else 1.0)
    if isnan(m):
        return 0
    for j in range(1, n):
        r = fabs(v[j]) / (scale[j] if scale != NULL else 1.0)
        if isnan(r):
            return j
        if r > m:
            m, best = r, j
    return best
