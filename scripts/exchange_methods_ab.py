"""The split lines' end-value exchange on two ranks, the pair (one Sendrecv of the values that cross) against the
Allgather, alternated every 3 steps in one process on the bench grid.

Usage::

    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 mpiexec -n 2 python scripts/exchange_methods_ab.py [CELLS]

Prints, per method over its 10 rounds (min / median, ns per global cell and step, the slower rank): the step's wall
time, the wait at a barrier put before each exchange, the exchanges after it, and the viscous and Poisson stages;
then the kinetic energy at the end (both methods give the same digits).
"""
from __future__ import annotations

import collections
import sys
import time

import numpy as np
from mpi4py import MPI

from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.commands.bench import _build, bench_case_dict
from ibm_solver.ns import partitioned

ROUNDS = 20          # 10 per method, in the order A B B A A B B A ...
STEPS_PER_ROUND = 3
METHODS = ("gathered", "pair")


def timed_exchange(seconds: dict):
    """partitioned.exchange_ends with a barrier before it; the wait and the exchange are added to ``seconds``."""
    exchange = partitioned.exchange_ends

    def wrapped(comm, *args, **kwargs):
        t0 = time.perf_counter()
        comm.Barrier()
        t1 = time.perf_counter()
        out = exchange(comm, *args, **kwargs)
        seconds["wait"] += t1 - t0
        seconds["exchange"] += time.perf_counter() - t1
        return out
    return wrapped


def use(method: str, default) -> None:
    """Make ``method`` the exchange of two ranks of open lines (the default everywhere else)."""
    partitioned.exchange_method = lambda parts, periodic: (
        method if parts == 2 and not periodic else default(parts, periodic))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    comm = MPI.COMM_WORLD
    if comm.Get_size() != 2:
        raise SystemExit("run under mpiexec -n 2")
    cells = int(argv[0]) if argv else 1_000_000
    seconds = collections.defaultdict(float)
    default = partitioned.exchange_method
    partitioned.exchange_ends = timed_exchange(seconds)
    grid, stepper, state = _build(case_from_dict(bench_case_dict(cells, False), source="<exchange-ab>"))
    per_cell_step = 1e9 / STEPS_PER_ROUND / float(np.prod(grid.shape))
    for method in METHODS:                        # compiles both ways
        use(method, default)
        for _ in range(2):
            stepper.step(state, stepper.dt_for_cfl(state, 1.0))
    results = {m: collections.defaultdict(list) for m in METHODS}
    for r in range(ROUNDS):
        method = METHODS[(r + r // 2) % 2]
        use(method, default)
        seconds.clear()
        stepper.reset_timers()
        comm.Barrier()
        t0 = time.perf_counter()
        for _ in range(STEPS_PER_ROUND):
            stepper.step(state, stepper.dt_for_cfl(state, 1.0))
        slowest = {"step": comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)}
        for key in ("wait", "exchange"):
            slowest[key] = comm.allreduce(seconds[key], op=MPI.MAX)
        for key in ("viscous", "poisson"):
            slowest[key] = comm.allreduce(stepper.stage_seconds[key], op=MPI.MAX)
        for key, value in slowest.items():
            results[method][key].append(value * per_cell_step)
    energy = stepper.kinetic_energy(state)       # collective: every rank
    if comm.Get_rank() == 0:
        print(f"{cells} cells, {ROUNDS // 2} rounds of {STEPS_PER_ROUND} steps per method (min / median ns/cell/step)")
        for method, values in results.items():
            print(method, ", ".join(f"{k} {min(v):.2f} / {np.median(v):.2f}" for k, v in values.items()))
        print("kinetic energy", repr(energy))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
