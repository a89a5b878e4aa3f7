"""Initial velocity and pressure fields named by ``[initial] kind`` (see docs/case_files.md).

Each fills a :class:`~ibm_solver.ns.state.FlowState` on its (local) grid, halos included, from the
analytic formula evaluated where each array lives (u on x-faces, p at centres, ...).  Wave numbers fit
one period into each domain length, so that on a wall-bounded box the Taylor-Green fields have zero
normal velocity on the walls.  Not a hot path: evaluated once per run with numpy broadcasting.
"""
from __future__ import annotations

import math

import numpy as np


def _coords(grid, global_grid):
    """Face and centre coordinates of ``grid`` (a local block) per axis, relative to the lower face of
    the global domain, broadcastable to 3D."""
    out = []
    for a, (ax, gax) in enumerate(zip(grid.axes, global_grid.axes)):
        shape = [1, 1, 1]
        shape[a] = -1
        origin = gax.faces[0]
        out.append((np.reshape(ax.faces - origin, shape), np.reshape(ax.centres - origin, shape)))
    return out


def _wavenumbers(global_grid):
    return tuple(2.0 * math.pi / ax.length for ax in global_grid.axes)


def rest(state, local_grid, global_grid, amplitude):
    for a in (state.u, state.v, state.w, state.p):
        a.fill(0.0)


def taylor_green_2d(state, local_grid, global_grid, amplitude):
    """u = A sin(a x) cos(b y), v = -A (a/b) cos(a x) sin(b y), w = 0,
    p = A^2/4 [cos(2 a x) + (a/b)^2 cos(2 b y)] (the exact inviscid-balance pressure)."""
    (fx, cx), (fy, cy), _ = _coords(local_grid, global_grid)
    a, b, _ = _wavenumbers(global_grid)
    r = a / b
    A = amplitude
    state.u[...] = A * np.sin(a * fx) * np.cos(b * cy)
    state.v[...] = -A * r * np.cos(a * cx) * np.sin(b * fy)
    state.w[...] = 0.0
    state.p[...] = 0.25 * A * A * (np.cos(2 * a * cx) + r * r * np.cos(2 * b * cy))


def taylor_green_3d(state, local_grid, global_grid, amplitude):
    """u = A sin(ax) cos(by) cos(cz), v = -A (a/b) cos(ax) sin(by) cos(cz), w = 0 (divergence-free);
    p = A^2/16 [cos(2ax) + (a/b)^2 cos(2by)] [cos(2cz) + 2] (exact for a = b = c)."""
    (fx, cx), (fy, cy), (fz, cz) = _coords(local_grid, global_grid)
    a, b, c = _wavenumbers(global_grid)
    r = a / b
    A = amplitude
    state.u[...] = A * np.sin(a * fx) * np.cos(b * cy) * np.cos(c * cz)
    state.v[...] = -A * r * np.cos(a * cx) * np.sin(b * fy) * np.cos(c * cz)
    state.w[...] = 0.0
    state.p[...] = A * A / 16.0 * (np.cos(2 * a * cx) + r * r * np.cos(2 * b * cy)) * (np.cos(2 * c * cz) + 2.0)


def poiseuille(state, local_grid, global_grid, amplitude):
    """Plane Poiseuille flow along x between the y faces: u = 4 A eta (1 - eta), eta = (y - y0) / Ly."""
    _, (fy, cy), _ = _coords(local_grid, global_grid)
    eta = cy / global_grid.y.length
    state.u[...] = 4.0 * amplitude * eta * (1.0 - eta)
    state.v[...] = 0.0
    state.w[...] = 0.0
    state.p[...] = 0.0


INITIAL_FIELDS = {
    "rest": rest,
    "taylor_green_2d": taylor_green_2d,
    "taylor_green_3d": taylor_green_3d,
    "poiseuille": poiseuille,
}


def set_initial_field(state, decomposition, initial_section) -> None:
    """Fill ``state`` with the field described by a validated [initial] section."""
    INITIAL_FIELDS[initial_section["kind"]](state, decomposition.local_grid, decomposition.grid,
                                            initial_section["amplitude"])
