"""Support points: fixed anchors, prescribed motion, and points driven by a host.

One piece of code for the longline's anchors (a set of one point each) and the net's edges (a
set of support points each, moving together). A set's points are at ``home + d(t)``:

- ``fixed``: d = 0;
- ``harmonic``: per axis i, d_i = a_i sin(2 pi t / T_i + phase_i) (a [m], T [s] and phase
  [deg] each (3,); an axis with T_i = 0 stays still), so a circle or an ellipse is two phased
  axes;
- ``table``: d interpolated in a time table by a shape-preserving cubic Hermite (PCHIP: no
  overshoot of the data, continuous velocity d'(t)), with zero slope at the first and last
  time so that holding d at the ends keeps the velocity continuous there too;
- ``driven``: the host gives a displacement d_0 [m] and velocity v_0 [m/s] at the communication
  point t_0 [s], and the points move on with that velocity through the step, d(t) = d_0 +
  v_0 (t - t_0) (first-order hold). This keeps the position and the velocity the springs and
  the drag see consistent inside a step, which a zero-order hold of the position with a
  non-zero velocity would not; a co-simulation master's vessel moves so between its
  communication points. The longline's driven inputs are absolute positions
  (``input_is_offset`` False: d_0 = input - home), the net's are offsets from home.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from model.components.base import ElementGroup, Evaluation

if TYPE_CHECKING:
    from scipy.interpolate import CubicHermiteSpline

MOTIONS = ("fixed", "harmonic", "table", "driven")


@dataclass
class SupportSet:
    """Points that move together: one longline anchor or one net edge."""
    name: str
    points: np.ndarray                  # (m,) point indices
    home: np.ndarray                    # (m, 3) positions at d = 0 [m]
    motion: str = "fixed"               # one of MOTIONS
    amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)     # harmonic [m]
    period: tuple[float, float, float] = (0.0, 0.0, 0.0)        # harmonic, per axis [s]
    phase: tuple[float, float, float] = (0.0, 0.0, 0.0)         # harmonic, per axis [deg]
    times: tuple[float, ...] = ()       # table [s]
    displacements: tuple[tuple[float, float, float], ...] = ()  # table [m]
    input_is_offset: bool = False       # driven: the host gives d (net) or home + d (longline)

    @property
    def driven(self) -> bool:
        return self.motion == "driven"


def table_spline(times, displacements) -> tuple["CubicHermiteSpline", float, float]:
    """(spline d(t) (3,) [m], first and last time [s]) of a time table: PCHIP slopes inside,
    zero slopes at the ends (see the module docstring)."""
    ts, D = np.asarray(times, float), np.asarray(displacements, float)
    # imported here: scipy.interpolate (with scipy.optimize) takes ~0.4 s to import, which every
    # freshly started FMU would pay although only tabled support motion needs it
    from scipy.interpolate import CubicHermiteSpline, PchipInterpolator
    slopes = PchipInterpolator(ts, D, axis=0).derivative()(ts)
    slopes[0] = slopes[-1] = 0.0
    return CubicHermiteSpline(ts, D, slopes, axis=0), float(ts[0]), float(ts[-1])


class Supports(ElementGroup):
    """Writes the support points' positions and velocities; holds the driven inputs."""

    name = "supports"

    def __init__(self, sets: list[SupportSet]) -> None:
        self.sets = sets
        n = len(sets)
        self.displacement = np.zeros((n, 3))     # d(t) of each set [m]
        self.velocity = np.zeros((n, 3))         # d'(t) [m/s]
        # driven: (d_0, v_0) per set and t_0 [s] of the last communication point
        self.driven_ref = (np.zeros((n, 3)), np.zeros((n, 3)), 0.0)
        self.points = np.concatenate([s.points for s in sets]) if n else np.zeros(0, np.int64)
        self.home = np.concatenate([s.home for s in sets]) if n else np.zeros((0, 3))
        self.set_of_point = np.concatenate([np.full(len(s.points), i) for i, s in enumerate(sets)]) \
            if n else np.zeros(0, np.int64)
        self._moving = any(s.motion != "fixed" for s in sets)
        self.tables = {i: table_spline(s.times, s.displacements) for i, s in enumerate(sets)
                       if s.motion == "table"}
        # harmonic: amplitude, angular frequency [rad/s] (0: still axis) and phase [rad] per set
        self.harmonics = {}
        for i, s in enumerate(sets):
            if s.motion == "harmonic":
                T = np.asarray(s.period, float)
                w = np.where(T > 0.0, 2.0 * np.pi / np.where(T > 0.0, T, 1.0), 0.0)
                a = np.where(T > 0.0, np.asarray(s.amplitude, float), 0.0)
                self.harmonics[i] = (a, w, np.radians(np.asarray(s.phase, float)))
        self._cache: tuple[np.ndarray, np.ndarray] | None = None
        # where the points go in ev.P / ev.V: a slice when they are consecutive (the usual
        # case), which writes without a fancy-index scatter
        pts = self.points
        consecutive = len(pts) > 0 and np.array_equal(pts, np.arange(pts[0], pts[0] + len(pts)))
        self.rows: slice | np.ndarray = slice(int(pts[0]), int(pts[0]) + len(pts)) if consecutive else pts

    def set_driven(self, i: int, position, velocity, t_ref: float) -> None:
        """Input of driven set i at time t_ref [s]: position [m] (absolute, or the offset from
        home where the set says so) and velocity [m/s]."""
        s = self.sets[i]
        d0, v0, _ = self.driven_ref
        d0, v0 = d0.copy(), v0.copy()
        d0[i] = np.asarray(position, float) - (0.0 if s.input_is_offset else s.home[0])
        v0[i] = velocity
        self.driven_ref = (d0, v0, float(t_ref))

    def update(self, t: float) -> None:
        """d(t) and d'(t) of every set into ``displacement`` and ``velocity``."""
        for i, s in enumerate(self.sets):
            if s.motion == "harmonic":
                a, w, phase = self.harmonics[i]
                ph = w * t + phase
                self.displacement[i] = a * np.sin(ph)
                self.velocity[i] = a * w * np.cos(ph)
            elif s.motion == "table":
                spline, t0, t1 = self.tables[i]
                tc = min(max(t, t0), t1)         # held at the ends (zero end slopes)
                self.displacement[i] = spline(tc)
                self.velocity[i] = spline(tc, 1) if t0 < t < t1 else 0.0
            elif s.motion == "driven":
                d0, v0, t0 = self.driven_ref
                self.displacement[i] = d0[i] + v0[i] * (t - t0)
                self.velocity[i] = v0[i]

    def points_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions [m] and velocities [m/s] (m, 3) of all support points at time t."""
        if self._cache is not None:
            return self._cache
        self.update(t)
        e = self.set_of_point
        out = self.home + self.displacement[e], self.velocity[e]
        if not self._moving:
            for a in out:
                a.setflags(write=False)     # shared by every later call
            self._cache = out
        return out

    def place_points(self, ev: Evaluation) -> None:
        P, V = self.points_at(ev.t)
        ev.P[self.rows], ev.V[self.rows] = P, V

    def jacobian_steps(self) -> list:
        return []           # fixed or driven points: no Jacobian blocks

    def discrete_state(self) -> dict[str, np.ndarray]:
        d0, v0, t0 = self.driven_ref
        return {"supports.d0": d0.copy(), "supports.v0": v0.copy(), "supports.t0": np.array(t0)}

    def set_discrete_state(self, state: dict[str, np.ndarray]) -> None:
        self.driven_ref = (state["supports.d0"].copy(), state["supports.v0"].copy(),
                           float(state["supports.t0"]))
