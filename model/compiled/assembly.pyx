"""Compiled kernels of the Jacobian assembly (``model.jacobian``; the numpy code there is the
reference).

Same sums, one loop instead of a gather, a sign multiply and a ``bincount`` (each a full pass
with its own temporary): the groups' blocks summed into one w x w block per coupled component
pair (into a buffer the pattern keeps: slots no entry targets stay as they are, zero), the
quaternion columns and quaternion-rate blocks written after those sums, and the CSR data of
df/dx gathered from that buffer with one scale per row (the nodes' 1/m).

``PairSums.bind`` and ``QuaternionTerms`` are bound to their arrays once; with the groups' bound
kernels they are the steps of a ``StepChain``, which runs a whole Jacobian's kernels in one call
(``model.jacobian_chain.StepChainPlan``).
"""


from libc.stdlib cimport malloc, free

cimport numpy as cnp
import numpy as np

include "native.pxi"
include "bound.pxi"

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
                pair_sums(E, n1, src, tgt, flag, step, base, o)
        finally:
            free(base)

    def bind(self, list arrays, double[::1] out):
        """These sums on fixed ``arrays`` into a fixed ``out``, checked once (as a call checks
        them): a step of a ``StepChain``."""
        self(arrays, out)           # the checks (and one pass of the sums)
        return BoundPairSums(self, arrays, out)


cdef void pair_sums(Py_ssize_t E, Py_ssize_t n1, const int* src, const int* tgt,
                    const signed char* flag, Py_ssize_t step, const double** base,
                    double* o) noexcept nogil:
    """The loops of ``PairSums.__call__`` (its first entries stored, the others added)."""
    cdef Py_ssize_t e
    cdef int v
    for e in range(n1):
        v = src[e]
        o[tgt[e]] = SIGN[flag[e * step] != 0] * base[v >> SHIFT][v & LOCAL]
    for e in range(n1, E):
        v = src[e]
        o[tgt[e]] += SIGN[flag[e * step] != 0] * base[v >> SHIFT][v & LOCAL]


cdef class BoundPairSums(BoundKernel):
    """``PairSums`` bound to its block arrays and output (``PairSums.bind``, which checked
    them): ``run`` or the C step ``native`` redo the sums from the arrays' present values."""
    cdef PairSums sums
    cdef list arrays
    cdef object out_keep
    cdef const double** base
    cdef double* o
    cdef signed char plus

    def __cinit__(self):
        self.base = NULL

    def __init__(self, PairSums sums, list arrays, double[::1] out) -> None:
        cdef Py_ssize_t a, A = len(arrays)
        self.sums, self.arrays, self.out_keep = sums, list(arrays), out
        self.base = <const double**>malloc((A + 1) * sizeof(double*))
        if self.base == NULL:
            raise MemoryError()
        for a in range(A):
            self.base[a] = <const double*>cnp.PyArray_DATA(<cnp.ndarray>self.arrays[a])
        self.o = &out[0] if out.shape[0] else NULL
        self.plus = 0

    def __dealloc__(self):
        free(self.base)


    cdef void run_c(self) noexcept:
        cdef PairSums p = self.sums
        cdef Py_ssize_t E = p.t.shape[0]
        cdef bint signed = p.f.shape[0] > 0
        if E == 0:
            return
        pair_sums(E, p.n_first, &p.s[0], &p.t[0], &p.f[0] if signed else &self.plus,
                  1 if signed else 0, self.base, self.o)


cdef class StepChain(BoundKernel):
    """Bound kernels (each with a ``native()`` step: ``native.pxi``) run in their order by one
    call, without a Python frame between them: a Jacobian's blocks, sums and terms from the
    present values of the arrays its steps were bound to. Itself a bound kernel (``native``):
    a compiled step loop runs it (``model.jacobian_chain.NativeJacobian``); ``runs`` counts the
    calls both ways."""
    cdef native_step_t* fns
    cdef void** objs
    cdef Py_ssize_t n
    cdef readonly list steps
    cdef public long runs

    def __cinit__(self):
        self.fns, self.objs, self.n = NULL, NULL, 0

    def __init__(self, list steps) -> None:
        cdef Py_ssize_t i, n = len(steps)
        self.steps = list(steps)            # alive while their pointers are held
        self.fns = <native_step_t*>malloc((n + 1) * sizeof(native_step_t))
        self.objs = <void**>malloc((n + 1) * sizeof(void*))
        if self.fns == NULL or self.objs == NULL:
            raise MemoryError()
        for i in range(n):
            cap, obj = self.steps[i].native()
            if obj is not self.steps[i]:
                raise ValueError(f"StepChain: step {i}'s native() names another object")
            self.fns[i] = <native_step_t>PyCapsule_GetPointer(cap, NATIVE_STEP)
            self.objs[i] = <void*>obj
        self.n = n

    def __dealloc__(self):
        free(self.fns)
        free(self.objs)

    def __call__(self) -> None:
        self.run_c()

    cdef void run_c(self) noexcept:
        cdef Py_ssize_t i
        for i in range(self.n):
            self.fns[i](self.objs[i])
        self.runs += 1


def quaternion_terms(Aq, quat, omega, bcol, bj, out) -> None:
    """``QuaternionTerms(...).run()``: once, on arrays bound for this call."""
    QuaternionTerms(Aq, quat, omega, bcol, bj, out).run()


cdef class QuaternionTerms(BoundKernel):
    """The sources of df/dx after the pair sums, into ``out`` (K*w*4 + 28 B + 1): the quaternion
    columns ``Aq[bcol, :, 3:] @ Xi[bj]`` (K,w,4) with Xi (B,3,4) of ``model.rigid.xi_matrix``
    (dtheta = Xi dq), then ``Om`` (B,4,4) and ``Qm`` (B,4,3) of ``model.rigid.qrate_jacobian``
    (d qdot/dq, d qdot/domega for qdot = 1/2 q (x) (0, omega)) and a 1 (the kinematic rows).

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, :, ::1] Aq
    cdef const double[:, ::1] quat
    cdef const double[:, ::1] omega
    cdef const long[::1] bcol
    cdef const long[::1] bj
    cdef double[::1] out

    def __init__(self, const double[:, :, ::1] Aq, const double[:, ::1] quat,
                     const double[:, ::1] omega, const long[::1] bcol, const long[::1] bj,
                     double[::1] out) -> None:
        cdef Py_ssize_t U = Aq.shape[0], w = Aq.shape[1], K = bcol.shape[0], B = quat.shape[0], k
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
        self.Aq = Aq
        self.quat = quat
        self.omega = omega
        self.bcol = bcol
        self.bj = bj
        self.out = out


    cdef void run_c(self) noexcept:
        cdef const double[:, :, ::1] Aq = self.Aq
        cdef const double[:, ::1] quat = self.quat
        cdef const double[:, ::1] omega = self.omega
        cdef const long[::1] bcol = self.bcol
        cdef const long[::1] bj = self.bj
        cdef double[::1] out = self.out
        cdef Py_ssize_t U = Aq.shape[0], w = Aq.shape[1], K = bcol.shape[0], B = quat.shape[0]
        cdef Py_ssize_t k, r, c, m, b, o
        cdef double qw, qx, qy, qz, p, q, s
        cdef double Xi[3][4]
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


cdef class RowGather(BoundKernel):
    """``row_gather(values, row_scale, indptr, src, out)`` bound once (checked here, as
    ``row_gather`` checks each call): ``run`` or the C step ``native`` redo ``out`` from the
    present values, for a Jacobian the compiled step loop takes without Python
    (``model.jacobian_chain.NativeJacobian``)."""
    cdef const double[::1] values, row_scale
    cdef const int[::1] indptr, src
    cdef double[::1] out

    def __init__(self, const double[::1] values, const double[::1] row_scale,
                 const int[::1] indptr, const int[::1] src, double[::1] out) -> None:
        cdef Py_ssize_t n = row_scale.shape[0], E = src.shape[0], V = values.shape[0], i, e
        if indptr.shape[0] != n + 1 or out.shape[0] != E or indptr[0] != 0 or indptr[n] != E:
            raise ValueError(f"RowGather: indptr ({indptr.shape[0]}) must be the row pointer of "
                             f"{n} rows over the {E} sources, out ({out.shape[0]}) one per source")
        for i in range(n):
            if indptr[i + 1] < indptr[i]:
                raise ValueError(f"RowGather: indptr decreases at row {i}")
        for e in range(E):
            if not 0 <= src[e] < V:
                raise ValueError(f"RowGather: sources must lie in [0, {V}), got {src[e]} at entry {e}")
        self.values, self.row_scale, self.indptr, self.src, self.out = values, row_scale, indptr, src, out

    cdef void run_c(self) noexcept:
        # local pointers: the loop reads no attribute of self (which the stores could alias)
        cdef Py_ssize_t n = self.row_scale.shape[0], i, e
        cdef const double* v = &self.values[0]
        cdef const int* src = &self.src[0] if self.src.shape[0] else NULL
        cdef double* out = &self.out[0] if self.out.shape[0] else NULL
        cdef const double* scale = &self.row_scale[0] if n else NULL
        cdef const int* ptr = &self.indptr[0]
        cdef double s
        with nogil:
            for i in range(n):
                s = scale[i]
                for e in range(ptr[i], ptr[i + 1]):
                    out[e] = s * v[src[e]]
