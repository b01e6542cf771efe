"""What every element group is: one physical effect, its force, its Jacobian, its hooks.

A :class:`System` (``model.system``) owns the flat state and calls its groups in phases, in
the order of its list:

1. ``place_points(ev)``: a group that owns points (supports, body attachment points, blocks)
   writes their positions and velocities into ``ev.P``, ``ev.V``;
2. ``add_forces(ev)``: forces into the shared accumulators (``ev.point_force`` for segment
   ends, ``ev.node_force`` at the nodes, ``ev.body_force`` / ``ev.body_torque`` on rigid bodies);
3. ``add_rates(ev)``: the time derivative of the group's own state slice into ``ev.dx``;

and, for the analytic Jacobian, ``add_jacobian(ev, jc)`` puts the blocks of the derivative of
the force it added into the shared collector (:class:`model.jacobian_blocks.JacobianContext`),
next to that force in the same module. Which blocks a group adds (how many, between which
components) may depend on the discrete state only, never on x: the assembler caches its sparsity
pattern per discrete state (a contact that is off adds zeros, it does not leave its block out). Discrete state (a block that slipped) is updated in
``after_step`` and saved through ``discrete_state`` / ``set_discrete_state``.

Each hook has a do-nothing default here, so a group writes only what its effect needs; which
groups a scene gets is decided by the builders from the scene's words (``model.components``
registries), never by probing a group for attributes.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from model.jacobian_blocks import JacobianContext


class Evaluation:
    """Everything one right-hand-side evaluation computes (outputs read from it).

    Attributes (arrays over nodes N, points P, rigid bodies B; SI units):
    ``t`` [s], ``x`` state, ``dx`` its rate; ``pos``, ``vel`` (N,3) node positions [m] and
    velocities [m/s]; ``P``, ``V`` (P,3) every point; ``uf``, ``af`` fluid velocity [m/s] and
    acceleration [m/s^2] at the fluid points (nodes, then rigid-body centres; every point for
    a panel model), ``af`` None without waves; ``springs`` the segments' ``SpringState``;
    ``point_force`` (P,3) [N] of the segments on each point; ``node_force`` (N,3) [N] total
    force on each node; ``R`` (B,3,3) body rotations, ``body_force`` (B,3) [N] and
    ``body_torque`` (B,3) [N m, body frame] on each rigid body; ``contact`` (B,) sock
    touchdown reactions [N]; ``hydro`` (N,3) [N] hydrodynamic force of a net's twines, knots or
    panels on its knots (None for a longline). With a free surface
    (``model.components.free_surface``): ``eta`` (N+B,) the surface elevation [m] above the
    nodes and body centres, ``wet`` (N,) the nodes' submerged fractions and ``dwet`` (N,) their
    z derivatives [1/m] (``wet`` None: everything submerged); ``mass`` (N,) the effective node
    masses [kg] of this evaluation (lumped mass plus the wet added mass); ``node_mass_inv``
    (N,3,3) [1/kg] the inverse node mass matrices where a split line added mass makes them
    anisotropic (``model.components.line_added_mass``; None: diagonal, ``mass``).
    """

    __slots__ = ("t", "x", "dx", "pos", "vel", "P", "V", "uf", "af", "springs", "point_force",
                 "node_force", "R", "body_force", "body_torque", "contact", "hydro", "eta", "wet", "dwet",
                 "mass", "body_mass", "node_mass_inv")

    def __init__(self, t: float, x: np.ndarray) -> None:
        self.t, self.x = t, x
        self.hydro = None
        self.eta = self.wet = self.dwet = self.node_mass_inv = None


class ElementGroup:
    """Base class of the element groups (see the module docstring for the phases)."""

    #: the scene word that selects this class in its registry (e.g. "coulomb")
    name = "base"
    #: whether ``add_jacobian`` is exact enough for Newton (False: the System uses a coloured
    #: finite-difference Jacobian for the whole scene, e.g. the screen model's panel normals)
    analytic_jacobian = True
    #: whether the group needs the fluid at every point, not only at nodes and body centres
    fluid_at_points = False
    #: whether the group has compiled kernels (``model.compiled``) for its force and Jacobian
    has_compiled = False
    #: whether it uses them: set by the System from ``solver.backend`` (:meth:`use_compiled`)
    compiled = False
    #: the compiled block kernel kept bound to the one-kernel f's buffers (:meth:`bound_blocks`)
    bound_cache: tuple | None = None
    #: the kernels the last ``add_jacobian`` ran with a bound context (:meth:`jacobian_steps`)
    steps: list | None = None

    def use_compiled(self, on: bool) -> None:
        """Select the compiled kernels (True, where the group has them) or the numpy reference."""
        self.compiled = bool(on) and self.has_compiled

    def place_points(self, ev: Evaluation) -> None:
        """Write the positions [m] and velocities [m/s] of the points this group owns."""

    def add_forces(self, ev: Evaluation) -> None:
        """Add this effect's forces into the evaluation's accumulators."""

    def add_rates(self, ev: Evaluation) -> None:
        """Write the rate of this group's own state slice into ``ev.dx``."""

    def add_jacobian(self, ev: Evaluation, jc: "JacobianContext") -> None:
        """Add the blocks of d(force)/d(q, u) of this effect."""

    def jacobian_steps(self) -> list | None:
        """The compiled kernels that recompute the blocks of this group's last ``add_jacobian``
        in the same arrays, in their order (each with ``run`` and a C-level ``native`` step,
        ``model.compiled``), when that call had a bound context (``jc.bound``: the evaluation's
        arrays are the one-kernel f's buffers, which stay in place); [] for a group that adds no
        blocks; None where its blocks need its Python code (the numpy path, or a group that
        has not said: the Jacobian then calls ``add_jacobian`` every time, :mod:`model.jacobian`)."""
        return self.steps if self.compiled else None

    def bound_blocks(self, jc: "JacobianContext", make, key: object = None) -> tuple:
        """Run this group's compiled block kernel and return its block arrays: ``make()`` ->
        (kernel, arrays) binds one to this evaluation's arrays; with a bound context
        (``jc.bound``) it is kept, and recorded as the group's step, while ``jc.bound`` and
        ``key`` (compared by identity: what else the binding depends on) stay the same."""
        c = self.bound_cache
        if c is None or jc.bound is None or c[0] is not jc.bound or c[1] is not key:
            kernel, arrays = make()
            c = (jc.bound, key, kernel, arrays)
            self.bound_cache = c if jc.bound is not None else None
        c[2].run()
        self.steps = [c[2]] if jc.bound is not None else None
        return c[3]

    def point_map_steps(self) -> list:
        """As :meth:`jacobian_steps` for the last ``move_point_maps`` (a group that overrides
        that overrides this too)."""
        return []

    def own_points(self, owner: np.ndarray, G0: np.ndarray, plain: np.ndarray) -> None:
        """Jacobian point maps of the points this group moves with a component (depends on the
        discrete state only): ``owner`` (P,) component, ``G0`` (P,3,w) its constant part,
        ``plain`` (P,) False where the map is not the identity of a node."""

    def move_point_maps(self, ev: Evaluation, G: np.ndarray, Gw: np.ndarray, bound: object = None) -> None:
        """The state-dependent part of those maps (a body's rotation), in place; ``bound`` as
        ``JacobianContext.bound`` (G and Gw then stay in place too)."""

    def couplings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Pairs of components (arrays of component indices) this effect couples beyond its
        segments (for the Jacobian's sparsity and the static solver's colouring)."""
        return []

    def tree_leaves(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Leaf components for the block-tree linear solver: (state indices (G, d) of each
        leaf, main-line node index (G,) it hangs from)."""
        return []

    def may_change(self) -> bool:
        """Whether ``after_step`` can still change the discrete state (saves an evaluation)."""
        return False

    def after_step(self, ev: Evaluation) -> bool:
        """Discrete update after an accepted step (``ev`` at the accepted state); True if the
        discrete state changed."""
        return False

    def pattern_key(self) -> bytes:
        """The part of the discrete state this group's point maps and blocks depend on (the
        Jacobian's cached sparsity pattern is keyed by it)."""
        return b""

    def discrete_state(self) -> dict[str, np.ndarray]:
        """Arrays that, with x, restore the group exactly (saved in FMU states)."""
        return {}

    def set_discrete_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what ``discrete_state`` returned."""
