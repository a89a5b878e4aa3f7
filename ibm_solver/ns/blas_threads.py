"""OpenBLAS thread control without threadpoolctl: find every OpenBLAS loaded in the process (numpy's and
scipy's) and set its thread count through ctypes.

Why: after each BLAS call OpenBLAS's worker threads busy-wait for a while.  A time step calls BLAS only
for small reductions and the Poisson solver's products (which it splits over its own Python threads,
OpenBLAS at one thread each), so on a 2-core machine the spinning workers only take a core from the next
numba kernel: the draft beetle step (601,593 cells) ran at 293-298 ns/cell/step with OpenBLAS free and 210
with it at one thread (docs/performance.md, "The stages of a step").  :class:`SingleThreadedBLAS` holds
OpenBLAS at one thread around a step.
"""
from __future__ import annotations

import ctypes
from functools import lru_cache


def _openblas_libraries() -> list:
    """ctypes handles of every OpenBLAS shared library loaded in this process (numpy's, scipy's)."""
    try:
        with open("/proc/self/maps") as maps:
            names = {line.split()[-1] for line in maps if "/" in line}
    except OSError:
        return []
    libraries = []
    for path in sorted(p for p in names if "openblas" in p.rsplit("/", 1)[-1].lower() and ".so" in p):
        try:
            libraries.append(ctypes.CDLL(path))
        except OSError:
            continue
    return libraries


def openblas_kernels() -> list[str]:
    """The kernel family each loaded OpenBLAS chose when it loaded (``openblas_get_corename``: e.g.
    "Haswell" for AVX2, "SkylakeX" for AVX-512; ``OPENBLAS_CORETYPE`` overrides its choice)."""
    names = []
    for lib in _openblas_libraries():
        for prefix in ("scipy_openblas", "openblas"):
            getter = (getattr(lib, f"{prefix}_get_corename64_", None)
                      or getattr(lib, f"{prefix}_get_corename", None))
            if getter is not None:
                getter.restype = ctypes.c_char_p
                names.append(getter().decode())
                break
    return names


def describe_kernels(names: list[str]) -> str:
    """"OpenBLAS kernels <family>[, <family>]" of :func:`openblas_kernels`' list (each family once)."""
    return "OpenBLAS kernels " + (", ".join(sorted(set(names))) or "none found")


def openblas_thread_setters() -> list:
    """(set, get) ctypes functions of every OpenBLAS loaded in this process (numpy's, scipy's)."""
    found = []
    for lib in _openblas_libraries():
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                setter = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                getter = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                if setter is not None and getter is not None:
                    getter.restype = ctypes.c_int
                    found.append((setter, getter))
                    break
            else:
                continue
            break
    return found


@lru_cache(maxsize=1)
def _cached_setters() -> tuple:
    return tuple(openblas_thread_setters())


class SingleThreadedBLAS:
    """Context manager: every loaded OpenBLAS runs on one thread inside; the counts are restored on exit.
    A no-op where no OpenBLAS is found (another BLAS, or none loaded yet)."""

    def __init__(self):
        self._saved = []

    def __enter__(self):
        setters = _cached_setters()
        self._saved = [(set_threads, get()) for set_threads, get in setters]
        for set_threads, n in self._saved:
            if n != 1:
                set_threads(1)
        return self

    def __exit__(self, *exc):
        for set_threads, n in self._saved:
            if n != 1:
                set_threads(n)
        self._saved = []
        return False
