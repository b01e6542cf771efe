"""The scene schema: every TOML key of a longline or net scene, declared once.

A ``Field`` is one key: its type, unit, default, accepted ``Range`` (open or closed bounds),
choices and a one-line description. A ``Section`` is one TOML table (``[environment]``,
``[[buoy]]``, ``[net.twine]``, ...). The loader reads every key through its ``Field``
(``model.scene.validate.Table``), the FMI parameters take their min/max from the same ``Range``
objects (``model.variables``), and ``docs/scene-format.md`` is generated from these tables
(``model.scene.reference``): the checks, the declared ranges and the reference cannot drift.

This module is longer than 400 lines because it is the table of every key of both scene kinds; it holds no logic
beyond the small ``Range`` / ``Field`` / ``Section`` records.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field
from typing import Any

from model.components import BLOCK_LAWS, BODY_RUNGS, NET_HYDRODYNAMICS


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()   # the key must be given
NONE: Any = None               # absent means "not given" (e.g. a clean line has no weight factor)


def _g(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Range:
    """Accepted real values between ``lo`` and ``hi`` (None: unbounded); ``lo_open`` excludes lo.

    FMI bounds are inclusive, so ``fmi_min`` of an open bound is the next double above it:
    on IEEE doubles ``v > lo`` and ``v >= fmi_min`` accept exactly the same values.
    """
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def contains(self, v: float) -> bool:
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            return False
        return self.hi is None or v <= self.hi

    @property
    def fmi_min(self) -> float | None:
        if self.lo is None:
            return None
        return math.nextafter(self.lo, math.inf) if self.lo_open else self.lo

    @property
    def fmi_max(self) -> float | None:
        return self.hi

    def text(self) -> str:
        """``in [0, 2]``, ``in (1, 5]``, ``> 0``, ``>= 0``, ``<= 3`` or ``""`` (unbounded)."""
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            return f"in {'(' if self.lo_open else '['}{_g(lo)}, {_g(hi)}]"
        if lo is not None:
            return f"{'>' if self.lo_open else '>='} {_g(lo)}"
        if hi is not None:
            return f"<= {_g(hi)}"
        return ""

    def interval(self) -> str:
        """Interval notation for tables: ``(0, inf)``, ``[0, 20]``, ``(-inf, inf)``."""
        lo = "-inf" if self.lo is None else _g(self.lo)
        hi = "inf" if self.hi is None else _g(self.hi)
        return f"{'(' if self.lo is None or self.lo_open else '['}{lo}, {hi}{')' if self.hi is None else ']'}"


POSITIVE = Range(0.0, lo_open=True)
NON_NEGATIVE = Range(0.0)
ANGLE = Range(-360.0, 360.0)          # [deg]
ANY_REAL = Range()


@dataclass(frozen=True)
class Field:
    """One TOML key.

    ``type``: ``real``, ``integer``, ``boolean``, ``string``, ``vector`` (``n`` reals),
    ``nodes`` (a main-line node selection), ``points`` (a list of 3-vectors), ``real_list``,
    ``table`` / ``tables`` (a sub-table / an array of tables, described by ``section``) or
    ``real|"initial"``. ``default`` is a value, ``REQUIRED`` or ``NONE``; a dict maps a variant
    word (a body's shape) to the default of that variant. ``only`` names the variant the key
    applies to (docs), ``note`` is a rule across keys (docs).
    """
    name: str
    type: str
    doc: str
    unit: str = ""
    default: Any = REQUIRED
    range: Range | None = None
    choices: tuple[str, ...] = ()
    n: int = 3
    lo_int: int | None = None
    section: str = ""
    only: str = ""
    note: str = ""

    def default_for(self, variant: str | None = None) -> Any:
        if isinstance(self.default, dict):
            return self.default[variant]
        return self.default


@dataclass(frozen=True)
class Section:
    """One TOML table: ``key`` is the dotted schema name (``buoy.line``), ``header`` how it is
    written in a file (``[buoy.line]``), ``fields`` its keys in reading order."""
    key: str
    header: str
    doc: str
    fields: tuple[Field, ...]
    rules: tuple[str, ...] = ()      # rules across keys of the table (docs)
    _by_name: dict = dc_field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", {f.name: f for f in self.fields})

    def field(self, name: str) -> Field:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"key {name!r} is not declared in the schema section {self.key!r}") from None

    def has_field(self, name: str) -> bool:
        return name in self._by_name


# ----------------------------------------------------------------------------- common tables
ENVIRONMENT = Section("environment", "[environment]", "Water, gravity and the seabed.", (
    Field("depth", "real", "water depth; the seabed is the plane z = -depth", "m", 10.0, POSITIVE),
    Field("density", "real", "sea water density", "kg/m3", 1025.0, POSITIVE),
    Field("gravity", "real", "gravitational acceleration", "m/s2", 9.81, POSITIVE),
    Field("seabed_stiffness", "real", "seabed contact stiffness k_E per contact point (sock ends, eq 20)",
          "N/m", 1.0e5, POSITIVE),
    Field("seabed_line_stiffness", "real", "seabed reaction on line nodes per unit length", "N/m2",
          1.0e5, POSITIVE),
    Field("seabed_damping_ratio", "real", "damping ratio of the line-node seabed contact", "1", 0.5,
          Range(0.0, 2.0)),
    Field("free_surface", "boolean", "nodes and bodies near the instantaneous surface get buoyancy, "
          "fluid inertia, added mass and drag on their submerged part only (false: everything is "
          "submerged, as in the paper)", default=False),
))

CURRENT = Section("current", "[current]", "Steady current (optionally driven through FMI inputs).", (
    Field("speed", "real", "current speed (at the surface for a power profile)", "m/s", 0.0, Range(0.0, 20.0)),
    Field("direction", "real", "direction the current flows to, from +x toward +y", "deg", 0.0, ANGLE),
    Field("profile", "string", "vertical profile: uniform, power law or a depth table", default="uniform",
          choices=("uniform", "power", "table")),
    Field("exponent", "real", "power-law profile u(z) = U ((z + depth)/depth)^(1/exponent)", "1", 7.0,
          Range(1.0, 100.0)),
    Field("table", "points", "depth table: rows [z, speed, direction] (z in [-depth, 0] [m], speed >= 0 "
          "[m/s], direction [deg]), speed and direction interpolated linearly in z, the end rows held "
          "beyond; replaces `speed` and `direction`", "m, m/s, deg", (), only="table",
          note="at least 2 rows, z strictly monotonic; not with input = true"),
    Field("input", "boolean", "expose `current.speed` and `current.direction` as continuous FMI inputs",
          default=False),
))

WAVE_THEORIES = ("none", "airy", "stokes2", "jonswap", "pierson_moskowitz", "measured")
WAVE_PRECISIONS = ("double", "single")      # model.waves.irregular.PRECISIONS maps them to dtypes
WAVE = Section("wave", "[wave]", "Regular waves (airy, stokes2) and irregular seas (jonswap, "
               "pierson_moskowitz: a spectrum of 200 random-frequency components; measured: an "
               "elevation record).", (
    Field("theory", "string", "wave theory", default="none", choices=WAVE_THEORIES),
    Field("height", "real", "wave height, crest to trough", "m", 0.0, Range(0.0, 50.0),
          note="> 0 when theory is not 'none'; refused above Miche's breaking limit "
               "0.142 L tanh(k depth)"),
    Field("period", "real", "wave period", "s", 8.0, POSITIVE),
    Field("direction", "real", "propagation direction from +x toward +y", "deg", 0.0, ANGLE),
    Field("ramp_time", "real", "smooth ramp-in time of the wave", "s", 0.0, NON_NEGATIVE),
    Field("phase", "real", "phase of the wave at the origin at t = 0", "deg", 0.0, ANY_REAL),
    Field("stretching", "string", "kinematics above the still-water level", default="wheeler",
          choices=("wheeler", "clip")),
    Field("Hs", "real", "significant wave height 4 sqrt(m0) (irregular theories)", "m", 0.0,
          Range(0.0, 30.0), only="jonswap, pierson_moskowitz",
          note="> 0 for a spectral theory; refused above the steepness limit Hs/Lp = 2 pi Hs/(g Tp^2) "
               "<= 1/15 (Tp <= 8 s) to 1/25 (Tp >= 15 s), linear between (DNV-RP-C205 3.5.5)"),
    Field("Tp", "real", "spectral peak period", "s", 8.0, POSITIVE, only="jonswap, pierson_moskowitz"),
    Field("gamma", "real", "JONSWAP peak-enhancement factor", "1", 3.3, Range(1.0, 7.0), only="jonswap"),
    Field("spreading", "real", "cos-2s directional spreading exponent s about `direction` (0 = "
          "long-crested)", "1", 0.0, NON_NEGATIVE, only="jonswap, pierson_moskowitz"),
    Field("seed", "integer", "random seed of the component frequencies, phases and headings",
          default=0, lo_int=0, only="jonswap, pierson_moskowitz"),
    Field("file", "string", "CSV file of a measured elevation record at the origin, columns t [s], "
          "eta [m] (relative to the scene file)", default="", only="measured",
          note="t strictly increasing, no NaN, at least 16 samples"),
    # a fidelity choice, measured (benchmarks/results/storm_tolerance.md, wave_kernels.md): float32
    # sums are within ~1e-6 of each sum's largest term, far below a storm's tolerance, and faster
    Field("precision", "string", "arithmetic of an irregular sea's kinematics sums: double, or single "
          "(float32 on phases reduced in double, ~1e-6 of the largest term; faster, see "
          "benchmarks/results/storm_tolerance.md)", default="double", choices=WAVE_PRECISIONS,
          only="jonswap, pierson_moskowitz, measured",
          note="regular waves are always evaluated in double"),
    # a fidelity choice, measured (benchmarks/results/storm_tolerance.md): within one solver
    # stage (one time) Newton's iterates move little, so their f may share the sea's kinematics
    Field("reuse_phase", "real", "kinematics reuse within a solver stage: an f at the time of the "
          "last kinematics evaluation (a stage's Newton iterations; rk45's two stages at t + h) reuses it while no fluid point has moved more than "
          "reuse_phase / k_max from where it was evaluated (k_max the sea's largest wavenumber: each "
          "component's phase then moves by at most reuse_phase); 0 evaluates the sea at every f",
          "rad", 0.0, Range(0.0, 0.1), only="jonswap, pierson_moskowitz, measured",
          note="a bound on the phase error, see benchmarks/results/storm_tolerance.md; regular "
               "waves are evaluated at every f"),
))
NET_WAVE = Section("wave", "[wave]", "Regular waves and irregular seas, as for a longline scene, plus "
                   "`wavelength`.",
                   WAVE.fields + (
    Field("wavelength", "real", "wave length, instead of period (the period then follows from the "
          "linear dispersion relation)", "m", NONE, POSITIVE, note="exactly one of period or wavelength"),
))

SOLVER = Section("solver", "[solver]", "Time integration.", (
    Field("method", "string", "time integrator", default="sdirk", choices=("sdirk", "rk45")),
    Field("rtol", "real", "relative tolerance", "1", 1e-4, Range(1e-12, 0.1)),
    Field("atol", "real", "absolute tolerance (state units)", "1", 1e-6, Range(1e-14, 1.0)),
    Field("max_step", "real", "largest internal step", "s", 1.0, POSITIVE),
    Field("fixed_step", "real", "fixed internal step of sdirk (0 = adaptive)", "s", 0.0, Range(0.0, 100.0)),
    Field("newton_refresh", "integer", "sdirk: Jacobian re-evaluations inside Newton per step",
          default=6, lo_int=0),
    Field("newton_tol", "real", "sdirk: Newton stopping tolerance on the scaled increment, a fraction of "
          "the local error tolerance (0 = automatic: min(0.1, sqrt(rtol)))", "1", 0.0, Range(0.0, 1.0)),
    Field("backend", "string", "numerical kernels: compiled (C, built by the install; the default) or "
          "numpy (the reference implementation the tests compare the compiled one with)",
          default="compiled", choices=("compiled", "numpy")),
))

INIT = Section("init", "[init]", "Initialization.", (
    Field("static", "boolean", "solve the static equilibrium (in the current) during initialization",
          default=True),
))

EXPERIMENT = Section("experiment", "[experiment]", "Default experiment of the FMU.", (
    Field("start", "real", "start time", "s", 0.0, ANY_REAL),
    Field("stop", "real", "stop time", "s", 10.0, ANY_REAL, note="> start"),
    Field("step", "real", "communication step", "s", 0.1, POSITIVE),
))

# Line material: main-line sections, attachment lines, block lines and the net's twine.
LINE_FIELDS = (
    Field("EA", "real", "axial stiffness", "N", NONE, POSITIVE, note="exactly one of EA or E"),
    Field("E", "real", "Young's modulus on the structural diameter: EA = E pi d_s^2/4", "Pa", NONE, POSITIVE),
    Field("structural_diameter", "real", "diameter d_s of the E -> EA conversion (with E only)", "m",
          NONE, POSITIVE, note="absent: the diameter"),
    Field("diameter", "real", "hydrodynamic diameter (drag, displaced volume of a clean line)", "m",
          REQUIRED, POSITIVE),
    Field("mass_per_length", "real", "mass per unit length in air", "kg/m", REQUIRED, POSITIVE),
    Field("weight_factor", "real", "weight in air / weight in water of a biofouled line (sets its "
          "displaced volume; absent: clean line, volume pi d^2/4)", "1", NONE, Range(1.0, lo_open=True)),
    Field("Cdn", "real", "normal drag coefficient", "1", 1.2, Range(0.0, 10.0)),
    Field("Cdt", "real", "tangential drag coefficient", "1", 0.1, Range(0.0, 10.0)),
    Field("Ca", "real", "added-mass coefficient of the line in every direction (isotropic)", "1", NONE,
          Range(0.0, 10.0), note="at most one of Ca or Can/Cat; none of them: 0 (the paper)"),
    Field("Can", "real", "added-mass coefficient of the line normal to its axis (DNV-RP-C205: 1 for "
          "a cylinder)", "1", NONE, Range(0.0, 10.0), note="absent: 0"),
    Field("Cat", "real", "added-mass coefficient of the line along its axis (a line accelerated along "
          "itself carries almost no water: 0)", "1", NONE, Range(0.0, 10.0), note="absent: 0"),
    Field("damping_ratio", "real", "structural damping ratio zeta of c = zeta 2 sqrt(k m)", "1", 0.0,
          Range(0.0, 2.0)),
)

# ----------------------------------------------------------------------------- longline
LONGLINE_TOP = Section("", "(top level)", "Top-level keys of a longline scene.", (
    Field("name", "string", "scene name (the FMU's model name)"),
    Field("kind", "string", "scene kind", default="longline", choices=("longline", "net")),
    Field("description", "string", "one line shown by FMI tools", default=""),
    Field("environment", "table", "water and seabed", default={}, section="environment"),
    Field("current", "table", "steady current", default={}, section="current"),
    Field("wave", "table", "regular waves", default={}, section="wave"),
    Field("anchor", "tables", "support points: anchors, prescribed or driven points", default=[],
          section="anchor"),
    Field("mainline", "table", "the main line", section="mainline"),
    Field("buoy", "tables", "groups of identical buoys", default=[], section="buoy"),
    Field("sock", "tables", "groups of identical socks", default=[], section="sock"),
    Field("block", "tables", "groups of identical concrete blocks", default=[], section="block"),
    Field("solver", "table", "time integration", default={}, section="solver"),
    Field("init", "table", "initialization", default={}, section="init"),
    Field("experiment", "table", "default experiment", default={}, section="experiment"),
), rules=("group names are unique within buoys, socks and blocks",
          "every anchor, waypoint and the main line's ends lie above the seabed (z >= -depth)"))

ANCHOR = Section("anchor", "[[anchor]]", "A support point of the main line.", (
    Field("name", "string", "name used by `mainline.start` / `mainline.end` (and by a driven point's "
          "FMI variables)"),
    Field("position", "vector", "position", "m"),
    Field("driven", "boolean", "position and velocity are FMI inputs `<name>.position[1..3]`, "
          "`<name>.velocity[1..3]`", default=False),
    Field("motion", "table", "prescribed motion: per-axis harmonics or a time table", default={},
          section="anchor.motion"),
))

# Prescribed support motion, the same keys for a longline anchor and a net edge
# (``model.components.supports``).
MOTION_HARMONIC = (
    Field("amplitude", "vector", "harmonic amplitude a_i per axis", "m", (0.0, 0.0, 0.0)),
    Field("period", "real|vector", "harmonic period T_i, one for all axes or one per axis (0: that "
          "axis is still)", "s", 0.0, NON_NEGATIVE, note="> 0 on every axis with a non-zero amplitude"),
    Field("phase", "real|vector", "harmonic phase, one for all axes or one per axis (a circle: "
          "equal amplitudes and periods, phases [0, 90, 0])", "deg", 0.0, ANGLE),
)
MOTION_TABLE = (
    Field("times", "real_list", "time table: times, at least 2, strictly increasing", "s", NONE),
    Field("displacements", "points", "time table: offsets d, one [x, y, z] per time (held outside "
          "the table; shape-preserving cubic interpolation with continuous velocity)", "m", NONE),
    Field("file", "string", "time table from a CSV file instead (columns t, dx, dy, dz; a header "
          "line is skipped; a relative path is read from the scene file's folder)", "", NONE,
          note="times with displacements, or file"),
)
ANCHOR_MOTION = Section("anchor.motion", "[anchor.motion]",
                        "Prescribed motion of an anchor, d_i(t) = a_i sin(2 pi t / T_i + phase_i) "
                        "per axis, or a time table.", MOTION_HARMONIC + MOTION_TABLE,
                        rules=("harmonics or a time table, not both",))

MAINLINE = Section("mainline", "[mainline]", "The main line from one anchor to another.", (
    Field("section", "tables", "line sections in order from start to end", section="mainline.section"),
    Field("start", "string", "anchor name of A_0 (one of the `[[anchor]]` names)"),
    Field("end", "string", "anchor name of A_{n+1}"),
    Field("waypoints", "points", "polyline of the initial geometry (nodes are spread along it by "
          "unstretched length)", "m", []),
), rules=("at least 2 segments in all sections",))

MAINLINE_SECTION = Section("mainline.section", "[[mainline.section]]",
                           "A run of identical segments.", (
    Field("segments", "integer", "number of segments in the section", lo_int=1),
    Field("length", "real", "unstretched length of the whole section", "m", NONE, POSITIVE,
          note="exactly one of length or segment_length"),
    Field("segment_length", "real", "unstretched length of each segment", "m", NONE, POSITIVE),
) + LINE_FIELDS)

_NODES_DOC = ("main-line nodes A_k (1-based): an int, a list, or ranges like \"6-108\" or "
              "\"9-105/6\" (step 6); a later group of the kind replaces an earlier one at a shared node")


def _body_section(kind: str) -> Section:
    shape_default = "sphere" if kind == "buoy" else "cylinder"
    return Section(kind, f"[[{kind}]]", f"A group of identical {kind}s, one per selected node.", (
        Field("name", "string", f"group name (FMI parameters `{kind}.<name>.*`)"),
        Field("nodes", "nodes", _NODES_DOC),
        Field("shape", "string", "body shape", default=shape_default, choices=("sphere", "cylinder")),
        Field("diameter", "real", "diameter", "m", REQUIRED, POSITIVE),
        Field("length", "real", "cylinder length", "m", REQUIRED, POSITIVE, only="cylinder"),
        Field("mass", "real", "mass in air", "kg", REQUIRED, POSITIVE,
              note="optional with density (solid body of that density)"),
        Field("volume", "real", "displaced volume", "m3", NONE, POSITIVE,
              note="at most one of volume, buoyancy, density, weight_factor; none: the shape's volume"),
        Field("buoyancy", "real", "displaced water mass", "kg", NONE, POSITIVE),
        Field("density", "real", "body density (volume = mass / density)", "kg/m3", NONE, POSITIVE),
        Field("weight_factor", "real", "weight in air / weight in water", "1", NONE,
              Range(1.0, lo_open=True)),
        Field("Cd", "real", "drag coefficient", "1", 0.7, Range(0.0, 20.0), only="sphere"),
        Field("Cdn", "real", "normal drag coefficient", "1", 1.2, Range(0.0, 20.0), only="cylinder"),
        Field("Cdt", "real", "tangential drag coefficient", "1", 0.1, Range(0.0, 20.0), only="cylinder"),
        Field("Ca_normal", "real", "added-mass coefficient, normal to the axis", "1",
              {"sphere": 0.5, "cylinder": 1.0}, Range(0.0, 10.0)),
        Field("Ca_axial", "real", "added-mass coefficient, along the axis", "1",
              {"sphere": 0.5, "cylinder": 0.0}, Range(0.0, 10.0)),
        Field("line", "table", "attachment line to the main-line node", section=f"{kind}.line"),
        Field("fidelity", "string", "body model: rigid (6 DOF), point (3 DOF) or lumped into the node",
              default="rigid", choices=tuple(BODY_RUNGS)),
    ))


def _attachment_line(kind: str, length: Field) -> Section:
    return Section(f"{kind}.line", f"[{kind}.line]", "The attachment line.",
                   (length,) + LINE_FIELDS)


BUOY, SOCK = _body_section("buoy"), _body_section("sock")
BUOY_LINE = _attachment_line("buoy", Field("length", "real", "unstretched length", "m", REQUIRED, POSITIVE))
SOCK_LINE = _attachment_line("sock", Field("length", "real", "unstretched length", "m", REQUIRED, POSITIVE))

BLOCK = Section("block", "[[block]]", "A group of concrete blocks on the seabed, each tied to a node.", (
    Field("name", "string", "group name (FMI parameters `block.<name>.*`)"),
    Field("nodes", "nodes", _NODES_DOC),
    Field("mass", "real", "block mass in air", "kg", REQUIRED, POSITIVE),
    Field("density", "real", "block density", "kg/m3", REQUIRED, POSITIVE),
    Field("friction", "real", "seabed friction coefficient mu_s", "1", 0.3, Range(0.0, 5.0)),
    Field("model", "string", "block law: paper (eq 14, then vertical), lift (paper + lift-off) or "
          "coulomb (slip/stick)", default="paper", choices=tuple(BLOCK_LAWS)),
    Field("line", "table", "line from the node to the block", section="block.line"),
))
BLOCK_LINE = _attachment_line("block", Field(
    "length", 'real|"initial"', "unstretched length, or \"initial\": the initial node-to-block distance",
    "m", "initial", POSITIVE))

LONGLINE_SECTIONS: tuple[Section, ...] = (
    LONGLINE_TOP, ENVIRONMENT, CURRENT, WAVE, ANCHOR, ANCHOR_MOTION, MAINLINE, MAINLINE_SECTION,
    BUOY, BUOY_LINE, SOCK, SOCK_LINE, BLOCK, BLOCK_LINE, SOLVER, INIT, EXPERIMENT)

# ----------------------------------------------------------------------------- net
EDGES = ("top", "bottom", "left", "right")
SUPPORTS = ("fixed", "free", "sinusoid", "table", "driven")
HYDRODYNAMICS = tuple(NET_HYDRODYNAMICS)

NET_TOP = Section("", "(top level)", "Top-level keys of a net scene.", (
    Field("name", "string", "scene name (the FMU's model name)"),
    Field("kind", "string", "scene kind", default="net", choices=("net",)),
    Field("description", "string", "one line shown by FMI tools", default=""),
    Field("environment", "table", "water and seabed", default={}, section="environment"),
    Field("current", "table", "steady current", default={}, section="current"),
    Field("wave", "table", "regular waves", default={}, section="wave"),
    Field("net", "table", "the net", section="net"),
    Field("solver", "table", "time integration", default={}, section="solver"),
    Field("init", "table", "initialization", default={}, section="init"),
    Field("experiment", "table", "default experiment", default={}, section="experiment"),
    Field("outputs", "table", "optional outputs", default={}, section="outputs"),
))

NET = Section("net", "[net]", "The knot grid A^{k,alpha} (paper §4).", (
    Field("longitudinal_lines", "integer", "number nu of lines L^alpha (each runs along k)", lo_int=1),
    Field("transverse_lines", "integer", "number n of lines J^k (each runs along alpha)", lo_int=1),
    Field("mesh_size", "vector", "physical knot spacing [a_alpha, a_k] along J^k and along L^alpha",
          "m", REQUIRED, POSITIVE, n=2),
    Field("mesh_grouping", "real", "G: one numerical line stands for G physical twines", "1", 1.0,
          Range(1.0)),
    Field("hydrodynamics", "string", "twine hydrodynamics", default="morison", choices=HYDRODYNAMICS),
    Field("twine", "table", "twine material", section="net.twine"),
    Field("knot", "table", "physical knot", section="net.knot"),
    Field("placement", "table", "where the grid lies", default={}, section="net.placement"),
    Field("edge", "table", "supports of the four edges", default={}, section="net.edge"),
), rules=("twine diameter < the smallest mesh size",
          "screen model: solidity Sn = d/a_alpha + d/a_k - d^2/(a_alpha a_k) in (0, 0.9]",
          "at most 40000 knots", "every knot and support above the seabed"))

NET_TWINE = Section("net.twine", "[net.twine]", "Material of one physical twine.", LINE_FIELDS)

NET_KNOT = Section("net.knot", "[net.knot]", "One physical knot (a sphere).", (
    Field("diameter", "real", "knot diameter", "m", REQUIRED, NON_NEGATIVE),
    Field("mass", "real", "knot mass in air", "kg", REQUIRED, NON_NEGATIVE),
    Field("Cd", "real", "sphere drag coefficient", "1", 0.5, Range(0.0, 10.0)),
    Field("Ca", "real", "added-mass coefficient", "1", 0.5, Range(0.0, 10.0)),
))

NET_PLACEMENT = Section("net.placement", "[net.placement]",
                        "Knot A^{k,alpha} starts at origin + alpha G a_alpha e_alpha + k G a_k e_k.", (
    Field("origin", "vector", "position of the (virtual) corner A^{0,0}", "m", (0.0, 0.0, 0.0)),
    Field("alpha_direction", "vector", "non-zero vector along which alpha grows (normalized)", "",
          (0.0, 1.0, 0.0)),
    Field("k_direction", "vector", "non-zero vector along which k grows, perpendicular to "
          "alpha_direction", "", (0.0, 0.0, -1.0)),
))

NET_EDGES = Section("net.edge", "[net.edge]", "One sub-table per edge.", tuple(
    Field(e, "table", f"the {e} edge", default={}, section="net.edge.<edge>") for e in EDGES))

NET_EDGE = Section("net.edge.<edge>", "[net.edge.top|bottom|left|right]",
                   "Supports of one edge: top A^{0,alpha}, bottom A^{n+1,alpha}, left A^{k,0}, right "
                   "A^{k,nu+1}; all move by the edge's offset d(t).", (
    Field("support", "string", "fixed, free (no supports), sinusoid d_i = A_i sin(2 pi t/T_i + phase_i) "
          "per axis, table (shape-preserving cubic interpolation, continuous velocity) or driven "
          "(FMI inputs `<edge>.position[1..3]`, `.velocity[1..3]`)",
          default={"top": "fixed", "bottom": "free", "left": "free", "right": "free"}, choices=SUPPORTS),
    Field("amplitude", "vector", "sinusoid amplitude A_i per axis", "m", only="sinusoid"),
    Field("period", "real|vector", "sinusoid period T_i, one for all axes or one per axis", "s",
          REQUIRED, NON_NEGATIVE, only="sinusoid", note="> 0 on every axis with a non-zero amplitude"),
    Field("phase", "real|vector", "sinusoid phase, one for all axes or one per axis", "deg", 0.0,
          ANGLE, only="sinusoid"),
) + tuple(Field(f.name, f.type, f.doc, f.unit, NONE, f.range, only="table", note=f.note)
          for f in MOTION_TABLE))

NET_OUTPUTS = Section("outputs", "[outputs]", "Optional outputs.", (
    Field("knots", "boolean", "expose the outputs `knot[k,alpha].position[i]`", default=False),
))

NET_SECTIONS: tuple[Section, ...] = (
    NET_TOP, ENVIRONMENT, CURRENT, NET_WAVE, NET, NET_TWINE, NET_KNOT, NET_PLACEMENT, NET_EDGES,
    NET_EDGE, SOLVER, INIT, EXPERIMENT, NET_OUTPUTS)


def field_of(sections: tuple[Section, ...], key: str) -> Field:
    """The field of a dotted schema key, e.g. ``field_of(LONGLINE_SECTIONS, "buoy.line.EA")``."""
    head, _, name = key.rpartition(".")
    for s in sections:
        if s.key == head and s.has_field(name):
            return s.field(name)
    raise KeyError(key)
