"""``timeseries.h5``: one 1D dataset per column, one row per recorded step.

Default columns: t, step, dt, cfl, kinetic_energy, max_divergence.  More columns (forces, power, ...)
are added with :meth:`TimeSeriesWriter.add_column`; rows written before a column existed read NaN.
A column name with a slash ("wing/Fx") is a dataset in a group.

Crash consistency: the writer holds every row in memory, and each flush writes the whole file anew
through a temporary file and a rename (:func:`~ibm_solver.io.atomic.atomic_output`), so that a reader, or
a run killed at any moment, finds either the previous complete file or the new one, never a torn one.
Rows are flushed every ``flush_rows`` rows or ``flush_seconds`` seconds, and before every checkpoint.
On restart, the rows after the checkpoint's step are dropped, so that the file continues exactly as the
uninterrupted run's.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

import h5py
import numpy as np

from .atomic import atomic_output

logger = logging.getLogger(__name__)

DEFAULT_COLUMNS = {
    "t": "time (case units)",
    "step": "time-step number after the step",
    "dt": "time step used for the step ending at t",
    "cfl": "max over cells of sum_a |u_a| dt / dx_a after the step",
    "kinetic_energy": "integral of (u^2 + v^2 + w^2)/2 over the domain",
    "max_divergence": "max over cells of |div u - q| after the projection",
}


def _dtype(name: str):
    return np.int64 if name.rsplit("/", 1)[-1] == "step" else np.float64


def _fill(dtype):
    return -1 if dtype == np.int64 else np.nan


class TimeSeriesWriter:
    """Column store of one HDF5 file (rank 0 only; other ranks pass ``enabled=False``).

    ``attrs``: file attributes written with every flush (e.g. the case's fingerprint)."""

    def __init__(self, path, columns=DEFAULT_COLUMNS, *, restart_step: int | None = None,
                 flush_rows: int = 100, flush_seconds: float = 10.0, enabled: bool = True, attrs=None):
        self.path = Path(path)
        self.enabled = enabled
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        self.attrs = dict(attrs or {})
        self._buffer: list[dict] = []
        self._last_flush = time.monotonic()
        self._descriptions: dict[str, str] = {}
        self._columns: dict[str, np.ndarray] = {}   # flushed rows of every column
        self._n = 0                                   # number of flushed rows
        if not enabled:
            self._descriptions = dict(columns)
            return
        if restart_step is not None and self.path.exists():
            self._read_back(restart_step)
        for name, doc in columns.items():
            self._ensure(name, doc)
        self._write()

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self._descriptions)

    @property
    def rows(self) -> int:
        return self._n + len(self._buffer) if self.enabled else 0

    def column(self, name: str) -> np.ndarray:
        """The rows of one column so far (flushed and buffered)."""
        self.flush_to_memory()
        return self._columns[name][:self._n].copy()

    def _ensure(self, name: str, doc: str) -> None:
        if name in self._descriptions:
            return
        self._descriptions[name] = doc
        dtype = _dtype(name)
        self._columns[name] = np.full(self._n, _fill(dtype), dtype=dtype)

    def add_column(self, name: str, description: str = "") -> None:
        """A new column; earlier rows read NaN in it."""
        self.flush_to_memory()
        self._ensure(name, description)

    def append(self, **values) -> None:
        unknown = set(values) - set(self._descriptions)
        if unknown:
            raise KeyError(f"unknown time-series column(s) {sorted(unknown)}; add them with add_column()")
        if not self.enabled:
            return
        self._buffer.append(values)
        if len(self._buffer) >= self.flush_rows or time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()

    def flush_to_memory(self) -> None:
        """Move the buffered rows into the column arrays (no file write)."""
        if not self._buffer:
            return
        m = len(self._buffer)
        for name, old in self._columns.items():
            fill = _fill(old.dtype)
            new = np.array([row.get(name, fill) for row in self._buffer], dtype=old.dtype)
            self._columns[name] = np.concatenate([old[:self._n], new])
        self._n += m
        self._buffer.clear()

    def flush(self) -> None:
        """Write every row so far to the file, atomically."""
        self._last_flush = time.monotonic()
        if not self.enabled:
            return
        self.flush_to_memory()
        self._write()

    def _write(self) -> None:
        with atomic_output(self.path) as tmp:
            with h5py.File(tmp, "w") as f:
                for k, v in self.attrs.items():
                    f.attrs[k] = v
                for name, data in self._columns.items():
                    ds = f.create_dataset(name, data=data[:self._n], maxshape=(None,),
                                          chunks=(max(1, min(1024, self._n)),) if self._n else True)
                    ds.attrs["description"] = self._descriptions[name]

    def _read_back(self, step: int) -> None:
        """The rows up to ``step`` of an existing file (a restart)."""
        with h5py.File(self.path, "r") as f:
            names = [n for n in dataset_names(f) if f[n].ndim == 1]
            data = {n: f[n][...] for n in names}
            docs = {n: f[n].attrs.get("description", "") for n in names}
        if "step" not in data:
            return
        steps = data["step"]
        keep = int(np.searchsorted(steps, step, side="right")) if np.all(np.diff(steps) >= 0) else \
            int(np.count_nonzero(steps <= step))
        n = min([keep] + [v.shape[0] for v in data.values()])
        self._n = n
        for name in names:
            self._descriptions[name] = str(docs[name])
            self._columns[name] = np.asarray(data[name][:n], dtype=_dtype(name))
        logger.info("%s: kept %d rows up to step %d", self.path.name, n, step)

    def close(self) -> None:
        if self.enabled and (self._buffer or not self.path.exists()):
            self.flush()
        self.enabled = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def dataset_names(f) -> list[str]:
    """Paths of every dataset in the file, groups included ("t", "wing/Fx", ...)."""
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    return names


def read_timeseries(path) -> dict[str, np.ndarray]:
    """All columns of a time-series file as numpy arrays, keyed by their paths ("t", "wing/Fx", ...)."""
    with h5py.File(path, "r") as f:
        return {name: f[name][...] for name in dataset_names(f)}
