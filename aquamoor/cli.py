"""The ``aquamoor`` command line: run a scene without an FMU, list its variables, build its FMU,
sweep load cases and report their envelope.

    aquamoor run SCENE.toml [--set NAME=VALUE ...] [--duration T] [--step DT]
                 [-o FILE.csv|FILE.nc] [--outputs PATTERNS] [--vtk DIR] [--animate FILE.gif|FILE.mp4]
    aquamoor vars SCENE.toml [--markdown] [--causality parameter|input|output]
    aquamoor build SCENE.toml -o OUT.fmu [--outputs PATTERNS] [--name NAME]   (python -m fmu_build)
    aquamoor sweep SCENE.toml CASES.toml -o results.csv [...]                  (sweep.cli)
    aquamoor report results.csv -o DIR [--direction NAME]
    aquamoor --version

SCENE is a TOML file or the name of a shipped scene (``model/scenes/``). Errors are printed as
one line on stderr with exit code 1.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import difflib
import math
import sys
import time
from pathlib import Path
from typing import Any

from aquamoor import __version__
from model.errors import ModelError, StepFailure
from model.variables import VariableSpec

DELEGATED = {
    "build": "build an FMI 2.0 co-simulation FMU of a scene (python -m fmu_build)",
    "sweep": "run a load-case matrix through a scene's FMU on Dask",
    "report": "envelope report of a sweep's results file",
}


class CliError(Exception):
    """A refused command-line argument: printed as one line, exit code 1."""


# ---------------------------------------------------------------------------- --set values
def parse_value(spec: VariableSpec, text: str) -> Any:
    """The value of ``--set NAME=TEXT`` in the variable's type. A text that is not of that type
    is passed on unchanged, so the simulator refuses it with its own message and range."""
    t = text.strip()
    if spec.type == "Real":
        try:
            return float(t)
        except ValueError:
            return text
    if spec.type == "Integer":
        try:
            return int(t)
        except ValueError:
            return text
    if spec.type == "Boolean":
        low = t.lower()
        if low in ("true", "1", "yes", "on"):
            return True
        if low in ("false", "0", "no", "off"):
            return False
        return text
    return text


def closest_names(name: str, names: list[str], n: int = 3) -> list[str]:
    """The valid names closest to a mistyped one (difflib), best first."""
    return difflib.get_close_matches(name, names, n=n, cutoff=0.5)


def apply_settings(sim, settings: list[str]) -> dict[str, Any]:
    """``NAME=VALUE`` pairs into ``sim.set``; returns the parsed values by name."""
    specs = {v.name: v for v in sim.variables()}
    settable = [n for n, v in specs.items() if v.causality != "output"]
    done: dict[str, Any] = {}
    for item in settings:
        if "=" not in item:
            raise CliError(f"--set {item!r}: expected NAME=VALUE, e.g. --set current.speed=0.5")
        name, text = (s.strip() for s in item.split("=", 1))
        spec = specs.get(name)
        if spec is None or spec.causality == "output":
            what = "is an output, not a parameter or input" if spec is not None else \
                "is not a parameter or input of this scene"
            near = closest_names(name, settable)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise CliError(f"--set {name}: {what}{hint} (aquamoor vars SCENE lists them)")
        value = parse_value(spec, text)
        sim.set(name, value)
        done[name] = value
    return done


# ---------------------------------------------------------------------------- run
def communication_points(start: float, stop: float, step: float) -> list[float]:
    """start, start + step, ... and stop [s]; a last step shorter than ``step`` when the
    duration is not a multiple of it."""
    n = (stop - start) / step
    k = round(n)
    if abs(n - k) > 1e-9 * max(1.0, n):
        k = math.ceil(n)
    k = max(k, 1)
    return [start + i * step for i in range(k)] + [stop]


def selected_outputs(outputs: list[VariableSpec], given: list[str] | None) -> list[VariableSpec]:
    """The outputs written to -o: all, or those kept by ``--outputs`` (the groups and name
    patterns of ``python -m fmu_build --outputs``); a pattern that keeps nothing is refused."""
    patterns = [x.strip() for item in (given or []) for x in item.split(",") if x.strip()]
    if not patterns:
        return outputs
    from fmu_build.slave import select_outputs
    names = [v.name for v in outputs]
    for p in patterns:
        if not select_outputs(names, [p]):
            near = closest_names(p, names)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise CliError(f"--outputs {p}: matches no output of this scene{hint} "
                           "(groups: all, anchors, knots; patterns such as 'node[*].position[3]')")
    keep = select_outputs(names, patterns)
    return [v for v in outputs if v.name in keep]


def _positive(option: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise CliError(f"{option} = {value!r} is refused: accepted a finite time > 0 s")


def kernels_in_use(sim) -> str:
    """Which code ran (speed differs by 3-8x between them): the solver's backend, on the
    compiled one the wave kernels' build ("avx2" or "base"), and an irregular sea summed in
    single precision (``wave.precision``) and kinematics shared within a stage (``wave.reuse_phase``)."""
    from model.waves import IrregularWave
    wave = sim.system.wave
    sea = ", single-precision sea" if isinstance(wave, IrregularWave) and wave.precision == "single" else ""
    if sim.system.reuse_distance > 0:
        sea += f", kinematics reused within {sim.scene.wave.reuse_phase:g} rad"
    backend = sim.system.backend
    if backend != "compiled":
        return f"{backend} backend{sea}"
    from model import compiled
    return f"compiled backend, {compiled.waves.vector_isa()} wave kernels{sea}"


def run(a: argparse.Namespace) -> int:
    from model.scene import load_scene
    from model.simulator import Simulator

    _positive("--duration", a.duration)
    _positive("--step", a.step)
    if a.output:
        from aquamoor.results import writer_for
    if a.animate:
        from aquamoor.animate import check_target
        try:
            check_target(a.animate)
        except ValueError as e:
            raise CliError(str(e)) from None
    scene = load_scene(Path(a.scene) if Path(a.scene).exists() else a.scene)
    sim = Simulator(scene)
    overrides = apply_settings(sim, a.set or [])
    start, stop, step = sim.default_experiment
    if a.duration is not None:
        stop = start + a.duration
    if a.step is not None:
        step = a.step
    times = communication_points(start, stop, step)
    outputs = selected_outputs([v for v in sim.variables() if v.causality == "output"], a.outputs)

    # files opened before the (possibly long) static solve: a bad path fails at once
    try:
        writer = writer_for(a.output, outputs) if a.output else None
    except ValueError as e:
        raise CliError(str(e)) from None
    series = None
    if a.vtk:
        from aquamoor.vtk import VtkSeries
        series = VtkSeries(a.vtk)
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    wall0 = time.perf_counter()
    try:
        sim.initialize(start)
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    frames = []
    want_geometry = series is not None or a.animate

    def record() -> None:
        if writer is not None:
            writer.add(sim.t, sim.outputs())
        if want_geometry:
            from aquamoor.geometry import snapshot
            snap = snapshot(sim)
            if series is not None:
                series.add(snap)
            if a.animate:
                frames.append(snap)

    from tqdm import tqdm
    error: str | None = None
    interrupted = False
    record()
    # shown only when the run lasts more than 2 s; the unit is simulated time
    bar = tqdm(total=stop - start, unit="s", delay=2.0, file=sys.stderr, disable=a.no_progress,
               desc=scene.name, bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s "
                                           "simulated [{elapsed}<{remaining}{postfix}]")
    try:
        for t0, t1 in zip(times[:-1], times[1:]):
            sim.advance(t0, t1 - t0)
            record()
            bar.set_postfix_str(f"real-time factor {(t1 - start) / (time.perf_counter() - wall0):.3g}",
                                refresh=False)
            bar.update(t1 - t0)
    except StepFailure as e:
        error = str(e)
    except KeyboardInterrupt:
        error, interrupted = f"interrupted at t = {sim.t:g} s", True
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    meta = dict(simulator=sim, version=__version__, started=started, wall_time=wall, start=start, stop=stop,
                step=step, overrides=overrides, scene_file=str(a.scene), completed=error is None, error=error)
    written = []
    if writer is not None:
        writer.close(meta)
        written.append(str(a.output))
    if series is not None:
        written += [str(p) for p in series.close()]
    if a.animate and len(frames) > 1:
        from aquamoor.animate import write_animation
        note = ", ".join(f"{k} = {v}" for k, v in overrides.items())
        write_animation(frames, a.animate, scene.name + (f" ({note})" if note else ""), fps=a.fps,
                        progress=not a.no_progress)
        written.append(str(a.animate))
    if error is not None:
        kept = f"; results up to t = {sim.t:g} s written to {', '.join(written)}" if written else ""
        if interrupted:
            print(f"aquamoor run: {error}{kept}", file=sys.stderr)
            return 130
        raise CliError(error + kept)
    simulated = sim.t - start
    print(f"{scene.name}: {simulated:g} s simulated in {wall:.1f} s wall "
          f"(real-time factor {simulated / max(wall, 1e-9):.3g}; {kernels_in_use(sim)})")
    out = sim.outputs()
    for v in outputs:
        if v.name.endswith("tension") or v.name.endswith("tension_max"):
            print(f"  {v.name} = {out[v.name]:.6g} {v.unit} at t = {sim.t:g} s")
    for w in written:
        print(f"wrote {w}")
    return 0


# ---------------------------------------------------------------------------- vars
def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def variable_row(spec: VariableSpec) -> dict[str, str]:
    """One row of the variables table: name, type, causality, unit, range, start, description."""
    if spec.causality == "output":
        rng, start = "", ""
    elif spec.type == "Boolean":
        rng, start = "true, false", _fmt(spec.start)
    elif spec.type == "String":
        rng, start = "", _fmt(spec.start)
    elif spec.range is not None:        # the scene key's range, open bounds kept: (0, inf)
        rng, start = spec.range.interval(), _fmt(spec.start)
    else:
        lo = "-inf" if spec.min is None else _fmt(float(spec.min))
        hi = "inf" if spec.max is None else _fmt(float(spec.max))
        rng = f"{'(' if spec.min is None else '['}{lo}, {hi}{')' if spec.max is None else ']'}"
        start = _fmt(spec.start)
    return {"name": spec.name, "type": spec.type, "causality": spec.causality, "unit": spec.unit,
            "range": rng, "start": start, "description": spec.description}


COLUMNS = ("name", "type", "causality", "unit", "range", "start", "description")
GROUPS = (("parameter", "Parameters (set before the run: --set, FMU start values)"),
          ("input", "Inputs (continuous during the run)"),
          ("output", "Outputs"))


def variables_text(specs: list[VariableSpec]) -> str:
    """A plain aligned table of the variables."""
    rows = [dict(zip(COLUMNS, COLUMNS))] + [variable_row(s) for s in specs]
    width = {c: max(len(r[c]) for r in rows) for c in COLUMNS[:-1]}
    return "\n".join("  ".join(r[c].ljust(width[c]) for c in COLUMNS[:-1]) + "  " + r["description"]
                     for r in rows).rstrip() + "\n"


def variables_markdown(scene, specs: list[VariableSpec], command: str) -> str:
    """The variables reference of one scene (``docs/variables/<scene>.md``)."""
    counts = {c: sum(1 for s in specs if s.causality == c) for c, _ in GROUPS}
    lines = [f"# Variables of the scene `{scene.name}`", "",
             f"{scene.description}" if scene.description else "", "",
             f"Generated by `{command}`; do not edit. "
             f"{counts['parameter']} parameters, {counts['input']} inputs, {counts['output']} outputs. "
             "Names are the FMU's (1-based indices, the paper's labels); units SI. Parameters are set "
             "with `aquamoor run SCENE --set NAME=VALUE` or as FMU start values, before the run.", ""]
    for causality, heading in GROUPS:
        group = [s for s in specs if s.causality == causality]
        if not group:
            continue
        cols = [c for c in COLUMNS if c != "causality" and not (causality == "output" and c in ("range", "start"))]
        lines += [f"## {heading}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for s in group:
            r = variable_row(s)
            cells = [f"`{r[c]}`" if c == "name" else r[c].replace("|", "\\|") for c in cols]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).replace("\n\n\n", "\n\n")


def vars_command(a: argparse.Namespace) -> int:
    from model.scene import load_scene
    from model.simulator import Simulator
    scene = load_scene(Path(a.scene) if Path(a.scene).exists() else a.scene)
    specs = Simulator(scene).variables()
    if a.causality:
        specs = [s for s in specs if s.causality == a.causality]
    if a.markdown:
        text = variables_markdown(scene, specs, f"aquamoor vars {a.scene} --markdown")
    else:
        text = variables_text(specs)
    sys.stdout.write(text)
    return 0


# ---------------------------------------------------------------------------- entry point
def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="aquamoor", description="Mussel longlines and fish nets in current and "
                                "waves: run a scene, list its variables, build its FMU, sweep load cases.")
    p.add_argument("--version", action="version", version=f"aquamoor {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="run a scene in-process (no FMU), with progress and result files",
                       description="Run a scene with the plain simulator: static equilibrium (init.static), "
                                   "then the dynamics over the scene's [experiment] or --duration.")
    r.add_argument("scene", help="scene TOML file or shipped scene name (test_problem, cascapedia, ...)")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a parameter or input value (repeatable), e.g. --set current.speed=0.5")
    r.add_argument("--duration", type=float, default=None, metavar="T",
                   help="simulated time [s] (default: the scene's [experiment] stop - start)")
    r.add_argument("--step", type=float, default=None, metavar="DT",
                   help="communication step [s]: one result row per step (default: the scene's)")
    r.add_argument("-o", "--output", default=None, metavar="FILE", help="results: FILE.csv or FILE.nc (netCDF)")
    r.add_argument("--outputs", action="append", default=None, metavar="PATTERNS",
                   help="outputs written to -o: comma-separated groups (all, anchors, knots) or name "
                        "patterns such as 'node[*].position[3]'; default all")
    r.add_argument("--vtk", default=None, metavar="DIR", help="ParaView time series (.pvd/.vtu) into DIR")
    r.add_argument("--animate", default=None, metavar="FILE", help="animation FILE.gif (or .mp4 with ffmpeg)")
    r.add_argument("--fps", type=float, default=10.0, help="animation frames per second (one frame per step)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    v = sub.add_parser("vars", help="table of a scene's parameters, inputs and outputs",
                       description="Every parameter, input and output of a scene with type, causality, "
                                   "unit, accepted range, default and description.")
    v.add_argument("scene", help="scene TOML file or shipped scene name")
    v.add_argument("--markdown", action="store_true", help="markdown (docs/variables/<scene>.md)")
    v.add_argument("--causality", choices=["parameter", "input", "output"], default=None,
                   help="only variables of this causality")
    for name, text in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


EXTRAS = {"sweep": "sweep", "report": "plot"}     # optional dependencies: pip install 'aquamoor[...]'


def delegate(command: str, argv: list[str]) -> int:
    if command == "build":
        from fmu_build.__main__ import main as build_main
        return build_main(argv)
    from sweep.cli import report_main, sweep_main
    try:
        return sweep_main(argv) if command == "sweep" else report_main(argv)
    except ModuleNotFoundError as e:      # an optional dependency (dask, distributed, matplotlib)
        print(f"aquamoor {command}: error: needs the package {e.name}: "
              f"pip install 'aquamoor[{EXTRAS[command]}]'", file=sys.stderr)
        return 1


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        return delegate(argv[0], argv[1:])
    p = parser()
    a = p.parse_args(argv)
    if a.command is None:
        p.print_help()
        return 0
    try:
        return run(a) if a.command == "run" else vars_command(a)
    except (CliError, ModelError) as e:
        print(f"aquamoor {a.command}: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"aquamoor {a.command}: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"aquamoor {a.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
