"""Irregular seas (JONSWAP, Pierson-Moskowitz, a measured record), the current depth table and
the ``wave.elevation`` output, against numbers obtained independently of the code under test:
hand-written closed forms, quadrature, the Airy module, known sinusoids, hand interpolation.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.signal import welch

from model.current import Current
from model.errors import SceneError, WaveError
from model.scene import load_scene
from model.simulator import Simulator
from model.waves import AiryWave, JonswapWave, MeasuredWave, PiersonMoskowitzWave, make_wave
from model.waves.irregular import IrregularWave
from model.waves.jonswap import N_COMPONENTS, OMEGA_RANGE
from model.waves.spectra import cos2s, jonswap, pierson_moskowitz

G = 9.81
BASE = load_scene("test_problem").source


def k_reference(omega: float, h: float) -> float:
    """Independent dispersion root (bracketing root finder)."""
    return brentq(lambda k: G * k * math.tanh(k * h) - omega**2, 1e-9, 1e3, xtol=1e-15, rtol=1e-15)


def jonswap_hand(w: np.ndarray, Hs: float, Tp: float, gamma: float) -> np.ndarray:
    """DNV-RP-C205 (2010) eq 3.5.5.1-2, written out."""
    wp = 2 * math.pi / Tp
    spm = 5 / 16 * Hs**2 * wp**4 * w**-5 * np.exp(-5 / 4 * (w / wp) ** -4)
    sig = np.where(w <= wp, 0.07, 0.09)
    return (1 - 0.287 * math.log(gamma)) * spm * gamma ** np.exp(-0.5 * ((w - wp) / (sig * wp)) ** 2)


def with_wave(table: str, extra: str = "") -> str:
    """The test_problem scene with its [wave] table replaced (and ``extra`` TOML appended)."""
    return BASE.replace('[wave]\ntheory = "none"\n', "[wave]\n" + table) + extra


# ------------------------------------------------------------------ spectra and spreading
@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_jonswap_shape_is_the_dnv_closed_form(gamma):
    w = np.linspace(0.2, 4.0, 500)
    assert np.allclose(jonswap(w, 3.0, 8.5, gamma), jonswap_hand(w, 3.0, 8.5, gamma), rtol=1e-13, atol=0)
    if gamma == 1.0:
        assert np.allclose(pierson_moskowitz(w, 3.0, 8.5), jonswap_hand(w, 3.0, 8.5, 1.0), rtol=1e-13)


def test_discretised_amplitudes_follow_the_spectrum():
    """a_j² / (2 Δω) is S(ω_j) times one scale factor, and that factor only corrects the
    truncated tails and A_γ (m0 of the closed form over the band vs Hs²/16: within 2 %)."""
    Hs, Tp, gamma = 2.5, 9.0, 3.3
    sea = JonswapWave(Hs, Tp, 40.0, gamma=gamma, seed=7)
    wp = 2 * math.pi / Tp
    dw = (OMEGA_RANGE[1] - OMEGA_RANGE[0]) * wp / N_COMPONENTS
    ratio = sea.amplitudes**2 / (2 * dw) / jonswap_hand(sea.omegas, Hs, Tp, gamma)
    assert np.ptp(ratio) / ratio.mean() < 1e-12
    assert abs(ratio.mean() - 1.0) < 0.02
    assert sea.m0 == pytest.approx(Hs**2 / 16, rel=1e-12)
    # every bin holds one component (the random frequency lies inside its own bin)
    bins = np.floor((sea.omegas - OMEGA_RANGE[0] * wp) / dw).astype(int)
    assert np.array_equal(bins, np.arange(N_COMPONENTS))


@pytest.mark.parametrize("s", [0.5, 1.0, 4.0, 15.0, 75.0])
def test_spreading_function_integrates_to_one(s):
    val, err = quad(lambda th: float(cos2s(th, s)), -math.pi, math.pi, epsabs=1e-13, epsrel=1e-13)
    assert val == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("s", [2.0, 10.0])
def test_realised_headings_have_the_spreading_mean_cosine(s):
    """For cos-2s, E[cos(θ − θ0)] = s/(s + 1) (Longuet-Higgins et al. 1963); the stratified
    headings reproduce it to the quantile grid's accuracy."""
    sea = JonswapWave(2.0, 8.0, 50.0, spreading=s, direction_deg=40.0, seed=3)
    mean_cos = np.mean(np.cos(sea.headings - math.radians(40.0)))
    assert mean_cos == pytest.approx(s / (s + 1), abs=2e-3)
    long_crested = JonswapWave(2.0, 8.0, 50.0, spreading=0.0, direction_deg=40.0, seed=3)
    assert np.allclose(long_crested.headings, math.radians(40.0))


# ------------------------------------------------------------------ realised record
HS, TP, H = 2.0, 8.0, 30.0
DT, DURATION = 0.5, 3 * 3600.0


@pytest.fixture(scope="module")
def record():
    sea = JonswapWave(HS, TP, H, gamma=3.3, seed=11)
    t = np.arange(0.0, DURATION, DT)
    return sea, t, sea.elevation(0.0, 0.0, t)


def test_variance_of_a_3_hour_record_is_m0(record):
    """The sample variance of η over the record equals m0 = Hs²/16 within a sampling bound.

    Bound (random phases φ_j, fixed amplitudes a_j and frequencies ω_j): η² = Σ a_j²/2 (1 + cos 2θ_j)
    + Σ_{i<j} a_i a_j [cos(θ_i − θ_j) + cos(θ_i + θ_j)], and the time average over T of
    cos(Δω t + ψ) with ψ uniform has zero mean and variance ½ sinc²(Δω T/2); distinct pairs are
    uncorrelated, so the sample variance has mean Σ a_j²/2 = m0 and variance
    Σ_{i<j} a_i² a_j² ½ [sinc²((ω_i−ω_j)T/2) + sinc²((ω_i+ω_j)T/2)] + Σ_j a_j⁴/8 sinc²(ω_j T):
    for 200 components and T = 3 h, a standard deviation of ~0.35 % of m0 (a Gaussian sea would
    have √(2π∫S²dω/T) = 3.4 %). Accepted: 4 standard deviations."""
    sea, t, eta = record
    m0 = HS**2 / 16
    a, w, T = sea.amplitudes, sea.omegas, DURATION
    sinc2 = lambda x: np.sinc(x / np.pi) ** 2          # noqa: E731  (sin x / x)²
    i, j = np.triu_indices(len(a), 1)
    var = (np.sum(a[i] ** 2 * a[j] ** 2 * 0.5 * (sinc2((w[i] - w[j]) * T / 2) + sinc2((w[i] + w[j]) * T / 2)))
           + np.sum(a**4 / 8 * sinc2(w * T)))
    sigma = math.sqrt(var) / m0
    rel = np.var(eta) / m0 - 1.0
    assert abs(rel) < 4 * sigma, f"variance off by {rel:+.3%}, bound 4 sigma = {4 * sigma:.3%}"
    assert 0.001 < sigma < 0.01          # what the bound is for 200 components over 3 hours


def test_periodogram_peaks_at_tp(record):
    _, _, eta = record
    f, p = welch(eta, fs=1 / DT, nperseg=1024)
    df = f[1] - f[0]
    fpk = f[np.argmax(p)]
    assert abs(fpk - 1 / TP) <= 1.5 * df, f"peak at {1 / fpk:.3f} s, Tp = {TP} s"


def test_the_record_does_not_repeat_at_the_bin_period(record):
    """Equally spaced components (Δω) would repeat after 2π/Δω (autocorrelation 1 there); the
    random frequencies inside the bins bring it to O(1/√N)."""
    sea, t, eta = record
    wp = 2 * math.pi / TP
    lag = 2 * math.pi / ((OMEGA_RANGE[1] - OMEGA_RANGE[0]) * wp / N_COMPONENTS)
    n = int(round(lag / DT))
    rho = np.mean(eta[:-n] * eta[n:]) / np.var(eta)
    assert abs(rho) < 0.25, f"autocorrelation {rho:.3f} at the lag {lag:.0f} s"


def test_pierson_moskowitz_peak_and_variance():
    sea = PiersonMoskowitzWave(3.0, 10.0, 60.0, seed=2)
    t = np.arange(0.0, DURATION, DT)
    eta = sea.elevation(0.0, 0.0, t)
    f, p = welch(eta, fs=1 / DT, nperseg=1024)
    assert abs(f[np.argmax(p)] - 0.1) <= 2.5 * (f[1] - f[0])   # PM's peak is flatter than JONSWAP's
    assert np.var(eta) == pytest.approx(9.0 / 16, rel=0.25)


# ------------------------------------------------------------------ kinematics
POINTS = np.array([[0.0, 0.0, -3.0], [12.0, -4.0, -15.0], [-30.0, 7.0, -29.9], [5.0, 5.0, 0.2],
                   [50.0, 0.0, -0.4], [1.0, 2.0, -30.0]])


@pytest.mark.parametrize("mode", ["wheeler", "clip"])
@pytest.mark.parametrize("precision,tol", [("double", 1e-12), ("single", 2e-6)])
def test_one_component_is_the_airy_wave(mode, precision, tol):
    T, a, beta, phi, h = 6.5, 0.8, 25.0, 1.1, 30.0
    one = IrregularWave([a], [2 * math.pi / T], [math.radians(beta)], [phi], h, direction_deg=beta,
                        ramp_time=4.0)
    one.precision = precision
    airy = AiryWave(2 * a, T, beta, h, ramp_time=4.0, phase_deg=math.degrees(phi))
    for t in (0.0, 1.7, 9.3, 5000.25):
        v1, a1 = one.kinematics(POINTS, t, mode)
        v2, a2 = airy.kinematics(POINTS, t, mode)
        assert np.allclose(v1, v2, rtol=0, atol=tol * np.abs(v2).max() + 1e-300)
        assert np.allclose(a1, a2, rtol=0, atol=tol * np.abs(a2).max() + 1e-300)
        assert np.allclose(one.elevation(POINTS[:, 0], POINTS[:, 1], t),
                           airy.elevation(POINTS[:, 0], POINTS[:, 1], t), rtol=0, atol=1e-12)
    assert one.wavenumbers[0] == pytest.approx(k_reference(2 * math.pi / T, h), rel=1e-12)


def test_sea_is_the_sum_of_its_airy_components():
    """Below the surface (clip mode: no stretching), the sea's kinematics are the sum of the
    Airy waves of its components, each with its own dispersion root."""
    sea = JonswapWave(2.0, 7.0, 25.0, spreading=6.0, seed=5, direction_deg=-20.0)
    sea.precision = "double"
    p = POINTS[POINTS[:, 2] <= -3.0] * [1, 1, 25 / 30]
    t = 77.7
    v, acc = sea.kinematics(p, t, "clip")
    vs, accs = np.zeros_like(v), np.zeros_like(acc)
    for a, w, b, ph in zip(sea.amplitudes, sea.omegas, sea.headings, sea.phases):
        airy = AiryWave(2 * a, 2 * math.pi / w, math.degrees(b), 25.0, phase_deg=math.degrees(ph))
        dv, da = airy.kinematics(p, t, "clip")
        vs += dv
        accs += da
    assert np.allclose(v, vs, rtol=0, atol=1e-12)
    assert np.allclose(acc, accs, rtol=0, atol=1e-12)
    single = JonswapWave(2.0, 7.0, 25.0, spreading=6.0, seed=5, direction_deg=-20.0)
    v1, a1 = single.kinematics(p, t)
    v2, a2 = sea.kinematics(p, t)
    assert np.abs(v1 - v2).max() <= 2e-6 * np.abs(v2).max()
    assert np.abs(a1 - a2).max() <= 2e-6 * np.abs(a2).max()


def test_the_seed_changes_the_sea_and_fixes_it():
    a, b, c = (JonswapWave(2.0, 8.0, 30.0, seed=s).elevation(0.0, 0.0, 100.0) for s in (1, 1, 2))
    assert a == b and a != c


# ------------------------------------------------------------------ measured record
SINES = [(0.4, 8.0, 0.3), (0.25, 5.0, -1.2), (0.1, 16.0, 2.0)]    # amplitude [m], period [s], phase [rad]


def sine_record(t: np.ndarray) -> np.ndarray:
    return sum(a * np.cos(2 * math.pi * t / T + p) for a, T, p in SINES)


def write_csv(path, t, eta, header=True):
    lines = (["t,eta"] if header else []) + [f"{float(a)!r},{float(b)!r}" for a, b in zip(t, eta)]
    path.write_text("\n".join(lines) + "\n")


def test_measured_record_reproduces_known_sinusoids(tmp_path):
    t = np.arange(0.0, 80.0, 0.25)          # 80 s: each period divides it, so the FFT bins are exact
    write_csv(tmp_path / "eta.csv", t, sine_record(t))
    text = with_wave(f'theory = "measured"\nfile = "{(tmp_path / "eta.csv").as_posix()}"\ndirection = 30.0\n')
    scene = load_scene(text)
    sea = make_wave("measured", 0, 0, 30.0, scene.environment.depth, file=scene.wave.file)
    assert isinstance(sea, MeasuredWave)
    assert np.allclose(sea.elevation(0.0, 0.0, t), sine_record(t), rtol=0, atol=1e-12)
    tq = np.array([0.1, 13.37, 55.5])
    assert np.allclose(sea.elevation(0.0, 0.0, tq), sine_record(tq), rtol=0, atol=1e-12)
    # kinematics: the three Airy waves (cos(ωt + p) = cos(−ωt − p): phase −p)
    sea.precision = "double"
    h = scene.environment.depth
    p = np.array([[0.0, 0.0, -2.0], [4.0, 3.0, -7.0], [-2.0, 1.0, -9.5]])
    v, acc = sea.kinematics(p, 21.3, "clip")
    vs, accs = np.zeros_like(v), np.zeros_like(acc)
    for a, T, ph in SINES:
        dv, da = AiryWave(2 * a, T, 30.0, h, phase_deg=-math.degrees(ph)).kinematics(p, 21.3, "clip")
        vs += dv
        accs += da
    assert np.allclose(v, vs, atol=1e-12) and np.allclose(acc, accs, atol=1e-12)


def test_measured_record_relative_to_the_scene_file(tmp_path):
    from model.scene.sections import read_wave
    from model.scene import schema
    from model.scene.validate import Table
    t = np.arange(0.0, 40.0, 0.5)
    write_csv(tmp_path / "eta.csv", t, sine_record(t), header=False)
    w = read_wave(Table({"theory": "measured", "file": "eta.csv"}, "wave", schema.WAVE, {}), tmp_path)
    assert w.file == str(tmp_path / "eta.csv")


@pytest.mark.parametrize("rows,path,value", [
    ([(0.0, 0.1), (0.5, 0.2), (0.4, 0.0)] + [(1.0 + i, 0.0) for i in range(20)], "t[3]", "0.4"),
    ([(0.0, 0.1), (0.5, float("nan"))] + [(1.0 + i, 0.0) for i in range(20)], "eta[2]", "nan"),
    ([(0.1 * i, 0.0) for i in range(10)], "wave.file", "'10 samples'"),
])
def test_bad_measured_record_refused(tmp_path, rows, path, value):
    f = tmp_path / "eta.csv"
    f.write_text("t,eta\n" + "\n".join(f"{a},{b}" for a, b in rows) + "\n")
    with pytest.raises(SceneError) as e:
        load_scene(with_wave(f'theory = "measured"\nfile = "{f.as_posix()}"\n'))
    assert path in str(e.value) and value in str(e.value)


def test_missing_measured_file_refused(tmp_path):
    with pytest.raises(SceneError, match="wave.file"):
        load_scene(with_wave(f'theory = "measured"\nfile = "{(tmp_path / "nope.csv").as_posix()}"\n'))


# ------------------------------------------------------------------ bad spectral input
@pytest.mark.parametrize("wave,path,value", [
    ('theory = "jonswap"\nHs = 5.0\nTp = 4.0\n', "wave.Tp", "4.0"),          # Hs/Lp = 0.2 > 1/15
    ('theory = "jonswap"\nHs = 14.0\nTp = 14.0\n', "wave.Tp", "14.0"),       # > 1/24.1 at 14 s
    ('theory = "jonswap"\nHs = 2.0\nTp = 8.0\ngamma = 0.5\n', "wave.gamma", "0.5"),
    ('theory = "jonswap"\nHs = 2.0\nTp = 8.0\ngamma = 7.5\n', "wave.gamma", "7.5"),
    ('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nspreading = -1.0\n', "wave.spreading", "-1.0"),
    ('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nseed = 1.5\n', "wave.seed", "1.5"),
    ('theory = "pierson_moskowitz"\nHs = 2.0\nTp = 8.0\nseed = "abc"\n', "wave.seed", "'abc'"),
    ('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nseed = -3\n', "wave.seed", "-3"),
    ('theory = "jonswap"\nTp = 8.0\n', "wave.Hs", "0.0"),
    ('theory = "jonswap"\nHs = 2.0\nTp = 0.0\n', "wave.Tp", "0.0"),
])
def test_bad_sea_state_refused(wave, path, value):
    with pytest.raises(SceneError) as e:
        load_scene(with_wave(wave))
    msg = str(e.value)
    assert f"{path} = {value}" in msg and "accepted" in msg


def test_steepness_limit_names_the_shortest_period():
    """Hs = 5 m at Tp <= 8 s: Hs <= (1/15) g Tp²/2π gives Tp >= √(2π·15·5/g) = 6.93 s."""
    with pytest.raises(WaveError, match=r"Tp >= 6\.93"):
        JonswapWave(5.0, 6.5, 50.0)
    JonswapWave(5.0, 7.0, 50.0)        # just inside


def test_spectral_fmi_parameters():
    sim = Simulator(load_scene(with_wave('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nseed = 4\n')))
    specs = {s.name: s for s in sim.variables()}
    assert specs["wave.seed"].type == "Integer" and specs["wave.seed"].min == 0
    assert specs["wave.gamma"].min == 1.0 and specs["wave.gamma"].max == 7.0
    assert specs["wave.spreading"].min == 0.0 and specs["wave.Hs"].start == 2.0
    # a host may switch the theory: every scene (but a measured record's) has both sets
    assert {"wave.height", "wave.period"} <= set(specs)
    with pytest.raises(SceneError, match="wave.gamma"):
        sim.set("wave.gamma", 9.0)


def test_a_regular_scene_switched_to_a_jonswap_sea_by_its_parameters():
    """A sea-state sweep over a scene shipped with a regular wave: wave.theory, Hs, Tp and seed
    set as parameters, in any order, give the same sea as the scene file saying so."""
    regular = Simulator(load_scene(with_wave('theory = "airy"\nheight = 1.0\nperiod = 6.0\n')))
    for k, v in (("wave.Hs", 2.0), ("wave.seed", 5), ("wave.theory", "jonswap"), ("wave.Tp", 8.0)):
        regular.set(k, v)
    direct = Simulator(load_scene(with_wave('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nseed = 5\n')))
    for s in (regular, direct):
        s.initialize()
        s.advance(0.0, 3.0)
    assert regular.get("wave.elevation") == direct.get("wave.elevation") != 0.0
    assert regular.get("anchor[1].tension") == pytest.approx(direct.get("anchor[1].tension"), rel=1e-12)
    only = Simulator(load_scene(with_wave('theory = "airy"\nheight = 1.0\nperiod = 6.0\n')))
    only.set("wave.Hs", 2.0)                     # Hs without a spectral theory: refused at initialize
    with pytest.raises(SceneError, match="wave.Hs"):
        only.initialize()


# ------------------------------------------------------------------ current depth table
TABLE = [[-10.0, 0.2, 0.0], [-4.0, 0.5, 30.0], [0.0, 0.8, 90.0]]


def test_current_table_against_hand_interpolation():
    for rows in (TABLE, TABLE[::-1]):
        c = Current(0.0, profile="table", depth=10.0, table=tuple(map(tuple, rows)))
        z = np.array([-12.0, -10.0, -7.0, -4.0, -2.0, 0.0, 1.5])
        # hand: z = -7 is halfway between rows 1 and 2, z = -2 halfway between rows 2 and 3
        speed = np.array([0.2, 0.2, 0.35, 0.5, 0.65, 0.8, 0.8])
        heading = np.radians([0.0, 0.0, 15.0, 30.0, 60.0, 90.0, 90.0])
        v = c.velocity(np.column_stack([np.ones_like(z), np.zeros_like(z), z]))
        assert np.allclose(v[:, 0], speed * np.cos(heading), atol=1e-15)
        assert np.allclose(v[:, 1], speed * np.sin(heading), atol=1e-15)
        assert np.all(v[:, 2] == 0.0)


def test_current_table_in_a_scene_with_waves():
    table = "[current]\nprofile = \"table\"\ntable = [[-10.0, 0.2, 0.0], [-4.0, 0.5, 30.0], [0.0, 0.8, 90.0]]\n"
    text = with_wave('theory = "airy"\nheight = 0.5\nperiod = 5.0\n').replace(
        "[current]\nspeed = 0.0\ndirection = 0.0\n", table)
    sim = Simulator(load_scene(text))
    assert "current.speed" not in {s.name for s in sim.variables()}
    sim.initialize()
    u, a = sim.system.fluid(np.array([[0.0, 0.0, -7.0]]), 2.0)
    uw, aw = AiryWave(0.5, 5.0, 0.0, 10.0).kinematics(np.array([[0.0, 0.0, -7.0]]), 2.0)
    hand = 0.35 * np.array([math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0])
    assert np.allclose(u, hand + uw, atol=1e-14) and np.allclose(a, aw, atol=1e-14)


@pytest.mark.parametrize("rows,path,value", [
    ("[[-10.0, 0.2, 0.0], [-4.0, 0.5, 30.0], [-6.0, 0.8, 90.0]]", "current.table[3][1]", "-6.0"),
    ("[[-10.0, 0.2, 0.0], [-10.0, 0.5, 30.0]]", "current.table[2][1]", "-10.0"),
    ("[[-10.0, 0.2, 0.0], [2.0, 0.5, 30.0]]", "current.table[2][1]", "2.0"),
    ("[[-10.0, -0.2, 0.0], [0.0, 0.5, 30.0]]", "current.table[1][2]", "-0.2"),
    ("[[-10.0, 0.2], [0.0, 0.5, 30.0]]", "current.table[1]", "[-10.0, 0.2]"),
    ("[[0.0, 0.5, 30.0]]", "current.table", "[[0.0, 0.5, 30.0]]"),
])
def test_bad_current_table_refused(rows, path, value):
    text = BASE.replace("[current]\nspeed = 0.0\ndirection = 0.0\n",
                        f"[current]\nprofile = \"table\"\ntable = {rows}\n")
    with pytest.raises(SceneError) as e:
        load_scene(text)
    assert f"{path} = {value}" in str(e.value)


def test_current_table_below_the_seabed_refused():
    """The seabed is at z = -10 m: a row at -12 m is refused, naming the range."""
    text = BASE.replace("[current]\nspeed = 0.0\ndirection = 0.0\n",
                        "[current]\nprofile = \"table\"\ntable = [[-12.0, 0.2, 0.0], [0.0, 0.5, 0.0]]\n")
    with pytest.raises(SceneError) as e:
        sim = Simulator(load_scene(text))
        sim.initialize()
    assert "current.table[1][1] = -12.0" in str(e.value) and "[-10, 0]" in str(e.value)


# ------------------------------------------------------------------ wave.elevation output
def test_elevation_output_airy_and_stokes2_closed_forms():
    H, T, phase, h = 0.6, 5.0, 40.0, 10.0
    w = 2 * math.pi / T
    k = k_reference(w, h)
    for theory in ("airy", "stokes2"):
        sim = Simulator(load_scene(with_wave(f'theory = "{theory}"\nheight = {H}\nperiod = {T}\n'
                                             f'phase = {phase}\n')))
        sim.set("init.static", False)
        t0 = 3.7
        sim.initialize(t0)
        th = -w * t0 + math.radians(phase)
        if theory == "airy":
            hand = H / 2 * math.cos(th)
        else:   # Fenton (1985): k η = ε cos θ + ε² B22 cos 2θ
            eps, kd = k * H / 2, k * h
            S = 1 / math.cosh(2 * kd)
            B22 = (1 / math.tanh(kd)) * (1 + 2 * S) / (2 * (1 - S))
            hand = (eps * math.cos(th) + eps**2 * B22 * math.cos(2 * th)) / k
        assert sim.outputs()["wave.elevation"] == pytest.approx(hand, abs=1e-12)


def test_elevation_output_still_water_and_net():
    sim = Simulator(load_scene("test_problem"))
    sim.set("init.static", False)
    sim.initialize(2.0)
    assert sim.outputs()["wave.elevation"] == 0.0
    net = Simulator(load_scene("net_20x20"))
    net.set("init.static", False)
    t0 = 1.2
    net.initialize(t0)
    # net_20x20: Stokes-2, H 0.3 m, L 3 m, depth 30 m, ramp 3 s (deep water: B22 -> 1/2)
    k, H = 2 * math.pi / 3.0, 0.3
    w = math.sqrt(G * k * math.tanh(k * 30.0))
    eps, th = k * H / 2, -w * t0
    r = 0.5 * (1 - math.cos(math.pi * t0 / 3.0))
    hand = r * (eps * math.cos(th) + eps**2 * 0.5 * math.cos(2 * th)) / k
    assert net.outputs()["wave.elevation"] == pytest.approx(hand, abs=1e-9)


# ------------------------------------------------------------------ end to end
@pytest.mark.slow
def test_test_problem_in_a_jonswap_sea():
    sim = Simulator(load_scene(with_wave('theory = "jonswap"\nHs = 1.0\nTp = 5.0\nspreading = 5.0\n'
                                         'seed = 3\nramp_time = 4.0\n')))
    sim.initialize()
    tension, eta = [], []
    for i in range(40):
        sim.advance(0.5 * i, 0.5)
        o = sim.outputs()
        tension.append(o["anchor[1].tension"])
        eta.append(o["wave.elevation"])
    assert all(math.isfinite(v) for v in sim.outputs().values() if isinstance(v, float))
    assert np.ptp(tension) > 0.05 * np.mean(tension)
    assert np.ptp(eta) > 0.5


def test_ramp_scales_the_whole_sea():
    ramped = JonswapWave(2.0, 8.0, 30.0, seed=9, ramp_time=10.0)
    full = JonswapWave(2.0, 8.0, 30.0, seed=9)
    t = np.array([-1.0, 2.5, 7.0, 12.0])
    r = np.where(t <= 0, 0.0, np.where(t >= 10, 1.0, 0.5 * (1 - np.cos(np.pi * t / 10.0))))
    assert np.allclose(ramped.elevation(3.0, -2.0, t), r * full.elevation(3.0, -2.0, t), rtol=0, atol=1e-14)
    p = np.array([[3.0, -2.0, -5.0]])
    v1, a1 = ramped.kinematics(p, 2.5, "clip")
    v2, a2 = full.kinematics(p, 2.5, "clip")
    dr = 0.5 * np.pi / 10.0 * np.sin(np.pi * 0.25)          # r'(2.5): acceleration = r a + r' v
    assert np.allclose(v1, r[1] * v2, rtol=1e-12, atol=1e-15)
    assert np.allclose(a1, r[1] * a2 + dr * v2, rtol=1e-12, atol=1e-15)


def test_seed_parameter_changes_the_simulated_sea():
    text = with_wave('theory = "jonswap"\nHs = 1.0\nTp = 6.0\nseed = 2\n')
    eta = {}
    for seed in (2, 5):
        sim = Simulator(load_scene(text))
        sim.set("init.static", False)
        sim.set("wave.seed", seed)
        sim.initialize(30.0)
        eta[seed] = sim.outputs()["wave.elevation"]
    assert eta[2] == pytest.approx(float(JonswapWave(1.0, 6.0, 10.0, seed=2).elevation(0.0, 0.0, 30.0)), abs=1e-12)
    assert eta[5] == pytest.approx(float(JonswapWave(1.0, 6.0, 10.0, seed=5).elevation(0.0, 0.0, 30.0)), abs=1e-12)
    assert eta[2] != eta[5]


@pytest.mark.parametrize("value", [1.5, True, "3", -1])
def test_seed_parameter_refuses_what_is_not_an_integer_in_range(value):
    """``Simulator.set`` refuses a fractional, Boolean or text seed (it used to truncate 1.5 to 1)
    and a negative one, naming the parameter and the accepted range."""
    sim = Simulator(load_scene(with_wave('theory = "jonswap"\nHs = 2.0\nTp = 8.0\nseed = 4\n')))
    with pytest.raises(SceneError) as exc:
        sim.set("wave.seed", value)
    assert exc.value.path == "wave.seed" and "integer" in str(exc.value)
    sim.set("wave.seed", 7.0)                  # an integral float is the integer
    assert sim.get("wave.seed") == 7


# ------------------------------------------------------------------ wave.precision
def test_precision_reaches_the_sea_and_bad_values_are_refused():
    """``wave.precision`` selects the kinematics sums' arithmetic of the scene's sea (both
    backends: numpy's float32 kernel, the compiled float lanes); the default is double; a bad
    value names the key, the value and the accepted ones, from the scene, make_wave and the
    attribute alike."""
    import tomllib

    from model.scene import scene_from_dict
    raw = tomllib.loads(BASE)
    raw["wave"] = {"theory": "jonswap", "Hs": 2.0, "Tp": 7.0, "seed": 2}
    assert scene_from_dict(raw).wave.precision == "double"
    for backend in ("compiled", "numpy"):
        for prec in ("double", "single"):
            raw["wave"]["precision"], raw["solver"]["backend"] = prec, backend
            sim = Simulator(scene_from_dict(raw))
            sim.initialize(0.0)
            assert sim.system.wave.precision == prec
            kernel = sim.system.wave.kernel_parameters()
            assert (kernel is None) == (backend == "numpy")
            assert kernel is None or kernel[0] == {"double": "irregular", "single": "irregular_single"}[prec]
    raw["wave"]["precision"] = "half"
    with pytest.raises(SceneError, match=r"wave\.precision = 'half' is refused: accepted .*'double'.*'single'"):
        scene_from_dict(raw)
    with pytest.raises(SceneError, match=r"wave\.precision = 'float32'"):
        make_wave("jonswap", 0.0, 0.0, 0.0, 40.0, Hs=2.0, Tp=7.0, precision="float32")
    w = make_wave("jonswap", 0.0, 0.0, 0.0, 40.0, Hs=2.0, Tp=7.0)
    assert w.precision == "double"
    with pytest.raises(SceneError, match=r"wave\.precision = 'f4'"):
        w.precision = "f4"
    assert w.precision == "double"
    # a regular wave takes the key and is evaluated in double (one sin/cos a point: nothing to gain)
    airy = make_wave("airy", 1.0, 6.0, 0.0, 40.0, precision="single")
    assert np.array_equal(airy.kinematics(np.array([[3.0, 1.0, -2.0]]), 1.3)[0],
                          make_wave("airy", 1.0, 6.0, 0.0, 40.0).kinematics(np.array([[3.0, 1.0, -2.0]]), 1.3)[0])
