"""Grid generator and staggered-axis geometry."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ibm_solver.ns.grid import Axis, Grid, stretched_nodes, uniform_nodes

REFERENCE = Path(__file__).resolve().parents[1] / "validation" / "reference" / "beetle.toml"


def test_axis_geometry_uniform():
    ax = Axis(uniform_nodes(0.0, 1.0, 8))
    assert ax.n == 8
    np.testing.assert_allclose(ax.cell_width, 1 / 8)
    np.testing.assert_allclose(ax.face_spacing, 1 / 8)
    np.testing.assert_allclose(ax.centres[1:-1], (np.arange(8) + 0.5) / 8)
    assert ax.centres[0] == pytest.approx(-1 / 16)
    assert ax.faces[-1] == pytest.approx(1 + 1 / 8)


def test_axis_periodic_ghosts_mirror_the_other_end():
    nodes = np.cumsum(np.r_[0.0, np.linspace(0.1, 0.3, 10)])
    ax = Axis(nodes, periodic=True)
    assert ax.cell_width[0] == pytest.approx(ax.cell_width[ax.n])
    assert ax.cell_width[ax.n + 1] == pytest.approx(ax.cell_width[1])
    # distance between ghost centre 0 and centre 1 equals half of the last plus half of the first cell
    assert ax.face_spacing[0] == pytest.approx(0.5 * (ax.cell_width[ax.n] + ax.cell_width[1]))


def test_face_spacing_is_centre_distance_on_stretched_axis():
    ax = Axis(stretched_nodes((-5, 5), (-1, 1), 0.1, 1.1))
    np.testing.assert_allclose(ax.face_spacing[1:-2], np.diff(ax.centres)[1:-1])
    np.testing.assert_allclose(ax.cell_width[1:-1], np.diff(ax.nodes))


def test_stretched_nodes_fill_domain_with_uniform_core_and_bounded_ratio():
    nodes = stretched_nodes((-25.0, 25.0), (-4.0, 4.0), 0.02, 1.06)
    ax = Axis(nodes)
    assert nodes[0] == -25.0 and nodes[-1] == 25.0
    core = nodes[(nodes >= -4.0 - 1e-12) & (nodes <= 4.0 + 1e-12)]
    np.testing.assert_allclose(np.diff(core), 0.02, rtol=1e-9)
    assert ax.max_stretch_ratio < 1.065
    assert ax.min_spacing == pytest.approx(0.02)


def test_stretched_nodes_reject_box_outside_domain():
    with pytest.raises(ValueError):
        stretched_nodes((0, 1), (-0.5, 0.5), 0.01)


def test_grid_iii_cell_counts_near_paper():
    """The paper's grid III (fine box and domain of Table 3.1, delta_min = 0.02) has 545 x 381 x 321 cells.

    Our generator with a 1.06 stretching ratio gives 540 x 393 x 324: within 3.2% per axis (the paper does not
    state its stretching law, and the y count suggests a slightly larger ratio below the wing).
    """
    ref = tomllib.loads(REFERENCE.read_text())
    setup = ref["cfd_setup"]
    g3 = next(g for g in setup["grids"] if g["name"] == "III")
    domains = (setup["domain_x"], setup["domain_y"], setup["domain_z"])
    counts = [Axis(stretched_nodes(d, f, g3["delta_min"], 1.06)).n for d, f in zip(domains, g3["fine_box"])]
    for ours, paper in zip(counts, g3["cells"]):
        assert abs(ours - paper) / paper < 0.035, (counts, g3["cells"])


def test_grid_shapes_and_volumes():
    g = Grid(Axis(uniform_nodes(0, 2, 4)), Axis(uniform_nodes(0, 1, 3)), Axis(uniform_nodes(0, 1, 1), periodic=True))
    assert g.shape == (4, 3, 1)
    assert g.array_shape == (6, 5, 3)
    assert g.is_2d
    assert g.cell_volumes().sum() == pytest.approx(2.0)
    assert g.min_spacing() == pytest.approx(1 / 3)


def test_axis_rejects_non_increasing_nodes():
    with pytest.raises(ValueError):
        Axis(np.array([0.0, 1.0, 1.0]))
