"""Compiled kernels of the Jacobian assembly (``model.jacobian``; the numpy code there is the
reference).

Same sums, one loop instead of a gather, a sign multiply and a ``bincount`` (each a full pass
with its own temporary): the groups' blocks summed into one w x w block per coupled component
pair (into a buffer the pattern keeps: slots no entry targets stay as they are, zero), the
quaternion columns and quaternion-rate blocks written after those sums, and the CSR data of
df/dx gathered from that buffer with one scale per row (the nodes' 1/m).
"""


from libc.stdlib cimport malloc, free

cimport numpy as cnp
import numpy as np

cnp.import_array()

cdef double SIGN[2]
SIGN[0], SIGN[1] = 1.0, -1.0
# a value's source: the block array's number in the high bits, its entry in the low 24
cdef enum:
    SHIFT = 24                  # compile-time constants: the entry loop's shift and mask
    LOCAL = (1 << 24) - 1
SRC_SHIFT = SHIFT
MAX_ARRAYS = 127            # the array number fits the int32's 7 bits above the entry


cdef class PairSums:
    """The block sums of one Jacobian pattern: ``plan(arrays, out)`` sets ``out[tgt[e]] = s[e] *
    value[src[e]]`` with s = -1 where ``neg[e]``, else +1, for the first ``n_first`` entries
    (one per target hit), ``+=`` for the others, in entry order (``neg`` empty: all +1); a value
    is entry ``src & (2^24 - 1)`` of the C-contiguous float64 array number ``src >> 24`` of
    ``arrays`` (the groups' block arrays as they made them: not concatenated first); slots no
    entry targets are left as they are. With every target's first entry among the first
    ``n_first`` and its others after them in their order, this is ``np.bincount(tgt,
    values[vsrc] * sign)`` at the targets hit (values the arrays concatenated), bit for bit
    (the same products summed in the same order; bincount's 0.0 + v is v).

    The sources and targets are checked once, here (a pattern's are fixed; the plan keeps its
    own read-only copies): per array the size its sources need, and the largest target; a call
    checks only that each array is that large and ``out`` longer than that target, so the loop
    over the entries has no test in it (half the cost of a per-entry check: the sums are most
    of a Jacobian's traffic). 32-bit sources, 8-bit signs; no memset of the slots no entry
    targets (a w = 6 pattern's node pairs are 3/4 padding)."""
    cdef readonly object src, neg, tgt
    cdef const int[::1] s, t
    cdef const signed char[::1] f
    cdef readonly Py_ssize_t n_first, n_arrays, t_max
    cdef readonly object need          # (n_arrays,) int64: entries each array must have

    def __init__(self, src, neg, tgt, Py_ssize_t n_first):
        self.src = np.array(src, dtype=np.int32)
        self.neg = np.array(neg, dtype=np.int8)
        self.tgt = np.array(tgt, dtype=np.int32)
        for a in (self.src, self.neg, self.tgt):
            a.flags.writeable = False
        cdef Py_ssize_t E = self.tgt.shape[0], e
        if self.src.shape[0] != E or (self.neg.shape[0] and self.neg.shape[0] != E):
            raise ValueError(f"PairSums: src ({self.src.shape[0]}) and neg ({self.neg.shape[0]}) must "
                             f"have one entry per target ({E})")
        if not 0 <= n_first <= E:
            raise ValueError(f"PairSums: n_first must lie in [0, {E}], got {n_first}")
        if E and self.tgt.min() < 0:
            raise ValueError(f"PairSums: targets must be >= 0, got {self.tgt.min()}")
        if E and self.src.min() < 0:
            raise ValueError(f"PairSums: source {self.src.min()} is negative")
        k = self.src >> SHIFT
        self.n_arrays = int(k.max()) + 1 if E else 0
        if self.n_arrays > MAX_ARRAYS:
            raise ValueError(f"PairSums: at most {MAX_ARRAYS} arrays, got a source in array {self.n_arrays - 1}")
        need = np.zeros(self.n_arrays, np.int64)
        np.maximum.at(need, k, (self.src & LOCAL).astype(np.int64) + 1)
        self.need = need
        self.t_max = int(self.tgt.max()) if E else -1
        self.s, self.t, self.f = self.src, self.tgt, self.neg
        self.n_first = n_first

    def __call__(self, list arrays, double[::1] out) -> None:
        """The sums into ``out`` from the block ``arrays`` (ValueError, before any write, for
        an array shorter than its sources need or not C-contiguous float64, too few arrays, or
        ``out`` not longer than the largest target)."""
        cdef Py_ssize_t e, E = self.t.shape[0], A = len(arrays), a
        cdef bint signed = self.f.shape[0] > 0
        cdef signed char plus = 0
        cdef const signed char* flag = &self.f[0] if signed else &plus
        cdef Py_ssize_t step = 1 if signed else 0
        cdef const int* src = &self.s[0] if E else NULL
        cdef const int* tgt = &self.t[0] if E else NULL
        cdef int v
        cdef const double** base
        cdef const long[::1] need = self.need
        cdef double* o
        cdef Py_ssize_t n1 = self.n_first
        if self.t_max >= out.shape[0]:
            raise ValueError(f"PairSums: targets must lie in [0, {out.shape[0]}), got {self.t_max}")
        if A < self.n_arrays:
            raise ValueError(f"PairSums: a source is outside the {A} arrays (it names array "
                             f"{self.n_arrays - 1})")
        base = <const double**>malloc((A + 1) * sizeof(double*))
        if base == NULL:
            raise MemoryError()
        try:
            for a in range(A):
                arr = arrays[a]
                if not cnp.PyArray_Check(arr) or cnp.PyArray_TYPE(<cnp.ndarray>arr) != cnp.NPY_DOUBLE \
                        or not cnp.PyArray_IS_C_CONTIGUOUS(<cnp.ndarray>arr):
                    raise ValueError(f"PairSums: arrays[{a}] is not a C-contiguous float64 array")
                if a < self.n_arrays and cnp.PyArray_SIZE(<cnp.ndarray>arr) < need[a]:
                    raise ValueError(f"PairSums: a source is outside the {A} arrays (entry "
                                     f"{need[a] - 1} of arrays[{a}], which has "
                                     f"{cnp.PyArray_SIZE(<cnp.ndarray>arr)})")
                base[a] = <const double*>cnp.PyArray_DATA(<cnp.ndarray>arr)
            o = &out[0] if out.shape[0] else NULL
            with nogil:
                for e in range(n1):
                    v = src[e]
                    o[tgt[e]] = SIGN[flag[e * step] != 0] * base[v >> SHIFT][v & LOCAL]
                for e in range(n1, E):
                    v = src[e]
                    o[tgt[e]] += SIGN[flag[e * step] != 0] * base[v >> SHIFT][v & LOCAL]
        finally:
            free(base)


def quaternion_terms(const double[:, :, ::1] Aq, const double[:, ::1] quat,
                     const double[:, ::1] omega, const long[::1] bcol, const long[::1] bj,
                     double[::1] out) -> None:
    """The sources of df/dx after the pair sums, into ``out`` (K*w*4 + 28 B + 1): the quaternion
    columns ``Aq[bcol, :, 3:] @ Xi[bj]`` (K,w,4) with Xi (B,3,4) of ``model.rigid.xi_matrix``
    (dtheta = Xi dq), then ``Om`` (B,4,4) and ``Qm`` (B,4,3) of ``model.rigid.qrate_jacobian``
    (d qdot/dq, d qdot/domega for qdot = 1/2 q (x) (0, omega)) and a 1 (the kinematic rows)."""
    cdef Py_ssize_t U = Aq.shape[0], w = Aq.shape[1], K = bcol.shape[0], B = quat.shape[0]
    cdef Py_ssize_t k, r, c, m, b, o
    cdef double qw, qx, qy, qz, p, q, s
    cdef double Xi[3][4]
    if out.shape[0] != K * w * 4 + 28 * B + 1:
        raise ValueError(f"quaternion_terms: out has {out.shape[0]} entries for "
                         f"{K * w * 4 + 28 * B + 1}")
    if K and w != 6:
        raise ValueError(f"quaternion_terms: quaternion columns need w = 6 (got {w})")
    if bj.shape[0] != K or omega.shape[0] != B or quat.shape[1] != 4 or omega.shape[1] != 3:
        raise ValueError("quaternion_terms: bcol and bj of equal lengths, quat (B,4), omega (B,3)")
    for k in range(K):
        if not (0 <= bcol[k] < U and 0 <= bj[k] < B):
            raise ValueError(f"quaternion_terms: quaternion column {k} names pair {bcol[k]} of "
                             f"{U}, body {bj[k]} of {B}")
    with nogil:
        for k in range(K):
            b = bj[k]
            qw, qx, qy, qz = 2.0 * quat[b, 0], 2.0 * quat[b, 1], 2.0 * quat[b, 2], 2.0 * quat[b, 3]
            Xi[0][0], Xi[0][1], Xi[0][2], Xi[0][3] = -qx, qw, qz, -qy
            Xi[1][0], Xi[1][1], Xi[1][2], Xi[1][3] = -qy, -qz, qw, qx
            Xi[2][0], Xi[2][1], Xi[2][2], Xi[2][3] = -qz, qy, -qx, qw
            for r in range(w):
                for c in range(4):
                    s = 0.0
                    for m in range(3):
                        s = s + Aq[bcol[k], r, 3 + m] * Xi[m][c]
                    out[(k * w + r) * 4 + c] = s
        o = K * w * 4
        for b in range(B):
            p, q, s = 0.5 * omega[b, 0], 0.5 * omega[b, 1], 0.5 * omega[b, 2]
            out[o + 0], out[o + 1], out[o + 2], out[o + 3] = 0.0, -p, -q, -s
            out[o + 4], out[o + 5], out[o + 6], out[o + 7] = p, 0.0, s, -q
            out[o + 8], out[o + 9], out[o + 10], out[o + 11] = q, -s, 0.0, p
            out[o + 12], out[o + 13], out[o + 14], out[o + 15] = s, q, -p, 0.0
            o += 16
        for b in range(B):
            qw, qx, qy, qz = 0.5 * quat[b, 0], 0.5 * quat[b, 1], 0.5 * quat[b, 2], 0.5 * quat[b, 3]
            out[o + 0], out[o + 1], out[o + 2] = -qx, -qy, -qz
            out[o + 3], out[o + 4], out[o + 5] = qw, -qz, qy
            out[o + 6], out[o + 7], out[o + 8] = qz, qw, -qx
            out[o + 9], out[o + 10], out[o + 11] = -qy, qx, qw
            o += 12
        out[o] = 1.0


def row_gather(const double[::1] values, const double[::1] row_scale, const int[::1] indptr,
               const int[::1] src, double[::1] out) -> None:
    """CSR data ``out[e] = row_scale[i] * values[src[e]]`` for the entries e of row i
    (``indptr`` (n+1,) of the CSR structure, ``row_scale`` (n,)); sources in [0, len(values))."""
    cdef Py_ssize_t n = row_scale.shape[0], E = src.shape[0], V = values.shape[0], i, e, bad = -1
    cdef double s
    if indptr.shape[0] != n + 1 or out.shape[0] != E or indptr[0] != 0 or indptr[n] != E:
        raise ValueError(f"row_gather: indptr ({indptr.shape[0]}) must be the row pointer of "
                         f"{n} rows over the {E} sources, out ({out.shape[0]}) one per source")
    with nogil:
        for i in range(n):
            s = row_scale[i]
            if indptr[i + 1] > E or indptr[i] < 0:
                bad = i
                break
            for e in range(indptr[i], indptr[i + 1]):
                if <size_t>src[e] >= <size_t>V:     # never taken for a Pattern: predicted
                    bad = n + e
                    break
                out[e] = s * values[src[e]]
            if bad >= 0:
                break
    if 0 <= bad < n:
        raise ValueError(f"row_gather: indptr[{bad}:{bad + 2}] outside [0, {E}]")
    if bad >= n:
        raise ValueError(f"row_gather: sources must lie in [0, {V}), got {src[bad - n]} at entry "
                         f"{bad - n}")
