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

include "native.pxi"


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


def block_lu(const long[::1] Bp, const long[::1] Bi, const long[::1] bdpos, double[:, :, ::1] Bv,
             double[:, :, ::1] Dinv, double[:, :, ::1] W, double pivot_tol):
    """Block LU in place of the matrix whose blocks sit in ``Bv`` (zeros at the fill). Returns
    -1, or the block row whose diagonal block is nearly singular (``_inverse``'s test with
    ``pivot_tol``; the caller then refactors with pivoting)."""
    cdef long mb = bdpos.shape[0], i, t, s, k, e, bad = -1
    cdef double L[9]
    cdef double* w
    if Bv.shape[0] == 0:
        return -1
    with nogil:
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
                bad = i
                break
    return bad


def reduced_solve(const double[::1] rhs, double[::1] out, const long[::1] q, const long[::1] v,
                  const long[::1] Ap, const long[::1] Ai, const double[::1] Ax, double a,
                  const long[::1] perm, const long[::1] Bp, const long[::1] Bi,
                  const long[::1] bdpos, const double[:, :, ::1] Bv, const double[:, :, ::1] Dinv,
                  double[::1] x) -> None:
    """``SecondOrderLU.solve`` with ``block_lu``'s factors: r = rhs[v] + a A_q rhs[q] (A_q in CSR
    ``Ap``, ``Ai``, ``Ax`` over the m position unknowns), dv = S^-1 r (block rows in the order
    ``perm``: block p is unknowns 3 perm[p] .. 3 perm[p] + 2), out[v] = dv and
    out[q] = rhs[q] + a dv; ``x`` (m,) is work."""
    with nogil:
        reduced_solve_c(&rhs[0], &out[0], q, v, Ap, Ai, Ax, a, perm, Bp, Bi, bdpos, Bv, Dinv, x)


cdef class ReducedSolve:
    """``reduced_solve`` with its arguments but rhs and out taken once (the factors' arrays,
    which ``block_lu`` refills in place, and ``a``), for a compiled step loop: ``native()``."""
    cdef const long[::1] q, v, Ap, Ai, perm, Bp, Bi, bdpos
    cdef const double[::1] Ax
    cdef const double[:, :, ::1] Bv, Dinv
    cdef double[::1] x
    cdef double a
    cdef readonly Py_ssize_t n

    def __init__(self, Py_ssize_t n, const long[::1] q, const long[::1] v, const long[::1] Ap,
                 const long[::1] Ai, const double[::1] Ax, double a, const long[::1] perm,
                 const long[::1] Bp, const long[::1] Bi, const long[::1] bdpos,
                 const double[:, :, ::1] Bv, const double[:, :, ::1] Dinv, double[::1] x):
        if q.shape[0] != v.shape[0] or q.shape[0] + v.shape[0] != n or x.shape[0] != q.shape[0] \
                or 3 * bdpos.shape[0] != q.shape[0] or Ap.shape[0] != q.shape[0] + 1:
            raise ValueError("ReducedSolve: arrays do not match the layout")
        self.n, self.q, self.v, self.Ap, self.Ai, self.Ax, self.a = n, q, v, Ap, Ai, Ax, a
        self.perm, self.Bp, self.Bi, self.bdpos, self.Bv, self.Dinv, self.x = perm, Bp, Bi, bdpos, Bv, Dinv, x

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s solve, self)."""
        return PyCapsule_New(<void*>reduced_solve_native, NATIVE_SOLVE, NULL), self

    def solve(self, const double[::1] rhs, double[::1] out) -> None:
        """``out = (I - a J)^-1 rhs`` (n,): the C entry's solve, called from Python (tests)."""
        if rhs.shape[0] != self.n or out.shape[0] != self.n:
            raise ValueError(f"rhs and out must have {self.n} entries")
        with nogil:
            self.solve_c(&rhs[0], &out[0])

    cdef void solve_c(self, const double* rhs, double* out) noexcept nogil:
        reduced_solve_c(rhs, out, self.q, self.v, self.Ap, self.Ai, self.Ax, self.a, self.perm,
                        self.Bp, self.Bi, self.bdpos, self.Bv, self.Dinv, self.x)


cdef void reduced_solve_native(void* obj, const double* rhs, double* out) noexcept:
    """``native_solve_t`` of a ReducedSolve."""
    (<ReducedSolve>obj).solve_c(rhs, out)


cdef inline void reduced_solve_c(const double* rhs, double* out, const long[::1] q, const long[::1] v,
                                 const long[::1] Ap, const long[::1] Ai, const double[::1] Ax, double a,
                                 const long[::1] perm, const long[::1] Bp, const long[::1] Bi,
                                 const long[::1] bdpos, const double[:, :, ::1] Bv,
                                 const double[:, :, ::1] Dinv, double[::1] x) noexcept nogil:
    """The body of ``reduced_solve`` (rhs and out of n entries)."""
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


def reduced_blocks(double[::1] Bv, const long[::1] diag_slot, const long[::1] av_slot,
                   const double[::1] av, const long[::1] aq_slot, const double[::1] aq, double a):
    """The reduced matrix S = I - a A_v - a^2 A_q written straight into the block LU's values
    ``Bv`` (flattened, zeros at the fill): the slot of each diagonal entry, of each stored A_v
    and A_q value (each slot once per array)."""
    cdef long t
    cdef double a2 = a * a
    with nogil:
        for t in range(Bv.shape[0]):
            Bv[t] = 0.0
        for t in range(diag_slot.shape[0]):
            Bv[diag_slot[t]] = 1.0
        for t in range(av_slot.shape[0]):
            Bv[av_slot[t]] -= a * av[t]
        for t in range(aq_slot.shape[0]):
            Bv[aq_slot[t]] -= a2 * aq[t]
