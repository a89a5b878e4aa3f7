"""Forcing points of a zero-thickness plate (:class:`~.shapes.Sheet`), forced from both sides.

For component ``comp`` (0: u on x-faces, 1: v on y-faces, 2: w on z-faces) and a sheet at pose (R, x0)
with velocity (v0, omega).  X = R[:, 0] . (x - x0) is the signed distance of a point from the plane of
the sheet; Y, Z its body-frame planform coordinates.

* A grid line from a point f to its neighbour n along an axis *crosses the sheet* when X changes sign
  from f to n (X_f != 0, X_f X_n <= 0) and the crossing point x_c = f + tau (n - f), tau = X_f / (X_f - X_n)
  (exact: X is linear along the line), lies in the planform.
* A point with at least one crossing line is a *forcing point*.  Both points that straddle the sheet
  on every crossing line are forced, so no grid line passes through the sheet without a forced
  point (no leak, at any thickness-to-spacing ratio, since there is no thickness).
* Its target uses only its own side.  Along a crossing direction d the same-side neighbour o = f - d
  and the no-slip value V(x_c) at the crossing give, by linear interpolation along the line,
  u_f = (V(x_c) - s u_o) / (1 - s) with s = -a / h_o <= 0 (a = |x_c - f|, h_o = |f - o|), a convex
  combination (weight of u_o at most 1/2): never an extrapolation.  Directions are combined as in
  :mod:`.forcing_points`: u_f = sum_d [V_d - s_d u_o,d] / sum_d (1 - s_d), exact for rigid-body fields.
* A point exactly on the sheet (X_f = 0, in the planform) takes the rigid velocity V(x_f).
* ``inside`` is the on-sheet flag (the sheet has no interior volume).
* Mass source only in the cells the sheet cuts (``cell_cut``: the cell between a forcing point and its
  neighbour across, along the point's own axis).  There it is the Kim et al. (2001) source of the cell's
  forcing faces, so that D u - q is the divergence with the rigid velocity on them: a cut cell, whose
  faces are all forced and whose two halves lie on opposite sides of the sheet, imposes no constraint
  that the targets would have to violate.  Every other cell is fluid and keeps D u = 0 with its forcing
  faces at their own values.  The sum of q over the cut cells (zero for an exactly rigid field) is
  removed uniformly over them, so that a closed domain's pressure equation stays solvable.

All work is inside the sheet's bounding box with one point of margin: X is tabulated there once (on
one thread: a parallel launch costs more than this work); a branch-free pass marks the candidates (X
changes sign towards a neighbour, or the point lies on the plane) and counts them per x-slab; each
candidate is classified once, its arrays filled in parallel over the box's x-slabs, and the candidates
that are neither forcing points nor on the sheet are dropped.  The crossing point is computed only where
X changes sign.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .pointwise import allocate_points, axis_step, body_coords, max_spacing, rigid_velocity
from .shapes import planform_edges

ON_SHEET = 1e-12  # |X_f| below this fraction of the local spacing: the point lies on the sheet


@numba.njit(inline="always", cache=True, error_model="numpy")
def _in_planform(params, table, Y, Z):
    if Z < params[1] or Z > params[2]:
        return False
    te, le = planform_edges(params, table, Z)
    return te <= Y <= le


@numba.njit(cache=True, error_model="numpy")
def _normal_on_box(R, x0, px, py, pz, first, X):
    """X (signed distance from the sheet's plane) at the points first-1 .. first-1+shape of each axis."""
    ni, nj, nk = X.shape
    for a in range(ni):
        x = px[first[0] - 1 + a] - x0[0]
        for b in range(nj):
            y = py[first[1] - 1 + b] - x0[1]
            for c in range(nk):
                z = pz[first[2] - 1 + c] - x0[2]
                X[a, b, c] = R[0, 0] * x + R[1, 0] * y + R[2, 0] * z


@numba.njit(inline="always", cache=True, error_model="numpy")
def _point(params, table, R, x0, v0, om, comp, px, py, pz, i, j, k, a, b, c, X, hloc, active,
           nbr_ijk, svals, vvals):
    """Crossing directions of point (i, j, k) (box index (a, b, c)): returns m (number of directions,
    -1: on the sheet, 0: not a forcing point) and fills nbr_ijk[m, 3] (same-side neighbours), svals[m],
    vvals[m]."""
    Xf = X[a, b, c]
    xf, yf, zf = px[i], py[j], pz[k]
    if abs(Xf) <= ON_SHEET * hloc:
        _, Yf, Zf = body_coords(R, x0, xf, yf, zf)
        return -1 if _in_planform(params, table, Yf, Zf) else 0
    m = 0
    for axis in range(3):
        if not active[axis]:
            continue
        for sgn in (-1, 1):
            da, db, dc = axis_step(axis, sgn)
            Xn = X[a + da, b + db, c + dc]
            if Xf * Xn > 0.0:
                continue
            xn, yn, zn = px[i + da], py[j + db], pz[k + dc]
            tau = Xf / (Xf - Xn)
            xc, yc, zc = xf + tau * (xn - xf), yf + tau * (yn - yf), zf + tau * (zn - zf)
            _, Yc, Zc = body_coords(R, x0, xc, yc, zc)
            if not _in_planform(params, table, Yc, Zc):
                continue
            xo, yo, zo = px[i - da], py[j - db], pz[k - dc]
            dist_c = tau * math.sqrt((xn - xf) ** 2 + (yn - yf) ** 2 + (zn - zf) ** 2)
            dist_o = math.sqrt((xf - xo) ** 2 + (yf - yo) ** 2 + (zf - zo) ** 2)
            svals[m] = -dist_c / dist_o
            vvals[m] = rigid_velocity(comp, v0, om, x0, xc, yc, zc)
            nbr_ijk[m, 0], nbr_ijk[m, 1], nbr_ijk[m, 2] = i - da, j - db, k - dc
            m += 1
    return m


@numba.njit(cache=True, error_model="numpy")
def _box_spacing(px, py, pz, first, shape):
    """The largest spacing between neighbouring points of the box X covers (an upper bound of
    :func:`max_spacing` at every interior box point)."""
    h = 0.0
    for axis in range(3):
        c = px if axis == 0 else (py if axis == 1 else pz)
        for m in range(first[axis] - 1, first[axis] - 2 + shape[axis]):
            h = max(h, c[m + 1] - c[m])
    return h


@numba.njit(cache=True, error_model="numpy")
def _candidates(X, active, off_sheet):
    """cand[a, b, c]: whether box point (a, b, c) (interior of X's box) may be a forcing point or lie on
    the sheet: |X| <= off_sheet, or X changes sign (or vanishes) towards a neighbour along an active
    axis (the test :func:`_point` makes first).  count[a]: the candidates of slab a.  The test is
    branch-free, so that the loop over c vectorizes; one thread (as :func:`_normal_on_box`)."""
    ni, nj, nk = X.shape
    cand = np.zeros((ni, nj, nk), np.bool_)
    count = np.zeros(ni, np.int64)
    ax, ay, az = active[0], active[1], active[2]
    for a in range(1, ni - 1):
        n = 0
        for b in range(1, nj - 1):
            for c in range(1, nk - 1):
                f = X[a, b, c]
                hit = ((abs(f) <= off_sheet)
                       | (ax & ((f * X[a - 1, b, c] <= 0.0) | (f * X[a + 1, b, c] <= 0.0)))
                       | (ay & ((f * X[a, b - 1, c] <= 0.0) | (f * X[a, b + 1, c] <= 0.0)))
                       | (az & ((f * X[a, b, c - 1] <= 0.0) | (f * X[a, b, c + 1] <= 0.0))))
                cand[a, b, c] = hit
                n += hit
        count[a] = n
    return cand, count


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _fill_points(params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz, active, dims, first, X, cand, offset,
                 flat, ijk, xyz, vol, inside, forcing, const, nbr, coef, vbody, cell_cut, keep):
    """The point arrays of the candidates (:func:`_candidates`), in box order: those of slab a from
    offset[a]; keep[p] is false where candidate p is neither a forcing point nor on the sheet."""
    ni, nj, nk = X.shape
    n1, n2 = dims[1], dims[2]
    for a in numba.prange(1, ni - 1):
        nbr_ijk = np.zeros((6, 3), np.int64)
        svals = np.zeros(6)
        vvals = np.zeros(6)
        i = first[0] - 1 + a
        p = offset[a]
        for b in range(1, nj - 1):
            j = first[1] - 1 + b
            for c in range(1, nk - 1):
                if not cand[a, b, c]:
                    continue
                k = first[2] - 1 + c
                h = max_spacing(px, py, pz, i, j, k, active)
                m = _point(params, table, R, x0, v0, om, comp, px, py, pz, i, j, k, a, b, c, X, h, active,
                           nbr_ijk, svals, vvals)
                keep[p] = m != 0
                if m == 0:
                    p += 1
                    continue
                xf, yf, zf = px[i], py[j], pz[k]
                flat[p] = (i * n1 + j) * n2 + k
                ijk[p, 0], ijk[p, 1], ijk[p, 2] = i, j, k
                xyz[p, 0], xyz[p, 1], xyz[p, 2] = xf, yf, zf
                vol[p] = wx[i] * wy[j] * wz[k]
                vb = rigid_velocity(comp, v0, om, x0, xf, yf, zf)
                vbody[p] = vb
                if m < 0:
                    inside[p] = True
                    const[p] = vb
                    nbr[p, 0] = flat[p]
                else:
                    forcing[p] = True
                    num = 0.0
                    wsum = 0.0
                    for q in range(m):
                        num += vvals[q]
                        wsum += 1.0 - svals[q]
                    const[p] = num / wsum
                    for q in range(m):
                        nbr[p, q] = (nbr_ijk[q, 0] * n1 + nbr_ijk[q, 1]) * n2 + nbr_ijk[q, 2]
                        coef[p, q] = -svals[q] / wsum
                        # a crossing along the point's own axis cuts the cell between it and the
                        # neighbour across (the same-side neighbour is on the opposite side of f)
                        back = nbr_ijk[q, comp] - ijk[p, comp]
                        if back == 1:
                            cell_cut[p, 0] = True    # across is below: the cell of index ijk[comp]
                        elif back == -1:
                            cell_cut[p, 1] = True    # across is above: the cell of index ijk[comp] + 1
                p += 1


@numba.njit(cache=True, error_model="numpy")
def _classify(params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz, first, last, active, dims, X):
    """The candidates of the box (:func:`_candidates`; ON_SHEET times the box's largest spacing bounds
    every point's on-sheet distance), each classified once by :func:`_point`, the others dropped."""
    ni = X.shape[0]
    cand, count = _candidates(X, active, ON_SHEET * _box_spacing(px, py, pz, first, X.shape))
    offset = np.zeros(ni, np.int64)   # first candidate index of each slab a
    total = 0
    for a in range(1, ni - 1):
        offset[a] = total
        total += count[a]
    flat, ijk, xyz, vol, inside, forcing, const, nbr, coef, vbody = allocate_points(total)
    cell_cut = np.zeros((total, 2), np.bool_)
    keep = np.empty(total, np.bool_)
    _fill_points(params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz, active, dims, first, X, cand, offset,
                 flat, ijk, xyz, vol, inside, forcing, const, nbr, coef, vbody, cell_cut, keep)
    kept = np.nonzero(keep)[0]
    return (flat[kept], ijk[kept], xyz[kept], vol[kept], inside[kept], forcing[kept], const[kept], nbr[kept],
            coef[kept], vbody[kept], cell_cut[kept])


def classify_sheet(params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz, first, last, active, dims):
    """Forcing points of one component in the index box first..last (inclusive; every index has
    neighbours in the arrays) (see module doc).  Returns flat, ijk, xyz, vol, inside, forcing, const,
    nbr, coef, vbody, cell_cut (the fields of ComponentPoints)."""
    ext = tuple(int(max(last[a] - first[a] + 1, 0)) + 2 for a in range(3))
    X = np.empty(ext)
    if min(ext) > 2:
        _normal_on_box(R, x0, px, py, pz, first, X)
    else:
        X[...] = 1.0
    return _classify(params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz, first, last, active, dims, X)
