"""Control-volume force, torque and power on immersed bodies (Lee, Kim, Choi & Yang 2011; spec eq. 3.3).

    F = int_{V_w} (-f + du/dt + div(uu)) dV,        P = -int_{V_w} V . (-f + du/dt + div(uu)) dV

with V the rigid-body velocity.  F is the force of the fluid on the body, P the power the body
delivers to the fluid's momentum balance with the sign of the spec (P > 0: the body works on the fluid).
Units: case units with rho = 1 (a force per unit density).

Control volume V_w of a body: for each velocity component, the union of the staggered control
volumes of that component's *body points* (forcing points and deep points, :mod:`.immersed`)
at the substep's time.  The forcing f is zero outside it, and inside it -f + du/dt + div(uu)
equals the discrete -grad p + (1/Re) lap u, whose sum telescopes to the fluxes across the
boundary of the union: the discrete traction on the body.

RK3 consistency: each substep k contributes, point by point,
    [-f_k + (u^k - u^{k-1}) / dt + gamma_k N(u^{k-1}) + zeta_k N(u^{k-2})] dV
(f_k the forcing recorded with the full dt, N = div(uu)), so that the sum over the three substeps
reproduces the time step's momentum balance; the step's record is that sum: the force averaged
over the step, attributed to the time at the end of the step.  The power uses V at each substep's
time; the torque is taken about the body's torque point at each substep's pose.

A sheet (zero-thickness plate): its control volume is the union of its forcing points' (the layer of
points on either side of it), with the same integrand, so that the record is the discrete stress on the
sheet, -2 alpha_k G_c (p^{k-1} + phi_k) + (2 alpha_k / Re) L u^{k-1} per point, and not the inertia and
momentum flux of the fluid in that layer (``layer_*`` below: the force of that fluid, which moves partly
with the sheet, is first order in the spacing).  The pressure term of that stress, taken as
-2 alpha_k G_c p^k (p at the end of the substep; it differs from G_c (p^{k-1} + phi_k) by the viscous
part (alpha_k dt / Re) G_c L phi_k of the pressure update), is the jump that each grid line crossing the
sheet carries across it along its own axis c; a plate of zero thickness carries pressure along its normal
n only, so each point's pressure term g_p e_c is replaced by its projection (g_p n_c) n, which adds up the
lines of all three axes with the weights n_c^2 of their crossing densities (docs/immersed.md, "The sheet's
force").  What the projection leaves out, g_p (e_c - n_c n), the tangential error of the lines'
quadrature, is accumulated as ``line_*`` (force, torque, power), and the layer's -(du/dt + div(uu)) dV as
``layer_*``, so that force + line_force + layer_force is -sum f dV, the fluid's momentum balance.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import logging

import numba as nb
import numpy as np

from ..ns.rk3 import N_SUBSTEPS, SUBSTEPS

logger = logging.getLogger(__name__)



@dataclass
class ForceRecord:
    """One body's integrals over one time step (ending at ``t``).

    force   (3,) inertial force of the fluid on the body
    torque  (3,) torque about the body's torque point (inertial components)
    power   aerodynamic power, spec eq. (3.3) sign
    strips  (nstrip, 3) force per spanwise strip (None without strips); strip_edges body-frame Z
    line_force, line_torque, line_power   a sheet's tangential line-pressure terms left out of force,
            torque, power (module doc; zero for other bodies)
    layer_force, layer_torque, layer_power   a sheet's forcing-layer fluid terms left out (module doc):
            force + line_force + layer_force is -sum f dV
    """

    body: str
    t: float
    step: int
    force: np.ndarray
    torque: np.ndarray
    power: float
    strips: np.ndarray | None = None
    strip_power: np.ndarray | None = None
    line_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    line_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    line_power: float = 0.0
    layer_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    layer_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    layer_power: float = 0.0


#: the packed accumulator of one body and step, a (PACKED + 4 n_strips,) float64 vector: the first index of each
#: 3-vector and the index of each power; the strips (n_strips, 3) and the strips' power (n_strips,) follow at PACKED
FORCE0, TORQUE0, POWER = 0, 3, 6
LINE_FORCE0, LINE_TORQUE0, LINE_POWER = 7, 10, 13
LAYER_FORCE0, LAYER_TORQUE0, LAYER_POWER = 14, 17, 20
PACKED = 21
_NONE = np.zeros(0)     # an absent per-point array or strip list


@nb.njit(cache=True, error_model="numpy")
def _accumulate(acc, c, dt, gamma, zeta, forcing, u_before, u_after, conv_now, conv_prev, volume, xyz, velocity,
                centre, origin, span, edges, gp, normal, v_normal):
    """acc (the packed accumulator, module constants) += one component's substep terms, in one pass over its
    points.  Per point (arrays (npts,), xyz (npts, 3)): forcing f, u^{k-1}, u^k, N(u^{k-1}), N(u^{k-2}) (an
    empty array: zero), the control volume, the position, the rigid velocity's component c.  centre: the
    torque point (inertial); origin and span: the body origin and its span axis (inertial), for the strips
    of body-frame Z ``edges`` (empty: none).  A sheet (gp not empty): its pressure term per point (per unit
    volume), its unit normal (3,) and V . n per point; the pressure term is taken along the normal
    (:meth:`ControlVolumeForces.add`)."""
    n_strips = max(edges.size - 1, 0)
    strips = acc[PACKED:PACKED + 3 * n_strips].reshape((n_strips, 3))
    strip_power = acc[PACKED + 3 * n_strips:]
    sheet = gp.size > 0
    has_prev = conv_prev.size > 0 and zeta != 0.0
    s_g = s_vg = s_gp = s_wn = s_wv = s_vgp = s_layer = s_vlayer = 0.0
    m_g = np.zeros(3)
    m_gp = np.zeros(3)
    m_wn = np.zeros(3)
    m_layer = np.zeros(3)
    wn_strips = np.zeros(n_strips)
    for p in range(forcing.size):
        momentum = (u_after[p] - u_before[p]) / dt + gamma * conv_now[p]
        if has_prev:
            momentum += zeta * conv_prev[p]
        g = (momentum - forcing[p]) * volume[p]
        gpv = wn = layer = 0.0
        if sheet:
            gpv = gp[p] * volume[p]
            g -= gpv
            wn = gpv * normal[c]
            layer = momentum * volume[p]
            s_gp += gpv
            s_wn += wn
            s_wv += wn * v_normal[p]
            s_vgp += velocity[p] * gpv
            s_layer += layer
            s_vlayer += velocity[p] * layer
        s_g += g
        s_vg += velocity[p] * g
        for a in range(3):
            r = xyz[p, a] - centre[a]
            m_g[a] += r * g
            if sheet:
                m_gp[a] += r * gpv
                m_wn[a] += r * wn
                m_layer[a] += r * layer
        if n_strips > 0:
            zb = ((xyz[p, 0] - origin[0]) * span[0] + (xyz[p, 1] - origin[1]) * span[1]
                  + (xyz[p, 2] - origin[2]) * span[2])
            s = np.searchsorted(edges, zb, side="right") - 1
            if 0 <= s < n_strips:
                strips[s, c] += g
                strip_power[s] -= velocity[p] * g
                if sheet:
                    wn_strips[s] += wn
                    strip_power[s] -= wn * v_normal[p]
    acc[FORCE0 + c] += s_g
    acc[POWER] -= s_vg
    _add_cross_with_axis(acc, TORQUE0, m_g, c, 1.0)
    if sheet:
        torque_n = np.array([m_wn[1] * normal[2] - m_wn[2] * normal[1], m_wn[2] * normal[0] - m_wn[0] * normal[2],
                             m_wn[0] * normal[1] - m_wn[1] * normal[0]])
        for a in range(3):
            acc[FORCE0 + a] += normal[a] * s_wn             # the pressure along the normal
            acc[TORQUE0 + a] += torque_n[a]
            acc[LINE_FORCE0 + a] -= normal[a] * s_wn        # the line terms: along e_c less the normal part
            acc[LINE_TORQUE0 + a] -= torque_n[a]
        acc[POWER] -= s_wv
        acc[LINE_FORCE0 + c] += s_gp
        _add_cross_with_axis(acc, LINE_TORQUE0, m_gp, c, 1.0)
        acc[LINE_POWER] += -s_vgp + s_wv
        acc[LAYER_FORCE0 + c] -= s_layer
        _add_cross_with_axis(acc, LAYER_TORQUE0, m_layer, c, -1.0)
        acc[LAYER_POWER] += s_vlayer
        for s in range(n_strips):
            for a in range(3):
                strips[s, a] += wn_strips[s] * normal[a]


@nb.njit(inline="always", cache=True, error_model="numpy")
def _add_cross_with_axis(acc, at, moment, c, sign):
    """acc[at:at + 3] += sign (moment x e_c): the torque of forces along e_c with first moments ``moment``
    (sum_p r_p g_p)."""
    if c == 0:
        acc[at + 1] += sign * moment[2]
        acc[at + 2] -= sign * moment[1]
    elif c == 1:
        acc[at] -= sign * moment[2]
        acc[at + 2] += sign * moment[0]
    else:
        acc[at] += sign * moment[1]
        acc[at + 1] -= sign * moment[0]


class ControlVolumeForces:
    """Accumulates eq. (3.3) for each body over the substeps of a step (see module doc).

    ``last_records``: the :class:`ForceRecord` list of the last finished step (the run loop's forces.h5
    observer reads it); ``history``: every record, per body name.
    ``reduce``: a global sum for arrays (the decomposition's ``allreduce_sum``)."""

    def __init__(self, bodies, n_substeps: int = N_SUBSTEPS, reduce=None):
        self.bodies = list(bodies)
        self.n_substeps = n_substeps
        self.reduce = reduce if reduce is not None else (lambda x: x)
        self.history: dict[str, list[ForceRecord]] = {b.name: [] for b in self.bodies}
        self.last_records: list[ForceRecord] = []   # the records of the last finished step, in body order
        # each body's strip edges (body-frame Z, float64; empty: no strips)
        self._edges = [_NONE if b.strip_edges is None else np.asarray(b.strip_edges, float) for b in self.bodies]
        self._acc = [self._new_acc(b) for b in self.bodies]

    @staticmethod
    def _new_acc(body) -> np.ndarray:
        """A zero packed accumulator of ``body`` (module constants) for a step's integrals."""
        n = 0 if body.strip_edges is None else len(body.strip_edges) - 1
        return np.zeros(PACKED + 4 * n)

    def add(self, k: int, ib: int, points, forcing: np.ndarray, u_before: np.ndarray,
            u_after: np.ndarray, conv_now: np.ndarray, conv_prev: np.ndarray | None, dt: float,
            pose, sheet_pressure=None) -> None:
        """Add substep k's contribution of component ``points.comp`` of body ``ib``.

        All arrays are per point of ``points`` (a ComponentPoints): forcing f, u^{k-1}, u^k,
        N(u^{k-1}), N(u^{k-2}) (None: zero).  ``pose`` = (R, x0) at the substep's time.
        ``sheet_pressure`` (a sheet only; None: none): ``(g_p, normal, v_normal)`` with g_p the pressure
        term per point (-2 alpha_k G_c p^k, per unit volume), the sheet's unit normal (3,) and V . n per
        point: the pressure term is taken along the normal, and the line and layer terms are recorded
        (module doc)."""
        if points.size == 0:
            return
        body = self.bodies[ib]
        R, x0 = pose
        centre = x0 if body.torque_point is None else x0 + R @ np.asarray(body.torque_point, float)
        gp, normal, v_normal = (_NONE, _NONE, _NONE) if sheet_pressure is None else sheet_pressure
        _accumulate(self._acc[ib], points.comp, dt, SUBSTEPS[k].gamma, SUBSTEPS[k].zeta, forcing, u_before,
                    u_after, conv_now, _NONE if conv_prev is None else conv_prev, points.volume, points.xyz,
                    points.body_velocity, np.asarray(centre, float), np.asarray(x0, float),
                    np.ascontiguousarray(R[:, 2]), self._edges[ib], gp, np.ascontiguousarray(normal, float), v_normal)

    def finish_step(self, t: float, step: int) -> list[ForceRecord]:
        """Close the step: global sums, records; reset the accumulators."""
        records = []
        for ib, body in enumerate(self.bodies):
            packed = np.asarray(self.reduce(self._acc[ib]), dtype=float)
            def vector(first):
                return packed[first:first + 3].copy()

            rec = ForceRecord(body.name, t, step, vector(FORCE0), vector(TORQUE0), float(packed[POWER]),
                              line_force=vector(LINE_FORCE0), line_torque=vector(LINE_TORQUE0),
                              line_power=float(packed[LINE_POWER]), layer_force=vector(LAYER_FORCE0),
                              layer_torque=vector(LAYER_TORQUE0), layer_power=float(packed[LAYER_POWER]))
            if body.strip_edges is not None:
                n = len(body.strip_edges) - 1
                rec.strips = packed[PACKED:PACKED + 3 * n].reshape(n, 3).copy()
                rec.strip_power = packed[PACKED + 3 * n:].copy()
            records.append(rec)
            self.history[body.name].append(rec)
            self._acc[ib] = self._new_acc(body)
        self.last_records = records
        return records

    def series(self, name: str) -> dict[str, np.ndarray]:
        """Time series of one body: t, force (n, 3), torque (n, 3), power (n,), line_force, layer_force (n, 3)."""
        h = self.history[name]
        return {"t": np.array([r.t for r in h]), "force": np.array([r.force for r in h]).reshape(-1, 3),
                "torque": np.array([r.torque for r in h]).reshape(-1, 3),
                "power": np.array([r.power for r in h]),
                "line_force": np.array([r.line_force for r in h]).reshape(-1, 3),
                "layer_force": np.array([r.layer_force for r in h]).reshape(-1, 3)}


def timeseries_columns(bodies) -> dict[str, str]:
    """Column names and descriptions for the run loop's time-series writer."""
    cols = {}
    for b in bodies:
        for a in "xyz":
            cols[f"{b.name}.F{a}"] = f"force on body {b.name}, {a} component (rho = 1 units)"
        for a in "xyz":
            cols[f"{b.name}.T{a}"] = f"torque on body {b.name} about its torque point, {a} component"
        cols[f"{b.name}.P"] = f"aerodynamic power of body {b.name} (spec eq. 3.3 sign)"
    return cols


def timeseries_row(records) -> dict[str, float]:
    """One row of :func:`timeseries_columns` from a step's records."""
    row = {}
    for r in records:
        for a, v in zip("xyz", r.force):
            row[f"{r.body}.F{a}"] = float(v)
        for a, v in zip("xyz", r.torque):
            row[f"{r.body}.T{a}"] = float(v)
        row[f"{r.body}.P"] = float(r.power)
    return row


def force_coefficient(force, velocity: float, area: float, density: float = 1.0):
    """C = 2 F / (rho U^2 A); in 2D per unit span use A = D * (span length of the domain)."""
    return 2.0 * np.asarray(force) / (density * velocity ** 2 * area)


def power_coefficient(power, velocity: float, area: float, density: float = 1.0):
    """C_P = 2 P / (rho U^3 A)."""
    return 2.0 * np.asarray(power) / (density * velocity ** 3 * area)
