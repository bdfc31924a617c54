"""Build of mrms's optional compiled hot path (``mrms.sim._native_ext``).

Everything else about the package is in ``pyproject.toml``. The extension is
plain C++17 against Python's own headers (no third-party build dependency); it is
``optional``: without a working C++ compiler the install still succeeds and the
simulator runs its Python fast mode (``mrms.sim._native.available()`` says why).
"""

from __future__ import annotations

import os

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCES = ["mrms/sim/_native_src/module.cpp"]
HEADERS = ["mrms/sim/_native_src/dynamics.hpp", "mrms/sim/_native_src/engine.hpp",
           "mrms/sim/_native_src/network.hpp"]


class BuildExt(build_ext):
    """Compiler flags by compiler family; OpenMP when the compiler has it."""

    def build_extension(self, ext: Extension) -> None:
        msvc = self.compiler.compiler_type == "msvc"
        base = ["/O2", "/std:c++17"] if msvc else ["-O3", "-std=c++17", "-fvisibility=hidden"]
        if not msvc and os.environ.get("MRMS_NATIVE_ARCH") == "1":
            base.append("-march=native")  # faster here, but the build then runs only on this CPU
        omp_c, omp_l = (["/openmp"], []) if msvc else (["-fopenmp"], ["-fopenmp"])
        ext.extra_compile_args = base + omp_c
        ext.extra_link_args = omp_l
        try:
            super().build_extension(ext)
        except Exception:  # no OpenMP: the same code on one thread
            ext.extra_compile_args, ext.extra_link_args = base, []
            super().build_extension(ext)


setup(
    ext_modules=[Extension("mrms.sim._native_ext", sources=SOURCES, depends=HEADERS,
                           language="c++", optional=True)],
    cmdclass={"build_ext": BuildExt},
)
