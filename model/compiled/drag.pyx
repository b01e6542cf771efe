"""Compiled kernels of the drag groups, on the formulas of ``model.components.morison``:
``model.components.segment_drag`` (half-segment drag),
``model.components.knot_drag`` (sphere drag on net knots) and ``model.components.seabed``
(penalty seabed). The numpy functions in those modules are the reference; the formulas here are
the same, written as one loop over elements instead of a dozen array passes.

Conventions: ``u`` the fluid velocity relative to the element [m/s], ``t`` its unit axis,
``ct = fraction rho Cdt pi d L`` and ``cn = fraction rho Cdn d L`` [kg/m] its folded drag
constants (``model.components.morison``); an empty ``wet`` means fully submerged (no free
surface), an empty ``hydro`` no drag output.
"""

include "arrays.pxi"
include "drag_core.pxi"
include "native.pxi"
include "bound.pxi"


def segment_drag_forces(uf, vel, node, sel, length, tangent, ct, cn, wet, node_force, hydro) -> None:
    """Half-segment drag (``model.components.segment_drag.SegmentDrag.add_forces``): end e on
    node ``node[e]`` of segment ``sel[e]``, ``ct``, ``cn`` per unit length [kg/m^2] (times the
    segment's stretched length here), the relative flow uf - vel at the node; scaled by the
    node's ``wet`` fraction and added to ``node_force`` (N,3) [N] (and ``hydro``). ``uf`` has
    at least N rows (the fluid points: nodes first)."""
    cdef Py_ssize_t E = nrows(node), N = nrows(vel), S = nrows(length)
    cdef bint surface = none_or(wet, N, "wet") > 0, record = none_or(hydro, N, "hydro") > 0
    cdef const double* U = rd(uf, -1, 3, "uf")
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef const index_t* nd = ri(node, E, "node")
    cdef const index_t* sl = ri(sel, E, "sel")
    cdef const double* ln = rd(length, S, 0, "length")
    cdef const double* tg = rd(tangent, S, 3, "tangent")
    cdef const double* t = rd(ct, E, 0, "ct")
    cdef const double* c = rd(cn, E, 0, "cn")
    cdef const double* w = rd(wet, -1, 0, "wet")
    cdef double* f_out = wr(node_force, N, 3, "node_force")
    cdef double* h_out = wr(hydro, -1, 3, "hydro")
    if nrows(uf) < N:
        raise ValueError("uf: at least a row per node")
    with nogil:
        segment_drag_core(U, v, nd, sl, ln, tg, t, c, E, w if surface else NULL, f_out,
                          h_out if record else NULL)


cdef class SegmentDragBlocks(BoundKernel):
    """Jacobian blocks of :func:`segment_drag_forces` for each end e (E,3,3): ``Kb`` dF/dp_b of
    the far end b of the segment (the axis and the length as functions of p_b; dF/dp_a = -Kb),
    ``Cu`` dF/du (so dF/dv_node = -Cu), both times the node's wet fraction, and with a free
    surface ``Kw`` F dphi/dz in the z column (``model.components.free_surface.wet_column``).

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, ::1] uf
    cdef const double[:, ::1] vel
    cdef const long[::1] node
    cdef const long[::1] sel
    cdef const double[::1] length
    cdef const double[:, ::1] tangent
    cdef const double[::1] ct
    cdef const double[::1] cn
    cdef const double[::1] wet
    cdef const double[::1] dwet
    cdef double[:, :, ::1] Kb
    cdef double[:, :, ::1] Cu
    cdef double[:, :, ::1] Kw

    def __init__(self, const double[:, ::1] uf, const double[:, ::1] vel, const long[::1] node,
                     const long[::1] sel, const double[::1] length, const double[:, ::1] tangent,
                     const double[::1] ct, const double[::1] cn, const double[::1] wet,
                     const double[::1] dwet, double[:, :, ::1] Kb, double[:, :, ::1] Cu,
                     double[:, :, ::1] Kw) -> None:
        self.uf = uf
        self.vel = vel
        self.node = node
        self.sel = sel
        self.length = length
        self.tangent = tangent
        self.ct = ct
        self.cn = cn
        self.wet = wet
        self.dwet = dwet
        self.Kb = Kb
        self.Cu = Cu
        self.Kw = Kw


    cdef void run_c(self) noexcept:
        cdef const double[:, ::1] uf = self.uf
        cdef const double[:, ::1] vel = self.vel
        cdef const long[::1] node = self.node
        cdef const long[::1] sel = self.sel
        cdef const double[::1] length = self.length
        cdef const double[:, ::1] tangent = self.tangent
        cdef const double[::1] ct = self.ct
        cdef const double[::1] cn = self.cn
        cdef const double[::1] wet = self.wet
        cdef const double[::1] dwet = self.dwet
        cdef double[:, :, ::1] Kb = self.Kb
        cdef double[:, :, ::1] Cu = self.Cu
        cdef double[:, :, ::1] Kw = self.Kw
        cdef Py_ssize_t e, E = node.shape[0], n, s
        cdef bint surface = wet.shape[0] > 0
        cdef double uu[3]
        cdef double tt[3]
        cdef double f[3]
        cdef double fl[3]
        cdef double Du[9]
        cdef double Dt[9]
        cdef double Dtt[3]
        cdef double phi, L, Lc, iL, x
        cdef int r, q
        with nogil:
            for e in range(E):
                n, s = node[e], sel[e]
                for r in range(3):
                    uu[r] = uf[n, r] - vel[n, r]
                    tt[r] = tangent[s, r]
                L = length[s]
                cylinder_local(uu, tt, ct[e] * L, cn[e] * L, f, Du, Dt)
                Lc = L if L > 1e-12 else 1e-12
                iL = 1.0 / Lc
                for r in range(3):
                    fl[r] = f[r] * iL
                phi = wet[n] if surface else 1.0
                # dF/dp_b = dF/dt (I - t t^T)/L + (F/L) t^T, with dF/dt (I - t t^T) = dF/dt - (dF/dt t) t^T
                for r in range(3):
                    Dtt[r] = Dt[3 * r] * tt[0] + Dt[3 * r + 1] * tt[1] + Dt[3 * r + 2] * tt[2]
                for r in range(3):
                    for q in range(3):
                        x = (Dt[3 * r + q] - Dtt[r] * tt[q]) * iL + fl[r] * tt[q]
                        if surface:
                            Kb[e, r, q] = x * phi
                            Cu[e, r, q] = Du[3 * r + q] * phi
                        else:
                            Kb[e, r, q] = x
                            Cu[e, r, q] = Du[3 * r + q]
                if surface:
                    for r in range(3):
                        Kw[e, r, 0] = 0.0
                        Kw[e, r, 1] = 0.0
                        Kw[e, r, 2] = fl[r] * L * dwet[n]


def knot_drag_forces(uf, vel, c, wet, node_force, hydro) -> None:
    """Sphere drag c |u| u [N], u = uf - vel, on nodes 0..N-1 (N = len(c), ``c`` [kg/m]) times
    their wet fraction, added to ``node_force`` and ``hydro`` (N,3)
    (``model.components.knot_drag.KnotDrag.add_forces``); ``uf`` has at least N rows."""
    cdef Py_ssize_t N = nrows(c)
    cdef bint surface = none_or(wet, N, "wet") > 0
    cdef const double* U = rd(uf, -1, 3, "uf")
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef const double* cc = rd(c, N, 0, "c")
    cdef const double* w = rd(wet, -1, 0, "wet")
    cdef double* f = wr(node_force, N, 3, "node_force")
    cdef double* h = wr(hydro, N, 3, "hydro")
    if nrows(uf) < N:
        raise ValueError("uf: at least a row per node")
    with nogil:
        knot_drag_core(U, v, cc, N, w if surface else NULL, f, h)


cdef class KnotDragBlocks(BoundKernel):
    """Jacobian blocks of :func:`knot_drag_forces` (N,3,3): ``Cu`` d(c |u| u)/du times the wet
    fraction (dF/dv = -Cu) and, with a free surface, ``Kw`` F dphi/dz in the z column.

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, ::1] uf
    cdef const double[:, ::1] vel
    cdef const double[::1] c
    cdef const double[::1] wet
    cdef const double[::1] dwet
    cdef double[:, :, ::1] Cu
    cdef double[:, :, ::1] Kw

    def __init__(self, const double[:, ::1] uf, const double[:, ::1] vel, const double[::1] c,
                     const double[::1] wet, const double[::1] dwet, double[:, :, ::1] Cu,
                     double[:, :, ::1] Kw) -> None:
        self.uf = uf
        self.vel = vel
        self.c = c
        self.wet = wet
        self.dwet = dwet
        self.Cu = Cu
        self.Kw = Kw


    cdef void run_c(self) noexcept:
        cdef const double[:, ::1] uf = self.uf
        cdef const double[:, ::1] vel = self.vel
        cdef const double[::1] c = self.c
        cdef const double[::1] wet = self.wet
        cdef const double[::1] dwet = self.dwet
        cdef double[:, :, ::1] Cu = self.Cu
        cdef double[:, :, ::1] Kw = self.Kw
        cdef Py_ssize_t n, N = c.shape[0]
        cdef bint surface = wet.shape[0] > 0
        cdef double u[3]
        cdef double mag, safe, phi
        cdef int r, q
        with nogil:
            for n in range(N):
                for r in range(3):
                    u[r] = uf[n, r] - vel[n, r]
                mag = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
                safe = mag if mag > 1e-12 else 1e-12
                phi = wet[n] if surface else 1.0
                for r in range(3):
                    for q in range(3):
                        Cu[n, r, q] = c[n] * ((safe if r == q else 0.0) + u[r] * u[q] / safe) * phi
                if surface:
                    for r in range(3):
                        Kw[n, r, 0] = 0.0
                        Kw[n, r, 1] = 0.0
                        Kw[n, r, 2] = c[n] * mag * u[r] * dwet[n]


def seabed_forces(pos, vel, nodes, k, c, double depth, node_force) -> None:
    """Penalty seabed at z = -depth [m] (``model.components.seabed.SeabedContact.add_forces``):
    k pen - c z' [N] on the z of each node below it, k [N/m], c [N s/m]."""
    cdef Py_ssize_t M = nrows(nodes), N = nrows(pos)
    cdef const double* p = rd(pos, N, 3, "pos")
    cdef const double* v = rd(vel, N, 3, "vel")
    cdef const index_t* nd = ri(nodes, M, "nodes")
    cdef const double* kk = rd(k, M, 0, "k")
    cdef const double* cc = rd(c, M, 0, "c")
    cdef double* f = wr(node_force, N, 3, "node_force")
    with nogil:
        seabed_core(p, v, nd, kk, cc, M, depth, f)


cdef class SeabedBlocks(BoundKernel):
    """dF_z/dz = -k and dF_z/dz' = -c (M,1,1) on the nodes below the seabed, zero elsewhere.

    Its arrays are bound once, here: ``run`` (or the C step ``native`` hands a
    ``model.compiled.assembly.StepChain``) recomputes its outputs from their present values."""
    cdef const double[:, ::1] pos
    cdef const long[::1] nodes
    cdef const double[::1] k
    cdef const double[::1] c
    cdef double depth
    cdef double[:, :, ::1] Kz
    cdef double[:, :, ::1] Cz

    def __init__(self, const double[:, ::1] pos, const long[::1] nodes, const double[::1] k,
                     const double[::1] c, double depth, double[:, :, ::1] Kz,
                     double[:, :, ::1] Cz) -> None:
        self.pos = pos
        self.nodes = nodes
        self.k = k
        self.c = c
        self.depth = depth
        self.Kz = Kz
        self.Cz = Cz


    cdef void run_c(self) noexcept:
        cdef const double[:, ::1] pos = self.pos
        cdef const long[::1] nodes = self.nodes
        cdef const double[::1] k = self.k
        cdef const double[::1] c = self.c
        cdef double depth = self.depth
        cdef double[:, :, ::1] Kz = self.Kz
        cdef double[:, :, ::1] Cz = self.Cz
        cdef Py_ssize_t i, M = nodes.shape[0]
        with nogil:
            for i in range(M):
                if -depth - pos[nodes[i], 2] > 0:
                    Kz[i, 0, 0] = -k[i]
                    Cz[i, 0, 0] = -c[i]
                else:
                    Kz[i, 0, 0] = 0.0
                    Cz[i, 0, 0] = 0.0

