"""Batched tridiagonal solves against scipy banded / dense solves, line by line."""
import numpy as np
import pytest
from scipy.linalg import solve_banded

from ibm_solver.ns.tridiagonal import allocate_work, solve_along_axis


def _coefficients(rng, size):
    lower = rng.uniform(-1.0, 1.0, size)
    upper = rng.uniform(-1.0, 1.0, size)
    diag = (np.abs(lower) + np.abs(upper) + rng.uniform(0.5, 1.5, size)) * rng.choice([-1.0, 1.0], size)
    return lower, diag, upper


def _reference_line(lower, diag, upper, b, lo, hi, periodic, fixed_line):
    """Solve one line with the dense / banded reference; returns x[lo..hi]."""
    n = hi - lo + 1
    lw, dg, up = lower[lo:hi + 1].copy(), diag[lo:hi + 1].copy(), upper[lo:hi + 1].copy()
    if fixed_line is not None:
        f = fixed_line[lo:hi + 1].astype(bool)
        lw[f], up[f], dg[f] = 0.0, 0.0, 1.0
    if not periodic:
        ab = np.zeros((3, n))
        ab[0, 1:] = up[:-1]
        ab[1] = dg
        ab[2, :-1] = lw[1:]
        return solve_banded((1, 1), ab, b[lo:hi + 1])
    a = np.zeros((n, n))
    for m in range(n):
        a[m, m] += dg[m]
        a[m, (m - 1) % n] += lw[m]
        a[m, (m + 1) % n] += up[m]
    return np.linalg.solve(a, b[lo:hi + 1])


def _check(axis, shape, lo, hi, periodic, with_fixed, seed, use_work=True):
    rng = np.random.default_rng(seed)
    size = shape[axis]
    lower, diag, upper = _coefficients(rng, size)
    rhs = rng.standard_normal(shape)
    fixed = (rng.random(shape) < 0.2) if with_fixed else None
    original = rhs.copy()
    work = allocate_work(shape) if use_work else None
    solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=fixed, work=work)

    moved = np.moveaxis(rhs, axis, 0)
    orig = np.moveaxis(original, axis, 0)
    fix = np.moveaxis(fixed, axis, 0) if with_fixed else None
    n_a, n_b = moved.shape[1] - 2, moved.shape[2] - 2
    worst = 0.0
    for a in range(1, n_a + 1):
        for b in range(1, n_b + 1):
            ref = _reference_line(lower, diag, upper, orig[:, a, b], lo, hi, periodic,
                                  None if fix is None else fix[:, a, b])
            got = moved[lo:hi + 1, a, b]
            worst = max(worst, np.max(np.abs(got - ref)) / max(1.0, np.max(np.abs(ref))))
    assert worst < 1e-12
    # rows outside lo..hi and halo lines are untouched
    untouched = np.ones(moved.shape, dtype=bool)
    untouched[lo:hi + 1, 1:-1, 1:-1] = False
    assert np.array_equal(moved[untouched], orig[untouched])
    if with_fixed:  # fixed rows keep their right-hand side
        f = fix.astype(bool) & ~untouched
        assert np.array_equal(moved[f], orig[f])


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("with_fixed", [False, True])
def test_matches_reference(axis, periodic, with_fixed):
    shape = [7, 9, 8]
    shape[axis] = 13
    seed = 100 * axis + 10 * periodic + with_fixed
    _check(axis, tuple(shape), 1, shape[axis] - 2, periodic, with_fixed, seed)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("with_fixed", [False, True])
def test_partial_range(axis, periodic, with_fixed):
    """Rows lo..hi a strict subset (e.g. face unknowns 1..n-1); many lines so that z uses several tiles."""
    shape = [6, 37, 5]
    shape[axis] = 12
    _check(axis, tuple(shape), 2, shape[axis] - 3, periodic, with_fixed, 7 + axis, use_work=False)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_short_lines(axis, periodic, n):
    """One, two and three unknowns per line (the 2D grid's single periodic z cell)."""
    shape = [5, 6, 4]
    shape[axis] = n + 2
    _check(axis, tuple(shape), 1, n, periodic, False, 3 * n + axis)
    _check(axis, tuple(shape), 1, n, periodic, True, 3 * n + axis + 50)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("with_fixed", [False, True])
@pytest.mark.parametrize("shape", [(42, 71, 3), (71, 42, 3), (9, 5, 3)])
def test_two_dimensional_sweeps_match_the_reference(axis, periodic, with_fixed, shape):
    """One z plane (a 2D problem): the lines of the plane's other axis run as lanes, in blocks over the
    threads; every row range and periodicity, identity rows, halos untouched."""
    seed = 300 + 100 * axis + 10 * periodic + with_fixed + shape[0]
    _check(axis, shape, 1, shape[axis] - 2, periodic, with_fixed, seed)
    _check(axis, shape, 2, shape[axis] - 3, periodic, with_fixed, seed + 1, use_work=False)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("periodic, fixed_kind", [(False, "none"), (True, "none"), (False, "box"), (False, "scatter")])
def test_two_dimensional_sweeps_have_the_digits_of_a_three_dimensional_slab(axis, periodic, fixed_kind):
    """The plane's lines come out bit for bit as the same lines in a grid of two z cells, whose sweeps run
    slab by slab (non-periodic lines with fixed rows: the one-pass mixed kernel; without: the shared
    factors)."""
    rng = np.random.default_rng(40 + axis + 2 * periodic)
    shape = (38, 53, 3)
    lower, diag, upper = _coefficients(rng, shape[axis])
    rhs = rng.standard_normal(shape)
    fixed = np.zeros(shape, dtype=bool)
    if fixed_kind == "box":
        fixed[10:16, 20:24, 1] = True
    elif fixed_kind == "scatter":
        fixed[:, :, 1] = rng.random(shape[:2]) < 0.03
    lo, hi = 1, shape[axis] - 2
    add = rng.standard_normal(shape)

    def thick(a):   # (38, 53, 4): the plane k = 1 as both interior planes k = 1, 2
        return np.concatenate((a[:, :, :2], a[:, :, 1:]), axis=2)

    thick_rhs, thick_fixed, add3 = thick(rhs), thick(fixed), thick(add)
    mask = fixed if fixed_kind != "none" else None
    mask3 = thick_fixed if fixed_kind != "none" else None
    solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=mask, work=allocate_work(shape),
                     add_to=add)
    solve_along_axis(axis, lower, diag, upper, thick_rhs, lo, hi, periodic, fixed=mask3,
                     work=allocate_work(thick_rhs.shape), add_to=add3)
    assert np.array_equal(add[:, :, 1], add3[:, :, 1]) and np.array_equal(add[:, :, 1], add3[:, :, 2])


def test_bad_arguments():
    rhs = np.zeros((5, 5, 5))
    c = np.ones(5)
    with pytest.raises(ValueError):
        solve_along_axis(3, c, c, c, rhs, 1, 3, False)
    with pytest.raises(ValueError):
        solve_along_axis(0, c, c, c, rhs, 0, 3, False)
    with pytest.raises(ValueError):
        solve_along_axis(0, np.ones(4), c, c, rhs, 1, 3, False)
    with pytest.raises(ValueError):
        solve_along_axis(0, c, c, c, rhs, 1, 3, False, work=np.empty(10))


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("with_fixed", [False, True])
def test_add_to_adds_the_solution_in_the_same_pass(axis, periodic, with_fixed):
    """add_to += x on rows lo..hi of lines 1..N, nothing elsewhere; x equals the plain solve's."""
    shape = (9, 8, 11)
    rng = np.random.default_rng(7 + axis)
    lower, diag, upper = _coefficients(rng, shape[axis])
    rhs = rng.standard_normal(shape)
    fixed = (rng.random(shape) < 0.2) if with_fixed else None
    lo, hi = 2, shape[axis] - 3
    x = rhs.copy()
    solve_along_axis(axis, lower, diag, upper, x, lo, hi, periodic, fixed=fixed)
    base = rng.standard_normal(shape)
    target = base.copy()
    solve_along_axis(axis, lower, diag, upper, rhs.copy(), lo, hi, periodic, fixed=fixed,
                     work=allocate_work(shape), add_to=target)
    box = [slice(1, n - 1) for n in shape]
    box[axis] = slice(lo, hi + 1)
    box = tuple(box)
    np.testing.assert_allclose(target[box], base[box] + x[box], rtol=0, atol=1e-13)
    outside = np.ones(shape, dtype=bool)
    outside[box] = False
    assert np.array_equal(target[outside], base[outside])
    with pytest.raises(ValueError):
        solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, add_to=rhs)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("periodic", [False, True])
def test_fixed_rows_in_a_small_box_match_the_reference(axis, periodic):
    """Fixed rows only in a sub-box (as around an immersed body): the lines without fixed rows take the
    shared factors, the others per-line factors; every line must match the dense reference."""
    shape = (10, 21, 19)
    rng = np.random.default_rng(11 + axis)
    lower, diag, upper = _coefficients(rng, shape[axis])
    rhs = rng.standard_normal(shape)
    fixed = np.zeros(shape, dtype=bool)
    fixed[3:6, 7:12, 5:9] = rng.random((3, 5, 4)) < 0.5
    lo, hi = 1, shape[axis] - 2
    original = rhs.copy()
    solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=fixed, work=allocate_work(shape))
    moved, orig, fix = (np.moveaxis(a, axis, 0) for a in (rhs, original, fixed))
    worst = 0.0
    for a in range(1, moved.shape[1] - 1):
        for b in range(1, moved.shape[2] - 1):
            ref = _reference_line(lower, diag, upper, orig[:, a, b], lo, hi, periodic, fix[:, a, b])
            worst = max(worst, np.max(np.abs(moved[lo:hi + 1, a, b] - ref)) / max(1.0, np.max(np.abs(ref))))
    assert worst < 1e-12


@pytest.mark.parametrize("periodic", [(False, False), (True, False), (False, True), (True, True)])
@pytest.mark.parametrize("fixed_kind", ["none", "box", "random"])
def test_fused_y_then_z_sweeps_equal_two_separate_sweeps(periodic, fixed_kind):
    from ibm_solver.ns.tridiagonal import solve_along_axes12
    shape = (7, 13, 12)
    rng = np.random.default_rng(3)
    coef = [_coefficients(rng, shape[a]) for a in (1, 2)]
    ranges = [(1, shape[1] - 3), (2, shape[2] - 2)]
    rhs = rng.standard_normal(shape)
    fixed = None
    if fixed_kind == "box":
        fixed = np.zeros(shape, dtype=bool)
        fixed[2:4, 4:8, 3:7] = True
    elif fixed_kind == "random":
        fixed = rng.random(shape) < 0.2
    expect = rhs.copy()
    for n, a in enumerate((1, 2)):
        solve_along_axis(a, *coef[n], expect, *ranges[n], periodic[n], fixed=fixed)
    got = rhs.copy()
    base = rng.standard_normal(shape)
    target = base.copy()
    solve_along_axes12((*coef[0], *ranges[0], periodic[0]), (*coef[1], *ranges[1], periodic[1]), got,
                       fixed=fixed, work=allocate_work(shape))
    solve_along_axes12((*coef[0], *ranges[0], periodic[0]), (*coef[1], *ranges[1], periodic[1]), rhs.copy(),
                       fixed=fixed, add_to=target)
    inner = (slice(1, -1), slice(1, -1), slice(1, -1))
    np.testing.assert_allclose(got[inner], expect[inner], rtol=0, atol=1e-13)
    np.testing.assert_allclose(target[inner], base[inner] + _sweep_box(expect, ranges)[inner], rtol=0, atol=1e-13)


def _sweep_box(solution, ranges):
    """What add_to receives from a y-then-z sweep: the solution on the z rows ranges[1] of every
    interior line, zero elsewhere."""
    out = np.zeros_like(solution)
    out[:, :, ranges[1][0]:ranges[1][1] + 1] = solution[:, :, ranges[1][0]:ranges[1][1] + 1]
    out[:, 0] = out[:, -1] = 0.0
    out[0] = out[-1] = 0.0
    return out


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3, 14])
@pytest.mark.parametrize("na, nb", [(5, 37), (1, 37)])
def test_shifted_lines_match_the_reference(periodic, n, na, nb):
    """Lines along the last axis of a (na, nb, n) array, diagonal shifted by lam_a[p] + lam_b[q]
    (the Poisson solver's z lines, and with na = 1 its 2D y lines); several tiles and chunks, a partial
    last tile, the chunks' runs of (p, tile) pairs crossing from one p to the next or within one p."""
    from ibm_solver.ns.tridiagonal import solve_shifted_lines
    rng = np.random.default_rng(20 + n + 100 * periodic + na)
    tile = 16
    lower, diag, upper = _coefficients(rng, n)
    lam_a, lam_b = rng.uniform(-0.3, 0.3, na), rng.uniform(-0.3, 0.3, nb)
    c = rng.standard_normal((na, nb, n))
    original = c.copy()
    tiles = np.empty((3, (3 * n + 1) * tile))
    solve_shifted_lines(c, lam_a, lam_b, lower, diag, upper, periodic, tiles, tile)

    def pad(a):   # rows 0..n-1 as the rows 1..n of a halo line
        return np.concatenate(([0.0], a, [0.0]))

    worst = 0.0
    for p in range(na):
        for q in range(nb):
            shifted = diag + lam_a[p] + lam_b[q]
            ref = _reference_line(pad(lower), pad(shifted), pad(upper), pad(original[p, q]), 1, n, periodic, None)
            worst = max(worst, np.max(np.abs(c[p, q] - ref)) / max(1.0, np.max(np.abs(ref))))
    assert worst < 1e-12
    with pytest.raises(ValueError):
        solve_shifted_lines(c, lam_a, lam_b, lower, diag, upper, periodic, tiles[:, :-1], tile)
    # the same lines with their reciprocal pivots computed once: the same digits (non-periodic lines only)
    from ibm_solver.ns.tridiagonal import shifted_pivots
    pivots = shifted_pivots(lam_a, lam_b, lower, diag, upper, tile)
    assert pivots.shape == (na, 3, n, tile) and np.all(pivots[:, -1, :, nb % tile:] == 0.0)
    again = original.copy()
    if periodic:
        with pytest.raises(ValueError, match="non-periodic"):
            solve_shifted_lines(again, lam_a, lam_b, lower, diag, upper, periodic, tiles, tile, pivots)
    else:
        solve_shifted_lines(again, lam_a, lam_b, lower, diag, upper, periodic, tiles, tile, pivots)
        assert np.array_equal(again, c)
        with pytest.raises(ValueError, match="pivots must be"):
            solve_shifted_lines(again, lam_a, lam_b, lower, diag, upper, periodic, tiles, tile, pivots[:, :2])


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("n", [2, 3, 14])
@pytest.mark.parametrize("na, nb", [(7, 9), (1, 70), (2, 45)])
def test_shifted_lines_along_the_first_axis_match_the_reference(periodic, n, na, nb):
    """Lines along the first axis of an (n, na, nb) array, diagonal shifted by lam_a[j] + lam_b[k] (the
    Poisson solver's x lines, and with na = 1 its 2D x lines); more j than chunks, or fewer j than
    threads and the lanes in blocks (``lane_blocks``)."""
    from ibm_solver.ns.tridiagonal import lane_blocks, shifted_axis0_scratch, solve_shifted_lines_axis0
    rng = np.random.default_rng(40 + n + 100 * periodic + na)
    assert (lane_blocks(na, nb) > 1) == (nb >= 32)   # blocks of at least 16 lanes, fewer j than threads
    lower, diag, upper = _coefficients(rng, n)
    lam_a, lam_b = rng.uniform(-0.3, 0.3, na), rng.uniform(-0.3, 0.3, nb)
    c = rng.standard_normal((n, na, nb))
    original = c.copy()
    scratch = shifted_axis0_scratch(c.shape, 3)
    solve_shifted_lines_axis0(c, lam_a, lam_b, lower, diag, upper, periodic, scratch)

    def pad(a):
        return np.concatenate(([0.0], a, [0.0]))

    worst = 0.0
    for j in range(na):
        for k in range(nb):
            shifted = diag + lam_a[j] + lam_b[k]
            ref = _reference_line(pad(lower), pad(shifted), pad(upper), pad(original[:, j, k]), 1, n, periodic,
                                  None)
            worst = max(worst, np.max(np.abs(c[:, j, k] - ref)) / max(1.0, np.max(np.abs(ref))))
    assert worst < 1e-12
    with pytest.raises(ValueError):
        solve_shifted_lines_axis0(c, lam_a, lam_b, lower, diag, upper, periodic, scratch[:, :-1])
    from ibm_solver.ns.tridiagonal import shifted_pivots_axis0
    pivots = shifted_pivots_axis0(lam_a, lam_b, lower, diag, upper)
    again = original.copy()
    if periodic:
        with pytest.raises(ValueError, match="non-periodic"):
            solve_shifted_lines_axis0(again, lam_a, lam_b, lower, diag, upper, periodic, scratch, pivots)
    else:
        solve_shifted_lines_axis0(again, lam_a, lam_b, lower, diag, upper, periodic, scratch, pivots)
        assert np.array_equal(again, c)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_lines_without_fixed_rows_keep_their_digits_beside_fixed_lines(axis):
    """The kernels find fixed rows by words of eight mask bytes, so a line next to a fixed one may take the
    per-lane kernels: every line without fixed rows must come out bit for bit as without any mask, and a
    mask set only outside the solved rows and lines (halos, rows beyond lo..hi) changes no digit."""
    shape = (14, 17, 19)
    rng = np.random.default_rng(5 + axis)
    lower, diag, upper = _coefficients(rng, shape[axis])
    rhs = rng.standard_normal(shape)
    lo, hi = 2, shape[axis] - 3
    plain = rhs.copy()
    solve_along_axis(axis, lower, diag, upper, plain, lo, hi, False, work=allocate_work(shape))
    fixed = np.zeros(shape, dtype=bool)
    fixed[5:8, 6:9, 7:10] = True
    masked = rhs.copy()
    solve_along_axis(axis, lower, diag, upper, masked, lo, hi, False, fixed=fixed, work=allocate_work(shape))
    line_fixed = np.moveaxis(fixed, axis, 0)[lo:hi + 1].any(axis=0)
    moved_plain, moved_masked = np.moveaxis(plain, axis, 0), np.moveaxis(masked, axis, 0)
    free = ~line_fixed[1:-1, 1:-1]
    assert free.sum() > 0 and (~free).sum() > 0
    assert np.array_equal(moved_masked[:, 1:-1, 1:-1][:, free], moved_plain[:, 1:-1, 1:-1][:, free])
    outside = np.zeros(shape, dtype=bool)
    outside[0], outside[-1], outside[:, 0], outside[:, -1], outside[:, :, 0], outside[:, :, -1] = (True,) * 6
    index = [slice(None)] * 3
    index[axis] = slice(0, lo)
    outside[tuple(index)] = True
    halo_only = rhs.copy()
    solve_along_axis(axis, lower, diag, upper, halo_only, lo, hi, False, fixed=outside, work=allocate_work(shape))
    assert np.array_equal(halo_only, plain)


@pytest.mark.parametrize("rows", [(1, 4), (4, 9), (9, 12)])
def test_fixed_lines_have_the_same_digits_in_every_layout(rows):
    """The same lines laid along axis 0, 1 or 2 (the slabs, whose own factors span a slab's lanes with fixed
    rows, and the tiles of the contiguous axis, whose span is the tile's lines) come out bit for bit the
    same, with the fixed rows starting at the first solved row, inside the lines or near their end."""
    n, lanes = 13, (9, 11)
    rng = np.random.default_rng(17 + rows[0])
    lower, diag, upper = _coefficients(rng, n)
    rhs = rng.standard_normal((n,) + lanes)
    fixed = np.zeros(rhs.shape, dtype=bool)
    fixed[rows[0]:rows[1], 3:6, 2:9] = rng.random((rows[1] - rows[0], 3, 7)) < 0.6
    fixed[rows[0], 4, 4] = True
    results = []
    for axis in range(3):
        order = {0: (0, 1, 2), 1: (1, 0, 2), 2: (1, 2, 0)}[axis]   # moves the line axis to ``axis``
        x = np.transpose(rhs, order).copy()
        f = np.transpose(fixed, order).copy()
        solve_along_axis(axis, lower, diag, upper, x, 1, n - 2, False, fixed=f, work=allocate_work(x.shape))
        results.append(np.transpose(x, np.argsort(order)))
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


def _viscous_rows(size, ratio):
    """Rows of an implicit viscous sweep on a stretched axis: 1 + beta (L) with beta / dx^2 about ``ratio``."""
    widths = 1.0 + 0.5 * np.sin(np.linspace(0.0, 3.0, size))
    lower = -ratio / widths
    upper = -ratio / np.roll(widths, -1)
    return lower, 1.0 - lower - upper, upper


def _own_factors_throughout(lower, diag, upper, rhs, fixed, lo, hi):
    """Lines along axis 0 of ``rhs`` with every lane's own factors over the whole line (the per-lane
    kernel): the reference digits of the masked sweeps."""
    from ibm_solver.ns import tridiagonal

    n = rhs.shape[0]
    x = rhs.reshape(n, 1, -1).copy()
    mask = fixed.reshape(n, 1, -1).astype(np.float64)
    cp, q = np.zeros_like(x), np.zeros_like(x)
    line = (lo, hi, hi, False, lower, diag, upper)
    tridiagonal._own_lines(x, 0, False, mask, cp, q, 0, x.shape[2] - 1, line, x, False)
    return x.reshape(rhs.shape)


@pytest.mark.parametrize("ratio", [2e-4, 0.3, 40.0])
def test_masked_sweeps_have_the_digits_of_own_factors_throughout(ratio):
    """Lanes with fixed rows take their own factors only from the slab's first fixed row to where those
    factors are the shared ones again (which after an identity row takes a few rows for weak coupling and
    many for strong): along axis 0, 1 and 2 the lines come out bit for bit as with every lane's own factors
    over the whole line."""
    n, lanes = 40, (9, 11)
    rng = np.random.default_rng(5)
    lower, diag, upper = _viscous_rows(n, ratio)
    rhs = rng.standard_normal((n,) + lanes)
    fixed = np.zeros(rhs.shape, dtype=bool)
    fixed[14:18, 3:6, 2:9] = rng.random((4, 3, 7)) < 0.5
    fixed[16, 4, 4] = fixed[30, 2, 3] = True
    expected = _own_factors_throughout(lower, diag, upper, rhs, fixed, 1, n - 2)
    interior = (slice(1, n - 1), slice(1, lanes[0] - 1), slice(1, lanes[1] - 1))
    for axis in range(3):
        order = {0: (0, 1, 2), 1: (1, 0, 2), 2: (1, 2, 0)}[axis]
        x = np.transpose(rhs, order).copy()
        f = np.transpose(fixed, order).copy()
        solve_along_axis(axis, lower, diag, upper, x, 1, n - 2, False, fixed=f, work=allocate_work(x.shape))
        got = np.transpose(x, np.argsort(order))
        assert np.array_equal(got[interior], expected[interior]), axis


def test_own_factors_meet_the_shared_ones_a_few_rows_after_a_fixed_row():
    """For the weak coupling of a high-Reynolds-number viscous sweep the factors restarted after a fixed row
    equal the shared ones bit for bit within a few rows (own_end of the factors), so the lanes through a thin
    body take their own factors over a few rows, not to the end of the line; for strong coupling later."""
    from ibm_solver.ns.tridiagonal import _prepare

    n = 200
    for ratio, most in ((2e-4, 4), (40.0, n)):
        lower, diag, upper = _viscous_rows(n, ratio)
        _, factors = _prepare(lower, diag, upper, 1, n - 2, False, np.empty(4 * (n + 2)))
        own_end = factors[4][1:n - 1]
        rows = np.arange(1, n - 1)
        assert np.all(own_end >= rows) and np.all(np.diff(own_end) >= 0)
        assert own_end[0] >= 2 and np.max(own_end - rows) <= most
    assert np.max(own_end - rows) > 4   # strong coupling: own factors over more rows


def test_fixed_span_finds_the_rows_and_columns_of_every_set_value():
    """The mask scan (blocks of words ORed, single bytes read only between the first and the last nonzero
    block) returns the span of the set values of a row and column range, wherever they lie relative to the
    words and blocks, and an empty span where the range holds none."""
    from ibm_solver.ns.tridiagonal import _checked_mask, _fixed_span

    rng = np.random.default_rng(11)
    rows, row_bytes = 37, 29
    for trial in range(200):
        mask = np.zeros((rows, 1, row_bytes), dtype=np.uint8)
        for _ in range(int(rng.integers(0, 4))):
            mask[rng.integers(0, rows), 0, rng.integers(0, row_bytes)] = 1
        r0, r1 = sorted(int(v) for v in rng.integers(0, rows - 1, 2))
        c0, c1 = sorted(int(v) for v in rng.integers(0, row_bytes, 2))
        _, _, words = _checked_mask(mask, np.zeros(mask.shape))
        rmin, rmax, cmin, cmax = _fixed_span(words, mask, 0, 0, row_bytes, r0, r1, c0, c1)
        r, c = np.nonzero(mask[r0:r1 + 1, 0, c0:c1 + 1])
        if r.size == 0:
            assert rmin > rmax and cmin > cmax, trial
        else:
            assert (rmin, rmax, cmin, cmax) == (r.min() + r0, r.max() + r0, c.min() + c0, c.max() + c0), trial
