"""A rigid body: a shape (body frame), a motion, and what its force output needs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motion import checked_state


@dataclass
class Body:
    """One immersed rigid body.

    name             used in messages (``bodies.<name>``) and output
    shape            a shape from :mod:`.shapes` (level function in the body frame)
    motion           any object with ``pose(t)`` and ``velocity(t)`` (:mod:`.motion`)
    torque_point     body-frame point about which the torque is taken (default: the body origin)
    strip_edges      body-frame Z edges of spanwise strips for sectional forces (None: no strips)
    """

    name: str
    shape: object
    motion: object
    torque_point: np.ndarray | None = None
    strip_edges: np.ndarray | None = None

    def state(self, t: float):
        """(R, x0, v0, omega) at time t, checked finite."""
        return checked_state(self.motion, t, self.name)

    def inertial_bounds(self, R: np.ndarray, x0: np.ndarray):
        """Inertial axis-aligned bounding box (lo, hi) of the body at pose (R, x0); +-inf on axes
        where the body does not end (an infinite extrusion mapped onto an inertial axis)."""
        blo, bhi = (np.asarray(v, float) for v in self.shape.bounds())
        inf_axes = np.isinf(blo) | np.isinf(bhi)
        blo, bhi = np.where(inf_axes, 0.0, blo), np.where(inf_axes, 0.0, bhi)
        centre, half = 0.5 * (blo + bhi), 0.5 * (bhi - blo)
        mid = x0 + R @ centre
        reach = np.abs(R) @ half          # the box's half-extent along each inertial axis
        lo, hi = mid - reach, mid + reach
        spread = (np.abs(R[:, inf_axes]) > 1e-12).any(axis=1)
        lo[spread] = -np.inf
        hi[spread] = np.inf
        return lo, hi

    def velocity_at(self, x: np.ndarray, t: float) -> np.ndarray:
        """Rigid-body velocity at inertial points x (..., 3)."""
        _, x0, v0, om = self.state(t)
        return v0 + np.cross(om, np.asarray(x) - x0)
