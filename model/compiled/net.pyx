"""Compiled 3 x 3 block LU of ``model.solvers.second_order``'s reduced matrix (a net's knots).

The reduced matrix S = I - a A_v - a^2 A_q of a net couples each knot's three velocity
components with each other and with its neighbours': its pattern is one of 3 x 3 blocks. A
scalar fixed-pattern LU reaches every entry through an index array (measured 2.8x slower on the
20 x 20 net, removed); here the row-by-row (IKJ) elimination runs on blocks, so one index
serves nine entries and the inner products are unrolled 3 x 3 products. Same elimination order
(the block graph's minimum degree order), no interchanges between blocks; each diagonal block
is inverted explicitly (cofactors), refused when nearly singular.

Storage: block CSR (``Bp``, ``Bi``, ``bdpos`` = position of each diagonal block, columns
ascending in each row) of the filled block pattern (``model.compiled.blocktree.symbolic_fill``
of the block graph); values ``Bv`` (nnzb, 3, 3) row-major, L's blocks left of the diagonal
(unit block diagonal implied), U's from the diagonal right; ``Dinv`` (mb, 3, 3) the inverses of
U's diagonal blocks; ``W`` (mb, 3, 3) work.
"""
from libc.math cimport fabs, sqrt

import numpy as np

include "native.pxi"
include "bound.pxi"


cdef inline void _mul_sub(double* c, const double* a, const double* b) noexcept nogil:
    """c -= a b (3 x 3, row-major)."""
    cdef int r
    for r in range(3):
        c[3 * r] -= a[3 * r] * b[0] + a[3 * r + 1] * b[3] + a[3 * r + 2] * b[6]
        c[3 * r + 1] -= a[3 * r] * b[1] + a[3 * r + 1] * b[4] + a[3 * r + 2] * b[7]
        c[3 * r + 2] -= a[3 * r] * b[2] + a[3 * r + 1] * b[5] + a[3 * r + 2] * b[8]


cdef inline void _mul(double* c, const double* a, const double* b) noexcept nogil:
    """c = a b (3 x 3, row-major)."""
    cdef int r
    for r in range(3):
        c[3 * r] = a[3 * r] * b[0] + a[3 * r + 1] * b[3] + a[3 * r + 2] * b[6]
        c[3 * r + 1] = a[3 * r] * b[1] + a[3 * r + 1] * b[4] + a[3 * r + 2] * b[7]
        c[3 * r + 2] = a[3 * r] * b[2] + a[3 * r + 1] * b[5] + a[3 * r + 2] * b[8]


cdef inline bint _inverse(double* inv, const double* a, double tol) noexcept nogil:
    """inv = a^-1 by cofactors; False when |det a| <= tol times the product of a's row norms
    (Hadamard's bound: the ratio is 1 for orthogonal rows, 0 for singular ones) or not finite."""
    cdef double c0 = a[4] * a[8] - a[5] * a[7]
    cdef double c1 = a[5] * a[6] - a[3] * a[8]
    cdef double c2 = a[3] * a[7] - a[4] * a[6]
    cdef double det = a[0] * c0 + a[1] * c1 + a[2] * c2
    cdef double h = sqrt((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) *
                         (a[3] * a[3] + a[4] * a[4] + a[5] * a[5]) *
                         (a[6] * a[6] + a[7] * a[7] + a[8] * a[8]))
    if not fabs(det) > tol * h:         # also catches NaN
        return False
    cdef double d = 1.0 / det
    inv[0] = c0 * d
    inv[1] = (a[2] * a[7] - a[1] * a[8]) * d
    inv[2] = (a[1] * a[5] - a[2] * a[4]) * d
    inv[3] = c1 * d
    inv[4] = (a[0] * a[8] - a[2] * a[6]) * d
    inv[5] = (a[2] * a[3] - a[0] * a[5]) * d
    inv[6] = c2 * d
    inv[7] = (a[1] * a[6] - a[0] * a[7]) * d
    inv[8] = (a[0] * a[4] - a[1] * a[3]) * d
    return True


cdef long block_lu_c(const long[::1] Bp, const long[::1] Bi, const long[::1] bdpos,
                     double[:, :, ::1] Bv, double[:, :, ::1] Dinv, double[:, :, ::1] W,
                     double pivot_tol) noexcept nogil:
    """Block LU in place of the matrix whose blocks sit in ``Bv`` (not empty; zeros at the fill):
    -1, or the block row whose diagonal block is nearly singular (``_inverse``'s test with
    ``pivot_tol``; the caller then refactors with pivoting)."""
    cdef long mb = bdpos.shape[0], i, t, s, k, e
    cdef double L[9]
    cdef double* w
    for i in range(mb):
        for t in range(Bp[i], Bp[i + 1]):
            w = &W[Bi[t], 0, 0]
            for e in range(9):
                w[e] = (&Bv[t, 0, 0])[e]
        for t in range(Bp[i], bdpos[i]):
            k = Bi[t]
            _mul(L, &W[k, 0, 0], &Dinv[k, 0, 0])
            w = &W[k, 0, 0]
            for e in range(9):
                w[e] = L[e]
            for s in range(bdpos[k] + 1, Bp[k + 1]):
                _mul_sub(&W[Bi[s], 0, 0], L, &Bv[s, 0, 0])
        for t in range(Bp[i], Bp[i + 1]):
            w = &W[Bi[t], 0, 0]
            for e in range(9):
                (&Bv[t, 0, 0])[e] = w[e]
        if not _inverse(&Dinv[i, 0, 0], &Bv[bdpos[i], 0, 0], pivot_tol):
            return i
    return -1


cdef inline void reduced_solve_c(const double* rhs, double* out, const long[::1] q, const long[::1] v,
                                 const long[::1] Ap, const long[::1] Ai, const double[::1] Ax, double a,
                                 const long[::1] perm, const long[::1] Bp, const long[::1] Bi,
                                 const long[::1] bdpos, const double[:, :, ::1] Bv,
                                 const double[:, :, ::1] Dinv, double[::1] x) noexcept nogil:
    """``ReducedLU``'s solve (rhs and out of n entries): r = rhs[v] + a A_q rhs[q] (A_q in CSR
    ``Ap``, ``Ai``, ``Ax`` over the m position unknowns), dv = S^-1 r by the block LU's factors
    (block rows in the order ``perm``: block p is unknowns 3 perm[p] .. 3 perm[p] + 2),
    out[v] = dv and out[q] = rhs[q] + a dv; ``x`` (m,) is work."""
    cdef long m = q.shape[0], mb = bdpos.shape[0], i, t, p, j
    cdef double acc, y0, y1, y2
    cdef const double* b
    for p in range(mb):                   # permuted right-hand side
        for j in range(3):
            i = 3 * perm[p] + j
            acc = rhs[v[i]]
            for t in range(Ap[i], Ap[i + 1]):
                acc = acc + a * Ax[t] * rhs[q[Ai[t]]]
            x[3 * p + j] = acc
    for p in range(mb):                   # unit block lower triangle
        y0, y1, y2 = x[3 * p], x[3 * p + 1], x[3 * p + 2]
        for t in range(Bp[p], bdpos[p]):
            b = &Bv[t, 0, 0]
            j = 3 * Bi[t]
            y0 = y0 - (b[0] * x[j] + b[1] * x[j + 1] + b[2] * x[j + 2])
            y1 = y1 - (b[3] * x[j] + b[4] * x[j + 1] + b[5] * x[j + 2])
            y2 = y2 - (b[6] * x[j] + b[7] * x[j + 1] + b[8] * x[j + 2])
        x[3 * p], x[3 * p + 1], x[3 * p + 2] = y0, y1, y2
    for p in range(mb - 1, -1, -1):       # block upper triangle
        y0, y1, y2 = x[3 * p], x[3 * p + 1], x[3 * p + 2]
        for t in range(bdpos[p] + 1, Bp[p + 1]):
            b = &Bv[t, 0, 0]
            j = 3 * Bi[t]
            y0 = y0 - (b[0] * x[j] + b[1] * x[j + 1] + b[2] * x[j + 2])
            y1 = y1 - (b[3] * x[j] + b[4] * x[j + 1] + b[5] * x[j + 2])
            y2 = y2 - (b[6] * x[j] + b[7] * x[j + 1] + b[8] * x[j + 2])
        b = &Dinv[p, 0, 0]
        x[3 * p] = b[0] * y0 + b[1] * y1 + b[2] * y2
        x[3 * p + 1] = b[3] * y0 + b[4] * y1 + b[5] * y2
        x[3 * p + 2] = b[6] * y0 + b[7] * y1 + b[8] * y2
    for p in range(mb):
        for j in range(3):
            i = 3 * perm[p] + j
            out[v[i]] = x[3 * p + j]
            out[q[i]] = rhs[q[i]] + a * x[3 * p + j]


cdef void reduced_blocks_c(double[::1] Bv, const long[::1] diag_slot, const long[::1] av_slot,
                           const double[::1] av, const long[::1] aq_slot, const double[::1] aq,
                           double a) noexcept nogil:
    """The reduced matrix S = I - a A_v - a^2 A_q written straight into the block LU's values
    ``Bv`` (flattened, zeros at the fill): the slot of each diagonal entry, of each stored A_v
    and A_q value (each slot once per array)."""
    cdef long t
    cdef double a2 = a * a
    for t in range(Bv.shape[0]):
        Bv[t] = 0.0
    for t in range(diag_slot.shape[0]):
        Bv[diag_slot[t]] = 1.0
    for t in range(av_slot.shape[0]):
        Bv[av_slot[t]] -= a * av[t]
    for t in range(aq_slot.shape[0]):
        Bv[aq_slot[t]] -= a2 * aq[t]


cdef in_range(const long[::1] idx, Py_ssize_t hi, str what):
    """ValueError naming ``what`` unless every entry of ``idx`` lies in [0, hi)."""
    cdef Py_ssize_t t
    for t in range(idx.shape[0]):
        if not 0 <= idx[t] < hi:
            raise ValueError(f"{what} must lie in [0, {hi}), got {idx[t]} at {t}")


cdef row_pointer(const long[::1] ptr, Py_ssize_t nnz, str what):
    """ValueError naming ``what`` unless ``ptr`` is a row pointer over ``nnz`` entries."""
    cdef Py_ssize_t t, R = ptr.shape[0] - 1
    if R < 0 or ptr[0] != 0 or ptr[R] != nnz:
        raise ValueError(f"{what} must run from 0 to {nnz}")
    for t in range(R):
        if ptr[t + 1] < ptr[t]:
            raise ValueError(f"{what} decreases at row {t}")


cdef class ReducedLU:
    """The compiled path of ``SecondOrderLU`` for one sparsity pattern, as one object: S = I -
    a A_v - a^2 A_q written into the block LU's values from the A_v and A_q values ``av``,
    ``aq`` (``reduced_blocks_c``, slots ``diag_slot``, ``av_slot``, ``aq_slot``), ``block_lu_c``
    in place, and the solve with ``a`` and the factors (``reduced_solve_c``; A_q's CSR values
    ``Ax``). ``ok``: the last factorization succeeded (the solve holds it). A compiled step
    loop calls ``factor`` and ``solve`` at C level (``native_factor``, ``native``), the values
    taken from J by a :class:`ReducedTake`."""
    cdef const long[::1] diag_slot, av_slot, aq_slot, q, v, Ap, Ai, perm, Bp, Bi, bdpos
    cdef const double[::1] av, aq, Ax
    cdef double[::1] Bflat, x
    cdef double[:, :, ::1] Bv, Dinv, W
    cdef double pivot_tol
    cdef readonly double a
    cdef public bint ok
    cdef public bint kin_bad         # a ReducedTake found J's kinematic rows not dq/dt = v
    cdef readonly Py_ssize_t n

    def __init__(self, Py_ssize_t n, const long[::1] q, const long[::1] v, const long[::1] diag_slot,
                 const long[::1] av_slot, const double[::1] av, const long[::1] aq_slot,
                 const double[::1] aq, const long[::1] Ap, const long[::1] Ai, const double[::1] Ax,
                 const long[::1] perm, const long[::1] Bp, const long[::1] Bi,
                 const long[::1] bdpos, double[:, :, ::1] Bv, double[:, :, ::1] Dinv,
                 double[:, :, ::1] W, double[::1] x, double pivot_tol):
        cdef Py_ssize_t m = q.shape[0], nb = Bv.shape[0] * 9, t
        if q.shape[0] != v.shape[0] or 2 * m != n or x.shape[0] != m or 3 * bdpos.shape[0] != m \
                or Ap.shape[0] != m + 1 or Ax.shape[0] != Ai.shape[0] or aq.shape[0] != aq_slot.shape[0] \
                or av.shape[0] != av_slot.shape[0] or Dinv.shape[0] != bdpos.shape[0] \
                or W.shape[0] != bdpos.shape[0] or Bp.shape[0] != bdpos.shape[0] + 1 \
                or Bi.shape[0] != Bv.shape[0]:
            raise ValueError("ReducedLU: arrays do not match the layout")
        in_range(diag_slot, nb, "ReducedLU: slots")
        in_range(av_slot, nb, "ReducedLU: slots")
        in_range(aq_slot, nb, "ReducedLU: slots")
        # everything the factor and the solve index with (they do not check)
        in_range(q, n, "ReducedLU: q")
        in_range(v, n, "ReducedLU: v")
        in_range(perm, bdpos.shape[0], "ReducedLU: perm")
        in_range(Bi, bdpos.shape[0], "ReducedLU: Bi")
        in_range(Ai, m, "ReducedLU: Ai")
        row_pointer(Ap, Ai.shape[0], "ReducedLU: Ap")
        row_pointer(Bp, Bi.shape[0], "ReducedLU: Bp")
        for t in range(bdpos.shape[0]):
            if not Bp[t] <= bdpos[t] < Bp[t + 1]:
                raise ValueError(f"ReducedLU: bdpos[{t}] = {bdpos[t]} outside block row {t}")
        self.n, self.q, self.v, self.diag_slot, self.av_slot, self.aq_slot = n, q, v, diag_slot, av_slot, aq_slot
        self.av, self.aq, self.Ap, self.Ai, self.Ax, self.perm = av, aq, Ap, Ai, Ax, perm
        self.Bp, self.Bi, self.bdpos, self.Bv, self.Dinv, self.W, self.x = Bp, Bi, bdpos, Bv, Dinv, W, x
        self.Bflat = np.asarray(Bv).reshape(-1)     # (a view: the same values)
        self.pivot_tol, self.a, self.ok, self.kin_bad = pivot_tol, 0.0, False, False

    def factor(self, double a) -> int:
        """Factor ``I - a J`` (a [s]) from ``av``, ``aq``: 0, 1 for a nearly singular diagonal
        block (``block_lu_c``'s test; the caller refactors by SuperLU), 2 when the values came
        from a J whose kinematic rows are not dq/dt = v."""
        cdef long bad = 0
        return self.factor_c(a, &bad)

    cdef int factor_c(self, double a, long* detail) noexcept:
        cdef long bad
        self.ok = False
        if self.kin_bad:
            return 2
        with nogil:
            reduced_blocks_c(self.Bflat, self.diag_slot, self.av_slot, self.av, self.aq_slot, self.aq, a)
            bad = block_lu_c(self.Bp, self.Bi, self.bdpos, self.Bv, self.Dinv, self.W,
                             self.pivot_tol) if self.Bv.shape[0] else -1
        if bad >= 0:
            detail[0] = bad
            return 1
        self.a, self.ok = a, True
        return 0

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s solve, self): valid after a successful ``factor``."""
        return PyCapsule_New(<void*>reduced_lu_solve, NATIVE_SOLVE, NULL), self

    def native_factor(self) -> tuple:
        """(capsule of ``native.pxi``'s factor, self)."""
        return PyCapsule_New(<void*>reduced_lu_factor, NATIVE_FACTOR, NULL), self

    def solve(self, const double[::1] rhs, double[::1] out) -> None:
        """``out = (I - a J)^-1 rhs`` (n,) with the last successful factorization."""
        if rhs.shape[0] != self.n or out.shape[0] != self.n:
            raise ValueError(f"rhs and out must have {self.n} entries")
        if not self.ok:
            raise RuntimeError("ReducedLU: no successful factorization to solve with")
        with nogil:
            self.solve_c(&rhs[0], &out[0])

    cdef void solve_c(self, const double* rhs, double* out) noexcept nogil:
        reduced_solve_c(rhs, out, self.q, self.v, self.Ap, self.Ai, self.Ax, self.a, self.perm,
                        self.Bp, self.Bi, self.bdpos, self.Bv, self.Dinv, self.x)


cdef void reduced_lu_solve(void* obj, const double* rhs, double* out) noexcept:
    """``native_solve_t`` of a ReducedLU."""
    (<ReducedLU>obj).solve_c(rhs, out)


cdef int reduced_lu_factor(void* obj, double a, long* bad) noexcept:
    """``native_factor_t`` of a ReducedLU."""
    return (<ReducedLU>obj).factor_c(a, bad)


cdef class ReducedTake(BoundKernel):
    """``SecondOrderLU.set_jacobian``'s values from J's ``data`` (bound once, its positions
    checked here): ``aq[i] = Ax[i] = data[aq_pos[i]]``, ``av[i] = data[av_pos[i]]``, and its
    check of the kinematic rows (|data[kin_pos] - expected| <= tol), whose result it leaves in
    ``lu.kin_bad`` (``ReducedLU.factor`` then refuses), for a compiled step loop."""
    cdef ReducedLU lu
    cdef const double[::1] data, expected
    cdef const long[::1] aq_pos, av_pos, kin_pos
    cdef double[::1] aq, av, Ax
    cdef double tol

    def __init__(self, ReducedLU lu, const double[::1] data, const long[::1] kin_pos,
                 const double[::1] expected, double tol, const long[::1] aq_pos,
                 const long[::1] av_pos, double[::1] aq, double[::1] av, double[::1] Ax) -> None:
        cdef Py_ssize_t E = data.shape[0]
        if kin_pos.shape[0] != expected.shape[0] or aq_pos.shape[0] != aq.shape[0] \
                or aq.shape[0] != Ax.shape[0] or av_pos.shape[0] != av.shape[0]:
            raise ValueError("ReducedTake: positions and values of different lengths")
        in_range(kin_pos, E, "ReducedTake: positions")
        in_range(aq_pos, E, "ReducedTake: positions")
        in_range(av_pos, E, "ReducedTake: positions")
        self.lu, self.data, self.expected, self.tol = lu, data, expected, tol
        self.kin_pos, self.aq_pos, self.av_pos, self.aq, self.av, self.Ax = kin_pos, aq_pos, av_pos, aq, av, Ax

    cdef void run_c(self) noexcept:
        # local views: the loops read no attribute of self (which the stores could alias)
        cdef Py_ssize_t i
        cdef double d, tol = self.tol
        cdef bint bad = False
        cdef const double[::1] data = self.data, expected = self.expected
        cdef const long[::1] kin_pos = self.kin_pos, aq_pos = self.aq_pos, av_pos = self.av_pos
        cdef double[::1] aq = self.aq, av = self.av, Ax = self.Ax
        with nogil:
            for i in range(kin_pos.shape[0]):      # (a NaN passes, as set_jacobian's test)
                if fabs(data[kin_pos[i]] - expected[i]) > tol:
                    bad = True
            for i in range(aq_pos.shape[0]):
                d = data[aq_pos[i]]
                aq[i] = d
                Ax[i] = d
            for i in range(av_pos.shape[0]):
                av[i] = data[av_pos[i]]
        self.lu.kin_bad = bad
