"""Batched tridiagonal solves (Thomas algorithm) along one axis of a 3D halo-layout array.

Every line of the array along ``axis`` (all indices ``1..N`` of the two other axes) is solved for

    lower[m] x[m-1] + diag[m] x[m] + upper[m] x[m+1] = rhs[m],   m = lo..hi,

with coefficients shared by all lines (1D arrays indexed by the array index along ``axis``).

* Non-periodic: ``x[lo-1] = x[hi+1] = 0``; ``lower[lo]`` and ``upper[hi]`` are ignored.
* Periodic: ``x[lo-1]`` is ``x[hi]`` and ``x[hi+1]`` is ``x[lo]``.  The cyclic system is reduced to
  the tridiagonal system of rows ``lo..hi-1`` with ``x[hi]`` as a parameter
  (``x = p + x[hi] q``); the last row then gives ``x[hi]``.
* ``fixed`` rows are identity rows (``x[m] = rhs[m]``) without coupling to their neighbours.

The kernel family.  Both line kernels solve *lanes* of a 3D C-contiguous array ``x``: lane ``k`` of
row ``m`` is ``x[m, j, k]``, so the lanes of one row are contiguous and the inner loops run across
lanes (vectorized).  :func:`_lines_view` gives the halo-layout array in that form.  The lane and
transpose indices are unsigned: numba wraps a negative signed index around, and where a loop starts at a
run-time value LLVM cannot drop that select from the loop.

* :func:`_shared_lines`: the elimination factors are the same for every lane; :func:`_factor`
  computes them once per call (O(n)).
* :func:`_own_lines`: every lane has its own factors, kept in ``work``; its rows are modified per
  lane, either to identity rows by a mask (``fixed``) or by a shift of the diagonal (the z lines of
  :mod:`ibm_solver.ns.poisson`, :func:`solve_shifted_lines`).
* :func:`_mixed_lines`: both in one pass over the rows, own factors on a span of lanes and the shared
  ones on the rest (a slab or tile whose fixed rows lie in a few lanes, non-periodic); every lane takes the
  shared factors up to the slab's first fixed row, where the own ones are the same numbers, and again from
  where the own factors, restarted after the last fixed row, meet the shared ones bit for bit (a few rows
  for the weak coupling of a viscous sweep at high Reynolds number; :func:`_factor` tabulates where).
* :func:`_pivoted_lines`: every lane with its own factors, read as reciprocal pivots computed once
  (:func:`shifted_pivots`, :func:`shifted_pivots_axis0`: the Poisson solver's non-periodic lines, whose
  shifted rows do not change between solves), the digits of :func:`_own_lines`.

The fixed rows are found by reading the mask eight bytes at a time (:func:`_bytes_set`, :func:`_fixed_span`):
a slab, tile or row without a set word takes the shared factors, and only inside set words are single bytes
read.  A slab of lines along axis 1 and a tile, whose mask rows lie next to each other in memory, are scanned
as one range of words; for the lines along axis 0, whose rows lie a whole x-slab apart, the rows of the mask
holding a set word are first marked in one pass in memory order (:func:`_mark_rows`).

Two layouts map the lines of the halo-layout array onto lanes:

* :func:`_slab_lines`: lines along axis 0 or 1.  The lanes are the contiguous index k of one slab
  (fixed j for axis 0, fixed i for axis 1).
* :func:`_slab_tiles`: lines along the contiguous axis 2, in tiles of ``tile`` lines of one x-slab
  copied (transposed) into ``work``.

A line without fixed rows gives the same digits whichever kernel solves it.  ``add_to`` is added in
the same pass: in the slabs as each row's value becomes final, in the tiles as they are copied back.

``work`` is a flat float64 scratch array of at least :func:`work_size` ``(rhs.shape)`` elements
(see :func:`allocate_work`); passing one makes a call allocate nothing but O(1) objects.
"""
from __future__ import annotations

import numba as nb
import numpy as np

_TILE = 16          # lines per tile along the contiguous axis (no fixed rows)
_TILE_FIXED = 16    # lines per tile along the contiguous axis (with fixed rows: three tiles)

_SPAN_WORDS = 16    # mask words ORed per block where a range of rows is scanned (:func:`_fixed_span`)

_JIT = dict(cache=True, error_model="numpy")


def work_size(shape: tuple[int, int, int]) -> int:
    """Number of float64 elements ``work`` needs for a halo-layout array of ``shape``: two
    field-sized slabs (per-lane elimination factors or tiles; each slab of lines has its own region
    of ``2 rows shape[2]`` elements, rows = shape[axis] along axes 0 and 1, shape[1] for the tiles
    of axis 2), four 1D rows of the factors (:func:`_prepare`), and the (shape[0], shape[1]) bytes of
    the mask's row flags (:func:`_row_flags`)."""
    s0, s1, _ = shape
    return _flags_start(shape) + -(-s0 * s1 // 8)


def _flags_start(shape):
    """Where the row flags (:func:`_row_flags`) begin in ``work``: after the slabs and coefficient rows."""
    s0, s1, s2 = shape
    return 2 * s0 * s1 * s2 + 4 * (max(shape) + 2)


def allocate_work(shape: tuple[int, int, int]) -> np.ndarray:
    """A scratch array for :func:`solve_along_axis` on arrays of ``shape`` (flat float64)."""
    return np.empty(work_size(shape))


# --------------------------------------------------------------------------- public entry points

def solve_along_axis(axis: int, lower: np.ndarray, diag: np.ndarray, upper: np.ndarray,
                     rhs: np.ndarray, lo: int, hi: int, periodic: bool,
                     fixed: np.ndarray | None = None, work: np.ndarray | None = None,
                     add_to: np.ndarray | None = None) -> None:
    """Solve in place, along ``axis`` of the 3D halo-layout array ``rhs``, for every line (all
    indices 1..N of the two other axes, N = shape - 2), the systems

        lower[i] x[i-1] + diag[i] x[i] + upper[i] x[i+1] = rhs[i]   for i = lo..hi.

    lower/diag/upper: 1D float64, length ``rhs.shape[axis]``, indexed by the array index along
    ``axis``, shared by every line.  Non-periodic: ``x[lo-1] = x[hi+1] = 0`` (the caller folds
    boundary terms into diag/rhs).  Periodic: the system wraps (``x[lo-1]`` is ``x[hi]``,
    ``x[hi+1]`` is ``x[lo]``).  ``fixed``: optional bool/uint8 array of ``rhs.shape``; rows where it
    is true are identity rows (``x[i] = rhs[i]``) and do not couple to neighbours.
    ``work``: optional flat float64 scratch of at least ``work_size(rhs.shape)`` elements.
    Entries of ``rhs`` outside rows lo..hi and outside lines 1..N are left untouched.
    ``add_to``: optional C-contiguous float64 array of ``rhs``'s shape; the solution is added to it
    (rows lo..hi, lines 1..N) in the same pass, and ``rhs``'s rows lo..hi are then left unspecified
    (the solution or the right-hand side).  Used to fuse ``u += du`` into the last implicit sweep.
    """
    _check_rhs(rhs)
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, not {axis}")
    size = rhs.shape[axis]
    if not (1 <= lo <= hi <= size - 2):
        raise ValueError(f"need 1 <= lo <= hi <= {size - 2}, got lo={lo}, hi={hi}")
    lower = _coefficients(lower, size, "lower")
    diag = _coefficients(diag, size, "diag")
    upper = _coefficients(upper, size, "upper")
    work = _checked_work(work, rhs.shape)
    target, accumulate = _checked_target(add_to, rhs)
    mask, has_mask, words = _checked_mask(fixed, rhs)
    s0, s1, s2 = rhs.shape

    if periodic and lo == hi:
        strides = (s1 * s2, s2, 1)
        a, b = (n for n in range(3) if n != axis)
        _single_unknown(rhs.reshape(-1), lo * strides[axis], rhs.shape[a] - 2, strides[a], rhs.shape[b] - 2,
                        strides[b], lower[lo] + diag[lo] + upper[lo], mask.reshape(-1), has_mask)
        if accumulate:
            box = [slice(1, n - 1) for n in rhs.shape]
            box[axis] = slice(lo, hi + 1)
            add_to[tuple(box)] += rhs[tuple(box)]
        return
    line, factors = _prepare(lower, diag, upper, lo, hi, periodic, work[2 * rhs.size:])
    if s2 == 3 and axis < 2:
        plane, target_plane = _plane_lanes(rhs, axis), _plane_lanes(target, axis)
        blocks = lane_blocks(1, plane.shape[2] - 2)
        if has_mask:
            _sweep_plane_masked(plane, _plane_lanes(mask, axis), line, factors, work, target_plane, accumulate,
                                blocks)
        else:
            _sweep_plane(plane, line, factors, target_plane, accumulate, blocks)
        return
    view = 0 if axis == 0 else 1
    y, target = _lines_view(rhs, view), _lines_view(target, view)
    if has_mask:
        mask = _lines_view(mask, view)
    if axis < 2:
        rows_set = _NO_ROWS
        if has_mask and axis == 0:
            rows_set = _row_flags(work, rhs.shape)
            _mark_rows(words, s1, s2, rows_set)
        _sweep_slabs(y, mask, has_mask, words, rows_set, axis, rhs.shape[axis], line, factors, work, target,
                     accumulate)
    else:
        _sweep_tiles(y, s0, s1, mask, has_mask, words, line, factors, work, _tile_sizes(s1), target, accumulate)


def solve_along_axes12(y, z, rhs: np.ndarray, fixed: np.ndarray | None = None,
                       work: np.ndarray | None = None, add_to: np.ndarray | None = None) -> None:
    """Two sweeps in one pass over memory: :func:`solve_along_axis` along axis 1, then along axis 2.

    ``y`` and ``z`` are ``(lower, diag, upper, lo, hi, periodic)`` of each sweep (as in
    :func:`solve_along_axis`); ``fixed``, ``work`` and ``add_to`` as there (``add_to`` applies to the
    axis-2 result).  Each x-slab ``rhs[i]`` is solved along y and then along z while it is in cache.
    The result equals the two separate calls (same arithmetic).  A periodic axis needs ``lo < hi``.
    """
    _check_rhs(rhs)
    work = _checked_work(work, rhs.shape)
    prepared = [_prepared_sweep(1, y, rhs), _prepared_sweep(2, z, rhs)]
    mask, has_mask, words = _checked_mask(fixed, rhs)
    target, accumulate = _checked_target(add_to, rhs)
    s0, s1, s2 = rhs.shape
    y, target = _lines_view(rhs, 1), _lines_view(target, 1)
    if has_mask:
        mask = _lines_view(mask, 1)
    _sweep_axes12(y, s0, s1, mask, has_mask, words, *prepared[0], *prepared[1], work, _tile_sizes(s1), target,
                  accumulate)


def solve_shifted_lines(c: np.ndarray, lam_a: np.ndarray, lam_b: np.ndarray, lower: np.ndarray,
                        diag: np.ndarray, upper: np.ndarray, periodic: bool, tiles: np.ndarray,
                        tile: int, pivots: np.ndarray | None = None) -> None:
    """Solve in place, for every line (p, q) of ``c`` (C-contiguous float64, shape (na, nb, n),
    lines along the contiguous last axis, no halo), the system

        lower[k] x[k-1] + (diag[k] + lam_a[p] + lam_b[q]) x[k] + upper[k] x[k+1] = c[p, q, k],

    k = 0..n-1 (periodic: wrapping, as in :func:`solve_along_axis`).  lower/diag/upper: float64
    length n; lam_a (na,), lam_b (nb,): the per-line diagonal shifts.  ``tiles``: float64 scratch of
    shape (chunks, (3 n + 1) tile), one row per parallel chunk of the (p, tile) pairs (values,
    elimination factors, periodic correction, shifts of ``tile`` lines).  ``pivots``: optional
    :func:`shifted_pivots` of the same lines and ``tile`` (non-periodic lines only): the elimination then
    reads them instead of computing its factors, with the same digits.  A singular line (zero shift and
    singular rows) gives non-finite values; the caller replaces it."""
    na, nbl, n = c.shape
    line, lam_a, lam_b = _shifted_line(c, n, na, nbl, lam_a, lam_b, lower, diag, upper, periodic)
    _check_scratch(tiles, (3 * n + 1) * tile, "tiles")
    if pivots is None:
        _shifted_lines(c.reshape(na * nbl, 1, n), nbl, lam_a, lam_b, line, tiles, tile)
        return
    _check_pivots(pivots, (na, -(-nbl // tile), n, tile), periodic)
    _pivoted_tiles(c.reshape(na * nbl, 1, n), nbl, line, pivots, tiles, tile)


def shifted_pivots(lam_a: np.ndarray, lam_b: np.ndarray, lower: np.ndarray, diag: np.ndarray, upper: np.ndarray,
                   tile: int) -> np.ndarray:
    """The reciprocal pivots of the non-periodic lines of :func:`solve_shifted_lines` (p, q): a float64 array
    (na, ceil(nb / tile), n, tile), [p, t, k, b] for line q = t tile + b (zero past nb), row k.  Pivot k of
    a line is 1 / (diag[k] + lam_a[p] + lam_b[q] - lower[k] upper[k-1] r_{k-1}), r_{k-1} the previous one:
    the elimination's own factors, computed once where the operator does not change between solves."""
    n = len(diag)
    line, lam_a, lam_b = _line_rows(n, len(lam_a), len(lam_b), lam_a, lam_b, lower, diag, upper, False)
    pivots = np.zeros((len(lam_a), -(-len(lam_b) // tile), n, tile))
    _tile_pivots(pivots, lam_a, lam_b, line)
    return pivots


def shifted_axis0_scratch(shape: tuple[int, int, int], chunks: int) -> np.ndarray:
    """Scratch for :func:`solve_shifted_lines_axis0` on an (n, na, nb) array: (chunks, (2 n + 1) nb)."""
    n, _, nbl = shape
    return np.empty((chunks, (2 * n + 1) * nbl))


def solve_shifted_lines_axis0(c: np.ndarray, lam_a: np.ndarray, lam_b: np.ndarray, lower: np.ndarray,
                              diag: np.ndarray, upper: np.ndarray, periodic: bool, scratch: np.ndarray,
                              pivots: np.ndarray | None = None) -> None:
    """Solve in place, for every line (j, k) of ``c`` (C-contiguous float64, shape (n, na, nb), lines along
    the first axis, no halo), the system

        lower[i] x[i-1] + (diag[i] + lam_a[j] + lam_b[k]) x[i] + upper[i] x[i+1] = c[i, j, k],

    i = 0..n-1 (periodic: wrapping, as in :func:`solve_along_axis`).  The lanes k of one j run together
    (rows contiguous), in :func:`lane_blocks` blocks, each lane with its own factors; chunk t of ``scratch``
    (:func:`shifted_axis0_scratch`) takes the t-th consecutive run of the (j, block) pairs.  ``pivots``:
    optional :func:`shifted_pivots_axis0` of the same lines (non-periodic only), read instead of computing
    the factors, with the same digits.  A singular line (zero shift and singular rows) gives non-finite
    values; the caller replaces it."""
    n, na, nbl = c.shape
    line, lam_a, lam_b = _shifted_line(c, n, na, nbl, lam_a, lam_b, lower, diag, upper, periodic)
    _check_scratch(scratch, (2 * n + 1) * nbl, "scratch")
    blocks = lane_blocks(na, nbl)
    if pivots is None:
        _shifted_lines_axis0(c, lam_a, lam_b, line, scratch, blocks)
        return
    _check_pivots(pivots, c.shape, periodic)
    _pivoted_lines_axis0(c, line, pivots, blocks)


def lane_blocks(na: int, nbl: int) -> int:
    """Blocks of nb lanes per leading index j, of which there are na (:func:`solve_shifted_lines_axis0` on an
    (n, na, nb) array; a 2D sweep's plane, :func:`_sweep_plane`, with na = 1): 1 where the na values of j
    give every numba thread work, else enough blocks of at least 16 lanes for 4 per thread."""
    wanted = 4 * nb.get_num_threads()
    if na >= wanted:
        return 1
    return max(1, min(nbl // 16, -(-wanted // na)))


def shifted_pivots_axis0(lam_a: np.ndarray, lam_b: np.ndarray, lower: np.ndarray, diag: np.ndarray,
                         upper: np.ndarray) -> np.ndarray:
    """The reciprocal pivots of the non-periodic lines of :func:`solve_shifted_lines_axis0`: a float64 array of
    c's shape (n, na, nb), as in :func:`shifted_pivots`."""
    line, lam_a, lam_b = _line_rows(len(diag), len(lam_a), len(lam_b), lam_a, lam_b, lower, diag, upper, False)
    pivots = np.empty((len(diag), len(lam_a), len(lam_b)))
    _axis0_pivots(pivots, lam_a, lam_b, line)
    return pivots


def _check_pivots(pivots, shape, periodic):
    if periodic:
        raise ValueError("pivots are for non-periodic lines")
    if pivots.dtype != np.float64 or pivots.shape != tuple(shape) or not pivots.flags.c_contiguous:
        raise ValueError(f"pivots must be a C-contiguous float64 array of shape {tuple(shape)}")


def _shifted_line(c, n, na, nbl, lam_a, lam_b, lower, diag, upper, periodic):
    """Checked arguments of the shifted-line solvers: (line, lam_a, lam_b), line = (lo, last, hi,
    periodic, lower, diag, upper) over the n rows of a line."""
    if c.ndim != 3 or not c.flags.c_contiguous or c.dtype != np.float64:
        raise ValueError("c must be a C-contiguous 3D float64 array")
    return _line_rows(n, na, nbl, lam_a, lam_b, lower, diag, upper, periodic)


def _line_rows(n, na, nbl, lam_a, lam_b, lower, diag, upper, periodic):
    """(line, lam_a, lam_b) of :func:`_shifted_line`, the coefficients and shifts checked."""
    lower = _coefficients(lower, n, "lower")
    diag = _coefficients(diag, n, "diag")
    upper = _coefficients(upper, n, "upper")
    lam_a, lam_b = _coefficients(lam_a, na, "lam_a"), _coefficients(lam_b, nbl, "lam_b")
    return (0, n - 2 if periodic else n - 1, n - 1, bool(periodic), lower, diag, upper), lam_a, lam_b


def _check_scratch(scratch, columns, name):
    if scratch.ndim != 2 or scratch.shape[1] < columns or not scratch.flags.c_contiguous:
        raise ValueError(f"{name} must be a C-contiguous (chunks, >= {columns}) array")


# --------------------------------------------------------------------------- argument checks

_NO_MASK = np.zeros((1, 1, 1), dtype=np.uint8)
_NO_WORDS = np.zeros(1, dtype=np.uint64)
_NO_ROWS = np.zeros((0, 0), dtype=np.uint8)
_NO_SPAN = (1, 0, 1, 0)     # (first, last, kmin, kmax) of a slab without fixed rows


def _row_flags(work, shape: tuple[int, int, int]) -> np.ndarray:
    """The (s0, s1) uint8 row flags of :func:`_mark_rows` for arrays of ``shape``, a view of ``work``'s last
    elements (:func:`work_size`)."""
    s0, s1 = shape[0], shape[1]
    start = _flags_start(shape)
    return work[start:start + -(-s0 * s1 // 8)].view(np.uint8)[:s0 * s1].reshape(s0, s1)


def _check_rhs(rhs):
    if rhs.ndim != 3 or rhs.dtype != np.float64 or not rhs.flags.c_contiguous:
        raise ValueError("rhs must be a C-contiguous 3D float64 array")


def _coefficients(a, size, name):
    a = np.asarray(a)
    if a.shape != (size,) or a.dtype != np.float64:
        raise ValueError(f"{name} must be a float64 array of length {size}")
    return np.ascontiguousarray(a)


def _checked_work(work, shape):
    if work is None:
        return allocate_work(shape)
    if (work.ndim != 1 or work.dtype != np.float64 or not work.flags.c_contiguous
            or work.size < work_size(shape)):
        raise ValueError(f"work must be a flat float64 array of >= {work_size(shape)} elements")
    return work


def _checked_target(add_to, rhs):
    """(target, accumulate): add_to, or rhs itself where there is none."""
    if add_to is None:
        return rhs, False
    if (add_to.shape != rhs.shape or add_to.dtype != np.float64 or not add_to.flags.c_contiguous
            or add_to is rhs):
        raise ValueError("add_to must be a C-contiguous float64 array of rhs's shape, distinct from rhs")
    return add_to, True


def _checked_mask(fixed, rhs):
    """(uint8 mask of rhs's shape, has_mask, words): words are the mask's flat bytes read as uint64, up to
    its last whole word (:func:`_bytes_set`); placeholders where there is no mask."""
    if fixed is None:
        return _NO_MASK, False, _NO_WORDS
    if fixed.shape != rhs.shape or not fixed.flags.c_contiguous:
        raise ValueError("fixed must be a C-contiguous array of rhs's shape")
    if fixed.dtype == np.bool_:
        fixed = fixed.view(np.uint8)
    elif fixed.dtype != np.uint8:
        raise ValueError("fixed must be bool or uint8")
    flat = fixed.reshape(-1)
    return fixed, True, flat[:flat.size - flat.size % 8].view(np.uint64)


def z_sweep_plan(z, rhs: np.ndarray, fixed: np.ndarray | None = None, add_to: np.ndarray | None = None) -> tuple:
    """The arguments of :func:`z_sweep_slab` after ``y`` (the lines view of ``rhs``, ``rhs.reshape(s0 s1,
    1, s2)``) for the lines along axis 2 of the halo-layout array ``rhs``: z = (lower, diag, upper, lo, hi,
    periodic) as in :func:`solve_along_axis`, ``fixed`` and ``add_to`` as there.  For kernels that solve
    each x-slab along z right after their own pass over it
    (:func:`ibm_solver.ns.partitioned.solve_split_lines`)."""
    _check_rhs(rhs)
    line, factors = _prepared_sweep(2, z, rhs)
    mask, has_mask, words = _checked_mask(fixed, rhs)
    target, accumulate = _checked_target(add_to, rhs)
    if has_mask:
        mask = _lines_view(mask, 1)
    return (rhs.shape[1], mask, has_mask, words, line, factors, _tile_sizes(rhs.shape[1]), _lines_view(target, 1),
            accumulate)


def _prepared_sweep(axis, sweep, rhs):
    """(line, factors) of :func:`_prepare` for ``sweep`` = (lower, diag, upper, lo, hi, periodic) along
    ``axis`` of ``rhs``, its rows and coefficients checked (a periodic axis needs lo < hi)."""
    lower, diag, upper, lo, hi, periodic = sweep
    size = rhs.shape[axis]
    if not (1 <= lo <= hi <= size - 2) or (periodic and lo == hi):
        raise ValueError(f"axis {axis}: need 1 <= lo <= hi <= {size - 2} (lo < hi if periodic), "
                         f"got lo={lo}, hi={hi}")
    return _prepare(_coefficients(lower, size, "lower"), _coefficients(diag, size, "diag"),
                    _coefficients(upper, size, "upper"), lo, hi, periodic, np.empty(4 * (size + 2)))


def _plane_lanes(a, axis):
    """The one z plane (k = 1) of a 2D problem's halo-layout array (s0, s1, 3) with the lines along ``axis`` (0
    or 1) as the rows of a (rows, 1, lanes) view: a[m, j, 1] as [m, 0, j] for axis 0, a[i, m, 1] as [m, 0, i]
    for axis 1, so that the kernels' lanes run over the other axis's lines."""
    plane = a[:, :, 1] if axis == 0 else a[:, :, 1].T
    return plane[:, None, :]


def _lines_view(a, view):
    """The 3D array of shape (s0, s1, s2) in the lanes form of the kernels: ``a`` itself (view 0:
    the axis-0 lines of slab j are ``a[m, j, k]``), or reshaped to (s0 s1, 1, s2) (view 1: the
    axis-1 lines of slab i are the rows ``i s1 + m``; the axis-2 line (i, j) is the row ``i s1 + j``)."""
    if view == 0:
        return a
    s0, s1, s2 = a.shape
    return a.reshape(s0 * s1, 1, s2)


def _tile_sizes(s1):
    """Lines per tile along axis 2, (for a slab with fixed rows, for a slab without): three tiles
    (values, factors, correction) with fixed rows, one without, within the 2 s1 s2 elements of an
    x-slab's work region."""
    return max(1, min(_TILE_FIXED, (2 * s1) // 3)), min(_TILE, 2 * s1)


def _prepare(lower, diag, upper, lo, hi, periodic, rows):
    """(line, factors) of one sweep: line = (lo, last, hi, periodic, lower, diag, upper), last the
    last row of the reduced system; factors = (cp, inv, q, d_hi, own_end) of :func:`_factor`, in ``rows``
    (flat, >= 4 (size + 2) elements; own_end as int64)."""
    last = hi - 1 if periodic else hi
    n1 = lower.size + 2
    cp, inv, q = rows[:n1], rows[n1:2 * n1], rows[2 * n1:3 * n1]
    own_end = rows[3 * n1:4 * n1].view(np.int64)
    d_hi = _factor(lower, diag, upper, lo, last, hi, periodic, cp, inv, q, own_end)
    return (lo, last, hi, bool(periodic), lower, diag, upper), (cp, inv, q, d_hi, own_end)


# --------------------------------------------------------------------------- line kernels

@nb.njit(**_JIT)
def _factor(lower, diag, upper, lo, last, hi, periodic, cp, inv, q, own_end):
    """Thomas factors of rows lo..last: inv[m] = 1/pivot, cp[m] = upper[m]/pivot.
    Periodic: q solves the reduced system with minus the x[hi] column as right-hand side;
    returns 1 / (diag[hi] + lower[hi] q[last] + upper[hi] q[lo]) (else 0).
    Non-periodic: own_end[f] (f = lo..last) = the last row at which the own factors of a line whose fixed
    rows all lie at rows <= f can differ from the shared ones (:func:`_restart_end`, its running max)."""
    inv[lo] = 1.0 / diag[lo]
    cp[lo] = upper[lo] * inv[lo]
    for m in range(lo + 1, last + 1):
        inv[m] = 1.0 / (diag[m] - lower[m] * cp[m - 1])
        cp[m] = upper[m] * inv[m]
    if not periodic:
        end = lo
        for f in range(lo, last + 1):
            if end < last:
                end = max(end, f, _restart_end(lower, diag, upper, f + 1, last, cp))
            own_end[f] = end
        return 0.0
    for m in range(lo, last + 1):
        c = 0.0
        if m == lo:
            c += lower[lo]
        if m == last:
            c += upper[last]
        prev = q[m - 1] if m > lo else 0.0
        q[m] = (-c - lower[m] * prev) * inv[m]
    for m in range(last - 1, lo - 1, -1):
        q[m] -= cp[m] * q[m + 1]
    return 1.0 / (diag[hi] + lower[hi] * q[last] + upper[hi] * q[lo])


@nb.njit(inline="always", **_JIT)
def _restart_end(lower, diag, upper, s, last, cp):
    """The first row m >= s at which the factor upper[m] / pivot of the rows s..last solved on their own
    (row s - 1 fixed: an identity row, so the elimination starts afresh at row s, in the arithmetic of
    :func:`_own_lines`) equals the shared cp[m] bit for bit; ``last`` where none does.  From there on the two
    are the same numbers: each factor is a function of the one before it.  Rows before it need the own
    factors in the elimination, and row m itself in the forward pass (its pivot is computed from the row
    before)."""
    if s > last:
        return last
    c = upper[s] * (1.0 / diag[s])
    m = s
    while c != cp[m] and m < last:
        m += 1
        c = upper[m] * (1.0 / (diag[m] - lower[m] * c))
    return m


@nb.njit(inline="always", **_JIT)
def _shared_lines(x, j, b0, b1, line, factors, t, accumulate):
    """Lanes b0..b1 of the lines x[m, j, b], rows lo..hi of ``line``, with the shared
    ``factors`` of :func:`_factor`.  ``accumulate``: t[m, j, b] += the solution, as each row's
    value becomes final (t in x's layout)."""
    lo, last, hi, periodic, lower, _, upper = line
    cp, inv, q, d_hi = factors[0], factors[1], factors[2], factors[3]
    lane0, lane1 = np.uint64(b0), np.uint64(b1 + 1)
    s = inv[lo]
    for b in range(lane0, lane1):
        x[lo, j, b] *= s
    for m in range(lo + 1, last + 1):
        a, s = lower[m], inv[m]
        for b in range(lane0, lane1):
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * s
    final = accumulate and not periodic    # the back substitution gives the solution
    if final:
        for b in range(lane0, lane1):
            t[last, j, b] += x[last, j, b]
    for m in range(last - 1, lo - 1, -1):
        c = cp[m]
        if final:
            for b in range(lane0, lane1):
                x[m, j, b] -= c * x[m + 1, j, b]
                t[m, j, b] += x[m, j, b]
        else:
            for b in range(lane0, lane1):
                x[m, j, b] -= c * x[m + 1, j, b]
    if periodic:
        lh, uh = lower[hi], upper[hi]
        for b in range(lane0, lane1):
            x[hi, j, b] = (x[hi, j, b] - lh * x[last, j, b] - uh * x[lo, j, b]) * d_hi
        if accumulate:
            for b in range(lane0, lane1):
                t[hi, j, b] += x[hi, j, b]
        for m in range(lo, last + 1):
            c = q[m]
            if accumulate:
                for b in range(lane0, lane1):
                    x[m, j, b] += c * x[hi, j, b]
                    t[m, j, b] += x[m, j, b]
            else:
                for b in range(lane0, lane1):
                    x[m, j, b] += c * x[hi, j, b]


@nb.njit(inline="always", **_JIT)
def _masked_row(lower, diag, upper, m, mask, row, j, b):
    """(lower, diag, upper) of row m of lane b: an identity row where the mask value mask[row, j, b] is 1, the
    shared row where it is 0."""
    f = np.float64(mask[row, j, b])
    g = 1.0 - f
    return lower[m] * g, diag[m] * g + f, upper[m] * g


@nb.njit(inline="always", **_JIT)
def _row(lower, diag, upper, m, shifted, mods, row, j, b):
    """(lower, diag, upper) of row m of lane b: the diagonal plus mods[0, 0, b] (``shifted``), or
    :func:`_masked_row` with the mask mods."""
    if shifted:
        return lower[m], diag[m] + mods[0, 0, b], upper[m]
    return _masked_row(lower, diag, upper, m, mods, row, j, b)


@nb.njit(inline="always", **_JIT)
def _own_lines(x, j, shifted, mods, cp, q, b0, b1, line, t, accumulate):
    """Lanes b0..b1 of the lines x[m, j, b], rows lo..hi of ``line``, each lane with its own
    factors: cp[m, 0, b] and the periodic correction q[m, 0, b].  ``accumulate`` as in
    :func:`_shared_lines`.

    Rows of lane b: ``shifted``, the diagonal plus mods[0, 0, b]; else identity rows where the mask
    mods[m, j, b] is 1 (0: the shared row).  The mask may be cp itself (j = 0): each value is read
    before it is overwritten, and row hi is never written."""
    lo, last, hi, periodic, lower, diag, upper = line
    lane0, lane1 = np.uint64(b0), np.uint64(b1 + 1)
    for b in range(lane0, lane1):
        a, d, u = _row(lower, diag, upper, lo, shifted, mods, lo, j, b)
        rden = 1.0 / d
        cp[lo, 0, b] = u * rden
        x[lo, j, b] *= rden
        if periodic:
            q[lo, 0, b] = -(a + (u if lo == last else 0.0)) * rden
    for m in range(lo + 1, last + 1):
        at_last = 1.0 if m == last else 0.0
        for b in range(lane0, lane1):
            a, d, u = _row(lower, diag, upper, m, shifted, mods, m, j, b)
            rden = 1.0 / (d - a * cp[m - 1, 0, b])
            cp[m, 0, b] = u * rden
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * rden
            if periodic:
                q[m, 0, b] = (-u * at_last - a * q[m - 1, 0, b]) * rden
    final = accumulate and not periodic
    if final:
        for b in range(lane0, lane1):
            t[last, j, b] += x[last, j, b]
    for m in range(last - 1, lo - 1, -1):
        for b in range(lane0, lane1):
            c = cp[m, 0, b]
            x[m, j, b] -= c * x[m + 1, j, b]
            if periodic:
                q[m, 0, b] -= c * q[m + 1, 0, b]
            if final:
                t[m, j, b] += x[m, j, b]
    if periodic:
        for b in range(lane0, lane1):
            a, d, u = _row(lower, diag, upper, hi, shifted, mods, hi, j, b)
            den = d + a * q[last, 0, b] + u * q[lo, 0, b]
            x[hi, j, b] = (x[hi, j, b] - a * x[last, j, b] - u * x[lo, j, b]) / den
            if accumulate:
                t[hi, j, b] += x[hi, j, b]
        for m in range(lo, last + 1):
            for b in range(lane0, lane1):
                x[m, j, b] += q[m, 0, b] * x[hi, j, b]
                if accumulate:
                    t[m, j, b] += x[m, j, b]


@nb.njit(inline="always", **_JIT)
def _lane_pivots(inv, j, shift, b0, b1, line):
    """inv[m, j, b] = the reciprocal pivots of :func:`_own_lines` with ``shifted`` rows (diagonal plus
    shift[0, 0, b]), lanes b0..b1, rows lo..last of the non-periodic ``line``, in the same arithmetic."""
    lo, last, _, _, lower, diag, upper = line
    lane0, lane1 = np.uint64(b0), np.uint64(b1 + 1)
    for b in range(lane0, lane1):
        inv[lo, j, b] = 1.0 / (diag[lo] + shift[0, 0, b])
    for m in range(lo + 1, last + 1):
        a, d, u = lower[m], diag[m], upper[m - 1]
        for b in range(lane0, lane1):
            inv[m, j, b] = 1.0 / (d + shift[0, 0, b] - a * (u * inv[m - 1, j, b]))


@nb.njit(inline="always", **_JIT)
def _pivoted_lines(x, j, inv, b0, b1, line):
    """Lanes b0..b1 of the non-periodic lines x[m, j, b] with the reciprocal pivots inv[m, 0, b] of
    :func:`_lane_pivots`: the digits of :func:`_own_lines` (shifted rows) without computing its factors."""
    lo, last, _, _, lower, _, upper = line
    lane0, lane1 = np.uint64(b0), np.uint64(b1 + 1)
    z = np.uint64(0)
    for b in range(lane0, lane1):
        x[lo, j, b] *= inv[lo, z, b]
    for m in range(lo + 1, last + 1):
        a = lower[m]
        for b in range(lane0, lane1):
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * inv[m, z, b]
    for m in range(last - 1, lo - 1, -1):
        u = upper[m]
        for b in range(lane0, lane1):
            x[m, j, b] -= u * inv[m, z, b] * x[m + 1, j, b]


@nb.njit(inline="always", **_JIT)
def _mixed_lines(x, j, mask, cp, l0, l1, b0, b1, first_fixed, last_fixed, line, factors, t, accumulate):
    """Lanes l0..l1 of the non-periodic lines x[m, j, b] in one pass over the rows: lanes b0..b1 with
    their own factors cp[m, 0, b] and identity rows where mask[m, j, b] is set (as :func:`_own_lines`),
    the others with the shared ``factors`` (as :func:`_shared_lines`), each lane with the same digits as
    those kernels give it.  Each row is read once, where the two kernels one after the other would
    stream the slab's rows two or three times.  The fixed rows lie in rows first_fixed..last_fixed.  Before
    first_fixed the own factors are the shared ones, in the same arithmetic, and after own_end[last_fixed]
    (:func:`_factor`) they are again: those rows take the shared factors on every lane.  The mask may be cp
    itself (j = 0), as in :func:`_own_lines`.  ``accumulate`` as in :func:`_shared_lines`."""
    lo, last, _, _, lower, diag, upper = line
    shared_cp, inv, own_end = factors[0], factors[1], factors[4]
    all0, all1 = np.uint64(l0), np.uint64(l1 + 1)
    before0, before1 = np.uint64(l0), np.uint64(b0)
    own0, own1 = np.uint64(b0), np.uint64(b1 + 1)
    after0, after1 = np.uint64(b1 + 1), np.uint64(l1 + 1)
    own_from = max(first_fixed, lo + 1)    # the first row whose own lanes take their own factors
    own_to = own_end[last_fixed]            # the last one
    if first_fixed > lo:
        s = inv[lo]
        for b in range(all0, all1):
            x[lo, j, b] *= s
        for m in range(lo + 1, min(first_fixed, last + 1)):
            a, s = lower[m], inv[m]
            for b in range(all0, all1):
                x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * s
        c = shared_cp[own_from - 1]
        for b in range(own0, own1):
            cp[own_from - 1, 0, b] = c
    else:
        s = inv[lo]
        for b in range(before0, before1):
            x[lo, j, b] *= s
        for b in range(own0, own1):
            _, d, u = _masked_row(lower, diag, upper, lo, mask, lo, j, b)
            rden = 1.0 / d
            cp[lo, 0, b] = u * rden
            x[lo, j, b] *= rden
        for b in range(after0, after1):
            x[lo, j, b] *= s
    for m in range(own_from, own_to + 1):
        a, s = lower[m], inv[m]
        for b in range(before0, before1):
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * s
        for b in range(own0, own1):
            a_own, d, u = _masked_row(lower, diag, upper, m, mask, m, j, b)
            rden = 1.0 / (d - a_own * cp[m - 1, 0, b])
            cp[m, 0, b] = u * rden
            x[m, j, b] = (x[m, j, b] - a_own * x[m - 1, j, b]) * rden
        for b in range(after0, after1):
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * s
    for m in range(max(own_to + 1, own_from), last + 1):
        a, s = lower[m], inv[m]
        for b in range(all0, all1):
            x[m, j, b] = (x[m, j, b] - a * x[m - 1, j, b]) * s
    if accumulate:
        for b in range(all0, all1):
            t[last, j, b] += x[last, j, b]
    for m in range(last - 1, lo - 1, -1):
        c = shared_cp[m]
        if m < own_from - 1 or m > own_to:
            for b in range(all0, all1):
                x[m, j, b] -= c * x[m + 1, j, b]
        else:
            for b in range(before0, before1):
                x[m, j, b] -= c * x[m + 1, j, b]
            for b in range(own0, own1):
                x[m, j, b] -= cp[m, 0, b] * x[m + 1, j, b]
            for b in range(after0, after1):
                x[m, j, b] -= c * x[m + 1, j, b]
        if accumulate:
            for b in range(all0, all1):
                t[m, j, b] += x[m, j, b]


# --------------------------------------------------------------------------- layouts

@nb.njit(inline="always", **_JIT)
def _bytes_set(words, b0, b1):
    """Whether the mask may have a set value among its flat bytes b0..b1: an OR over the uint64 words
    that cover them (``words``: :func:`_checked_mask`), so bytes next to the range count too.  The bytes
    past the last whole word lie in the last x-slab, a halo slab, which no solved line reaches."""
    acc = np.uint64(0)
    w1 = min(np.uint64(b1) >> np.uint64(3), np.uint64(words.size - 1))
    for w in range(np.uint64(b0) >> np.uint64(3), w1 + np.uint64(1)):
        acc |= words[w]
    return acc != 0


@nb.njit(inline="always", **_JIT)
def _set_blocks(words, w0, w1):
    """(first, last): the first and the last block of ``_SPAN_WORDS`` words from w0 (the last one, shorter,
    ending at w1) holding a nonzero word; first > last where none does.  The blocks' ORs have no branch between
    them, so the pass runs at the speed of its loads."""
    full = (w1 + 1 - w0) // _SPAN_WORDS
    first, last = full + 1, -1
    for block in range(full):
        start = w0 + _SPAN_WORDS * block
        acc = np.uint64(0)
        for w in range(_SPAN_WORDS):
            acc |= words[start + w]
        nonzero = acc != 0
        first = min(first, block) if nonzero else first
        last = block if nonzero else last
    acc = np.uint64(0)
    for w in range(w0 + _SPAN_WORDS * full, w1 + 1):
        acc |= words[w]
    if acc != 0:
        first, last = min(first, full), full
    return first, last


@nb.njit(inline="always", **_JIT)
def _fixed_span(words, mask, roff, byte0, row_bytes, r0, r1, c0, c1):
    """(rmin, rmax, cmin, cmax): the rows and columns spanned by the set values mask[roff + r, 0, c], r = r0..r1,
    c = c0..c1, whose flat byte is byte0 + r row_bytes + c (``words``: :func:`_checked_mask`); rmin > rmax and
    cmin > cmax where there is none.  The words over the range are ORed in blocks (:func:`_set_blocks`), and
    only in the nonzero words between the first and the last nonzero block are single bytes looked at."""
    rmin, rmax, cmin, cmax = r1 + 1, r0 - 1, c1 + 1, c0 - 1
    w0 = (byte0 + r0 * row_bytes + c0) >> 3
    w1 = min((byte0 + r1 * row_bytes + c1) >> 3, words.size - 1)
    first, last = _set_blocks(words, w0, w1)
    for w in range(w0 + _SPAN_WORDS * first, min(w0 + _SPAN_WORDS * (last + 1), w1 + 1)):
        if words[w] == 0:
            continue
        r = (8 * w - byte0) // row_bytes
        c = 8 * w - byte0 - r * row_bytes
        for _ in range(8):
            if r0 <= r <= r1 and c0 <= c <= c1 and mask[roff + r, 0, c]:
                rmin, rmax = min(rmin, r), max(rmax, r)
                cmin, cmax = min(cmin, c), max(cmax, c)
            c += 1
            if c == row_bytes:
                c = 0
                r += 1
    return rmin, rmax, cmin, cmax


@nb.njit(inline="always", **_JIT)
def _x_slab_span(words, mask, i, s1, s2):
    """:func:`_fixed_span` of x-slab i of the mask (its lines view, :func:`_lines_view` 1): (jmin, jmax, kmin,
    kmax) of its set values at j = 1..s1-2, k = 1..s2-2."""
    return _fixed_span(words, mask, i * s1, i * s1 * s2, s2, 1, s1 - 2, 1, s2 - 2)


@nb.njit(parallel=True, **_JIT)
def _mark_rows(words, s1, s2, rows_set):
    """rows_set[i, j] = whether the mask row (i, j, 1..s2-2) may hold a set value (:func:`_bytes_set` over
    its bytes), for i = 1..s0-2, j = 1..s1-2: one pass in memory order, so that the lines along axis 0, whose
    rows lie a whole x-slab apart, read the mask only in the rows it marks."""
    for i in nb.prange(1, rows_set.shape[0] - 1):
        for j in range(1, s1 - 1):
            b0 = (i * s1 + j) * s2
            rows_set[i, j] = _bytes_set(words, b0 + 1, b0 + s2 - 2)


@nb.njit(inline="always", **_JIT)
def _slab_fixed(x, j, mask, has_mask, words, rows_set, byte0, row_bytes, lo, hi):
    """(first, last, kmin, kmax): the rows and lanes spanned by the fixed rows of the slab's lines (row m, lane k
    at x[m, j, k], rows lo..hi, lanes 1..x.shape[2] - 2; mask in x's layout, its row m at the flat bytes
    byte0 + m row_bytes + k of ``words``); first > last where there are none.  Rows next to each other in memory
    (row_bytes = x.shape[2], j = 0) are scanned as one range (:func:`_fixed_span`); rows a whole x-slab apart
    (the lines along axis 0) one by one, only those with rows_set[m, j] set (:func:`_mark_rows`)."""
    lanes = x.shape[2] - 2
    first, last, kmin, kmax = hi + 1, lo - 1, lanes + 1, 0
    if has_mask and row_bytes == x.shape[2] and j == 0:
        first, last, kmin, kmax = _fixed_span(words, mask, 0, byte0, row_bytes, lo, hi, 1, lanes)
    elif has_mask:
        s1 = x.shape[1]
        rows = mask.reshape((mask.shape[0] * s1, 1, x.shape[2]))    # row m of slab j is rows[m s1 + j]
        for m in range(lo, hi + 1):
            if not rows_set[m, j]:
                continue
            _, _, k0, k1 = _fixed_span(words, rows, m * s1 + j, byte0 + m * row_bytes, x.shape[2], 0, 0, 1, lanes)
            if k0 <= k1:
                first, last = min(first, m), max(last, m)
                kmin, kmax = min(kmin, k0), max(kmax, k1)
    return first, last, kmin, kmax


@nb.njit(inline="always", **_JIT)
def _slab_lines(x, j, mask, span, line, factors, work, region, t, accumulate):
    """The lines of one slab: row m, lane k at x[m, j, k], lanes k = 1..x.shape[2] - 2, whose fixed rows
    (mask in x's layout) lie in the rows and lanes of ``span`` = (first, last, kmin, kmax)
    (:func:`_slab_fixed`, or wider: the digits are the same).  The lanes kmin..kmax take per-lane factors in
    work[region .. region + 2 x.shape[0] x.shape[2]) (cp, then q) where they differ from the shared ones
    (:func:`_mixed_lines`), the other lanes the shared factors.  ``accumulate``: the solution is added to t
    (x's layout)."""
    lo, hi = line[0], line[2]
    rows, lanes = x.shape[0], x.shape[2] - 2
    first, last = max(span[0], lo), min(span[1], hi)
    kmin, kmax = max(span[2], 1), min(span[3], lanes)
    n = rows * (lanes + 2)
    if first > last or kmin > kmax:
        _shared_lines(x, j, 1, lanes, line, factors, t, accumulate)
    elif not line[3]:
        cp = work[region:region + n].reshape((rows, 1, lanes + 2))
        _mixed_lines(x, j, mask, cp, 1, lanes, kmin, kmax, first, last, line, factors, t, accumulate)
    else:
        if kmin > 1:
            _shared_lines(x, j, 1, kmin - 1, line, factors, t, accumulate)
        cp = work[region:region + n].reshape((rows, 1, lanes + 2))
        q = work[region + n:region + 2 * n].reshape((rows, 1, lanes + 2))
        _own_lines(x, j, False, mask, cp, q, kmin, kmax, line, t, accumulate)
        if kmax < lanes:
            _shared_lines(x, j, kmax + 1, lanes, line, factors, t, accumulate)


@nb.njit(parallel=True, **_JIT)
def _sweep_plane(x, line, factors, t, accumulate, blocks):
    """The lines of a 2D problem's sweep along axis 0 or 1 without fixed rows: x and t (:func:`_plane_lanes`,
    shape (rows, 1, lanes + 2)) with the lanes 1..lanes, the other axis's interior lines, in ``blocks``
    blocks (:func:`_lane_block`) run together with the shared factors (the digits of the slab sweeps)."""
    lanes = x.shape[2] - 2
    for block in nb.prange(blocks):
        b0, b1 = _lane_block(block, blocks, lanes)
        _shared_lines(x, 0, b0 + 1, b1 + 1, line, factors, t, accumulate)


@nb.njit(parallel=True, **_JIT)
def _sweep_plane_masked(x, mask, line, factors, work, t, accumulate, blocks):
    """:func:`_sweep_plane` with identity rows where ``mask`` (uint8, x's layout) is set, with the digits of the
    slab sweeps (:func:`_slab_lines`, one lane per slab there): per block, non-periodic lines in one pass of
    :func:`_mixed_lines` over the span of its fixed rows (:func:`_plane_fixed_span`), periodic ones with their
    own factors (cp and q in work, x's layout) on exactly the lanes with fixed rows and the shared factors on
    the others."""
    rows, lanes = x.shape[0], x.shape[2] - 2
    lo, hi = line[0], line[2]
    n = rows * (lanes + 2)
    cp = work[0:n].reshape((rows, 1, lanes + 2))
    q = work[n:2 * n].reshape((rows, 1, lanes + 2))
    for block in nb.prange(blocks):
        b0, b1 = _lane_block(block, blocks, lanes)
        b0, b1 = b0 + 1, b1 + 1
        first, last, kmin, kmax = _plane_fixed_span(mask, lo, hi, b0, b1)
        if first > last:
            _shared_lines(x, 0, b0, b1, line, factors, t, accumulate)
        elif not line[3]:
            _mixed_lines(x, 0, mask, cp, b0, b1, kmin, kmax, first, last, line, factors, t, accumulate)
        else:   # periodic: own factors on exactly the lanes with fixed rows, runs of lanes at a time
            start = b0
            while start <= b1:
                fixed = _lane_has_fixed(mask, lo, hi, start)
                end = start
                while end < b1 and _lane_has_fixed(mask, lo, hi, end + 1) == fixed:
                    end += 1
                if fixed:
                    _own_lines(x, 0, False, mask, cp, q, start, end, line, t, accumulate)
                else:
                    _shared_lines(x, 0, start, end, line, factors, t, accumulate)
                start = end + 1


@nb.njit(inline="always", **_JIT)
def _lane_has_fixed(mask, lo, hi, b):
    """Whether lane b of mask[m, 0, b] holds a set byte in rows lo..hi."""
    for m in range(lo, hi + 1):
        if mask[m, 0, b]:
            return True
    return False


@nb.njit(inline="always", **_JIT)
def _plane_fixed_span(mask, lo, hi, b0, b1):
    """(first, last, kmin, kmax): the rows lo..hi and lanes b0..b1 of mask[m, 0, b] that hold a set byte, first
    > last where none does."""
    first, last, kmin, kmax = hi + 1, lo - 1, b1 + 1, b0 - 1
    for m in range(lo, hi + 1):
        for b in range(b0, b1 + 1):
            if mask[m, 0, b]:
                first = min(first, m)
                last = m
                kmin = min(kmin, b)
                kmax = max(kmax, b)
    return first, last, kmin, kmax


@nb.njit(inline="always", **_JIT)
def _gather(src, line0, count, lo, hi, tile):
    """Transpose rows lo..hi of the lines src[line0 + b, 0, .], b < count, into tile[., 0, b] (unsigned
    indices: module docstring)."""
    z = np.uint64(0)
    for b in range(count):
        line, lane = np.uint64(line0 + b), np.uint64(b)
        for m in range(np.uint64(lo), np.uint64(hi + 1)):
            tile[m, z, lane] = src[line, z, m]


@nb.njit(inline="always", **_JIT)
def _scatter(tile, count, lo, hi, dst, line0, accumulate):
    """The inverse of :func:`_gather`, or ``dst +=`` the tile (``accumulate``)."""
    z = np.uint64(0)
    for b in range(count):
        line, lane = np.uint64(line0 + b), np.uint64(b)
        if accumulate:
            for m in range(np.uint64(lo), np.uint64(hi + 1)):
                dst[line, z, m] += tile[m, z, lane]
        else:
            for m in range(np.uint64(lo), np.uint64(hi + 1)):
                dst[line, z, m] = tile[m, z, lane]


@nb.njit(inline="always", **_JIT)
def _slab_tiles(y, i, s1, mask, span, line, factors, work, region, tile, target, accumulate):
    """The lines (i, j, .) along axis 2, j = 1..s1-2, at the rows i s1 + j of y (view 1 of
    :func:`_lines_view`), ``tile`` lines at a time, transposed into work[region ..): values, then
    with fixed rows the mask / factors and the correction tiles (``s2 tile`` elements each).  The
    result is written back to y, or added to target (``accumulate``).  ``span`` = (jmin, jmax, kmin, kmax)
    holds the slab's fixed rows (:func:`_x_slab_span`; jmin > jmax: none): a tile of lines outside jmin..jmax
    takes the shared factors, one inside its own factors from row kmin to where they become the shared ones
    again (:func:`_mixed_lines`; periodic lines: :func:`_own_lines`)."""
    lo, hi = line[0], line[2]
    s2 = y.shape[2]
    jmin, jmax = span[0], span[1]
    first, last = max(span[2], lo), min(span[3], hi)    # the tiles' rows holding fixed values
    size = s2 * tile
    values = work[region:region + size].reshape((s2, 1, tile))
    factors_tile, correction = values, values
    if jmin <= jmax:
        factors_tile = work[region + size:region + 2 * size].reshape((s2, 1, tile))
        correction = work[region + 2 * size:region + 3 * size].reshape((s2, 1, tile))
    for j0 in range(1, s1 - 1, tile):
        count = min(tile, s1 - 1 - j0)
        line0 = i * s1 + j0
        _gather(y, line0, count, lo, hi, values)
        fixed_rows = first <= last and j0 <= jmax and j0 + count - 1 >= jmin
        if fixed_rows and line[3]:
            _gather(mask, line0, count, lo, hi, factors_tile)   # the 0/1 mask as float64 rows
            _own_lines(values, 0, False, factors_tile, factors_tile, correction, 0, count - 1, line, values,
                       False)
        elif fixed_rows:
            _gather(mask, line0, count, first, factors[4][last], factors_tile)   # the rows the own factors read
            _mixed_lines(values, 0, factors_tile, factors_tile, 0, count - 1, 0, count - 1, first, last, line,
                         factors, values, False)
        else:
            _shared_lines(values, 0, 0, count - 1, line, factors, values, False)
        _scatter(values, count, lo, hi, target if accumulate else y, line0, accumulate)


# --------------------------------------------------------------------------- sweeps

@nb.njit(parallel=True, **_JIT)
def _sweep_slabs(y, mask, has_mask, words, rows_set, axis, rows, line, factors, work, target, accumulate):
    """Lines along axis 0 or 1 of a halo-layout array (y, mask, target: view ``axis`` of
    :func:`_lines_view`; rows: its shape along ``axis``; rows_set: :func:`_mark_rows` of the mask along axis 0,
    else empty).  Axis 0: slab j is y[., j, .]; axis 1:
    slab i is the view y[i rows .. (i + 1) rows] with j = 0.  Slab p's per-lane factors in
    work[2 p rows y.shape[2] ..).  ``accumulate``: the solution is added to target."""
    slabs = y.shape[1] - 2 if axis == 0 else y.shape[0] // rows - 2
    for p in nb.prange(1, slabs + 1):
        region = 2 * p * rows * y.shape[2]
        if axis == 0:
            span = _slab_fixed(y, p, mask, has_mask, words, rows_set, p * y.shape[2], y.shape[1] * y.shape[2],
                               line[0], line[2])
            _slab_lines(y, p, mask, span, line, factors, work, region, target, accumulate)
        else:
            a, b = p * rows, (p + 1) * rows
            slab_mask = mask[a:b] if has_mask else mask
            span = _slab_fixed(y[a:b], 0, slab_mask, has_mask, words, rows_set, a * y.shape[2], y.shape[2], line[0],
                               line[2])
            _slab_lines(y[a:b], 0, slab_mask, span, line, factors, work, region, target[a:b], accumulate)



@nb.njit(inline="always", **_JIT)
def z_sweep_slab(i, work, y, s1, mask, has_mask, words, line, factors, tiles, target, accumulate):
    """The lines along axis 2 of x-slab i (y: view 1 of :func:`_lines_view`; the other arguments from
    :func:`z_sweep_plan`), in work[2 i s1 s2 ..); a slab whose mask has no set value takes the shared
    factors throughout."""
    s2 = y.shape[2]
    span = _x_slab_span(words, mask, i, s1, s2) if has_mask else _NO_SPAN
    _slab_tiles(y, i, s1, mask, span, line, factors, work, 2 * i * s1 * s2, tiles[0] if span[0] <= span[1] else tiles[1],
                target, accumulate)


@nb.njit(parallel=True, **_JIT)
def _sweep_tiles(y, s0, s1, mask, has_mask, words, line, factors, work, tiles, target, accumulate):
    """Lines along axis 2 (y: view 1 of :func:`_lines_view`), slab by slab (:func:`z_sweep_slab`)."""
    for i in nb.prange(1, s0 - 1):
        z_sweep_slab(i, work, y, s1, mask, has_mask, words, line, factors, tiles, target, accumulate)


@nb.njit(parallel=True, **_JIT)
def _sweep_axes12(y, s0, s1, mask, has_mask, words, line1, factors1, line2, factors2, work, tiles, target,
                  accumulate):
    """Per x-slab i: its lines along axis 1, then along axis 2 (y: view 1 of :func:`_lines_view`),
    in one work region work[2 i s1 s2 ..) (the axis-1 factors, then the axis-2 tiles); tiles as in
    :func:`_sweep_tiles`."""
    s2 = y.shape[2]
    for i in nb.prange(1, s0 - 1):
        region = 2 * i * s1 * s2
        a, b = i * s1, (i + 1) * s1
        span = _x_slab_span(words, mask, i, s1, s2) if has_mask else _NO_SPAN
        fixed = span[0] <= span[1]
        _slab_lines(y[a:b], 0, mask[a:b] if fixed else mask, span, line1, factors1, work, region, y[a:b], False)
        _slab_tiles(y, i, s1, mask, span, line2, factors2, work, region, tiles[0] if fixed else tiles[1],
                    target, accumulate)


@nb.njit(parallel=True, **_JIT)
def _single_unknown(r, offset, na, sa, nb_, sb, coefficient, mask, has_mask):
    """Periodic lines of one unknown (e.g. the z line of a 2D grid): coefficient x = rhs, with
    coefficient = lower + diag + upper, at the flat r[offset + a sa + b sb], a = 1..na, b = 1..nb_;
    fixed rows keep their right-hand side."""
    s = 1.0 / coefficient
    for a in nb.prange(1, na + 1):
        for b in range(1, nb_ + 1):
            idx = offset + a * sa + b * sb
            if not (has_mask and mask[idx]):
                r[idx] *= s


@nb.njit(parallel=True, **_JIT)
def _shifted_lines(y, nbl, lam_a, lam_b, line, tiles, tile):
    """:func:`solve_shifted_lines` on y = c reshaped to (na nb, 1, n); chunk c of tiles takes the c-th of
    ``chunks`` consecutive runs of the (p, tile) pairs in p-major order (:func:`_chunk_run`)."""
    chunks = tiles.shape[0]
    na, n = y.shape[0] // nbl, y.shape[2]
    per_p = -(-nbl // tile)
    span = tile * n
    periodic, lower, diag, upper = line[3], line[4], line[5], line[6]
    for chunk in nb.prange(chunks):
        values = tiles[chunk, 0:span].reshape((n, 1, tile))
        cp = tiles[chunk, span:2 * span].reshape((n, 1, tile))
        q = tiles[chunk, 2 * span:3 * span].reshape((n, 1, tile))
        shift = tiles[chunk, 3 * span:3 * span + tile].reshape((1, 1, tile))
        first, end = _chunk_run(chunk, chunks, na * per_p)
        for pair in range(first, end):
            p = pair // per_p
            q0 = (pair - p * per_p) * tile
            count = min(tile, nbl - q0)
            for b in range(count):
                shift[0, 0, b] = lam_a[p] + lam_b[q0 + b]
            _gather(y, p * nbl + q0, count, 0, n - 1, values)
            if periodic and n == 1:
                for b in range(count):
                    values[0, 0, b] /= lower[0] + diag[0] + upper[0] + shift[0, 0, b]
            else:
                _own_lines(values, 0, True, shift, cp, q, 0, count - 1, line, values, False)
            _scatter(values, count, 0, n - 1, y, p * nbl + q0, False)


@nb.njit(inline="always", **_JIT)
def _chunk_run(chunk, chunks, total):
    """[first, end) of the chunk-th of ``chunks`` near-equal consecutive runs of ``total`` work items."""
    return chunk * total // chunks, (chunk + 1) * total // chunks


@nb.njit(inline="always", **_JIT)
def _lane_block(block, blocks, nbl):
    """(b0, b1), the first and last lane of block ``block`` of ``blocks`` near-equal blocks of nb lanes
    (:func:`_chunk_run`)."""
    first, end = _chunk_run(block, blocks, nbl)
    return first, end - 1


@nb.njit(parallel=True, **_JIT)
def _shifted_lines_axis0(c, lam_a, lam_b, line, scratch, blocks):
    """:func:`solve_shifted_lines_axis0`: per j and block of ``blocks`` lane blocks (:func:`_lane_block`),
    the lanes of c[:, j, :] with their own factors; chunk t of ``scratch`` takes the t-th consecutive run
    of the (j, block) pairs."""
    n, na, nbl = c.shape
    chunks = scratch.shape[0]
    span = n * nbl
    for chunk in nb.prange(chunks):
        cp = scratch[chunk, 0:span].reshape((n, 1, nbl))
        q = scratch[chunk, span:2 * span].reshape((n, 1, nbl))
        shift = scratch[chunk, 2 * span:2 * span + nbl].reshape((1, 1, nbl))
        first, end = _chunk_run(chunk, chunks, na * blocks)
        for pair in range(first, end):
            j = pair // blocks
            b0, b1 = _lane_block(pair - j * blocks, blocks, nbl)
            for k in range(b0, b1 + 1):
                shift[0, 0, k] = lam_a[j] + lam_b[k]
            _own_lines(c, j, True, shift, cp, q, b0, b1, line, c, False)


@nb.njit(parallel=True, **_JIT)
def _axis0_pivots(inv, lam_a, lam_b, line):
    """:func:`shifted_pivots_axis0`: per j, the nb lanes of inv[:, j, :]."""
    n, na, nbl = inv.shape
    for j in nb.prange(na):
        shift = np.empty((1, 1, nbl))
        for k in range(nbl):
            shift[0, 0, k] = lam_a[j] + lam_b[k]
        _lane_pivots(inv, j, shift, 0, nbl - 1, line)


@nb.njit(parallel=True, **_JIT)
def _pivoted_lines_axis0(c, line, inv, blocks):
    """:func:`solve_shifted_lines_axis0` with pivots: per j and block of ``blocks`` lane blocks
    (:func:`_lane_block`), the lanes of c[:, j, :]."""
    n, na, nbl = c.shape
    for pair in nb.prange(na * blocks):
        j = pair // blocks
        b0, b1 = _lane_block(pair - j * blocks, blocks, nbl)
        _pivoted_lines(c, j, inv[:, j:j + 1, :], b0, b1, line)


@nb.njit(parallel=True, **_JIT)
def _tile_pivots(pivots, lam_a, lam_b, line):
    """:func:`shifted_pivots`: per p, tile t holds lines q = t tile + b."""
    na, tiles, n, tile = pivots.shape
    nbl = lam_b.size
    for p in nb.prange(na):
        shift = np.empty((1, 1, tile))
        for t in range(tiles):
            count = min(tile, nbl - t * tile)
            for b in range(count):
                shift[0, 0, b] = lam_a[p] + lam_b[t * tile + b]
            _lane_pivots(pivots[p, t].reshape((n, 1, tile)), 0, shift, 0, count - 1, line)


@nb.njit(parallel=True, **_JIT)
def _pivoted_tiles(y, nbl, line, pivots, tiles, tile):
    """:func:`solve_shifted_lines` with pivots, on y = c reshaped to (na nb, 1, n): tiles of lines
    transposed into chunk c of ``tiles``, which takes the c-th consecutive run of the (p, tile) pairs
    (:func:`_chunk_run`), each solved with its tile of pivots."""
    chunks = tiles.shape[0]
    na, n = y.shape[0] // nbl, y.shape[2]
    per_p = pivots.shape[1]
    for chunk in nb.prange(chunks):
        values = tiles[chunk, 0:tile * n].reshape((n, 1, tile))
        first, end = _chunk_run(chunk, chunks, na * per_p)
        for pair in range(first, end):
            p = pair // per_p
            t = pair - p * per_p
            q0 = t * tile
            count = min(tile, nbl - q0)
            _gather(y, p * nbl + q0, count, 0, n - 1, values)
            _pivoted_lines(values, 0, pivots[p, t].reshape((n, 1, tile)), 0, count - 1, line)
            _scatter(values, count, 0, n - 1, y, p * nbl + q0, False)
