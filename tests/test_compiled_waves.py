"""The compiled wave and current kernels (``model.compiled.waves``) against the numpy reference.

Random points over several wavelengths and from below the seabed to above the crest, every
regular theory, both stretchings, ramp on (before, during, after) and off, headings all round;
the current profiles; NaN, empty and single-point inputs. The compiled path must equal the numpy
one to round-off (1e-13 of the largest value). ``tests/test_waves.py`` (closed forms, Fenton's
table, PDE checks) is run a second time here with every regular wave on the compiled kernel.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import test_irregular_waves
import test_waves
from model import compiled
from model.current import Current
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator
from model.waves import IrregularWave, make_wave
from model.waves.base import Wave

TOL = 1e-13
H, T, DEPTH = 3.0, 8.5, 22.0


def close(a: np.ndarray, b: np.ndarray, tol: float = TOL) -> bool:
    """|a - b| <= tol of the largest |b| (NaN fails)."""
    scale = max(float(np.abs(b).max()) if b.size else 0.0, 1e-300)
    return bool(np.all(np.abs(a - b) <= tol * scale))


def random_points(rng: np.random.Generator, m: int, depth: float = DEPTH) -> np.ndarray:
    """m points over ±3 wavelengths, z from 5 m below the seabed to 3 m above the crest, and
    the special heights: seabed, still-water level, crest height."""
    p = np.column_stack((rng.uniform(-300, 300, m), rng.uniform(-300, 300, m),
                         rng.uniform(-depth - 5.0, 5.0, m)))
    p[:6, 2] = [-depth, -depth - 1e-9, 0.0, H / 2, -depth - 100.0, 2 * H]
    return p


def both(wave: Wave, fn):
    wave.use_compiled(False)
    ref = fn()
    wave.use_compiled(True)
    assert wave.compiled
    out = fn()
    wave.use_compiled(False)
    return ref, out


@pytest.mark.parametrize("direction", [0.0, 67.5, 90.0, 180.0, 245.0, -30.0])
@pytest.mark.parametrize("ramp_time", [0.0, 10.0])
@pytest.mark.parametrize("stretching", ["wheeler", "clip"])
@pytest.mark.parametrize("theory", ["airy", "stokes2"])
def test_kinematics_equal_numpy(theory, stretching, ramp_time, direction):
    rng = np.random.default_rng(11)
    w = make_wave(theory, H, T, direction, DEPTH, ramp_time=ramp_time, phase_deg=37.0,
                  stretching=stretching)
    p = random_points(rng, 400)
    for t in (-1.0, 0.0, 3.7, 10.0, 123.4):          # before, at the start, inside, end, after the ramp
        (v0, a0), (v1, a1) = both(w, lambda: w.kinematics(p, t))
        assert close(v1, v0) and close(a1, a0), (t, np.abs(v1 - v0).max(), np.abs(a1 - a0).max())
        # the other stretching, asked for explicitly
        other = "clip" if stretching == "wheeler" else "wheeler"
        (v0, a0), (v1, a1) = both(w, lambda: w.kinematics(p, t, other))
        assert close(v1, v0) and close(a1, a0), t


@pytest.mark.parametrize("theory", ["airy", "stokes2"])
def test_elevation_equal_numpy_and_broadcasts(theory):
    rng = np.random.default_rng(3)
    w = make_wave(theory, H, T, 67.5, DEPTH, ramp_time=8.0, phase_deg=-20.0)
    x, y = rng.uniform(-200, 200, (2, 50))
    tt = rng.uniform(-2.0, 30.0, 50)
    for args in ((x, y, 4.2), (x[:, None], y[None, :], tt[None, :]), (1.5, -2.0, 5.0),
                 (x, 0.0, tt), (np.zeros(0), np.zeros(0), 1.0)):
        e0, e1 = both(w, lambda: w.elevation(*args))
        assert e1.shape == e0.shape
        assert close(e1, e0), args


@pytest.mark.parametrize("theory", ["airy", "stokes2"])
def test_surface_values_of_the_kernel(theory):
    """The kernel's η at the crest, and its Wheeler velocity just under the crest equal to the
    linear still-water-level value (independent closed forms, not the numpy path)."""
    w = make_wave(theory, H, T, 0.0, DEPTH)
    w.use_compiled(True)
    eps, k = 0.5 * w.k * H, w.k
    crest = H / 2 if theory == "airy" else (eps + eps**2 * w.coefficients()["B22"]) / k
    assert w.elevation(0.0, 0.0, 0.0) == pytest.approx(crest, rel=1e-14)
    v, _ = w.kinematics([0.0, 0.0, crest - 1e-9], 0.0)
    kh = k * DEPTH
    u_swl = 0.5 * H * w.omega / math.tanh(kh)           # first order at z' = 0
    if theory == "stokes2":
        u_swl += w.omega / k * 2 * eps**2 * 0.75 / math.tanh(kh) / math.sinh(kh)**2 \
            * math.cosh(2 * kh) / math.sinh(2 * kh)
    assert v[0] == pytest.approx(u_swl, rel=1e-7)


@pytest.mark.parametrize("current_kind", ["uniform", "profile"])
@pytest.mark.parametrize("theory", ["airy", "stokes2"])
def test_fluid_kinematics_with_current(theory, current_kind):
    rng = np.random.default_rng(5)
    w = make_wave(theory, H, T, 30.0, DEPTH, ramp_time=5.0)
    p = random_points(rng, 200)
    cur = Current(0.4, 110.0, profile="power", depth=DEPTH)
    base = np.array([0.1, -0.2, 0.0]) if current_kind == "uniform" else cur.velocity(p)

    def run():
        c = base if base.ndim == 1 else base.copy()
        return w.fluid_kinematics(p, 2.1, c, want_elevation=True)

    (v0, a0, e0), (v1, a1, e1) = both(w, run)
    assert close(v1, v0) and close(a1, a0) and close(e1, e0)
    wave_only = w.kinematics(p, 2.1)[0]
    assert close(v1 - wave_only, np.broadcast_to(base, v1.shape), 1e-12)


def test_compiled_wave_propagates_nan_and_handles_empty():
    w = make_wave("stokes2", H, T, 10.0, DEPTH)
    w.use_compiled(True)
    v, a = w.kinematics(np.array([[0.0, 0.0, np.nan], [np.nan, 0.0, -3.0], [1.0, 2.0, -3.0]]), 1.0)
    assert np.isnan(v[:2]).all() and np.isnan(a[:2]).all() and np.isfinite(v[2]).all()
    v, a = w.kinematics(np.zeros((0, 3)), 1.0)
    assert v.shape == a.shape == (0, 3)
    v, a = w.kinematics([0.0, 0.0, -1.0], 1.0)
    assert v.shape == a.shape == (3,)


def test_ramp_kernel_equals_numpy_ramp():
    w = make_wave("airy", 1.0, 6.0, 0.0, 20.0, ramp_time=7.0)
    for t in (-3.0, 0.0, 1e-9, 2.0, 3.5, 6.999, 7.0, 50.0):
        r0, dr0 = w.ramp(t)
        r1, dr1 = compiled.waves.ramp(t, 7.0)
        assert r1 == pytest.approx(float(r0), abs=1e-16) and dr1 == pytest.approx(float(dr0), abs=1e-16)
    assert compiled.waves.ramp(3.0, 0.0) == (1.0, 0.0)


@pytest.mark.parametrize("current", [
    Current(0.5, 30.0, profile="power", exponent=7.0, depth=DEPTH),
    Current(0.5, -100.0, profile="power", exponent=2.5, depth=DEPTH),
    Current(0.0, 0.0, profile="table", depth=DEPTH,
            table=((0.0, 0.6, 10.0), (-5.0, 0.4, 40.0), (-12.0, 0.3, 90.0), (-22.0, 0.0, 90.0))),
    Current(0.0, 0.0, profile="table", depth=DEPTH, table=((-20.0, 0.1, 0.0), (-2.0, 0.2, 180.0))),
], ids=["power7", "power2.5", "table4", "table2-increasing"])
def test_current_kernels_equal_numpy(current):
    rng = np.random.default_rng(9)
    p = random_points(rng, 300)
    p[6:10, 2] = [-5.0, -12.0, -20.0, -2.0]            # exactly on table rows
    ref, out = current.velocity(p), current.velocity(p, compiled=True)
    assert close(out, ref)
    assert close(current.velocity(p[0], compiled=True), ref[0])
    nan = current.velocity(np.array([[0.0, 0.0, np.nan]]), compiled=True)
    assert np.isnan(nan[0, :2]).all()
    assert current.velocity(np.zeros((0, 3)), compiled=True).shape == (0, 3)


SEAS = {"long-crested": dict(Hs=3.0, Tp=8.5), "spread": dict(Hs=2.0, Tp=6.0, spreading=15.0, seed=3),
        "deep": dict(Hs=0.3, Tp=2.5)}


@pytest.mark.parametrize("ramp_time", [0.0, 10.0])
@pytest.mark.parametrize("stretching", ["wheeler", "clip"])
@pytest.mark.parametrize("sea", list(SEAS))
def test_irregular_kinematics_equal_numpy_double(sea, stretching, ramp_time):
    """The compiled sum in double against the numpy double kernel to round-off of 200 terms;
    in single precision (``wave.precision``), the compiled float lanes and the numpy float32
    kernel each against that double reference to 1e-6 of the largest value (float32's 6e-8
    per operation over a 200-term sum), and the elevation output in double either way."""
    rng = np.random.default_rng(13)
    w = make_wave("jonswap", 0.0, 0.0, 67.5, DEPTH, ramp_time=ramp_time, stretching=stretching,
                  **SEAS[sea])
    assert isinstance(w, IrregularWave)
    assert sea != "deep" or w.wavenumbers.size > 0 and (w.wavenumbers * DEPTH).max() > 36.0
    p = random_points(rng, 150)
    cur = np.array([0.2, 0.1, 0.0])
    for t in (-1.0, 3.7, 456.7):
        w.precision = "double"
        (v0, a0), (v1, a1) = both(w, lambda: w.kinematics(p, t))
        assert close(v1, v0, 1e-12) and close(a1, a0, 1e-12), t
        (_, _, e0), _ = both(w, lambda: w.fluid_kinematics(p, t, cur, True))
        elev = w.elevation(p[:, 0], p[:, 1], t)
        w.precision = "single"
        (vs, as_), (v1, a1) = both(w, lambda: w.kinematics(p, t))
        for v, a in ((vs, as_), (v1, a1)):          # numpy float32, then the compiled lanes
            assert close(v, v0, 1e-6) and close(a, a0, 1e-6), t
            if np.abs(v0).max() > 0.0:              # (before a ramp: zero in both)
                assert not close(v, v0, 1e-14), t   # the single sums ran, not the double ones
        (_, _, es), (v2, a2, e1) = both(w, lambda: w.fluid_kinematics(p, t, cur, True))
        assert close(e1, e0, 1e-6) and close(es, e0, 1e-6)     # the kinematics' own eta
        assert close(v2 - cur, v0, 1e-6) and close(a2, a0, 1e-6)
        e2, e3 = both(w, lambda: w.elevation(p[:, 0], p[:, 1], t))
        assert close(e2, elev, 1e-12) and close(e3, elev, 1e-12)


@pytest.mark.parametrize("isa", ["base", "avx2"])
def test_vector_sincos_and_exp_equal_libm(isa):
    """The wave kernels' own sin/cos and exp polynomials (the SSE2 build's and the AVX2 + FMA
    build's) against numpy's libm to a few ulp: quadrant boundaries, both signs, up to the 1e5
    rad beyond which the kernel calls libm."""
    if isa == "avx2" and not cpu_has_avx2():
        pytest.skip("the CPU has no AVX2: one build of the kernels runs here")
    assert compiled.waves.vector_isa(isa) == isa
    try:
        check_vector_sincos_and_exp()
    finally:
        compiled.waves.vector_isa("avx2")


def check_vector_sincos_and_exp() -> None:
    rng = np.random.default_rng(4)
    x = np.concatenate((rng.uniform(-10, 10, 4000), rng.uniform(-1e5, 1e5, 4000),
                        np.arange(-8, 9) * (math.pi / 4), [0.0, -0.0, 1e-300, math.pi / 2 * 3]))
    assert x.size % 4 == 1      # not a whole number of vectors: the last value in a padded one
    s, c = np.empty_like(x), np.empty_like(x)
    compiled.waves.vector_sincos(x, s, c)
    assert np.abs(s - np.sin(x)).max() < 4e-16 and np.abs(c - np.cos(x)).max() < 4e-16
    e = np.concatenate((-rng.uniform(0, 700, 3999), [0.0, -1e-300, -0.5 * math.log(2), -708.0]))
    assert e.size % 4 == 3
    out = np.empty_like(e)
    compiled.waves.vector_exp(e, out)
    ref = np.exp(e)
    assert np.all(np.abs(out - ref) <= 3 * np.spacing(ref))          # within 3 ulp
    deep = np.array([-709.0, -1e4])
    compiled.waves.vector_exp(deep, out[:2])
    assert 0.0 < out[0] < 1e-300 and 0.0 < out[1] < 1e-300     # clamped, never 0 (e^{-2kh}/e^{kz})
    nan = np.array([np.nan, 1.0])
    compiled.waves.vector_sincos(nan, s[:2], c[:2])
    assert np.isnan(s[0]) and np.isnan(c[0]) and s[1] == pytest.approx(math.sin(1.0), abs=4e-16)
    compiled.waves.vector_exp(np.array([np.nan, -1.0]), out[:2])
    assert np.isnan(out[0])
    with pytest.raises(ValueError):
        compiled.waves.vector_exp(np.zeros(3), np.zeros(4))


@pytest.mark.parametrize("isa", ["base", "avx2"])
def test_single_precision_sincos_and_exp_equal_libm(isa):
    """The single-precision sea's sin/cos (the phase reduced to a quadrant in double, then
    float polynomials) and e^x against libm in double: within 1.5 float ulp of 1 (1.8e-7), the
    relative error of e^x within 2 float ulp; e^x clamped at -87 (never 0: e^{-2kh}/e^{kz}
    stays finite); NaN propagated; every length (the last values in a padded vector)."""
    if isa == "avx2" and not cpu_has_avx2():
        pytest.skip("the CPU has no AVX2: one build of the kernels runs here")
    assert compiled.waves.vector_isa(isa) == isa
    try:
        rng = np.random.default_rng(5)
        x = np.concatenate((rng.uniform(-10, 10, 4000), rng.uniform(-1e5, 1e5, 4000),
                            np.arange(-8, 9) * (math.pi / 4), [0.0, -0.0, math.pi / 2 * 3, np.nan]))
        assert x.size % 8 == 5
        s, c = np.empty(x.size, np.float32), np.empty(x.size, np.float32)
        compiled.waves.vector_sincos_single(x, s, c)
        ok = ~np.isnan(x)
        assert np.isnan(s[~ok]).all() and np.isnan(c[~ok]).all()
        assert np.abs(s[ok] - np.sin(x[ok])).max() < 1.8e-7 and np.abs(c[ok] - np.cos(x[ok])).max() < 1.8e-7
        assert np.abs(s[ok] - np.sin(x[ok])).max() > 1e-9       # float arithmetic, not double
        e = np.concatenate((-rng.uniform(0, 87, 3999), [0.0, -0.5 * math.log(2), -86.9])).astype(np.float32)
        out = np.empty_like(e)
        compiled.waves.vector_exp_single(e, out)
        ref = np.exp(e.astype(float))
        assert np.abs(out / ref - 1.0).max() < 2 * 1.2e-7
        deep = np.array([-88.0, -1e4, np.nan], np.float32)
        compiled.waves.vector_exp_single(deep, out[:3])
        assert 1e-38 < out[0] < 2e-38 and 1e-38 < out[1] < 2e-38 and np.isnan(out[2])
        with pytest.raises(ValueError):
            compiled.waves.vector_exp_single(np.zeros(3, np.float32), np.zeros(4, np.float32))
    finally:
        compiled.waves.vector_isa("avx2")


@pytest.mark.parametrize("sea", list(SEAS))
def test_single_precision_builds_agree(sea):
    """The single-precision sums on eight float lanes (AVX2 + FMA) and on four (SSE2): the same
    components in the same groups of eight, so they differ by FMA's rounding only, within
    float32's 1e-6 of the largest value; NaN in the same lanes. A bad float table is refused."""
    if not cpu_has_avx2():
        pytest.skip("the CPU has no AVX2: one build of the kernels runs here")
    rng = np.random.default_rng(22)
    w = make_wave("jonswap", 0.0, 0.0, 67.5, DEPTH, ramp_time=10.0, precision="single", **SEAS[sea])
    assert w.precision == "single"
    w.use_compiled(True)
    p = random_points(rng, 40)
    p[7] = np.nan
    try:
        got = []
        for isa in ("base", "avx2"):
            assert compiled.waves.vector_isa(isa) == isa
            got.append([a.copy() for a in w.fluid_kinematics(p, 456.7, np.zeros(3), True)])
        for x0, x1 in zip(*got):
            assert np.array_equal(np.isnan(x0), np.isnan(x1)) and np.isnan(x0[7]).all()
            ok = ~np.isnan(x0)
            assert close(x1[ok], x0[ok], 1e-6)
        w.use_compiled(True)
        kind, (comp, rows), wheeler = w.kernel_parameters()
        assert kind == "irregular_single" and wheeler and rows.dtype == np.float32
        assert rows.shape == (13, comp.shape[1]) and comp.shape[1] % 8 == 0
        v, a, e = np.empty((2, 3)), np.empty((2, 3)), np.empty(2)
        for bad in (rows[:12].copy(), rows[:, :-8].copy()):
            with pytest.raises(ValueError, match="single"):
                compiled.waves.irregular(p[:2].copy(), 1.0, comp, DEPTH, 0.0, True, False, 0.0, 0.0,
                                         v, a, e, np.empty((3, comp.shape[1])), bad)
    finally:
        compiled.waves.vector_isa("avx2")
        w.use_compiled(False)


def cpu_has_avx2() -> bool:
    """AVX2 and FMA by the CPU's own word (Linux ``/proc/cpuinfo``), not the kernel's check."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split() for line in f if line.startswith("flags")), [])
    except OSError:
        return False
    return "avx2" in flags and "fma" in flags


def test_vector_kernels_follow_the_cpu():
    """The AVX2 + FMA kernels run where the CPU has both (the default), the SSE2 ones on request."""
    assert compiled.waves.vector_isa() == ("avx2" if cpu_has_avx2() else "base")
    try:
        assert compiled.waves.vector_isa("base") == "base"
        assert compiled.waves.vector_isa() == "base"
    finally:
        compiled.waves.vector_isa("avx2")
    with pytest.raises(ValueError, match="vector_isa"):
        compiled.waves.vector_isa("avx512")


@pytest.mark.parametrize("stretching", ["wheeler", "clip"])
@pytest.mark.parametrize("kind", ["airy", "stokes2", "long-crested", "spread", "deep"])
def test_avx2_and_sse2_kernels_agree(kind, stretching):
    """The two builds of wave_kernels.h (four lanes with FMA on AVX2, two on SSE2) on the same
    points and times: velocity, acceleration and elevation to round-off (FMA's single rounding),
    as each is held to numpy (a regular wave 1e-13 of the largest value, a sea's sum of 200
    terms 1e-12), every point count mod 4 (the regular wave's spare lanes), NaN in the same
    lanes."""
    if not cpu_has_avx2():
        pytest.skip("the CPU has no AVX2: one build of the kernels runs here")
    rng = np.random.default_rng(21)
    if kind in SEAS:
        w = make_wave("jonswap", 0.0, 0.0, 67.5, DEPTH, ramp_time=10.0, stretching=stretching,
                      **SEAS[kind])
    else:
        w = make_wave(kind, H, T, 67.5, DEPTH, ramp_time=10.0, stretching=stretching)
    w.use_compiled(True)
    cur = np.array([0.2, 0.1, 0.0])
    tol = 1e-12 if kind in SEAS else TOL
    try:
        for m in (1, 2, 3, 4, 5, 150):
            p = random_points(rng, max(m, 6))[:m]
            for t in (3.7, 456.7):
                got = []
                for isa in ("base", "avx2"):
                    assert compiled.waves.vector_isa(isa) == isa
                    v, a, e = w.fluid_kinematics(p, t, cur, True)
                    got.append((v.copy(), a.copy(), e.copy(), w.elevation(p[:, 0], p[:, 1], t)))
                for x0, x1 in zip(*got):
                    assert np.array_equal(np.isnan(x0), np.isnan(x1))
                    ok = ~np.isnan(x0)
                    assert close(x1[ok], x0[ok], tol), (kind, m, t)
    finally:
        compiled.waves.vector_isa("avx2")


@pytest.mark.parametrize("wave", [{"theory": "stokes2", "height": 2.0, "period": 7.0, "direction": 30.0},
                                  {"theory": "jonswap", "Hs": 2.0, "Tp": 7.0, "direction": 30.0,
                                   "spreading": 10.0, "ramp_time": 5.0}])
def test_the_one_kernel_f_agrees_on_both_kernels(wave):
    """The f kernel's own copy of the wave kernels (``model.compiled.explicit``), AVX2 + FMA
    against SSE2, on the single line in waves: the accelerations to round-off (1e-12 of the
    largest: the drag's quadratic relative velocity and the line's stiff springs around the
    kinematics), the kinematic rows (the velocities) bit for bit."""
    if not cpu_has_avx2():
        pytest.skip("the CPU has no AVX2: one build of the kernels runs here")
    raw = tomllib.loads(load_scene("single_line").source)
    raw["wave"] = wave
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    s, x = sim.system, sim.solver.x.copy()
    x[s.layout.s_vel] += np.random.default_rng(5).normal(0.0, 0.3, s.layout.s_vel.stop - s.layout.s_vel.start)
    assert s.compiled_rhs() is not None
    try:
        got = []
        for isa in ("base", "avx2"):
            assert compiled.explicit.vector_isa(isa) == isa
            got.append(np.array(s.fun(7.3, x)))
        vel = s.layout.s_vel
        assert close(got[1][vel], got[0][vel], 1e-12)
        pos = s.layout.s_pos
        assert got[0][pos].tobytes() == got[1][pos].tobytes()
    finally:
        compiled.explicit.vector_isa("avx2")


def test_irregular_far_from_the_origin_uses_full_reduction():
    """Points where k·x exceeds 1e5 rad (the kernel's libm branch) equal the numpy kernel."""
    w = make_wave("jonswap", 0.0, 0.0, 20.0, DEPTH, Hs=2.0, Tp=8.0)
    w.precision = "double"
    p = np.array([[2e5, 1e5, -3.0], [-3e5, 0.0, -10.0], [10.0, 0.0, -1.0]])
    (v0, a0), (v1, a1) = both(w, lambda: w.kinematics(p, 7.0))
    assert close(v1, v0, 1e-10) and close(a1, a0, 1e-10)


def test_irregular_compiled_nan_and_empty():
    w = make_wave("jonswap", 0.0, 0.0, 0.0, DEPTH, Hs=2.0, Tp=8.0)
    w.use_compiled(True)
    v, a = w.kinematics(np.array([[0.0, 0.0, np.nan], [1.0, 2.0, -3.0]]), 1.0)
    assert np.isnan(v[0]).all() and np.isnan(a[0]).all() and np.isfinite(v[1]).all()
    assert w.kinematics(np.zeros((0, 3)), 1.0)[0].shape == (0, 3)
    assert w.elevation(np.zeros(0), np.zeros(0), 1.0).shape == (0,)


def _scene(backend: str, current: dict):
    raw = tomllib.loads(load_scene("single_line").source)
    raw["wave"] = {"theory": "stokes2", "height": 2.0, "period": 7.0, "direction": 30.0}
    raw["current"] = current
    raw.setdefault("solver", {})["backend"] = backend
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    return sim.system


def test_compiled_waves_are_the_default():
    raw = tomllib.loads(load_scene("single_line").source)
    raw["wave"] = {"theory": "airy", "height": 1.0, "period": 7.0}
    raw.get("solver", {}).pop("backend", None)
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    assert sim.system.backend == "compiled" and sim.system.wave.compiled


@pytest.mark.parametrize("current", [{"speed": 0.3, "direction": 20.0},
                                     {"speed": 0.3, "direction": 20.0, "profile": "power"}],
                         ids=["uniform", "power"])
def test_environment_selects_the_backend(current):
    ref, fast = _scene("numpy", current), _scene("compiled", current)
    assert fast.wave.compiled and not ref.wave.compiled
    rng = np.random.default_rng(2)
    p = random_points(rng, 100, depth=float(ref.depth))
    u0, a0, e0 = ref.fluid_and_elevation(p, 4.0)
    u1, a1, e1 = fast.fluid_and_elevation(p, 4.0)
    assert close(u1, u0) and close(a1, a0) and close(e1, e0)
    assert close(e1, fast.wave.elevation(p[:, 0], p[:, 1], 4.0), 1e-15)
    with fast.steady():
        u, a, e = fast.fluid_and_elevation(p, 4.0)
        assert a is None and not e.any() and close(u, fast.current.velocity(p))


# ------------------------------------------------ test_waves.py and test_irregular_waves.py, compiled
def _compiled_init(original):
    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self.use_compiled(True)
    return init


IMPORTED = (test_waves.__name__, test_irregular_waves.__name__)


@pytest.fixture(autouse=True)
def _waves_on_the_compiled_kernel(request, monkeypatch):
    """The tests imported below run with every wave on the compiled kernel."""
    if request.node.function.__module__ in IMPORTED:
        monkeypatch.setattr(Wave, "__init__", _compiled_init(Wave.__init__))
        monkeypatch.setattr(IrregularWave, "__init__", _compiled_init(IrregularWave.__init__))
    yield


@pytest.fixture(scope="module")
def record():
    """test_irregular_waves' 3-hour record, elevation by the compiled kernel."""
    m = test_irregular_waves
    sea = m.JonswapWave(m.HS, m.TP, m.H, gamma=3.3, seed=11)
    sea.use_compiled(True)
    assert sea.compiled
    t = np.arange(0.0, m.DURATION, m.DT)
    return sea, t, sea.elevation(0.0, 0.0, t)


for _module in (test_waves, test_irregular_waves):
    for _name in dir(_module):
        _test = getattr(_module, _name)
        if _name.startswith("test_") and not any(m.name == "slow" for m in getattr(_test, "pytestmark", [])):
            globals()[_name + "_compiled"] = _test


def test_the_imported_waves_really_run_compiled(monkeypatch):
    assert not make_wave("stokes2", 1.0, 6.0, 0.0, 20.0).compiled        # numpy unless selected
    monkeypatch.setattr(Wave, "__init__", _compiled_init(Wave.__init__))   # as the fixture does
    monkeypatch.setattr(IrregularWave, "__init__", _compiled_init(IrregularWave.__init__))
    assert make_wave("stokes2", 1.0, 6.0, 0.0, 20.0).compiled
    assert make_wave("airy", 1.0, 6.0, 0.0, 20.0).compiled
    assert make_wave("jonswap", 0.0, 0.0, 0.0, 20.0, Hs=1.0, Tp=6.0).compiled


@pytest.mark.parametrize("compiled_kernel", [True, False])
def test_single_precision_holds_over_a_storm_and_far_out(compiled_kernel):
    """The phases are reduced in double before they become float: three hours into a storm
    (omega t ~ 1e4 rad) and 2 km from the origin (k x ~ 1e3 rad) the single-precision sums stay
    within 1e-6 of the double ones, as at t = 0 (a float phase would be off by ~1e-3 rad there)."""
    w = make_wave("jonswap", 0.0, 0.0, 30.0, DEPTH, Hs=3.0, Tp=8.5, seed=5)
    w.use_compiled(compiled_kernel)
    rng = np.random.default_rng(8)
    p = np.column_stack((rng.uniform(1500.0, 2500.0, 64), rng.uniform(-2000.0, -1000.0, 64),
                         rng.uniform(-DEPTH, 1.0, 64)))
    try:
        for t in (0.0, 3 * 3600.0 - 0.37):
            w.precision = "double"
            v0, a0 = w.kinematics(p, t)
            w.precision = "single"
            v1, a1 = w.kinematics(p, t)
            assert close(v1, v0, 1e-6) and close(a1, a0, 1e-6), t
    finally:
        w.use_compiled(False)
