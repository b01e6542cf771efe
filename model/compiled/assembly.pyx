"""Compiled kernels of the Jacobian assembly (``model.jacobian``; the numpy code there is the
reference).

Same sums, one loop instead of a gather, a sign multiply and a ``bincount`` (each a full pass
with its own temporary): the groups' blocks summed into one w x w block per coupled component
pair, and the CSR data of df/dx gathered from the acceleration blocks, the quaternion columns
and the quaternion-rate blocks without concatenating them first.
"""
from libc.string cimport memset


def pair_sums(const double[::1] values, const long[::1] vsrc, const double[::1] sign,
              const long[::1] tgt, double[::1] out) -> None:
    """``out[tgt[e]] += sign[e] * values[vsrc[e]]`` over the entries e, after ``out`` is zeroed
    (``sign`` empty: all +1); targets in [0, len(out)). The numpy reference is
    ``np.bincount(tgt, values[vsrc] * sign)``: the same products summed from 0.0 in the same
    (entry) order, so the results are equal bit for bit. (No branch per entry: most targets of
    a longline get one or two entries, where summing runs in a register loses to mispredicted
    branches.)"""
    cdef Py_ssize_t e, E = tgt.shape[0], n = out.shape[0], bad = -1
    cdef bint signed = sign.shape[0] > 0
    if vsrc.shape[0] != E or (signed and sign.shape[0] != E):
        raise ValueError(f"pair_sums: vsrc ({vsrc.shape[0]}) and sign ({sign.shape[0]}) must have "
                         f"one entry per target ({E})")
    with nogil:
        if n:
            memset(&out[0], 0, n * sizeof(double))
        if signed:      # two loops: a test of `signed` per entry costs a third of the time
            for e in range(E):
                if <size_t>tgt[e] >= <size_t>n:    # never taken for a Pattern: predicted
                    bad = e
                    break
                out[tgt[e]] += sign[e] * values[vsrc[e]]
        else:
            for e in range(E):
                if <size_t>tgt[e] >= <size_t>n:
                    bad = e
                    break
                out[tgt[e]] += values[vsrc[e]]
    if bad >= 0:
        raise ValueError(f"pair_sums: targets must lie in [0, {n}), got {tgt[bad]} at entry {bad}")


def state_data(const double[:, :, ::1] Aq, const double[:, :, ::1] Au,
               const double[:, :, ::1] Xi, const long[::1] bcol, const long[::1] bj,
               const double[:, :, ::1] Om, const double[:, :, ::1] Qm, const long[::1] src,
               double[::1] out) -> None:
    """CSR data of df/dx: ``out[e] = S[src[e]]`` with S the concatenation (never built) of
    ``Aq`` (U,w,w) dacc/dq, the quaternion columns ``Aq[bcol, :, 3:] @ Xi[bj]`` (K,w,4),
    ``Au`` (U,w,w) dacc/du, ``Om`` (B,4,4) dqdot/dq, ``Qm`` (B,4,3) dqdot/domega and a 1
    (the kinematic rows), as ``model.jacobian_blocks.Pattern`` numbers the sources."""
    cdef Py_ssize_t U = Aq.shape[0], w = Aq.shape[1], K = bcol.shape[0], B = Om.shape[0]
    cdef Py_ssize_t o1 = U * w * w, o2 = o1 + K * w * 4, o3 = o2 + U * w * w
    cdef Py_ssize_t o4 = o3 + B * 16, o5 = o4 + B * 12
    cdef Py_ssize_t e, E = src.shape[0], s, k, r, c, p, m, bad = -1
    cdef const double* aq = &Aq[0, 0, 0] if U else NULL
    cdef const double* au = &Au[0, 0, 0] if U else NULL
    cdef const double* om = &Om[0, 0, 0] if B else NULL
    cdef const double* qm = &Qm[0, 0, 0] if B else NULL
    cdef double acc
    if Au.shape[0] != U or Au.shape[1] != w or Au.shape[2] != w or (U and Aq.shape[2] != w):
        raise ValueError("state_data: Aq and Au must both be (U, w, w)")
    if out.shape[0] != E:
        raise ValueError(f"state_data: out has {out.shape[0]} entries for {E} sources")
    if K and w != 6:
        raise ValueError(f"state_data: quaternion columns need w = 6 (got {w})")
    if bj.shape[0] != K:
        raise ValueError(f"state_data: bcol ({K}) and bj ({bj.shape[0]}) must have equal lengths")
    for k in range(K):
        if not (0 <= bcol[k] < U and 0 <= bj[k] < Xi.shape[0]):
            raise ValueError(f"state_data: quaternion column {k} names pair {bcol[k]} of {U}, "
                             f"body {bj[k]} of {Xi.shape[0]}")
    with nogil:
        for e in range(E):
            s = src[e]
            if <size_t>s > <size_t>o5:       # never taken for a Pattern: predicted, free
                bad = e
                break
            if s < o1:
                out[e] = aq[s]
            elif s < o2:                    # a quaternion column: one row of the 6x3 @ 3x4
                s -= o1
                k, r, c = s // (w * 4), (s // 4) % w, s % 4
                p = bcol[k]
                acc = 0.0
                for m in range(3):
                    acc = acc + Aq[p, r, 3 + m] * Xi[bj[k], m, c]
                out[e] = acc
            elif s < o3:
                out[e] = au[s - o2]
            elif s < o4:
                out[e] = om[s - o3]
            elif s < o5:
                out[e] = qm[s - o4]
            else:
                out[e] = 1.0
    if bad >= 0:
        raise ValueError(f"state_data: sources must lie in [0, {o5}], got {src[bad]} at entry {bad}")
