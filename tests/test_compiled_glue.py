"""The Python glue of the compiled f path (``System.evaluate`` and the groups' wrappers).

- the paper-rule blocks' compiled ``place_points`` (``model.compiled.bodies.paper_place``)
  against the rule written out here and against the numpy reference, on random nodes, homes and
  slip patterns (none, all, some), with an empty block list;
- the per-phase group lists of the System: a group whose hook is the do-nothing default is not
  called, the others are, in the scene's order;
- evaluations stay independent: a later ``evaluate`` (other state, or a state in a strided
  array) overwrites nothing an earlier Evaluation holds, with either backend;
- the rigid bodies' cached state rows follow the state array they view (in-place changes too)
  and a strided state gives the same rows;
- Cascapedia with part of its blocks slipped: compiled and numpy f equal to 1e-10 relative;
- the kernel objects of ``model.compiled.bodies`` (constants taken once) give the results of the
  kernel functions bit for bit, on random inputs and empty sets; the rigid bodies' one reads and
  writes its own rows of the whole state, point and fluid arrays only;
- the node kernel (``model.compiled.nodes``) gives the numpy node phases bit for bit.
"""
from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from model.components.base import ElementGroup, Evaluation
from model.components.block_paper import PaperBlocks
from model.components.blocks import BlockSet
from model.components.rigid_bodies import RigidBodies
from model.components.supports import Supports
from model.layout import Layout
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

WAVES = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)) if b.size else 0.0


def _block_set(rng: np.random.Generator, K: int, N: int, first_point: int) -> BlockSet:
    return BlockSet(node=rng.integers(0, N, K).astype(np.int64), segment=np.arange(K),
                    point=first_point + rng.permutation(K).astype(np.int64),
                    home=rng.uniform(-50.0, 50.0, (K, 3)), weight=np.ones(K), friction=np.ones(K),
                    law=["paper"] * K, group=["g"] * K, slipped=np.zeros(K, bool))


def _evaluation(rng: np.random.Generator, N: int, n_points: int) -> Evaluation:
    ev = Evaluation(0.0, np.zeros(0))
    ev.pos, ev.vel = rng.standard_normal((N, 3)), rng.standard_normal((N, 3))
    ev.P, ev.V = rng.standard_normal((n_points, 3)), rng.standard_normal((n_points, 3))
    return ev


@pytest.mark.parametrize("pattern", ["none", "all", "some"])
def test_paper_block_points_follow_the_rule_in_both_backends(pattern: str) -> None:
    rng = np.random.default_rng(11)
    N, K, first = 12, 9, 30
    blk = _block_set(rng, K, N, first)
    blk.slipped[:] = {"none": np.zeros(K, bool), "all": np.ones(K, bool),
                      "some": rng.random(K) < 0.5}[pattern]
    idx = np.array([0, 2, 3, 5, 6, 8], np.int64)        # a group over part of the set
    grp = PaperBlocks(blk, idx, depth=40.0)
    ev0 = _evaluation(rng, N, first + K + 4)
    out = {}
    for on in (False, True):
        grp.use_compiled(on)
        assert grp.compiled == on
        ev = copy.copy(ev0)
        ev.P, ev.V = ev0.P.copy(), ev0.V.copy()
        grp.place_points(ev)
        out[on] = ev.P, ev.V
    # the rule itself: home while held; once slipped over the node horizontally at the home
    # depth, moving with the node horizontally; every other point untouched
    P, V = ev0.P.copy(), ev0.V.copy()
    for k in idx:
        p, n = blk.point[k], blk.node[k]
        if blk.slipped[k]:
            P[p] = [ev0.pos[n, 0], ev0.pos[n, 1], blk.home[k, 2]]
            V[p] = [ev0.vel[n, 0], ev0.vel[n, 1], 0.0]
        else:
            P[p], V[p] = blk.home[k], 0.0
    for on in (False, True):
        np.testing.assert_array_equal(out[on][0], P)
        np.testing.assert_array_equal(out[on][1], V)


def test_paper_block_points_with_no_blocks() -> None:
    rng = np.random.default_rng(3)
    blk = _block_set(rng, 4, 5, 10)
    grp = PaperBlocks(blk, np.zeros(0, np.int64), depth=10.0)
    ev = _evaluation(rng, 5, 14)
    P, V = ev.P.copy(), ev.V.copy()
    grp.use_compiled(True)
    grp.place_points(ev)
    np.testing.assert_array_equal(ev.P, P)
    np.testing.assert_array_equal(ev.V, V)
    assert not grp.may_change()


def _cascapedia(backend: str) -> Simulator:
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["wave"] = dict(WAVES)
    raw["solver"] = {"method": "sdirk", "rtol": 1e-2, "atol": 1e-3, "max_step": 1.0, "backend": backend}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    return sim


@pytest.fixture(scope="module")
def sims() -> dict[str, Simulator]:
    return {be: _cascapedia(be) for be in ("compiled", "numpy")}


def test_phase_lists_skip_the_do_nothing_hooks(sims) -> None:
    sysm = sims["compiled"].system
    names = lambda gs: [type(g).__name__ for g in gs]       # noqa: E731
    # in Cascapedia only the supports, the rigid bodies and the paper blocks own points, and
    # only the rigid bodies own states beyond the nodes
    assert names(sysm.place_groups) == ["Supports", "RigidBodies", "PaperBlocks"]
    assert names(sysm.rate_groups) == ["RigidBodies"]
    assert "Supports" not in names(sysm.force_groups) and "PaperBlocks" not in names(sysm.force_groups)
    assert names(sysm.force_groups) == [n for n in names(sysm.structure.groups)
                                        if n not in ("Supports", "PaperBlocks")]
    for g in sysm.groups:          # what is left out is exactly the base class's no-op
        for hook, listed in (("place_points", sysm.place_groups), ("add_rates", sysm.rate_groups)):
            assert (g in listed) == (getattr(type(g), hook) is not getattr(ElementGroup, hook))
    assert isinstance(sysm.place_groups[0], Supports)


def _arrays(ev: Evaluation) -> dict[str, np.ndarray]:
    return {k: getattr(ev, k).copy() for k in Evaluation.__slots__
            if isinstance(getattr(ev, k, None), np.ndarray)}


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_a_later_evaluation_overwrites_nothing_of_an_earlier_one(sims, backend: str) -> None:
    sim = sims[backend]
    sysm, lay = sim.system, sim.system.layout
    rng = np.random.default_rng(5)
    x1 = sim.solver.x.copy()
    ev1 = sysm.evaluate(1.0, x1)
    kept = _arrays(ev1)
    assert {"P", "V", "dx", "node_force", "point_force", "R", "body_force", "body_torque",
            "uf", "af", "contact"} <= set(kept)
    x2 = x1 + 0.05 * rng.standard_normal(x1.size)
    x2[lay.s_quat] = x1[lay.s_quat]
    ev2 = sysm.evaluate(1.3, x2)
    strided = np.zeros(2 * x2.size)
    strided[::2] = x2 + 0.01
    ev3 = sysm.evaluate(1.6, strided[::2])
    assert not np.array_equal(ev2.dx, ev1.dx) and not np.array_equal(ev3.dx, ev2.dx)
    for k, v in kept.items():
        np.testing.assert_array_equal(getattr(ev1, k), v, err_msg=k)
    # the strided state gives the f of the same values in a contiguous array
    np.testing.assert_array_equal(sysm.evaluate(1.6, strided[::2].copy()).dx, ev3.dx)


def test_rigid_state_rows_follow_their_state(sims) -> None:
    sysm = sims["compiled"].system
    rigid: RigidBodies = sysm.rigid
    lay, B = sysm.layout, rigid.B
    x = sims["compiled"].solver.x.copy()
    parts = ((lay.s_rb, 3), (lay.s_quat, 4), (lay.s_vb, 3), (lay.s_omega, 3))

    def check(rows, xs):
        for r, (part, w) in zip(rows, parts):
            assert r.flags.c_contiguous and r.shape == (B, w)
            np.testing.assert_array_equal(r, np.asarray(xs)[part].reshape(B, w))

    check(rigid.state_rows(x), x)
    x[lay.s_vb] += 1.0                      # changed in place: the same array, new values
    check(rigid.state_rows(x), x)
    wide = np.zeros((x.size, 2))
    wide[:, 0] = x - 2.0
    check(rigid.state_rows(wide[:, 0]), wide[:, 0])
    y = x + 3.0                             # another array: its own rows
    check(rigid.state_rows(y), y)
    np.testing.assert_array_equal(rigid.centres(y), y[lay.s_rb].reshape(B, 3))


def test_slipped_blocks_f_equal_in_both_backends(sims) -> None:
    f = {}
    for be, sim in sims.items():
        sysm = sim.system
        blk = next(g for g in sysm.groups if isinstance(g, PaperBlocks)).blocks
        saved = blk.slipped.copy()
        blk.slipped[::2] = True              # half the blocks slipped, the rest held
        blk.slipped[1::2] = False
        sysm.forget_evaluation()
        try:
            x = sims["compiled"].solver.x.copy()
            ev = sysm.evaluate(0.7, x)
            f[be] = ev.dx.copy(), ev.P.copy(), ev.V.copy()
        finally:
            blk.slipped[:] = saved
            sysm.forget_evaluation()
    for a, b in zip(f["compiled"], f["numpy"]):
        assert _rel(a, b) < 1e-10
    pts = blk.point
    for i in (1, 2):            # the block points are plain copies of homes and node positions
        np.testing.assert_array_equal(f["compiled"][i][pts], f["numpy"][i][pts])


def _rotations(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=1)[:, None]
    w, x, y, z = q.T
    return np.ascontiguousarray(np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1))


@pytest.mark.parametrize("B", [0, 1, 7])
def test_kernel_objects_equal_the_kernel_functions(B: int) -> None:
    """The kernel objects hold the constants the functions take per call: same results, bit
    for bit, on random inputs (spheres and cylinders, waves and none, a free surface and none,
    socks in and above the seabed), and on empty sets."""
    from model.compiled import bodies as k
    rng = np.random.default_rng(B)
    r = lambda *s: rng.standard_normal(s)                        # noqa: E731
    pos = lambda *s: rng.uniform(0.5, 2.0, s)                    # noqa: E731
    ct, cn, cs, w, rv, m = pos(B), pos(B), pos(B), r(B), pos(B), pos(B)
    sph = (rng.random(B) < 0.5).astype(np.uint8)
    fi, att, inertia, inv_m = pos(B, 3), r(B, 3), pos(B, 3), pos(B, 3)
    quat, rb, vb, om = r(B, 4), r(B, 3), r(B, 3), r(B, 3)
    R = _rotations(quat) if B else np.empty((0, 3, 3))
    # the bodies' rows in a state of N0 nodes and a point / fluid-point array with rows before
    # and after theirs (the kernel object reads and writes those rows only)
    N0, P0, F0 = 3, 4, 3
    lay = Layout(N0, B, 2)
    x = r(lay.n)
    x[lay.s_rb], x[lay.s_quat], x[lay.s_vb], x[lay.s_omega] = rb.ravel(), quat.ravel(), vb.ravel(), om.ravel()
    rows = (lay.n, lay.s_rb.start, lay.s_quat.start, lay.s_vb.start, lay.s_omega.start, P0, F0)
    obj = k.RigidKernels(ct, cn, cs, sph, w, fi, att, rv, m, 9.81, inertia, rows)
    pts, frows = slice(P0, P0 + B), slice(F0, F0 + B)

    def run(fn, shapes):
        outs = [np.full(s, np.nan) for s in shapes]
        fn(*outs)
        return outs

    P, V = r(P0 + B + 2, 3), r(P0 + B + 2, 3)
    P1, V1 = P.copy(), V.copy()
    R1 = obj.place(x, P1, V1)
    b = run(lambda R_, P_, V_: k.rigid_place(quat, rb, vb, om, att, R_, P_, V_), [(B, 3, 3), (B, 3), (B, 3)])
    np.testing.assert_array_equal(R1, b[0])
    np.testing.assert_array_equal(P1[pts], b[1])
    np.testing.assert_array_equal(V1[pts], b[2])
    outside = np.ones(len(P), bool)
    outside[pts] = False
    np.testing.assert_array_equal(P1[outside], P[outside])
    np.testing.assert_array_equal(V1[outside], V[outside])
    Fl, uf = 1e3 * r(P0 + B + 1, 3), r(F0 + B + 1, 3)
    for af, phi in [(r(F0 + B + 1, 3), np.empty(0)), (np.empty((0, 3)), rng.random(B))]:
        a = obj.forces(R, x, Fl, uf, af, phi)
        af_b = af[frows] if len(af) else af
        b = run(lambda F, T: k.rigid_forces(R, Fl[pts].copy(), vb, uf[frows].copy(), af_b.copy(), ct, cn, cs,
                                            sph, w, fi, att, phi, rv, m, 9.81, F, T), [(B, 3), (B, 3)])
        for x_, y in zip(a, b):
            np.testing.assert_array_equal(x_, y)
            assert np.isfinite(x_).all()
    F, T = 1e3 * r(B, 3), r(B, 3)
    dx = np.full(lay.n, np.nan)
    obj.rates(R, F, T, inv_m, x, dx)
    b = run(lambda dv, dw, dq: k.rigid_rates(R, F, T, inv_m, inertia, quat, om, dv, dw, dq),
            [(B, 3), (B, 3), (B, 4)])
    np.testing.assert_array_equal(dx[lay.s_vb], b[0].ravel())
    np.testing.assert_array_equal(dx[lay.s_omega], b[1].ravel())
    np.testing.assert_array_equal(dx[lay.s_quat], b[2].ravel())
    np.testing.assert_array_equal(dx[lay.s_rb], x[lay.s_vb])
    assert np.isnan(dx[lay.s_pos]).all() and np.isnan(dx[lay.s_vel]).all() and np.isnan(dx[lay.s_z]).all()
    # sock touchdown: every other centre pushed below the seabed at depth 10 m
    bottom, sock = r(B, 3), np.ones(B, np.uint8)
    rb_td = rb.copy()
    rb_td[::2, 2] = -12.0
    td = k.TouchdownKernels(bottom, sock, 5e4, 10.0)
    outs = []
    for call in (lambda c, F_, T_: td.forces(R, rb_td, c, F_, T_),
                 lambda c, F_, T_: k.touchdown_forces(R, rb_td, bottom, sock, 5e4, 10.0, c, F_, T_)):
        c, F_, T_ = np.empty(B), F.copy(), T.copy()
        touched = call(c, F_, T_)
        outs.append((touched, c, F_, T_))
    assert outs[0][0] == outs[1][0] == (B > 0)
    for x, y in zip(outs[0][1:], outs[1][1:]):
        np.testing.assert_array_equal(x, y)
    # point bodies on nodes 0..B-1 of N = B + 2 nodes, parents the last two nodes
    N = B + 2
    node, parent = np.arange(B, dtype=np.int64), (B + rng.integers(0, 2, B)).astype(np.int64)
    pk = k.PointKernels(node, parent, ct, cn, cs, sph)
    P_, V_, U_ = r(N, 3), r(N, 3), r(N, 3)
    for wet in (np.empty(0), rng.random(N)):
        a, b = np.zeros((N, 3)), np.zeros((N, 3))
        pk.forces(P_, V_, U_, wet, a)
        k.point_forces(P_, V_, U_, node, parent, ct, cn, cs, sph, wet, b)
        np.testing.assert_array_equal(a, b)
    # paper blocks: blocks 0..B-1 on random nodes, points after the nodes
    idx, pts = np.arange(B, dtype=np.int64), (N + np.arange(B)).astype(np.int64)
    bnode, home = rng.integers(0, N, B).astype(np.int64), r(B, 3)
    slipped = (rng.random(B) < 0.5).astype(np.uint8)
    pp = k.PaperKernels(idx, pts, bnode, home)
    a = [r(N + B, 3), r(N + B, 3)]
    b = [a[0].copy(), a[1].copy()]
    pp.place(slipped, P_, V_, *a)
    k.paper_place(idx, pts, bnode, home, slipped, P_, V_, *b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("N, extra, waves", [(0, 2, True), (1, 0, False), (9, 5, True), (9, 5, False)])
def test_node_kernels_equal_the_numpy_node_phases(N: int, extra: int, waves: bool) -> None:
    """``model.compiled.nodes.NodeKernels`` against the numpy code of ``System.evaluate`` written
    out here (points: P[:N] = pos, V[:N] = vel, V[N:] = 0; loads: F = F_segments + weight +
    (rho V + A) a_fluid; rates: dpos = vel, dvel = F / m), bit for bit, in a state with bodies
    and first-order states around the node rows."""
    from model.compiled.nodes import NodeKernels
    rng = np.random.default_rng(N + extra)
    lay = Layout(N, 2, 3)
    n_points = N + extra
    weight = np.zeros((N, 3))
    weight[:, 2] = rng.standard_normal(N)
    inertia = np.repeat(rng.uniform(0.5, 2.0, N)[:, None], 3, axis=1)
    mass = np.repeat(rng.uniform(0.5, 2.0, N)[:, None], 3, axis=1)
    nk = NodeKernels(lay.n, lay.s_pos.start, lay.s_vel.start, N, n_points, weight, inertia, mass)
    x = rng.standard_normal(lay.n)
    pos, vel = x[lay.s_pos].reshape(N, 3), x[lay.s_vel].reshape(N, 3)
    P, V = nk.points(x)
    assert P.shape == V.shape == (n_points, 3)
    np.testing.assert_array_equal(P[:N], pos)
    np.testing.assert_array_equal(V[:N], vel)
    np.testing.assert_array_equal(V[N:], 0.0)
    pf = 1e3 * rng.standard_normal((n_points, 3))
    af = rng.standard_normal((N + 2, 3)) if waves else None      # nodes, then two body centres
    F = nk.loads(pf, af)
    ref = pf[:N].copy()
    ref += weight
    if waves:
        ref += inertia * af[:N]
    np.testing.assert_array_equal(F, ref)
    dx = nk.rates(x, F)
    assert dx.shape == x.shape
    np.testing.assert_array_equal(dx[lay.s_pos], x[lay.s_vel])
    np.testing.assert_array_equal(dx[lay.s_vel], (F / mass).ravel())
    # wrong shapes are refused, not read past their end
    with pytest.raises(ValueError):
        nk.points(x[:-1])
    with pytest.raises(ValueError):
        nk.loads(pf[:-1] if n_points else np.empty((1, 3)), af)
    if N:
        with pytest.raises(ValueError):
            nk.loads(pf, np.empty((N - 1, 3)))
    with pytest.raises(ValueError):
        NodeKernels(lay.n, lay.s_pos.start, lay.n - 3 * N + 1, N, n_points, weight, inertia, mass)
