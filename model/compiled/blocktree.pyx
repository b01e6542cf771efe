"""Compiled kernels of ``model.solvers.blocktree`` (the numpy path of ``BlockTreeLU`` is the reference).

Same algorithm, loops instead of batched arrays: the scatter of J's stored values into the
band / leaf buffer, the factorization of ``M = I - a J`` (each leaf block by its own LU with
partial pivoting, its Schur complement onto the parent's diagonal block of the band, then
LAPACK ``dgbtrf`` on the band) and the solve (leaf forward solves, ``dgbtrs`` on the band,
leaf back-substitution). Every array is owned by the Python caller; this class only keeps
typed views of them.

Storage: the buffer ``buf`` is the one of ``BlockTreeLU.set_jacobian`` (band (kl+ku+1, nc)
row-major first, then per leaf group LL (G, dl, dl), LC (G, dl, dc), CL (G, dc, dl)); a leaf's
LU factors are stored column-major (LAPACK's layout, so ``dgetrf``/``dgetrs`` can be used in
its place), its ``W = M_LL^-1 (-a LC)`` column-major (dl, dc); the band ``ab`` column-major
(LAPACK band storage with kl extra rows for the fill).
"""
from libc.math cimport fabs
from scipy.linalg.cython_lapack cimport dgbtrf, dgbtrs, dgetrf, dgetrs


cdef int leaf_lu(double* A, int d, int* piv) noexcept nogil:
    """LU with partial pivoting of the column-major (d, d) A in place (LAPACK ``dgetf2``'s
    pivot rule: the first largest |entry|, so a NaN column keeps its diagonal). Returns 0, or
    k + 1 for an exactly zero pivot in column k (as LAPACK's info)."""
    cdef int k, i, j, p
    cdef double best, v, pivot, l
    for k in range(d):
        p = k
        best = fabs(A[k * d + k])
        for i in range(k + 1, d):
            v = fabs(A[k * d + i])
            if v > best:
                best, p = v, i
        piv[k] = p + 1
        if A[k * d + p] == 0.0:
            return k + 1
        if p != k:
            for j in range(d):
                v = A[j * d + k]
                A[j * d + k] = A[j * d + p]
                A[j * d + p] = v
        pivot = A[k * d + k]
        for i in range(k + 1, d):
            A[k * d + i] /= pivot
        for j in range(k + 1, d):
            l = A[j * d + k]
            if l != 0.0:
                for i in range(k + 1, d):
                    A[j * d + i] -= A[k * d + i] * l
    return 0


cdef void leaf_solve(const double* LU, int d, const int* piv, double* b, int nrhs,
                     int ldb) noexcept nogil:
    """Solve LU x = P b in place for the column-major (d, nrhs) b (leading dimension ldb)."""
    cdef int c, k, i
    cdef double v
    cdef double* x
    for c in range(nrhs):
        x = b + c * ldb
        for k in range(d):
            i = piv[k] - 1
            if i != k:
                v = x[k]
                x[k] = x[i]
                x[i] = v
        for k in range(d):                    # unit lower triangle
            v = x[k]
            if v != 0.0:
                for i in range(k + 1, d):
                    x[i] -= LU[k * d + i] * v
        for k in range(d - 1, -1, -1):        # upper triangle
            x[k] /= LU[k * d + k]
            v = x[k]
            if v != 0.0:
                for i in range(k):
                    x[i] -= LU[k * d + i] * v


def scatter(const long[::1] target, const double[::1] data, double[::1] buf) -> None:
    """``buf = bincount(target, data, buf.size)``: J's stored values summed into their band /
    leaf positions (duplicates add up)."""
    cdef Py_ssize_t k, K = target.shape[0], m = buf.shape[0]
    with nogil:
        for k in range(m):
            buf[k] = 0.0
        for k in range(K):
            buf[target[k]] += data[k]


cdef class BlockTreeKernel:
    """Factor and solve ``I - a J`` for one ``BlockTreeLU`` layout.

    ``core`` (nc,) state indices of the chain (component-major, dc per component); per leaf
    (all groups concatenated): ``dim`` (leaves,), ``parent`` core component, ``ll``/``lc``/``cl``
    offsets of its blocks in ``buf``, ``states`` (sum dim,) its state indices, ``st_off``
    (leaves + 1,) offsets of each leaf in ``states`` (also of its pivots and solve vector),
    ``lu_off`` (leaves + 1,) of its LU factors (dim^2 each), ``w_off`` (leaves + 1,) of its W
    (dim dc each). ``use_lapack``: the leaves by LAPACK ``dgetrf``/``dgetrs`` instead of the
    hand-written LU (same pivoting; measured against each other in the tests' module).
    """
    cdef long n, nc, dc, nleaf
    cdef int kl, ku, ldab
    cdef bint use_lapack
    cdef const long[::1] core, dim, parent, ll, lc, cl, states, st_off, lu_off, w_off
    cdef const double[::1] buf
    cdef double[::1] ab, lu, w, rc, y
    cdef int[::1] piv, bpiv
    cdef double a

    def __init__(self, long n, const long[::1] core, long dc, int kl, int ku,
                 const long[::1] dim, const long[::1] parent, const long[::1] ll,
                 const long[::1] lc, const long[::1] cl, const long[::1] states,
                 const long[::1] st_off, const long[::1] lu_off, const long[::1] w_off,
                 const double[::1] buf, double[::1] ab, double[::1] lu, double[::1] w,
                 int[::1] piv, int[::1] bpiv, double[::1] rc, double[::1] y,
                 bint use_lapack=False):
        self.n, self.core, self.nc, self.dc = n, core, core.shape[0], dc
        self.kl, self.ku, self.ldab = kl, ku, 2 * kl + ku + 1
        self.dim, self.parent, self.ll, self.lc, self.cl = dim, parent, ll, lc, cl
        self.states, self.st_off, self.lu_off, self.w_off = states, st_off, lu_off, w_off
        self.nleaf = dim.shape[0]
        if ab.shape[0] != self.ldab * self.nc or bpiv.shape[0] != self.nc or rc.shape[0] != self.nc:
            raise ValueError("band arrays do not match the layout")
        if lu.shape[0] != lu_off[self.nleaf] or w.shape[0] != w_off[self.nleaf] \
                or piv.shape[0] != st_off[self.nleaf] or y.shape[0] != st_off[self.nleaf]:
            raise ValueError("leaf arrays do not match the layout")
        self.buf, self.ab, self.lu, self.w, self.piv, self.bpiv, self.rc, self.y = \
            buf, ab, lu, w, piv, bpiv, rc, y
        self.use_lapack = use_lapack
        self.a = 0.0

    def factor(self, double a) -> tuple:
        """Factor ``I - a J`` (a [s]) from the values in ``buf``. Returns (0, 0) on success,
        (1, leaf) for an exactly singular leaf block, (2, info) for a singular band."""
        cdef long nc = self.nc, dc = self.dc, e, j, r, s, p, d, i, c, q, col
        cdef int kl = self.kl, ku = self.ku, ldab = self.ldab, nb = kl + ku + 1, info = 0
        cdef int di, dci = <int>dc
        cdef double* ab = &self.ab[0]
        cdef const double* buf = &self.buf[0]
        cdef double* M
        cdef double* W
        cdef const double* CL
        cdef const double* LC
        cdef const double* LL
        cdef double acc
        cdef int m_ = <int>nc
        cdef char trans = b'N'
        cdef long bad = -1
        self.a = a
        with nogil:
            # band: rows kl.. of ab hold -a J_band plus the identity on the diagonal (row kl + ku)
            for j in range(nc):
                col = j * ldab
                for r in range(kl):
                    ab[col + r] = 0.0
                for r in range(nb):
                    ab[col + kl + r] = -a * buf[r * nc + j]
                ab[col + kl + ku] += 1.0
            for e in range(self.nleaf):
                d = self.dim[e]
                di = <int>d
                p = self.parent[e]
                M = &self.lu[0] + self.lu_off[e]
                W = &self.w[0] + self.w_off[e]
                LL = buf + self.ll[e]
                LC = buf + self.lc[e]
                CL = buf + self.cl[e]
                for i in range(d):            # M = I - a LL, column-major
                    for q in range(d):
                        M[q * d + i] = -a * LL[i * d + q]
                    M[i * d + i] += 1.0
                for i in range(d):            # W = -a LC, column-major (d, dc)
                    for c in range(dc):
                        W[c * d + i] = -a * LC[i * dc + c]
                if self.use_lapack:
                    dgetrf(&di, &di, M, &di, &self.piv[self.st_off[e]], &info)
                    if info != 0:
                        bad = e
                        break
                    dgetrs(&trans, &di, &dci, M, &di, &self.piv[self.st_off[e]], W, &di, &info)
                else:
                    info = leaf_lu(M, di, &self.piv[self.st_off[e]])
                    if info != 0:
                        bad = e
                        break
                    leaf_solve(M, di, &self.piv[self.st_off[e]], W, dci, di)
                # parent's diagonal block -= (-a CL) W
                for s in range(dc):
                    for r in range(dc):
                        acc = 0.0
                        for i in range(d):
                            acc = acc + CL[r * d + i] * W[s * d + i]
                        ab[(p * dc + s) * ldab + kl + ku + r - s] -= -a * acc
            if info == 0:
                dgbtrf(&m_, &m_, &kl, &ku, ab, &ldab, &self.bpiv[0], &info)
        if info != 0:
            return (1, int(bad)) if bad >= 0 else (2, int(info))
        return (0, 0)

    def solve(self, const double[::1] rhs, double[::1] out) -> int:
        """``out = (I - a J)^-1 rhs`` with the last factorization; returns dgbtrs' info."""
        cdef long nc = self.nc, dc = self.dc, e, k, d, p, r, i, c, o
        cdef int kl = self.kl, ku = self.ku, ldab = self.ldab, one = 1, info = 0, m_ = <int>nc
        cdef double a = self.a, acc
        cdef double* rc = &self.rc[0]
        cdef double* y
        cdef const double* CL
        cdef const double* W
        cdef char trans = b'N'
        cdef int di
        if rhs.shape[0] != self.n or out.shape[0] != self.n:
            raise ValueError(f"rhs and out must have {self.n} entries")
        with nogil:
            for k in range(nc):
                rc[k] = rhs[self.core[k]]
            for e in range(self.nleaf):
                d = self.dim[e]
                di = <int>d
                p = self.parent[e]
                o = self.st_off[e]
                y = &self.y[0] + o
                for i in range(d):
                    y[i] = rhs[self.states[o + i]]
                if self.use_lapack:
                    dgetrs(&trans, &di, &one, &self.lu[0] + self.lu_off[e], &di, &self.piv[o], y,
                           &di, &info)
                else:
                    leaf_solve(&self.lu[0] + self.lu_off[e], di, &self.piv[o], y, 1, di)
                CL = &self.buf[0] + self.cl[e]
                for r in range(dc):           # rC -= (-a CL) y
                    acc = 0.0
                    for i in range(d):
                        acc = acc + CL[r * d + i] * y[i]
                    rc[p * dc + r] += a * acc
            dgbtrs(&trans, &m_, &kl, &ku, &one, &self.ab[0], &ldab, &self.bpiv[0], rc, &m_, &info)
            for k in range(nc):
                out[self.core[k]] = rc[k]
            for e in range(self.nleaf):
                d = self.dim[e]
                p = self.parent[e]
                o = self.st_off[e]
                W = &self.w[0] + self.w_off[e]
                for i in range(d):            # x_leaf = y - W x_parent
                    acc = 0.0
                    for c in range(dc):
                        acc = acc + W[c * d + i] * rc[p * dc + c]
                    out[self.states[o + i]] = self.y[o + i] - acc
        return info
