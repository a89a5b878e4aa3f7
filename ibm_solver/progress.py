"""Progress of a run on rank 0: a tqdm bar on a terminal, otherwise a log line every few steps.

Shows step, t (and t/T when the case has a period), dt, CFL, max|div|, wall time per step and the ETA.
"""
from __future__ import annotations

import logging
from collections import deque
import math
import sys
import time

import numpy as np

logger = logging.getLogger(__name__)

#: the wall time per step is measured over this much recent wall time [s] (the whole segment while shorter)
ETA_WINDOW_S = 600.0
#: a history sample of (wall, step, t) is taken once t has advanced by this fraction of the period (without one, of
#: the segment's simulated time) or the wall time by SAMPLE_WALL_S [s] since the last one
SAMPLE_FRACTION = 1.0 / 500.0
SAMPLE_WALL_S = 5.0
#: the bar and its line are redrawn at most this often [s]
BAR_REFRESH_S = 0.2


def _format_eta(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:d}:{s:02d}"


class Progress:
    """Reports progress towards ``end_time`` and/or ``max_steps`` (whichever comes first).

    mode: "auto" (bar on a TTY, lines otherwise), "bar", "line" or "none".  history: optional (t, step) arrays of
    the run's steps before this segment (a restart's earlier records), for the ETA's time-step history.
    """

    def __init__(self, *, end_time: float | None, max_steps: int | None, start_t: float = 0.0,
                 start_step: int = 0, period: float | None = None, enabled: bool = True,
                 mode: str = "auto", line_every: int = 50, stream=None, history=None):
        self.end_time = end_time
        self.max_steps = max_steps
        self.start_t = start_t
        self.start_step = start_step
        self.period = period
        self.line_every = line_every
        self.stream = stream or sys.stderr
        if not enabled:
            mode = "none"
        elif mode == "auto":
            mode = "bar" if getattr(self.stream, "isatty", lambda: False)() else "line"
        self.mode = mode
        self._bar = None
        self._wall0 = time.perf_counter()
        self.excluded_seconds = 0.0    # wall time the ETA leaves out (numba compilation)
        span = period if period else (end_time - start_t if end_time is not None else 0.0)
        self._sample_dt = SAMPLE_FRACTION * span if span > 0.0 else math.inf
        self._walls = deque([(0.0, start_step, start_t)])   # (work wall time [s], step, t) of this segment
        self._steps = deque()                               # (t, step) of the run, thinned by t
        for t_k, step_k in zip(*(history if history is not None else ((), ()))):
            later = not self._steps or t_k - self._steps[-1][0] >= self._sample_dt
            if t_k < start_t and step_k < start_step and later:
                self._steps.append((float(t_k), int(step_k)))
        self._steps.append((start_t, start_step))
        self._origin_t = self._steps[0][0]                  # where the run's simulated time started
        self._bar_refreshed = -math.inf
        if mode == "bar":
            from tqdm import tqdm
            self._bar = tqdm(total=1000, file=self.stream, unit="‰", bar_format="{l_bar}{bar}| {postfix}",
                             dynamic_ncols=True, leave=True)

    def fraction(self, step: int, t: float) -> float:
        """Fraction of the run done (0..1), by time or steps, whichever is further along."""
        parts = []
        if self.end_time is not None and self.end_time > self.start_t:
            parts.append((t - self.start_t) / (self.end_time - self.start_t))
        if self.max_steps is not None and self.max_steps > self.start_step:
            parts.append((step - self.start_step) / (self.max_steps - self.start_step))
        return min(1.0, max(parts)) if parts else 0.0

    def eta_seconds(self, step: int, t: float, now: float | None = None) -> float:
        """The remaining wall time: the steps still to go times the recent wall time per step.

        The wall time per step is that of the last ``ETA_WINDOW_S`` of wall time (the whole segment while it is
        shorter), so that the estimate follows a machine whose load changes; the excluded seconds (numba
        compilation) are left out.  The steps to ``end_time`` follow the time step's history (that of the run's
        earlier segments too, where ``history`` gave it): with a period and a whole period of history, the last
        period's steps repeat (phase by phase, so that the remaining part of a period counts the steps its phases
        took a period earlier); otherwise at the step rate of the more recent of the last ``ETA_WINDOW_S`` and the
        second half of the run's simulated time (which leaves out a start from rest, where the time step is large
        until the flow moves)."""
        work = self._work(now)
        self._record(work, step, t)
        walls = self._walls
        w0, s0, t_window = next(((w, k, tk) for w, k, tk in walls if w >= work - ETA_WINDOW_S), walls[-1])
        if step <= s0:
            w0, s0, t_window = walls[0]
        if step <= s0:
            return math.inf
        per_step = (work - w0) / (step - s0)
        remaining = []
        if self.max_steps is not None:
            remaining.append(max(self.max_steps - step, 0))
        if self.end_time is not None:
            remaining.append(self._steps_to_end(step, t, t_window))
        return per_step * min(remaining) if remaining else math.inf

    def _work(self, now=None):
        """The wall time of the run loop's work so far [s]: since construction, the excluded seconds left out."""
        now = time.perf_counter() if now is None else now
        return max(now - self._wall0 - self.excluded_seconds, 0.0)

    def _record(self, work, step, t):
        walls, steps = self._walls, self._steps
        if step > walls[-1][1] and work - walls[-1][0] >= SAMPLE_WALL_S:
            walls.append((work, step, t))
        while len(walls) > 2 and walls[1][0] <= work - ETA_WINDOW_S:
            walls.popleft()
        if step > steps[-1][1] and t - steps[-1][0] >= self._sample_dt:
            steps.append((t, step))
        t_keep = t - self.period if self.period else 0.5 * (self._origin_t + t)   # the oldest t an estimate reads
        while len(steps) > 2 and steps[1][0] <= t_keep:
            steps.popleft()

    def _steps_to_end(self, step, t, t_window):
        left = self.end_time - t
        if left <= 0.0:
            return 0.0
        ts = [tk for tk, _ in self._steps] + [t]        # the history, now's (t, step) last
        ks = [k for _, k in self._steps] + [step]
        period = self.period
        if period and ts[0] <= t - period:
            whole, part = divmod(left, period)
            back, ahead = np.interp([t - period, t - period + part], ts, ks)
            return whole * (step - back) + ahead - back
        t_from = max(0.5 * (self._origin_t + t), t_window)
        if t <= t_from:
            t_from = ts[0]
        if t <= t_from:
            return math.inf
        return left * (step - float(np.interp(t_from, ts, ks))) / (t - t_from)

    def describe(self, step, t, dt, cfl, max_div, wall_per_step) -> str:
        tt = f" t/T={t / self.period:.3f}" if self.period else ""
        div = "?" if max_div is None else f"{max_div:.1e}"
        return (f"step {step} t={t:.5g}{tt} dt={dt:.3g} CFL={cfl:.3f} max|div|={div} "
                f"{wall_per_step * 1e3:.1f} ms/step ETA {_format_eta(self.eta_seconds(step, t))}")

    def update(self, step: int, t: float, dt: float, cfl: float, max_div: float | None,
               wall_per_step: float, excluded_seconds: float = 0.0) -> None:
        self.excluded_seconds = excluded_seconds
        if self.mode == "none":
            return
        now = time.perf_counter()
        self._record(self._work(now), step, t)
        if self.mode == "bar":
            f = self.fraction(step, t)
            if now - self._bar_refreshed < BAR_REFRESH_S and f < 1.0:
                return
            self._bar_refreshed = now
            self._bar.update(int(1000 * f) - self._bar.n)
            self._bar.set_postfix_str(self.describe(step, t, dt, cfl, max_div, wall_per_step), refresh=True)
        elif (step - self.start_step) % self.line_every == 0:
            logger.info("%s", self.describe(step, t, dt, cfl, max_div, wall_per_step))

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
