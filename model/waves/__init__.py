"""Wave kinematics: regular (Airy, second-order Stokes), irregular (JONSWAP, Pierson-Moskowitz,
a measured record) in finite depth, and still water.

Frame: z up, origin at the still-water level, seabed at z = −depth; ``direction_deg`` is
measured from +x toward +y. Use :func:`make_wave` (or :func:`wave_from_spec` with a scene's
``WaveSpec``) to build a wave from scene values.
"""
from __future__ import annotations

from typing import Any

from model.errors import SceneError
from model.waves.airy import AiryWave
from model.waves.base import MICHE, StokesRangeWarning, Wave
from model.waves.dispersion import period_from_wavelength, wavelength, wavenumber
from model.waves.irregular import PRECISIONS, IrregularWave
from model.waves.jonswap import JonswapWave
from model.waves.measured import MeasuredWave, read_record
from model.waves.none import NoWave
from model.waves.pierson_moskowitz import PiersonMoskowitzWave
from model.waves.stokes2 import URSELL_LIMIT, Stokes2Wave, stokes2_coefficients

THEORIES: dict[str, type[Wave]] = {"none": NoWave, "airy": AiryWave, "stokes2": Stokes2Wave,
                                   "jonswap": JonswapWave, "pierson_moskowitz": PiersonMoskowitzWave,
                                   "measured": MeasuredWave}
#: Theories given by a spectrum (Hs, Tp, gamma, spreading, seed).
SPECTRAL = ("jonswap", "pierson_moskowitz")
#: Theories that are a sum of components (irregular seas).
IRREGULAR = SPECTRAL + ("measured",)


def make_wave(theory: str, height: float, period: float, direction_deg: float, depth: float,
              gravity: float = 9.81, ramp_time: float = 0.0, phase_deg: float = 0.0,
              stretching: str = "wheeler", *, Hs: float = 0.0, Tp: float = 8.0, gamma: float = 3.3,
              spreading: float = 0.0, seed: int = 0, record: tuple | None = None,
              file: str = "", precision: str = "double") -> Wave:
    """The wave of ``theory`` with height [m], period [s], direction [deg], depth [m],
    gravity [m/s²], ramp_time [s] and phase [deg] (regular theories); a spectral sea takes
    ``Hs`` [m], ``Tp`` [s], ``gamma``, ``spreading`` and ``seed`` instead of height, period and
    phase, a measured one its ``record`` (t [s], η [m]) or the CSV ``file`` of it. ``precision``
    ("double" | "single") is an irregular sea's kinematics sums' (``IrregularWave``); a regular
    wave is always evaluated in double (one sin/cos per point: nothing to gain).

    Raises SceneError("wave.theory", ...) for an unknown theory and WaveError for values out
    of range (see :meth:`Wave.check`).
    """
    cls = THEORIES.get(theory) if isinstance(theory, str) else None
    if cls is None:
        raise SceneError("wave.theory", theory, "one of " + ", ".join(repr(t) for t in THEORIES))
    if precision not in PRECISIONS:
        raise SceneError("wave.precision", precision, "one of " + ", ".join(repr(p) for p in PRECISIONS))
    if theory in SPECTRAL:
        return cls(Hs, Tp, depth, gamma=gamma, direction_deg=direction_deg, spreading=spreading,
                   seed=seed, gravity=gravity, ramp_time=ramp_time, stretching=stretching,
                   precision=precision)
    if theory == "measured":
        if record is None:
            if not file:
                raise SceneError("wave.file", file, "a CSV file with columns t [s], eta [m]")
            record = read_record(file)
        return cls(record, depth, direction_deg=direction_deg, gravity=gravity, ramp_time=ramp_time,
                   stretching=stretching, precision=precision)
    return cls(height, period, direction_deg, depth, gravity=gravity, ramp_time=ramp_time,
               phase_deg=phase_deg, stretching=stretching)


def wave_from_spec(w: Any, depth: float, gravity: float = 9.81) -> Wave:
    """The wave of a scene's ``WaveSpec`` ``w`` in water of ``depth`` [m]."""
    return make_wave(w.theory, w.height, w.period, w.direction, depth, gravity, ramp_time=w.ramp_time,
                     phase_deg=w.phase, stretching=w.stretching, Hs=w.Hs, Tp=w.Tp, gamma=w.gamma,
                     spreading=w.spreading, seed=w.seed, file=w.file, precision=w.precision)


__all__ = ["AiryWave", "IRREGULAR", "IrregularWave", "PRECISIONS", "JonswapWave", "MICHE", "MeasuredWave", "NoWave",
           "PiersonMoskowitzWave", "SPECTRAL", "Stokes2Wave", "StokesRangeWarning", "THEORIES",
           "URSELL_LIMIT", "Wave", "make_wave", "period_from_wavelength", "read_record",
           "stokes2_coefficients", "wave_from_spec", "wavelength", "wavenumber"]
