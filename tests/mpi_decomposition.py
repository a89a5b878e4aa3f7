"""Distributed vs serial checks, run under mpiexec by tests/test_parallel.py (marked mpi).

    mpiexec -n 2 python tests/mpi_decomposition.py

Every rank builds the same global data (same seeds) and the serial result; each check compares the
rank's block.  Transposes and halo exchanges must be exact; Poisson and tridiagonal results must
agree with serial to 1e-12 (relative to the largest value).  Prints "MPI CHECKS PASSED" on rank 0.
"""
import itertools
import sys
import traceback

import numpy as np
from mpi4py import MPI

from ibm_solver.errors import CaseError
from ibm_solver.ns.grid import Axis, Grid
from ibm_solver.ns.parallel import MPIDecomposition, SerialDecomposition
from ibm_solver.ns.poisson import DirectPoissonSolver
from ibm_solver.ns.tridiagonal import allocate_work, solve_along_axis

from conftest import mirrored_axis

COMM = MPI.COMM_WORLD
TOL = 1e-12


def random_grid(shape, periodic, seed):
    rng = np.random.default_rng(seed)
    return Grid(*(Axis(np.concatenate(([0.0], np.cumsum(rng.uniform(0.3, 2.0, n)))), periodic=p)
                  for n, p in zip(shape, periodic)))


def mirrored_grid(shape, periodic_z, seed, mirrored=(True, True, False)):
    """The ``mirrored`` axes mirror-symmetric (the Poisson solver's even/odd transforms), the others
    random (z periodic if ``periodic_z`` and not mirrored)."""
    rng = np.random.default_rng(seed)
    axes = [mirrored_axis(rng, n) if m else
            Axis(np.concatenate(([0.0], np.cumsum(rng.uniform(0.3, 2.0, n)))), periodic=a == 2 and periodic_z)
            for a, (n, m) in enumerate(zip(shape, mirrored))]
    return Grid(*axes)


def block(dec, global_array, orientation=0, halo=True):
    ranges = dec.pencil_ranges(orientation)
    h = 2 if halo else 0
    return global_array[tuple(slice(st, st + n + h) for st, n in ranges)]


def check_transposes(dec, seed):
    rng = np.random.default_rng(seed)
    for halo, dtype in ((False, np.float64), (True, np.float64), (True, np.uint8)):
        h = 2 if halo else 0
        g = (rng.integers(0, 255, tuple(n + h for n in dec.grid.shape)).astype(dtype) if dtype == np.uint8
             else rng.standard_normal(tuple(n + h for n in dec.grid.shape)))
        interior = (slice(1, -1),) * 3 if halo else (slice(None),) * 3
        arrays = {o: np.zeros(tuple(n + h for n in dec.pencil_shape(o)), dtype=dtype) for o in range(3)}
        arrays[0][...] = block(dec, g, 0, halo)
        start = arrays[0].copy()
        for src, dst in ((0, 1), (1, 2), (2, 1), (1, 0)):
            arrays[dst][...] = 0
            dec.transpose(arrays[src], src, arrays[dst], dst, halo=halo)
            expect = block(dec, g, dst, halo)
            assert np.array_equal(arrays[dst][interior], expect[interior]), f"transpose {src}->{dst}"
        assert np.array_equal(arrays[0][interior], start[interior]), "round trip"


def check_halos(dec, seed):
    rng = np.random.default_rng(seed)
    g = rng.standard_normal(dec.grid.array_shape)
    SerialDecomposition(dec.grid).exchange_halos(g)
    local = np.ascontiguousarray(block(dec, g)).copy()
    expect = local.copy()
    ghost = np.zeros(local.shape, dtype=bool)
    for a in range(3):
        idx = [slice(None)] * 3
        for side, touches in ((0, dec.touches_low[a]), (-1, dec.touches_high[a])):
            idx[a] = side
            if not touches or dec.periodic[a]:
                ghost[tuple(idx)] = True
    local[ghost] = np.nan
    dec.exchange_halos(local)
    assert np.array_equal(local[ghost], expect[ghost]), "halo exchange"


def check_poisson(dec, seed):
    rng = np.random.default_rng(seed)
    rhs = rng.standard_normal(dec.grid.shape)
    serial = np.zeros(dec.grid.array_shape)
    DirectPoissonSolver(SerialDecomposition(dec.grid)).solve(rhs, serial)
    out = np.zeros(tuple(n + 2 for n in dec.local_shape))
    DirectPoissonSolver(dec).solve(np.ascontiguousarray(block(dec, rhs, 0, halo=False)), out)
    err = np.max(np.abs(out[1:-1, 1:-1, 1:-1] - block(dec, serial)[1:-1, 1:-1, 1:-1]))
    assert err <= TOL * np.max(np.abs(serial)), f"poisson error {err}"


def check_tridiagonal(dec, seed):
    rng = np.random.default_rng(seed)
    shape = dec.grid.array_shape
    # split non-periodic lines and split periodic lines over all rows: the partition method; split
    # periodic lines over part of the rows (inner=True): transposes
    for axis, with_fixed, inner in itertools.product(range(3), (False, True), (False, True)):
        size = shape[axis]
        n = size - 2
        periodic = dec.periodic[axis]
        if inner and not (periodic and n >= 4):
            continue
        lo, hi = (1, n) if (periodic and not inner) or n < 3 else (2, n - 1)
        lower, upper = rng.uniform(-1, 1, size), rng.uniform(-1, 1, size)
        diag = np.abs(lower) + np.abs(upper) + rng.uniform(0.5, 1.5, size)
        g = rng.standard_normal(shape)
        fixed = (rng.random(shape) < 0.2) if with_fixed else None
        local = np.ascontiguousarray(block(dec, g)).copy()
        local_fixed = None if fixed is None else np.ascontiguousarray(block(dec, fixed))
        solve_along_axis(axis, lower, diag, upper, g, lo, hi, periodic, fixed=fixed)
        dec.solve_tridiagonal(axis, lower, diag, upper, local, lo, hi, periodic, fixed=local_fixed)
        expect = block(dec, g)
        err = np.max(np.abs(local[1:-1, 1:-1, 1:-1] - expect[1:-1, 1:-1, 1:-1]))
        assert err <= TOL * np.max(np.abs(expect)), f"tridiagonal axis {axis} fixed {with_fixed}: {err}"
        # add_to: the solution added to a field on rows lo..hi and interior lines, as in serial
        g = rng.standard_normal(shape)
        target = rng.standard_normal(shape)
        local = np.ascontiguousarray(block(dec, g)).copy()
        local_target = np.ascontiguousarray(block(dec, target)).copy()
        solve_along_axis(axis, lower, diag, upper, g, lo, hi, periodic, fixed=fixed, add_to=target)
        dec.solve_tridiagonal(axis, lower, diag, upper, local, lo, hi, periodic, fixed=local_fixed,
                              add_to=local_target)
        expect = block(dec, target)
        err = np.max(np.abs(local_target[1:-1, 1:-1, 1:-1] - expect[1:-1, 1:-1, 1:-1]))
        assert err <= TOL * np.max(np.abs(expect)), f"tridiagonal add_to axis {axis} fixed {with_fixed}: {err}"


def check_y_then_z(dec, seed):
    """decomposition.solve_y_then_z against the serial fused sweep, with and without a mask, adding the
    solution to a field: one pass per x-slab where z is whole and the y lines are split."""
    from ibm_solver.ns.tridiagonal import solve_along_axes12
    rng = np.random.default_rng(seed)
    shape = dec.grid.array_shape
    sweeps = []
    for axis in (1, 2):
        size, n = shape[axis], shape[axis] - 2
        periodic = dec.periodic[axis]
        lo, hi = (1, n) if periodic or n < 3 else (2, n - 1)
        lower, upper = rng.uniform(-1, 1, size), rng.uniform(-1, 1, size)
        diag = np.abs(lower) + np.abs(upper) + rng.uniform(0.5, 1.5, size)
        sweeps.append((lower, diag, upper, lo, hi, periodic))
        if periodic and lo == hi:
            return   # a single periodic row: no fused sweep (a 2D case has no sweep along it)
    for fixed in (None, rng.random(shape) < 0.1):
        g, target = rng.standard_normal(shape), rng.standard_normal(shape)
        local = np.ascontiguousarray(block(dec, g)).copy()
        local_target = np.ascontiguousarray(block(dec, target)).copy()
        local_fixed = None if fixed is None else np.ascontiguousarray(block(dec, fixed))
        solve_along_axes12(*sweeps, g, fixed=fixed, add_to=target)
        dec.solve_y_then_z(*sweeps, local, fixed=local_fixed, work=allocate_work(local.shape), add_to=local_target)
        expect = block(dec, target)
        err = np.max(np.abs(local_target[1:-1, 1:-1, 1:-1] - expect[1:-1, 1:-1, 1:-1]))
        assert err <= TOL * np.max(np.abs(expect)), f"y then z, fixed {fixed is not None}: {err}"


def check_exchange_methods(dec, seed):
    """The split lines' end values exchanged every way the communicator allows (every block's ends gathered
    on every rank, the lines dealt out over the ranks, and on two ranks for open lines only the values
    that cross) give the same digits, open and periodic, on each split axis's communicator, with blocks
    of lines whose ends are fixed rows (g = 0 or h = 0) and a block without active rows (zeros)."""
    from ibm_solver.ns.partitioned import exchange_ends

    for comm in (dec.row_comm, dec.col_comm):
        if comm.Get_size() == 1:
            continue
        rng = np.random.default_rng(seed + 100 * comm.Get_rank())
        ends = np.empty((6, 5, 7))
        ends[:2] = rng.standard_normal((2, 5, 7))
        ends[2:] = rng.uniform(-0.45, 0.45, (4, 5, 7))
        ends[2:4, 0] = 0.0                     # lines whose first row is fixed: g = 0
        ends[4:6, 1] = 0.0                     # lines whose last row is fixed: h = 0
        for inactive in (False, True):
            if inactive and comm.Get_rank() == comm.Get_size() - 1:
                ends[...] = 0.0                # a block without active rows sends zeros
            for periodic in (False, True) if not inactive else (False,):
                methods = ["gathered", "dealt"] + (["pair"] if comm.Get_size() == 2 and not periodic else [])
                results = [[a.copy() for a in exchange_ends(comm, ends, periodic, {}, "check", method=m)]
                           for m in methods]
                default = [a.copy() for a in exchange_ends(comm, ends, periodic, {}, "check")]
                for other in results[1:] + [default]:
                    for a, b in zip(results[0], other):
                        assert np.array_equal(a, b), f"exchange methods differ ({methods}, periodic {periodic})"
                for a in results[0]:
                    assert np.all(np.isfinite(a))


def check_gather_scatter(dec, seed):
    rng = np.random.default_rng(seed)
    g = rng.standard_normal(dec.grid.array_shape)
    local = np.zeros(tuple(n + 2 for n in dec.local_shape))
    dec.scatter_from_root(g if dec.is_root else None, local)
    assert np.array_equal(local, block(dec, g)), "scatter"
    back = dec.gather_to_root(local)
    if dec.is_root:
        mask = np.zeros(g.shape, dtype=bool)   # everything but the 12 edges/8 corners is covered
        mask[1:-1, 1:-1, :] = mask[1:-1, :, 1:-1] = mask[:, 1:-1, 1:-1] = True
        assert np.array_equal(back[mask], g[mask]), "gather"


def check_reductions(dec):
    assert dec.allreduce_sum(1) == dec.size
    assert dec.allreduce_max(dec.rank) == dec.size - 1
    assert np.array_equal(dec.allreduce_min(np.array([dec.rank, -dec.rank])), [0, 1 - dec.size])


def check_refusal():
    try:
        MPIDecomposition(random_grid((1, 1, 6), (False, False, False), 0), COMM)
    except CaseError as err:
        assert err.key == "parallel.ranks" and "at most 1 ranks" in err.message, err.message
    else:
        raise AssertionError("a 1x1x6 grid must refuse more than one rank")


def main():
    cases = [((10, 9, 8), p) for p in itertools.product((False, True), repeat=3)]
    cases += [((12, 10, 1), (False, True, True)), ((7, 16, 5), (True, False, True))]
    grids = [random_grid(shape, periodic, i) for i, (shape, periodic) in enumerate(cases)]
    grids += [mirrored_grid((11, 10, 6), False, 50), mirrored_grid((8, 13, 5), True, 51),
              mirrored_grid((9, 10, 12), False, 52, mirrored=(True, False, True)),
              mirrored_grid((8, 7, 9), False, 53, mirrored=(False, True, True))]
    seed = 0
    paths = set()
    for grid in grids:
        dec = MPIDecomposition(grid, COMM)
        for check in (check_transposes, check_halos, check_poisson, check_tridiagonal, check_y_then_z,
                      check_gather_scatter, check_exchange_methods):
            seed += 1
            check(dec, seed)
        check_reductions(dec)
        paths.add(DirectPoissonSolver(dec).split_lines)
    # the Poisson solve with y lines split over the ranks (z whole: p2 = 1) and with transposes (p2 > 1)
    if COMM.Get_size() == 2:
        assert paths == {True}, paths
        for grid in grids[:3] + grids[-2:]:
            dec = MPIDecomposition(grid, COMM, dims=(1, 2))
            assert not DirectPoissonSolver(dec).split_lines
            seed += 1
            check_poisson(dec, seed)
    if COMM.Get_size() == 4:   # explicit dims: 4 x 1 slabs and 1 x 4
        for dims in ((4, 1), (1, 4)):
            dec = MPIDecomposition(random_grid((9, 8, 7), (True, False, True), 99), COMM, dims=dims)
            for check in (check_transposes, check_halos, check_poisson, check_tridiagonal, check_y_then_z,
                          check_exchange_methods):
                seed += 1
                check(dec, seed)
        # one cell per block along the split axis: the blocks at the ends hold no active row (lo = 2,
        # hi = n - 1) and the others a single one
        for dims in ((4, 1), (1, 4)):
            dec = MPIDecomposition(random_grid((6, 4, 4), (False, False, False), 98), COMM, dims=dims)
            for check in (check_tridiagonal, check_y_then_z):
                seed += 1
                check(dec, seed)
    check_refusal()
    COMM.Barrier()
    if COMM.Get_rank() == 0:
        print(f"MPI CHECKS PASSED on {COMM.Get_size()} ranks ({len(grids)} grids)")


if __name__ == "__main__":
    try:
        main()
    except Exception:
        traceback.print_exc()
        sys.stdout.flush()
        COMM.Abort(1)
