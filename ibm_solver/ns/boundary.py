"""Boundary conditions on the six domain faces; the only code that writes ghost cells and boundary faces.

Faces are named in :data:`FACES` (``face_name(axis, side)``: ``side`` 0 low, 1 high).  On a face normal
to axis ``a`` of the staggered grid:

* the **normal** component (u on an x-face) has its boundary value stored *on* the domain face
  (array index 0 on the low side, ``n`` on the high side); the ghost face ``n + 1`` on the high side
  is filled by linear extrapolation (no interior stencil reads it);
* each **tangential** component lives at cell centres along ``a``; its ghost (index 0 or ``n + 1``)
  is ``ghost = sign * interior + offset``: ``sign = -1, offset = 2 U_b`` puts the value ``U_b`` on the
  face (no-slip wall, moving lid, inflow), ``sign = +1, offset = 0`` a zero normal gradient
  (symmetry, convective outflow).

Kinds (:class:`FaceCondition` subclasses; :data:`KINDS` maps the case-file name to the class, and the
case-file keys of a kind are its constructor arguments):

``Wall(velocity)``            no-slip; ``velocity`` is the wall velocity (tangential: its normal component is 0).
``Symmetry()``                zero normal velocity, zero normal gradient of the tangential components.
``Periodic()``                both faces of an axis; the wrap is ``decomposition.exchange_halos``.
``Inflow(velocity)``          prescribed velocity: a 3-tuple or a callable ``f(t, a, b) -> (u, v, w)`` of
                              time and the two coordinates along the other axes, in axis order
                              (``(t, y, z)`` on an x-face), broadcasting over numpy arrays.
``ConvectiveOutflow(speed)``  ``du_n/dt + U_c du_n/dn = 0`` for the normal component (``U_c = speed``, default
                              the current mean outward speed over the face), zero normal gradient for the
                              tangential ones, and a global flux correction so that the net outflow
                              through all faces equals the total mass source.

Each kind owns its behaviour on one face: :meth:`~FaceCondition.fill_ghosts` (ghosts and the normal
boundary value at time t), :meth:`~FaceCondition.face_velocity` (the velocity it prescribes on the face)
and :meth:`~FaceCondition.advance` (the normal boundary value at the end of a substep).
:class:`BoundaryConditions` holds one kind per face and applies them on the local block.  The parameters
are validated once, by the case file (:func:`ibm_solver.casefile.flow.check_boundary`).

For the projection every non-periodic face is a prescribed-normal-velocity face: the time stepper
calls :meth:`BoundaryConditions.prepare_substep` (new boundary values at ``t_k``, outflow advanced),
folds :meth:`~BoundaryConditions.ghost_sign` and :meth:`~BoundaryConditions.add_boundary_increments`
into its tridiagonal sweeps, calls :meth:`~BoundaryConditions.apply_boundary_faces` before the
divergence, and :meth:`~BoundaryConditions.fill_velocity_halos` after the projection.
"""
from __future__ import annotations

from dataclasses import dataclass
import logging
from typing import Callable, ClassVar, Mapping

import numpy as np

from ..errors import CaseError

logger = logging.getLogger(__name__)

FACES = ("x_low", "x_high", "y_low", "y_high", "z_low", "z_high")


def face_name(axis: int, side: int) -> str:
    """Name of face ``side`` (0 low, 1 high) of ``axis`` (0 x, 1 y, 2 z), e.g. ``face_name(1, 1) == "y_high"``."""
    return FACES[2 * axis + side]


def _index(axis: int, index) -> tuple:
    idx = [slice(None)] * 3
    idx[axis] = index
    return tuple(idx)


class Face:
    """Where the boundary values and ghosts of one physical face lie in the local block's arrays.

    ``axis`` (0 x, 1 y, 2 z), ``side`` (0 low, 1 high), ``outward`` (-1.0 low, +1.0 high: the outward
    normal along ``axis``).  Index tuples select a plane normal to ``axis`` of a field array of shape
    ``local_grid.array_shape``:

    ``boundary``      the domain face, where the normal component's boundary value lives (0 low, n high)
    ``inner_normal``  the first interior normal-velocity face (1 low, n - 1 high)
    ``ghost``         the ghost cells of the tangential components (0 low, n + 1 high)
    ``inner``         the first interior cell centres (1 low, n high)
    ``beyond``        the ghost face n + 1 past the high face (normal component); None on the low side

    ``normal_distance``: width of the cell next to the face along ``axis``; ``area``: areas of the
    plane's interior cells (halo entries 0), shape of the plane (case units).
    """

    def __init__(self, local_grid, axis: int, side: int):
        n = local_grid.shape[axis]
        self.axis, self.side = axis, side
        self.name = face_name(axis, side)
        self.outward = -1.0 if side == 0 else 1.0
        self.boundary = _index(axis, 0 if side == 0 else n)
        self.inner_normal = _index(axis, 1 if side == 0 else n - 1)
        self.ghost = _index(axis, 0 if side == 0 else n + 1)
        self.inner = _index(axis, 1 if side == 0 else n)
        self.beyond = None if side == 0 else _index(axis, n + 1)
        self.normal_distance = local_grid.axes[axis].cell_width[1 if side == 0 else n]
        others = [local_grid.axes[b] for b in range(3) if b != axis]
        wa, wb = others[0].cell_width.copy(), others[1].cell_width.copy()
        wa[0] = wa[-1] = 0.0
        wb[0] = wb[-1] = 0.0
        self.area = wa[:, None] * wb[None, :]
        self.plane_shape = self.area.shape
        self._local_grid = local_grid
        self._points: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def points(self, comp: int) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates (a, b) along the two other axes, in axis order, of velocity component ``comp``'s
        points on this face plane (faces along ``comp``'s own axis, centres otherwise); plane arrays."""
        if comp not in self._points:
            coords = [ax.faces if b == comp else ax.centres
                      for b, ax in enumerate(self._local_grid.axes) if b != self.axis]
            self._points[comp] = tuple(np.meshgrid(coords[0], coords[1], indexing="ij"))
        return self._points[comp]

    def extrapolate_beyond(self, f: np.ndarray) -> None:
        """Ghost face past the high face of the normal component ``f``: linear extrapolation."""
        if self.beyond is not None:
            np.subtract(2.0 * f[self.boundary], f[self.inner_normal], out=f[self.beyond])


class FaceCondition:
    """The boundary condition of one face: what it writes into the ghosts and onto the face.

    Class attributes: ``kind`` (the case-file name), ``periodic`` (the face wraps to the opposite one;
    its ghosts come from the halo exchange), ``prescribes_velocity`` (the tangential ghosts put
    :meth:`face_velocity` on the face; otherwise they give a zero normal gradient), ``outflow`` (the
    normal velocity follows :meth:`advance` and takes up the global flux correction).  ``steady``: the
    boundary data do not change in time (no new values per substep).
    """

    kind: ClassVar[str]
    periodic: ClassVar[bool] = False
    prescribes_velocity: ClassVar[bool] = False
    outflow: ClassVar[bool] = False
    steady = True

    def face_velocity(self, face: Face, comp: int, t: float):
        """Velocity component ``comp`` prescribed on ``face`` at time t: a scalar or a plane on
        ``face.points(comp)``.  A face that prescribes no motion holds 0 (its normal velocity)."""
        return 0.0

    def fill_ghosts(self, face: Face, vel, t: float) -> None:
        """Write, for time t, the normal component's boundary value (and its ghost face past a high face)
        and the tangential components' ghosts of ``vel = (u, v, w)`` on ``face``."""
        for c in range(3):
            if c == face.axis:
                self.fill_normal(face, vel[c], t)
            else:
                self.fill_tangential(face, vel[c], c, t)

    def fill_normal(self, face: Face, f: np.ndarray, t: float) -> None:
        """Normal component ``f``: the face value :meth:`face_velocity`, then the ghost face beyond."""
        f[face.boundary] = self.face_velocity(face, face.axis, t)
        face.extrapolate_beyond(f)

    def fill_tangential(self, face: Face, f: np.ndarray, comp: int, t: float) -> None:
        """Tangential component ``f``: zero normal gradient, ghost = first interior value."""
        f[face.ghost] = f[face.inner]

    def advance(self, face: Face, vel, t_new: float, dt_sub: float, mean_outward_speed,
                out: np.ndarray) -> None:
        """Write the normal velocity on ``face`` at the end of a substep (time ``t_new``, length
        ``dt_sub``) into the plane ``out``.  ``vel``: (u, v, w) at the substep's start;
        ``mean_outward_speed``: area-weighted mean outward normal velocity over the whole face (all
        ranks) for an outflow face, None otherwise.  Called on faces that are not ``steady``."""
        out[...] = self.face_velocity(face, face.axis, t_new)


class _PrescribedVelocity(FaceCondition):
    """A face whose velocity is given: the tangential ghosts put :meth:`face_velocity` on the face."""

    prescribes_velocity = True

    def fill_tangential(self, face: Face, f: np.ndarray, comp: int, t: float) -> None:
        """Tangential component ``f``: ghost = 2 U_b - interior, so that the face average is U_b."""
        g = f[face.ghost]
        np.negative(f[face.inner], out=g)
        ub = self.face_velocity(face, comp, t)
        if np.ndim(ub) or ub != 0.0:
            g += 2.0 * ub


@dataclass(frozen=True)
class Wall(_PrescribedVelocity):
    """No-slip wall moving tangentially with ``velocity`` (u, v, w)."""

    velocity: tuple = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "wall"

    def __post_init__(self):
        object.__setattr__(self, "velocity", tuple(float(c) for c in self.velocity))

    def face_velocity(self, face: Face, comp: int, t: float):
        return self.velocity[comp]


@dataclass(frozen=True)
class Symmetry(FaceCondition):
    """Zero normal velocity and zero normal gradient of the tangential velocity."""

    kind: ClassVar[str] = "symmetry"


@dataclass(frozen=True)
class Periodic(FaceCondition):
    """Periodic axis (both faces); ghosts come from ``decomposition.exchange_halos``."""

    kind: ClassVar[str] = "periodic"
    periodic: ClassVar[bool] = True

    def fill_ghosts(self, face: Face, vel, t: float) -> None:
        """Nothing to write: the halo exchange wraps the opposite face's values."""


@dataclass(frozen=True)
class Inflow(_PrescribedVelocity):
    """Prescribed velocity: a constant (u, v, w) or a callable f(t, a, b) -> (u, v, w)."""

    velocity: tuple | Callable = (1.0, 0.0, 0.0)
    kind: ClassVar[str] = "inflow"

    def __post_init__(self):
        if not callable(self.velocity):
            object.__setattr__(self, "velocity", tuple(float(c) for c in self.velocity))

    @property
    def steady(self) -> bool:
        return not callable(self.velocity)

    def face_velocity(self, face: Face, comp: int, t: float):
        if not callable(self.velocity):
            return self.velocity[comp]
        a, b = face.points(comp)
        return np.broadcast_to(np.asarray(self.velocity(t, a, b)[comp], dtype=np.float64), a.shape)


@dataclass(frozen=True)
class ConvectiveOutflow(FaceCondition):
    """du/dt + U_c du/dn = 0 on the normal component; U_c = ``speed`` or the mean outward speed."""

    speed: float | None = None
    kind: ClassVar[str] = "convective_outflow"
    outflow: ClassVar[bool] = True
    steady = False

    def __post_init__(self):
        if self.speed is not None:
            object.__setattr__(self, "speed", float(self.speed))

    def fill_normal(self, face: Face, f: np.ndarray, t: float) -> None:
        """The normal velocity on the face is part of the state (set by :meth:`advance`); only the
        ghost face beyond is written."""
        face.extrapolate_beyond(f)

    def advance(self, face: Face, vel, t_new: float, dt_sub: float, mean_outward_speed,
                out: np.ndarray) -> None:
        """Explicit Euler of du/dt + U_c du/dn = 0 over the substep (upwind, outward n); U_c is
        ``speed``, or the mean outward speed (at least 0)."""
        speed = self.speed if self.speed is not None else max(mean_outward_speed, 0.0)
        f = vel[face.axis]
        ub, ui = f[face.boundary], f[face.inner_normal]
        out[...] = ub - (dt_sub * speed / face.normal_distance) * (ub - ui)


KINDS: dict[str, type[FaceCondition]] = {
    cls.kind: cls for cls in (Wall, Symmetry, Periodic, Inflow, ConvectiveOutflow)}


class BoundaryConditions:
    """The boundary condition of every domain face, applied on the local block of ``decomposition``.

    ``faces`` maps face names (:data:`FACES`) to :class:`FaceCondition` objects; faces of a periodic
    grid axis may be omitted (they are :class:`Periodic`).  A missing face of a non-periodic axis
    raises :class:`CaseError` (key ``boundary.<face>``).  The combination of kinds is the one a
    validated [boundary] section describes (:meth:`from_section`).
    """

    def __init__(self, decomposition, faces: Mapping[str, FaceCondition]):
        self.decomposition = decomposition
        grid = decomposition.local_grid
        self.local_grid = grid
        self.shape = grid.shape
        self.faces: dict[str, FaceCondition] = {}
        for a, ax in enumerate(decomposition.grid.axes):
            for s in range(2):
                name = face_name(a, s)
                condition = faces.get(name)
                if condition is None:
                    if not ax.periodic:
                        raise CaseError(f"boundary.{name}", "missing; allowed: " + ", ".join(
                            k for k, cls in KINDS.items() if not cls.periodic))
                    condition = Periodic()
                self.faces[name] = condition
        # closed[a][s]: this block holds the physical (non-periodic) face s (0 low, 1 high) of axis a
        self.closed = tuple(
            (not ax.periodic and bool(decomposition.touches_low[a]),
             not ax.periodic and bool(decomposition.touches_high[a]))
            for a, ax in enumerate(decomposition.grid.axes))
        # the physical faces held by this block, in FACES order
        self._held = {(a, s): Face(grid, a, s) for a in range(3) for s in range(2) if self.closed[a][s]}
        # outflow faces of the whole domain (the same list on every rank, for the reductions)
        self._outflow_faces = [(a, s) for a in range(3) for s in range(2) if self.face(a, s).outflow]
        self.has_outflow = bool(self._outflow_faces)
        # per held face whose data change in time: the normal boundary value at t_k, and the changes
        # of every component's boundary data over the substep (planes of the face)
        self._new_normal: dict[tuple[int, int], np.ndarray] = {}
        self._delta: dict[tuple[int, int, int], np.ndarray] = {}
        self._active_delta: set = set()
        for (a, s), face in self._held.items():
            if not self.face(a, s).steady:
                self._new_normal[(a, s)] = np.zeros(face.plane_shape)
                for c in range(3):
                    self._delta[(c, a, s)] = np.zeros(face.plane_shape)

    @classmethod
    def from_section(cls, decomposition, boundary_section: Mapping[str, Mapping]) -> "BoundaryConditions":
        """The conditions of a validated [boundary] section (:func:`ibm_solver.casefile.flow.check_boundary`):
        ``{face: {"kind": name, parameter: value, ...}}``, the parameters being the kind's arguments."""
        faces = {}
        for name, spec in boundary_section.items():
            params = {k: v for k, v in spec.items() if k != "kind"}
            faces[name] = KINDS[spec["kind"]](**params)
        return cls(decomposition, faces)

    # ------------------------------------------------------------------ queries
    def face(self, axis: int, side: int) -> FaceCondition:
        """The condition object on face ``side`` (0 low, 1 high) of ``axis``."""
        return self.faces[face_name(axis, side)]

    def unknown_range(self, comp: int) -> tuple[int, int]:
        """Inclusive index range of the unknown faces of velocity component ``comp`` along its axis."""
        n = self.shape[comp]
        return 1, (n - 1 if self.closed[comp][1] else n)

    def ghost_sign(self, comp: int, axis: int, side: int) -> int:
        """Tangential-ghost relation sign on a physical face (-1 Dirichlet, +1 Neumann); 0 for the
        normal component (its boundary value sits on the face and is not an unknown)."""
        if comp == axis:
            return 0
        return -1 if self.face(axis, side).prescribes_velocity else 1

    @property
    def closed_flags(self) -> tuple[bool, bool, bool, bool, bool, bool]:
        """(x_lo, x_hi, y_lo, y_hi, z_lo, z_hi): physical faces held by this block (G phi = 0 there)."""
        return tuple(f for pair in self.closed for f in pair)

    # ------------------------------------------------------------------ ghosts and boundary faces
    def fill_velocity_halos(self, state, t: float) -> None:
        """Fill every ghost layer and boundary face of u, v, w for time t (exchange, then physical faces)."""
        self.fill_halos(state.u, state.v, state.w, t)

    apply = fill_velocity_halos

    def fill_halos(self, u, v, w, t: float) -> None:
        """Halo exchange of u, v, w (periodic wrap, neighbouring blocks), then each held physical face
        writes its ghosts and normal boundary values for time t."""
        self.decomposition.exchange_halos(u, v, w)
        vel = (u, v, w)
        for (a, s), face in self._held.items():
            self.face(a, s).fill_ghosts(face, vel, t)

    # ------------------------------------------------------------------ substep hooks
    def prepare_substep(self, u, v, w, t_prev: float, t_new: float, dt_sub: float,
                        mass_source_total: float = 0.0) -> None:
        """Compute the boundary values at ``t_new`` (before the predictor overwrites anything).

        Advances the time-dependent faces over ``dt_sub`` from the values at ``t_prev``, applies the
        global flux correction of the outflow faces (net outflow = ``mass_source_total``), and records
        the changes of the boundary data that the delta-form sweeps fold in.  Every rank must call it.
        """
        vel = (u, v, w)
        self._active_delta.clear()
        # area-weighted mean outward speed per outflow face, from the state at t_prev (global reduction)
        local = np.zeros(2 * len(self._outflow_faces))
        for m, key in enumerate(self._outflow_faces):
            face = self._held.get(key)
            if face is not None:
                local[2 * m] = face.outward * float(np.sum(vel[face.axis][face.boundary] * face.area))
                local[2 * m + 1] = float(np.sum(face.area))
        glob = np.asarray(self.decomposition.allreduce_sum(local)) if local.size else local
        for key, plane in self._new_normal.items():
            condition = self.face(*key)
            mean = None
            if condition.outflow:
                m = self._outflow_faces.index(key)
                mean = glob[2 * m] / glob[2 * m + 1]
            condition.advance(self._held[key], vel, t_new, dt_sub, mean, plane)
        if self.has_outflow:
            self._correct_outflow_flux(vel, mass_source_total)
        for (a, s), plane in self._new_normal.items():
            face, condition = self._held[(a, s)], self.face(a, s)
            np.subtract(plane, vel[a][face.boundary], out=self._delta[(a, a, s)])
            self._active_delta.add((a, a, s))
            if condition.prescribes_velocity:  # tangential offsets change with the prescribed velocity
                for c in range(3):
                    if c == a:
                        continue
                    d = self._delta[(c, a, s)]
                    d[...] = 2.0 * (condition.face_velocity(face, c, t_new)
                                    - condition.face_velocity(face, c, t_prev))
                    self._active_delta.add((c, a, s))

    def _correct_outflow_flux(self, vel, mass_source_total: float) -> None:
        """Shift the new normal velocity of every outflow face uniformly so that the net outflow through
        all physical faces (new values where they change, the state elsewhere) is ``mass_source_total``."""
        local = np.zeros(2)
        for key, face in self._held.items():
            plane = self._new_normal.get(key)
            if plane is None:
                plane = vel[face.axis][face.boundary]
            local[0] += face.outward * float(np.sum(plane * face.area))
            if self.face(*key).outflow:
                local[1] += float(np.sum(face.area))
        net_out, outflow_area = np.asarray(self.decomposition.allreduce_sum(local))
        shift = (mass_source_total - net_out) / outflow_area
        for key in self._outflow_faces:
            if key in self._held:
                self._new_normal[key] += self._held[key].outward * shift

    def net_outflow(self, u, v, w) -> float:
        """Global net volume flux out of the domain through the physical faces (for diagnostics)."""
        vel = (u, v, w)
        local = 0.0
        for face in self._held.values():
            local += face.outward * float(np.sum(vel[face.axis][face.boundary] * face.area))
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
            vel[a][self._held[(a, s)].boundary] = plane
