"""Boundary conditions on the six domain faces; the only code that writes ghost cells and boundary faces.

Faces are ``x_low, x_high, y_low, y_high, z_low, z_high``.  On a face normal to axis ``a``:

* the **normal** component (u on an x-face) has its boundary value stored *on* the domain face
  (array index 0 on the low side, ``n`` on the high side); the ghost face ``n + 1`` on the high side
  is filled by linear extrapolation (no interior stencil reads it);
* each **tangential** component lives at cell centres along ``a``; its ghost (index 0 or ``n + 1``)
  is ``ghost = sign * interior + offset``: ``sign = -1, offset = 2 U_b`` puts the value ``U_b`` on the
  face (no-slip wall, moving lid, inflow), ``sign = +1, offset = 0`` a zero normal gradient
  (symmetry, convective outflow).

Kinds:

``Wall(velocity)``            no-slip; ``velocity`` is the wall velocity, its normal component must be 0.
``Symmetry()``                zero normal velocity, zero normal gradient of the tangential components.
``Periodic()``                both faces of an axis; the wrap is ``decomposition.exchange_halos``.
``Inflow(velocity)``          prescribed velocity: a 3-tuple or a callable ``f(t, a, b) -> (u, v, w)`` of
                              time and the two coordinates along the other axes, in axis order
                              (``(t, y, z)`` on an x-face), broadcasting over numpy arrays.
``ConvectiveOutflow(speed)``  ``du_n/dt + U_c du_n/dn = 0`` for the normal component (``U_c = speed``, default
                              the current mean outward speed over the face), zero normal gradient for the
                              tangential ones, and a global flux correction so that the net outflow
                              through all faces equals the total mass source.

For the projection every non-periodic face is a prescribed-normal-velocity face: the time stepper
calls :meth:`BoundaryConditions.prepare_substep` (new boundary values at ``t_k``, outflow advanced),
folds :meth:`~BoundaryConditions.ghost_sign` and :meth:`~BoundaryConditions.add_boundary_increments`
into its tridiagonal sweeps, calls :meth:`~BoundaryConditions.apply_boundary_faces` before the
divergence, and :meth:`~BoundaryConditions.fill_velocity_halos` after the projection.
"""
from __future__ import annotations

from dataclasses import dataclass
import logging
import math
from typing import Callable

import numpy as np

from ..errors import CaseError

logger = logging.getLogger(__name__)

FACE_NAMES = ("x_low", "x_high", "y_low", "y_high", "z_low", "z_high")
AXIS_NAMES = ("x", "y", "z")


def _finite_triple(key: str, value) -> tuple[float, float, float]:
    try:
        vals = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        raise CaseError(key, f"must be three numbers (u, v, w), got {value!r}") from None
    if len(vals) != 3 or not all(math.isfinite(c) for c in vals):
        raise CaseError(key, f"must be three finite numbers (u, v, w), got {value!r}")
    return vals


@dataclass(frozen=True)
class Wall:
    """No-slip wall moving tangentially with ``velocity`` (u, v, w); the normal component must be 0."""

    velocity: tuple = (0.0, 0.0, 0.0)
    kind = "wall"
    steady = True

    def __post_init__(self):
        object.__setattr__(self, "velocity", _finite_triple("velocity", self.velocity))


@dataclass(frozen=True)
class Symmetry:
    """Zero normal velocity and zero normal gradient of the tangential velocity."""

    kind = "symmetry"
    steady = True


@dataclass(frozen=True)
class Periodic:
    """Periodic axis (both faces); ghosts come from ``decomposition.exchange_halos``."""

    kind = "periodic"
    steady = True


@dataclass(frozen=True)
class Inflow:
    """Prescribed velocity: a constant (u, v, w) or a callable f(t, a, b) -> (u, v, w)."""

    velocity: tuple | Callable = (1.0, 0.0, 0.0)
    kind = "inflow"

    def __post_init__(self):
        if not callable(self.velocity):
            object.__setattr__(self, "velocity", _finite_triple("velocity", self.velocity))

    @property
    def steady(self) -> bool:
        return not callable(self.velocity)


@dataclass(frozen=True)
class ConvectiveOutflow:
    """du/dt + U_c du/dn = 0 on the normal component; U_c = ``speed`` or the mean outward speed."""

    speed: float | None = None
    kind = "convective_outflow"
    steady = False

    def __post_init__(self):
        if self.speed is not None:
            s = self.speed
            if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
                raise CaseError("speed", f"must be a number in (0, inf) or absent, got {s!r}")
            object.__setattr__(self, "speed", float(s))


_KINDS = (Wall, Symmetry, Periodic, Inflow, ConvectiveOutflow)


def _index(axis: int, index) -> tuple:
    idx = [slice(None)] * 3
    idx[axis] = index
    return tuple(idx)


class BoundaryConditions:
    """The boundary condition of every domain face, applied on the local block of ``decomposition``.

    ``faces`` maps face names to condition objects; faces of a periodic grid axis may be omitted
    (they default to :class:`Periodic`).  Raises :class:`CaseError` (key ``boundary.<face>``) for
    unknown faces, unpaired periodic faces, periodic faces on a non-periodic axis and missing faces.
    """

    def __init__(self, decomposition, faces: dict):
        self.decomposition = decomposition
        grid = decomposition.local_grid
        self.local_grid = grid
        self.faces = self._validate(decomposition.grid, dict(faces))
        self.shape = grid.shape
        # closed[a][s]: this block holds the physical (non-periodic) face s (0 low, 1 high) of axis a
        self.closed = tuple(
            (not ax.periodic and bool(decomposition.touches_low[a]),
             not ax.periodic and bool(decomposition.touches_high[a]))
            for a, ax in enumerate(decomposition.grid.axes))
        self._outflow_faces = [(a, s) for a in range(3) for s in range(2)
                               if isinstance(self.face(a, s), ConvectiveOutflow)]
        self.has_outflow = bool(self._outflow_faces)
        self._new_normal: dict[tuple[int, int], np.ndarray] = {}
        self._delta: dict[tuple[int, int, int], np.ndarray] = {}
        self._active_delta: set = set()
        for a in range(3):
            for s in range(2):
                if not self.closed[a][s]:
                    continue
                plane_shape = tuple(m for b, m in enumerate(grid.array_shape) if b != a)
                if not self.face(a, s).steady:
                    self._new_normal[(a, s)] = np.zeros(plane_shape)
                    for c in range(3):
                        self._delta[(c, a, s)] = np.zeros(plane_shape)
        self._area = [self._face_area(a) for a in range(3)]
        self._halo_plan = None   # built on first use (fill_halos)

    # ------------------------------------------------------------------ validation and queries
    @staticmethod
    def _validate(grid, faces: dict) -> dict:
        for key, obj in faces.items():
            if key not in FACE_NAMES:
                raise CaseError(f"boundary.{key}", "unknown face; allowed: " + ", ".join(FACE_NAMES))
            if not isinstance(obj, _KINDS):
                raise CaseError(f"boundary.{key}", "must be one of wall, symmetry, periodic, inflow, "
                                                   f"convective_outflow; got {obj!r}")
        out = {}
        for a, ax in enumerate(grid.axes):
            lo_name, hi_name = FACE_NAMES[2 * a], FACE_NAMES[2 * a + 1]
            lo, hi = faces.get(lo_name), faces.get(hi_name)
            lo_p, hi_p = isinstance(lo, Periodic), isinstance(hi, Periodic)
            if ax.periodic:
                for name, obj in ((lo_name, lo), (hi_name, hi)):
                    if obj is not None and not isinstance(obj, Periodic):
                        raise CaseError(f"boundary.{name}", f"grid axis {AXIS_NAMES[a]} is periodic, so "
                                                            "both its faces must be periodic")
                out[lo_name], out[hi_name] = Periodic(), Periodic()
                continue
            if lo_p != hi_p:
                bad = hi_name if lo_p else lo_name
                raise CaseError(f"boundary.{bad}", "periodic must be paired: both faces of the axis "
                                                   "periodic, or neither")
            if lo_p:
                raise CaseError(f"boundary.{lo_name}", f"periodic faces need a periodic grid axis "
                                                       f"(grid.{AXIS_NAMES[a]}.periodic = true)")
            for name, obj in ((lo_name, lo), (hi_name, hi)):
                if obj is None:
                    raise CaseError(f"boundary.{name}", "missing; allowed: wall, symmetry, inflow, "
                                                        "convective_outflow")
                if isinstance(obj, Wall) and obj.velocity[a] != 0.0:
                    raise CaseError(f"boundary.{name}.velocity", "the normal component of a wall velocity "
                                                                 "must be 0 (use inflow for a through-flow)")
            out[lo_name], out[hi_name] = lo, hi
        return out

    def face(self, axis: int, side: int):
        """The condition object on face ``side`` (0 low, 1 high) of ``axis``."""
        return self.faces[FACE_NAMES[2 * axis + side]]

    def unknown_range(self, comp: int) -> tuple[int, int]:
        """Inclusive index range of the unknown faces of velocity component ``comp`` along its axis."""
        n = self.shape[comp]
        return 1, (n - 1 if self.closed[comp][1] else n)

    def ghost_sign(self, comp: int, axis: int, side: int) -> int:
        """Tangential-ghost relation sign on a physical face (-1 Dirichlet, +1 Neumann); 0 for the
        normal component (its boundary value sits on the face and is not an unknown)."""
        if comp == axis:
            return 0
        obj = self.face(axis, side)
        return -1 if isinstance(obj, (Wall, Inflow)) else 1

    @property
    def closed_flags(self) -> tuple[bool, bool, bool, bool, bool, bool]:
        """(x_lo, x_hi, y_lo, y_hi, z_lo, z_hi): physical faces held by this block (G phi = 0 there)."""
        return tuple(f for pair in self.closed for f in pair)

    def _face_area(self, axis: int) -> np.ndarray:
        """Areas of the interior cells of a face plane normal to ``axis`` (plane layout, halos = 0)."""
        others = [b for b in range(3) if b != axis]
        wa = self.local_grid.axes[others[0]].cell_width.copy()
        wb = self.local_grid.axes[others[1]].cell_width.copy()
        wa[0] = wa[-1] = 0.0
        wb[0] = wb[-1] = 0.0
        return wa[:, None] * wb[None, :]

    # ------------------------------------------------------------------ boundary values
    def _plane_coordinates(self, comp: int, axis: int):
        """Coordinates (a, b) of component ``comp``'s boundary points on a face normal to ``axis``."""
        coords = []
        for b in range(3):
            if b == axis:
                continue
            ax = self.local_grid.axes[b]
            coords.append(ax.faces if b == comp else ax.centres)
        return np.meshgrid(coords[0], coords[1], indexing="ij")

    def boundary_velocity(self, comp: int, axis: int, side: int, t: float):
        """Prescribed velocity of ``comp`` on a wall or inflow face at time t: a scalar or a plane."""
        obj = self.face(axis, side)
        if isinstance(obj, Wall):
            return obj.velocity[comp]
        if isinstance(obj, Inflow):
            if not callable(obj.velocity):
                return obj.velocity[comp]
            a, b = self._plane_coordinates(comp, axis)
            return np.broadcast_to(np.asarray(obj.velocity(t, a, b)[comp], dtype=np.float64), a.shape)
        return 0.0

    def fill_velocity_halos(self, state, t: float) -> None:
        """Fill every ghost layer and boundary face of u, v, w for time t (exchange, then physical faces)."""
        self.fill_halos(state.u, state.v, state.w, t)

    apply = fill_velocity_halos

    def _build_halo_plan(self) -> list:
        """The ghost and boundary-face writes of :meth:`fill_halos`, in order, with their indices
        precomputed: (kind, comp, axis, side, destination, source, second source, constant)."""
        plan = []
        for a in range(3):
            n = self.shape[a]
            for s in range(2):
                if not self.closed[a][s]:
                    continue
                obj = self.face(a, s)
                constant = not (isinstance(obj, Inflow) and callable(obj.velocity))
                for c in range(3):
                    if c == a:
                        face_idx = 0 if s == 0 else n
                        if not isinstance(obj, ConvectiveOutflow):  # outflow: the face value is state
                            value = self.boundary_velocity(c, a, s, 0.0) if constant else None
                            plan.append(("face", c, a, s, _index(a, face_idx), None, None, value))
                        if s == 1:  # ghost face beyond the upper boundary: linear extrapolation
                            plan.append(("extrapolate", c, a, s, _index(a, n + 1), _index(a, n),
                                         _index(a, n - 1), None))
                        continue
                    ghost, inner = (0, 1) if s == 0 else (n + 1, n)
                    if self.ghost_sign(c, a, s) > 0:
                        plan.append(("copy", c, a, s, _index(a, ghost), _index(a, inner), None, None))
                    else:
                        value = self.boundary_velocity(c, a, s, 0.0) if constant else None
                        plan.append(("reflect", c, a, s, _index(a, ghost), _index(a, inner), None, value))
        return plan

    def fill_halos(self, u, v, w, t: float) -> None:
        self.decomposition.exchange_halos(u, v, w)
        vel = (u, v, w)
        plan = self._halo_plan
        if plan is None:
            plan = self._halo_plan = self._build_halo_plan()
        for kind, c, a, s, dst, src, src2, value in plan:
            f = vel[c]
            if kind == "copy":
                f[dst] = f[src]
            elif kind == "reflect":
                g = f[dst]
                np.negative(f[src], out=g)
                ub = value if value is not None else self.boundary_velocity(c, a, s, t)
                if np.ndim(ub) or ub != 0.0:
                    g += 2.0 * ub
            elif kind == "face":
                f[dst] = value if value is not None else self.boundary_velocity(c, a, s, t)
            else:  # extrapolate
                np.subtract(2.0 * f[src], f[src2], out=f[dst])

    # ------------------------------------------------------------------ substep hooks
    def prepare_substep(self, u, v, w, t_prev: float, t_new: float, dt_sub: float,
                        mass_source_total: float = 0.0) -> None:
        """Compute the boundary values at ``t_new`` (before the predictor overwrites anything).

        Advances the convective outflow faces over ``dt_sub`` from the values at ``t_prev``, applies
        the global flux correction (net outflow = ``mass_source_total``), and records the changes
        of the boundary data that the delta-form sweeps fold in.  Every rank must call it.
        """
        vel = (u, v, w)
        self._active_delta.clear()
        # outward speed per outflow face, from the state at t_prev (global reduction)
        local = np.zeros(2 * len(self._outflow_faces))
        for m, (a, s) in enumerate(self._outflow_faces):
            if self.closed[a][s]:
                n = self.shape[a]
                sign = -1.0 if s == 0 else 1.0
                ub = vel[a][_index(a, 0 if s == 0 else n)]
                local[2 * m] = sign * float(np.sum(ub * self._area[a]))
                local[2 * m + 1] = float(np.sum(self._area[a]))
        glob = np.asarray(self.decomposition.allreduce_sum(local)) if local.size else local
        for (a, s), plane in self._new_normal.items():
            obj = self.face(a, s)
            n = self.shape[a]
            face_idx = 0 if s == 0 else n
            if isinstance(obj, ConvectiveOutflow):
                m = self._outflow_faces.index((a, s))
                speed = obj.speed if obj.speed is not None else max(glob[2 * m] / glob[2 * m + 1], 0.0)
                inner_idx = 1 if s == 0 else n - 1
                dist = self.local_grid.axes[a].cell_width[1 if s == 0 else n]
                ub, ui = vel[a][_index(a, face_idx)], vel[a][_index(a, inner_idx)]
                # explicit Euler of du/dt + U_c du/dn = 0 over the substep (upwind, outward n)
                plane[...] = ub - (dt_sub * speed / dist) * (ub - ui)
            else:
                plane[...] = self.boundary_velocity(a, a, s, t_new)
        if self.has_outflow:
            self._correct_outflow_flux(vel, mass_source_total)
        for (a, s), plane in self._new_normal.items():
            n = self.shape[a]
            np.subtract(plane, vel[a][_index(a, 0 if s == 0 else n)], out=self._delta[(a, a, s)])
            self._active_delta.add((a, a, s))
            obj = self.face(a, s)
            if isinstance(obj, Inflow):  # tangential offsets change with the prescribed velocity
                for c in range(3):
                    if c == a:
                        continue
                    d = self._delta[(c, a, s)]
                    d[...] = 2.0 * (self.boundary_velocity(c, a, s, t_new)
                                    - self.boundary_velocity(c, a, s, t_prev))
                    self._active_delta.add((c, a, s))

    def _correct_outflow_flux(self, vel, mass_source_total: float) -> None:
        local = np.zeros(2)
        for a in range(3):
            n = self.shape[a]
            for s in range(2):
                if not self.closed[a][s]:
                    continue
                sign = -1.0 if s == 0 else 1.0
                plane = self._new_normal.get((a, s))
                if plane is None:
                    plane = vel[a][_index(a, 0 if s == 0 else n)]
                local[0] += sign * float(np.sum(plane * self._area[a]))
                if isinstance(self.face(a, s), ConvectiveOutflow):
                    local[1] += float(np.sum(self._area[a]))
        net_out, outflow_area = np.asarray(self.decomposition.allreduce_sum(local))
        shift = (mass_source_total - net_out) / outflow_area
        for (a, s) in self._outflow_faces:
            if self.closed[a][s]:
                self._new_normal[(a, s)] += shift if s == 1 else -shift

    def net_outflow(self, u, v, w) -> float:
        """Global net volume flux out of the domain through the physical faces (for diagnostics)."""
        vel = (u, v, w)
        local = 0.0
        for a in range(3):
            n = self.shape[a]
            for s in range(2):
                if self.closed[a][s]:
                    sign = -1.0 if s == 0 else 1.0
                    local += sign * float(np.sum(vel[a][_index(a, 0 if s == 0 else n)] * self._area[a]))
        return float(self.decomposition.allreduce_sum(local))

    def has_boundary_increments(self, comp: int, axis: int) -> bool:
        """Whether :meth:`add_boundary_increments` would change anything for ``comp`` on the faces of
        ``axis`` in this substep (moving, inflow or outflow boundary data there)."""
        return (comp, axis, 0) in self._active_delta or (comp, axis, 1) in self._active_delta

    def add_boundary_increments(self, comp: int, axis: int, rhs: np.ndarray, coef_lo: float,
                                coef_hi: float) -> None:
        """rhs (increments of ``comp``) += coef * (change of boundary data) on the rows next to the
        physical faces of ``axis`` (delta-form fold of moving/inflow/outflow boundary values)."""
        n = self.shape[axis]
        # the other two axes: the unknown faces of comp along its own axis, interior cells otherwise
        lo_c, hi_c = self.unknown_range(comp)
        spans = [slice(lo_c, hi_c + 1) if b == comp else slice(1, self.shape[b] + 1)
                 for b in range(3) if b != axis]
        for s, coef in ((0, coef_lo), (1, coef_hi)):
            if (comp, axis, s) not in self._active_delta or coef == 0.0:
                continue
            if s == 0:
                row = 1
            else:
                row = n - 1 if comp == axis else n
            idx = list(spans)
            idx.insert(axis, row)
            rhs[tuple(idx)] += coef * self._delta[(comp, axis, s)][spans[0], spans[1]]

    def apply_boundary_faces(self, u, v, w) -> None:
        """Exchange the halos of the predicted velocity and write the normal boundary values at t_k
        (from :meth:`prepare_substep`) onto the physical faces, so that D u_hat is complete."""
        self.decomposition.exchange_halos(u, v, w)
        vel = (u, v, w)
        for (a, s), plane in self._new_normal.items():
            n = self.shape[a]
            vel[a][_index(a, 0 if s == 0 else n)] = plane
