"""The 1D operators of the pressure-Poisson solver and their eigen-transforms.

Along one axis the Poisson operator is the tridiagonal ``A`` of :func:`axis_operator` (units
1/length^2, on the axis's n cells).  With ``D = diag(dc)`` (cell widths) ``S = D^1/2 A D^-1/2`` is
symmetric, so ``A = M diag(lam) W`` with ``W = Q^T D^1/2``, ``M = D^-1/2 Q = W^-1`` and ``Q`` the
orthonormal eigenvectors of ``S`` (Lynch, Rice & Thomas 1964).  The solver applies ``W`` (forward,
cell values to mode amplitudes) and ``M`` (backward) along the leading axis of a 2D (n, m) operand
(:meth:`left`) or along the middle axis of a 3D (s, n, m) one (:meth:`stacked`).

Two kinds of transform, the same mode amplitudes up to round-off:

* :class:`DenseTransform`: ``W`` and ``M`` as dense (n, n) matrices: 2 n flops per value.
* :class:`MirrorTransform`, for an axis whose spacing is symmetric about its centre (the operator
  commutes with the reflection i -> n-1-i): every eigenvector is even or odd, so ``W`` acts on the
  sums ``x_i + x_{n-1-i}`` (even modes) and the differences ``x_i - x_{n-1-i}`` (odd modes) with two
  matrices of half the size, and ``M`` the other way round: n flops per value plus one fold.  The
  even and odd blocks are the eigendecompositions of the folded tridiagonal operators.

Both list the modes with the exact null mode first (``lam[0] = 0``, the constant eigenvector); a
mirror transform lists the even modes, then the odd ones.
"""
from __future__ import annotations

import numba as nb
import numpy as np
import scipy.linalg

from .grid import Axis

#: relative difference of a mirrored operator row from its row up to which an axis counts as symmetric
MIRROR_TOLERANCE = 1e-13
#: columns of a :meth:`left` product folded at a time (the folded block stays in cache)
FOLD_COLUMNS = 1024
#: slabs of a :meth:`stacked` product folded at a time
FOLD_SLABS = 8


def axis_operator(axis: Axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of the 1D operator on the axis's n cells (0-based: cell i is array index i+1).

    Returns (lower, diag, upper), float64 length n, units 1/length^2:
    ``(A phi)_i = lower_i phi_{i-1} + diag_i phi_i + upper_i phi_{i+1}``; on a Neumann axis
    ``lower_0 = upper_{n-1} = 0``; on a periodic axis the ends couple by wrap-around.
    """
    n = axis.n
    dc = axis.cell_width[1:n + 1]
    lower = 1.0 / (dc * axis.face_spacing[0:n])
    upper = 1.0 / (dc * axis.face_spacing[1:n + 1])
    if not axis.periodic:
        lower[0] = 0.0
        upper[n - 1] = 0.0
    diag = -(lower + upper)
    return lower, diag, upper


def _symmetric_rows(axis: Axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(diag, off, root) of ``S = D^1/2 A D^-1/2``: diag (n,), off (n-1,) between cells i and i+1,
    root = sqrt(dc) (n,)."""
    n = axis.n
    _, diag, upper = axis_operator(axis)
    root = np.sqrt(axis.cell_width[1:n + 1])
    return diag, upper[:n - 1] * root[:n - 1] / root[1:], root


def _null_mode_first(lam: np.ndarray, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the eigenvalues and eigenvectors (columns) with the one nearest zero first and set to
    exactly 0; the caller writes the exact null vector into column 0."""
    null = int(np.argmin(np.abs(lam)))
    order = np.concatenate(([null], np.delete(np.arange(len(lam)), null)))
    lam, vectors = lam[order].copy(), vectors[:, order].copy()
    lam[0] = 0.0
    return lam, vectors


def axis_eigendecomposition(axis: Axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonalize the 1D operator: ``A = M diag(lam) W`` with ``W = M^-1``.

    Returns (lam, forward, backward): lam (n,) eigenvalues <= 0 with the exact null mode
    ``lam[0] = 0`` (constant eigenvector); forward W (n, n), ``phi_hat = W phi``;
    backward M (n, n), ``phi = M phi_hat``.
    """
    n = axis.n
    diag, off, root = _symmetric_rows(axis)
    if n == 1:
        lam, q = np.zeros(1), np.ones((1, 1))
    elif not axis.periodic:
        lam, q = scipy.linalg.eigh_tridiagonal(diag, off)
    else:
        upper_end = axis_operator(axis)[2][n - 1]
        s = np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)
        corner = upper_end * root[n - 1] / root[0]   # couples cell n-1 to cell 0
        s[n - 1, 0] += corner
        s[0, n - 1] += corner
        lam, q = scipy.linalg.eigh(s)
    lam, q = _null_mode_first(lam, q)
    q[:, 0] = root / np.linalg.norm(root)
    forward = np.ascontiguousarray(q.T * root[None, :])
    backward = np.ascontiguousarray(q / root[:, None])
    return lam, forward, backward


def axis_pseudo_inverse(axis: Axis) -> np.ndarray:
    """(n, n) pseudo-inverse of the 1D operator in the dc-weighted inner product: maps any r to
    the solution of ``A x = r - mean_dc(r)`` with ``sum(dc x) = 0``."""
    lam, forward, backward = axis_eigendecomposition(axis)
    inv = np.zeros_like(lam)
    inv[1:] = 1.0 / lam[1:]
    return np.ascontiguousarray(backward @ (inv[:, None] * forward))


def is_mirror_symmetric(axis: Axis) -> bool:
    """Whether the axis's operator commutes with the reflection i -> n-1-i (a non-periodic axis of at
    least 4 cells whose rows of S mirror each other to MIRROR_TOLERANCE)."""
    if axis.periodic or axis.n < 4:
        return False
    diag, off, _ = _symmetric_rows(axis)
    return bool(np.all(np.abs(diag - diag[::-1]) <= MIRROR_TOLERANCE * np.abs(diag))
                and np.all(np.abs(off - off[::-1]) <= MIRROR_TOLERANCE * np.abs(off)))


# The folds of a mirror transform: numba kernels without the GIL (they run in the products' threads).
# Along the last axis the mirrored index runs backwards through memory, which numpy's strided loops
# handle several times slower; it is unsigned here, so that no negative-index wrap-around is emitted.

@nb.njit(nogil=True, cache=True)
def _fold_middle(x, even, odd):
    """Fold of (s, n, m) blocks along the middle axis (:meth:`MirrorTransform._fold`)."""
    s, n, m = x.shape
    h = n // 2
    for a in range(s):
        for i in range(h):
            r = n - 1 - i
            for c in range(m):
                low, high = x[a, i, c], x[a, r, c]
                even[a, i, c] = low + high
                odd[a, i, c] = low - high
        if n % 2:
            for c in range(m):
                even[a, h, c] = x[a, h, c]


@nb.njit(nogil=True, cache=True)
def _unfold_middle(even, odd, out):
    """Unfold into (s, n, m) blocks along the middle axis (:meth:`MirrorTransform._unfold`)."""
    s, n, m = out.shape
    h = n // 2
    for a in range(s):
        for i in range(h):
            r = n - 1 - i
            for c in range(m):
                e, o = even[a, i, c], odd[a, i, c]
                out[a, i, c] = e + o
                out[a, r, c] = e - o
        if n % 2:
            for c in range(m):
                out[a, h, c] = even[a, h, c]


@nb.njit(nogil=True, cache=True)
def _fold_last(x, even, odd):
    """Fold of (rows, n) blocks along the last axis (:meth:`MirrorTransform._fold`)."""
    rows, n = x.shape
    h = n // 2
    top = np.uint64(n - 1)
    for a in range(rows):
        for i in range(np.uint64(h)):
            low, high = x[a, i], x[a, top - i]
            even[a, i] = low + high
            odd[a, i] = low - high
        if n % 2:
            even[a, h] = x[a, h]


@nb.njit(nogil=True, cache=True)
def _unfold_last(even, odd, out):
    """Unfold into (rows, n) blocks along the last axis (:meth:`MirrorTransform._unfold`)."""
    rows, n = out.shape
    h = n // 2
    top = np.uint64(n - 1)
    for a in range(rows):
        for i in range(np.uint64(h)):
            e, o = even[a, i], odd[a, i]
            out[a, i] = e + o
            out[a, top - i] = e - o
        if n % 2:
            out[a, h] = even[a, h]


class DenseTransform:
    """``W`` and ``M`` of one axis as dense matrices.  lam (n,): the eigenvalues in mode order."""

    kind = "dense"

    def __init__(self, axis: Axis):
        self.lam, self._forward, self._backward = axis_eigendecomposition(axis)
        self.n = axis.n

    def left(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out (n, m) = W x or M x for x (n, m) (any column slice; ``slot`` is unused)."""
        np.matmul(self._backward if backward else self._forward, x, out=out)

    def stacked(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out[i] (n, m) = W x[i] or M x[i] for x (s, n, m)."""
        np.matmul(self._backward if backward else self._forward, x, out=out)

    def right(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out (m, n) = x W^T or x M^T for x (m, n): every row transformed (any row slice)."""
        np.matmul(x, (self._backward if backward else self._forward).T, out=out)


class MirrorTransform:
    """``W`` and ``M`` of a mirror-symmetric axis (:func:`is_mirror_symmetric`) as even and odd blocks.

    With h = n // 2 and ne = n - h even modes: forward ``hat[:ne] = F_e s``, ``hat[ne:] = F_o d`` with
    ``s_i = x_i + x_{n-1-i}``, ``d_i = x_i - x_{n-1-i}`` (i < h) and, for odd n, ``s_h = x_h``;
    backward ``a = B_e hat[:ne]``, ``b = B_o hat[ne:]``, ``x_i = a_i + b_i``, ``x_{n-1-i} = a_i - b_i``,
    ``x_h = a_h``.  The folded operands live in per-slot scratch blocks of FOLD_COLUMNS columns or
    FOLD_SLABS slabs (allocated at the first product of each shape).
    """

    kind = "mirror"

    def __init__(self, axis: Axis):
        if not is_mirror_symmetric(axis):
            raise ValueError("MirrorTransform needs a mirror-symmetric axis")
        n = self.n = axis.n
        h = self.h = n // 2
        ne = self.ne = n - h
        diag, off, root = _symmetric_rows(axis)
        diag = 0.5 * (diag + diag[::-1])
        off = 0.5 * (off + off[::-1])
        # the folded operators: even basis (e_i + e_{n-1-i}) / sqrt 2 (and e_h), odd (e_i - e_{n-1-i}) / sqrt 2
        if n % 2 == 0:
            even_diag = diag[:h].copy()
            even_diag[h - 1] += off[h - 1]
            odd_diag = diag[:h].copy()
            odd_diag[h - 1] -= off[h - 1]
            even_off, odd_off = off[:h - 1], off[:h - 1]
        else:
            even_diag = diag[:h + 1]
            even_off = off[:h].copy()
            even_off[h - 1] *= np.sqrt(2.0)
            odd_diag, odd_off = diag[:h], off[:h - 1]
        lam_e, y_e = scipy.linalg.eigh_tridiagonal(even_diag, even_off)
        lam_o, y_o = scipy.linalg.eigh_tridiagonal(odd_diag, odd_off)
        lam_e, y_e = _null_mode_first(lam_e, y_e)
        # the constant eigenvector sqrt(dc) / |sqrt(dc)| in the even basis
        q0 = root / np.linalg.norm(root)
        y_e[:h, 0] = np.sqrt(2.0) * q0[:h]
        if n % 2:
            y_e[h, 0] = q0[h]
        self.lam = np.concatenate((lam_e, lam_o))
        # weights of the folded values: 1/sqrt 2 on the pairs, 1 on the middle cell
        w_e = np.full(ne, 1.0 / np.sqrt(2.0))
        if n % 2:
            w_e[h] = 1.0
        w_o = np.full(h, 1.0 / np.sqrt(2.0))
        self._forward_even = np.ascontiguousarray((y_e * (w_e * root[:ne])[:, None]).T)
        self._forward_odd = np.ascontiguousarray((y_o * (w_o * root[:h])[:, None]).T)
        self._backward_even = np.ascontiguousarray(y_e * (w_e / root[:ne])[:, None])
        self._backward_odd = np.ascontiguousarray(y_o * (w_o / root[:h])[:, None])
        self._scratch: dict = {}

    def _blocks(self, slot: int, shape_even: tuple, shape_odd: tuple):
        key = (slot, shape_even)
        if key not in self._scratch:
            self._scratch[key] = (np.empty(shape_even), np.empty(shape_odd))
        return self._scratch[key]

    @staticmethod
    def _fold(x, even, odd):
        """even[:, :h] = x_i + x_{n-1-i}, odd = x_i - x_{n-1-i} (and even[:, h] = x_h) along axis 1: the
        middle axis of (s, n, m) blocks, the last of (m, n) ones."""
        (_fold_middle if x.ndim == 3 else _fold_last)(x, even, odd)

    @staticmethod
    def _unfold(even, odd, out):
        """out_i = a_i + b_i, out_{n-1-i} = a_i - b_i (and out_h = a_h) from a = even, b = odd, along axis 1
        as in :meth:`_fold`."""
        (_unfold_middle if out.ndim == 3 else _unfold_last)(even, odd, out)

    def _blocked(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int, slabs: int,
                 columns: int) -> None:
        """out[i] = W x[i] or M x[i] for x, out (s, n, m), ``slabs`` slabs and ``columns`` columns at a time."""
        s_total, _, m = x.shape
        ne = self.ne
        even_buf, odd_buf = self._blocks(slot, (slabs, ne, columns), (slabs, self.h, columns))
        for s0 in range(0, s_total, slabs):
            s1 = min(s_total, s0 + slabs)
            for c0 in range(0, m, columns):
                c1 = min(m, c0 + columns)
                even, odd = even_buf[:s1 - s0, :, :c1 - c0], odd_buf[:s1 - s0, :, :c1 - c0]
                block_in, block_out = x[s0:s1, :, c0:c1], out[s0:s1, :, c0:c1]
                if backward:
                    np.matmul(self._backward_even, block_in[:, :ne], out=even)
                    np.matmul(self._backward_odd, block_in[:, ne:], out=odd)
                    self._unfold(even, odd, block_out)
                else:
                    self._fold(block_in, even, odd)
                    np.matmul(self._forward_even, even, out=block_out[:, :ne])
                    np.matmul(self._forward_odd, odd, out=block_out[:, ne:])

    def left(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out (n, m) = W x or M x for x (n, m), in blocks of FOLD_COLUMNS columns."""
        self._blocked(backward, x[None], out[None], slot, 1, min(x.shape[1], FOLD_COLUMNS))

    def stacked(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out[i] (n, m) = W x[i] or M x[i] for x (s, n, m), FOLD_SLABS slabs at a time."""
        self._blocked(backward, x, out, slot, min(x.shape[0], FOLD_SLABS), x.shape[2])

    def right(self, backward: bool, x: np.ndarray, out: np.ndarray, slot: int) -> None:
        """out (m, n) = x W^T or x M^T for x (m, n): every row transformed, FOLD_COLUMNS rows at a time
        (folded and unfolded along the rows' last axis)."""
        m = x.shape[0]
        h, ne = self.h, self.ne
        rows = min(m, FOLD_COLUMNS)
        even_buf, odd_buf = self._blocks(slot, (rows, ne), (rows, h))
        for r0 in range(0, m, rows):
            r1 = min(m, r0 + rows)
            even, odd = even_buf[:r1 - r0], odd_buf[:r1 - r0]
            block_in, block_out = x[r0:r1], out[r0:r1]
            if backward:
                np.matmul(block_in[:, :ne], self._backward_even.T, out=even)
                np.matmul(block_in[:, ne:], self._backward_odd.T, out=odd)
                self._unfold(even, odd, block_out)
            else:
                self._fold(block_in, even, odd)
                np.matmul(even, self._forward_even.T, out=block_out[:, :ne])
                np.matmul(odd, self._forward_odd.T, out=block_out[:, ne:])


def axis_transform(axis: Axis, mirror: bool = True) -> DenseTransform | MirrorTransform:
    """The axis's transform: a :class:`MirrorTransform` where the axis is mirror-symmetric (and
    ``mirror``), else a :class:`DenseTransform`."""
    if mirror and is_mirror_symmetric(axis):
        return MirrorTransform(axis)
    return DenseTransform(axis)
