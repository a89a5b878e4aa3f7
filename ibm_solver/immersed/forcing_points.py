"""Forcing points of Kim, Kim & Choi (2001) for one velocity component of one body.

For component ``comp`` (0: u on x-faces, 1: v on y-faces, 2: w on z-faces; positions in
docs/architecture.md) and a body at pose (R, x0) with velocity (v0, omega):

* A point is a *body point* when the body's level function there is <= (BAND + TIE) * h, h the largest
  distance from the point to its neighbours along the grid axes (BAND = 0.5): the inside test
  (level <= 0) plus a band of less than half a spacing outside the surface.  Without the band a
  fluid neighbour can sit arbitrarily close to the surface, and the extrapolated target
  (below) amplifies its velocity by s / (1 - s) without bound; in a first test (cylinder, uniform
  flow) this drove forcing-point values to ~9 U and the explicit convection unstable.  With the
  band, the level function being 1-Lipschitz, every fluid neighbour lies at least BAND spacings
  from the surface along its grid line, so s <= 1 - BAND and the amplification is at most
  (1 - BAND) / BAND = 1, while the surface position itself is kept exactly (no displacement).
* A body point with at least one fluid neighbour along a grid axis (the next point of the same
  component along +-x, +-y, +-z) is a *forcing point*; every other body point is *deep*.
* Along each such grid line the surface crossing is found from the level function (linear
  estimate, then regula-falsi refinement).  With s = (x_s - x_f) / (x_n - x_f) the signed fraction
  of the way from the forcing point f to the fluid neighbour n (s in [0, 1 - BAND] when f is
  inside; s in (-1, 0) when f is a band point and the crossing lies between f and its opposite,
  inside neighbour; s = 0 (body velocity at f) on a grazing line where neither holds), linear interpolation
  u(x_s) = (1 - s) u_f + s u_n = V(x_s) gives the one-direction target
  u_f = (V(x_s) - s u_n) / (1 - s).
* Several directions are combined with weights (1 - s_d): u_f = sum_d [V(x_s,d) - s_d u_n,d] / W,
  W = sum_d (1 - s_d).  Every one-direction target, hence the combination, is exact when the
  velocity is linear along the lines (e.g. a rigid motion), and the weights favour directions
  whose fluid neighbour is far from the surface (small amplification).
* Guard against tiny distances between the surface and the fluid neighbour: the band above; as a
  second safety (a level function that is not a distance), s is capped at ``max_fraction`` (0.9)
  with V then taken at the capped point x_f + s (x_n - x_f), which keeps exactness for rigid fields.
* Deep points get the rigid-body velocity V(x) = v0 + omega x (x - x0).

The target is then ``const + sum_m coef[m] * u[nbr[m]]`` (flat indices into the halo-layout array),
with at most six neighbours.  All the work is done inside the body's bounding box (one point of
margin for the neighbour tests), so the cost scales with the body, not the grid.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numba
import numpy as np

from ..errors import CaseError
from .pointwise import allocate_points, axis_step, body_coords, max_spacing, rigid_velocity
from .shapes import KIND_SHEET, level_at
from .sheet_points import classify_sheet

N_REFINE = 4        # regula-falsi refinements of each surface crossing
BAND = 0.5          # body points: level <= BAND * (largest spacing to the point's neighbours)
MAX_FRACTION = 0.9  # safety cap on s (the band already keeps s <= 1 - BAND)
TIE = 1e-9          # body-point test: level <= (BAND + TIE) * h, so that round-off ties go one way


@dataclass
class ComponentPoints:
    """Body points of one component of one body at one time.

    flat        int64 (npts,)   flat index into the (nx+2, ny+2, nz+2) array of this component
    ijk         int64 (npts, 3) array indices
    xyz         float (npts, 3) inertial coordinates of the points
    volume      float (npts,)   volume of each point's staggered control volume
    inside      bool  (npts,)   the inside test proper (level <= 0); False for band points
    forcing     bool  (npts,)   True for forcing points, False for deep body points
    const       float (npts,)   constant part of the target velocity
    nbr, coef   int64/float (npts, 6) fluid neighbours and their coefficients (unused slots: coef 0)
    body_velocity float (npts,) this component of the rigid-body velocity at the points
    cell_cut    bool  (npts, 2) sheets (:mod:`.sheet_points`): whether the cell below (0) / above (1) the
                    point along its own axis is cut by the sheet; all True for bodies with an inside
    """

    comp: int
    flat: np.ndarray
    ijk: np.ndarray
    xyz: np.ndarray
    volume: np.ndarray
    inside: np.ndarray
    forcing: np.ndarray
    const: np.ndarray
    nbr: np.ndarray
    coef: np.ndarray
    body_velocity: np.ndarray
    cell_cut: np.ndarray

    @property
    def size(self) -> int:
        return self.flat.size

    def targets(self, u: np.ndarray) -> np.ndarray:
        """Target velocities for the field u (halo layout) — the reference, numpy form."""
        uf = u.reshape(-1)
        return self.const + np.sum(self.coef * uf[self.nbr], axis=1)


def point_coordinates(grid, comp: int):
    """Per-axis coordinates and control-volume widths of the points of component ``comp``."""
    coords, widths = [], []
    for a, ax in enumerate(grid.axes):
        if a == comp:
            coords.append(ax.faces)
            widths.append(ax.face_spacing)
        else:
            coords.append(ax.centres)
            widths.append(ax.cell_width)
    return coords, widths


def unknown_range(ax, on_faces: bool):
    """First and last array index of the unknowns of one axis (docs/architecture.md)."""
    if on_faces and not ax.periodic:
        return 1, ax.n - 1
    return 1, ax.n


def index_box(grid, comp: int, lo: np.ndarray, hi: np.ndarray, name: str):
    """Inclusive index ranges (first[3], last[3]) of the points of ``comp`` that can lie in the
    inertial box [lo, hi], and the axes along which neighbours are tested.  CaseError when the body
    leaves the domain or touches a non-periodic boundary."""
    coords, _ = point_coordinates(grid, comp)
    first = np.zeros(3, np.int64)
    last = np.zeros(3, np.int64)
    active = np.ones(3, np.bool_)
    for a, ax in enumerate(grid.axes):
        f0, f1 = ax.faces[0], ax.faces[ax.n]
        lo_a, hi_a = lo[a], hi[a]
        u0, u1 = unknown_range(ax, a == comp)
        if ax.n == 1 and ax.periodic:  # the extruded axis of a 2D run
            if not (lo_a <= f0 and hi_a >= f1):
                raise CaseError(f"bodies.{name}", f"in a 2D run a body must span the whole z extent "
                                f"[{f0}, {f1}]; its z extent is [{lo_a}, {hi_a}]")
            first[a], last[a], active[a] = u0, u1, False
            continue
        if math.isinf(lo_a) or math.isinf(hi_a):
            if not ax.periodic:
                raise CaseError(f"bodies.{name}", f"an infinitely long body along axis {'xyz'[a]} "
                                "needs that axis to be periodic")
            first[a], last[a] = u0, u1
            continue
        if not (lo_a > f0 and hi_a < f1):
            raise CaseError(f"bodies.{name}", f"the body (extent [{lo_a:.6g}, {hi_a:.6g}] along "
                            f"{'xyz'[a]}) must lie strictly inside the domain ({f0:.6g}, {f1:.6g})")
        c = coords[a]
        i0 = int(np.searchsorted(c[u0:u1 + 1], lo_a, side="left")) + u0
        i1 = int(np.searchsorted(c[u0:u1 + 1], hi_a, side="right")) + u0 - 1
        first[a], last[a] = max(i0, u0), min(i1, u1)
    return first, last, active


@numba.njit(cache=True, error_model="numpy", parallel=True)
def _level_on_box(kind, params, table, R, x0, px, py, pz, first, last, lev):
    """Level function at the points first-1 .. last+1 of each axis (lev has that shape)."""
    ni, nj, nk = lev.shape
    for a in numba.prange(ni):
        x = px[first[0] - 1 + a] - x0[0]
        for b in range(nj):
            y = py[first[1] - 1 + b] - x0[1]
            for c in range(nk):
                z = pz[first[2] - 1 + c] - x0[2]
                X = R[0, 0] * x + R[1, 0] * y + R[2, 0] * z
                Y = R[0, 1] * x + R[1, 1] * y + R[2, 1] * z
                Z = R[0, 2] * x + R[1, 2] * y + R[2, 2] * z
                lev[a, b, c] = level_at(kind, params, table, X, Y, Z)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _level_inertial(kind, params, table, R, x0, x, y, z):
    X, Y, Z = body_coords(R, x0, x, y, z)
    return level_at(kind, params, table, X, Y, Z)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _crossing(kind, params, table, R, x0, xa, ya, za, fa, xb, yb, zb, fb, n_refine):
    """Fraction t in [0, 1] from a (level fa <= 0) to b (level fb > 0) where the level is zero."""
    ta, tb = 0.0, 1.0
    t = fa / (fa - fb)
    for _ in range(n_refine):
        fs = _level_inertial(kind, params, table, R, x0, xa + t * (xb - xa), ya + t * (yb - ya),
                             za + t * (zb - za))
        if fs <= 0.0:
            ta, fa = t, fs
        else:
            tb, fb = t, fs
        t = ta + (tb - ta) * fa / (fa - fb)
    return min(max(t, 0.0), 1.0)


@numba.njit(cache=True, error_model="numpy")
def _classify(kind, params, table, R, x0, v0, om, comp, px, py, pz, wx, wy, wz,
              first, last, active, dims, lev, band, max_fraction, n_refine):
    """Body points, forcing points and target coefficients inside the index box (see module doc)."""
    ni, nj, nk = lev.shape
    # threshold of the body-point test at every box point: level <= (band + TIE) * local spacing.
    # TIE: grid points often lie exactly at band * h from a surface (a radius that is a multiple of
    # h); the level there is band * h up to round-off, which differs between mirror-image points and
    # made symmetric bodies on symmetric grids asymmetric (a steady side force on a sphere).
    thr = np.empty_like(lev)
    for a in range(ni):
        for b in range(nj):
            for c in range(nk):
                thr[a, b, c] = (band + TIE) * max_spacing(px, py, pz, first[0] - 1 + a, first[1] - 1 + b,
                                                           first[2] - 1 + c, active)
    count = 0
    for a in range(1, ni - 1):
        for b in range(1, nj - 1):
            for c in range(1, nk - 1):
                if lev[a, b, c] <= thr[a, b, c]:
                    count += 1
    flat, ijk, xyz, vol, inside, forcing, const, nbr, coef, vbody = allocate_points(count)
    n1, n2 = dims[1], dims[2]
    p = 0
    for a in range(1, ni - 1):
        i = first[0] - 1 + a
        for b in range(1, nj - 1):
            j = first[1] - 1 + b
            for c in range(1, nk - 1):
                k = first[2] - 1 + c
                phi_f = lev[a, b, c]
                if phi_f > thr[a, b, c]:
                    continue
                xf, yf, zf = px[i], py[j], pz[k]
                flat[p] = (i * n1 + j) * n2 + k
                ijk[p, 0], ijk[p, 1], ijk[p, 2] = i, j, k
                xyz[p, 0], xyz[p, 1], xyz[p, 2] = xf, yf, zf
                vol[p] = wx[i] * wy[j] * wz[k]
                inside[p] = phi_f <= 0.0
                vb = rigid_velocity(comp, v0, om, x0, xf, yf, zf)
                vbody[p] = vb
                num = 0.0
                wsum = 0.0
                m = 0
                for axis in range(3):
                    if not active[axis]:
                        continue
                    for sgn in (-1, 1):
                        da, db, dc = axis_step(axis, sgn)
                        phi_n = lev[a + da, b + db, c + dc]
                        if phi_n <= thr[a + da, b + db, c + dc]:
                            continue  # the neighbour is a body point too
                        xn, yn, zn = px[i + da], py[j + db], pz[k + dc]
                        if phi_f <= 0.0:
                            # surface between f (inside) and n: s in [0, 1)
                            s = _crossing(kind, params, table, R, x0, xf, yf, zf, phi_f,
                                          xn, yn, zn, phi_n, n_refine)
                        else:
                            # f lies in the band outside the surface: the crossing is behind f,
                            # between the opposite neighbour (if inside) and f: s < 0
                            phi_o = lev[a - da, b - db, c - dc]
                            if phi_o <= 0.0:
                                xo, yo, zo = px[i - da], py[j - db], pz[k - dc]
                                t = _crossing(kind, params, table, R, x0, xo, yo, zo, phi_o,
                                              xf, yf, zf, phi_f, n_refine)
                                s = -(1.0 - t) * math.sqrt(((xf - xo) ** 2 + (yf - yo) ** 2 + (zf - zo) ** 2)
                                                           / ((xn - xf) ** 2 + (yn - yf) ** 2 + (zn - zf) ** 2))
                            else:
                                s = 0.0  # grazing line: take the body velocity at f
                        if s > max_fraction:
                            s = max_fraction
                        vs = rigid_velocity(comp, v0, om, x0, xf + s * (xn - xf), yf + s * (yn - yf),
                                    zf + s * (zn - zf))
                        num += vs
                        wsum += 1.0 - s
                        nbr[p, m] = ((i + da) * n1 + (j + db)) * n2 + (k + dc)
                        coef[p, m] = -s
                        m += 1
                if m > 0:
                    forcing[p] = True
                    const[p] = num / wsum
                    for q in range(m):
                        coef[p, q] /= wsum
                else:
                    const[p] = vb
                    nbr[p, 0] = flat[p]
                p += 1
    return flat, ijk, xyz, vol, inside, forcing, const, nbr, coef, vbody


def classify_component(grid, comp: int, body, t: float, band: float = BAND,
                       max_fraction: float = MAX_FRACTION, pose_velocity=None,
                       index_limits=None) -> ComponentPoints:
    """Body and forcing points of component ``comp`` of ``body`` at time t (see module doc).

    ``pose_velocity`` = (R, x0, v0, omega) overrides the body's motion (already evaluated).
    ``index_limits``: optional ((lo_x, hi_x), (lo_y, hi_y), (lo_z, hi_z)) inclusive array indices of
    ``grid``: only points inside are returned (a rank's own block of the global grid, under MPI);
    each point's classification still uses its neighbours, so it equals the unlimited one."""
    R, x0, v0, om = body.state(t) if pose_velocity is None else pose_velocity
    lo, hi = body.inertial_bounds(R, x0)
    first, last, active = index_box(grid, comp, lo, hi, body.name)
    coords, widths = point_coordinates(grid, comp)
    shape = body.shape
    # the band reaches less than one spacing beyond the body: one more point on each side
    # (a sheet's forcing points lie within one spacing of it along a grid line: the same margin)
    for a, ax in enumerate(grid.axes):
        if active[a]:
            u0, u1 = unknown_range(ax, a == comp)
            first[a], last[a] = max(first[a] - 1, u0), min(last[a] + 1, u1)
    if index_limits is not None:
        for a, (lim_lo, lim_hi) in enumerate(index_limits):
            first[a], last[a] = max(first[a], lim_lo), min(last[a], lim_hi)
    dims = np.array(grid.array_shape, np.int64)
    if shape.kind == KIND_SHEET:
        out = classify_sheet(shape.params, shape.table, R, x0, v0, om, comp, *coords, *widths,
                             first, last, active, dims)
        return ComponentPoints(comp, *out)
    ext = tuple(int(max(last[a] - first[a] + 1, 0)) + 2 for a in range(3))
    lev = np.empty(ext)
    if min(ext) > 2:
        _level_on_box(shape.kind, shape.params, shape.table, R, x0, *coords, first, last, lev)
    else:
        lev[...] = 1.0
    out = _classify(shape.kind, shape.params, shape.table, R, x0, v0, om, comp, *coords, *widths,
                    first, last, active, dims, lev, float(band), float(max_fraction), N_REFINE)
    return ComponentPoints(comp, *out, np.ones((out[0].size, 2), np.bool_))


def inside_mask_full(grid, comp: int, body, t: float) -> np.ndarray:
    """Reference: inside test at every point of the component (halo layout), numpy, no box."""
    R, x0, _, _ = body.state(t)
    coords, _ = point_coordinates(grid, comp)
    x, y, z = np.meshgrid(*coords, indexing="ij")
    d = np.stack([x - x0[0], y - x0[1], z - x0[2]], axis=-1)
    Xb = d @ R  # rows: R^T (x - x0)
    return body.shape.level(Xb[..., 0], Xb[..., 1], Xb[..., 2]) <= 0.0
