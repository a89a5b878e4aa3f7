"""Numba helpers shared by the forcing-point kernels (:mod:`.forcing_points`, :mod:`.sheet_points`):
body-frame coordinates of an inertial point, the rigid-body velocity, the unit steps along the axes, a
point's local spacing and the allocation of the per-point arrays."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(inline="always", cache=True, error_model="numpy")
def body_coords(R, x0, x, y, z):
    """Body-frame coordinates X = R^T (x - x0) of the inertial point (x, y, z)."""
    x = x - x0[0]
    y = y - x0[1]
    z = z - x0[2]
    return (R[0, 0] * x + R[1, 0] * y + R[2, 0] * z,
            R[0, 1] * x + R[1, 1] * y + R[2, 1] * z,
            R[0, 2] * x + R[1, 2] * y + R[2, 2] * z)


@numba.njit(inline="always", cache=True, error_model="numpy")
def rigid_velocity(comp, v0, om, x0, x, y, z):
    """Component ``comp`` of the rigid-body velocity v0 + omega x (x - x0) at the inertial point (x, y, z)."""
    rx, ry, rz = x - x0[0], y - x0[1], z - x0[2]
    if comp == 0:
        return v0[0] + om[1] * rz - om[2] * ry
    if comp == 1:
        return v0[1] + om[2] * rx - om[0] * rz
    return v0[2] + om[0] * ry - om[1] * rx


@numba.njit(inline="always", cache=True, error_model="numpy")
def axis_step(axis, sgn):
    """The index offsets (da, db, dc) of one step of sign ``sgn`` along ``axis``."""
    if axis == 0:
        return sgn, 0, 0
    if axis == 1:
        return 0, sgn, 0
    return 0, 0, sgn


@numba.njit(cache=True, error_model="numpy")
def allocate_points(count):
    """Empty per-point arrays of a ComponentPoints (flat, ijk, xyz, volume, inside, forcing, const, nbr,
    coef, body_velocity) for ``count`` points; inside/forcing False, nbr/coef zero."""
    return (np.empty(count, np.int64), np.empty((count, 3), np.int64), np.empty((count, 3)), np.empty(count),
            np.zeros(count, np.bool_), np.zeros(count, np.bool_), np.empty(count),
            np.zeros((count, 6), np.int64), np.zeros((count, 6)), np.empty(count))


@numba.njit(inline="always", cache=True, error_model="numpy")
def max_spacing(px, py, pz, i, j, k, active):
    """Largest distance from point (i, j, k) to its neighbours along the active axes."""
    h = 0.0
    for axis in range(3):
        if not active[axis]:
            continue
        c = px if axis == 0 else (py if axis == 1 else pz)
        idx = i if axis == 0 else (j if axis == 1 else k)
        lo = max(idx - 1, 0)
        hi = min(idx + 1, c.size - 1)
        h = max(h, c[idx] - c[lo], c[hi] - c[idx])
    return h
