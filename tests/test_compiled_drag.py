"""The compiled drag kernels (``model.compiled.drag``) against the numpy reference, kernel by kernel.

Random elements plus the edge cases (zero relative velocity, flow along and across the axis,
zero length, slack segments, ends at supports and on rigid bodies, nothing to do); the
compiled force and Jacobian blocks of each group must equal the numpy ones to ~1e-12 relative,
and a few values are checked against hand-worked formulas.
"""
from __future__ import annotations

import numpy as np
import pytest

from model import compiled
from model.components.base import Evaluation
from model.components.knot_drag import KnotDrag
from model.components.seabed import SeabedContact
from model.components.segment_drag import SegmentDrag
from model.components.springs import Segments, axial_springs
from model.jacobian_blocks import Blocks, JacobianContext

RHO = 1025.0


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    if not b.size:
        return 0.0
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_drag_kernels_are_built():
    assert compiled.drag is not None, compiled.MISSING
    assert "drag" in compiled.KERNELS


N_NODES, N_POINTS, BODY = 14, 18, 14      # points 14, 15 on a rigid body (component 14), 16, 17 fixed


def _segments(rng: np.random.Generator) -> Segments:
    """Segments between nodes, node-support and node-body ends, one of zero length, slack ones."""
    a = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 14, 12, 15, 17, 13, 0, 5])
    b = np.array([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0, 3, 15, 6, 13, 17, 4, 16])
    S = len(a)
    drag = np.ones(S, bool)
    drag[[4, 11]] = False
    return Segments(a=a, b=b, L0=rng.uniform(0.5, 3.0, S), k=rng.uniform(1e3, 1e5, S),
                    c=rng.uniform(0, 100, S), diameter=rng.uniform(0.01, 0.1, S),
                    Cdn=rng.uniform(1.0, 1.5, S), Cdt=rng.uniform(0.0, 0.3, S), drag=drag,
                    label=["s"] * S)


def _evaluation(rng: np.random.Generator, seg: Segments, surface: bool, hydro: bool) -> Evaluation:
    P = rng.uniform(-5, 5, (N_POINTS, 3))
    P[N_POINTS - 1] = P[13]                 # segment 16 has zero length
    V = rng.standard_normal((N_POINTS, 3))
    V[2] = 0.0
    ev = Evaluation(1.0, np.zeros(1))
    ev.P, ev.V = P, V
    ev.pos, ev.vel = P[:N_NODES], V[:N_NODES]
    ev.uf = rng.standard_normal((N_NODES + 1, 3))      # nodes, then a body centre
    ev.uf[2] = 0.0                                      # node 2: no relative flow
    ev.springs = axial_springs(P[seg.a], P[seg.b], V[seg.a], V[seg.b], seg.L0, seg.k, seg.c)
    assert ev.springs.taut.any() and not ev.springs.taut.all()
    ev.node_force = rng.standard_normal((N_NODES, 3))
    ev.hydro = rng.standard_normal((N_NODES, 3)) if hydro else None
    if surface:
        ev.wet = rng.uniform(0, 1, N_NODES)
        ev.wet[[0, 1]] = 0.0, 1.0
        ev.dwet = rng.uniform(-3, 0, N_NODES)
    return ev


def _context(rng: np.random.Generator) -> JacobianContext:
    owner = np.arange(N_POINTS)
    owner[N_NODES:N_NODES + 2] = BODY
    owner[N_NODES + 2:] = -1
    plain = np.ones(N_POINTS, bool)
    plain[N_NODES:N_NODES + 2] = False
    G = np.zeros((N_POINTS, 3, 6))
    G[:, :, :3] = np.eye(3)
    G[~plain, :, 3:] = rng.standard_normal((2, 3, 3))
    return JacobianContext(owner, G, np.zeros_like(G), plain, Blocks())


def _run(group, ev: Evaluation, jc: JacobianContext, compiled_on: bool):
    group.use_compiled(compiled_on)
    assert group.compiled == compiled_on
    e = Evaluation(ev.t, ev.x)
    for name in ("P", "V", "uf", "springs", "wet", "dwet"):
        setattr(e, name, getattr(ev, name))
    e.pos, e.vel = ev.pos, ev.vel
    e.node_force = ev.node_force.copy()
    e.hydro = None if ev.hydro is None else ev.hydro.copy()
    group.add_forces(e)
    jc.blocks = Blocks()
    group.add_jacobian(e, jc)
    return e, jc.blocks


def _same(group, ev: Evaluation, jc: JacobianContext) -> tuple[Evaluation, Blocks]:
    e0, b0 = _run(group, ev, jc, False)
    e1, b1 = _run(group, ev, jc, True)
    assert _rel(e1.node_force - ev.node_force, e0.node_force - ev.node_force) < 1e-12
    assert _rel(e1.node_force, e0.node_force) < 1e-13
    if ev.hydro is not None:
        assert _rel(e1.hydro - ev.hydro, e0.hydro - ev.hydro) < 1e-12
    assert b1.key_meta() == b0.key_meta()            # the same adds: the Jacobian's pattern
    if b0.meta:
        assert b1.key() == b0.key()
        assert _rel(b1.vector(), b0.vector()) < 1e-12
    return e0, b0


@pytest.mark.parametrize("surface", [False, True], ids=["submerged", "free_surface"])
@pytest.mark.parametrize("hydro", [False, True], ids=["line", "net"])
def test_segment_drag_equals_the_numpy_reference(surface, hydro):
    rng = np.random.default_rng(17)
    seg = _segments(rng)
    group = SegmentDrag(seg, N_NODES, RHO, record_hydro=hydro)
    ev = _evaluation(rng, seg, surface, hydro)
    jc = _context(rng)
    assert group.has_compiled
    e0, b0 = _same(group, ev, jc)
    assert np.abs(e0.node_force - ev.node_force).max() > 1.0       # the drag is not nothing
    assert len(b0.meta) >= 4                                        # ends on the body: products


def test_segment_drag_without_drag_segments_does_nothing():
    rng = np.random.default_rng(1)
    seg = _segments(rng)
    seg.drag[:] = False
    group = SegmentDrag(seg, N_NODES, RHO)
    ev = _evaluation(rng, seg, False, False)
    jc = _context(rng)
    e1, b1 = _run(group, ev, jc, True)
    assert np.array_equal(e1.node_force, ev.node_force) and not b1.meta


@pytest.mark.parametrize("surface", [False, True], ids=["submerged", "free_surface"])
def test_knot_drag_equals_the_numpy_reference(surface):
    rng = np.random.default_rng(23)
    group = KnotDrag(N_NODES, 0.03, 1.2, RHO)
    ev = _evaluation(rng, _segments(rng), surface, True)
    _same(group, ev, _context(rng))


def test_knot_drag_hand_value():
    group = KnotDrag(1, 0.1, 1.0, 1000.0)
    group.use_compiled(True)
    ev = Evaluation(0.0, np.zeros(1))
    ev.uf, ev.vel = np.array([[0.0, 0.0, 2.0]]), np.zeros((1, 3))
    ev.node_force, ev.hydro, ev.wet = np.zeros((1, 3)), np.zeros((1, 3)), None
    group.add_forces(ev)
    # 1/2 rho Cd (pi d^2/4) |u| u = 500 pi 0.0025 * 4
    assert np.allclose(ev.node_force, [[0.0, 0.0, 5.0 * np.pi]], rtol=1e-14)
    assert np.array_equal(ev.hydro, ev.node_force)


@pytest.mark.parametrize("M", [0, 9])
def test_seabed_equals_the_numpy_reference(M):
    rng = np.random.default_rng(29)
    nodes = np.sort(rng.choice(N_NODES, M, replace=False)).astype(np.int64)
    group = SeabedContact(nodes, rng.uniform(1e3, 1e4, M), rng.uniform(1, 10, M), 2.0)
    ev = _evaluation(rng, _segments(rng), False, False)
    ev.pos[:, 2] = rng.uniform(-2.5, -1.5, N_NODES)     # some on the seabed, some above
    if M:
        ev.pos[nodes[0], 2] = -2.0                        # exactly at the seabed: off
    jc = _context(rng)
    e0, _ = _same(group, ev, jc)
    if M:
        on = -2.0 - ev.pos[nodes, 2] > 0
        assert 0 < on.sum() < M
        expect = group.k[on] * (-2.0 - ev.pos[nodes[on], 2]) - group.c[on] * ev.vel[nodes[on], 2]
        assert np.allclose((e0.node_force - ev.node_force)[nodes[on], 2], expect, rtol=1e-13)
