"""JONSWAP sea: the spectrum of DNV-RP-C205 §3.5.5 discretised into random-frequency components.

Discretisation (``spectral_components``): N = :data:`N_COMPONENTS` equal bins Δω over
[:data:`OMEGA_RANGE`]·ωp; component j takes a frequency drawn uniformly inside its bin, the
amplitude a_j = √(2 S(ω_j) Δω) and a uniform random phase. The amplitudes are then scaled so that
Σ a_j²/2 = Hs²/16 exactly (the truncated tails and the approximate normalisation A_γ of the
closed form are put back: the realised sea has the Hs asked for).

Why random frequencies: equally spaced ones repeat the record after 2π/Δω (≈ 480 s for Tp = 8.5 s
and N = 200, far below a 3-hour design sea state); with a frequency drawn inside each bin no two
components share a common period and the record's autocorrelation at that lag is O(1/√N)
instead of 1. N = 200 keeps the direct sum affordable (``benchmarks/irregular_waves.py``) and
resolves the JONSWAP peak (γ = 3.3: half-power width ≈ 0.15 ωp) with ~9 bins.

Directional spreading cos-2s with exponent s (``wave.spreading``; 0 = long-crested): each
frequency component gets one heading (single-direction-per-frequency: no phase-locked crossing
components, the point variance stays m0), taken at the stratified quantiles (i + ½)/N of the
spreading function and assigned to the frequencies in a random order.
"""
from __future__ import annotations

import math

import numpy as np

from model.errors import WaveError
from model.waves.base import finite_positive, finite_real
from model.waves.irregular import IrregularWave, check_integer_seed
from model.waves.spectra import GAMMA_RANGE, check_sea_state, cos2s_quantiles, jonswap

#: Number of frequency components of a spectral sea.
N_COMPONENTS = 200
#: Frequency band discretised, in multiples of the peak frequency ωp = 2π/Tp.
OMEGA_RANGE = (0.5, 4.0)


def spectral_components(spectrum, Hs: float, Tp: float, direction_deg: float, spreading: float,
                        seed: int, n: int = N_COMPONENTS) -> tuple[np.ndarray, ...]:
    """(amplitudes [m], ω [rad/s], headings [rad], phases [rad]), each (n,), of the sea with
    spectrum ``spectrum(ω)`` [m²s/rad], discretised as the module says; ``seed`` fixes the draw."""
    rng = np.random.default_rng(seed)
    wp = 2.0 * math.pi / Tp
    lo, hi = OMEGA_RANGE[0] * wp, OMEGA_RANGE[1] * wp
    dw = (hi - lo) / n
    omega = lo + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * dw
    phases = rng.uniform(0.0, 2.0 * math.pi, n)
    order = rng.permutation(n)
    a = np.sqrt(2.0 * spectrum(omega) * dw)
    a *= Hs / (4.0 * math.sqrt(0.5 * float(np.sum(a * a))))
    mean = math.radians(direction_deg)
    if spreading > 0.0:
        headings = mean + cos2s_quantiles((order + 0.5) / n, spreading)
    else:
        headings = np.full(n, mean)
    return a, omega, headings, phases


def check_spectral(Hs: float, Tp: float, gamma: float, spreading: float, seed: object,
                   gravity: float) -> tuple[float, float, float, float, int]:
    """The validated (Hs, Tp, gamma, spreading, seed); WaveError names the field, value, range."""
    Hs = finite_positive("wave.Hs", Hs)
    Tp = finite_positive("wave.Tp", Tp)
    gamma = finite_real("wave.gamma", gamma)
    if not GAMMA_RANGE[0] <= gamma <= GAMMA_RANGE[1]:
        raise WaveError("wave.gamma", gamma, f"a real number in [{GAMMA_RANGE[0]:g}, {GAMMA_RANGE[1]:g}]",
                        cross_field=False)
    spreading = finite_real("wave.spreading", spreading)
    if spreading < 0.0:
        raise WaveError("wave.spreading", spreading, "a real number >= 0 (0 = long-crested)",
                        cross_field=False)
    seed = check_integer_seed(seed)
    check_sea_state(Hs, Tp, gravity)
    return Hs, Tp, gamma, spreading, seed


class JonswapWave(IrregularWave):
    """A JONSWAP sea of significant height ``Hs`` [m], peak period ``Tp`` [s], peak enhancement
    ``gamma`` [-], mean heading ``direction_deg`` [deg], cos-2s ``spreading`` [-] and ``seed``."""

    theory = "jonswap"

    def __init__(self, Hs: float, Tp: float, depth: float, gamma: float = 3.3, direction_deg: float = 0.0,
                 spreading: float = 0.0, seed: int = 0, gravity: float = 9.81, ramp_time: float = 0.0,
                 stretching: str = "wheeler", n_components: int = N_COMPONENTS,
                 precision: str = "double") -> None:
        g = finite_positive("env.gravity", gravity)
        Hs, Tp, gamma, spreading, seed = check_spectral(Hs, Tp, gamma, spreading, seed, g)
        self.gamma, self.spreading, self.seed = gamma, spreading, seed
        direction_deg = finite_real("wave.direction", direction_deg)
        comps = spectral_components(self.spectrum_of(Hs, Tp, gamma), Hs, Tp, direction_deg, spreading,
                                    seed, n_components)
        super().__init__(*comps, depth, gravity=g, ramp_time=ramp_time, direction_deg=direction_deg,
                         stretching=stretching, Hs=Hs, Tp=Tp, precision=precision)

    @staticmethod
    def spectrum_of(Hs: float, Tp: float, gamma: float):
        """The closed-form spectrum S(ω) [m²s/rad] of this theory."""
        return lambda w: jonswap(w, Hs, Tp, gamma)

    def spectrum(self, omega) -> np.ndarray:
        """The target spectrum S(ω) [m²s/rad] (closed form, before the discretisation)."""
        return self.spectrum_of(self.height, self.period, self.gamma)(omega)
