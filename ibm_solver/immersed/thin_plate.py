"""Refuse bodies too thin for the grid.

A slab of thickness t with unit normal n is crossed by a grid line along axis a over a length
t / |n_a|.  Points of one component lie h_a apart along that line, so the line is sure to hold a
body point only if t >= h_a |n_a|.  Otherwise flow leaks through the plate.  We refuse (no
widening): the check uses the largest point spacing near the body, the actual orientation for a
body that does not rotate, and the worst orientation (t >= max_a h_a) for any other motion.
"""
from __future__ import annotations

import numpy as np

from ..errors import CaseError
from .motion import ConstantVelocity, FixedMotion, ImpulsiveStart, SinusoidalTranslation

# motions that never rotate the body: the orientation at any time is the one at t
NON_ROTATING = (FixedMotion, ConstantVelocity, ImpulsiveStart, SinusoidalTranslation)
from .shapes import Box, Plate


def _slabs(shape):
    """(thickness, body axis) of every thin dimension of the shape."""
    if isinstance(shape, Plate):   # a Sheet (thickness 0) is forced from both sides: nothing to check
        return [] if shape.thickness == 0 else [(shape.thickness, 0)]
    if isinstance(shape, Box):
        return [(2.0 * h, b) for b, h in enumerate(shape.half_size)]
    return []


def spacing_near(grid, lo, hi, axis: int) -> float:
    """Largest point spacing (cell widths and centre distances) along ``axis`` over [lo, hi]."""
    ax = grid.axes[axis]
    f = ax.faces[:ax.n + 1]
    lo_c = max(lo, f[0])
    hi_c = min(hi, f[-1])
    i0 = max(int(np.searchsorted(f, lo_c, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(f, hi_c, side="left")) + 1, ax.n)
    widths = np.diff(f[i0:i1 + 1])
    widths = widths if widths.size else np.diff(f)
    return float(widths.max())


def check_thickness(grid, body, t: float = 0.0) -> None:
    """CaseError naming the body, its thickness and the spacing if it is too thin for the grid."""
    slabs = _slabs(body.shape)
    if not slabs:
        return
    R, x0, _, _ = body.state(t)
    lo, hi = body.inertial_bounds(R, x0)
    fixed = isinstance(body.motion, NON_ROTATING)
    for thickness, b in slabs:
        normal = R[:, b]
        for a, ax in enumerate(grid.axes):
            if ax.n == 1 and ax.periodic:
                continue
            h = spacing_near(grid, lo[a], hi[a], a)
            need = h if not fixed else h * abs(normal[a])
            if thickness < need * (1.0 - 1e-12):
                raise CaseError(
                    f"bodies.{body.name}.thickness",
                    f"thickness {thickness:.6g} is below the grid spacing {h:.6g} along {'xyz'[a]} "
                    f"near the body{'' if fixed else ' (rotating body: any orientation)'}; a grid line "
                    f"could cross it with no point inside and flow would leak. Need thickness >= "
                    f"{need:.6g} or a finer grid")
