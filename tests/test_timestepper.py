"""Time stepper: coefficients, divergence per substep on 3D stretched wall-bounded grids, forcing-hook
identity rows, CFL helpers, timers, and no field-size allocation inside step()."""
import math
import tracemalloc

import numpy as np
import pytest

from conftest import make_grid, poisson_for
from ibm_solver.ns.boundary import BoundaryConditions, Symmetry, Wall
from ibm_solver.ns.body_hook import NoBodies
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.state import FlowState
from ibm_solver.ns.rk3 import RK3_COEFFICIENTS
from ibm_solver.ns.timestepper import STAGES, TimeStepper

pytestmark = pytest.mark.usefixtures("single_thread")


def test_rk3_coefficients_are_consistent():
    g, z, a = RK3_COEFFICIENTS.gamma, RK3_COEFFICIENTS.zeta, RK3_COEFFICIENTS.alpha
    assert sum(2 * x for x in a) == pytest.approx(1.0, abs=1e-15)
    for k in range(3):
        assert g[k] + z[k] == pytest.approx(2 * a[k], abs=1e-15)
    assert z[0] == 0.0 and "Le & Moin" in RK3_COEFFICIENTS.source


def stretched(n, lo=0.0, hi=1.0, a=0.6):
    s = np.linspace(0.0, 1.0, n + 1)
    return lo + (hi - lo) * (s - a * np.sin(2 * np.pi * s) / (2 * np.pi))


def box_case(forcing=None, poisson=None, reynolds=200.0):
    """A 3D lid-driven box on stretched grids, symmetry at z_high, walls elsewhere."""
    grid = make_grid(stretched(12), stretched(10, 0.0, 0.8), stretched(8, 0.0, 0.6), periodic=(False,) * 3)
    d = SerialDecomposition(grid)
    bc = BoundaryConditions(d, {"x_low": Wall(), "x_high": Wall(), "y_low": Wall(),
                                "y_high": Wall(velocity=(1.0, 0.0, 0.3)), "z_low": Wall(), "z_high": Symmetry()})
    ts = TimeStepper(d, bc, reynolds, poisson=poisson if poisson is not None else poisson_for(d), forcing=forcing)
    return grid, bc, ts


class Spy(NoBodies):
    def __init__(self):
        self.stepper, self.divergence, self.calls = None, [], []

    def begin_substep(self, k, t_k, dt, state, convection=None):
        self.calls.append(("begin", k, t_k))

    def end_substep(self, k, state, convection):
        self.calls.append(("end", k, state.t))
        self.divergence.append(self.stepper.max_divergence(state))


def test_divergence_round_off_after_every_substep_3d_stretched_walls_and_symmetry():
    spy = Spy()
    grid, bc, ts = box_case(forcing=spy)
    spy.stepper = ts
    s = FlowState.zeros(grid)
    rng = np.random.default_rng(2)
    s.u[...] = 0.2 * rng.standard_normal(s.u.shape)  # not solenoidal at the start
    dt = 0.02
    for _ in range(5):
        ts.step(s, dt)
    assert len(spy.divergence) == 15
    u_scale = max(np.abs(a).max() for a in (s.u, s.v, s.w))
    assert max(spy.divergence) * grid.min_spacing() / u_scale <= 1e-10
    assert s.step == 5 and s.t == pytest.approx(5 * dt)
    # substep times t_k = t + 2 (alpha_1 + ... + alpha_k) dt, the last one exactly t + dt
    begins = [c for c in spy.calls if c[0] == "begin"][:3]
    assert [c[2] for c in begins] == pytest.approx([8 / 15 * dt, 2 / 3 * dt, dt])
    assert np.abs(s.w).max() > 1e-3  # the lid's w component drives a 3D flow


class FixPoints(NoBodies):
    """A forcing hook that holds u = 0.25 at a few x-faces (identity rows in the sweeps)."""

    def __init__(self, shape):
        self.mask = np.zeros(shape, dtype=bool)
        self.mask[5, 3:6, 2:5] = True

    def force_component(self, comp, increment, u_prev):
        if comp != 0:
            return None
        increment[self.mask] = 0.25 - u_prev[self.mask]
        return self.mask


class CapturePredictor:
    """Poisson wrapper that records the predicted u at the moment of the Poisson solve."""

    def __init__(self, inner):
        self.inner, self.state, self.seen = inner, None, []

    def solve(self, rhs, out):
        self.seen.append(self.state.u.copy())
        self.inner.solve(rhs, out)


def test_hook_identity_rows_make_the_predictor_hit_the_target():
    grid = make_grid(stretched(12), stretched(10, 0.0, 0.8), stretched(8, 0.0, 0.6), periodic=(False,) * 3)
    hook = FixPoints(grid.array_shape)
    capture = CapturePredictor(poisson_for(SerialDecomposition(grid)))
    grid, bc, ts = box_case(forcing=hook, poisson=capture)
    s = FlowState.zeros(grid)
    capture.state = s
    ts.step(s, 0.02)
    assert len(capture.seen) == 3
    for u_hat in capture.seen:
        np.testing.assert_allclose(u_hat[hook.mask], 0.25, atol=1e-14)
    # without identity rows the sweeps would have spread the target to the neighbours
    assert abs(capture.seen[0][5, 2, 3]) < 0.25 and capture.seen[0][5, 2, 3] != 0.0


def test_cfl_helpers_timers_and_inviscid_construction():
    grid, bc, ts = box_case()
    s = FlowState.zeros(grid)
    assert ts.dt_for_cfl(s, 0.8) == math.inf
    s.u[...] = 0.3
    bc.fill_velocity_halos(s, 0.0)
    dt = ts.dt_for_cfl(s, 0.8)
    assert ts.cfl(s, dt) == pytest.approx(0.8)
    ts.step(s, 0.01)
    assert set(ts.stage_seconds) == set(STAGES)
    assert ts.stage_seconds["poisson"] > 0.0 and ts.stage_seconds["viscous"] > 0.0
    ts.reset_timers()
    assert all(v == 0.0 for v in ts.stage_seconds.values())
    _, _, inviscid = box_case(reynolds=math.inf)
    s2 = FlowState.zeros(grid)
    inviscid.step(s2, 0.01)
    assert inviscid.stage_seconds["viscous"] >= 0.0 and np.isfinite(s2.u).all()


class NullPoisson:
    def solve(self, rhs, out):
        out[1:-1, 1:-1, 1:-1] = 0.0


def test_step_allocates_no_field_sized_arrays():
    """With the Poisson solve stubbed out, one step() must not allocate (traced) memory of the size of
    a field array: all work arrays come from __init__."""
    grid = make_grid(stretched(40), stretched(36), stretched(32), periodic=(False,) * 3)
    d = SerialDecomposition(grid)
    bc = BoundaryConditions(d, {f: Wall() for f in ("x_low", "x_high", "y_low", "y_high", "z_low")}
                            | {"z_high": Wall(velocity=(1.0, 0.0, 0.0))})
    ts = TimeStepper(d, bc, 100.0, poisson=NullPoisson())
    s = FlowState.zeros(grid)
    ts.step(s, 0.01)  # compile and warm up
    field_bytes = s.u.nbytes
    tracemalloc.start()
    ts.step(s, 0.01)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < field_bytes / 4, (peak, field_bytes)


class ThreadSpy(NoBodies):
    """Records numba's thread count seen inside step()."""

    def __init__(self):
        self.threads = []

    def begin_substep(self, k, t_k, dt, state, convection=None):
        import numba
        self.threads.append(numba.get_num_threads())


def test_small_grids_step_on_one_thread_and_the_callers_count_is_restored():
    import numba
    from ibm_solver.ns.timestepper import PARALLEL_MIN_CELLS
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    spy = ThreadSpy()
    grid, bc, ts = box_case(forcing=spy)
    assert grid.cells < PARALLEL_MIN_CELLS and ts.threads == 1
    numba.set_num_threads(2)
    ts.step(FlowState.zeros(grid), 0.01)
    assert spy.threads == [1, 1, 1] and numba.get_num_threads() == 2
    spy2 = ThreadSpy()
    d = SerialDecomposition(grid)
    explicit = TimeStepper(d, bc, 200.0, poisson=poisson_for(d), forcing=spy2, threads=2)
    numba.set_num_threads(1)
    explicit.step(FlowState.zeros(grid), 0.01)
    assert spy2.threads == [2, 2, 2] and numba.get_num_threads() == 1
    with pytest.raises(ValueError):
        TimeStepper(d, bc, 200.0, poisson=poisson_for(d), threads=0)


def test_fused_y_z_sweeps_give_the_separate_sweeps_result():
    """Forcing the separate y and z sweeps (as when z-face boundary data must be folded in between)
    gives the same step as the fused y+z pass, with and without identity rows."""
    for forcing in (None, "fix"):
        results = []
        for fuse in (True, False):
            grid = make_grid(stretched(12), stretched(10, 0.0, 0.8), stretched(8, 0.0, 0.6),
                             periodic=(False,) * 3)
            hook = FixPoints(grid.array_shape) if forcing else None
            grid, bc, ts = box_case(forcing=hook)
            if not fuse:
                bc.has_boundary_increments = lambda comp, axis: True
            s = FlowState.zeros(grid)
            s.u[...] = 0.1 * np.random.default_rng(5).standard_normal(s.u.shape)
            for _ in range(2):
                ts.step(s, 0.02)
            results.append(s)
        fused, separate = results
        for a, b in ((fused.u, separate.u), (fused.v, separate.v), (fused.w, separate.w), (fused.p, separate.p)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
        assert np.abs(fused.w).max() > 1e-3
