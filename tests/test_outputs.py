"""The outputs of every shipped scene: the names computed are the names declared (the FMU's
output variables), with the declared types, in one index per system that every step reuses;
and ``OutputValues`` refuses what would mislabel a value."""
from __future__ import annotations

import math

import pytest

from model.scene import load_scene
from model.simulator import Simulator
from model.variables import OutputValues, output_index

SCENES = ["cascapedia", "net_20x20", "single_line", "surface_longline", "test_problem", "vessel_line"]


@pytest.mark.parametrize("name", SCENES)
def test_computed_outputs_are_the_declared_ones(name):
    sim = Simulator(load_scene(name))
    sim.initialize()
    specs = {v.name: v for v in sim.variables() if v.causality == "output"}
    out = sim.output_view()
    assert isinstance(out, OutputValues)
    assert set(out) == set(specs) and len(out) == len(specs)
    for n, v in out.items():
        assert type(v) is {"Real": float, "Boolean": bool}[specs[n].type], n
    assert out.as_dict() == dict(out.items()) == sim.outputs()
    index = out.index
    sim.advance(sim.t, 0.05)
    again = sim.output_view()
    assert again is not out and again.index is index        # one index per system, new values
    for i in (1, 2):                                         # |force| is the tension (closed form)
        if f"anchor[{i}].tension" in again:
            F = [again[f"anchor[{i}].force[{c}]"] for c in (1, 2, 3)]
            assert again[f"anchor[{i}].tension"] == pytest.approx(math.hypot(*F), rel=1e-15)
    assert sim.get(next(iter(specs))) == again[next(iter(specs))]


def test_output_values_refuse_mislabelled_values():
    with pytest.raises(ValueError, match="3 values for 2 names"):
        OutputValues({"a": 0, "b": 1}, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="'b' is computed twice"):
        output_index(["a", "b", "c", "b"])
    out = OutputValues(output_index(["a", "b"]), [1.0, True])
    assert out["b"] is True and "a" in out and "z" not in out and list(out) == ["a", "b"]
    with pytest.raises(KeyError):
        out["z"]
