"""The progress ETA replayed on the time steps of a finished run.

Usage::

    python scripts/eta_replay.py [RUN_FORCES_H5] [--end-time 110.16] [--period 22.032] [--wall-per-step 0.49]

Reads the records' ``t`` and ``step`` of a forces.h5 (default: the committed medium beetle run of the Zen 3
machine, ``validation/results/beetle_case1_medium_zen3/forces.h5``, whose compact rows are interpolated to every
step), feeds every step to :class:`ibm_solver.progress.Progress` at a constant wall time per step (so that only the
time step's history moves the estimate) and prints, at a few wall times, the true remaining wall time, the ETA, and
what the pace of the last ``ETA_WINDOW_S`` of wall time alone would promise (the whole segment while shorter).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np

from ibm_solver.progress import ETA_WINDOW_S, Progress

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "validation" / "results" / "beetle_case1_medium_zen3" / "forces.h5"


def step_times(path: Path, end_time: float) -> np.ndarray:
    """t after each step 0..N (t[0] = 0), from the records' (step, t), interpolated between records."""
    with h5py.File(path, "r") as f:
        t, step = f["t"][:].astype(float), f["step"][:].astype(float)
    steps = np.arange(0, int(step[-1]) + 1)
    ts = np.interp(steps, np.r_[0.0, step], np.r_[0.0, t])
    ts[-1] = end_time
    return ts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("forces", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--end-time", type=float, default=110.16)
    ap.add_argument("--period", type=float, default=22.032)
    ap.add_argument("--wall-per-step", type=float, default=0.49)
    args = ap.parse_args(argv)
    ts = step_times(args.forces, args.end_time)
    wps, total = args.wall_per_step, (ts.size - 1) * args.wall_per_step
    progress = Progress(end_time=args.end_time, max_steps=None, period=args.period, enabled=False)
    progress._wall0 = 0.0
    marks = {int(m * 60 / wps): m for m in (0.5, 1, 2, 3, 5, 10, 15, 20, 30, 40, 50, 60, 70, 80, 90)}
    print("| wall [min] | t/T | true remaining [min] | ETA [min] | pace of the last window [min] |")
    print("|---|---|---|---|---|")
    worst, worst_pace = 0.0, 0.0
    for k in range(1, ts.size):
        eta = progress.eta_seconds(k, ts[k], now=k * wps)
        true = total - k * wps
        j = 0 if k * wps < ETA_WINDOW_S else k - int(ETA_WINDOW_S / wps)
        pace = (args.end_time - ts[k]) * (k - j) * wps / (ts[k] - ts[j])
        if k * wps >= 20 * 60 and true >= 300:
            worst = max(worst, abs(eta - true) / true)
            worst_pace = max(worst_pace, abs(pace - true) / true)
        if k in marks:
            print(f"| {marks[k]:g} | {ts[k] / args.period:.3f} | {true / 60:.1f} "
                  f"| {eta / 60:.1f} ({(eta - true) / true:+.1%}) | {pace / 60:.1f} ({(pace - true) / true:+.1%}) |")
    print(f"largest error from 20 min on, while at least 5 min remain: ETA {worst:.1%}, pace of the last window "
          f"{worst_pace:.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
