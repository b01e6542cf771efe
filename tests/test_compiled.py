"""The compiled kernels (``model.compiled``) against the numpy reference, scene by scene.

Every shipped scene is built twice, ``solver.backend = "numpy"`` and ``"compiled"``; f and the
analytic Jacobian must agree to 1e-10 relative (to the largest entry) at random states near the static one
(velocities and positions perturbed: at the static state itself f is round-off), in current and
in waves. The compiled backend must
also be the default, and every kernel must be built (a clean clone builds them in ``make``).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from model import compiled
from model.scene import load_scene, scene_from_dict
from model.scene.types import SolverSpec
from model.simulator import Simulator

SCENES = ["cascapedia", "single_line", "net_20x20", "surface_longline", "test_problem", "vessel_line"]
WAVES = {"theory": "stokes2", "height": 2.0, "period": 7.0, "direction": 30.0}


def test_every_kernel_is_built_and_compiled_is_the_default():
    assert compiled.AVAILABLE, compiled.MISSING
    assert SolverSpec().backend == "compiled"
    sim = Simulator(load_scene("single_line"))
    sim.initialize(0.0)
    assert sim.system.backend == "compiled"
    assert all(g.compiled for g in sim.system.groups if g.has_compiled)


def test_cascapedia_runs_the_whole_compiled_step_by_default():
    # the defaults a user gets: compiled f (node kernel), the velocity-half tree, the C stage loop
    sim = Simulator(load_scene("cascapedia"))
    sim.initialize(0.0)
    assert sim.system.backend == "compiled" and sim.system.node_kernels is not None
    assert sim.solver.name == "sdirk"
    assert sim.solver.stage_loop == "compiled"
    assert sim.solver.linear_solver == "velocity-tree"
    sim.advance(0.0, 0.1)
    assert sim.solver.naccepted > 0


def _systems(name: str, waves: bool):
    out = {}
    for backend in ("numpy", "compiled"):
        raw = tomllib.loads(load_scene(name).source)
        if waves and raw.get("wave", {}).get("theory") != "measured":
            raw["wave"] = {**WAVES, **({"ramp_time": 0.0} if "ramp_time" in raw.get("wave", {}) else {})}
        raw.setdefault("solver", {})["backend"] = backend
        sim = Simulator(scene_from_dict(raw))
        sim.initialize(0.0)
        out[backend] = sim
    return out["numpy"], out["compiled"]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("waves", [False, True], ids=["current", "waves"])
@pytest.mark.parametrize("name", SCENES)
def test_f_and_jacobian_equal_the_numpy_reference(name, waves):
    ref, fast = _systems(name, waves)
    assert fast.system.backend == "compiled" and ref.system.backend == "numpy"
    # the node phases run in their kernel wherever the scene has no free surface and no split
    # line added mass (those keep the numpy code)
    sysm = fast.system
    assert (sysm.node_kernels is not None) == (sysm.surface is None and sysm.line_added is None)
    assert ref.system.node_kernels is None
    lay = ref.system.layout
    x0 = ref.solver.x.copy()
    rng = np.random.default_rng(7)
    for trial in range(2):
        x = x0.copy()
        x[lay.s_pos] += 0.02 * rng.standard_normal(lay.s_pos.stop - lay.s_pos.start)
        x[lay.n_q:lay.s_z.start] += 0.1 * rng.standard_normal(lay.s_z.start - lay.n_q)
        x = ref.system.project(x)
        t = 2.5 + trial
        f0, f1 = ref.system.fun(t, x), fast.system.fun(t, x)
        assert _rel(f1, f0) < 1e-10, (name, trial)
        J0, J1 = ref.system.jac(t, x), fast.system.jac(t, x)
        assert _rel(J1.toarray(), J0.toarray()) < 1e-10, (name, trial)


def test_the_backend_is_a_parameter_and_a_bad_word_is_refused():
    from model.errors import SceneError
    sim = Simulator(load_scene("single_line"))
    sim.set("solver.backend", "numpy")
    sim.initialize(0.0)
    assert sim.system.backend == "numpy" and not any(g.compiled for g in sim.system.groups)
    sim = Simulator(load_scene("single_line"))
    with pytest.raises(SceneError, match="solver.backend.*'compiled', 'numpy'"):
        sim.set("solver.backend", "fast")
        sim.initialize(0.0)
