"""aquamoor vs MoorDyn v2 (PyPI `moordyn`) on the `single_line` scene. Writes benchmarks/results/moordyn.md.

    python benchmarks/moordyn_compare.py [--stop 60] [--quick] [--no-ladder]

Same line in both codes, every number taken from the loaded aquamoor scene (load_scene("single_line")):
100 m, 50 segments, 2 kg/m, 40 mm, EA 1 MN, anchor (0,0,-50) on a 50 m seabed, fairlead (80,0,-10).

Convention matching (MoorDyn source/Line.cpp, v2):
- normal drag: MoorDyn node i gets 0.25*rho*Cdn*d*(l_i-1 + l_i)*|vp|vp; aquamoor 1/4*rho*Cdn*d*L per half
  segment -> Cd (MoorDyn "Cdn") = aquamoor Cdn.
- tangential drag: MoorDyn already multiplies by pi (0.25*rho*Cdt*pi*d*l), exactly as aquamoor's
  Cdt*pi*d*L -> CdAx = Cdt (NOT Cdt*pi). Difference left: MoorDyn applies the drag with the node tangent
  (chord r_i+1 - r_i-1) and the unstretched length, aquamoor on each half segment with that segment's
  tangent and stretched length.
- added mass: aquamoor line nodes carry none (Ca = 0; Froude-Krylov only, zero in still water) -> Can = Cat = 0.
- internal damping: aquamoor c = zeta*2*sqrt(k*m_seg) per segment; MoorDyn's "-zeta" form gives
  zeta*sqrt(k*m_seg) (no factor 2), so BA is written explicitly in N*s: BA = c*l_seg. Difference left:
  aquamoor damps a segment only while taut (paper eq 7-10), MoorDyn on every segment, slack or taut
  (Td = c A (dl/dt)/l, no slack test). MoorDyn has no input to switch that off.
- seabed: aquamoor k = seabed_line_stiffness [N/m per m of line] on each node's length, damping
  2*zeta_b*sqrt(k_node*m_node); MoorDyn B = (kb*pen - cb*vz)*d*l_node -> kBot = k/d, cBot = c_node/(d*l_node).
  Both frictionless.
Dynamic case: still water, fairlead heave z = z0 + A sin(2 pi t/T) (aquamoor [anchor.motion], exact; MoorDyn
coupled point, stepped every output step with the secant velocity (x(t+dt)-x(t))/dt so that its
piecewise-linear path passes through the exact positions).

The "ladder" section reruns both codes at fixed settings with one input changed at a time (MoorDyn's
inputs or the aquamoor scene's; both models as shipped). aquamoor run with MoorDyn's conventions (damping on
slack segments, node-tangent drag) is a measured result in benchmarks/README.md; that code is in git history
(`git show 9a3579f:benchmarks/moordyn_compare.py`, `moordyn_conventions`).
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from model.scene import load_scene  # noqa: E402
from model.simulator import Simulator  # noqa: E402
from model.solvers import RK45  # noqa: E402
from tests.references import catenary  # noqa: E402

OUT_DIR = REPO / "benchmarks" / "moordyn"
RESULT = REPO / "benchmarks" / "results" / "moordyn.md"
FIGURE = REPO / "benchmarks" / "results" / "moordyn_ladder.png"
A_HEAVE, T_HEAVE = 2.0, 10.0
DT_OUT = 0.05            # output / coupling step of both codes [s]


def line_data(sc, N: int | None = None):
    env = sc.environment
    sec = sc.mainline.sections[0]
    p = sec.props
    L = sec.segments * sec.segment_length
    N = N or sec.segments
    l = L / N
    k = p.EA / l
    mseg = p.mass_per_length * l
    c_seg = p.damping_ratio * 2.0 * math.sqrt(k * mseg)
    k_node = env.seabed_line_stiffness * l
    c_node = 2.0 * env.seabed_damping_ratio * math.sqrt(k_node * p.mass_per_length * l)
    return dict(L=L, N=N, d=p.diameter, m=p.mass_per_length, EA=p.EA, BA=c_seg * l,
                Cdn=p.Cdn, Cdt=p.Cdt, Can=p.Can, Cat=p.Cat, kbot=env.seabed_line_stiffness / p.diameter,
                cbot=c_node / (p.diameter * l), depth=env.depth, rho=env.density, g=env.gravity,
                A=sc.mainline.start.position, B=sc.mainline.end.position, zeta=p.damping_ratio)


def write_dat(path: Path, sc, dtM: float, tscheme: str = "RK2", **over) -> None:
    D = line_data(sc, over.pop("N", None))
    D.update(over)
    ax, ay, az = D["A"]
    bx, by, bz = D["B"]
    path.write_text(f"""--------------------- MoorDyn v2 input: aquamoor single_line scene (benchmarks/moordyn_compare.py) ----
---------------------- LINE TYPES -----------------------------------
TypeName   Diam     Mass/m     EA         BA/-zeta    EI    Cd     Ca    CdAx    CaAx
(name)     (m)      (kg/m)     (N)        (N-s/-)     (N-m^2) (-)  (-)   (-)     (-)
chain      {D['d']:.6g}  {D['m']:.6g}  {D['EA']:.6g}  {D['BA']:.8g}  0.0  {D['Cdn']:.6g}  {D['Can']:.6g}  {D['Cdt']:.6g}  {D['Cat']:.6g}
---------------------- POINTS ---------------------------------------
ID  Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#) (-)         (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1   Fixed       {ax:.6g}  {ay:.6g}  {az:.6g}  0.0  0.0  0.0  0.0
2   Coupled     {bx:.6g}  {by:.6g}  {bz:.6g}  0.0  0.0  0.0  0.0
---------------------- LINES ----------------------------------------
ID  LineType  AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#) (name)    (#)      (#)      (m)       (-)      (-)
1   chain     1        2        {D['L']:.6g}  {D['N']}  -
---------------------- OPTIONS --------------------------------------
0              writeLog
{tscheme}      tScheme
{dtM:.6g}      dtM
{D['g']:.6g}   g
{D['rho']:.6g} WtrDnsty
{D['depth']:.6g} WtrDpth
{D['kbot']:.8g} kBot
{D['cbot']:.8g} cBot
1.0            CdScaleIC
0.002          dtIC
200.0          TmaxIC
1e-6           threshIC
0              WaveKin
------------------------- need this line -------------------------------------
""")


def heave(t: float, z0: float) -> float:
    return z0 + A_HEAVE * math.sin(2 * math.pi * t / T_HEAVE)


@contextlib.contextmanager
def quiet_stdout():
    """MoorDyn prints its banner and every Step's time to fd 1; keep `make bench` readable."""
    sys.stdout.flush()
    fd = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)
        os.close(null)


def run_moordyn(sc, dtM: float, stop: float, tmp: Path, tscheme: str = "RK2", couple: str = "secant", **over):
    """couple='secant': velocity (x(t+dt)-x(t))/dt held over each Step (continuous path through the exact
    positions); 'start': velocity at the start of the Step (the path jumps back at each Step)."""
    import moordyn
    tag = "_".join(f"{k}{v:g}" for k, v in over.items())
    f = tmp / f"md_{tscheme}_{dtM:g}_{couple}_{tag}.dat"
    write_dat(f, sc, dtM, tscheme, **over)
    D = line_data(sc, over.get("N"))
    home = list(sc.mainline.end.position)
    z0 = home[2]
    w = 2 * math.pi / T_HEAVE
    whalf = 0.5 * (D["m"] - D["rho"] * math.pi * D["d"] ** 2 / 4) * D["g"] * D["L"] / D["N"]
    with quiet_stdout():
        t0, c0 = time.perf_counter(), time.process_time()
        s = moordyn.Create(str(f))
        moordyn.Init(s, home, [0.0, 0.0, 0.0])   # static IC at rest; the heave velocity enters at the first Step
        t_init = time.perf_counter() - t0
        line = moordyn.GetLine(s, 1)
        N = moordyn.GetLineN(line)
        pt = moordyn.GetPoint(s, 2)

        # anchor: tension of the first segment (fixed points report no force); fairlead: force on the
        # coupled point (segment tension + end-node weight + end-node drag); 'Tb_nodrag': end segment
        # tension + half-segment weight only, which is what aquamoor's support force contains
        def ten():
            Tn = np.asarray(moordyn.GetLineNodeTen(line, N))
            return (float(np.linalg.norm(moordyn.GetLineNodeTen(line, 0))),
                    float(np.linalg.norm(moordyn.GetPointForce(pt))),
                    float(np.linalg.norm(-Tn + np.array([0.0, 0.0, -whalf]))))
        n = int(round(stop / DT_OUT))
        out = np.empty((n + 1, 3))
        out[0] = ten()
        t = 0.0
        for i in range(n):
            if couple == "secant":
                v = (heave(t + DT_OUT, z0) - heave(t, z0)) / DT_OUT
            else:
                v = A_HEAVE * w * math.cos(w * t)
            moordyn.Step(s, [home[0], home[1], heave(t, z0)], [0.0, 0.0, v], t, DT_OUT)
            t += DT_OUT
            out[i + 1] = ten()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        moordyn.Close(s)
    return dict(static=tuple(out[0, :2]), Ta=out[:, 0], Tb=out[:, 1], Tb_nodrag=out[:, 2],
                wall=wall, cpu=cpu, t_init=t_init)


def variant_scene(sc, tmp: Path, name: str, segments: int | None = None, zeta: float | None = None):
    """The scene's own TOML with [anchor.motion] on the fairlead (and optional N / damping ratio)."""
    src = sc.source
    key = "position = [80.0, 0.0, -10.0]\n"
    assert src.count(key) == 1
    src = src.replace(key, key + f"\n[anchor.motion]\namplitude = [0.0, 0.0, {A_HEAVE}]\nperiod = {T_HEAVE}\n")
    if segments is not None:
        assert src.count("segments = 50\n") == 1
        src = src.replace("segments = 50\n", f"segments = {segments}\n")
    if zeta is not None:
        assert src.count("damping_ratio = 0.1\n") == 1
        src = src.replace("damping_ratio = 0.1\n", f"damping_ratio = {zeta}\n")
    f = tmp / f"{name}.toml"
    f.write_text(src)
    sc2 = load_scene(f)
    assert sc2.mainline.end.motion_period[2] == T_HEAVE
    return sc2


def heave_scene(sc, tmp: Path):
    return variant_scene(sc, tmp, "single_line_heave")


def run_aquamoor(sc, method: str, rtol: float, stop: float, loop: str = "auto"):
    """``loop`` "python": rk45's Python loop (the reference of the compiled one, which "auto"
    runs on this node-only line)."""
    t0, c0 = time.perf_counter(), time.process_time()
    sim = Simulator(sc)
    sim.set("solver.method", method)
    sim.set("solver.rtol", rtol)
    sim.set("solver.atol", min(1e-7, rtol * 1e-2))
    sim.initialize()
    if loop != "auto":
        s = sim.solver
        sim.solver = RK45(sim.system, s.t, s.x, rtol=s.rtol, atol=s.atol, max_step=s.max_step, loop=loop)
    t_init = time.perf_counter() - t0
    ten = lambda: (float(sim.get("anchor[1].tension")), float(sim.get("anchor[2].tension")))
    static = ten()
    n = int(round(stop / DT_OUT))
    Ta, Tb = np.empty(n + 1), np.empty(n + 1)
    Ta[0], Tb[0] = static
    t = 0.0
    for i in range(n):
        sim.advance(t, DT_OUT)
        t += DT_OUT
        Ta[i + 1], Tb[i + 1] = ten()
    return dict(static=static, Ta=Ta, Tb=Tb, Tb_nodrag=Tb, wall=time.perf_counter() - t0,
                cpu=time.process_time() - c0, t_init=t_init, loop=sim.solver.loop if method == "rk45" else "")


def best_of(repeats: int, run, *args, **kw) -> dict:
    """The run of least CPU time among ``repeats`` (the results are deterministic; the machine
    is shared, so the timing is the best of several), with every CPU time in ``cpus``."""
    runs = [run(*args, **kw) for _ in range(repeats)]
    best = min(runs, key=lambda r: r["cpu"])
    best["cpus"] = [r["cpu"] for r in runs]
    return best


def setting(case: tuple, r: dict | None = None) -> str:
    """A row's aquamoor setting: method, rtol and, for rk45, the loop that ran."""
    loop = (r or {}).get("loop", case[2] if len(case) > 2 else "")
    return f"{case[0]} rtol {case[1]:g}" + (f", {loop} loop" if case[0] == "rk45" and loop else "")


def err(r, ref, key="Tb"):
    """(peak err, series err) of r[key] against ref[key], both relative to the reference peak."""
    pk = abs(r[key].max() - ref[key].max()) / ref[key].max()
    ts = np.abs(r[key] - ref[key]).max() / ref[key].max()
    return pk, ts


def cycle_peaks(T: np.ndarray, stop: float | None = None):
    """Peaks of cycles 2, 3, ... (t >= T_HEAVE) up to stop: (mean, min, max, mean phase t mod T)."""
    if stop is not None:
        T = T[:int(round(stop / DT_OUT)) + 1]
    t = np.arange(len(T)) * DT_OUT
    pk, ph = [], []
    k = 1
    while (k + 1) * T_HEAVE <= t[-1] + 1e-9:
        m = np.flatnonzero((t >= k * T_HEAVE - 1e-9) & (t < (k + 1) * T_HEAVE - 1e-9))
        i = m[np.argmax(T[m])]
        pk.append(T[i]); ph.append(t[i] - k * T_HEAVE)
        k += 1
    pk = np.array(pk)
    return pk.mean(), pk.min(), pk.max(), float(np.mean(ph))


def periodic_series_diff(a, b, key_a="Tb", key_b="Tb"):
    """max |a - b| over t >= T_HEAVE, relative to b's mean periodic peak."""
    i0 = int(round(T_HEAVE / DT_OUT))
    return np.abs(a[key_a][i0:] - b[key_b][i0:]).max() / cycle_peaks(b[key_b])[0]


def plot_ladder(LM, LA, stop: float, path: Path) -> None:
    """Fairlead and anchor tension over the last ladder cycle: MoorDyn and aquamoor, both as shipped, at 50
    and 100 segments."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(LM["secant"]["Tb"])
    t = np.arange(n) * DT_OUT
    m = t >= stop - T_HEAVE - 1e-9
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    curves = [(LM["secant"], "Tb_nodrag", "Ta", "MoorDyn", dict(color="k", lw=2)),
              (LA["base"], "Tb", "Ta", "aquamoor (damping only while taut)", dict(color="C3")),
              (LM["n100"], "Tb_nodrag", "Ta", "MoorDyn, 100 segments", dict(color="k", ls="--")),
              (LA["n100"], "Tb", "Ta", "aquamoor, 100 segments", dict(color="C3", ls="--"))]
    for r, kb, ka, lab, st in curves:
        ax[0].plot(t[m] - (stop - T_HEAVE), r[kb][m], label=lab, **st)
        ax[1].plot(t[m] - (stop - T_HEAVE), r[ka][m], **st)
    ax[0].set_ylabel("fairlead tension [N]")
    ax[1].set_ylabel("anchor tension [N]")
    ax[1].set_xlabel(f"t − {stop - T_HEAVE:g} s (last cycle; heave z0 + {A_HEAVE:g} sin(2πt/{T_HEAVE:g}))")
    ax[0].legend(fontsize=8)
    ax[0].set_title("single_line, 2 m / 10 s fairlead heave: MoorDyn vs aquamoor")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-ladder", action="store_true", help="skip the model-difference ladder")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per non-reference row (best CPU kept)")
    a = ap.parse_args()
    load0 = os.getloadavg()
    sc = load_scene("single_line")
    D = line_data(sc)
    OUT_DIR.mkdir(exist_ok=True)
    write_dat(OUT_DIR / "single_line.dat", sc, 5e-4)

    # steady: elastic catenary on a frictionless seabed
    w = (D["m"] - D["rho"] * math.pi * D["d"] ** 2 / 4) * D["g"]
    X = D["B"][0] - D["A"][0]
    Z = D["B"][2] - D["A"][2]
    cat = catenary.elastic_catenary_seabed(X, Z, D["L"], D["EA"], w)
    TA_ref, TB_ref = float(cat.tension(0.0)), float(cat.tension(D["L"]))

    stop = a.stop
    lstop = min(stop, 40.0)          # ladder runs: cycles 2-4
    tmp = Path(tempfile.mkdtemp())
    ladder_md, ladder_aq = {}, {}
    try:
        md_dts = [2e-3, 1e-3, 5e-4, 2e-4, 1e-4] if not a.quick else [1e-3, 5e-4]
        md_ref_dt = 5e-5 if not a.quick else 1e-4
        md = {}
        for dt in md_dts + [md_ref_dt]:
            try:
                md[dt] = best_of(1 if dt == md_ref_dt else a.repeats, run_moordyn, sc, dt, stop, tmp)
                print(f"moordyn dtM={dt:g}: wall {md[dt]['wall']:.2f} s peak {md[dt]['Tb'].max():.2f}", flush=True)
            except Exception as e:  # instability -> NaN error from MoorDyn
                md[dt] = None
                print(f"moordyn dtM={dt:g}: failed {e!r}", flush=True)
        aq_cases = [("sdirk", 1e-3), ("sdirk", 1e-4), ("rk45", 1e-3), ("rk45", 1e-4),
                    ("rk45", 1e-3, "python")]
        if a.quick:
            aq_cases = [("sdirk", 1e-3), ("rk45", 1e-3)]
        aq_ref_case = ("rk45", 1e-7) if not a.quick else ("rk45", 1e-6)
        aq = {}
        sch = heave_scene(sc, tmp)
        for c in aq_cases + [aq_ref_case]:
            try:
                aq[c] = best_of(1 if c == aq_ref_case else a.repeats, run_aquamoor, sch, c[0], c[1], stop,
                                *c[2:])
                print(f"aquamoor {c}: wall {aq[c]['wall']:.2f} s peak {aq[c]['Tb'].max():.2f}", flush=True)
            except Exception as e:
                aq[c] = None
                print(f"aquamoor {c}: failed {e!r}", flush=True)
        if not a.no_ladder:
            dtL, caseL = 2e-4, ("rk45", 1e-5)
            sc100 = variant_scene(sc, tmp, "n100", segments=100)
            sc0 = variant_scene(sc, tmp, "zeta0", zeta=0.0)
            jobs_md = {"base": dict(couple="start"), "secant": {}, "cbot0": dict(cbot=0.0),
                       "n100": dict(N=100), "ba0": dict(BA=0.0)}
            for k, kw in jobs_md.items():
                ladder_md[k] = run_moordyn(sc, dtL, lstop, tmp, **kw)
                print(f"ladder moordyn {k}: wall {ladder_md[k]['wall']:.1f} s", flush=True)
            jobs_aq = {"base": sch, "n100": sc100, "zeta0": sc0}
            for k, s_ in jobs_aq.items():
                ladder_aq[k] = run_aquamoor(s_, *caseL, lstop)
                print(f"ladder aquamoor {k}: wall {ladder_aq[k]['wall']:.1f} s", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    mref, aref = md[md_ref_dt], aq[aq_ref_case]
    load = os.getloadavg()
    lines = []
    P = lines.append
    P("# aquamoor vs MoorDyn v2: single_line scene, anchor/fairlead tension\n")
    try:
        from importlib.metadata import version
        mdv = version("moordyn")
    except Exception:
        mdv = "?"
    P(f"Generated by `benchmarks/moordyn_compare.py` (moordyn {mdv} from PyPI); machine: "
      f"{platform.machine()}, nproc = {os.cpu_count()} (shared with other developers' jobs; this script runs one simulation "
      f"at a time), Python {platform.python_version()}; load average at the start "
      f"{load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f}, at the end {load[0]:.2f} / {load[1]:.2f} / "
      f"{load[2]:.2f} (1/5/15 min).\n")
    P("## Setup\n")
    P("Same line in both codes, all values written from `load_scene(\"single_line\")` into "
      "`benchmarks/moordyn/single_line.dat` (MoorDyn v2 format): 100 m, 50 segments, 2 kg/m, d = 40 mm, "
      "EA = 1 MN, ζ = 0.1, Cdn = 1.2, Cdt = 0.1, anchor (0, 0, −50) on a 50 m frictionless seabed, "
      "fairlead (80, 0, −10). Conventions matched: Cd = Cdn; CdAx = Cdt (MoorDyn's axial drag "
      "0.25·ρ·CdAx·π·d·l already contains π, as aquamoor's Cdt·π·d·L); Can = Cat = 0 (aquamoor line "
      "nodes carry no added mass, only Froude-Krylov, which is zero in still water); BA = c·l_seg [N·s] "
      "with aquamoor's c = 2ζ√(k m_seg) (MoorDyn's `-zeta` form is ζ√(k m), no factor 2); kBot = k_line/d, "
      "cBot = c_node/(d·l_node), frictionless in both; MoorDyn's line weight (m − ρπd²/4)·g = "
      f"{w:.4f} N/m is aquamoor's (mass in air minus the displaced water, volume-equivalent d in both). "
      "Dynamic case: still water, fairlead heave z = z0 + A sin(2πt/T) from the static state at t = 0 "
      f"(A = {A_HEAVE:g} m, T = {T_HEAVE:g} s, no ramp in either code), aquamoor `[anchor.motion]` (exact "
      "sinusoid), MoorDyn coupled point stepped every 0.05 s with the secant velocity "
      "(x(t+0.05) − x(t))/0.05, so its piecewise-linear path passes through the exact positions. "
      "Tensions sampled every 0.05 s in both.\n")
    P("## Steady state (still water) vs elastic catenary on a frictionless seabed\n")
    P(f"`tests/references/catenary.elastic_catenary_seabed(X={X:g}, Z={Z:g}, L={D['L']:g}, EA={D['EA']:g}, w={w:.4f})`; "
      "MoorDyn after its dynamic-relaxation IC, aquamoor after its static solve.\n")
    P("| | anchor tension [N] | err | fairlead tension [N] | err |")
    P("|---|---|---|---|---|")
    P(f"| catenary | {TA_ref:.2f} | – | {TB_ref:.2f} | – |")
    for name, r in (("MoorDyn (node tension, IC)", mref), ("aquamoor (static solve)", aref)):
        if r is None:
            continue
        sa, sb = r["static"]
        P(f"| {name} | {sa:.2f} | {100*(sa-TA_ref)/TA_ref:+.3f} % | {sb:.2f} | {100*(sb-TB_ref)/TB_ref:+.3f} % |")
    P("")

    if ladder_md and ladder_aq:
        LM, LA = ladder_md, ladder_aq
        try:
            plot_ladder(LM, LA, lstop, FIGURE)
        except Exception as e:  # matplotlib missing: the tables still stand
            print(f"figure not written: {e!r}", flush=True)
        cp = lambda r, k="Tb": cycle_peaks(r[k])
        P("## The ~10 % periodic-peak difference: candidates, one at a time\n")
        P(f"Fixed settings: MoorDyn RK2 dtM = 2e-4 s, aquamoor rk45 rtol 1e-5 (both self-converged to "
          f"≤ 0.1 % on these peaks, see below), {lstop:g} s; 'periodic peak' = mean of the per-cycle maxima "
          f"of cycles 2–{int(lstop // T_HEAVE)} (the start-up snatch of cycle 1 left out), [min–max] over "
          "those cycles, phase = mean time of the maximum within the cycle. Δ = (aquamoor − MoorDyn) / "
          "MoorDyn. Both models as shipped in every row.\n")
        P("**What happens in this case**: the 2 m heave is violent for this line. On each down-stroke the "
          "upper line goes slack: aquamoor's fairlead force falls to the half-segment weight "
          f"({w * D['L'] / D['N'] / 2:.2f} N, end segment carrying nothing) for ~2.5 s of every cycle, and "
          "the lying part goes slack too (anchor tension 0). The periodic peak is the snatch when the line "
          "re-tensions on the up-stroke, so every convention that acts on *slack* segments matters.\n")
        P(f"![fairlead and anchor tension, last cycle]({FIGURE.name})\n")
        P("| # | change | MoorDyn fairlead peak [N] | aquamoor fairlead peak [N] | Δ fairlead | MoorDyn anchor peak [N] | aquamoor anchor peak [N] | Δ anchor | phase MoorDyn / aquamoor [s] |")
        P("|---|---|---|---|---|---|---|---|---|")

        def row(no, text, rm, ra, km="Tb", ka="Tb"):
            fm, fa = cp(rm, km), cp(ra, ka)
            am, aa = cp(rm, "Ta"), cp(ra, "Ta")
            P(f"| {no} | {text} | {fm[0]:.1f} [{fm[1]:.0f}–{fm[2]:.0f}] | {fa[0]:.1f} [{fa[1]:.0f}–{fa[2]:.0f}] | "
              f"{100*(fa[0]-fm[0])/fm[0]:+.1f} % | {am[0]:.1f} | {aa[0]:.1f} | {100*(aa[0]-am[0])/am[0]:+.1f} % | "
              f"{fm[3]:.2f} / {fa[3]:.2f} |")
            return fm[0], fa[0]
        row(0, "as in the previous report: MoorDyn velocity at the start of each Step (path jumps "
                    "back by up to ½Aω²Δt² = 1 mm at each Step), fairlead = coupled-point force", LM["base"], LA["base"])
        row(1, "fairlead motion: MoorDyn secant velocity (continuous path through the exact sinusoid); "
               "kept from here on", LM["secant"], LA["base"])
        row(2, "fairlead quantity: MoorDyn end-segment tension + half-segment weight, without the drag on "
               "the end node that the coupled-point force contains (aquamoor's support force has none); "
               "kept from here on", LM["secant"], LA["base"], km="Tb_nodrag")
        row(3, "line added mass: Can = Cat = 0 already (aquamoor: none); still water, no Froude-Krylov; "
               "same mass and buoyancy per node in both (statics agree to 0.02 %) — no change",
            LM["secant"], LA["base"], km="Tb_nodrag")
        row(4, "seabed: same k, c formula; sensitivity only: MoorDyn cBot = 0 (not kept)", LM["cbot0"],
            LA["base"], km="Tb_nodrag")
        row(5, "node count 100 (both as shipped)", LM["n100"], LA["n100"], km="Tb_nodrag")
        row(6, "no internal damping in either (BA = 0, ζ = 0: the damping conventions coincide)",
            LM["ba0"], LA["zeta0"], km="Tb_nodrag")
        P("")
        sd0 = periodic_series_diff(LA["base"], LM["secant"], "Tb", "Tb_nodrag")
        P(f"Sample-wise fairlead difference over cycles 2–{int(lstop // T_HEAVE)} (max |ΔT| / MoorDyn periodic "
          f"peak): {100*sd0:.1f} % (row 2).\n")
        # self-convergence of the ladder settings: same cycles from the converged references
        if mref is not None and aref is not None:
            sm = cycle_peaks(LM["secant"]["Tb_nodrag"])[0] / cycle_peaks(mref["Tb_nodrag"], lstop)[0] - 1
            sa = cycle_peaks(LA["base"]["Tb"])[0] / cycle_peaks(aref["Tb"], lstop)[0] - 1
            P(f"Self-convergence of the ladder settings on the periodic fairlead peak (same cycles of the "
              f"references below): MoorDyn dtM 2e-4 vs {md_ref_dt:g}: {100*sm:+.3f} %; aquamoor rk45 rtol 1e-5 "
              f"vs {aq_ref_case[1]:g}: {100*sa:+.3f} %.\n")
        c_seg = D["BA"] / (D["L"] / D["N"])
        wn = w * D["L"] / D["N"]
        pk = lambda r, k="Tb": cycle_peaks(r[k])[0]
        d100 = 100 * (pk(LA["n100"]) / pk(LA["base"]) - 1)
        m100 = 100 * (pk(LM["n100"], "Tb_nodrag") / pk(LM["secant"], "Tb_nodrag") - 1)
        anc = 100 * (pk(LA["base"], "Ta") / pk(LM["secant"], "Ta") - 1)
        spread = lambda r, k="Tb": 100 * (cycle_peaks(r[k])[2] - cycle_peaks(r[k])[1]) / cycle_peaks(r[k])[0]
        snatch = (100 * (aref["Tb"].max() / mref["Tb"].max() - 1)) if (mref is not None and aref is not None) else float("nan")
        u6 = [100 * (pk(LA["zeta0"], kk) / pk(LM["ba0"], kk2) - 1) for kk, kk2 in (("Tb", "Tb_nodrag"), ("Ta", "Ta"))]
        P("**Conclusion.** The ~10 % periodic-peak gap is a modelling difference, not an error in either "
          "code: it comes from how a *slack* segment is damped. MoorDyn applies the internal damping "
          "c·dl/dt to every segment, slack or taut (no slack test on Td in Line.cpp), so a slack segment that "
          f"shortens still pushes back: c = BA/l = {c_seg:.0f} N·s/m per segment, i.e. a shortening rate of "
          f"only {wn / c_seg:.2f} m/s already gives the node's submerged weight ({wn:.1f} N). The slack line "
          "is kept from bunching, and the re-tensioning snatch comes earlier and harder. aquamoor, following "
          "the paper (eq 7-10), damps a segment only while taut, so a slack segment carries nothing. "
          "Measured earlier with MoorDyn's conventions patched into aquamoor (benchmarks/README.md, "
          "'MoorDyn's conventions in aquamoor'; the code is in git history): damping on slack segments "
          "moved aquamoor's periodic fairlead peak onto MoorDyn's phase and to -1.2 %, MoorDyn's per-node "
          "drag tangent as well to +0.2 % (+0.5 % at 100 segments). MoorDyn has no input for damping "
          "only while taut (its nonlinear damping table is a function of strain rate, not strain), so it "
          "cannot be made to follow aquamoor's (the paper's) choice; with the damping removed from both "
          "(row 6, where the two conventions coincide) the snatch peaks are no longer periodic (see the "
          f"[min–max] per-cycle ranges) and the codes differ by {u6[0]:+.1f} % (fairlead) / {u6[1]:+.1f} % "
          "(anchor): the undamped snatch is too erratic for a clean comparison. Node count: aquamoor's "
          f"periodic peak moves by {d100:+.1f} % from 50 to 100 segments (row 5), MoorDyn's by {m100:+.1f} %: "
          "in this slack-snatch regime neither code is node-converged at 50 segments (by about the same "
          "amount), so the node count does not explain the gap. aquamoor also scatters from cycle to cycle "
          f"(per-cycle range {spread(LA['base']):.1f} % of the mean at 50 segments, {spread(LA['n100']):.1f} % "
          f"at 100) where MoorDyn repeats ({spread(LM['secant'], 'Tb_nodrag'):.1f} %, "
          f"{spread(LM['n100'], 'Tb_nodrag'):.1f} %): undamped slack segments make the snatch erratic. "
          f"The start-up snatch (cycle 1, the run maximum) agrees within {snatch:+.1f} % and the periodic "
          f"anchor peak within {anc:+.1f} %: the taut-only damping shows mainly in the fairlead snatch.\n")

    P(f"## Self-convergence: {stop:g} s of fairlead heave, A = {A_HEAVE:g} m, T = {T_HEAVE:g} s, still water (models as shipped)\n")
    P("Errors of each code against **its own** converged reference: MoorDyn at dtM = "
      f"{md_ref_dt:g} s (RK2), aquamoor rk45 rtol {aq_ref_case[1]:g}. 'peak err' = |peak tension − reference "
      "peak| / reference peak; 'series err' = max over samples |T − T_ref| / reference peak; for the anchor "
      "(the issue's quantity) and the fairlead. The run maximum is the start-up snatch of cycle 1. Wall time "
      "includes set-up (MoorDyn Create + Init IC relaxation; aquamoor initialize with static solve), listed "
      "separately; CPU = process time of the same interval (less sensitive to the machine load); "
      f"each row but the references is the run of least CPU time of {a.repeats}, run one after the other "
      "in this process. MoorDyn fairlead = coupled-point force. aquamoor's rk45 runs its compiled loop "
      "(`model.compiled.explicit`: f and the Dormand-Prince steps in C, one call per output step) on this "
      "node-only line; the 'python loop' row is the same steps, bit for bit, in Python (the reference).\n")
    P("| code | setting | wall [s] | CPU [s] | of which set-up [s] | peak anchor T [N] | anchor peak err | anchor series err | peak fairlead T [N] | fairlead peak err | fairlead series err |")
    P("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []

    def row(code: str, setting: str, r: dict, ref: dict) -> float:
        pka, tsa = err(r, ref, "Ta")
        pk, ts = err(r, ref, "Tb")
        P(f"| {code} | {setting} | {r['wall']:.2f} | {r['cpu']:.2f} | {r['t_init']:.2f} | "
          f"{r['Ta'].max():.2f} | {pka:.2e} | {tsa:.2e} | {r['Tb'].max():.2f} | {pk:.2e} | {ts:.2e} |")
        return tsa

    for dt in md_dts + [md_ref_dt]:
        r = md[dt]
        if r is None:
            P(f"| MoorDyn | RK2 dtM {dt:g} | – | – | – | unstable/failed | | | | | |")
            continue
        tsa = row("MoorDyn", f"RK2 dtM {dt:g}{' (ref)' if dt == md_ref_dt else ''}", r, mref)
        rows.append(("MoorDyn", dt, r["cpu"], tsa))
    for c in aq_cases + [aq_ref_case]:
        r = aq[c]
        if r is None:
            P(f"| aquamoor | {c[0]} rtol {c[1]:g} | – | – | – | failed | | | | | |")
            continue
        row("aquamoor", f"{setting(c, r)}{' (ref)' if c == aq_ref_case else ''}", r, aref)
    P("")
    if mref is not None and aref is not None:
        fm, fa = cycle_peaks(mref["Tb_nodrag"]), cycle_peaks(aref["Tb"])
        am, aa = cycle_peaks(mref["Ta"]), cycle_peaks(aref["Ta"])
        P(f"Between the two references (models as shipped): periodic fairlead peak MoorDyn {fm[0]:.1f} N "
          f"(end-segment measure) vs aquamoor {fa[0]:.1f} N ({100*(fa[0]-fm[0])/fm[0]:+.1f} %), periodic anchor "
          f"peak {am[0]:.1f} vs {aa[0]:.1f} N ({100*(aa[0]-am[0])/am[0]:+.1f} %); start-up snatch (run maximum) "
          f"fairlead {mref['Tb'].max():.1f} vs {aref['Tb'].max():.1f} N, anchor {mref['Ta'].max():.1f} vs "
          f"{aref['Ta'].max():.1f} N. This offset is the damping convention explained above.\n")

    P("## Wall-time ratio at matched error on anchor tension\n")
    P("For each aquamoor setting (not the reference), the cheapest (CPU) MoorDyn run whose anchor-tension series "
      "error (against its own reference) is ≤ aquamoor's; ratio = aquamoor time / MoorDyn time (> 1: MoorDyn "
      f"faster). Machine: nproc = {os.cpu_count()}, load average {load0[0]:.2f} at the start and {load[0]:.2f} "
      "at the end (other jobs running), so wall times carry load noise; the CPU ratio is the steadier "
      "number.\n")
    P("| aquamoor setting | anchor series err | MoorDyn match | its err | wall aquamoor / MoorDyn | CPU aquamoor / MoorDyn | dynamic-only (wall − set-up) ratio |")
    P("|---|---|---|---|---|---|---|")
    mdr = [x for x in rows if x[1] != md_ref_dt]
    for c in aq_cases:
        r = aq[c]
        if r is None:
            continue
        _, ts = err(r, aref, "Ta")
        ok = [x for x in mdr if x[3] <= ts]
        if ok:
            best = min(ok, key=lambda x: x[2])
            mb = md[best[1]]
            P(f"| {setting(c, r)} | {ts:.2e} | dtM {best[1]:g} | {best[3]:.2e} | {r['wall']/mb['wall']:.2f} | "
              f"{r['cpu']/mb['cpu']:.2f} | {(r['wall']-r['t_init'])/(mb['wall']-mb['t_init']):.2f} |")
        else:
            P(f"| {setting(c, r)} | {ts:.2e} | none as accurate among tested dtM | | | | |")
    P("")
    P("Caveat: 'matched error' is each code's discretisation/tolerance error against itself; the "
      "model difference between the two codes (above) is a separate, fixed offset. MoorDyn is "
      "compiled C++ with a fixed explicit step (RK2, 2 f per step); aquamoor's rk45 is adaptive "
      "Dormand-Prince (6 f per step), limited by stability here as MoorDyn's dtM is, so both codes' "
      "cost is f evaluations times the cost of one; sdirk is implicit with Python around its compiled "
      "parts, which is what its rows measure.\n")
    P(NOTES)
    RESULT.write_text("\n".join(lines))
    print("\n".join(lines))


NOTES = """## Notes

- aquamoor: rk45 is faster than sdirk here at the same rtol; stiffness does not limit rk45 at these
  tolerances.
- MoorDyn set-up is its dynamic-relaxation IC (TmaxIC 200 s, threshIC 1e-6, run at dtM), so it grows
  as 1/dtM; the last column of the ratio table leaves set-up out. With a looser IC (threshIC 1e-3,
  TmaxIC 60) MoorDyn stopped after 0.3 s with anchor tension 20 % low, so the tight IC is needed.
- Every dtM tested (2e-3 ... 5e-5, RK2) was stable. Current not compared (no WaterKin set-up): still
  water with prescribed fairlead heave only.
- The MoorDyn dtM grid is coarse at the matching point (a factor 2 between neighbours, MoorDyn's
  cost ~1/dtM): the matched MoorDyn run is usually more accurate than the aquamoor setting, so the
  ratios are lower bounds on MoorDyn's advantage, by at most ~2x.
- A gentler heave that keeps every segment taut would remove the damping-convention difference
  altogether; the 2 m / 10 s case is kept because it is the one the issue specifies.
"""


if __name__ == "__main__":
    main()
