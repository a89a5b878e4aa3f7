"""Profile one RK3 time step stage by stage, and the hottest Python-level calls.

Usage::

    python scripts/profile_step.py --case bench [--cells 3000000] [--steps 2]
    python scripts/profile_step.py --case cavity [--n 64] [--steps 50]

``bench`` is the ``ibm-solver bench`` problem (3D stretched walls, Taylor-Green start); ``cavity`` a 2D
lid-driven cavity on an n x n grid.
Prints ns/cell/step per stage (the stepper's timers) and, with ``--cprofile``, the top calls by total time.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def build_bench(cells):
    from ibm_solver.casefile.loader import case_from_dict
    from ibm_solver.commands.bench import _build, bench_case_dict

    _, stepper, state = _build(case_from_dict(bench_case_dict(cells), source="<profile>"))
    return stepper, state


def build_cavity(n, reynolds=100.0):
    from ibm_solver.ns.boundary import BoundaryConditions, Wall
    from ibm_solver.ns.grid import Axis, Grid
    from ibm_solver.ns.parallel import SerialDecomposition
    from ibm_solver.ns.state import FlowState
    from ibm_solver.ns.timestepper import TimeStepper

    s = np.linspace(0.0, 1.0, n + 1)
    nodes = s - 0.5 * np.sin(2 * np.pi * s) / (2 * np.pi)
    grid = Grid(Axis(nodes), Axis(nodes), Axis(np.array([0.0, 1.0]), True))
    dec = SerialDecomposition(grid)
    bc = BoundaryConditions(dec, {"x_low": Wall(), "x_high": Wall(), "y_low": Wall(),
                                  "y_high": Wall(velocity=(1.0, 0.0, 0.0))})
    stepper = TimeStepper(dec, bc, reynolds)
    state = FlowState.zeros(grid)
    return stepper, state


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=("bench", "cavity"), default="bench")
    ap.add_argument("--cells", type=int, default=3_000_000)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: numba's)")
    ap.add_argument("--cprofile", action="store_true", help="also print the top 25 calls by own time")
    args = ap.parse_args(argv)

    import numba
    if args.threads:
        numba.set_num_threads(args.threads)
    if args.case == "bench":
        small, small_state = build_bench(16 ** 3)          # compile on a small grid first
        for _ in range(2):
            small.step(small_state, small.dt_for_cfl(small_state, 1.0))
        stepper, state = build_bench(args.cells)
        dt = lambda: stepper.dt_for_cfl(state, 1.0)     # noqa: E731
    else:
        stepper, state = build_cavity(args.n)
        h = stepper.grid.min_spacing()
        dt = lambda: 0.5 * h                             # noqa: E731
    stepper.step(state, dt())                            # warm-up (compiles, first-touch)
    stepper.reset_timers()
    cells = stepper.grid.cells
    prof = cProfile.Profile() if args.cprofile else None
    t0 = time.perf_counter()
    if prof:
        prof.enable()
    for _ in range(args.steps):
        stepper.step(state, dt())
    if prof:
        prof.disable()
    wall = time.perf_counter() - t0
    per = 1e9 / (cells * args.steps)
    load = os.getloadavg()
    print(f"{args.case}: {cells} cells {stepper.grid.shape}, {args.steps} steps, numba threads "
          f"{numba.get_num_threads()}, load average {load[0]:.2f}")
    print(f"total      {wall * per:9.1f} ns/cell/step   ({wall / args.steps * 1e3:.2f} ms/step)")
    accounted = 0.0
    for name, s in stepper.stage_seconds.items():
        accounted += s
        print(f"  {name:<10} {s * per:9.1f}")
    print(f"  {'other':<10} {(wall - accounted) * per:9.1f}")
    print(f"max|div| {stepper.max_divergence(state):.2e}")
    if prof:
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
