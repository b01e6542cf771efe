"""A measured elevation record at the origin as a sea: its Fourier components, propagated as
linear long-crested waves along ``wave.direction``.

The record (t_i, η_i), sampled at a constant step (a record that is not is resampled linearly at
its median step), minus its mean (η is relative to the still-water level), is the periodic sum

    η(t) = Σ_k a_k cos(ω_k (t − t_0) + ψ_k),   ω_k = 2π k / (n Δt),

exact at the samples (the real FFT of the record, Nyquist term included). Components above
:data:`MAX_FREQUENCY` are dropped (their kinematics vanish within centimetres of the surface and
they would multiply the cost), and each component becomes an Airy wave with its own wavenumber
whose elevation at the origin is that term: θ_k = k_k (d·x) − ω_k t + φ_k with φ_k = ω_k t_0 − ψ_k.
Outside the record the sea repeats with the record's length.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from model.errors import SceneError
from model.waves.irregular import IrregularWave

#: Highest frequency [Hz] kept from a record.
MAX_FREQUENCY = 1.0
#: Fewest samples accepted in a record.
MIN_SAMPLES = 16


def check_record(t: np.ndarray, eta: np.ndarray, path: str = "wave.file") -> None:
    """Refuse a record with NaN, a time column that is not strictly increasing, or fewer than
    :data:`MIN_SAMPLES` samples: SceneError names ``path``, the value and the accepted range."""
    if len(t) < MIN_SAMPLES:
        raise SceneError(path, f"{len(t)} samples", f"a record of at least {MIN_SAMPLES} samples")
    for name, col in (("t", t), ("eta", eta)):
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            i = int(bad[0])
            raise SceneError(f"{path}: {name}[{i + 1}]", float(col[i]), "a finite number (no NaN/inf)")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise SceneError(f"{path}: t[{i + 1}]", float(t[i]),
                         f"> t[{i}] = {t[i - 1]!r} s (strictly increasing times)")


# records already read: (path, mtime, size) -> (t, eta); a scene is read once per system built
_RECORDS: dict[tuple, tuple] = {}


def read_record(file: str | Path, path: str = "wave.file") -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(t [s], η [m]) of a CSV file with the columns t, eta (one header line of names allowed)."""
    try:
        st = Path(file).stat()
        key = (str(Path(file).resolve()), st.st_mtime_ns, st.st_size)
        if key in _RECORDS:
            return _RECORDS[key]
        text = Path(file).read_text()
    except OSError as exc:
        raise SceneError(path, str(file), "a readable CSV file with columns t [s], eta [m]",
                         detail=str(exc)) from None
    rows = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    t, eta = [], []
    for i, ln in enumerate(rows):
        cells = [c.strip() for c in ln.split(",")]
        try:
            if len(cells) != 2:
                raise ValueError
            tv, ev = float(cells[0]), float(cells[1])
        except ValueError:
            if i == 0:
                continue                       # the header line (t, eta)
            raise SceneError(f"{path}: line {i + 1}", ln, "two numbers: t [s], eta [m]") from None
        t.append(tv)
        eta.append(ev)
    check_record(np.array(t), np.array(eta), path)
    _RECORDS[key] = (tuple(t), tuple(eta))
    return _RECORDS[key]


def record_components(t: np.ndarray, eta: np.ndarray,
                      max_frequency: float = MAX_FREQUENCY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(amplitudes [m], ω [rad/s], phases φ [rad]) of the record's Fourier components with
    η(0, 0, t) = Σ a cos(−ω t + φ) at the sample times (see the module)."""
    t, eta = np.asarray(t, float), np.asarray(eta, float)
    dt = float(np.median(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0):
        tu = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt)) + 1)
        eta, t = np.interp(tu, t, eta), tu
    n = len(eta)
    spec = np.fft.rfft(eta - eta.mean())
    amp = 2.0 * np.abs(spec) / n
    if n % 2 == 0:
        amp[-1] *= 0.5                          # the Nyquist term is not doubled
    freq = np.fft.rfftfreq(n, dt)
    keep = (freq > 0.0) & (freq <= max_frequency) & (amp > 1e-12 * max(float(amp.max()), 1e-300))
    omega = 2.0 * math.pi * freq[keep]
    psi = np.angle(spec[keep])
    return amp[keep], omega, omega * t[0] - psi


class MeasuredWave(IrregularWave):
    """The sea of a measured elevation record ``(t, eta)`` at the origin, travelling along
    ``direction_deg``; ``Hs`` = 4√m0 and ``Tp`` the period of the largest component."""

    theory = "measured"

    def __init__(self, record: tuple, depth: float, direction_deg: float = 0.0, gravity: float = 9.81,
                 ramp_time: float = 0.0, stretching: str = "wheeler", precision: str = "double") -> None:
        t, eta = (np.asarray(c, float) for c in record)
        check_record(t, eta)
        a, w, phi = record_components(t, eta)
        if a.size == 0:
            raise SceneError("wave.file", "a flat record", "a record with waves below "
                             f"{MAX_FREQUENCY:g} Hz")
        beta = math.radians(float(direction_deg))
        super().__init__(a, w, np.full(a.size, beta), phi, depth, gravity=gravity, ramp_time=ramp_time,
                         direction_deg=direction_deg, stretching=stretching, precision=precision)
        self.record_length = float(t[-1] - t[0]) + float(np.median(np.diff(t)))
