"""The Newton stage loop of ``model.solvers.sdirk.SDIRK`` (its ``python_stages`` is the
reference) and the step's filtered error norm, in C.

Same decisions in the same order as the Python loop (predictor "stage" or "slope", the
round-off floor, the failing/slow test, the Jacobian refreshes at iterates, the eta memory, the
z-form stage slopes) and the same floating-point operations: the elementwise ones as numpy does
them (no fused multiply-add: the build has no ``-march``), ``A[i, :i] @ K[:i]`` summed over
the stages in order (as numpy's matmul does it for these shapes) and the norms by BLAS ``ddot``
(numpy's ``np.linalg.norm`` of a vector is ``sqrt(x.dot(x))``, the same OpenBLAS kernel), so
the iterates agree with the Python loop bit for bit where both BLAS sum alike
(tests/test_compiled_esdirk.py).

Python is called back only for f (``solver.fun``, which counts ``nfev``), the linear solve
(``solver.lu.solve``: whatever object the solver factored last, looked up at each call since a
refresh replaces it) and ``solver.refresh_jacobian``. Work arrays are allocated once. The stage
value handed to f lives in one of two buffers, and a buffer f has seen is not written before
the next f call (an Evaluation of ``model.system`` views the state it was made at, and a
Jacobian refreshed at that iterate reuses it).
"""
from libc.math cimport pow, INFINITY

import numpy as np

cdef double EPS = np.finfo(float).eps


include "step_core.pxi"


cdef class StageLoop:
    """The stages of one ESDIRK step for a problem of ``n`` states (tableau ``A``, ``c``).

    ``run`` returns (converged, max Newton rate) and leaves the stage slopes in ``K`` (stages,
    n), and, when converged, the last stage in ``x_stage`` (a new array) and the contraction
    memory in ``eta``; otherwise the worst component and the reason in ``worst``, ``why``.
    """
    cdef readonly object K, x_stage
    cdef readonly double eta
    cdef readonly Py_ssize_t worst
    cdef readonly str why
    cdef double[:, ::1] Kv, A
    cdef double[::1] c, atol, base, rhs, w, scale
    cdef object rhs_arr, Ya, Yb
    cdef double[::1] Yav, Ybv
    cdef int n, stages, max_newton
    cdef double rtol, tol
    cdef bint slope

    def __init__(self, int n, A, c, atol, double rtol, double tol, int max_newton, bint slope):
        self.n, self.stages = n, len(c)
        self.A = np.ascontiguousarray(A, dtype=float)
        self.c = np.ascontiguousarray(c, dtype=float)
        self.atol = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
        self.rtol, self.tol, self.max_newton, self.slope = rtol, tol, max_newton, slope
        self.K = np.empty((self.stages, n))
        self.Kv = self.K
        self.rhs_arr = np.empty(n)          # handed to the linear solve
        self.base, self.rhs, self.w, self.scale = np.empty(n), self.rhs_arr, np.empty(n), np.empty(n)
        self.Ya, self.Yb = np.empty(n), np.empty(n)
        self.Yav, self.Ybv = self.Ya, self.Yb
        self.x_stage, self.eta, self.worst, self.why = None, 1.0, 0, ""

    def run(self, solver, double t, x_in, double h, f_in, double eta_memory, int refreshes):
        """The implicit stages from (t [s], x) with step h [s], FSAL slope f, the solver's eta
        memory and its ``newton_refresh``: (converged, max Newton rate)."""
        cdef const double[:] x = x_in
        cdef const double[:] f = f_in
        cdef const double[:] F
        cdef const double[::1] dY
        cdef double[:, ::1] K = self.Kv
        cdef double[::1] base = self.base, rhs = self.rhs, w = self.w, scale = self.scale
        cdef double[::1] Y = self.Yav, Yn = self.Ybv, tmpv
        cdef object Yarr = self.Ya, Ynarr = self.Yb, tmpa, dY_obj
        cdef int n = self.n, i, l, k, max_newton = self.max_newton
        cdef Py_ssize_t j, bad
        cdef double hg = h * self.A[self.stages - 1, self.stages - 1], tol = self.tol
        cdef double s, ti, dn, dn_old, rate = 0.0, rate_max = 0.0, eta
        cdef bint converged, failing
        if x.shape[0] != n or f.shape[0] != n:
            raise ValueError(f"x and f must have {n} entries")
        for j in range(n):
            scale[j] = self.atol[j] + self.rtol * fabs(x[j])
            K[0, j] = f[j]
            Y[j] = x[j]             # "stage" predictor of the first stage: x
        eta = pow(EPS if EPS > eta_memory else eta_memory, 0.8)     # max(eta, EPS) ** 0.8
        for i in range(1, self.stages):
            ti = t + self.c[i] * h
            for j in range(n):
                s = self.A[i, 0] * K[0, j]
                for l in range(1, i):
                    s = s + self.A[i, l] * K[l, j]
                base[j] = x[j] + h * s
            if self.slope:          # extrapolation with the previous stage slope
                for j in range(n):
                    Y[j] = base[j] + hg * K[i - 1, j]
            dn_old, converged, k = INFINITY, False, 0
            while k < max_newton:
                F = solver.fun(ti, Yarr)
                if F.shape[0] != n:
                    raise ValueError(f"f returned {F.shape[0]} entries, expected {n}")
                for j in range(n):
                    rhs[j] = base[j] + hg * F[j] - Y[j]
                dY_obj = solver.lu.solve(self.rhs_arr)
                dY = dY_obj
                bad = first_nonfinite(&dY[0], n)
                if bad >= 0:
                    self.worst, self.why = bad, "non-finite Newton iterate"
                    return False, rate_max
                for j in range(n):
                    w[j] = dY[j] / scale[j]
                dn = rms(&w[0], n)
                failing = False
                if k > 0:
                    rate = dn / dn_old
                    if rate >= 1 and dn < tol:      # round-off floor, not divergence
                        for j in range(n):
                            Yn[j] = Y[j] + dY[j]
                        Y, Yn, Yarr, Ynarr = Yn, Y, Ynarr, Yarr
                        converged = True
                        break
                    if rate > rate_max:
                        rate_max = rate
                    failing = rate >= 1 or pow(rate, max_newton - k) / (1 - rate) * dn > tol
                    if not failing:
                        eta = rate / (1 - rate)
                if failing or (k == max_newton - 1 and not eta * dn < tol):
                    if refreshes > 0 and first_nonfinite(&Y[0], n) < 0:
                        # J at the last iterate, this stage's Newton restarted there
                        refreshes -= 1
                        if not solver.refresh_jacobian(ti, Yarr, h):
                            self.worst = 0
                            self.why = "Jacobian singular or not finite at an iterate"
                            return False, rate_max
                        dn_old, k, eta, rate_max = INFINITY, 0, 1.0, 0.0
                        continue
                    self.worst = argmax_ratio(&dY[0], &scale[0], n)
                    self.why = (f"Newton not converging (rate {rate:.2f})" if failing
                                else "Newton max iter")
                    return False, rate_max
                for j in range(n):
                    Yn[j] = Y[j] + dY[j]
                Y, Yn, Yarr, Ynarr = Yn, Y, Ynarr, Yarr
                if dn == 0 or (eta * dn < tol and (k > 0 or self.slope)):
                    converged = True
                    break
                dn_old = dn
                k += 1
            if not converged:
                self.worst, self.why = argmax_ratio(&dY[0], &scale[0], n), "Newton max iter"
                return False, rate_max
            for j in range(n):      # z-form stage slope
                K[i, j] = (Y[j] - base[j]) / hg
        # the next call starts in the buffer f has not seen last
        self.Yav, self.Ybv, self.Ya, self.Yb = Y, Yn, Yarr, Ynarr
        self.x_stage, self.eta = np.array(Yarr), eta
        return True, rate_max
