"""Taylor-Green vortices: spatial and temporal order, divergence after every substep, inviscid energy
conservation of the convective operator, and the early-time energy decay of the 3D vortex."""
import math

import numpy as np
import pytest

from conftest import (make_grid, periodic_stretched_nodes, poisson_for, streamfunction_state_2d,
                      taylor_green_2d)
from ibm_solver.ns.boundary import BoundaryConditions
from ibm_solver.ns.body_hook import NoBodies
from ibm_solver.ns.grid import uniform_nodes
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.state import FlowState
from ibm_solver.ns.timestepper import TimeStepper

pytestmark = pytest.mark.usefixtures("single_thread")


def periodic_stepper(grid, reynolds, forcing=None):
    d = SerialDecomposition(grid)
    return TimeStepper(d, BoundaryConditions(d, {}), reynolds, poisson=poisson_for(d), forcing=forcing)


def periodic_grid_2d(n, eps):
    nodes = periodic_stretched_nodes(n, eps)
    return make_grid(nodes, nodes, periodic=(True, True, True))


def taylor_green_error(n, eps, reynolds=10.0, dt=0.01, t_end=0.5):
    grid = periodic_grid_2d(n, eps)
    ts = periodic_stepper(grid, reynolds)
    s = taylor_green_2d(grid)
    for _ in range(int(round(t_end / dt))):
        ts.step(s, dt)
    exact = taylor_green_2d(grid, t=s.t, nu=1.0 / reynolds)
    inner = (slice(1, -1), slice(1, -1), 1)
    return max(np.abs(s.u - exact.u)[inner].max(), np.abs(s.v - exact.v)[inner].max())


@pytest.mark.parametrize("eps", [0.0, 0.3])
def test_taylor_green_spatial_order_two(eps):
    """Uniform and smoothly stretched periodic grids (x_i = s_i + eps sin s_i): order 2 in space."""
    errors = [taylor_green_error(n, eps) for n in (16, 32, 64)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(o > 1.85 for o in orders), (errors, orders)


def run_to(grid, reynolds, state_factory, dt, t_end):
    ts = periodic_stepper(grid, reynolds)
    s = state_factory(grid)
    for _ in range(int(round(t_end / dt))):
        ts.step(s, dt)
    assert s.t == pytest.approx(t_end, rel=1e-12)
    return s


@pytest.mark.parametrize("eps, field", [(0.0, "taylor_green"), (0.2, "streamfunction")])
def test_temporal_order_at_least_two(eps, field):
    """Fixed grid, dt halved: the velocity error against a small-dt solution on the same grid (which
    removes the spatial error) falls at least as dt^2.  Taylor-Green on the uniform grid, and a
    general divergence-free field on a stretched grid.  Error floor: the reference (dt = 1/320) error,
    orders of magnitude below the compared errors."""
    grid = periodic_grid_2d(32, eps)
    factory = taylor_green_2d if field == "taylor_green" else streamfunction_state_2d
    reference = run_to(grid, 10.0, factory, 1.0 / 320, 1.0)
    errors = []
    for dt in (0.2, 0.1, 0.05):
        s = run_to(grid, 10.0, factory, dt, 1.0)
        errors.append(np.abs(s.u - reference.u)[1:-1, 1:-1].max())
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(o > 1.9 for o in orders), (errors, orders)


class DivergenceSpy(NoBodies):
    """A no-body forcing hook that records max |D u| after every substep."""

    def __init__(self):
        self.stepper = None
        self.after_substep = []

    def end_substep(self, k, state, convection):
        self.after_substep.append(self.stepper.max_divergence(state))


def test_divergence_round_off_after_every_substep_on_stretched_periodic_grid():
    grid = periodic_grid_2d(24, 0.4)
    spy = DivergenceSpy()
    ts = periodic_stepper(grid, 100.0, forcing=spy)
    spy.stepper = ts
    s = streamfunction_state_2d(grid)
    rng = np.random.default_rng(1)
    s.u[1:-1, 1:-1, 1] += 0.3 * rng.standard_normal(grid.shape[:2])  # not solenoidal at the start
    dt = 0.5 * ts.dt_for_cfl(s, 1.0)
    for _ in range(4):
        ts.step(s, dt)
    assert len(spy.after_substep) == 12
    u_scale = max(np.abs(s.u).max(), np.abs(s.v).max())
    assert max(spy.after_substep) * grid.min_spacing() / u_scale <= 1e-10


def test_inviscid_kinetic_energy_drift_falls_with_dt_at_the_rk3_rate():
    """Re = inf on a uniform periodic grid: the convective operator conserves energy, so the only drift
    is the time-integration error of RK3 on a skew-symmetric system, O(dt^3) over a fixed time."""
    grid = periodic_grid_2d(32, 0.0)
    ts = periodic_stepper(grid, math.inf)
    drifts = []
    for dt in (0.05, 0.025, 0.0125):
        s = streamfunction_state_2d(grid)
        ts.bc.fill_velocity_halos(s, 0.0)
        e0 = ts.kinetic_energy(s)
        for _ in range(int(round(1.0 / dt))):
            ts.step(s, dt)
        drifts.append(abs(ts.kinetic_energy(s) - e0) / e0)
    orders = [math.log2(drifts[i] / drifts[i + 1]) for i in range(2)]
    assert drifts[0] < 1e-3
    assert all(o > 2.7 for o in orders), (drifts, orders)


def test_taylor_green_3d_early_energy_decay_rate():
    """u = sin x cos y cos z, v = -cos x sin y cos z, w = 0 on a periodic [0, 2 pi]^3 box: the energy
    starts to decay as E0 exp(-6 nu t); the nonlinear correction is O(nu t^3) (the initial vortex
    stretching vanishes), far below the test tolerance at nu t = 0.02."""
    n = 24
    nodes = uniform_nodes(0.0, 2 * math.pi, n)
    grid = make_grid(nodes, nodes, nodes, periodic=(True, True, True))
    reynolds = 10.0
    ts = periodic_stepper(grid, reynolds)
    s = FlowState.zeros(grid)
    x, y, z = grid.x, grid.y, grid.z
    s.u[:] = np.sin(x.faces)[:, None, None] * np.cos(y.centres)[None, :, None] * np.cos(z.centres)[None, None, :]
    s.v[:] = -np.cos(x.centres)[:, None, None] * np.sin(y.faces)[None, :, None] * np.cos(z.centres)[None, None, :]
    ts.bc.fill_velocity_halos(s, 0.0)
    e0 = ts.kinetic_energy(s)
    assert e0 == pytest.approx((2 * math.pi) ** 3 / 8, rel=1e-12)
    dt, t_end = 0.01, 0.2
    for _ in range(int(round(t_end / dt))):
        ts.step(s, dt)
        assert ts.max_divergence(s) * grid.min_spacing() <= 1e-10
    decay = 1.0 - ts.kinetic_energy(s) / e0
    expected = 1.0 - math.exp(-6.0 * s.t / reynolds)
    assert decay == pytest.approx(expected, rel=0.02)
    assert np.abs(s.w).max() > 1e-4  # the z-momentum equation is active (w grows from the nonlinearity)
