"""Poisson solvers: residual of the stencil operator, zero mean, swappability, 2D grids."""
import itertools
import logging

import numpy as np
import pytest

from ibm_solver.ns.grid import Axis, Grid
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.poisson import DirectPoissonSolver, SparsePoissonSolver


def random_axis(rng, n, periodic):
    widths = rng.uniform(0.3, 2.0, n)
    return Axis(np.concatenate(([0.0], np.cumsum(widths))), periodic=periodic)


def stencil_laplacian(grid, phi_interior):
    """L phi by the stencil of docs/architecture.md, written independently of the solvers:
    ghosts by wrap on periodic axes, zero boundary-face gradient on Neumann axes."""
    nx, ny, nz = grid.shape
    phi = np.zeros(grid.array_shape)
    phi[1:-1, 1:-1, 1:-1] = phi_interior
    result = np.zeros(grid.shape)
    for a, axis in enumerate(grid.axes):
        n = axis.n
        p = np.moveaxis(phi, a, 0)
        if axis.periodic:
            p[0], p[n + 1] = p[n], p[1]
        grad = np.diff(p, axis=0) / axis.face_spacing[:n + 1].reshape((-1, 1, 1))  # faces 0..n
        if not axis.periodic:
            grad[0] = 0.0
            grad[n] = 0.0
        div = np.diff(grad, axis=0) / axis.cell_width[1:n + 1].reshape((-1, 1, 1))
        result += np.moveaxis(div, 0, a)[tuple(slice(1, -1) if b != a else slice(None)
                                               for b in range(3))]
    return result


def check_solution(grid, rhs, phi):
    vol = grid.cell_volumes()
    rhs0 = rhs - np.sum(vol * rhs) / np.sum(vol)
    residual = np.linalg.norm(stencil_laplacian(grid, phi) - rhs0) / np.linalg.norm(rhs0)
    mean = abs(np.sum(vol * phi)) / np.sum(vol) / np.max(np.abs(phi))
    return residual, mean


@pytest.mark.parametrize("periodic", list(itertools.product([False, True], repeat=3)))
@pytest.mark.parametrize("solver_class", [DirectPoissonSolver, SparsePoissonSolver])
def test_residual_every_boundary_combination(periodic, solver_class):
    rng = np.random.default_rng(sum(b << i for i, b in enumerate(periodic)))
    grid = Grid(*(random_axis(rng, n, p) for n, p in zip((11, 9, 13), periodic)))
    rhs = rng.standard_normal(grid.shape) + 0.3  # nonzero mean: the solver must remove it
    out = np.full(grid.array_shape, 7.0)
    solver_class(SerialDecomposition(grid)).solve(rhs, out)
    residual, mean = check_solution(grid, rhs, out[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10
    assert mean <= 1e-12
    halo = np.ones(grid.array_shape, dtype=bool)
    halo[1:-1, 1:-1, 1:-1] = False
    assert np.all(out[halo] == 7.0)


def test_direct_matches_sparse_on_stretched_grid():
    from ibm_solver.ns.grid import stretched_nodes
    x = Axis(stretched_nodes((-4.0, 4.0), (-1.0, 1.0), 0.1, 1.1))
    y = Axis(stretched_nodes((-3.0, 5.0), (-1.0, 1.0), 0.12, 1.08), periodic=True)
    z = Axis(stretched_nodes((0.0, 3.0), (0.0, 1.0), 0.1, 1.1))
    grid = Grid(x, y, z)
    rng = np.random.default_rng(5)
    rhs = rng.standard_normal(grid.shape)
    a, b = np.zeros(grid.array_shape), np.zeros(grid.array_shape)
    dec = SerialDecomposition(grid)
    DirectPoissonSolver(dec).solve(rhs, a)
    SparsePoissonSolver(dec).solve(rhs, b)
    assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b))
    residual, _ = check_solution(grid, rhs, a[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10


@pytest.mark.parametrize("x_periodic", [False, True])
def test_two_dimensional_grid(x_periodic):
    """nz = 1, periodic in z: the z line has one unknown."""
    rng = np.random.default_rng(11)
    grid = Grid(random_axis(rng, 17, x_periodic), random_axis(rng, 12, False),
                Axis(np.array([0.0, 0.5]), periodic=True))
    rhs = rng.standard_normal(grid.shape)
    out = np.zeros(grid.array_shape)
    DirectPoissonSolver(SerialDecomposition(grid)).solve(rhs, out)
    residual, mean = check_solution(grid, rhs, out[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10
    assert mean <= 1e-12


def solve_a_view_against_sparse(solver, grid, rng):
    """``solver`` on a non-contiguous rhs (a view into a halo array, nonzero mean): equal to the sparse solver
    to 1e-12 relative, with a stencil residual of at most 1e-10 and zero mean; returns the halo array solved."""
    field = rng.standard_normal(grid.array_shape) + 0.3
    rhs = field[1:-1, 1:-1, 1:-1]
    out, reference = np.zeros(grid.array_shape), np.zeros(grid.array_shape)
    solver.solve(rhs, out)
    SparsePoissonSolver(SerialDecomposition(grid)).solve(np.array(rhs), reference)
    assert np.max(np.abs(out - reference)) <= 1e-12 * np.max(np.abs(reference))
    residual, mean = check_solution(grid, np.array(rhs), out[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10 and mean <= 1e-12
    return out


@pytest.mark.parametrize("periodic", list(itertools.product([False, True], repeat=3)))
@pytest.mark.parametrize("sizes, line_axis", [((23, 15), "x"), ((14, 22), "y")])
def test_two_dimensional_grid_transforms_one_axis(periodic, sizes, line_axis, caplog):
    """nz = 1: the serial solver transforms the cheaper of x and y and solves lines along the other (both
    ways, every periodicity, z periodic or one Neumann cell), against the sparse solver with a
    non-contiguous rhs."""
    rng = np.random.default_rng(70 + sum(b << i for i, b in enumerate(periodic)) + sizes[0])
    x, y = (random_axis(rng, n, p) for n, p in zip(sizes, periodic))
    grid = Grid(x, y, Axis(np.array([0.0, 0.4]), periodic=periodic[2]))
    solver = DirectPoissonSolver(SerialDecomposition(grid))
    assert solver.line_axis == line_axis and set(solver.transforms) == {"xy".replace(line_axis, "")}
    out = solve_a_view_against_sparse(solver, grid, rng)
    halo = np.ones(grid.array_shape, dtype=bool)
    halo[1:-1, 1:-1, 1:-1] = False
    assert np.all(out[halo] == 0.0)
    # the debug log's mean, from the transformed null line, is the rhs's volume-weighted mean
    rhs = rng.standard_normal(grid.shape) + 0.7
    volumes = grid.cell_volumes()
    with caplog.at_level(logging.DEBUG, logger="ibm_solver.ns.poisson"):
        solver.solve(rhs, out)
    logged = float(next(r for r in caplog.records if "mean" in r.message).message.split()[4])
    assert abs(logged - (volumes * rhs).sum() / volumes.sum()) <= 1e-3 * abs(logged)


def test_two_dimensional_mirrored_axis_counts_half():
    """A mirror-symmetric x of 40 cells (cost 20) is transformed rather than a dense y of 22."""
    from ibm_solver.commands.bench import tanh_nodes
    rng = np.random.default_rng(9)
    grid = Grid(Axis(np.array(tanh_nodes(40))), random_axis(rng, 22, False), Axis(np.array([0.0, 1.0]), True))
    solver = DirectPoissonSolver(SerialDecomposition(grid))
    assert solver.line_axis == "y" and solver.transforms == {"x": "mirror"}
    assert DirectPoissonSolver(SerialDecomposition(grid), mirror=False).transforms == {"y": "dense"}
    rhs = rng.standard_normal(grid.shape)
    out, dense = np.zeros(grid.array_shape), np.zeros(grid.array_shape)
    solver.solve(rhs, out)
    DirectPoissonSolver(SerialDecomposition(grid), mirror=False).solve(rhs, dense)
    # tanh cells of 0.014-0.087 beside y cells of up to 2: residuals of 3e-12 to 1.5e-11 for every solver here
    assert np.max(np.abs(out - dense)) <= 1e-11 * np.max(np.abs(dense))
    residual, mean = check_solution(grid, rhs, out[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10 and mean <= 1e-12


def test_manufactured_cosine_converges():
    """phi = cos(pi x / Lx) cos(2 pi y / Ly) on a Neumann/periodic box: second-order error."""
    errors = []
    for n in (16, 32):
        xs = np.linspace(0, 1, n + 1) + 0.02 * np.sin(2 * np.pi * np.linspace(0, 1, n + 1))
        grid = Grid(Axis(xs), Axis(np.linspace(0, 2, n + 1), periodic=True),
                    Axis(np.array([0.0, 1.0]), periodic=True))
        cx, cy = grid.x.centres[1:-1, None, None], grid.y.centres[None, 1:-1, None]
        exact = np.cos(np.pi * cx) * np.cos(np.pi * cy)
        rhs = -2 * np.pi ** 2 * exact
        out = np.zeros(grid.array_shape)
        DirectPoissonSolver(SerialDecomposition(grid)).solve(rhs, out)
        errors.append(np.max(np.abs(out[1:-1, 1:-1, 1:-1] - exact)))
    order = np.log2(errors[0] / errors[1])
    assert 1.8 < order < 2.3


def test_non_contiguous_rhs_and_debug_log(caplog):
    rng = np.random.default_rng(2)
    grid = Grid(random_axis(rng, 6, False), random_axis(rng, 7, True), random_axis(rng, 5, False))
    field = rng.standard_normal(grid.array_shape)
    rhs = field[1:-1, 1:-1, 1:-1]  # a view: not contiguous
    out = np.zeros(grid.array_shape)
    with caplog.at_level(logging.DEBUG, logger="ibm_solver.ns.poisson"):
        DirectPoissonSolver(SerialDecomposition(grid)).solve(rhs, out)
    residual, _ = check_solution(grid, np.array(rhs), out[1:-1, 1:-1, 1:-1])
    assert residual <= 1e-10
    assert any("mean" in r.message for r in caplog.records)


def test_dense_products_match_matmul_and_restore_blas_threads():
    from ibm_solver.ns.eigen_transform import DenseTransform, MirrorTransform
    from ibm_solver.ns.poisson import DenseProducts

    from conftest import mirrored_axis
    rng = np.random.default_rng(4)
    products = DenseProducts(3)
    before = [get() for _, get in products.setters]
    for transform in (DenseTransform(random_axis(rng, 9, False)), MirrorTransform(mirrored_axis(rng, 9))):
        n = transform.n
        w = np.empty((n, n))
        transform.left(False, np.eye(n), w, 0)
        x2, x3, xr = rng.standard_normal((n, 11)), rng.standard_normal((5, n, 4)), rng.standard_normal((7, n))
        out2, out3, outr = np.zeros((n, 11)), np.zeros((5, n, 4)), np.zeros((7, n))
        with products as mm:
            if products.setters:
                assert all(get() == 1 for _, get in products.setters)
            mm.left(transform, False, x2, out2)
            mm.stacked(transform, False, x3, out3)
            mm.right(transform, False, xr, outr)
        assert np.allclose(out2, w @ x2, rtol=1e-14, atol=1e-13)
        assert np.allclose(out3, np.matmul(w, x3), rtol=1e-14, atol=1e-13)
        assert np.allclose(outr, xr @ w.T, rtol=1e-14, atol=1e-13)
    assert [get() for _, get in products.setters] == before


def test_openblas_kernels_are_named_for_every_loaded_openblas():
    """numpy's OpenBLAS (this project's BLAS) reports the kernel family it runs, e.g. Haswell or SkylakeX."""
    from ibm_solver.ns.blas_threads import openblas_kernels, openblas_thread_setters
    kernels = openblas_kernels()
    assert len(kernels) == len(openblas_thread_setters()) >= 1
    assert all(isinstance(k, str) and k and k.isprintable() for k in kernels)


@pytest.mark.parametrize("periodic", list(itertools.product([False, True], repeat=3)))
def test_lines_along_x_where_the_z_transform_is_cheaper(periodic):
    """nz < nx: the serial solver transforms y and z and solves lines along x; against the sparse solver,
    with a non-contiguous rhs (a view into a halo array)."""
    rng = np.random.default_rng(60 + sum(b << i for i, b in enumerate(periodic)))
    grid = Grid(*(random_axis(rng, n, p) for n, p in zip((12, 7, 5), periodic)))
    solver = DirectPoissonSolver(SerialDecomposition(grid))
    assert solver.line_axis == "x" and set(solver.transforms) == {"y", "z"}
    solve_a_view_against_sparse(solver, grid, rng)


def test_line_axis_follows_the_transform_flops():
    """x lines where the z transform costs fewer flops than the x one (a mirror-symmetric axis counts half);
    on a 2D grid the cheaper of x and y is transformed (y where they tie)."""
    from ibm_solver.commands.bench import tanh_nodes
    from ibm_solver.ns.poisson import planar_line_axis, x_lines_cheaper
    from ibm_solver.ns.grid import stretched_nodes
    rng = np.random.default_rng(5)
    mirrored = Axis(np.array(tanh_nodes(180)))            # cost 90
    assert x_lines_cheaper(Grid(mirrored, random_axis(rng, 9, False), random_axis(rng, 89, False)))
    assert not x_lines_cheaper(Grid(mirrored, random_axis(rng, 9, False), random_axis(rng, 91, False)))
    assert not x_lines_cheaper(Grid(mirrored, random_axis(rng, 9, False), random_axis(rng, 91, False)), mirror=True)
    assert x_lines_cheaper(Grid(mirrored, random_axis(rng, 9, False), random_axis(rng, 91, False)), mirror=False)
    assert not x_lines_cheaper(Grid(random_axis(rng, 30, False), random_axis(rng, 9, False),
                                    random_axis(rng, 1, False)))   # 2D
    flat = Axis(np.array([0.0, 1.0]), periodic=True)
    assert planar_line_axis(Grid(random_axis(rng, 30, False), random_axis(rng, 30, False), flat)) == "x"
    assert planar_line_axis(Grid(random_axis(rng, 30, False), random_axis(rng, 31, False), flat)) == "y"
    assert planar_line_axis(Grid(mirrored, random_axis(rng, 91, False), flat)) == "y"
    assert planar_line_axis(Grid(mirrored, random_axis(rng, 91, False), flat), mirror=False) == "x"
    beetle_x = Axis(stretched_nodes((-25.0, 25.0), (-3.75, 3.75), 0.06, 1.15))   # coarse beetle: 181, mirror
    assert not x_lines_cheaper(Grid(beetle_x, random_axis(rng, 88, False), random_axis(rng, 109, False)))
