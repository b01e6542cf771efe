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


cdef inline void _skew(const double* v, double* S) noexcept nogil:
    S[0], S[1], S[2] = 0.0, -v[2], v[1]
    S[3], S[4], S[5] = v[2], 0.0, -v[0]
    S[6], S[7], S[8] = -v[1], v[0], 0.0


def body_accelerations(const double[:, :, ::1] Kb, const double[:, :, ::1] Cb,
                       const long[::1] ci, const double[::1] node_inv_mass,
                       const double[:, :, ::1] R, const double[:, ::1] Dinv,
                       const double[:, ::1] inertia, const double[:, ::1] acc,
                       const double[:, ::1] omega, const long[::1] bdiag,
                       double[:, :, ::1] Aq, double[:, :, ::1] Au) -> None:
    """dacc/dq and dacc/du per component pair (U,6,6) from the generalised-force sums Kb, Cb
    with acc = M^-1 Q (``model.components.rigid_bodies.RigidBodies.accelerations`` is the
    reference): a node's rows times 1/m (``node_inv_mass`` (N,) [1/kg]; its padding rows 0), a
    body's translation rows times R D^-1 R^T (``Dinv`` (B,3) [1/kg]), its rotation rows times
    J^-1 (``inertia`` (B,3) [kg m^2]); on each body's diagonal pair (``bdiag``) the rotation
    derivative of R D^-1 R^T F (``acc`` (B,3) [m/s^2] the body's acceleration) and the
    gyroscopic term (``omega`` (B,3) [rad/s], body frame). Pairs are rows of the component
    ``ci`` (nodes 0..N-1, then bodies)."""
    cdef Py_ssize_t U = Kb.shape[0], N = node_inv_mass.shape[0], B = R.shape[0]
    cdef Py_ssize_t p, c, j, r, q, m, k
    cdef double s, t0
    cdef double MB[9]
    cdef double S1[9]
    cdef double S2[9]
    cdef double D[9]
    cdef double fb[3]
    cdef double v[3]
    if Kb.shape[1] != 6 or Cb.shape[0] != U or Aq.shape[0] != U or Au.shape[0] != U \
            or ci.shape[0] != U:
        raise ValueError("body_accelerations: Kb, Cb, Aq, Au must be (U, 6, 6) and ci (U,)")
    if Dinv.shape[0] != B or inertia.shape[0] != B or acc.shape[0] != B or omega.shape[0] != B \
            or bdiag.shape[0] != B:
        raise ValueError(f"body_accelerations: every body array needs {B} rows")
    for p in range(U):
        if not (0 <= ci[p] < N + B):
            raise ValueError(f"body_accelerations: pair {p} has row component {ci[p]} of {N + B}")
    for j in range(B):
        if not (0 <= bdiag[j] < U):
            raise ValueError(f"body_accelerations: body {j} has diagonal pair {bdiag[j]} of {U}")
    with nogil:
        for p in range(U):
            c = ci[p]
            if c < N:
                s = node_inv_mass[c]
                for r in range(6):
                    if r == 3:
                        s = 0.0             # a node's padding rows
                    for q in range(6):
                        Aq[p, r, q] = s * Kb[p, r, q]
                        Au[p, r, q] = s * Cb[p, r, q]
                continue
            j = c - N
            for r in range(3):              # R D^-1 R^T of this body
                for q in range(3):
                    t0 = 0.0
                    for m in range(3):
                        t0 = t0 + R[j, r, m] * Dinv[j, m] * R[j, q, m]
                    MB[3 * r + q] = t0
            for r in range(3):
                for q in range(6):
                    t0 = 0.0
                    for m in range(3):
                        t0 = t0 + MB[3 * r + m] * Kb[p, m, q]
                    Aq[p, r, q] = t0
                    t0 = 0.0
                    for m in range(3):
                        t0 = t0 + MB[3 * r + m] * Cb[p, m, q]
                    Au[p, r, q] = t0
            for r in range(3, 6):
                s = 1.0 / inertia[j, r - 3]
                for q in range(6):
                    Aq[p, r, q] = s * Kb[p, r, q]
                    Au[p, r, q] = s * Cb[p, r, q]
        for j in range(B):
            p = bdiag[j]
            # d(M^-1 F)/dtheta = R (D^-1 [f_b]x - [D^-1 f_b]x), f_b = R^T M acc = D R^T acc
            for m in range(3):
                t0 = 0.0
                for k in range(3):
                    t0 = t0 + R[j, k, m] * acc[j, k]
                fb[m] = t0 / Dinv[j, m]
                v[m] = Dinv[j, m] * fb[m]
            _skew(fb, S1)
            _skew(v, S2)
            for m in range(3):
                for k in range(3):
                    D[3 * m + k] = Dinv[j, m] * S1[3 * m + k] - S2[3 * m + k]
            for r in range(3):
                for k in range(3):
                    t0 = 0.0
                    for m in range(3):
                        t0 = t0 + R[j, r, m] * D[3 * m + k]
                    Aq[p, r, 3 + k] += t0
            # gyroscopic: d(-J^-1 w x J w)/dw = -J^-1 ([w]x J - [J w]x)
            for m in range(3):
                v[m] = inertia[j, m] * omega[j, m]
            _skew(&omega[j, 0], S1)
            _skew(v, S2)
            for r in range(3):
                for k in range(3):
                    Au[p, 3 + r, 3 + k] += -(1.0 / inertia[j, r]) * (S1[3 * r + k] * inertia[j, k]
                                                                   - S2[3 * r + k])
