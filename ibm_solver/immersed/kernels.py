"""Numba kernels that apply the Kim et al. (2001) forcing and mass source at listed points.

Point lists come from :mod:`.forcing_points` (flat indices into halo-layout arrays)."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def apply_targets(flat, const, nbr, coef, u_prev, increment, mask, inv_dt, target, forcing):
    """At every listed point: target = const + sum coef * u_prev[nbr]; forcing = (target - u_prev
    - increment) / dt (the explicit increment before forcing); increment <- target - u_prev; mask <- True.
    u_prev, increment, mask are flat views of halo-layout arrays."""
    for p in range(flat.size):
        t = const[p]
        for m in range(nbr.shape[1]):
            t += coef[p, m] * u_prev[nbr[p, m]]
        idx = flat[p]
        target[p] = t
        forcing[p] = (t - u_prev[idx] - increment[idx]) * inv_dt
        increment[idx] = t - u_prev[idx]
        mask[idx] = True


@numba.njit(cache=True, error_model="numpy")
def clear_mask(flat, mask):
    for p in range(flat.size):
        mask[flat[p]] = False


@numba.njit(inline="always", cache=True, error_model="numpy")
def _source_cell(cell, n, periodic):
    """The cell index (1..n along the component's axis) that cell ``cell`` (0..n+1) names: wrapped on a
    periodic axis, -1 beyond a closed face."""
    if cell > n:
        return 1 if periodic else -1
    if cell < 1:
        return n if periodic else -1
    return cell


@numba.njit(cache=True, error_model="numpy")
def scatter_mass_source(comp, ijk, is_forcing, target, body_velocity, cell_width, n, periodic, q):
    """Add to q (interior layout (nx, ny, nz), cell centres) the divergence contribution of each
    forcing point relative to the body velocity: the face value (target - V) counts +1/dc in the
    cell below the face and -1/dc in the cell above (architecture.md divergence)."""
    for p in range(ijk.shape[0]):
        if not is_forcing[p]:
            continue
        val = target[p] - body_velocity[p]
        if val == 0.0:
            continue
        i, j, k = ijk[p, 0], ijk[p, 1], ijk[p, 2]
        for side in range(2):
            cell = _source_cell(ijk[p, comp] + side, n, periodic)
            if cell < 0:
                continue
            contrib = val / cell_width[cell] if side == 0 else -val / cell_width[cell]
            if comp == 0:
                q[cell - 1, j - 1, k - 1] += contrib
            elif comp == 1:
                q[i - 1, cell - 1, k - 1] += contrib
            else:
                q[i - 1, j - 1, cell - 1] += contrib


@numba.njit(inline="always", cache=True, error_model="numpy")
def _cell_of(comp, ijk, p, side):
    """Interior-layout index (i, j, k) of the cell below (side 0) / above (side 1) point p along comp."""
    i, j, k = ijk[p, 0] - 1, ijk[p, 1] - 1, ijk[p, 2] - 1
    if comp == 0:
        i += side
    elif comp == 1:
        j += side
    else:
        k += side
    return i, j, k


@numba.njit(inline="always", cache=True, error_model="numpy")
def _append_once(mark, i, j, k, cells, count):
    """Flag cell (i, j, k) of ``mark`` (interior layout, bool) and append its flat index to ``cells`` at
    ``count``, unless it lies outside the array or is flagged already; returns the new count."""
    n0, n1, n2 = mark.shape
    if i < 0 or j < 0 or k < 0 or i >= n0 or j >= n1 or k >= n2 or mark[i, j, k]:
        return count
    mark[i, j, k] = True
    cells[count] = (i * n1 + j) * n2 + k
    return count + 1


@numba.njit(cache=True, error_model="numpy")
def mark_cut_cells(comp, ijk, cell_cut, cut, cells, count):
    """cut (interior layout, bool) <- True at the cells that ``cell_cut`` marks (sheet_points); each newly
    marked cell's flat index is appended to ``cells`` from position ``count``; returns the new count."""
    for p in range(ijk.shape[0]):
        for side in range(2):
            if not cell_cut[p, side]:
                continue
            i, j, k = _cell_of(comp, ijk, p, side)
            count = _append_once(cut, i, j, k, cells, count)
    return count


@numba.njit(cache=True, error_model="numpy")
def collect_source_cells(comp, ijk, n, periodic, mark, cells, count):
    """Append to ``cells`` (from position ``count``) the flat interior index of each cell on either
    side of the points ``ijk`` along ``comp`` (the cells :func:`scatter_mass_source` and
    :func:`scatter_mass_source_in_cut` may write: periodic wrap as there, cells beyond a closed face
    left out), each once: ``mark`` (interior layout, bool) flags the cells listed.  Returns the new
    count; :func:`clear_cells` clears the flags."""
    for p in range(ijk.shape[0]):
        for side in range(2):
            cell = _source_cell(ijk[p, comp] + side, n, periodic)
            if cell < 0:
                continue
            i, j, k = ijk[p, 0] - 1, ijk[p, 1] - 1, ijk[p, 2] - 1
            if comp == 0:
                i = cell - 1
            elif comp == 1:
                j = cell - 1
            else:
                k = cell - 1
            count = _append_once(mark, i, j, k, cells, count)
    return count


@numba.njit(cache=True, error_model="numpy")
def collect_first_cells(axis, mark, cells, count):
    """Append to ``cells`` (from position ``count``) the flat interior index of every cell of the first
    layer along ``axis`` (interior index 0: where a split block receives the mass source of the
    lower neighbour's last faces), each once (``mark`` as in :func:`collect_source_cells`)."""
    n0, n1, n2 = mark.shape
    for i in range(1 if axis == 0 else n0):
        for j in range(1 if axis == 1 else n1):
            for k in range(1 if axis == 2 else n2):
                count = _append_once(mark, i, j, k, cells, count)
    return count


@numba.njit(cache=True, error_model="numpy")
def clear_cells(cells, count, values):
    """values.flat[cells[:count]] = 0 (values: any array; zero or False)."""
    flat = values.reshape(-1)
    for m in range(count):
        flat[cells[m]] = 0


@numba.njit(cache=True, error_model="numpy")
def scatter_mass_source_in_cut(comp, ijk, is_forcing, target, body_velocity, cell_width, cut, q):
    """As :func:`scatter_mass_source` (the face value (target - V), +1/dc below, -1/dc above), into the
    cells where ``cut`` is True only."""
    n0, n1, n2 = cut.shape
    for p in range(ijk.shape[0]):
        if not is_forcing[p]:
            continue
        val = target[p] - body_velocity[p]
        if val == 0.0:
            continue
        for side in range(2):
            i, j, k = _cell_of(comp, ijk, p, side)
            if i < 0 or j < 0 or k < 0 or i >= n0 or j >= n1 or k >= n2 or not cut[i, j, k]:
                continue
            dc = cell_width[ijk[p, comp] + side]
            q[i, j, k] += val / dc if side == 0 else -val / dc


@numba.njit(cache=True, error_model="numpy")
def cut_cell_totals(cells, count, q, wx, wy, wz):
    """(sum of q dV, sum of dV) over the listed cells (flat interior indices; w* cell widths, halo layout)."""
    n0, n1, n2 = q.shape
    qv = 0.0
    vol = 0.0
    qf = q.reshape(-1)
    for m in range(count):
        c = cells[m]
        i, j, k = c // (n1 * n2), (c // n2) % n1, c % n2
        dv = wx[i + 1] * wy[j + 1] * wz[k + 1]
        qv += qf[c] * dv
        vol += dv
    return qv, vol


@numba.njit(cache=True, error_model="numpy")
def shift_and_clear_cut_cells(cells, count, shift, q, cut):
    """q -= shift on the listed cells, and clear their cut flags."""
    qf = q.reshape(-1)
    cf = cut.reshape(-1)
    for m in range(count):
        qf[cells[m]] -= shift
        cf[cells[m]] = False


@numba.njit(cache=True, error_model="numpy")
def face_pressure_gradient(p, comp, ijk, face_spacing):
    """(G_comp p) at each listed face of component ``comp``: (p[ijk + e_comp] - p[ijk]) / face_spacing[ijk_comp],
    p at the cell centres (halo layout), ijk (npts, 3) the faces' array indices; per unit length."""
    out = np.empty(ijk.shape[0])
    for q in range(ijk.shape[0]):
        i, j, k = ijk[q, 0], ijk[q, 1], ijk[q, 2]
        lo = p[i, j, k]
        if comp == 0:
            hi = p[i + 1, j, k]
        elif comp == 1:
            hi = p[i, j + 1, k]
        else:
            hi = p[i, j, k + 1]
        out[q] = (hi - lo) / face_spacing[ijk[q, comp]]
    return out


@numba.njit(cache=True, error_model="numpy")
def values_at(a, ijk, offset):
    """a[ijk - offset] at each point: a 3D field, ijk (npts, 3) the points' halo-layout array indices, offset 0
    for a field in halo layout and 1 for one in interior layout."""
    out = np.empty(ijk.shape[0])
    for q in range(ijk.shape[0]):
        out[q] = a[ijk[q, 0] - offset, ijk[q, 1] - offset, ijk[q, 2] - offset]
    return out


@numba.njit(cache=True, error_model="numpy")
def linear_in_position(xyz, x0, w, c0):
    """c0 + (xyz[q] - x0) . w at each point q: xyz (npts, 3) positions, x0 and w (3,)."""
    out = np.empty(xyz.shape[0])
    for q in range(xyz.shape[0]):
        out[q] = c0 + ((xyz[q, 0] - x0[0]) * w[0] + (xyz[q, 1] - x0[1]) * w[1] + (xyz[q, 2] - x0[2]) * w[2])
    return out


@numba.njit(cache=True, error_model="numpy")
def _strictly_increasing(a):
    for m in range(1, a.size):
        if a[m] <= a[m - 1]:
            return False
    return True


@numba.njit(cache=True, error_model="numpy")
def count_missing(a, b):
    """How many values of ``a`` are not in ``b`` (int arrays, each sorted ascending without repeats, as
    the flat indices of a classification are), by one merge pass; -1 if either is not so sorted."""
    if not (_strictly_increasing(a) and _strictly_increasing(b)):
        return -1
    i = j = missing = 0
    while i < a.size:
        if j >= b.size or a[i] < b[j]:
            missing += 1
            i += 1
        elif a[i] == b[j]:
            i += 1
            j += 1
        else:
            j += 1
    return missing
