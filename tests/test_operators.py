"""Discrete operators on stretched staggered grids: exactness, order, skew-symmetry, consistency."""
import math

import numpy as np
import pytest

from conftest import make_grid, periodic_stretched_nodes, streamfunction_state_2d
from ibm_solver.ns import operators as ops
from ibm_solver.ns.state import FlowState

pytestmark = pytest.mark.usefixtures("single_thread")


def random_nodes(n, seed):
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.7, n))]) / n


def spacing(grid):
    return tuple(a for ax in grid.axes for a in (ax.cell_width, ax.face_spacing))


def test_divergence_of_a_linear_field_is_exact_on_a_random_grid():
    grid = make_grid(random_nodes(7, 1), random_nodes(6, 2), random_nodes(5, 3), periodic=(False,) * 3)
    s = FlowState.zeros(grid)
    x, y, z = grid.x, grid.y, grid.z
    s.u[:] = 2.0 * x.faces[:, None, None] + 0 * y.centres[None, :, None] + z.centres[None, None, :]
    s.v[:] = -3.0 * y.faces[None, :, None] + x.centres[:, None, None] + 0 * z.centres[None, None, :]
    s.w[:] = 0.5 * z.faces[None, None, :] + 0 * x.centres[:, None, None] + y.centres[None, :, None]
    out = np.zeros(grid.shape)
    ops.divergence_at_centres(s.u, s.v, s.w, x.cell_width, y.cell_width, z.cell_width, out)
    np.testing.assert_allclose(out, -0.5, atol=1e-12)


def test_gradient_of_a_linear_pressure_and_normal_laplacian_of_a_quadratic_are_exact():
    grid = make_grid(random_nodes(8, 4), random_nodes(7, 5), random_nodes(6, 6), periodic=(False,) * 3)
    x, y, z = grid.x, grid.y, grid.z
    p = (3.0 * x.centres[:, None, None] - 2.0 * y.centres[None, :, None] + 5.0 * z.centres[None, None, :])
    for axis, (kernel, expected) in enumerate(((ops.gradient_at_x_faces, 3.0), (ops.gradient_at_y_faces, -2.0),
                                               (ops.gradient_at_z_faces, 5.0))):
        n = grid.axes[axis].n
        out = np.full(grid.array_shape, np.nan)
        kernel(p, grid.axes[axis].face_spacing, out, 1, n - 1)
        inner = [slice(1, -1)] * 3
        inner[axis] = slice(1, n)
        np.testing.assert_allclose(out[tuple(inner)], expected, atol=1e-11)
    # u = x^2 at x-faces: d2u/dx2 = 2 exactly on any grid (normal direction)
    u = np.broadcast_to(x.faces[:, None, None] ** 2, grid.array_shape).copy()
    out = np.zeros(grid.array_shape)
    ops.laplacian_at_x_faces(u, *spacing(grid), out, 1, x.n - 1)
    np.testing.assert_allclose(out[1:x.n, 1:-1, 1:-1], 2.0, rtol=1e-10)


def test_convection_and_laplacian_second_order_on_a_smoothly_stretched_periodic_grid():
    """u = sin x cos y, v = -cos x sin y: N(u) = (sin 2x / 2, sin 2y / 2), L u = -2 u."""
    errors = []
    for n in (16, 32, 64):
        nodes = periodic_stretched_nodes(n, 0.4)
        grid = make_grid(nodes, nodes, periodic=(True, True, True))
        x, y = grid.x, grid.y
        s = FlowState.zeros(grid)
        s.u[:] = (np.sin(x.faces)[:, None] * np.cos(y.centres)[None, :])[:, :, None]
        s.v[:] = (-np.cos(x.centres)[:, None] * np.sin(y.faces)[None, :])[:, :, None]
        nu, nv, lu = (np.zeros(grid.array_shape) for _ in range(3))
        ops.convection_at_x_faces(s.u, s.v, s.w, *spacing(grid), nu, 1, n)
        ops.convection_at_y_faces(s.u, s.v, s.w, *spacing(grid), nv, 1, n)
        ops.laplacian_at_x_faces(s.u, *spacing(grid), lu, 1, n)
        e_nu = np.abs(nu[1:-1, 1:-1, 1] - 0.5 * np.sin(2 * x.faces[1:-1])[:, None]).max()
        e_nv = np.abs(nv[1:-1, 1:-1, 1] - 0.5 * np.sin(2 * y.faces[1:-1])[None, :]).max()
        e_lu = np.abs(lu[1:-1, 1:-1, 1] + 2.0 * s.u[1:-1, 1:-1, 1]).max()
        errors.append((e_nu, e_nv, e_lu))
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 1.8), (errors, orders)


def test_convection_is_skew_symmetric_on_a_uniform_periodic_grid_and_zero_for_uniform_flow():
    nodes = np.linspace(0.0, 2 * math.pi, 25)
    grid = make_grid(nodes, nodes, periodic=(True, True, True))
    s = streamfunction_state_2d(grid)
    s.u[0], s.u[-1] = s.u[-2], s.u[1]
    s.v[:, 0], s.v[:, -1] = s.v[:, -2], s.v[:, 1]
    s.u[:, 0], s.u[:, -1] = s.u[:, -2], s.u[:, 1]
    s.v[0], s.v[-1] = s.v[-2], s.v[1]
    s.u[..., 0], s.u[..., 2] = s.u[..., 1], s.u[..., 1]
    s.v[..., 0], s.v[..., 2] = s.v[..., 1], s.v[..., 1]
    nu, nv = np.zeros(grid.array_shape), np.zeros(grid.array_shape)
    ops.convection_at_x_faces(s.u, s.v, s.w, *spacing(grid), nu, 1, 24)
    ops.convection_at_y_faces(s.u, s.v, s.w, *spacing(grid), nv, 1, 24)
    inner = (slice(1, -1), slice(1, -1), 1)
    energy_transfer = np.sum(s.u[inner] * nu[inner] + s.v[inner] * nv[inner])
    assert abs(energy_transfer) < 1e-12 * np.abs(nu).max() * nu[inner].size
    assert np.abs(nu).max() > 0.1
    s.u[:], s.v[:] = 0.7, -0.4
    ops.convection_at_x_faces(s.u, s.v, s.w, *spacing(grid), nu, 1, 24)
    assert np.abs(nu[inner]).max() < 1e-12


def test_poisson_operator_equals_divergence_of_gradient_with_closed_faces():
    grid = make_grid(random_nodes(7, 7), random_nodes(6, 8), random_nodes(5, 9), periodic=(False, True, False))
    rng = np.random.default_rng(0)
    phi = rng.standard_normal(grid.array_shape)
    ny = grid.y.n
    phi[:, 0], phi[:, ny + 1] = phi[:, ny], phi[:, 1]
    closed = (True, True, False, False, True, True)
    direct = np.zeros(grid.shape)
    ops.poisson_operator_at_centres(phi, *spacing(grid), closed, direct)
    g = [np.zeros(grid.array_shape) for _ in range(3)]  # G phi, zero on the closed boundary faces
    ops.gradient_at_x_faces(phi, grid.x.face_spacing, g[0], 1, grid.x.n - 1)
    ops.gradient_at_y_faces(phi, grid.y.face_spacing, g[1], 1, ny)
    ops.gradient_at_z_faces(phi, grid.z.face_spacing, g[2], 1, grid.z.n - 1)
    g[1][:, 0] = g[1][:, ny]
    composed = np.zeros(grid.shape)
    ops.divergence_at_centres(g[0], g[1], g[2], grid.x.cell_width, grid.y.cell_width, grid.z.cell_width, composed)
    np.testing.assert_allclose(direct, composed, rtol=1e-12, atol=1e-9)
    # pressure update p += phi - c L phi uses the same operator
    p = np.zeros(grid.array_shape)
    ops.pressure_update_at_centres(p, phi, *spacing(grid), closed, 0.3)
    np.testing.assert_allclose(p[1:-1, 1:-1, 1:-1], phi[1:-1, 1:-1, 1:-1] - 0.3 * direct, rtol=1e-12, atol=1e-9)


def end_of_step(s, q, grid, closed):
    """ops.end_of_step_sums of state ``s`` with the faces of a whole domain with ``closed`` ends."""
    sp = spacing(grid)
    weights = [ops.owned_face_weights(sp[2 * a], sp[2 * a + 1], 0 if closed[2 * a] else 1, grid.shape[a],
                                      closed[2 * a], closed[2 * a + 1]) for a in range(3)]
    out = np.zeros(4)
    ops.end_of_step_sums(s.u, s.v, s.w, s.p, q, grid.x.cell_width, grid.y.cell_width, grid.z.cell_width,
                         *weights, out)
    return out


def test_diagnostics_cfl_rate_kinetic_energy_and_divergence():
    nodes = np.linspace(0.0, 2.0, 9)
    grid = make_grid(nodes, np.linspace(0.0, 1.0, 5), periodic=(True, True, True))
    s = FlowState.zeros(grid)
    s.u[:] = 1.5
    s.v[:] = -0.5
    dx, dy = 0.25, 0.25
    rate = ops.max_convective_rate(s.u, s.v, s.w, grid.x.cell_width, grid.y.cell_width, grid.z.cell_width)
    assert rate == pytest.approx(1.5 / dx + 0.5 / dy)
    q = np.zeros(grid.shape)
    q[3, 2, 0] = 0.25
    checks = end_of_step(s, q, grid, (False,) * 6)
    assert checks[ops.END_OF_STEP_ENERGY] == pytest.approx(0.5 * (1.5 ** 2 + 0.5 ** 2) * 2.0 * 1.0 * 1.0)
    assert checks[ops.END_OF_STEP_RATE] == rate
    div = ops.max_abs_divergence_minus_source(s.u, s.v, s.w, q, grid.x.cell_width, grid.y.cell_width,
                                              grid.z.cell_width)
    assert div == pytest.approx(0.25) and checks[ops.END_OF_STEP_DIVERGENCE] == div


@pytest.mark.parametrize("closed", [(True,) * 6, (False, True, True, False, False, False), (True, False) * 3])
def test_end_of_step_sums_equal_the_single_checks_and_face_volume_sums(closed):
    grid = make_grid(random_nodes(7, 11), random_nodes(6, 12), random_nodes(5, 13), periodic=(False,) * 3)
    rng = np.random.default_rng(3)
    s = FlowState.zeros(grid)
    for a in (s.u, s.v, s.w, s.p):
        a[:] = rng.standard_normal(a.shape)
    q = rng.standard_normal(grid.shape)
    checks = end_of_step(s, q, grid, closed)
    dc = [ax.cell_width for ax in grid.axes]
    assert checks[ops.END_OF_STEP_RATE] == ops.max_convective_rate(s.u, s.v, s.w, *dc)
    assert checks[ops.END_OF_STEP_DIVERGENCE] == ops.max_abs_divergence_minus_source(s.u, s.v, s.w, q, *dc)
    np.testing.assert_allclose(checks[ops.END_OF_STEP_PRESSURE], s.p[1:-1, 1:-1, 1:-1].sum(), rtol=1e-13)
    # kinetic energy: u^2 times each face's control volume, face by face (faces 0..n of the normal axis;
    # face 0 and n only where that end is closed, with half a cell there)
    energy = 0.0
    for c, field in enumerate((s.u, s.v, s.w)):
        ax = grid.axes[c]
        n = ax.n
        lengths = ax.face_spacing[:n + 1].copy()
        lengths[0] = 0.5 * ax.cell_width[1] if closed[2 * c] else 0.0
        if closed[2 * c + 1]:
            lengths[n] = 0.5 * ax.cell_width[n]
        widths = [grid.axes[b].cell_width[1:-1] if b != c else lengths for b in range(3)]
        volume = widths[0][:, None, None] * widths[1][None, :, None] * widths[2][None, None, :]
        index = tuple(slice(0, grid.axes[b].n + 1) if b == c else slice(1, -1) for b in range(3))
        energy += 0.5 * np.sum(field[index] ** 2 * volume)
    np.testing.assert_allclose(checks[ops.END_OF_STEP_ENERGY], energy, rtol=1e-13)


def test_axis_metrics_rows_and_closed_faces():
    grid = make_grid(random_nodes(9, 3), random_nodes(7, 4), random_nodes(6, 5), periodic=(False, True, False))
    x = grid.x
    m = ops.axis_metrics(x.cell_width, x.face_spacing, closed_lo=True, closed_hi=True)
    n = x.n
    np.testing.assert_allclose(m[ops.RDC] * x.cell_width, 1.0, rtol=1e-15)
    np.testing.assert_allclose(m[ops.RDF] * x.face_spacing, 1.0, rtol=1e-15)
    # interpolation weights to face i sum to one and reproduce a linear function of the centres
    faces = slice(1, n)
    np.testing.assert_allclose((m[ops.A0] + m[ops.A1])[faces], 1.0, rtol=1e-14)
    c = x.centres
    np.testing.assert_allclose((m[ops.A0, 1:n] * c[1:n] + m[ops.A1, 1:n] * c[2:n + 1]), x.faces[1:n], rtol=1e-13)
    assert m[ops.PLO, 1] == 0.0 and m[ops.PHI, n] == 0.0
    np.testing.assert_array_equal(m[ops.PLO, 2:n + 1], m[ops.TLO, 2:n + 1])
    np.testing.assert_array_equal(m[ops.PHI, 1:n], m[ops.THI, 1:n])
    open_m = ops.axis_metrics(x.cell_width, x.face_spacing)
    assert open_m[ops.PLO, 1] == open_m[ops.TLO, 1] > 0.0 and open_m[ops.PHI, n] == open_m[ops.THI, n] > 0.0


def test_fused_explicit_increments_equal_the_per_component_kernels():
    grid = make_grid(random_nodes(8, 6), random_nodes(7, 7), random_nodes(6, 8), periodic=(False,) * 3)
    rng = np.random.default_rng(1)
    u, v, w, p = (rng.standard_normal(grid.array_shape) for _ in range(4))
    prev = [rng.standard_normal(grid.array_shape) for _ in range(3)]
    conv = [a.copy() for a in prev]
    inc = [np.zeros(grid.array_shape) for _ in range(3)]
    ranges = [(1, n - 1) for n in grid.shape]
    args = (0.01, 5.0 / 12.0, -17.0 / 60.0, 2.0 / 15.0, 2.0 / 15.0 / 50.0)
    mx, my, mz = ops.grid_metrics(grid)
    ops.explicit_increments(u, v, w, p, mx, my, mz, *conv, *inc, *ranges[0], *ranges[1], *ranges[2], *args)
    kernels = (ops.explicit_increment_at_x_faces, ops.explicit_increment_at_y_faces, ops.explicit_increment_at_z_faces)
    for c in range(3):
        n1, i1 = prev[c].copy(), np.zeros(grid.array_shape)
        kernels[c](u, v, w, p, *spacing(grid), n1, i1, *ranges[c], *args)
        np.testing.assert_array_equal(conv[c], n1)
        np.testing.assert_array_equal(inc[c], i1)
        assert np.abs(i1).max() > 0.0
    # an empty range (lo > hi) leaves a component untouched
    untouched = np.full(grid.array_shape, 7.0)
    ops.explicit_increments(u, v, w, p, mx, my, mz, untouched, conv[1], conv[2], untouched, inc[1], inc[2],
                            1, 0, *ranges[1], *ranges[2], *args)
    assert (untouched == 7.0).all()


@pytest.mark.parametrize("periodic_x", [False, True])
def test_plane_explicit_increments_equal_the_fused_kernel_on_a_2d_grid(periodic_x):
    """On one z cell (w = 0, not solved) the plane kernel, j innermost, gives the fused kernel's digits for u
    and v, in place (N^{k-2} in, N^{k-1} out), and leaves w's arrays alone; an empty v range skips v."""
    grid = make_grid(random_nodes(37, 21), random_nodes(29, 22), np.array([0.0, 0.5]),
                     periodic=(periodic_x, False, True))
    rng = np.random.default_rng(3)
    u, v, p = (rng.standard_normal(grid.array_shape) for _ in range(3))
    w = np.zeros(grid.array_shape)
    prev = [rng.standard_normal(grid.array_shape) for _ in range(3)]
    nx, ny, _ = grid.shape
    ranges = ((1, nx if periodic_x else nx - 1), (1, ny - 1))
    args = (0.01, 5.0 / 12.0, -17.0 / 60.0, 2.0 / 15.0, 2.0 / 15.0 / 50.0)
    mx, my, mz = ops.grid_metrics(grid)
    fused_conv, fused_inc = [a.copy() for a in prev], [np.zeros(grid.array_shape) for _ in range(3)]
    ops.explicit_increments(u, v, w, p, mx, my, mz, *fused_conv, *fused_inc, *ranges[0], *ranges[1], 1, 0, *args)
    conv, inc = [a.copy() for a in prev[:2]], [np.zeros(grid.array_shape) for _ in range(2)]
    ops.explicit_increments_plane(u, v, w, p, mx, my, mz, *conv, *inc, *ranges[0], *ranges[1], *args)
    for c in range(2):
        np.testing.assert_array_equal(conv[c], fused_conv[c])
        np.testing.assert_array_equal(inc[c], fused_inc[c])
        assert np.abs(inc[c]).max() > 0.0
    untouched = np.full(grid.array_shape, 7.0)
    ops.explicit_increments_plane(u, v, w, p, mx, my, mz, conv[0], untouched, inc[0], untouched, *ranges[0], 1, 0,
                                  *args)
    assert (untouched == 7.0).all()


@pytest.mark.parametrize("periodic_x", [False, True])
def test_plane_projection_equals_the_fused_kernel_on_a_2d_grid(periodic_x):
    """On one z cell the plane projection and pressure update, j innermost, give the fused kernel's digits."""
    grid = make_grid(random_nodes(33, 23), random_nodes(26, 24), np.array([0.0, 0.5]),
                     periodic=(periodic_x, False, True))
    rng = np.random.default_rng(4)
    u, v, p, phi = (rng.standard_normal(grid.array_shape) for _ in range(4))
    w = np.zeros(grid.array_shape)
    nx, ny, _ = grid.shape
    ranges = ((1, nx if periodic_x else nx - 1), (1, ny - 1))
    mx, my, mz = ops.grid_metrics(grid)
    fused = [a.copy() for a in (u, v, p)]
    ops.project_and_update_pressure(*fused[:2], w, fused[2], phi, mx, my, mz, *ranges[0], *ranges[1], 1, 0, 0.3,
                                    0.002, True)
    plane = [a.copy() for a in (u, v, p)]
    ops.project_and_update_pressure_plane(*plane, phi, mx, my, mz, *ranges[0], *ranges[1], 0.3, 0.002, True)
    for got, expected, before in zip(plane, fused, (u, v, p)):
        np.testing.assert_array_equal(got, expected)
        assert not np.array_equal(got, before)


def test_explicit_increments_read_the_previous_convection_before_writing_the_new():
    """In place: conv holds N^{k-2} on entry and N^{k-1} = N(u) on exit, and the increment takes the entry's
    -zeta dt N^{k-2} (against the same call with zeta = 0 and the separate convection kernels)."""
    grid = make_grid(random_nodes(7, 11), random_nodes(6, 12), random_nodes(5, 13), periodic=(False,) * 3)
    rng = np.random.default_rng(2)
    u, v, w, p = (rng.standard_normal(grid.array_shape) for _ in range(4))
    prev = [rng.standard_normal(grid.array_shape) for _ in range(3)]
    ranges = [(1, n - 1) for n in grid.shape]
    dt, gamma, zeta, two_alpha, two_alpha_over_re = 0.01, 5.0 / 12.0, -17.0 / 60.0, 2.0 / 15.0, 2.0 / 15.0 / 50.0
    mx, my, mz = ops.grid_metrics(grid)
    flat = [r for pair in ranges for r in pair]
    results = {}
    for z in (zeta, 0.0):
        conv, inc = [a.copy() for a in prev], [np.zeros(grid.array_shape) for _ in range(3)]
        ops.explicit_increments(u, v, w, p, mx, my, mz, *conv, *inc, *flat, dt, gamma, z, two_alpha, two_alpha_over_re)
        results[z] = conv, inc
    faces = (ops.convection_at_x_faces, ops.convection_at_y_faces, ops.convection_at_z_faces)
    for c in range(3):
        box = [slice(1, n + 1) for n in grid.shape]
        box[c] = slice(ranges[c][0], ranges[c][1] + 1)
        box = tuple(box)
        expected_n = np.zeros(grid.array_shape)
        faces[c](u, v, w, *spacing(grid), expected_n, *ranges[c])
        np.testing.assert_allclose(results[zeta][0][c][box], expected_n[box], rtol=0, atol=1e-12 * np.abs(expected_n).max())
        difference = results[zeta][1][c][box] - results[0.0][1][c][box]
        np.testing.assert_allclose(difference, -dt * zeta * prev[c][box], rtol=0,
                                   atol=1e-12 * np.abs(results[0.0][1][c]).max())


def test_fused_kernels_refuse_a_face_range_not_starting_at_one():
    grid = make_grid(random_nodes(6, 2), random_nodes(5, 3), random_nodes(4, 4), periodic=(False,) * 3)
    a = [np.zeros(grid.array_shape) for _ in range(14)]
    mx, my, mz = ops.grid_metrics(grid)
    with pytest.raises(ValueError, match="start at 1"):
        ops.explicit_increments(*a[:4], mx, my, mz, *a[4:10], 1, 5, 1, 4, 2, 3, 0.01, 0.5, 0.0, 0.3, 0.01)
    with pytest.raises(ValueError, match="start at 1"):
        ops.project_and_update_pressure(*a[:5], mx, my, mz, 2, 5, 1, 4, 1, 3, 0.1, 0.0, False)
    # an empty range may start anywhere
    ops.project_and_update_pressure(*a[:5], mx, my, mz, 3, 2, 1, 4, 1, 3, 0.1, 0.0, False)
