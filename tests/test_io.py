"""HDF5 outputs: round trips, XDMF, atomic writes, checkpoint refusal."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from ibm_solver.errors import CaseError
from ibm_solver.ns.grid import Axis, Grid, stretched_nodes, uniform_nodes
from ibm_solver.io.atomic import atomic_output, write_json_atomic
from ibm_solver.io.checkpoint import read_checkpoint, write_checkpoint
from ibm_solver.io.fields import FieldWriter, cell_centred_fields, read_snapshot
from ibm_solver.io.timeseries import TimeSeriesWriter, read_timeseries
from ibm_solver.ns.parallel import SerialDecomposition
from ibm_solver.ns.state import FlowState


def small_grid(nx=6, ny=5, nz=4):
    return Grid(Axis(uniform_nodes(0, 1, nx)), Axis(stretched_nodes((-2, 2), (-0.5, 0.5), 0.25, 1.2)),
                Axis(uniform_nodes(0, 2, nz), periodic=True))


def random_state(grid, seed=0, t=0.25, step=7):
    rng = np.random.default_rng(seed)
    s = FlowState.zeros(grid, t=t, step=step)
    for a in (s.u, s.v, s.w, s.p):
        a[...] = rng.standard_normal(a.shape)
    return s


def test_timeseries_round_trip_added_column_and_restart_truncation(tmp_path):
    path = tmp_path / "timeseries.h5"
    with TimeSeriesWriter(path, flush_rows=3) as ts:
        for k in range(5):
            ts.append(t=0.1 * k, step=k, dt=0.1, cfl=0.5, kinetic_energy=1.0 / (k + 1), max_divergence=1e-14)
        ts.add_column("force_y", "vertical force")
        for k in range(5, 8):
            ts.append(t=0.1 * k, step=k, dt=0.1, cfl=0.5, kinetic_energy=1.0, max_divergence=0.0, force_y=2.0 * k)
        with pytest.raises(KeyError):
            ts.append(t=1.0, step=9, unknown=1.0)
    d = read_timeseries(path)
    np.testing.assert_array_equal(d["step"], np.arange(8))
    assert d["step"].dtype == np.int64
    np.testing.assert_allclose(d["kinetic_energy"][:5], 1.0 / np.arange(1, 6))
    assert np.all(np.isnan(d["force_y"][:5]))
    np.testing.assert_array_equal(d["force_y"][5:], [10.0, 12.0, 14.0])
    # a restart from step 4 drops the later rows and appends after it
    with TimeSeriesWriter(path, restart_step=4) as ts:
        assert ts.rows == 5
        ts.append(t=0.5, step=5, dt=0.1, cfl=0.5, kinetic_energy=3.0, max_divergence=0.0)
    d = read_timeseries(path)
    np.testing.assert_array_equal(d["step"], np.arange(6))
    assert d["kinetic_energy"][5] == 3.0 and len(d["force_y"]) == 6


def test_cell_centred_interpolation_is_exact_for_linear_fields():
    grid = small_grid()
    s = FlowState.zeros(grid)
    fx = grid.x.faces[:, None, None]
    cy = grid.y.centres[None, :, None]
    s.u[...] = 2.0 * fx + cy
    uc, vc, wc, pc = cell_centred_fields(s.u, s.v, s.w, s.p)
    expected = 2.0 * grid.x.centres[1:-1, None, None] + grid.y.centres[None, 1:-1, None]
    np.testing.assert_allclose(uc, np.broadcast_to(expected, uc.shape), rtol=0, atol=1e-13)
    assert uc.shape == grid.shape


def test_fields_round_trip_and_xdmf(tmp_path):
    grid = small_grid()
    dec = SerialDecomposition(grid)
    writer = FieldWriter(tmp_path, dec, "demo")
    states = [random_state(grid, seed=k, t=0.5 * k, step=k) for k in range(2)]
    paths = [writer.write(s) for s in states]
    assert [p.name for p in paths] == ["fields_0000.h5", "fields_0001.h5"]
    snap = read_snapshot(paths[1])
    assert snap["t"] == 0.5 and snap["step"] == 1
    np.testing.assert_array_equal(snap["staggered/u"], states[1].u)
    np.testing.assert_array_equal(snap["staggered/p"], states[1].p)
    np.testing.assert_array_equal(snap["grid/y_faces"], grid.y.nodes)
    uc = cell_centred_fields(states[1].u, states[1].v, states[1].w, states[1].p)[0]
    np.testing.assert_array_equal(snap["cell/u"], uc.transpose(2, 1, 0))   # stored x fastest
    root = ET.parse(tmp_path / "fields.xdmf").getroot()
    coll = root.find("Domain/Grid")
    assert coll.get("CollectionType") == "Temporal"
    grids = coll.findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == [0.0, 0.5]
    nx, ny, nz = grid.shape
    topo = grids[1].find("Topology")
    assert topo.get("TopologyType") == "3DRectMesh" and topo.get("Dimensions") == f"{nz + 1} {ny + 1} {nx + 1}"
    assert grids[1].find("Geometry").get("GeometryType") == "VXVYVZ"
    for item in grids[1].iter("DataItem"):             # every referenced dataset exists with that shape
        fname, dset = item.text.split(":")
        with h5py.File(tmp_path / fname, "r") as f:
            assert f[dset].shape == tuple(int(n) for n in item.get("Dimensions").split())
    # a writer resumed with count=1 keeps the first entry and overwrites the second
    FieldWriter(tmp_path, dec, "demo", count=1).write(states[0])
    grids = ET.parse(tmp_path / "fields.xdmf").getroot().findall("Domain/Grid/Grid")
    assert len(grids) == 2 and float(grids[1].find("Time").get("Value")) == 0.0


def test_checkpoint_round_trip(tmp_path):
    grid = small_grid()
    dec = SerialDecomposition(grid)
    s = random_state(grid)
    path = tmp_path / "checkpoint.h5"
    write_checkpoint(path, dec, s, dt_prev=0.0125, fingerprint="abc", case_name="demo", run={"fields_count": 3})
    r = FlowState.zeros(grid)
    info = read_checkpoint(path, dec, r, "abc")
    for name in "uvwp":
        np.testing.assert_array_equal(getattr(r, name), getattr(s, name))
    assert (r.t, r.step, info.dt_prev, info.run["fields_count"]) == (s.t, s.step, 0.0125, 3)


def test_checkpoint_from_another_case_or_grid_refused(tmp_path):
    grid = small_grid()
    path = tmp_path / "checkpoint.h5"
    write_checkpoint(path, SerialDecomposition(grid), random_state(grid), 0.1, "case-A")
    with pytest.raises(CaseError) as info:
        read_checkpoint(path, SerialDecomposition(grid), FlowState.zeros(grid), "case-B")
    assert info.value.key == "restart" and "another case" in info.value.message
    other = small_grid(nx=7)
    with pytest.raises(CaseError) as info:
        read_checkpoint(path, SerialDecomposition(other), FlowState.zeros(other), "case-A")
    assert info.value.key == "restart" and "grid" in info.value.message
    with pytest.raises(CaseError):
        read_checkpoint(tmp_path / "none.h5", SerialDecomposition(grid), FlowState.zeros(grid), "case-A")


def test_failed_write_leaves_old_file(tmp_path):
    path = tmp_path / "summary.json"
    write_json_atomic(path, {"v": 1})
    with pytest.raises(RuntimeError):
        with atomic_output(path) as tmp:
            tmp.write_text('{"v": 2, "trunc')
            raise RuntimeError("disk full")
    assert path.read_text().strip().endswith("}") and '"v": 1' in path.read_text()
    assert not (tmp_path / "summary.json.tmp").exists()


def test_killed_checkpoint_write_leaves_old_checkpoint(tmp_path):
    grid = small_grid()
    dec = SerialDecomposition(grid)
    old = random_state(grid, seed=1, step=3)
    path = tmp_path / "checkpoint.h5"
    write_checkpoint(path, dec, old, 0.1, "fp")
    # a child process starts writing a new checkpoint and is killed (SIGKILL) in the middle of it
    script = textwrap.dedent(f"""
        import os, signal, h5py
        import ibm_solver.io.checkpoint as ck
        real_create = h5py.Group.create_dataset
        def dying(self, name, *a, **k):
            out = real_create(self, name, *a, **k)
            if name == "v":
                os.kill(os.getpid(), signal.SIGKILL)
            return out
        h5py.Group.create_dataset = dying
        from test_io import small_grid, random_state
        from ibm_solver.ns.parallel import SerialDecomposition
        g = small_grid()
        ck.write_checkpoint({str(path)!r}, SerialDecomposition(g), random_state(g, seed=2, step=9), 0.2, "fp")
    """)
    env = dict(os.environ, PYTHONPATH=os.path.dirname(__file__))
    r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, timeout=120)
    assert r.returncode == -9, r.stderr.decode()
    assert (tmp_path / "checkpoint.h5.tmp").exists()          # the interrupted write happened
    back = FlowState.zeros(grid)
    info = read_checkpoint(path, dec, back, "fp")
    assert info.step == 3
    np.testing.assert_array_equal(back.u, old.u)
