"""``forces.h5``: the per-step force, torque and power of every immersed body, written by one observer.

Layout (one HDF5 file, one extendible 1D dataset per column, one row per time step):

  t, step, dt          end time of the step, step number, step length (case time units), at the root
  <body>/<column>      one group per body (its [bodies] name), the columns of its :class:`BodyColumns`

A rigid body's columns (:class:`RigidBodyColumns`):

  Fx Fy Fz             the force of the fluid on the body, averaged over the step (case units, rho = 1)
  Tx Ty Tz             the torque about the body's torque point
  P                    the aerodynamic power (spec eq. 3.3 sign: > 0 when the body works on the fluid)
  C_Fx C_Fy C_Fz C_P   2 F / (U^2 A) and 2 P / (U^3 A) with the body's reference_velocity U and
                       reference_area A (a 2D run: A per unit span times the domain's z length)
  strip.NN.{Fx,Fy,Fz,P} the same per spanwise strip NN (``strips`` > 0)

A flapping wing's columns are those of :class:`ibm_solver.flapping.recorder.WingColumns`.

The records come from the Lee et al. (2011) integrals (:mod:`ibm_solver.immersed.control_volume`) of the
step just taken.  A restart drops the rows after the checkpoint's step, so the file equals the
uninterrupted run's.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Protocol

import h5py
import numpy as np

from ..io.timeseries import TimeSeriesWriter
from ..ns.parallel import on_root
from . import Observer

logger = logging.getLogger(__name__)

FORCES_NAME = "forces.h5"
SHARED_COLUMNS = {"t": "end time of the step (case time units)", "step": "step number",
                  "dt": "step length (case time units)"}
STRIP_QUANTITIES = ("Fx", "Fy", "Fz", "P")


SHEET_COLUMNS = {**{f"F{a}_lines": f"a sheet's tangential line-pressure force left out of F{a} (0 for other "
                                  "bodies)" for a in "xyz"},
                 "P_lines": "the power of F_lines, left out of P",
                 **{f"F{a}_layer": f"the force of the fluid in a sheet's forcing layer left out of F{a} (0 for "
                                   "other bodies; F + F_lines + F_layer = -sum f dV, the fluid's momentum balance)"
                    for a in "xyz"},
                 "P_layer": "the power of F_layer, left out of P"}


def sheet_columns(rec) -> dict[str, float]:
    """The SHEET_COLUMNS of a ForceRecord (immersed/control_volume.py, module doc)."""
    row = {f"F{a}_lines": float(v) for a, v in zip("xyz", rec.line_force)}
    row["P_lines"] = float(rec.line_power)
    row.update({f"F{a}_layer": float(v) for a, v in zip("xyz", rec.layer_force)})
    row["P_layer"] = float(rec.layer_power)
    return row


def strip_column(i: int, q: str) -> str:
    return f"strip.{i:02d}.{q}"


class BodyColumns(Protocol):
    """What one body contributes to forces.h5: its column names with descriptions, and a row."""

    def columns(self) -> dict[str, str]: ...

    def row(self, rec, dt: float) -> dict[str, float]: ...

    def restore(self, data: dict[str, np.ndarray]) -> None: ...


class RigidBodyColumns:
    """Force, torque, power, coefficients and strips of one body (see module doc).

    reference_velocity, reference_area   U and A of the coefficients (A already per the run's span)
    n_strips                             spanwise strips of the body (0: none)"""

    def __init__(self, reference_velocity: float, reference_area: float, n_strips: int = 0):
        self.velocity = float(reference_velocity)
        self.area = float(reference_area)
        self.n_strips = int(n_strips)

    def columns(self) -> dict[str, str]:
        cols = {}
        for a in "xyz":
            cols[f"F{a}"] = f"force of the fluid on the body, {a} (rho = 1 case units), step mean"
        for a in "xyz":
            cols[f"T{a}"] = f"torque about the body's torque point, {a}"
        cols["P"] = "aerodynamic power (spec eq. 3.3 sign: > 0, the body works on the fluid)"
        for a in "xyz":
            cols[f"C_F{a}"] = f"force coefficient 2 F{a} / (U^2 A)"
        cols["C_P"] = "power coefficient 2 P / (U^3 A)"
        cols.update(SHEET_COLUMNS)
        for i in range(self.n_strips):
            for q in STRIP_QUANTITIES:
                cols[strip_column(i, q)] = f"strip {i}: {cols[q]}"
        return cols

    def row(self, rec, dt: float) -> dict[str, float]:
        cf = 2.0 / (self.velocity ** 2 * self.area)
        row = {}
        for a, f in zip("xyz", rec.force):
            row[f"F{a}"] = float(f)
            row[f"C_F{a}"] = float(cf * f)
        for a, m in zip("xyz", rec.torque):
            row[f"T{a}"] = float(m)
        row["P"] = float(rec.power)
        row["C_P"] = float(2.0 * rec.power / (self.velocity ** 3 * self.area))
        row.update(sheet_columns(rec))
        if self.n_strips and rec.strips is not None:
            for i in range(self.n_strips):
                for q, v in zip(STRIP_QUANTITIES, (*rec.strips[i], rec.strip_power[i])):
                    row[strip_column(i, q)] = float(v)
        return row

    def restore(self, data: dict[str, np.ndarray]) -> None:
        return None


def body_column_name(body: str, column: str) -> str:
    return f"{body}/{column}"


class BodyForcesObserver(Observer):
    """Writes forces.h5 for every body (see module doc).

    out_dir      the run directory
    providers    {body name: BodyColumns}, in [bodies] order
    """

    def __init__(self, out_dir, providers: dict):
        self.path = Path(out_dir) / FORCES_NAME
        self.providers = dict(providers)
        self.writer = None
        self.t_last = 0.0

    def on_start(self, sim) -> None:
        cols = dict(SHARED_COLUMNS)
        for name, p in self.providers.items():
            cols.update({body_column_name(name, k): v for k, v in p.columns().items()})
        self.writer = TimeSeriesWriter(self.path, cols, restart_step=sim.restarted_from, flush_rows=200,
                                       flush_seconds=30.0, enabled=sim.is_root, attrs=sim.record_attrs)
        self.t_last = float(sim.state.t)
        if sim.restarted_from is not None:
            data = on_root(sim.decomposition, lambda: {name: self._read_back(name) for name in self.providers})
            for name, p in self.providers.items():
                p.restore(data[name])

    def _read_back(self, body: str) -> dict:
        """The rows kept on a restart: the shared columns and one body's, by column name."""
        data = {k: self.writer.column(k) for k in SHARED_COLUMNS}
        prefix = body_column_name(body, "")
        for name in self.writer.columns:
            if name.startswith(prefix):
                data[name[len(prefix):]] = self.writer.column(name)
        return data

    def on_step(self, sim, dt: float) -> None:
        records = sim.solver.forcing.forces.last_records
        t = float(records[0].t)
        step_dt = t - self.t_last     # the records' time axis: consecutive rows tile it exactly
        self.t_last = t
        row = {"t": t, "step": int(records[0].step), "dt": step_dt}
        for rec in records:
            provider = self.providers[rec.body]
            row.update({body_column_name(rec.body, k): v for k, v in provider.row(rec, step_dt).items()})
        self.writer.append(**row)

    def on_checkpoint(self, sim) -> None:
        self.writer.flush()

    def flush(self) -> None:
        self.writer.flush()

    def on_finish(self, sim, status: str) -> None:
        if self.writer is not None:
            self.writer.close()


def read_body_forces(source, body: str) -> dict[str, np.ndarray]:
    """One body's columns of a forces.h5 (a path, or an open h5py File), with the shared t, step, dt,
    all cut to the shortest column."""
    if not isinstance(source, h5py.File):
        with h5py.File(source, "r", locking=False) as f:
            return read_body_forces(f, body)
    f = source
    if body not in f:
        raise KeyError(f"{f.filename} holds no body {body!r} (bodies: {body_names(f)})")
    data = {k: f[k][...] for k in SHARED_COLUMNS if k in f}
    group = f[body]
    data.update({k: group[k][...] for k in group if isinstance(group[k], h5py.Dataset)})
    n = min((v.shape[0] for v in data.values()), default=0)
    return {k: v[:n] for k, v in data.items()}


def body_names(source) -> list[str]:
    """The bodies of a forces.h5 (a path, or an open h5py File): its groups."""
    if not isinstance(source, h5py.File):
        with h5py.File(source, "r", locking=False) as f:
            return body_names(f)
    return [k for k in source if isinstance(source[k], h5py.Group)]
