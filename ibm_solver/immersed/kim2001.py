"""The Kim, Kim & Choi (2001) discrete forcing with mass source, as a ``forcing.BodyForcing``.

Per substep (t_k): every body is moved to t_k and its body and forcing points are found for each
component (:mod:`.forcing_points`; reused when the pose and velocity have not changed).  The hook
then sets the explicit increment at those points to ``target - u_prev`` (identity rows in the
implicit sweeps), records f = (target - u_prev - explicit increment) / dt, adds the mass source
q (:mod:`.kernels`) and accumulates the Lee et al. (2011) force integrals (:mod:`..forces`).

Fresh points (body -> fluid as a body moves): because every body point, deep or forcing, is set
to its target each substep, a point that leaves the body carries the target of the previous
substep (close to the local body velocity), which is a consistent fluid value; it then evolves as
an ordinary fluid point.  No special treatment.
Dead points (fluid -> body): they are forced at once.  Their jump from the fluid value to the
target enters f and du/dt together, so the control-volume force is consistent; this jump is the
"temporal velocity discontinuity" that Lee et al. (2011) identify as one source of spurious force
oscillations (it shrinks with the grid spacing).  The counts of both kinds are kept in
``fresh_points`` and ``dead_points`` for diagnostics.
"""
from __future__ import annotations

import logging

import numpy as np

from ..errors import CaseError
from .control_volume import ControlVolumeForces
from .forcing_points import BAND, MAX_FRACTION, classify_component
from .regularized import RegularizedPlate
from .shapes import KIND_MEMBRANE, KIND_SHEET
from ..ns.rk3 import SUBSTEPS
from .kernels import (apply_targets, clear_cells, clear_mask, collect_first_cells, collect_source_cells,
                      count_missing, cut_cell_totals, face_pressure_gradient, linear_in_position, mark_cut_cells,
                      scatter_mass_source, scatter_mass_source_in_cut, shift_and_clear_cut_cells, values_at)

logger = logging.getLogger(__name__)


class Kim2001Forcing:
    """Bodies acting on the flow through the time stepper's hook (``forcing.BodyForcing``).

    decomposition   the run's Decomposition (serial or MPI: points are classified per block, the
                    mass source is completed across block faces, the force integrals are allreduced)
    bodies          list of :class:`~.body.Body`
    band            body points: level <= band * local spacing (see forcing_points)
    max_fraction    cap on the surface fraction s along a grid line (see forcing_points)
    """

    has_mass_source = True

    def __init__(self, decomposition, bodies, band: float = BAND, max_fraction: float = MAX_FRACTION,
                 t0: float = 0.0):
        if not (0.0 < max_fraction < 1.0):
            raise CaseError("bodies.max_fraction", f"got {max_fraction!r}; allowed: (0, 1)")
        self.decomposition = decomposition
        self.grid = decomposition.local_grid
        self._blocks = _BlockMap(decomposition)
        self.bodies = list(bodies)
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise CaseError("bodies", f"body names must be unique, got {names}")
        if not (0.0 <= band < 1.0):
            raise CaseError("bodies.band", f"got {band!r}; allowed: [0, 1)")
        self.band = float(band)
        self.max_fraction = float(max_fraction)
        shape = self.grid.array_shape
        self._mask = [np.zeros(shape, np.bool_) for _ in range(3)]
        self._masked = [[] for _ in range(3)]  # flat index arrays currently set in each mask
        self.points = [[None] * 3 for _ in self.bodies]   # ComponentPoints per body, component
        self.target = [[None] * 3 for _ in self.bodies]
        self.forcing = [[None] * 3 for _ in self.bodies]
        self.u_before = [[None] * 3 for _ in self.bodies]
        #: N^{k-2} at each component's points (begin_substep; None where zeta_k = 0)
        self.conv_before = [[None] * 3 for _ in self.bodies]
        self._key = [None] * len(self.bodies)
        self._pose = [None] * len(self.bodies)
        self._motion = [None] * len(self.bodies)          # (v0, omega) at the substep's time
        self.forces = ControlVolumeForces(self.bodies, reduce=decomposition.allreduce_sum)
        self._sheet = [b.shape.kind == KIND_SHEET for b in self.bodies]
        # zero-thickness plates forced through markers (:mod:`.regularized`); None for the other bodies
        self._plates = [RegularizedPlate(self.grid, b.shape) if b.shape.kind == KIND_MEMBRANE else None
                        for b in self.bodies]
        self._marker_force = [[None] * 3 for _ in self.bodies]
        self._cut = None      # cut-cell flags of a sheet (interior layout), cleared after each use
        self._source_mark = None   # flags of the cells listed by _source_cells (cleared after each use)
        self._sources = None  # (cells, count): the cells the last mass_source may have set (serial)
        self.cut_cells = 0    # number of cells the last sheet cut (diagnostics)
        for body, sheet, plate in zip(self.bodies, self._sheet, self._plates):
            if sheet and self._blocks.any_split:
                raise CaseError(f"bodies.{body.name}.plate_model",
                                "a 'sheet' plate runs on one MPI rank; use plate_model = 'slab' under mpiexec")
            if plate is not None and self._blocks.any_split:
                raise CaseError(f"bodies.{body.name}", "a plate forced through markers runs on one MPI rank")
        self.fresh_points = 0
        self.dead_points = 0
        self._k = 0
        self._dt = 1.0
        self._t_k = t0
        self._forced = [False, False, False]
        for body in self.bodies:   # the thickness and the domain position are checked by assembly.check_bodies
            body_state = body.state(t0)
            lo, hi = body.inertial_bounds(body_state[0], body_state[1])
            logger.info("body %s: bounding box %s .. %s", body.name, np.round(lo, 4), np.round(hi, 4))
        self.update(t0)

    # -- geometry ---------------------------------------------------------------------------
    def update(self, t: float, state=None) -> None:
        """Move every body to time t and refresh its points (skipped when nothing changed)."""
        fresh = dead = 0
        for ib, body in enumerate(self.bodies):
            R, x0, v0, om = body.state(t)
            key = np.concatenate([R.ravel(), x0, v0, om])
            self._pose[ib] = (R, x0)
            self._motion[ib] = (v0, om)
            if self._key[ib] is not None and np.array_equal(key, self._key[ib]):
                continue
            self._key[ib] = key
            if self._plates[ib] is not None:
                self._plates[ib].update((R, x0, v0, om))
                continue
            for c in range(3):
                old = self.points[ib][c]
                new = self._blocks.classify(c, body, t, self.band, self.max_fraction, (R, x0, v0, om))
                if old is not None:
                    fresh += _missing(old.flat, new.flat)
                    dead += _missing(new.flat, old.flat)
                self.points[ib][c] = new
                self.target[ib][c] = new.const.copy()
                self.forcing[ib][c] = np.zeros(new.size)
                self.u_before[ib][c] = np.zeros(new.size)
        self.fresh_points, self.dead_points = fresh, dead

    # -- BodyForcing hook ------------------------------------------------------------------
    def begin_substep(self, k: int, t_k: float, dt: float, state, convection=None) -> None:
        self._k, self._dt, self._t_k = k, dt, t_k
        self._forced = [False, False, False]
        self.update(t_k)
        keep_convection = convection is not None and SUBSTEPS[k].zeta != 0.0
        if state is not None:
            vel = state.velocity
            for ib in range(len(self.bodies)):
                if self._plates[ib] is not None:
                    continue
                for c in range(3):
                    pts = self.points[ib][c]
                    self.u_before[ib][c] = vel[c].reshape(-1)[pts.flat]
                    self.conv_before[ib][c] = (_gather(convection, c, pts, self.grid.array_shape)
                                               if keep_convection else None)

    def force_component(self, comp: int, increment: np.ndarray, u_prev: np.ndarray):
        mask = self._mask[comp]
        mflat = mask.reshape(-1)
        for flat in self._masked[comp]:
            clear_mask(flat, mflat)
        self._masked[comp] = []
        self._forced[comp] = True
        inc = increment.reshape(-1)
        up = u_prev.reshape(-1)
        if not increment.flags.c_contiguous:
            raise ValueError("increment must be a C-contiguous array")
        for ib in range(len(self.bodies)):
            if self._plates[ib] is not None:
                self._marker_force[ib][comp] = self._plates[ib].force(comp, up, inc, self._dt)
                continue
            pts = self.points[ib][comp]
            apply_targets(pts.flat, pts.const, pts.nbr, pts.coef, up, inc, mflat, 1.0 / self._dt,
                          self.target[ib][comp], self.forcing[ib][comp])
            self._masked[comp].append(pts.flat)
        return mask

    def mass_source(self, q: np.ndarray) -> float:
        """Set q (interior layout, cell centres, 1/time) to the bodies' mass source at t_k and return
        its local sum of q dV.  On entry q holds the source this hook set in the previous substep (or
        zeros): only the cells listed then (:meth:`_source_cells`) are cleared, so no pass over the
        whole field is made."""
        if self._sources is None:
            q.fill(0.0)
        else:
            clear_cells(*self._sources, q)
        self._add_mass_source(q)
        cells, count = self._source_cells(q.shape)
        self._sources = (cells, count)
        return float(cut_cell_totals(cells, count, q, *(ax.cell_width for ax in self.grid.axes))[0])

    def _source_cells(self, shape) -> tuple[np.ndarray, int]:
        """(flat interior indices, count) of every cell that a forcing point of this substep may give
        a source: both cells along each forced component's axis of every point, and on a split block
        the first layer of cells along each split forced axis (:meth:`_Blocks.add_halo_faces`)."""
        if self._source_mark is None:
            self._source_mark = np.zeros(shape, np.bool_)
        blocks = self._blocks
        halo_layers = [c for c in range(3) if blocks.split[c] and self._forced[c]]
        capacity = 2 * sum(self.points[ib][c].size for ib in range(len(self.bodies)) if self._plates[ib] is None
                           for c in range(3) if self._forced[c])
        capacity += sum(int(np.prod(shape)) // shape[c] for c in halo_layers)
        cells = np.empty(capacity, np.int64)
        count = 0
        for ib in range(len(self.bodies)):
            if self._plates[ib] is not None:
                continue
            for c in range(3):
                if self._forced[c]:
                    ax = self.grid.axes[c]
                    count = collect_source_cells(c, self.points[ib][c].ijk, ax.n, ax.periodic and not blocks.split[c],
                                                 self._source_mark, cells, count)
        for c in halo_layers:
            count = collect_first_cells(c, self._source_mark, cells, count)
        clear_cells(cells, count, self._source_mark)
        return cells, count

    def _add_mass_source(self, q: np.ndarray) -> None:
        """q += every body's source (Kim et al. 2001; a sheet's in the cells it cuts)."""
        blocks = self._blocks
        for ib in range(len(self.bodies)):
            if self._plates[ib] is not None:
                continue
            if self._sheet[ib]:
                self._sheet_mass_source(ib, q)
                continue
            for c in range(3):
                if not self._forced[c]:
                    continue
                pts = self.points[ib][c]
                ax = self.grid.axes[c]
                # along an axis split over ranks the cell above the block's last face belongs to the
                # next block: it gets that contribution through blocks.add_halo_faces below
                periodic = ax.periodic and not blocks.split[c]
                scatter_mass_source(c, pts.ijk, pts.forcing, self.target[ib][c], pts.body_velocity,
                                    ax.cell_width, ax.n, periodic, q)
        if blocks.any_split:
            blocks.add_halo_faces(self, q)

    def _sheet_mass_source(self, ib: int, q: np.ndarray) -> None:
        """The source of a sheet's forcing faces in the cells it cuts, with its sum removed over them
        (:mod:`.sheet_points`).  q is the sheet's alone in its cut cells only if no other body's
        source lands there; the sum removed is that of q over the cut cells, whatever its origin."""
        if self._cut is None:
            self._cut = np.zeros(q.shape, np.bool_)
        cut = self._cut
        capacity = 2 * sum(self.points[ib][c].size for c in range(3))
        cells = np.empty(capacity, np.int64)
        count = 0
        for c in range(3):
            if self._forced[c]:
                count = mark_cut_cells(c, self.points[ib][c].ijk, self.points[ib][c].cell_cut, cut, cells, count)
        before = cut_cell_totals(cells, count, q, *(ax.cell_width for ax in self.grid.axes))[0]
        for c in range(3):
            if self._forced[c]:
                pts = self.points[ib][c]
                scatter_mass_source_in_cut(c, pts.ijk, pts.forcing, self.target[ib][c], pts.body_velocity,
                                           self.grid.axes[c].cell_width, cut, q)
        qv, vol = cut_cell_totals(cells, count, q, *(ax.cell_width for ax in self.grid.axes))
        total = self.decomposition.allreduce_sum(np.array([qv - before, vol]))
        shift = total[0] / total[1] if total[1] > 0.0 else 0.0
        shift_and_clear_cut_cells(cells, count, shift, q, cut)
        self.cut_cells = count

    def end_substep(self, k: int, state, convection) -> None:
        vel = state.velocity
        for ib in range(len(self.bodies)):
            for c in range(3):
                if not self._forced[c]:
                    continue
                if self._plates[ib] is not None:
                    markers, f = self._marker_force[ib][c]
                    zero = np.zeros(markers.size)
                    self.forces.add(k, ib, markers, f, zero, zero, zero, None, self._dt, self._pose[ib])
                    continue
                pts = self.points[ib][c]
                u_after = vel[c].reshape(-1)[pts.flat]
                n_now = _gather(convection, c, pts, self.grid.array_shape)
                self.forces.add(k, ib, pts, self.forcing[ib][c], self.u_before[ib][c], u_after,
                                n_now, self.conv_before[ib][c], self._dt, self._pose[ib],
                                self.sheet_pressure_terms(ib, c, k, state.p) if self._sheet[ib] else None)
        if k == self.forces.n_substeps - 1:
            # the stepper advances state.t and state.step after this call: record the step's end
            self.forces.finish_step(self._t_k, state.step + 1)

    def sheet_pressure_terms(self, ib: int, c: int, k: int, p: np.ndarray):
        """(g_p, n, V . n) of sheet ``ib``'s points of component c at the end of substep k, for
        ControlVolumeForces.add: g_p = -2 alpha_k G_c p^k per point (p at the cell centres, halo layout),
        the sheet's normal (body x) and the rigid velocity's normal part at each point."""
        pts = self.points[ib][c]
        gp = -SUBSTEPS[k].two_alpha * face_pressure_gradient(p, c, pts.ijk, self.grid.axes[c].face_spacing)
        R, x0 = self._pose[ib]
        v0, om = self._motion[ib]
        normal = R[:, 0]
        # V . n = v0 . n + (omega x (x - x0)) . n = v0 . n + (x - x0) . (n x omega)
        n_cross_om = np.array([normal[1] * om[2] - normal[2] * om[1], normal[2] * om[0] - normal[0] * om[2],
                               normal[0] * om[1] - normal[1] * om[0]])   # n x omega (np.cross costs more)
        v_normal = linear_in_position(pts.xyz, x0, n_cross_om, float(v0 @ normal))
        return gp, normal, v_normal

    # -- diagnostics -------------------------------------------------------------------------
    def body_points(self, ib: int, comp: int):
        return self.points[ib][comp]


def _missing(a: np.ndarray, b: np.ndarray) -> int:
    """How many of the point indices ``a`` are not in ``b`` (both without repeats)."""
    n = count_missing(a, b)
    return int(n) if n >= 0 else int(np.setdiff1d(a, b, assume_unique=True).size)


class _BlockMap:
    """The rank's block of the global grid, for the forcing points (serial: the identity).

    Points are classified on the *global* grid, limited to the faces/centres this block owns
    (global array indices ``offset + 1 .. offset + n_local``, the unknowns only), so each point's
    classification is the serial one; indices are then made local (``local = global - offset``).
    Neighbours of owned points lie at most one index outside the block: in its halo, which the
    time stepper fills before the hook reads it.

    Mass source across a block boundary: the face ``n_local`` of a block is the lower face of the
    next block's first cell.  Each rank writes (target - V) of its forcing points into a face array
    of the component, the halos are exchanged, and the value arriving on the halo face 0 is added to
    cell 1 (:meth:`add_halo_faces`)."""

    def __init__(self, decomposition):
        self.decomposition = decomposition
        self.global_grid = decomposition.grid
        self.local_grid = decomposition.local_grid
        self.offsets = np.array(decomposition.offsets, np.int64)
        self.local_shape = tuple(decomposition.local_shape)
        self.split = tuple(n != g for n, g in zip(self.local_shape, self.global_grid.shape))
        self.any_split = any(self.split)
        self._face_values = None
        self._written = [[] for _ in range(3)]

    def classify(self, comp, body, t, band, max_fraction, pose_velocity):
        if not self.any_split:
            return classify_component(self.local_grid, comp, body, t, band, max_fraction, pose_velocity)
        limits = []
        for a, (off, n) in enumerate(zip(self.offsets, self.local_shape)):
            ax = self.global_grid.axes[a]
            last_unknown = ax.n - 1 if (a == comp and not ax.periodic) else ax.n
            limits.append((int(off) + 1, min(int(off) + n, last_unknown)))
        pts = classify_component(self.global_grid, comp, body, t, band, max_fraction, pose_velocity,
                                 index_limits=limits)
        return self._to_local(pts)

    def _to_local(self, pts):
        gdims = np.array(self.global_grid.array_shape, np.int64)
        ldims = np.array(self.local_grid.array_shape, np.int64)

        def local_flat(flat):
            i = flat // (gdims[1] * gdims[2]) - self.offsets[0]
            j = (flat // gdims[2]) % gdims[1] - self.offsets[1]
            k = flat % gdims[2] - self.offsets[2]
            return (i * ldims[1] + j) * ldims[2] + k

        ijk = pts.ijk - self.offsets[None, :]
        flat = (ijk[:, 0] * ldims[1] + ijk[:, 1]) * ldims[2] + ijk[:, 2]
        nbr = np.where(pts.coef != 0.0, local_flat(pts.nbr), flat[:, None])
        return type(pts)(pts.comp, flat, ijk, pts.xyz, pts.volume, pts.inside, pts.forcing, pts.const,
                         nbr, pts.coef, pts.body_velocity, pts.cell_cut)

    def add_halo_faces(self, forcing, q):
        """q += the mass-source contribution of the forcing points on the lower neighbours' last faces."""
        if self._face_values is None:
            self._face_values = [np.zeros(self.local_grid.array_shape) for _ in range(3)]
        values = self._face_values
        for c in range(3):
            flat_values = values[c].reshape(-1)
            for flat in self._written[c]:
                flat_values[flat] = 0.0
            self._written[c] = []
            if not (self.split[c] and forcing._forced[c]):
                continue
            for ib in range(len(forcing.bodies)):
                if forcing._sheet[ib]:
                    continue
                pts = forcing.points[ib][c]
                sel = pts.forcing
                flat = pts.flat[sel]
                flat_values[flat] += forcing.target[ib][c][sel] - pts.body_velocity[sel]
                self._written[c].append(flat)
        active = [c for c in range(3) if self.split[c] and forcing._forced[c]]   # the same on every rank
        self.decomposition.exchange_halos(*(values[c] for c in active))
        for c in active:
            lower_face = [slice(1, -1)] * 3
            lower_face[c] = 0
            first_cells = [slice(None)] * 3
            first_cells[c] = 0
            q[tuple(first_cells)] -= values[c][tuple(lower_face)] / self.local_grid.axes[c].cell_width[1]


def _gather(conv, comp: int, pts, halo_shape) -> np.ndarray:
    """Values of the convection term of component ``comp`` at the points (zeros if None).
    ``conv`` is a tuple/list of three arrays (or None); each is in halo layout (``halo_shape``)
    or in interior layout (offset by the halo)."""
    if conv is None or conv[comp] is None:
        return np.zeros(pts.size)
    arr = conv[comp]
    return values_at(arr, pts.ijk, 0 if arr.shape == tuple(halo_shape) else 1)
