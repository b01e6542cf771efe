"""The variables a scene offers to a host (parameters, inputs, outputs), derived from the scene.

Names are FMI-style structured names with 1-based indices in the paper's labels (node k is A_k,
``sock[k]`` hangs from A_k). Units are SI strings; declaring them to FMI is fmu_build's job.
Each parameter maps to the TOML keys it overrides, so a changed parameter goes through the same
validation as the scene file, and takes its unit and range from the schema of those keys
(``model.scene.schema``): the FMU declares what the loader accepts.
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from model.scene import schema
from model.scene.schema import Field, Range
from model.scene.types import Scene


class OutputValues(Mapping):
    """The output values of one evaluation as a read-only mapping name -> value: a list of values
    and the name -> position index they share, built once per system (its outputs do not
    change). An FMU reads a thousand of them a step: ``values`` and ``index`` let it take them by
    position (``operator.itemgetter``) instead of building a dict each step."""

    __slots__ = ("index", "values")

    def __init__(self, index: dict[str, int], values: list) -> None:
        if len(values) != len(index):
            raise ValueError(f"OutputValues: {len(values)} values for {len(index)} names")
        self.index, self.values = index, values

    def __getitem__(self, name: str) -> Any:
        return self.values[self.index[name]]

    def __contains__(self, name: object) -> bool:
        return name in self.index

    def __iter__(self) -> Iterator[str]:
        return iter(self.index)

    def __len__(self) -> int:
        return len(self.index)

    def as_dict(self) -> dict[str, Any]:
        """A new dict of every output (the index is in value order)."""
        return dict(zip(self.index, self.values))


def output_index(names: list[str]) -> dict[str, int]:
    """name -> position for the outputs ``names`` in value order (ValueError on a repeated name:
    two values would claim one output)."""
    index = {n: i for i, n in enumerate(names)}
    if len(index) != len(names):
        seen: set[str] = set()
        twice = next(n for n in names if n in seen or seen.add(n))
        raise ValueError(f"output {twice!r} is computed twice")
    return index


@dataclass(frozen=True)
class VariableSpec:
    """One FMI variable. A parameter's unit and ``range`` are its scene key's (``field``), so its
    declared min/max are what the loader accepts (an open bound is declared as the next double)."""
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
    range: Range | None = field(default=None, compare=False)   # accepted values (open bounds kept)
    # the scene's alternatives: keys of the target's table that the value makes obsolete (EA
    # replaces E) and keys it needs written from another parameter's value when absent
    replaces: tuple[str, ...] = field(default=(), compare=False)
    fills: tuple[tuple[str, str], ...] = field(default=(), compare=False)   # (key, parameter)
    # a wave parameter used by some theories only (the schema's ``only``): set by a host while
    # the scene's theory is another, it is refused at initialization instead of ignored
    theories: tuple[str, ...] = field(default=(), compare=False)


_TYPES = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}


def scene_parameter(name: str, key: Field, desc: str, start: Any, targets: list,
                    replaces: tuple[str, ...] = (), fills: tuple[tuple[str, str], ...] = ()) -> VariableSpec:
    """A parameter overriding the scene key(s) ``targets``, all described by the schema ``key``
    (``replaces``, ``fills``: see :class:`VariableSpec`)."""
    rng = key.range
    theories = tuple(w.strip() for w in key.only.split(",")) if key.only and targets and \
        targets[0][0] == "wave" else ()
    return VariableSpec(name, _TYPES[key.type], "parameter", key.unit, desc, start,
                        rng.fmi_min if rng else None, rng.fmi_max if rng else None, "fixed",
                        tuple(targets), rng, tuple(replaces), tuple(fills), theories)


def scene_input(name: str, key: Field, desc: str, start: Any) -> VariableSpec:
    """A continuous input with the unit and range of its scene key."""
    rng = key.range
    return VariableSpec(name, "Real", "input", key.unit, desc, start, rng.fmi_min if rng else None,
                        rng.fmi_max if rng else None, "continuous", (), rng)


_P = scene_parameter
_SPECTRAL = ("jonswap", "pierson_moskowitz")    # as model.waves.SPECTRAL (not imported: keeps variables light)
_ENV, _WAVE, _CUR, _SOL = schema.ENVIRONMENT.field, schema.WAVE.field, schema.CURRENT.field, schema.SOLVER.field
_LINE, _BUOY, _BLOCK = schema.MAINLINE_SECTION.field, schema.BUOY.field, schema.BLOCK.field
_BODY = {"buoy": schema.BUOY.field, "sock": schema.SOCK.field}
_BODY_LINE = {"buoy": schema.BUOY_LINE.field, "sock": schema.SOCK_LINE.field}


def environment_specs(scene, period: bool = True) -> list[VariableSpec]:
    """Parameters every scene kind has: water, waves (``period=False``: the kind adds its own
    wave length/period parameter) and the current unless it is an input."""
    env, cur, wave = scene.environment, scene.current, scene.wave
    out = [
        _P("env.depth", _ENV("depth"), "water depth (seabed at z = -depth)", env.depth, [("environment", "depth")]),
        _P("env.density", _ENV("density"), "sea water density", env.density, [("environment", "density")]),
        _P("env.gravity", _ENV("gravity"), "gravitational acceleration", env.gravity, [("environment", "gravity")]),
        _P("wave.theory", _WAVE("theory"), "wave theory: " + ", ".join(schema.WAVE_THEORIES), wave.theory,
           [("wave", "theory")]),
    ]
    # both the regular and the spectral wave parameters (but a measured record's scene), so a host
    # may switch wave.theory, e.g. a sea-state sweep over a scene shipped with a regular wave
    if wave.theory != "measured":
        out += [_P("wave.Hs", _WAVE("Hs"), "significant wave height", wave.Hs, [("wave", "Hs")]),
                _P("wave.Tp", _WAVE("Tp"), "spectral peak period", wave.Tp, [("wave", "Tp")])]
        out.append(_P("wave.gamma", _WAVE("gamma"), "JONSWAP peak-enhancement factor", wave.gamma,
                      [("wave", "gamma")]))
        out += [_P("wave.spreading", _WAVE("spreading"), "cos-2s spreading exponent (0 = long-crested)",
                   wave.spreading, [("wave", "spreading")]),
                replace(_P("wave.seed", _WAVE("seed"), "random seed of the sea's components", wave.seed,
                           [("wave", "seed")]), min=_WAVE("seed").lo_int)]   # an Integer: its bound is lo_int
        out.append(_P("wave.height", _WAVE("height"), "wave height (crest to trough)", wave.height,
                      [("wave", "height")]))
        if period:
            out.append(_P("wave.period", _WAVE("period"), "wave period", wave.period, [("wave", "period")]))
    out += [
        _P("wave.direction", _WAVE("direction"), "wave propagation direction from +x toward +y", wave.direction,
           [("wave", "direction")]),
        _P("wave.ramp_time", _WAVE("ramp_time"), "smooth ramp-in time of the wave", wave.ramp_time,
           [("wave", "ramp_time")]),
        _P("wave.precision", _WAVE("precision"), "arithmetic of an irregular sea's kinematics sums: "
           "double or single", wave.precision, [("wave", "precision")]),
        _P("wave.reuse_phase", _WAVE("reuse_phase"), "phase bound within which a solver stage reuses "
           "an irregular sea's kinematics (0: evaluated at every f)", wave.reuse_phase,
           [("wave", "reuse_phase")]),
    ]
    if not cur.input and cur.profile != "table":
        out += [_P("current.speed", _CUR("speed"), "current speed", cur.speed, [("current", "speed")]),
                _P("current.direction", _CUR("direction"), "current direction from +x toward +y", cur.direction,
                   [("current", "direction")])]
    return out


def elevation_spec() -> VariableSpec:
    """The output ``wave.elevation``, the same for every scene kind."""
    return VariableSpec("wave.elevation", "Real", "output", "m",
                        "free-surface elevation of the wave at the origin (x = y = 0) above the still-water level",
                        0.0, None, None, "continuous")


def solver_specs(scene) -> list[VariableSpec]:
    """Integrator settings and ``init.static``, common to every scene kind."""
    sol = scene.solver
    return [_P("solver.method", _SOL("method"), "time integrator: sdirk or rk45", sol.method, [("solver", "method")]),
            _P("solver.rtol", _SOL("rtol"), "relative tolerance", sol.rtol, [("solver", "rtol")]),
            _P("solver.atol", _SOL("atol"), "absolute tolerance (state units)", sol.atol, [("solver", "atol")]),
            _P("solver.max_step", _SOL("max_step"), "largest internal step", sol.max_step, [("solver", "max_step")]),
            _P("solver.fixed_step", _SOL("fixed_step"), "fixed internal step of sdirk (0 = adaptive)",
               sol.fixed_step, [("solver", "fixed_step")]),
            _P("solver.backend", _SOL("backend"), "numerical kernels: compiled (the default) or numpy (the "
               "reference)", sol.backend, [("solver", "backend")]),
            _P("init.static", schema.INIT.field("static"), "solve the static equilibrium during initialization",
               scene.init_static, [("init", "static")])]


def current_input_specs(scene) -> list[VariableSpec]:
    """``current.speed`` / ``current.direction`` as continuous inputs when the scene says so."""
    if not scene.current.input:
        return []
    return [scene_input("current.speed", _CUR("speed"), "current speed", scene.current.speed),
            scene_input("current.direction", _CUR("direction"), "current direction from +x toward +y",
                        scene.current.direction)]


def parameter_specs(scene: Scene, raw: dict) -> list[VariableSpec]:
    out = environment_specs(scene)
    secs = raw["mainline"]["section"]
    secs = secs if isinstance(secs, list) else [secs]
    clean = [i for i, s in enumerate(scene.mainline.sections) if s.props.weight_factor is None]
    fouled = [i for i, s in enumerate(scene.mainline.sections) if s.props.weight_factor is not None]
    all_i = range(len(secs))
    p0 = scene.mainline.sections[0].props
    out += [_P("mainline.EA", _LINE("EA"), "axial stiffness of the main line (all sections)", p0.EA,
               [("mainline", "section", i, "EA") for i in all_i], replaces=("E",)),
            _P("mainline.damping_ratio", _LINE("damping_ratio"), "structural damping ratio of the main line",
               p0.damping_ratio, [("mainline", "section", i, "damping_ratio") for i in all_i])]
    for tag, group in (("mainline", clean), ("mainline.fouled", fouled)):
        if group:
            pr = scene.mainline.sections[group[0]].props
            out += [_P(f"{tag}.diameter", _LINE("diameter"),
                       f"hydrodynamic diameter ({'clean' if tag == 'mainline' else 'biofouled'} sections)",
                       pr.diameter, [("mainline", "section", i, "diameter") for i in group]),
                    _P(f"{tag}.mass_per_length", _LINE("mass_per_length"), "mass per unit length in air",
                       pr.mass_per_length, [("mainline", "section", i, "mass_per_length") for i in group])]
    for kind, groups in (("buoy", scene.buoys), ("sock", scene.socks)):
        tables = raw.get(kind, [])
        tables = tables if isinstance(tables, list) else [tables]
        key = _BODY[kind]
        for g in groups:
            i = next(j for j, t in enumerate(tables) if t.get("name") == g.name)
            base = f"{kind}.{g.name}"
            out += [_P(f"{base}.mass", key("mass"), f"{kind} mass in air", g.mass, [(kind, i, "mass")]),
                    _P(f"{base}.diameter", key("diameter"), f"{kind} diameter", g.diameter, [(kind, i, "diameter")]),
                    # buoyancy replaces the other ways of giving the volume; a body given by its
                    # density then needs its mass written out
                    _P(f"{base}.buoyancy", key("buoyancy"), f"{kind} displaced water mass",
                       g.volume * scene.environment.density, [(kind, i, "buoyancy")],
                       replaces=("volume", "density", "weight_factor"), fills=(("mass", f"{base}.mass"),))]
            if g.shape == "sphere":
                out.append(_P(f"{base}.Cd", key("Cd"), "drag coefficient", g.Cdn, [(kind, i, "Cd")]))
            else:
                out += [_P(f"{base}.length", key("length"), f"{kind} length", g.length, [(kind, i, "length")]),
                        _P(f"{base}.Cdn", key("Cdn"), "normal drag coefficient", g.Cdn, [(kind, i, "Cdn")]),
                        _P(f"{base}.Cdt", key("Cdt"), "tangential drag coefficient", g.Cdt, [(kind, i, "Cdt")])]
            out.append(_P(f"{base}.line_length", _BODY_LINE[kind]("length"), "attachment line length",
                          g.line_length, [(kind, i, "line", "length")]))
    if scene.blocks:
        tables = raw.get("block", [])
        tables = tables if isinstance(tables, list) else [tables]
        out.append(_P("block.friction", _BLOCK("friction"), "seabed friction coefficient mu_s of every block",
                      scene.blocks[0].friction, [("block", i, "friction") for i in range(len(tables))]))
        for g in scene.blocks:
            i = next(j for j, t in enumerate(tables) if t.get("name") == g.name)
            out.append(_P(f"block.{g.name}.mass", _BLOCK("mass"), "block mass in air", g.mass,
                          [("block", i, "mass")]))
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
    out.append(elevation_spec())
    return out
