"""The flow state: velocity on faces, pressure at centres, time and step count.

All four arrays have the halo layout of docs/architecture.md, shape ``(nx + 2, ny + 2, nz + 2)``:

* ``u[i, j, k]`` at ``(f_x[i], c_y[j], c_z[k])``, ``v`` at ``(c_x[i], f_y[j], c_z[k])``,
  ``w`` at ``(c_x[i], c_y[j], f_z[k])`` (non-dimensional velocity, case units);
* ``p[i, j, k]`` at ``(c_x[i], c_y[j], c_z[k])`` (kinematic pressure, p / rho, case units).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid


@dataclass
class FlowState:
    """Velocity components, pressure, time ``t`` and the number of completed steps ``step``."""

    u: np.ndarray
    v: np.ndarray
    w: np.ndarray
    p: np.ndarray
    t: float = 0.0
    step: int = 0

    @classmethod
    def zeros(cls, local_grid: Grid, t: float = 0.0, step: int = 0) -> "FlowState":
        """A state at rest on the (local) grid, halos included."""
        shape = local_grid.array_shape
        return cls(*(np.zeros(shape, dtype=np.float64) for _ in range(4)), t=t, step=step)

    @property
    def velocity(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, w), indexed by component number 0, 1, 2."""
        return (self.u, self.v, self.w)

    def copy(self) -> "FlowState":
        return FlowState(self.u.copy(), self.v.copy(), self.w.copy(), self.p.copy(), self.t, self.step)
