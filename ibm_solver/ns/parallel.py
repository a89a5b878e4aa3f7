"""Domain decomposition.  Every global operation goes through a ``Decomposition``.

The serial run is a one-rank decomposition (:class:`SerialDecomposition`); the MPI pencil
decomposition implements the same interface.

Interface (what kernels and solvers may rely on):

* ``grid``: the global :class:`~ibm_solver.ns.grid.Grid`; ``local_grid``: a Grid whose axes hold the
  local block's coordinates, halos included (in serial, the global grid).
* ``local_shape``: interior cells of the local block; ``offsets``: global index (0-based) of its
  first interior cell on each axis.
* ``touches_low[a]``, ``touches_high[a]``: the block has the domain's lower/upper face on axis a, so
  boundary conditions must be applied there.  Ghost layers elsewhere come from ``exchange_halos``.
* ``exchange_halos(*arrays)``: fill the halo layers that belong to neighbouring blocks, periodic wrap
  included (ghost 0 <- index n, ghost n+1 <- index 1, for face and centre arrays alike).
* ``allreduce_sum``, ``allreduce_max``, ``allreduce_min``: global reductions of scalars or arrays.
* ``rank``, ``size``, ``is_root``.
* ``solve_tridiagonal(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=None, work=None,
  add_to=None)``: :func:`ibm_solver.ns.tridiagonal.solve_along_axis` on the local block, with the
  coefficients and ``lo``/``hi`` in *global* indexing along ``axis`` (length ``grid.shape[axis] + 2``);
  under MPI, lines split across ranks are solved by the partition method
  (:mod:`ibm_solver.ns.partitioned`), periodic lines over part of their rows by transposes.
  ``add_to``: the solution is added to this home-layout array (rows lo..hi, interior lines).
* ``gather_to_root(local)`` / ``scatter_from_root(global, local_out)``: whole halo-layout arrays.
* ``bcast(obj)``: the root's Python object on every rank.

:func:`on_root` runs a piece of work (file-system checks, a checkpoint read) on the root rank alone and
hands its result, or its CaseError, to every rank.

:func:`world_size` (from :mod:`ibm_solver.launcher`) reads the MPI world size from the launcher's
environment (no mpi4py import);
:func:`make_decomposition` picks :class:`SerialDecomposition` or :class:`MPIDecomposition` from it.

:class:`MPIDecomposition` is a 2D pencil decomposition; see docs/parallel.md.
"""
from __future__ import annotations

import logging

import numba
import numpy as np

from ..errors import CaseError
from ..launcher import world_rank, world_size  # noqa: F401  (part of this module's interface)
from .grid import Axis, Grid
from . import partitioned, tridiagonal

logger = logging.getLogger(__name__)


class SerialDecomposition:
    """One process owns the whole grid."""

    rank = 0
    size = 1
    is_root = True
    comm = None

    def __init__(self, grid: Grid):
        self.grid = grid
        self.local_grid = grid
        self.local_shape = grid.shape
        self.offsets = (0, 0, 0)
        self.touches_low = (True, True, True)
        self.touches_high = (True, True, True)
        self.periodic = tuple(ax.periodic for ax in grid.axes)

    def exchange_halos(self, *arrays: np.ndarray) -> None:
        for a in arrays:
            for axis, per in enumerate(self.periodic):
                if per:
                    _wrap(a, axis)

    def allreduce_sum(self, x):
        return x

    def allreduce_max(self, x):
        return x

    def allreduce_min(self, x):
        return x

    def barrier(self) -> None:
        return None

    def solve_tridiagonal(self, axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=None, work=None,
                          add_to=None):
        tridiagonal.solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=fixed, work=work,
                                     add_to=add_to)

    def solve_y_then_z(self, y, z, rhs, fixed=None, work=None, add_to=None):
        """The sweep along y, then along z (each (lower, diag, upper, lo, hi, periodic)), in one pass
        (:func:`tridiagonal.solve_along_axes12`); ``add_to`` receives the z sweep's solution."""
        tridiagonal.solve_along_axes12(y, z, rhs, fixed=fixed, work=work, add_to=add_to)

    def bcast(self, obj):
        return obj

    def gather_to_root(self, local: np.ndarray) -> np.ndarray:
        return local

    def scatter_from_root(self, global_array: np.ndarray, local_out: np.ndarray) -> None:
        local_out[...] = global_array


def _wrap(a: np.ndarray, axis: int) -> None:
    """Periodic ghost fill along one axis of a halo-layout array: ghost 0 <- index n, ghost n+1 <- index 1.
    Along the contiguous last axis of a C-contiguous float64 array the two ghost planes are filled in one
    numba pass over the rows (:func:`_wrap_last`); otherwise by numpy plane copies."""
    if axis == 2 and a.dtype == np.float64 and a.flags.c_contiguous:
        _wrap_last(a)
        return
    n = a.shape[axis] - 2
    src = [slice(None)] * 3
    dst = [slice(None)] * 3
    dst[axis], src[axis] = 0, n
    a[tuple(dst)] = a[tuple(src)]
    dst[axis], src[axis] = n + 1, 1
    a[tuple(dst)] = a[tuple(src)]


@numba.njit(parallel=True, cache=True)
def _wrap_last(a):
    """a[:, :, 0] = a[:, :, n] and a[:, :, n + 1] = a[:, :, 1] (n = a.shape[2] - 2), row by row."""
    n = a.shape[2] - 2
    for i in numba.prange(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j, 0] = a[i, j, n]
            a[i, j, n + 1] = a[i, j, 1]


# ============================================================================ MPI pencils

def split(n: int, parts: int, index: int) -> tuple[int, int]:
    """(start, count) of block ``index`` when n cells are split into ``parts`` near-equal blocks."""
    base, extra = divmod(n, parts)
    return index * base + min(index, extra), base + (1 if index < extra else 0)


def choose_dims(shape: tuple[int, int, int], size: int, dims=None) -> tuple[int, int]:
    """Process grid (p1, p2) for ``size`` ranks: p1 splits y (home) and x, p2 splits z (home) and y.

    Each block needs at least one cell in every pencil orientation, so p1 <= min(nx, ny) and
    p2 <= min(ny, nz).  Without ``dims`` the most balanced admissible factorization is chosen.
    """
    nx, ny, nz = shape
    lim1, lim2 = min(nx, ny), min(ny, nz)
    if dims is not None:
        p1, p2 = (int(d) for d in dims)
        if p1 * p2 != size or not (1 <= p1 <= lim1 and 1 <= p2 <= lim2):
            raise CaseError("parallel.dims", f"dims {tuple(dims)} must multiply to {size} ranks with "
                            f"1 <= p1 <= min(nx, ny) = {lim1} and 1 <= p2 <= min(ny, nz) = {lim2}")
        return p1, p2
    options = [(p1, size // p1) for p1 in range(1, size + 1)
               if size % p1 == 0 and p1 <= lim1 and size // p1 <= lim2]
    if not options:
        raise CaseError("parallel.ranks", f"{size} ranks cannot be split as p1 x p2 with p1 <= min(nx, ny) "
                        f"= {lim1} and p2 <= min(ny, nz) = {lim2} for grid {nx}x{ny}x{nz}; at most "
                        f"{lim1 * lim2} ranks (and a count that factors so)")
    return min(options, key=lambda d: (abs(d[0] - d[1]), -d[0]))


def local_axis(axis: Axis, start: int, count: int) -> Axis:
    """An Axis for cells start+1 .. start+count of ``axis`` (global array indices), whose halo
    entries are the global neighbours' values (the global ghosts at the domain ends)."""
    loc = Axis(axis.nodes[start:start + count + 1], periodic=axis.periodic)
    for name in ("faces", "centres", "cell_width", "face_spacing"):
        object.__setattr__(loc, name, getattr(axis, name)[start:start + count + 2].copy())
    return loc


_ERROR_COMM = None


def error_comm():
    """A duplicate of the world communicator used only when a rank stops with an error (the CLI's
    check whether every rank stopped, :func:`ibm_solver.cli.main`); None before the first
    :class:`MPIDecomposition` over the whole world."""
    return _ERROR_COMM


class MPIDecomposition:
    """2D pencil decomposition over ``comm`` with process grid (p1, p2) (``dims``).

    Orientations (which axis is whole on every rank): 0 = x-pencil (home: fields, kernels,
    boundary conditions), 1 = y-pencil, 2 = z-pencil.  x-pencil: y split by p1, z by p2;
    y-pencil: x by p1, z by p2; z-pencil: x by p1, y by p2.  Rank = c1 * p2 + c2.
    Transposes 0 <-> 1 run in ``row_comm`` (ranks of equal c2), 1 <-> 2 in ``col_comm`` (equal c1),
    with ``Alltoallw`` on subarray datatypes, directly on halo-layout or interior arrays.
    Face fields on a split non-periodic axis: the face between two blocks is index n_local of the
    lower block (owned there) and index 0 (a halo) of the upper block.
    """

    def __init__(self, grid: Grid, comm, dims=None):
        from mpi4py import MPI
        global _ERROR_COMM
        self._mpi = MPI
        self.grid = grid
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        if _ERROR_COMM is None and self.size == MPI.COMM_WORLD.Get_size() > 1:
            _ERROR_COMM = comm.Dup()   # before anything can raise: see error_comm()
        self.is_root = self.rank == 0
        self.dims = choose_dims(grid.shape, self.size, dims)
        p1, p2 = self.dims
        self.coords = (self.rank // p2, self.rank % p2)
        c1, c2 = self.coords
        self.row_comm = comm.Split(color=c2, key=c1)   # varies c1: size p1, rank c1
        self.col_comm = comm.Split(color=c1, key=c2)   # varies c2: size p2, rank c2
        self.periodic = tuple(ax.periodic for ax in grid.axes)
        ranges = self.pencil_ranges(0)
        self.offsets = tuple(r[0] for r in ranges)
        self.local_shape = tuple(r[1] for r in ranges)
        self.local_grid = Grid(*(local_axis(ax, st, n) for ax, (st, n) in zip(grid.axes, ranges)))
        self.touches_low = (True, c1 == 0, c2 == 0)
        self.touches_high = (True, c1 == p1 - 1, c2 == p2 - 1)
        self._types = {}
        self._buffers = {}
        self._partition_scratch = {}
        self._halo_types = self._make_halo_types()
        logger.debug("rank %d: dims %s, coords %s, block %s at %s", self.rank, self.dims, self.coords,
                     self.local_shape, self.offsets)

    # ------------------------------------------------------------------ geometry
    def pencil_ranges(self, orientation: int, coords=None) -> list[tuple[int, int]]:
        """(start, count) per axis of the block of ``coords`` (default: this rank) in ``orientation``."""
        c1, c2 = self.coords if coords is None else coords
        p1, p2 = self.dims
        nx, ny, nz = self.grid.shape
        if orientation == 0:
            return [(0, nx), split(ny, p1, c1), split(nz, p2, c2)]
        if orientation == 1:
            return [split(nx, p1, c1), (0, ny), split(nz, p2, c2)]
        if orientation == 2:
            return [split(nx, p1, c1), split(ny, p2, c2), (0, nz)]
        raise ValueError(f"orientation must be 0, 1 or 2, not {orientation}")

    def pencil_shape(self, orientation: int) -> tuple[int, int, int]:
        return tuple(n for _, n in self.pencil_ranges(orientation))

    # ------------------------------------------------------------------ reductions
    def _reduce(self, x, op):
        if isinstance(x, np.ndarray):
            out = np.empty_like(x)
            self.comm.Allreduce(np.ascontiguousarray(x), out, op=op)
            return out
        return self.comm.allreduce(x, op=op)

    def allreduce_sum(self, x):
        return self._reduce(x, self._mpi.SUM)

    def allreduce_max(self, x):
        return self._reduce(x, self._mpi.MAX)

    def allreduce_min(self, x):
        return self._reduce(x, self._mpi.MIN)

    def barrier(self) -> None:
        self.comm.Barrier()

    # ------------------------------------------------------------------ halo exchange
    def _make_halo_types(self):
        shape = tuple(n + 2 for n in self.local_shape)
        types = {}
        for axis in (1, 2):
            n = self.local_shape[axis]
            for index in (0, 1, n, n + 1):
                sub = list(shape)
                sub[axis] = 1
                start = [0, 0, 0]
                start[axis] = index
                types[axis, index] = self._mpi.DOUBLE.Create_subarray(shape, sub, start).Commit()
        return types

    def exchange_halos(self, *arrays: np.ndarray) -> None:
        """Fill ghost layers from the neighbours (periodic wrap included), axis by axis 0, 1, 2 over
        whole planes, so edges and corners match the serial wrap.  Along a split axis every array's two
        ghost planes are received and its two edge planes sent at once (non-blocking, one wait per axis)."""
        shape = tuple(n + 2 for n in self.local_shape)
        for a in arrays:
            if a.shape != shape or a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError(f"halo exchange needs C-contiguous float64 arrays of shape {shape}")
            if self.periodic[0]:
                _wrap(a, 0)
        for axis, comm in ((1, self.row_comm), (2, self.col_comm)):
            parts, me = comm.Get_size(), comm.Get_rank()
            if parts == 1:
                if self.periodic[axis]:
                    for a in arrays:
                        _wrap(a, axis)
                continue
            null = self._mpi.PROC_NULL
            up = (me + 1) % parts if (me + 1 < parts or self.periodic[axis]) else null
            down = (me - 1) % parts if (me > 0 or self.periodic[axis]) else null
            n = self.local_shape[axis]
            t = self._halo_types
            # tag 2k: array k's plane n going up into ghost 0 above; 2k + 1: its plane 1 going down
            requests = [comm.Irecv([a, 1, t[axis, 0]], source=down, tag=2 * k) for k, a in enumerate(arrays)]
            requests += [comm.Irecv([a, 1, t[axis, n + 1]], source=up, tag=2 * k + 1) for k, a in enumerate(arrays)]
            requests += [comm.Isend([a, 1, t[axis, n]], dest=up, tag=2 * k) for k, a in enumerate(arrays)]
            requests += [comm.Isend([a, 1, t[axis, 1]], dest=down, tag=2 * k + 1) for k, a in enumerate(arrays)]
            self._mpi.Request.Waitall(requests)

    # ------------------------------------------------------------------ transposes
    def _transpose_types(self, src: int, dst: int, halo: bool, dtype):
        key = (src, dst, halo, np.dtype(dtype).str)
        if key in self._types:
            return self._types[key]
        mpi_type = self._mpi.DOUBLE if np.dtype(dtype) == np.float64 else self._mpi.UNSIGNED_CHAR
        comm = self.row_comm if {src, dst} == {0, 1} else self.col_comm
        h = 1 if halo else 0
        mine_src, mine_dst = self.pencil_ranges(src), self.pencil_ranges(dst)
        send, recv = [], []
        for peer in range(comm.Get_size()):
            coords = (peer, self.coords[1]) if comm is self.row_comm else (self.coords[0], peer)
            peer_src, peer_dst = self.pencil_ranges(src, coords), self.pencil_ranges(dst, coords)
            for mine, other, out in ((mine_src, peer_dst, send), (mine_dst, peer_src, recv)):
                starts, subs = [], []
                for (m0, mn), (o0, on) in zip(mine, other):
                    lo, hi = max(m0, o0), min(m0 + mn, o0 + on)
                    starts.append(lo - m0 + h)
                    subs.append(hi - lo)
                sizes = [mn + 2 * h for _, mn in mine]
                out.append(mpi_type.Create_subarray(sizes, subs, starts).Commit())
        ones, zeros = [1] * len(send), [0] * len(send)
        self._types[key] = (comm, ones, zeros, send, recv)
        return self._types[key]

    def transpose(self, source: np.ndarray, source_orientation: int, target: np.ndarray,
                  target_orientation: int, halo: bool = False) -> None:
        """Copy the interior of ``source`` (a block in ``source_orientation``) into ``target`` (the
        same global cells regrouped in ``target_orientation``).  Adjacent orientations only
        (0 <-> 1, 1 <-> 2).  ``halo``: both arrays have the halo layout (halos are not touched);
        otherwise both are interior arrays.  float64 or uint8."""
        if abs(source_orientation - target_orientation) != 1:
            raise ValueError("transpose between adjacent orientations (0 <-> 1, 1 <-> 2) only")
        h = 2 if halo else 0
        for arr, o in ((source, source_orientation), (target, target_orientation)):
            want = tuple(n + h for n in self.pencil_shape(o))
            if arr.shape != want or not arr.flags.c_contiguous:
                raise ValueError(f"orientation {o} array must be C-contiguous with shape {want}")
        if source.dtype != target.dtype or source.dtype not in (np.float64, np.uint8):
            raise ValueError("transpose needs two float64 or two uint8 arrays")
        comm, ones, zeros, send, recv = self._transpose_types(source_orientation, target_orientation,
                                                              halo, source.dtype)
        comm.Alltoallw([source, ones, zeros, send], [target, ones, zeros, recv])

    def _buffer(self, name: str, orientation: int, dtype=np.float64, halo: bool = True) -> np.ndarray:
        key = (name, orientation, np.dtype(dtype).str, halo)
        if key not in self._buffers:
            h = 2 if halo else 0
            self._buffers[key] = np.zeros(tuple(n + h for n in self.pencil_shape(orientation)), dtype=dtype)
        return self._buffers[key]

    # ------------------------------------------------------------------ tridiagonal sweeps
    def _solve_split(self, axis, lower, diag, upper, rhs, lo, hi, periodic, fixed, work, add_to, then_z=None):
        """Lines along the split ``axis`` (1 or 2) by the partition method
        (:func:`partitioned.solve_split_lines`; coefficients and lo/hi in global indexing)."""
        offset, n = self.offsets[axis], self.local_shape[axis]
        rows = slice(offset, offset + n + 2)
        first, last = max(lo - offset, 1), min(hi - offset, n)
        partitioned.solve_split_lines(self.row_comm if axis == 1 else self.col_comm, axis, lower[rows],
                                      diag[rows], upper[rows], rhs, first, last,
                                      periodic or first + offset > lo, periodic or last + offset < hi,
                                      periodic, fixed, work, add_to, self._partition_scratch, then_z)

    def solve_y_then_z(self, y, z, rhs, fixed=None, work=None, add_to=None):
        """The sweep along y, then along z (each (lower, diag, upper, lo, hi, periodic), global indexing),
        as :meth:`solve_tridiagonal` twice (``add_to`` with the z sweep).  Where the block holds z whole and
        its y lines are split by the partition method, each x-slab is solved along z right after its y
        rows are combined, in the same pass; with both whole, as the serial fused sweep."""
        z_whole = self.local_shape[2] == self.grid.shape[2]
        if z_whole and self.local_shape[1] == self.grid.shape[1]:
            tridiagonal.solve_along_axes12(y, z, rhs, fixed=fixed, work=work, add_to=add_to)
            return
        lower, diag, upper, lo, hi, periodic = y
        if z_whole and work is not None and (not periodic or (lo, hi) == (1, self.grid.shape[1])):
            plan = tridiagonal.z_sweep_plan(z, rhs, fixed, add_to)
            self._solve_split(1, lower, diag, upper, rhs, lo, hi, periodic, fixed, work, None, plan)
            return
        self.solve_tridiagonal(1, lower, diag, upper, rhs, lo, hi, periodic, fixed=fixed, work=work)
        self.solve_tridiagonal(2, *z[:3], rhs, *z[3:], fixed=fixed, work=work, add_to=add_to)

    def solve_tridiagonal(self, axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=None, work=None,
                          add_to=None):
        """Lines along ``axis`` of the home-layout halo array ``rhs``; coefficients and lo/hi in
        global indexing.  Axis 0 (and an axis whose process-grid dimension is 1) is solved in place.
        Lines split across ranks (axis 1 over ``row_comm``, axis 2 over ``col_comm``) are solved in
        place by the partition method (:func:`partitioned.solve_split_lines`: two ``Alltoallv`` of
        8 values per line), except periodic lines over part of their rows (lo..hi not 1..n), which are
        solved in y- / z-pencils (transposed there and back; 2 and 4 transposes, plus as many for
        ``fixed``).  ``add_to``: a home-layout array the solution is added to, on the rows lo..hi of
        this block and its interior lines (as ``solve_along_axis`` does in serial); ``rhs`` then holds
        the solution there too."""
        if self.local_shape[axis] == self.grid.shape[axis]:   # x, or an axis split in one part: local lines
            tridiagonal.solve_along_axis(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed=fixed, work=work,
                                         add_to=add_to)
            return
        if not periodic or (lo, hi) == (1, self.grid.shape[axis]):
            self._solve_split(axis, lower, diag, upper, rhs, lo, hi, periodic, fixed, work, add_to)
            return
        chain = [0, 1] if axis == 1 else [0, 1, 2]
        values = [rhs] + [self._buffer("tridiagonal", o) for o in chain[1:]]
        masks = None
        if fixed is not None:
            fixed = fixed.view(np.uint8) if fixed.dtype == np.bool_ else fixed
            masks = [np.ascontiguousarray(fixed)] + [self._buffer("mask", o, np.uint8) for o in chain[1:]]
        for s in range(len(chain) - 1):
            self.transpose(values[s], chain[s], values[s + 1], chain[s + 1], halo=True)
            if masks is not None:
                self.transpose(masks[s], chain[s], masks[s + 1], chain[s + 1], halo=True)
        target = chain[-1]
        key = ("work", target)
        if key not in self._buffers:
            self._buffers[key] = tridiagonal.allocate_work(values[-1].shape)
        tridiagonal.solve_along_axis(axis, lower, diag, upper, values[-1], lo, hi, periodic,
                                     fixed=None if masks is None else masks[-1], work=self._buffers[key])
        for s in range(len(chain) - 1, 0, -1):
            self.transpose(values[s], chain[s], values[s - 1], chain[s - 1], halo=True)
        if add_to is not None:
            if add_to.shape != rhs.shape or add_to is rhs:
                raise ValueError("add_to must be an array of rhs's shape, distinct from rhs")
            offset, n = self.offsets[axis], self.local_shape[axis]
            first, last = max(lo - offset, 1), min(hi - offset, n)
            if first <= last:
                box = [slice(1, m + 1) for m in self.local_shape]
                box[axis] = slice(first, last + 1)
                box = tuple(box)
                add_to[box] += rhs[box]

    def bcast(self, obj):
        """The root's ``obj`` on every rank."""
        return self.comm.bcast(obj, root=0)

    # ------------------------------------------------------------------ whole arrays (I/O)
    def _block_slices(self, coords):
        """Global halo-layout slices of a home block, with the domain-face halos it owns."""
        p1, p2 = self.dims
        ranges = self.pencil_ranges(0, coords)
        low = (True, coords[0] == 0, coords[1] == 0)
        high = (True, coords[0] == p1 - 1, coords[1] == p2 - 1)
        glob, loc = [], []
        for (st, n), lw, hg in zip(ranges, low, high):
            a, b = (0 if lw else 1), (n + 2 if hg else n + 1)
            glob.append(slice(st + a, st + b))
            loc.append(slice(a, b))
        return tuple(glob), tuple(loc)

    def gather_to_root(self, local: np.ndarray) -> np.ndarray | None:
        """The global halo-layout array on the root (None elsewhere): interiors plus the halo layers on
        domain faces (face fields keep their boundary faces)."""
        _, loc = self._block_slices(self.coords)
        pieces = self.comm.gather(np.ascontiguousarray(local[loc]), root=0)
        if not self.is_root:
            return None
        out = np.zeros(self.grid.array_shape, dtype=local.dtype)
        p1, p2 = self.dims
        for r, piece in enumerate(pieces):
            glob, _ = self._block_slices((r // p2, r % p2))
            out[glob] = piece
        return out

    def scatter_from_root(self, global_array: np.ndarray | None, local_out: np.ndarray) -> None:
        """Every rank's block of the root's global array, halos included."""
        if self.is_root:
            p1, p2 = self.dims
            blocks = []
            for r in range(self.size):
                ranges = self.pencil_ranges(0, (r // p2, r % p2))
                blocks.append(np.ascontiguousarray(
                    global_array[tuple(slice(st, st + n + 2) for st, n in ranges)]))
        else:
            blocks = None
        local_out[...] = self.comm.scatter(blocks, root=0)


# ============================================================================ choosing one

def on_root(decomposition, work):
    """``work()`` run on the root rank only; its result is returned on every rank, and a CaseError it
    raises is raised on every rank, so that a refusal stops them all.  (The error crosses ranks as a
    ``(key, message)`` tuple: CaseError does not pickle.)"""
    result = error = None
    if decomposition.is_root:
        try:
            result = work()
        except CaseError as e:
            error = (e.key, e.message)
    if decomposition.size > 1:
        result, error = decomposition.bcast((result, error))
    if error is not None:
        raise CaseError(*error)
    return result


def make_decomposition(grid: Grid, dims=None, comm=None):
    """``MPIDecomposition`` over ``comm`` (default: the world) when more than one rank runs, else
    ``SerialDecomposition``.  ``dims``: optional process grid (p1, p2) (CaseError ``parallel.dims``
    if it does not fit); too many ranks for the grid: CaseError ``parallel.ranks``."""
    if comm is None and world_size() == 1:
        if dims is not None and tuple(int(d) for d in dims) != (1, 1):
            raise CaseError("parallel.dims", f"dims {tuple(dims)} need {int(dims[0]) * int(dims[1])} ranks; "
                            "this run has 1 (start it with mpiexec -n P)")
        return SerialDecomposition(grid)
    if comm is None:
        from mpi4py import MPI
        comm = MPI.COMM_WORLD
    if comm.Get_size() == 1 and (dims is None or tuple(int(d) for d in dims) == (1, 1)):
        return SerialDecomposition(grid)
    return MPIDecomposition(grid, comm, dims)
