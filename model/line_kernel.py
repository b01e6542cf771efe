"""The compiled f of a scene in one kernel call (``model.compiled.explicit.LineRhs``): which
scenes have one, and its arguments taken from the System's groups.

A scene qualifies when its groups are the springs (a tension cap only a lift-off block's), the
half-segment drag, the seabed, knot drag, supports that are fixed, harmonic or driven (a time
table's spline stays in Python), rigid bodies, point-mass bodies, one set of paper-rule or
lift-off blocks, one set of Coulomb blocks (their sliders the state's only first-order rows) and
sock touchdown; not lumped bodies. The System adds the fluid conditions (still water or a
uniform current, a regular wave, an irregular sea or none, no split line added mass;
``System.compiled_rhs``), and a free surface (``FreeSurface``: the nodes' and the rigid bodies'
wet fractions). Single and mooring lines, the net, Cascapedia with its rigid socks and the
surface longline are such scenes: ``System.fun`` is then one kernel call, and an evaluation the kernel made
last (a Jacobian at a Newton iterate, the outputs after a step) is read from it
(``kernel_evaluation``) instead of a new f. On a scene of nodes only (``LineRhs.node_only``:
no quaternions to renormalise, no blocks to slip between steps) explicit rk45 also runs each
``advance`` in one C call (``model.solvers.rk45``).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from model import compiled
from model.components.base import ElementGroup, Evaluation
from model.components.block_coulomb import CoulombBlocks
from model.components.block_lift import LiftBlocks
from model.components.block_paper import PaperBlocks
from model.components.free_surface import FreeSurface
from model.components.knot_drag import KnotDrag
from model.components.point_bodies import PointBodies
from model.components.rigid_bodies import RigidBodies
from model.components.seabed import SeabedContact
from model.components.segment_drag import SegmentDrag
from model.components.springs import AxialSprings, SpringState
from model.components.supports import Supports
from model.components.touchdown import SockTouchdown
from model.layout import Layout


# the groups the kernel has: of node-only scenes, and of longlines with bodies and blocks
BODY_FREE = (SegmentDrag, SeabedContact, KnotDrag, FreeSurface)
WITH_BODIES = (RigidBodies, PointBodies, PaperBlocks, LiftBlocks, CoulombBlocks, SockTouchdown)


def line_rhs(layout: Layout, springs: AxialSprings, supports: Supports, groups: list[ElementGroup],
             force_groups: list[ElementGroup], weight_rows: np.ndarray, mass_rows: np.ndarray,
             inertia_rows: np.ndarray, current: np.ndarray, wave: Any, record_hydro: bool,
             reuse_distance: float = 0.0) -> Any:
    """The kernel of f for these groups (``groups``: all but the springs; ``force_groups``: those
    that add forces, in evaluation order), node rows of net weight [N], mass [kg] and fluid
    inertia [kg] (N,3), the uniform current (3,) [m/s], the wave (a ``model.waves`` wave with a
    compiled kernel, ``Wave.kernel_parameters``; None: still water), whether the drag is
    summed into ``Evaluation.hydro`` and the distance [m] within which the sea's kinematics are
    reused at one time (``FluidEnvironment.reuse_distance``, ``LineRhs.set_reuse``; 0: never);
    None if the scene does not qualify."""
    k = compiled.explicit
    N = layout.n_nodes
    no_i, no_d = np.zeros(0, np.int64), np.zeros(0)
    kernel_wave = None if wave is None else wave.kernel_parameters()
    others = [g for g in groups if not isinstance(g, Supports)]
    rigid = next((g for g in others if isinstance(g, RigidBodies)), None)
    B = rigid.B if rigid is not None else 0
    paper = [g for g in others if isinstance(g, PaperBlocks)]      # lift blocks among them
    coulomb = [g for g in others if isinstance(g, CoulombBlocks)]   # the only first-order states
    n_z = sum(2 * len(g.idx) for g in coulomb)
    surface = next((g for g in others if isinstance(g, FreeSurface)), None)
    if k is None or layout.n_z != n_z or len(coulomb) > 1 or (coulomb and coulomb[0].s_z != layout.s_z) \
            or layout.n_bodies != B or len(paper) > 1 \
            or any(cap not in paper or not isinstance(cap, LiftBlocks) for cap in springs.caps) \
            or any(type(g) not in BODY_FREE + WITH_BODIES for g in others) \
            or (rigid is not None and (rigid.surface != (surface is not None) or layout.s_rb.start != 3 * N)) \
            or any(isinstance(g, SegmentDrag) and g.record != record_hydro for g in others) \
            or any(isinstance(g, KnotDrag) and (g.N != N or not record_hydro) for g in others) \
            or any(s.motion not in k.MOTION_CODES for s in supports.sets) \
            or not np.array_equal(supports.points, np.arange(N, N + len(supports.points))) \
            or (wave is not None and kernel_wave is None):
        return None
    kind, wave_data, wheeler = kernel_wave or ("none", no_d, False)
    n_sets = len(supports.sets)
    amp, omega, phase = (np.zeros((n_sets, 3)) for _ in range(3))
    for i, (a, w, ph) in supports.harmonics.items():
        amp[i], omega[i], phase[i] = a, w, ph
    d0, v0, t0 = supports.driven_ref
    motion = np.array([k.MOTION_CODES[s.motion] for s in supports.sets], dtype=np.int64)
    drag = next((g for g in others if isinstance(g, SegmentDrag)), None)
    bed = next((g for g in others if isinstance(g, SeabedContact)), None)
    knots = next((g for g in others if isinstance(g, KnotDrag)), None)
    seg = springs.seg
    rhs = k.LineRhs(
        layout.n, springs.n_points, N + B, N, layout.s_pos.start, layout.s_vel.start, np.ascontiguousarray(supports.home, float),
        np.ascontiguousarray(supports.set_of_point, np.int64), motion, amp, omega, phase,
        np.ascontiguousarray(d0, float), np.ascontiguousarray(v0, float), float(t0),
        seg.a, seg.b, seg.L0, seg.k, seg.c,
        drag.node if drag else no_i, drag.sel if drag else no_i,
        drag.ct if drag else no_d, drag.cn if drag else no_d,
        bed.nodes if bed else no_i, bed.k if bed else no_d, bed.c if bed else no_d,
        float(bed.depth) if bed else 0.0, weight_rows, mass_rows, inertia_rows,
        knots.c if knots else no_d, np.asarray(current, float), k.WAVE_CODES[kind], wave_data, wheeler,
        float(wave.depth) if wave is not None else 0.0, float(wave.ramp_time) if wave is not None else 0.0,
        record_hydro, [k.GROUP_CODES[g.name] for g in force_groups])
    for g in others:            # the bodies' kernels, with the arguments of their own kernel objects
        if isinstance(g, RigidBodies):
            rhs.set_rigid(*g.kernel_args, g.inv_m)
        elif isinstance(g, PointBodies):
            rhs.set_point_bodies(*g.kernel_args)
        elif isinstance(g, PaperBlocks):
            rhs.set_paper_blocks(*g.kernel_args, g.blocks.slipped)
            if isinstance(g, LiftBlocks):
                rhs.set_lift(*g.lift_args)
        elif isinstance(g, CoulombBlocks):
            rhs.set_coulomb(*g.kernel_args)
    for g in others:
        if isinstance(g, SockTouchdown):
            rhs.set_touchdown(*g.kernel_args)
    if surface is not None:
        rhs.set_free_surface(*surface.kernel_args)
        if rigid is not None:
            rhs.set_rigid_surface(*rigid.surface_args)
    if reuse_distance > 0 and wave is not None:
        rhs.set_reuse(reuse_distance)
    return rhs


def kernel_evaluation(rhs: Any, t: float, x: np.ndarray, layout: Layout,
                      node_mass: np.ndarray, copy: bool = True) -> Evaluation | None:
    """The kernel's latest evaluation as the System's ``Evaluation`` if it was made at exactly
    (t [s], x), else None (the same values as ``System.evaluate(t, x)``: the same kernels).
    ``node_mass`` (N,) [kg]: the effective node masses. ``copy`` False: its arrays are read-only
    views of the kernel's buffers, valid until the kernel's next evaluation."""
    got = rhs.last_evaluation(t, x, copy)
    if got is None:
        return None
    x_, dx, P, V, length, tangent, taut, tension, rel_vel, pf, Fn, U, A, hydro, R, Fb, Tb, contact, capped, \
        wet = got
    N = layout.n_nodes
    ev = Evaluation(t, x_)
    ev.pos, ev.vel = x_[layout.s_pos].reshape(N, 3), x_[layout.s_vel].reshape(N, 3)
    ev.P, ev.V, ev.uf, ev.af, ev.hydro = P, V, U, A, hydro
    ev.springs = SpringState(length, tangent, taut, tension, rel_vel, capped,
                             None if copy else rhs.capped_flags())
    ev.point_force, ev.node_force, ev.mass, ev.dx = pf, Fn, node_mass, dx
    if wet is not None:         # a free surface: the wet fractions, the elevation, m + phi A
        ev.wet, ev.dwet, ev.eta, ev.mass, body_mass = wet
    if R is not None:           # rigid bodies (RigidBodies, SockTouchdown)
        ev.R, ev.body_force, ev.body_torque = R, Fb, Tb
        ev.body_mass = body_mass if wet is not None else None
        if contact is not None:
            ev.contact = contact
    return ev
