"""Tridiagonal lines split across ranks: the partition method, without transposes.

A line along a split axis has its rows ``lo..hi`` (global indices) spread over the P ranks of one
communicator (rank r = the r-th block along the axis).  Rank r holds local rows ``first..last`` of
its block.  With the neighbouring values a = x[first - 1] (on rank r - 1) and b = x[last + 1] (on
rank r + 1), the block's part of the solution is

    x = y + a g + b h   on rows first..last,

where y solves the block's rows with a = b = 0, g solves them with right-hand side
``-lower[first]`` in row first (zero elsewhere) and h with ``-upper[last]`` in row last.  Fixed
rows (identity rows of the ``fixed`` mask) hold ``x = rhs`` and do not couple: a fixed row first
(or last) has g = 0 (h = 0).  g and h are the same for every line without a fixed row in the block
(1D, computed once).  A line with one (a body's forcing points) has g = 0 from its first fixed row on
and h = 0 up to its last, and elsewhere g depends on the first fixed row only and h on the last only:
one row of g per first fixed row that occurs and one of h per last fixed row, shared by the lines that
have it.

The block's first and last values u_r = x[first], v_r = x[last] then satisfy, for every line,

    u_r = y_r(first) + g_r(first) v_{r-1} + h_r(first) u_{r+1}
    v_r = y_r(last)  + g_r(last)  v_{r-1} + h_r(last)  u_{r+1},

with v_{-1} = u_P = 0 for non-periodic lines (row lo has no lower and row hi no upper coupling), and
v_{-1} = v_{P-1}, u_P = u_0 for periodic ones.  The
lines are dealt out to the ranks in near-equal chunks: every rank sends the six endpoint values
(y, g, h at first and last) of each chunk's lines to that chunk's rank (``Alltoallv``), solves the
2P-unknown systems of its own chunk by a forward elimination ``(u_r, v_r) = p_r + q_r u_{r+1}`` and a
back substitution, and sends every rank its a = v_{r-1}, b = u_{r+1} of those lines (``Alltoallv``).
Each rank sends 6 and receives 2 values per line of its block, whatever P.  With at most
``GATHERED_CHAIN_RANKS`` ranks the lines are not dealt out: one ``Allgather`` gives every rank the six
values of every block, and each rank solves the whole systems of its own lines (P times the elimination
work, one collective instead of two and no packing).  Two blocks of non-periodic lines need less: the only
unknowns that couple them are v_0 and u_1, with

    u_1 = (y_1(first) + g_1(first) y_0(last)) / (1 - g_1(first) h_0(last)),   v_0 = y_0(last) + h_0(last) u_1,

so the lower block sends y and h of its last row, the upper block y and g of its first row (one
``Sendrecv`` of 2 values per line each way), and both evaluate u_1 in the elimination's own arithmetic:
the same digits as the other two ways.  A rank without active
rows (its block lies outside ``lo..hi``) sends zeros: its unknowns are 0 and uncoupled.

The result equals the serial solve to round-off (a different order of the same elimination).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from . import tridiagonal

_JIT = dict(cache=True, error_model="numpy")
#: communicators of at most this many ranks gather every block's end values on every rank
#: (:func:`exchange_ends`); the 2-rank bench's exchange takes half the time of the dealt-out one
GATHERED_CHAIN_RANKS = 2


def solve_split_lines(comm, axis: int, lower: np.ndarray, diag: np.ndarray, upper: np.ndarray,
                      rhs: np.ndarray, first: int, last: int, couple_low: bool, couple_high: bool,
                      periodic: bool, fixed: np.ndarray | None, work: np.ndarray | None, add_to: np.ndarray | None,
                      scratch: dict, then_z: tuple | None = None) -> None:
    """Solve, in place on the home-layout halo array ``rhs`` of this rank's block, the lines along
    ``axis`` (1 or 2) whose rows are split over the ranks of ``comm`` (comm rank = block index).

    lower/diag/upper: the block's coefficients (1D, local indexing, length ``rhs.shape[axis]``).
    first..last: the block's active rows (local; ``first > last``: none).  couple_low/high: row first
    (last) couples to the block below (above), i.e. it is not the line's global lo (hi), or the line
    is periodic.  periodic: the line wraps (block 0's row first couples to block P-1's row last);
    every block must then have active rows.
    fixed: optional uint8/bool mask of ``rhs.shape`` (identity rows).  work: scratch for
    :func:`tridiagonal.solve_along_axis`.  add_to: optional array of ``rhs.shape`` the solution is
    added to on rows first..last and interior lines (``rhs`` then holds the solution there too).
    scratch: a dict this function keeps its buffers in between calls (per decomposition).
    then_z: optional :func:`tridiagonal.z_sweep_plan` of ``rhs`` (axis 1 only, z whole in the block): each
    x-slab is then solved along z right after its rows are combined, in the same pass (``add_to`` must be
    None: the plan holds the z sweep's own).
    """
    if axis not in (1, 2):
        raise ValueError(f"split lines run along axis 1 or 2, not {axis}")
    if add_to is not None and (add_to.shape != rhs.shape or add_to is rhs):
        raise ValueError("add_to must be an array of rhs's shape, distinct from rhs")
    if then_z is not None and (axis != 1 or add_to is not None or work is None):
        raise ValueError("then_z needs lines along axis 1, a work array and no add_to")
    active = first <= last
    lanes = _lane_shape(rhs.shape, axis)
    ends = _buffer(scratch, ("ends", axis), (6,) + lanes)
    if active:
        fixed, first_fixed, last_fixed, count = _fixed_row_ends(fixed, rhs, axis, first, last, lanes)
        tridiagonal.solve_along_axis(axis, lower, diag, upper, rhs, first, last, False, fixed=fixed, work=work)
        g, h = _shared_couplings(axis, lower, diag, upper, rhs.shape[axis], first, last, couple_low, couple_high)
        for n, (field, row) in enumerate(((rhs, first), (rhs, last), (g, first), (g, last), (h, first),
                                          (h, last))):
            ends[n] = _row_plane(field, axis, row)
        own = _NO_OWN_LINES
        if count:
            own = _masked_couplings(lower, diag, upper, first, last, couple_low, couple_high, first_fixed,
                                    last_fixed)
            lane, g_own, h_own = own
            flagged = lane[0] >= 0
            rows_g, rows_h = lane[0][flagged], lane[1][flagged]
            for n, (field, rows, row) in enumerate(((g_own, rows_g, first), (g_own, rows_g, last),
                                                    (h_own, rows_h, first), (h_own, rows_h, last))):
                ends[2 + n][flagged] = field[rows, row]
    else:
        ends[...] = 0.0
    below, above = exchange_ends(comm, ends, periodic, scratch, axis)
    if then_z is not None:
        own = own if active else _NO_OWN_LINES
        _combine_then_z(rhs, first, last, below, above, g if active else _NO_COUPLING, h if active else _NO_COUPLING,
                        *own, own is not _NO_OWN_LINES, work, *then_z)
        return
    if not active:
        return
    target = rhs if add_to is None else add_to
    _combine(rhs, axis, first, last, below, above, g, h, *own, own is not _NO_OWN_LINES, target,
             add_to is not None)


#: the ways :func:`exchange_ends` can take
EXCHANGE_METHODS = ("pair", "gathered", "dealt")


def exchange_method(parts: int, periodic: bool) -> str:
    """The way :func:`exchange_ends` takes by default on a communicator of ``parts`` ranks: "pair" for the
    non-periodic lines of two blocks, "gathered" up to GATHERED_CHAIN_RANKS ranks, else "dealt"."""
    if parts == 2 and not periodic:
        return "pair"
    return "gathered" if parts <= GATHERED_CHAIN_RANKS else "dealt"


def exchange_ends(comm, ends, periodic, scratch, key, method=None):
    """The neighbouring values of every line of this rank's block, from its endpoint values.

    ends: contiguous (6,) + lanes, per line (y_f, y_l, g_f, g_l, h_f, h_l) of the module docstring (zeros on
    a rank without active rows).  ``method`` (default :func:`exchange_method`): "gathered", every rank
    receives every block's ends (``Allgather``) and solves the 2P-unknown systems of all its lines;
    "dealt", the lines are dealt out in near-equal chunks over the ranks, each rank solves the systems of its
    chunk (``Alltoallv`` there and back); "pair" (two ranks, non-periodic lines), each rank receives the two
    values per line of the other block's row next to it (``Sendrecv``) and evaluates the one unknown that
    couples the blocks.  All three give the same digits (the same elimination of each line).  Returns
    (below, above), each of shape lanes: x[first - 1] and x[last + 1] of every line (views of scratch buffers
    under ``key``)."""
    from .parallel import split   # (start, count) of chunk c: the decomposition's own block split

    lanes = ends.shape[1:]
    count = int(np.prod(lanes))
    parts, me = comm.Get_size(), comm.Get_rank()
    method = exchange_method(parts, periodic) if method is None else method
    if method not in EXCHANGE_METHODS or (method == "pair" and (parts != 2 or periodic)):
        raise ValueError(f"exchange method {method!r} for {parts} ranks, periodic {periodic}")
    if method == "pair":
        flat = ends.reshape(6, count)
        send = _buffer(scratch, ("pair send", key), (2, count))
        received = _buffer(scratch, ("pair received", key), (2, count))
        send[0], send[1] = (flat[1], flat[5]) if me == 0 else (flat[0], flat[2])
        comm.Sendrecv([send, _double()], dest=1 - me, recvbuf=[received, _double()], source=1 - me)
        lower_end, upper_end = (send, received) if me == 0 else (received, send)
        neighbours = _buffer(scratch, ("neighbours", key), (2, count))
        _pair_values(lower_end, upper_end, me == 1, neighbours)
        return neighbours[0].reshape(lanes), neighbours[1].reshape(lanes)
    if method == "gathered":
        every = _buffer(scratch, ("every block", key), (parts, 6, count))
        comm.Allgather([ends.reshape(6, count), _double()], [every, _double()])
        solved = _buffer(scratch, ("solved every block", key), (parts, 2, count))
        _neighbour_values(every, periodic, solved, _buffer(scratch, ("elimination", key), (6 * parts + 5, count)))
        return solved[me, 0].reshape(lanes), solved[me, 1].reshape(lanes)
    chunks = [split(count, parts, c) for c in range(parts)]
    flat = ends.reshape(6, count)
    send = _buffer(scratch, ("send", key), (6 * count,))
    for start, n in chunks:
        send[6 * start:6 * (start + n)] = flat[:, start:start + n].reshape(-1)
    mine = chunks[me][1]
    gathered_ends = _buffer(scratch, ("gathered", key), (parts, 6, mine))
    comm.Alltoallv([send, [6 * n for _, n in chunks], [6 * st for st, _ in chunks], _double()],
                   [gathered_ends, [6 * mine] * parts, [6 * mine * r for r in range(parts)], _double()])
    solved = _buffer(scratch, ("solved", key), (parts, 2, mine))
    _neighbour_values(gathered_ends, periodic, solved, _buffer(scratch, ("elimination", key), (6 * parts + 5, mine)))
    back = _buffer(scratch, ("back", key), (2 * count,))
    comm.Alltoallv([solved, [2 * mine] * parts, [2 * mine * r for r in range(parts)], _double()],
                   [back, [2 * n for _, n in chunks], [2 * st for st, _ in chunks], _double()])
    neighbours = _buffer(scratch, ("neighbours", key), (2, count))
    for start, n in chunks:
        neighbours[:, start:start + n] = back[2 * start:2 * (start + n)].reshape(2, n)
    return neighbours[0].reshape(lanes), neighbours[1].reshape(lanes)


def _lane_shape(shape, axis):
    """Interior extents of the two axes other than ``axis`` (the lines of one block)."""
    return tuple(n - 2 for a, n in enumerate(shape) if a != axis)


def _buffer(scratch, key, shape):
    buf = scratch.get(key)
    if buf is None or buf.shape != tuple(shape):
        buf = scratch[key] = np.zeros(shape)
    return buf


def _row_plane(field, axis, row):
    """The interior lines' values at ``row`` along ``axis``: a view of shape (lanes), or the scalar
    ``field[row]`` of a 1D (shared) field."""
    if field.ndim == 1:
        return field[row]
    return field[1:-1, row, 1:-1] if axis == 1 else field[1:-1, 1:-1, row]


def _shared_couplings(axis, lower, diag, upper, size, first, last, couple_low, couple_high):
    """g and h of the block without fixed rows: 1D arrays along the axis (the same for every line),
    from the same elimination as the block solve (one line of a small array)."""
    out = []
    for couple, value, row in ((couple_low, -lower[first], first), (couple_high, -upper[last], last)):
        shape = [3, 3, 3]
        shape[axis] = size
        line = np.zeros(shape)
        if couple:
            index = [1, 1, 1]
            index[axis] = row
            line[tuple(index)] = value
            tridiagonal.solve_along_axis(axis, lower, diag, upper, line, first, last, False)
        out.append(np.ascontiguousarray(line[1, :, 1] if axis == 1 else line[1, 1, :]))
    return out


_NO_OWN_LINES = (np.full((2, 1, 1), -1, dtype=np.int32), np.zeros((1, 1)), np.zeros((1, 1)))
_NO_COUPLING = np.zeros(1)


def _fixed_row_ends(fixed, rhs, axis, first, last, lanes):
    """(mask, first_fixed, last_fixed, count): the mask as uint8 (None where no line holds a fixed row in rows
    first..last), the first and the last fixed row of each interior line along ``axis`` in those rows (int32 of
    shape lanes; last + 1 and first - 1 for a line without one: :func:`_mark_fixed_rows`), and how many lines
    hold one."""
    if fixed is None:
        return None, None, None, 0
    mask, _, words = tridiagonal._checked_mask(fixed, rhs)
    first_fixed, last_fixed = np.empty(lanes, dtype=np.int32), np.empty(lanes, dtype=np.int32)
    count = int(_mark_fixed_rows(mask, words, axis, first, last, first_fixed, last_fixed))
    return (mask if count else None), first_fixed, last_fixed, count


@nb.njit(parallel=True, **_JIT)
def _mark_fixed_rows(mask, words, axis, first, last, first_fixed, last_fixed):
    """first_fixed[a - 1, b - 1] and last_fixed[a - 1, b - 1]: the first and the last row r in first..last where the
    line (a, b) along ``axis`` (1 or 2) of the uint8 mask (halo layout) is set (last + 1 and first - 1 where it is
    set in none); returns the number of lines set in some row.  An x-slab is read byte by byte only where its
    words over those rows are not all zero (:func:`tridiagonal._bytes_set`)."""
    s1, s2 = mask.shape[1], mask.shape[2]
    count = 0
    for a in nb.prange(1, mask.shape[0] - 1):
        lo, hi = first_fixed[a - 1], last_fixed[a - 1]
        lo[:] = last + 1
        hi[:] = first - 1
        slab = a * s1 * s2
        b0 = slab + first * s2 + 1 if axis == 1 else slab + s2 + first
        b1 = slab + last * s2 + s2 - 2 if axis == 1 else slab + (s1 - 2) * s2 + last
        if not tridiagonal._bytes_set(words, b0, b1):
            continue
        if axis == 1:
            for r in range(first, last + 1):
                for b in range(1, s2 - 1):
                    set_here = mask[a, r, b] != 0
                    lo[b - 1] = r if (set_here and lo[b - 1] > last) else lo[b - 1]
                    hi[b - 1] = r if set_here else hi[b - 1]
        else:
            for b in range(1, s1 - 1):
                for r in range(first, last + 1):
                    if mask[a, b, r]:
                        lo[b - 1] = min(lo[b - 1], r)
                        hi[b - 1] = r
        n = 0
        for b in range(lo.size):
            n += 1 if lo[b] <= last else 0
        count += n
    return count


def _masked_couplings(lower, diag, upper, first, last, couple_low, couple_high, first_fixed, last_fixed):
    """g and h of the lines of the block that hold a fixed row in first..last (:func:`_fixed_row_ends`):
    (lane, g_own, h_own).  A line's g is zero from its first fixed row on and, before it, depends on that row
    only; its h is zero up to its last fixed row and, after it, depends on that row only (the elimination
    restarts there).  So g_own holds one row of g per first fixed row that occurs and h_own one row of h per last
    fixed row (each (count, size along the axis), :func:`_coupling_tables`), and lane (2, lanes; int32) gives each
    line its row of g_own (lane[0]) and of h_own (lane[1]), -1 for the lines that take the shared g and h."""
    flagged = first_fixed <= last
    first_rows, g_row = np.unique(first_fixed[flagged], return_inverse=True)
    last_rows, h_row = np.unique(last_fixed[flagged], return_inverse=True)
    lane = np.full((2,) + first_fixed.shape, -1, dtype=np.int32)
    lane[0][flagged], lane[1][flagged] = g_row, h_row
    g_own, h_own = np.zeros((first_rows.size, lower.size)), np.zeros((last_rows.size, lower.size))
    _coupling_tables(lower, diag, upper, first, last, couple_low, couple_high, first_rows.astype(np.int64),
                     last_rows.astype(np.int64), g_own, h_own)
    return lane, g_own, h_own


@nb.njit(**_JIT)
def _coupling_tables(lower, diag, upper, first, last, couple_low, couple_high, first_rows, last_rows, g, h):
    """g[n] (rows first..last): the block solve of -lower[first] e_first (zero without the coupling) for a line
    whose first fixed row is first_rows[n] (an identity row, so g is zero from there on and the rows before it
    are eliminated as in a line without fixed rows); h[n]: that of -upper[last] e_last for a line whose last
    fixed row is last_rows[n] (the elimination restarts after it; h is zero up to it).  The arithmetic is a
    single line's elimination with its fixed rows as identity rows, so each line's g and h are those of its own
    elimination bit for bit (up to the sign of zeros)."""
    cp, forward = np.zeros(last + 1), np.zeros(last + 1)
    for r in range(first, last + 1):
        d, rg = diag[r], (-lower[first] if (r == first and couple_low) else 0.0)
        if r > first:
            d -= lower[r] * cp[r - 1]
            rg -= lower[r] * forward[r - 1]
        inv = 1.0 / d
        cp[r] = upper[r] * inv
        forward[r] = rg * inv
    for n in range(first_rows.size):
        f = first_rows[n]
        if f > first:
            g[n, f - 1] = forward[f - 1]
        for r in range(f - 2, first - 1, -1):
            g[n, r] = forward[r] - cp[r] * g[n, r + 1]
    restarted = np.zeros(last + 1)
    for n in range(last_rows.size):
        f = last_rows[n]
        if f == last or not couple_high:
            continue
        for r in range(f + 1, last + 1):
            d = diag[r] - lower[r] * restarted[r - 1] if r > f + 1 else diag[r]
            inv = 1.0 / d
            restarted[r] = upper[r] * inv
            if r == last:
                h[n, r] = -upper[last] * inv
        for r in range(last - 1, f, -1):
            h[n, r] = 0.0 - restarted[r] * h[n, r + 1]


def _double():
    from mpi4py import MPI
    return MPI.DOUBLE


@nb.njit(**_JIT)
def _pair_values(lower_end, upper_end, upper, out):
    """Two blocks of non-periodic lines: ``out[0]`` = x[first - 1] and ``out[1]`` = x[last + 1] of this rank's
    block (the upper one where ``upper``) for every line, from the lower block's (y_l, h_l) = lower_end and
    the upper block's (y_f, g_f) = upper_end: u_1 and v_0 of the module docstring, in the arithmetic of
    :func:`_neighbour_values` (the same digits)."""
    for m in range(out.shape[1]):
        yl, hl = lower_end[0, m], lower_end[1, m]
        yf, gf = upper_end[0, m], upper_end[1, m]
        u = (yf + gf * yl) * (1.0 / (1.0 - gf * hl))
        if upper:
            out[0, m] = yl + hl * u
            out[1, m] = 0.0
        else:
            out[0, m] = 0.0
            out[1, m] = u


@nb.njit(**_JIT)
def _neighbour_values(ends, periodic, out, work):
    """For every block r and line m: ``out[r, 0, m]`` = x[first - 1] and ``out[r, 1, m]`` = x[last + 1]
    of block r, from the endpoint values ``ends[r, :, m] = (y_f, y_l, g_f, g_l, h_f, h_l)`` of every
    block: the 2P-unknown system of the module docstring, eliminated forward as
    (u_r, v_r) = (pu_r, pv_r) + (qu_r, qv_r) u_{r+1}, then substituted back.  The loops over the lines
    are innermost (every line's recurrence is independent), so that they vectorize.
    work: scratch of shape (6 P + 5, lines): the elimination's coefficients per block and line, and the
    running values of each line.

    Periodic lines: block 0's value below is theta = v_{P-1} and block P-1's value above is
    phi = u_0.  The elimination is carried with theta as a parameter (p = p0 + theta p1), the back
    substitution gives u_0 and v_{P-1} as affine functions of theta and phi, and the 2 x 2 system
    u_0 = phi, v_{P-1} = theta fixes them."""
    parts, count = ends.shape[0], ends.shape[2]
    pu0, pu1, qu = work[0:parts], work[parts:2 * parts], work[2 * parts:3 * parts]
    pv0, pv1, qv = work[3 * parts:4 * parts], work[4 * parts:5 * parts], work[5 * parts:6 * parts]
    p0, p1, q = work[6 * parts], work[6 * parts + 1], work[6 * parts + 2]   # v_{r-1} = p0 + theta p1 + q u_r
    theta, u_next = work[6 * parts + 3], work[6 * parts + 4]
    start = 1.0 if periodic else 0.0
    for m in range(count):
        p0[m] = 0.0
        p1[m] = start
        q[m] = 0.0
    for r in range(parts):
        for m in range(count):
            yf, yl = ends[r, 0, m], ends[r, 1, m]
            gf, gl = ends[r, 2, m], ends[r, 3, m]
            hf, hl = ends[r, 4, m], ends[r, 5, m]
            qm = q[m]
            s = 1.0 / (1.0 - gf * qm)
            u0 = (yf + gf * p0[m]) * s
            u1 = gf * p1[m] * s
            uq = hf * s
            pu0[r, m], pu1[r, m], qu[r, m] = u0, u1, uq
            v0 = yl + gl * (p0[m] + qm * u0)
            v1 = gl * (p1[m] + qm * u1)
            vq = gl * qm * uq + hl
            pv0[r, m], pv1[r, m], qv[r, m] = v0, v1, vq
            p0[m], p1[m], q[m] = v0, v1, vq
    last = parts - 1
    for m in range(count):
        theta[m] = 0.0
        u_next[m] = 0.0
    if periodic:
        for m in range(count):
            c = a = 0.0                   # u_0 = c + theta a + phi b
            b = 1.0
            for r in range(parts - 1, -1, -1):
                c = pu0[r, m] + qu[r, m] * c
                a = pu1[r, m] + qu[r, m] * a
                b = qu[r, m] * b
            det = (1.0 - b) * (1.0 - pv1[last, m]) - a * qv[last, m]
            u_next[m] = (c * (1.0 - pv1[last, m]) + a * pv0[last, m]) / det          # phi
            theta[m] = ((1.0 - b) * pv0[last, m] + qv[last, m] * c) / det
    for r in range(parts - 1, -1, -1):
        for m in range(count):
            un = u_next[m]
            out[r, 1, m] = un
            th = theta[m]
            if r + 1 < parts:
                out[r + 1, 0, m] = pv0[r, m] + th * pv1[r, m] + qv[r, m] * un
            u_next[m] = pu0[r, m] + th * pu1[r, m] + qu[r, m] * un
    for m in range(count):
        out[0, 0, m] = theta[m]


@nb.njit(inline="always", **_JIT)
def _combine_y_slab(x, i, first, last, below, above, g, h, lane, g_own, h_own, has_own, target, accumulate):
    """:func:`_combine` of x-slab i for lines along axis 1 (rows j = first..last, lanes k)."""
    n1, n2 = x.shape[1] - 2, x.shape[2] - 2
    for j in range(max(first, 1), min(last, n1) + 1):
        gj, hj = g[j], h[j]
        for k in range(1, n2 + 1):
            a, b = below[i - 1, k - 1], above[i - 1, k - 1]
            own = lane[0, i - 1, k - 1] if has_own else -1
            if own >= 0:
                value = x[i, j, k] + a * g_own[own, j] + b * h_own[lane[1, i - 1, k - 1], j]
            else:
                value = x[i, j, k] + a * gj + b * hj
            x[i, j, k] = value
            if accumulate:
                target[i, j, k] += value


@nb.njit(parallel=True, **_JIT)
def _combine(x, axis, first, last, below, above, g, h, lane, g_own, h_own, has_own, target, accumulate):
    """x += below g + above h on rows first..last along ``axis``; g, h: 1D along ``axis``, the couplings of
    the lines without fixed rows; the lines with ``lane[0] >= 0`` (``has_own``) take g_own[lane[0]], h_own[lane[1]]
    instead.  target += x if accumulate."""
    n0, n1, n2 = x.shape[0] - 2, x.shape[1] - 2, x.shape[2] - 2
    for i in nb.prange(1, n0 + 1):
        if axis == 1:
            _combine_y_slab(x, i, first, last, below, above, g, h, lane, g_own, h_own, has_own, target, accumulate)
            continue
        for j in range(1, n1 + 1):
            own = lane[0, i - 1, j - 1] if has_own else -1
            own_h = lane[1, i - 1, j - 1] if has_own else -1
            a, b = below[i - 1, j - 1], above[i - 1, j - 1]
            for k in range(max(first, 1), min(last, n2) + 1):
                if own >= 0:
                    value = x[i, j, k] + a * g_own[own, k] + b * h_own[own_h, k]
                else:
                    value = x[i, j, k] + a * g[k] + b * h[k]
                x[i, j, k] = value
                if accumulate:
                    target[i, j, k] += value


@nb.njit(parallel=True, **_JIT)
def _combine_then_z(x, first, last, below, above, g, h, lane, g_own, h_own, has_own, work, s1, mask, has_mask,
                    words, line, factors, tiles, target, accumulate):
    """Per x-slab i: the axis-1 lines' combine (:func:`_combine_y_slab`; none where first > last), then the
    slab's lines along axis 2 (:func:`tridiagonal.z_sweep_slab`, the plan's arguments after ``work``) while
    it is in cache."""
    y = x.reshape((x.shape[0] * x.shape[1], 1, x.shape[2]))
    for i in nb.prange(1, x.shape[0] - 1):
        _combine_y_slab(x, i, first, last, below, above, g, h, lane, g_own, h_own, has_own, x, False)
        tridiagonal.z_sweep_slab(i, work, y, s1, mask, has_mask, words, line, factors, tiles, target, accumulate)


def solve_split_shifted_lines(comm, c: np.ndarray, lower: np.ndarray, upper: np.ndarray, couple_low: bool,
                              couple_high: bool, periodic: bool, decouple_first_line: bool, scratch: dict,
                              pivots: np.ndarray) -> None:
    """Solve in place the lines along the middle axis of the interior array ``c`` (s, m, t) whose rows are
    split over the ranks of ``comm`` (comm rank = block index): for every line (i, k),
    ``(A + (lam_a[i] + lam_b[k]) I) x = c[i, :, k]`` with A the tridiagonal rows lower/diag/upper (length
    m, this block's rows of the global operator; lower[0] and upper[m - 1] couple to the blocks below and
    above where couple_low / couple_high), the diagonal and shifts held by ``pivots`` =
    :func:`split_shifted_pivots` (lam_a, lam_b, lower, diag, upper).  The pressure-Poisson solve's split
    lines (:class:`ibm_solver.ns.poisson.DirectPoissonSolver`), one per pair of modes of the two transformed
    axes.

    Every line's block has its own factors (its shift), read from its reciprocal pivots, so the block solve
    (y), g and h of the module docstring come from one elimination per line without a division; the block
    keeps y in ``c`` and recomputes g and h after the exchange (no other field-sized scratch).
    decouple_first_line: line (0, 0) is singular (both shifts 0): its couplings are set to zero here, so its
    values come back as the block solve alone, which the caller replaces.  Every block must hold at least
    one row.
    """
    s, m, t = c.shape
    if pivots.shape != c.shape or pivots.dtype != np.float64:
        raise ValueError(f"pivots must be a float64 array of shape {c.shape}")
    ends = _buffer(scratch, ("ends", "shifted"), (6, s, t))
    _shifted_block_solve(c, lower, upper, couple_low, couple_high, ends, pivots)
    if decouple_first_line:
        ends[2:, 0, 0] = 0.0
    below, above = exchange_ends(comm, ends, periodic, scratch, "shifted")
    _shifted_block_combine(c, lower, upper, couple_low, couple_high, below, above, pivots)


def split_shifted_pivots(lam_a: np.ndarray, lam_b: np.ndarray, lower: np.ndarray, diag: np.ndarray,
                         upper: np.ndarray) -> np.ndarray:
    """The reciprocal pivots of the block elimination of every line (i, k) of
    :func:`solve_split_shifted_lines`: (len(lam_a), m, len(lam_b)), row j's
    1 / (diag[j] + lam_a[i] + lam_b[k] - lower[j] upper[j-1] r_{j-1}) in the elimination's own order of
    operations (the operator does not change between solves)."""
    pivots = np.empty((len(lam_a), len(diag), len(lam_b)))
    _split_pivots(np.ascontiguousarray(lam_a, dtype=np.float64), np.ascontiguousarray(lam_b, dtype=np.float64),
                  np.ascontiguousarray(lower, dtype=np.float64), np.ascontiguousarray(diag, dtype=np.float64),
                  np.ascontiguousarray(upper, dtype=np.float64), pivots)
    return pivots


@nb.njit(parallel=True, **_JIT)
def _split_pivots(lam_a, lam_b, lower, diag, upper, r):
    s, m, t = r.shape
    for i in nb.prange(s):
        for k in range(t):
            r[i, 0, k] = 1.0 / (diag[0] + lam_a[i] + lam_b[k])
        for j in range(1, m):
            lj, dj, u_prev = lower[j], diag[j] + lam_a[i], upper[j - 1]
            for k in range(t):
                r[i, j, k] = 1.0 / (dj + lam_b[k] - lj * (u_prev * r[i, j - 1, k]))


@nb.njit(**_JIT)
def _shifted_factors(i, lower, upper, couple_low, cp, g, c, solve, pivots):
    """Forward elimination of the m rows of every line (i, k) with its reciprocal pivots pivots[i, :, k]:
    cp[j, k] the eliminated upper coefficients, g the forward pass of the right-hand side -lower[0] e_0
    (zero without couple_low) and, if ``solve``, c[i] the forward pass of the line's own right-hand side."""
    m, t = cp.shape
    g0 = -lower[0] if couple_low else 0.0
    for k in range(t):
        r = pivots[i, 0, k]
        cp[0, k] = upper[0] * r
        g[0, k] = g0 * r
        if solve:
            c[i, 0, k] *= r
    for j in range(1, m):
        lj, uj = lower[j], upper[j]
        for k in range(t):
            r = pivots[i, j, k]
            cp[j, k] = uj * r
            g[j, k] = -lj * g[j - 1, k] * r
            if solve:
                c[i, j, k] = (c[i, j, k] - lj * c[i, j - 1, k]) * r


@nb.njit(**_JIT)
def _eliminated(i, lower, upper, couple_low, couple_high, c, solve, pivots):
    """(cp, g, h) of the lines (i, :): :func:`_shifted_factors` into new (m, t) arrays cp and g, and h (t,)
    the last row of the coupling solution h, -upper[m-1] e_{m-1} eliminated (-cp[m-1]; zero without
    couple_high).  The back substitution continues h_j = -cp[j] h_{j+1}."""
    m, t = c.shape[1], c.shape[2]
    cp = np.empty((m, t))
    g = np.empty((m, t))
    _shifted_factors(i, lower, upper, couple_low, cp, g, c, solve, pivots)
    h = np.empty(t)
    for k in range(t):
        h[k] = -cp[m - 1, k] if couple_high else 0.0
    return cp, g, h


@nb.njit(parallel=True, **_JIT)
def _shifted_block_solve(c, lower, upper, couple_low, couple_high, ends, pivots):
    """c[i, :, k] <- the block solve y of every line; ends[:, i, k] = (y_f, y_l, g_f, g_l, h_f, h_l)."""
    s, m, t = c.shape
    for i in nb.prange(s):
        cp, g, h = _eliminated(i, lower, upper, couple_low, couple_high, c, True, pivots)
        for k in range(t):
            ends[1, i, k] = c[i, m - 1, k]
            ends[3, i, k] = g[m - 1, k]
            ends[5, i, k] = h[k]
        for j in range(m - 2, -1, -1):
            for k in range(t):
                c[i, j, k] -= cp[j, k] * c[i, j + 1, k]
                g[j, k] -= cp[j, k] * g[j + 1, k]
                h[k] = -cp[j, k] * h[k]
        for k in range(t):
            ends[0, i, k] = c[i, 0, k]
            ends[2, i, k] = g[0, k]
            ends[4, i, k] = h[k]


@nb.njit(parallel=True, **_JIT)
def _shifted_block_combine(c, lower, upper, couple_low, couple_high, below, above, pivots):
    """c[i, :, k] += below[i, k] g + above[i, k] h for every line, g and h recomputed from the same
    elimination as :func:`_shifted_block_solve` (the same digits)."""
    s, m, t = c.shape
    for i in nb.prange(s):
        cp, g, h = _eliminated(i, lower, upper, couple_low, couple_high, c, False, pivots)
        for k in range(t):
            c[i, m - 1, k] += below[i, k] * g[m - 1, k] + above[i, k] * h[k]
        for j in range(m - 2, -1, -1):
            for k in range(t):
                g[j, k] -= cp[j, k] * g[j + 1, k]
                h[k] = -cp[j, k] * h[k]
                c[i, j, k] += below[i, k] * g[j, k] + above[i, k] * h[k]
