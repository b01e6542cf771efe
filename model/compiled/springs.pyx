"""Compiled kernels of ``model.components.springs`` (the numpy functions there are the reference).

Same formulas, one loop over segments instead of a dozen array passes: tension-only axial
springs with structural damping (paper eq 7-10) and their Jacobian blocks.
"""
include "arrays.pxi"


include "springs_core.pxi"
include "native.pxi"
include "bound.pxi"


cdef class _State:
    """New arrays of one segment state (S segments) and their data pointers."""
    cdef cnp.ndarray length, tangent, taut, tension, rel_vel
    cdef double* ln
    cdef double* tg
    cdef unsigned char* tt
    cdef double* tn
    cdef double* rv

    def __cinit__(self, Py_ssize_t S):
        cdef cnp.npy_intp n = S
        self.length, self.tangent, self.tension = empty_rows(S, 0), empty_rows(S, 3), empty_rows(S, 0)
        self.taut, self.rel_vel = cnp.PyArray_EMPTY(1, &n, cnp.NPY_BOOL, 0), empty_rows(S, 3)
        self.ln, self.tg = <double*>cnp.PyArray_DATA(self.length), <double*>cnp.PyArray_DATA(self.tangent)
        self.tt = <unsigned char*>cnp.PyArray_DATA(self.taut)
        self.tn, self.rv = <double*>cnp.PyArray_DATA(self.tension), <double*>cnp.PyArray_DATA(self.rel_vel)

    cdef tuple arrays(self):
        return self.length, self.tangent, self.taut, self.tension, self.rel_vel


def segment_state(P, V, a, b, L0, k, c) -> tuple:
    """Per segment s (ends a[s], b[s] in the point arrays P, V (P,3) [m], [m/s]): new arrays
    (length [m], unit tangent a -> b, taut flag (bool), tension [N], velocity of b relative to
    a [m/s]) (as ``model.components.springs.axial_springs``). Arrays float64 (int64 indices),
    C-contiguous; the indices are not range-checked."""
    cdef Py_ssize_t S = nrows(a), n = nrows(P)
    cdef const double* p = rd(P, n, 3, "P")
    cdef const double* v = rd(V, n, 3, "V")
    cdef const index_t* ia = ri(a, S, "a")
    cdef const index_t* ib = ri(b, S, "b")
    cdef const double* l0 = rd(L0, S, 0, "L0")
    cdef const double* kk = rd(k, S, 0, "k")
    cdef const double* cc = rd(c, S, 0, "c")
    cdef _State st = _State(S)
    with nogil:
        state_core(p, v, ia, ib, l0, kk, cc, S, st.ln, st.tg, st.tt, st.tn, st.rv)
    return st.arrays()


def end_forces(tension, tangent, a, b, point_force) -> None:
    """Add each segment's end forces to ``point_force`` (P,3) [N]: ``T t`` on end a, ``-T t`` on
    end b."""
    cdef Py_ssize_t S = nrows(a)
    cdef const double* tn = rd(tension, S, 0, "tension")
    cdef const double* tg = rd(tangent, S, 3, "tangent")
    cdef const index_t* ia = ri(a, S, "a")
    cdef const index_t* ib = ri(b, S, "b")
    cdef double* pf = wr(point_force, -1, 3, "point_force")
    with nogil:
        end_forces_core(tn, tg, ia, ib, S, pf)


def segment_forces(P, V, a, b, L0, k, c) -> tuple:
    """``segment_state`` and the end forces in one call (segments without a tension cap): its
    five arrays and a new ``point_force`` (P,3) [N], the sum of ``T t`` on each end a and
    ``-T t`` on each end b."""
    cdef Py_ssize_t S = nrows(a), n = nrows(P), m
    cdef const double* p = rd(P, n, 3, "P")
    cdef const double* v = rd(V, n, 3, "V")
    cdef const index_t* ia = ri(a, S, "a")
    cdef const index_t* ib = ri(b, S, "b")
    cdef const double* l0 = rd(L0, S, 0, "L0")
    cdef const double* kk = rd(k, S, 0, "k")
    cdef const double* cc = rd(c, S, 0, "c")
    cdef _State st = _State(S)
    cdef cnp.ndarray pf = empty_rows(n, 3)
    cdef double* f = <double*>cnp.PyArray_DATA(pf)
    with nogil:
        state_core(p, v, ia, ib, l0, kk, cc, S, st.ln, st.tg, st.tt, st.tn, st.rv)
        for m in range(3 * n):
            f[m] = 0.0
        end_forces_core(st.tn, st.tg, ia, ib, S, f)
    return st.arrays() + (pf,)


cdef inline void segment_blocks(Py_ssize_t s, const double[::1] length,
                                const double[:, ::1] tangent, const unsigned char[::1] taut,
                                const double[::1] tension, const double[:, ::1] rel_vel,
                                const double[::1] k, const double[::1] c,
                                const unsigned char[::1] capped, bint has_cap, double* Kp,
                                double* Kv) noexcept nogil:
    """dF_a/dp_b and dF_a/dv_b (3 x 3, row-major) of segment s."""
    cdef Py_ssize_t r, q
    cdef double L, ks, cs, TL, proj
    cdef double dvP[3]
    cdef double dT[3]
    if not taut[s]:
        for r in range(9):
            Kp[r] = 0.0
            Kv[r] = 0.0
        return
    ks, cs = k[s], c[s]
    if has_cap and capped[s]:
        ks, cs = 0.0, 0.0
    L = length[s] if length[s] > 1e-12 else 1e-12
    TL = tension[s] / L
    for q in range(3):
        dvP[q] = 0.0
        for r in range(3):
            proj = (1.0 if r == q else 0.0) - tangent[s, r] * tangent[s, q]
            dvP[q] += rel_vel[s, r] * proj
        dvP[q] /= L
        dT[q] = ks * tangent[s, q] + cs * dvP[q]
    for r in range(3):
        for q in range(3):
            proj = (1.0 if r == q else 0.0) - tangent[s, r] * tangent[s, q]
            Kp[3 * r + q] = tangent[s, r] * dT[q] + TL * proj
            Kv[3 * r + q] = cs * tangent[s, r] * tangent[s, q]


def spring_jacobian(length, tangent, taut, tension, rel_vel, k, c, capped, order, Py_ssize_t n_plain,
                    a, b, plain, G, Gw, Kp, Kv, XK, XC) -> None:
    """``SpringBlocks(...).run()``: the blocks once, from arrays bound for this call."""
    SpringBlocks(length, tangent, taut, tension, rel_vel, k, c, capped, order, n_plain, a, b, plain, G,
                 Gw, Kp, Kv, XK, XC).run()


cdef class SpringBlocks(BoundKernel):
    """The Jacobian blocks of ``AxialSprings.add_jacobian``, in one loop over the segments
    ``order``: for the first ``n_plain`` (both ends plain: a node or a fixed point) the blocks
    dF_a/dp_b and dF_a/dv_b (n_plain,3,3) (``model.components.springs.axial_springs_jacobian``,
    ``capped`` (S,) or empty: a capped segment keeps only its geometric term); for the others
    (M = len(order) - n_plain) the four component blocks (end pairs aa, ab, ba, bb, signs -, +,
    +, -) through their ends' point maps G, Gw (P,3,w): XK[q, m] = +-G_i^T (K G_j + C Gw_j),
    XC[q, m] = +-G_i^T C G_j (4, M, w, w); a ``plain`` (P,) end's map is [I 0] (no product).

    Its arrays are bound and checked once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[::1] length, tension, k, c
    cdef const double[:, ::1] tangent, rel_vel
    cdef const unsigned char[::1] taut, capped, plain
    cdef const long[::1] order, a, b
    cdef const double[:, :, ::1] G, Gw
    cdef double[:, :, ::1] Kp, Kv
    cdef double[:, :, :, ::1] XK, XC
    cdef Py_ssize_t n_plain

    def __init__(self, const double[::1] length, const double[:, ::1] tangent,
                 const unsigned char[::1] taut, const double[::1] tension,
                 const double[:, ::1] rel_vel, const double[::1] k, const double[::1] c,
                 const unsigned char[::1] capped, const long[::1] order, Py_ssize_t n_plain,
                 const long[::1] a, const long[::1] b, const unsigned char[::1] plain,
                 const double[:, :, ::1] G, const double[:, :, ::1] Gw, double[:, :, ::1] Kp,
                 double[:, :, ::1] Kv, double[:, :, :, ::1] XK, double[:, :, :, ::1] XC) -> None:
        cdef Py_ssize_t S = length.shape[0], N = order.shape[0], M = N - n_plain, P = G.shape[0]
        cdef Py_ssize_t w = G.shape[2], m, s
        cdef bint has_cap = capped.shape[0] > 0
        if w > 6 or not 0 <= n_plain <= N:
            raise ValueError(f"spring_jacobian: point maps of width {w} (at most 6), n_plain "
                             f"{n_plain} of {N}")
        if (tangent.shape[0] != S or taut.shape[0] != S or tension.shape[0] != S
                or rel_vel.shape[0] != S or k.shape[0] != S or c.shape[0] != S
                or a.shape[0] != S or b.shape[0] != S or (has_cap and capped.shape[0] != S)):
            raise ValueError(f"spring_jacobian: every segment array needs {S} rows")
        if (Kp.shape[0] != n_plain or Kv.shape[0] != n_plain or XK.shape[0] != 4 or XC.shape[0] != 4
                or XK.shape[1] != M or XC.shape[1] != M or XK.shape[2] != w or XK.shape[3] != w
                or XC.shape[2] != w or XC.shape[3] != w or plain.shape[0] != P
                or Gw.shape[0] != P or Gw.shape[2] != w):
            raise ValueError("spring_jacobian: Kp, Kv (n_plain,3,3), XK, XC (4,M,w,w), plain (P,), "
                             "G and Gw (P,3,w)")
        for m in range(N):
            s = order[m]
            if not 0 <= s < S:
                raise ValueError(f"spring_jacobian: order[{m}] = {s} is not a segment of {S}")
            if m >= n_plain and not (0 <= a[s] < P and 0 <= b[s] < P):
                raise ValueError(f"spring_jacobian: segment {s}'s ends are not points of {P}")
        self.length, self.tangent, self.taut, self.tension = length, tangent, taut, tension
        self.rel_vel, self.k, self.c, self.capped = rel_vel, k, c, capped
        self.order, self.n_plain, self.a, self.b, self.plain = order, n_plain, a, b, plain
        self.G, self.Gw, self.Kp, self.Kv, self.XK, self.XC = G, Gw, Kp, Kv, XK, XC


    cdef void run_c(self) noexcept:
        cdef const double[::1] length = self.length, tension = self.tension, k = self.k, c = self.c
        cdef const double[:, ::1] tangent = self.tangent, rel_vel = self.rel_vel
        cdef const unsigned char[::1] taut = self.taut, capped = self.capped, plain = self.plain
        cdef const long[::1] order = self.order, a = self.a, b = self.b
        cdef const double[:, :, ::1] G = self.G, Gw = self.Gw
        cdef double[:, :, ::1] Kp = self.Kp, Kv = self.Kv
        cdef double[:, :, :, ::1] XK = self.XK, XC = self.XC
        cdef Py_ssize_t n_plain = self.n_plain
        cdef Py_ssize_t N = order.shape[0], M = N - n_plain
        cdef Py_ssize_t w = G.shape[2], m, q, i, j, r, cc, e, e2, s, nr, nc
        cdef bint has_cap = capped.shape[0] > 0
        cdef long ends[2]
        cdef double sgn, acc_k, acc_c, kg, cg
        cdef double K3[9]
        cdef double C3[9]
        cdef double KG[3][6]
        cdef double CG[3][6]
        with nogil:
            for m in range(n_plain):
                segment_blocks(order[m], length, tangent, taut, tension, rel_vel, k, c, capped,
                               has_cap, &Kp[m, 0, 0], &Kv[m, 0, 0])
            for m in range(M):
                s = order[n_plain + m]
                segment_blocks(s, length, tangent, taut, tension, rel_vel, k, c, capped, has_cap, K3,
                               C3)
                ends[0], ends[1] = a[s], b[s]
                for e in range(2):          # column end j: K G_j + C Gw_j and C G_j (3 x w)
                    j = ends[e]
                    nc = 3 if plain[j] else w
                    for r in range(3):
                        for cc in range(w):
                            if cc >= nc:
                                KG[r][cc] = 0.0
                                CG[r][cc] = 0.0
                            elif plain[j]:
                                KG[r][cc] = K3[3 * r + cc]
                                CG[r][cc] = C3[3 * r + cc]
                            else:
                                kg = 0.0
                                cg = 0.0
                                for q in range(3):
                                    kg = kg + K3[3 * r + q] * G[j, q, cc] + C3[3 * r + q] * Gw[j, q, cc]
                                    cg = cg + C3[3 * r + q] * G[j, q, cc]
                                KG[r][cc] = kg
                                CG[r][cc] = cg
                    for q in range(2):      # row end i: G_i^T (.) with the pair's sign
                        i = ends[q]
                        sgn = -1.0 if q == e else 1.0
                        nr = 3 if plain[i] else w
                        for r in range(w):
                            for cc in range(w):
                                if r >= nr:
                                    XK[2 * q + e, m, r, cc] = 0.0
                                    XC[2 * q + e, m, r, cc] = 0.0
                                elif plain[i]:
                                    XK[2 * q + e, m, r, cc] = sgn * KG[r][cc]
                                    XC[2 * q + e, m, r, cc] = sgn * CG[r][cc]
                                else:
                                    acc_k = 0.0
                                    acc_c = 0.0
                                    for e2 in range(3):
                                        acc_k = acc_k + G[i, e2, r] * KG[e2][cc]
                                        acc_c = acc_c + G[i, e2, r] * CG[e2][cc]
                                    XK[2 * q + e, m, r, cc] = sgn * acc_k
                                    XC[2 * q + e, m, r, cc] = sgn * acc_c

