"""Bad input is refused before any file is written: exit status 2, one line on stderr naming the key
(``case error: <key>: ...``; for an argparse error the usage statement and one ``error:`` line), no
traceback, and every file under the test's directory (the ``--out`` directory and its parent included)
byte-identical afterwards.

Each case is built from a shipped case file in ``cases/``: parsed with tomllib, one value changed and
written back with the small TOML writer below.  The commands run in-process (``ibm_solver.cli.main``) in
the test's directory (default outputs land under it).  Should a bad input be accepted, the run loop and
the optimizer's search are replaced by a stub that fails the test at once, so no case runs for long.
Only the fixture ``real_run`` runs the solver: two steps of a 16 x 16 cavity, copied into each test that
needs a run directory.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import hashlib
import json
import math
import random
import re
import shutil
import tomllib
from pathlib import Path
from typing import Any, Callable

import h5py
import numpy as np
import pytest

from ibm_solver import cli

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
DEL = object()   # an edit value: remove the key
NAN, INF = math.nan, math.inf


# ------------------------------------------------------------------------------------ TOML writer
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def toml_value(v) -> str:
    """A TOML value: booleans, integers, floats (nan, inf), strings, arrays, inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)   # JSON escapes are TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {toml_value(e)}" for k, e in v.items()) + " }" if v else "{}"
    raise TypeError(f"no TOML form for {v!r}")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(e, dict) for e in v)


def toml_dumps(doc: dict) -> str:
    """A parsed case file back as TOML: top-level tables as [sections] (nested tables inline, arrays of
    tables as [[section.key]]); top-level non-tables first."""
    lines = [f"{_toml_key(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, sec in doc.items():
        if not isinstance(sec, dict):
            continue
        lines.append(f"\n[{_toml_key(name)}]")
        arrays = []
        for k, v in sec.items():
            if _is_table_array(v):
                arrays.append((k, v))
            else:
                lines.append(f"{_toml_key(k)} = {toml_value(v)}")
        for k, tables in arrays:
            for t in tables:
                lines.append(f"\n[[{_toml_key(name)}.{_toml_key(k)}]]")
                lines += [f"{_toml_key(a)} = {toml_value(b)}" for a, b in t.items()]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------ base cases
def _load(name: str) -> dict:
    with open(CASES / name, "rb") as f:
        return tomllib.load(f)


def _tiny_cavity() -> dict:
    """cases/cavity2d_re100.toml on 16 x 16 cells for two steps."""
    d = _load("cavity2d_re100.toml")
    d["case"]["name"] = "cavity_tiny"
    d["grid"]["x"]["cells"] = d["grid"]["y"]["cells"] = 16
    d["time"] = {"steps": 2, "cfl": 1.0}
    d["output"] = {"every": 1}
    return d


BASES: dict[str, Callable[[], dict]] = {
    "cavity": _tiny_cavity,
    "cylinder": lambda: _load("cylinder_re40.toml"),
    "oscillating": lambda: _load("oscillating_cylinder.toml"),
    "plate": lambda: _load("impulsive_plate.toml"),
    "beetle": lambda: _load("beetle_case1_draft.toml"),
    "qs": lambda: _load("beetle_qs.toml"),
}

RUN = ("run", "{case}", "--out", "{tmp}/out", "--progress", "none")
QS = ("qs", "{case}", "--out", "{tmp}/out")
OPT = ("optimize", "{case}", "--vary", "motion", "--objective", "aero", "--out", "{tmp}/out")


def apply_edits(doc: dict, edits) -> dict:
    """Edits ``(path, value)``: ``path`` dotted (integers index arrays), ``value`` DEL to remove the key,
    or a callable of the document giving the value."""
    for path, value in edits:
        parts = [int(p) if p.isdigit() else p for p in path.split(".")]
        node = doc
        for p in parts[:-1]:
            node = node[p]
        if callable(value):
            value = value(doc)
        if value is DEL:
            del node[parts[-1]]
        else:
            node[parts[-1]] = copy.deepcopy(value)
    return doc


@dataclass
class Bad:
    """One bad input.  ``key``: what stderr must name ({tmp} is the test's directory).  ``base`` and
    ``edits``: the case file written to {case} (``text``: its exact text instead; None base: no file).
    ``setup(ctx)``: more files made before the snapshot.  ``argparse``: refused by the argument parser."""

    id: str
    key: str
    base: str | None = "cavity"
    edits: tuple = ()
    argv: tuple | None = None
    setup: Callable[[Any], None] | None = None
    text: str | None = None
    argparse: bool = False
    xfail: str | None = None

    def command(self) -> tuple:
        if self.argv is not None:
            return self.argv
        return QS if self.base == "qs" else RUN


def file_case(base, path, value, key, *, argv=None, id=None, **kw) -> Bad:
    return Bad(id or f"{path}={value!r}", key, base, ((path, value),), argv=argv, **kw)


# ----------------------------------------------------------------------- case-file values: flow run
def _cyl_body(**kw):
    return dict({"name": "cylinder", "shape": "cylinder", "radius": 0.5}, **kw)


CASE_SECTION = [
    file_case("cavity", "case.name", 3, "case.name"),
    file_case("cavity", "case.name", "", "case.name"),
    file_case("cavity", "case.name", DEL, "case.name", id="case.name missing"),
    file_case("cavity", "case.title", "x", "case.title", id="case unknown key"),
    file_case("cavity", "case.description", ["a"], "case.description"),
]

CASE_NAME_ESCAPES = [file_case("cavity", "case.name", name, "case.name", id=f"case.name={name!r}")
                     for name in ("../x", "a/b", ".", "..", "a\\b", "../../escaped")]

GRID = [
    # uniform
    file_case("cavity", "grid.x.cells", 0, "grid.x.cells"),
    file_case("cavity", "grid.x.cells", -16, "grid.x.cells"),
    file_case("cavity", "grid.x.cells", 16.5, "grid.x.cells"),
    file_case("cavity", "grid.x.cells", "16", "grid.x.cells"),
    file_case("cavity", "grid.y.cells", True, "grid.y.cells"),
    file_case("cavity", "grid.y.cells", 10_000_000, "grid.y.cells"),
    file_case("cavity", "grid.x.cells", NAN, "grid.x.cells"),
    file_case("cavity", "grid.x.cells", DEL, "grid.x.cells", id="grid.x.cells missing"),
    file_case("cavity", "grid.x.range", [1.0, 0.0], "grid.x.range"),
    file_case("cavity", "grid.x.range", [0.0, NAN], "grid.x.range[1]"),
    file_case("cavity", "grid.y.range", [-INF, 1.0], "grid.y.range[0]"),
    file_case("cavity", "grid.y.range", [0.0], "grid.y.range"),
    file_case("cavity", "grid.x.range", "0..1", "grid.x.range"),
    file_case("cavity", "grid.x.periodic", "yes", "grid.x.periodic"),
    file_case("cavity", "grid.x.kind", "chebyshev", "grid.x.kind"),
    file_case("cavity", "grid.x.kind", DEL, "grid.x.kind", id="grid.x.kind missing"),
    file_case("cavity", "grid.x.kind", "2d", "grid.x.kind", id="grid.x 2d off z"),
    file_case("cavity", "grid.x.spacing", 0.1, "grid.x.spacing", id="grid.x unknown key"),
    file_case("cavity", "grid.x", 16, "grid.x", id="grid.x not a table"),
    file_case("cavity", "grid.w", {"kind": "uniform", "range": [0.0, 1.0], "cells": 4}, "grid.w",
              id="grid unknown axis"),
    file_case("cavity", "grid.z", DEL, "grid.z", id="grid.z missing"),
    Bad("grid too big for memory", "grid", "cavity",
        (("grid.x.cells", 1_000_000), ("grid.y.cells", 1_000_000))),
    # stretched
    file_case("cylinder", "grid.x.fine", [-20.0, 4.0], "grid.x.fine", id="stretched fine box outside range"),
    file_case("cylinder", "grid.y.fine", [1.0, -1.0], "grid.y.fine"),
    file_case("cylinder", "grid.x.delta", 10.0, "grid.x.delta", id="stretched delta above the fine box"),
    file_case("cylinder", "grid.x.delta", 0.0, "grid.x.delta"),
    file_case("cylinder", "grid.x.delta", -0.05, "grid.x.delta"),
    file_case("cylinder", "grid.x.delta", NAN, "grid.x.delta"),
    file_case("cylinder", "grid.x.delta", DEL, "grid.x.delta", id="stretched delta missing"),
    file_case("cylinder", "grid.x.delta", 1e-9, "grid.x.delta", id="stretched delta giving 5e9 cells"),
    Bad("stretched ratio 1 delta giving 4e8 cells", "grid.x.delta", "cylinder",
        (("grid.x.ratio", 1.0), ("grid.x.delta", 1e-7))),
    file_case("cylinder", "grid.x.ratio", 2.0, "grid.x.ratio"),
    file_case("cylinder", "grid.x.ratio", 0.9, "grid.x.ratio"),
    file_case("cylinder", "grid.y.ratio", INF, "grid.y.ratio"),
    file_case("cylinder", "grid.y.cells", 64, "grid.y.cells", id="stretched with uniform key"),
    # nodes
    file_case("cavity", "grid.x", {"kind": "nodes", "nodes": [0.0, 0.5, 0.5, 1.0]}, "grid.x.nodes[2]",
              id="nodes repeated"),
    file_case("cavity", "grid.x", {"kind": "nodes", "nodes": [0.0, 0.6, 0.4, 1.0]}, "grid.x.nodes[2]",
              id="nodes decreasing"),
    file_case("cavity", "grid.y", {"kind": "nodes", "nodes": [0.0]}, "grid.y.nodes", id="nodes single"),
    file_case("cavity", "grid.y", {"kind": "nodes", "nodes": [0.0, NAN, 1.0]}, "grid.y.nodes[1]", id="nodes nan"),
    file_case("cavity", "grid.y", {"kind": "nodes", "nodes": [0.0, "0.5", 1.0]}, "grid.y.nodes[1]",
              id="nodes string"),
    file_case("cavity", "grid.y", {"kind": "nodes"}, "grid.y.nodes", id="nodes missing"),
    # 2d
    file_case("cavity", "grid.z.width", 0.0, "grid.z.width"),
    file_case("cavity", "grid.z.width", -1.0, "grid.z.width"),
    file_case("cavity", "grid.z.cells", 4, "grid.z.cells", id="2d with cells"),
]

FLOW = [
    file_case("cavity", "flow.reynolds", 0.0, "flow.reynolds"),
    file_case("cavity", "flow.reynolds", -100.0, "flow.reynolds"),
    file_case("cavity", "flow.reynolds", NAN, "flow.reynolds"),
    file_case("cavity", "flow.reynolds", INF, "flow.reynolds"),
    file_case("cavity", "flow.reynolds", "100", "flow.reynolds"),
    file_case("cavity", "flow.reynolds", DEL, "flow.reynolds", id="flow.reynolds missing"),
    file_case("cavity", "flow.nu", 0.01, "flow.nu", id="flow unknown key"),
    file_case("cavity", "flow", DEL, "flow", id="flow section missing"),
]

BOUNDARY = [
    file_case("cavity", "boundary.top", {"kind": "wall"}, "boundary.top", id="boundary unknown face"),
    file_case("cavity", "boundary.x_low", {"kind": "slip"}, "boundary.x_low.kind"),
    file_case("cavity", "boundary.x_low", {"velocity": [0.0, 0.0, 0.0]}, "boundary.x_low.kind",
              id="boundary kind missing"),
    file_case("cavity", "boundary.x_low", "wall", "boundary.x_low", id="boundary face not a table"),
    file_case("cavity", "boundary.y_high.velocity", [0.0, 1.0, 0.0], "boundary.y_high.velocity",
              id="wall moving normal to itself"),
    file_case("cavity", "boundary.y_high.velocity", [1.0, 0.0], "boundary.y_high.velocity"),
    file_case("cavity", "boundary.y_high.velocity", [NAN, 0.0, 0.0], "boundary.y_high.velocity[0]"),
    file_case("cavity", "boundary.y_low", {"kind": "symmetry", "velocity": [1.0, 0.0, 0.0]},
              "boundary.y_low.velocity", id="symmetry with velocity"),
    file_case("cylinder", "boundary.x_low", {"kind": "inflow"}, "boundary.x_low.velocity",
              id="inflow velocity missing"),
    file_case("cylinder", "boundary.x_high", {"kind": "convective_outflow", "speed": 0.0}, "boundary.x_high.speed"),
    file_case("cylinder", "boundary.x_high", {"kind": "convective_outflow", "speed": -1.0}, "boundary.x_high.speed"),
    file_case("cavity", "boundary.x_low", {"kind": "periodic"}, "boundary.x_low.kind",
              id="periodic face on a bounded axis"),
    Bad("periodic on one face only", "boundary.x_high.kind", "cavity",
        (("grid.x.periodic", True), ("boundary.x_low", {"kind": "periodic"}))),
    Bad("periodic axis with a wall face", "boundary.x_low.kind", "cavity", (("grid.x.periodic", True),)),
    file_case("cavity", "boundary.z_low", {"kind": "wall"}, "boundary.z_low.kind", id="wall on the 2d axis"),
]

TIME = [
    file_case("cavity", "time.cfl", 0.0, "time.cfl"),
    file_case("cavity", "time.cfl", -1.0, "time.cfl"),
    file_case("cavity", "time.cfl", 2.0, "time.cfl"),
    file_case("cavity", "time.cfl", NAN, "time.cfl"),
    file_case("cavity", "time.cfl", "1", "time.cfl"),
    file_case("cavity", "time.dt", 0.01, "time.dt", id="dt with cfl"),
    Bad("dt with dt_max", "time.dt_max", "cavity", (("time.cfl", DEL), ("time.dt", 0.01), ("time.dt_max", 0.1))),
    Bad("dt zero", "time.dt", "cavity", (("time.cfl", DEL), ("time.dt", 0.0))),
    Bad("dt inf", "time.dt", "cavity", (("time.cfl", DEL), ("time.dt", INF))),
    file_case("cavity", "time.steps", DEL, "time.end_time", id="neither end_time nor steps"),
    file_case("cavity", "time.steps", 0, "time.steps"),
    file_case("cavity", "time.steps", 2.5, "time.steps"),
    file_case("cavity", "time.steps", True, "time.steps"),
    file_case("cavity", "time.end_time", -1.0, "time.end_time"),
    file_case("cavity", "time.end_time", INF, "time.end_time"),
    file_case("cavity", "time.dt_max", 0.0, "time.dt_max"),
    file_case("cavity", "time.period", 0.0, "time.period"),
    file_case("cavity", "time.dt_floor", 1.0, "time.dt_floor"),
    file_case("cavity", "time.max_divergence", 0.0, "time.max_divergence"),
    file_case("cavity", "time.max_energy_factor", 0.5, "time.max_energy_factor"),
    file_case("cavity", "time.dtmax", 0.1, "time.dtmax", id="time unknown key"),
    file_case("cavity", "time", DEL, "time", id="time section missing"),
]

INITIAL = [
    file_case("cavity", "initial", {"kind": "vortex"}, "initial.kind"),
    file_case("cavity", "initial", {"kind": 1}, "initial.kind", id="initial.kind=1"),
    file_case("cavity", "initial", {"kind": "taylor_green_2d", "amplitude": NAN}, "initial.amplitude"),
    file_case("cavity", "initial", {"kind": "taylor_green_2d", "amplitude": 1e7}, "initial.amplitude"),
    file_case("cavity", "initial", {"kind": "rest", "seed": 1}, "initial.seed", id="initial unknown key"),
]

OUTPUT = [
    file_case("cavity", "output.every", 0, "output.every"),
    file_case("cavity", "output.every", 1.5, "output.every"),
    file_case("cavity", "output.fields_at", [-1.0], "output.fields_at[0]"),
    file_case("cavity", "output.fields_at", [0.1, NAN], "output.fields_at[1]"),
    file_case("cavity", "output.fields_at", 1.0, "output.fields_at"),
    file_case("cavity", "output.fields_every", 0.0, "output.fields_every"),
    file_case("cavity", "output.fields_final", "no", "output.fields_final"),
    file_case("cavity", "output.checkpoint_every", -1, "output.checkpoint_every"),
    file_case("cavity", "output.checkpoint_wall_s", NAN, "output.checkpoint_wall_s"),
    file_case("cavity", "output.progress_every", 0, "output.progress_every"),
    file_case("cavity", "output.format", "vtk", "output.format", id="output unknown key"),
]

BODIES_SECTION = [
    file_case("cylinder", "bodies.band", 1.0, "bodies.band"),
    file_case("cylinder", "bodies.band", -0.1, "bodies.band"),
    file_case("cylinder", "bodies.max_fraction", 0.0, "bodies.max_fraction"),
    file_case("cylinder", "bodies.forcing", "kim", "bodies.forcing", id="bodies unknown key"),
    file_case("cylinder", "bodies.body", [], "bodies.body", id="bodies no body"),
    file_case("cylinder", "bodies.body", DEL, "bodies.body", id="bodies.body missing"),
    file_case("cylinder", "bodies.body", 3, "bodies.body", id="bodies.body not an array"),
    file_case("cylinder", "bodies.body.0.name", DEL, "bodies.body[0].name", id="body name missing"),
    file_case("cylinder", "bodies.body.0.name", "a.b", "bodies.body[0].name"),
    file_case("cylinder", "bodies.body.0.name", " ", "bodies.body[0].name"),
    file_case("cylinder", "bodies.body", lambda d: d["bodies"]["body"] * 2, "bodies.body[1].name",
              id="body name duplicate"),
    file_case("cylinder", "bodies.body.0.shape", "cone", "bodies.body[0].shape", id="body unknown shape"),
    file_case("cylinder", "bodies.body.0.shape", DEL, "bodies.body[0].shape", id="body shape missing"),
    file_case("cylinder", "bodies.body.0.colour", "red", "bodies.body[0].colour", id="body unknown key"),
    file_case("cylinder", "bodies.body.0.centre", [0.0, 0.0], "bodies.body[0].centre"),
    file_case("cylinder", "bodies.body.0.centre", [0.0, NAN, 0.0], "bodies.body[0].centre[1]"),
    file_case("cylinder", "bodies.body.0.rotation_deg", [INF, 0.0, 0.0], "bodies.body[0].rotation_deg[0]"),
    file_case("cylinder", "bodies.body.0.reference_area", 0.0, "bodies.body[0].reference_area"),
    file_case("cylinder", "bodies.body.0.reference_velocity", -1.0, "bodies.body[0].reference_velocity"),
    file_case("cylinder", "bodies.body.0.strips", -1, "bodies.body[0].strips"),
    file_case("cylinder", "bodies.body.0.strips", 2.5, "bodies.body[0].strips"),
    file_case("cylinder", "bodies.body.0.torque_point", "origin", "bodies.body[0].torque_point"),
    # cylinder
    file_case("cylinder", "bodies.body.0.radius", 0.0, "bodies.body[0].radius"),
    file_case("cylinder", "bodies.body.0.radius", -0.5, "bodies.body[0].radius"),
    file_case("cylinder", "bodies.body.0.radius", NAN, "bodies.body[0].radius"),
    file_case("cylinder", "bodies.body.0.radius", "0.5", "bodies.body[0].radius"),
    file_case("cylinder", "bodies.body.0.radius", DEL, "bodies.body[0].radius", id="cylinder radius missing"),
    file_case("cylinder", "bodies.body.0.length", -1.0, "bodies.body[0].length"),
    # sphere
    file_case("cylinder", "bodies.body.0", {"name": "ball", "shape": "sphere"}, "bodies.body[0].radius",
              id="sphere radius missing"),
    file_case("cylinder", "bodies.body.0", {"name": "ball", "shape": "sphere", "radius": INF},
              "bodies.body[0].radius", id="sphere radius inf"),
    # box
    file_case("cylinder", "bodies.body.0", {"name": "box", "shape": "box", "half_size": [0.5, 0.0, 0.5]},
              "bodies.body[0].half_size", id="box half_size zero"),
    file_case("cylinder", "bodies.body.0", {"name": "box", "shape": "box", "half_size": [-0.5, 0.5, 0.5]},
              "bodies.body[0].half_size[0]", id="box half_size negative"),
    file_case("cylinder", "bodies.body.0", {"name": "box", "shape": "box", "half_size": [0.5, 0.5]},
              "bodies.body[0].half_size", id="box half_size length 2"),
    file_case("cylinder", "bodies.body.0", {"name": "box", "shape": "box"}, "bodies.body[0].half_size",
              id="box half_size missing"),
    # plate
    file_case("plate", "bodies.body.0.chord", DEL, "bodies.body[0].chord", id="plate chord missing"),
    file_case("plate", "bodies.body.0.chord", 0.0, "bodies.body[0].chord"),
    file_case("plate", "bodies.body.0.span", [10.0, -10.0], "bodies.body[0].span"),
    file_case("plate", "bodies.body.0.span", [-INF, INF], "bodies.body[0].span[0]"),
    file_case("plate", "bodies.body.0.thickness", 0.0, "bodies.body[0].thickness"),
    file_case("plate", "bodies.body.0.plate_model", "thick", "bodies.body[0].plate_model"),
    # motion
    file_case("cylinder", "bodies.body.0.motion", "spin", "bodies.body[0].motion", id="body unknown motion"),
    file_case("oscillating", "bodies.body.0.amplitude", DEL, "bodies.body[0].amplitude",
              id="sinusoidal amplitude missing"),
    file_case("oscillating", "bodies.body.0.amplitude", -0.5, "bodies.body[0].amplitude"),
    file_case("oscillating", "bodies.body.0.frequency", 0.0, "bodies.body[0].frequency"),
    file_case("oscillating", "bodies.body.0.direction", [0.0, 0.0, 0.0], "bodies.body[0].direction"),
    file_case("plate", "bodies.body.0.velocity", [NAN, 0.0, 0.0], "bodies.body[0].velocity[0]"),
    file_case("plate", "bodies.body.0.start_time", INF, "bodies.body[0].start_time"),
    file_case("cylinder", "bodies.body.0.motion", "wing", "bodies.body[0].motion", id="cylinder with wing motion"),
    file_case("beetle", "bodies.body.0.motion", "fixed", "bodies.body[0].motion", id="wing shape fixed motion"),
]

# checks of the bodies against the grid (made when the solver is built, before the output directory)
BODIES_ON_GRID = [
    file_case("cylinder", "bodies.body.0.centre", [100.0, 0.0, 0.0], "bodies.cylinder.centre",
              id="cylinder outside the domain"),
    file_case("cylinder", "bodies.body.0.centre", [-14.8, 0.0, 0.0], "bodies.cylinder.centre",
              id="cylinder crossing x_low"),
    file_case("cylinder", "bodies.body.0.centre", [0.0, 14.7, 0.0], "bodies.cylinder.centre",
              id="cylinder crossing y_high"),
    file_case("cavity", "bodies", {"body": [{"name": "ball", "shape": "sphere", "radius": 0.2,
                                             "centre": [0.5, 0.5, 0.5]}]}, "bodies.ball", id="sphere in a 2D run"),
    file_case("cavity", "bodies", {"body": [{"name": "box", "shape": "box", "half_size": [0.2, 0.2, 0.5],
                                             "centre": [0.1, 0.5, 0.5]}]}, "bodies.box.centre",
              id="box crossing x_low"),
    file_case("oscillating", "bodies.body.0.amplitude", 25.0, "bodies.cylinder.motion",
              id="sinusoidal cylinder leaving the domain"),
    file_case("cylinder", "bodies.body.0", _cyl_body(motion="constant_velocity", velocity=[1.0, 0.0, 0.0]),
              "bodies.cylinder.motion", id="cylinder drifting out over the run"),
    Bad("impulsive plate leaving the domain", "bodies.plate.motion", "plate",   # a sheet: no thickness check
        (("bodies.body.0.plate_model", "sheet"), ("bodies.body.0.velocity", [10.0, 0.0, 0.0]))),
    file_case("plate", "bodies.body.0.thickness", 0.01, "bodies.plate.thickness",
              id="slab plate thinner than the spacing"),
    Bad("rotated slab plate thinner than the spacing", "bodies.plate.thickness", "plate",
        (("bodies.body.0.thickness", 0.015), ("bodies.body.0.rotation_deg", [0.0, 0.0, 30.0]))),
    file_case("cylinder", "bodies.body.0.strips", 4, "bodies.cylinder.strips", id="strips on an infinite cylinder"),
    file_case("cylinder", "bodies.body.0", {"name": "w", "shape": "wing", "motion": "wing"}, "bodies.w.shape",
              id="wing body without [wing]"),
]

# a flapping case: the wing against the grid and the flow
FLAPPING = [
    file_case("beetle", "grid.x.fine", [-2.0, 2.0], "grid.x.fine", id="fine box not holding the swept wing"),
    Bad("wing reaching the domain boundary", "kinematics", "beetle",
        (("grid.x.range", [-3.0, 25.0]), ("grid.x.fine", [-2.95, 3.75]))),
    file_case("beetle", "flow.reynolds", 5000.0, "flow.reynolds", id="reynolds not the wing's"),
    file_case("beetle", "time.period", 30.0, "time.period", id="period not the wing's"),
    file_case("beetle", "bodies.body", lambda d: d["bodies"]["body"] + [dict(d["bodies"]["body"][0], name="wing2")],
              "bodies.body", id="two wing bodies"),
    file_case("beetle", "kinematics", DEL, "kinematics", id="kinematics section missing"),
]

# ------------------------------------------------------------------- case-file values: the model
MODEL = [
    file_case("qs", "fluid.density", 0.0, "fluid.density"),
    file_case("qs", "fluid.density", -1.225, "fluid.density"),
    file_case("qs", "fluid.density", NAN, "fluid.density"),
    file_case("qs", "fluid.kinematic_viscosity", "1.5e-5", "fluid.kinematic_viscosity"),
    file_case("qs", "fluid.kinematic_viscosity", DEL, "fluid.kinematic_viscosity", id="fluid viscosity missing"),
    file_case("qs", "fluid.temperature", 20.0, "fluid.temperature", id="fluid unknown key"),
    file_case("qs", "fluid", DEL, "fluid", id="fluid section missing"),
    file_case("qs", "wing.length", 0.0, "wing.length"),
    file_case("qs", "wing.length", INF, "wing.length"),
    file_case("qs", "wing.aspect_ratio", -3.3, "wing.aspect_ratio"),
    file_case("qs", "wing.root_offset", -0.1, "wing.root_offset"),
    file_case("qs", "wing.thickness", 1.0, "wing.thickness"),
    file_case("qs", "wing.mass", NAN, "wing.mass"),
    file_case("qs", "wing.planform", DEL, "wing.planform", id="wing planform missing"),
    file_case("qs", "wing.planform", 3, "wing.planform", id="wing planform not a table"),
    file_case("qs", "wing.planform.kind", "gamma", "wing.planform.kind"),
    file_case("qs", "wing.planform.r1", 0.8, "wing.planform.r1"),
    file_case("qs", "wing.planform.r1", DEL, "wing.planform.r1", id="wing planform r1 missing"),
    file_case("qs", "wing.planform.d_root", 1.5, "wing.planform.d_root"),
    file_case("qs", "wing.planform", {"kind": "table", "r": [0.0, 0.5, 1.0], "chord": [1.0, 1.0],
                                      "leading_edge": [0.5, 0.5, 0.5]}, "wing.planform",
              id="table planform lengths differ"),
    file_case("qs", "wing.span", 0.1, "wing.span", id="wing unknown key"),
    file_case("qs", "kinematics.kind", "sine", "kinematics.kind"),
    file_case("qs", "kinematics.frequency", 0.0, "kinematics.frequency"),
    file_case("qs", "kinematics.phi_m", 0.0, "kinematics.phi_m"),
    file_case("qs", "kinematics.phi_m", 4.0, "kinematics.phi_m"),
    file_case("qs", "kinematics.K", 0.0, "kinematics.K"),
    file_case("qs", "kinematics.K", 1.5, "kinematics.K"),
    file_case("qs", "kinematics.eta_m", -0.1, "kinematics.eta_m"),
    file_case("qs", "kinematics.Phi_eta", 7.0, "kinematics.Phi_eta"),
    file_case("qs", "kinematics.beta", 2.0, "kinematics.beta"),
    file_case("qs", "kinematics.C_eta", INF, "kinematics.C_eta"),
    file_case("qs", "kinematics.phi_m", DEL, "kinematics.phi_m", id="kinematics phi_m missing"),
    file_case("qs", "kinematics.psi", 0.1, "kinematics.psi", id="kinematics unknown key"),
    file_case("qs", "kinematics", {"kind": "table", "frequency": 37.0, "t_over_T": [0.0, 0.5, 1.5],
                                   "phi": [0.0, 1.0, 0.0], "eta": [0.0, 0.0, 0.0]}, "kinematics.t_over_T[2]",
              id="kinematics table t_over_T above 1"),
    file_case("qs", "kinematics", {"kind": "table", "frequency": 37.0, "t_over_T": [0.0, 0.2, 0.4, 0.6, 0.8, 0.9],
                                   "phi": [0.0, 1.0, 0.0, -1.0, 0.0], "eta": [0.0] * 6}, "kinematics",
              id="kinematics table lengths differ"),
    file_case("qs", "kinematics", {"kind": "table", "frequency": 37.0, "t_over_T": [0.0, 0.4, 0.2, 0.6, 0.8, 0.9],
                                   "phi": [0.0] * 6, "eta": [0.0] * 6}, "kinematics.t_over_T",
              id="kinematics table times not increasing"),
    file_case("qs", "model.strips", 5, "model.strips"),
    file_case("qs", "model.samples", 241, "model.samples", id="model samples odd"),
    file_case("qs", "model.samples", 10, "model.samples"),
    file_case("qs", "model.downwash", "bogus", "model.downwash"),
    file_case("qs", "model.k", 2.0, "model.k"),
    file_case("qs", "model.coefficients", "x", "model.coefficients"),
    file_case("qs", "model.solver", "x", "model.solver", id="model unknown key"),
    file_case("qs", "optimize.weight", 0.0, "optimize.weight", argv=OPT),
    file_case("qs", "optimize.population", 2, "optimize.population", argv=OPT),
    file_case("qs", "optimize.generations", 0, "optimize.generations", argv=OPT),
    file_case("qs", "optimize.local_evaluations", -1, "optimize.local_evaluations", argv=OPT),
    file_case("qs", "optimize.shape_map_points", 1, "optimize.shape_map_points", argv=OPT),
    file_case("qs", "optimize.bounds", {"phi_0": [1.0, 0.0]}, "optimize.bounds.phi_0", argv=OPT,
              id="optimize bounds reversed"),
    file_case("qs", "optimize.bounds", {"psi": [0.0, 1.0]}, "optimize.bounds.psi", argv=OPT,
              id="optimize bounds unknown parameter"),
    file_case("qs", "optimize.bounds", {"K": 0.5}, "optimize.bounds.K", argv=OPT, id="optimize bounds not a pair"),
    file_case("qs", "optimize.bounds", {"K": [0.5, 5.0]}, "optimize.bounds.K[1]", argv=OPT,
              id="optimize bounds K beyond 1"),
    file_case("qs", "optimize.bounds", {"eta_m": [-1.0, 1.0]}, "optimize.bounds.eta_m[0]", argv=OPT,
              id="optimize bounds eta_m below 0"),
    file_case("qs", "optimize.bounds", {"r1": [0.3, 0.9]}, "optimize.bounds.r1[1]",
              argv=OPT[:3] + ("shape",) + OPT[4:], id="optimize bounds r1 beyond the beta planform"),
    file_case("qs", "optimize.tolerance", 1e-6, "optimize.tolerance", argv=OPT, id="optimize unknown key"),
]

# ---------------------------------------------------------------------------- files and sections
FILES = [
    Bad("malformed TOML", "case.toml", text="[case\nname = 'x'\n"),
    Bad("TOML duplicate key", "case.toml", text="[flow]\nreynolds = 1.0\nreynolds = 2.0\n"),
    Bad("TOML bad value", "case.toml", text="[flow]\nreynolds = 1.0.0\n"),
    Bad("missing case file", "{tmp}/nope.toml", None, argv=("run", "{tmp}/nope.toml", "--out", "{tmp}/out")),
    Bad("missing case file qs", "{tmp}/nope.toml", None, argv=("qs", "{tmp}/nope.toml")),
    Bad("case file is a directory", "{tmp}/adir.toml", None, argv=("run", "{tmp}/adir.toml", "--out", "{tmp}/out"),
        setup=lambda ctx: (ctx.tmp / "adir.toml").mkdir()),
    Bad("case file not UTF-8", "{case}", None, argv=RUN,
        setup=lambda ctx: ctx.case.write_bytes("[case]\nname = \"caf\xe9\"\n".encode("latin-1"))),
    Bad("empty case file for run", "grid", text=""),
    Bad("model-only case for run", "grid", "qs", argv=RUN),
    Bad("flow case for qs", "wing", "cavity", argv=QS),
    file_case("cavity", "grids", {"x": 1}, "grids", id="unknown section"),
    file_case("cavity", "Case", {"name": "x"}, "Case", id="unknown section capitalised"),
    file_case("cavity", "reynolds", 100.0, "reynolds", id="top-level key"),
]


# ------------------------------------------------------------------------------ command-line args
CLI = [
    Bad("--dims 3", "--dims", argv=RUN + ("--dims", "3")),
    Bad("--dims 0x2", "--dims", argv=RUN + ("--dims", "0x2")),
    Bad("--dims axb", "--dims", argv=RUN + ("--dims", "axb")),
    Bad("--dims 2x2x2", "--dims", argv=RUN + ("--dims", "2x2x2")),
    Bad("--dims 2x", "--dims", argv=RUN + ("--dims", "2x")),
    Bad("--dims -1x2", "--dims", argv=RUN + ("--dims", "-1x2"), argparse=True),
    Bad("-v -q", "-q", argv=("-v", "-q") + RUN, argparse=True),
    Bad("unknown command", "bogus", argv=("bogus",), argparse=True),
    Bad("no command", "COMMAND", argv=(), argparse=True),
    Bad("run --progress bogus", "--progress", argv=RUN[:-1] + ("bogus",), argparse=True),
    Bad("run unknown option", "--outdir", argv=RUN + ("--outdir", "x"), argparse=True),
    Bad("optimize --seed -1", "--seed", "qs", argv=OPT + ("--seed", "-1")),
    Bad("optimize --seed -100", "--seed", "qs", argv=OPT + ("--seed", "-100")),
    Bad("optimize --seed 1.5", "--seed", "qs", argv=OPT + ("--seed", "1.5"), argparse=True),
    Bad("optimize --map-points 1", "--map-points", "qs", argv=OPT + ("--map-points", "1")),
    Bad("optimize --map-points -2", "--map-points", "qs", argv=OPT[:3] + ("shape",) + OPT[4:] + ("--map-points", "-2")),
    Bad("optimize --vary bogus", "--vary", "qs", argv=OPT[:3] + ("bogus",) + OPT[4:], argparse=True),
    Bad("optimize without --objective", "--objective", "qs", argv=OPT[:4], argparse=True),
    Bad("qs --k 2", "--k", "qs", argv=QS + ("--k", "2")),
    Bad("qs --k -0.1", "--k", "qs", argv=QS + ("--k", "-0.1")),
    Bad("qs --k nan", "--k", "qs", argv=QS + ("--k", "nan")),
    Bad("qs --k inf", "--k", "qs", argv=QS + ("--k", "inf")),
    Bad("qs --k abc", "--k", "qs", argv=QS + ("--k", "abc"), argparse=True),
    Bad("qs --downwash bogus", "--downwash", "qs", argv=QS + ("--downwash", "bogus"), argparse=True),
    Bad("qs --coefficients bogus", "--coefficients", "qs", argv=QS + ("--coefficients", "bogus"), argparse=True),
    Bad("bench --cells 10", "--cells", None, argv=("bench", "--cells", "10")),
    Bad("bench --steps 0", "--steps", None, argv=("bench", "--cells", "4096", "--steps", "0")),
    Bad("bench --cells 1e13", "--cells", None, argv=("bench", "--cells", "10000000000000")),
    Bad("bench --cells abc", "--cells", None, argv=("bench", "--cells", "abc"), argparse=True),
]


# -------------------------------------------------------------------------------- output paths
def _occupied(ctx):
    return ctx.tmp / "occupied.txt"


def _copy_run(ctx, name: str = "out") -> Path:
    dest = ctx.tmp / name
    shutil.copytree(ctx.real_run, dest)
    return dest


def _corrupt_checkpoint(ctx):
    out = _copy_run(ctx)
    (out / "checkpoint.h5").write_bytes(random.Random(0).randbytes(8192))


def _truncated_checkpoint(ctx):
    out = _copy_run(ctx)
    data = (out / "checkpoint.h5").read_bytes()
    (out / "checkpoint.h5").write_bytes(data[: len(data) // 2])


def _hollow_checkpoint(ctx):
    """A readable HDF5 checkpoint.h5 holding a time and nothing else."""
    out = _copy_run(ctx)
    (out / "checkpoint.h5").unlink()
    with h5py.File(out / "checkpoint.h5", "w") as f:
        f.attrs["t"] = 0.125


def _summary_only(ctx):
    out = ctx.tmp / "out"
    out.mkdir()
    shutil.copy(ctx.real_run / "summary.json", out / "summary.json")


RESTART = RUN + ("--restart",)
OUTPUTS = [
    Bad("run --out an existing file", "--out", argv=RUN[:3] + ("{tmp}/occupied.txt",)),
    Bad("run --out under a file", "--out", argv=RUN[:3] + ("{tmp}/occupied.txt/x",)),
    Bad("run default out under a file named runs", "--out", argv=("run", "{case}", "--progress", "none"),
        setup=lambda ctx: (ctx.tmp / "runs").write_text("not a directory\n")),
    Bad("qs --out an existing file", "--out", "qs", argv=QS[:3] + ("{tmp}/occupied.txt",)),
    Bad("qs --out under a file", "--out", "qs", argv=QS[:3] + ("{tmp}/occupied.txt/x/y",)),
    Bad("optimize --out an existing file", "--out", "qs", argv=OPT[:-1] + ("{tmp}/occupied.txt",)),
    Bad("optimize --out under a file", "--out", "qs", argv=OPT[:-1] + ("{tmp}/occupied.txt/x",)),
    Bad("run into a directory holding a run", "--out", setup=_copy_run),
    Bad("run of another case into a directory holding a run", "--out", edits=(("grid.x.cells", 20),), setup=_copy_run),
    Bad("run into a directory holding a summary.json", "--out", setup=_summary_only),
    Bad("restart into a missing directory", "restart", argv=RESTART),
    Bad("restart into a directory without a checkpoint", "restart", argv=RESTART,
        setup=lambda ctx: (ctx.tmp / "out").mkdir()),
    Bad("restart from a checkpoint of another grid", "restart", edits=(("grid.x.cells", 20),), argv=RESTART,
        setup=_copy_run),
    Bad("restart from a checkpoint of another flow", "restart", edits=(("flow.reynolds", 200.0),), argv=RESTART,
        setup=_copy_run),
    Bad("restart from a checkpoint of other boundaries", "restart",
        edits=(("boundary.y_high.velocity", [2.0, 0.0, 0.0]),), argv=RESTART, setup=_copy_run),
    Bad("restart from a corrupt checkpoint", "restart", argv=RESTART, setup=_corrupt_checkpoint),
    Bad("restart from a truncated checkpoint", "restart", argv=RESTART, setup=_truncated_checkpoint),
    Bad("restart from a checkpoint without arrays", "restart", argv=RESTART, setup=_hollow_checkpoint),
    Bad("restart with overwrite", "--overwrite", argv=RESTART + ("--overwrite",), setup=_copy_run),
]


# -------------------------------------------------------------------------------------- compare
FLAPPING_CASE = CASES / "beetle_case1_draft.toml"


def synthetic_flapping_run(directory: Path, *, forces: bool = True, forces_fp: str | None = None,
                           summary_fp: str | None = None, timeseries_fp: str | None = None,
                           corrupt_forces: bool = False) -> Path:
    """A directory shaped like a flapping run's: case.toml, summary.json and a two-row forces.h5 whose
    fingerprints are the case's unless given."""
    from ibm_solver.casefile.loader import load_case

    directory.mkdir(parents=True)
    shutil.copy(FLAPPING_CASE, directory / "case.toml")
    fp = load_case(directory / "case.toml").fingerprint
    (directory / "summary.json").write_text(json.dumps({"status": "completed", "fingerprint": summary_fp or fp}))
    if corrupt_forces:
        (directory / "forces.h5").write_bytes(random.Random(1).randbytes(4096))
    elif forces:
        with h5py.File(directory / "forces.h5", "w") as f:
            f.attrs["fingerprint"] = forces_fp or fp
            f["t"], f["dt"], f["step"] = np.array([1.0, 2.0]), np.array([1.0, 1.0]), np.array([1, 2])
            for k in ("C_L", "C_D", "C_FY", "C_P"):
                f[f"wing/{k}"] = np.zeros(2)
    if timeseries_fp is not None:
        with h5py.File(directory / "timeseries.h5", "w") as f:
            f.attrs["fingerprint"] = timeseries_fp
    return directory


OTHER_FP = "0" * 64
CMP = ("compare", "{tmp}/cmp")
COMPARE = [
    Bad("compare a missing directory", "{tmp}/nothing", None, argv=("compare", "{tmp}/nothing")),
    Bad("compare a file", "{tmp}/occupied.txt", None, argv=("compare", "{tmp}/occupied.txt")),
    Bad("compare an empty directory", "--case", None, argv=CMP, setup=lambda ctx: (ctx.tmp / "cmp").mkdir()),
    Bad("compare a directory without forces.h5", "{tmp}/cmp", None, argv=CMP,
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp", forces=False)),
    Bad("compare forces.h5 of another case", "{tmp}/cmp", None, argv=CMP,
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp", forces_fp=OTHER_FP)),
    Bad("compare summary.json of another case", "{tmp}/cmp", None, argv=CMP,
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp", summary_fp=OTHER_FP)),
    Bad("compare timeseries.h5 of another case", "{tmp}/cmp", None, argv=CMP,
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp", timeseries_fp=OTHER_FP)),
    Bad("compare a corrupt forces.h5", "{tmp}/cmp/forces.h5", None, argv=CMP,
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp", corrupt_forces=True)),
    Bad("compare --case missing", "{tmp}/nope.toml", None, argv=CMP + ("--case", "{tmp}/nope.toml"),
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp")),
    Bad("compare a run of a case without a wing", "fluid", None, argv=("compare", "{tmp}/out"), setup=_copy_run),
    Bad("compare --out an existing file", "--out", None, argv=CMP + ("--out", "{tmp}/occupied.txt"),
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp")),
    Bad("compare --out under a file", "--out", None, argv=CMP + ("--out", "{tmp}/occupied.txt/report"),
        setup=lambda ctx: synthetic_flapping_run(ctx.tmp / "cmp")),
]

CLASSES = {
    "case": CASE_SECTION, "name": CASE_NAME_ESCAPES, "grid": GRID, "flow": FLOW, "boundary": BOUNDARY,
    "time": TIME, "initial": INITIAL, "output": OUTPUT, "bodies": BODIES_SECTION, "bodies-on-grid": BODIES_ON_GRID,
    "flapping": FLAPPING, "model": MODEL, "files": FILES, "cli": CLI, "outputs": OUTPUTS, "compare": COMPARE,
}


def _params():
    out = []
    for cls, cases in CLASSES.items():
        for b in cases:
            marks = [pytest.mark.xfail(strict=True, reason=b.xfail)] if b.xfail else []
            out.append(pytest.param(b, id=f"{cls}: {b.id}", marks=marks))
    return out


ALL = _params()


# ------------------------------------------------------------------------------------- machinery
def snapshot(root: Path) -> dict:
    """Every path under ``root``: kind, and for files size and SHA-256 of the bytes."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if p.is_symlink():
            out[rel] = ("link", str(p.readlink()))
        elif p.is_dir():
            out[rel] = ("dir",)
        else:
            data = p.read_bytes()
            out[rel] = ("file", len(data), hashlib.sha256(data).hexdigest())
    return out


def _changes(before: dict, after: dict) -> list[str]:
    return ([f"new {k}" for k in after.keys() - before.keys()] + [f"gone {k}" for k in before.keys() - after.keys()]
            + [f"changed {k}" for k in before.keys() & after.keys() if before[k] != after[k]])


LOG_LINE = re.compile(r"^\d\d:\d\d:\d\d (DEBUG|INFO) ")


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    """The directory of a real run: two steps of the 16 x 16 cavity (``_tiny_cavity``)."""
    from ibm_solver.logging_setup import setup_logging

    base = tmp_path_factory.mktemp("real_run")
    case = base / "cavity_tiny.toml"
    case.write_text(toml_dumps(_tiny_cavity()))
    out = base / "run"
    assert cli.main(["-q", "run", str(case), "--out", str(out), "--progress", "none"]) == 0
    setup_logging()   # detach the run's log file
    assert {"checkpoint.h5", "summary.json", "timeseries.h5"} <= {p.name for p in out.iterdir()}
    return out


@pytest.fixture(autouse=True)
def _accepted_input_stops_at_once(monkeypatch, tmp_path):
    """Run in the test's directory; a bad input that gets through fails the test before the run loop or
    the optimizer's search starts."""
    from ibm_solver import simulation
    from ibm_solver.quasisteady import optimize as search

    def accepted(*args, **kwargs):
        raise AssertionError("bad input accepted: the run loop or the search started")

    monkeypatch.setattr(simulation.Simulation, "run", accepted)
    monkeypatch.setattr(search, "optimize", accepted)
    monkeypatch.chdir(tmp_path)


class Ctx:
    def __init__(self, tmp: Path, case: Path, real_run: Path):
        self.tmp, self.case, self.real_run = tmp, case, real_run


def prepare(bad: Bad, tmp_path: Path, real_run: Path) -> tuple[list[str], str]:
    """Write the case file and the other files of ``bad``; return (argv, key)."""
    case = tmp_path / "case.toml"
    if bad.text is not None:
        case.write_text(bad.text, encoding="utf-8")
    elif bad.base is not None:
        case.write_text(toml_dumps(apply_edits(BASES[bad.base](), bad.edits)), encoding="utf-8")
    ctx = Ctx(tmp_path, case, real_run)
    _occupied(ctx).write_text("a file where a directory is wanted\n")
    if bad.setup is not None:
        bad.setup(ctx)
    subst = {"{case}": str(case), "{tmp}": str(tmp_path)}

    def fill(s: str) -> str:
        for k, v in subst.items():
            s = s.replace(k, v)
        return s

    return [fill(a) for a in bad.command()], fill(bad.key)


def call(argv) -> tuple[int, bool]:
    """(exit status, whether argparse refused it)."""
    try:
        return cli.main(argv), False
    except SystemExit as e:
        return e.code, True


def check_stderr(err: str, key: str, by_argparse: bool, expect_argparse: bool) -> None:
    assert "Traceback" not in err, err
    assert by_argparse == expect_argparse, err
    lines = err.splitlines()
    if by_argparse:
        # the usage statement (wrapped lines are indented), then one "ibm-solver ...: error: ..." line
        assert lines and lines[0].startswith("usage: ibm-solver"), err
        assert all(line.startswith(" ") for line in lines[1:-1]), err
        assert lines[-1].startswith("ibm-solver") and ": error: " in lines[-1], err
        assert sum(": error: " in line for line in lines) == 1, err
        assert key in lines[-1], err
        return
    messages = [line for line in lines if not LOG_LINE.match(line)]
    assert len(messages) == 1, err
    assert messages[0].startswith(f"case error: {key}: "), err


@pytest.mark.parametrize("bad", ALL)
def test_bad_input_is_refused(bad, tmp_path, capsys, real_run):
    argv, key = prepare(bad, tmp_path, real_run)
    before = snapshot(tmp_path)
    capsys.readouterr()
    code, by_argparse = call(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    check_stderr(err, key, by_argparse, bad.argparse)
    after = snapshot(tmp_path)
    assert after == before, _changes(before, after)


# stderr of a refused run holds the log lines the run printed before the refusal: the standard is one line
ONE_LINE = ["outputs: run into a directory holding a run", "bodies-on-grid: cylinder outside the domain",
            "outputs: restart into a directory without a checkpoint", "bodies-on-grid: sphere in a 2D run"]


@pytest.mark.parametrize("bad", [p for p in ALL if p.id in ONE_LINE])
def test_refused_run_prints_only_the_error_line(bad, tmp_path, capsys, real_run):
    argv, key = prepare(bad, tmp_path, real_run)
    capsys.readouterr()
    code, _ = call(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.splitlines() == [err.splitlines()[-1]] and err.startswith(f"case error: {key}: "), err


def test_every_class_has_several_cases_and_110_in_all():
    assert all(len(cases) >= 3 for cases in CLASSES.values()), {k: len(v) for k, v in CLASSES.items()}
    assert len(ALL) >= 110
    assert len({p.id for p in ALL}) == len(ALL)


@pytest.mark.parametrize("name", ["cavity", "cylinder", "oscillating", "plate", "beetle", "qs"])
def test_toml_writer_round_trips_the_base_cases(name):
    doc = BASES[name]()
    assert tomllib.loads(toml_dumps(doc)) == doc


def test_utf8_bom_case_file_is_accepted(tmp_path):
    """Not bad input: a byte-order mark (some Windows editors write one) loads like the plain file."""
    from ibm_solver.casefile.loader import load_case

    text = toml_dumps(_tiny_cavity())
    plain, bom = tmp_path / "plain.toml", tmp_path / "bom.toml"
    plain.write_text(text, encoding="utf-8")
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    case = load_case(bom)
    assert case.name == "cavity_tiny" and case.fingerprint == load_case(plain).fingerprint
