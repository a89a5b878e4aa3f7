"""A zero-thickness plate forced through a regularized delta function (a :class:`~.shapes.Membrane` body).

The plate's planform (the surface X = 0 of a :class:`~.shapes.Membrane`) carries Lagrangian markers,
one per panel of a chord x span partition with panels no wider than the grid spacing.  Each substep
and velocity component (Uhlmann 2005, J. Comput. Phys. 209, 448, with the implicit viscous term):

1. the explicit predictor u~ = u_prev + increment is interpolated to the markers,
   U_k = sum_p w_pk u~_p, with w_pk = phi(r_x) phi(r_y) phi(r_z) the three-point kernel of
   Roma, Peskin & Berger (1999, J. Comput. Phys. 153, 509) over the 3 x 3 x 3 grid points of the
   component nearest the marker (r: distance over the local spacing; weights normalised to sum 1);
2. force densities F_k at the markers are spread back,
   increment_p += dt sum_k F_k w_pk dV_k / dV_p (dV_k = panel area x grid spacing, dV_p the point's
   staggered control volume), so that the grid receives exactly sum_k F_k dV_k;
3. the F_k are those that make the interpolated forced predictor equal the rigid-body velocity V_k at
   every marker (the limit of the repeated passes of multi-direct forcing, Luo et al. 2007, Phys. Rev. E
   76, 066709), found by conjugate gradients on the symmetric marker system.

The kernel is a partition of unity with zero first moment and a sum of squares independent of the
offset, so the force a marker exchanges with the grid does not depend on where it sits in the cells,
and the markers' panel areas give the planform edges exactly.  The force on the plate is -sum_k F_k
dV_k (the plate has no inside); torque and power are taken at the markers.  No mass source: the
projection makes the forced field solenoidal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .forcing_points import point_coordinates

MAX_ITERATIONS = 200   # conjugate-gradient iterations of the marker system, at most
TOLERANCE = 1e-8       # its relative residual


@dataclass
class MarkerPoints:
    """The markers of one plate for one velocity component at one substep's pose.

    comp           the velocity component (0, 1, 2)
    xyz            float (n, 3) inertial marker positions
    volume         float (n,)   marker volume dV_k = panel area x grid spacing
    body_velocity  float (n,)   this component of the rigid-body velocity at the markers
    flat           int64 (n, 27) flat indices (halo layout of the component) of the kernel's points
    weight         float (n, 27) their kernel weights (each row sums to 1)
    """

    comp: int
    xyz: np.ndarray
    volume: np.ndarray
    body_velocity: np.ndarray
    flat: np.ndarray
    weight: np.ndarray

    @property
    def size(self) -> int:
        return self.xyz.shape[0]


def marker_layout(shape, spacing: float, z_range: tuple[float, float] | None = None):
    """Body-frame marker positions (n, 3) at X = 0 and their panel areas (n,) for a planform.

    The span [z_root, z_tip] is cut into equal strips no wider than ``spacing`` (in a 2D run, one strip
    over ``z_range``, the z extent), each strip's chord at its centre into equal panels no longer than
    ``spacing``; a marker sits at each panel's centre."""
    z0, z1 = shape.z_root, shape.z_tip
    if z_range is not None:
        z0, z1 = max(z0, z_range[0]), min(z1, z_range[1])
    ns = 1 if z_range is not None else max(1, math.ceil((z1 - z0) / spacing - 1e-9))
    dz = (z1 - z0) / ns
    zc = z0 + dz * (np.arange(ns) + 0.5)
    le = np.broadcast_to(np.asarray(shape.leading_edge(zc), float), zc.shape)
    ch = np.broadcast_to(np.asarray(shape.chord(zc), float), zc.shape)
    pts, area = [], []
    for z, d, c in zip(zc, le, ch):
        if c <= 0.0:
            continue
        nc = max(1, math.ceil(c / spacing - 1e-9))
        dy = c / nc
        y = d - c + dy * (np.arange(nc) + 0.5)
        pts.append(np.column_stack([np.zeros(nc), y, np.full(nc, z)]))
        area.append(np.full(nc, dy * dz))
    return np.concatenate(pts), np.concatenate(area)


@numba.njit(cache=True, error_model="numpy")
def roma_kernel(r):
    """The three-point kernel phi(r) of Roma et al. (1999), r in grid spacings."""
    a = abs(r)
    if a <= 0.5:
        return (1.0 + math.sqrt(max(1.0 - 3.0 * a * a, 0.0))) / 3.0
    if a <= 1.5:
        b = 1.0 - a
        return (5.0 - 3.0 * a - math.sqrt(max(1.0 - 3.0 * b * b, 0.0))) / 6.0
    return 0.0


@numba.njit(inline="always", cache=True, error_model="numpy")
def _axis_stencil(coords, lo, hi, active, x, idx, w):
    """The three points of one axis nearest x (array indices in [lo, hi]) and their normalised weights;
    an inactive axis (the extruded axis of a 2D run) gives index lo with weight 1."""
    if not active:
        idx[0] = idx[1] = idx[2] = lo
        w[0], w[1], w[2] = 1.0, 0.0, 0.0
        return
    # nearest point: bisection on the increasing coordinates
    a, b = lo, hi
    while b - a > 1:
        m = (a + b) // 2
        if coords[m] <= x:
            a = m
        else:
            b = m
    i0 = a if x - coords[a] <= coords[b] - x else b
    i0 = min(max(i0, lo + 1), hi - 1)
    h = 0.5 * (coords[i0 + 1] - coords[i0 - 1])
    s = 0.0
    for q in range(3):
        idx[q] = i0 - 1 + q
        w[q] = roma_kernel((coords[i0 - 1 + q] - x) / h)
        s += w[q]
    for q in range(3):
        w[q] /= s


@numba.njit(cache=True, error_model="numpy")
def marker_stencils(cx, cy, cz, lo, hi, active, xyz, shape, flat, weight):
    """Kernel points (flat halo-layout indices) and weights of every marker, for one component."""
    ix = np.empty(3, np.int64)
    iy = np.empty(3, np.int64)
    iz = np.empty(3, np.int64)
    wx = np.empty(3)
    wy = np.empty(3)
    wz = np.empty(3)
    ny, nz = shape[1], shape[2]
    for m in range(xyz.shape[0]):
        _axis_stencil(cx, lo[0], hi[0], active[0], xyz[m, 0], ix, wx)
        _axis_stencil(cy, lo[1], hi[1], active[1], xyz[m, 1], iy, wy)
        _axis_stencil(cz, lo[2], hi[2], active[2], xyz[m, 2], iz, wz)
        q = 0
        for a in range(3):
            for b in range(3):
                for c in range(3):
                    flat[m, q] = (ix[a] * ny + iy[b]) * nz + iz[c]
                    weight[m, q] = wx[a] * wy[b] * wz[c]
                    q += 1


@numba.njit(cache=True, error_model="numpy")
def _interpolate(flat, weight, field, out):
    for m in range(flat.shape[0]):
        u = 0.0
        for q in range(flat.shape[1]):
            u += weight[m, q] * field[flat[m, q]]
        out[m] = u


@numba.njit(cache=True, error_model="numpy")
def _spread(flat, weight, impulse, point_volume, field, sign):
    """field_p += sign * sum_k w_pk impulse_k / dV_p (impulse_k = velocity x volume at marker k)."""
    for m in range(flat.shape[0]):
        for q in range(flat.shape[1]):
            p = flat[m, q]
            field[p] += sign * weight[m, q] * impulse[m] / point_volume[p]


@numba.njit(cache=True, error_model="numpy")
def direct_forcing(flat, weight, target, volume, point_volume, u_prev, increment, dt, max_iter, tol, force,
                   scratch):
    """The forcing of one component: the marker impulses y (velocity x volume) with W^T (u~ + D^-1 W y) = V,
    u~ = u_prev + increment, W the kernel weights, D the points' volumes, solved by conjugate gradients
    on the symmetric system (W^T D^-1 W) y = V - W^T u~ to a relative residual ``tol`` (at most
    ``max_iter`` iterations); ``increment`` += D^-1 W y in place, ``force`` (n,) = y / (dt dV_k).
    ``scratch``: a zeroed array of the field's size, left zeroed.  Returns the iterations used."""
    n = flat.shape[0]
    r = np.empty(n)
    _interpolate(flat, weight, u_prev, r)
    ui = np.empty(n)
    _interpolate(flat, weight, increment, ui)
    for m in range(n):
        r[m] = target[m] - r[m] - ui[m]
    y = np.zeros(n)
    d = r.copy()
    gd = np.empty(n)
    rr = 0.0
    for m in range(n):
        rr += r[m] * r[m]
    stop = tol * tol * max(rr, 1e-300)
    it = 0
    while it < max_iter and rr > stop:
        _spread(flat, weight, d, point_volume, scratch, 1.0)
        _interpolate(flat, weight, scratch, gd)
        for m in range(n):                       # clear the touched points only
            for q in range(flat.shape[1]):
                scratch[flat[m, q]] = 0.0
        dgd = 0.0
        for m in range(n):
            dgd += d[m] * gd[m]
        if dgd <= 0.0:
            break
        a = rr / dgd
        rr_new = 0.0
        for m in range(n):
            y[m] += a * d[m]
            r[m] -= a * gd[m]
            rr_new += r[m] * r[m]
        b = rr_new / rr
        rr = rr_new
        for m in range(n):
            d[m] = r[m] + b * d[m]
        it += 1
    _spread(flat, weight, y, point_volume, increment, 1.0)
    for m in range(n):
        force[m] = y[m] / (dt * volume[m])
    return it


class RegularizedPlate:
    """The markers of one :class:`~.shapes.Membrane` body on one grid, and its forcing per component.

    ``update(pose_velocity)`` moves the markers to a pose (R, x0, v0, omega); ``force(comp, u_prev,
    increment, dt)`` adds the forcing of one component to the explicit increment (flat halo-layout
    arrays) and returns that component's :class:`MarkerPoints` and force densities."""

    def __init__(self, grid, shape):
        self.grid = grid
        active = np.array([not (ax.n == 1 and ax.periodic) for ax in grid.axes])
        spacing = min(ax.min_spacing for ax, a in zip(grid.axes, active) if a)
        z_range = None if active[2] else (grid.z.nodes[0], grid.z.nodes[-1])
        self.body_xyz, area = marker_layout(shape, spacing, z_range)
        self.volume = area * spacing
        self._active = active
        self._coords = []
        self._bounds = []
        self._point_volume = []
        for comp in range(3):
            coords, widths = point_coordinates(grid, comp)
            self._coords.append([np.ascontiguousarray(c) for c in coords])
            lo = np.array([1 for _ in range(3)], np.int64)
            hi = np.array([ax.n - 1 if (a == comp and not ax.periodic) else ax.n
                           for a, ax in enumerate(grid.axes)], np.int64)
            self._bounds.append((lo, hi))
            vol = widths[0][:, None, None] * widths[1][None, :, None] * widths[2][None, None, :]
            self._point_volume.append(np.ascontiguousarray(vol).reshape(-1))
        self._scratch = np.zeros(int(np.prod(grid.array_shape)))
        self.iterations = 0   # conjugate-gradient iterations of the last forcing (diagnostics)
        self.markers = [None, None, None]

    @property
    def size(self) -> int:
        return self.body_xyz.shape[0]

    def update(self, pose_velocity) -> None:
        R, x0, v0, om = pose_velocity
        xyz = x0 + self.body_xyz @ R.T
        vel = v0 + np.cross(om, xyz - x0)
        n = xyz.shape[0]
        for comp in range(3):
            flat = np.empty((n, 27), np.int64)
            weight = np.empty((n, 27))
            lo, hi = self._bounds[comp]
            cx, cy, cz = self._coords[comp]
            marker_stencils(cx, cy, cz, lo, hi, self._active, xyz, np.array(self.grid.array_shape, np.int64),
                            flat, weight)
            self.markers[comp] = MarkerPoints(comp, xyz, self.volume, np.ascontiguousarray(vel[:, comp]), flat,
                                              weight)

    def force(self, comp: int, u_prev: np.ndarray, increment: np.ndarray, dt: float) -> tuple[MarkerPoints, np.ndarray]:
        m = self.markers[comp]
        f = np.empty(m.size)
        self.iterations = direct_forcing(m.flat, m.weight, m.body_velocity, m.volume, self._point_volume[comp],
                                         u_prev, increment, dt, MAX_ITERATIONS, TOLERANCE, f, self._scratch)
        return m, f
