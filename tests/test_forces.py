"""Lee et al. (2011) control-volume forces with the Kim et al. (2001) forcing in the RK3 stepper."""
import math

import numpy as np
import pytest

from ibm_solver.immersed.control_volume import ControlVolumeForces, force_coefficient, timeseries_columns, timeseries_row
from ibm_solver.ns.grid import Axis, Grid, stretched_nodes, uniform_nodes
from ibm_solver.immersed import (Body, ConstantVelocity, Cylinder, FixedMotion, ImpulsiveStart,
                                 Kim2001Forcing, Plate)
from ibm_solver.immersed.forcing_points import ComponentPoints
from ibm_solver.ns.parallel import SerialDecomposition

from ibm_solver.ns import boundary, timestepper
from ibm_solver.ns.state import FlowState


def _points(comp, xyz, vb, vol):
    n = len(xyz)
    z = np.zeros(n)
    return ComponentPoints(comp, np.arange(n), np.zeros((n, 3), np.int64), np.asarray(xyz, float),
                           np.asarray(vol, float), np.ones(n, bool), np.ones(n, bool), z, np.zeros((n, 6), np.int64),
                           np.zeros((n, 6)), np.asarray(vb, float), np.ones((n, 2), bool))


def test_accumulator_force_torque_power_strips():
    """Two substeps of synthetic point data: F = sum g dV, T = sum r x F, P = -sum V g dV, strips by body Z."""
    body = Body("p", Plate.rectangular(0.1, 1.0, 0.0, 2.0), FixedMotion(np.zeros(3)),
                torque_point=np.array([0.0, 0.0, 1.0]), strip_edges=np.array([0.0, 1.0, 2.0]))
    acc = ControlVolumeForces([body])
    R, x0 = np.eye(3), np.array([0.5, 0.0, 0.0])
    pts = _points(1, [[0.5, 0.0, 0.5], [0.5, 0.2, 1.5]], [2.0, -1.0], [0.1, 0.3])
    f = np.array([1.0, -2.0])
    ub, ua = np.array([0.0, 1.0]), np.array([0.5, 1.0])
    nn, npv = np.array([0.2, 0.0]), np.array([0.4, 0.0])
    dt = 0.5
    acc.add(1, 0, pts, f, ub, ua, nn, npv, dt, (R, x0))
    g = (-f + (ua - ub) / dt + 5 / 12 * nn - 17 / 60 * npv) * pts.volume
    rec = acc.finish_step(1.0, 1)[0]
    np.testing.assert_allclose(rec.force, [0.0, g.sum(), 0.0], atol=1e-15)
    r = pts.xyz - np.array([0.5, 0.0, 1.0])
    torque = np.cross(r, np.outer(g, [0.0, 1.0, 0.0])).sum(axis=0)
    np.testing.assert_allclose(rec.torque, torque, atol=1e-15)
    assert rec.power == pytest.approx(-(2.0 * g[0] - 1.0 * g[1]), abs=1e-15)
    np.testing.assert_allclose(rec.strips[:, 1], g, atol=1e-15)
    np.testing.assert_allclose(rec.strip_power, [-2.0 * g[0], 1.0 * g[1]], atol=1e-15)
    row = timeseries_row([rec])
    assert set(row) == set(timeseries_columns([body])) and row["p.Fy"] == pytest.approx(g.sum())
    # the accumulator restarts at zero for the next step
    assert np.all(acc.finish_step(2.0, 2)[0].force == 0.0)


def channel_2d(delta, x=(-4.0, 8.0), y=(-4.0, 4.0), fine=((-1.0, 2.0), (-1.0, 1.0))):
    xn = stretched_nodes(x, fine[0], delta, 1.1)
    yn = stretched_nodes(y, fine[1], delta, 1.1)
    return Grid(Axis(xn), Axis(yn), Axis(uniform_nodes(0.0, 1.0, 1), periodic=True))


def run(grid, faces, bodies, reynolds, dt, steps, u0=0.0):
    dec = SerialDecomposition(grid)
    bc = boundary.BoundaryConditions(dec, faces)
    ibm = Kim2001Forcing(dec, bodies)
    ts = timestepper.TimeStepper(dec, bc, reynolds, forcing=ibm)
    st = FlowState.zeros(grid)
    st.u[...] = u0
    bc.fill_velocity_halos(st, 0.0)
    divs = []
    for _ in range(steps):
        ts.step(st, dt)
        divs.append(ts.max_divergence(st))
    return ibm, ts, st, divs


def test_cylinder_at_rest_in_uniform_flow_has_drag_of_the_right_size():
    """Re = 40, coarse (D/0.1), t = 6: the drag coefficient is positive, above the steady value
    (the wake is still growing) and of the right size; no lift (symmetric flow); D u - q at round-off."""
    g = channel_2d(0.1)
    faces = {"x_low": boundary.Inflow((1.0, 0.0, 0.0)), "x_high": boundary.ConvectiveOutflow(),
             "y_low": boundary.Symmetry(), "y_high": boundary.Symmetry()}
    body = Body("cyl", Cylinder(0.5), FixedMotion(np.zeros(3)))
    ibm, ts, st, divs = run(g, faces, [body], 40.0, 0.05, 120, u0=1.0)
    cd = force_coefficient(ibm.forces.history["cyl"][-1].force, 1.0, 1.0 * 1.0)
    assert 1.4 < cd[0] < 2.6
    assert abs(cd[1]) < 1e-6
    assert max(divs) < 1e-10
    assert abs(float(np.vdot(ts.q, g.cell_volumes()))) < 1e-12


def test_body_moving_with_the_flow_feels_no_force():
    """A cylinder translating at the speed of a uniform stream in a periodic box: the exact solution
    is the uniform stream, and the control-volume force vanishes (fresh and dead points included)."""
    g = Grid(Axis(uniform_nodes(-3.0, 3.0, 48), periodic=True), Axis(uniform_nodes(-2.0, 2.0, 32), periodic=True),
             Axis(uniform_nodes(0.0, 1.0, 1), periodic=True))
    body = Body("c", Cylinder(0.5), ConstantVelocity(np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])))
    ibm, ts, st, divs = run(g, {}, [body], 100.0, 0.05, 20, u0=1.0)
    forces = np.array([r.force for r in ibm.forces.history["c"]])
    assert ibm.dead_points > 0 and ibm.fresh_points > 0
    assert np.abs(forces).max() < 1e-9
    np.testing.assert_allclose(st.u[1:-1, 1:-1, 1:-1], 1.0, atol=1e-9)


def _plate_leak(ibm, st, g):
    """Relative volume flux through the plate: on each y-row crossing it, the smallest |u - U| among
    the u-faces inside the plate (a leak needs every face of the row to pass flow), times dy."""
    pts = ibm.points[0][0]
    leak = 0.0
    rows = 0
    for j in np.unique(pts.ijk[pts.inside, 1]):
        sel = pts.inside & (pts.ijk[:, 1] == j)
        leak += np.min(np.abs(st.u[pts.ijk[sel, 0], j, 1] - 1.0)) * g.y.cell_width[j]
        rows += 1
    return leak, rows


@pytest.mark.slow
def test_impulsively_started_plate_does_not_leak():
    """A plate normal to x (thickness 1.2 spacings, chord 1) starts at U = 1 in fluid at rest: over
    the second half of t in [0, 0.5] the volume flux through it relative to its motion averages
    < 1% of the flux it sweeps (U * chord); the drag opposes the motion.  (dt = 0.005; at dt = 0.01
    the mean is 1.3%, at 0.02 about 5%: the post-projection slip at forced points is O(dt).)"""
    delta, dt = 0.05, 0.005
    g = channel_2d(delta, x=(-3.0, 4.0), y=(-3.0, 3.0), fine=((-0.5, 1.5), (-0.8, 0.8)))
    faces = {f: boundary.Wall() for f in ("x_low", "x_high", "y_low", "y_high")}
    plate = Body("plate", Plate.rectangular(1.2 * delta, 1.0, -10.0, 10.0, 0.5),
                 ImpulsiveStart(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0))
    dec = SerialDecomposition(g)
    bc = boundary.BoundaryConditions(dec, faces)
    ibm = Kim2001Forcing(dec, [plate])
    ts = timestepper.TimeStepper(dec, bc, 100.0, forcing=ibm)
    st = FlowState.zeros(g)
    leaks, divs = [], []
    for _ in range(100):
        ts.step(st, dt)
        leak, rows = _plate_leak(ibm, st, g)
        leaks.append(leak)
        divs.append(ts.max_divergence(st))
    assert rows >= 18
    assert np.mean(leaks[50:]) < 0.01 * 1.0 * 1.0
    fx = np.mean([r.force[0] for r in ibm.forces.history["plate"][50:]])
    assert fx < -0.5   # the fluid resists the motion (C_D = 2|F|/(U^2 c) > 1)
    assert max(divs) < 1e-10
