"""The Dormand-Prince loop of ``model.solvers.rk45.RK45`` with a node-only line's whole f in C:
Python calls it once per ``advance`` (a communication step), not once per stage.

``LineRhs`` is f of a scene made of nodes only: tension-only springs, half-segment drag, a
penalty seabed, knot drag (a net) and supports that are fixed, harmonic or driven, in still
water or a uniform current, with or without a regular wave (``model.line_kernel`` says which
scenes qualify). It calls the same kernels as the System's compiled f (``springs_core.pxi``,
``drag_core.pxi``, ``nodes_core.pxi``, ``waves_core.pxi``: one source) in the same order, and
the support motion as ``model.components.supports.Supports.update`` computes it, so it equals
``System.evaluate`` bit for bit; ``System.fun`` calls it (one call instead of one per group).

``ExplicitLoop.advance`` takes the steps of ``RK45._step_impl`` (the reference) up to a target
time: the same tableau (passed in as data), step clipping, error norm and step control, with
``A[s, :s] @ K[:s]`` and ``e @ K`` by BLAS ``dgemv`` and the norm by ``ddot``, as numpy does
them (its matmul of a vector and a C-ordered matrix is that ``dgemv``; summed in a loop instead,
the stages from the fifth on differ in the last bit), so the two loops agree bit for bit where
both BLAS sum alike
(tests/test_compiled_explicit.py).
"""
from libc.math cimport sin, cos, pow, fabs, isfinite, INFINITY, NAN
from libc.string cimport memcpy, memcmp
from scipy.linalg.cython_blas cimport dgemv

import numpy as np

include "arrays.pxi"
include "springs_core.pxi"
include "drag_core.pxi"
include "surface_core.pxi"
include "nodes_core.pxi"
include "waves_core.pxi"
include "step_core.pxi"
include "bodies_core.pxi"
include "native.pxi"

# support motions (``model.components.supports.MOTIONS`` without "table") and force groups
MOTION_CODES = {"fixed": 0, "harmonic": 1, "driven": 2}
GROUP_CODES = {"segment_drag": 1, "seabed": 2, "knot_drag": 3, "rigid": 4, "point": 5, "touchdown": 6}
WAVE_CODES = {"none": 0, "regular": 1, "irregular": 2, "irregular_single": 3}
DEF MAX_GROUPS = 8


cdef class LineRhs:
    """f of a node-only line scene: N nodes (positions from x[pos0], velocities from x[vel0],
    n = 6 N states), the support points in rows N.. of the points (``home`` (m,3) [m],
    ``set_of_point`` (m,)), per support set its motion code, harmonic amplitude [m], angular
    frequency [rad/s] and phase [rad] (each (sets,3)) and its driven hold d0 [m], v0 [m/s] from
    t0 [s]; the segments (ends a, b, L0 [m], k [N/m], c [N s/m]); the drag ends (node, segment,
    ct, cn: ``model.components.segment_drag``); the seabed nodes (k [N/m], c [N s/m], depth
    [m]); the node rows (N,3) of net weight [N], mass [kg] and fluid inertia rho V + A [kg];
    the knots' drag constants (N,) [kg/m] (empty: none); the current (3,) [m/s]; the wave
    (``WAVE_CODES``; ``model.waves.base.Wave.kernel_parameters``): a regular wave's 14 kernel
    parameters, an irregular sea's (17, N) components or, in single precision, the pair of them
    and its (13, N) float32 rows (``model.compiled.waves.irregular``), its stretching, the water depth [m]
    and ramp time [s] (an irregular sea's; a regular wave has them among its parameters);
    whether the drag is summed into a hydrodynamic force (a net's output); the force groups in
    evaluation order (``GROUP_CODES``). Arrays are held, not copied."""
    cdef object keep
    cdef readonly Py_ssize_t n
    cdef Py_ssize_t N, pos0, vel0, n_points, m_sup, n_sets, S, E, M, n_groups
    cdef const double* home
    cdef const index_t* set_of
    cdef const index_t* motion
    cdef const double* amp
    cdef const double* omega
    cdef const double* phase
    cdef const double* d0
    cdef const double* v0
    cdef double t0, depth
    cdef const index_t* a
    cdef const index_t* b
    cdef const double* L0
    cdef const double* k
    cdef const double* c
    cdef const index_t* nd
    cdef const index_t* sl
    cdef const double* ct
    cdef const double* cn
    cdef const index_t* sb
    cdef const double* sbk
    cdef const double* sbc
    cdef const double* weight
    cdef const double* mass
    cdef const double* inertia
    cdef const double* knot_c
    cdef double wave[14]
    cdef const double* comp
    cdef const float* comp_single        # NULL: the sea's sums in double
    cdef Py_ssize_t n_comp
    cdef double wave_depth, ramp_time
    cdef double cur[3]
    cdef int waves
    cdef bint wheeler, record
    # bodies (``set_rigid``, ``set_point_bodies``, ``set_paper_blocks``, ``set_touchdown``)
    cdef Py_ssize_t B, Bp, K, Ks, n_fluid, rb0, quat0, vb0, omega0, point0, fluid0
    cdef const double* r_ct
    cdef const double* r_cn
    cdef const double* r_cs
    cdef const unsigned char* r_sphere
    cdef const double* r_weight
    cdef const double* r_inertia_f
    cdef const double* r_attach
    cdef const double* r_rho_volume
    cdef const double* r_mass
    cdef const double* r_J
    cdef const double* r_inv_m
    cdef double r_g
    cdef const index_t* p_node
    cdef const index_t* p_parent
    cdef const double* p_ct
    cdef const double* p_cn
    cdef const double* p_cs
    cdef const unsigned char* p_sphere
    cdef const index_t* k_idx
    cdef const index_t* k_pts
    cdef const index_t* k_node
    cdef const double* k_home
    cdef const unsigned char* k_slipped
    cdef Py_ssize_t KL
    cdef const index_t* l_idx
    cdef const index_t* l_seg
    cdef const double* l_weight
    cdef const unsigned char* l_enabled
    cdef unsigned char[::1] capped
    cdef bint any_capped
    cdef Py_ssize_t KC, z0
    cdef const index_t* c_idx
    cdef const index_t* c_pts
    cdef const double* c_home
    cdef const index_t* c_seg
    cdef const double* c_friction
    cdef const double* c_weight
    cdef const double* c_s
    cdef const double* t_bottom
    cdef const unsigned char* t_sock
    cdef double t_kE, t_depth
    cdef double[::1] R, body_force, body_torque, contact
    cdef object keep_bodies
    # the free surface (``set_free_surface``): the nodes' wet fractions scale their loads and drag
    cdef bint surface
    cdef const index_t* fs_shape
    cdef const double* fs_size
    cdef const double* fs_volume
    cdef const double* fs_added
    cdef const double* fs_mass
    cdef double fs_rho, fs_g
    cdef double[::1] wet, dwet, mass_eff
    cdef bint r_surface                 # rigid bodies under the free surface (set_rigid_surface)
    cdef const double* r_length
    cdef const double* r_diameter
    cdef const double* r_added
    cdef double[::1] r_phi, r_dphi, body_mass, inv_mb
    cdef int groups[MAX_GROUPS]
    cdef double[::1] P, V, pf, Fn, U, A, eta, hydro, length, tangent, tension, rel_vel, disp, dvel
    cdef double[::1] x_last, dx_last, work
    cdef unsigned char[::1] taut
    cdef double t_last
    cdef bint evaluated
    # the sea's kinematics reused within a stage (``set_reuse``): the squared distance [m^2] a
    # fluid point may have moved since U, A, eta were evaluated at time wave_t (NAN: none) from
    # the positions wave_p; 0: evaluated at every f
    cdef double reuse_d2, wave_t
    cdef double[::1] wave_p
    #: how many f evaluated the sea's kinematics, and how many reused them (``set_reuse``)
    cdef readonly long n_kinematics, n_reused

    def __init__(self, Py_ssize_t n, Py_ssize_t n_points, Py_ssize_t n_fluid, Py_ssize_t N,
                 Py_ssize_t pos0, Py_ssize_t vel0, home, set_of_point, motion,
                 amplitude, omega, phase, d0, v0, double t0, a, b, L0, k, c, drag_node, drag_seg,
                 ct, cn, seabed_nodes, seabed_k, seabed_c, double depth, weight_rows, mass_rows,
                 inertia_rows, knot_c, fluid_velocity, int wave_kind, wave, bint wheeler,
                 double wave_depth, double ramp_time, bint record_hydro, groups) -> None:
        self.N, self.pos0, self.vel0, self.n, self.n_fluid = N, pos0, vel0, n, n_fluid
        if not (pos0 == 0 and vel0 >= 0 and 3 * N <= n and vel0 + 3 * N <= n and N <= n_fluid
                and 3 * n_fluid <= n):
            raise ValueError("node rows outside the state (positions first), or fewer fluid points than nodes")
        self.B = self.Bp = self.K = self.Ks = self.KL = self.KC = 0
        self.any_capped = False
        self.keep_bodies = []
        self.m_sup, self.n_sets, self.S, self.E, self.M = (nrows(set_of_point), nrows(motion), nrows(a),
                                                           nrows(drag_node), nrows(seabed_nodes))
        self.n_points = n_points
        if n_points < N + self.m_sup:
            raise ValueError("n_points: at least the nodes and the support points")
        if len(groups) > MAX_GROUPS:
            raise ValueError(f"groups: at most {MAX_GROUPS}")
        self.n_groups = len(groups)
        for i, g in enumerate(groups):
            if g not in (1, 2, 3, 4, 5, 6):
                raise ValueError(f"groups: codes of GROUP_CODES, got {g}")
            self.groups[i] = g
        U = np.empty((n_fluid, 3))
        U[:] = np.asarray(fluid_velocity, dtype=float)
        cdef const double* cu = rd(np.ascontiguousarray(fluid_velocity, dtype=float), 3, 0, "fluid_velocity")
        self.cur[0], self.cur[1], self.cur[2] = cu[0], cu[1], cu[2]
        self.waves, self.wheeler, self.record = wave_kind, wheeler, record_hydro
        self.wave_depth, self.ramp_time, self.comp, self.n_comp = wave_depth, ramp_time, NULL, 0
        self.comp_single = NULL
        cdef const double* wv
        cdef int q
        single = None
        if wave_kind == 3:          # the pair (components, float rows)
            if not (isinstance(wave, tuple) and len(wave) == 2):
                raise ValueError("wave: an irregular sea in single precision is the pair "
                                 "((17, N) components, (13, N) float32 rows)")
            wave, single = wave
            wave_kind = self.waves = 2
        if wave_kind == 1:
            wv = rd(wave, 14, 0, "wave (the 14 kernel parameters)")
            for q in range(14):
                self.wave[q] = wv[q]
        elif wave_kind == 2:
            if cnp.PyArray_NDIM(<cnp.ndarray>wave) != 2 or cnp.PyArray_DIM(<cnp.ndarray>wave, 0) != 17 \
                    or cnp.PyArray_DIM(<cnp.ndarray>wave, 1) % 4:
                raise ValueError("wave: the (17, N) components of an irregular sea, N a multiple of 4")
            self.n_comp = cnp.PyArray_DIM(<cnp.ndarray>wave, 1)
            self.comp = rd(wave, 17, self.n_comp, "wave")
            if single is not None:
                if not cnp.PyArray_Check(single) or cnp.PyArray_TYPE(<cnp.ndarray>single) != cnp.NPY_FLOAT32 \
                        or not cnp.PyArray_IS_C_CONTIGUOUS(<cnp.ndarray>single) \
                        or cnp.PyArray_NDIM(<cnp.ndarray>single) != 2 \
                        or cnp.PyArray_DIM(<cnp.ndarray>single, 0) != 13 \
                        or cnp.PyArray_DIM(<cnp.ndarray>single, 1) != self.n_comp or self.n_comp % 8:
                    raise ValueError(f"wave: the single rows, a C-contiguous float32 array (13, "
                                     f"{self.n_comp}) with a multiple of 8 components")
                self.comp_single = <const float*>cnp.PyArray_DATA(<cnp.ndarray>single)
        elif wave_kind != 0:
            raise ValueError(f"wave_kind: a code of WAVE_CODES, got {wave_kind}")
        # the driven hold in arrays of its own: ``set_driven`` changes it in place
        d0, v0 = np.array(d0, dtype=float), np.array(v0, dtype=float)
        self.keep = (home, set_of_point, motion, amplitude, omega, phase, d0, v0, a, b, L0, k, c,
                     drag_node, drag_seg, ct, cn, seabed_nodes, seabed_k, seabed_c, weight_rows,
                     mass_rows, inertia_rows, knot_c, U, wave, single)
        self.home = rd(home, self.m_sup, 3, "home")
        self.set_of = ri(set_of_point, self.m_sup, "set_of_point")
        self.motion = ri(motion, self.n_sets, "motion")
        self.amp = rd(amplitude, self.n_sets, 3, "amplitude")
        self.omega = rd(omega, self.n_sets, 3, "omega")
        self.phase = rd(phase, self.n_sets, 3, "phase")
        self.d0 = rd(d0, self.n_sets, 3, "d0")
        self.v0 = rd(v0, self.n_sets, 3, "v0")
        self.t0, self.depth = t0, depth
        self.a, self.b = ri(a, self.S, "a"), ri(b, self.S, "b")
        self.L0, self.k, self.c = rd(L0, self.S, 0, "L0"), rd(k, self.S, 0, "k"), rd(c, self.S, 0, "c")
        self.nd, self.sl = ri(drag_node, self.E, "drag_node"), ri(drag_seg, self.E, "drag_seg")
        self.ct, self.cn = rd(ct, self.E, 0, "ct"), rd(cn, self.E, 0, "cn")
        self.sb = ri(seabed_nodes, self.M, "seabed_nodes")
        self.sbk, self.sbc = rd(seabed_k, self.M, 0, "seabed_k"), rd(seabed_c, self.M, 0, "seabed_c")
        self.weight, self.mass = rd(weight_rows, N, 3, "weight_rows"), rd(mass_rows, N, 3, "mass_rows")
        self.inertia = rd(inertia_rows, N, 3, "inertia_rows")
        self.knot_c = NULL if nrows(knot_c) == 0 else rd(knot_c, N, 0, "knot_c")
        if 3 in groups and self.knot_c == NULL:
            raise ValueError("knot_c: a constant per node with knot drag")
        cdef Py_ssize_t s, i_, m_
        for s in range(self.S):
            if not (0 <= self.a[s] < self.n_points and 0 <= self.b[s] < self.n_points):
                raise ValueError(f"segment {s}: an end outside the points")
        for s in range(self.E):
            if not (0 <= self.nd[s] < N and 0 <= self.sl[s] < self.S):
                raise ValueError(f"drag end {s}: node or segment out of range")
        for s in range(self.M):
            if not 0 <= self.sb[s] < N:
                raise ValueError(f"seabed node {s} out of range")
        for s in range(self.m_sup):
            if not 0 <= self.set_of[s] < self.n_sets:
                raise ValueError(f"support point {s}: set out of range")
        for s in range(self.n_sets):
            if not 0 <= self.motion[s] <= 2:
                raise ValueError(f"support set {s}: motion codes of MOTION_CODES")
        self.P, self.V, self.pf = np.empty(3 * self.n_points), np.empty(3 * self.n_points), np.empty(3 * self.n_points)
        self.Fn, self.U, self.A = np.empty(3 * N), U.reshape(-1), np.zeros(3 * n_fluid)
        self.eta, self.hydro = np.empty(n_fluid), np.zeros(3 * N)
        self.R, self.body_force, self.body_torque, self.contact = (np.zeros(1), np.zeros(1), np.zeros(1),
                                                                  np.zeros(1))
        self.length, self.tension = np.empty(self.S), np.empty(self.S)
        self.tangent, self.rel_vel = np.empty(3 * self.S), np.empty(3 * self.S)
        self.taut = np.empty(self.S, dtype=np.uint8)
        self.capped = np.zeros(self.S, dtype=np.uint8)
        self.disp, self.dvel = np.zeros(3 * self.n_sets), np.zeros(3 * self.n_sets)
        self.x_last, self.dx_last = np.empty(self.n), np.empty(self.n)
        self.work = np.empty(3 * self.n_comp + 1)
        self.t_last, self.evaluated = 0.0, False
        self.reuse_d2, self.wave_t, self.wave_p = 0.0, NAN, np.zeros(1)
        self.n_kinematics = self.n_reused = 0
        self.surface, self.r_surface = False, False
        self.wet = self.dwet = self.mass_eff = np.zeros(1)
        self.r_phi = self.r_dphi = self.body_mass = self.inv_mb = np.zeros(1)

    def set_driven(self, d0, v0, double t0) -> None:
        """A new hold of the driven supports: displacement d0 [m] and velocity v0 [m/s] (sets,3)
        from t0 [s] (``Supports.set_driven``); the latest evaluation is forgotten."""
        cdef const double* a = rd(d0, self.n_sets, 3, "d0")
        cdef const double* b = rd(v0, self.n_sets, 3, "v0")
        if self.n_sets:
            memcpy(<double*>self.d0, a, 3 * self.n_sets * sizeof(double))
            memcpy(<double*>self.v0, b, 3 * self.n_sets * sizeof(double))
        self.t0 = t0
        self.forget()

    def set_reuse(self, double distance) -> None:
        """Reuse the sea's kinematics (the fluid velocity and acceleration and the elevation at
        the fluid points) in an f at the time of the last evaluation of them while no fluid point
        has moved more than ``distance`` [m] from where they were evaluated (``wave.reuse_phase``
        / the sea's largest wavenumber: ``model.environment``); 0: evaluated at every f. A
        stage's Newton iterations share their time, so they share the kinematics until the
        iterate moves that far; ``forget`` drops them."""
        if not (isfinite(distance) and distance >= 0.0):
            raise ValueError(f"set_reuse: a distance >= 0 [m], got {distance}")
        self.reuse_d2 = distance * distance
        self.wave_p = np.zeros(max(3 * self.n_fluid, 1))
        self.wave_t = NAN

    cdef bint kinematics_kept(self, double t, const double* pos) noexcept nogil:
        """Whether U, A, eta hold the sea at time t within ``set_reuse``'s distance of pos."""
        cdef Py_ssize_t i
        cdef double dx, dy, dz
        cdef const double* p0 = &self.wave_p[0]
        if self.reuse_d2 <= 0.0 or t != self.wave_t:
            return False
        for i in range(self.n_fluid):
            dx = pos[3 * i] - p0[3 * i]
            dy = pos[3 * i + 1] - p0[3 * i + 1]
            dz = pos[3 * i + 2] - p0[3 * i + 2]
            if not dx * dx + dy * dy + dz * dz <= self.reuse_d2:     # (a NaN position: not kept)
                return False
        return True

    def set_rigid_surface(self, length, diameter, added) -> None:
        """The rigid bodies under the free surface (after ``set_rigid`` and ``set_free_surface``;
        ``RigidBodies.surface_args``): their length, diameter (B,) [m] and body-frame added mass
        (B,3) [kg]. Each body's weight, fluid inertia, drag and added mass then take its wet
        fraction (``RigidBodies.wet``, ``add_forces``, ``add_rates``)."""
        cdef Py_ssize_t B = self.B
        if not (self.B and self.surface):
            raise ValueError("set_rigid_surface: after set_rigid and set_free_surface")
        self.keep_bodies.append((length, diameter, added))
        self.r_length, self.r_diameter = rd(length, B, 0, "length"), rd(diameter, B, 0, "diameter")
        self.r_added = rd(added, B, 3, "added")
        self.r_phi, self.r_dphi = np.zeros(B), np.zeros(B)
        self.body_mass, self.inv_mb = np.zeros(3 * B), np.zeros(3 * B)
        self.r_surface = True

    def set_free_surface(self, shape, size, volume, added, mass, double rho, double g) -> None:
        """The free surface (``model.components.free_surface.FreeSurface.kernel_args``): per node
        its shape code, size [m], volume [m^3], added mass [kg] and mass [kg] (N,); rho
        [kg/m^3], g [m/s^2]. The nodes' loads, drag and masses then take their wet fractions
        (``FreeSurface.wet_nodes``, ``add_node_loads``) from the elevation over them (0 in still
        water)."""
        cdef Py_ssize_t N = self.N, i
        self.keep_bodies.append((shape, size, volume, added, mass))
        self.fs_shape, self.fs_size = ri(shape, N, "shape"), rd(size, N, 0, "size")
        self.fs_volume, self.fs_added = rd(volume, N, 0, "volume"), rd(added, N, 0, "added")
        self.fs_mass = rd(mass, N, 0, "mass")
        for i in range(N):
            if not 0 <= self.fs_shape[i] <= 2:
                raise ValueError(f"free surface: node {i}'s shape code must be 0, 1 or 2")
        self.fs_rho, self.fs_g = rho, g
        self.wet, self.dwet, self.mass_eff = np.zeros(N), np.zeros(N), np.zeros(N)
        self.eta[:] = 0.0           # still water: the kernel writes it only with waves
        self.surface = True

    def set_rigid(self, ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, rho_volume, mass,
                  double g, inertia, tuple rows, inv_m) -> None:
        """Rigid bodies: the arguments of ``model.compiled.bodies.RigidKernels`` and the inverse
        translational masses (B,3) [1/kg]; their centres must follow the nodes in x and among
        the fluid points (``model.layout``)."""
        cdef Py_ssize_t B = nrows(ct)
        n, self.rb0, self.quat0, self.vb0, self.omega0, self.point0, self.fluid0 = rows
        if n != self.n or self.rb0 != 3 * self.N or self.fluid0 != self.N or self.n_fluid != self.N + B \
                or self.point0 + B > self.n_points or max(self.quat0 + 4 * B, self.vb0 + 3 * B,
                                                          self.omega0 + 3 * B) > self.n:
            raise ValueError("rows: the bodies' state, points or fluid points out of place")
        self.keep_bodies.append((ct, cn, c_sphere, sphere, weight, fluid_inertia, attach, rho_volume, mass,
                                 inertia, inv_m))
        self.r_ct, self.r_cn, self.r_cs = rd(ct, B, 0, "ct"), rd(cn, B, 0, "cn"), rd(c_sphere, B, 0, "c_sphere")
        self.r_sphere, self.r_weight = ru8(sphere, B, "sphere"), rd(weight, B, 0, "weight")
        self.r_inertia_f, self.r_attach = rd(fluid_inertia, B, 3, "fluid_inertia"), rd(attach, B, 3, "attach")
        self.r_rho_volume, self.r_mass = rd(rho_volume, B, 0, "rho_volume"), rd(mass, B, 0, "mass")
        self.r_J, self.r_inv_m, self.r_g = rd(inertia, B, 3, "inertia"), rd(inv_m, B, 3, "inv_m"), g
        self.R, self.body_force, self.body_torque = np.zeros(9 * B), np.zeros(3 * B), np.zeros(3 * B)
        self.contact = np.zeros(B)
        self.B = B

    def set_point_bodies(self, node, parent, ct, cn, c_sphere, sphere) -> None:
        """Point-mass bodies: the arguments of ``model.compiled.bodies.PointKernels``."""
        cdef Py_ssize_t B = nrows(node), i
        self.keep_bodies.append((node, parent, ct, cn, c_sphere, sphere))
        self.p_node, self.p_parent = ri(node, B, "node"), ri(parent, B, "parent")
        self.p_ct, self.p_cn, self.p_cs = rd(ct, B, 0, "ct"), rd(cn, B, 0, "cn"), rd(c_sphere, B, 0, "c_sphere")
        self.p_sphere = ru8(sphere, B, "sphere")
        for i in range(B):
            if not (0 <= self.p_node[i] < self.N and 0 <= self.p_parent[i] < self.N):
                raise ValueError(f"point body {i}: node or parent out of range")
        self.Bp = B

    def set_paper_blocks(self, idx, pts, node, home, slipped) -> None:
        """Paper-rule blocks: the arguments of ``model.compiled.bodies.PaperKernels`` and the
        block set's slip flags (held: read at every evaluation, as the set changes them)."""
        cdef Py_ssize_t K = nrows(idx), Ks = nrows(node), i
        self.keep_bodies.append((idx, pts, node, home, slipped))
        self.k_idx, self.k_pts = ri(idx, K, "idx"), ri(pts, K, "pts")
        self.k_node, self.k_home = ri(node, Ks, "node"), rd(home, Ks, 3, "home")
        self.k_slipped = ru8(slipped, Ks, "slipped")
        for i in range(K):
            if not (0 <= self.k_idx[i] < Ks and 0 <= self.k_pts[i] < self.n_points
                    and 0 <= self.k_node[self.k_idx[i]] < self.N):
                raise ValueError(f"paper block {i}: block, point or node out of range")
        self.K, self.Ks = K, Ks

    def set_lift(self, idx, segment, weight, enabled) -> None:
        """Lift-off of the paper-rule blocks ``idx`` (after ``set_paper_blocks``, of the same
        block set: its slip flags): a slipped block's line ``segment`` (Ks,) holds its tension at
        most at the block's submerged ``weight`` (Ks,) [N] (``model.components.block_lift``),
        while ``enabled`` (1,) is set (held: read at every evaluation)."""
        cdef Py_ssize_t KL = nrows(idx), i
        if self.K == 0:
            raise ValueError("set_lift: the paper-rule blocks first (set_paper_blocks)")
        self.keep_bodies.append((idx, segment, weight, enabled))
        self.l_idx = ri(idx, KL, "idx")
        self.l_seg, self.l_weight = ri(segment, self.Ks, "segment"), rd(weight, self.Ks, 0, "weight")
        self.l_enabled = ru8(enabled, 1, "enabled")
        for i in range(KL):
            if not (0 <= self.l_idx[i] < self.Ks and 0 <= self.l_seg[self.l_idx[i]] < self.S):
                raise ValueError(f"lift block {i}: block or segment out of range")
        self.KL = KL

    def set_coulomb(self, idx, pts, home, segment, friction, weight, c_s, Py_ssize_t z0) -> None:
        """Coulomb blocks ``idx`` (K,) of a block set (its points ``pts`` (K,), ``home`` (Ks,3)
        [m], line ``segment``, ``friction`` and submerged ``weight`` [N] (Ks,)) with sliding
        resistances ``c_s`` (K,) [N s/m] and their horizontal positions at x[z0:z0 + 2K]
        (``model.components.block_coulomb``)."""
        cdef Py_ssize_t K = nrows(idx), Ks = nrows(home), i
        if not (0 <= z0 and z0 + 2 * K <= self.n):
            raise ValueError("z0: the blocks' positions outside the state")
        self.keep_bodies.append((idx, pts, home, segment, friction, weight, c_s))
        self.c_idx, self.c_pts, self.c_s = ri(idx, K, "idx"), ri(pts, K, "pts"), rd(c_s, K, 0, "c_s")
        self.c_home, self.c_seg = rd(home, Ks, 3, "home"), ri(segment, Ks, "segment")
        self.c_friction, self.c_weight = rd(friction, Ks, 0, "friction"), rd(weight, Ks, 0, "weight")
        for i in range(K):
            if not (0 <= self.c_idx[i] < Ks and 0 <= self.c_pts[i] < self.n_points
                    and 0 <= self.c_seg[self.c_idx[i]] < self.S):
                raise ValueError(f"coulomb block {i}: block, point or segment out of range")
        self.KC, self.z0 = K, z0

    def set_touchdown(self, bottom, sock, double kE, double depth) -> None:
        """Sock touchdown on the rigid bodies (after ``set_rigid``): the arguments of
        ``model.compiled.bodies.TouchdownKernels``."""
        if self.B == 0:
            raise ValueError("set_touchdown: the rigid bodies first (set_rigid)")
        self.keep_bodies.append((bottom, sock))
        self.t_bottom, self.t_sock = rd(bottom, self.B, 3, "bottom"), ru8(sock, self.B, "sock")
        self.t_kE, self.t_depth = kE, depth

    @property
    def node_only(self) -> bool:
        """No bodies and no blocks: the state is the nodes' (what the explicit loop takes)."""
        return self.B == 0 and self.Bp == 0 and self.K == 0 and self.KC == 0

    cdef void eval(self, double t, const double* x, double* dx) noexcept nogil:
        """dx = f(t, x) (n entries each)."""
        cdef Py_ssize_t i, r, j, m, N3 = 3 * self.N
        cdef double ph, aw
        cdef double prm[19]
        cdef double* P = &self.P[0]
        cdef double* V = &self.V[0]
        cdef double* pf = &self.pf[0]
        cdef double* Fn = &self.Fn[0]
        cdef const double* pos = x + self.pos0
        cdef const double* vel = x + self.vel0
        # the support sets' d(t), d'(t) (Supports.update), then their points (home + d)
        for i in range(self.n_sets):
            for r in range(3):
                j = 3 * i + r
                if self.motion[i] == 1:
                    ph = self.omega[j] * t + self.phase[j]
                    self.disp[j] = self.amp[j] * sin(ph)
                    aw = self.amp[j] * self.omega[j]
                    self.dvel[j] = aw * cos(ph)
                elif self.motion[i] == 2:
                    self.disp[j] = self.d0[j] + self.v0[j] * (t - self.t0)
                    self.dvel[j] = self.v0[j]
        for m in range(N3):
            P[m] = pos[m]
            V[m] = vel[m]
        for i in range(self.m_sup):
            j = 3 * self.set_of[i]
            for r in range(3):
                P[N3 + 3 * i + r] = self.home[3 * i + r] + self.disp[j + r]
                V[N3 + 3 * i + r] = self.dvel[j + r]
        # the bodies' points (RigidBodies, PaperBlocks.place_points)
        if self.B:
            rigid_place_core(x + self.quat0, x + self.rb0, x + self.vb0, x + self.omega0, self.r_attach, self.B,
                             &self.R[0], P + 3 * self.point0, V + 3 * self.point0)
        if self.K:
            paper_place_core(self.k_idx, self.k_pts, self.k_node, self.k_home, self.k_slipped, pos, vel,
                             self.K, P, V)
        if self.KC:
            coulomb_place_core(self.c_idx, self.c_pts, self.c_home, x + self.z0, self.KC, P, V)
        # the fluid at the nodes (System.fluid_and_elevation: the current, plus a regular wave)
        if self.waves and self.kinematics_kept(t, pos):
            self.n_reused += 1
        elif self.waves:
            if self.waves == 1:
                regular_parameters(self.wave, t, self.cur[0], self.cur[1], prm)
                wv_regular(pos, self.n_fluid, t, prm, self.wheeler, 0, &self.U[0], &self.A[0], &self.eta[0])
            else:
                irregular_core(pos, self.n_fluid, t, self.comp, self.comp_single, self.n_comp,
                               self.wave_depth, self.ramp_time,
                               self.wheeler, 0, self.cur[0], self.cur[1], &self.U[0], &self.A[0],
                               &self.eta[0], &self.work[0])
            self.n_kinematics += 1
            if self.reuse_d2 > 0.0:
                memcpy(&self.wave_p[0], pos, 3 * self.n_fluid * sizeof(double))
                self.wave_t = t
        # segments (eq 7-10) and their end forces, the node loads, the force groups, Newton
        state_core(P, V, self.a, self.b, self.L0, self.k, self.c, self.S, &self.length[0],
                   &self.tangent[0], &self.taut[0], &self.tension[0], &self.rel_vel[0])
        if self.KL:             # LiftBlocks.cap (model.components.springs.cap_tension)
            self.lift_caps()
        for m in range(3 * self.n_points):
            pf[m] = 0.0
        end_forces_core(&self.tension[0], &self.tangent[0], self.a, self.b, self.S, pf)
        if self.surface:        # FreeSurface.wet_nodes, add_node_loads
            wet_fractions_core(self.fs_shape, self.fs_size, &self.eta[0], pos, self.N, &self.wet[0],
                               &self.dwet[0])
            wet_loads_core(pf, &self.wet[0], self.fs_volume, self.fs_added, self.fs_mass, self.fs_rho,
                           self.fs_g, &self.A[0] if self.waves else NULL, self.N, Fn, &self.mass_eff[0])
        else:
            node_loads_core(pf, self.weight, self.inertia, &self.A[0] if self.waves else NULL, N3, Fn)
        if self.record:
            for m in range(N3):
                self.hydro[m] = 0.0
        for i in range(self.n_groups):
            if self.groups[i] == 1:
                if self.surface:    # two inlined copies: without a surface w is a literal NULL
                    segment_drag_core(&self.U[0], vel, self.nd, self.sl, &self.length[0], &self.tangent[0],
                                      self.ct, self.cn, self.E, &self.wet[0], Fn,
                                      &self.hydro[0] if self.record else NULL)
                else:
                    segment_drag_core(&self.U[0], vel, self.nd, self.sl, &self.length[0], &self.tangent[0],
                                      self.ct, self.cn, self.E, NULL, Fn, &self.hydro[0] if self.record else NULL)
            elif self.groups[i] == 2:
                seabed_core(pos, vel, self.sb, self.sbk, self.sbc, self.M, self.depth, Fn)
            elif self.groups[i] == 3:
                if self.surface:
                    knot_drag_core(&self.U[0], vel, self.knot_c, self.N, &self.wet[0], Fn,
                                   &self.hydro[0] if self.record else NULL)
                else:
                    knot_drag_core(&self.U[0], vel, self.knot_c, self.N, NULL, Fn,
                                   &self.hydro[0] if self.record else NULL)
            elif self.groups[i] == 4:
                if self.r_surface:      # RigidBodies.wet, its body mass m + phi A
                    rigid_wet_core(&self.R[0], x + self.rb0, &self.eta[self.fluid0], self.r_length,
                                   self.r_diameter, self.r_sphere, self.B, &self.r_phi[0], &self.r_dphi[0])
                    for m in range(3 * self.B):
                        self.body_mass[m] = self.r_mass[m // 3] + self.r_phi[m // 3] * self.r_added[m]
                        self.inv_mb[m] = 1.0 / self.body_mass[m]
                rigid_forces_core(&self.R[0], pf + 3 * self.point0, x + self.vb0, &self.U[3 * self.fluid0],
                                  &self.A[3 * self.fluid0], self.r_ct, self.r_cn, self.r_cs, self.r_sphere,
                                  self.r_weight, self.r_inertia_f, self.r_attach,
                                  &self.r_phi[0] if self.r_surface else NULL, self.r_rho_volume,
                                  self.r_mass, self.r_g, self.B, self.waves != 0, self.r_surface,
                                  &self.body_force[0], &self.body_torque[0])
            elif self.groups[i] == 5:
                point_forces_core(pos, vel, &self.U[0], self.p_node, self.p_parent, self.p_ct, self.p_cn,
                                  self.p_cs, self.p_sphere, &self.wet[0], self.Bp, self.surface, Fn)  # read if surface
            else:
                touchdown_forces_core(&self.R[0], x + self.rb0, self.t_bottom, self.t_sock, self.t_kE,
                                      self.t_depth, self.B, &self.contact[0], &self.body_force[0],
                                      &self.body_torque[0])
        if self.surface:
            node_rates_wet_core(x, Fn, &self.mass_eff[0], self.pos0, self.vel0, self.N, dx)
        else:
            node_rates_core(x, Fn, self.mass, self.pos0, self.vel0, N3, dx)
        if self.B:              # RigidBodies.add_rates
            rigid_rates_core(&self.R[0], &self.body_force[0], &self.body_torque[0],
                             &self.inv_mb[0] if self.r_surface else self.r_inv_m, self.r_J,
                             x + self.quat0, x + self.omega0, self.B, dx + self.vb0, dx + self.omega0,
                             dx + self.quat0)
            for m in range(3 * self.B):
                dx[self.rb0 + m] = x[self.vb0 + m]
        if self.KC:             # CoulombBlocks.add_rates
            coulomb_rates_core(self.c_idx, self.c_seg, self.c_friction, self.c_weight, self.c_s,
                               &self.tension[0], &self.tangent[0], self.KC, dx + self.z0)
        # what this evaluation was made at and gave (``last_evaluation``)
        self.t_last, self.evaluated = t, True
        memcpy(&self.x_last[0], x, self.n * sizeof(double))
        memcpy(&self.dx_last[0], dx, self.n * sizeof(double))

    cdef void lift_caps(self) noexcept nogil:
        """A slipped lift block's line tension held at most at its weight W; ``capped`` marks
        the held segments (all zero, and ``any_capped`` False, when none is held)."""
        cdef Py_ssize_t i, j, sg
        if self.any_capped:
            for sg in range(self.S):
                self.capped[sg] = 0
        self.any_capped = False
        if not self.l_enabled[0]:
            return
        for i in range(self.KL):
            j = self.l_idx[i]
            sg = self.l_seg[j]
            if self.k_slipped[j] and self.tension[sg] > self.l_weight[j]:
                self.tension[sg] = self.l_weight[j]
                self.capped[sg] = 1
                self.any_capped = True

    def last_evaluation(self, double t, x, bint copy=True) -> tuple | None:
        """The latest evaluation as new arrays (``copy`` False: read-only views of the kernel's
        buffers, valid until its next evaluation) if it was made at exactly (t [s], x) (and not
        forgotten since), else None: (x, dx, P and V (points,3) [m], [m/s], the segments'
        length [m], tangent (S,3), taut (bool), tension [N] and relative velocity (S,3) [m/s],
        their forces on the points (points,3) [N], the node forces (N,3) [N], the fluid
        velocity at the nodes (N,3) [m/s], its acceleration (N,3) [m/s^2] (None in still water),
        the hydrodynamic force on the nodes (N,3) [N] (None unless recorded), the rigid bodies'
        rotations (B,3,3), forces (B,3) [N], torques (B,3) [N m, body frame] and touchdown
        reactions (B,) [N] (None without them), the segments held at a lift block's weight (S,)
        (bool; None when none is), with a free surface (wet fractions, dphi/dz [1/m], the
        elevation over the fluid points [m], the effective node masses [kg], the rigid bodies'
        masses m + phi A (B,3) [kg] or None) (else None)). The explicit
        loop's last evaluation is the FSAL one at its accepted state: the outputs there need no
        new f."""
        if not self.holds(t, x):
            return None
        if copy:
            a = np.array
        else:
            def a(m):
                v = np.asarray(m)
                v.flags.writeable = False
                return v
        r = lambda m, w: a(m).reshape(-1, w)
        flags = (lambda m: np.array(m).astype(bool)) if copy else (lambda m: a(m).view(bool))  # 0 / 1
        return (a(self.x_last), a(self.dx_last), r(self.P, 3), r(self.V, 3),
                a(self.length), r(self.tangent, 3), flags(self.taut),
                a(self.tension), r(self.rel_vel, 3), r(self.pf, 3), r(self.Fn, 3), r(self.U, 3),
                r(self.A, 3) if self.waves else None, r(self.hydro, 3) if self.record else None,
                a(self.R).reshape(-1, 3, 3) if self.B else None,
                r(self.body_force, 3) if self.B else None, r(self.body_torque, 3) if self.B else None,
                a(self.contact) if self.B and self.t_bottom != NULL else None,
                flags(self.capped) if self.any_capped else None,
                (a(self.wet), a(self.dwet), a(self.eta), a(self.mass_eff),
                 r(self.body_mass, 3) if self.r_surface else None) if self.surface else None)

    def holds(self, double t, x) -> bool:
        """Whether the latest evaluation (not forgotten) was made at exactly (t [s], x): its
        buffers (``last_evaluation(copy=False)``) hold it."""
        cdef const double* xs = rd(x, self.n, 0, "x")
        # bit for bit (a NaN state is the one evaluated: its f and J are not finite, and say so)
        return self.evaluated and t == self.t_last and \
            memcmp(xs, &self.x_last[0], self.n * sizeof(double)) == 0

    def native_holds(self) -> tuple:
        """(capsule of ``native.pxi``'s holds, self): ``holds`` for a compiled step loop."""
        return PyCapsule_New(<void*>line_rhs_holds, NATIVE_HOLDS, NULL), self

    def capped_flags(self):
        """The buffer behind the latest evaluation's held segments, (S,) uint8, read-only: 1
        where a lift block's line is held at its weight, all zero when none is (``capped`` is
        then None). It stays in place: a kernel bound to it reads every evaluation's."""
        v = np.asarray(self.capped)
        v.flags.writeable = False
        return v

    def forget(self) -> None:
        """Drop the record of the latest evaluation (``last_evaluation`` gives None until the
        next) and the kept kinematics (``set_reuse``)."""
        self.evaluated = False
        self.wave_t = NAN

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s f, self): this f for a compiled step loop, called
        without Python frames (the same evaluation as ``fun``, recorded alike)."""
        return PyCapsule_New(<void*>line_rhs_f, NATIVE_F, NULL), self

    def fun(self, double t, x):
        """f(t, x) (n,), new (the compiled loop's f, for tests)."""
        cdef const double* xs = rd(x, self.n, 0, "x")
        cdef cnp.ndarray dx = empty_rows(self.n, 0)
        with nogil:
            self.eval(t, xs, <double*>cnp.PyArray_DATA(dx))
        return dx


cdef void line_rhs_f(void* obj, double t, const double* x, double* dx) noexcept:
    """``native_f_t`` of a LineRhs (``LineRhs.native``)."""
    (<LineRhs>obj).eval(t, x, dx)


cdef int line_rhs_holds(void* obj, double t, const double* x) noexcept:
    """``native_holds_t`` of a LineRhs (``LineRhs.native_holds``): ``holds`` on C data."""
    cdef LineRhs r = <LineRhs>obj
    return r.evaluated and t == r.t_last and memcmp(x, &r.x_last[0], r.n * sizeof(double)) == 0


cdef class ExplicitLoop:
    """The accepted steps of ``RK45`` for a problem of ``n`` states (tableau ``A`` (s,s), ``c``,
    error weights ``e``; tolerances; the controller's constants) up to a target time.

    ``advance`` returns (failed, t [s], x, f, h_abs [s] proposed after the last accepted step,
    h [s] of the failed try) with new arrays x, f and adds to ``nfev``, ``naccepted``, ``nrejected``; a failure (the step fell
    below ``h_min_rel`` max(1, |t|)) leaves the last accepted step's t, x, f and the worst
    component and the reason in ``worst``, ``why``."""
    cdef double[:, ::1] A, K
    cdef double[::1] c, e, atol, x, xs, ratio, y
    cdef int stages, n
    cdef double rtol, safety, min_factor, max_factor, nonfinite_factor, exponent, h_min_rel
    cdef public long nfev, naccepted, nrejected
    cdef readonly Py_ssize_t worst
    cdef readonly str why

    def __init__(self, int n, A, c, e, atol, double rtol, double safety, double min_factor,
                 double max_factor, double nonfinite_factor, double exponent, double h_min_rel) -> None:
        self.n, self.stages = n, len(c)
        self.A = np.ascontiguousarray(A, dtype=float)
        self.c = np.ascontiguousarray(c, dtype=float)
        self.e = np.ascontiguousarray(e, dtype=float)
        if self.A.shape[0] != self.stages or self.A.shape[1] != self.stages or self.e.shape[0] != self.stages:
            raise ValueError("A (s,s), c (s,) and e (s,) of one tableau")
        self.atol = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
        self.rtol, self.safety, self.min_factor, self.max_factor = rtol, safety, min_factor, max_factor
        self.nonfinite_factor, self.exponent, self.h_min_rel = nonfinite_factor, exponent, h_min_rel
        self.K = np.empty((self.stages, n))
        self.x, self.xs, self.ratio, self.y = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        self.nfev = self.naccepted = self.nrejected = 0
        self.worst, self.why = 0, "no step taken"

    def advance(self, LineRhs rhs, double t, x_in, f_in, double h_abs, double t_limit, double max_step):
        cdef const double* x0 = rd(x_in, self.n, 0, "x")
        cdef const double* f0 = rd(f_in, self.n, 0, "f")
        cdef int n = self.n, st = self.stages, s, why = 0
        cdef Py_ssize_t j, bad
        cdef double* X = &self.x[0]
        cdef double* XS = &self.xs[0]
        cdef double* R = &self.ratio[0]
        cdef double* Y = &self.y[0]
        cdef int inc = 1
        cdef double one = 1.0, zero = 0.0
        cdef char trans = b'N'
        cdef double* K = &self.K[0, 0]
        cdef double h = 0.0, t_new, h_proposed, err_norm = 0.0, rejected_norm = 0.0, factor, remaining
        cdef double h_next = 0.0, h_kept = h_abs
        cdef const double* Ap = &self.A[0, 0]
        cdef const double* ep = &self.e[0]
        cdef const double* cp = &self.c[0]
        cdef const double* atol = &self.atol[0]
        cdef double hmin_limit = self.h_min_rel * (1.0 if 1.0 > fabs(t_limit) else fabs(t_limit))
        cdef bint clipped, rejected, failed = False
        cdef long nfev = 0, nacc = 0, nrej = 0
        if rhs.n != n:
            raise ValueError(f"rhs of {rhs.n} states for a loop of {n}")
        with nogil:
            memcpy(X, x0, n * sizeof(double))
            memcpy(K, f0, n * sizeof(double))
            while t < t_limit:
                h_abs = h_abs if h_abs < max_step else max_step
                h_proposed, rejected = h_abs, False
                while True:
                    # Solver.clip: land exactly on t_limit, no sliver step after it
                    remaining = t_limit - t
                    if h_abs >= remaining or remaining - h_abs < hmin_limit:
                        h, t_new, clipped = remaining, t_limit, True
                    else:
                        h, t_new, clipped = h_abs, t + h_abs, False
                    if h < self.h_min_rel * (1.0 if 1.0 > fabs(t) else fabs(t)):
                        failed = True
                        break
                    for s in range(1, st):
                        # Y = A[s, :s] @ K[:s] (K C-ordered (st, n): column-major (n, st))
                        dgemv(&trans, &n, &s, &one, K, &n, Ap + s * st, &inc, &zero, Y, &inc)
                        for j in range(n):
                            XS[j] = X[j] + h * Y[j]
                        rhs.eval(t + cp[s] * h, XS, K + s * n)
                    nfev += st - 1
                    bad = first_nonfinite(K + (st - 1) * n, n)
                    if bad < 0:
                        bad = first_nonfinite(XS, n)
                    if bad >= 0:
                        err_norm, self.worst, why = INFINITY, bad, 1
                    else:
                        dgemv(&trans, &n, &st, &one, K, &n, ep, &inc, &zero, Y, &inc)    # e @ K
                        for j in range(n):
                            R[j] = (h * Y[j]) / (atol[j] + self.rtol * (
                                fabs(X[j]) if fabs(X[j]) > fabs(XS[j]) else fabs(XS[j])))
                        err_norm = rms(R, n)
                    if err_norm < 1.0:
                        if err_norm == 0:
                            factor = self.max_factor
                        else:
                            factor = self.safety * pow(err_norm, self.exponent)
                            if factor > self.max_factor:
                                factor = self.max_factor
                        if rejected and factor > 1.0:
                            factor = 1.0
                        h_next = h * factor
                        if clipped and h_next < h_proposed:
                            h_next = h_proposed
                        break
                    nrej += 1
                    rejected = True
                    if isfinite(err_norm):
                        self.worst, why, rejected_norm = argmax_ratio(R, NULL, n), 2, err_norm
                        factor = self.safety * pow(err_norm, self.exponent)
                        h_abs = h * (self.min_factor if self.min_factor > factor else factor)
                    else:
                        h_abs = h * self.nonfinite_factor
                if failed:
                    break
                t, h_abs, h_kept = t_new, h_next, h_next
                memcpy(X, XS, n * sizeof(double))
                memcpy(K, K + (st - 1) * n, n * sizeof(double))
                nacc += 1
        self.nfev += nfev
        self.naccepted += nacc
        self.nrejected += nrej
        if why == 1:
            self.why = "non-finite state or derivative"
        elif why == 2:
            self.why = f"error estimate {rejected_norm:.3g} x tolerance"
        return failed, t, np.array(self.x), np.array(self.K[0]), h_kept, h
