"""The fluid a structure sits in: water properties, current and waves of a scene.

One base class for every scene kind (longline, net), so the fluid kinematics the forces see
are the same code: ``fluid(points, t)`` gives the velocity and acceleration of the water at
points, ``set_current`` changes the current (an FMI input), and ``steady()`` switches the waves
off for the static solve (equilibrium under the current alone). ``solver.backend`` selects the
compiled kernels (``model.compiled.waves``) or the numpy reference for the waves and the current.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from model.current import Current
from model.waves import IrregularWave, wave_from_spec


class FluidEnvironment:
    """Mixin of the systems: sets ``rho``, ``g``, ``depth``, ``wave``, ``current``."""

    def _init_fluid(self, scene) -> None:
        env, w = scene.environment, scene.wave
        self.rho, self.g, self.depth = env.density, env.gravity, env.depth   # [kg/m3], [m/s2], [m]
        self.wave = wave_from_spec(w, env.depth, env.gravity)
        self._compiled_fluid = scene.solver.backend == "compiled"
        self.wave.use_compiled(self._compiled_fluid)
        self._has_waves = w.theory != "none"
        #: ``wave.reuse_phase`` as a distance [m]: an f at the time of the kept kinematics reuses
        #: them while no point has moved farther (each component's phase moves by at most
        #: reuse_phase then); 0: the sea at every f. The one-kernel f keeps its own (``LineRhs``).
        #: Irregular seas only: there the bound is the shortest component's and the energetic
        #: ones move k_peak / k_max as much, and their sums are most of f; a regular wave's
        #: kinematics are cheap and its one component takes the whole bound (measured:
        #: benchmarks/README.md), so it is evaluated at every f.
        self.reuse_distance = w.reuse_phase / self.wave.k_max \
            if isinstance(self.wave, IrregularWave) and w.reuse_phase > 0 else 0.0
        self._kept_fluid: tuple | None = None     # (t, points, current, u, a, eta) of the last sea
        #: f evaluations that evaluated the sea's kinematics, and that reused them
        self.n_kinematics = self.n_reused = 0
        self.set_current(scene.current.speed, scene.current.direction)

    def set_current(self, speed: float, direction_deg: float) -> None:
        """Current speed [m/s] and direction [deg from +x toward +y] (a depth table is the
        current: it does not use them)."""
        c = self.scene.current
        self.current = Current(speed, direction_deg, profile=c.profile, exponent=c.exponent,
                               depth=self.depth, table=c.table)
        self._uniform_current = None
        self.forget_kinematics()
        if self.current.profile == "uniform":      # a constant: no per-point evaluation
            d = self.current.direction
            self._uniform_current = np.array([speed * d[0], speed * d[1], 0.0])

    def elevation(self, t: float, x: float = 0.0, y: float = 0.0) -> float:
        """Free-surface elevation [m] of the wave at (x, y) [m] and time t [s] (the waves even
        inside ``steady()``: the sea state, not what the static solve sees)."""
        if self.scene.wave.theory == "none":     # an output of every step: no wave machinery
            return 0.0
        return float(self.wave.elevation(x, y, t))

    def fluid(self, points: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Fluid velocity [m/s] and acceleration [m/s2] (N,3) at points (N,3): current + waves."""
        u, a = self._fluid(points, t)
        return u, (np.zeros_like(u) if a is None else a)

    def _fluid(self, points: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """As ``fluid``; the acceleration is None without waves. ``points`` C-contiguous."""
        u, a, _ = self.fluid_and_elevation(points, t, False)
        return u, a

    def fluid_and_elevation(self, points: np.ndarray, t: float, want_elevation: bool = True
                            ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Fluid velocity [m/s] and acceleration [m/s2] (N,3) at points (N,3) (C-contiguous
        float64) and, when ``want_elevation``, the surface elevation eta [m] (N,) above them
        (0 in still water and inside ``steady()``; one kernel call gives all three); the
        acceleration is None without waves, eta None when not wanted."""
        points = np.ascontiguousarray(points, dtype=float)
        if self._uniform_current is not None:
            cur = self._uniform_current
        else:
            cur = self.current.velocity(points, compiled=self._compiled_fluid)
        if not self._has_waves:
            if cur.ndim == 1:
                u = np.empty((len(points), 3))
                u[:] = cur
                cur = u
            return cur, None, (np.zeros(len(points)) if want_elevation else None)
        if self.reuse_distance <= 0:
            self.n_kinematics += 1
            return self.wave.fluid_kinematics(points, t, cur, want_elevation)
        # kept: the sea with a uniform current (the kernel's sum), or the sea alone, to which a
        # sheared current at the points (they move) is added at every call
        uniform = cur is self._uniform_current
        kept = self._kept_fluid
        if kept is not None and kept[0] == t and kept[1].shape == points.shape \
                and kept[2] is (cur if uniform else None) and (kept[5] is not None or not want_elevation) \
                and np.max(np.sum((points - kept[1]) ** 2, axis=1)) <= self.reuse_distance ** 2:
            self.n_reused += 1          # copies: a caller may not change what the next one gets
            u, a, eta = kept[3].copy(), kept[4].copy(), None if not want_elevation else kept[5].copy()
            return (u if uniform else u + cur), a, eta
        self.n_kinematics += 1
        u, a, eta = self.wave.fluid_kinematics(points, t, cur if uniform else np.zeros(3), want_elevation)
        self._kept_fluid = (t, points.copy(), cur if uniform else None, u.copy(), a.copy(),
                            None if eta is None else eta.copy())
        return (u if uniform else u + cur), a, eta

    def forget_kinematics(self) -> None:
        """Drop the kept kinematics (``reuse_distance``): the next f evaluates the sea."""
        self._kept_fluid = None

    @contextmanager
    def steady(self):
        """Within the block, the environment is the steady current alone (no waves)."""
        saved = self._has_waves
        self._has_waves = False
        try:
            yield self
        finally:
            self._has_waves = saved
