"""One System for every scene kind: the flat state, its element groups and ``dx/dt = f(t, x)``.

A builder (``model.longline.build`` for a mussel longline, ``model.net.build`` for a net)
turns the scene into a :class:`Structure`: the node arrays (lumped masses of the lines), the
points, the segments and the element groups (``model.components``) that the scene's words
picked. The System adds what every kind shares: the fluid (current and waves at the nodes and
body centres), gravity, buoyancy and fluid inertia of the lumped node masses, Newton's law
at the nodes (m a = F, eq 4-13; the paper's Kane equations for the same coordinates), and the
phases in which it calls its groups (``model.components.base``). Two optional parts of the node
loads: with a free surface (``model.components.free_surface``) only the submerged fraction of
each node floats and carries water; with a split line added mass
(``model.components.line_added_mass``, Cat != Can) each node's mass is a 3x3 matrix, solved per
node (otherwise the diagonal fast path). It is the problem every
solver integrates (``model.solvers.base.OdeProblem``: size, f, Jacobian and its layouts,
projection, discrete-state hooks, f as one compiled kernel). The module is
longer than 400 lines because it is the one place where those hooks meet the groups; each hook
is short.

State vector x = [q | u | z]:
    q = node positions (3 N) | rigid-body centres (3 B) | body quaternions (4 B)
    u = node velocities (3 N) | body centre velocities (3 B) | body angular velocities,
        body frame (3 B)
    z = first-order states (Coulomb block positions on the seabed, 2 per such block)
Points (what force elements refer to): nodes 0..N-1, then the support points, then the
rigid-body attachment points, then the block points.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import scipy.sparse as sps

from model import compiled
from model.components.base import ElementGroup, Evaluation
from model.components.block_lift import LiftBlocks
from model.components.blocks import BlockSet
from model.components.free_surface import FreeSurface
from model.components.line_added_mass import LineAddedMass
from model.components.node_bodies import NodeBodyData
from model.components.rigid_bodies import RigidBodies
from model.components.springs import AxialSprings, Segments
from model.components.supports import Supports
from model.environment import FluidEnvironment
from model.jacobian import Jacobian
from model.layout import Layout
from model.line_kernel import kernel_evaluation, line_rhs
from model.solvers.base import OdeProblem
from model.solvers.jacobian import ColoredJacobian


@dataclass
class Structure:
    """What a builder makes of a scene (arrays in SI units)."""
    layout: Layout
    n_points: int
    node_mass: np.ndarray            # (N,) lumped mass [kg]
    node_volume: np.ndarray          # (N,) displaced volume [m^3]
    node_added: np.ndarray           # (N,) added mass [kg]
    x0: np.ndarray                   # (n,) initial state
    seg: Segments
    springs: AxialSprings
    supports: Supports
    groups: list[ElementGroup]       # every group but the springs, in evaluation order
    component_name: Callable[[int], str]
    chain: int = 0                   # nodes 0..chain-1 form a chain (block-tree solver); 0: none
    rigid: RigidBodies | None = None
    nodal: NodeBodyData | None = None
    blocks: BlockSet | None = None
    hydro_output: bool = False       # sum the hydrodynamic node forces into ev.hydro (net)
    surface: FreeSurface | None = None   # the free surface (``[environment] free_surface``)
    line_added: LineAddedMass | None = None   # axial part of a split line added mass (Cat != Can)
    builder: Any = None              # the kind's builder and its arrays (outputs read them)


def overrides(group: ElementGroup, hook: str) -> bool:
    """Whether ``group``'s class replaces the do-nothing ``ElementGroup`` hook of that name."""
    return getattr(type(group), hook) is not getattr(ElementGroup, hook)


class System(FluidEnvironment, OdeProblem):
    """The equations of motion of one scene, assembled from its element groups."""

    def __init__(self, scene, structure: Structure) -> None:
        self.scene = scene
        self._init_fluid(scene)
        st = self.structure = structure
        self.layout = lay = st.layout
        self.n = lay.n
        self.n_points = st.n_points
        self.supports, self.rigid, self.springs = st.supports, st.rigid, st.springs
        self.groups: list[ElementGroup] = [st.springs] + st.groups
        self._others = st.groups
        # the groups whose phase hooks do something, per phase (the f path calls no empty hook)
        self.place_groups = [g for g in self.groups if overrides(g, "place_points")]
        self.force_groups = [g for g in st.groups if overrides(g, "add_forces")]
        self.rate_groups = [g for g in st.groups if overrides(g, "add_rates")]
        #: "compiled" (the kernels of ``model.compiled``, where a group has them) or "numpy"
        self.backend = scene.solver.backend
        if self.backend == "compiled":
            compiled.require()
        for g in self.groups:
            g.use_compiled(self.backend == "compiled")
        self.surface = st.surface
        self.line_added = st.line_added
        self._lift = [g for g in st.groups if isinstance(g, LiftBlocks)]
        # constant per-node arrays
        self.node_mass_eff = st.node_mass + st.node_added
        self.node_weight = (self.rho * st.node_volume - st.node_mass) * self.g
        self.node_fluid_inertia = self.rho * st.node_volume + st.node_added
        N, B = lay.n_nodes, lay.n_bodies
        self._fluid_at_points = any(g.fluid_at_points for g in st.groups)
        self._records_hydro = st.hydro_output
        # per-node constants as full (N,3) rows: elementwise numpy loops run several times
        # faster than the broadcast (N,1) ones, with the same floating-point result
        self._weight_rows = np.zeros((N, 3))
        self._weight_rows[:, 2] = self.node_weight
        self._fluid_inertia_rows = np.repeat(self.node_fluid_inertia[:, None], 3, axis=1)
        self._mass_rows = np.repeat(self.node_mass_eff[:, None], 3, axis=1)
        self._node_work = np.empty((N, 3))      # a temporary of evaluate, never stored
        # the nodes' phases in one kernel call each (compiled backend; with a free surface or a
        # split line added mass the System's own numpy phases, the free surface's on its kernels)
        self.node_kernels = compiled.nodes.NodeKernels(
            lay.n, lay.s_pos.start, lay.s_vel.start, N, self.n_points, self._weight_rows,
            self._fluid_inertia_rows, self._mass_rows) \
            if self.backend == "compiled" and st.surface is None and st.line_added is None else None
        self.jac_sparsity = self._sparsity()
        self.jacobian = Jacobian(self)
        self._colored: ColoredJacobian | None = None
        self._analytic = all(g.analytic_jacobian for g in self.groups)
        # the latest evaluation and what it was made of (``evaluation_at``)
        self._last: tuple | None = None
        self._line_rhs: list | None = None      # [inputs, kernel, driven hold it has] of ``compiled_rhs``
        #: False: no one-kernel f (``compiled_rhs`` None), the groups one by one: the reference
        #: that kernel is tested and measured against
        self.kernel_f = True

    # ------------------------------------------------------------------ state
    def initial_state(self) -> np.ndarray:
        return self.structure.x0.copy()

    def set_driven(self, i: int, position, velocity, t_ref: float) -> None:
        """Input position [m] and velocity [m/s] of driven support set i at t_ref [s]."""
        self.forget_evaluation()
        self.supports.set_driven(i, position, velocity, t_ref)

    def set_lift_off(self, enabled: bool) -> None:
        """Switch the lift-off cap of "lift" blocks on or off (``model.equilibrium``)."""
        self.forget_evaluation()
        for g in self._lift:
            g.enabled = enabled

    @property
    def has_lift_blocks(self) -> bool:
        return bool(self._lift)

    # ------------------------------------------------------------------ right-hand side
    def fun(self, t: float, x: np.ndarray) -> np.ndarray:
        """dx/dt: f in one compiled kernel call where the scene has one (``compiled_rhs``: the
        same values as ``evaluate``, which calls the groups one by one), else ``evaluate``."""
        rhs = self.compiled_rhs()
        if rhs is not None:
            return rhs.fun(t, np.ascontiguousarray(x, dtype=float))
        return self.evaluate(t, x).dx

    def evaluate(self, t: float, x: np.ndarray) -> Evaluation:
        lay = self.layout
        N = lay.n_nodes
        x = np.ascontiguousarray(x, dtype=float)     # the compiled kernels read C-contiguous rows
        ev = Evaluation(t, x)
        ev.pos = pos = x[lay.s_pos].reshape(N, 3)
        ev.vel = vel = x[lay.s_vel].reshape(N, 3)
        nk = self.node_kernels
        if nk is not None:
            ev.P, ev.V = nk.points(x)
        else:
            ev.P = P = np.empty((self.n_points, 3))     # every point is placed below
            ev.V = V = np.zeros((self.n_points, 3))
            P[:N], V[:N] = pos, vel
        for g in self.place_groups:
            g.place_points(ev)
        # ---- fluid at nodes and body centres (one call), or at every point (panel model)
        # (with a free surface the same call gives the elevation over the nodes and body centres:
        # the compiled kernel has it from the phases it forms anyway)
        with_eta = self.surface is not None and not self._fluid_at_points
        if self._fluid_at_points:
            ev.uf, ev.af = self._fluid(ev.P, t)
            eta = None
        else:       # nodes, then body centres: the state's first rows (``model.layout``)
            ev.uf, ev.af, eta = self.fluid_and_elevation(x[:lay.s_rb.stop].reshape(-1, 3), t, with_eta)
        # ---- segment forces on every point (eq 7-10), then the node loads
        self.springs.add_forces(ev)
        if nk is not None:
            ev.node_force = Fn = nk.loads(ev.point_force, ev.af)
            ev.mass = self.node_mass_eff
        else:
            Fn = self._numpy_node_loads(ev, eta, with_eta)
        if self._records_hydro:
            ev.hydro = np.zeros((N, 3))
        for g in self.force_groups:
            g.add_forces(ev)
        if nk is not None:
            ev.dx = nk.rates(x, Fn)
        else:
            self._numpy_node_rates(ev, Fn)
        for g in self.rate_groups:
            g.add_rates(ev)
        self._last = (ev, x.copy(), self.current, self._has_waves)
        return ev

    def _numpy_node_loads(self, ev: Evaluation, eta: np.ndarray | None, with_eta: bool) -> np.ndarray:
        """The segments' forces on the nodes plus weight and fluid inertia, or with a free
        surface the loads on their submerged part, into ``ev.node_force`` (N,3) [N]."""
        N = self.layout.n_nodes
        Fn = ev.point_force[:N].copy()
        if self.surface is None:
            Fn += self._weight_rows
            if ev.af is not None:
                Fn += np.multiply(self._fluid_inertia_rows, ev.af[:N], out=self._node_work)
            ev.mass = self.node_mass_eff
        else:           # only the submerged part of each node floats and carries water
            ev.eta = eta if with_eta else self.surface_elevation(ev.x[:self.layout.s_rb.stop].reshape(-1, 3),
                                                                 ev.t)
            self.surface.wet_nodes(ev)
            self.surface.add_node_loads(ev, Fn)
        ev.node_force = Fn
        return Fn

    def _numpy_node_rates(self, ev: Evaluation, Fn: np.ndarray) -> None:
        """dx with the node rows: velocities and accelerations F/m (per node a 3x3 mass matrix
        with a split line added mass)."""
        lay, x, N = self.layout, ev.x, self.layout.n_nodes
        ev.dx = dx = np.empty_like(x)
        dx[lay.s_pos] = x[lay.s_vel]
        if self.line_added is None:     # straight into dx (a contiguous slice): no temporary
            m = self._mass_rows if ev.mass is self.node_mass_eff else ev.mass[:, None]
            np.divide(Fn, m, out=dx[lay.s_vel].reshape(N, 3))
        else:           # split line added mass: a 3x3 mass matrix per node
            A = self.line_added.matrices(ev.springs.tangent)
            if ev.wet is not None:
                A *= ev.wet[:, None, None]
            if ev.af is not None:
                Fn += (A @ ev.af[:N, :, None])[:, :, 0]
            A[:, [0, 1, 2], [0, 1, 2]] += ev.mass[:, None]
            ev.node_mass_inv = np.linalg.inv(A)
            dx[lay.s_vel] = (ev.node_mass_inv @ Fn[:, :, None]).ravel()

    def evaluation_at(self, t: float, x: np.ndarray) -> Evaluation:
        """``evaluate(t, x)``, reusing the latest evaluation when it was made at this t [s] and
        state (same values), in the same current, waves and discrete state (a solver that
        projects the state evaluates f at its accepted state: the outputs need no new f). On a
        scene with the one-kernel f (``compiled_rhs``) a missing evaluation is the kernel's,
        read back (the same values as ``evaluate``'s, bit for bit, tests/test_compiled_explicit.py).
        Callers read an evaluation, never change it: the next caller may get the same one."""
        return self._evaluation(t, x, copy=True)

    def evaluation_view(self, t: float, x: np.ndarray) -> Evaluation:
        """The evaluation at (t [s], x) for a caller that reads it right away (a Jacobian, the
        discrete update after a step, the outputs): ``evaluation_at``'s, but on a scene with
        the one-kernel f, when it is not the latest evaluation already, read-only views of the
        kernel's buffers (no copies, valid until the next f; not kept as the latest
        evaluation). A solver refreshes J at the Newton iterate it has just evaluated."""
        return self._evaluation(t, x, copy=False)

    def _evaluation(self, t: float, x: np.ndarray, copy: bool) -> Evaluation:
        last = self._last
        if last is not None:
            ev, x_then, current, waves = last
            if ev.t == t and current is self.current and waves == self._has_waves \
                    and np.array_equal(x_then, x):
                return ev
        rhs = self.compiled_rhs()     # the one-kernel f: its evaluation there, else a new one
        if rhs is None:
            return self.evaluate(t, x)    # (evaluate keeps it as the latest itself)
        x = np.ascontiguousarray(x, dtype=float)
        ev = kernel_evaluation(rhs, t, x, self.layout, self.node_mass_eff, copy)
        if ev is None:
            rhs.fun(t, x)
            ev = kernel_evaluation(rhs, t, x, self.layout, self.node_mass_eff, copy)
        if copy:                        # views follow the kernel's next f: never kept
            self._last = (ev, ev.x, self.current, self._has_waves)
        return ev

    def forget_evaluation(self) -> None:
        """Drop the latest evaluation (an input or the discrete state changed, or a caller
        wants a fresh one)."""
        self._last = None
        self.forget_kinematics()
        if self._line_rhs is not None and self._line_rhs[1] is not None:
            self._line_rhs[1].forget()

    @property
    def kinematics_counts(self) -> tuple[int, int]:
        """(f that evaluated the sea's kinematics, f that reused them: ``wave.reuse_phase``), of
        the one-kernel f in use (``compiled_rhs``; a new one, for another current, counts
        afresh), else of the group-by-group path."""
        rhs = self.compiled_rhs()
        return (rhs.n_kinematics, rhs.n_reused) if rhs is not None else (self.n_kinematics, self.n_reused)

    def surface_elevation(self, points: np.ndarray, t: float) -> np.ndarray:
        """Free-surface elevation eta [m] above the still-water level over points (M,3) at t [s]
        (0 in still water and inside ``steady()``, the static solve)."""
        if not self._has_waves:
            return np.zeros(len(points))
        return np.asarray(self.wave.elevation(x=points[:, 0], y=points[:, 1], t=t), float)

    # ------------------------------------------------------------------ Jacobian
    def jac(self, t: float, x: np.ndarray) -> sps.spmatrix:
        """df/dx: analytic (``model.jacobian``) when every group's blocks are exact enough,
        else (the net's screen model) a coloured forward-difference Jacobian with f(t, x)
        evaluated here.

        (The solvers' own coloured Jacobian takes its base value from the integrator's FSAL
        derivative, which after an SDIRK step is the z-form stage slope (Y - base)/(h gamma),
        not f(t, x); on a stiff, lightly damped net that difference (up to ~1e3 m/s^2) makes
        the difference quotients wrong by ~1e10 and Newton diverges at any step size.)
        """
        if self._analytic:
            return self.jacobian(t, x)
        if self._colored is None:
            self._colored = ColoredJacobian(self.fun, self.jac_sparsity)
        return self._colored(t, x)

    def compiled_jacobian(self) -> Any:
        """The analytic Jacobian as one compiled call on the kernel f's buffers
        (``model.jacobian_chain.StepChainPlan``) for a compiled step loop, or None (no chain
        holds now, or no analytic or compiled Jacobian)."""
        return self.jacobian.current_chain() if self._analytic and self.jacobian.compiled else None

    def component_pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Pairs of coupled components (nodes 0..N-1, bodies N..N+B-1, sliders after): the
        segments' end owners and every group's couplings."""
        lay = self.layout
        N, B = lay.n_nodes, lay.n_bodies
        owner = -np.ones(self.n_points, np.int64)
        owner[:N] = np.arange(N)
        if self.rigid is not None:
            owner[self.rigid.pts] = N + np.arange(B)
        sg = self.structure.seg
        a, b = owner[sg.a], owner[sg.b]
        ok = (a >= 0) & (b >= 0)
        pairs = [(a[ok], b[ok])]
        for g in self.groups:
            pairs += g.couplings()
        return pairs

    def _component_states(self) -> list[np.ndarray]:
        """State indices of each component: nodes (position, velocity), bodies, sliders."""
        lay = self.layout
        N, B = lay.n_nodes, lay.n_bodies
        i = np.arange(N)[:, None]
        ar3 = np.arange(3)
        comps = list(np.concatenate([lay.s_pos.start + 3 * i + ar3, lay.s_vel.start + 3 * i + ar3], 1))
        if B:
            j = np.arange(B)[:, None]
            comps += list(np.concatenate([lay.s_rb.start + 3 * j + ar3, lay.s_quat.start + 4 * j + np.arange(4),
                                          lay.s_vb.start + 3 * j + ar3, lay.s_omega.start + 3 * j + ar3], 1))
        m = np.arange(lay.n_z // 2)[:, None]
        comps += list(lay.s_z.start + 2 * m + np.arange(2))
        return comps

    def _sparsity(self) -> sps.csc_matrix:
        """Structural Jacobian pattern of f: coupled components get dense blocks between all
        their state entries (one vectorised gather over the component pairs)."""
        comps = self._component_states()
        nc = len(comps)
        width = max((len(c) for c in comps), default=0)
        table = -np.ones((nc, width), np.int64)         # state indices per component, -1 pads
        for i, c in enumerate(comps):
            table[i, :len(c)] = c
        pi, pj = [np.arange(nc)], [np.arange(nc)]
        for p, q in self.component_pairs():
            pi += [p, q]; pj += [q, p]
        C = sps.coo_matrix((np.ones(sum(len(a) for a in pi)), (np.concatenate(pi), np.concatenate(pj))),
                           shape=(nc, nc)).tocsr()
        ci, cj = C.nonzero()
        rows = np.broadcast_to(table[ci][:, :, None], (len(ci), width, width))
        cols = np.broadcast_to(table[cj][:, None, :], (len(ci), width, width))
        ok = (rows >= 0) & (cols >= 0)
        return sps.csc_matrix((np.ones(int(ok.sum())), (rows[ok], cols[ok])), shape=(self.n, self.n))

    def linear_layout(self) -> dict | None:
        """Block-tree structure of df/dx for ``model.solvers.blocktree.BlockTreeLU``: the
        main-line nodes form a chain (core, position and velocity of each node, coupled to
        the next node only), every rigid body, point-mass body and Coulomb block is a leaf
        coupled to one node. ``kinematic``: the q states (node positions, body centres and
        quaternions: their rates depend on their own component's states only), for the
        velocity-half solver ``model.solvers.velocity_tree``. None for a scene without a chain
        (a net)."""
        nm = self.structure.chain
        if not nm:
            return None
        lay = self.layout
        i = np.arange(nm)[:, None]
        ar3 = np.arange(3)
        core = np.concatenate([lay.s_pos.start + 3 * i + ar3, lay.s_vel.start + 3 * i + ar3], 1)
        leaves = [leaf for g in self.groups for leaf in g.tree_leaves()]
        return {"core": core, "core_bandwidth": 1, "leaves": leaves, "kinematic": np.arange(lay.n_q)}

    def second_order_layout(self) -> dict | None:
        """Positions and velocities (dq/dt = v) for ``model.solvers.second_order``; None with
        rigid bodies or first-order states (their rows are not kinematic)."""
        lay = self.layout
        if lay.n_bodies or lay.n_z:
            return None
        return {"q": np.arange(lay.s_pos.start, lay.s_pos.stop),
                "v": np.arange(lay.s_vel.start, lay.s_vel.stop)}

    def compiled_rhs(self) -> Any:
        """f as one compiled kernel (``model.line_kernel`` says for which groups), in still water
        or a uniform current, with a regular wave, an irregular sea or none, on the compiled
        backend; None otherwise (f calls the groups one by one, the solvers keep their Python
        loops). Kept while its inputs are the same: the current, the segments' stiffness (the
        static solver's continuation replaces it) and the waves (off in ``steady()``); a new
        hold of the driven supports (a master's input at each communication point) is handed
        to the kept kernel (``LineRhs.set_driven``: its Jacobian chain stays bound)."""
        if not self.kernel_f or compiled.explicit is None or self.backend != "compiled" \
                or self.line_added is not None or self._fluid_at_points or self._uniform_current is None:
            return None
        key = (self._uniform_current, self.springs.seg.k, self._has_waves)
        kept, driven = self._line_rhs, self.supports.driven_ref
        if kept is None or any(a is not b for a, b in zip(kept[0], key)):
            rhs = line_rhs(self.layout, self.springs, self.supports, self._others, self.force_groups,
                           self._weight_rows, self._mass_rows, self._fluid_inertia_rows,
                           self._uniform_current, self.wave if self._has_waves else None,
                           self._records_hydro, self.reuse_distance)
            kept = self._line_rhs = [key, rhs, driven]
        elif kept[2] is not driven:
            kept[1].set_driven(np.ascontiguousarray(driven[0], float), np.ascontiguousarray(driven[1], float),
                               float(driven[2]))
            kept[2] = driven
        return kept[1]

    # ------------------------------------------------------------------ discrete state
    def after_step(self, t: float, x: np.ndarray) -> bool:
        """Discrete updates of the groups (a block slips); True if any changed."""
        movers = [g for g in self._others if g.may_change()]
        if not movers:
            return False
        ev = self.evaluation_view(t, x)       # read right away: no copies
        changed = False
        for g in movers:
            changed |= g.after_step(ev)
        if changed:
            self.forget_evaluation()
        return changed

    def after_step_needed(self) -> bool:
        """Whether a group's discrete state can still change (a block has not slipped)."""
        return any(g.may_change() for g in self._others)

    def discrete_state(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for g in self.groups:
            out.update(g.discrete_state())
        return out

    def set_discrete_state(self, state: dict[str, np.ndarray]) -> None:
        self.forget_evaluation()
        for g in self.groups:
            g.set_discrete_state(state)

    def discrete_key(self) -> bytes:
        """What the Jacobian's point maps and pattern depend on: every group's pattern key."""
        return b"".join(g.pattern_key() for g in self.groups)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Renormalise the quaternions (the only constraint of the state)."""
        return x if self.rigid is None or not self.rigid.B else self.rigid.project(x)

    def quaternion_rows(self) -> slice:
        """The rows ``project`` renormalises: the bodies' quaternions (empty without bodies)."""
        return self.layout.s_quat if self.rigid is not None and self.rigid.B else slice(0, 0)

    def component_name(self, i: int) -> str:
        return self.structure.component_name(i)
