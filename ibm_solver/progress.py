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

    mode: "auto" (bar on a TTY, lines otherwise), "bar", "line" or "none".
    """

    def __init__(self, *, end_time: float | None, max_steps: int | None, start_t: float = 0.0,
                 start_step: int = 0, period: float | None = None, enabled: bool = True,
                 mode: str = "auto", line_every: int = 50, stream=None):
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
        self._history = deque([(0.0, start_step, start_t)])   # (work wall time [s], step, t), thinned
        span = period if period else (end_time - start_t if end_time is not None else 0.0)
        self._sample_dt = SAMPLE_FRACTION * span if span > 0.0 else math.inf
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
        compilation) are left out.  The steps to ``end_time`` follow the time step's recent history: with a
        period and a whole period run in this segment, the last period's steps repeat (phase by phase, so that the
        remaining part of a period counts the steps its phases took a period earlier); otherwise at the step
        rate of the more recent of the last ``ETA_WINDOW_S`` and the second half of the segment's simulated time
        (which leaves out a start from rest, where the time step is large until the flow moves)."""
        work = self._work(now)
        self._record(work, step, t)
        history = self._history
        w0, s0, t_window = next(((w, k, tk) for w, k, tk in history if w >= work - ETA_WINDOW_S), history[-1])
        if step <= s0 and len(history) > 1:
            w0, s0, t_window = history[0]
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
        history = self._history
        w_last, s_last, t_last = history[-1]
        if step > s_last and (t - t_last >= self._sample_dt or work - w_last >= SAMPLE_WALL_S):
            history.append((work, step, t))
        t_keep = t - self.period if self.period else 0.5 * (self.start_t + t)
        while len(history) > 2 and history[1][0] <= work - ETA_WINDOW_S and history[1][2] <= t_keep:
            history.popleft()

    def _steps_at(self, t_query, step, t):
        """The step count at simulated time t_query, interpolated in the history (t = now's time, at ``step``)."""
        ts = [tk for _, _, tk in self._history] + [t]
        ks = [k for _, k, _ in self._history] + [step]
        return float(np.interp(t_query, ts, ks))

    def _steps_to_end(self, step, t, t_window):
        left = self.end_time - t
        if left <= 0.0:
            return 0.0
        period = self.period
        if period and self._history[0][2] <= t - period:
            whole, part = divmod(left, period)
            back = self._steps_at(t - period, step, t)
            return whole * (step - back) + self._steps_at(t - period + part, step, t) - back
        t_from = max(0.5 * (self.start_t + t), t_window)
        if t <= t_from:
            t_from = self._history[0][2]
        if t <= t_from:
            return math.inf
        return left * (step - self._steps_at(t_from, step, t)) / (t - t_from)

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
            if now - self._bar_refreshed < BAR_REFRESH_S and self.fraction(step, t) < 1.0:
                return
            self._bar_refreshed = now
            f = self.fraction(step, t)
            self._bar.update(int(1000 * f) - self._bar.n)
            self._bar.set_postfix_str(self.describe(step, t, dt, cfl, max_div, wall_per_step), refresh=True)
        elif (step - self.start_step) % self.line_every == 0:
            logger.info("%s", self.describe(step, t, dt, cfl, max_div, wall_per_step))

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
