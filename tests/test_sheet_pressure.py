"""A sheet's pressure force along its normal (immersed/control_volume.py, module doc): the projection of each
point's pressure term, what it leaves out (``line_force``), and the pressure term itself."""
import numpy as np
import pytest

from ibm_solver.immersed import Body, Kim2001Forcing, Sheet
from ibm_solver.immersed.control_volume import ControlVolumeForces
from ibm_solver.immersed.kernels import face_pressure_gradient
from ibm_solver.ns import boundary, timestepper
from ibm_solver.ns.grid import Axis, Grid, stretched_nodes
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.rk3 import SUBSTEPS
from ibm_solver.ns.state import FlowState

from test_forces import _points
from test_immersed_points import SpinningMotion


def _sheet_body(strips=None):
    return Body("w", Sheet(0.0, 0.0, 1.0, lambda z: 0.4 + 0.0 * z, lambda z: 0.2 + 0.0 * z),
                SpinningMotion([0.1, 0.0, 0.0], [0.2, -0.1, 0.3], [0.1, 0.2, 0.3]),
                torque_point=np.array([0.0, 0.0, 0.0]), strip_edges=strips)


def test_projection_keeps_the_normal_part_and_line_force_holds_the_rest():
    """Synthetic points of one component: the projected record plus line_force/torque/power equals the record
    without projection; line_force is tangential; the projected part is along n and the strips add up; with
    the layer terms the record adds up to -sum f dV."""
    rng = np.random.default_rng(3)
    n = np.array([0.6, 0.8, 0.0])
    R, x0 = np.eye(3), np.array([0.1, -0.2, 0.0])
    for comp in range(3):
        xyz = rng.uniform(0.0, 1.0, (7, 3))
        pts = _points(comp, xyz, rng.normal(size=7), rng.uniform(0.1, 0.2, 7))
        f, ub, ua = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
        gp, vn = rng.normal(size=7), rng.normal(size=7)
        plain = ControlVolumeForces([_sheet_body(np.array([0.0, 0.5, 1.0]))])
        plain.add(0, 0, pts, f, ub, ua, ua, None, 0.1, (R, x0))
        proj = ControlVolumeForces([_sheet_body(np.array([0.0, 0.5, 1.0]))])
        proj.add(0, 0, pts, f, ub, ua, ua, None, 0.1, (R, x0), (gp, n, vn))
        a, b = plain.finish_step(1.0, 1)[0], proj.finish_step(1.0, 1)[0]
        np.testing.assert_allclose(b.force + b.line_force, a.force, atol=1e-13)
        np.testing.assert_allclose(b.torque + b.line_torque, a.torque, atol=1e-13)
        assert b.power + b.line_power == pytest.approx(a.power, abs=1e-13)
        assert abs(b.line_force @ n) < 1e-13 and np.linalg.norm(b.line_force) > 1e-3
        np.testing.assert_allclose(b.strips.sum(axis=0), b.force, atol=1e-13)
        np.testing.assert_allclose(b.strip_power.sum(), b.power, atol=1e-13)
        # the force without the pressure term is unchanged; the pressure term is n_c sum(gp dV) along n
        w = gp * pts.volume
        e = np.zeros(3)
        e[comp] = 1.0
        np.testing.assert_allclose(b.force - a.force, n * n[comp] * w.sum() - e * w.sum(), atol=1e-13)
        assert b.power - a.power == pytest.approx(-n[comp] * np.dot(w, vn) + np.dot(pts.body_velocity, w), abs=1e-13)
        # the layer terms: -(du/dt + gamma N) dV, so that force + line_force + layer_force = -sum f dV
        momentum = ((ua - ub) / 0.1 + SUBSTEPS[0].gamma * ua) * pts.volume
        np.testing.assert_allclose(b.layer_force, -e * momentum.sum(), atol=1e-13)
        np.testing.assert_allclose(b.force + b.line_force + b.layer_force, -e * np.sum(f * pts.volume), atol=1e-12)
        assert b.power + b.line_power + b.layer_power == pytest.approx(np.dot(pts.body_velocity, f * pts.volume),
                                                                      abs=1e-12)


class TiltedTranslation:
    """A fixed tilted pose moving at constant velocity: the sheet's normal does not turn."""

    def __init__(self, v):
        a, b = 0.5, 0.3
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        self.R = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
            [[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
        self.v = np.asarray(v, float)

    def pose(self, t):
        return self.R, self.v * t

    def velocity(self, t):
        return self.v, np.zeros(3)


def _spinning_sheet_run(steps=3, motion=None):
    nodes = stretched_nodes((-1.5, 1.5), (-0.8, 0.8), 0.1, 1.1)
    g = Grid(Axis(nodes), Axis(nodes), Axis(nodes))
    faces = {f: boundary.Wall() for f in ("x_low", "x_high", "y_low", "y_high", "z_low", "z_high")}
    sheet = Sheet(0.0, -0.5, 0.5, lambda z: 0.6 + 0.0 * z, lambda z: 0.3 + 0.0 * z)
    motion = motion or SpinningMotion([0.0, 0.0, 0.0], [0.4, 1.3, -0.6], [0.05, -0.03, 0.02])
    body = Body("w", sheet, motion, torque_point=np.zeros(3))
    dec = SerialDecomposition(g)
    bc = boundary.BoundaryConditions(dec, faces)
    ibm = Kim2001Forcing(dec, [body])
    ts = timestepper.TimeStepper(dec, bc, 500.0, forcing=ibm)
    st = FlowState.zeros(g)
    for _ in range(steps):
        ts.step(st, 0.02)
    return ibm, st, g


def test_spinning_sheet_pressure_force_is_normal_and_momentum_balance_is_kept():
    """A sheet started from rest: F + F_lines (and the torque and power) is the unprojected momentum balance
    of the same run; with a normal that does not turn, F_lines is tangential to the sheet and not small."""
    ibm, st, g = _spinning_sheet_run(motion=TiltedTranslation([0.3, 1.1, -0.4]))
    rec = ibm.forces.last_records[0]
    n = ibm._pose[0][0][:, 0]
    assert abs(rec.line_force @ n) < 1e-12 * np.linalg.norm(rec.force)
    assert np.linalg.norm(rec.line_force) > 1e-3 * np.linalg.norm(rec.force)
    ibm, st, g = _spinning_sheet_run()
    rec = ibm.forces.last_records[0]
    # the same run with the projection switched off records force + line_force
    ibm2, _, _ = _spinning_sheet_run_without_projection()
    rec2 = ibm2.forces.last_records[0]
    np.testing.assert_allclose(rec.force + rec.line_force, rec2.force, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(rec.torque + rec.line_torque, rec2.torque, rtol=1e-10, atol=1e-12)
    assert rec.power + rec.line_power == pytest.approx(rec2.power, rel=1e-10, abs=1e-12)


def _spinning_sheet_run_without_projection():
    original = Kim2001Forcing.sheet_pressure_terms
    Kim2001Forcing.sheet_pressure_terms = lambda self, ib, c, k, p: None
    try:
        return _spinning_sheet_run()
    finally:
        Kim2001Forcing.sheet_pressure_terms = original


def test_face_pressure_gradient_of_a_linear_field_and_the_gathered_term():
    """G_c p of p = a . x on a stretched grid is a_c at every face; the pressure term the forcing gathers at
    the end of substep k is -2 alpha_k G_c p^k at the sheet's points, with V . n of the rigid motion."""
    ibm, st, g = _spinning_sheet_run(steps=1)
    a = np.array([0.3, -1.1, 0.7])
    cx, cy, cz = (ax.centres for ax in g.axes)
    st.p[...] = a[0] * cx[:, None, None] + a[1] * cy[None, :, None] + a[2] * cz[None, None, :]
    for c in range(3):
        pts = ibm.points[0][c]
        gp = face_pressure_gradient(st.p, c, pts.ijk, g.axes[c].face_spacing)
        np.testing.assert_allclose(gp, a[c], rtol=1e-12)
    for c in range(3):
        gp, n, vn = ibm.sheet_pressure_terms(0, c, 1, st.p)
        np.testing.assert_allclose(gp, -SUBSTEPS[1].two_alpha * a[c], rtol=1e-12)
        R, x0 = ibm._pose[0]
        v0, om = ibm._motion[0]
        V = v0 + np.cross(om, ibm.points[0][c].xyz - x0)
        np.testing.assert_allclose(vn, V @ R[:, 0], rtol=1e-12, atol=1e-14)
