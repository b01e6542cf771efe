"""Base class of the wave theories: input shapes, direction, ramp, stretching and validity.

Frame: z up, origin at the still-water level (SWL), seabed at z = −depth. A wave travels in
the horizontal plane along ``direction`` = (cos β, sin β), β = ``direction_deg`` from +x
toward +y. The phase is θ = k (d·x) − ω t + φ0, so η(0, 0, 0) is the crest for φ0 = 0.

A subclass supplies two kernels working on flat (M,) arrays of the phase θ:
``_surface(θ) -> (η, ∂η/∂t)`` and ``_field(θ, z) -> (u, w, ∂u/∂t, ∂w/∂t, ∂u/∂z, ∂w/∂z)``
with u the horizontal velocity along ``direction`` and z ∈ [−depth, 0]. These are the reference;
a theory with a compiled kernel (``model.compiled.waves``, ``has_compiled``) gives its constants in
``kernel_constants()`` and runs it when :meth:`Wave.use_compiled` selected it.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from model import compiled as kernels
from model.errors import SceneError, WaveError
from model.waves.dispersion import wavenumber

Array = NDArray[np.float64]
Field = tuple[Array, Array, Array, Array, Array, Array]

#: Miche's breaking limit H/L <= MICHE · tanh(k h).
MICHE = 0.142
STRETCHINGS = ("wheeler", "clip")


def wheeler_heights(z: Array, eta: Array, eta_t: Array, h: float) -> tuple[Array, Array]:
    """Wheeler stretching: the height zs in [-h, 0] at which the still-water kinematics are taken
    for a point at z [m] under the surface eta [m] (rate eta_t [m/s]) in depth h, and its time
    rate. The mapped height moves with the surface; at the seabed and above eta it does not."""
    zs = np.minimum(h * (z + h) / (h + eta) - h, 0.0)
    wet = (z < eta) & (z > -h)
    return zs, np.where(wet, -(zs + h) / (h + eta) * eta_t, 0.0)


class StokesRangeWarning(UserWarning):
    """A wave is used outside the range where its (Stokes) theory is accurate."""


def finite_positive(path: str, value: float, error: type[SceneError] = WaveError) -> float:
    """``value`` as a float, or ``error(path, ...)`` if it is NaN, inf or <= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(path, value, "a finite number > 0") from None
    if not math.isfinite(v) or v <= 0.0:
        raise error(path, value, "a finite number > 0")
    return v


def finite_real(path: str, value: float, minimum: float | None = None) -> float:
    """``value`` as a float, or WaveError(path, ...) if it is not finite (or below ``minimum``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise WaveError(path, value, "a finite number") from None
    if not math.isfinite(v) or (minimum is not None and v < minimum):
        raise WaveError(path, value, "a finite number" + ("" if minimum is None else f" >= {minimum:g}"))
    return v


def check_stretching(value: str) -> str:
    if value not in STRETCHINGS:
        raise SceneError("wave.stretching", value, "one of 'wheeler', 'clip'")
    return value


# Overflow-free hyperbolic ratios for 0 <= a <= b (a = k(z+h), b = k h): all exponents <= 0,
# so a 3 m wave in 1000 m of water does not overflow cosh(k h).
def cosh_over_sinh(a: ArrayLike, b: float) -> Array:
    """cosh(a) / sinh(b) [-] for 0 <= a <= b."""
    a = np.asarray(a, float)
    return (np.exp(a - b) + np.exp(-a - b)) / -np.expm1(-2.0 * b)


def sinh_over_sinh(a: ArrayLike, b: float) -> Array:
    """sinh(a) / sinh(b) [-] for 0 <= a <= b."""
    a = np.asarray(a, float)
    return (np.exp(a - b) - np.exp(-a - b)) / -np.expm1(-2.0 * b)


class Wave(ABC):
    """A regular (monochromatic) progressive wave.

    Attributes: ``height`` H [m], ``period`` T [s], ``omega`` ω [rad/s], ``k`` [rad/m],
    ``wavelength`` L [m], ``direction`` unit (2,) vector, ``depth`` h [m], ``gravity`` [m/s²],
    ``ramp_time`` [s], ``phase`` φ0 [rad], ``stretching`` ("wheeler" | "clip").
    """

    theory: str = ""
    #: whether the theory has a compiled kernel (``model.compiled.waves``)
    has_compiled = False
    #: whether it runs it: set from ``solver.backend`` by the fluid environment (:meth:`use_compiled`)
    compiled = False

    def __init__(self, height: float, period: float, direction_deg: float, depth: float,
                 gravity: float = 9.81, ramp_time: float = 0.0, phase_deg: float = 0.0,
                 stretching: str = "wheeler") -> None:
        self.height = finite_positive("wave.height", height)
        self.period = finite_positive("wave.period", period)
        self.depth = finite_positive("env.depth", depth)
        self.gravity = finite_positive("env.gravity", gravity)
        self.ramp_time = finite_real("wave.ramp_time", ramp_time, minimum=0.0)
        beta = math.radians(finite_real("wave.direction_deg", direction_deg))
        self.direction = np.array([math.cos(beta), math.sin(beta)])
        self.phase = math.radians(finite_real("wave.phase_deg", phase_deg))
        self.stretching = check_stretching(stretching)
        self.omega = 2.0 * math.pi / self.period
        self.k = float(wavenumber(self.period, self.depth, self.gravity))
        self.wavelength = 2.0 * math.pi / self.k
        self.check()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(H={self.height:g} m, T={self.period:g} s, "
                f"L={self.wavelength:.6g} m, h={self.depth:g} m)")

    # ---------------------------------------------------------------- validity
    def check(self) -> None:
        """Raise :class:`WaveError` if the wave is steeper than Miche's breaking limit
        H/L <= 0.142·tanh(k h). Subclasses add their own range checks (warnings)."""
        limit = MICHE * math.tanh(self.k * self.depth)
        ratio = self.height / self.wavelength
        if ratio > limit:
            raise WaveError(
                "wave.height", self.height,
                f"H/L <= 0.142·tanh(kh) = {limit:.4g} i.e. H <= {limit * self.wavelength:.4g} m "
                f"for this period and depth",
                detail=f"H/L = {ratio:.4g} is {ratio / limit:.3g} times the breaking limit")

    # ---------------------------------------------------------------- kernels
    def use_compiled(self, on: bool) -> None:
        """Select the compiled kernel (True, where the theory has one) or the numpy reference."""
        self.compiled = bool(on) and self.has_compiled
        if self.compiled:
            if kernels.waves is None:
                kernels.require()
            self._constants = tuple(float(v) for v in self.kernel_constants())
            # the parameters of model.compiled.waves.regular (regular theories), packed once
            self._kernel_wave = None if not self._constants else np.array(
                [self.k, self.omega, *self.direction, self.phase, self.depth, self.ramp_time,
                 *self._constants], float)
            # the fluid call of an evaluation (``fluid_kinematics``) in one kernel call
            self._fluid_kernel = None if self._kernel_wave is None else \
                kernels.waves.RegularWave(self._kernel_wave, self.stretching == "wheeler")

    def kernel_parameters(self) -> tuple[str, np.ndarray, bool] | None:
        """For kernels that take the fluid themselves (``model.compiled.explicit``), on the
        compiled backend: ("regular", the 14 parameters of ``model.compiled.waves.regular``,
        Wheeler stretching or not) (an irregular sea: ``IrregularWave``'s); None on the numpy
        backend or for a theory without a compiled kernel."""
        if not self.compiled or self._kernel_wave is None:
            return None
        return "regular", self._kernel_wave, self.stretching == "wheeler"

    def kernel_constants(self) -> tuple[float, ...]:
        """(e1, e1t, e2, e2t, a1, a2, f2) of ``model.compiled.waves.regular``: the unramped
        η = e1 cos θ + e2 cos 2θ [m], ∂η/∂t = e1t sin θ + e2t sin 2θ [m/s], the velocity scales
        a1, a2 [m/s] of the two orders and the second order's depth factor f2 [-]."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled kernel")

    @abstractmethod
    def _surface(self, theta: Array) -> tuple[Array, Array]:
        """(η [m], ∂η/∂t [m/s]) of the unramped wave at phases θ, shape (M,)."""

    @abstractmethod
    def _field(self, theta: Array, z: Array) -> Field:
        """(u, w [m/s], ∂u/∂t, ∂w/∂t [m/s²], ∂u/∂z, ∂w/∂z [1/s]) of the unramped wave at
        phases θ and heights z ∈ [−h, 0], all shape (M,); u is along ``direction``."""

    # ---------------------------------------------------------------- helpers
    def ramp(self, t: ArrayLike) -> tuple[Array, Array]:
        """(r, dr/dt [1/s]) with r = ½(1 − cos(π t / ramp_time)) for 0 < t < ramp_time,
        0 for t <= 0 and 1 afterwards; r = 1 everywhere when ramp_time = 0."""
        t = np.asarray(t, float)
        if self.ramp_time == 0.0:
            return np.ones_like(t), np.zeros_like(t)
        s = np.clip(t / self.ramp_time, 0.0, 1.0)
        r = 0.5 * (1.0 - np.cos(np.pi * s))
        inside = (t > 0.0) & (t < self.ramp_time)
        dr = np.where(inside, 0.5 * np.pi / self.ramp_time * np.sin(np.pi * s), 0.0)
        return r, dr

    def _theta(self, x: Array, y: Array, t: ArrayLike) -> Array:
        return self.k * (self.direction[0] * x + self.direction[1] * y) - self.omega * t + self.phase

    # ---------------------------------------------------------------- public API
    def elevation(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        """Free-surface elevation η [m] above the SWL at horizontal position (x, y) [m] and
        time t [s], ramp included. ``x``, ``y``, ``t`` broadcast; the result has the broadcast
        shape (0-d array for scalars)."""
        if self.compiled:
            return self.compiled_elevation(x, y, t)
        x, y, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(t, float))
        eta, _ = self._surface(self._theta(x, y, t).ravel())
        return self.ramp(t)[0] * eta.reshape(x.shape)

    def compiled_elevation(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        """``elevation`` by the compiled kernel (the theory must have one)."""
        x, y, t = np.asarray(x, float), np.asarray(y, float), np.asarray(t, float)
        if x.ndim == 1 and y.shape == x.shape and t.ndim == 0:     # points at one time: no copies
            shape, t = x.shape, t.reshape(1)
        else:
            x, y, t = np.broadcast_arrays(x, y, t)
            shape, x, y, t = x.shape, x.reshape(-1), y.reshape(-1), t.reshape(-1)
        out = np.empty(x.size)
        self.surface_kernel(x, y, t, out)
        return out.reshape(shape)

    def surface_kernel(self, x: Array, y: Array, t: Array, out: Array) -> None:
        """The compiled elevation at 1-D x, y [m], t [s] ((M,) or (1,)) into ``out`` (M,)."""
        e1, _, e2 = self._constants[:3]
        kernels.waves.regular_surface(x, y, t, self.k, self.omega, self.direction[0],
                                      self.direction[1], self.phase, self.ramp_time, e1, e2, out)

    def kinematics(self, points: ArrayLike, t: float, stretching: str | None = None) -> tuple[Array, Array]:
        """Fluid particle velocity [m/s] and local acceleration ∂u/∂t [m/s²] at ``points`` [m].

        Shapes: ``points`` (3,) or (N, 3) -> two arrays of that same shape (x, y, z components).
        The acceleration is the local (Eulerian) derivative at a fixed point, the one Morison
        loads on slender bodies commonly use; it is the exact time derivative of the returned
        velocity, ramp and stretching included (r·∂u/∂t + r'·u).

        ``stretching`` (default: the wave's): "wheeler" maps z ∈ [−h, η] linearly onto
        z' ∈ [−h, 0] (z' = h (z + h)/(h + η) − h) and evaluates the linear-theory profile at z';
        "clip" evaluates at min(z, 0). Points above the instantaneous surface get the surface
        values (whether a point is wet is the caller's decision: compare z with η); points
        below the seabed get the seabed values.
        """
        mode = self.stretching if stretching is None else check_stretching(stretching)
        p = np.asarray(points, float)
        if p.shape == (3,):
            v, a = self._kinematics(p[None, :], float(t), mode)
            return v[0], a[0]
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must have shape (3,) or (N, 3), got {p.shape}")
        if self.compiled:
            return self._compiled_kinematics(np.ascontiguousarray(p), float(t), mode, None)[:2]
        return self._kinematics(p, float(t), mode)

    def fluid_kinematics(self, points: Array, t: float, current: Array,
                         want_elevation: bool = False) -> tuple[Array, Array, Array | None]:
        """Fluid velocity, current + wave [m/s], and local acceleration [m/s²] (M,3) at
        ``points`` (M,3) [m], C-contiguous float64, in the wave's own stretching; ``current`` is
        the (3,) velocity of a uniform current or the (M,3) one at the points (added to in place
        and returned). Third: the ramped surface elevation η [m] above each point (M,) when
        ``want_elevation`` (free in the compiled kernel), else None."""
        if self.compiled:
            if self._fluid_kernel is not None:      # a regular wave: outputs made by the kernel
                return self._fluid_kernel.fluid(points, t, current)
            return self._compiled_kinematics(points, float(t), self.stretching, current)
        t = float(t)
        vel, acc = self._kinematics(points, t, self.stretching)
        if current.ndim == 1:
            vel += current
        else:
            current += vel
            vel = current
        eta = self.elevation(points[:, 0], points[:, 1], t) if want_elevation else None
        return vel, acc, eta

    def _compiled_kinematics(self, p: Array, t: float, mode: str,
                             current: Array | None) -> tuple[Array, Array, Array]:
        """The compiled kernel on (M,3) contiguous points: (velocity, acceleration, η)."""
        m = p.shape[0]
        acc, eta = np.empty((m, 3)), np.empty(m)
        if current is None or current.ndim == 1:
            vel = np.empty((m, 3))
            cx, cy = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))
            add = False
        else:
            vel, cx, cy, add = current, 0.0, 0.0, True
        self.kinematics_kernel(p, t, mode == "wheeler", add, cx, cy, vel, acc, eta)
        return vel, acc, eta

    def kinematics_kernel(self, p: Array, t: float, wheeler: bool, add: bool, cx: float, cy: float,
                          vel: Array, acc: Array, eta: Array) -> None:
        """The compiled kinematics (``model.compiled.waves.regular``, its arguments) into the
        output arrays."""
        kernels.waves.regular(p, t, self._kernel_wave, wheeler, add, cx, cy, vel, acc, eta)

    def _kinematics(self, p: Array, t: float, mode: str) -> tuple[Array, Array]:
        """Kernel on (N, 3) points and a scalar time."""
        h = self.depth
        theta = self._theta(p[:, 0], p[:, 1], t)
        r, dr = (float(v) for v in self.ramp(t))
        z = np.maximum(p[:, 2], -h)
        if mode == "wheeler":
            eta0, eta0_t = self._surface(theta)
            zs, dzs_dt = wheeler_heights(z, r * eta0, dr * eta0 + r * eta0_t, h)
        else:
            zs = np.minimum(z, 0.0)
            dzs_dt = np.zeros_like(zs)
        u, w, u_t, w_t, u_z, w_z = self._field(theta, zs)
        du = r * (u_t + u_z * dzs_dt) + dr * u
        dw = r * (w_t + w_z * dzs_dt) + dr * w
        dx, dy = self.direction
        vel = np.column_stack((r * u * dx, r * u * dy, r * w))
        acc = np.column_stack((du * dx, du * dy, dw))
        return vel, acc
