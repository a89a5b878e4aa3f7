"""Body shapes: a level function in the body frame (negative inside, zero on the surface).

Every shape gives
  level(X, Y, Z)   numpy, vectorized: the level function at body-frame points (case length units).
                   Where the shape admits it this is the signed distance; for boxes and plates it
                   is the max-of-half-spaces function, whose zero set is the exact surface.
  bounds()         (lo, hi): body-frame bounding box, 3-vectors; +-inf on an axis the shape
                   does not end along (a 2D cylinder extruded in Z).
  volume()         exact volume (inf for an infinite extrusion).
  kind, params, table   the same level function as data for the numba kernel `level_at`.

A point is *inside* (a body point) when level <= 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable

import numba
import numpy as np

KIND_CYLINDER = 0   # params: radius, half_length (inf = infinite along Z)
KIND_SPHERE = 1     # params: radius
KIND_BOX = 2        # params: half sizes hx, hy, hz
KIND_PLATE = 3      # params: half_thickness, z_root, z_tip, table_dz; table rows (trailing edge, leading edge)
KIND_SHEET = 4      # as KIND_PLATE with half_thickness 0: a zero-thickness plate forced from both sides
KIND_MEMBRANE = 5   # as KIND_SHEET: a zero-thickness plate forced through a regularized delta function

_EMPTY_TABLE = np.zeros((2, 1))


@dataclass(frozen=True)
class Cylinder:
    """Circular cylinder of radius ``radius`` around the body Z axis, |Z| <= length/2.

    ``length=None`` means infinite in Z: the 2D circle of a 2D run (or a periodic span)."""

    radius: float
    length: float | None = None
    kind: int = field(default=KIND_CYLINDER, init=False)

    def level(self, X, Y, Z):
        r = np.hypot(X, Y) - self.radius
        if self.length is None:
            return r + 0.0 * Z
        return np.maximum(r, np.abs(Z) - 0.5 * self.length)

    def bounds(self):
        hz = math.inf if self.length is None else 0.5 * self.length
        r = self.radius
        return np.array([-r, -r, -hz]), np.array([r, r, hz])

    def volume(self):
        if self.length is None:
            return math.inf
        return math.pi * self.radius ** 2 * self.length

    @property
    def params(self):
        return np.array([self.radius, math.inf if self.length is None else 0.5 * self.length])

    table = _EMPTY_TABLE


@dataclass(frozen=True)
class Sphere:
    """Sphere of radius ``radius`` centred on the body origin."""

    radius: float
    kind: int = field(default=KIND_SPHERE, init=False)

    def level(self, X, Y, Z):
        return np.sqrt(X * X + Y * Y + Z * Z) - self.radius

    def bounds(self):
        r = self.radius
        return np.full(3, -r), np.full(3, r)

    def volume(self):
        return 4.0 / 3.0 * math.pi * self.radius ** 3

    @property
    def params(self):
        return np.array([self.radius])

    table = _EMPTY_TABLE


@dataclass(frozen=True)
class Box:
    """Rectangular box |X| <= hx, |Y| <= hy, |Z| <= hz (half sizes)."""

    half_size: tuple[float, float, float]
    kind: int = field(default=KIND_BOX, init=False)

    def level(self, X, Y, Z):
        hx, hy, hz = self.half_size
        return np.maximum(np.maximum(np.abs(X) - hx, np.abs(Y) - hy), np.abs(Z) - hz)

    def bounds(self):
        h = np.asarray(self.half_size, dtype=float)
        return -h, h.copy()

    def volume(self):
        hx, hy, hz = self.half_size
        return 8.0 * hx * hy * hz

    @property
    def params(self):
        return np.asarray(self.half_size, dtype=float)

    table = _EMPTY_TABLE


@dataclass(frozen=True)
class Plate:
    """Flat plate of finite thickness with any planform (e.g. a wing).

    Body frame: |X| <= thickness/2, z_root <= Z <= z_tip, d(Z) - c(Z) <= Y <= d(Z), with the chord
    ``chord(Z)`` and the leading-edge position ``leading_edge(Z)`` vectorized callables.
    For the numba kernels the planform is tabulated on ``n_table`` equally spaced Z stations and
    interpolated linearly (``table``: row 0 trailing edge d - c, row 1 leading edge d).
    """

    thickness: float
    z_root: float
    z_tip: float
    chord: Callable[[np.ndarray], np.ndarray]
    leading_edge: Callable[[np.ndarray], np.ndarray]
    n_table: int = 2049
    kind: int = field(default=KIND_PLATE, init=False)
    table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        thick_ok = self.thickness == 0 if self.kind in (KIND_SHEET, KIND_MEMBRANE) else self.thickness > 0
        if not (thick_ok and self.z_tip > self.z_root):
            raise ValueError("a plate needs thickness > 0 (a sheet thickness 0) and z_tip > z_root")
        z = np.linspace(self.z_root, self.z_tip, self.n_table)
        d = np.broadcast_to(np.asarray(self.leading_edge(z), dtype=float), z.shape)
        c = np.broadcast_to(np.asarray(self.chord(z), dtype=float), z.shape)
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(d))):
            raise ValueError("the planform functions returned non-finite values")
        if np.any(c < 0):
            raise ValueError("the chord must be non-negative")
        object.__setattr__(self, "table", np.ascontiguousarray(np.stack([d - c, d])))

    @classmethod
    def from_wing(cls, wing, n_table: int = 2049) -> "Plate":
        """A plate from a wing object with ``chord(z)``, ``leading_edge(z)``, ``span_range``, ``thickness``
        (a :class:`Sheet` ignores the thickness)."""
        z_root, z_tip = wing.span_range
        return cls(cls._thickness(wing.thickness), float(z_root), float(z_tip), wing.chord, wing.leading_edge,
                   n_table)

    @classmethod
    def rectangular(cls, thickness: float, chord: float, z_root: float, z_tip: float,
                    leading_edge: float | None = None) -> "Plate":
        """Constant chord; by default the chord is centred on Y = 0 (leading edge at chord/2)."""
        le = 0.5 * chord if leading_edge is None else leading_edge
        return cls(cls._thickness(thickness), z_root, z_tip, lambda z: np.full_like(z, chord, dtype=float),
                   lambda z: np.full_like(z, le, dtype=float), n_table=2)

    @staticmethod
    def _thickness(thickness: float) -> float:
        return float(thickness)

    def level(self, X, Y, Z):
        Zc = np.clip(Z, self.z_root, self.z_tip)
        d = np.asarray(self.leading_edge(Zc), dtype=float)
        c = np.asarray(self.chord(Zc), dtype=float)
        out = np.maximum(np.abs(X) - 0.5 * self.thickness, np.maximum(self.z_root - Z, Z - self.z_tip))
        return np.maximum(out, np.maximum((d - c) - Y, Y - d))

    def bounds(self):
        lo_y = float(self.table[0].min())
        hi_y = float(self.table[1].max())
        h = 0.5 * self.thickness
        return np.array([-h, lo_y, self.z_root]), np.array([h, hi_y, self.z_tip])

    def volume(self):
        z = np.linspace(self.z_root, self.z_tip, 4001)
        c = np.broadcast_to(np.asarray(self.chord(z), dtype=float), z.shape)
        return float(self.thickness * np.trapezoid(c, z))

    @property
    def params(self):
        dz = (self.z_tip - self.z_root) / (self.table.shape[1] - 1)
        return np.array([0.5 * self.thickness, self.z_root, self.z_tip, dz])


@dataclass(frozen=True)
class Sheet(Plate):
    """A flat plate of zero thickness with any planform: the surface X = 0, z_root <= Z <= z_tip,
    d(Z) - c(Z) <= Y <= d(Z) (the planform of :class:`Plate`).  It has no inside; the grid points next
    to it on either side are forced from their own side (:mod:`.sheet_points`).  Its level function
    max(|X|, distance outside the planform) is zero on the sheet and positive elsewhere."""

    kind: int = field(default=KIND_SHEET, init=False)

    @staticmethod
    def _thickness(thickness: float) -> float:
        return 0.0


@dataclass(frozen=True)
class Membrane(Sheet):
    """The planform of a :class:`Sheet` (zero thickness, the surface X = 0), forced through Lagrangian
    markers and a regularized delta function (:mod:`.regularized`) instead of grid forcing points."""

    kind: int = field(default=KIND_MEMBRANE, init=False)

    @classmethod
    def from_plate(cls, plate: Plate) -> "Membrane":
        """The planform of a plate or sheet, at zero thickness."""
        return cls(0.0, plate.z_root, plate.z_tip, plate.chord, plate.leading_edge, plate.n_table)


@numba.njit(cache=True, error_model="numpy")
def level_at(kind, params, table, X, Y, Z):
    """The level function of one body-frame point (same definitions as the shapes' ``level``)."""
    if kind == KIND_CYLINDER:
        r = math.sqrt(X * X + Y * Y) - params[0]
        return max(r, abs(Z) - params[1])
    if kind == KIND_SPHERE:
        return math.sqrt(X * X + Y * Y + Z * Z) - params[0]
    if kind == KIND_BOX:
        return max(abs(X) - params[0], abs(Y) - params[1], abs(Z) - params[2])
    # plate or sheet (half thickness 0)
    h, z0, z1 = params[0], params[1], params[2]
    out = max(abs(X) - h, z0 - Z, Z - z1)
    te, le = planform_edges(params, table, Z)
    return max(out, te - Y, Y - le)


@numba.njit(inline="always", cache=True, error_model="numpy")
def planform_edges(params, table, Z):
    """(trailing edge, leading edge) body-frame Y of a plate's planform at span station Z (clipped to
    [z_root, z_tip]), interpolated linearly in its table."""
    z0, z1, dz = params[1], params[2], params[3]
    zc = min(max(Z, z0), z1)
    m = table.shape[1]
    s = (zc - z0) / dz
    i = int(s)
    if i >= m - 1:
        i = m - 2
    w = s - i
    return (1.0 - w) * table[0, i] + w * table[0, i + 1], (1.0 - w) * table[1, i] + w * table[1, i + 1]
