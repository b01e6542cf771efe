"""Validated, immutable scene objects (SI units). Built by ``model.scene.loader``."""
from __future__ import annotations

from dataclasses import dataclass, field
import math


@dataclass(frozen=True)
class Environment:
    depth: float = 10.0                # water depth, seabed at z = -depth [m]
    density: float = 1025.0            # sea water [kg/m^3]
    gravity: float = 9.81              # [m/s^2]
    seabed_stiffness: float = 1.0e5    # k_E of eq 20, per contact point (sock ends) [N/m]
    seabed_line_stiffness: float = 1.0e5   # seabed reaction on line nodes per unit length [N/m^2]
    seabed_damping_ratio: float = 0.5  # of the line-node seabed contact (keeps touchdown quiet) [-]
    free_surface: bool = False         # only the submerged part floats (model.components.free_surface)


@dataclass(frozen=True)
class CurrentSpec:
    speed: float = 0.0                 # [m/s]
    direction: float = 0.0             # [deg] from +x toward +y
    profile: str = "uniform"           # "uniform" | "power"
    exponent: float = 7.0              # power-law 1/exponent profile
    table: tuple[tuple[float, float, float], ...] = ()   # "table": rows (z [m], speed [m/s], direction [deg])
    input: bool = False                # exposed as continuous FMI inputs


@dataclass(frozen=True)
class WaveSpec:
    theory: str = "none"               # "none" | "airy" | "stokes2" | "jonswap" | "pierson_moskowitz" | "measured"
    height: float = 0.0                # [m]
    period: float = 8.0                # [s]
    direction: float = 0.0             # propagation [deg] from +x toward +y
    ramp_time: float = 0.0             # smooth ramp-in [s]
    phase: float = 0.0                 # [deg]
    stretching: str = "wheeler"        # kinematics above the still-water level
    Hs: float = 0.0                    # significant wave height (spectral theories) [m]
    Tp: float = 8.0                    # spectral peak period [s]
    gamma: float = 3.3                 # JONSWAP peak enhancement [-]
    spreading: float = 0.0             # cos-2s exponent s (0 = long-crested) [-]
    seed: int = 0                      # random seed of the components
    file: str = ""                     # measured record (CSV t, eta); resolved against the scene's folder
    precision: str = "double"          # an irregular sea's kinematics sums: "double" | "single"
    reuse_phase: float = 0.0           # kinematics reused within a stage up to this phase [rad]; 0: never


@dataclass(frozen=True)
class LineProps:
    """Axial line material (main-line section or attachment line)."""
    EA: float                          # axial stiffness [N]
    diameter: float                    # hydrodynamic diameter [m]
    mass_per_length: float             # in air [kg/m]
    weight_factor: float | None = None # weight in air / weight in water (biofouled); None: clean
    Cdn: float = 1.2                   # normal drag coefficient [-]
    Cdt: float = 0.1                   # tangential drag coefficient [-]
    Can: float = 0.0                   # added-mass coefficient normal to the axis [-] (paper: 0)
    Cat: float = 0.0                   # added-mass coefficient along the axis [-] (paper: 0)
    damping_ratio: float = 0.0         # zeta of c = zeta*2*sqrt(k*m) [-]

    def volume_per_length(self, density: float) -> float:
        """Displaced volume per unit length [m^3/m]: from f for fouled lines, else pi d^2/4."""
        if self.weight_factor is None:
            return math.pi * self.diameter ** 2 / 4.0
        return self.mass_per_length * (1.0 - 1.0 / self.weight_factor) / density


@dataclass(frozen=True)
class Section:
    segments: int                      # number of segments in the section
    segment_length: float              # unstretched length of each [m]
    props: LineProps


@dataclass(frozen=True)
class Anchor:
    """A support point: an anchor (fixed), prescribed motion, or driven through FMI inputs."""
    name: str
    position: tuple[float, float, float]   # [m]
    driven: bool = False
    motion_amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)   # harmonic, per axis [m]
    motion_period: tuple[float, float, float] = (0.0, 0.0, 0.0)      # per axis [s]; 0: still
    motion_phase: tuple[float, float, float] = (0.0, 0.0, 0.0)       # per axis [deg]
    motion_times: tuple[float, ...] = ()                              # time table [s]
    motion_displacements: tuple[tuple[float, float, float], ...] = ()  # time table [m]

    @property
    def motion(self) -> str:
        """The support motion (``model.components.supports.MOTIONS``) this anchor has."""
        if self.driven:
            return "driven"
        if self.motion_times:
            return "table"
        moving = any(a != 0.0 and T > 0.0 for a, T in zip(self.motion_amplitude, self.motion_period))
        return "harmonic" if moving else "fixed"


@dataclass(frozen=True)
class MainLine:
    sections: tuple[Section, ...]
    start: Anchor                      # A_0
    end: Anchor                        # A_{n+1}
    waypoints: tuple[tuple[float, float, float], ...] = ()  # initial geometry polyline [m]

    @property
    def n_nodes(self) -> int:
        return sum(s.segments for s in self.sections) - 1


@dataclass(frozen=True)
class BodyGroup:
    """Buoys or socks of one type, attached at a set of main-line nodes."""
    kind: str                          # "buoy" | "sock"
    name: str
    nodes: tuple[int, ...]             # main-line nodes A_k (1-based)
    shape: str                         # "sphere" | "cylinder"
    mass: float                        # in air [kg]
    diameter: float                    # [m]
    length: float                      # cylinder length (sphere: = diameter) [m]
    volume: float                      # displaced volume [m^3]
    Cdn: float                         # normal drag coefficient (sphere: Cd) [-]
    Cdt: float                         # tangential drag coefficient (sphere: unused) [-]
    Ca_normal: float                   # added-mass coefficients [-]
    Ca_axial: float
    line: LineProps                    # attachment line material
    line_length: float                 # unstretched attachment-line length [m]
    fidelity: str = "rigid"            # "rigid" (6 DOF) | "point" (3 DOF) | "lumped" (0 DOF)

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter


@dataclass(frozen=True)
class BlockGroup:
    """Concrete blocks on the seabed, each tied to a main-line node."""
    name: str
    nodes: tuple[int, ...]
    mass: float                        # in air [kg]
    density: float                     # [kg/m^3]
    friction: float                    # mu_s [-]
    line: LineProps
    line_length: float | None          # None: the initial node-to-block distance [m]
    model: str = "paper"               # "paper" (eq 14, then vertical) | "lift" (paper + lift-off)
                                       # | "coulomb" (slip/stick)


@dataclass(frozen=True)
class SolverSpec:
    method: str = "sdirk"              # "sdirk" | "rk45"
    rtol: float = 1e-4
    atol: float = 1e-6
    max_step: float = 1.0              # [s]
    fixed_step: float = 0.0            # [s]; 0 = adaptive
    newton_refresh: int = 6            # sdirk: Jacobians re-evaluated inside Newton per step
    newton_tol: float = 0.0            # sdirk: Newton stopping tolerance [-]; 0 = min(0.1, sqrt(rtol))
    backend: str = "compiled"          # "compiled" | "numpy" (the reference)


@dataclass(frozen=True)
class Experiment:
    start: float = 0.0
    stop: float = 10.0
    step: float = 0.1


@dataclass(frozen=True)
class Scene:
    name: str
    kind: str                          # "longline"
    description: str
    environment: Environment
    current: CurrentSpec
    wave: WaveSpec
    mainline: MainLine
    buoys: tuple[BodyGroup, ...] = ()
    socks: tuple[BodyGroup, ...] = ()
    blocks: tuple[BlockGroup, ...] = ()
    solver: SolverSpec = field(default_factory=SolverSpec)
    init_static: bool = True
    experiment: Experiment = field(default_factory=Experiment)
    source: str = ""                   # the TOML text the scene was read from
    base_dir: str | None = None        # its folder: relative data files (wave.file, tables) [path]
