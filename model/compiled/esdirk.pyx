"""The Newton stage loop of ``model.solvers.sdirk.SDIRK`` (its ``python_stages`` is the
reference), and every step of an ``advance`` (``StageLoop.advance``; ``SDIRK._step_impl`` and
``Solver.step`` are the reference), in C.

Same decisions in the same order as the Python loop (predictor "stage" or "slope", the
round-off floor, the failing/slow test, the Jacobian refreshes at iterates, the eta memory, the
z-form stage slopes) and the same floating-point operations: the elementwise ones as numpy does
them (no fused multiply-add: the build has no ``-march``), ``A[i, :i] @ K[:i]`` summed over
the stages in order (as numpy's matmul does it for these shapes) and the norms by BLAS ``ddot``
(numpy's ``np.linalg.norm`` of a vector is ``sqrt(x.dot(x))``, the same OpenBLAS kernel), so
the iterates agree with the Python loop bit for bit where both BLAS sum alike
(tests/test_compiled_esdirk.py).

Python is called back for f (``solver.fun``, which counts ``nfev``), the linear solve
(``solver.lu.solve``: whatever object the solver factored last, looked up at each call since a
refresh replaces it) and ``solver.refresh_jacobian``; after ``set_native`` f and the solve are
the kernels' C entry points (``native.pxi``) instead, the solve's fetched again after every
factorization (a refresh or a new pattern can replace the kernel), and after ``set_jacobian``
the Jacobian (``model.jacobian_chain.NativeJacobian``), the block tree's scatter and factorization
too, with the solver's bookkeeping of ``refresh_jacobian``, ``_update_jacobian`` and ``_factor``
done here (the same counters and attributes). Work arrays are allocated
once. The stage
value handed to f lives in one of two buffers, and a buffer f has seen is not written before
the next f call (an Evaluation of ``model.system`` views the state it was made at, and a
Jacobian refreshed at that iterate reuses it).
"""
from libc.math cimport pow, ceil, INFINITY, NAN
from scipy.linalg.cython_blas cimport dgemv

import numpy as np

cdef double EPS = np.finfo(float).eps
LinAlgError = np.linalg.LinAlgError

include "step_core.pxi"
include "native.pxi"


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
    # C-level f and solve (``set_native``; NULL: the solver's Python ``fun`` / ``lu.solve``)
    cdef native_f_t f_fn
    cdef void* f_obj
    cdef object f_keep
    cdef native_solve_t s_fn
    cdef void* s_obj
    cdef object s_keep
    cdef double[::1] Fv, Dv         # the C-level f's and solve's outputs
    # the Jacobian and its factorization at C level (``set_jacobian``; jh_fn NULL: Python's):
    # the kernel f's holds, per value buffer k the Jacobian into it and its scatter into the
    # tree, the tree's factor and solve, the buffers, their matrices, the tree, gamma
    cdef native_holds_t jh_fn
    cdef native_step_t ja_fn[2]
    cdef void* ja_obj[2]
    cdef native_step_t sc_fn[2]
    cdef void* sc_obj[2]
    cdef native_factor_t fa_fn
    cdef void* fa_obj
    cdef const double* jd[2]
    cdef Py_ssize_t jlen
    cdef object j_keep, j_mat0, j_mat1, j_tree, j_solve
    cdef double gamma
    cdef bint j_wanted              # ask the solver for it (inside ``advance``)
    cdef bint j_stale               # ask again before the next Jacobian or factorization
    cdef double[::1] Jf             # the f a Jacobian needs first, where the buffers lack it
    #: f evaluations made through the C-level f (the caller adds them to ``nfev``)
    cdef public long nfev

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
        self.Fv, self.Dv = np.empty(n), np.empty(n)
        self.f_fn, self.f_obj, self.f_keep = NULL, NULL, None
        self.s_fn, self.s_obj, self.s_keep = NULL, NULL, None
        self.nfev = 0
        self.jh_fn, self.j_keep, self.j_wanted, self.j_stale, self.Jf = NULL, None, False, False, np.empty(n)

    def set_native(self, f, solve) -> None:
        """Use C-level f and solve from now on: ``f`` a kernel's ``native()`` (capsule, object)
        or None (the solver's ``fun``), ``solve`` likewise or None (``solver.lu.solve``)."""
        if f is None:
            self.f_fn, self.f_obj, self.f_keep = NULL, NULL, None
        else:
            self.f_fn = <native_f_t>PyCapsule_GetPointer(f[0], NATIVE_F)
            self.f_keep = f[1]
            self.f_obj = <void*>self.f_keep
        self.set_solve(solve)

    def want_jacobian(self, bint wanted) -> None:
        """``wanted``: make the Jacobians and their factorizations at C level where the solver
        has them (``native_jacobian()``, asked before the first one an ``advance`` needs and
        again after each made through Python or a change of the discrete state); False: the
        solver's Python methods."""
        self.j_wanted, self.j_stale = wanted, wanted
        self.set_jacobian(None)

    cdef bint jnative(self, solver) except -1:
        """Whether the next Jacobian or factorization is made at C level (asking the solver
        first where the last answer is stale)."""
        if self.j_stale:
            self.j_stale = False
            self.set_jacobian(solver.native_jacobian())
        return self.jh_fn != NULL

    def set_jacobian(self, spec) -> None:
        """Make the Jacobians and their factorizations at C level from now on: ``spec`` the
        solver's ``native_jacobian()`` (a tuple; it must be on the C-level f ``set_native``
        gave) or None (the solver's Python methods)."""
        cdef Py_ssize_t k
        cdef const double[::1] d
        if spec is None or self.f_fn == NULL or spec[0] is not self.f_keep:
            self.jh_fn, self.j_keep = NULL, None
            return
        rhs, holds, assemble, scatter, factor, solve, data, mats, tree, gamma = spec
        self.jh_fn = <native_holds_t>PyCapsule_GetPointer(holds[0], NATIVE_HOLDS)
        for k in range(2):
            self.ja_fn[k] = <native_step_t>PyCapsule_GetPointer(assemble[k][0], NATIVE_STEP)
            self.ja_obj[k] = <void*>assemble[k][1]
            self.sc_fn[k] = <native_step_t>PyCapsule_GetPointer(scatter[k][0], NATIVE_STEP)
            self.sc_obj[k] = <void*>scatter[k][1]
            d = data[k]
            self.jd[k] = &d[0]
            self.jlen = d.shape[0]
        self.fa_fn = <native_factor_t>PyCapsule_GetPointer(factor[0], NATIVE_FACTOR)
        self.fa_obj = <void*>factor[1]
        self.j_keep, self.j_mat0, self.j_mat1, self.j_tree, self.j_solve = spec, mats[0], mats[1], tree, solve
        self.gamma = gamma

    cdef void again(self) noexcept:
        """After a Jacobian or factorization through Python, or a new discrete state: ask for
        the C-level ones before the next."""
        self.j_stale = self.j_wanted

    cdef int spare(self, solver):
        """The value buffer the solver's J is not in."""
        return 1 if solver._J is self.j_mat0 else 0

    cdef int jacobian_into(self, solver, int k, double t, const double* x) except -1:
        """J at (t [s], x) into buffer k: the kernel f there first unless its buffers hold it
        (``Jacobian.__call__``'s order; that f is not counted, as there). A linear solver that
        took buffer k's old values no longer holds this buffer's (after a ``set_state`` the
        solver's J is in neither buffer, and k may be the one the linear solver took last)."""
        if solver._tree_J is (self.j_mat1 if k else self.j_mat0):
            solver._tree_J = None
        if not self.jh_fn(self.f_obj, t, x):
            self.f_fn(self.f_obj, t, x, &self.Jf[0])
        self.ja_fn[k](self.ja_obj[k])
        return 0

    cdef bint native_update(self, solver, double t, const double* x) except -1:
        """``solver._update_jacobian()`` at C level (J at the step start (t [s], x))."""
        cdef int k = self.spare(solver)
        self.jacobian_into(solver, k, t, x)
        solver._J = self.j_mat1 if k else self.j_mat0
        solver.njev += 1
        solver._jac_current, solver._need_jac = True, False
        solver.lu, solver._h_lu = None, NAN
        return True

    cdef bint native_factor(self, solver, double h) except -1:
        """``solver._factor(h)`` at C level for a J in one of the buffers: its scatter into the
        linear solver unless it has it, the factorization, the solve; a failed factorization
        (a singular block, a net's J outside its layout) goes to ``_factor`` (which tries the
        linear solver again, then SuperLU this once, and raises where M is singular, as the
        Python paths)."""
        cdef long bad = 0
        cdef object J = solver._J
        cdef int k = 1 if J is self.j_mat1 else 0
        solver.nlu += 1
        solver._h_lu = h
        if solver._tree_J is not J:
            self.sc_fn[k](self.sc_obj[k])
            solver._tree_J = J
        if self.fa_fn(self.fa_obj, h * self.gamma, &bad) == 0:
            solver.lu = self.j_tree
            self.set_solve(self.j_solve)
            return True
        # the linear solver's Python takes J again (its checks raise where J leaves its
        # layout: the next candidate) and factors it, by SuperLU where the block is singular
        solver.nlu -= 1
        solver._tree_J = None
        self.again()                # (``_factor`` may move to the next linear solver)
        solver._factor(h)
        self.set_solve(solver.native_solve())
        return True

    cdef bint native_refresh(self, solver, double t, const double* Y, double h) except -1:
        """``solver.refresh_jacobian(t, Y, h)`` at C level: J at the iterate (t [s], Y) into the
        spare buffer, M factored again for h [s]; False if J is not finite or M singular."""
        cdef int k = self.spare(solver)
        self.jacobian_into(solver, k, t, Y)
        solver.njev += 1
        solver.nrefresh += 1
        solver._jac_current = False
        solver._h_jac = h
        if first_nonfinite(self.jd[k], self.jlen) >= 0:
            return False
        solver._J = self.j_mat1 if k else self.j_mat0
        try:
            self.native_factor(solver, h)
        except (RuntimeError, LinAlgError):
            solver.lu, solver._h_lu = None, NAN
            return False
        return True

    cdef set_solve(self, solve):
        if solve is None:
            self.s_fn, self.s_obj, self.s_keep = NULL, NULL, None
        else:
            self.s_fn = <native_solve_t>PyCapsule_GetPointer(solve[0], NATIVE_SOLVE)
            self.s_keep = solve[1]
            self.s_obj = <void*>self.s_keep

    cdef const double[::1] f_at(self, solver, double t, x_arr, const double* x):
        """f(t, x) (n,), x given as the array and its data: the C entry (into a work buffer,
        valid until the next call; counted in ``nfev`` here), else the solver's ``fun``."""
        if self.f_fn == NULL:
            F = solver.fun(t, x_arr)
            if F.shape[0] != self.n:
                raise ValueError(f"f returned {F.shape[0]} entries, expected {self.n}")
            return np.ascontiguousarray(F)      # (the array itself where it is contiguous)
        self.f_fn(self.f_obj, t, x, &self.Fv[0])
        self.nfev += 1
        return self.Fv

    cdef const double[::1] solve_at(self, solver):
        """(I - a J)^-1 of the buffer ``rhs``: the C entry (into a work buffer, valid until the
        next call), else the solver's ``lu.solve``."""
        if self.s_fn == NULL:
            return solver.lu.solve(self.rhs_arr)
        self.s_fn(self.s_obj, &self.rhs[0], &self.Dv[0])
        return self.Dv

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
        cdef object Yarr = self.Ya, Ynarr = self.Yb, tmpa
        cdef int n = self.n, i, l, k, max_newton = self.max_newton
        cdef Py_ssize_t j, bad
        cdef double hg = h * self.A[self.stages - 1, self.stages - 1], tol = self.tol
        cdef double s, ti, dn, dn_old, rate = 0.0, rate_max = 0.0, eta
        cdef bint converged, failing, ok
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
                F = self.f_at(solver, ti, Yarr, &Y[0])
                for j in range(n):
                    rhs[j] = base[j] + hg * F[j] - Y[j]
                dY = self.solve_at(solver)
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
                        if self.jnative(solver):
                            ok = self.native_refresh(solver, ti, &Y[0], h)
                        else:
                            ok = solver.refresh_jacobian(ti, Yarr, h)
                            if ok and self.s_fn != NULL:    # the refactored solve's entry point
                                self.set_solve(solver.native_solve())
                            self.again()
                        if not ok:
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

    cdef bint accepted_f(self, solver) except -1:
        """``solver.f`` = f at the solver's (t, x); False (``solver._worst`` set) if not finite."""
        cdef const double[::1] x = solver.x
        cdef const double[::1] fv = self.f_at(solver, solver.t, solver.x, &x[0])
        cdef Py_ssize_t bad = first_nonfinite(&fv[0], self.n)
        if bad >= 0:
            solver._worst = bad
            return False
        solver.f = np.array(fv)
        return True

    def advance(self, solver, problem, double t_end, e_in, Py_ssize_t q_start, Py_ssize_t n_quat):
        """``Solver.advance(t_end)`` of ``model.solvers.sdirk.SDIRK`` with every step here: its
        ``_step_impl`` (equal steps, clipping, the Jacobian and LU reuse rules, the stages, the
        M^-1-filtered error estimate with the tableau's error weights ``e``, step control and
        the bound after a Newton failure), then ``Solver.step``'s quaternion renormalisation
        (``n_quat`` unit quaternions from state ``q_start``, as ``RigidBodies.project``), the
        problem's ``after_step`` and the FSAL f at a changed state, in the same operations and
        order (tests/test_compiled_steps.py: bitwise against the Python steps). f and the solve
        are the ones ``set_native`` gave, the Jacobian and its factorization ``set_jacobian``'s
        (else Python's ``_update_jacobian``, ``_factor``, ``refresh_jacobian``, and where a
        factorization is singular); Python's ``after_step`` is called while the problem's
        ``after_step_needed`` says it can change anything.
        The solver's attributes hold the step state throughout (get_state/set_state unchanged).
        Returns (code, h [s]): 0 at t_end; 1 the step fell below the minimum at h (the worst
        component and the reason in the solver's ``_worst``, ``_why``); 2 f not finite at an
        accepted state (``_worst``: the component)."""
        cdef int n = self.n, inc = 1, st = self.stages
        cdef double one = 1.0, zero = 0.0
        cdef char trans = b'N'
        cdef const double[::1] e = np.ascontiguousarray(e_in, dtype=float)
        cdef double[::1] ratio = self.w
        cdef const double[::1] err
        cdef const double[::1] x, xn, atol = self.atol
        cdef double[::1] xp
        cdef const double[::1] fv
        cdef double t, h, t_new, h_abs, h_proposed, h_next, err_norm = 0.0, rate, factor
        cdef double remaining, hmin, h_newton, qn
        cdef double fixed_h = 0.0
        cdef double max_step = solver.max_step, safety = solver.SAFETY
        cdef double min_factor = solver.MIN_FACTOR, max_factor = solver.MAX_FACTOR
        cdef double nonfinite = solver.NONFINITE_FACTOR, h_min_rel = solver.H_MIN_REL
        cdef double keep0 = solver.KEEP_H[0], keep1 = solver.KEEP_H[1]
        cdef double growth = solver.newton_growth, jac_rate = solver.jac_rate
        cdef double jac_lo = 1 / solver.jac_h_ratio, jac_hi = solver.jac_h_ratio
        cdef double third = -1.0 / 3.0
        cdef bint fixed = solver.fixed_step is not None, clipped, rejected, ok, fresh, changed, in_c
        # the discrete update, while it can change anything (every block slipped: never again)
        cdef bint updates = problem.after_step_needed()
        cdef long refreshed
        cdef Py_ssize_t j, b, i, bad
        if e.shape[0] != st:
            raise ValueError(f"e must have {st} entries")
        if not (0 <= q_start and q_start + 4 * n_quat <= n):
            raise ValueError("quaternion rows outside the state")
        if fixed:
            fixed_h = solver.fixed_step
        while solver.t < t_end:
            # ---- SDIRK._step_impl(t_end)
            t, x_obj = solver.t, solver.x
            x = x_obj
            h_proposed = fixed_h if fixed else (max_step if max_step < solver.h_abs else solver.h_abs)
            rejected = False
            if t_end == INFINITY:       # _equal_h
                h_abs = h_proposed
            else:
                remaining = t_end - t
                factor = ceil(remaining / h_proposed * (1 - 1e-9))
                h_abs = remaining / (factor if factor > 1.0 else 1.0)
            while True:
                if t_end == INFINITY:   # Solver.clip
                    h, t_new, clipped = h_abs, t + h_abs, False
                else:
                    remaining = t_end - t
                    hmin = h_min_rel * (fabs(t_end) if fabs(t_end) > 1.0 else 1.0)
                    if h_abs >= remaining or remaining - h_abs < hmin:
                        h, t_new, clipped = remaining, t_end, True
                    else:
                        h, t_new, clipped = h_abs, t + h_abs, False
                if h < h_min_rel * (fabs(t) if fabs(t) > 1.0 else 1.0):
                    return 1, h
                if solver._need_jac:
                    if self.jnative(solver):
                        self.native_update(solver, t, &x[0])
                    else:
                        solver._update_jacobian()
                        self.again()
                    solver._h_jac = h
                if solver.lu is None or not fabs(solver._h_lu - h) <= 1e-12 * h:
                    in_c = self.jnative(solver) and (solver._J is self.j_mat0 or solver._J is self.j_mat1)
                    try:
                        if in_c:
                            self.native_factor(solver, h)
                        else:
                            solver._factor(h)
                            self.set_solve(solver.native_solve())
                            self.again()
                    except (RuntimeError, LinAlgError):     # I - h gamma J singular
                        solver.lu, solver._h_lu = None, NAN
                        solver.nrejected += 1
                        solver._worst, solver._why = 0, "singular iteration matrix"
                        h_abs, rejected = 0.5 * h, True
                        continue
                fresh = solver._jac_current
                refreshed = solver.nrefresh
                ok, rate = self.run(solver, t, x_obj, h, solver.f, solver._eta, solver.newton_refresh)
                if not ok:
                    solver._worst, solver._why = self.worst, self.why
                    solver.nrejected += 1
                    solver.nnewton_fail += 1
                    if solver.nrefresh > refreshed:
                        solver._need_jac = True
                    if not fresh and solver.nrefresh == refreshed:
                        solver._need_jac = True
                    else:
                        h_abs, rejected = 0.5 * h, True
                        if isfinite(growth) and not fixed:
                            solver._h_newton = h_abs
                    continue
                solver._eta, solver._x_stage = self.eta, self.x_stage
                xn = self.x_stage
                # err = lu.solve(h * (e @ K)): e @ K by dgemv as numpy's matmul
                dgemv(&trans, &n, &st, &one, &self.Kv[0, 0], &n, &e[0], &inc, &zero, &self.rhs[0], &inc)
                for j in range(n):
                    self.rhs[j] = h * self.rhs[j]
                err = self.solve_at(solver)
                for j in range(n):
                    ratio[j] = err[j] / (atol[j] + self.rtol * (
                        fabs(x[j]) if fabs(x[j]) > fabs(xn[j]) or isnan(x[j]) else fabs(xn[j])))
                err_norm = rms(&ratio[0], n)
                if not isfinite(err_norm):
                    bad = first_nonfinite(&ratio[0], n)
                    solver._worst, solver._why = bad if bad > 0 else 0, "non-finite error"
                    h_abs, rejected = h * nonfinite, True
                    solver.nrejected += 1
                    continue
                solver.err_norm = err_norm
                if fixed or err_norm < 1.0:
                    break
                solver.nrejected += 1
                solver._worst = argmax_ratio(&ratio[0], NULL, n)
                solver._why = f"error estimate {err_norm:.3g} x tolerance"
                factor = safety * pow(err_norm, third)
                h_abs = h * (factor if factor > min_factor else min_factor)
                rejected = True
            # ---- SDIRK._next_h
            if fixed:
                h_next = fixed_h
            else:
                if err_norm == 0:
                    factor = max_factor
                else:
                    factor = safety * pow(err_norm, third)
                    factor = factor if factor < max_factor else max_factor
                if rejected:
                    factor = factor if factor < 1.0 else 1.0
                if keep0 <= factor <= keep1:
                    factor = 1.0
                h_next = h * factor
                if clipped and h_proposed > h_next:
                    h_next = h_proposed
            h_newton = solver._h_newton
            if isfinite(h_newton):
                # the bound grows only after a step Newton took easily
                h_newton = (h if h > h_newton else h_newton) * (
                    growth if solver.nrefresh == refreshed and rate <= jac_rate else 1.0)
                solver._h_newton = h_newton
                if h_next > h_newton:
                    h_next = h if h < h_newton <= keep1 * h else h_newton
            if rate > jac_rate or not (jac_lo <= h_next / solver._h_jac <= jac_hi):
                solver._need_jac = True
            f_new = np.array(self.K[st - 1])
            solver.t, solver.x, solver.f, solver.h_abs = t_new, self.x_stage, f_new, h_next
            solver._jac_current = False
            # ---- Solver.step: projection, discrete updates, FSAL f at a changed state
            solver.naccepted += 1
            changed = False
            if n_quat:
                xp_obj = np.array(self.x_stage)
                xp = xp_obj
                for b in range(n_quat):
                    i = q_start + 4 * b
                    qn = sqrt(((xp[i] * xp[i] + xp[i + 1] * xp[i + 1]) + xp[i + 2] * xp[i + 2])
                              + xp[i + 3] * xp[i + 3])
                    for j in range(i, i + 4):
                        xp[j] = xp[j] / qn
                        changed = changed or xp[j] != xn[j]
                if changed:
                    solver.x = xp_obj
            # f at the projected state before the discrete update, which then reads that
            # evaluation, and again if the discrete state changed (Solver.step's order)
            if changed and not self.accepted_f(solver):
                return 2, 0.0
            changed_d = updates and bool(problem.after_step(solver.t, solver.x))
            if changed_d and not self.accepted_f(solver):
                return 2, 0.0
            if changed or changed_d:
                solver._invalidate(changed_d)
                if changed_d:           # the discrete state's f, solve and Jacobian
                    self.set_native(solver.native_f(), None if self.s_fn == NULL else solver.native_solve())
                    self.again()
                    updates = problem.after_step_needed()
        return 0, 0.0


def nonfinite_at(const double[::1] v) -> int:
    """``first_nonfinite`` of the step loops on an array (tests hold it to numpy's)."""
    return first_nonfinite(&v[0], v.shape[0]) if v.shape[0] else -1
