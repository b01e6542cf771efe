"""The variables a scene offers to a host (parameters, inputs, outputs), derived from the scene.

Names are FMI-style structured names with 1-based indices in the paper's labels (node k is A_k,
``sock[k]`` hangs from A_k). Units are SI strings; declaring them to FMI is fmu_build's job.
Each parameter maps to the TOML keys it overrides, so a changed parameter goes through the same
validation as the scene file.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from model.scene.types import Scene


@dataclass(frozen=True)
class VariableSpec:
    name: str
    type: str                 # "Real" | "Integer" | "Boolean" | "String"
    causality: str            # "parameter" | "input" | "output"
    unit: str
    description: str
    start: Any
    min: float | None = None
    max: float | None = None
    variability: str = "fixed"
    targets: tuple = field(default=(), compare=False)   # TOML key paths a parameter overrides


def _p(name, unit, desc, start, targets, type_="Real", lo=None, hi=None) -> VariableSpec:
    return VariableSpec(name, type_, "parameter", unit, desc, start, lo, hi, "fixed", tuple(targets))


def environment_specs(scene, period: bool = True) -> list[VariableSpec]:
    """Parameters every scene kind has: water, waves (``period=False``: the kind adds its own
    wave length/period parameter) and the current unless it is an input."""
    env, cur, wave = scene.environment, scene.current, scene.wave
    out = [
        _p("env.depth", "m", "water depth (seabed at z = -depth)", env.depth, [("environment", "depth")], lo=0.0),
        _p("env.density", "kg/m3", "sea water density", env.density, [("environment", "density")], lo=0.0),
        _p("env.gravity", "m/s2", "gravitational acceleration", env.gravity, [("environment", "gravity")], lo=0.0),
        _p("wave.theory", "", "wave theory: none, airy or stokes2", wave.theory, [("wave", "theory")], "String"),
        _p("wave.height", "m", "wave height (crest to trough)", wave.height, [("wave", "height")], lo=0.0, hi=50.0),
    ]
    if period:
        out.append(_p("wave.period", "s", "wave period", wave.period, [("wave", "period")], lo=0.0))
    out += [
        _p("wave.direction", "deg", "wave propagation direction from +x toward +y", wave.direction,
           [("wave", "direction")], lo=-360.0, hi=360.0),
        _p("wave.ramp_time", "s", "smooth ramp-in time of the wave", wave.ramp_time, [("wave", "ramp_time")], lo=0.0),
    ]
    if not cur.input:
        out += [_p("current.speed", "m/s", "current speed", cur.speed, [("current", "speed")], lo=0.0, hi=20.0),
                _p("current.direction", "deg", "current direction from +x toward +y", cur.direction,
                   [("current", "direction")], lo=-360.0, hi=360.0)]
    return out


def solver_specs(scene) -> list[VariableSpec]:
    """Integrator settings and ``init.static``, common to every scene kind."""
    sol = scene.solver
    return [_p("solver.method", "", "time integrator: sdirk or rk45", sol.method, [("solver", "method")], "String"),
            _p("solver.rtol", "1", "relative tolerance", sol.rtol, [("solver", "rtol")], lo=1e-12, hi=0.1),
            _p("solver.atol", "1", "absolute tolerance (state units)", sol.atol, [("solver", "atol")], lo=1e-14, hi=1.0),
            _p("solver.max_step", "s", "largest internal step", sol.max_step, [("solver", "max_step")], lo=0.0),
            _p("solver.fixed_step", "s", "fixed internal step of sdirk (0 = adaptive)", sol.fixed_step,
               [("solver", "fixed_step")], lo=0.0, hi=100.0),
            _p("init.static", "", "solve the static equilibrium during initialization", scene.init_static,
               [("init", "static")], "Boolean")]


def current_input_specs(scene) -> list[VariableSpec]:
    """``current.speed`` / ``current.direction`` as continuous inputs when the scene says so."""
    if not scene.current.input:
        return []
    return [VariableSpec("current.speed", "Real", "input", "m/s", "current speed", scene.current.speed, 0.0, 20.0, "continuous"),
            VariableSpec("current.direction", "Real", "input", "deg", "current direction from +x toward +y",
                         scene.current.direction, -360.0, 360.0, "continuous")]


def parameter_specs(scene: Scene, raw: dict) -> list[VariableSpec]:
    out = environment_specs(scene)
    secs = raw["mainline"]["section"]
    secs = secs if isinstance(secs, list) else [secs]
    clean = [i for i, s in enumerate(scene.mainline.sections) if s.props.weight_factor is None]
    fouled = [i for i, s in enumerate(scene.mainline.sections) if s.props.weight_factor is not None]
    all_i = range(len(secs))
    p0 = scene.mainline.sections[0].props
    out += [_p("mainline.EA", "N", "axial stiffness of the main line (all sections)", p0.EA,
               [("mainline", "section", i, "EA") for i in all_i], lo=0.0),
            _p("mainline.damping_ratio", "1", "structural damping ratio of the main line", p0.damping_ratio,
               [("mainline", "section", i, "damping_ratio") for i in all_i], lo=0.0, hi=2.0)]
    for tag, group in (("mainline", clean), ("mainline.fouled", fouled)):
        if group:
            pr = scene.mainline.sections[group[0]].props
            out += [_p(f"{tag}.diameter", "m", f"hydrodynamic diameter ({'clean' if tag == 'mainline' else 'biofouled'} sections)",
                       pr.diameter, [("mainline", "section", i, "diameter") for i in group], lo=0.0),
                    _p(f"{tag}.mass_per_length", "kg/m", "mass per unit length in air", pr.mass_per_length,
                       [("mainline", "section", i, "mass_per_length") for i in group], lo=0.0)]
    for kind, groups in (("buoy", scene.buoys), ("sock", scene.socks)):
        tables = raw.get(kind, [])
        tables = tables if isinstance(tables, list) else [tables]
        for g in groups:
            i = next(j for j, t in enumerate(tables) if t.get("name") == g.name)
            base = f"{kind}.{g.name}"
            out += [_p(f"{base}.mass", "kg", f"{kind} mass in air", g.mass, [(kind, i, "mass")], lo=0.0),
                    _p(f"{base}.diameter", "m", f"{kind} diameter", g.diameter, [(kind, i, "diameter")], lo=0.0),
                    _p(f"{base}.buoyancy", "kg", f"{kind} displaced water mass", g.volume * scene.environment.density,
                       [(kind, i, "buoyancy")], lo=0.0)]
            if g.shape == "sphere":
                out.append(_p(f"{base}.Cd", "1", "drag coefficient", g.Cdn, [(kind, i, "Cd")], lo=0.0))
            else:
                out += [_p(f"{base}.length", "m", f"{kind} length", g.length, [(kind, i, "length")], lo=0.0),
                        _p(f"{base}.Cdn", "1", "normal drag coefficient", g.Cdn, [(kind, i, "Cdn")], lo=0.0),
                        _p(f"{base}.Cdt", "1", "tangential drag coefficient", g.Cdt, [(kind, i, "Cdt")], lo=0.0)]
            out.append(_p(f"{base}.line_length", "m", "attachment line length", g.line_length,
                          [(kind, i, "line", "length")], lo=0.0))
    if scene.blocks:
        tables = raw.get("block", [])
        tables = tables if isinstance(tables, list) else [tables]
        out.append(_p("block.friction", "1", "seabed friction coefficient mu_s of every block",
                      scene.blocks[0].friction, [("block", i, "friction") for i in range(len(tables))], lo=0.0, hi=5.0))
        for g in scene.blocks:
            i = next(j for j, t in enumerate(tables) if t.get("name") == g.name)
            out.append(_p(f"block.{g.name}.mass", "kg", "block mass in air", g.mass, [("block", i, "mass")], lo=0.0))
    out += solver_specs(scene)
    return out


def input_specs(scene: Scene) -> list[VariableSpec]:
    out = current_input_specs(scene)
    for a in (scene.mainline.start, scene.mainline.end):
        if a.driven:
            for i in range(3):
                out.append(VariableSpec(f"{a.name}.position[{i + 1}]", "Real", "input", "m",
                                        f"position of driven point {a.name}, axis {'xyz'[i]}", a.position[i],
                                        None, None, "continuous"))
            for i in range(3):
                out.append(VariableSpec(f"{a.name}.velocity[{i + 1}]", "Real", "input", "m/s",
                                        f"velocity of driven point {a.name}, axis {'xyz'[i]}", 0.0, None, None, "continuous"))
    return out


def output_specs(scene: Scene) -> list[VariableSpec]:
    def o(name, unit, desc, type_="Real"):
        return VariableSpec(name, type_, "output", unit, desc, False if type_ == "Boolean" else 0.0, None, None,
                            "discrete" if type_ != "Real" else "continuous")
    out = []
    i_anchor = 0
    for a in (scene.mainline.start, scene.mainline.end):
        if a.driven:
            out += [o(f"{a.name}.force[{i + 1}]", "N", f"force of the structure on {a.name}, axis {'xyz'[i]}") for i in range(3)]
        else:
            i_anchor += 1
            out += [o(f"anchor[{i_anchor}].force[{i + 1}]", "N",
                      f"force of the line on anchor {i_anchor} ({a.name}), axis {'xyz'[i]}") for i in range(3)]
            out.append(o(f"anchor[{i_anchor}].tension", "N", f"magnitude of the force on anchor {i_anchor} ({a.name})"))
    out.append(o("mainline.tension_max", "N", "largest main-line segment tension"))
    for k in range(1, scene.mainline.n_nodes + 1):
        out += [o(f"node[{k}].position[{i + 1}]", "m", f"position of node A_{k}, axis {'xyz'[i]}") for i in range(3)]
    for k in sorted(n for g in scene.buoys for n in g.nodes):
        out += [o(f"buoy[{k}].position[{i + 1}]", "m", f"centre of buoy B_{k}, axis {'xyz'[i]}") for i in range(3)]
    for k in sorted(n for g in scene.socks for n in g.nodes):
        out += [o(f"sock[{k}].axis[{i + 1}]", "1", f"unit axis of sock Y_{k}, attachment toward free end, {'xyz'[i]}")
                for i in range(3)]
        out.append(o(f"sock[{k}].clearance", "m", f"height of the bottom of sock Y_{k} above the seabed"))
        out.append(o(f"sock[{k}].tilt", "deg", f"angle of sock Y_{k} from the downward vertical"))
    for k in sorted(n for g in scene.blocks for n in g.nodes):
        out.append(o(f"block[{k}].slipped", "", f"block at A_{k} has slipped", "Boolean"))
    for k in sorted(n for g in scene.blocks if g.model == "lift" for n in g.nodes):
        out.append(o(f"block[{k}].lifted", "", f"block at A_{k} is off the seabed (its line "
                     "pulls up with its submerged weight)", "Boolean"))
    return out
