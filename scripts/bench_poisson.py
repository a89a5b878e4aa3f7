"""Time the direct Poisson solver on a stretched grid of about 3M cells; print ns per cell per solve.

    python scripts/bench_poisson.py [--shape 192 128 128] [--repeat 10] [--periodic-z]
    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 mpiexec -n 2 python scripts/bench_poisson.py --mpi

Every axis is a uniform fine box with geometric stretching (ratio 1.06) to the domain edges.
The residual of the last solve is printed too.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from ibm_solver.ns.grid import Axis, Grid
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.poisson import DirectPoissonSolver, assemble_laplacian


def stretched_axis(n: int, periodic: bool = False) -> Axis:
    """n cells: a uniform box of n/2 cells of width 1 in the middle, geometric stretching outside."""
    core = n // 2
    side = n - core
    left = 1.06 ** np.arange(1, side // 2 + 1)
    right = 1.06 ** np.arange(1, side - side // 2 + 1)
    widths = np.concatenate((left[::-1], np.ones(core), right))
    return Axis(np.concatenate(([0.0], np.cumsum(widths))), periodic=periodic)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", type=int, nargs=3, default=(192, 128, 128))
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--periodic-z", action="store_true")
    parser.add_argument("--mpi", action="store_true", help="distributed solve over MPI.COMM_WORLD")
    args = parser.parse_args(argv)
    nx, ny, nz = args.shape
    grid = Grid(stretched_axis(nx), stretched_axis(ny), stretched_axis(nz, args.periodic_z))
    rng = np.random.default_rng(0)
    rhs = rng.standard_normal(grid.shape)
    if args.mpi:
        from mpi4py import MPI
        from ibm_solver.ns.parallel import MPIDecomposition
        decomposition = MPIDecomposition(grid, MPI.COMM_WORLD)
        (x0, nxl), (y0, nyl), (z0, nzl) = decomposition.pencil_ranges(0)
        local_rhs = np.ascontiguousarray(rhs[x0:x0 + nxl, y0:y0 + nyl, z0:z0 + nzl])
        barrier = decomposition.barrier
    else:
        decomposition = SerialDecomposition(grid)
        local_rhs = rhs
        barrier = lambda: None  # noqa: E731
    t0 = time.perf_counter()
    solver = DirectPoissonSolver(decomposition)
    setup = time.perf_counter() - t0
    out = np.zeros(tuple(n + 2 for n in decomposition.local_shape))
    solver.solve(local_rhs, out)  # compile / warm up
    times = []
    for _ in range(args.repeat):
        barrier()
        t = time.perf_counter()
        solver.solve(local_rhs, out)
        barrier()
        times.append(time.perf_counter() - t)
    if args.mpi:
        out = decomposition.gather_to_root(out)
        if not decomposition.is_root:
            return
    cells = grid.cells
    best, median = min(times), float(np.median(times))
    vol = grid.cell_volumes().ravel()
    rhs0 = rhs.ravel() - vol @ rhs.ravel() / vol.sum()
    residual = np.linalg.norm(assemble_laplacian(grid) @ out[1:-1, 1:-1, 1:-1].ravel() - rhs0)
    ranks = f", {decomposition.size} ranks {decomposition.dims}" if args.mpi else ""
    print(f"grid {nx}x{ny}x{nz} = {cells / 1e6:.2f}M cells{ranks}, setup {setup:.2f} s")
    print(f"solve: best {best * 1e9 / cells:.1f} ns/cell, median {median * 1e9 / cells:.1f} ns/cell "
          f"({args.repeat} solves)")
    print(f"relative residual {residual / np.linalg.norm(rhs0):.2e}")


if __name__ == "__main__":
    main()
