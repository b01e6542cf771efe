"""Pierson-Moskowitz sea (fully developed): JONSWAP with γ = 1 (DNV-RP-C205 §3.5.5.1), the same
random-frequency discretisation and spreading (``model.waves.jonswap``)."""
from __future__ import annotations

from model.waves.jonswap import N_COMPONENTS, JonswapWave
from model.waves.spectra import pierson_moskowitz


class PiersonMoskowitzWave(JonswapWave):
    """A Pierson-Moskowitz sea of ``Hs`` [m] and ``Tp`` [s]; ``gamma`` is ignored (it is 1)."""

    theory = "pierson_moskowitz"

    def __init__(self, Hs: float, Tp: float, depth: float, gamma: float = 1.0, direction_deg: float = 0.0,
                 spreading: float = 0.0, seed: int = 0, gravity: float = 9.81, ramp_time: float = 0.0,
                 stretching: str = "wheeler", n_components: int = N_COMPONENTS,
                 precision: str = "double") -> None:
        super().__init__(Hs, Tp, depth, 1.0, direction_deg, spreading, seed, gravity, ramp_time,
                         stretching, n_components, precision)

    @staticmethod
    def spectrum_of(Hs: float, Tp: float, gamma: float):
        return lambda w: pierson_moskowitz(w, Hs, Tp)
