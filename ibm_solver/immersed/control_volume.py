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
    def _new_acc(body) -> ForceRecord:
        """A zero record of ``body`` to accumulate a step's integrals in (its t and step are set when the
        step closes)."""
        acc = ForceRecord(body.name, 0.0, 0, np.zeros(3), np.zeros(3), 0.0)
        if body.strip_edges is not None:
            n = len(body.strip_edges) - 1
            acc.strips = np.zeros((n, 3))
            acc.strip_power = np.zeros(n)
        return acc

    def add(self, k: int, ib: int, points, forcing: np.ndarray, u_before: np.ndarray,
            u_after: np.ndarray, conv_now: np.ndarray, conv_prev: np.ndarray | None, dt: float,
            pose, sheet_pressure=None) -> None:
        """Add substep k's contribution of component ``points.comp`` of body ``ib``.

        All arrays are per point of ``points`` (a ComponentPoints): forcing f, u^{k-1}, u^k,
        N(u^{k-1}), N(u^{k-2}) (None: zero).  ``pose`` = (R, x0) at the substep's time.
        ``sheet_pressure`` (a sheet only; None: none): ``(g_p, normal, v_normal)`` with g_p the pressure
        term per point (-2 alpha_k G_c p^k, per unit volume), the sheet's unit normal (3,) and V . n per
        point: the pressure term is taken along the normal, and the layer terms are recorded (module doc)."""
        if points.size == 0:
            return
        body = self.bodies[ib]
        acc = self._acc[ib]
        gamma, zeta = SUBSTEPS[k].gamma, SUBSTEPS[k].zeta
        momentum = (u_after - u_before) / dt + gamma * conv_now
        if conv_prev is not None and zeta != 0.0:
            momentum += zeta * conv_prev
        g = momentum - forcing
        g *= points.volume
        c = points.comp
        R, x0 = pose
        tp = np.zeros(3) if body.torque_point is None else np.asarray(body.torque_point, float)
        r = points.xyz - (x0 + R @ tp)
        if sheet_pressure is not None:
            gp, normal, v_normal = sheet_pressure
            gp = gp * points.volume        # the pressure term along e_c, per point
            g -= gp
            wn = gp * normal[c]            # its projection on the normal: wn n per point
            along_c = np.zeros(3)
            along_c[c] = gp.sum()
            force_n = normal * wn.sum()
            torque_n = np.cross(wn @ r, normal)
            power_n = -float(np.dot(wn, v_normal))
            acc.force += force_n
            acc.torque += torque_n
            acc.power += power_n
            acc.line_force += along_c - force_n
            acc.line_torque += _cross_with_axis(r, c, gp) - torque_n
            acc.line_power += -float(np.dot(points.body_velocity, gp)) - power_n
            layer = momentum * points.volume
            acc.layer_force[c] -= layer.sum()
            acc.layer_torque -= _cross_with_axis(r, c, layer)
            acc.layer_power += float(np.dot(points.body_velocity, layer))
        acc.force[c] += g.sum()
        acc.power -= float(np.dot(points.body_velocity, g))
        acc.torque += _cross_with_axis(r, c, g)
        if acc.strips is not None:
            zb = (points.xyz - x0) @ R[:, 2]
            edges = np.asarray(body.strip_edges, float)
            idx = np.searchsorted(edges, zb, side="right") - 1
            ok = (idx >= 0) & (idx < len(edges) - 1)
            n = len(edges) - 1
            acc.strips[:, c] += np.bincount(idx[ok], weights=g[ok], minlength=n)
            acc.strip_power -= np.bincount(idx[ok], weights=(points.body_velocity * g)[ok], minlength=n)
            if sheet_pressure is not None:
                acc.strips += np.outer(np.bincount(idx[ok], weights=wn[ok], minlength=n), normal)
                acc.strip_power -= np.bincount(idx[ok], weights=(wn * v_normal)[ok], minlength=n)

    def finish_step(self, t: float, step: int) -> list[ForceRecord]:
        """Close the step: global sums, records; reset the accumulators."""
        records = []
        for ib, body in enumerate(self.bodies):
            acc = self._acc[ib]
            packed = np.concatenate([acc.force, acc.torque, [acc.power], acc.line_force, acc.line_torque,
                                     [acc.line_power], acc.layer_force, acc.layer_torque, [acc.layer_power]]
                                    + ([acc.strips.ravel(), acc.strip_power] if acc.strips is not None else []))
            packed = np.asarray(self.reduce(packed), dtype=float)
            rec = ForceRecord(body.name, t, step, packed[0:3].copy(), packed[3:6].copy(), float(packed[6]),
                              line_force=packed[7:10].copy(), line_torque=packed[10:13].copy(),
                              line_power=float(packed[13]), layer_force=packed[14:17].copy(),
                              layer_torque=packed[17:20].copy(), layer_power=float(packed[20]))
            if acc.strips is not None:
                n = acc.strips.shape[0]
                rec.strips = packed[21:21 + 3 * n].reshape(n, 3).copy()
                rec.strip_power = packed[21 + 3 * n:].copy()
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
