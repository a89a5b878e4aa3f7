"""Second-order finite-difference operators on the staggered stretched grid (numba kernels).

Every kernel follows docs/architecture.md: halo-layout arrays ``(nx + 2, ny + 2, nz + 2)``,
interior indices ``1..n``; spacing arrays are the local axes' ``Axis.cell_width`` (``dc*``, width of
cell i) and ``Axis.face_spacing`` (``df*``, distance between centres i and i+1 across face i), both
indexed like the field arrays along their axis.  No kernel assumes uniform spacing.

The kernels of the time step (:func:`explicit_increments`, :func:`poisson_rhs_at_centres`,
:func:`project_and_update_pressure`) take instead the per-axis metrics of :func:`axis_metrics`
(reciprocal spacings, interpolation weights, second-difference coefficients, computed once per grid),
so that their inner loops multiply and never divide; each fuses what used to be several passes over
memory (docs/performance.md).  The spacing-based kernels below are thin wrappers that build the
metrics per call (tests, diagnostics): same stencils, same arithmetic.

A kernel's name says where its result lives.  Kernels producing a face-family field take ``lo, hi``:
the inclusive index range of that family along its own axis (the unknown faces, ``1..n-1`` next to
a physical boundary, ``1..n`` otherwise); the other two axes always run over ``1..n``.  Results are
written into preallocated outputs; ghosts are never written.

Convection is in divergence form, ``N(u)_i = d(u_j u_i)/dx_j``, evaluated at the component's own
faces; the velocities are carried to the flux points by linear interpolation with distance weights:
cell centres are midpoints of their faces (plain averages), and a face sits between two centres at
distances ``dc[i]/2`` and ``dc[i+1]/2`` (weights ``dc[i+1]/(2 df[i])`` and ``dc[i]/(2 df[i])``).
"""
from __future__ import annotations

import numba
import numpy as np

_JIT = dict(cache=True, error_model="numpy")
_PJIT = dict(cache=True, error_model="numpy", parallel=True)


# ----------------------------------------------------------------------------------------------
# per-axis metrics: reciprocal spacings and interpolation weights, computed once per grid
# ----------------------------------------------------------------------------------------------

RDC, RDF, A0, A1, NLO, NHI, TLO, THI, PLO, PHI = range(10)
METRIC_ROWS = 10


def axis_metrics(dc: np.ndarray, df: np.ndarray, closed_lo: bool = False, closed_hi: bool = False) -> np.ndarray:
    """1D coefficients of one local axis, shape ``(METRIC_ROWS, n + 2)``, indexed like the field arrays.

    ``dc``/``df``: the axis's ``cell_width``/``face_spacing`` (length n + 2); ``closed_lo/hi``: that end
    is a physical (non-periodic) domain face held by this block.  Rows (units):

    * ``RDC`` 1/dc[i], ``RDF`` 1/df[i] (1/length);
    * ``A0`` 0.5 dc[i+1]/df[i], ``A1`` 0.5 dc[i]/df[i]: weights of centres i and i+1 in the linear
      interpolation to face i (dimensionless);
    * ``NLO`` 1/(dc[i] df[i]), ``NHI`` 1/(dc[i+1] df[i]): d2/dx2 of a face variable at face i,
      ``NHI (a[i+1]-a[i]) - NLO (a[i]-a[i-1])`` (1/length^2);
    * ``TLO`` 1/(df[i-1] dc[i]), ``THI`` 1/(df[i] dc[i]): the same for a variable at centres;
    * ``PLO``, ``PHI``: ``TLO``, ``THI`` with ``G = 0`` on the closed faces (``PLO[1] = 0`` if
      ``closed_lo``, ``PHI[n] = 0`` if ``closed_hi``): the Poisson operator ``D G``.

    The entries at the halo indices are finite and only read where a kernel's stencil reaches them.
    """
    dc = np.ascontiguousarray(dc, dtype=np.float64)
    df = np.ascontiguousarray(df, dtype=np.float64)
    m = dc.size
    n = m - 2
    dc_next = np.append(dc[1:], dc[-1])        # dc[i + 1] (clamped at the last index)
    df_prev = np.insert(df[:-1], 0, df[0])     # df[i - 1] (clamped at the first index)
    out = np.empty((METRIC_ROWS, m))
    out[RDC] = 1.0 / dc
    out[RDF] = 1.0 / df
    out[A0] = 0.5 * dc_next / df
    out[A1] = 0.5 * dc / df
    out[NLO] = 1.0 / (dc * df)
    out[NHI] = 1.0 / (dc_next * df)
    out[TLO] = 1.0 / (df_prev * dc)
    out[THI] = 1.0 / (df * dc)
    out[PLO] = out[TLO]
    out[PHI] = out[THI]
    if closed_lo:
        out[PLO, 1] = 0.0
    if closed_hi:
        out[PHI, n] = 0.0
    return out


def grid_metrics(grid, closed=(False,) * 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mx, my, mz): :func:`axis_metrics` of the three axes of a (local) grid; ``closed`` as in
    :func:`poisson_operator_at_centres`."""
    return tuple(axis_metrics(ax.cell_width, ax.face_spacing, bool(closed[2 * a]), bool(closed[2 * a + 1]))
                 for a, ax in enumerate(grid.axes))


def _metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz, closed=(False,) * 6):
    return (axis_metrics(dcx, dfx, closed[0], closed[1]), axis_metrics(dcy, dfy, closed[2], closed[3]),
            axis_metrics(dcz, dfz, closed[4], closed[5]))


def _metrics_from_widths(dcx, dcy, dcz):
    """Metrics of which only the RDC row is used (divergence)."""
    return tuple(axis_metrics(dc, dc) for dc in (dcx, dcy, dcz))


# ----------------------------------------------------------------------------------------------
# point stencils (inlined into the loop kernels); no divisions
# ----------------------------------------------------------------------------------------------

@numba.njit(inline="always", **_JIT)
def _convection_u(u, v, w, i, j, k, mx, my, mz):
    """d(uu)/dx + d(vu)/dy + d(wu)/dz at x-face (f_x[i], c_y[j], c_z[k])."""
    ue = 0.5 * (u[i, j, k] + u[i + 1, j, k])
    uw = 0.5 * (u[i - 1, j, k] + u[i, j, k])
    cx = (ue * ue - uw * uw) * mx[RDF, i]
    a0, a1 = mx[A0, i], mx[A1, i]
    vn = a0 * v[i, j, k] + a1 * v[i + 1, j, k]
    vs = a0 * v[i, j - 1, k] + a1 * v[i + 1, j - 1, k]
    un = my[A0, j] * u[i, j, k] + my[A1, j] * u[i, j + 1, k]
    us = my[A0, j - 1] * u[i, j - 1, k] + my[A1, j - 1] * u[i, j, k]
    cy = (vn * un - vs * us) * my[RDC, j]
    wt = a0 * w[i, j, k] + a1 * w[i + 1, j, k]
    wb = a0 * w[i, j, k - 1] + a1 * w[i + 1, j, k - 1]
    ut = mz[A0, k] * u[i, j, k] + mz[A1, k] * u[i, j, k + 1]
    ub = mz[A0, k - 1] * u[i, j, k - 1] + mz[A1, k - 1] * u[i, j, k]
    cz = (wt * ut - wb * ub) * mz[RDC, k]
    return cx + cy + cz


@numba.njit(inline="always", **_JIT)
def _convection_v(u, v, w, i, j, k, mx, my, mz):
    """d(uv)/dx + d(vv)/dy + d(wv)/dz at y-face (c_x[i], f_y[j], c_z[k])."""
    vn = 0.5 * (v[i, j, k] + v[i, j + 1, k])
    vs = 0.5 * (v[i, j - 1, k] + v[i, j, k])
    cy = (vn * vn - vs * vs) * my[RDF, j]
    a0, a1 = my[A0, j], my[A1, j]
    ue = a0 * u[i, j, k] + a1 * u[i, j + 1, k]
    uw = a0 * u[i - 1, j, k] + a1 * u[i - 1, j + 1, k]
    ve = mx[A0, i] * v[i, j, k] + mx[A1, i] * v[i + 1, j, k]
    vw = mx[A0, i - 1] * v[i - 1, j, k] + mx[A1, i - 1] * v[i, j, k]
    cx = (ue * ve - uw * vw) * mx[RDC, i]
    wt = a0 * w[i, j, k] + a1 * w[i, j + 1, k]
    wb = a0 * w[i, j, k - 1] + a1 * w[i, j + 1, k - 1]
    vt = mz[A0, k] * v[i, j, k] + mz[A1, k] * v[i, j, k + 1]
    vb = mz[A0, k - 1] * v[i, j, k - 1] + mz[A1, k - 1] * v[i, j, k]
    cz = (wt * vt - wb * vb) * mz[RDC, k]
    return cx + cy + cz


@numba.njit(inline="always", **_JIT)
def _convection_w(u, v, w, i, j, k, mx, my, mz):
    """d(uw)/dx + d(vw)/dy + d(ww)/dz at z-face (c_x[i], c_y[j], f_z[k])."""
    wt = 0.5 * (w[i, j, k] + w[i, j, k + 1])
    wb = 0.5 * (w[i, j, k - 1] + w[i, j, k])
    cz = (wt * wt - wb * wb) * mz[RDF, k]
    a0, a1 = mz[A0, k], mz[A1, k]
    ue = a0 * u[i, j, k] + a1 * u[i, j, k + 1]
    uw = a0 * u[i - 1, j, k] + a1 * u[i - 1, j, k + 1]
    we = mx[A0, i] * w[i, j, k] + mx[A1, i] * w[i + 1, j, k]
    ww = mx[A0, i - 1] * w[i - 1, j, k] + mx[A1, i - 1] * w[i, j, k]
    cx = (ue * we - uw * ww) * mx[RDC, i]
    vn = a0 * v[i, j, k] + a1 * v[i, j, k + 1]
    vs = a0 * v[i, j - 1, k] + a1 * v[i, j - 1, k + 1]
    wn = my[A0, j] * w[i, j, k] + my[A1, j] * w[i, j + 1, k]
    ws = my[A0, j - 1] * w[i, j - 1, k] + my[A1, j - 1] * w[i, j, k]
    cy = (vn * wn - vs * ws) * my[RDC, j]
    return cx + cy + cz


@numba.njit(inline="always", **_JIT)
def _laplacian_u(u, i, j, k, mx, my, mz):
    c = u[i, j, k]
    return ((u[i + 1, j, k] - c) * mx[NHI, i] - (c - u[i - 1, j, k]) * mx[NLO, i]
            + (u[i, j + 1, k] - c) * my[THI, j] - (c - u[i, j - 1, k]) * my[TLO, j]
            + (u[i, j, k + 1] - c) * mz[THI, k] - (c - u[i, j, k - 1]) * mz[TLO, k])


@numba.njit(inline="always", **_JIT)
def _laplacian_v(v, i, j, k, mx, my, mz):
    c = v[i, j, k]
    return ((v[i + 1, j, k] - c) * mx[THI, i] - (c - v[i - 1, j, k]) * mx[TLO, i]
            + (v[i, j + 1, k] - c) * my[NHI, j] - (c - v[i, j - 1, k]) * my[NLO, j]
            + (v[i, j, k + 1] - c) * mz[THI, k] - (c - v[i, j, k - 1]) * mz[TLO, k])


@numba.njit(inline="always", **_JIT)
def _laplacian_w(w, i, j, k, mx, my, mz):
    c = w[i, j, k]
    return ((w[i + 1, j, k] - c) * mx[THI, i] - (c - w[i - 1, j, k]) * mx[TLO, i]
            + (w[i, j + 1, k] - c) * my[THI, j] - (c - w[i, j - 1, k]) * my[TLO, j]
            + (w[i, j, k + 1] - c) * mz[NHI, k] - (c - w[i, j, k - 1]) * mz[NLO, k])


@numba.njit(inline="always", **_JIT)
def _poisson_operator(phi, i, j, k, mx, my, mz):
    """(D G phi) at centre (i, j, k); G = 0 on closed faces through the PLO/PHI rows."""
    c = phi[i, j, k]
    return ((phi[i + 1, j, k] - c) * mx[PHI, i] - (c - phi[i - 1, j, k]) * mx[PLO, i]
            + (phi[i, j + 1, k] - c) * my[PHI, j] - (c - phi[i, j - 1, k]) * my[PLO, j]
            + (phi[i, j, k + 1] - c) * mz[PHI, k] - (c - phi[i, j, k - 1]) * mz[PLO, k])


# ----------------------------------------------------------------------------------------------
# divergence (Poisson right-hand side) and gradient
# ----------------------------------------------------------------------------------------------

@numba.njit(**_PJIT)
def poisson_rhs_at_centres(u, v, w, q, mx, my, mz, scale, has_source, out):
    """out[i-1, j-1, k-1] = scale * ((D u)(i, j, k) - q[i-1, j-1, k-1]) at the interior centres.

    ``q``: interior shape (nx, ny, nz), read only when ``has_source``; ``out`` interior shape."""
    nx, ny, nz = out.shape
    for i in numba.prange(1, nx + 1):
        rx = mx[RDC, i]
        for j in range(1, ny + 1):
            ry = my[RDC, j]
            if has_source:
                for k in range(1, nz + 1):
                    out[i - 1, j - 1, k - 1] = (((u[i, j, k] - u[i - 1, j, k]) * rx
                                                 + (v[i, j, k] - v[i, j - 1, k]) * ry
                                                 + (w[i, j, k] - w[i, j, k - 1]) * mz[RDC, k])
                                                - q[i - 1, j - 1, k - 1]) * scale
            else:
                for k in range(1, nz + 1):
                    out[i - 1, j - 1, k - 1] = ((u[i, j, k] - u[i - 1, j, k]) * rx
                                                + (v[i, j, k] - v[i, j - 1, k]) * ry
                                                + (w[i, j, k] - w[i, j, k - 1]) * mz[RDC, k]) * scale


def divergence_at_centres(u, v, w, dcx, dcy, dcz, out):
    """out[i-1, j-1, k-1] = (D u) at centre (i, j, k); ``out`` has the interior shape (nx, ny, nz)."""
    mx, my, mz = _metrics_from_widths(dcx, dcy, dcz)
    poisson_rhs_at_centres(u, v, w, out, mx, my, mz, 1.0, False, out)


@numba.njit(**_PJIT)
def gradient_at_x_faces(p, dfx, out, lo, hi):
    """out[i, j, k] = (p[i+1] - p[i]) / dfx[i] at x-faces i = lo..hi."""
    ny, nz = p.shape[1] - 2, p.shape[2] - 2
    for i in numba.prange(lo, hi + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                out[i, j, k] = (p[i + 1, j, k] - p[i, j, k]) / dfx[i]


@numba.njit(**_PJIT)
def gradient_at_y_faces(p, dfy, out, lo, hi):
    """out[i, j, k] = (p[j+1] - p[j]) / dfy[j] at y-faces j = lo..hi."""
    nx, nz = p.shape[0] - 2, p.shape[2] - 2
    for i in numba.prange(1, nx + 1):
        for j in range(lo, hi + 1):
            for k in range(1, nz + 1):
                out[i, j, k] = (p[i, j + 1, k] - p[i, j, k]) / dfy[j]


@numba.njit(**_PJIT)
def gradient_at_z_faces(p, dfz, out, lo, hi):
    """out[i, j, k] = (p[k+1] - p[k]) / dfz[k] at z-faces k = lo..hi."""
    nx, ny = p.shape[0] - 2, p.shape[1] - 2
    for i in numba.prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(lo, hi + 1):
                out[i, j, k] = (p[i, j, k + 1] - p[i, j, k]) / dfz[k]


# ----------------------------------------------------------------------------------------------
# convection and viscous Laplacian (stand-alone, for tests and diagnostics)
# ----------------------------------------------------------------------------------------------

@numba.njit(**_PJIT)
def _convection_and_laplacian(u, v, w, mx, my, mz, comp, out, lo, hi, laplacian):
    """out = N(u)_comp (or, with ``laplacian``, L u_comp) on comp's faces lo..hi along its axis."""
    nx, ny, nz = u.shape[0] - 2, u.shape[1] - 2, u.shape[2] - 2
    for i in numba.prange(1, nx + 1):
        if comp == 0 and not lo <= i <= hi:
            continue
        for j in range(1, ny + 1):
            if comp == 1 and not lo <= j <= hi:
                continue
            k0, k1 = (lo, hi) if comp == 2 else (1, nz)
            for k in range(k0, k1 + 1):
                if comp == 0:
                    out[i, j, k] = (_laplacian_u(u, i, j, k, mx, my, mz) if laplacian
                                    else _convection_u(u, v, w, i, j, k, mx, my, mz))
                elif comp == 1:
                    out[i, j, k] = (_laplacian_v(v, i, j, k, mx, my, mz) if laplacian
                                    else _convection_v(u, v, w, i, j, k, mx, my, mz))
                else:
                    out[i, j, k] = (_laplacian_w(w, i, j, k, mx, my, mz) if laplacian
                                    else _convection_w(u, v, w, i, j, k, mx, my, mz))


def convection_at_x_faces(u, v, w, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = N(u)_x, divergence-form convection of u at x-faces i = lo..hi."""
    _convection_and_laplacian(u, v, w, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 0, out, lo, hi, False)


def convection_at_y_faces(u, v, w, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = N(u)_y at y-faces j = lo..hi."""
    _convection_and_laplacian(u, v, w, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 1, out, lo, hi, False)


def convection_at_z_faces(u, v, w, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = N(u)_z at z-faces k = lo..hi."""
    _convection_and_laplacian(u, v, w, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 2, out, lo, hi, False)


def laplacian_at_x_faces(u, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = L u (viscous Laplacian of u) at x-faces i = lo..hi."""
    _convection_and_laplacian(u, u, u, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 0, out, lo, hi, True)


def laplacian_at_y_faces(v, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = L v at y-faces j = lo..hi."""
    _convection_and_laplacian(v, v, v, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 1, out, lo, hi, True)


def laplacian_at_z_faces(w, dcx, dfx, dcy, dfy, dcz, dfz, out, lo, hi):
    """out = L w at z-faces k = lo..hi."""
    _convection_and_laplacian(w, w, w, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz), 2, out, lo, hi, True)


@numba.njit(inline="always", **_JIT)
def _check_ranges(ulo, uhi, vlo, vhi, wlo, whi):
    """The fused kernels' face ranges each start at 1 (the unknown faces) or are empty (lo > hi)."""
    if (ulo != 1 and ulo <= uhi) or (vlo != 1 and vlo <= vhi) or (wlo != 1 and wlo <= whi):
        raise ValueError("each face range must start at 1 or be empty (lo > hi)")


# ----------------------------------------------------------------------------------------------
# fused explicit RK3 increment: r = dt [-gamma N^{k-1} - zeta N^{k-2} - 2 alpha G p + (2 alpha/Re) L u]
# ----------------------------------------------------------------------------------------------

@numba.njit(inline="always", **_JIT)
def _increment_u_at(u, v, w, p, conv_u, inc_u, i, j, k, mx, my, mz, c_now, c_prev, gx, c_lap):
    """inc_u and conv_u at x-face (i, j, k) as in :func:`explicit_increments` (gx: the pressure gradient's
    coefficient of the face's column, -2 alpha dt / df_x[i])."""
    n_now = _convection_u(u, v, w, i, j, k, mx, my, mz)
    inc_u[i, j, k] = (c_now * n_now + c_prev * conv_u[i, j, k]
                      + gx * (p[i + 1, j, k] - p[i, j, k])
                      + c_lap * _laplacian_u(u, i, j, k, mx, my, mz))
    conv_u[i, j, k] = n_now


@numba.njit(inline="always", **_JIT)
def _increment_v_at(u, v, w, p, conv_v, inc_v, i, j, k, mx, my, mz, c_now, c_prev, gy, c_lap):
    """inc_v and conv_v at y-face (i, j, k) as in :func:`explicit_increments` (gy: -2 alpha dt / df_y[j])."""
    n_now = _convection_v(u, v, w, i, j, k, mx, my, mz)
    inc_v[i, j, k] = (c_now * n_now + c_prev * conv_v[i, j, k]
                      + gy * (p[i, j + 1, k] - p[i, j, k])
                      + c_lap * _laplacian_v(v, i, j, k, mx, my, mz))
    conv_v[i, j, k] = n_now


@numba.njit(**_PJIT)
def explicit_increments(u, v, w, p, mx, my, mz, conv_u, conv_v, conv_w,
                        inc_u, inc_v, inc_w, ulo, uhi, vlo, vhi, wlo, whi,
                        dt, gamma, zeta, two_alpha, two_alpha_over_re):
    """All three components in one pass over memory (u, v, w, p read once per cell).

    For each component c on its unknown faces (``ulo..uhi`` along x for u, ``vlo..vhi`` along y for
    v, ``wlo..whi`` along z for w; each starts at 1, or is empty, lo > hi, which skips the
    component; the other two axes run over 1..n):
    ``inc_c = dt * (-gamma N^{k-1} - zeta N^{k-2} - 2 alpha G p + (2 alpha / Re) L u_c)`` and
    ``conv_c = N^{k-1} = N(u)_c`` (convection at time level k-1), in place: ``conv_c`` holds N^{k-2} on
    entry (finite; zeta = 0 in the first substep), read at each face just before it is overwritten
    there.  ``two_alpha_over_re`` is 0 when inviscid.  Velocities, conv and inc: faces, halo layout (conv
    in velocity / time, inc in velocity); p: centres.  The inner (contiguous z) loops have no branches
    and no divisions, so that they vectorize.

    Vectorization: every inner loop starts at the constant 1, so that LLVM can drop numba's
    negative-index wrap-around from the k - 1 and k + 1 indices (with a run-time start it keeps a
    select per index and loads lane by lane); and the parallel body holds no boolean variable, so
    that numba declares the array arguments ``noalias`` (its alias analysis counts a stored boolean
    as a possible alias) and LLVM needs no run-time overlap checks.  The arrays written (conv and inc)
    must therefore not overlap any other argument, except those of a component with an empty range,
    which are not touched.

    No fast-math flags: with floating-point contraction a freshly compiled copy and its cached copy
    round differently (tests/test_compiled_reproducibility.py), so a case's first run would differ from
    its reruns.
    """
    _check_ranges(ulo, uhi, vlo, vhi, wlo, whi)
    nx, ny, nz = u.shape[0] - 2, u.shape[1] - 2, u.shape[2] - 2
    c_now = -dt * gamma
    c_prev = -dt * zeta
    c_grad = -dt * two_alpha
    c_lap = dt * two_alpha_over_re
    for i in numba.prange(1, nx + 1):
        gx = c_grad * mx[RDF, i]
        for j in range(1, ny + 1):
            if ulo <= i <= uhi:
                for k in range(1, nz + 1):
                    _increment_u_at(u, v, w, p, conv_u, inc_u, i, j, k, mx, my, mz, c_now, c_prev, gx, c_lap)
            if vlo <= j <= vhi:
                gy = c_grad * my[RDF, j]
                for k in range(1, nz + 1):
                    _increment_v_at(u, v, w, p, conv_v, inc_v, i, j, k, mx, my, mz, c_now, c_prev, gy, c_lap)
            for k in range(1, whi + 1):
                n_now = _convection_w(u, v, w, i, j, k, mx, my, mz)
                inc_w[i, j, k] = (c_now * n_now + c_prev * conv_w[i, j, k]
                                  + c_grad * mz[RDF, k] * (p[i, j, k + 1] - p[i, j, k])
                                  + c_lap * _laplacian_w(w, i, j, k, mx, my, mz))
                conv_w[i, j, k] = n_now


@numba.njit(**_PJIT)
def explicit_increments_plane(u, v, w, p, mx, my, mz, conv_u, conv_v, inc_u, inc_v, ulo, uhi, vlo, vhi,
                              dt, gamma, zeta, two_alpha, two_alpha_over_re):
    """:func:`explicit_increments` on a 2D grid (one z cell, halo-layout arrays (s0, s1, 3); w is not solved):
    the plane k = 1 with j innermost, so that the inner loops run over the plane's ny lines rather than
    one z cell; the same arithmetic at every face (the same digits)."""
    _check_ranges(ulo, uhi, vlo, vhi, 1, 0)
    nx, ny = u.shape[0] - 2, u.shape[1] - 2
    c_now = -dt * gamma
    c_prev = -dt * zeta
    c_grad = -dt * two_alpha
    c_lap = dt * two_alpha_over_re
    k = 1
    for i in numba.prange(1, nx + 1):
        if ulo <= i <= uhi:
            gx = c_grad * mx[RDF, i]
            for j in range(1, ny + 1):
                _increment_u_at(u, v, w, p, conv_u, inc_u, i, j, k, mx, my, mz, c_now, c_prev, gx, c_lap)
        for j in range(1, vhi + 1):
            gy = c_grad * my[RDF, j]
            _increment_v_at(u, v, w, p, conv_v, inc_v, i, j, k, mx, my, mz, c_now, c_prev, gy, c_lap)


_EMPTY = (1, 0)


def _explicit_increment_one(comp, u, v, w, p, spacing, conv, increment, lo, hi,
                            dt, gamma, zeta, two_alpha, two_alpha_over_re):
    ranges = [_EMPTY, _EMPTY, _EMPTY]
    ranges[comp] = (lo, hi)
    (ulo, uhi), (vlo, vhi), (wlo, whi) = ranges
    explicit_increments(u, v, w, p, *_metrics_from_spacing(*spacing), conv, conv, conv,
                        increment, increment, increment,
                        ulo, uhi, vlo, vhi, wlo, whi, dt, gamma, zeta, two_alpha, two_alpha_over_re)


def explicit_increment_at_x_faces(u, v, w, p, dcx, dfx, dcy, dfy, dcz, dfz, conv,
                                  increment, lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re):
    """:func:`explicit_increments` for u alone at x-faces i = lo..hi (spacings instead of metrics); ``conv``
    holds N^{k-2} on entry and N^{k-1} on exit."""
    _explicit_increment_one(0, u, v, w, p, (dcx, dfx, dcy, dfy, dcz, dfz), conv, increment,
                            lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re)


def explicit_increment_at_y_faces(u, v, w, p, dcx, dfx, dcy, dfy, dcz, dfz, conv,
                                  increment, lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re):
    """As :func:`explicit_increment_at_x_faces`, for v at y-faces j = lo..hi."""
    _explicit_increment_one(1, u, v, w, p, (dcx, dfx, dcy, dfy, dcz, dfz), conv, increment,
                            lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re)


def explicit_increment_at_z_faces(u, v, w, p, dcx, dfx, dcy, dfy, dcz, dfz, conv,
                                  increment, lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re):
    """As :func:`explicit_increment_at_x_faces`, for w at z-faces k = lo..hi."""
    _explicit_increment_one(2, u, v, w, p, (dcx, dfx, dcy, dfy, dcz, dfz), conv, increment,
                            lo, hi, dt, gamma, zeta, two_alpha, two_alpha_over_re)


# ----------------------------------------------------------------------------------------------
# predictor update, projection and pressure update
# ----------------------------------------------------------------------------------------------

@numba.njit(**_PJIT)
def add_increment(field, increment, ilo, ihi, jlo, jhi, klo, khi):
    """field += increment on the index box [ilo..ihi] x [jlo..jhi] x [klo..khi] (inclusive)."""
    for i in numba.prange(ilo, ihi + 1):
        for j in range(jlo, jhi + 1):
            f = field[i, j]
            d = increment[i, j]
            for k in range(klo, khi + 1):
                f[k] += d[k]


@numba.njit(**_PJIT)
def project_and_update_pressure(u, v, w, p, phi, mx, my, mz, ulo, uhi, vlo, vhi, wlo, whi, coef, p_coef,
                                update_pressure):
    """One pass: u_c -= coef (G phi)_c on each component's unknown faces (ranges as in
    :func:`explicit_increments`; coef = 2 alpha_k dt) and, with ``update_pressure``,
    ``p += phi - p_coef (D G phi)`` at the interior centres (p_coef = alpha_k dt / Re, 0 if inviscid;
    ``G = 0`` on the closed faces through the metrics' PLO/PHI rows).  ``phi``: centres, halo layout,
    periodic ghosts filled; its ghosts next to closed faces are multiplied by 0 and must be finite.
    Loops and aliasing as in :func:`explicit_increments` (each range starts at 1 or is empty; the
    arrays written overlap no other argument, except those of a component with an empty range).
    """
    _check_ranges(ulo, uhi, vlo, vhi, wlo, whi)
    nx, ny, nz = phi.shape[0] - 2, phi.shape[1] - 2, phi.shape[2] - 2
    for i in numba.prange(1, nx + 1):
        cu = coef * mx[RDF, i]
        for j in range(1, ny + 1):
            if ulo <= i <= uhi:
                for k in range(1, nz + 1):
                    u[i, j, k] -= cu * (phi[i + 1, j, k] - phi[i, j, k])
            if vlo <= j <= vhi:
                cv = coef * my[RDF, j]
                for k in range(1, nz + 1):
                    v[i, j, k] -= cv * (phi[i, j + 1, k] - phi[i, j, k])
            for k in range(1, whi + 1):
                w[i, j, k] -= coef * mz[RDF, k] * (phi[i, j, k + 1] - phi[i, j, k])
            if update_pressure:
                for k in range(1, nz + 1):
                    p[i, j, k] += phi[i, j, k] - p_coef * _poisson_operator(phi, i, j, k, mx, my, mz)


@numba.njit(**_PJIT)
def project_and_update_pressure_plane(u, v, p, phi, mx, my, mz, ulo, uhi, vlo, vhi, coef, p_coef,
                                      update_pressure):
    """:func:`project_and_update_pressure` on a 2D grid (one z cell, halo-layout arrays (s0, s1, 3); w is not
    solved): the plane k = 1 with j innermost, the same arithmetic at every face and centre."""
    _check_ranges(ulo, uhi, vlo, vhi, 1, 0)
    nx, ny = phi.shape[0] - 2, phi.shape[1] - 2
    k = 1
    for i in numba.prange(1, nx + 1):
        if ulo <= i <= uhi:
            cu = coef * mx[RDF, i]
            for j in range(1, ny + 1):
                u[i, j, k] -= cu * (phi[i + 1, j, k] - phi[i, j, k])
        for j in range(1, vhi + 1):
            v[i, j, k] -= coef * my[RDF, j] * (phi[i, j + 1, k] - phi[i, j, k])
        if update_pressure:
            for j in range(1, ny + 1):
                p[i, j, k] += phi[i, j, k] - p_coef * _poisson_operator(phi, i, j, k, mx, my, mz)


def _project_one(comp, field, phi, df, coef, lo, hi):
    ranges = [_EMPTY, _EMPTY, _EMPTY]
    ranges[comp] = (lo, hi)
    metrics = [axis_metrics(np.ones(m), np.ones(m)) for m in phi.shape]
    metrics[comp] = axis_metrics(df, df)
    (ulo, uhi), (vlo, vhi), (wlo, whi) = ranges
    project_and_update_pressure(field, field, field, field, phi, *metrics, ulo, uhi, vlo, vhi, wlo, whi,
                                coef, 0.0, False)


def project_at_x_faces(u, phi, dfx, coef, lo, hi):
    """u -= coef * (G phi)_x at x-faces i = lo..hi (coef = 2 alpha_k dt)."""
    _project_one(0, u, phi, dfx, coef, lo, hi)


def project_at_y_faces(v, phi, dfy, coef, lo, hi):
    """v -= coef * (G phi)_y at y-faces j = lo..hi."""
    _project_one(1, v, phi, dfy, coef, lo, hi)


def project_at_z_faces(w, phi, dfz, coef, lo, hi):
    """w -= coef * (G phi)_z at z-faces k = lo..hi."""
    _project_one(2, w, phi, dfz, coef, lo, hi)


@numba.njit(**_PJIT)
def _poisson_operator_kernel(phi, mx, my, mz, out):
    nx, ny, nz = out.shape
    for i in numba.prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                out[i - 1, j - 1, k - 1] = _poisson_operator(phi, i, j, k, mx, my, mz)


def poisson_operator_at_centres(phi, dcx, dfx, dcy, dfy, dcz, dfz, closed, out):
    """out[i-1, j-1, k-1] = (D G phi) at centre (i, j, k), G = 0 on the closed faces.

    ``closed`` = (x_lo, x_hi, y_lo, y_hi, z_lo, z_hi) booleans; ``out`` has the interior shape.
    """
    _poisson_operator_kernel(phi, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz, closed), out)


def pressure_update_at_centres(p, phi, dcx, dfx, dcy, dfy, dcz, dfz, closed, coef):
    """p += phi - coef * (D G phi) at the interior centres (coef = alpha_k dt / Re; 0 if inviscid)."""
    (ulo, uhi), (vlo, vhi), (wlo, whi) = _EMPTY, _EMPTY, _EMPTY
    project_and_update_pressure(p, p, p, p, phi, *_metrics_from_spacing(dcx, dfx, dcy, dfy, dcz, dfz, closed),
                                ulo, uhi, vlo, vhi, wlo, whi, 0.0, coef, True)


# ----------------------------------------------------------------------------------------------
# diagnostics (local block; the caller reduces over ranks)
# ----------------------------------------------------------------------------------------------

@numba.njit(inline="always", **_JIT)
def _divergence_minus_source(u, v, w, q, dcx, dcy, dcz, i, j, k):
    """D u - q at interior centre (i, j, k) (1/time); ``q`` interior-indexed (nx, ny, nz)."""
    return ((u[i, j, k] - u[i - 1, j, k]) / dcx[i] + (v[i, j, k] - v[i, j - 1, k]) / dcy[j]
            + (w[i, j, k] - w[i, j, k - 1]) / dcz[k]) - q[i - 1, j - 1, k - 1]


@numba.njit(inline="always", **_JIT)
def _convective_rate(u, v, w, rdx, rdy, rdz, i, j, k):
    """|u|/dx + |v|/dy + |w|/dz of cell (i, j, k) (1/time), each |.| the larger magnitude of the cell's
    two faces of that component (conservative); ``rdx``, ``rdy``, ``rdz``: the cell's reciprocal widths."""
    return (max(abs(u[i - 1, j, k]), abs(u[i, j, k])) * rdx
            + max(abs(v[i, j - 1, k]), abs(v[i, j, k])) * rdy
            + max(abs(w[i, j, k - 1]), abs(w[i, j, k])) * rdz)


@numba.njit(**_PJIT)
def max_abs_divergence_minus_source(u, v, w, q, dcx, dcy, dcz):
    """max over interior centres of |D u - q|; ``q`` interior shape (nx, ny, nz) (zeros: no bodies)."""
    nx, ny, nz = q.shape
    row = np.zeros(nx)
    for i in numba.prange(1, nx + 1):
        line = np.empty(nz + 1)
        m = 0.0
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                line[k] = abs(_divergence_minus_source(u, v, w, q, dcx, dcy, dcz, i, j, k))
            for k in range(1, nz + 1):
                m = max(m, line[k])
        row[i - 1] = m
    return row.max() if nx > 0 else 0.0


@numba.njit(**_PJIT)
def max_convective_rate(u, v, w, dcx, dcy, dcz):
    """max over interior cells of |u|/dx + |v|/dy + |w|/dz (1/time; times dt gives the CFL number)."""
    nx, ny, nz = u.shape[0] - 2, u.shape[1] - 2, u.shape[2] - 2
    row = np.zeros(nx)
    rdz = 1.0 / dcz
    for i in numba.prange(1, nx + 1):
        line = np.empty(nz + 1)   # one line's rates: a loop without a reduction vectorizes
        m = 0.0
        rdx = 1.0 / dcx[i]
        for j in range(1, ny + 1):
            rdy = 1.0 / dcy[j]
            for k in range(1, nz + 1):
                line[k] = _convective_rate(u, v, w, rdx, rdy, rdz[k], i, j, k)
            for k in range(1, nz + 1):
                m = max(m, line[k])
        row[i - 1] = m
    return row.max() if nx > 0 else 0.0


def owned_face_weights(dc: np.ndarray, df: np.ndarray, lo: int, hi: int, half_lo: bool, half_hi: bool) -> np.ndarray:
    """Control length of each face 0..n of one local axis for the kinetic energy (length): ``df[i]`` for
    the faces ``lo..hi`` this block owns, half a cell (``dc`` of the one cell inside) at a physical
    boundary face (``half_lo``: face ``lo``, ``half_hi``: face ``hi``), zero for faces it does not own."""
    n = len(dc) - 2
    weights = np.zeros(n + 1)
    weights[lo:hi + 1] = df[lo:hi + 1]
    if half_lo:
        weights[lo] = 0.5 * dc[lo + 1]
    if half_hi:
        weights[hi] = 0.5 * dc[hi]
    return weights


@numba.njit(fastmath={"reassoc"}, **_JIT)
def _weighted_square_sum(a, i, j, weight, nz):
    """sum over k = 1..nz of a[i, j, k]^2 weight[k] (summed in any order: vectorized)."""
    s = 0.0
    for k in range(1, nz + 1):
        s += a[i, j, k] ** 2 * weight[k]
    return s


@numba.njit(fastmath={"reassoc"}, **_JIT)
def _line_sum(a, i, j, nz):
    """sum over k = 1..nz of a[i, j, k] (summed in any order: vectorized)."""
    s = 0.0
    for k in range(1, nz + 1):
        s += a[i, j, k]
    return s


END_OF_STEP_RATE, END_OF_STEP_DIVERGENCE, END_OF_STEP_ENERGY, END_OF_STEP_PRESSURE = range(4)


@numba.njit(**_PJIT)
def end_of_step_sums(u, v, w, p, q, dcx, dcy, dcz, wfx, wfy, wfz, out):
    """The run loop's checks of a new state in one pass over the block (local; the caller reduces over
    ranks), into ``out`` (length 4):

    * ``out[END_OF_STEP_RATE]``: max over interior cells of :func:`_convective_rate` (1/time), as
      :func:`max_convective_rate`;
    * ``out[END_OF_STEP_DIVERGENCE]``: max over interior centres of |D u - q| (1/time), as
      :func:`max_abs_divergence_minus_source`;
    * ``out[END_OF_STEP_ENERGY]``: 0.5 sum of u^2 dV_u + v^2 dV_v + w^2 dV_w over the faces this block
      owns (length^5/time^2), with ``wfx``, ``wfy``, ``wfz`` the faces' control lengths of
      :func:`owned_face_weights` (length n + 1 each, zero where not owned);
    * ``out[END_OF_STEP_PRESSURE]``: the sum of p over the interior centres (finite iff every p is).

    ``q``: the mass source at the interior centres, shape (nx, ny, nz).  The per-slab partial results
    are summed in slab order, so the energy does not depend on the number of threads.
    """
    nx, ny, nz = q.shape
    rows = np.zeros((nx + 1, 4))
    rdz = 1.0 / dcz
    for i in numba.prange(1, nx + 1):
        line = np.empty((2, nz + 1))   # one line's rates and |D u - q|: loops without a reduction vectorize
        rdx = 1.0 / dcx[i]
        rate = 0.0
        div = 0.0
        energy = 0.0
        pressure = 0.0
        for j in range(1, ny + 1):
            rdy = 1.0 / dcy[j]
            for k in range(1, nz + 1):
                line[0, k] = _convective_rate(u, v, w, rdx, rdy, rdz[k], i, j, k)
            for k in range(1, nz + 1):
                line[1, k] = abs(_divergence_minus_source(u, v, w, q, dcx, dcy, dcz, i, j, k))
            for k in range(1, nz + 1):
                rate = max(rate, line[0, k])
                div = max(div, line[1, k])
            su = _weighted_square_sum(u, i, j, dcz, nz)
            sv = _weighted_square_sum(v, i, j, dcz, nz)
            sw = w[i, j, 0] ** 2 * wfz[0] + _weighted_square_sum(w, i, j, wfz, nz)
            pressure += _line_sum(p, i, j, nz)
            energy += wfx[i] * dcy[j] * su + dcx[i] * wfy[j] * sv + dcx[i] * dcy[j] * sw
        sv0 = 0.0
        for k in range(1, nz + 1):
            sv0 += v[i, 0, k] ** 2 * dcz[k]
        energy += dcx[i] * wfy[0] * sv0
        rows[i, END_OF_STEP_RATE], rows[i, END_OF_STEP_DIVERGENCE] = rate, div
        rows[i, END_OF_STEP_ENERGY], rows[i, END_OF_STEP_PRESSURE] = energy, pressure
    su0 = 0.0
    for j in range(1, ny + 1):
        s = 0.0
        for k in range(1, nz + 1):
            s += u[0, j, k] ** 2 * dcz[k]
        su0 += dcy[j] * s
    rows[0, END_OF_STEP_ENERGY] = wfx[0] * su0
    out[:] = 0.0
    for i in range(nx + 1):
        out[END_OF_STEP_RATE] = max(out[END_OF_STEP_RATE], rows[i, END_OF_STEP_RATE])
        out[END_OF_STEP_DIVERGENCE] = max(out[END_OF_STEP_DIVERGENCE], rows[i, END_OF_STEP_DIVERGENCE])
        out[END_OF_STEP_ENERGY] += rows[i, END_OF_STEP_ENERGY]
        out[END_OF_STEP_PRESSURE] += rows[i, END_OF_STEP_PRESSURE]
    out[END_OF_STEP_ENERGY] *= 0.5
