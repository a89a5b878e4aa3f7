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
"""
from __future__ import annotations

from dataclasses import dataclass, field
import logging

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
    """

    body: str
    t: float
    step: int
    force: np.ndarray
    torque: np.ndarray
    power: float
    strips: np.ndarray | None = None
    strip_power: np.ndarray | None = None


@dataclass
class _Accumulator:
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    power: float = 0.0
    strips: np.ndarray | None = None
    strip_power: np.ndarray | None = None


def _cross_with_axis(r: np.ndarray, comp: int, g: np.ndarray) -> np.ndarray:
    """sum_p r_p x (e_comp g_p), r (n, 3), g (n,)."""
    t = np.zeros(3)
    if comp == 0:
        t[1] = np.dot(r[:, 2], g)
        t[2] = -np.dot(r[:, 1], g)
    elif comp == 1:
        t[0] = -np.dot(r[:, 2], g)
        t[2] = np.dot(r[:, 0], g)
    else:
        t[0] = np.dot(r[:, 1], g)
        t[1] = -np.dot(r[:, 0], g)
    return t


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
        self._acc = [self._new_acc(b) for b in self.bodies]

    @staticmethod
    def _new_acc(body) -> _Accumulator:
        acc = _Accumulator()
        if body.strip_edges is not None:
            n = len(body.strip_edges) - 1
            acc.strips = np.zeros((n, 3))
            acc.strip_power = np.zeros(n)
        return acc

    def add(self, k: int, ib: int, points, forcing: np.ndarray, u_before: np.ndarray,
            u_after: np.ndarray, conv_now: np.ndarray, conv_prev: np.ndarray | None, dt: float,
            pose, momentum_points: np.ndarray | None = None) -> None:
        """Add substep k's contribution of component ``points.comp`` of body ``ib``.

        All arrays are per point of ``points`` (a ComponentPoints): forcing f, u^{k-1}, u^k,
        N(u^{k-1}), N(u^{k-2}) (None: zero).  ``pose`` = (R, x0) at the substep's time.
        ``momentum_points`` (bool per point, None: all): the points whose du/dt + div(uu) enter the
        integral; the others contribute -f only (a sheet: its forcing points are fluid, not body)."""
        if points.size == 0:
            return
        body = self.bodies[ib]
        acc = self._acc[ib]
        gamma, zeta = SUBSTEPS[k].gamma, SUBSTEPS[k].zeta
        if momentum_points is None:
            g = -forcing + (u_after - u_before) / dt + gamma * conv_now
            if conv_prev is not None and zeta != 0.0:
                g += zeta * conv_prev
        else:
            momentum = (u_after - u_before) / dt + gamma * conv_now
            if conv_prev is not None and zeta != 0.0:
                momentum += zeta * conv_prev
            g = -forcing + np.where(momentum_points, momentum, 0.0)
        g *= points.volume
        c = points.comp
        acc.force[c] += g.sum()
        acc.power -= float(np.dot(points.body_velocity, g))
        R, x0 = pose
        tp = np.zeros(3) if body.torque_point is None else np.asarray(body.torque_point, float)
        ref = x0 + R @ tp
        acc.torque += _cross_with_axis(points.xyz - ref, c, g)
        if acc.strips is not None:
            zb = (points.xyz - x0) @ R[:, 2]
            edges = np.asarray(body.strip_edges, float)
            idx = np.searchsorted(edges, zb, side="right") - 1
            ok = (idx >= 0) & (idx < len(edges) - 1)
            n = len(edges) - 1
            acc.strips[:, c] += np.bincount(idx[ok], weights=g[ok], minlength=n)
            acc.strip_power -= np.bincount(idx[ok], weights=(points.body_velocity * g)[ok], minlength=n)

    def finish_step(self, t: float, step: int) -> list[ForceRecord]:
        """Close the step: global sums, records; reset the accumulators."""
        records = []
        for ib, body in enumerate(self.bodies):
            acc = self._acc[ib]
            packed = np.concatenate([acc.force, acc.torque, [acc.power]]
                                    + ([acc.strips.ravel(), acc.strip_power] if acc.strips is not None else []))
            packed = np.asarray(self.reduce(packed), dtype=float)
            rec = ForceRecord(body.name, t, step, packed[0:3].copy(), packed[3:6].copy(), float(packed[6]))
            if acc.strips is not None:
                n = acc.strips.shape[0]
                rec.strips = packed[7:7 + 3 * n].reshape(n, 3).copy()
                rec.strip_power = packed[7 + 3 * n:].copy()
            records.append(rec)
            self.history[body.name].append(rec)
            self._acc[ib] = self._new_acc(body)
        self.last_records = records
        return records

    def series(self, name: str) -> dict[str, np.ndarray]:
        """Time series of one body: t, force (n, 3), torque (n, 3), power (n,)."""
        h = self.history[name]
        return {"t": np.array([r.t for r in h]), "force": np.array([r.force for r in h]).reshape(-1, 3),
                "torque": np.array([r.torque for r in h]).reshape(-1, 3),
                "power": np.array([r.power for r in h])}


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
