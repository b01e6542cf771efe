"""numba kernels for the 20x20 net against the numpy path: a measured go/no-go (not a test).

    .venv/bin/python benchmarks/net_kernels.py [--repeats 300] [--rounds 25]
                                               [-o benchmarks/results/net_kernels.md]

Needs numba (``pip install numba==0.68.1``); it is not a dependency of the package. The kernels
below compute what ``model.net.system.NetSystem.evaluate`` and ``model.net.jacobian.NetJacobian``
compute for ``hydrodynamics = "morison"``, as loops over twines, twine ends and knots (one
dispatch instead of ~100 numpy calls on ~1000-element arrays): tension-only twine springs
(``model.forces.springs``: T = k (L - L0) + c rate while taut), their scatter to the knots,
half-segment Morison drag at both knot ends (``cylinder_drag``, fraction 1/4), knot sphere drag,
weight, fluid inertia and dx; and the Jacobian blocks in ``NetJacobian``'s source order, summed
into its knot-pair blocks by its precomputed index arrays and gathered into its CSR data order.
The fluid kinematics (current, waves) stay numpy. ``NumbaNetSystem`` plugs them into the
Simulator through ``model.net.kind.KIND`` (as ``benchmarks/net_cost.py`` swaps systems).

Measured, on ``model/scenes/net_20x20.toml`` (400 knots, 760 twines, 2400 states):

* compile: in fresh interpreters sharing an empty ``NUMBA_CACHE_DIR``, CPU s of ``import numba``
  and of the first ``f`` and Jacobian calls, cold (compiling) and cached;
* per call, ms: ``f``, the Jacobian and its 3N x 3N form (``acceleration``), best of
  ``--repeats`` process-CPU timings at the state after 1 s, in current and in the benchmark's
  wave (airy H 2 m, T 6 s), and numba - numpy (f relative to each row's sum of term magnitudes,
  the Jacobian's CSR data relative to its largest entry);
* end to end through ``model.simulator.Simulator`` (static initialisation not counted), 10 s in
  that wave: sdirk rtol 1e-2, atol 1e-4, max_step 1 s at 1 s communication steps (the benchmark
  to improve) and the scene's rtol 1e-4, atol 1e-6, max_step 0.05 s at 0.1 s steps;
  ``--rounds`` interleaved rounds: best and median CPU, RTF = 10 s / best CPU, the counters and
  the outputs' largest difference (net.tension_max, net.force[1]) relative to their peak.

Process CPU time (``time.process_time``) throughout: the machine is shared.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np
from numba import njit

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import model.net.kind as net_kind  # noqa: E402
from model.forces.springs import SpringState  # noqa: E402
from model.jacobian_blocks import csr_from_structure  # noqa: E402
from model.net.jacobian import NetJacobian  # noqa: E402
from model.net.system import NetEvaluation, NetSystem  # noqa: E402
from model.scene import load_scene, scene_from_dict  # noqa: E402
from model.simulator import Simulator  # noqa: E402

sys.path.insert(0, str(REPO / "benchmarks"))
from common import best_ms, machine, timed_run  # noqa: E402

# ------------------------------------------------------------------------------- the kernels
_PI = np.pi


@njit(cache=True)
def net_rhs(x, sp_pos, sp_vel, uf, af, a, b, L0, k, c, end_seg, end_knot, end_d, end_cdt,
            end_cdn, knot_c, weight, fluid_inertia, mass_eff, rho):
    """(dx, P, V, length, tangent, taut, tension, rel_vel, point_force, hydro) of one f call.

    x (6N,) state [positions | velocities]; sp_pos, sp_vel (S_p, 3) supports; uf, af (N, 3)
    fluid velocity and acceleration at the knots; a, b (S,) segment end points; L0, k, c (S,)
    unstretched length, stiffness, damping; end_* (E,) Morison half segments; knot_c (N,)
    1/2 ρ Cd π d²/4 of the knots (zeros: no knot drag); weight, fluid_inertia, mass_eff (N,).
    """
    N, S = uf.shape[0], a.shape[0]
    P = np.concatenate((x[:3 * N].reshape(N, 3), sp_pos))
    V = np.concatenate((x[3 * N:].reshape(N, 3), sp_vel))
    length, tension, taut = np.empty(S), np.empty(S), np.empty(S, np.bool_)
    tangent, rel_vel = np.empty((S, 3)), np.empty((S, 3))
    Fp = np.zeros_like(P)
    for s in range(S):               # springs, F_a = T t, F_b = -F_a
        ia, ib = a[s], b[s]
        L = 0.0
        for j in range(3):
            tangent[s, j] = P[ib, j] - P[ia, j]
            rel_vel[s, j] = V[ib, j] - V[ia, j]
            L += tangent[s, j] * tangent[s, j]
        L = np.sqrt(L)
        Ls = max(L, 1e-12)
        rate = 0.0
        for j in range(3):
            tangent[s, j] /= Ls
            rate += tangent[s, j] * rel_vel[s, j]
        length[s], taut[s] = L, L > L0[s]
        T = k[s] * (L - L0[s]) + c[s] * rate if taut[s] else 0.0
        tension[s] = T
        for j in range(3):
            Fp[ia, j] += T * tangent[s, j]
            Fp[ib, j] -= T * tangent[s, j]
    hydro = np.zeros((N, 3))
    u, un = np.empty(3), np.empty(3)
    for e in range(end_seg.shape[0]):     # half-segment drag, fraction 1/4
        s, kn = end_seg[e], end_knot[e]
        sd, nm = 0.0, 0.0
        for j in range(3):
            u[j] = uf[kn, j] - V[kn, j]
            sd += u[j] * tangent[s, j]
        for j in range(3):
            un[j] = u[j] - sd * tangent[s, j]
            nm += un[j] * un[j]
        ft = 0.25 * rho * end_cdt[e] * _PI * end_d[e] * length[s] * abs(sd) * sd
        fn = 0.25 * rho * end_cdn[e] * end_d[e] * length[s] * np.sqrt(nm)
        for j in range(3):
            hydro[kn, j] += ft * tangent[s, j] + fn * un[j]
    dx = np.empty(6 * N)
    for i in range(N):                    # knot drag, weight, fluid inertia
        m2 = 0.0
        for j in range(3):
            u[j] = uf[i, j] - V[i, j]
            m2 += u[j] * u[j]
        q = knot_c[i] * np.sqrt(m2)
        for j in range(3):
            hydro[i, j] += q * u[j]
            F = Fp[i, j] + hydro[i, j] + fluid_inertia[i] * af[i, j] + (weight[i] if j == 2 else 0.0)
            dx[3 * i + j] = V[i, j]
            dx[3 * N + 3 * i + j] = F / mass_eff[i]
    return dx, P, V, length, tangent, taut, tension, rel_vel, Fp, hydro


@njit(cache=True)
def _put(v, o, M):
    """Store the 3x3 block M at v[o:o + 9] (row-major, as ``ravel`` of a (·, 3, 3) array)."""
    for i in range(3):
        for j in range(3):
            v[o + 3 * i + j] = M[i, j]


@njit(cache=True)
def net_jac_sums(N, V, uf, length, tangent, taut, tension, rel_vel, k, c, end_seg, end_knot,
                 end_d, end_cdt, end_cdn, knot_c, has_knot, rho, blk_tgt, blk_src, blk_sign,
                 inv_m, U, v):
    """(2 U 9,) dacc/dq and dacc/du per knot pair (``NetJacobian._sums`` raveled).

    Block sources, in ``NetJacobian``'s order: Kp (S), Kv (S), drag d/dp_b (E), drag d/du (E),
    knot drag d/du (N, if has_knot); each 9 values row-major, written into the work array v.
    blk_* (B,): the block additions (target pair block, source block, sign), in the order of
    ``NetJacobian``'s sorted targets, so each entry sums its terms in the same order.
    """
    S, E = length.shape[0], end_seg.shape[0]
    I3 = np.eye(3)
    t = np.empty(3)
    dvP = np.empty(3)
    M = np.empty((3, 3))
    M2 = np.empty((3, 3))
    # ---- springs: Kp = t (k t + c dv^T proj / L)^T + (T / L) proj, Kv = c t t^T, taut only
    for s in range(S):
        if not taut[s]:
            for r in range(9):
                v[9 * s + r] = 0.0
                v[9 * (S + s) + r] = 0.0
            continue
        rL = 1.0 / max(length[s], 1e-12)
        for i in range(3):
            t[i] = tangent[s, i]
        dvt = rel_vel[s, 0] * t[0] + rel_vel[s, 1] * t[1] + rel_vel[s, 2] * t[2]
        for j in range(3):       # dv^T (I - t t^T) / L
            dvP[j] = (rel_vel[s, j] - dvt * t[j]) * rL
        TL = tension[s] * rL
        for i in range(3):
            for j in range(3):
                M[i, j] = t[i] * (k[s] * t[j] + c[s] * dvP[j]) + TL * (I3[i, j] - t[i] * t[j])
                M2[i, j] = c[s] * (t[i] * t[j])
        _put(v, 9 * s, M)
        _put(v, 9 * (S + s), M2)
    # ---- half-segment drag (cylinder_drag_jacobian, fraction 1/4)
    o2, o3 = 9 * 2 * S, 9 * (2 * S + E)
    u = np.empty(3)
    un = np.empty(3)
    Dn = np.empty((3, 3))
    dFdt = np.empty((3, 3))
    w = np.empty(3)
    for e in range(E):
        s, kn = end_seg[e], end_knot[e]
        for i in range(3):
            u[i] = uf[kn, i] - V[kn, i]
            t[i] = tangent[s, i]
        sd = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
        for i in range(3):
            un[i] = u[i] - sd * t[i]
        nm = np.sqrt(un[0] * un[0] + un[1] * un[1] + un[2] * un[2])
        Lr = length[s]
        ct = 0.25 * rho * end_cdt[e] * _PI * end_d[e] * Lr
        cn = 0.25 * rho * end_cdn[e] * end_d[e] * Lr
        safe = max(nm, 1e-12)
        # Dn = d(|u_n| u_n)/du_n = |u_n| I + u_n u_n^T / |u_n|; w = Dn t
        ris = 1.0 / safe
        ut = (un[0] * t[0] + un[1] * t[1] + un[2] * t[2]) * ris
        for i in range(3):
            w[i] = nm * t[i] + un[i] * ut
            for j in range(3):
                Dn[i, j] = nm * I3[i, j] + (un[i] * ris) * un[j]
        cts = ct * abs(sd)
        # dF/du = 2 ct |s| t t^T + cn Dn (I - t t^T);
        # dF/dt = ct |s| (s I + 2 t u^T) - cn Dn (s I + t u^T), Dn (I - t t^T) = Dn - w t^T
        for i in range(3):
            for j in range(3):
                M2[i, j] = 2.0 * cts * (t[i] * t[j]) + cn * (Dn[i, j] - w[i] * t[j])
                dFdt[i, j] = (cts * (sd * I3[i, j] + 2.0 * (t[i] * u[j]))
                              - cn * (sd * Dn[i, j] + w[i] * u[j]))
        rL = 1.0 / max(Lr, 1e-12)
        fn = cn * nm
        # d/dp_b = dF/dt (I - t t^T) / L + (F / L) t^T
        for i in range(3):
            FL = (cts * sd * t[i] + fn * un[i]) * rL
            dt_ = dFdt[i, 0] * t[0] + dFdt[i, 1] * t[1] + dFdt[i, 2] * t[2]
            for j in range(3):
                M[i, j] = (dFdt[i, j] - dt_ * t[j]) * rL + FL * t[j]
        _put(v, o2 + 9 * e, M)
        _put(v, o3 + 9 * e, M2)
    # ---- knot sphere drag: c (|u| I + u u^T / |u|)
    if has_knot:
        o4 = 9 * (2 * S + 2 * E)
        for n in range(N):
            for i in range(3):
                u[i] = uf[n, i] - V[n, i]
            mag = max(np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), 1e-12)
            for i in range(3):
                for j in range(3):
                    M[i, j] = knot_c[n] * (mag * I3[i, j] + u[i] * u[j] / mag)
            _put(v, o4 + 9 * n, M)
    # ---- sum into knot pairs (same order as NetJacobian's bincount), scale rows by 1/m
    KC = np.zeros(2 * U * 9)
    for q in range(blk_tgt.shape[0]):
        bt, bs, sg = 9 * blk_tgt[q], 9 * blk_src[q], blk_sign[q]
        for r in range(9):
            KC[bt + r] += v[bs + r] * sg
    for kind in range(2):
        for p in range(U):
            base = (kind * U + p) * 9
            for r in range(9):
                KC[base + r] *= inv_m[p]
    return KC


@njit(cache=True)
def gather_one(KC, src):
    """CSR data of the state Jacobian: KC with a 1 appended (the dq/dt = v entries), at src."""
    n = KC.shape[0]
    out = np.empty(src.shape[0])
    for i in range(src.shape[0]):
        j = src[i]
        out[i] = 1.0 if j == n else KC[j]
    return out


# ------------------------------------------------------------------- the system using them
def _f64(v) -> np.ndarray:
    return np.ascontiguousarray(v, np.float64)


class NumbaNetSystem(NetSystem):
    """``NetSystem`` (Morison hydrodynamics) whose ``evaluate`` and Jacobian run the kernels."""

    def __init__(self, scene) -> None:
        super().__init__(scene)
        if self.screen:
            raise ValueError("the numba kernels cover hydrodynamics = \"morison\" only")
        sg, N = self.asm.seg, self.N
        knot_c = (0.5 * self.rho * self._knot_cd * np.pi * self._knot_d ** 2 / 4.0
                  if self._has_knot_drag else np.zeros(N))
        i64 = lambda v: np.ascontiguousarray(v, np.int64)      # noqa: E731
        self._k_seg = (i64(sg.a), i64(sg.b), _f64(sg.L0), _f64(sg.k), _f64(sg.c))
        self._k_end = (i64(self._end_seg), i64(self._end_knot), *(_f64(v) for v in self._end_const))
        self._k_knot = (_f64(knot_c), _f64(self.node_weight), _f64(self.node_fluid_inertia),
                        _f64(self.node_mass_eff))
        self.jacobian = NumbaNetJacobian(self)

    def evaluate(self, t: float, x: np.ndarray) -> NetEvaluation:
        x = _f64(x)
        pos = x[self.asm.s_pos].reshape(self.N, 3)
        sp_pos, sp_vel = self.supports(t)
        uf, af = self.fluid(pos, t)              # numpy, as in NetSystem
        dx, P, V, L, tg, taut, T, dv, Fp, hydro = net_rhs(
            x, sp_pos, sp_vel, _f64(uf), _f64(af), *self._k_seg, *self._k_end, *self._k_knot, self.rho)
        return NetEvaluation(t, dx, SpringState(L, tg, taut, T, dv), Fp, P, V, hydro, uf)


class NumbaNetJacobian(NetJacobian):
    """``NetJacobian`` summed and gathered by ``net_jac_sums`` / ``gather_one``."""

    def __init__(self, system: NumbaNetSystem) -> None:
        super().__init__(system)
        first = self._tgt % 9 == 0   # per 3x3 block: one (target, source, sign) addition
        S, E = len(system.asm.seg.a), len(system._end_seg)
        nv = 9 * (2 * S + 2 * E + (system.N if system._has_knot_drag else 0))   # every block
        self._k_args = (self._tgt[first] // 9, self._vsrc[first] // 9, _f64(self._sign[first]),
                        _f64(self._inv_m.ravel()), self.U, np.empty(nv))
        self._k_src = np.ascontiguousarray(self._state[2], np.int64)

    def _sums(self, t: float, x: np.ndarray):
        s = self.sys
        ev = s.evaluate(t, x)
        sp = ev.springs
        KC = net_jac_sums(self.N, ev.V, _f64(ev.uf), sp.length, sp.tangent, sp.taut, sp.tension,
                          sp.rel_vel, s._k_seg[3], s._k_seg[4], *s._k_end, s._k_knot[0],
                          s._has_knot_drag, s.rho, *self._k_args)
        return KC.reshape(2, self.U, 9), ev

    def __call__(self, t: float, x: np.ndarray):
        KC, _ = self._sums(t, x)
        return csr_from_structure(self._state, gather_one(KC.ravel(), self._k_src))


SYSTEMS = {"numpy": NetSystem, "numba": NumbaNetSystem}


def simulator(kernels: str, scene) -> Simulator:
    """An initialised Simulator of the net scene with the system of ``kernels``."""
    saved = net_kind.KIND
    net_kind.KIND = dataclasses.replace(saved, system=SYSTEMS[kernels])   # read by kind_of
    try:
        sim = Simulator(scene)
        sim.initialize(0.0)
    finally:
        net_kind.KIND = saved
    return sim


KERNELS = ("numpy", "numba")
T_RUN = 10.0                                               # [s] simulated per run
WAVE = {"theory": "airy", "height": 2.0, "period": 6.0}
CASES = {  # name: (wave, solver overrides, communication step [s])
    "waves, rtol 1e-2, max_step 1, step 1 s": (WAVE, {"rtol": 1e-2, "atol": 1e-4, "max_step": 1.0}, 1.0),
    "waves, rtol 1e-4, max_step 0.05, step 0.1 s": (WAVE, {"rtol": 1e-4, "atol": 1e-6,
                                                          "max_step": 0.05}, 0.1),
}

# run in a fresh interpreter: CPU seconds of importing numba and of the first f and J calls
COMPILE_PROBE = """
import json, sys, time
t0 = time.process_time()
import numba
t1 = time.process_time()
sys.path.insert(0, "benchmarks")
import net_kernels as nk
s = nk.NumbaNetSystem(nk.scene_from_dict(nk.scene_dict(nk.WAVE)))
x = s.asm.initial_state()
t2 = time.process_time(); s.fun(0.5, x); t3 = time.process_time(); s.jac(0.5, x)
t4 = time.process_time()
print(json.dumps({"import": t1 - t0, "f": t3 - t2, "jac": t4 - t3}))
"""


def scene_dict(wave: dict, solver: dict | None = None, step: float = 0.1) -> dict:
    d = tomllib.loads(load_scene("net_20x20").source)
    d["wave"] = copy.deepcopy(wave)
    d["solver"] = {**d.get("solver", {}), **(solver or {})}
    d["experiment"] = {"start": 0.0, "stop": T_RUN, "step": step}
    return d


def compile_times() -> dict:
    """{"cold": {...}, "cached": {...}} CPU seconds, two fresh interpreters on one cache dir."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(REPO)}
        for name in ("cold", "cached"):
            r = subprocess.run([sys.executable, "-c", COMPILE_PROBE], env=env, cwd=str(REPO),
                               capture_output=True, text=True, check=True)
            out[name] = json.loads(r.stdout.strip().splitlines()[-1])
    return out


def micro(waves: bool, repeats: int) -> dict:
    """Per-call ms of f, jac, acceleration for both kernels, and their differences."""
    wave = WAVE if waves else {"theory": "none"}
    sim = simulator("numpy", scene_from_dict(scene_dict(wave)))
    sim.advance(0.0, 1.0)
    x, t = sim.x.copy(), 1.0
    res, f, J = {}, {}, {}
    for k in KERNELS:
        s = SYSTEMS[k](scene_from_dict(scene_dict(wave)))
        f[k], J[k] = s.fun(t, x), s.jac(t, x)
        res[k] = {"f": best_ms(lambda: s.fun(t, x), repeats),
                  "jac": best_ms(lambda: s.jac(t, x), max(repeats // 5, 5)),
                  "acceleration": best_ms(lambda: s.jacobian.acceleration(t, x), max(repeats // 5, 5))}
    res["err_f"] = float((np.abs(f["numba"] - f["numpy"]) / row_scale(s, t, x)).max())
    res["err_J"] = float(np.abs(J["numba"].data - J["numpy"].data).max() / np.abs(J["numpy"].data).max())
    res["same_pattern"] = bool(np.array_equal(J["numba"].indices, J["numpy"].indices)
                               and np.array_equal(J["numba"].indptr, J["numpy"].indptr))
    return res


def row_scale(s: NetSystem, t: float, x: np.ndarray) -> np.ndarray:
    """Per state row, the sum of the magnitudes of the terms of dx [m/s, m/s^2]: the scale of
    its rounding (a knot at rest in the current has dx ~ 0 from terms of ~1e3 m/s^2)."""
    ev = s.evaluate(t, x)
    N, sg = s.N, s.asm.seg
    fa = np.abs(ev.springs.tension)[:, None] * np.abs(ev.springs.tangent)
    F = np.zeros((s.asm.n_points, 3))
    np.add.at(F, sg.a, fa)
    np.add.at(F, sg.b, fa)
    _, af = s.fluid(ev.P[:N], t)
    F = F[:N] + np.abs(ev.hydro) + np.abs(s.node_fluid_inertia[:, None] * af)
    F[:, 2] += np.abs(s.node_weight)
    return np.concatenate([np.abs(ev.V[:N]).ravel(), (F / s.node_mass_eff[:, None]).ravel()]) + 1e-300


def run(kernels: str, case: str) -> dict:
    wave, solver, step = CASES[case]
    sim = simulator(kernels, scene_from_dict(scene_dict(wave, solver, step)))
    return timed_run(sim, T_RUN, step, ("net.tension_max", "net.force[1]"))


def end_to_end(rounds: int) -> dict:
    """{case: {kernels: [runs]}}, the kernels interleaved round by round, in alternating order
    (a paired round sees about the same load for both)."""
    out = {c: {k: [] for k in KERNELS} for c in CASES}
    for case in CASES:
        for r in range(rounds):
            for k in (KERNELS if r % 2 == 0 else KERNELS[::-1]):
                out[case][k].append(run(k, case))
                print(case, k, f"{out[case][k][-1]['cpu']:.3f} s", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=25)
    ap.add_argument("-o", "--output", default=str(REPO / "benchmarks" / "results" / "net_kernels.md"))
    a = ap.parse_args()
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    load0 = os.getloadavg()
    comp = compile_times()
    print("compile", comp, flush=True)
    mic = {w: micro(w, a.repeats) for w in (False, True)}
    print("micro", mic, flush=True)
    e2e = end_to_end(a.rounds)
    load1 = os.getloadavg()
    write(a, head, comp, mic, e2e, load0, load1)


def write(a, head: str, comp: dict, mic: dict, e2e: dict, load0, load1) -> None:
    import numba
    L = ["# numba kernels for the 20x20 net: go/no-go", "",
         f"Machine: {machine()}, numba {numba.__version__}; 1/5/15-min load average "
         f"{load0[0]:.2f}/{load0[1]:.2f}/{load0[2]:.2f} before and "
         f"{load1[0]:.2f}/{load1[1]:.2f}/{load1[2]:.2f} after (2 shared cores).", "",
         f"`python benchmarks/net_kernels.py --repeats {a.repeats} --rounds {a.rounds}` at HEAD "
         f"{head} plus the working tree: `model/scenes/net_20x20.toml` (400 knots, 760 twines, 2400 "
         "states): *numpy* is `model.net.system.NetSystem`, *numba* this script's `NumbaNetSystem` "
         "(its kernels; the fluid kinematics stay numpy in both). Process CPU time.", "",
         "## Compilation (fresh interpreter, CPU s)", "",
         "| numba cache | `import numba` | first `f` | first Jacobian |", "|---|---:|---:|---:|"]
    for name, c in comp.items():
        L.append(f"| {name} | {c['import']:.2f} | {c['f']:.2f} | {c['jac']:.2f} |")
    L += ["", "The first call of each kernel compiles it (cold) or loads it from `__pycache__` "
          "(cached, `@njit(cache=True)`, `benchmarks/__pycache__`); a scene with moving supports passes writable support "
          "arrays instead of the read-only cached ones and compiles `f` once more.", "",
          "## Per call (best of N, ms; state after 1 s of simulation)", "",
          "| fluid | call | numpy | numba | speed-up |", "|---|---|---:|---:|---:|"]
    for waves, m in mic.items():
        for k in ("f", "jac", "acceleration"):
            L.append(f"| {'airy H 2 m T 6 s' if waves else 'current'} | `{k}` | {m['numpy'][k]:.3f} "
                     f"| {m['numba'][k]:.3f} | {m['numpy'][k] / m['numba'][k]:.1f}x |")
    L += ["", "numba - numpy at that state: " + "; ".join(
        f"{'waves' if w else 'current'}: f {m['err_f']:.1e} of each row's term magnitudes, Jacobian "
        f"CSR data {m['err_J']:.1e} of its largest entry (same pattern: {m['same_pattern']})"
        for w, m in mic.items()) + ".", "",
        f"## End to end: 10 s simulated, {a.rounds} interleaved rounds", "",
        "| case | kernels | best CPU [s] | median CPU [s] | RTF (best) | accepted (rejected) | f | J | LU |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    ratios = {}
    for case, runs in e2e.items():
        best = {}
        for k in KERNELS:
            cpus = [r["cpu"] for r in runs[k]]
            best[k] = min(cpus)
            c = runs[k][0]["counters"]
            L.append(f"| {case} | {k} | {best[k]:.3f} | {np.median(cpus):.3f} | {T_RUN / best[k]:.1f} "
                     f"| {c['naccepted']} ({c['nrejected']}) | {c['nfev']} | {c['njev']} | {c['nlu']} |")
        pr = [x["cpu"] / y["cpu"] for x, y in zip(runs["numpy"], runs["numba"])]
        o0, o1 = runs["numpy"][0]["out"], runs["numba"][0]["out"]
        d = np.abs(o1 - o0).max(axis=0) / np.abs(o0).max(axis=0)
        q25, q75 = np.percentile(pr, [25, 75])
        ratios[case] = (best["numpy"] / best["numba"], float(np.median(pr)), q25, q75, d)
    L += [""]
    for case, (rb, rm, lo, hi, d) in ratios.items():
        L.append(f"- {case}: speed-up {rb:.2f}x (best vs best), per paired round {rm:.2f}x median "
                 f"(quartiles {lo:.2f}-{hi:.2f}); outputs numba vs numpy: net.tension_max {d[0]:.1e}, "
                 f"net.force[1] {d[1]:.1e} of the peak.")
    L += decision(mic[True], e2e, ratios)
    Path(a.output).write_text("\n".join(L) + "\n")
    print(f"wrote {a.output}")


DECISION = """Decision (2026-12-13): **no-go**. The kernels stay in this script, not in `model/`,
and numba is not a dependency. Studies of the benchmark case on this machine (load 0.5-1.9)
before the run above, with the same kernels: 5, 11, 25, 40 and 15 interleaved rounds gave
1.51x, 1.48x, 1.45x, 1.53x and 1.64x best vs best, and 1.46x-1.60x median per paired round
(40 rounds: 1.51x, quartiles 1.41-1.64). The gain sits on the 1.5x bar, not clearly above it,
and it cannot grow much: with numba, f and J are under a fifth of the run (in f, the numpy wave
kinematics take ~0.08 of ~0.13 ms); the SuperLU factorizations and solves of the second-order
system and the solver's sparse bookkeeping are the rest, the same for both. The saving, ~0.15-
0.2 s of CPU per 10 s simulated, is smaller than the one-off `import numba` plus loading the
cached kernels (~0.6 s), and an empty cache (a fresh checkout, an FMU unpacked into a new
directory) compiles for 4-6 s. Worth revisiting with a cheaper linear solve, or for long runs at
tight tolerances (the scene's rtol 1e-4 at 0.1 s steps gains ~1.5-1.6x)."""


def decision(m: dict, e2e: dict, ratios: dict) -> list[str]:
    """Go/no-go on the benchmark case, and where its CPU goes (per-call times x counters)."""
    case = next(iter(CASES))
    rb, rm, q25, q75 = ratios[case][:4]
    c = e2e[case]["numpy"][0]["counters"]
    fj = {k: 1e-3 * (c["nfev"] * m[k]["f"] + c["njev"] * m[k]["jac"]) for k in KERNELS}
    best = {k: min(r["cpu"] for r in e2e[case][k]) for k in KERNELS}
    ceiling = best["numpy"] / (best["numpy"] - fj["numpy"])
    verdict = ("above it" if q25 >= 1.5 else "below it" if q75 < 1.5 else
               "at it: the quartiles of the paired rounds straddle 1.5x")
    return ["", "## Go/no-go", "",
            f"Rule: numba only if the net-in-waves benchmark ({case}) runs >= 1.5x faster. This run: "
            f"{rb:.2f}x best vs best, {rm:.2f}x median per paired round (quartiles {q25:.2f}-"
            f"{q75:.2f}), {verdict}.", "",
            f"Where the CPU goes in that case: {c['nfev']} f and {c['njev']} Jacobians cost about "
            f"{fj['numpy']:.3f} s with numpy and {fj['numba']:.3f} s with numba (per-call times x "
            f"counts) of {best['numpy']:.3f} / {best['numba']:.3f} s; the rest ({c['nlu']} SuperLU "
            "factorizations, the solves, sparse bookkeeping in the solver, the numpy wave "
            f"kinematics inside every f) is the same for both. Even free f and J would give "
            f"{ceiling:.2f}x.", "", DECISION]


if __name__ == "__main__":
    main()
