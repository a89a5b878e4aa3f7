"""The 1D eigen-transforms of the Poisson solver: dense, and even/odd blocks on mirror-symmetric axes."""
import numpy as np
import pytest

from ibm_solver.commands.bench import tanh_nodes
from ibm_solver.ns.eigen_transform import (DenseTransform, MirrorTransform, axis_operator, axis_transform,
                                           is_mirror_symmetric)
from ibm_solver.ns.grid import Axis, Grid, stretched_nodes
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.poisson import DirectPoissonSolver, SparsePoissonSolver

from conftest import mirrored_axis


def matrices(transform):
    """(W, M) of a transform, applied to the identity through its own products."""
    n = transform.n
    w, m = np.empty((n, n)), np.empty((n, n))
    transform.left(False, np.eye(n), w, 0)
    transform.left(True, np.eye(n), m, 0)
    return w, m


def dense_operator(axis):
    lower, diag, upper = axis_operator(axis)
    return np.diag(diag) + np.diag(lower[1:], -1) + np.diag(upper[:-1], 1)


@pytest.mark.parametrize("n", [4, 5, 8, 13, 40, 41])
def test_mirror_transform_diagonalizes_the_operator(n):
    rng = np.random.default_rng(n)
    axis = mirrored_axis(rng, n)
    assert is_mirror_symmetric(axis)
    mirror = MirrorTransform(axis)
    w, m = matrices(mirror)
    a = dense_operator(axis)
    assert np.max(np.abs(m @ np.diag(mirror.lam) @ w - a)) <= 1e-13 * np.max(np.abs(a))
    assert np.max(np.abs(w @ m - np.eye(n))) <= 1e-13
    # the null mode first and exact; the same spectrum as the dense transform
    assert mirror.lam[0] == 0.0 and np.all(mirror.lam[1:] < 0)
    assert np.ptp(m[:, 0]) <= 1e-15 * np.max(np.abs(m[:, 0]))
    dense = DenseTransform(axis)
    assert np.allclose(np.sort(mirror.lam), np.sort(dense.lam), rtol=1e-12, atol=1e-12)
    # even modes, then odd ones
    ne = n - n // 2
    assert np.allclose(m[:, :ne], m[::-1, :ne], rtol=0, atol=1e-14)
    assert np.allclose(m[:, ne:], -m[::-1, ne:], rtol=0, atol=1e-14)


@pytest.mark.parametrize("n", [6, 7])
def test_mirror_products_on_slices_and_blocks(n, monkeypatch):
    """Column slices, slabs and the fold blocks (set small, so that several blocks and a partial one run)."""
    import ibm_solver.ns.eigen_transform as et
    monkeypatch.setattr(et, "FOLD_COLUMNS", 3)
    monkeypatch.setattr(et, "FOLD_SLABS", 2)
    rng = np.random.default_rng(n)
    mirror = MirrorTransform(mirrored_axis(rng, n))
    w, m = matrices(mirror)
    field = rng.standard_normal((n, 10))
    out = np.full((n, 10), 9.0)
    mirror.left(False, field[:, 2:9], out[:, 2:9], 1)
    assert np.allclose(out[:, 2:9], w @ field[:, 2:9], rtol=1e-13, atol=1e-13)
    assert np.all(out[:, :2] == 9.0) and np.all(out[:, 9:] == 9.0)
    stack = rng.standard_normal((5, n + 2, 4))          # the halo layout of a slab stack
    target = np.zeros((5, n + 2, 4))
    mirror.stacked(True, stack[:, 1:-1], target[:, 1:-1], 0)
    assert np.allclose(target[:, 1:-1], np.matmul(m, stack[:, 1:-1]), rtol=1e-13, atol=1e-13)
    assert np.all(target[:, 0] == 0.0) and np.all(target[:, -1] == 0.0)


@pytest.mark.parametrize("n", [6, 7])
@pytest.mark.parametrize("kind", [DenseTransform, MirrorTransform])
def test_right_products_on_row_slices_and_blocks(n, kind, monkeypatch):
    """x W^T and x M^T on a row slice of a halo-layout array (rows of the fold blocks set small, so that
    several blocks and a partial one run)."""
    import ibm_solver.ns.eigen_transform as et
    monkeypatch.setattr(et, "FOLD_COLUMNS", 3)
    rng = np.random.default_rng(n)
    transform = kind(mirrored_axis(rng, n))
    w, m = matrices(transform)
    field = rng.standard_normal((10, n + 2))
    for backward, matrix in ((False, w), (True, m)):
        out = np.full((10, n + 2), 9.0)
        transform.right(backward, field[2:9, 1:-1], out[2:9, 1:-1], 1)
        assert np.allclose(out[2:9, 1:-1], field[2:9, 1:-1] @ matrix.T, rtol=1e-13, atol=1e-13)
        untouched = np.ones_like(out, dtype=bool)
        untouched[2:9, 1:-1] = False
        assert np.all(out[untouched] == 9.0)


def test_mirror_detection():
    rng = np.random.default_rng(3)
    assert is_mirror_symmetric(Axis(np.array(tanh_nodes(180))))
    assert is_mirror_symmetric(Axis(stretched_nodes((-12.0, 12.0), (-2.5, 2.5), 0.0625, 1.15)))
    assert not is_mirror_symmetric(Axis(stretched_nodes((-15.0, 10.0), (-1.45, 0.5), 0.0625, 1.15)))
    assert not is_mirror_symmetric(Axis(np.linspace(0.0, 1.0, 9), periodic=True))
    nodes = np.concatenate(([0.0], np.cumsum(np.full(8, 0.5))))
    nodes[4] += 1e-9                                       # one node off the mirror
    assert not is_mirror_symmetric(Axis(nodes))
    assert isinstance(axis_transform(mirrored_axis(rng, 9)), MirrorTransform)
    assert isinstance(axis_transform(mirrored_axis(rng, 9), mirror=False), DenseTransform)


@pytest.mark.parametrize("periodic_z", [False, True])
def test_direct_solver_on_a_mirrored_grid_matches_dense_and_sparse(periodic_z):
    rng = np.random.default_rng(8)
    # z longer than x: the dense solve also takes its lines along z (poisson.x_lines_cheaper)
    grid = Grid(mirrored_axis(rng, 12), mirrored_axis(rng, 9),
                Axis(np.concatenate(([0.0], np.cumsum(rng.uniform(0.3, 2.0, 13)))), periodic=periodic_z))
    solver = DirectPoissonSolver(SerialDecomposition(grid))
    assert isinstance(solver.transform_x, MirrorTransform) and isinstance(solver.transform_y, MirrorTransform)
    assert solver.transforms == {"x": "mirror", "y": "mirror"}
    rhs = rng.standard_normal(grid.shape) + 0.2
    mirrored, reference = np.zeros(grid.array_shape), np.zeros(grid.array_shape)
    solver.solve(rhs, mirrored)
    SparsePoissonSolver(SerialDecomposition(grid)).solve(rhs, reference)
    assert np.max(np.abs(mirrored - reference)) <= 1e-11 * np.max(np.abs(reference))
    dense = DirectPoissonSolver(SerialDecomposition(grid), mirror=False)
    assert isinstance(dense.transform_x, DenseTransform) and isinstance(dense.transform_y, DenseTransform)
    assert dense.transforms == {"x": "dense", "y": "dense"}
    unfolded = np.zeros(grid.array_shape)
    dense.solve(rhs, unfolded)
    assert np.max(np.abs(mirrored - unfolded)) <= 1e-12 * np.max(np.abs(unfolded))
