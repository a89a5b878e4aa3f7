"""``timeseries.h5``: one extendible 1D dataset per column, one row per recorded step.

Default columns: t, step, dt, cfl, kinetic_energy, max_divergence.  More columns (forces, power, ...)
are added with :meth:`TimeSeriesWriter.add_column`; rows written before a column existed read NaN.
A column name with a slash ("wing/Fx") is a dataset in a group.
Rows are buffered and written in blocks, flushed every ``flush_rows`` rows or ``flush_seconds`` seconds.
On restart, rows after the checkpoint's step are dropped so that the file matches an uninterrupted run.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

import h5py
import numpy as np

logger = logging.getLogger(__name__)

DEFAULT_COLUMNS = {
    "t": "time (case units)",
    "step": "time-step number after the step",
    "dt": "time step used for the step ending at t",
    "cfl": "max over cells of sum_a |u_a| dt / dx_a after the step",
    "kinetic_energy": "integral of (u^2 + v^2 + w^2)/2 over the domain",
    "max_divergence": "max over cells of |div u| after the projection",
}
_CHUNK = 1024


class TimeSeriesWriter:
    """Append-only column store in an HDF5 file (rank 0 only; other ranks pass ``enabled=False``)."""

    def __init__(self, path, columns=DEFAULT_COLUMNS, *, restart_step: int | None = None,
                 flush_rows: int = 100, flush_seconds: float = 10.0, enabled: bool = True):
        self.path = Path(path)
        self.enabled = enabled
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        self._buffer: list[dict] = []
        self._last_flush = time.monotonic()
        self._descriptions = dict(columns)
        if not enabled:
            self._file = None
            return
        if restart_step is not None and self.path.exists():
            self._file = h5py.File(self.path, "a")
            self._truncate_after(restart_step)
        else:
            self._file = h5py.File(self.path, "w")
        for name, doc in columns.items():
            self._ensure(name, doc)

    @property
    def file(self):
        """The open h5py File (None on ranks that do not write)."""
        return self._file

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self._descriptions)

    @property
    def rows(self) -> int:
        if self._file is None:
            return 0
        return (self._file["t"].shape[0] if "t" in self._file else 0) + len(self._buffer)

    def _ensure(self, name: str, doc: str) -> None:
        f = self._file
        if name in f:
            return
        dtype = np.int64 if name == "step" else np.float64
        n = f["t"].shape[0] if "t" in f and name != "t" else 0
        ds = f.create_dataset(name, shape=(n,), maxshape=(None,), chunks=(_CHUNK,), dtype=dtype,
                              fillvalue=np.nan if dtype == np.float64 else -1)
        ds.attrs["description"] = doc

    def add_column(self, name: str, description: str = "") -> None:
        """A new column; earlier rows read NaN in it."""
        if self._file is not None:
            self.flush()
            self._ensure(name, description)
        self._descriptions.setdefault(name, description)

    def append(self, **values) -> None:
        unknown = set(values) - set(self._descriptions)
        if unknown:
            raise KeyError(f"unknown time-series column(s) {sorted(unknown)}; add them with add_column()")
        if self._file is None:
            return
        self._buffer.append(values)
        if len(self._buffer) >= self.flush_rows or time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        self._last_flush = time.monotonic()
        if self._file is None:
            return
        if self._buffer:
            n0 = self._file["t"].shape[0]
            m = len(self._buffer)
            for name in self._descriptions:
                ds = self._file[name]
                fill = -1 if ds.dtype == np.int64 else np.nan
                col = np.array([row.get(name, fill) for row in self._buffer], dtype=ds.dtype)
                ds.resize((n0 + m,))
                ds[n0:] = col
            self._buffer.clear()
        self._file.flush()

    def _truncate_after(self, step: int) -> None:
        f = self._file
        if "step" not in f:
            return
        steps = f["step"][...]
        keep = int(np.searchsorted(steps, step, side="right")) if np.all(np.diff(steps) >= 0) else \
            int(np.count_nonzero(steps <= step))
        for name in dataset_names(f):
            if f[name].ndim == 1:
                f[name].resize((min(keep, f[name].shape[0]),))
                self._descriptions.setdefault(name, f[name].attrs.get("description", ""))
        logger.info("time series: kept %d rows up to step %d", keep, step)

    def close(self) -> None:
        if self._file is not None:
            self.flush()
            self._file.close()
            self._file = None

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
