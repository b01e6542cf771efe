"""The compiled body kernels (``model.compiled.bodies``) against the numpy reference.

Group by group (rigid bodies, sock touchdown, point bodies) on random evaluations: random
orientations, velocities, fluid velocities and accelerations, line forces, surface elevations
across the bodies, socks pushed into the seabed, and the edge cases zero relative flow and a
point body sitting on its parent node; each phase's outputs of the numpy code (the reference)
and the compiled kernels must agree to 1e-12 relative. Then the body rungs the shipped scenes do
not use (rigid bodies with a free surface and spheres, point and lumped bodies on the test
problem) through the whole f and Jacobian, as ``tests/test_compiled.py`` does for the shipped
scenes; and every kernel on empty arrays.
"""
from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from model.compiled import bodies as kernels
from model.components.base import Evaluation
from model.components.lumped_bodies import LumpedBodies
from model.components.point_bodies import PointBodies
from model.components.rigid_bodies import RigidBodies
from model.components.touchdown import SockTouchdown
from model.jacobian_blocks import Blocks
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

WAVES = {"theory": "stokes2", "height": 2.0, "period": 7.0, "direction": 30.0}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)) if b.size else 0.0


def _raw(name: str, fidelity: str | None = None, sphere_buoys: bool = False,
         free_surface: bool | None = None, waves: bool = True) -> dict:
    raw = tomllib.loads(load_scene(name).source)
    for kind in ("buoy", "sock"):
        for body in raw.get(kind, []):
            if fidelity is not None:
                body["fidelity"] = fidelity
            if sphere_buoys and kind == "buoy":
                body["shape"] = "sphere"
                body.pop("length", None)
                body["Cd"] = body.pop("Cdn", 0.7)
                body.pop("Cdt", None)
    if free_surface is not None:
        raw["environment"]["free_surface"] = free_surface
    if waves:
        raw["wave"] = {**WAVES, **({"ramp_time": 0.0} if "ramp_time" in raw.get("wave", {}) else {})}
    return raw


def _simulator(raw: dict, backend: str) -> Simulator:
    raw = copy.deepcopy(raw)
    raw.setdefault("solver", {})["backend"] = backend
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    return sim


def _copy(ev: Evaluation) -> Evaluation:
    out = Evaluation(ev.t, ev.x)
    for name in Evaluation.__slots__:
        if hasattr(ev, name):
            v = getattr(ev, name)
            setattr(out, name, v.copy() if isinstance(v, np.ndarray) else v)
    return out


def _random_evaluation(sim: Simulator, rng: np.random.Generator, t: float = 2.5) -> Evaluation:
    """An evaluation at a random state near the static one, with random fluid and forces."""
    sysm = sim.system
    lay = sysm.layout
    x = sim.solver.x.copy()
    x[lay.s_pos] += 0.3 * rng.standard_normal(lay.s_pos.stop - lay.s_pos.start)
    x[lay.n_q:lay.s_z.start] += rng.standard_normal(lay.s_z.start - lay.n_q)
    if lay.n_bodies:       # any orientation; |q| != 1 on purpose (R normalises)
        x[lay.s_quat] = rng.standard_normal(4 * lay.n_bodies)
    ev = sysm.evaluate(t, x)
    ev.uf = ev.uf + rng.standard_normal(ev.uf.shape)
    ev.af = rng.standard_normal(ev.uf.shape)
    ev.point_force = 1e3 * rng.standard_normal(ev.point_force.shape)
    ev.dx = rng.standard_normal(ev.dx.shape)
    return ev


def _group(sim: Simulator, cls: type):
    return next(g for g in sim.system.groups if isinstance(g, cls))


def _both(g, fn):
    """fn(g) with the numpy code, then with the compiled kernels."""
    out = []
    for on in (False, True):
        g.use_compiled(on)
        out.append(fn(g))
    g.use_compiled(True)
    return out


def _blocks(g, ev: Evaluation, sim: Simulator) -> list[np.ndarray]:
    jc = sim.system.jacobian._point_maps(ev)
    jc.blocks = Blocks()
    g.add_jacobian(ev, jc)
    return jc.blocks.meta, jc.blocks.comps, jc.blocks.vector()


def _check_rigid(sim: Simulator, rng: np.random.Generator, trials: int = 3) -> None:
    g = _group(sim, RigidBodies)
    td = _group(sim, SockTouchdown)
    lay, B = sim.system.layout, g.B
    jac = sim.system.jacobian
    for _ in range(trials):
        ev0 = _random_evaluation(sim, rng)
        # every other body's free end pushed into the seabed (touchdown on), the others 1 m
        # above it (the socks' free ends are less than 1 m from their centres)
        rb = ev0.x[lay.s_rb].reshape(B, 3)
        rb[:, 2] = -td.depth + np.where(np.arange(B) % 2 == 0, -1.0, 2.0) + rng.uniform(-0.2, 0.2, B)
        if g.surface:      # the first body dry, the last fully wet, the others partly wet
            size = np.where(g.data.sphere, g.data.diameter, np.minimum(g.data.length, g.data.diameter))
            s = rng.uniform(-0.45, 0.45, B) * size
            s[0], s[-1] = -5.0, 5.0
            ev0.eta = ev0.eta.copy()
            ev0.eta[g.fluid_rows] = g.centres(ev0.x)[:, 2] + s
            ev0.R = np.zeros((B, 3, 3))
            g.use_compiled(False)
            g.place_points(ev0)
            phi = g.wet(ev0)[0]
            assert phi[0] == 0.0 and phi[-1] == 1.0 and ((phi[1:-1] > 0) & (phi[1:-1] < 1)).all()
        # half the bodies in still relative flow (the drag's |u| floor)
        still = rng.random(B) < 0.5
        ev0.uf[g.fluid_rows][still] = ev0.x[lay.s_vb].reshape(B, 3)[still]

        def place(gr):
            ev = _copy(ev0)
            gr.place_points(ev)
            return ev.R, ev.P, ev.V
        (R0, P0, V0), (R1, P1, V1) = _both(g, place)
        assert _rel(R1, R0) < 1e-12 and _rel(P1, P0) < 1e-12 and _rel(V1, V0) < 1e-12
        ev0.R = R0

        def forces(gr):
            ev = _copy(ev0)
            gr.add_forces(ev)
            td.use_compiled(gr.compiled)
            td.add_forces(ev)
            gr.add_rates(ev)
            return ev.body_force, ev.body_torque, ev.contact, ev.dx
        (F0, T0, c0, dx0), (F1, T1, c1, dx1) = _both(g, forces)
        assert (c0 > 0).any() and (c0 == 0).any(), "the trial must have socks on and off the seabed"
        for a, b in ((F1, F0), (T1, T0), (c1, c0), (dx1, dx0)):
            assert _rel(a, b) < 1e-12
        ev_f = _copy(ev0)
        g.add_forces(ev_f)
        td.add_forces(ev_f)
        g.add_rates(ev_f)

        def maps(gr):
            ev = _copy(ev_f)
            G, Gw = np.zeros((sim.system.n_points, 3, 6)), np.zeros((sim.system.n_points, 3, 6))
            gr.move_point_maps(ev, G, Gw)
            return G, Gw
        (G0, Gw0), (G1, Gw1) = _both(g, maps)
        assert _rel(G1, G0) < 1e-12 and _rel(Gw1, Gw0) < 1e-12

        for gr in (g, td):
            (m0, c0_, v0), (m1, c1_, v1) = _both(gr, lambda h: _blocks(h, _copy(ev_f), sim))
            assert m0 == m1 and all(np.array_equal(a, b) for a, b in zip(c0_, c1_))
            assert _rel(v1, v0) < 1e-12, type(gr).__name__

        pat = jac._sums(ev_f.t, ev_f.x, _copy(ev_f))[0]
        Kb = rng.standard_normal((pat.U, 6, 6))
        Cb = rng.standard_normal((pat.U, 6, 6))
        scale = np.zeros((jac.Nc, 6))
        scale[:jac.Nn, :3] = rng.uniform(0.5, 2.0, (jac.Nn, 1))

        def acc(gr):
            return gr.accelerations(_copy(ev_f), pat, Kb.copy(), Cb.copy(), scale.copy())
        (Aq0, Au0), (Aq1, Au1) = _both(g, acc)
        assert _rel(Aq1, Aq0) < 1e-12 and _rel(Au1, Au0) < 1e-12


@pytest.mark.parametrize("variant", ["cylinders", "spheres", "spheres_surface"])
def test_rigid_bodies_and_touchdown_equal_the_numpy_reference(variant):
    raw = _raw("test_problem", "rigid", sphere_buoys=variant != "cylinders",
               free_surface=variant == "spheres_surface")
    sim = _simulator(raw, "compiled")
    g = _group(sim, RigidBodies)
    assert g.surface == (variant == "spheres_surface")
    assert g.any_sphere == (variant != "cylinders") and not g.data.sphere.all()
    _check_rigid(sim, np.random.default_rng(11))


@pytest.mark.parametrize("surface", [False, True], ids=["submerged", "free_surface"])
def test_point_bodies_equal_the_numpy_reference(surface):
    sim = _simulator(_raw("surface_longline", "point", free_surface=surface), "compiled")
    g = _group(sim, PointBodies)
    nb = g.data
    assert nb.sphere.any() and not nb.sphere.all()
    rng = np.random.default_rng(5)
    for trial in range(3):
        ev0 = _random_evaluation(sim, rng)
        if surface:
            ev0.wet = rng.uniform(0.0, 1.0, len(ev0.pos))
            ev0.dwet = rng.standard_normal(len(ev0.pos))
        ev0.node_force = rng.standard_normal(ev0.pos.shape)
        ev0.uf[nb.node[:3]] = ev0.vel[nb.node[:3]]          # still relative flow
        if trial == 0:   # a cylinder body on its parent node: zero axis length (floored)
            c = np.flatnonzero(~nb.sphere)[0]
            ev0.pos = ev0.pos.copy()
            ev0.pos[nb.node[c]] = ev0.pos[nb.parent[c]]

        def forces(gr):
            ev = _copy(ev0)
            gr.add_forces(ev)
            return ev.node_force
        F0, F1 = _both(g, forces)
        assert _rel(F1, F0) < 1e-12
        (m0, c0, v0), (m1, c1, v1) = _both(g, lambda h: _blocks(h, _copy(ev0), sim))
        assert m0 == m1 and all(np.array_equal(a, b) for a, b in zip(c0, c1))
        assert np.isfinite(v1).all() and _rel(v1, v0) < 1e-12


@pytest.mark.parametrize("surface", [False, True], ids=["submerged", "free_surface"])
def test_lumped_bodies_equal_the_numpy_reference(surface):
    sim = _simulator(_raw("surface_longline", "lumped", free_surface=surface), "compiled")
    g = _group(sim, LumpedBodies)
    assert g.data.sphere.any() and not g.data.sphere.all()
    rng = np.random.default_rng(8)
    for _ in range(3):
        ev0 = _random_evaluation(sim, rng)
        if surface:
            ev0.wet = rng.uniform(0.0, 1.0, len(ev0.pos))
            ev0.dwet = rng.standard_normal(len(ev0.pos))
        ev0.node_force = rng.standard_normal(ev0.pos.shape)
        ev0.uf[g.data.node[:2]] = ev0.vel[g.data.node[:2]]          # still relative flow

        def forces(gr):
            ev = _copy(ev0)
            gr.add_forces(ev)
            return ev.node_force
        F0, F1 = _both(g, forces)
        assert _rel(F1, F0) < 1e-12
        (m0, c0, v0), (m1, c1, v1) = _both(g, lambda h: _blocks(h, _copy(ev0), sim))
        assert m0 == m1 and all(np.array_equal(a, b) for a, b in zip(c0, c1))
        assert np.isfinite(v1).all() and _rel(v1, v0) < 1e-12


@pytest.mark.parametrize("scene,fidelity,sphere_buoys,surface", [
    ("test_problem", "rigid", True, True),
    ("test_problem", "point", False, None),
    ("test_problem", "lumped", False, None),
    ("surface_longline", "lumped", False, None),
], ids=["test_problem-rigid-spheres-surface", "test_problem-point", "test_problem-lumped",
        "surface_longline-lumped"])
def test_body_rungs_f_and_jacobian_equal_the_numpy_reference(scene, fidelity, sphere_buoys, surface):
    raw = _raw(scene, fidelity, sphere_buoys, surface)
    ref, fast = _simulator(raw, "numpy"), _simulator(raw, "compiled")
    assert ref.system.backend == "numpy" and fast.system.backend == "compiled"
    lay = ref.system.layout
    rng = np.random.default_rng(3)
    for trial in range(2):
        x = ref.solver.x.copy()
        x[lay.s_pos] += 0.02 * rng.standard_normal(lay.s_pos.stop - lay.s_pos.start)
        x[lay.n_q:lay.s_z.start] += 0.1 * rng.standard_normal(lay.s_z.start - lay.n_q)
        x = ref.system.project(x)
        t = 2.5 + trial
        assert _rel(fast.system.fun(t, x), ref.system.fun(t, x)) < 1e-10
        assert _rel(fast.system.jac(t, x).toarray(), ref.system.jac(t, x).toarray()) < 1e-10


def test_kernels_accept_empty_arrays():
    e1, e2, e3 = np.empty(0), np.empty((0, 3)), np.empty((0, 3, 3))
    u8, i8 = np.empty(0, np.uint8), np.empty(0, np.int64)
    kernels.rigid_place(np.empty((0, 4)), e2, e2, e2, e2, e3, e2, e2)
    kernels.rigid_forces(e3, e2, e2, e2, e2, e1, e1, e1, u8, e1, e2, e2, e1, e1, e1, 9.81, e2, e2)
    kernels.rigid_rates(e3, e2, e2, e2, e2, np.empty((0, 4)), e2, e2, e2, np.empty((0, 4)))
    kernels.rigid_point_maps(e3, e2, e2, np.empty((0, 3, 6)), np.empty((0, 3, 6)))
    kernels.rigid_blocks(e3, e2, e2, e2, e2, e2, e1, e1, e1, u8, e2, e2, e2, e1, e1, e1,
                         np.empty((0, 6, 6)), e3)
    e6 = np.empty((0, 6, 6))
    kernels.rigid_body_rows(i8, i8, i8, 0, e2, e6, e6, e3, e2, e2, e2, e2)
    assert not kernels.touchdown_forces(e3, e2, e2, u8, 1e5, 10.0, e1, e2, e2)
    kernels.touchdown_blocks(e3, e2, e1, i8, 1e5, e6)
    F = np.ones((2, 3))
    kernels.point_forces(F, F, F, i8, i8, e1, e1, e1, u8, e1, F)
    kernels.point_blocks(F, F, F, i8, i8, e1, e1, e1, u8, e1, e1, e3, e3, e3)
    kernels.lumped_forces(F, F, i8, e1, e1, F)
    kernels.lumped_blocks(F, F, i8, e1, e1, e1, e3, e3)
    assert np.array_equal(F, np.ones((2, 3)))     # nothing added


@pytest.mark.parametrize("fidelity", ["rigid", "point"])
def test_test_problem_runs_the_same_under_both_backends(fidelity):
    """2 s in waves: the step counts and the states match the numpy run. (This small scene does
    not amplify round-off; the surface longline does, with either backend: a round-off change of
    its initial state changes its step sequence, so its runs agree only to the tolerance.)"""
    raw = _raw("test_problem", fidelity)
    runs = []
    for backend in ("numpy", "compiled"):
        sim = _simulator(raw, backend)
        xs, t = [], 0.0
        for i in range(20):
            sim.advance(t, 0.1)
            t = (i + 1) * 0.1
            xs.append(sim.solver.x.copy())
        counts = [getattr(sim.solver, c) for c in ("nfev", "njev", "nlu", "naccepted", "nrejected")]
        runs.append((np.array(xs), counts))
    (x0, n0), (x1, n1) = runs
    assert n1 == n0 and n0[0] > 100
    assert _rel(x1, x0) < 1e-10


@pytest.mark.parametrize("fidelity", ["rigid", "point", "lumped"])
def test_a_strided_state_gives_the_same_f_and_jacobian(fidelity):
    """The kernels take C-contiguous arrays: a state that is a strided view (a column of a
    2-D array) must give the f and J of its contiguous copy, not an error."""
    sim = _simulator(_raw("test_problem", fidelity, free_surface=fidelity == "rigid"), "compiled")
    x = sim.system.project(sim.solver.x + 0.01 * np.random.default_rng(4).standard_normal(len(sim.solver.x)))
    X = np.zeros((len(x), 2))
    X[:, 1] = x
    assert not X[:, 1].flags.c_contiguous
    assert np.array_equal(sim.system.fun(1.0, X[:, 1]), sim.system.fun(1.0, x))
    assert np.array_equal(sim.system.jac(1.0, X[:, 1]).toarray(), sim.system.jac(1.0, x).toarray())
