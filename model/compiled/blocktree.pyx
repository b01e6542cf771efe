"""Compiled kernels of the implicit solver's linear algebra: ``model.solvers.blocktree`` (the numpy
path of ``BlockTreeLU`` is the reference), ``model.solvers.velocity_tree`` (``VelocityTreeKernel``;
the numpy path of ``VelocityTreeLU`` is the reference) and the fixed-pattern sparse LU of
``model.solvers.second_order`` (SuperLU is the reference), at the end of this module.

The module is longer than 400 lines because the velocity-half kernel calls the block tree's
factor and solve and the leaf LU at C level, and the FMU build vendors the compiled modules
under another name (no ``cimport`` between them): they share this one extension.

Same elimination, loops instead of batched arrays: the scatter of J's stored values into the
band / leaf buffer, the factorization of ``M = I - a J`` (each leaf block by its own LU with
partial pivoting instead of its explicit inverse, its Schur complement onto the parent's
diagonal block of the band, then a banded LU with partial pivoting, LAPACK ``dgbtf2``'s
algorithm without its BLAS call per column) and the solve (leaf forward solves, banded
solve, leaf back-substitution). Every array is owned by the Python caller; the kernel class
only keeps typed views of them.

Storage: the buffer ``buf`` is the one of ``BlockTreeLU.set_jacobian`` (band (kl+ku+1, nc)
row-major first, then per leaf group LL (G, dl, dl), LC (G, dl, dc), CL (G, dc, dl)); a leaf's
LU factors are stored column-major (LAPACK's layout and pivot convention), its
``W = M_LL^-1 (-a LC)`` column-major (dl, dc), a copy of its CL (the factorization does not
depend on ``buf`` once made); the band ``ab`` column-major (LAPACK band storage, kl extra rows
for the fill).
"""
from libc.math cimport fabs

include "native.pxi"
include "bound.pxi"

cdef enum:
    LOCAL = 64          # band_lu: lower bandwidths up to this use a stack copy of the multipliers


cdef inline int leaf_lu(double* A, int d, int* piv) noexcept nogil:
    """LU with partial pivoting of the column-major (d, d) A in place (LAPACK ``dgetf2``'s
    pivot rule: the first largest |entry|, so a NaN column keeps its diagonal). U's diagonal
    is stored as its reciprocal (the solves multiply instead of divide). Returns 0, or k + 1
    for an exactly zero pivot in column k (as LAPACK's info)."""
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
        pivot = 1.0 / A[k * d + k]
        A[k * d + k] = pivot
        for i in range(k + 1, d):
            A[k * d + i] *= pivot
        for j in range(k + 1, d):
            l = A[j * d + k]
            if l != 0.0:
                for i in range(k + 1, d):
                    A[j * d + i] -= A[k * d + i] * l
    return 0


cdef inline void leaf_solve(const double* LU, int d, const int* piv, double* b, int nrhs,
                            int ldb) noexcept nogil:
    """Solve LU x = P b in place for the column-major (d, nrhs) b (leading dimension ldb),
    ``leaf_lu``'s factors (U's diagonal as reciprocals). The right-hand sides are the inner
    loop: independent of each other, they overlap in the pipeline."""
    cdef int c, k, i
    cdef double v, l, u
    for k in range(d):
        i = piv[k] - 1
        if i != k:
            for c in range(nrhs):
                v = b[c * ldb + k]
                b[c * ldb + k] = b[c * ldb + i]
                b[c * ldb + i] = v
    for k in range(d):                        # unit lower triangle
        for i in range(k + 1, d):
            l = LU[k * d + i]
            if l != 0.0:
                for c in range(nrhs):
                    b[c * ldb + i] -= l * b[c * ldb + k]
    for k in range(d - 1, -1, -1):            # upper triangle
        u = LU[k * d + k]
        for c in range(nrhs):
            b[c * ldb + k] *= u
        for i in range(k):
            l = LU[k * d + i]
            if l != 0.0:
                for c in range(nrhs):
                    b[c * ldb + i] -= l * b[c * ldb + k]


cdef inline void leaf_solve1(const double* LU, int d, const int* piv, double* x) noexcept nogil:
    """``leaf_solve`` for one right-hand side, column-oriented: the inner loops run down a
    column of the factors without a branch (the compiler vectorizes them)."""
    cdef int k, i
    cdef double v
    for k in range(d):
        i = piv[k] - 1
        if i != k:
            v = x[k]
            x[k] = x[i]
            x[i] = v
    for k in range(d):                        # unit lower triangle
        v = x[k]
        if v != 0.0:
            for i in range(k + 1, d):
                x[i] -= LU[k * d + i] * v
    for k in range(d - 1, -1, -1):            # upper triangle
        x[k] *= LU[k * d + k]
        v = x[k]
        if v != 0.0:
            for i in range(k):
                x[i] -= LU[k * d + i] * v

cdef inline int leaf_factor(double a, int d, int dc, const double* LL, const double* LC,
                            const double* CL, double* M, double* W, int* piv, double* ab,
                            int ldab, int diag) noexcept nogil:
    """One leaf: M = I - a LL factored in place, W = M^-1 (-a LC), and its Schur complement
    (-a CL) W subtracted from the parent's diagonal block of the band (``ab`` at the block's
    first column, ``diag`` the band row of the diagonal). Returns leaf_lu's info. Inline, and
    called with a literal d for the common sizes so that the loops are unrolled."""
    cdef int i, q, c, r, s, info
    cdef double acc
    for i in range(d):                        # M = I - a LL, column-major
        for q in range(d):
            M[q * d + i] = -a * LL[i * d + q]
        M[i * d + i] += 1.0
    for i in range(d):                        # W = -a LC, column-major (d, dc)
        for c in range(dc):
            W[c * d + i] = -a * LC[i * dc + c]
    info = leaf_lu(M, d, piv)
    if info != 0:
        return info
    leaf_solve(M, d, piv, W, dc, d)
    for r in range(dc):
        for q in range(d):                    # rows of CL that are zero (kinematic rows) add nothing
            if CL[r * d + q] != 0.0:
                break
        else:
            continue
        for s in range(dc):
            acc = 0.0
            for i in range(d):
                acc = acc + CL[r * d + i] * W[s * d + i]
            ab[s * ldab + diag + r - s] += a * acc
    return 0


cdef int band_lu(int n, int kl, int ku, double* ab, int ldab, int* ipiv) noexcept nogil:
    """LAPACK ``dgbtf2`` (unblocked banded LU with partial pivoting, same storage, pivots and
    order of operations) without the BLAS calls per column; on success U's diagonal is then
    stored as its reciprocal (for ``band_solve``). Returns its info."""
    cdef int kv = ku + kl, i, j, jp, ju = 0, km, k, info = 0, jj
    cdef double best, v, r
    cdef double* col
    cdef double* dst
    cdef double lcol[LOCAL]
    for j in range(ku + 1, min(kv, n)):       # fill-in rows of the first columns
        for i in range(kv - j, kl):
            ab[j * ldab + i] = 0.0
    for j in range(n):
        if j + kv < n:
            for i in range(kl):
                ab[(j + kv) * ldab + i] = 0.0
        km = min(kl, n - 1 - j)
        col = ab + j * ldab + kv              # the diagonal entry of column j
        jp = 0
        best = fabs(col[0])
        for i in range(1, km + 1):
            v = fabs(col[i])
            if v > best:
                best, jp = v, i
        ipiv[j] = jp + j + 1
        if col[jp] != 0.0:
            ju = max(ju, min(j + ku + jp, n - 1))
            if jp != 0:                       # swap rows j and j + jp over columns j..ju
                for k in range(ju - j + 1):
                    v = ab[(j + k) * ldab + kv + jp - k]
                    ab[(j + k) * ldab + kv + jp - k] = ab[(j + k) * ldab + kv - k]
                    ab[(j + k) * ldab + kv - k] = v
            if km > 0:
                r = 1.0 / col[0]
                for i in range(1, km + 1):
                    col[i] *= r
                if km <= LOCAL:               # the multipliers in a local copy: the update
                    for i in range(km):       # loop then provably does not alias them
                        lcol[i] = col[i + 1]
                    for jj in range(1, ju - j + 1):   # rank-1 update of the trailing band
                        v = ab[(j + jj) * ldab + kv - jj]
                        if v != 0.0:
                            dst = ab + (j + jj) * ldab + kv - jj + 1
                            for i in range(km):
                                dst[i] -= lcol[i] * v
                else:
                    for jj in range(1, ju - j + 1):
                        v = ab[(j + jj) * ldab + kv - jj]
                        if v != 0.0:
                            for i in range(1, km + 1):
                                ab[(j + jj) * ldab + kv - jj + i] -= col[i] * v
        elif info == 0:
            info = j + 1
    if info == 0:
        for j in range(n):
            ab[j * ldab + kv] = 1.0 / ab[j * ldab + kv]
    return info


cdef void band_solve(int n, int kl, int ku, const double* ab, int ldab, const int* ipiv,
                     double* b) noexcept nogil:
    """LAPACK ``dgbtrs`` (no transpose, one right-hand side) on ``band_lu``'s factors (U's
    diagonal as reciprocals)."""
    cdef int kd = ku + kl, j, lm, l, i, lo
    cdef double v
    for j in range(n - 1):                    # L, with the row interchanges
        lm = min(kl, n - 1 - j)
        l = ipiv[j] - 1
        if l != j:
            v = b[l]
            b[l] = b[j]
            b[j] = v
        v = b[j]
        if v != 0.0:
            for i in range(1, lm + 1):
                b[j + i] -= ab[j * ldab + kd + i] * v
    for j in range(n - 1, -1, -1):            # U, bandwidth kl + ku (dtbsv)
        if b[j] != 0.0:
            b[j] *= ab[j * ldab + kd]
            v = b[j]
            lo = max(0, j - kd)
            for i in range(lo, j):
                b[i] -= ab[j * ldab + kd + i - j] * v


def scatter(const int[::1] target, const double[::1] data, double[::1] buf) -> None:
    """``buf = bincount(target, data, buf.size)``: J's stored values summed into their band /
    leaf positions (duplicates add up)."""
    cdef Py_ssize_t k, K = target.shape[0], m = buf.shape[0]
    with nogil:
        for k in range(m):
            buf[k] = 0.0
        for k in range(K):
            buf[target[k]] += data[k]


cdef class Scatter(BoundKernel):
    """``scatter(target, data, buf)`` bound once (the targets checked against ``buf`` here):
    ``run`` or the C step ``native`` redo ``buf`` from ``data``'s present values, for a
    Jacobian the compiled step loop hands a tree without Python (``model.jacobian_chain.NativeJacobian``)."""
    cdef const int[::1] target
    cdef const double[::1] data
    cdef double[::1] buf

    def __init__(self, const int[::1] target, const double[::1] data, double[::1] buf) -> None:
        cdef Py_ssize_t k, m = buf.shape[0]
        if data.shape[0] != target.shape[0]:
            raise ValueError(f"Scatter: {data.shape[0]} values for {target.shape[0]} targets")
        for k in range(target.shape[0]):
            if not 0 <= target[k] < m:
                raise ValueError(f"Scatter: targets must lie in [0, {m}), got {target[k]} at {k}")
        self.target, self.data, self.buf = target, data, buf

    cdef void run_c(self) noexcept:
        # local pointers: the loop reads no attribute of self (which the stores could alias)
        cdef Py_ssize_t k, K = self.target.shape[0], m = self.buf.shape[0]
        cdef double* buf = &self.buf[0] if m else NULL
        cdef const int* target = &self.target[0] if K else NULL
        cdef const double* data = &self.data[0] if K else NULL
        with nogil:
            for k in range(m):
                buf[k] = 0.0
            for k in range(K):
                buf[target[k]] += data[k]


cdef int block_tree_factor(void* obj, double a, long* bad) noexcept:
    """``native_factor_t`` of a BlockTreeKernel: ``factor``'s code (1 leaf, 2 band)."""
    cdef long leaf = -1
    cdef int info
    with nogil:
        info = (<BlockTreeKernel>obj).factor_c(a, &leaf)
    if info == 0:
        return 0
    if leaf >= 0:
        bad[0] = leaf
        return 1
    bad[0] = info
    return 2


cdef int velocity_tree_factor(void* obj, double a, long* bad) noexcept:
    """``native_factor_t`` of a VelocityTreeKernel: ``factor``'s code (1 leaf, 2 band, 3 D)."""
    return (<VelocityTreeKernel>obj).factor_c(a, bad)


cdef class BlockTreeKernel:
    """Factor and solve ``I - a J`` for one ``BlockTreeLU`` layout and entry map.

    ``core`` (nc,) state indices of the chain (component-major, dc per component); per leaf
    (all groups concatenated): ``dim`` (leaves,), ``parent`` core component, ``ll``/``lc``/``cl``
    offsets of its blocks in ``buf``, ``states`` (sum dim,) its state indices, ``st_off``
    (leaves + 1,) offsets of each leaf in ``states`` (also of its pivots and solve vector),
    ``lu_off`` (leaves + 1,) of its LU factors (dim^2 each), ``w_off`` (leaves + 1,) of its W
    and its copy of CL (dim dc each). The work arrays ``ab`` ((2 kl + ku + 1) nc), ``lu``,
    ``w``, ``mcl``, ``piv``, ``bpiv`` (nc), ``rc`` (nc), ``y`` are sized by the caller.
    """
    cdef long n, nc, dc, nleaf
    cdef int kl, ku, ldab
    cdef const long[::1] core, dim, parent, ll, lc, cl, states, st_off, lu_off, w_off
    cdef const double[::1] buf
    cdef double[::1] ab, lu, w, mcl, rc, y
    cdef int[::1] piv, bpiv

    def __init__(self, long n, const long[::1] core, long dc, int kl, int ku,
                 const long[::1] dim, const long[::1] parent, const long[::1] ll,
                 const long[::1] lc, const long[::1] cl, const long[::1] states,
                 const long[::1] st_off, const long[::1] lu_off, const long[::1] w_off,
                 const double[::1] buf, double[::1] ab, double[::1] lu, double[::1] w,
                 double[::1] mcl, int[::1] piv, int[::1] bpiv, double[::1] rc, double[::1] y):
        cdef long nleaf = dim.shape[0]
        if not (parent.shape[0] == ll.shape[0] == lc.shape[0] == cl.shape[0] == nleaf
                and st_off.shape[0] == lu_off.shape[0] == w_off.shape[0] == nleaf + 1):
            raise ValueError("per-leaf arrays of different lengths")
        if ab.shape[0] != (2 * kl + ku + 1) * core.shape[0] or bpiv.shape[0] != core.shape[0] \
                or rc.shape[0] != core.shape[0] or core.shape[0] % dc:
            raise ValueError("band arrays do not match the layout")
        if lu.shape[0] != lu_off[nleaf] or w.shape[0] != w_off[nleaf] or mcl.shape[0] != w_off[nleaf] \
                or piv.shape[0] != st_off[nleaf] or y.shape[0] != st_off[nleaf] \
                or states.shape[0] != st_off[nleaf]:
            raise ValueError("leaf arrays do not match the layout")
        self.n, self.core, self.nc, self.dc, self.nleaf = n, core, core.shape[0], dc, nleaf
        self.kl, self.ku, self.ldab = kl, ku, 2 * kl + ku + 1
        self.dim, self.parent, self.ll, self.lc, self.cl = dim, parent, ll, lc, cl
        self.states, self.st_off, self.lu_off, self.w_off = states, st_off, lu_off, w_off
        self.buf, self.ab, self.lu, self.w, self.mcl = buf, ab, lu, w, mcl
        self.piv, self.bpiv, self.rc, self.y = piv, bpiv, rc, y

    def factor(self, double a) -> tuple:
        """Factor ``I - a J`` (a [s]) from the values in ``buf``. Returns (0, 0) on success,
        (1, leaf) for an exactly singular leaf block, (2, info) for a singular band."""
        cdef long bad = -1
        cdef int info
        with nogil:
            info = self.factor_c(a, &bad)
        if info != 0:
            return (1, int(bad)) if bad >= 0 else (2, int(info))
        return (0, 0)

    cdef int factor_c(self, double a, long* bad) noexcept nogil:
        """``factor`` at C level: 0, or the info of the singular leaf (``bad`` its index) or
        band (``bad`` untouched)."""
        cdef long nc = self.nc, dc = self.dc, e, j, r, p, d, i, col
        cdef int kl = self.kl, ku = self.ku, ldab = self.ldab, nb = kl + ku + 1, info = 0
        cdef int di, dci = <int>dc
        cdef double* ab = &self.ab[0]
        cdef const double* buf = &self.buf[0]
        cdef double* M
        cdef double* W
        cdef double* MCL
        cdef const double* CL
        cdef int* pv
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
            MCL = &self.mcl[0] + self.w_off[e]
            CL = buf + self.cl[e]
            for i in range(d * dc):           # -a CL, kept for the solves
                MCL[i] = -a * CL[i]
            pv = &self.piv[self.st_off[e]]
            # literal sizes for the longline's leaves: the compiler unrolls their loops
            if d == 13 and dc == 6:           # rigid body on a node
                info = leaf_factor(a, 13, 6, buf + self.ll[e], buf + self.lc[e], CL, M, W, pv,
                                   ab + p * dc * ldab, ldab, kl + ku)
            elif d == 6 and dc == 6:          # point mass on a node
                info = leaf_factor(a, 6, 6, buf + self.ll[e], buf + self.lc[e], CL, M, W, pv,
                                   ab + p * dc * ldab, ldab, kl + ku)
            elif d == 6 and dc == 3:          # velocity half: rigid body on a node
                info = leaf_factor(a, 6, 3, buf + self.ll[e], buf + self.lc[e], CL, M, W, pv,
                                   ab + p * dc * ldab, ldab, kl + ku)
            elif d == 3 and dc == 3:          # velocity half: point mass on a node
                info = leaf_factor(a, 3, 3, buf + self.ll[e], buf + self.lc[e], CL, M, W, pv,
                                   ab + p * dc * ldab, ldab, kl + ku)
            else:
                info = leaf_factor(a, di, dci, buf + self.ll[e], buf + self.lc[e], CL, M, W, pv,
                                   ab + p * dc * ldab, ldab, kl + ku)
            if info != 0:
                bad[0] = e
                return info
        return band_lu(<int>nc, kl, ku, ab, ldab, &self.bpiv[0])

    def solve(self, const double[::1] rhs, double[::1] out) -> None:
        """``out = (I - a J)^-1 rhs`` (n,) with the last successful factorization."""
        if rhs.shape[0] != self.n or out.shape[0] != self.n:
            raise ValueError(f"rhs and out must have {self.n} entries")
        with nogil:
            self.solve_c(&rhs[0], &out[0])

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s solve, self): ``solve`` for a compiled step loop."""
        return PyCapsule_New(<void*>block_tree_solve, NATIVE_SOLVE, NULL), self

    def native_factor(self) -> tuple:
        """(capsule of ``native.pxi``'s factor, self): ``factor`` for a compiled step loop."""
        return PyCapsule_New(<void*>block_tree_factor, NATIVE_FACTOR, NULL), self

    cdef void solve_c(self, const double* rhs, double* out) noexcept nogil:
        """``solve`` at C level (rhs and out of n entries)."""
        cdef long nc = self.nc, dc = self.dc, e, k, d, p, r, i, c, o
        cdef double acc
        cdef double* rc = &self.rc[0]
        cdef double* y
        cdef const double* MCL
        cdef const double* W
        for k in range(nc):
            rc[k] = rhs[self.core[k]]
        for e in range(self.nleaf):
            d = self.dim[e]
            p = self.parent[e]
            o = self.st_off[e]
            y = &self.y[0] + o
            for i in range(d):
                y[i] = rhs[self.states[o + i]]
            if d == 13:                       # literal sizes: unrolled
                leaf_solve1(&self.lu[0] + self.lu_off[e], 13, &self.piv[o], y)
            elif d == 6:
                leaf_solve1(&self.lu[0] + self.lu_off[e], 6, &self.piv[o], y)
            elif d == 3:
                leaf_solve1(&self.lu[0] + self.lu_off[e], 3, &self.piv[o], y)
            else:
                leaf_solve1(&self.lu[0] + self.lu_off[e], <int>d, &self.piv[o], y)
            MCL = &self.mcl[0] + self.w_off[e]
            for r in range(dc):               # rC -= (-a CL) y
                acc = 0.0
                for i in range(d):
                    acc = acc + MCL[r * d + i] * y[i]
                rc[p * dc + r] -= acc
        band_solve(<int>nc, self.kl, self.ku, &self.ab[0], self.ldab, &self.bpiv[0], rc)
        for k in range(nc):
            out[self.core[k]] = rc[k]
        for e in range(self.nleaf):
            d = self.dim[e]
            p = self.parent[e]
            o = self.st_off[e]
            W = &self.w[0] + self.w_off[e]
            y = &self.y[0] + o
            for c in range(dc):               # x_leaf = y - W x_parent, down W's columns
                acc = rc[p * dc + c]
                for i in range(d):
                    y[i] -= W[c * d + i] * acc
            for i in range(d):
                out[self.states[o + i]] = y[i]


# ---- velocity half (``model.solvers.velocity_tree``) -------------------------------------------
cdef enum:
    # columns of VelocityTreeKernel's component table
    C_DQ, C_DK, C_Q, C_K, C_QQ, C_QK, C_LU, C_P, C_Q0, C_COLS
cdef enum:
    # columns of its pair table
    P_ROW, P_COL, P_KK, P_KQ, P_DST, P_DKI, P_DQJ, P_DKJ, P_UJ, P_KI, P_COLS


cdef inline void unit_pair(double a, int dk, int dkj, const double* A, const double* B, double* X,
                           const long* slot) noexcept nogil:
    """X = A + a B (dk, dkj) into its slots: a pair whose column component has P = I. Inline,
    called with literal sizes for a node (the loops unrolled)."""
    cdef int r, s
    for r in range(dk):
        for s in range(dkj):
            X[slot[r * dkj + s]] = A[r * dkj + s] + a * B[r * dkj + s]


cdef inline void kq_apply(double a, int dk, int dq, const double* B, const double* u, double* rk,
                          const long* kc) noexcept nogil:
    """rk[kc] += a B u for the row-major (dk, dq) B (a pair's J_kq). Inline, called with
    literal sizes for the longline's pairs."""
    cdef int r, t
    cdef double acc
    for r in range(dk):
        acc = 0.0
        for t in range(dq):
            acc = acc + B[r * dq + t] * u[t]
        rk[kc[r]] += a * acc


cdef class VelocityTreeKernel:
    """Factor and solve ``I - a J`` by the velocity half: per component D = I - a J_qq and
    P = D^-1 J_qk; per coupled component pair (i, j) X_ij = J_kk,ij + a J_kq,ij P_j written
    into the reduced block tree's value buffer, so that ``tree`` (a :class:`BlockTreeKernel`
    on the k states) factors S = I - a X; the solve eliminates and restores the q states
    around ``tree``'s solve.

    ``comp`` (components, C_COLS): dq, dk, offset of its q states in ``qstates`` (also of its
    pivots and of ``u``), offset of its k-space positions in ``kc`` (also of its P column
    ranges in ``prange``, two each), offsets of J_qq (dq, dq) and J_qk (dq, dk) in ``jbuf``
    (row-major), of D's LU in ``dlu`` and of P (column-major) in ``pw``, and q0: J_qq has
    entries in rows and columns >= q0 only, so D = diag(I, D22) and only D22 (dq - q0 square,
    column-major) is factored (q0 = dq: D = I). ``pair`` (pairs, P_COLS): row and column
    component, offsets of J_kk (dk_i, dk_j) and J_kq (dk_i, dq_j) in ``jbuf`` (row-major), of
    the slots of X's entries in ``dst``, then (read in the loops without going through
    ``comp``) dk_i, dq_j, dk_j, the column component's q offset and the row component's k
    offset. ``kstates`` (m,): the state of each k-space position.
    The products skip P's zero rows, and a pair whose column component has P = I (a node,
    ``unit``, found per factorization) is a sum (``unit_pair``).
    """
    cdef BlockTreeKernel tree
    cdef long n, m, ncomp, npair
    cdef double a
    cdef const long[:, ::1] comp, pair
    cdef const long[::1] qstates, kstates, kc, dst
    cdef const double[::1] jbuf
    cdef double[::1] xbuf, dlu, pw, u, rk, dk
    cdef int[::1] dpiv, prange, unit

    def __init__(self, BlockTreeKernel tree, long n, const long[:, ::1] comp,
                 const long[:, ::1] pair, const long[::1] qstates, const long[::1] kstates,
                 const long[::1] kc, const long[::1] dst, const double[::1] jbuf,
                 double[::1] xbuf, double[::1] dlu, double[::1] pw, int[::1] dpiv,
                 int[::1] prange, int[::1] unit, double[::1] u, double[::1] rk, double[::1] dk):
        cdef long m = kstates.shape[0]
        if comp.shape[1] != C_COLS or pair.shape[1] != P_COLS:
            raise ValueError("component or pair table of the wrong width")
        if tree.n != m or kc.shape[0] != m or rk.shape[0] != m or dk.shape[0] != m \
                or prange.shape[0] != 2 * m or qstates.shape[0] + m != n \
                or u.shape[0] != qstates.shape[0] or dpiv.shape[0] != qstates.shape[0] \
                or xbuf.shape[0] != tree.buf.shape[0] or unit.shape[0] != comp.shape[0]:
            raise ValueError("arrays do not match the layout")
        self.tree, self.n, self.m, self.a = tree, n, m, 0.0
        self.ncomp, self.npair = comp.shape[0], pair.shape[0]
        self.comp, self.pair, self.qstates, self.kstates, self.kc, self.dst = comp, pair, qstates, kstates, kc, dst
        self.jbuf, self.xbuf, self.dlu, self.pw, self.dpiv, self.prange = jbuf, xbuf, dlu, pw, dpiv, prange
        self.u, self.rk, self.dk, self.unit = u, rk, dk, unit

    def factor(self, double a) -> tuple:
        """Factor ``I - a J`` (a [s]) from the values in ``jbuf``. Returns (0, 0) on success,
        (1, leaf) or (2, info) as ``BlockTreeKernel.factor`` for S, (3, component) for a
        singular D."""
        cdef long bad = -1
        cdef int what = self.factor_c(a, &bad)
        return (what, int(bad)) if what else (0, 0)

    cdef int factor_c(self, double a, long* detail) noexcept:
        """``factor`` at C level: its code, ``detail`` its second entry (untouched on success)."""
        cdef long c, e, dq, dk, dqj, dkj, q0, nd, r, s, t, lo, hi, bad = -1
        cdef int info = 0, what = 0
        cdef double acc
        cdef const double* J = &self.jbuf[0]
        cdef const double* A
        cdef const double* B
        cdef const double* Pj
        cdef const long* row
        cdef const long* col
        cdef double* D
        cdef double* P
        cdef double* X = &self.xbuf[0]
        cdef const long* slot
        cdef int* rng
        cdef const int* rj
        with nogil:
            self.a = a
            for c in range(self.ncomp):
                row = &self.comp[c, 0]
                dq, dk, q0 = row[C_DQ], row[C_DK], row[C_Q0]
                A = J + row[C_QK]
                P = &self.pw[0] + row[C_P]
                for t in range(dq):           # P = J_qk, column-major
                    for s in range(dk):
                        P[s * dq + t] = A[t * dk + s]
                if q0 < dq:                   # P's rows q0.. = D22^-1 (J_qk's rows q0..)
                    nd = dq - q0
                    A = J + row[C_QQ]
                    D = &self.dlu[0] + row[C_LU]
                    for t in range(nd):       # D22 = I - a J_qq[q0:, q0:], column-major
                        for s in range(nd):
                            D[s * nd + t] = -a * A[(q0 + t) * dq + q0 + s]
                        D[t * nd + t] += 1.0
                    info = leaf_lu(D, <int>nd, &self.dpiv[row[C_Q]])
                    if info != 0:
                        bad, what = c, 3
                        break
                    leaf_solve(D, <int>nd, &self.dpiv[row[C_Q]], P + q0, <int>dk, <int>dq)
                rng = &self.prange[2 * row[C_K]]
                self.unit[c] = dq == dk
                for s in range(dk):           # the rows of P's column s that are not zero
                    lo, hi = dq, 0
                    for t in range(dq):
                        if P[s * dq + t] != 0.0:
                            if t < lo:
                                lo = t
                            hi = t + 1
                            if P[s * dq + t] != (1.0 if t == s else 0.0):
                                self.unit[c] = 0
                        elif t == s:
                            self.unit[c] = 0
                    rng[2 * s], rng[2 * s + 1] = <int>lo, <int>max(hi, lo)
            if info == 0:
                for e in range(self.npair):   # X = J_kk + a J_kq P_j into S's slots
                    row = &self.pair[e, 0]
                    col = &self.comp[row[P_COL], 0]
                    dk, dqj, dkj = row[P_DKI], row[P_DQJ], row[P_DKJ]
                    A = J + row[P_KK]
                    B = J + row[P_KQ]
                    Pj = &self.pw[0] + col[C_P]
                    rj = &self.prange[2 * col[C_K]]
                    slot = &self.dst[0] + row[P_DST]
                    if self.unit[row[P_COL]]:     # P_j = I (a node): X = J_kk + a J_kq
                        if dk == 3 and dkj == 3:
                            unit_pair(a, 3, 3, A, B, X, slot)
                        else:
                            unit_pair(a, <int>dk, <int>dkj, A, B, X, slot)
                        continue
                    for r in range(dk):
                        for s in range(dkj):
                            acc = 0.0
                            for t in range(rj[2 * s], rj[2 * s + 1]):
                                acc = acc + B[r * dqj + t] * Pj[s * dqj + t]
                            X[slot[r * dkj + s]] = A[r * dkj + s] + a * acc
                info = self.tree.factor_c(a, &bad)
        if what == 3:
            detail[0] = bad
            return 3
        if info != 0:
            if bad >= 0:
                detail[0] = bad
                return 1
            detail[0] = info
            return 2
        return 0

    def solve(self, const double[::1] rhs, double[::1] out) -> None:
        """``out = (I - a J)^-1 rhs`` (n,) with the last successful factorization:
        u = D^-1 r_q, dk = S^-1 (r_k + a J_kq u), dq = u + a P dk."""
        if rhs.shape[0] != self.n or out.shape[0] != self.n:
            raise ValueError(f"rhs and out must have {self.n} entries")
        with nogil:
            self.solve_c(&rhs[0], &out[0])

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s solve, self): ``solve`` for a compiled step loop."""
        return PyCapsule_New(<void*>velocity_tree_solve, NATIVE_SOLVE, NULL), self

    def native_factor(self) -> tuple:
        """(capsule of ``native.pxi``'s factor, self): ``factor`` for a compiled step loop."""
        return PyCapsule_New(<void*>velocity_tree_factor, NATIVE_FACTOR, NULL), self

    cdef void solve_c(self, const double* rhs, double* out) noexcept nogil:
        """``solve`` at C level (rhs and out of n entries)."""
        cdef long c, e, dq, dk, dqj, q0, r, s, t, i, o
        cdef double acc, a = self.a
        cdef double* u = &self.u[0]
        cdef double* rk = &self.rk[0]
        cdef double* x = &self.dk[0]
        cdef const double* B
        cdef const double* P
        cdef const long* row
        cdef const long* kc
        cdef const int* rng
        for i in range(self.qstates.shape[0]):
            u[i] = rhs[self.qstates[i]]
        for c in range(self.ncomp):
            row = &self.comp[c, 0]
            q0, o = row[C_Q0], row[C_Q]
            if q0 + 4 == row[C_DQ]:       # a quaternion: literal size, unrolled
                leaf_solve1(&self.dlu[0] + row[C_LU], 4, &self.dpiv[o], u + o + q0)
            elif q0 < row[C_DQ]:
                leaf_solve1(&self.dlu[0] + row[C_LU], <int>(row[C_DQ] - q0), &self.dpiv[o], u + o + q0)
        for i in range(self.m):
            rk[i] = rhs[self.kstates[i]]
        for e in range(self.npair):       # r_k += a J_kq u
            row = &self.pair[e, 0]
            dk, dqj, o = row[P_DKI], row[P_DQJ], row[P_UJ]
            B = &self.jbuf[0] + row[P_KQ]
            kc = &self.kc[0] + row[P_KI]
            if dk == 3 and dqj == 3:      # literal sizes (node, rigid body): unrolled
                kq_apply(a, 3, 3, B, u + o, rk, kc)
            elif dk == 6 and dqj == 7:
                kq_apply(a, 6, 7, B, u + o, rk, kc)
            elif dk == 3 and dqj == 7:
                kq_apply(a, 3, 7, B, u + o, rk, kc)
            elif dk == 6 and dqj == 3:
                kq_apply(a, 6, 3, B, u + o, rk, kc)
            else:
                kq_apply(a, <int>dk, <int>dqj, B, u + o, rk, kc)
        self.tree.solve_c(rk, x)
        for i in range(self.m):
            out[self.kstates[i]] = x[i]
        for c in range(self.ncomp):       # dq = u + a P dk
            row = &self.comp[c, 0]
            dq, dk, o = row[C_DQ], row[C_DK], row[C_Q]
            P = &self.pw[0] + row[C_P]
            kc = &self.kc[0] + row[C_K]
            rng = &self.prange[2 * row[C_K]]
            for s in range(dk):
                acc = a * x[kc[s]]
                for t in range(rng[2 * s], rng[2 * s + 1]):
                    u[o + t] += P[s * dq + t] * acc
            for t in range(dq):
                out[self.qstates[o + t]] = u[o + t]


cdef void block_tree_solve(void* obj, const double* rhs, double* out) noexcept:
    """``native_solve_t`` of a BlockTreeKernel (``BlockTreeKernel.native``)."""
    (<BlockTreeKernel>obj).solve_c(rhs, out)


cdef void velocity_tree_solve(void* obj, const double* rhs, double* out) noexcept:
    """``native_solve_t`` of a VelocityTreeKernel (``VelocityTreeKernel.native``)."""
    (<VelocityTreeKernel>obj).solve_c(rhs, out)


# ---- fill pattern of a fixed-pattern sparse LU (``model.solvers.second_order``'s block LU) ------
def symbolic_fill(long m, const long[::1] indptr, const long[::1] indices):
    """Pattern of L + U for the structurally symmetric (m, m) matrix given by its CSR pattern
    (``indptr``, ``indices``; the pattern of A + A^T is used), eliminated in its given order
    without pivoting: the elimination tree (Liu) and each row's reach in it (as CSparse's
    ``cs_ereach``). Returns (Fp, Fi, dpos): CSR of the filled pattern, columns ascending in
    each row, and the position of each diagonal entry."""
    import numpy as np
    cdef long i, k, t, s, nl = 0, top, j
    parent_a = np.full(m, -1, np.int64)
    ancestor_a = np.full(m, -1, np.int64)
    mark_a = np.full(m, -1, np.int64)
    stack_a = np.empty(m, np.int64)
    cdef long[::1] parent = parent_a, ancestor = ancestor_a, mark = mark_a, stack = stack_a
    # pattern of A + A^T (CSR, both triangles)
    import scipy.sparse as sps
    P = sps.csr_matrix((np.ones(indices.shape[0]), np.asarray(indices), np.asarray(indptr)), shape=(m, m))
    P = (P + P.T).tocsr()
    P.sort_indices()
    cdef long[::1] Ap = P.indptr.astype(np.int64), Ai = P.indices.astype(np.int64)
    with nogil:                               # elimination tree
        for i in range(m):
            for t in range(Ap[i], Ap[i + 1]):
                k = Ai[t]
                while k != -1 and k < i:
                    j = ancestor[k]
                    ancestor[k] = i
                    if j == -1:
                        parent[k] = i
                    k = j
    rows_L = []                               # per row, the columns k < i of L (ascending)
    for i in range(m):
        top = 0
        mark[i] = i
        for t in range(Ap[i], Ap[i + 1]):
            k = Ai[t]
            while k != -1 and k < i and mark[k] != i:
                stack[top] = k
                top += 1
                mark[k] = i
                k = parent[k]
        rows_L.append(np.sort(stack_a[:top]))
    cnt_L = np.array([r.size for r in rows_L], np.int64)
    Li = np.concatenate(rows_L) if m else np.zeros(0, np.int64)
    Lrow = np.repeat(np.arange(m, dtype=np.int64), cnt_L)
    # U's row k = L's column k (symmetric structure): the rows i > k that reach k
    order = np.lexsort((Lrow, Li))
    Ui, Urow = Lrow[order], Li[order]
    cnt_U = np.bincount(Urow, minlength=m).astype(np.int64)
    size = cnt_L + 1 + cnt_U
    Fp = np.concatenate([[0], np.cumsum(size)]).astype(np.int64)
    Fi = np.empty(Fp[m], np.int64)
    dpos = Fp[:m] + cnt_L
    Lstart = np.concatenate([[0], np.cumsum(cnt_L)])
    Ustart = np.concatenate([[0], np.cumsum(cnt_U)])
    for i in range(m):
        Fi[Fp[i]:dpos[i]] = Li[Lstart[i]:Lstart[i + 1]]
        Fi[dpos[i]] = i
        Fi[dpos[i] + 1:Fp[i + 1]] = Ui[Ustart[i]:Ustart[i + 1]]
    return Fp, Fi, dpos
