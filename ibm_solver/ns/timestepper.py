"""RK3 / Crank-Nicolson fractional step with approximate factorization (docs/architecture.md, "Time step").

Substep k (t_{k-1} -> t_k = t_{k-1} + 2 alpha_k dt), for each velocity component on its own faces:

1. ``N^{k-1} = conv(u^{k-1})`` (divergence form), written over ``N^{k-2}`` (kept from the previous substep)
   face by face as step 2 reads it.
2. ``r = dt [-gamma_k N^{k-1} - zeta_k N^{k-2} - 2 alpha_k G p^{k-1} + (2 alpha_k / Re) L u^{k-1}]``.
3. body-forcing hook (may overwrite r and mark identity rows);
4. ``(1 - beta L_x)(1 - beta L_y)(1 - beta L_z) du = r``, beta = alpha_k dt / Re (three batched tridiagonal
   sweeps, in serial the y and z ones fused per x-slab; the last adds du to u in the same pass);
   ``u_hat = u^{k-1} + du``;
5. ``L phi = (D u_hat - q) / (2 alpha_k dt)`` (``G = 0`` on the physical faces);
6. ``u^k = u_hat - 2 alpha_k dt G phi``;
7. ``p^k = p^{k-1} + phi - (alpha_k dt / Re) L phi``.

All work arrays are allocated in ``__init__``; :meth:`TimeStepper.step` allocates none of field size.
The kernels take per-axis metrics (reciprocal spacings, interpolation weights: ``operators.axis_metrics``)
computed once here; each substep makes one fused pass for the explicit increments of all components, one
for the Poisson right-hand side and one for projection plus pressure update (docs/performance.md).
Grids below ``PARALLEL_MIN_CELLS`` cells are stepped on one numba thread: waking a thread pool for
kernels of a few microseconds costs more than it saves (milliseconds per call on a loaded machine).
"""
from __future__ import annotations

import logging
import math
import time
from typing import NamedTuple

import numba
import numpy as np

from . import operators as ops
from . import tridiagonal
from .blas_threads import SingleThreadedBLAS
from .body_hook import NoBodies
from .rk3 import RK3_COEFFICIENTS, SUBSTEPS

logger = logging.getLogger(__name__)


PARALLEL_MIN_CELLS = 131_072   # smaller grids: one numba thread (see the module docstring)


class EndOfStep(NamedTuple):
    """The checks of a state (:meth:`TimeStepper.end_of_step`), global over the ranks."""

    convective_rate: float    #: max over cells of |u|/dx + |v|/dy + |w|/dz (1/time)
    max_divergence: float     #: max over centres of |D u - q| (1/time)
    kinetic_energy: float     #: 0.5 sum of u^2 dV over the velocity control volumes
    pressure_sum: float       #: sum of p over the centres (finite iff every p is)


STAGES = ("convection", "viscous", "poisson", "projection", "boundary", "forcing")


class _NumbaThreads:
    """Context manager: numba kernels run on ``threads`` threads inside (None: unchanged) and OpenBLAS on
    one (its idle workers spin and take cores from the kernels: ``blas_threads``); the caller's thread
    counts are restored on exit (numba's setting is per calling thread)."""

    def __init__(self, threads: int | None):
        self.threads, self.saved = threads, None
        self.blas = SingleThreadedBLAS()

    def __enter__(self):
        self.blas.__enter__()
        if self.threads is not None:
            wanted = min(self.threads, numba.config.NUMBA_NUM_THREADS)
            current = numba.get_num_threads()
            if wanted != current:
                self.saved = current
                numba.set_num_threads(wanted)
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            numba.set_num_threads(self.saved)
            self.saved = None
        self.blas.__exit__(*exc)
        return False


def _second_difference_stencil(axis, normal: bool):
    """1D coefficients (c0, c1, c2) of d2/dx2 along ``axis`` for a face (``normal``) or centre variable:
    (L a)[i] = c0[i] a[i-1] + c1[i] a[i] + c2[i] a[i+1]."""
    dc, df = axis.cell_width, axis.face_spacing
    n = axis.n
    c0, c1, c2 = np.zeros(n + 2), np.zeros(n + 2), np.zeros(n + 2)
    i = np.arange(1, n + 1)
    if normal:
        c0[i] = 1.0 / (dc[i] * df[i])
        c2[i] = 1.0 / (dc[i + 1] * df[i])
    else:
        c0[i] = 1.0 / (df[i - 1] * dc[i])
        c2[i] = 1.0 / (df[i] * dc[i])
    c1[i] = -(c0[i] + c2[i])
    return c0, c1, c2


class _Sweep:
    """One implicit sweep (1 - beta L_axis) of one velocity component: folded stencil and coefficient rows."""

    def __init__(self, comp, axis, grid_axis, periodic, lo, hi, signs):
        self.comp, self.axis, self.periodic, self.lo, self.hi = comp, axis, periodic, lo, hi
        c0, c1, c2 = _second_difference_stencil(grid_axis, normal=(comp == axis))
        # coefficient on the boundary data next to each physical face (for the delta-form fold)
        self.boundary_lo = c0[lo]
        self.boundary_hi = c2[hi]
        if not periodic:
            sign_lo, sign_hi = signs
            if comp != axis:  # tangential: ghost = sign * interior (+ offset): fold sign into the diagonal
                c1[lo] += sign_lo * c0[lo]
                c1[hi] += sign_hi * c2[hi]
            c0[lo] = 0.0
            c2[hi] = 0.0
        self.c0, self.c1, self.c2 = c0, c1, c2
        self.lower, self.diag, self.upper = np.zeros_like(c0), np.zeros_like(c0), np.zeros_like(c0)

    def set_beta(self, beta: float) -> None:
        np.multiply(self.c0, -beta, out=self.lower)
        np.multiply(self.c1, -beta, out=self.diag)
        self.diag += 1.0
        np.multiply(self.c2, -beta, out=self.upper)


class TimeStepper:
    """Advances a :class:`~ibm_solver.ns.state.FlowState` by full RK3 steps.

    ``reynolds`` may be ``math.inf`` (inviscid: no viscous term, no implicit sweeps).  ``poisson``:
    an object with ``solve(rhs, out)`` (default :class:`ibm_solver.ns.poisson.DirectPoissonSolver`);
    ``forcing``: a :class:`ibm_solver.ns.body_hook.BodyForcing` (default: no bodies).  ``threads``: numba
    threads for :meth:`step` (default: one below ``PARALLEL_MIN_CELLS`` local cells, else numba's
    current setting); the caller's setting is restored after each step.
    """

    def __init__(self, decomposition, boundary_conditions, reynolds: float, poisson=None, forcing=None,
                 threads: int | None = None):
        reynolds = float(reynolds)
        if not reynolds > 0.0:
            raise ValueError(f"reynolds must be > 0 (or inf), got {reynolds}")
        self.decomposition = decomposition
        self.bc = boundary_conditions
        self.reynolds = reynolds
        self.inviscid = math.isinf(reynolds)
        self.grid = grid = decomposition.local_grid
        if threads is None and grid.cells < PARALLEL_MIN_CELLS:
            threads = 1
        if threads is not None and not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads must be an integer >= 1 or None, got {threads!r}")
        self.threads = threads
        if poisson is None:
            from .poisson import DirectPoissonSolver
            with self._thread_setting():   # the solver sizes its product pool from numba's threads
                poisson = DirectPoissonSolver(decomposition)
        self.poisson = poisson
        self.forcing = forcing if forcing is not None else NoBodies()
        self.coefficients = RK3_COEFFICIENTS

        self.spacing = tuple(np.ascontiguousarray(a) for ax in grid.axes
                             for a in (ax.cell_width, ax.face_spacing))  # dcx, dfx, dcy, dfy, dcz, dfz
        self.dc = (grid.x.cell_width, grid.y.cell_width, grid.z.cell_width)
        self.df = (grid.x.face_spacing, grid.y.face_spacing, grid.z.face_spacing)
        self.shape = grid.shape
        self.periodic = tuple(ax.periodic for ax in decomposition.grid.axes)
        self.closed = np.array(boundary_conditions.closed_flags, dtype=np.bool_)
        self.closed_tuple = tuple(bool(c) for c in self.closed)
        self.ranges = tuple(boundary_conditions.unknown_range(c) for c in range(3))
        # a 2D problem (one periodic cell in z): w stays 0 and nothing varies along z
        self.two_d = grid.z.n == 1 and self.periodic[2]
        self.components = (0, 1) if self.two_d else (0, 1, 2)
        self.metrics = ops.grid_metrics(grid, self.closed_tuple)   # (mx, my, mz)
        # unknown-face ranges passed to the fused kernels; an empty range (1, 0) skips w in 2D
        self.kernel_ranges = tuple(v for c in range(3)
                                   for v in (self.ranges[c] if c in self.components else (1, 0)))
        # sweep coefficients and row ranges in global indexing along the sweep axis (the decomposition
        # transposes split axes; in serial global = local)
        global_axes = decomposition.grid.axes
        self.sweeps = {c: [] for c in self.components}
        for c in self.components:
            for a in range(3):
                if global_axes[a].n == 1 and self.periodic[a]:
                    continue  # L along a single periodic cell is zero
                n_global = global_axes[a].n
                lo, hi = (1, n_global - 1 if a == c and not self.periodic[a] else n_global)
                signs = (0, 0) if self.periodic[a] else (boundary_conditions.ghost_sign(c, a, 0),
                                                         boundary_conditions.ghost_sign(c, a, 1))
                self.sweeps[c].append(_Sweep(c, a, global_axes[a], self.periodic[a], lo, hi, signs))

        shape = grid.array_shape
        #: N of each component at its faces (halo layout, velocity / time): N^{k-2} on entry to substep k,
        #: N^{k-1} after its convection stage (one set of arrays, updated in place)
        self.convection = [np.zeros(shape) for _ in range(3)]
        self.increment = [np.zeros(shape) for _ in range(3)]
        self.phi = np.zeros(shape)
        self.poisson_rhs = np.zeros(self.shape)
        self.q = np.zeros(self.shape)
        self._has_source = False   # set per substep from the forcing hook
        self.tridiagonal_work = tridiagonal.allocate_work(shape)
        self.stage_seconds = {name: 0.0 for name in STAGES}
        # control lengths of the faces this block owns for the kinetic energy (end_of_step)
        self._energy_weights = tuple(
            ops.owned_face_weights(self.spacing[2 * a], self.spacing[2 * a + 1], 0 if self.closed[2 * a] else 1,
                                   self.shape[a], bool(self.closed[2 * a]), bool(self.closed[2 * a + 1]))
            for a in range(3))
        self._end_of_step = np.zeros(4)

    # ------------------------------------------------------------------ public API
    def reset_timers(self) -> None:
        for name in self.stage_seconds:
            self.stage_seconds[name] = 0.0

    def _thread_setting(self):
        return _NumbaThreads(self.threads)

    def step(self, state, dt: float) -> None:
        """Advance ``state`` in place by one RK3 step of length ``dt`` (updates ``t`` and ``step``)."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive and finite, got {dt}")
        with self._thread_setting():
            self._step(state, dt)

    def _step(self, state, dt: float) -> None:
        timers = self.stage_seconds
        clock = time.perf_counter
        t0 = clock()
        self.bc.fill_velocity_halos(state, state.t)
        self.decomposition.exchange_halos(state.p)
        timers["boundary"] += clock() - t0
        t_start, t_prev = state.t, state.t
        elapsed = 0.0
        for sub in SUBSTEPS:
            elapsed += sub.two_alpha * dt
            t_k = t_start + (elapsed if sub.k < len(SUBSTEPS) - 1 else dt)
            self._substep(state, sub, dt, t_prev, t_k)
            state.t = t_k
            t_prev = t_k
        state.step += 1

    def _substep(self, state, sub, dt, t_prev, t_k) -> None:
        timers = self.stage_seconds
        clock = time.perf_counter
        k, gamma, zeta, alpha, two_alpha = sub
        dt_sub = two_alpha * dt
        vel = state.velocity
        u, v, w, p = state.u, state.v, state.w, state.p
        mx, my, mz = self.metrics
        ulo, uhi, vlo, vhi, wlo, whi = self.kernel_ranges

        t0 = clock()
        self.forcing.begin_substep(k, t_k, dt, state, self.convection)
        t1 = clock()
        timers["forcing"] += t1 - t0

        # 1-2. explicit convection, pressure gradient and viscous term
        two_alpha_over_re = 0.0 if self.inviscid else two_alpha / self.reynolds
        conv, inc = self.convection, self.increment
        if self.two_d:
            ops.explicit_increments_plane(u, v, w, p, mx, my, mz, conv[0], conv[1], inc[0], inc[1],
                                          ulo, uhi, vlo, vhi, dt, gamma, zeta, two_alpha, two_alpha_over_re)
        else:
            ops.explicit_increments(u, v, w, p, mx, my, mz, conv[0], conv[1], conv[2],
                                    inc[0], inc[1], inc[2], ulo, uhi, vlo, vhi, wlo, whi,
                                    dt, gamma, zeta, two_alpha, two_alpha_over_re)
        t2 = clock()
        timers["convection"] += t2 - t1

        # 3. body forcing and mass source
        masks = [None, None, None]
        for c in self.components:
            masks[c] = self.forcing.force_component(c, self.increment[c], vel[c])
        q_total = 0.0
        self._has_source = bool(getattr(self.forcing, "has_mass_source", True))
        if self._has_source:  # NoBodies: q stays zero; the hook keeps q (it clears what it set before)
            q_total = float(self.decomposition.allreduce_sum(float(self.forcing.mass_source(self.q))))
        t3 = clock()
        timers["forcing"] += t3 - t2

        self.bc.prepare_substep(u, v, w, t_prev, t_k, dt_sub, q_total)
        t4 = clock()
        timers["boundary"] += t4 - t3

        # 4. implicit viscous sweeps (approximate factorization), then u_hat = u + du
        beta = 0.0 if self.inviscid else alpha * dt / self.reynolds
        for c in self.components:
            inc = self.increment[c]
            mask = masks[c]
            sweeps = self.sweeps[c] if beta != 0.0 else ()
            if mask is not None and sweeps and self.ranges[c][1] < self.shape[c]:
                # the sweeps' lines cross the upper boundary face of c (index n): keep du = 0 there
                # whatever the hook wrote, since the last sweep adds du to the velocity on every line
                inc[(slice(None),) * c + (self.shape[c],)] = 0.0
            # the y and z sweeps run in one pass per x-slab (decomposition.solve_y_then_z), unless boundary
            # data on the z faces must be folded in between them
            fuse_yz = (len(sweeps) >= 2 and sweeps[-2].axis == 1 and sweeps[-1].axis == 2
                       and not self.bc.has_boundary_increments(c, 2))
            separate = sweeps[:-2] if fuse_yz else sweeps
            for n, sw in enumerate(separate):
                sw.set_beta(beta)
                if not sw.periodic:
                    self.bc.add_boundary_increments(c, sw.axis, inc, beta * sw.boundary_lo,
                                                    beta * sw.boundary_hi)
                # the last sweep adds du to the velocity in the same pass (u_hat = u + du); its lines
                # also cover the component's boundary faces, where du is 0
                last = not fuse_yz and n == len(separate) - 1
                self.decomposition.solve_tridiagonal(sw.axis, sw.lower, sw.diag, sw.upper, inc, sw.lo, sw.hi,
                                                     sw.periodic, fixed=mask, work=self.tridiagonal_work,
                                                     add_to=vel[c] if last else None)
            if fuse_yz:
                sy, sz = sweeps[-2:]
                sy.set_beta(beta)
                sz.set_beta(beta)
                if not sy.periodic:
                    self.bc.add_boundary_increments(c, 1, inc, beta * sy.boundary_lo, beta * sy.boundary_hi)
                self.decomposition.solve_y_then_z((sy.lower, sy.diag, sy.upper, sy.lo, sy.hi, sy.periodic),
                                                  (sz.lower, sz.diag, sz.upper, sz.lo, sz.hi, sz.periodic), inc,
                                                  fixed=mask, work=self.tridiagonal_work, add_to=vel[c])
            if not sweeps:
                box = [(1, self.shape[a]) for a in range(3)]
                box[c] = self.ranges[c]
                ops.add_increment(vel[c], inc, box[0][0], box[0][1], box[1][0], box[1][1], box[2][0],
                                  box[2][1])
        t5 = clock()
        timers["viscous"] += t5 - t4
        self.bc.apply_boundary_faces(u, v, w)
        t6 = clock()
        timers["boundary"] += t6 - t5

        # 5. Poisson equation for phi
        rhs = self.poisson_rhs
        ops.poisson_rhs_at_centres(u, v, w, self.q, mx, my, mz, 1.0 / dt_sub, self._has_source, rhs)
        self.poisson.solve(rhs, self.phi)
        self.decomposition.exchange_halos(self.phi)
        t7 = clock()
        timers["poisson"] += t7 - t6

        # 6-7. projection and pressure update
        p_coef = 0.0 if self.inviscid else alpha * dt / self.reynolds
        if self.two_d:
            ops.project_and_update_pressure_plane(u, v, p, self.phi, mx, my, mz, ulo, uhi, vlo, vhi, dt_sub, p_coef,
                                                  True)
        else:
            ops.project_and_update_pressure(u, v, w, p, self.phi, mx, my, mz, ulo, uhi, vlo, vhi, wlo, whi,
                                            dt_sub, p_coef, True)
        self.decomposition.exchange_halos(p)
        t8 = clock()
        timers["projection"] += t8 - t7

        self.bc.fill_velocity_halos(state, t_k)
        t9 = clock()
        timers["boundary"] += t9 - t8

        self.forcing.end_substep(k, state, self.convection)
        timers["forcing"] += clock() - t9

    # ------------------------------------------------------------------ diagnostics
    def convective_rate(self, state) -> float:
        """Global max over cells of |u|/dx + |v|/dy + |w|/dz."""
        dcx, dcy, dcz = self.dc
        local = ops.max_convective_rate(state.u, state.v, state.w, dcx, dcy, dcz)
        return float(self.decomposition.allreduce_max(local))

    def cfl(self, state, dt: float) -> float:
        """Global CFL number dt * max(|u|/dx + |v|/dy + |w|/dz)."""
        return dt * self.convective_rate(state)

    def dt_for_cfl(self, state, cfl_max: float) -> float:
        """The time step giving CFL = cfl_max for the current velocity (inf for a fluid at rest)."""
        rate = self.convective_rate(state)
        return math.inf if rate == 0.0 else cfl_max / rate

    def max_divergence(self, state) -> float:
        """Global max |D u - q| over the interior centres (q: the last mass source, zero without bodies)."""
        dcx, dcy, dcz = self.dc
        local = ops.max_abs_divergence_minus_source(state.u, state.v, state.w, self.q, dcx, dcy, dcz)
        return float(self.decomposition.allreduce_max(local))

    def end_of_step(self, state) -> EndOfStep:
        """The run loop's checks of ``state`` in one pass over the block: the global max convective rate
        (as :meth:`convective_rate`), max |D u - q| (as :meth:`max_divergence`), the kinetic energy (as
        :meth:`kinetic_energy`) and the sum of the pressure over the interior (finite iff every p is)."""
        dcx, dcy, dcz = self.dc
        ops.end_of_step_sums(state.u, state.v, state.w, state.p, self.q, dcx, dcy, dcz, *self._energy_weights,
                             self._end_of_step)
        local = self._end_of_step
        rate, divergence = self.decomposition.allreduce_max(
            np.array([local[ops.END_OF_STEP_RATE], local[ops.END_OF_STEP_DIVERGENCE]]))
        energy, pressure = self.decomposition.allreduce_sum(
            np.array([local[ops.END_OF_STEP_ENERGY], local[ops.END_OF_STEP_PRESSURE]]))
        return EndOfStep(float(rate), float(divergence), float(energy), float(pressure))

    def kinetic_energy(self, state) -> float:
        """0.5 * sum of u^2 dV over the velocity control volumes of the domain (global)."""
        return self.end_of_step(state).kinetic_energy
