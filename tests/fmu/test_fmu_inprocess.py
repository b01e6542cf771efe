"""The FMU driven in this process by fmpy's low-level API reproduces ``model.simulator``.

fmpy loads each FMU's binary into this process, so its Python code runs in this interpreter next
to the repository's own ``model`` (imported here for the reference run): the FMU's copy lives
under its unique vendored name, which is what these tests also exercise.
"""
from __future__ import annotations

import math
import sys

import pytest

from fmu_testlib import REPO, Instance

N_STEPS = 4


def direct_run(scene: str, n_steps: int, names, **params):
    """Outputs of the plain simulator after each of ``n_steps`` default steps."""
    from model.scene import load_scene
    from model.simulator import Simulator

    sim = Simulator(load_scene(REPO / "model" / "scenes" / f"{scene}.toml"))
    for k, v in params.items():
        sim.set(k, v)
    t0, _, dt = sim.default_experiment
    sim.initialize(t0)
    rows, t = [[sim.get(n) for n in names]], t0
    for _ in range(n_steps):
        sim.advance(t, dt)
        t += dt
        rows.append([sim.get(n) for n in names])
    return rows


def fmu_run(inst: Instance, n_steps: int, names):
    rows = [inst.reals(names)]
    for _ in range(n_steps):
        inst.step()
        rows.append(inst.reals(names))
    return rows


def test_fmu_equals_simulator_run_directly(test_problem_fmu):
    inst = Instance(test_problem_fmu).init()
    names = inst.outputs()
    got = fmu_run(inst, N_STEPS, names)
    inst.free()
    ref = direct_run("test_problem", N_STEPS, names)
    assert got == ref  # same code, same inputs: bitwise
    assert all(math.isfinite(x) for row in got for x in row)
    tension = got[-1][names.index("anchor[1].tension")]
    fx, fy, fz = (got[-1][names.index(f"anchor[1].force[{k}]")] for k in (1, 2, 3))
    assert tension > 0 and math.isclose(tension, math.sqrt(fx * fx + fy * fy + fz * fz), rel_tol=1e-9)


def test_get_real_mixes_outputs_and_parameters(test_problem_fmu):
    # the outputs-only fast path of the slave's get_real and pythonfmu's general path agree
    inst = Instance(test_problem_fmu).init(**{"mainline.EA": 2.5e7})
    inst.step()
    outs = inst.outputs()
    mixed = ["mainline.EA", outs[0], outs[-1], "mainline.EA"]
    got = inst.reals(mixed)
    alone = inst.reals(outs)
    inst.free()
    assert got == [2.5e7, alone[0], alone[-1], 2.5e7]
    ref = direct_run("test_problem", 1, outs, **{"mainline.EA": 2.5e7})[-1]
    assert alone == ref     # same code, same inputs: bitwise


def test_get_real_follows_the_requests_and_the_steps(test_problem_fmu):
    # the fast path keeps one getter per request: the same request after a step reads the new
    # values, another request (one output, another order) gets its own, none at all is empty
    inst = Instance(test_problem_fmu).init()
    outs = inst.outputs()
    ref = direct_run("test_problem", 2, outs)
    first = inst.reals(outs)
    inst.step()
    after = inst.reals(outs)
    one = inst.reals([outs[3]])
    backwards = inst.reals(outs[::-1])
    inst.step()
    again = inst.reals(outs)
    empty = inst.fmu.getReal([])
    inst.free()
    assert first == ref[0] and after == ref[1] and again == ref[2]    # bitwise
    assert after != first and one == [ref[1][3]] and backwards == ref[1][::-1] and empty == []


def test_parameters_reach_the_model(test_problem_fmu):
    ea = Instance(test_problem_fmu).var["mainline.EA"]
    new_ea = float(ea.start) * 0.5
    inst = Instance(test_problem_fmu)
    inst.setup(**{"mainline.EA": new_ea})
    inst.fmu.exitInitializationMode()
    names = ["anchor[1].tension", "anchor[2].tension", "node[1].position[3]", "mainline.tension_max"]
    got = fmu_run(inst, 2, names)
    assert inst.fmu.getReal([inst.vr["mainline.EA"]]) == [new_ea]
    inst.free()
    assert got == direct_run("test_problem", 2, names, **{"mainline.EA": new_ea})


def test_two_different_fmus_in_one_process(test_problem_fmu, single_line_fmu):
    a, b = Instance(test_problem_fmu, "a").init(), Instance(single_line_fmu, "b").init()
    ids = {a.md.coSimulation.modelIdentifier, b.md.coSimulation.modelIdentifier}
    assert len(ids) == 2
    na, nb = a.outputs(), b.outputs()
    ra, rb = [a.reals(na)], [b.reals(nb)]
    for _ in range(N_STEPS):  # interleaved
        a.step()
        b.step()
        ra.append(a.reals(na))
        rb.append(b.reals(nb))
    a.free()
    b.free()
    assert ra == direct_run("test_problem", N_STEPS, na)
    assert rb == direct_run("single_line", N_STEPS, nb)
    # each FMU runs its own vendored copy of the model, not the repository's `model`
    vendored = {m.split(".")[0] for m in sys.modules if m.startswith("aquamoor_") and m.endswith("_model")}
    assert len(vendored) >= 2


def test_state_restore_is_bitwise(test_problem_fmu):
    inst = Instance(test_problem_fmu).init()
    names = inst.outputs()
    inst.step(2)
    t_saved = inst.t
    state = inst.fmu.getFMUstate()
    first = fmu_run(inst, 3, names)
    inst.fmu.setFMUstate(state)
    inst.t = t_saved
    assert inst.reals(names) == first[0]
    second = fmu_run(inst, 3, names)
    assert second == first
    inst.fmu.freeFMUstate(state)
    inst.free()


def test_serialized_state_restores_in_another_instance(test_problem_fmu):
    a = Instance(test_problem_fmu, "a").init()
    names = a.outputs()
    a.step(2)
    state = a.fmu.getFMUstate()
    blob = bytes(a.fmu.serializeFMUstate(state))
    a.fmu.freeFMUstate(state)
    t = a.t
    expected = fmu_run(a, 3, names)
    a.free()

    b = Instance(test_problem_fmu, "b").init()  # a fresh instance, still at t0
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    b.t = t
    assert fmu_run(b, 3, names) == expected
    b.free()


def test_state_before_initialization_round_trips(test_problem_fmu):
    inst = Instance(test_problem_fmu)
    inst.setup()
    state = inst.fmu.getFMUstate()
    blob = bytes(inst.fmu.serializeFMUstate(state))
    assert len(blob) > 0
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    inst.fmu.exitInitializationMode()
    inst.step()
    assert math.isfinite(inst.reals(["anchor[1].tension"])[0])
    inst.free()


def test_step_failure_is_discard_with_message(monkeypatch):
    """In-process check of the slave class itself: StepFailure -> do_step returns False."""
    from fmu_build.slave import AquamoorSlave
    from model.errors import StepFailure

    class Slave(AquamoorSlave):
        SCENE_FILE = str(REPO / "model" / "scenes" / "test_problem.toml")

    s = Slave(instance_name="t", resources=None)
    s.exit_initialization_mode()

    def boom(t, dt):
        raise StepFailure(t, "node A_3", "Newton did not converge")

    monkeypatch.setattr(s.sim, "advance", boom)
    assert s.do_step(0.0, 0.1) is False
    (msg,) = s.log_queue
    assert int(msg.status) == 2 and "node A_3" in msg.msg and "Newton" in msg.msg


@pytest.mark.slow
def test_boolean_outputs_by_position_equal_the_simulator(build_fmu):
    """Cascapedia's block flags (``block[k].slipped``, Boolean outputs) read through the slave's
    by-position path equal the plain simulator's after each step, alone and mixed with a Boolean
    parameter (pythonfmu's general path), as do all its Real outputs."""
    inst = Instance(build_fmu("cascapedia")).init()
    flags = [v.name for v in inst.md.modelVariables if v.causality == "output" and v.type == "Boolean"]
    param = next(v.name for v in inst.md.modelVariables if v.causality == "parameter" and v.type == "Boolean")
    assert len(flags) >= 18
    reals = inst.outputs()
    got_b, got_r, mixed = [], [], None
    for _ in range(2):
        inst.step()
        got_b.append(inst.fmu.getBoolean([inst.vr[n] for n in flags]))
        got_r.append(inst.reals(reals))
    mixed = inst.fmu.getBoolean([inst.vr[param], inst.vr[flags[0]]])
    inst.free()
    ref_b = direct_run("cascapedia", 2, flags)[1:]
    ref_r = direct_run("cascapedia", 2, reals)[1:]
    assert [list(map(bool, r)) for r in got_b] == ref_b and got_r == ref_r
    assert bool(mixed[1]) == ref_b[-1][0]
