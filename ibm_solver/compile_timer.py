"""The wall time numba spends compiling, so that run timings and the ETA leave it out.

:class:`CompileTimer` listens to numba's ``numba:compile`` events (nested compilations counted once)
while it is installed (a context manager).  ``seconds`` is the compilation time so far [s].
"""
from __future__ import annotations

from numba.core import event


class CompileTimer:
    """Compilation wall time [s] while installed (``with CompileTimer() as timer: ... timer.seconds``)."""

    KIND = "numba:compile"

    def __init__(self):
        self._listener = event.TimingListener()

    @property
    def seconds(self) -> float:
        return float(self._listener.duration) if self._listener.done else 0.0

    def __enter__(self):
        event.register(self.KIND, self._listener)
        return self

    def __exit__(self, *exc):
        event.unregister(self.KIND, self._listener)
        return False
