"""Decomposition: block arithmetic, process-grid choice, serial interface; MPI runs (marked mpi)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ibm_solver.errors import CaseError
from ibm_solver.ns.grid import Axis, Grid
from ibm_solver.ns.parallel import SerialDecomposition, _wrap, choose_dims, local_axis, split
from ibm_solver.ns.tridiagonal import solve_along_axis

HERE = Path(__file__).parent
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")


def test_split_covers_every_cell_once():
    for n in (1, 7, 10, 545):
        for parts in range(1, min(n, 12) + 1):
            blocks = [split(n, parts, i) for i in range(parts)]
            assert blocks[0][0] == 0
            assert all(a[0] + a[1] == b[0] for a, b in zip(blocks, blocks[1:]))
            assert sum(c for _, c in blocks) == n
            assert max(c for _, c in blocks) - min(c for _, c in blocks) <= 1


def test_choose_dims_balanced_and_limited():
    assert choose_dims((64, 64, 64), 16) == (4, 4)
    assert choose_dims((64, 64, 64), 8) == (4, 2)
    p1, p2 = choose_dims((100, 100, 3), 12)
    assert p1 * p2 == 12 and p2 <= 3
    assert choose_dims((40, 30, 1), 6) == (6, 1)       # 2D grid: z cannot be split


def test_choose_dims_refuses_with_limit():
    with pytest.raises(CaseError) as err:
        choose_dims((4, 3, 2), 7)
    assert err.value.key == "parallel.ranks"
    assert "at most 6 ranks" in err.value.message
    with pytest.raises(CaseError) as err:
        choose_dims((8, 8, 8), 4, dims=(1, 9))
    assert err.value.key == "parallel.dims"


def test_local_axis_halos_are_global_neighbours():
    rng = np.random.default_rng(0)
    ax = Axis(np.concatenate(([0.0], np.cumsum(rng.uniform(0.5, 2.0, 12)))), periodic=True)
    loc = local_axis(ax, 4, 5)
    assert loc.n == 5
    for name in ("faces", "centres", "cell_width", "face_spacing"):
        assert np.array_equal(getattr(loc, name), getattr(ax, name)[4:11])


@pytest.mark.parametrize("shape", [(6, 7, 3), (5, 4, 9), (4, 3, 4)])
def test_serial_periodic_wrap_fills_the_ghost_planes(shape):
    """exchange_halos on a grid periodic in every axis: ghost 0 <- index n and ghost n + 1 <- index 1 along
    each axis in turn (edges and corners included), the z planes by the numba pass, as numpy's copies do;
    a non-contiguous or non-float64 array takes the copies."""
    rng = np.random.default_rng(sum(shape))
    grid = Grid(*(Axis(np.linspace(0.0, 1.0, n - 1), periodic=True) for n in shape))
    a = rng.standard_normal(shape)
    expected = a.copy()
    for axis in range(3):
        n = shape[axis] - 2
        expected.swapaxes(0, axis)[0] = expected.swapaxes(0, axis)[n]
        expected.swapaxes(0, axis)[n + 1] = expected.swapaxes(0, axis)[1]
    SerialDecomposition(grid).exchange_halos(a)
    assert np.array_equal(a, expected)
    strided = np.zeros((shape[0], shape[1], 2 * shape[2]))[:, :, ::2]
    strided[...] = rng.standard_normal(shape)
    flags = rng.integers(0, 255, shape).astype(np.uint8)
    for b in (strided, flags):
        reference = b.copy()
        reference[:, :, 0], reference[:, :, -1] = reference[:, :, -2], reference[:, :, 1]
        _wrap(b, 2)
        assert np.array_equal(b, reference)


def test_serial_solve_tridiagonal_is_solve_along_axis():
    rng = np.random.default_rng(1)
    grid = Grid(Axis(np.arange(6.0)), Axis(np.arange(5.0), True), Axis(np.arange(8.0)))
    dec = SerialDecomposition(grid)
    shape = grid.array_shape
    lower, diag, upper = rng.uniform(-1, 1, shape[1]), rng.uniform(3, 4, shape[1]), rng.uniform(-1, 1, shape[1])
    a = rng.standard_normal(shape)
    b = a.copy()
    dec.solve_tridiagonal(1, lower, diag, upper, a, 1, 4, True)
    solve_along_axis(1, lower, diag, upper, b, 1, 4, True)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, rng.standard_normal(shape))


@pytest.mark.parametrize("parts, periodic", [(1, False), (2, False), (3, False), (4, False), (2, True), (3, True),
                                             (4, True)])
def test_partition_method_reduced_system(parts, periodic):
    """The neighbouring values of the partition method satisfy every block's end equations
    u_r = y_f + g_f a_r + h_f b_r, v_r = y_l + g_l a_r + h_l b_r (a_r = v_{r-1}, b_r = u_{r+1}), with
    v_{-1} = u_P = 0 on open lines and the wrap-around on periodic ones."""
    from ibm_solver.ns.partitioned import _neighbour_values

    rng = np.random.default_rng(parts + 10 * periodic)
    lines = 37
    ends = np.empty((parts, 6, lines))
    ends[:, :2] = rng.standard_normal((parts, 2, lines))
    ends[:, 2:] = rng.uniform(-0.45, 0.45, (parts, 4, lines))
    out = np.full((parts, 2, lines), np.nan)
    _neighbour_values(ends, periodic, out, np.full((6 * parts + 5, lines), np.nan))
    below, above = out[:, 0], out[:, 1]
    yf, yl, gf, gl, hf, hl = (ends[:, n] for n in range(6))
    u = yf + gf * below + hf * above
    v = yl + gl * below + hl * above
    for r in range(parts - 1):
        np.testing.assert_allclose(below[r + 1], v[r], rtol=0, atol=1e-13)
        np.testing.assert_allclose(above[r], u[r + 1], rtol=0, atol=1e-13)
    if periodic:
        np.testing.assert_allclose(below[0], v[-1], rtol=0, atol=1e-13)
        np.testing.assert_allclose(above[-1], u[0], rtol=0, atol=1e-13)
    else:
        assert np.all(below[0] == 0.0) and np.all(above[-1] == 0.0)
    assert np.all(np.isfinite(out)) and (parts == 1 or np.max(np.abs(out)) > 0.1)


def test_two_blocks_exchange_only_the_values_that_cross():
    """Two blocks of open lines: the pair's neighbouring values, from the lower block's (y_l, h_l) and the
    upper block's (y_f, g_f) alone, equal the whole reduced system's elimination bit for bit, ends that are
    fixed rows (g or h 0) and a block without active rows (zeros) included."""
    from ibm_solver.ns.partitioned import _neighbour_values, _pair_values

    rng = np.random.default_rng(7)
    lines = 41
    for inactive in (None, 0, 1):
        ends = np.empty((2, 6, lines))
        ends[:, :2] = rng.standard_normal((2, 2, lines))
        ends[:, 2:] = rng.uniform(-0.45, 0.45, (2, 4, lines))
        ends[:, 2:4, :5] = 0.0
        ends[:, 4:6, 5:10] = 0.0
        if inactive is not None:
            ends[inactive] = 0.0
        expect = np.full((2, 2, lines), np.nan)
        _neighbour_values(ends, False, expect, np.full((17, lines), np.nan))
        lower_end = np.stack([ends[0, 1], ends[0, 5]])
        upper_end = np.stack([ends[1, 0], ends[1, 2]])
        for r in (0, 1):
            out = np.full((2, lines), np.nan)
            _pair_values(lower_end, upper_end, r == 1, out)
            assert np.array_equal(out, expect[r]), (inactive, r)
        assert inactive is not None or np.max(np.abs(expect)) > 0.1


def test_exchange_method_by_ranks_and_periodicity():
    from ibm_solver.ns.partitioned import GATHERED_CHAIN_RANKS, exchange_ends, exchange_method

    assert exchange_method(2, False) == "pair"
    assert exchange_method(2, True) == "gathered"
    assert GATHERED_CHAIN_RANKS == 2 and exchange_method(3, False) == exchange_method(3, True) == "dealt"

    class TwoRanks:
        def Get_size(self):
            return 2

        def Get_rank(self):
            return 0

    for method, periodic in (("pair", True), ("pairs", False)):
        with pytest.raises(ValueError, match="exchange method"):
            exchange_ends(TwoRanks(), np.zeros((6, 3, 4)), periodic, {}, "k", method=method)


def _run_mpi(ranks, extra=()):
    if MPIEXEC is None:
        pytest.skip("mpiexec not found")
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    cmd = [MPIEXEC, "-n", str(ranks), *extra, sys.executable, str(HERE / "mpi_decomposition.py")]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env, cwd=HERE.parent)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert f"MPI CHECKS PASSED on {ranks} ranks" in result.stdout


@pytest.mark.mpi
def test_mpi_two_ranks_match_serial():
    _run_mpi(2)


@pytest.mark.mpi
def test_mpi_four_ranks_match_serial():
    _run_mpi(4)


def test_launcher_divides_the_cores_among_the_ranks_of_a_node():
    from ibm_solver.launcher import local_size, threads_per_rank, world_rank, world_size

    hydra = {"PMI_SIZE": "4", "PMI_RANK": "3", "MPI_LOCALNRANKS": "2"}
    open_mpi = {"OMPI_COMM_WORLD_SIZE": "8", "OMPI_COMM_WORLD_RANK": "5", "OMPI_COMM_WORLD_LOCAL_SIZE": "3"}
    assert (world_size(hydra), world_rank(hydra), local_size(hydra)) == (4, 3, 2)
    assert (world_size(open_mpi), world_rank(open_mpi), local_size(open_mpi)) == (8, 5, 3)
    assert threads_per_rank(hydra, cores=16) == 8
    assert threads_per_rank(open_mpi, cores=16) == 5
    assert threads_per_rank({"MPI_LOCALNRANKS": "4"}, cores=2) == 1
    assert threads_per_rank({}, cores=16) is None   # not under mpiexec: numba's own default


def test_split_lines_block_solve_with_precomputed_pivots():
    """The split Poisson lines' block elimination reads its reciprocal pivots (computed once): with no
    coupling to other blocks it solves (A + lam_a[i] + lam_b[k]) x = c[i, :, k] exactly as a dense solve,
    and the ends hold the solution's first and last rows."""
    from ibm_solver.ns.partitioned import _shifted_block_solve, split_shifted_pivots

    rng = np.random.default_rng(7)
    s, m, t = 3, 9, 5
    lower, upper = -rng.uniform(0.5, 1.5, m), -rng.uniform(0.5, 1.5, m)
    diag = -(lower + upper) - rng.uniform(0.1, 0.5, m)
    lam_a, lam_b = -rng.uniform(0, 2, s), -rng.uniform(0, 2, t)
    pivots = split_shifted_pivots(lam_a, lam_b, lower, diag, upper)
    c = rng.standard_normal((s, m, t))
    original = c.copy()
    ends = np.zeros((6, s, t))
    _shifted_block_solve(c, lower, upper, False, False, ends, pivots)
    for i in range(s):
        for k in range(t):
            a = np.diag(diag + lam_a[i] + lam_b[k]) + np.diag(lower[1:], -1) + np.diag(upper[:-1], 1)
            np.testing.assert_allclose(c[i, :, k], np.linalg.solve(a, original[i, :, k]), rtol=0, atol=1e-12)
            # the first pivot is the reciprocal of the first shifted diagonal entry
            assert pivots[i, 0, k] == 1.0 / (diag[0] + lam_a[i] + lam_b[k])
    assert np.array_equal(ends[0], c[:, 0]) and np.array_equal(ends[1], c[:, -1])
    assert np.all(ends[2:] == 0.0)


@pytest.mark.parametrize("axis", (1, 2))
def test_split_lines_find_the_first_and_last_fixed_rows(axis):
    """The split sweeps' first and last fixed row of each line (the mask read eight bytes at a time, x-slabs
    without a set byte skipped) against numpy, for small bodies (most x-slabs empty), points next to the rows'
    ends and an empty mask."""
    from ibm_solver.ns.partitioned import _fixed_row_ends

    rng = np.random.default_rng(11 + axis)
    shape = (13, 11, 17)
    lanes = tuple(n - 2 for a, n in enumerate(shape) if a != axis)
    rhs = np.zeros(shape)
    for trial in range(60):
        fixed = np.zeros(shape, dtype=bool)
        for _ in range(trial % 4):
            corner = [rng.integers(0, n) for n in shape]
            extent = [rng.integers(1, 4) for _ in shape]
            fixed[tuple(slice(c, c + e) for c, e in zip(corner, extent))] = True
        first = int(rng.integers(1, shape[axis] - 2))
        last = int(rng.integers(first, shape[axis] - 1))
        rows = [slice(1, -1)] * 3
        rows[axis] = slice(first, last + 1)
        lines = np.moveaxis(fixed[tuple(rows)], axis, -1)
        flagged = np.any(lines, axis=-1)
        expect_first = np.where(flagged, first + np.argmax(lines, axis=-1), last + 1)
        expect_last = np.where(flagged, last - np.argmax(lines[..., ::-1], axis=-1), first - 1)
        mask, first_fixed, last_fixed, count = _fixed_row_ends(fixed, rhs, axis, first, last, lanes)
        assert np.array_equal(first_fixed, expect_first), (trial, first, last)
        assert np.array_equal(last_fixed, expect_last), (trial, first, last)
        assert count == int(np.count_nonzero(flagged))
        assert (mask is None) == (count == 0)
    assert _fixed_row_ends(None, rhs, axis, 1, 5, lanes) == (None, None, None, 0)


def _own_elimination(lower, diag, upper, fixed_rows, first, last, couple_low, couple_high):
    """g and h of one line (rows first..last) with its fixed rows as identity rows, eliminated row by row."""
    size = lower.size
    cp, g, h = np.zeros(size), np.zeros(size), np.zeros(size)
    for r in range(first, last + 1):
        keep = 0.0 if r in fixed_rows else 1.0
        lo, d, up = lower[r] * keep, diag[r] * keep + (1.0 - keep), upper[r] * keep
        rg = -lower[first] * keep if (r == first and couple_low) else 0.0
        rh = -upper[last] * keep if (r == last and couple_high) else 0.0
        if r > first:
            d -= lo * cp[r - 1]
            rg -= lo * g[r - 1]
            rh -= lo * h[r - 1]
        inv = 1.0 / d
        cp[r], g[r], h[r] = up * inv, rg * inv, rh * inv
    for r in range(last - 1, first - 1, -1):
        g[r] -= cp[r] * g[r + 1]
        h[r] -= cp[r] * h[r + 1]
    return g, h


@pytest.mark.parametrize("couple_low, couple_high", ((True, True), (False, True), (True, False)))
def test_split_lines_couplings_of_lines_with_fixed_rows(couple_low, couple_high):
    """The coupling solutions g and h of the split lines with fixed rows, one row of g per first fixed row and
    one of h per last fixed row, equal every line's own elimination bit for bit (at weak and strong coupling,
    fixed rows at the block's ends and in runs)."""
    from ibm_solver.ns.partitioned import _masked_couplings

    rng = np.random.default_rng(5)
    size, first, last = 24, 1, 22
    for beta in (2e-4, 0.3, 40.0):
        lower = -beta * rng.uniform(0.5, 1.5, size)
        upper = -beta * rng.uniform(0.5, 1.5, size)
        diag = 1.0 - lower - upper
        lines = [sorted(set(rng.integers(first, last + 1, rng.integers(1, 6)).tolist())) for _ in range(40)]
        lines += [[first], [last], [first, last], list(range(5, 9)), []]
        first_fixed = np.array([[min(rows, default=last + 1) for rows in lines]], dtype=np.int32)
        last_fixed = np.array([[max(rows, default=first - 1) for rows in lines]], dtype=np.int32)
        lane, g_own, h_own = _masked_couplings(lower, diag, upper, first, last, couple_low, couple_high,
                                               first_fixed, last_fixed)
        for n, rows in enumerate(lines):
            if not rows:
                assert lane[0, 0, n] == -1 and lane[1, 0, n] == -1
                continue
            g, h = _own_elimination(lower, diag, upper, set(rows), first, last, couple_low, couple_high)
            assert np.array_equal(g_own[lane[0, 0, n], first:last + 1], g[first:last + 1]), (beta, rows)
            assert np.array_equal(h_own[lane[1, 0, n], first:last + 1], h[first:last + 1]), (beta, rows)
        assert g_own.shape[0] == len({min(r) for r in lines if r})
