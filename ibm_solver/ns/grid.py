"""Staggered (MAC) stretched Cartesian grid.

Index convention (used by every kernel in the package; see docs/architecture.md):

* Each axis has ``n`` cells and one halo layer on each side (``HALO = 1``), so every field array
  has shape ``(nx + 2, ny + 2, nz + 2)`` in C order: the z index is contiguous.
* Interior cells have array indices ``1 .. n``.  Cell ``i`` spans faces ``f[i-1] .. f[i]``.
* A face-centred component on this axis (u on x) stored at array index ``i`` lives on face ``f[i]``,
  the *upper* face of cell ``i``.  Index 0 is the lower domain face, index ``n`` the upper one,
  and index ``n + 1`` a ghost face beyond it.
* Pressure, the mass source q and the Poisson potential live at cell centres ``c[i]``.

All lengths are non-dimensional (case units).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

HALO = 1


@dataclass(frozen=True)
class Axis:
    """One grid axis: node (face) coordinates and derived spacings, halos included.

    Attributes (all float64, length ``n + 2`` unless stated):
      faces        f[i], face coordinate of array index i (f[0] lower boundary, f[n] upper);
                   f[n+1] is a ghost face one cell-width beyond the upper boundary.
      centres      c[i] = (f[i-1] + f[i]) / 2 for i >= 1; c[0] is the ghost centre mirrored about f[0].
      cell_width   dc[i] = f[i] - f[i-1], the width of cell i (ghosts mirror the boundary cell).
      face_spacing df[i] = c[i+1] - c[i], the distance between the centres on either side of face i.
      periodic     the axis wraps: face 0 and face n coincide.
    """

    nodes: np.ndarray  # the n + 1 interior face coordinates, strictly increasing
    periodic: bool = False
    faces: np.ndarray = field(init=False, repr=False)
    centres: np.ndarray = field(init=False, repr=False)
    cell_width: np.ndarray = field(init=False, repr=False)
    face_spacing: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        x = np.ascontiguousarray(self.nodes, dtype=np.float64)
        if x.ndim != 1 or x.size < 2:
            raise ValueError("an axis needs at least two nodes")
        if not np.all(np.diff(x) > 0):
            raise ValueError("axis nodes must be strictly increasing")
        n = x.size - 1
        dc = np.empty(n + 2)
        dc[1:n + 1] = np.diff(x)
        if self.periodic:
            dc[0], dc[n + 1] = dc[n], dc[1]
        else:
            dc[0], dc[n + 1] = dc[1], dc[n]
        f = np.empty(n + 2)
        f[0:n + 1] = x
        f[n + 1] = x[n] + dc[n + 1]
        c = np.empty(n + 2)
        c[1:] = f[1:] - 0.5 * dc[1:]
        c[0] = f[0] - 0.5 * dc[0]
        df = np.empty(n + 2)
        df[:-1] = np.diff(c)
        df[n + 1] = df[n] if not self.periodic else df[1]
        object.__setattr__(self, "nodes", x)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "cell_width", dc)
        object.__setattr__(self, "face_spacing", df)

    @property
    def n(self) -> int:
        """Number of interior cells."""
        return self.nodes.size - 1

    @property
    def length(self) -> float:
        return float(self.nodes[-1] - self.nodes[0])

    @property
    def min_spacing(self) -> float:
        return float(np.min(np.diff(self.nodes)))

    @property
    def max_stretch_ratio(self) -> float:
        """Largest ratio between neighbouring cell widths (>= 1)."""
        d = np.diff(self.nodes)
        if d.size < 2:
            return 1.0
        r = d[1:] / d[:-1]
        return float(np.max(np.maximum(r, 1.0 / r)))


def uniform_nodes(lo: float, hi: float, n: int) -> np.ndarray:
    """n + 1 equally spaced nodes from lo to hi."""
    return np.linspace(lo, hi, n + 1)


def _geometric_widths(first: float, length: float, ratio: float) -> np.ndarray:
    """Cell widths growing geometrically from about ``first * ratio`` that exactly fill ``length``.

    The number of cells m is the one for which the nominal ratio fills the length most closely;
    the ratio is then adjusted (by bisection) so that sum_{k=1..m} first * r^k == length exactly.
    """
    if length <= 0.0:
        return np.empty(0)
    if ratio == 1.0:
        m = max(1, round(length / first))
        return np.full(m, length / m)
    # nominal count: first * r (r^m - 1) / (r - 1) = length
    m_real = math.log(1.0 + length * (ratio - 1.0) / (first * ratio)) / math.log(ratio)
    m = max(1, int(round(m_real)))

    def filled(r):
        return first * sum(r ** k for k in range(1, m + 1))

    lo, hi = 1.0 + 1e-12, 4.0
    if filled(lo) > length:  # even uniform cells overfill: use uniform widths
        return np.full(m, length / m)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if filled(mid) > length:
            hi = mid
        else:
            lo = mid
    r = 0.5 * (lo + hi)
    w = first * r ** np.arange(1, m + 1)
    w *= length / w.sum()
    return w


def stretched_nodes(domain: tuple[float, float], fine: tuple[float, float], delta: float,
                    ratio: float = 1.06) -> np.ndarray:
    """Nodes of a uniform fine box ``fine`` with spacing ``delta`` and geometric stretching
    (cell-to-cell ratio close to ``ratio``) out to the domain edges, as in the paper's grids.

    The fine box is first widened to a whole number of cells of exactly ``delta``.
    """
    lo, hi = float(domain[0]), float(domain[1])
    a, b = float(fine[0]), float(fine[1])
    if not (lo <= a < b <= hi):
        raise ValueError(f"fine box [{a}, {b}] must lie inside the domain [{lo}, {hi}]")
    nfine = int(math.ceil((b - a) / delta - 1e-9))
    b = a + nfine * delta
    if b > hi + 1e-12:
        b = hi
        nfine = int(round((b - a) / delta))
    core = a + delta * np.arange(nfine + 1)
    core[-1] = b
    left = _geometric_widths(delta, a - lo, ratio)
    right = _geometric_widths(delta, hi - b, ratio)
    left_nodes = a - np.cumsum(left)[::-1]
    right_nodes = b + np.cumsum(right)
    nodes = np.concatenate([left_nodes, core, right_nodes])
    nodes[0], nodes[-1] = lo, hi
    return nodes


@dataclass(frozen=True)
class Grid:
    """A 3D staggered grid: three axes.  A 2D problem uses one periodic cell in z."""

    x: Axis
    y: Axis
    z: Axis

    @property
    def axes(self) -> tuple[Axis, Axis, Axis]:
        return (self.x, self.y, self.z)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Interior cell counts (nx, ny, nz)."""
        return (self.x.n, self.y.n, self.z.n)

    @property
    def array_shape(self) -> tuple[int, int, int]:
        """Shape of every field array, halos included."""
        return (self.x.n + 2 * HALO, self.y.n + 2 * HALO, self.z.n + 2 * HALO)

    @property
    def cells(self) -> int:
        nx, ny, nz = self.shape
        return nx * ny * nz

    @property
    def is_2d(self) -> bool:
        return self.z.n == 1 and self.z.periodic

    def cell_volumes(self) -> np.ndarray:
        """Interior cell volumes, shape (nx, ny, nz)."""
        return (self.x.cell_width[1:-1, None, None] * self.y.cell_width[None, 1:-1, None]
                * self.z.cell_width[None, None, 1:-1])

    def min_spacing(self) -> float:
        return min(ax.min_spacing for ax in self.axes if not (ax.n == 1 and ax.periodic))
