"""Steady current: uniform, with a power-law depth profile, or a depth table.

Frame: z up, origin at the still-water level (SWL), seabed at z = −depth. The current flows
horizontally in direction ``direction_deg`` measured from +x toward +y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from model import compiled as kernels
from model.errors import SceneError

PROFILES = ("uniform", "power", "table")


def _number(path: str, value: object, accepted: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SceneError(path, value, accepted) from None
    if not math.isfinite(v):
        raise SceneError(path, value, accepted)
    return v


def check_table(table: tuple, depth: float | None, path: str = "current.table") -> None:
    """Refuse a depth table whose z is not strictly monotonic, or lies outside [−depth, 0]
    (``depth`` None: only above 0), or a row with a negative or non-finite number; rows are
    (z [m], speed [m/s], direction [deg]), labelled 1-based (``current.table[2][1]`` is the z of
    the second row)."""
    if len(table) < 2:
        raise SceneError(path, list(table), "at least 2 rows [z [m], speed [m/s], direction [deg]]")
    lo = -math.inf if depth is None else -float(depth)
    rng = f"in [{lo:g}, 0] m" if depth is not None else "<= 0 m"
    for i, row in enumerate(table):
        if len(row) != 3:
            raise SceneError(f"{path}[{i + 1}]", list(row), "a row [z [m], speed [m/s], direction [deg]]")
        z, u, d = (_number(f"{path}[{i + 1}][{j + 1}]", v, "a finite number") for j, v in enumerate(row))
        if not lo <= z <= 0.0:
            raise SceneError(f"{path}[{i + 1}][1]", z, f"a height z {rng} (seabed to still-water level)",
                             cross_field=True)
        if u < 0.0:
            raise SceneError(f"{path}[{i + 1}][2]", u, "a speed >= 0 [m/s]",
                             detail="give the direction in the third column instead of a sign")
    dz = np.diff([float(r[0]) for r in table])
    sign = 1.0 if dz[0] > 0.0 else -1.0
    bad = np.flatnonzero(sign * dz <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise SceneError(f"{path}[{i + 1}][1]", float(table[i][0]),
                         f"z strictly increasing or strictly decreasing down the rows (row {i} has "
                         f"z = {float(table[i - 1][0]):g} m)")


@dataclass(frozen=True)
class Current:
    """A steady horizontal current.

    ``speed`` U [m/s] (at the surface for the power profile), ``direction_deg`` [deg],
    ``profile`` "uniform" (U at every depth) or "power": u(z) = U ((z + h)/h)^(1/α) with
    ``exponent`` α (7: the 1/7 law), zero at the seabed; the power profile needs ``depth``
    h [m]. Above the SWL the surface speed applies, below the seabed zero (power) or U.
    "table": ``table`` rows (z [m], speed [m/s], direction [deg]); speed and direction are
    interpolated linearly in z and the end rows held beyond; ``speed`` and ``direction_deg`` are
    not used.
    """

    speed: float
    direction_deg: float = 0.0
    profile: str = "uniform"
    exponent: float = 7.0
    depth: float | None = None
    table: tuple = ()

    def __post_init__(self) -> None:
        speed = _number("current.speed", self.speed, "a finite number >= 0 [m/s]")
        if speed < 0.0:
            raise SceneError("current.speed", self.speed, "a finite number >= 0 [m/s]",
                             detail="give the direction with direction_deg instead of a sign")
        _number("current.direction_deg", self.direction_deg, "a finite number [deg]")
        if self.profile not in PROFILES:
            raise SceneError("current.profile", self.profile, "one of 'uniform', 'power', 'table'")
        if _number("current.exponent", self.exponent, "a finite number > 0") <= 0.0:
            raise SceneError("current.exponent", self.exponent, "a finite number > 0")
        if self.profile == "power" or self.depth is not None:
            if self.depth is None or _number("env.depth", self.depth, "a finite number > 0 [m]") <= 0.0:
                raise SceneError("env.depth", self.depth, "a finite number > 0 [m]",
                                 detail="the power-law current profile needs the water depth")
        if self.profile == "table":
            check_table(self.table, self.depth)
            rows = sorted((float(z), float(u), float(d)) for z, u, d in self.table)
            object.__setattr__(self, "_rows", np.array(rows))
            # the compiled kernel's columns: z [m], speed [m/s], direction [rad]
            object.__setattr__(self, "_table_columns", tuple(np.ascontiguousarray(c) for c in (
                self._rows[:, 0], self._rows[:, 1], np.radians(self._rows[:, 2]))))

    @property
    def direction(self) -> NDArray[np.float64]:
        """Unit horizontal (2,) vector of the flow direction."""
        b = math.radians(float(self.direction_deg))
        return np.array([math.cos(b), math.sin(b)])

    def speed_at(self, z: ArrayLike) -> NDArray[np.float64]:
        """Current speed [m/s] at heights z [m] (any shape -> same shape)."""
        z = np.asarray(z, float)
        if self.profile == "table":
            r = self._rows
            return np.interp(z, r[:, 0], r[:, 1])
        U = float(self.speed)
        if self.profile == "uniform":
            return np.full(z.shape, U)
        h = float(self.depth)  # type: ignore[arg-type]
        s = np.clip((z + h) / h, 0.0, 1.0)
        return U * s ** (1.0 / float(self.exponent))

    def velocity(self, points: ArrayLike, compiled: bool = False) -> NDArray[np.float64]:
        """Current velocity [m/s] at ``points`` [m]: shape (3,) or (N, 3) -> the same shape,
        the vertical component is zero. ``compiled``: the kernels of ``model.compiled.waves``
        for the power and table profiles (else the numpy reference)."""
        p = np.asarray(points, float)
        if p.shape[-1:] != (3,) or p.ndim not in (1, 2):
            raise ValueError(f"points must have shape (3,) or (N, 3), got {p.shape}")
        if compiled and self.profile != "uniform":
            return self._velocity_compiled(p)
        s = self.speed_at(p[..., 2])
        if self.profile == "table":
            b = np.radians(np.interp(p[..., 2], self._rows[:, 0], self._rows[:, 2]))
            return np.stack((s * np.cos(b), s * np.sin(b), np.zeros_like(s)), axis=-1)
        d = self.direction
        return np.stack((s * d[0], s * d[1], np.zeros_like(s)), axis=-1)

    def _velocity_compiled(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """``velocity`` by the compiled kernels (power and table profiles)."""
        if kernels.waves is None:
            kernels.require()
        pts = np.ascontiguousarray(p.reshape(-1, 3))
        out = np.empty(pts.shape)
        if self.profile == "table":
            kernels.waves.current_table(pts, *self._table_columns, out)
        else:
            d = self.direction
            kernels.waves.current_power(pts, float(self.speed), float(d[0]), float(d[1]),
                                        float(self.depth), 1.0 / float(self.exponent), out)
        return out.reshape(p.shape)
