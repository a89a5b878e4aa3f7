"""kill -9 at any moment, then ``--restart``: the final records and fields equal the uninterrupted run's,
bit for bit, with no gap and no duplicate row.

A small 2D cylinder in a stream (a body, so forces.h5 is written too) with a checkpoint every few steps.
The run is killed (SIGKILL) at random moments from outside, between the two renames of the checkpoint
rotation, and while the time series is being rewritten (tests/crash_child.py), then continued with
``--restart`` (or afresh with ``--overwrite`` when it died before its first checkpoint) until it ends.
"""
from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHILD = Path(__file__).with_name("crash_child.py")
STEPS = 160

CASE = f"""
[case]
name = "crash_cylinder"
[grid]
x = {{ kind = "uniform", range = [-3.0, 6.0], cells = 72 }}
y = {{ kind = "uniform", range = [-3.0, 3.0], cells = 48 }}
z = {{ kind = "2d" }}
[flow]
reynolds = 100.0
[boundary]
x_low = {{ kind = "inflow", velocity = [1.0, 0.0, 0.0] }}
x_high = {{ kind = "convective_outflow" }}
y_low = {{ kind = "symmetry" }}
y_high = {{ kind = "symmetry" }}
[time]
steps = {STEPS}
cfl = 0.8
[output]
every = 3
checkpoint_every = 9
checkpoint_wall_s = 0.0
fields_at = [1.0, 2.0, 3.0]
[bodies]
[[bodies.body]]
name = "cylinder"
shape = "cylinder"
radius = 0.5
"""


def env():
    e = dict(os.environ)
    e["NUMBA_NUM_THREADS"] = "1"
    return e


def child(case, out, mode="none", step=0, restart=False):
    cmd = [sys.executable, str(CHILD), str(case), str(out), mode, str(step)] + (["--restart"] if restart else [])
    return subprocess.run(cmd, env=env(), cwd=ROOT, capture_output=True, text=True, timeout=300)


def cli(case, out, *flags):
    cmd = [sys.executable, "-m", "ibm_solver.cli", "-q", "run", str(case), "--out", str(out),
           "--progress", "none", *flags]
    return cmd


def finish(case, out):
    """Continue a killed run until it completes (afresh when it died before its first checkpoint)."""
    flags = ("--restart",) if any((out / n).exists() for n in ("checkpoint.h5", "checkpoint.prev.h5")) \
        else ("--overwrite",)
    r = subprocess.run(cli(case, out, *flags), env=env(), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]


def arrays(path: Path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[...]) if isinstance(obj, h5py.Dataset) else None)
        out["@attrs"] = {k: v for k, v in f.attrs.items() if k not in ("wall_s_total",)}
    return out


def assert_same_outputs(a: Path, b: Path) -> None:
    names = ["timeseries.h5", "forces.h5", "checkpoint.h5"] + sorted(p.name for p in a.glob("fields_*.h5"))
    assert sorted(p.name for p in a.glob("fields_*.h5")) == sorted(p.name for p in b.glob("fields_*.h5"))
    for name in names:
        x, y = arrays(a / name), arrays(b / name)
        assert sorted(x) == sorted(y), name
        for key in x:
            if key == "@attrs":
                continue
            assert x[key].shape == y[key].shape and np.array_equal(x[key], y[key], equal_nan=True), (name, key)
    steps = arrays(b / "timeseries.h5")["step"]
    assert np.all(np.diff(steps) > 0)                     # no duplicate row, in order
    assert np.array_equal(steps, arrays(a / "timeseries.h5")["step"])   # no gap


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("crash")
    case = d / "case.toml"
    case.write_text(CASE)
    r = subprocess.run(cli(case, d / "full"), env=env(), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return case, d / "full"


def test_kill_at_random_moments_then_restart_equals_uninterrupted(reference, tmp_path):
    case, full = reference
    out = tmp_path / "killed"
    rng = np.random.default_rng(20261215)
    kills = 0
    for attempt in range(4):
        flags = ("--restart",) if (out / "checkpoint.h5").exists() or (out / "checkpoint.prev.h5").exists() \
            else (("--overwrite",) if out.exists() else ())
        proc = subprocess.Popen(cli(case, out, *flags), env=env(), cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        # wait for the run to start stepping, then kill it at a random moment
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not (out / "timeseries.h5").exists():
            time.sleep(0.01)
        time.sleep(float(rng.uniform(0.0, 1.5)))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
    finish(case, out)
    assert kills >= 1
    assert_same_outputs(full, out)


def test_disk_full_at_a_checkpoint_is_one_line_exit_2_and_keeps_the_last_checkpoint(reference, tmp_path):
    case, full = reference
    out = tmp_path / "full_disk"
    r = child(case, out, "enospc", 40)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0] and "Traceback" not in r.stderr
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert f.attrs["step"] == 36                      # the last checkpoint before the full disk
    finish(case, out)                                     # space again: --restart completes the run
    assert_same_outputs(full, out)


@pytest.mark.parametrize("mode, step", [("rotation", 40), ("records", 50)])
def test_kill_inside_a_checkpoint_or_a_record_write(reference, tmp_path, mode, step):
    case, full = reference
    out = tmp_path / mode
    r = child(case, out, mode, step)
    assert r.returncode == -signal.SIGKILL, r.stderr[-2000:]
    if mode == "rotation":   # killed between the renames: only the previous checkpoint is complete
        assert not (out / "checkpoint.h5").exists() and (out / "checkpoint.prev.h5").exists()
    else:                    # a torn temporary file beside the last complete time series
        assert (out / "timeseries.h5.tmp").exists()
        arrays(out / "timeseries.h5")
    finish(case, out)
    assert_same_outputs(full, out)
