"""The one definition of a rigid flat wing, shared by the CFD and the quasi-steady model.

Wing frame (see ``kinematics.py`` for the rotations): origin at the shoulder (the centre of the
sweep and pitch rotations), ``z`` along the span, ``y`` along the chord towards the leading edge,
``x`` normal to the plate.  The root lies at ``z = l`` (the root offset), the tip at ``z = l + R``.
At a span station ``z`` the leading edge sits at ``y = d(z)`` and the trailing edge at
``y = d(z) - c(z)``; the pitching axis is ``y = 0``.

Non-dimensional planform quantities use ``r = (z - l) / R`` (fraction of the root-to-tip length),
``c_hat = c / c_mean`` and ``d_hat = d / c``.  Planforms:

* :class:`BetaPlanform`: Ellington's (1984) beta distribution (spec Part II eq. 2.4, in the form
  fixed by ``validation/reference/README.md`` correction 3) with ``d_hat`` linear from root to tip (eq. 2.5);
* :class:`TablePlanform`: tabulated ``(r, c_hat, d_hat)``, linearly interpolated.

Moments (spec Part I after eq. 5.14 and eq. 5.20, Appendix A eq. A.2 and A.16), with
``z_hat = z / (R + l)`` and ``lambda = R / (R + l)``:

* ``z_k hat = ( (1/lambda) * int_{1-lambda}^{1} c_hat z_hat^k dz_hat )^(1/k)``,
* ``kappa1 = int_{1-lambda}^{1} c_hat^(1/2) z_hat^(3/2) dz_hat``,
* ``kappa2 = int_{1-lambda}^{1} c_hat^(1/8) z_hat^(9/8) dz_hat``.

Without the offset (``offset=False``) ``l = 0`` and ``lambda = 1``.
"""
from __future__ import annotations

from dataclasses import dataclass
import logging
import math

import numpy as np
from scipy import integrate, special

from .errors import CaseError

logger = logging.getLogger(__name__)

#: Ellington's (1984) correlation between the radii of the first and second moments of area.
R2_COEFFICIENT = 0.929
R2_EXPONENT = 0.732
#: Largest r1 for which the beta distribution exists (r2 > r1 is needed for a positive variance).
R1_MAX = R2_COEFFICIENT ** (1.0 / (1.0 - R2_EXPONENT))


def ellington_r2(r1: float) -> float:
    """Non-dimensional radius of the second moment of area, ``r2 = 0.929 r1^0.732``."""
    return R2_COEFFICIENT * r1 ** R2_EXPONENT


def beta_shape_parameters(r1: float) -> tuple[float, float]:
    """Shape parameters ``(p, q)`` of the beta planform with first-moment radius ``r1``.

    Raises CaseError ``wing.planform.r1`` outside ``(0, R1_MAX)``, where the distribution does not exist.
    """
    if not (0.0 < r1 < R1_MAX):
        raise CaseError("wing.planform.r1",
                        f"got {r1!r}; the beta planform exists only for 0 < r1 < {R1_MAX:.4f} "
                        f"(r2 = 0.929 r1^0.732 must exceed r1)")
    r2 = ellington_r2(r1)
    nu = r1 * (1.0 - r1) / (r2 * r2 - r1 * r1) - 1.0
    return r1 * nu, (1.0 - r1) * nu


def _check_unit_fraction(key: str, value: float):
    if not (0.0 <= value <= 1.0) or not math.isfinite(value):
        raise CaseError(key, f"got {value!r}; allowed: a number in [0, 1] (0: pitching axis on the "
                             f"trailing edge, 1: on the leading edge)")


@dataclass(frozen=True)
class BetaPlanform:
    """Beta-distribution chord and linear ``d/c``.  ``r1``: first-moment radius (root to tip, no offset);
    ``d_root``, ``d_tip``: ``d/c`` at the root and the tip."""

    r1: float
    d_root: float
    d_tip: float

    def __post_init__(self):
        beta_shape_parameters(self.r1)
        _check_unit_fraction("wing.planform.d_root", self.d_root)
        _check_unit_fraction("wing.planform.d_tip", self.d_tip)

    @property
    def shape(self) -> tuple[float, float]:
        return beta_shape_parameters(self.r1)

    def chord_hat(self, r):
        """``c/c_mean`` at root-to-tip fractions ``r`` (zero outside ``[0, 1]``)."""
        p, q = self.shape
        r = np.asarray(r, dtype=float)
        inside = (r > 0.0) & (r < 1.0)
        rr = np.where(inside, r, 0.5)
        c = rr ** (p - 1.0) * (1.0 - rr) ** (q - 1.0) / special.beta(p, q)
        return np.where(inside, c, 0.0)

    def d_over_c(self, r):
        """``d/c`` (leading-edge distance from the pitching axis over the chord), linear in ``r``."""
        r = np.asarray(r, dtype=float)
        return self.d_root + (self.d_tip - self.d_root) * r

    def integrate(self, g, chord_power: float = 1.0) -> float:
        """``int_0^1 c_hat(r)^chord_power g(r) dr`` by Gauss-type quadrature with the beta weight."""
        p, q = self.shape
        s = chord_power
        val, _ = integrate.quad(g, 0.0, 1.0, weight="alg", wvar=(s * (p - 1.0), s * (q - 1.0)),
                                limit=200)
        return val / special.beta(p, q) ** s


@dataclass(frozen=True)
class TablePlanform:
    """Tabulated planform: ``r`` (r/R, increasing, covering [0, 1]), ``chord`` (c/c_mean) and
    ``leading_edge`` (d/c).  Linear interpolation; the chord is rescaled so that its mean is 1."""

    r: tuple
    chord: tuple
    leading_edge: tuple

    def __post_init__(self):
        r = np.asarray(self.r, float)
        c = np.asarray(self.chord, float)
        d = np.asarray(self.leading_edge, float)
        if not (len(r) == len(c) == len(d)) or len(r) < 2:
            raise CaseError("wing.planform", "r, chord and leading_edge must have the same length (>= 2)")
        if np.any(np.diff(r) <= 0) or abs(r[0]) > 1e-12 or abs(r[-1] - 1.0) > 1e-12:
            raise CaseError("wing.planform.r", "must increase strictly from 0 to 1 (fractions of R)")
        if np.any(c < 0) or not np.all(np.isfinite(c)):
            raise CaseError("wing.planform.chord", "must be finite and >= 0 (c/c_mean)")
        mean = float(np.trapezoid(c, r))
        if not (0.9 <= mean <= 1.1):
            raise CaseError("wing.planform.chord",
                            f"mean of c/c_mean over r is {mean:.4f}; allowed: within [0.9, 1.1] (it is rescaled to 1)")
        if abs(mean - 1.0) > 1e-12:
            logger.info("table planform: chord rescaled by %.5f so that its mean is c_mean", 1.0 / mean)
        object.__setattr__(self, "_scale", 1.0 / mean)

    def chord_hat(self, r):
        r = np.asarray(r, dtype=float)
        c = np.interp(r, self.r, self.chord) * self._scale
        return np.where((r >= 0.0) & (r <= 1.0), c, 0.0)

    def d_over_c(self, r):
        return np.interp(np.asarray(r, dtype=float), self.r, self.leading_edge)

    def integrate(self, g, chord_power: float = 1.0) -> float:
        """``int_0^1 c_hat^chord_power g dr``: 8-point Gauss-Legendre on every table interval."""
        x, wts = np.polynomial.legendre.leggauss(8)
        a = np.asarray(self.r[:-1], float)[:, None]
        b = np.asarray(self.r[1:], float)[:, None]
        r = 0.5 * (a + b) + 0.5 * (b - a) * x
        vals = self.chord_hat(r) ** chord_power * g(r)
        return float(np.sum(0.5 * (b - a) * wts * vals))


@dataclass(frozen=True)
class WingMoments:
    """Non-dimensional moments of one wing (see module docstring)."""

    lam: float        # R / (R + l)
    z1: float         # z_1 hat
    z2: float         # z_2 hat
    z3: float         # z_3 hat
    kappa1: float
    kappa2: float


class Wing:
    """A rigid flat wing.

    length        R, root to tip [m]
    aspect_ratio  AR = R / c_mean
    root_offset   l, shoulder to root along the span [m]
    thickness     plate thickness [m] (the CFD's; the model treats the wing as infinitely thin)
    mass          wing mass [kg], uniform density
    planform      BetaPlanform or TablePlanform
    """

    def __init__(self, length: float, aspect_ratio: float, planform, root_offset: float = 0.0,
                 thickness: float = 0.0, mass: float = 0.0):
        for key, v, lo in (("wing.length", length, 0.0), ("wing.aspect_ratio", aspect_ratio, 0.0)):
            if not (math.isfinite(v) and v > lo):
                raise CaseError(key, f"got {v!r}; allowed: a number > 0")
        for key, v in (("wing.root_offset", root_offset), ("wing.thickness", thickness), ("wing.mass", mass)):
            if not (math.isfinite(v) and v >= 0.0):
                raise CaseError(key, f"got {v!r}; allowed: a number >= 0")
        self.length = float(length)
        self.aspect_ratio = float(aspect_ratio)
        self.planform = planform
        self.root_offset = float(root_offset)
        self.thickness = float(thickness)
        self.mass = float(mass)
        self._moments = {}

    @classmethod
    def from_config(cls, cfg) -> "Wing":
        """Build from a ``casefile.model.WingConfig`` (root offset and thickness given over c_mean)."""
        c_mean = cfg.length / cfg.aspect_ratio
        p = cfg.planform
        if p.kind == "beta":
            planform = BetaPlanform(p.r1, p.d_root, p.d_tip)
        else:
            planform = TablePlanform(tuple(p.r), tuple(p.chord), tuple(p.leading_edge))
        return cls(cfg.length, cfg.aspect_ratio, planform, root_offset=cfg.root_offset * c_mean,
                   thickness=cfg.thickness * c_mean, mass=cfg.mass)

    def with_planform(self, planform) -> "Wing":
        """The same wing (R, AR, l, thickness, mass) with another planform."""
        return Wing(self.length, self.aspect_ratio, planform, self.root_offset, self.thickness, self.mass)

    # --- sizes -------------------------------------------------------------------------------
    @property
    def c_mean(self) -> float:
        """Mean chord R / AR [m]."""
        return self.length / self.aspect_ratio

    @property
    def area(self) -> float:
        """Planform area S = R c_mean [m^2] (one wing)."""
        return self.length * self.c_mean

    @property
    def span_range(self) -> tuple[float, float]:
        """(z_root, z_tip) = (l, l + R) in the wing frame [m]."""
        return self.root_offset, self.root_offset + self.length

    @property
    def tip_radius(self) -> float:
        """R + l [m]."""
        return self.root_offset + self.length

    # --- planform in the wing frame -------------------------------------------------------------
    def span_fraction(self, z):
        """r = (z - l) / R for wing-frame span coordinates z [m]."""
        return (np.asarray(z, dtype=float) - self.root_offset) / self.length

    def chord(self, z):
        """Local chord c(z) [m]; zero outside the span."""
        return self.c_mean * self.planform.chord_hat(self.span_fraction(z))

    def leading_edge(self, z):
        """Leading-edge position d(z) = (d/c) c [m] from the pitching axis (trailing edge at d - c)."""
        r = self.span_fraction(z)
        return self.planform.d_over_c(r) * self.c_mean * self.planform.chord_hat(r)

    def strips(self, n: int):
        """``n`` equal spanwise strips: (z midpoints [m], width dz [m], chord c [m], leading edge d [m])."""
        z0, z1 = self.span_range
        dz = (z1 - z0) / n
        z = z0 + (np.arange(n) + 0.5) * dz
        return z, dz, self.chord(z), self.leading_edge(z)

    # --- moments -------------------------------------------------------------------------------
    def moments(self, offset: bool = True) -> WingMoments:
        """z_k hat, lambda, kappa1, kappa2 with (default) or without the root offset."""
        if offset in self._moments:
            return self._moments[offset]
        l_over_r = self.root_offset / self.length if offset else 0.0
        lam = 1.0 / (1.0 + l_over_r)
        zh = lambda r: (l_over_r + r) * lam  # noqa: E731  z_hat as a function of r
        pf = self.planform
        zk = [pf.integrate(lambda r, k=k: zh(r) ** k) ** (1.0 / k) for k in (1, 2, 3)]
        kappa1 = lam * pf.integrate(lambda r: zh(r) ** 1.5, chord_power=0.5)
        kappa2 = lam * pf.integrate(lambda r: zh(r) ** 1.125, chord_power=0.125)
        m = WingMoments(lam, zk[0], zk[1], zk[2], kappa1, kappa2)
        self._moments[offset] = m
        return m

    def inertia_tensor(self) -> np.ndarray:
        """Inertia tensor about the shoulder in the wing frame [kg m^2] (Part II eq. 2.10).

        Uniform density, infinitely thin plate x = 0: ``I = (m/S) [[Iyy+Izz, 0, 0], [0, Izz, -Iyz],
        [0, -Iyz, Iyy]]`` with ``Izz = int c z^2 dz``, ``Iyy = int (d^3 - (d-c)^3)/3 dz``,
        ``Iyz = int z (d^2 - (d-c)^2)/2 dz``.
        """
        R, l, cm = self.length, self.root_offset, self.c_mean
        pf = self.planform
        z = lambda r: l + R * r  # noqa: E731
        dh = pf.d_over_c
        izz = R * cm * pf.integrate(lambda r: z(r) ** 2)
        iyy = R * cm ** 3 * pf.integrate(lambda r: (dh(r) ** 3 - (dh(r) - 1.0) ** 3) / 3.0, chord_power=3.0)
        iyz = R * cm ** 2 * pf.integrate(lambda r: z(r) * (dh(r) ** 2 - (dh(r) - 1.0) ** 2) / 2.0,
                                         chord_power=2.0)
        s = self.mass / self.area
        return s * np.array([[iyy + izz, 0.0, 0.0], [0.0, izz, -iyz], [0.0, -iyz, iyy]])

    def __repr__(self):
        return (f"Wing(R={self.length:g} m, AR={self.aspect_ratio:g}, l={self.root_offset:g} m, "
                f"t={self.thickness:g} m, m={self.mass:g} kg, {self.planform!r})")
