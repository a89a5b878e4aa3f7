"""Shared runner of the immersed-boundary validation scripts: case file -> time loop -> forces.

Each script calls :func:`run_case` and then writes its figure and table under
``validation/results/<name>/`` and exits non-zero beyond its tolerance.
"""
from __future__ import annotations

import argparse
import copy
import csv
import json
import logging
import math
import os
import sys
import tomllib
from pathlib import Path

import numpy as np

from ibm_solver.assembly import build_grid
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.immersed.control_volume import force_coefficient
from ibm_solver.observers import Observer, StepCallback
from ibm_solver.simulation import Simulation

ROOT = Path(__file__).resolve().parent
logger = logging.getLogger("validation")


def arguments(description: str, delta_default: float):
    return parser(description, delta_default).parse_args()


def parser(description: str, delta_default: float) -> argparse.ArgumentParser:
    """The common options (a script may add its own before parsing)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--delta", type=float, default=delta_default, help="fine-box spacing (overrides the case)")
    p.add_argument("--end-time", type=float, default=None, help="end time (overrides the case)")
    p.add_argument("--cfl", type=float, default=None)
    p.add_argument("--range", action="append", default=[], metavar="AX=LO,HI",
                   help="domain extent of a stretched axis (overrides the case; e.g. y=-30,30), repeatable")
    p.add_argument("--tag", default="", help="suffix of the results folder (results/<name><tag>/)")
    return p


def parse_ranges(items: list[str]) -> dict[str, tuple[float, float]]:
    """``["y=-30,30"]`` -> ``{"y": (-30.0, 30.0)}``."""
    out = {}
    for item in items:
        ax, _, rest = item.partition("=")
        lo, hi = (float(v) for v in rest.split(","))
        if ax not in ("x", "y", "z") or not lo < hi:
            raise SystemExit(f"--range {item!r}: expected AX=LO,HI with AX in x, y, z and LO < HI")
        out[ax] = (lo, hi)
    return out


def load(name: str, delta: float | None = None, end_time: float | None = None, cfl: float | None = None,
         ranges: dict | None = None, body: dict | None = None):
    """The case cases/<name>.toml with the given overrides (``body``: keys of its first [[bodies.body]])."""
    raw = tomllib.loads((ROOT.parent / "cases" / f"{name}.toml").read_text())
    if body:
        raw["bodies"]["body"][0].update(body)
    for ax, (lo, hi) in (ranges or {}).items():
        raw["grid"][ax]["range"] = [lo, hi]
    if delta is not None:
        for ax in ("x", "y", "z"):
            if raw["grid"][ax].get("kind") == "stretched":
                raw["grid"][ax]["delta"] = delta
    if end_time is not None:
        raw["time"]["end_time"] = end_time
    if cfl is not None:
        raw["time"]["cfl"] = cfl
    return case_from_dict(raw, f"{name}.toml")


def fixed_step_case(case, max_velocity: float = 1.0):
    """The case with a fixed dt = cfl * min spacing / max_velocity in place of its adaptive step, so that
    the force records are equally spaced; returns (case, dt)."""
    raw = copy.deepcopy(dict(case.raw))
    grid = build_grid(case["grid"])
    dt = case["time"]["cfl"] * grid.min_spacing() / max_velocity
    raw["time"] = {"end_time": case["time"]["end_time"], "dt": dt}
    return case_from_dict(raw, case.source), dt


def uniform_stream(state, grid) -> None:
    """Initial field (for ``run_case(initial=...)``): the unit stream along x exists at t = 0, as a body
    started impulsively sees it in its own frame."""
    state.u[...] = 1.0


class _Initial(Observer):
    """Changes the initial field of a fresh run before its first step."""

    def __init__(self, fn):
        self.fn = fn

    def on_start(self, sim) -> None:
        if sim.restarted_from is None:
            self.fn(sim.state, sim.grid)


class _Progress(Observer):
    """A log line every ``every`` steps: the first body's force and max|div u|."""

    def __init__(self, every: int):
        self.every = every

    def on_step(self, sim, dt: float) -> None:
        if (sim.state.step - 1) % self.every == 0:
            rec = sim.solver.forcing.forces.last_records[0]
            logger.info("t = %.3f  F = %s  div = %.2e", sim.state.t, np.round(rec.force, 4),
                        sim.stepper.max_divergence(sim.state))


def run_case(case, max_velocity: float = 1.0, every=None, initial=None, on_step=None, bodies=None, out_dir=None):
    """Run the case with its bodies through the run path of ``ibm-solver run`` (:class:`Simulation`, the
    same seam and observers), with a fixed dt (:func:`fixed_step_case`); outputs in ``out_dir`` (default
    runs/validation/<case name>, beside the repository's other runs).
    Returns (forcing, stepper, state, grid, wall seconds per step).
    ``bodies``: optional function of the case's Body list returning the bodies to use (e.g. a motion
    that [bodies] cannot express).
    ``initial(state, grid)``: optional change of the initial field (before the first step);
    ``on_step(state, forcing, grid)``: optional call after every step (diagnostics)."""
    case, dt = fixed_step_case(case, max_velocity)
    out_dir = Path(out_dir) if out_dir is not None else ROOT.parent / "runs" / "validation" / case.name
    observers = []
    if initial is not None:
        observers.append(_Initial(initial))
    if on_step is not None:
        observers.append(StepCallback(lambda sim: on_step(sim.state, sim.solver.forcing, sim.grid)))
    if every:
        observers.append(_Progress(every))
    sim = Simulation(case, out_dir, progress="none", observers=observers, body_transform=bodies, overwrite=True)
    logger.info("%s: grid %s (%d cells), dt %.4g -> %s", case.name, sim.grid.shape, sim.grid.cells, dt, out_dir)
    sim.run()
    wall = sim.wall_seconds / max(sim.steps_this_run, 1)
    return sim.solver.forcing, sim.stepper, sim.state, sim.grid, wall


def as_membranes(bodies):
    """The same bodies with their plates forced through markers and a regularized delta function
    (:class:`ibm_solver.immersed.Membrane`, immersed/regularized.py): a ``bodies`` transform of
    :func:`run_case` and of :class:`Simulation`."""
    from ibm_solver.immersed import Body, Membrane

    return [Body(b.name, Membrane.from_plate(b.shape), b.motion, b.torque_point, b.strip_edges) for b in bodies]


def coefficients(forcing, case, grid, body_index: int = 0):
    """t and C_F (n, 3) of one body with the case's reference area (per unit span in 2D)."""
    b = case["bodies"]["body"][body_index]
    s = forcing.forces.series(b["name"])
    area = b["reference_area"] * (grid.z.length if grid.is_2d else 1.0)
    return s["t"], force_coefficient(s["force"], b["reference_velocity"], area)


def plate_frame_means(forcing, window, length: float, body: str = "plate", momentum_balance: bool = False) -> dict:
    """Time means over ``window`` = (t0, t1] of a fixed-orientation plate's force as 2 F / length (U = c =
    1; ``length`` the span, or the z width in 2D): ``C_N`` along the body x axis (the plate normal),
    ``C_T`` towards the trailing edge (against the body y axis) and the inertial ``C_x``, ``C_y``.
    ``momentum_balance``: the fluid's momentum balance -sum f dV = F + F_lines + F_layer instead of the recorded
    force (they differ for a sheet by the tangential line-pressure force and the forcing layer's fluid,
    immersed/control_volume.py); ``C_T_recorded`` is the recorded force's either way."""
    s = forcing.forces.series(body)
    R = forcing.bodies[[b.name for b in forcing.bodies].index(body)].state(0.0)[0]
    sel = (s["t"] > window[0]) & (s["t"] <= window[1])
    recorded = np.mean(s["force"][sel], axis=0)
    mean = (recorded + np.mean(s["line_force"][sel] + s["layer_force"][sel], axis=0) if momentum_balance
            else recorded)
    coef = 2.0 / length
    return {"C_N": coef * float(mean @ R[:, 0]), "C_T": -coef * float(mean @ R[:, 1]),
            "C_x": coef * float(mean[0]), "C_y": coef * float(mean[1]), "steps": int(s["t"].size),
            "C_N_recorded": coef * float(recorded @ R[:, 0]), "C_T_recorded": -coef * float(recorded @ R[:, 1])}


def results_dir(name: str, tag: str = "") -> Path:
    d = ROOT / "results" / f"{name}{tag}"
    d.mkdir(parents=True, exist_ok=True)
    return d


def write_history(path: Path, t: np.ndarray, columns: dict[str, np.ndarray], every: int = 1) -> None:
    """A small CSV of time series (every ``every``-th record and the last one)."""
    idx = np.unique(np.r_[np.arange(0, len(t), every), len(t) - 1]) if len(t) else np.arange(0)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t"] + list(columns))
        for i in idx:
            w.writerow([f"{t[i]:.6g}"] + [f"{columns[k][i]:.6g}" for k in columns])


def write_table(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def within(value: float, lo: float, hi: float, tol: float) -> bool:
    """value inside [lo (1 - tol), hi (1 + tol)]."""
    return lo * (1 - tol) <= value <= hi * (1 + tol)


def command_line() -> str:
    """The command that reproduces this run (from the validation folder)."""
    return "NUMBA_NUM_THREADS=1 python " + " ".join([Path(sys.argv[0]).name] + sys.argv[1:])


def write_summary(out: Path, title: str, rows: list[dict], info: dict, stem: str = "summary") -> list[str]:
    """<stem>.csv (rows), <stem>.json (rows + info) and <stem>.md (title, info, table); returns the
    Markdown lines.  ``info``: run facts (grid, dt, steps, wall time, ...), written as given."""
    write_table(out / f"{stem}.csv", rows)
    info = {"command": command_line(), "load_average_1min_at_end": round(os.getloadavg()[0], 2), **info}
    (out / f"{stem}.json").write_text(json.dumps({"title": title, "info": info, "rows": rows}, indent=1,
                                                  default=str) + "\n")
    keys = list(rows[0])
    md = [f"# {title}", ""] + [f"- {k}: {v}" for k, v in info.items()] + [
        "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    md += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    (out / f"{stem}.md").write_text("\n".join(md) + "\n")
    return md


def run_info(case, grid, wall: float, steps: int | None = None, stepper=None) -> dict:
    """Facts of a run for the summaries (with ``stepper``: each stage's share of the step time)."""
    dt = case["time"]["cfl"] * grid.min_spacing()
    n = steps if steps is not None else int(math.ceil(case["time"]["end_time"] / dt - 1e-9))
    return {"grid": "x".join(str(s) for s in grid.shape), "cells": grid.cells,
            "x_range": [float(grid.x.nodes[0]), float(grid.x.nodes[-1])],
            "y_range": [float(grid.y.nodes[0]), float(grid.y.nodes[-1])],
            "min_spacing": round(grid.min_spacing(), 6), "dt": round(dt, 6), "steps": n,
            "end_time": case["time"]["end_time"], "s_per_step": round(wall, 4),
            "wall_s": round(wall * n, 1),
            "ns_per_cell_step": round(wall / grid.cells * 1e9, 1),
            **({"stage_share": {k: round(v / (wall * n), 4) for k, v in stepper.stage_seconds.items()}}
               if stepper is not None and wall > 0 else {})}
