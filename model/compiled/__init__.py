"""Compiled kernels (Cython, built by ``pip install -e .`` / ``make``; sources ``*.pyx`` here).

Each kernel module mirrors one numpy module of the model (``springs`` <-> ``model.components.springs``,
...); the numpy code is the reference (``solver.backend = "numpy"``) that
``tests/test_compiled.py`` compares every kernel with. A kernel that is not built is None here
(the numpy backend still runs); :func:`require` is called when a scene asks for the compiled
backend (the default) and tells how to build them.
"""
from __future__ import annotations

import importlib
from types import ModuleType

from model.errors import SceneError

KERNELS = ("springs", "drag", "bodies", "blocktree", "assembly", "waves", "net", "nodes",
           "esdirk", "explicit")
MISSING: dict[str, str] = {}


def _load(name: str) -> ModuleType | None:
    try:
        return importlib.import_module("." + name, __name__)
    except ImportError as exc:          # not built (a source checkout without `make`)
        MISSING[name] = str(exc)
        return None


springs = _load("springs")
drag = _load("drag")
bodies = _load("bodies")
blocktree = _load("blocktree")
assembly = _load("assembly")
waves = _load("waves")
net = _load("net")
nodes = _load("nodes")
esdirk = _load("esdirk")
explicit = _load("explicit")
AVAILABLE = not MISSING


def require() -> None:
    """Raise a clear error when the compiled kernels are not built."""
    if MISSING:
        name, why = next(iter(MISSING.items()))
        raise SceneError("solver.backend", "compiled",
                         "'numpy', or build the compiled kernels first (`make` or `pip install -e .` in "
                         f"the repository; model.compiled.{name} failed to import: {why})")
