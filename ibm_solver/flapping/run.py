"""``FlappingRun(case, out_dir).run()``: the flapping-wing CFD run behind ``ibm-solver run CASE.toml``.

Wires the wing body into the generic run loop (:class:`~ibm_solver.simulation.Simulation`) through
``forcing=`` (a Kim2001Forcing built from the [bodies] section with the non-dimensional shared Wing and
Kinematics, :mod:`.setup`) and ``step_hooks``, and adds to the run directory:

* ``forces.h5``: per-step forces, torque, power, coefficients and strips (:mod:`.recorder`);
* ``downwash.h5``: per period, the time mean of the vertical velocity v on the y face nearest
  Y = ``DOWNWASH_PLANE_Y`` (just below the wing's swept envelope), over the whole X-Z plane, for the
  comparison of the CFD downwash with the model's w(z) (spec Fig. 7.1c);
* ``vortex_NNNN.h5`` + ``vortex.xdmf``: Q criterion and pressure at the [output] fields_at times;
* ``summary.json``: the run loop's summary plus ``periods`` (one entry per completed period, keys
  index, C_L, C_D, C_FY, C_P_aero, F_Y_pair_mN, P_aero_pair_mW, eta_aero) and the reference scales;
  rewritten at each completed period while the run goes on (``status = "running"``).

Restart (``restart=True``): the flow state comes from ``checkpoint.h5``; the forcing is rebuilt at the
checkpoint time (its points are recomputed every substep anyway, so nothing else carries over);
``forces.h5`` drops rows after the checkpoint step; the downwash accumulator is saved next to each
checkpoint (``flapping_state.h5``) and read back.  The restarted run reproduces the uninterrupted one.
"""
from __future__ import annotations

import logging
from pathlib import Path

import h5py
import numpy as np

from ..casefile.bodies import build_forcing
from ..casefile.flow import build_grid
from ..errors import CaseError, RunInterrupted
from ..io.atomic import atomic_output, write_json_atomic, write_text_atomic
from ..ns.parallel import make_decomposition
from ..simulation import SUMMARY_NAME, Simulation
from .recorder import FORCES_NAME, ForceRecorder
from .setup import check_envelope, flapping_setup
from .vortex import VortexWriter

logger = logging.getLogger(__name__)

DOWNWASH_NAME = "downwash.h5"
STATE_NAME = "flapping_state.h5"
DOWNWASH_PLANE_Y = -1.25   # c_mean; the best-fit wing sweeps Y >= -1.17


def pair_values(setup, c_fy: float, c_p: float) -> dict:
    """Dimensional values for the pair of wings and eta_aero from one wing's mean coefficients."""
    sc = setup.scales
    return {"F_Y_pair_mN": 2.0 * c_fy * sc.force_unit * 1e3, "P_aero_pair_mW": 2.0 * c_p * sc.power_unit * 1e3,
            "eta_aero": sc.efficiency(c_fy, c_p)}


def period_entries(setup, means: list[dict]) -> list[dict]:
    """summary.json ``periods`` entries from ForceRecorder/recorder.period_means output."""
    out = []
    for m in means:
        e = {"index": m["index"], "C_L": m["C_L"], "C_D": m["C_D"], "C_FY": m["C_FY"], "C_P_aero": m["C_P"]}
        e.update(pair_values(setup, m["C_FY"], m["C_P"]))
        out.append(e)
    return out


class DownwashPlane:
    """Time integral of v on one y-face plane (interior x, z cells), closed into a mean every period.

    ``decomposition``: under MPI the plane is assembled on every rank each step (the blocks holding
    the face contribute their part, allreduced), so every rank holds the whole accumulator."""

    def __init__(self, grid, period: float, y_plane: float = DOWNWASH_PLANE_Y, decomposition=None):
        self.decomposition = decomposition if decomposition is not None and decomposition.size > 1 else None
        fy = grid.y.nodes
        self.j = int(np.argmin(np.abs(fy - y_plane)))  # face index j: v[:, j, :] lives at faces[j]
        self.y = float(fy[self.j])
        self.period = period
        self.x = grid.x.centres[1:-1].copy()
        self.z = grid.z.centres[1:-1].copy()
        self.acc = np.zeros((grid.x.n, grid.z.n))
        self.acc_time = 0.0
        self.index = 0          # period being accumulated (0-based)
        self.means: list[np.ndarray] = []
        self.coverage: list[float] = []

    def add(self, state, dt: float) -> None:
        t_end = state.t
        boundary = (self.index + 1) * self.period
        plane = self._plane(state)
        if t_end <= boundary + 1e-9 * self.period:
            self.acc += dt * plane
            self.acc_time += dt
            if t_end >= boundary - 1e-9 * self.period:   # the step ends on the period end
                self._close()
        else:  # the step straddles the period end: split by time fraction
            before = max(boundary - (t_end - dt), 0.0)
            self.acc += before * plane
            self.acc_time += before
            self._close()
            self.acc += (dt - before) * plane
            self.acc_time += dt - before

    def _plane(self, state) -> np.ndarray:
        """v on the plane's face, interior (x, z) cells, global."""
        dec = self.decomposition
        if dec is None:
            return state.v[1:-1, self.j, 1:-1]
        plane = np.zeros_like(self.acc)
        j = self.j - dec.offsets[1]
        if 1 <= j <= dec.local_shape[1] or (j == 0 and dec.touches_low[1]):
            z0, nz = dec.offsets[2], dec.local_shape[2]
            plane[:, z0:z0 + nz] = state.v[1:-1, j, 1:-1]
        return dec.allreduce_sum(plane)

    def _close(self) -> None:
        self.means.append(self.acc / max(self.acc_time, 1e-300))
        self.coverage.append(self.acc_time / self.period)
        self.acc = np.zeros_like(self.acc)
        self.acc_time = 0.0
        self.index += 1

    def write(self, path) -> None:
        with atomic_output(path) as tmp:
            with h5py.File(tmp, "w") as f:
                f.attrs["y_plane"] = self.y
                f.attrs["description"] = ("per period: time mean of v (vertical velocity, U) on the y face "
                                          "y_plane; array [i, k] at (x centres, z centres)")
                f["x"] = self.x
                f["z"] = self.z
                for n, (m, c) in enumerate(zip(self.means, self.coverage)):
                    ds = f.create_dataset(f"period_{n + 1:02d}", data=m)
                    ds.attrs["coverage"] = c

    def save_state(self, f) -> None:
        g = f.create_group("downwash")
        g["acc"] = self.acc
        g.attrs["acc_time"] = self.acc_time
        g.attrs["index"] = self.index
        g["coverage"] = np.asarray(self.coverage, float)
        g["means"] = np.asarray(self.means).reshape(len(self.means), *self.acc.shape)

    def load_state(self, f) -> None:
        g = f["downwash"]
        self.acc = g["acc"][...]
        self.acc_time = float(g.attrs["acc_time"])
        self.index = int(g.attrs["index"])
        self.coverage = list(g["coverage"][...])
        self.means = list(g["means"][...])


def checkpoint_time(path: Path) -> float:
    try:
        with h5py.File(path, "r") as f:
            return float(f.attrs["t"])
    except (OSError, KeyError):
        raise CaseError("restart", f"no readable checkpoint at {path}") from None


class FlappingRun:
    """One flapping-wing run (see module doc).  ``simulation`` is the underlying run loop."""

    def __init__(self, case, out_dir, *, restart: bool = False, progress: str = "auto", dims=None):
        self.case = case
        self.out_dir = Path(out_dir)
        self.setup = setup = flapping_setup(case)
        self.envelope = check_envelope(setup, case["grid"])
        time_cfg = case["time"]
        period_cfg = time_cfg.get("period")
        if period_cfg is not None and abs(period_cfg / setup.period - 1.0) > 1e-3:
            raise CaseError("time.period", f"got {period_cfg:g}; the kinematics give T = {setup.period:.6g} "
                                           f"c_mean/U (allowed: within 0.1% of it, or leave it out)")
        grid = build_grid(case["grid"])
        decomposition = make_decomposition(grid, dims)   # MPIDecomposition under mpiexec -n P > 1
        self.is_root = decomposition.is_root
        self.out_dir.mkdir(parents=True, exist_ok=True)
        t0 = checkpoint_time(self.out_dir / "checkpoint.h5") if restart else 0.0
        source = Path(case.source)
        if not restart and source.is_file() and self.is_root:  # the case beside its outputs, for compare
            write_text_atomic(self.out_dir / "case.toml", source.read_text(encoding="utf-8"))
        self.forcing = build_forcing(decomposition, case["bodies"], wing=setup.wing_cfd,
                                     kinematics=setup.kinematics_cfd, t0=t0)
        body_cfg = next(b for b in case["bodies"]["body"] if b["name"] == setup.body_name)
        self.n_strips = body_cfg["strips"]
        wing_body = next(b for b in self.forcing.bodies if b.name == setup.body_name)
        if wing_body.strip_edges is not None:
            # the end strips also take the body points of the band beyond the root and the tip, so that
            # the strips add up to the whole force (the nominal strip widths stay those of the span)
            wing_body.strip_edges[0] = -np.inf
            wing_body.strip_edges[-1] = np.inf
        self.simulation = sim = Simulation(case, self.out_dir, restart=restart, decomposition=decomposition,
                                           progress=progress, forcing=self.forcing)
        if sim.time_cfg.get("period") is None:
            sim.time_cfg = dict(sim.time_cfg, period=setup.period)
        self.recorder = ForceRecorder(setup, self.out_dir / FORCES_NAME, self.n_strips,
                                      restart_step=sim.restarted_from, t0=sim.state.t,
                                      decomposition=decomposition)
        self.forcing.forces.listeners.append(self.recorder)
        self.downwash = DownwashPlane(grid, setup.period, decomposition=decomposition)
        self.vortex = VortexWriter(self.out_dir, grid, decomposition=decomposition)
        self._vortex_done = sum(1 for _, t in self.vortex.entries if t <= sim.state.t + 1e-9)
        self._periods_written = 0
        if restart:
            self._load_state(sim.restarted_from)
            self._periods_written = len(self.recorder.period_means())
        sim.step_hooks.append(self._after_step)
        self._write_checkpoint = sim.write_checkpoint
        sim.write_checkpoint = self._checkpoint

    # -- hooks ------------------------------------------------------------------------------------
    def _after_step(self, sim) -> None:
        dt = self.recorder._series["dt"][-1]  # the step just taken (the recorder ran inside it)
        self.downwash.add(sim.state, dt)
        fields_at = sim.output_cfg["fields_at"]
        tol = 1e-9 * max(dt, 1e-300) + 1e-12 * abs(sim.state.t)
        while self._vortex_done < len(fields_at) and sim.state.t >= fields_at[self._vortex_done] - tol:
            if abs(sim.state.t - fields_at[self._vortex_done]) <= max(tol, 0.5 * dt):
                self.vortex.write(sim.state, self.setup.period)
            self._vortex_done += 1
        n = self.recorder.completed_periods()
        if n > self._periods_written:
            self._periods_written = n
            self.recorder.writer.flush()
            if self.is_root:
                self.downwash.write(self.out_dir / DOWNWASH_NAME)
            base = sim.summary(status="running")   # collective
            summary = self.summary(base)
            if self.is_root:
                write_json_atomic(self.out_dir / SUMMARY_NAME, summary)
            last = summary["periods"][-1] if summary["periods"] else None
            if last:
                logger.info("period %d: C_L %.4f C_D %.4f C_FY %.4f C_P %.4f; pair F_Y %.2f mN, P %.1f mW, "
                            "eta %.3f", last["index"], last["C_L"], last["C_D"], last["C_FY"], last["C_P_aero"],
                            last["F_Y_pair_mN"], last["P_aero_pair_mW"], last["eta_aero"])

    def _checkpoint(self) -> None:
        self.recorder.writer.flush()
        if self.is_root:
            with atomic_output(self.out_dir / STATE_NAME) as tmp:
                with h5py.File(tmp, "w") as f:
                    f.attrs["step"] = int(self.simulation.state.step)
                    self.downwash.save_state(f)
        self._write_checkpoint()

    def _load_state(self, step: int) -> None:
        path = self.out_dir / STATE_NAME
        try:
            with h5py.File(path, "r") as f:
                if int(f.attrs["step"]) != step:
                    logger.warning("%s is for step %d, the checkpoint for step %d: downwash means of the "
                                   "current period start afresh", path, int(f.attrs["step"]), step)
                    return
                self.downwash.load_state(f)
        except OSError:
            logger.warning("no %s: downwash means of the current period start afresh", path)

    # -- summary -----------------------------------------------------------------------------------
    def summary(self, base: dict) -> dict:
        s = self.setup
        out = dict(base)
        out["periods"] = period_entries(s, self.recorder.period_means())
        out["period"] = s.period
        out["t_over_T"] = self.simulation.state.t / s.period
        out["reference"] = {"U_m_s": s.scales.U, "c_mean_m": s.c_mean, "S_m2": s.scales.S, "rho": s.scales.rho,
                            "Re": s.scales.Re, "Re_flow": self.case["flow"]["reynolds"],
                            "Phi_rad": s.scales.Phi, "frequency_hz": s.kinematics.frequency,
                            "force_unit_N": s.scales.force_unit, "power_unit_W": s.scales.power_unit,
                            "strips": self.n_strips, "downwash_plane_y": self.downwash.y}
        out["swept_envelope"] = {"lo": [float(v) for v in self.envelope[0]],
                                 "hi": [float(v) for v in self.envelope[1]]}
        return out

    def run(self) -> dict:
        try:
            base = self.simulation.run()
        except RunInterrupted as stop:   # checkpoint written: keep the period means and the downwash too
            if self.is_root:
                self.downwash.write(self.out_dir / DOWNWASH_NAME)
                write_json_atomic(self.out_dir / SUMMARY_NAME, self.summary(stop.summary))
            raise
        finally:
            self.recorder.close()
        summary = self.summary(base)
        if self.is_root:
            self.downwash.write(self.out_dir / DOWNWASH_NAME)
            write_json_atomic(self.out_dir / SUMMARY_NAME, summary)
        return summary


def run_flapping(case, out_dir, restart: bool = False, progress: str = "auto", dims=None) -> dict:
    """Build and run a flapping case; returns the summary.  ``dims``: MPI process grid (under mpiexec)."""
    return FlappingRun(case, out_dir, restart=restart, progress=progress, dims=dims).run()
