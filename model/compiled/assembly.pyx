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

cnp.import_array()

cdef double SIGN[2]
SIGN[0], SIGN[1] = 1.0, -1.0
# a value's source: the block array's number in the high bits, its entry in the low 24
SRC_SHIFT = 24
cdef int SHIFT = 24
cdef int LOCAL = (1 << 24) - 1
MAX_ARRAYS = 127            # the array number fits the int32's 7 bits above the entry


cdef inline bint outside(int v, int k, Py_ssize_t A, const Py_ssize_t* size, int t,
                         Py_ssize_t n) noexcept nogil:
    """Source v (array k) outside the arrays, or target t outside [0, n)."""
    return v < 0 or k >= A or (v & LOCAL) >= size[k] or <size_t>t >= <size_t>n


def pair_sums(list arrays, const int[::1] src, const signed char[::1] neg, const int[::1] tgt,
              Py_ssize_t n_first, double[::1] out) -> None:
    """``out[tgt[e]] = s[e] * value[src[e]]`` with s = -1 where ``neg[e]``, else +1, for the
    first ``n_first`` entries (one per target hit), ``+=`` for the others, in entry order
    (``neg`` empty: all +1); a value is entry ``src & (2^24 - 1)`` of the C-contiguous float64
    array number ``src >> 24`` of ``arrays`` (the groups' block arrays as they made them: not
    concatenated first); targets in [0, len(out)); slots no entry targets are left as they
    are. With every target's first entry among the first ``n_first`` and its others after them
    in their order, this is ``np.bincount(tgt, values[vsrc] * sign)`` at the targets hit (values
    the arrays concatenated), bit for bit (the same products summed in the same order;
    bincount's 0.0 + v is v). No memset of the slots no entry targets (a w = 6 pattern's node
    pairs are 3/4 padding), no branch per entry. 32-bit sources, 8-bit signs, no concatenated
    copy: the Jacobian is memory-bound in a run (a run's caches hold f's and the solve's data
    between Jacobians), and these arrays are most of its traffic."""
    cdef Py_ssize_t e, E = tgt.shape[0], n = out.shape[0], bad = -1, A = len(arrays), a
    cdef bint signed = neg.shape[0] > 0
    cdef signed char plus = 0
    # no flags: every entry reads the one +1 flag (1.0 * value is the value, bit for bit)
    cdef const signed char* flag = &neg[0] if signed else &plus
    cdef Py_ssize_t step = 1 if signed else 0
    cdef int v, k
    cdef const double** base
    cdef Py_ssize_t* size
    if src.shape[0] != E or (signed and neg.shape[0] != E):
        raise ValueError(f"pair_sums: src ({src.shape[0]}) and neg ({neg.shape[0]}) must have "
                         f"one entry per target ({E})")
    if not 0 <= n_first <= E:
        raise ValueError(f"pair_sums: n_first must lie in [0, {E}], got {n_first}")
    if A > MAX_ARRAYS:
        raise ValueError(f"pair_sums: at most {MAX_ARRAYS} arrays, got {A}")
    base = <const double**>malloc((A + 1) * sizeof(double*))
    size = <Py_ssize_t*>malloc((A + 1) * sizeof(Py_ssize_t))
    if base == NULL or size == NULL:
        free(base)
        free(size)
        raise MemoryError()
    try:
        for a in range(A):
            arr = arrays[a]
            if not cnp.PyArray_Check(arr) or cnp.PyArray_TYPE(<cnp.ndarray>arr) != cnp.NPY_DOUBLE \
                    or not cnp.PyArray_IS_C_CONTIGUOUS(<cnp.ndarray>arr):
                raise ValueError(f"pair_sums: arrays[{a}] is not a C-contiguous float64 array")
            base[a] = <const double*>cnp.PyArray_DATA(<cnp.ndarray>arr)
            size[a] = cnp.PyArray_SIZE(<cnp.ndarray>arr)
        with nogil:     # each entry checked as it is read (predicted): never a write outside
            for e in range(n_first):
                v = src[e]
                k = v >> SHIFT
                if outside(v, k, A, size, tgt[e], n):
                    bad = e
                    break
                out[tgt[e]] = SIGN[flag[e * step] != 0] * base[k][v & LOCAL]
            for e in range(n_first if bad < 0 else E, E):
                v = src[e]
                k = v >> SHIFT
                if outside(v, k, A, size, tgt[e], n):
                    bad = e
                    break
                out[tgt[e]] += SIGN[flag[e * step] != 0] * base[k][v & LOCAL]
    finally:
        free(base)
        free(size)
    if bad >= 0:
        if <size_t>tgt[bad] >= <size_t>n:
            raise ValueError(f"pair_sums: targets must lie in [0, {n}), got {tgt[bad]} at entry {bad}")
        raise ValueError(f"pair_sums: source {src[bad]} at entry {bad} is outside the {A} arrays")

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
