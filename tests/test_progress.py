"""The progress line's ETA: the steps still to go (the time step's recent history, a period's phases) times the
recent wall time per step, the compilation left out."""
import math

import numpy as np
import pytest

from ibm_solver.progress import ETA_WINDOW_S, Progress


def progress():
    p = Progress(end_time=100.0, max_steps=None, enabled=False)
    p._wall0 = 0.0
    return p


def test_eta_at_a_steady_pace_is_the_remaining_work():
    p = progress()
    for k in range(1, 200):   # 0.1 time units per wall second
        eta = p.eta_seconds(k, 0.1 * k, now=float(k))
    assert eta == pytest.approx((100.0 - 19.9) / 0.1, rel=1e-9)


def test_eta_follows_a_pace_that_changes():
    """Each step takes twice the wall time after 1000 s: once a whole window has passed at the new pace, the ETA is
    that pace's."""
    p = progress()
    t, step, wall = 0.0, 0, 0
    for _ in range(1000):
        t, step, wall = t + 0.05, step + 1, wall + 1
        p.eta_seconds(step, t, now=float(wall))
    while wall < 1000 + ETA_WINDOW_S + 10:
        t, step, wall = t + 0.05, step + 1, wall + 2
        eta = p.eta_seconds(step, t, now=float(wall))
    assert eta == pytest.approx(2.0 * (100.0 - t) / 0.05, rel=1e-6)
    cumulative = wall * (100.0 - t) / t
    assert eta > 1.2 * cumulative   # the pace since the start would promise too early an end


def run_steps(p, dts, wall_per_step=1.0, until=None):
    """Feed p the steps of the time steps dts (one wall_per_step each); returns (eta, t, step) after the last one
    (or once t passes ``until``) and the true remaining wall time to the end time."""
    t, step = 0.0, 0
    for dt in dts:
        t, step = t + dt, step + 1
        eta = p.eta_seconds(step, t, now=step * wall_per_step)
        if until is not None and t >= until:
            break
    left = np.cumsum(dts)[step:]
    true = wall_per_step * int(np.count_nonzero(left < p.end_time - 1e-12) + 1)
    return eta, true


def test_eta_leaves_out_the_large_steps_of_a_start_from_rest():
    """A start from rest takes large steps until the flow moves (here 80 steps of 0.025, then 0.009): after
    400 steps the ETA counts the steps at the new time step, where the pace since the start promises an end
    about a quarter too early."""
    p = progress()
    dts = np.r_[np.full(80, 0.025), np.full(20000, 0.009)]
    eta, true = run_steps(p, dts, until=80 * 0.025 + 320 * 0.009)
    assert eta == pytest.approx(true, rel=0.01)
    t = 80 * 0.025 + 320 * 0.009
    assert (100.0 - t) * 400 / t < 0.8 * true


def test_eta_of_a_periodic_case_counts_the_last_period_phase_by_phase():
    """A time step that varies over a period (as a flapping wing's CFL limit does): after one and a half
    periods the ETA counts the remaining phases' steps of the last period, within 1%, where the step rate of
    the last half period is more than 5% off."""
    period, end_time = 10.0, 100.0
    p = Progress(end_time=end_time, max_steps=None, period=period, enabled=False)
    p._wall0 = 0.0
    dts, t = [], 0.0
    while t < end_time + 1.0:
        dts.append(0.01 * (1.0 + 0.5 * math.sin(2.0 * math.pi * t / period)))
        t += dts[-1]
    dts = np.array(dts)
    at = 1.5 * period
    eta, true = run_steps(p, dts, until=at)
    assert eta == pytest.approx(true, rel=0.01)
    times = np.cumsum(dts)
    done = int(np.searchsorted(times, at)) + 1
    half = int(np.count_nonzero(times[:done] > times[done - 1] - period / 2))
    assert abs((end_time - times[done - 1]) * half / (period / 2) - true) > 0.05 * true


def test_compilation_is_left_out_and_no_progress_is_unknown():
    p = progress()
    assert math.isinf(p.eta_seconds(0, 0.0, now=5.0))
    p.excluded_seconds = 90.0           # 90 of the first 100 s compiled kernels
    assert p.eta_seconds(10, 1.0, now=100.0) == pytest.approx(10.0 * 99.0, rel=1e-9)


def test_eta_after_a_restart_reads_the_earlier_periods():
    """A restart (here after 3.2 periods) given the earlier records' (t, step) counts the last period's phases at
    once; without them, the first minutes of the segment take the step rate of the segment so far."""
    period, end_time = 10.0, 100.0
    dts, t = [], 0.0
    while t < end_time + 1.0:
        dts.append(0.01 * (1.0 + 0.5 * math.sin(2.0 * math.pi * t / period)))
        t += dts[-1]
    times = np.cumsum(dts)
    start = int(np.searchsorted(times, 3.2 * period))
    records = (times[:start:10], np.arange(1, start + 1)[::10])    # every tenth step, as the time series keeps
    etas = {}
    for seeded in (True, False):
        p = Progress(end_time=end_time, max_steps=None, period=period, enabled=False,
                     start_t=float(times[start - 1]), start_step=start, history=records if seeded else None)
        p._wall0 = 0.0
        for k in range(start, start + 200):      # 200 steps (0.2 periods) into the segment
            eta = p.eta_seconds(k + 1, float(times[k]), now=float(k + 1 - start))
        etas[seeded] = eta
    true = float(np.count_nonzero(times[start + 200:] < end_time - 1e-12) + 1)
    assert etas[True] == pytest.approx(true, rel=0.01)
    assert abs(etas[False] - true) > 0.05 * true
