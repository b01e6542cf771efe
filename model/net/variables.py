"""The variables a net scene offers to a host: parameters, inputs and outputs, and their values.

Names are FMI structured names, 1-based, in the paper's labels: ``knot[k,α].position[i]`` is
c_i^{kα} of eq 38, ``edge.top.force[2]`` the y force of the net on the supports A^{0,α}.
Each parameter lists the TOML key paths it overrides (``targets``), so a changed parameter goes
through the same validation as the scene file (``Simulator._scene_with``); its unit and range are
those of the keys' schema fields (``model.scene.schema``).
"""
from __future__ import annotations

import weakref
from typing import Any

import numpy as np

from model.net.scene import NetScene
from model.scene import schema
from model.variables import (OutputValues, VariableSpec, current_input_specs, elevation_spec,
                             environment_specs, output_index, scene_parameter, solver_specs)

AXES = "xyz"


def parameter_specs(scene: NetScene, raw: dict) -> list[VariableSpec]:
    env, wave = scene.environment, scene.wave
    tw = scene.net.twine
    out = environment_specs(scene, period=not scene.wavelength_given)
    if scene.wavelength_given and wave.theory in ("airy", "stokes2", "none"):
        from model.waves import wavelength
        L = float(wavelength(wave.period, env.depth, env.gravity))
        out.append(scene_parameter("wave.wavelength", schema.NET_WAVE.field("wavelength"),
                                   "wavelength (the period follows from the dispersion relation)",
                                   L, [("wave", "wavelength")]))
    twine = schema.NET_TWINE.field
    out += [
        scene_parameter("net.EA", twine("EA"), "axial stiffness of one physical twine", tw.EA,
                        [("net", "twine", "EA")]),
        scene_parameter("net.diameter", twine("diameter"), "twine (hydrodynamic) diameter", tw.diameter,
                        [("net", "twine", "diameter")]),
        scene_parameter("net.mass_per_length", twine("mass_per_length"), "twine mass per unit length in air",
                        tw.mass_per_length, [("net", "twine", "mass_per_length")]),
    ]
    out += solver_specs(scene)
    return out


def input_specs(scene: NetScene) -> list[VariableSpec]:
    out = current_input_specs(scene)
    for e in scene.net.edges:
        if e.driven:
            out += [VariableSpec(f"{e.name}.position[{i + 1}]", "Real", "input", "m",
                                 f"offset of the {e.name} edge supports from their home, axis {AXES[i]}",
                                 0.0, None, None, "continuous") for i in range(3)]
            out += [VariableSpec(f"{e.name}.velocity[{i + 1}]", "Real", "input", "m/s",
                                 f"velocity of the {e.name} edge supports, axis {AXES[i]}",
                                 0.0, None, None, "continuous") for i in range(3)]
    return out


def _o(name: str, unit: str, desc: str) -> VariableSpec:
    return VariableSpec(name, "Real", "output", unit, desc, 0.0, None, None, "continuous")


def output_specs(scene: NetScene) -> list[VariableSpec]:
    net = scene.net
    out = []
    for e in net.edges:
        if e.has_supports:
            out += [_o(f"edge.{e.name}.force[{i + 1}]", "N",
                       f"force of the net on the {e.name} edge supports (with the weight of the half "
                       f"segments at them), axis {AXES[i]}") for i in range(3)]
    out += [_o(f"net.force[{i + 1}]", "N", f"force of the net on all supports, axis {AXES[i]}") for i in range(3)]
    out.append(_o("net.tension_max", "N", "largest segment tension (numerical line of G twines)"))
    out += [_o(f"net.drag[{i + 1}]", "N", f"total hydrodynamic drag (and lift) on the knots, axis {AXES[i]}")
            for i in range(3)]
    if scene.output_knots:
        for a in range(1, net.nu + 1):
            for k in range(1, net.n + 1):
                out += [_o(f"knot[{k},{a}].position[{i + 1}]", "m", f"position of knot A^{{{k},{a}}}, axis {AXES[i]}")
                        for i in range(3)]
    out.append(elevation_spec())
    return out


def compute_outputs(system, x: np.ndarray, t: float) -> OutputValues:
    """All output variables (names as in ``output_specs``), in the order of the system's output
    index (built by the first call)."""
    net = system.structure.builder
    ev = system.evaluation_view(t, x)     # the same values as a fresh evaluate(t, x), read now
    vals: list = []
    total = np.zeros(3)
    for e in system.supports.sets:
        if len(e.points):
            # the supports carry their segments' forces and the submerged weight of the half
            # segments lumped at them (as the longline's anchors; not their drag or inertia)
            F = ev.point_force[e.points].sum(axis=0)
            F[2] -= net.support_half_weight[e.points - net.n_knots].sum()
            total += F
            vals += F.tolist()
    vals += total.tolist()
    vals.append(float(ev.springs.tension.max()) if len(ev.springs.tension) else 0.0)
    vals += ev.hydro.sum(axis=0).tolist()
    knots = system.scene.output_knots
    if knots:
        vals += ev.pos[:net.n_knots].ravel().tolist()
    vals.append(system.elevation(t))
    index = _INDEX.get(system)
    if index is None:           # the names in the order of the values, once per system
        names = [f"edge.{e.name}.force[{c + 1}]" for e in system.supports.sets if len(e.points)
                 for c in range(3)]
        names += [f"net.force[{c + 1}]" for c in range(3)] + ["net.tension_max"]
        names += [f"net.drag[{c + 1}]" for c in range(3)]
        if knots:
            names += [f"knot[{int(net.k_of[j])},{int(net.alpha_of[j])}].position[{c + 1}]"
                      for j in range(net.n_knots) for c in range(3)]
        index = _INDEX[system] = output_index(names + ["wave.elevation"])
    return OutputValues(index, vals)


_INDEX: "weakref.WeakKeyDictionary[Any, dict[str, int]]" = weakref.WeakKeyDictionary()
