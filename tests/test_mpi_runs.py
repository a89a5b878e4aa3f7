"""Whole runs distributed with MPI (``ibm-solver run`` under ``mpiexec -n P``) against serial runs.

Every run here goes through the command line (``python -m ibm_solver.cli run``), serial or under the
venv's ``mpiexec``, with one numba/BLAS thread per rank.  The runs' checkpoints hold the global arrays;
they must agree with the serial run's to 1e-12 relative to the array's largest value.  Marked ``mpi``
(run with ``-m mpi``, about 2 minutes on the loaded 2-core machine; ``-m "mpi and not slow"`` leaves out
the bundled beetle run and the 10 s abort wait).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from ibm_solver.io.timeseries import read_timeseries

from conftest import sigterm_while_stepping

pytestmark = pytest.mark.mpi

ROOT = Path(__file__).resolve().parent.parent
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
TOL = 1e-12
ENV = dict(os.environ, NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")

CAVITY_2D = """
[case]
name = "cavity_mpi"
[grid]
x = {{ kind = "stretched", range = [0.0, 1.0], fine = [0.25, 0.75], delta = 0.05, ratio = 1.2 }}
y = {{ kind = "stretched", range = [0.0, 1.0], fine = [0.3, 0.8], delta = 0.05, ratio = 1.15 }}
z = {{ kind = "2d" }}
[flow]
reynolds = {reynolds}
[boundary]
y_high = {{ kind = "wall", velocity = [1.0, 0.0, 0.0] }}
[time]
steps = {steps}
cfl = 0.8
[output]
every = 1
checkpoint_every = {checkpoint_every}
"""

# 3D Taylor-Green: x periodic (never split), y stretched walls (split by p1), z periodic (split by p2)
TAYLOR_GREEN_3D = """
[case]
name = "tg3d_mpi"
[grid]
x = { kind = "uniform", range = [0.0, 6.283185307179586], cells = 10, periodic = true }
y = { kind = "stretched", range = [0.0, 6.283185307179586], fine = [2.0, 4.0], delta = 0.6, ratio = 1.2 }
z = { kind = "uniform", range = [0.0, 6.283185307179586], cells = 9, periodic = true }
[flow]
reynolds = 50.0
[boundary]
y_low = { kind = "wall" }
y_high = { kind = "symmetry" }
[time]
steps = 5
cfl = 0.9
[initial]
kind = "taylor_green_3d"
amplitude = 1.0
[output]
every = 1
"""

# 3D through-flow: inflow, convective outflow (flux correction over split faces), moving wall
CHANNEL_3D = """
[case]
name = "channel_mpi"
[grid]
x = { kind = "stretched", range = [0.0, 3.0], fine = [0.5, 2.0], delta = 0.25, ratio = 1.2 }
y = { kind = "uniform", range = [0.0, 1.0], cells = 7 }
z = { kind = "stretched", range = [0.0, 1.0], fine = [0.2, 0.6], delta = 0.1, ratio = 1.2 }
[flow]
reynolds = 200.0
[boundary]
x_low = { kind = "inflow", velocity = [1.0, 0.0, 0.1] }
x_high = { kind = "convective_outflow" }
y_low = { kind = "wall" }
y_high = { kind = "convective_outflow" }
z_low = { kind = "symmetry" }
z_high = { kind = "wall", velocity = [0.5, 0.0, 0.0] }
[time]
steps = 5
cfl = 0.8
[output]
every = 1
"""


def write_case(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_cli(case, out, ranks=1, extra=(), timeout=300):
    """``ibm-solver run CASE --out OUT`` on ``ranks`` ranks; the CompletedProcess."""
    if ranks > 1 and MPIEXEC is None:
        pytest.skip("mpiexec not found")
    launcher = [MPIEXEC, "-n", str(ranks)] if ranks > 1 else []
    cmd = [*launcher, sys.executable, "-m", "ibm_solver.cli", "run", str(case), "--out", str(out),
           "--progress", "none", *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=ENV, cwd=ROOT)


def run_ok(case, out, ranks=1, extra=()):
    result = run_cli(case, out, ranks, extra)
    assert result.returncode == 0, f"{ranks} ranks: rc {result.returncode}\n{result.stderr[-4000:]}"
    return result


def load_state(out):
    with h5py.File(Path(out) / "checkpoint.h5", "r") as f:
        return {name: f[name][...] for name in "uvwp"}, dict(f.attrs)


def assert_same_state(a, b, label):
    arrays_a, attrs_a = load_state(a)
    arrays_b, attrs_b = load_state(b)
    assert int(attrs_a["step"]) == int(attrs_b["step"])
    assert abs(float(attrs_a["t"]) - float(attrs_b["t"])) <= TOL * abs(float(attrs_a["t"]))
    for name in "uvwp":
        x, y = arrays_a[name], arrays_b[name]
        assert x.shape == y.shape
        scale = np.max(np.abs(x))
        assert np.max(np.abs(x - y)) <= TOL * max(scale, 1e-300), (
            f"{label}: {name} differs by {np.max(np.abs(x - y)):.3e} (scale {scale:.3e})")


@pytest.mark.parametrize("ranks", [2, 4])
def test_cavity_2d_serial_equals_mpi(tmp_path, ranks):
    case = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=6, checkpoint_every=0))
    run_ok(case, tmp_path / "serial")
    result = run_ok(case, tmp_path / "mpi", ranks)
    assert f"on {ranks} MPI ranks" in result.stderr
    assert_same_state(tmp_path / "serial", tmp_path / "mpi", f"cavity, {ranks} ranks")
    # rank 0 wrote every output, once
    ts_s, ts_m = read_timeseries(tmp_path / "serial" / "timeseries.h5"), read_timeseries(tmp_path / "mpi" / "timeseries.h5")
    assert np.array_equal(ts_s["step"], ts_m["step"])
    np.testing.assert_allclose(ts_m["kinetic_energy"], ts_s["kinetic_energy"], rtol=TOL, atol=0)
    summary = json.loads((tmp_path / "mpi" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["final_step"] == 6
    assert (tmp_path / "mpi" / "fields_0000.h5").exists()
    assert sorted(p.name for p in (tmp_path / "mpi").glob("*.tmp*")) == []


@pytest.mark.parametrize("ranks,dims", [(2, None), (4, None), (4, "4x1")])
def test_taylor_green_3d_serial_equals_mpi(tmp_path, ranks, dims):
    case = write_case(tmp_path, TAYLOR_GREEN_3D)
    run_ok(case, tmp_path / "serial")
    run_ok(case, tmp_path / "mpi", ranks, extra=("--dims", dims) if dims else ())
    assert_same_state(tmp_path / "serial", tmp_path / "mpi", f"Taylor-Green 3D, {ranks} ranks, dims {dims}")


def test_channel_3d_inflow_outflow_serial_equals_mpi(tmp_path):
    case = write_case(tmp_path, CHANNEL_3D)
    run_ok(case, tmp_path / "serial")
    run_ok(case, tmp_path / "mpi", 4)
    assert_same_state(tmp_path / "serial", tmp_path / "mpi", "channel 3D, 4 ranks")
    # the flow did develop (so the comparison compares something)
    arrays, _ = load_state(tmp_path / "serial")
    assert np.max(np.abs(arrays["v"])) > 1e-3


@pytest.mark.parametrize("first,second", [(2, 1), (1, 2)])
def test_checkpoint_restart_across_rank_counts(tmp_path, first, second):
    full = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=8, checkpoint_every=0), "full.toml")
    part = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=4, checkpoint_every=0), "part.toml")
    run_ok(full, tmp_path / "uninterrupted")
    run_ok(part, tmp_path / "restarted", first)
    result = run_ok(full, tmp_path / "restarted", second, extra=("--restart",))
    assert "restarting from" in result.stderr
    assert_same_state(tmp_path / "uninterrupted", tmp_path / "restarted", f"restart {first} -> {second} ranks")
    ts_u = read_timeseries(tmp_path / "uninterrupted" / "timeseries.h5")
    ts_r = read_timeseries(tmp_path / "restarted" / "timeseries.h5")
    assert np.array_equal(ts_u["step"], ts_r["step"])
    np.testing.assert_allclose(ts_r["t"], ts_u["t"], rtol=TOL, atol=0)
    summary = json.loads((tmp_path / "restarted" / "summary.json").read_text())
    assert summary["restarted_from_step"] == 4 and summary["final_step"] == 8


def test_checkpoint_of_another_case_or_grid_refused_under_mpi(tmp_path):
    base = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=2, checkpoint_every=0), "base.toml")
    run_ok(base, tmp_path / "run", 2)
    other_case = write_case(tmp_path, CAVITY_2D.format(reynolds=400.0, steps=4, checkpoint_every=0), "re400.toml")
    result = run_cli(other_case, tmp_path / "run", 2, extra=("--restart",))
    assert result.returncode == 2, result.stderr[-3000:]
    assert "case error: restart:" in result.stderr and "another case" in result.stderr
    other_grid = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=4, checkpoint_every=0)
                            .replace("delta = 0.05, ratio = 1.2", "delta = 0.1, ratio = 1.2"), "coarse.toml")
    result = run_cli(other_grid, tmp_path / "run", 2, extra=("--restart",))
    assert result.returncode == 2, result.stderr[-3000:]
    assert "case error: restart:" in result.stderr and "grid" in result.stderr
    # the refused restarts left the checkpoint as it was
    _, attrs = load_state(tmp_path / "run")
    assert int(attrs["step"]) == 2


def test_more_ranks_than_the_grid_can_split(tmp_path):
    tiny = """
[case]
name = "tiny"
[grid]
x = { kind = "uniform", range = [0.0, 1.0], cells = 2 }
y = { kind = "uniform", range = [0.0, 1.0], cells = 2 }
z = { kind = "2d" }
[flow]
reynolds = 10.0
[time]
steps = 1
"""
    case = write_case(tmp_path, tiny)
    result = run_cli(case, tmp_path / "tiny", 3)
    assert result.returncode == 2, result.stderr[-3000:]
    assert "case error: parallel.ranks:" in result.stderr
    assert "at most 2 ranks" in result.stderr
    result = run_cli(case, tmp_path / "tiny", 2, extra=("--dims", "1x2"))
    assert result.returncode == 2, result.stderr[-3000:]
    assert "case error: parallel.dims:" in result.stderr


@pytest.mark.parametrize("ranks,mode", [(2, "3d"), (4, "3d"), (3, "2d")])
def test_moving_body_serial_equals_mpi(ranks, mode):
    """tests/mpi_bodies.py: an oscillating plate across block boundaries (forcing points, mass source,
    force integrals) on P ranks against the serial run on rank 0, to 1e-12."""
    if MPIEXEC is None:
        pytest.skip("mpiexec not found")
    cmd = [MPIEXEC, "-n", str(ranks), sys.executable, str(ROOT / "tests" / "mpi_bodies.py"), mode]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=ENV, cwd=ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert f"MPI BODY CHECKS PASSED on {ranks} ranks" in result.stdout


def _h5_arrays(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[...]) if isinstance(obj, h5py.Dataset) else None)
    return out


def assert_same_h5(a, b, label):
    xa, xb = _h5_arrays(a), _h5_arrays(b)
    assert sorted(xa) == sorted(xb), label
    for name in xa:
        x, y = xa[name], xb[name]
        assert x.shape == y.shape, (label, name)
        if x.dtype.kind == "f":
            scale = np.max(np.abs(x)) if x.size else 0.0
            assert np.max(np.abs(x - y), initial=0.0) <= TOL * max(scale, 1e-300), (label, name)
        else:
            assert np.array_equal(x, y), (label, name)


@pytest.mark.slow
def test_bundled_beetle_on_two_ranks_and_restart_on_one(tmp_path):
    """The bundled flapping case (wing body, forces.h5, downwash, Q snapshot) on 2 ranks = serial; a run
    stopped at step 10 on 2 ranks and finished on 1 reproduces it."""
    from ibm_solver.commands.run import bundled_case_path

    sheet_text = bundled_case_path().read_text()
    assert 'plate_model = "sheet"' in sheet_text
    # a sheet runs on one rank: refused under mpiexec with exit 2, naming the key
    sheet = write_case(tmp_path, sheet_text, "sheet.toml")
    result = run_cli(sheet, tmp_path / "sheet", 2)
    assert result.returncode == 2 and "bodies.wing.plate_model" in result.stderr, result.stderr[-3000:]
    text = sheet_text.replace('plate_model = "sheet"', 'plate_model = "slab"')
    full = write_case(tmp_path, text, "full.toml")
    assert "\n[time]\n" in text
    part = write_case(tmp_path, text.replace("\n[time]\n", "\n[time]\nsteps = 10\n"), "part.toml")
    run_ok(full, tmp_path / "serial")
    run_ok(full, tmp_path / "mpi", 2)
    for name in ("checkpoint.h5", "forces.h5", "downwash.h5", "vortex_0000.h5"):
        assert_same_h5(tmp_path / "serial" / name, tmp_path / "mpi" / name, f"beetle 2 ranks: {name}")
    summary = json.loads((tmp_path / "mpi" / "summary.json").read_text())
    assert summary["status"] == "completed" and "reference" in summary
    run_ok(part, tmp_path / "restarted", 2)
    run_ok(full, tmp_path / "restarted", 1, extra=("--restart",))
    for name in ("checkpoint.h5", "forces.h5"):
        assert_same_h5(tmp_path / "serial" / name, tmp_path / "restarted" / name, f"beetle restart 2 -> 1: {name}")


@pytest.mark.slow
def test_error_on_one_rank_only_aborts_the_job(tmp_path):
    """A case error on rank 1 alone: the job ends with exit 2 and the message (no hang); a collective
    case error is printed once."""
    if MPIEXEC is None:
        pytest.skip("mpiexec not found")
    case = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=50, checkpoint_every=0))
    cmd = [MPIEXEC, "-n", "2", sys.executable, str(ROOT / "tests" / "mpi_rank_failure.py"), "run", str(case),
           "--out", str(tmp_path / "run"), "--progress", "none"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=ENV, cwd=ROOT)
    assert result.returncode == 2, result.stderr[-3000:]
    assert "[rank 1] case error: test.rank_failure: raised on rank 1 only" in result.stderr
    result = run_cli(case, tmp_path / "dims", 2, extra=("--dims", "2x2"))
    assert result.returncode == 2, result.stderr[-3000:]
    assert result.stderr.count("case error: parallel.dims:") == 1


def test_bench_on_two_ranks_reports_once(tmp_path):
    """``mpiexec -n 2 ibm-solver bench --json``: one JSON report (rank 0) of the distributed run."""
    if MPIEXEC is None:
        pytest.skip("mpiexec not found")
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "ibm_solver.cli", "-q", "bench", "--cells", "8000",
           "--steps", "2", "--json", "--plate"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=ENV, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout)   # a second report would not parse
    assert report["ranks"] == 2 and report["dims"][0] * report["dims"][1] == 2
    assert report["cells"] >= 8000 * 0.8 and report["max_divergence"] < 1e-10


def test_sigterm_to_mpiexec_stops_every_rank_with_one_checkpoint(tmp_path):
    """SIGTERM to the launcher (a batch scheduler's time limit): the ranks agree on the step, write one
    checkpoint and an "interrupted" summary, exit 143; the checkpoint restarts serially."""
    if MPIEXEC is None:
        pytest.skip("mpiexec not found")
    case = write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=10 ** 6, checkpoint_every=0))
    out = tmp_path / "run"
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "ibm_solver.cli", "run", str(case), "--out", str(out),
           "--progress", "none"]
    returncode, err = sigterm_while_stepping(cmd, out, env=ENV, cwd=ROOT)
    assert returncode == 143, err[-3000:]
    assert err.count("interrupted: stopped by SIGTERM") == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert int(f.attrs["step"]) == summary["final_step"] > 0
    steps = summary["final_step"] + 5
    again = subprocess.run([sys.executable, "-m", "ibm_solver.cli", "run",
                            str(write_case(tmp_path, CAVITY_2D.format(reynolds=100.0, steps=steps, checkpoint_every=0))),
                            "--out", str(out), "--restart", "--progress", "none"],
                           capture_output=True, text=True, timeout=120, env=ENV, cwd=ROOT)
    assert again.returncode == 0, again.stderr[-3000:]
    assert json.loads((out / "summary.json").read_text())["final_step"] == steps
