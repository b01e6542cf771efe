"""Compiled kernels of ``model.system``'s own part of f: the points of the nodes, the node loads
of gravity, buoyancy and fluid inertia, and Newton's law at the nodes (the numpy code in
``System.evaluate`` is the reference). One call each instead of several array passes.
"""

include "arrays.pxi"
include "surface_core.pxi"
include "nodes_core.pxi"


cdef class NodeKernels:
    """The node phases of ``System.evaluate`` with the nodes' constants taken once: the state's
    layout (N nodes, positions from index ``pos0`` of x, velocities from ``vel0``), the number
    of points, and the per-node rows (N,3) of net weight [N], fluid inertia rho V + A [kg] and
    effective mass [kg] (held, not copied)."""
    cdef object keep
    cdef Py_ssize_t pos0, vel0, N, n_points, n
    cdef const double* weight
    cdef const double* inertia
    cdef const double* mass

    def __init__(self, Py_ssize_t n, Py_ssize_t pos0, Py_ssize_t vel0, Py_ssize_t N, Py_ssize_t n_points,
                 weight_rows, inertia_rows, mass_rows) -> None:
        if pos0 < 0 or vel0 < 0 or pos0 + 3 * N > n or vel0 + 3 * N > n or n_points < N:
            raise ValueError("node rows outside the state, or fewer points than nodes")
        self.keep = (weight_rows, inertia_rows, mass_rows)
        self.n, self.pos0, self.vel0, self.N, self.n_points = n, pos0, vel0, N, n_points
        self.weight = rd(weight_rows, N, 3, "weight_rows")
        self.inertia = rd(inertia_rows, N, 3, "inertia_rows")
        self.mass = rd(mass_rows, N, 3, "mass_rows")

    def points(self, x):
        """(P, V) (n_points, 3), new: rows 0..N-1 the node positions [m] and velocities [m/s]
        of x; P's other rows unset (each group places its own points), V's zero."""
        cdef const double* xs = rd(x, self.n, 0, "x")
        cdef cnp.ndarray P = empty_rows(self.n_points, 3), V = empty_rows(self.n_points, 3)
        cdef double* p = <double*>cnp.PyArray_DATA(P)
        cdef double* v = <double*>cnp.PyArray_DATA(V)
        cdef Py_ssize_t m, M = 3 * self.N
        with nogil:
            for m in range(M):
                p[m] = xs[self.pos0 + m]
                v[m] = xs[self.vel0 + m]
            for m in range(M, 3 * self.n_points):
                v[m] = 0.0
        return P, V

    def loads(self, point_force, af):
        """Node forces (N,3) [N], new: the segments' forces on the nodes (rows 0..N-1 of
        ``point_force``) plus the net weight plus the fluid inertia times ``af`` (the fluid
        acceleration [m/s^2] at the fluid points, nodes first; None: no waves)."""
        cdef const double* pf = rd(point_force, self.n_points, 3, "point_force")
        cdef const double* a = NULL
        cdef cnp.ndarray F = empty_rows(self.N, 3)
        cdef double* f = <double*>cnp.PyArray_DATA(F)
        cdef Py_ssize_t M = 3 * self.N
        if af is not None:
            a = rd(af, -1, 3, "af")
            if nrows(af) < self.N:
                raise ValueError("af: at least a row per node")
        with nogil:
            node_loads_core(pf, self.weight, self.inertia, a, M, f)
        return F

    def rates(self, x, node_force):
        """dx (n,), new: the node position rates (the velocities of x) and the node
        accelerations F/m [m/s^2]; the groups write the other entries (``add_rates``)."""
        cdef const double* xs = rd(x, self.n, 0, "x")
        cdef const double* f = rd(node_force, self.N, 3, "node_force")
        cdef cnp.ndarray dx = empty_rows(self.n, 0)
        cdef double* d = <double*>cnp.PyArray_DATA(dx)
        cdef Py_ssize_t M = 3 * self.N
        with nogil:
            node_rates_core(xs, f, self.mass, self.pos0, self.vel0, M, d)
        return dx


def wet_fractions(shape, size, eta, pos, wet, dwet) -> None:
    """``FreeSurface.wet_nodes`` (``model.components.free_surface``, the numpy reference): per
    node the submerged fraction into ``wet`` and dphi/dz [1/m] into ``dwet`` (N,), from the
    node codes ``shape`` (N,) int64 (0 line, 1 sphere, 2 bar), ``size`` (N,) [m], the elevation
    ``eta`` over the nodes (at least N) [m] and ``pos`` (N,3) [m]."""
    cdef Py_ssize_t N = nrows(shape)
    cdef const index_t* sh = ri(shape, N, "shape")
    cdef const double* sz = rd(size, N, 0, "size")
    cdef const double* p = rd(pos, N, 3, "pos")
    cdef const double* e = rd(eta, -1, 0, "eta")
    cdef double* w = wr(wet, N, 0, "wet")
    cdef double* d = wr(dwet, N, 0, "dwet")
    if nrows(eta) < N:
        raise ValueError(f"eta: at least {N} entries, got {nrows(eta)}")
    with nogil:
        wet_fractions_core(sh, sz, e, p, N, w, d)


def wet_loads(point_force, wet, volume, added, mass, double rho, double g, af, node_force,
              mass_eff) -> None:
    """``FreeSurface.add_node_loads`` from the segments' forces: ``node_force`` (N,3) [N] = the
    nodes' rows of ``point_force`` plus the wet part's net weight and fluid inertia (``af`` the
    fluid acceleration at the fluid points, nodes first, or None), ``mass_eff`` (N,) [kg] =
    m + phi A; ``wet``, ``volume`` [m^3], ``added`` [kg], ``mass`` [kg] (N,); rho [kg/m^3],
    g [m/s^2]."""
    cdef Py_ssize_t N = nrows(wet)
    cdef const double* pf = rd(point_force, -1, 3, "point_force")
    cdef const double* w = rd(wet, N, 0, "wet")
    cdef const double* v = rd(volume, N, 0, "volume")
    cdef const double* ad = rd(added, N, 0, "added")
    cdef const double* m = rd(mass, N, 0, "mass")
    cdef double* f = wr(node_force, N, 3, "node_force")
    cdef double* me = wr(mass_eff, N, 0, "mass_eff")
    cdef const double* a = NULL
    if nrows(point_force) < N:
        raise ValueError(f"point_force: at least a row per node ({N})")
    if af is not None:
        a = rd(af, -1, 3, "af")
        if nrows(af) < N:
            raise ValueError(f"af: at least a row per node ({N})")
    with nogil:
        wet_loads_core(pf, w, v, ad, m, rho, g, a, N, f, me)
