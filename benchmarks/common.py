"""Helpers shared by the benchmark scripts: machine description, best-of timing, timed runs."""
from __future__ import annotations

import os
import platform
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


def per_call_us(fn, calls: int, repeats: int, warmup: int = 50) -> float:
    """Best of ``repeats`` rounds of ``calls`` calls of fn() after ``warmup`` calls, process CPU
    per call [us]."""
    for _ in range(warmup):
        fn()
    best = float("inf")
    for _ in range(repeats):
        c0 = time.process_time()
        for _ in range(calls):
            fn()
        best = min(best, (time.process_time() - c0) / calls)
    return 1e6 * best


def best_ms(f, repeats: int) -> float:
    """Best of ``repeats`` process-CPU timings of f() [ms], after one warm-up call."""
    f()
    b = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        b = min(b, time.process_time() - t0)
    return 1e3 * b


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
