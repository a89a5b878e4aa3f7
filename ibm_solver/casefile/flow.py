"""Case sections of a flow run (no bodies): [case], [grid], [flow], [boundary], [time], [initial], [output].

Every key is documented in ``docs/case_files.md``.  All quantities are non-dimensional (case units).
The validated sections are plain dicts (JSON-serialisable, so that the case fingerprint can hash them);
:func:`ibm_solver.assembly.build_grid` turns the validated [grid] into a :class:`~ibm_solver.ns.grid.Grid`.
"""
from __future__ import annotations

import logging
import math
import os
from typing import Any, Mapping

from ..errors import CaseError
from ..ns.boundary import FACES, KINDS, ConvectiveOutflow, Inflow, Periodic, Symmetry, Wall, face_name
from ..ns.grid import stretched_nodes, uniform_nodes
from .schema import REQUIRED, Spec, check_table, check_value, require_section

logger = logging.getLogger(__name__)

FLOW_SECTIONS = ("grid", "flow", "boundary", "time", "initial", "output")
AXES = ("x", "y", "z")
CFL_LIMIT = 1.7

# Peak memory of a run, bytes per cell (all field and work arrays, Poisson solver included).  This is
# the design bound of ``ibm-solver bench`` (<= 400 B/cell); the memory check uses it before any work.
ESTIMATED_BYTES_PER_CELL = 400

# ---------------------------------------------------------------------------------------------- [case]
def _run_name_problem(name: str):
    """Why ``name`` cannot name a folder under runs/ (None if it can)."""
    if not name.strip():
        return "must not be empty"
    if "/" in name or "\\" in name or name.strip() in (".", ".."):
        return "must be a plain name (no '/', '\\', '.' or '..'): it names the folder runs/<name>"
    return None


CASE_SPECS = {
    "name": Spec(str, REQUIRED, check=_run_name_problem,
                 doc="short name of the run, used in outputs (the default output folder runs/<name>)"),
    "description": Spec(str, ""),
}


def load_case_section(case: Mapping[str, Any], default_name: str = "case") -> dict:
    """Validate [case]; when absent, the name defaults to ``default_name`` (the file stem)."""
    if "case" not in case:
        return {"case": {"name": default_name, "description": ""}}
    return {"case": check_table("case", case["case"], CASE_SPECS)}


# ---------------------------------------------------------------------------------------------- [grid]
def _increasing_pair(v) -> str | None:
    return None if v[0] < v[1] else f"needs lower < upper, got {v!r}"


MAX_AXIS_CELLS = 1_000_000   # cells along one axis, any kind

_RANGE = Spec(list, REQUIRED, lo=-1e12, hi=1e12, length=2, check=_increasing_pair, doc="[lower, upper] domain edges")
AXIS_SPECS = {
    "uniform": {
        "kind": Spec(str),
        "range": _RANGE,
        "cells": Spec(int, REQUIRED, lo=1, hi=MAX_AXIS_CELLS, doc="number of cells"),
        "periodic": Spec(bool, False),
    },
    "stretched": {
        "kind": Spec(str),
        "range": _RANGE,
        "fine": Spec(list, REQUIRED, lo=-1e12, hi=1e12, length=2, check=_increasing_pair,
                     doc="[lower, upper] edges of the uniform fine box"),
        "delta": Spec(float, REQUIRED, lo=0.0, lo_open=True, doc="cell width in the fine box"),
        "ratio": Spec(float, 1.06, lo=1.0, hi=1.5, doc="cell-to-cell growth ratio outside the fine box"),
        "periodic": Spec(bool, False),
    },
    "nodes": {
        "kind": Spec(str),
        "nodes": Spec(list, REQUIRED, lo=-1e12, hi=1e12, doc="face coordinates, strictly increasing"),
        "periodic": Spec(bool, False),
    },
    "2d": {
        "kind": Spec(str),
        "width": Spec(float, 1.0, lo=0.0, lo_open=True, doc="width of the single periodic cell"),
    },
}
AXIS_KINDS = tuple(AXIS_SPECS)


def _check_axis(axis_name: str, table) -> dict:
    key = f"grid.{axis_name}"
    if not isinstance(table, Mapping):
        raise CaseError(key, f"must be a table such as {{ kind = \"uniform\", range = [0, 1], cells = 64 }}")
    if "kind" not in table:
        raise CaseError(f"{key}.kind", "missing required key; allowed: one of "
                        + ", ".join(repr(k) for k in AXIS_KINDS))
    kind = check_value(f"{key}.kind", table["kind"], Spec(str, choices=AXIS_KINDS))
    if kind == "2d" and axis_name != "z":
        raise CaseError(f"{key}.kind", "'2d' is allowed on z only (a 2D problem is one periodic cell in z)")
    spec = check_table(key, table, AXIS_SPECS[kind])
    if kind == "stretched":
        lo, hi = spec["range"]
        a, b = spec["fine"]
        if not (lo <= a and b <= hi):
            raise CaseError(f"{key}.fine", f"must lie inside range [{lo}, {hi}], got [{a}, {b}]")
        if spec["delta"] > b - a:
            raise CaseError(f"{key}.delta", f"must be at most the fine-box width {b - a}, got {spec['delta']}")
        cells = _stretched_cells(spec)
        if cells > MAX_AXIS_CELLS:   # before any node array is made: a tiny delta would exhaust memory
            raise CaseError(f"{key}.delta", f"got {spec['delta']!r}: about {cells:.3g} cells along {axis_name}; "
                            f"allowed: a delta giving at most {MAX_AXIS_CELLS} cells per axis")
    elif kind == "nodes":
        nodes = spec["nodes"]
        if len(nodes) < 2:
            raise CaseError(f"{key}.nodes", "needs at least 2 face coordinates")
        for i in range(1, len(nodes)):
            if not nodes[i] > nodes[i - 1]:
                raise CaseError(f"{key}.nodes[{i}]", f"spacing must be positive: nodes must be strictly "
                                f"increasing, got {nodes[i - 1]!r} then {nodes[i]!r}")
    return spec


def _stretched_cells(spec: Mapping[str, Any]) -> float:
    """The number of cells :func:`~ibm_solver.ns.grid.stretched_nodes` makes for a stretched axis,
    estimated without making them (the fine box, and the geometric count of each side)."""
    lo, hi = spec["range"]
    a, b = spec["fine"]
    delta, ratio = spec["delta"], spec["ratio"]
    cells = math.ceil((b - a) / delta - 1e-9)
    for length in (a - lo, hi - b):
        if length > 0.0:
            cells += length / delta if ratio == 1.0 else \
                math.log1p(length * (ratio - 1.0) / (delta * ratio)) / math.log(ratio)
    return cells


def axis_nodes(spec: Mapping[str, Any]):
    """Face coordinates (n + 1 values) and periodicity of one validated axis table."""
    kind = spec["kind"]
    if kind == "uniform":
        return uniform_nodes(spec["range"][0], spec["range"][1], spec["cells"]), spec["periodic"]
    if kind == "stretched":
        return stretched_nodes(tuple(spec["range"]), tuple(spec["fine"]), spec["delta"], spec["ratio"]), spec["periodic"]
    if kind == "nodes":
        return list(spec["nodes"]), spec["periodic"]
    return [0.0, spec["width"]], True  # "2d"


def available_memory_bytes() -> int:
    """Memory the OS can give this process now: MemAvailable from /proc/meminfo, else free physical pages."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**62


def check_memory(cells: int, key: str = "grid", bytes_per_cell: int = ESTIMATED_BYTES_PER_CELL) -> None:
    """Refuse a grid whose estimated peak memory exceeds the memory available now."""
    need = cells * bytes_per_cell
    have = available_memory_bytes()
    if need > have:
        raise CaseError(key, f"{cells} cells need about {need / 2**30:.1f} GiB ({bytes_per_cell} B/cell) but "
                        f"only {have / 2**30:.1f} GiB is available; allowed: at most {have // bytes_per_cell} cells")


def check_grid(table) -> dict:
    if not isinstance(table, Mapping):
        raise CaseError("grid", "must be a table with keys x, y, z")
    unknown = sorted(set(table) - set(AXES))
    if unknown:
        raise CaseError(f"grid.{unknown[0]}", "unknown key; allowed keys: x, y, z")
    out = {}
    for name in AXES:
        if name not in table:
            raise CaseError(f"grid.{name}", "missing required key; allowed: a table with kind = "
                            + " | ".join(repr(k) for k in AXIS_KINDS))
        out[name] = _check_axis(name, table[name])
    cells = 1
    for name in AXES:
        try:
            nodes, _ = axis_nodes(out[name])
        except ValueError as e:
            raise CaseError(f"grid.{name}", str(e)) from None
        cells *= len(nodes) - 1
    check_memory(cells)
    return out


# ---------------------------------------------------------------------------------------------- [flow]
FLOW_SPECS = {
    "reynolds": Spec(float, REQUIRED, lo=0.0, lo_open=True, hi=1e9, doc="Reynolds number U L / nu"),
}

# ------------------------------------------------------------------------------------------ [boundary]
_VELOCITY = Spec(list, [0.0, 0.0, 0.0], lo=-1e6, hi=1e6, length=3)
# the keys of each kind of :data:`ibm_solver.ns.boundary.KINDS` besides "kind": its constructor arguments
BOUNDARY_SPECS = {
    Wall.kind: {"kind": Spec(str), "velocity": _VELOCITY},
    Symmetry.kind: {"kind": Spec(str)},
    Periodic.kind: {"kind": Spec(str)},
    Inflow.kind: {"kind": Spec(str), "velocity": Spec(list, REQUIRED, lo=-1e6, hi=1e6, length=3,
                                                      doc="prescribed velocity [u, v, w]")},
    ConvectiveOutflow.kind: {"kind": Spec(str), "speed": Spec(float, None, lo=0.0, lo_open=True, hi=1e6,
                                                              doc="convection speed U_c (default: mean outflow)")},
}
BOUNDARY_KINDS = tuple(KINDS)


def check_boundary(table, grid: Mapping[str, Any]) -> dict:
    """Validate [boundary] against the periodicity of the validated grid; fill defaults.

    A face left out is ``periodic`` on a periodic axis and a ``wall`` at rest otherwise.  These are all
    the checks of the boundary conditions: the solver (:class:`~ibm_solver.ns.boundary.BoundaryConditions`)
    takes the validated section as it is.
    """
    table = {} if table is None else table
    if not isinstance(table, Mapping):
        raise CaseError("boundary", "must be a table with keys " + ", ".join(FACES))
    unknown = sorted(set(table) - set(FACES))
    if unknown:
        raise CaseError(f"boundary.{unknown[0]}", "unknown key; allowed keys: " + ", ".join(FACES))
    out = {}
    for axis, side in ((a, s) for a in range(3) for s in range(2)):
        face = face_name(axis, side)
        key = f"boundary.{face}"
        periodic = axis_nodes(grid[AXES[axis]])[1]
        if face not in table:
            out[face] = {"kind": Periodic.kind} if periodic else {"kind": Wall.kind, "velocity": [0.0, 0.0, 0.0]}
            continue
        t = table[face]
        if not isinstance(t, Mapping):
            raise CaseError(key, "must be a table such as { kind = \"wall\" }")
        if "kind" not in t:
            raise CaseError(f"{key}.kind", "missing required key; allowed: one of "
                            + ", ".join(repr(k) for k in BOUNDARY_KINDS))
        kind = check_value(f"{key}.kind", t["kind"], Spec(str, choices=BOUNDARY_KINDS))
        spec = check_table(key, t, BOUNDARY_SPECS[kind])
        if periodic and not KINDS[kind].periodic:
            raise CaseError(f"{key}.kind", f"grid.{AXES[axis]} is periodic, so this face must be "
                            f"{Periodic.kind!r} (or left out), got {kind!r}")
        if not periodic and KINDS[kind].periodic:
            raise CaseError(f"{key}.kind", f"{kind!r} needs grid.{AXES[axis]}.periodic = true")
        if kind == Wall.kind and spec["velocity"][axis] != 0.0:
            raise CaseError(f"{key}.velocity", f"a wall moves tangentially only: component {axis} (normal to "
                            f"the face) must be 0, got {spec['velocity'][axis]!r}")
        if "velocity" in spec:
            spec["velocity"] = [float(c) for c in spec["velocity"]]
        out[face] = spec
    return out


# ---------------------------------------------------------------------------------------------- [time]
TIME_SPECS = {
    "end_time": Spec(float, None, lo=0.0, lo_open=True, doc="run until this time"),
    "steps": Spec(int, None, lo=1, hi=10**9, doc="run this many time steps"),
    "cfl": Spec(float, 1.0, lo=0.0, lo_open=True, hi=CFL_LIMIT, doc="target CFL number (adaptive dt)"),
    "dt": Spec(float, None, lo=0.0, lo_open=True, doc="fixed time step (instead of cfl)"),
    "dt_max": Spec(float, None, lo=0.0, lo_open=True, doc="upper bound of the adaptive dt"),
    "period": Spec(float, None, lo=0.0, lo_open=True, doc="period of the motion, for t/T in progress"),
    "dt_floor": Spec(float, 1e-3, lo=0.0, lo_open=True, hi=1.0, hi_open=True,
                     doc="an adaptive dt below this fraction of the run's mean dt stops the run (diverged)"),
    "max_divergence": Spec(float, 1e-6, lo=0.0, lo_open=True,
                           doc="max |div u - q| above this (case units) stops the run (diverged)"),
    "max_energy_factor": Spec(float, 10.0, lo=1.0,
                              doc="kinetic energy above this factor x (1/2) V^2 x domain volume stops the run"),
}


def check_time(table) -> dict:
    spec = check_table("time", table, TIME_SPECS)
    if spec["end_time"] is None and spec["steps"] is None:
        raise CaseError("time.end_time", "missing: give end_time (a number > 0) or steps (an integer >= 1)")
    if spec["dt"] is not None and "cfl" in table:
        raise CaseError("time.dt", "give either dt (fixed step) or cfl (adaptive step), not both")
    if spec["dt"] is not None and spec["dt_max"] is not None:
        raise CaseError("time.dt_max", "only applies to the adaptive step; remove it or dt")
    spec["adaptive"] = spec["dt"] is None
    return spec


# ------------------------------------------------------------------------------------------- [initial]
INITIAL_KINDS = ("rest", "taylor_green_2d", "taylor_green_3d", "poiseuille")
INITIAL_SPECS = {
    "kind": Spec(str, "rest", choices=INITIAL_KINDS),
    "amplitude": Spec(float, 1.0, lo=-1e6, hi=1e6, doc="velocity scale of the initial field"),
}

# -------------------------------------------------------------------------------------------- [output]
OUTPUT_SPECS = {
    "every": Spec(int, 10, lo=1, doc="time-series row every this many steps"),
    "fields_at": Spec(list, [], lo=0.0, hi=1e12, doc="times of field snapshots"),
    "fields_every": Spec(float, None, lo=0.0, lo_open=True, doc="time between field snapshots"),
    "fields_final": Spec(bool, True),
    "checkpoint_every": Spec(int, 0, lo=0, doc="checkpoint every this many steps (0: off)"),
    "checkpoint_wall_s": Spec(float, 1800.0, lo=0.0, doc="checkpoint every this many wall seconds (0: off)"),
    "checkpoint_final": Spec(bool, True),
    "progress_every": Spec(int, 50, lo=1, doc="steps between progress lines when not on a terminal"),
}


def check_output(table) -> dict:
    spec = check_table("output", {} if table is None else table, OUTPUT_SPECS)
    spec["fields_at"] = sorted(float(t) for t in spec["fields_at"])
    return spec


# ---------------------------------------------------------------------------------------------- group
def load_flow_sections(case: Mapping[str, Any]) -> dict:
    """Validate the flow-run sections of a parsed case file; returns {section: validated dict}.

    [grid], [flow] and [time] are required; [boundary], [initial] and [output] have defaults.
    """
    out = {"grid": check_grid(require_section(case, "grid"))}
    out["flow"] = check_table("flow", require_section(case, "flow"), FLOW_SPECS)
    out["boundary"] = check_boundary(case.get("boundary"), out["grid"])
    out["time"] = check_time(require_section(case, "time"))
    out["initial"] = check_table("initial", case.get("initial", {}), INITIAL_SPECS)
    out["output"] = check_output(case.get("output"))
    return out
