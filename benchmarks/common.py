"""Helpers shared by the benchmark scripts: machine description, best-of timing, old code."""
from __future__ import annotations

import importlib.util
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy

REPO = Path(__file__).resolve().parents[1]


def machine() -> str:
    """Cores, CPU model, OS, Python, numpy and scipy versions (the load is the caller's)."""
    cpu = platform.processor() or platform.machine()
    if Path("/proc/cpuinfo").exists():
        names = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                 if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    return (f"{os.cpu_count()} cores (nproc), {cpu}, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")


def best_ms(f, repeats: int) -> float:
    """Best of ``repeats`` process-CPU timings of f() [ms], after one warm-up call."""
    f()
    b = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        b = min(b, time.process_time() - t0)
    return 1e3 * b


def module_at(rev: str, path: str, name: str):
    """``path`` (relative to the repository) at git revision ``rev``, as a module ``name``."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:{path}"], check=True,
                         capture_output=True, text=True).stdout
    tmp = Path(tempfile.mkdtemp()) / f"{name}.py"
    tmp.write_text(src)
    spec = importlib.util.spec_from_file_location(name, tmp)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod           # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def timed_run(sim, t_end: float, step: float, keys: tuple[str, ...]) -> dict:
    """Advance an initialised Simulator to ``t_end`` [s] in communication steps ``step`` [s],
    timing only ``advance`` (process CPU); the outputs ``keys`` after each step and the solver's
    counters."""
    n = int(round(t_end / step))
    outs, cpu, t = [], 0.0, 0.0
    for i in range(n):
        c0 = time.process_time()
        sim.advance(t, step)
        cpu += time.process_time() - c0
        t = (i + 1) * step
        outs.append([sim.get(k) for k in keys])
    s = sim.solver
    return {"cpu": cpu, "out": np.array(outs),
            "counters": {c: int(getattr(s, c)) for c in ("naccepted", "nrejected", "nfev", "njev", "nlu")}}
