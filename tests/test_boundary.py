"""Boundary-condition objects: ghost values, the [boundary] checks, inflow, convective outflow flux balance."""
import math

import numpy as np
import pytest

from conftest import make_grid, poisson_for
from ibm_solver.casefile import flow
from ibm_solver.ns.boundary import (FACES, KINDS, BoundaryConditions, ConvectiveOutflow, Inflow, Periodic,
                                    Symmetry, Wall, face_name)
from ibm_solver.errors import CaseError
from ibm_solver.ns.grid import uniform_nodes
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.state import FlowState
from ibm_solver.ns.timestepper import TimeStepper

pytestmark = pytest.mark.usefixtures("single_thread")


def box_grid(nx=6, ny=5, nz=4):
    rng = np.random.default_rng(3)

    def nodes(n):
        return np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, n))])

    return make_grid(nodes(nx), nodes(ny), nodes(nz), periodic=(False, False, False))


def random_state(grid, seed=0):
    s = FlowState.zeros(grid)
    rng = np.random.default_rng(seed)
    for a in (s.u, s.v, s.w, s.p):
        a[...] = rng.standard_normal(a.shape)
    return s


def test_wall_ghosts_put_the_wall_velocity_on_the_face():
    grid = box_grid()
    bc = BoundaryConditions(SerialDecomposition(grid), {
        "x_low": Wall(), "x_high": Wall(), "y_low": Wall(), "y_high": Wall(velocity=(0.7, 0.0, -0.2)),
        "z_low": Wall(), "z_high": Wall()})
    s = random_state(grid)
    bc.fill_velocity_halos(s, 0.0)
    nx, ny, nz = grid.shape
    inner = slice(1, -1)
    # lid: tangential u and w averaged across the face equal the wall velocity; normal v = 0 on the face
    np.testing.assert_allclose(0.5 * (s.u[inner, ny, inner] + s.u[inner, ny + 1, inner]), 0.7, atol=1e-14)
    w_faces = slice(1, nz)  # w unknowns along z (faces 0 and nz are the z walls)
    np.testing.assert_allclose(0.5 * (s.w[inner, ny, w_faces] + s.w[inner, ny + 1, w_faces]), -0.2, atol=1e-14)
    assert np.all(s.v[inner, ny, inner] == 0.0)
    # resting walls: tangential ghosts mirror with opposite sign, normal faces are zero
    np.testing.assert_allclose(s.v[0, inner, inner], -s.v[1, inner, inner], atol=1e-14)
    assert np.all(s.u[0, inner, inner] == 0.0) and np.all(s.u[nx, inner, inner] == 0.0)
    assert np.all(s.w[inner, inner, 0] == 0.0)
    np.testing.assert_allclose(s.u[inner, 0, inner], -s.u[inner, 1, inner], atol=1e-14)


def test_symmetry_ghosts_have_zero_normal_gradient_and_zero_normal_velocity():
    grid = box_grid()
    faces = {name: Wall() for name in ("x_low", "x_high", "y_low", "y_high", "z_low")}
    faces["z_high"] = Symmetry()
    bc = BoundaryConditions(SerialDecomposition(grid), faces)
    s = random_state(grid)
    bc.fill_velocity_halos(s, 0.0)
    nz = grid.shape[2]
    inner = slice(1, -1)
    assert np.all(s.w[:, :, nz] == 0.0)
    np.testing.assert_array_equal(s.u[inner, inner, nz + 1], s.u[inner, inner, nz])
    np.testing.assert_array_equal(s.v[inner, inner, nz + 1], s.v[inner, inner, nz])
    assert bc.ghost_sign(0, 2, 1) == 1 and bc.ghost_sign(0, 2, 0) == -1 and bc.ghost_sign(2, 2, 1) == 0


def test_periodic_axis_wraps_and_validation_errors_name_the_face():
    nodes = uniform_nodes(0.0, 1.0, 4)
    grid = make_grid(nodes, nodes, nodes, periodic=(True, False, False))
    walls = {name: Wall() for name in ("y_low", "y_high", "z_low", "z_high")}
    bc = BoundaryConditions(SerialDecomposition(grid), dict(walls, x_low=Periodic(), x_high=Periodic()))
    s = random_state(grid)
    bc.fill_velocity_halos(s, 0.0)
    np.testing.assert_array_equal(s.v[0], s.v[4])
    np.testing.assert_array_equal(s.u[5], s.u[1])
    assert bc.unknown_range(0) == (1, 4) and bc.unknown_range(1) == (1, 3)
    nonper = make_grid(nodes, nodes, nodes, periodic=(False, False, False))
    with pytest.raises(CaseError) as e:
        BoundaryConditions(SerialDecomposition(nonper), dict(walls, x_low=Wall()))
    assert e.value.key == "boundary.x_high" and "missing" in e.value.message


def validated_grid(periodic_x: bool) -> dict:
    axis = {"kind": "uniform", "range": [0.0, 1.0], "cells": 4}
    return flow.check_grid({"x": dict(axis, periodic=periodic_x), "y": axis, "z": axis})


@pytest.mark.parametrize("periodic_x, table, key, words", [
    (True, {"x_low": {"kind": "periodic"}, "x_high": {"kind": "wall"}}, "boundary.x_high.kind", "is periodic"),
    (False, {"x_low": {"kind": "periodic"}, "x_high": {"kind": "wall"}}, "boundary.x_low.kind", "periodic = true"),
    (False, {"x_low": {"kind": "periodic"}, "x_high": {"kind": "periodic"}}, "boundary.x_low.kind",
     "periodic = true"),
    (False, {"top": {"kind": "wall"}}, "boundary.top", "unknown"),
    (False, {"x_low": {"kind": "wall", "velocity": [1.0, 0.0, 0.0]}}, "boundary.x_low.velocity", "tangentially"),
    (False, {"x_high": {"kind": "convective_outflow", "speed": -1.0}}, "boundary.x_high.speed", "allowed"),
    (False, {"x_low": {"kind": "inflow", "velocity": [1.0, math.nan, 0.0]}}, "boundary.x_low.velocity[1]",
     "finite"),
    (False, {"x_low": {"kind": "inflow", "velocity": [1.0, 0.0]}}, "boundary.x_low.velocity", "3 elements"),
    (False, {"x_low": {"kind": "slip"}}, "boundary.x_low.kind", "convective_outflow"),
])
def test_boundary_section_errors_name_the_face(periodic_x, table, key, words):
    with pytest.raises(CaseError) as e:
        flow.check_boundary(table, validated_grid(periodic_x))
    assert e.value.key == key and words in e.value.message


def test_face_names_and_kind_registry_are_shared_with_the_case_file():
    assert [face_name(a, s) for a in range(3) for s in range(2)] == list(FACES)
    assert flow.BOUNDARY_KINDS == tuple(KINDS) and set(flow.BOUNDARY_SPECS) == set(KINDS)
    assert all(KINDS[k].kind == k for k in KINDS)


def test_from_section_builds_each_kind_from_its_case_file_keys():
    table = {"x_low": {"kind": "inflow", "velocity": [1.0, 0.2, 0.0]}, "x_high": {"kind": "convective_outflow"},
             "y_low": {"kind": "symmetry"}, "y_high": {"kind": "wall", "velocity": [0.5, 0.0, 0.0]}}
    section = flow.check_boundary(table, validated_grid(False))
    nodes = uniform_nodes(0.0, 1.0, 4)
    bc = BoundaryConditions.from_section(SerialDecomposition(make_grid(nodes, nodes, nodes)), section)
    assert bc.faces == {"x_low": Inflow(velocity=(1.0, 0.2, 0.0)), "x_high": ConvectiveOutflow(speed=None),
                        "y_low": Symmetry(), "y_high": Wall(velocity=(0.5, 0.0, 0.0)),
                        "z_low": Wall(), "z_high": Wall()}
    assert bc.has_outflow and bc.ghost_sign(1, 0, 0) == -1 and bc.ghost_sign(0, 1, 0) == 1
    # a 2D grid (one periodic cell in z): the z faces are periodic and not physical faces of the block
    section_2d = dict(section, z_low={"kind": "periodic"}, z_high={"kind": "periodic"})
    bc_2d = BoundaryConditions.from_section(SerialDecomposition(make_grid(nodes, nodes)), section_2d)
    assert bc_2d.faces["z_low"] == Periodic() and bc_2d.closed[2] == (False, False)


def channel(nx=24, ny=8, inflow=Inflow(velocity=(1.0, 0.0, 0.0)), outflow=ConvectiveOutflow()):
    x = np.linspace(0.0, 4.0, nx + 1)
    y = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, ny + 1))  # clustered at the walls
    grid = make_grid(x, y)
    d = SerialDecomposition(grid)
    bc = BoundaryConditions(d, {"x_low": inflow, "x_high": outflow, "y_low": Wall(), "y_high": Wall()})
    return grid, bc, TimeStepper(d, bc, 50.0, poisson=poisson_for(d))


def test_inflow_callable_is_evaluated_on_each_components_points():
    def profile(t, y, z):
        return (1.0 + 0.5 * math.sin(t)) * 4.0 * y * (1.0 - y), 0.1 * y, 0.0 * y

    grid, bc, _ = channel(inflow=Inflow(velocity=profile))
    s = FlowState.zeros(grid)
    bc.fill_velocity_halos(s, 0.8)
    yc, yf = grid.y.centres, grid.y.faces
    np.testing.assert_allclose(s.u[0, 1:-1, 1], ((1 + 0.5 * math.sin(0.8)) * 4 * yc * (1 - yc))[1:-1], atol=1e-14)
    # tangential v: the average of ghost and first interior point equals the inflow value on the face
    ny = grid.shape[1]  # v unknowns 1..ny-1 (faces 0 and ny are the walls)
    np.testing.assert_allclose(0.5 * (s.v[0, 1:ny, 1] + s.v[1, 1:ny, 1]), 0.1 * yf[1:ny], atol=1e-14)


def test_convective_outflow_balances_the_inflow_and_advects_with_the_given_speed():
    grid, bc, ts = channel(outflow=ConvectiveOutflow(speed=1.0))
    s = FlowState.zeros(grid)
    nx = grid.shape[0]
    s.u[1:nx + 1, 1:-1, 1] = 0.3  # interior at rest-ish; the outflow face starts at 0.3 as well
    s.u[nx - 1, 1:-1, 1] = 0.8
    bc.fill_velocity_halos(s, 0.0)
    dt_sub = 0.01
    face_before, inner = s.u[nx].copy(), s.u[nx - 1].copy()
    bc.prepare_substep(s.u, s.v, s.w, 0.0, dt_sub, dt_sub)
    bc.apply_boundary_faces(s.u, s.v, s.w)
    advected = face_before - dt_sub * 1.0 / grid.x.cell_width[nx] * (face_before - inner)
    shift = s.u[nx, 1:-1, 1] - advected[1:-1, 1]
    np.testing.assert_allclose(shift, shift[0], atol=1e-14)  # a uniform flux correction...
    assert abs(bc.net_outflow(s.u, s.v, s.w)) < 1e-13  # ...that makes outflow equal to inflow
    assert shift[0] != 0.0


def test_channel_with_convective_outflow_keeps_mass_balance_and_divergence_free():
    def ramp(t, y, z):
        return min(1.0, 2.0 * t) * 6.0 * y * (1.0 - y), 0.0 * y, 0.0 * y

    grid, bc, ts = channel(inflow=Inflow(velocity=ramp))
    s = FlowState.zeros(grid)
    dt = 0.02
    for _ in range(60):
        ts.step(s, dt)
        assert abs(bc.net_outflow(s.u, s.v, s.w)) < 1e-12
        assert ts.max_divergence(s) * grid.min_spacing() < 1e-12
    nx = grid.shape[0]
    widths, yc = grid.y.cell_width[1:-1], grid.y.centres[1:-1]
    outflow_flux = float(np.sum(s.u[nx, 1:-1, 1] * widths))
    inflow_flux = float(np.sum(6.0 * yc * (1.0 - yc) * widths))
    assert outflow_flux == pytest.approx(inflow_flux, rel=1e-12)
    assert np.all(s.u[nx, 1:-1, 1] > 0.0)
