"""Lid-driven square cavity (lid u = 1 at y = 1) against Ghia, Ghia & Shin (1982).

Ghia et al.'s Re = 100 v extremes lie 2.4 % (max) and 3.5 % (min) inside the grid-converged values of
Marchi, Suero & Araki (2009, J. Braz. Soc. Mech. Sci. Eng. 31:186, 1024^2 grid with Richardson
extrapolation: u_min = -0.2140424, v_max = 0.1795728, v_min = -0.2538030).  A converged second-order
solver therefore cannot match all of Ghia's Re = 100 values to 2 %; the test compares the u minimum
with Ghia and all three extremes with Marchi et al., each to 2 %, and the extreme locations with Ghia.
"""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import make_grid, poisson_for
from ibm_solver.ns.boundary import BoundaryConditions, Wall
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.state import FlowState
from ibm_solver.ns.timestepper import TimeStepper

pytestmark = pytest.mark.usefixtures("single_thread")

BENCHMARKS = Path(__file__).resolve().parents[1] / "validation" / "reference" / "benchmarks.toml"
MARCHI_2009_RE100 = {"u_centreline_min": -0.2140424, "v_centreline_max": 0.1795728,
                     "v_centreline_min": -0.2538030}


def ghia(re_key):
    with open(BENCHMARKS, "rb") as f:
        return tomllib.load(f)["cavity_ghia_1982"][re_key]


def extremum(x, f, kind):
    """Extremum of samples f(x) refined by the parabola through the extreme sample and its neighbours."""
    i = int(np.argmin(f) if kind == "min" else np.argmax(f))
    coef = np.polyfit(x[i - 1:i + 2], f[i - 1:i + 2], 2)
    xe = -coef[1] / (2 * coef[0])
    return float(np.polyval(coef, xe)), float(xe)


def cavity_nodes(n, clustering=0.5):
    """n + 1 nodes on [0, 1] clustered smoothly towards both walls (x = s - a sin(2 pi s) / (2 pi))."""
    s = np.linspace(0.0, 1.0, n + 1)
    return s - clustering * np.sin(2 * np.pi * s) / (2 * np.pi)


def run_cavity(n, reynolds, t_end, cfl=0.9):
    grid = make_grid(cavity_nodes(n), cavity_nodes(n))
    d = SerialDecomposition(grid)
    bc = BoundaryConditions(d, {"x_low": Wall(), "x_high": Wall(), "y_low": Wall(),
                                "y_high": Wall(velocity=(1.0, 0.0, 0.0))})
    ts = TimeStepper(d, bc, reynolds, poisson=poisson_for(d))
    s = FlowState.zeros(grid)
    dt = cfl * grid.min_spacing()
    while s.t < t_end - 1e-12:
        dt_step = min(dt, t_end - s.t)
        ts.step(s, dt_step)
        if s.step % 50 == 0:
            dt = min(ts.dt_for_cfl(s, cfl), 1.5 * dt)
    assert ts.max_divergence(s) * grid.min_spacing() < 1e-10
    half = n // 2  # the face x = 0.5 (and y = 0.5): the nodes are symmetric about the centre
    assert grid.x.faces[half] == pytest.approx(0.5) and grid.y.faces[half] == pytest.approx(0.5)
    u_line, y = s.u[half, 1:-1, 1], grid.y.centres[1:-1]
    v_line, x = s.v[1:-1, half, 1], grid.x.centres[1:-1]
    return {"u_centreline_min": extremum(y, u_line, "min"), "v_centreline_max": extremum(x, v_line, "max"),
            "v_centreline_min": extremum(x, v_line, "min")}


def test_cavity_re100_centreline_extremes():
    result = run_cavity(40, 100.0, 20.0)
    ref = ghia("re100")
    (u_min, y_u), (v_max, x_max), (v_min, x_min) = (result[k] for k in MARCHI_2009_RE100)
    assert u_min == pytest.approx(ref["u_centreline_min"], rel=0.02)
    for key, (value, _) in result.items():
        assert value == pytest.approx(MARCHI_2009_RE100[key], rel=0.02), key
    assert y_u == pytest.approx(ref["y_at_u_min"], abs=0.01)
    assert x_max == pytest.approx(ref["x_at_v_max"], abs=0.01)
    assert x_min == pytest.approx(ref["x_at_v_min"], abs=0.01)


@pytest.mark.slow
def test_cavity_re1000_centreline_extremes():
    result = run_cavity(96, 1000.0, 40.0)
    ref = ghia("re1000")
    for key, (value, _) in result.items():
        assert value == pytest.approx(ref[key], rel=0.02), key
    assert result["u_centreline_min"][1] == pytest.approx(ref["y_at_u_min"], abs=0.01)
    assert result["v_centreline_max"][1] == pytest.approx(ref["x_at_v_max"], abs=0.01)
    assert result["v_centreline_min"][1] == pytest.approx(ref["x_at_v_min"], abs=0.01)
