"""Linear superposition of Airy components: the kernel of the irregular theories.

A sea is N components j with amplitude a_j [m], angular frequency ω_j [rad/s], their own
wavenumber k_j from the linear dispersion relation, heading β_j and phase φ_j:

    η = Σ a_j cos θ_j,   θ_j = k_j (cos β_j x + sin β_j y) − ω_j t + φ_j,

and each component's velocity is the Airy one (``model.waves.airy``). Wheeler stretching maps
z ∈ [−h, η] onto [−h, 0] with the total η, and the ramp multiplies the whole sea, as for the
regular theories. The sum is evaluated directly, vectorised over points × components (the
cost against a space-time grid is measured in ``benchmarks/irregular_waves.py``). The compiled
kernel (``model.compiled.waves.irregular``, selected by :meth:`Wave.use_compiled`) takes each
component's sin/cos once per point. ``precision`` (the scene's ``wave.precision``) is the
kinematics sums' on both backends: "double" (the default) or "single" (float32 sums on phases
reduced in double: within ~1e-6 of the largest term, and faster: the speed in
``benchmarks/results/wave_kernels.md``, what it does to a storm's tensions in
``storm_tolerance.md``).
The elevation (``wave.elevation``) is always summed in double.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from model import compiled as kernels
from model.errors import SceneError, WaveError
from model.scene.schema import WAVE_PRECISIONS
from model.waves.base import (Array, Field, Wave, check_stretching, finite_positive, finite_real,
                              wheeler_heights)
from model.waves.dispersion import wavenumber

#: Above this k h a component's exp(−k(z + 2h)) term, at most e^{−kh} of its surface value (at the
#: seabed), is below double round-off: dropped.
DEEP_KH = 36.0
#: Precisions of the kinematics sums (``wave.precision``): "single" evaluates cos, sin, exp and
#: the sums over the components in float32 on phases reduced in float64 (relative error ~1e-6 of
#: the largest term; numpy's float32 functions and the compiled kernel's float lanes are cheaper),
#: "double" in float64.
PRECISIONS = dict(zip(WAVE_PRECISIONS, (np.float64, np.float32)))
#: the compiled kernel sums components in groups of eight (its single-precision lanes): zero
#: components pad a sea to a multiple of this
PAD = 8
TWO_PI = 2.0 * math.pi


class IrregularWave(Wave):
    """A sum of linear components; subclasses build them (spectrum, measured record).

    Attributes as a regular wave, for the sea's peak: ``height`` = Hs [m] (4√m0 of the components
    when not given), ``period`` = Tp [s], ``omega``, ``k``, ``wavelength`` of the peak,
    ``direction`` the mean heading; and the components ``amplitudes``, ``omegas``, ``wavenumbers``,
    ``headings`` [rad], ``phases`` [rad], all (N,). ``precision`` ("double" | "single", see
    :data:`PRECISIONS`) is the kinematics sums' on both backends (the elevation is always summed
    in double); it may be changed after construction.
    """

    theory = "components"
    has_compiled = True

    def __init__(self, amplitudes: ArrayLike, omegas: ArrayLike, headings_rad: ArrayLike,
                 phases_rad: ArrayLike, depth: float, gravity: float = 9.81, ramp_time: float = 0.0,
                 direction_deg: float = 0.0, stretching: str = "wheeler",
                 Hs: float | None = None, Tp: float | None = None, precision: str = "double") -> None:
        self.precision = precision
        self.depth = finite_positive("env.depth", depth)
        self.gravity = finite_positive("env.gravity", gravity)
        self.ramp_time = finite_real("wave.ramp_time", ramp_time, minimum=0.0)
        beta = math.radians(finite_real("wave.direction", direction_deg))
        self.direction = np.array([math.cos(beta), math.sin(beta)])
        self.phase = 0.0
        self.stretching = check_stretching(stretching)
        a, w, b, p = (np.asarray(v, float).ravel() for v in (amplitudes, omegas, headings_rad, phases_rad))
        if not (a.shape == w.shape == b.shape == p.shape) or a.size == 0:
            raise ValueError("amplitudes, omegas, headings and phases must be non-empty and of one length")
        order = np.argsort(w)              # by frequency: the shallow-water (small kh) ones first
        self.amplitudes, self.omegas, self.headings, self.phases = a[order], w[order], b[order], p[order]
        self.wavenumbers = np.asarray(wavenumber(2.0 * math.pi / self.omegas, self.depth, self.gravity),
                                      float).reshape(-1)
        m0 = 0.5 * float(np.sum(self.amplitudes**2))
        self.height = 4.0 * math.sqrt(m0) if Hs is None else float(Hs)
        j_peak = int(np.argmax(self.amplitudes))
        self.period = 2.0 * math.pi / self.omegas[j_peak] if Tp is None else float(Tp)
        self.omega = 2.0 * math.pi / self.period
        self.k = float(wavenumber(self.period, self.depth, self.gravity))
        self.wavelength = 2.0 * math.pi / self.k
        self._prepare()
        self.check()

    def _prepare(self) -> None:
        """Per-component constants of the kernel, folded once."""
        k, w, a, h = self.wavenumbers, self.omegas, self.amplitudes, self.depth
        kh = k * h
        den = -np.expm1(-2.0 * kh)          # 1 − e^{−2kh}: cosh(k(z+h))/sinh(kh) = (e^{kz} + e^{−k(z+2h)})/den
        self._kx = k * np.cos(self.headings)
        self._ky = k * np.sin(self.headings)
        self._k2 = np.vstack((self._kx, self._ky))            # (2, N): θ = (x, y) @ _k2 + ...
        self._n_shallow = int(np.sum(kh < DEEP_KH))   # sorted by ω, so these are the first ones
        aw = a * w / den
        dx, dy = np.cos(self.headings), np.sin(self.headings)
        # columns of the four matrix products of _field_at (see there)
        self._coef_cc = np.column_stack((aw * dx, aw * dy))                    # ch·cos
        self._coef_sc = np.column_stack((aw * k * dx, aw * k * dy, -aw * w))   # sh·cos
        self._coef_cs = np.column_stack((aw * w * dx, aw * w * dy, aw * k))    # ch·sin
        self._coef_ss = aw                                                      # sh·sin
        self._aw_surface = a * w
        # rows of the compiled kernel (``model.compiled.waves.irregular``)
        e2h = np.where(kh < DEEP_KH, np.exp(-2.0 * kh), 0.0)
        rows = np.vstack((self._kx, self._ky, self.phases, w, k, a, self._aw_surface, e2h,
                          self._coef_cc.T, self._coef_ss[None, :], self._coef_sc.T, self._coef_cs.T))
        # a count divisible by PAD (the kernel takes eight at a time): zero components pad it
        self._components = np.ascontiguousarray(np.pad(rows, ((0, 0), (0, -rows.shape[1] % PAD))))
        # the single-precision sums' float rows: a, a ω, k, e^{−2kh} and the nine field rows
        self._single_rows = np.ascontiguousarray(self._components[[5, 6, 4, 7] + list(range(8, 17))],
                                                 np.float32)
        self._cast = {name: {key: np.ascontiguousarray(v, dtype) for key, v in (
            ("cc", self._coef_cc), ("sc", self._coef_sc), ("cs", self._coef_cs), ("ss", self._coef_ss),
            ("a", a), ("aw", self._aw_surface), ("k", k))} for name, dtype in PRECISIONS.items()}

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(Hs={self.height:.4g} m, Tp={self.period:.4g} s, "
                f"{self.amplitudes.size} components, h={self.depth:g} m)")

    def check(self) -> None:
        """Components are valid by construction; subclasses check their sea-state parameters."""

    @property
    def k_max(self) -> float:
        """The largest component wavenumber [rad/m] (a displacement d moves every phase by at
        most k_max d: ``wave.reuse_phase``)."""
        return float(self.wavenumbers.max())

    @property
    def m0(self) -> float:
        """Variance of the elevation Σ a_j²/2 [m²]."""
        return 0.5 * float(np.sum(self.amplitudes**2))

    @property
    def precision(self) -> str:
        """"double" or "single": the kinematics sums' precision (:data:`PRECISIONS`)."""
        return self._precision

    @precision.setter
    def precision(self, value: str) -> None:
        if value not in PRECISIONS:
            raise SceneError("wave.precision", value, "one of " + ", ".join(repr(p) for p in PRECISIONS))
        self._precision = value

    def kernel_constants(self) -> tuple[float, ...]:
        """The compiled kernel takes the component rows built by ``_prepare``: no scalars."""
        return ()

    # the regular kernels do not apply: the sea is evaluated per point below
    def _surface(self, theta: Array) -> tuple[Array, Array]:
        raise NotImplementedError("an irregular sea has no single phase")

    def _field(self, theta: Array, z: Array) -> Field:
        raise NotImplementedError("an irregular sea has no single phase")

    def _phases(self, x: Array, y: Array, t: float | Array) -> Array:
        """θ (M, N) of every component at the points (M,) and time(s) t (scalar or (M,))."""
        t = np.asarray(t, float)
        wt = self.omegas * t if t.ndim == 0 else np.multiply.outer(t, self.omegas)
        return np.multiply.outer(x, self._kx) + np.multiply.outer(y, self._ky) - wt + self.phases

    def elevation(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        """Free-surface elevation η [m] at (x, y) [m] and time t [s], ramp included; the inputs
        broadcast and the result has their broadcast shape."""
        if self.compiled:
            return self.compiled_elevation(x, y, t)
        x, y, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(t, float))
        out = np.empty(x.size)
        xf, yf, tf = x.ravel(), y.ravel(), t.ravel()
        chunk = max(1, 2_000_000 // self.amplitudes.size)     # bounded memory for long records
        for i in range(0, x.size, chunk):
            s = slice(i, i + chunk)
            out[s] = np.cos(self._phases(xf[s], yf[s], tf[s])) @ self.amplitudes
        return self.ramp(t)[0] * out.reshape(x.shape)

    def _kinematics(self, p: Array, t: float, mode: str) -> tuple[Array, Array]:
        h = self.depth
        co = self._cast[self.precision]
        # θ = k·x + (φ − ω t), reduced to [−π, π] in float64 (in place: the (M, N) passes dominate)
        b = self.phases - self.omegas * t
        b -= TWO_PI * np.rint(b * (1.0 / TWO_PI))
        theta = p[:, :2] @ self._k2
        theta += b
        q = theta * (1.0 / TWO_PI)
        np.rint(q, out=q)
        q *= TWO_PI
        theta -= q
        theta = theta.astype(PRECISIONS[self.precision], copy=False)
        c, s = np.cos(theta), np.sin(theta)
        r, dr = (float(v) for v in self.ramp(t))
        z = np.maximum(p[:, 2], -h)
        if mode == "wheeler":
            eta0 = (c @ co["a"]).astype(float)
            eta0_t = (s @ co["aw"]).astype(float)
            zs, dzs_dt = wheeler_heights(z, r * eta0, dr * eta0 + r * eta0_t, h)
        else:
            zs = np.minimum(z, 0.0)
            dzs_dt = np.zeros_like(zs)
        vel0, acc0, vz0 = self._field_at(c, s, zs, co)
        acc = r * (acc0 + vz0 * dzs_dt[:, None]) + dr * vel0
        return r * vel0, acc

    def surface_kernel(self, x: Array, y: Array, t: Array, out: Array) -> None:
        kernels.waves.irregular_surface(x, y, t, self._components, self.ramp_time, out)

    def kernel_parameters(self) -> tuple[str, Any, bool] | None:
        """("irregular", the (17, N) components of ``model.compiled.waves.irregular``, Wheeler
        stretching or not), or in single precision ("irregular_single", (those components, the
        (13, N) float32 rows), ...), on the compiled backend; else None (see
        ``Wave.kernel_parameters``)."""
        if not self.compiled:
            return None
        wheeler = self.stretching == "wheeler"
        if self.precision == "single":
            return "irregular_single", (self._components, self._single_rows), wheeler
        return "irregular", self._components, wheeler

    def kinematics_kernel(self, p: Array, t: float, wheeler: bool, add: bool, cx: float, cy: float,
                          vel: Array, acc: Array, eta: Array) -> None:
        kernels.waves.irregular(p, t, self._components, self.depth, self.ramp_time, wheeler, add,
                                cx, cy, vel, acc, eta, np.empty((3, self._components.shape[1])),
                                self._single_rows if self.precision == "single" else None)

    def _field_at(self, c: Array, s: Array, zs: Array, co: dict) -> tuple[Array, Array, Array]:
        """Unramped velocity, ∂/∂t and ∂/∂z of it, each (M, 3) float64, from cos θ, sin θ (M, N)
        and the (stretched) heights zs (M,) in [−h, 0]; ``co`` the constants in the kernel's dtype."""
        k, h, ns = co["k"], self.depth, self._n_shallow
        dtype = k.dtype
        e1 = np.exp(np.multiply.outer(zs.astype(dtype), k))                 # e^{k z}
        ch, sh = e1, e1.copy()
        if ns:
            e2 = np.exp(-np.multiply.outer((zs + 2.0 * h).astype(dtype), k[:ns]))   # e^{−k(z+2h)}
            ch[:, :ns] += e2
            sh[:, :ns] -= e2
        cc, ss, cs, sc = ch * c, sh * s, ch * s, sh * c
        m = len(zs)
        vel, acc, vz = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
        vel[:, :2] = cc @ co["cc"]
        vel[:, 2] = ss @ co["ss"]
        t_sc = sc @ co["sc"]                                # (u_z dx, u_z dy, w_t)
        t_cs = cs @ co["cs"]                                # (u_t dx, u_t dy, w_z)
        acc[:, :2], acc[:, 2] = t_cs[:, :2], t_sc[:, 2]
        vz[:, :2], vz[:, 2] = t_sc[:, :2], t_cs[:, 2]
        return vel, acc, vz


def check_integer_seed(seed: object) -> int:
    """``seed`` as an int >= 0, or WaveError("wave.seed", ...)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WaveError("wave.seed", seed, "an integer >= 0", cross_field=False)
    return int(seed)
