"""The hook through which the time stepper lets bodies act on the flow.

The time stepper calls, in each RK3 substep k (t_prev -> t_k = t_prev + 2 alpha_k dt):

1. ``begin_substep(k, t_k, dt, state, convection)``: move bodies to time t_k; refresh forcing points.
   ``convection`` (three arrays, one per component at its faces, halo layout, velocity / time; None
   outside a time step) holds N^{k-2}, the convection term of the previous substep (not used by the
   scheme in the first substep, zeta_1 = 0): the convection stage that follows overwrites it with
   N^{k-1}, so a hook that needs N^{k-2} keeps what it needs of it here.
2. ``force_component(comp, increment, u_prev)`` for comp = 0, 1, 2 (u, v, w), *after* the explicit
   increment ``increment = dt * RHS`` (no forcing yet; faces of that component, halo layout) is built
   and *before* the implicit sweeps.  The hook overwrites ``increment`` at forcing and body points
   with ``target - u_prev`` and returns a boolean mask (same shape, or None) of the rows that the
   tridiagonal sweeps must keep as identity rows, so that the predicted velocity equals the target
   exactly there.  It records the forcing f = (target - u_prev - explicit increment) / dt.
3. ``mass_source(q) -> float``: set q to the Kim et al. (2001) mass source/sink at cell centres
   (interior layout, shape (nx, ny, nz), 1/time) for the body position at t_k, and return its local
   sum of q dV.  q is the hook's own: on entry it holds what the hook set in the previous substep
   (zeros at the start), so a hook may clear only the cells it set.  The Poisson right-hand side is
   then (D u_hat - q) / (2 alpha_k dt).
4. ``end_substep(k, state, convection)``: accumulate the control-volume force integrals; ``convection``
   now holds N^{k-1}.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np


class BodyForcing(Protocol):
    def begin_substep(self, k: int, t_k: float, dt: float, state, convection=None) -> None: ...

    def force_component(self, comp: int, increment: np.ndarray, u_prev: np.ndarray) -> np.ndarray | None: ...

    def mass_source(self, q: np.ndarray) -> float: ...

    def end_substep(self, k: int, state, convection) -> None: ...


class NoBodies:
    """The flow without immersed bodies: every hook is a no-op."""

    has_mass_source = False

    def begin_substep(self, k, t_k, dt, state, convection=None):
        return None

    def force_component(self, comp, increment, u_prev):
        return None

    def mass_source(self, q):
        return 0.0

    def end_substep(self, k, state, convection):
        return None
