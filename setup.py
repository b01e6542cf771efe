"""Build of the compiled kernels (``model/compiled/*.pyx``, Cython -> C -> one extension each).

Everything else is declared in ``pyproject.toml``; ``pip install -e .`` (``make``) runs this and
puts the extensions next to their sources. Plain ``-O2``-level C without fast-math: the compiled
kernels must agree with the numpy reference to round-off (``tests/test_compiled.py``), and
without ``-march=native`` an FMU built here runs on any x86-64 machine (the wave kernels carry
an AVX2 + FMA variant beside it, picked at run time: ``model/compiled/waves_core.pxi``); ``-g0``: no debug
information, which would make each extension (and every FMU carrying it) several times larger;
``-ffp-contract=off``: the compiler fuses no multiply-add by itself where a target has FMA (the
wave kernels' AVX2 build), so the fused ones are those the source names and a kernel gives the
same bits wherever it is inlined.
"""
from pathlib import Path

import numpy
from Cython.Build import cythonize
from setuptools import Extension, setup

HERE = Path(__file__).parent
extensions = [
    Extension(f"model.compiled.{p.stem}", [str(p.relative_to(HERE))], extra_compile_args=["-O3", "-g0", "-Wno-psabi", "-ffp-contract=off"],
              # the C headers the kernels include (wave_kernels.h): a change rebuilds them
              depends=[str(h.relative_to(HERE)) for h in sorted((HERE / "model" / "compiled").glob("*.h"))],
              include_dirs=[numpy.get_include()],     # the f-path kernels read arrays by its C API
              define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")])
    for p in sorted((HERE / "model" / "compiled").glob("*.pyx"))
]

setup(ext_modules=cythonize(extensions, language_level=3, compiler_directives={
    "boundscheck": False, "wraparound": False, "cdivision": True, "initializedcheck": False}))
