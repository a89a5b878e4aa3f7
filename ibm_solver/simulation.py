"""The one run loop: ``Simulation(case, out_dir).run()`` runs every flow case, with or without bodies.

The solver comes from the seam :func:`ibm_solver.assembly.build_solver`.  The loop advances in time with

* a CFL-adaptive dt (``[time] cfl``; at most ``dt_max`` and the CFL limit of the prescribed boundary
  velocities, growing by at most 1.5x per step; the first step from the initial field at most
  ``cfl * min spacing / start speed``, the start speed covering inflow, moving walls and moving bodies:
  ``assembly.start_speed``), lowered where needed so that snapshot times and the end time are hit
  exactly; or a fixed ``[time] dt``;
* a time-series row every ``[output] every`` steps, field snapshots at the requested times, and
  checkpoints every N steps / every N wall seconds / at the end;
* guards after every step: a NaN or infinite value in the state, or the CFL number running away
  (above both 2 x the target and 1.7, the RK3 convective stability limit; with a fixed dt, above 3 sqrt(3),
  and a warning above 1.7), a dt collapsing below ``[time] dt_floor`` x the mean dt, max|div u - q| above
  ``[time] max_divergence`` or the kinetic energy above its bound (``[time] max_energy_factor``) stops the run with DivergenceError before any
  output of the bad state is written; the last good checkpoint stays as it was.

Observers (:mod:`ibm_solver.observers`) plug into the loop: the per-body force records (``forces.h5``)
of every case with [bodies], and for a flapping wing its period means, downwash plane and vortex
snapshots (:mod:`ibm_solver.flapping.observers`).  ``observers=`` adds more (diagnostics, tests).

``Simulation(case, out_dir, restart=True)`` continues from ``out_dir/checkpoint.h5``; the restarted
run reproduces an uninterrupted one bit for bit (same dt sequence, same arrays, same records).

Under ``mpiexec -n P`` (P > 1) and without an explicit ``decomposition`` the run is distributed
(:func:`ibm_solver.ns.parallel.make_decomposition`, process grid ``dims`` or the most balanced one); every
decision of the loop is collective and rank 0 writes every output (docs/parallel.md).
"""
from __future__ import annotations

import logging
import math
from pathlib import Path
import signal
import threading
import time

import numpy as np

from .assembly import build_solver
from .compile_timer import CompileTimer
from .errors import CaseError, DivergenceError, RunInterrupted
from .io.atomic import write_json_atomic, write_text_atomic
from .io.checkpoint import checkpoint_time, previous_path, read_checkpoint, restart_path, write_checkpoint
from .io.run_dir import check_run_dir, prepare_run_dir
from .ns.parallel import on_root
from .io.fields import FieldWriter
from .io.timeseries import TimeSeriesWriter
from .progress import Progress

logger = logging.getLogger(__name__)

CHECKPOINT_NAME = "checkpoint.h5"
CASE_COPY_NAME = "case.toml"      # the case file beside its outputs (compare, restart checks)
TIMESERIES_NAME = "timeseries.h5"
SUMMARY_NAME = "summary.json"
WALL_TOTAL_KEY = "wall_s_total"  # checkpoint run attribute: run-loop wall time of all segments so far [s]
CFL_FIXED_DT_LIMIT = 1.7
CFL_RUNAWAY_FACTOR = 2.0
DT_GROWTH_LIMIT = 1.5  # an adaptive dt grows by at most this factor per step
DT_FLOOR_AFTER_STEPS = 10   # the dt-floor guard applies once this segment has taken this many steps
# a fixed dt: the CFL (a sum over the three axes) above 3 x sqrt(3), where every axis's share would pass the
# RK3 convective limit sqrt(3), stops the run at once
CFL_FIXED_DT_CEILING = 3.0 * math.sqrt(3.0)


def boundary_convective_rate(grid, boundary_section) -> float:
    """max over faces of sum_b |V_b| / dx_b for the prescribed face velocities V (moving walls, inflow):
    dx along the face normal is the width of the adjacent cell, along the face the smallest width.
    The solver's CFL sees a boundary velocity only once the interior has picked it up; this bound keeps
    the first steps of an impulsive start (a lid, an inflow) within the CFL target too."""
    from .ns.boundary import face_name

    rate = 0.0
    for a, ax in enumerate(grid.axes):
        for s, face in enumerate((face_name(a, 0), face_name(a, 1))):
            velocity = boundary_section[face].get("velocity")
            if velocity is None:
                continue
            r = 0.0
            for b, bx in enumerate(grid.axes):
                if bx.n == 1 and bx.periodic:
                    continue
                width = bx.cell_width[1 if s == 0 else bx.n] if b == a else bx.min_spacing
                r += abs(velocity[b]) / width
            rate = max(rate, r)
    return rate


class Simulation:
    """One flow run described by ``case`` writing into ``out_dir``.

    ``observers``: more :class:`~ibm_solver.observers.Observer` objects, after the case's own (forces,
    flapping).  ``overwrite``: a fresh run into a directory holding another run deletes that run's
    outputs (without it the run is refused, :mod:`ibm_solver.io.run_dir`).  ``progress``: "auto", "bar", "line" or "none".  ``decomposition``, ``dims``, ``poisson``,
    ``body_transform``: passed to :func:`~ibm_solver.assembly.build_solver`.
    """

    def __init__(self, case, out_dir, *, restart: bool = False, decomposition=None, progress: str = "auto",
                 poisson=None, dims=None, observers=(), body_transform=None, overwrite: bool = False):
        if not case.is_flow_run:
            raise CaseError("grid", "this case has no [grid] section, so it is not a flow run "
                                    "(a model-only case runs with `ibm-solver qs`)")
        self.case = case
        self.time_cfg = case["time"]
        self.output_cfg = case["output"]
        self.out_dir = Path(out_dir)
        self.restart_from_path = restart_path(self.out_dir / CHECKPOINT_NAME) if restart else None
        t0 = checkpoint_time(self.restart_from_path) if restart else 0.0
        self.solver = solver = build_solver(case, decomposition=decomposition, dims=dims, t0=t0,
                                            initial=not restart, poisson=poisson, body_transform=body_transform)
        self.grid = solver.grid
        self.decomposition = solver.decomposition
        self.is_root = self.decomposition.is_root
        self.boundary_conditions = solver.boundary_conditions
        self.stepper = solver.stepper
        self.state = solver.state
        self.period = solver.period
        self.record_attrs = {"fingerprint": case.fingerprint, "case_name": case.name}
        on_root(self.decomposition, lambda: check_run_dir(self.out_dir, restart=restart, overwrite=overwrite))
        if restart:   # the checkpoint must be this case's before anything is written
            info = read_checkpoint(self.restart_from_path, self.decomposition, self.state, case.fingerprint)
        on_root(self.decomposition, lambda: prepare_run_dir(self.out_dir, restart=restart, overwrite=overwrite))
        if self.is_root:
            source = Path(case.source)
            if not restart and source.is_file():
                write_text_atomic(self.out_dir / CASE_COPY_NAME, source.read_text(encoding="utf-8-sig"))
        self.progress_mode = progress
        self.cfl_target = self.time_cfg["cfl"]
        self.dt_max = self.time_cfg["dt_max"] if self.time_cfg["dt_max"] is not None else math.inf
        rate = boundary_convective_rate(self.grid, case["boundary"])
        if rate > 0.0:
            self.dt_max = min(self.dt_max, self.cfl_target / rate)
        # the step taken while nothing moves: CFL of a unit velocity on the smallest cell
        self.dt_at_rest = min(self.dt_max, self.cfl_target * self.grid.min_spacing())
        # the first step from the initial field: the CFL limit of the prescribed speeds (inflow, walls, bodies),
        # which the initial field does not yet carry
        speed = solver.start_speed
        self.dt_first = self.cfl_target * self.grid.min_spacing() / speed if speed > 0.0 else math.inf
        self.dt_prev = 0.0
        self.last_cfl = 0.0
        self.last_max_divergence = None
        self._rate_cache: dict = {}   # {(step, t): convective rate} of the state after the last step
        self.wall_seconds = 0.0          # run-loop wall time of this process [s]
        self.steps_this_run = 0
        # run-loop wall time of the earlier segments up to the checkpoint restarted from [s]; None: unknown
        # (a checkpoint written before this was recorded). Work lost after a crash is not counted.
        self.wall_seconds_before = 0.0
        self._loop_start: float | None = None
        # schedule counters, saved in checkpoints
        self.run_counters = {"fields_count": 0, "fields_at_done": 0, "fields_every_done": 0,
                             "last_fields_step": -1}
        self.restarted_from = None
        if restart:
            self.dt_prev = info.dt_prev
            self.run_counters.update({k: int(v) for k, v in info.run.items() if k in self.run_counters})
            self.restarted_from = info.step
            before = info.run.get(WALL_TOTAL_KEY)
            self.wall_seconds_before = None if before is None else float(before)
            logger.info("restarting from %s at step %d, t = %.6g", self.restart_from_path, info.step, info.t)
        self.timeseries = TimeSeriesWriter(self.out_dir / TIMESERIES_NAME, restart_step=self.restarted_from,
                                           enabled=self.is_root, attrs=self.record_attrs)
        self.t_start = float(self.state.t)        # the time this segment of the run starts from
        volume = math.prod(ax.length for ax in self.grid.axes)
        speed = max(1.0, solver.start_speed)
        self.kinetic_energy_bound = self.time_cfg["max_energy_factor"] * max(
            0.5 * speed ** 2 * volume, float(self.stepper.kinetic_energy(self.state)))
        self.compile_timer = CompileTimer()   # numba compilation inside the run loop, left out of its timings
        self._stage_steps = 0                 # steps since the stage timers were last reset (after a compilation)
        self._warned_fixed_dt = False
        self.fields = FieldWriter(self.out_dir, self.decomposition, case.name,
                                  count=self.run_counters["fields_count"])
        self.observers = case_observers(solver, self.out_dir) + list(observers)
        for obs in self.observers:
            obs.on_start(self)

    # ------------------------------------------------------------------------------------ properties
    @property
    def checkpoint_path(self) -> Path:
        return self.out_dir / CHECKPOINT_NAME

    @property
    def cells(self) -> int:
        return self.grid.cells

    # ------------------------------------------------------------------------------------ schedules
    def time_tolerance(self, dt: float) -> float:
        """How close to a scheduled output time the state counts as reaching it."""
        return 1e-9 * max(dt, 1e-300) + 1e-12 * abs(self.state.t)

    def _next_field_time(self) -> float | None:
        """The next requested snapshot time after the ones already written."""
        candidates = []
        fields_at = self.output_cfg["fields_at"]
        done = self.run_counters["fields_at_done"]
        if done < len(fields_at):
            candidates.append(fields_at[done])
        every = self.output_cfg["fields_every"]
        if every is not None:
            candidates.append((self.run_counters["fields_every_done"] + 1) * every)
        return min(candidates) if candidates else None

    def _finished(self) -> bool:
        end_time, steps = self.time_cfg["end_time"], self.time_cfg["steps"]
        if steps is not None and self.state.step >= steps:
            return True
        if end_time is not None:
            tol = 1e-6 * (self.time_cfg["dt"] or self.dt_prev or self.dt_at_rest)
            return self.state.t >= end_time - tol
        return False

    def choose_dt(self) -> float:
        """The next time step: fixed, or CFL-adaptive (capped by dt_max) lowered to land on output times."""
        if not self.time_cfg["adaptive"]:
            return self.time_cfg["dt"]
        rate = self._rate_cache.get((self.state.step, self.state.t))
        if rate is None:
            rate = self.stepper.convective_rate(self.state)
        dt = min(math.inf if rate == 0.0 else self.cfl_target / rate, self.dt_max)
        if not (math.isfinite(dt) and dt > 0.0):
            dt = self.dt_at_rest
        if self.dt_prev > 0.0:
            dt = min(dt, DT_GROWTH_LIMIT * self.dt_prev)
        else:
            dt = min(dt, self.dt_first)
        t = self.state.t
        for target in (self._next_field_time(), self.time_cfg["end_time"]):
            if target is None or target <= t:
                continue
            remaining = target - t
            if remaining <= dt * (1.0 + 1e-12):
                dt = remaining
            elif remaining < 1.5 * dt:  # avoid a sliver step: two nearly equal steps instead
                dt = 0.5 * remaining
        return dt

    # ------------------------------------------------------------------------------------ outputs
    def record_row(self, dt: float, cfl: float, kinetic_energy: float, max_div: float | None = None) -> None:
        if max_div is None:
            max_div = self.stepper.max_divergence(self.state)
        self.last_max_divergence = max_div
        self.timeseries.append(t=self.state.t, step=self.state.step, dt=dt, cfl=cfl,
                               kinetic_energy=kinetic_energy, max_divergence=max_div)

    def _record_last_row(self) -> None:
        """The time-series row of the last step, when the ``every`` schedule skipped it."""
        if self.state.step % self.output_cfg["every"] != 0 and self.steps_this_run:
            self.record_row(self.dt_prev, self.last_cfl, self.stepper.kinetic_energy(self.state))

    def _write_fields_if_due(self) -> None:
        target = self._next_field_time()
        while target is not None and self.state.t >= target - self.time_tolerance(self.dt_prev):
            fields_at = self.output_cfg["fields_at"]
            done = self.run_counters["fields_at_done"]
            if done < len(fields_at) and fields_at[done] <= target:
                self.run_counters["fields_at_done"] = done + 1
            else:
                self.run_counters["fields_every_done"] += 1
            if self.run_counters["last_fields_step"] != self.state.step:
                self._write_fields()
            target = self._next_field_time()

    def _write_fields(self) -> None:
        self.fields.write(self.state)
        self.run_counters["fields_count"] = self.fields.count
        self.run_counters["last_fields_step"] = self.state.step

    def loop_wall_seconds(self) -> float:
        """Run-loop wall time of this process so far [s] (live while the loop runs)."""
        return self.wall_seconds if self._loop_start is None else time.perf_counter() - self._loop_start

    def wall_seconds_total(self) -> float | None:
        """Run-loop wall time summed over every segment that led to the current state [s] (None: unknown)."""
        if self.wall_seconds_before is None:
            return None
        return self.wall_seconds_before + self.loop_wall_seconds()

    def write_checkpoint(self) -> None:
        """The observers' state and records, then the flow checkpoint."""
        self.timeseries.flush()
        for obs in self.observers:
            obs.on_checkpoint(self)
        run = dict(self.run_counters)
        total = self.wall_seconds_total()
        if total is not None:
            run[WALL_TOTAL_KEY] = float(total)
        write_checkpoint(self.checkpoint_path, self.decomposition, self.state, self.dt_prev,
                         self.case.fingerprint, self.case.name, run)

    # ------------------------------------------------------------------------------------ guards
    def _warn_fixed_dt(self, cfl: float, dt: float) -> None:
        """Once per run: a fixed dt whose CFL passed the RK3 limit (the run goes on; the ceiling, the kinetic
        energy and NaN guards stop an instability)."""
        if not self._warned_fixed_dt and cfl > CFL_FIXED_DT_LIMIT:
            self._warned_fixed_dt = True
            logger.warning("CFL = %.3g with the fixed dt = %g passed %g at step %d (t = %.6g); a smaller dt or "
                           "[time] cfl keeps the convection within the RK3 limit", cfl, dt, CFL_FIXED_DT_LIMIT,
                           self.state.step, self.state.t)

    def _guard(self, dt: float, cfl: float, kinetic_energy: float, pressure_sum: float,
               max_div: float | None = None) -> None:
        """DivergenceError (summary status "diverged", no output of this state) when the state just
        reached fails a guard: NaN/inf, CFL runaway, an adaptive dt below ``dt_floor`` x the mean dt,
        max|div u - q| above ``max_divergence`` (when computed this step), the kinetic energy above its
        bound."""
        reason = None
        mean_dt = (self.state.t - self.t_start) / max(self.steps_this_run, 1)
        if not (math.isfinite(kinetic_energy) and math.isfinite(cfl)):
            reason = "the velocity field holds NaN or infinite values"
        elif not math.isfinite(pressure_sum):
            reason = "the pressure field holds NaN or infinite values"
        elif self.time_cfg["adaptive"] and cfl > max(CFL_RUNAWAY_FACTOR * self.cfl_target, CFL_FIXED_DT_LIMIT):
            reason = (f"CFL = {cfl:.3g} ran away above {CFL_RUNAWAY_FACTOR:g} x the target {self.cfl_target:g} "
                      f"and the stability limit {CFL_FIXED_DT_LIMIT:g}")
        elif not self.time_cfg["adaptive"] and cfl > CFL_FIXED_DT_CEILING:
            reason = (f"CFL = {cfl:.3g} with the fixed dt = {dt:g} exceeds {CFL_FIXED_DT_CEILING:g}, beyond which "
                      f"the explicit convection cannot be stable")
        elif (self.time_cfg["adaptive"] and self.steps_this_run >= DT_FLOOR_AFTER_STEPS
              and dt < self.time_cfg["dt_floor"] * mean_dt):
            reason = (f"dt = {dt:.3g} collapsed below time.dt_floor = {self.time_cfg['dt_floor']:g} x the mean "
                      f"dt {mean_dt:.3g} of this run")
        elif max_div is not None and not max_div <= self.time_cfg["max_divergence"]:
            reason = f"max|div u - q| = {max_div:.3g} exceeds time.max_divergence = {self.time_cfg['max_divergence']:g}"
        elif kinetic_energy > self.kinetic_energy_bound:
            reason = (f"kinetic energy {kinetic_energy:.4g} exceeds {self.kinetic_energy_bound:.4g} "
                      f"(time.max_energy_factor = {self.time_cfg['max_energy_factor']:g} x (1/2) V^2 x volume)")
        if reason is None:
            if not self.time_cfg["adaptive"]:
                self._warn_fixed_dt(cfl, dt)
            return
        kept = [p for p in (self.checkpoint_path, previous_path(self.checkpoint_path)) if p.exists()]
        kept = ", ".join(str(p) for p in kept) or None
        msg = (f"run diverged at step {self.state.step}, t = {self.state.t:.6g}: {reason}; "
               + (f"last good checkpoints kept: {kept}" if kept else "no checkpoint was written before"))
        logger.error("%s", msg)
        self.timeseries.close()
        self.write_summary("diverged", reason=reason)   # collective: every rank
        self._finish_observers("diverged")
        raise DivergenceError(msg)

    # ------------------------------------------------------------------------------------ loop
    def run(self) -> dict:
        """Advance to the end time / step count; returns the summary (also written to summary.json)."""
        out = self.output_cfg
        earlier = None     # a restart's earlier records: the ETA reads their time steps
        if self.restarted_from is not None and self.is_root:
            earlier = (self.timeseries.column("t"), self.timeseries.column("step"))
        progress = Progress(end_time=self.time_cfg["end_time"], max_steps=self.time_cfg["steps"],
                            start_t=self.state.t, start_step=self.state.step, period=self.period,
                            enabled=self.is_root, mode=self.progress_mode, line_every=out["progress_every"],
                            history=earlier)
        logger.info("case %s: %d x %d x %d = %d cells, Re = %g, %s", self.case.name, *self.grid.shape, self.cells,
                    self.case["flow"]["reynolds"],
                    f"CFL {self.cfl_target:g}" if self.time_cfg["adaptive"] else f"dt {self.time_cfg['dt']:g}")
        if self.restarted_from is None:
            self.boundary_conditions_at_start()
            self.record_row(0.0, 0.0, self.stepper.kinetic_energy(self.state))
            self._write_fields_if_due()
        self.stepper.reset_timers()
        last_checkpoint_wall = time.perf_counter()
        self._loop_start = time.perf_counter()
        compiled_before = 0.0
        self.compile_timer.__enter__()
        stop = StopRequest()
        try:
            stop.install()
            while not self._finished():
                wall0 = time.perf_counter()
                dt = self.choose_dt()
                step_before = self.state.step
                self.stepper.step(self.state, dt)
                if self.state.step == step_before:  # the stepper leaves t and step to the caller
                    self.state.step += 1
                    self.state.t += dt
                self.steps_this_run += 1
                checks = self.stepper.end_of_step(self.state)
                self._rate_cache = {(self.state.step, self.state.t): checks.convective_rate}  # for choose_dt
                cfl = dt * checks.convective_rate
                kinetic_energy = checks.kinetic_energy
                row_due = self.state.step % out["every"] == 0
                checkpoint_due = bool(
                    (out["checkpoint_every"] and self.state.step % out["checkpoint_every"] == 0)
                    or (out["checkpoint_wall_s"] and self._wall_due(time.perf_counter() - last_checkpoint_wall,
                                                                    out["checkpoint_wall_s"])))
                max_div = checks.max_divergence if row_due or checkpoint_due else None
                # nothing of a failing state is recorded
                self._guard(dt, cfl, kinetic_energy, checks.pressure_sum, max_div)
                for obs in self.observers:
                    obs.on_step(self, dt)
                self.dt_prev = dt
                self.last_cfl = cfl
                if row_due:
                    self.record_row(dt, cfl, kinetic_energy, max_div)
                self._write_fields_if_due()
                if checkpoint_due:
                    self.write_checkpoint()
                    last_checkpoint_wall = time.perf_counter()
                compiled = self.compile_timer.seconds
                if compiled > compiled_before:    # a step that compiled kernels: its stage times are not kept
                    self.stepper.reset_timers()
                    self._stage_steps = 0
                else:
                    self._stage_steps += 1
                progress.update(self.state.step, self.state.t, dt, cfl, self.last_max_divergence,
                                time.perf_counter() - wall0 - (compiled - compiled_before), excluded_seconds=compiled)
                compiled_before = compiled
                signum = self._agreed_signal(stop.signum)
                if signum:
                    progress.close()
                    self._stop_on_signal(signum)
        finally:
            self.compile_timer.__exit__(None, None, None)
            stop.restore()
            progress.close()
            self.wall_seconds = self.loop_wall_seconds()
            self._loop_start = None
        self._record_last_row()
        if out["fields_final"] and self.run_counters["last_fields_step"] != self.state.step:
            self._write_fields()
        if out["checkpoint_final"]:
            self.write_checkpoint()
        self.timeseries.close()
        self._finish_observers("completed")
        summary = self.write_summary("completed")
        ns = summary["ns_per_cell_step"]
        logger.info("done: %d steps in %.1f s (%s ns/cell/step without the compilation), t = %.6g, KE = %.6g, "
                    "max|div| = %.2e", self.steps_this_run, self.wall_seconds, "-" if ns is None else f"{ns:.1f}",
                    self.state.t, summary["kinetic_energy"], summary["max_divergence"])
        return summary

    def _agreed_signal(self, signum: int | None) -> int:
        """The stop signal any rank got (0: none); one small reduction per step under MPI."""
        local = 0 if signum is None else int(signum)
        if self.decomposition.size == 1:
            return local
        return int(self.decomposition.allreduce_max(float(local)))

    def _stop_on_signal(self, signum: int) -> None:
        """After a complete step: checkpoint, summary with status "interrupted", then RunInterrupted.  No
        off-schedule time-series row is added, so that the restarted run's records equal the uninterrupted
        run's."""
        self.write_checkpoint()
        self.timeseries.close()
        name = _signal_name(signum)
        self._finish_observers("interrupted")
        summary = self.write_summary("interrupted", reason=f"stopped by {name}")
        msg = (f"stopped by {name} at step {self.state.step}, t = {self.state.t:.6g}; checkpoint written to "
               f"{self.checkpoint_path}; continue with --restart")
        if self.is_root:   # the same on every rank
            logger.warning("%s", msg)
        raise RunInterrupted(msg, signum, summary)

    def _wall_due(self, elapsed: float, interval: float) -> bool:
        """Whether a wall-clock interval has passed, decided on the root so every rank agrees."""
        due = elapsed >= interval
        return bool(self.decomposition.bcast(due)) if self.decomposition.size > 1 else due

    def boundary_conditions_at_start(self) -> None:
        """Fill ghost cells and boundary faces of the initial state, when the solver offers it."""
        fill = getattr(self.boundary_conditions, "fill_velocity_halos", None)
        if fill is not None:
            fill(self.state, self.state.t)

    def _finish_observers(self, status: str) -> None:
        for obs in self.observers:
            obs.on_finish(self, status)

    def flush_records(self) -> None:
        """Write the buffered rows of every record file (time series, forces)."""
        self.timeseries.flush()
        for obs in self.observers:
            flush = getattr(obs, "flush", None)
            if flush is not None:
                flush()

    def write_summary(self, status: str, reason: str | None = None) -> dict:
        """summary.json (rank 0) with the observers' keys; returns it.  Collective."""
        summary = self.summary(status, reason)
        if self.is_root:
            write_json_atomic(self.out_dir / SUMMARY_NAME, summary)
        return summary

    def summary(self, status: str, reason: str | None = None) -> dict:
        """The run's summary.  ``ns_per_cell_step`` and the stage times leave out this segment's first
        numba compilation inside the loop (``compile_s``); the stage times are those of the steps after the
        last step that compiled."""
        steps, wall = self.steps_this_run, self.loop_wall_seconds()
        compile_s = self.compile_timer.seconds
        ns = (wall - compile_s) / (steps * self.cells) * 1e9 if steps else float("nan")
        timed = self._stage_steps
        stage_ns = {}
        for name, seconds in getattr(self.stepper, "stage_seconds", {}).items():
            stage_ns[name] = seconds / (timed * self.cells) * 1e9 if timed > 0 else float("nan")
        with np.errstate(all="ignore"):
            ke = float(self.stepper.kinetic_energy(self.state))
            div = float(self.stepper.max_divergence(self.state))
        out = {
            "status": status, "case_name": self.case.name, "case_source": self.case.source,
            "fingerprint": self.case.fingerprint, "grid_shape": list(self.grid.shape), "cells": self.cells,
            "steps": steps, "final_step": int(self.state.step), "restarted_from_step": self.restarted_from,
            "wall_s": wall, "wall_s_total": self.wall_seconds_total(), "final_t": float(self.state.t),
            "last_dt": self.dt_prev,
            "last_cfl": self.last_cfl, "kinetic_energy": ke, "max_divergence": div,
            "ns_per_cell_step": ns, "stage_ns_per_cell_step": stage_ns,
            "compile_s": compile_s,
        }
        if reason is not None:
            out["reason"] = reason
        for obs in self.observers:
            obs.summary(self, out)
        return _finite_or_none(out)


def case_observers(solver, out_dir) -> list:
    """The observers every run of this case has: forces.h5 for its bodies (a wing's columns for the
    flapping wing) and, for a flapping case, its period means, downwash plane and vortex snapshots."""
    from .observers.body_forces import BodyForcesObserver, RigidBodyColumns

    if not solver.bodies:
        return []
    span = solver.grid.z.length if solver.grid.is_2d else 1.0
    providers = {}
    wing_columns = None
    for spec in solver.case["bodies"]["body"]:
        if solver.flapping is not None and spec["name"] == solver.flapping.body_name:
            from .flapping.recorder import WingColumns
            wing_columns = providers[spec["name"]] = WingColumns(solver.flapping, spec["strips"])
        else:
            providers[spec["name"]] = RigidBodyColumns(spec["reference_velocity"], spec["reference_area"] * span,
                                                       spec["strips"])
    observers = [BodyForcesObserver(out_dir, providers)]
    if wing_columns is not None:
        from .flapping.observers import flapping_observers
        observers += flapping_observers(solver, out_dir, wing_columns)
    return observers


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class StopRequest:
    """SIGINT / SIGTERM handler for the run loop: the first signal asks the loop to stop after the current
    step (checkpoint, then :class:`RunInterrupted`); a second one interrupts at once (KeyboardInterrupt).
    Installed only in the main thread; :meth:`restore` puts the previous handlers back."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum: int | None = None
        self._previous: dict = {}

    def __call__(self, signum, frame) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        logger.warning("%s received: stopping after this step with a checkpoint (again to stop at once)",
                       _signal_name(signum))

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}


def _finite_or_none(obj):
    """JSON has no NaN: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    return obj
