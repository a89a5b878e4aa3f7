"""Pressure-Poisson solvers for the 7-point stretched-grid operator ``L = D G``.

``(L phi)_i = (1/dc[i]) ((phi[i+1]-phi[i])/df[i] - (phi[i]-phi[i-1])/df[i-1])`` summed over the
three axes (docs/architecture.md), with ``G = 0`` on non-periodic domain faces (homogeneous Neumann)
and wrap-around on periodic axes.  Every axis is Neumann or periodic, so L is singular: its null
space is the constants.  Both solvers remove the volume-weighted mean of the right-hand side and
return the solution with zero volume-weighted mean.

* :class:`DirectPoissonSolver`: matrix diagonalization (Lynch, Rice & Thomas 1964).  The 1D
  operators of two axes are diagonalized (``A = D^-1/2 Q diag(lam) Q^T D^1/2`` with ``D = diag(dc)``;
  ``Q`` from the symmetric ``D^1/2 A D^-1/2``; :mod:`ibm_solver.ns.eigen_transform`) and those axes are
  transformed by BLAS products (dense, or even and odd blocks of half the size on a mirror-symmetric axis);
  each pair of modes leaves a tridiagonal system along the third axis, e.g. ``A_z + lam_x + lam_y``,
  solved in tiles of lines (:mod:`ibm_solver.ns.tridiagonal`, or split over ranks:
  :mod:`ibm_solver.ns.partitioned`).  The one singular line (both modes constant) is solved with the
  precomputed pseudo-inverse of the line axis's operator, which also removes the mean and fixes the
  constant.  Which axis carries the lines: see the class; a serial 2D grid (one cell in z) transforms one
  axis only.
* :class:`SparsePoissonSolver`: assembled with scipy.sparse, one row pinned, factorized once by
  SuperLU.  The reference and test oracle.

Threads: numpy's OpenBLAS pool and numba's OpenMP pool both spin after they finish, and on a
small machine a spinning pool slows the other.  The solver therefore runs OpenBLAS with one thread
during a solve (set through ctypes on the loaded OpenBLAS libraries, restored afterwards;
``threadpoolctl`` is not installed) and splits each product into one slice per numba thread, run
by a small Python thread pool (numpy releases the GIL in matmul).  Without a controllable OpenBLAS
the products run on OpenBLAS's own threads.  See docs/parallel.md.
"""
from __future__ import annotations

import logging
import math
from concurrent.futures import ThreadPoolExecutor
from typing import Protocol

import numba as nb
import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from .blas_threads import describe_kernels, openblas_kernels, openblas_thread_setters as _openblas_thread_setters
from .eigen_transform import axis_operator, axis_pseudo_inverse, axis_transform, is_mirror_symmetric
from .grid import Grid
from .partitioned import solve_split_shifted_lines, split_shifted_pivots
from .tridiagonal import (shifted_axis0_scratch, shifted_pivots, shifted_pivots_axis0, solve_shifted_lines,
                          solve_shifted_lines_axis0)

logger = logging.getLogger(__name__)

_TILE = 16   # lines per tile in the z sweep


class PoissonSolver(Protocol):
    def solve(self, rhs: np.ndarray, out: np.ndarray) -> None:
        """rhs: interior cell-centred array, local shape (nx, ny, nz).  out: halo-layout array
        (nx+2, ny+2, nz+2); its interior is overwritten with phi solving L phi = rhs - mean(rhs)
        with zero volume-weighted mean.  Halo cells of out are left untouched."""
        ...


# --------------------------------------------------------------------------- dense products

_POOLS: dict[int, ThreadPoolExecutor] = {}


def _shared_pool(threads: int) -> ThreadPoolExecutor:
    """One process-wide pool per thread count (solvers share it; threads block when idle)."""
    if threads not in _POOLS:
        _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="dense-products")
    return _POOLS[threads]


class DenseProducts:
    """Transforms along one axis split over ``threads`` Python threads, OpenBLAS at one thread each.

    ``left(t, backward, x, out)``: x, out 2D (n, m), the transform ``t``
    (:mod:`ibm_solver.ns.eigen_transform`) along the rows, split by columns.  ``right(t, backward, x,
    out)``: x, out 2D (m, n), along the columns, split by rows.  ``stacked(t, backward, x,
    out)``: x, out 3D (s, n, m), along the middle axis, split over the slabs.  Use as a context manager
    around a sequence of products so that OpenBLAS is set to one thread once and restored after.
    """

    def __init__(self, threads: int):
        self.setters = _openblas_thread_setters() if threads > 1 else []
        self.threads = threads if self.setters else 1
        self.pool = _shared_pool(self.threads) if self.threads > 1 else None
        self._saved = []

    def __enter__(self):
        if self.pool is not None:
            self._saved = [get() for _, get in self.setters]
            for set_threads, _ in self.setters:
                set_threads(1)
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            for (set_threads, _), n in zip(self.setters, self._saved):
                set_threads(n)
        return False

    def _run(self, jobs):
        if self.pool is None:
            for job in jobs:
                job()
        else:
            for future in [self.pool.submit(job) for job in jobs]:
                future.result()

    def left(self, transform, backward, x, out):
        m = x.shape[1]
        cuts = [m * t // self.threads for t in range(self.threads + 1)]
        self._run([lambda a=a, b=b, slot=slot: transform.left(backward, x[:, a:b], out[:, a:b], slot)
                   for slot, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])) if b > a])

    def right(self, transform, backward, x, out):
        m = x.shape[0]
        cuts = [m * t // self.threads for t in range(self.threads + 1)]
        self._run([lambda a=a, b=b, slot=slot: transform.right(backward, x[a:b], out[a:b], slot)
                   for slot, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])) if b > a])

    def stacked(self, transform, backward, x, out):
        s = x.shape[0]
        cuts = [s * t // self.threads for t in range(self.threads + 1)]
        self._run([lambda a=a, b=b, slot=slot: transform.stacked(backward, x[a:b], out[a:b], slot)
                   for slot, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])) if b > a])


class DirectPoissonSolver:
    """Exact solver by matrix diagonalization of two axes (one on a serial 2D grid) and tridiagonal solves
    along the third.

    Precomputes at construction: the transforms of the two transformed axes
    (:func:`~ibm_solver.ns.eigen_transform.axis_transform`: even and odd blocks on a mirror-symmetric axis
    unless ``mirror`` is false, else dense), their eigenvalues, the rows of the line axis and its
    pseudo-inverse (for the singular line; computed on the root and broadcast, so every rank uses the same
    eigenvectors); the reciprocal pivots of every line's elimination, one float64 per cell, since the lines'
    shifts do not change between solves (:func:`~ibm_solver.ns.tridiagonal.shifted_pivots` on a non-periodic
    line axis; the split lines' block eliminations, :func:`~ibm_solver.ns.partitioned.split_shifted_pivots`,
    on any); work arrays and tiles.  ``solve`` allocates no arrays after its first call (the mirror
    transforms' fold blocks).  ``line_axis`` names the axis of the lines, ``transforms`` the kind of each
    transformed axis.

    * Serial: lines along x (y and z transformed) where the z transform costs fewer flops than the x
      transform (:func:`x_lines_cheaper`), else along z (x and y transformed).
    * Serial on a 2D grid (nz = 1): one of x and y transformed, the cheaper, lines along the other
      (:func:`planar_line_axis`).
    * Distributed with z whole in the home block (``dims[1] == 1``): x and z transformed in the home block,
      lines along y split over the ranks (partition method, no transposes).
    * Distributed otherwise: the x transform in the home x-pencil, the y transform in y-pencils, the z
      lines in z-pencils (4 transposes per solve).
    """

    def __init__(self, decomposition, mirror: bool = True):
        self.decomposition = decomposition
        grid: Grid = decomposition.grid
        self.grid = grid
        self.distributed = decomposition.size > 1
        nx, ny, nz = grid.shape
        self.split_lines = self.distributed and decomposition.dims[1] == 1
        #: a serial 2D grid: one axis transformed (:meth:`_init_planar`)
        self.planar = not self.distributed and nz == 1
        if self.split_lines:
            self._init_split_lines(mirror)
            return
        if self.planar:
            self._init_planar(mirror)
            return
        if not self.distributed and x_lines_cheaper(grid, mirror):
            self._init_x_lines(mirror)
            return
        #: the axis of the tridiagonal lines ("x", "y" or "z"); the other two are transformed
        self.line_axis = "z"
        if not self.distributed or decomposition.is_root:
            operators = (axis_transform(grid.x, mirror), axis_transform(grid.y, mirror),
                         axis_pseudo_inverse(grid.z))
        else:
            operators = None
        if self.distributed:
            operators = decomposition.comm.bcast(operators, root=0)
        self.transform_x, self.transform_y, self.z_pseudo_inverse = operators
        self.lam_x, self.lam_y = self.transform_x.lam, self.transform_y.lam
        #: the kind of each transformed axis's products: "mirror" (even/odd blocks) or "dense"
        self.transforms = {"x": self.transform_x.kind, "y": self.transform_y.kind}
        if not self.distributed or decomposition.is_root:
            logger.info("Poisson solver: x transform %s, y transform %s, tridiagonal lines along z; %s",
                        self.transforms["x"], self.transforms["y"], _kernels_note())
        self.z_lower, self.z_diag, self.z_upper = axis_operator(grid.z)
        self.z_periodic = grid.z.periodic
        if self.distributed:
            self.shape = tuple(decomposition.local_shape)
            (x0, nxl), (y0, nyl), _ = decomposition.pencil_ranges(2)
            self._lam_a = np.ascontiguousarray(self.lam_x[x0:x0 + nxl])
            self._lam_b = np.ascontiguousarray(self.lam_y[y0:y0 + nyl])
            self._owns_null_line = x0 == 0 and y0 == 0
            self._x_home = [np.empty(self.shape) for _ in range(2)]
            self._y_pencil = [np.empty(decomposition.pencil_shape(1)) for _ in range(2)]
            # with z whole in the y-pencils (p2 = 1) the z-pencil is the y-pencil: no 1 <-> 2 transposes
            self._z_in_y_pencil = decomposition.dims[1] == 1
            self._c = self._y_pencil[1] if self._z_in_y_pencil else np.empty(decomposition.pencil_shape(2))
        else:
            self.shape = grid.shape
            self._lam_a, self._lam_b = self.lam_x, self.lam_y
            self._owns_null_line = True
            self._b = np.empty(self.shape)
            self._c = np.empty(self.shape)
        self._null_line = np.empty(nz)
        self.products = DenseProducts(nb.get_num_threads())
        nxl = self._c.shape[0]
        self._chunks = max(1, min(nxl, 4 * nb.get_num_threads()))
        self._tiles = np.empty((self._chunks, (3 * nz + 1) * _TILE))
        self._z_pivots = None if self.z_periodic else shifted_pivots(self._lam_a, self._lam_b, self.z_lower,
                                                                     self.z_diag, self.z_upper, _TILE)
        self._set_mean_weights(2)

    def _set_mean_weights(self, line_axis: int, untransformed: int | None = None):
        """Weights of the volume-weighted mean of the rhs from the transformed null line along ``line_axis``:
        sum(dV rhs) = sqrt(La Lb) sum_i dc_i hat00_i over the line, La and Lb the transformed axes' lengths
        (an ``untransformed`` axis of one cell, the planar solve's z, counts with Lz instead of sqrt Lz)."""
        axis = self.grid.axes[line_axis]
        self._null_widths = np.ascontiguousarray(axis.cell_width[1:axis.n + 1])
        lengths = [a.length for a in self.grid.axes]
        scale = math.sqrt(math.prod(lengths) / lengths[line_axis])
        if untransformed is not None:
            scale *= math.sqrt(lengths[untransformed])
        self._mean_scale = scale / math.prod(lengths)

    def _log_mean(self, null_line, rhs):
        if logger.isEnabledFor(logging.DEBUG):
            mean = self._mean_scale * float(self._null_widths @ null_line)
            logger.debug("Poisson rhs volume-weighted mean %.3e (%.3e of the local max|rhs|)", mean,
                         abs(mean) / max(float(np.max(np.abs(rhs))), 1e-300))

    def _init_x_lines(self, mirror):
        """Serial set-up with the tridiagonal lines along x: y and z transformed (:func:`x_lines_cheaper`)."""
        grid = self.grid
        nx, ny, nz = grid.shape
        self.line_axis = "x"
        self.transform_y, self.transform_z = axis_transform(grid.y, mirror), axis_transform(grid.z, mirror)
        self.lam_y, self.lam_z = self.transform_y.lam, self.transform_z.lam
        self.x_pseudo_inverse = axis_pseudo_inverse(grid.x)
        self.transforms = {"y": self.transform_y.kind, "z": self.transform_z.kind}
        logger.info("Poisson solver: y transform %s, z transform %s, tridiagonal lines along x; %s",
                    self.transforms["y"], self.transforms["z"], _kernels_note())
        self._x_rows = axis_operator(grid.x)
        self.shape = grid.shape
        self._b, self._c = np.empty(self.shape), np.empty(self.shape)
        self._null_line = np.empty(nx)
        self.products = DenseProducts(nb.get_num_threads())
        self._x_scratch = shifted_axis0_scratch(self.shape, max(1, min(ny, 4 * nb.get_num_threads())))
        self._x_pivots = None if grid.x.periodic else shifted_pivots_axis0(self.lam_y, self.lam_z, *self._x_rows)
        self._set_mean_weights(0)

    def _solve_x_lines(self, rhs, out):
        nz = self.shape[2]
        b, c = self._b, self._c
        source = _contiguous(rhs, c)
        with self.products as mm:
            mm.stacked(self.transform_y, False, source, b)
            mm.right(self.transform_z, False, b.reshape(-1, nz), c.reshape(-1, nz))
            np.copyto(self._null_line, c[:, 0, 0])
            self._log_mean(self._null_line, rhs)
            solve_shifted_lines_axis0(c, self.lam_y, self.lam_z, *self._x_rows, self.grid.x.periodic,
                                      self._x_scratch, self._x_pivots)
            np.matmul(self.x_pseudo_inverse, self._null_line, out=c[:, 0, 0])
            mm.right(self.transform_z, True, c.reshape(-1, nz), b.reshape(-1, nz))
            mm.stacked(self.transform_y, True, b, out[1:-1, 1:-1, 1:-1])

    def _init_planar(self, mirror):
        """Serial set-up on a 2D grid (one cell in z, whose mode has zero shift): one of x and y transformed,
        the cheaper (:func:`planar_line_axis`), tridiagonal lines along the other.  The (nx, ny) arrays are
        solved as (nx, 1, ny) with lines along x, or (1, nx, ny) with lines along y, so that the lines'
        lanes or tiles run over the contiguous y and the transform is one product of the whole plane."""
        grid = self.grid
        nx, ny, _ = grid.shape
        self.shape = grid.shape
        self.line_axis = planar_line_axis(grid, mirror)
        lines, transformed = (grid.x, grid.y) if self.line_axis == "x" else (grid.y, grid.x)
        name = "y" if self.line_axis == "x" else "x"
        self.transform_planar = axis_transform(transformed, mirror)
        self.transforms = {name: self.transform_planar.kind}
        logger.info("Poisson solver: %s transform %s, tridiagonal lines along %s (2D); %s", name,
                    self.transform_planar.kind, self.line_axis, _kernels_note())
        self._planar_rows = axis_operator(lines)
        self._planar_pseudo_inverse = axis_pseudo_inverse(lines)
        self._z_mode = np.zeros(1)
        self._b, self._c = np.empty((nx, ny)), np.empty((nx, ny))
        self._null_line = np.empty(lines.n)
        self.products = DenseProducts(nb.get_num_threads())
        chunks = nb.get_num_threads()
        lam = self.transform_planar.lam
        # per line axis: the product along the transformed axis, the null line's index in the (nx, ny) plane and
        # the lines' solve on the plane's 3D view
        if self.line_axis == "x":
            view = (nx, 1, ny)
            scratch = shifted_axis0_scratch(view, chunks if lines.periodic else 1)
            pivots = None if lines.periodic else shifted_pivots_axis0(self._z_mode, lam, *self._planar_rows)
            self._planar_product, self._planar_null = "right", (slice(None), 0)
            self._planar_lines = lambda b: solve_shifted_lines_axis0(
                b.reshape(view), self._z_mode, lam, *self._planar_rows, lines.periodic, scratch, pivots)
            self._set_mean_weights(0, 2)
        else:
            view = (1, nx, ny)
            tiles = np.empty((max(1, min(-(-nx // _TILE), 4 * chunks)), (3 * ny + 1) * _TILE))
            pivots = None if lines.periodic else shifted_pivots(self._z_mode, lam, *self._planar_rows, _TILE)
            self._planar_product, self._planar_null = "left", (0, slice(None))
            self._planar_lines = lambda b: solve_shifted_lines(
                b.reshape(view), self._z_mode, lam, *self._planar_rows, lines.periodic, tiles, _TILE, pivots)
            self._set_mean_weights(1, 2)

    def _solve_planar(self, rhs, out):
        nx, ny, _ = self.shape
        b, c = self._b, self._c
        source = _contiguous(rhs, c.reshape(self.shape)).reshape(nx, ny)
        with self.products as mm:
            product = getattr(mm, self._planar_product)
            product(self.transform_planar, False, source, b)
            np.copyto(self._null_line, b[self._planar_null])
            self._log_mean(self._null_line, rhs)
            self._planar_lines(b)
            np.matmul(self._planar_pseudo_inverse, self._null_line, out=b[self._planar_null])
            product(self.transform_planar, True, b, c)
        np.copyto(out[1:-1, 1:-1, 1], c)

    def _init_split_lines(self, mirror):
        """Set-up of the distributed solve without transposes (z whole in the home block): x and z
        transformed in place, the y lines split over the ranks (partition method)."""
        dec, grid = self.decomposition, self.grid
        nx, ny, nz = grid.shape
        if dec.is_root:
            operators = (axis_transform(grid.x, mirror), axis_transform(grid.z, mirror),
                         axis_pseudo_inverse(grid.y))
        else:
            operators = None
        self.transform_x, self.transform_z, y_pseudo_inverse = dec.comm.bcast(operators, root=0)
        self.lam_x, self.lam_z = self.transform_x.lam, self.transform_z.lam
        self.transforms = {"x": self.transform_x.kind, "z": self.transform_z.kind}
        self.line_axis = "y"
        if dec.is_root:
            logger.info("Poisson solver: x transform %s, z transform %s, tridiagonal lines along y split over "
                        "%d ranks (partition method); %s", self.transforms["x"], self.transforms["z"], dec.size,
                        _kernels_note())
        self.shape = tuple(dec.local_shape)
        y0, nyl = dec.offsets[1], self.shape[1]
        lower, diag, upper = axis_operator(grid.y)
        rows = slice(y0, y0 + nyl)
        self._y_rows = tuple(np.ascontiguousarray(a[rows]) for a in (lower, diag, upper))
        self._couple_low = grid.y.periodic or y0 > 0
        self._couple_high = grid.y.periodic or y0 + nyl < ny
        # the singular line (x mode 0, z mode 0): gathered whole, solved with the y pseudo-inverse
        self._y_pseudo_inverse_rows = np.ascontiguousarray(y_pseudo_inverse[rows])
        self._null_counts = [dec.pencil_ranges(0, (c1, 0))[1][1] for c1 in range(dec.dims[0])]
        self._null_offsets = [int(v) for v in np.cumsum([0] + self._null_counts[:-1])]
        self._null_local = np.empty(nyl)
        self._null_line = np.empty(ny)
        self._x_home = [np.empty(self.shape) for _ in range(2)]
        self._y_pivots = split_shifted_pivots(self.lam_x, self.lam_z, *self._y_rows)
        self._partition_scratch = {}
        self.products = DenseProducts(nb.get_num_threads())
        self._set_mean_weights(1)

    def _solve_split_lines(self, rhs, out):
        dec = self.decomposition
        nx, _, nz = self.shape
        t0, u0 = self._x_home
        source = _contiguous(rhs, t0)
        with self.products as mm:
            mm.left(self.transform_x, False, source.reshape(nx, -1), u0.reshape(nx, -1))
            mm.right(self.transform_z, False, u0.reshape(-1, nz), t0.reshape(-1, nz))
            np.copyto(self._null_local, t0[0, :, 0])
            lower, _, upper = self._y_rows
            solve_split_shifted_lines(dec.row_comm, t0, lower, upper, self._couple_low, self._couple_high,
                                      self.grid.y.periodic, True, self._partition_scratch, self._y_pivots)
            dec.row_comm.Allgatherv(self._null_local,
                                    [self._null_line, self._null_counts, self._null_offsets, _mpi_double()])
            self._log_mean(self._null_line, rhs)
            np.matmul(self._y_pseudo_inverse_rows, self._null_line, out=t0[0, :, 0])
            mm.right(self.transform_z, True, t0.reshape(-1, nz), u0.reshape(-1, nz))
            mm.left(self.transform_x, True, u0.reshape(nx, -1), t0.reshape(nx, -1))
        np.copyto(out[1:-1, 1:-1, 1:-1], t0)

    def _check(self, rhs, out):
        nx, ny, nz = self.shape
        if rhs.shape != self.shape or out.shape != (nx + 2, ny + 2, nz + 2):
            raise ValueError(f"rhs must have shape {self.shape} and out {(nx + 2, ny + 2, nz + 2)}")

    def _z_stage(self, c, rhs_for_log):
        """Tridiagonal solves of every (x-mode, y-mode) line of the z-pencil array c, in place."""
        if self._owns_null_line:
            np.copyto(self._null_line, c[0, 0, :])
            self._log_mean(self._null_line, rhs_for_log)
        solve_shifted_lines(c, self._lam_a, self._lam_b, self.z_lower, self.z_diag, self.z_upper,
                            self.z_periodic, self._tiles, _TILE, self._z_pivots)
        if self._owns_null_line:
            np.matmul(self.z_pseudo_inverse, self._null_line, out=c[0, 0, :])

    def solve(self, rhs: np.ndarray, out: np.ndarray) -> None:
        self._check(rhs, out)
        if self.split_lines:
            self._solve_split_lines(rhs, out)
            return
        if self.planar:
            self._solve_planar(rhs, out)
            return
        if self.line_axis == "x":
            self._solve_x_lines(rhs, out)
            return
        if self.distributed:
            self._solve_distributed(rhs, out)
            return
        nx, ny, nz = self.shape
        b, c = self._b, self._c
        source = _contiguous(rhs, c)
        with self.products as mm:
            mm.left(self.transform_x, False, source.reshape(nx, ny * nz), b.reshape(nx, ny * nz))
            mm.stacked(self.transform_y, False, b, c)
            self._z_stage(c, rhs)
            mm.left(self.transform_x, True, c.reshape(nx, ny * nz), b.reshape(nx, ny * nz))
            mm.stacked(self.transform_y, True, b, out[1:-1, 1:-1, 1:-1])

    def _solve_distributed(self, rhs, out):
        dec = self.decomposition
        nx = self.shape[0]
        t0, u0 = self._x_home
        a1, b1 = self._y_pencil
        c = self._c
        source = _contiguous(rhs, t0)
        with self.products as mm:
            mm.left(self.transform_x, False, source.reshape(nx, -1), u0.reshape(nx, -1))
            dec.transpose(u0, 0, a1, 1)
            mm.stacked(self.transform_y, False, a1, b1)
            if not self._z_in_y_pencil:
                dec.transpose(b1, 1, c, 2)
            self._z_stage(c, rhs)
            if not self._z_in_y_pencil:
                dec.transpose(c, 2, b1, 1)
            mm.stacked(self.transform_y, True, b1, a1)
            dec.transpose(a1, 1, u0, 0)
            mm.left(self.transform_x, True, u0.reshape(nx, -1), t0.reshape(nx, -1))
        np.copyto(out[1:-1, 1:-1, 1:-1], t0)


def transform_cost(axis, mirror: bool) -> float:
    """Flops per value of one eigen-transform along ``axis`` over 2: n dense, n / 2 as even and odd blocks."""
    return axis.n / 2 if mirror and is_mirror_symmetric(axis) else float(axis.n)


def planar_line_axis(grid: Grid, mirror: bool = True) -> str:
    """The line axis of the serial solve on a 2D grid, "x" or "y": the other axis, the one whose transform
    costs fewer flops (:func:`transform_cost`; y where they tie), is transformed."""
    return "x" if transform_cost(grid.y, mirror) <= transform_cost(grid.x, mirror) else "y"


def x_lines_cheaper(grid: Grid, mirror: bool = True) -> bool:
    """Whether the serial solve takes its tridiagonal lines along x (y and z transformed) rather than along z
    (x and y transformed): where the z transform costs fewer flops than the x transform would (3D grids
    only: a serial 2D grid transforms one axis, :func:`planar_line_axis`)."""
    return grid.z.n > 1 and transform_cost(grid.z, mirror) < transform_cost(grid.x, mirror)


def _kernels_note() -> str:
    """The loaded OpenBLAS's kernels, for the log (the dense products' speed depends on them)."""
    return describe_kernels(openblas_kernels())


def _mpi_double():
    from mpi4py import MPI
    return MPI.DOUBLE


def _contiguous(rhs, scratch):
    """``rhs`` itself where it is C-contiguous float64, else its copy in ``scratch`` (same shape)."""
    if rhs.flags.c_contiguous and rhs.dtype == np.float64:
        return rhs
    np.copyto(scratch, rhs)
    return scratch


# --------------------------------------------------------------------------- sparse reference

def assemble_laplacian(grid: Grid) -> scipy.sparse.csr_matrix:
    """The operator L on the grid's interior cells as a sparse matrix (C-order cell numbering)."""
    nx, ny, nz = grid.shape
    ops = []
    for axis in grid.axes:
        lower, diag, upper = axis_operator(axis)
        n = axis.n
        if n == 1:
            ops.append(scipy.sparse.csr_matrix(np.array([[diag[0] + lower[0] + upper[0]]])))
            continue
        a = scipy.sparse.diags([lower[1:], diag, upper[:-1]], [-1, 0, 1], shape=(n, n), format="lil")
        if axis.periodic:
            a[0, n - 1] += lower[0]
            a[n - 1, 0] += upper[n - 1]
        ops.append(a.tocsr())
    ix, iy, iz = (scipy.sparse.identity(n, format="csr") for n in (nx, ny, nz))
    lap = (scipy.sparse.kron(scipy.sparse.kron(ops[0], iy), iz)
           + scipy.sparse.kron(scipy.sparse.kron(ix, ops[1]), iz)
           + scipy.sparse.kron(scipy.sparse.kron(ix, iy), ops[2]))
    return lap.tocsr()


class SparsePoissonSolver:
    """Reference solver: sparse L, first cell pinned to zero, SuperLU factorization at construction;
    the result is shifted to zero volume-weighted mean."""

    def __init__(self, decomposition):
        if decomposition.size != 1:
            raise NotImplementedError("SparsePoissonSolver is serial only")
        self.grid = decomposition.grid
        self.shape = self.grid.shape
        lap = assemble_laplacian(self.grid).tolil()
        lap[0, :] = 0.0
        lap[0, 0] = 1.0
        self._lu = scipy.sparse.linalg.splu(lap.tocsc())
        volumes = self.grid.cell_volumes().ravel()
        self._weights = volumes / volumes.sum()

    def solve(self, rhs: np.ndarray, out: np.ndarray) -> None:
        b = np.asarray(rhs, dtype=np.float64).ravel().copy()
        mean = float(self._weights @ b)
        if logger.isEnabledFor(logging.DEBUG):
            logger.debug("Poisson rhs volume-weighted mean %.3e (%.3e of max|rhs|)", mean,
                         abs(mean) / max(float(np.max(np.abs(b))), 1e-300))
        b -= mean
        b[0] = 0.0
        x = self._lu.solve(b)
        x -= self._weights @ x
        out[1:-1, 1:-1, 1:-1] = x.reshape(self.shape)
