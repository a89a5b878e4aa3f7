"""Batched tridiagonal solves along one axis of a 3D halo-layout array.

Every line of the array along ``axis`` (all indices ``1..N`` of the two other axes) is solved for

    lower[m] x[m-1] + diag[m] x[m] + upper[m] x[m+1] = rhs[m],   m = lo..hi,

with coefficients shared by all lines (1D arrays indexed by the array index along ``axis``).

* Non-periodic: ``x[lo-1] = x[hi+1] = 0``; ``lower[lo]`` and ``upper[hi]`` are ignored.
* Periodic: ``x[lo-1]`` is ``x[hi]`` and ``x[hi+1]`` is ``x[lo]``.  The cyclic system is reduced to
  the tridiagonal system of rows ``lo..hi-1`` with ``x[hi]`` as a parameter
  (``x = p + x[hi] q``); the last row then gives ``x[hi]``.
* ``fixed`` rows are identity rows (``x[m] = rhs[m]``) without coupling to their neighbours.

Algorithm: Thomas elimination.  Without ``fixed`` the elimination factors are the same for every
line and are computed once per call (O(n)).  With ``fixed`` they differ per line and are kept in
``work``.  Along x and y the recurrence runs over the axis with the inner loop over the contiguous
z index (vectorized); along z the lines are handled in tiles of ``_TILE`` lines, transposed into
``work`` so that the inner loop runs across lines.

``work`` is a flat float64 scratch array of at least :func:`work_size` ``(rhs.shape)`` elements
(see :func:`allocate_work`); passing one makes a call allocate nothing but O(1) objects.
"""
from __future__ import annotations

import numba as nb
import numpy as np

_TILE = 16          # lines per tile along the contiguous axis (no fixed rows)
_TILE_FIXED = 8     # lines per tile along the contiguous axis (with fixed rows: three tiles)

_JIT = dict(cache=True, error_model="numpy")


def work_size(shape: tuple[int, int, int]) -> int:
    """Number of float64 elements ``work`` needs for a halo-layout array of ``shape``:
    two field-sized slabs (per-line elimination factors, tiles) plus three 1D coefficient rows."""
    s0, s1, s2 = shape
    return 2 * s0 * s1 * s2 + 3 * (max(shape) + 2)


def allocate_work(shape: tuple[int, int, int]) -> np.ndarray:
    """A scratch array for :func:`solve_along_axis` on arrays of ``shape`` (flat float64)."""
    return np.empty(work_size(shape))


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
    if rhs.ndim != 3 or rhs.dtype != np.float64 or not rhs.flags.c_contiguous:
        raise ValueError("rhs must be a C-contiguous 3D float64 array")
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, not {axis}")
    size = rhs.shape[axis]
    if not (1 <= lo <= hi <= size - 2):
        raise ValueError(f"need 1 <= lo <= hi <= {size - 2}, got lo={lo}, hi={hi}")
    lower = _coefficients(lower, size, "lower")
    diag = _coefficients(diag, size, "diag")
    upper = _coefficients(upper, size, "upper")
    if work is None:
        work = allocate_work(rhs.shape)
    elif (work.ndim != 1 or work.dtype != np.float64 or not work.flags.c_contiguous
          or work.size < work_size(rhs.shape)):
        raise ValueError(f"work must be a flat float64 array of >= {work_size(rhs.shape)} elements")
    accumulate = add_to is not None
    if accumulate:
        if (add_to.shape != rhs.shape or add_to.dtype != np.float64 or not add_to.flags.c_contiguous
                or add_to is rhs):
            raise ValueError("add_to must be a C-contiguous float64 array of rhs's shape, distinct from rhs")
    else:
        add_to = rhs
    if fixed is not None:
        if fixed.shape != rhs.shape or not fixed.flags.c_contiguous:
            raise ValueError("fixed must be a C-contiguous array of rhs's shape")
        if fixed.dtype == np.bool_:
            fixed = fixed.view(np.uint8)
        elif fixed.dtype != np.uint8:
            raise ValueError("fixed must be bool or uint8")

    if periodic and lo == hi:
        _single_unknown(rhs, axis, lo, lower[lo] + diag[lo] + upper[lo],
                        fixed if fixed is not None else _NO_MASK, fixed is not None)
        if accumulate:
            box = [slice(1, n - 1) for n in rhs.shape]
            box[axis] = slice(lo, hi + 1)
            add_to[tuple(box)] += rhs[tuple(box)]
        return
    last = hi - 1 if periodic else hi      # last row of the (reduced) tridiagonal system
    tail = work[2 * rhs.size:]
    n1 = size + 2
    cp, inv, q = tail[:n1], tail[n1:2 * n1], tail[2 * n1:3 * n1]
    d_hi = _factor(lower, diag, upper, lo, last, hi, periodic, cp, inv, q)
    if fixed is None:
        if axis == 0:
            _lines_axis0(rhs, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, add_to, accumulate)
        elif axis == 1:
            _lines_axis1(rhs, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, add_to, accumulate)
        else:
            tile = min(_TILE, 2 * rhs.shape[1])
            _lines_axis2(rhs, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, work, tile,
                         add_to, accumulate)
    else:
        if axis == 0:
            _fixed_axis0(rhs, fixed, lo, last, hi, periodic, lower, diag, upper, work, add_to, accumulate,
                         cp, inv, q, d_hi)
        elif axis == 1:
            _fixed_axis1(rhs, fixed, lo, last, hi, periodic, lower, diag, upper, work, add_to, accumulate,
                         cp, inv, q, d_hi)
        else:
            tile = max(1, min(_TILE_FIXED, (2 * rhs.shape[1]) // 3))
            _fixed_axis2(rhs, fixed, lo, last, hi, periodic, lower, diag, upper, work, tile,
                         add_to, accumulate, cp, inv, q, d_hi)


_NO_MASK = np.zeros((1, 1, 1), dtype=np.uint8)


def _coefficients(a, size, name):
    a = np.asarray(a)
    if a.shape != (size,) or a.dtype != np.float64:
        raise ValueError(f"{name} must be a float64 array of length {size}")
    return np.ascontiguousarray(a)


# --------------------------------------------------------------------------- shared factors

@nb.njit(**_JIT)
def _factor(lower, diag, upper, lo, last, hi, periodic, cp, inv, q):
    """Thomas factors of rows lo..last: inv[m] = 1/pivot, cp[m] = upper[m]/pivot.
    Periodic: q solves the reduced system with minus the x[hi] column as right-hand side;
    returns 1 / (diag[hi] + lower[hi] q[last] + upper[hi] q[lo]) (else 0)."""
    inv[lo] = 1.0 / diag[lo]
    cp[lo] = upper[lo] * inv[lo]
    for m in range(lo + 1, last + 1):
        inv[m] = 1.0 / (diag[m] - lower[m] * cp[m - 1])
        cp[m] = upper[m] * inv[m]
    if not periodic:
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


# --------------------------------------------------------------------------- shared coefficients

@nb.njit(inline="always", **_JIT)
def _shared_slab0(r, j, k0, k1, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi):
    """Lines (m, j, k0..k1) along axis 0 with the shared factors of :func:`_factor`."""
    s = inv[lo]
    for k in range(k0, k1 + 1):
        r[lo, j, k] *= s
    for m in range(lo + 1, last + 1):
        a, s = lower[m], inv[m]
        for k in range(k0, k1 + 1):
            r[m, j, k] = (r[m, j, k] - a * r[m - 1, j, k]) * s
    for m in range(last - 1, lo - 1, -1):
        c = cp[m]
        for k in range(k0, k1 + 1):
            r[m, j, k] -= c * r[m + 1, j, k]
    if periodic:
        lh, uh = lower[hi], upper[hi]
        for k in range(k0, k1 + 1):
            r[hi, j, k] = (r[hi, j, k] - lh * r[last, j, k] - uh * r[lo, j, k]) * d_hi
        for m in range(lo, last + 1):
            c = q[m]
            for k in range(k0, k1 + 1):
                r[m, j, k] += c * r[hi, j, k]


@nb.njit(inline="always", **_JIT)
def _shared_slab1(r, i, k0, k1, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi):
    """Lines (i, m, k0..k1) along axis 1 with the shared factors."""
    s = inv[lo]
    for k in range(k0, k1 + 1):
        r[i, lo, k] *= s
    for m in range(lo + 1, last + 1):
        a, s = lower[m], inv[m]
        for k in range(k0, k1 + 1):
            r[i, m, k] = (r[i, m, k] - a * r[i, m - 1, k]) * s
    for m in range(last - 1, lo - 1, -1):
        c = cp[m]
        for k in range(k0, k1 + 1):
            r[i, m, k] -= c * r[i, m + 1, k]
    if periodic:
        lh, uh = lower[hi], upper[hi]
        for k in range(k0, k1 + 1):
            r[i, hi, k] = (r[i, hi, k] - lh * r[i, last, k] - uh * r[i, lo, k]) * d_hi
        for m in range(lo, last + 1):
            c = q[m]
            for k in range(k0, k1 + 1):
                r[i, m, k] += c * r[i, hi, k]


@nb.njit(inline="always", **_JIT)
def _shared_tile(work, base, nb_, tile, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi):
    """nb_ transposed lines in work[base + m * tile + b], shared factors."""
    t0 = base + lo * tile
    s = inv[lo]
    for b in range(nb_):
        work[t0 + b] *= s
    for m in range(lo + 1, last + 1):
        a, s = lower[m], inv[m]
        t, tp = base + m * tile, base + (m - 1) * tile
        for b in range(nb_):
            work[t + b] = (work[t + b] - a * work[tp + b]) * s
    for m in range(last - 1, lo - 1, -1):
        c = cp[m]
        t, tn = base + m * tile, base + (m + 1) * tile
        for b in range(nb_):
            work[t + b] -= c * work[tn + b]
    if periodic:
        lh, uh = lower[hi], upper[hi]
        th, tl = base + hi * tile, base + last * tile
        for b in range(nb_):
            work[th + b] = (work[th + b] - lh * work[tl + b] - uh * work[t0 + b]) * d_hi
        for m in range(lo, last + 1):
            c = q[m]
            t = base + m * tile
            for b in range(nb_):
                work[t + b] += c * work[th + b]


@nb.njit(parallel=True, **_JIT)
def _lines_axis0(r, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, target, accumulate):
    n1, n2 = r.shape[1] - 2, r.shape[2] - 2
    for j in nb.prange(1, n1 + 1):
        _shared_slab0(r, j, 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        if accumulate:
            for m in range(lo, hi + 1):
                for k in range(1, n2 + 1):
                    target[m, j, k] += r[m, j, k]


@nb.njit(parallel=True, **_JIT)
def _lines_axis1(r, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, target, accumulate):
    n0, n2 = r.shape[0] - 2, r.shape[2] - 2
    for i in nb.prange(1, n0 + 1):
        _shared_slab1(r, i, 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        if accumulate:
            for m in range(lo, hi + 1):
                for k in range(1, n2 + 1):
                    target[i, m, k] += r[i, m, k]


@nb.njit(parallel=True, **_JIT)
def _lines_axis2(r, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi, work, tile, target, accumulate):
    """Lines along the contiguous axis, ``tile`` lines at a time, transposed into work so that
    the inner loop runs across lines.  Tile of outer index i lives at work[i * region ...]."""
    n0, n1 = r.shape[0] - 2, r.shape[1] - 2
    region = 2 * r.shape[1] * r.shape[2]
    for i in nb.prange(1, n0 + 1):
        base = i * region
        for j0 in range(1, n1 + 1, tile):
            nb_ = min(tile, n1 + 1 - j0)
            for b in range(nb_):
                for m in range(lo, hi + 1):
                    work[base + m * tile + b] = r[i, j0 + b, m]
            _shared_tile(work, base, nb_, tile, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
            if accumulate:
                for b in range(nb_):
                    for m in range(lo, hi + 1):
                        target[i, j0 + b, m] += work[base + m * tile + b]
            else:
                for b in range(nb_):
                    for m in range(lo, hi + 1):
                        r[i, j0 + b, m] = work[base + m * tile + b]


# --------------------------------------------------------------------------- rows fixed per line

@nb.njit(inline="always", **_JIT)
def _fixed_slab0(r, fixed, j, k0, k1, lo, last, hi, periodic, lower, diag, upper, work):
    """Lines (m, j, k0..k1) along axis 0 with per-line factors: cp at work[idx], q at
    work[r.size + idx], idx the flat index in r."""
    s0, s1, s2 = r.shape
    off = r.size
    for k in range(k0, k1 + 1):
        f = np.float64(fixed[lo, j, k])
        g = 1.0 - f
        a, d, u = lower[lo] * g, diag[lo] * g + f, upper[lo] * g
        idx = (lo * s1 + j) * s2 + k
        rden = 1.0 / d
        work[idx] = u * rden
        r[lo, j, k] *= rden
        if periodic:
            work[off + idx] = -(a + (u if lo == last else 0.0)) * rden
    for m in range(lo + 1, last + 1):
        at_last = 1.0 if m == last else 0.0
        for k in range(k0, k1 + 1):
            f = np.float64(fixed[m, j, k])
            g = 1.0 - f
            a, d, u = lower[m] * g, diag[m] * g + f, upper[m] * g
            idx = (m * s1 + j) * s2 + k
            pidx = idx - s1 * s2
            rden = 1.0 / (d - a * work[pidx])
            work[idx] = u * rden
            r[m, j, k] = (r[m, j, k] - a * r[m - 1, j, k]) * rden
            if periodic:
                work[off + idx] = (-u * at_last - a * work[off + pidx]) * rden
    for m in range(last - 1, lo - 1, -1):
        for k in range(k0, k1 + 1):
            idx = (m * s1 + j) * s2 + k
            c = work[idx]
            r[m, j, k] -= c * r[m + 1, j, k]
            if periodic:
                work[off + idx] -= c * work[off + idx + s1 * s2]
    if periodic:
        for k in range(k0, k1 + 1):
            f = np.float64(fixed[hi, j, k])
            g = 1.0 - f
            a, d, u = lower[hi] * g, diag[hi] * g + f, upper[hi] * g
            ql = work[off + (lo * s1 + j) * s2 + k]
            qe = work[off + (last * s1 + j) * s2 + k]
            r[hi, j, k] = (r[hi, j, k] - a * r[last, j, k] - u * r[lo, j, k]) / (d + a * qe + u * ql)
        for m in range(lo, last + 1):
            for k in range(k0, k1 + 1):
                r[m, j, k] += work[off + (m * s1 + j) * s2 + k] * r[hi, j, k]


@nb.njit(inline="always", **_JIT)
def _fixed_slab1(r, fixed, i, k0, k1, lo, last, hi, periodic, lower, diag, upper, work, cbase, qbase):
    """Lines (i, m, k0..k1) along axis 1 with per-line factors: cp at work[cbase + m s2 + k], q at
    work[qbase + m s2 + k] (s2 = r.shape[2])."""
    s2 = r.shape[2]
    qoff = qbase - cbase
    for k in range(k0, k1 + 1):
        f = np.float64(fixed[i, lo, k])
        g = 1.0 - f
        a, d, u = lower[lo] * g, diag[lo] * g + f, upper[lo] * g
        idx = cbase + lo * s2 + k
        rden = 1.0 / d
        work[idx] = u * rden
        r[i, lo, k] *= rden
        if periodic:
            work[qoff + idx] = -(a + (u if lo == last else 0.0)) * rden
    for m in range(lo + 1, last + 1):
        at_last = 1.0 if m == last else 0.0
        for k in range(k0, k1 + 1):
            f = np.float64(fixed[i, m, k])
            g = 1.0 - f
            a, d, u = lower[m] * g, diag[m] * g + f, upper[m] * g
            idx = cbase + m * s2 + k
            pidx = idx - s2
            rden = 1.0 / (d - a * work[pidx])
            work[idx] = u * rden
            r[i, m, k] = (r[i, m, k] - a * r[i, m - 1, k]) * rden
            if periodic:
                work[qoff + idx] = (-u * at_last - a * work[qoff + pidx]) * rden
    for m in range(last - 1, lo - 1, -1):
        for k in range(k0, k1 + 1):
            idx = cbase + m * s2 + k
            c = work[idx]
            r[i, m, k] -= c * r[i, m + 1, k]
            if periodic:
                work[qoff + idx] -= c * work[qoff + idx + s2]
    if periodic:
        for k in range(k0, k1 + 1):
            f = np.float64(fixed[i, hi, k])
            g = 1.0 - f
            a, d, u = lower[hi] * g, diag[hi] * g + f, upper[hi] * g
            ql = work[qbase + lo * s2 + k]
            qe = work[qbase + last * s2 + k]
            r[i, hi, k] = (r[i, hi, k] - a * r[i, last, k] - u * r[i, lo, k]) / (d + a * qe + u * ql)
        for m in range(lo, last + 1):
            for k in range(k0, k1 + 1):
                r[i, m, k] += work[qbase + m * s2 + k] * r[i, hi, k]


@nb.njit(inline="always", **_JIT)
def _fixed_span0(fixed, j, lo, hi, n2):
    """(kmin, kmax): range of the lines (m, j, k) holding a fixed row (kmin > kmax: none)."""
    kmin, kmax = n2 + 1, 0
    for m in range(lo, hi + 1):
        for k in range(1, n2 + 1):
            if fixed[m, j, k]:
                kmin = min(kmin, k)
                kmax = max(kmax, k)
    return kmin, kmax


@nb.njit(inline="always", **_JIT)
def _fixed_span1(fixed, i, lo, hi, n2):
    """As :func:`_fixed_span0` for the lines (i, m, k)."""
    kmin, kmax = n2 + 1, 0
    for m in range(lo, hi + 1):
        for k in range(1, n2 + 1):
            if fixed[i, m, k]:
                kmin = min(kmin, k)
                kmax = max(kmax, k)
    return kmin, kmax


@nb.njit(parallel=True, **_JIT)
def _fixed_axis0(r, fixed, lo, last, hi, periodic, lower, diag, upper, work, target, accumulate,
                 cp, inv, q, d_hi):
    """Per slab j, the lines k = kmin..kmax spanning its fixed rows take per-line factors; the other
    lines of the slab take the shared factors (identical arithmetic for lines without fixed rows)."""
    n1, n2 = r.shape[1] - 2, r.shape[2] - 2
    for j in nb.prange(1, n1 + 1):
        kmin, kmax = _fixed_span0(fixed, j, lo, hi, n2)
        if kmin > kmax:
            _shared_slab0(r, j, 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        else:
            if kmin > 1:
                _shared_slab0(r, j, 1, kmin - 1, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
            _fixed_slab0(r, fixed, j, kmin, kmax, lo, last, hi, periodic, lower, diag, upper, work)
            if kmax < n2:
                _shared_slab0(r, j, kmax + 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        if accumulate:
            for m in range(lo, hi + 1):
                for k in range(1, n2 + 1):
                    target[m, j, k] += r[m, j, k]


@nb.njit(parallel=True, **_JIT)
def _fixed_axis1(r, fixed, lo, last, hi, periodic, lower, diag, upper, work, target, accumulate,
                 cp, inv, q, d_hi):
    """As :func:`_fixed_axis0`, slabs i."""
    n0, n2 = r.shape[0] - 2, r.shape[2] - 2
    for i in nb.prange(1, n0 + 1):
        kmin, kmax = _fixed_span1(fixed, i, lo, hi, n2)
        if kmin > kmax:
            _shared_slab1(r, i, 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        else:
            if kmin > 1:
                _shared_slab1(r, i, 1, kmin - 1, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
            _fixed_slab1(r, fixed, i, kmin, kmax, lo, last, hi, periodic, lower, diag, upper, work,
                         i * r.shape[1] * r.shape[2], r.size + i * r.shape[1] * r.shape[2])
            if kmax < n2:
                _shared_slab1(r, i, kmax + 1, n2, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
        if accumulate:
            for m in range(lo, hi + 1):
                for k in range(1, n2 + 1):
                    target[i, m, k] += r[i, m, k]


@nb.njit(inline="always", **_JIT)
def _fixed_tile(work, fixed, i, j0, tv, tc, tq, nb_, tile, lo, last, hi, periodic, lower, diag, upper):
    """nb_ transposed lines with per-line factors: values at tv, mask then cp at tc, q at tq."""
    t = lo * tile
    for b in range(nb_):
        f = work[tc + t + b]
        g = 1.0 - f
        a, d, u = lower[lo] * g, diag[lo] * g + f, upper[lo] * g
        rden = 1.0 / d
        work[tc + t + b] = u * rden
        work[tv + t + b] *= rden
        if periodic:
            work[tq + t + b] = -(a + (u if lo == last else 0.0)) * rden
    for m in range(lo + 1, last + 1):
        t = m * tile
        at_last = 1.0 if m == last else 0.0
        for b in range(nb_):
            f = work[tc + t + b]
            g = 1.0 - f
            a, d, u = lower[m] * g, diag[m] * g + f, upper[m] * g
            rden = 1.0 / (d - a * work[tc + t - tile + b])
            work[tc + t + b] = u * rden
            work[tv + t + b] = (work[tv + t + b] - a * work[tv + t - tile + b]) * rden
            if periodic:
                work[tq + t + b] = (-u * at_last - a * work[tq + t - tile + b]) * rden
    for m in range(last - 1, lo - 1, -1):
        t = m * tile
        for b in range(nb_):
            c = work[tc + t + b]
            work[tv + t + b] -= c * work[tv + t + tile + b]
            if periodic:
                work[tq + t + b] -= c * work[tq + t + tile + b]
    if periodic:
        th, tl, t0 = hi * tile, last * tile, lo * tile
        for b in range(nb_):
            f = np.float64(fixed[i, j0 + b, hi])
            g = 1.0 - f
            a, d, u = lower[hi] * g, diag[hi] * g + f, upper[hi] * g
            den = d + a * work[tq + tl + b] + u * work[tq + t0 + b]
            work[tv + th + b] = (work[tv + th + b] - a * work[tv + tl + b]
                                 - u * work[tv + t0 + b]) / den
        for m in range(lo, last + 1):
            t = m * tile
            for b in range(nb_):
                work[tv + t + b] += work[tq + t + b] * work[tv + th + b]


@nb.njit(parallel=True, **_JIT)
def _fixed_axis2(r, fixed, lo, last, hi, periodic, lower, diag, upper, work, tile, target, accumulate,
                 cp, inv, q, d_hi):
    """Three tiles per block (values, cp, q), in the work region of outer index i.  The cp tile is
    first loaded with the fixed mask (1.0 / 0.0), which the forward sweep reads and overwrites.
    A tile without fixed rows takes the shared factors instead."""
    n0, n1 = r.shape[0] - 2, r.shape[1] - 2
    region = 2 * r.shape[1] * r.shape[2]
    span = r.shape[2] * tile
    for i in nb.prange(1, n0 + 1):
        tv = i * region
        tc = tv + span
        tq = tc + span
        for j0 in range(1, n1 + 1, tile):
            nb_ = min(tile, n1 + 1 - j0)
            count = 0.0
            for b in range(nb_):
                for m in range(lo, hi + 1):
                    work[tv + m * tile + b] = r[i, j0 + b, m]
                    f = np.float64(fixed[i, j0 + b, m])
                    work[tc + m * tile + b] = f
                    count += f
            if count == 0.0:
                _shared_tile(work, tv, nb_, tile, lo, last, hi, periodic, lower, upper, cp, inv, q, d_hi)
            else:
                _fixed_tile(work, fixed, i, j0, tv, tc, tq, nb_, tile, lo, last, hi, periodic, lower, diag, upper)
            if accumulate:
                for b in range(nb_):
                    for m in range(lo, hi + 1):
                        target[i, j0 + b, m] += work[tv + m * tile + b]
            else:
                for b in range(nb_):
                    for m in range(lo, hi + 1):
                        r[i, j0 + b, m] = work[tv + m * tile + b]


@nb.njit(parallel=True, **_JIT)
def _single_unknown(r, axis, m, coefficient, fixed, has_fixed):
    """Periodic lines of one unknown (e.g. the z line of a 2D grid): (l + d + u) x = rhs."""
    s = 1.0 / coefficient
    if axis == 0:
        for j in nb.prange(1, r.shape[1] - 1):
            for k in range(1, r.shape[2] - 1):
                if not (has_fixed and fixed[m, j, k]):
                    r[m, j, k] *= s
    elif axis == 1:
        for i in nb.prange(1, r.shape[0] - 1):
            for k in range(1, r.shape[2] - 1):
                if not (has_fixed and fixed[i, m, k]):
                    r[i, m, k] *= s
    else:
        for i in nb.prange(1, r.shape[0] - 1):
            for j in range(1, r.shape[1] - 1):
                if not (has_fixed and fixed[i, j, m]):
                    r[i, j, m] *= s


# --------------------------------------------------------------------------- fused y and z sweeps

def solve_along_axes12(y, z, rhs: np.ndarray, fixed: np.ndarray | None = None,
                       work: np.ndarray | None = None, add_to: np.ndarray | None = None) -> None:
    """Two sweeps in one pass over memory: :func:`solve_along_axis` along axis 1, then along axis 2.

    ``y`` and ``z`` are ``(lower, diag, upper, lo, hi, periodic)`` of each sweep (as in
    :func:`solve_along_axis`); ``fixed``, ``work`` and ``add_to`` as there (``add_to`` applies to the
    axis-2 result).  Each x-slab ``rhs[i]`` is solved along y and then along z while it is in cache.
    The result equals the two separate calls (same arithmetic).  A periodic axis needs ``lo < hi``.
    """
    if rhs.ndim != 3 or rhs.dtype != np.float64 or not rhs.flags.c_contiguous:
        raise ValueError("rhs must be a C-contiguous 3D float64 array")
    prepared = []
    for axis, (lower, diag, upper, lo, hi, periodic) in ((1, y), (2, z)):
        size = rhs.shape[axis]
        if not (1 <= lo <= hi <= size - 2) or (periodic and lo == hi):
            raise ValueError(f"axis {axis}: need 1 <= lo <= hi <= {size - 2} (lo < hi if periodic), "
                             f"got lo={lo}, hi={hi}")
        lower = _coefficients(lower, size, "lower")
        diag = _coefficients(diag, size, "diag")
        upper = _coefficients(upper, size, "upper")
        last = hi - 1 if periodic else hi
        factors = np.empty((3, size + 2))
        d_hi = _factor(lower, diag, upper, lo, last, hi, periodic, factors[0], factors[1], factors[2])
        prepared.append((lo, last, hi, bool(periodic), lower, diag, upper, factors[0], factors[1],
                         factors[2], d_hi))
    if work is None:
        work = allocate_work(rhs.shape)
    elif (work.ndim != 1 or work.dtype != np.float64 or not work.flags.c_contiguous
          or work.size < work_size(rhs.shape)):
        raise ValueError(f"work must be a flat float64 array of >= {work_size(rhs.shape)} elements")
    has_fixed = fixed is not None
    if has_fixed:
        if fixed.shape != rhs.shape or not fixed.flags.c_contiguous:
            raise ValueError("fixed must be a C-contiguous array of rhs's shape")
        if fixed.dtype == np.bool_:
            fixed = fixed.view(np.uint8)
        elif fixed.dtype != np.uint8:
            raise ValueError("fixed must be bool or uint8")
    else:
        fixed = _NO_MASK
    accumulate = add_to is not None
    if accumulate:
        if (add_to.shape != rhs.shape or add_to.dtype != np.float64 or not add_to.flags.c_contiguous
                or add_to is rhs):
            raise ValueError("add_to must be a C-contiguous float64 array of rhs's shape, distinct from rhs")
    else:
        add_to = rhs
    if has_fixed:
        tile = max(1, min(_TILE_FIXED, (2 * rhs.shape[1]) // 3))
    else:
        tile = min(_TILE, 2 * rhs.shape[1])
    _lines_axes12(rhs, fixed, has_fixed, *prepared[0], *prepared[1], work, tile, add_to, accumulate)


@nb.njit(parallel=True, **_JIT)
def _lines_axes12(r, fixed, has_fixed, lo1, last1, hi1, per1, lower1, diag1, upper1, cp1, inv1, q1, dhi1,
                  lo2, last2, hi2, per2, lower2, diag2, upper2, cp2, inv2, q2, dhi2, work, tile, target,
                  accumulate):
    """Per x-slab i: the y lines (shared factors, per-line factors on the k-span with fixed rows),
    then the z lines in tiles; slab i's scratch is work[2 i s1 s2 .. 2 (i+1) s1 s2) for both."""
    n0, n1, n2 = r.shape[0] - 2, r.shape[1] - 2, r.shape[2] - 2
    s1, s2 = r.shape[1], r.shape[2]
    region = 2 * s1 * s2
    span = s2 * tile
    for i in nb.prange(1, n0 + 1):
        base = i * region
        kmin, kmax = n2 + 1, 0
        if has_fixed:
            kmin, kmax = _fixed_span1(fixed, i, lo1, hi1, n2)
        if kmin > kmax:
            _shared_slab1(r, i, 1, n2, lo1, last1, hi1, per1, lower1, upper1, cp1, inv1, q1, dhi1)
        else:
            if kmin > 1:
                _shared_slab1(r, i, 1, kmin - 1, lo1, last1, hi1, per1, lower1, upper1, cp1, inv1, q1, dhi1)
            _fixed_slab1(r, fixed, i, kmin, kmax, lo1, last1, hi1, per1, lower1, diag1, upper1, work,
                         base, base + s1 * s2)
            if kmax < n2:
                _shared_slab1(r, i, kmax + 1, n2, lo1, last1, hi1, per1, lower1, upper1, cp1, inv1, q1, dhi1)
        tv = base
        tc = tv + span
        tq = tc + span
        for j0 in range(1, n1 + 1, tile):
            nb_ = min(tile, n1 + 1 - j0)
            count = 0.0
            for b in range(nb_):
                for m in range(lo2, hi2 + 1):
                    work[tv + m * tile + b] = r[i, j0 + b, m]
            if has_fixed:
                for b in range(nb_):
                    for m in range(lo2, hi2 + 1):
                        f = np.float64(fixed[i, j0 + b, m])
                        work[tc + m * tile + b] = f
                        count += f
            if count == 0.0:
                _shared_tile(work, tv, nb_, tile, lo2, last2, hi2, per2, lower2, upper2, cp2, inv2, q2, dhi2)
            else:
                _fixed_tile(work, fixed, i, j0, tv, tc, tq, nb_, tile, lo2, last2, hi2, per2, lower2, diag2,
                            upper2)
            if accumulate:
                for b in range(nb_):
                    for m in range(lo2, hi2 + 1):
                        target[i, j0 + b, m] += work[tv + m * tile + b]
            else:
                for b in range(nb_):
                    for m in range(lo2, hi2 + 1):
                        r[i, j0 + b, m] = work[tv + m * tile + b]
