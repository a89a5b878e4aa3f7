"""The run loop: restart reproduces an uninterrupted run exactly, guards, output schedules, the CLI."""
from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

from ibm_solver.observers import StepCallback
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.errors import DivergenceError, RunInterrupted
from ibm_solver.io.timeseries import read_timeseries
from ibm_solver.simulation import Simulation

from conftest import sigterm_while_stepping

CAVITY = {
    "case": {"name": "cavity_test"},
    "grid": {"x": {"kind": "uniform", "range": [0.0, 1.0], "cells": 16},
             "y": {"kind": "stretched", "range": [0.0, 1.0], "fine": [0.25, 0.75], "delta": 0.05, "ratio": 1.2},
             "z": {"kind": "2d"}},
    "flow": {"reynolds": 100.0},
    "boundary": {"y_high": {"kind": "wall", "velocity": [1.0, 0.0, 0.0]}},
    "time": {"steps": 16, "cfl": 0.8},
    "output": {"every": 2, "fields_final": False},
}


def case_with(base=CAVITY, **sections):
    d = copy.deepcopy(base)
    for name, values in sections.items():
        d.setdefault(name, {}).update(values)
    return case_from_dict(d)


def checkpoint_arrays(path):
    with h5py.File(path, "r") as f:
        return {k: f[k][...] for k in "uvwp"}, dict(f.attrs)


def test_restart_reproduces_uninterrupted_run_bit_for_bit(tmp_path):
    full = Simulation(case_with(), tmp_path / "full", progress="none")
    full.run()
    half = Simulation(case_with(time={"steps": 8}), tmp_path / "split", progress="none")
    half.run()
    assert half.state.step == 8
    resumed = Simulation(case_with(), tmp_path / "split", restart=True, progress="none")
    assert resumed.state.step == 8 and resumed.dt_prev == half.dt_prev
    resumed.run()
    a, attrs_a = checkpoint_arrays(tmp_path / "full" / "checkpoint.h5")
    b, attrs_b = checkpoint_arrays(tmp_path / "split" / "checkpoint.h5")
    assert attrs_a["step"] == attrs_b["step"] == 16
    assert attrs_a["t"] == attrs_b["t"]
    for name in "uvwp":
        assert np.array_equal(a[name], b[name]), name
    assert np.abs(a["u"]).max() > 0.1            # the flow did develop
    ts_a, ts_b = read_timeseries(tmp_path / "full" / "timeseries.h5"), read_timeseries(tmp_path / "split" / "timeseries.h5")
    for col in ("t", "step", "dt", "kinetic_energy"):
        assert np.array_equal(ts_a[col], ts_b[col]), col


def test_total_wall_time_adds_up_over_restarts(tmp_path):
    half = Simulation(case_with(time={"steps": 8}), tmp_path, progress="none")
    first = half.run()
    with h5py.File(tmp_path / "checkpoint.h5", "r") as f:
        saved = float(f["run"].attrs["wall_s_total"])
    assert saved == first["wall_s_total"] == first["wall_s"] > 0.0
    resumed = Simulation(case_with(), tmp_path, restart=True, progress="none")
    second = resumed.run()
    assert second["steps"] == 8 and second["wall_s"] > 0.0
    assert second["wall_s_total"] == pytest.approx(saved + second["wall_s"], rel=1e-12)
    # a checkpoint without the record (older format) gives an unknown total, not a wrong one
    with h5py.File(tmp_path / "checkpoint.h5", "a") as f:
        del f["run"].attrs["wall_s_total"]
    third = Simulation(case_with(time={"steps": 20}), tmp_path, restart=True, progress="none").run()
    assert third["wall_s_total"] is None and third["wall_s"] > 0.0


def test_restart_of_another_case_refused(tmp_path):
    Simulation(case_with(time={"steps": 2}), tmp_path, progress="none").run()
    from ibm_solver.errors import CaseError
    with pytest.raises(CaseError) as info:
        Simulation(case_with(flow={"reynolds": 200.0}), tmp_path, restart=True, progress="none")
    assert info.value.key == "restart"


def test_nan_guard_keeps_last_good_checkpoint(tmp_path):
    sim = Simulation(case_with(output={"checkpoint_every": 5}, time={"steps": 20}), tmp_path, progress="none")

    def poison(s):   # observers see a state that passed the guards; the next step carries the NaN
        if s.state.step == 11:
            s.state.u[3, 4, 1] = np.nan

    sim.observers.append(StepCallback(poison))
    with pytest.raises(DivergenceError, match="NaN"):
        sim.run()
    arrays, attrs = checkpoint_arrays(tmp_path / "checkpoint.h5")
    assert attrs["step"] == 10
    assert all(np.isfinite(a).all() for a in arrays.values())
    _, previous = checkpoint_arrays(tmp_path / "checkpoint.prev.h5")   # the one before is kept too
    assert previous["step"] == 5
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["final_step"] == 12
    # the kept checkpoint restarts cleanly
    again = Simulation(case_with(output={"checkpoint_every": 5}, time={"steps": 12}), tmp_path,
                       restart=True, progress="none")
    assert again.run()["final_step"] == 12


def test_cfl_runaway_with_fixed_dt_raises(tmp_path):
    case = case_from_dict({**copy.deepcopy(CAVITY), "time": {"steps": 5, "dt": 0.5}})
    with pytest.raises(DivergenceError, match="CFL"):
        Simulation(case, tmp_path, progress="none").run()


def test_adaptive_dt_hits_snapshot_and_end_times(tmp_path):
    case = case_from_dict({**copy.deepcopy(CAVITY), "time": {"end_time": 0.7, "cfl": 0.8},
                           "output": {"fields_at": [0.0, 0.3, 0.55], "every": 1}})
    summary = Simulation(case, tmp_path, progress="none").run()
    times = []
    for k in range(4):
        with h5py.File(tmp_path / f"fields_{k:04d}.h5", "r") as f:
            times.append(float(f.attrs["t"]))
    assert times == pytest.approx([0.0, 0.3, 0.55, 0.7], abs=1e-12, rel=0)
    assert summary["final_t"] == pytest.approx(0.7, abs=1e-12, rel=0)
    ts = read_timeseries(tmp_path / "timeseries.h5")
    assert ts["cfl"][1:].max() <= 0.8 * 1.05      # measured after the step, so slightly above the target
    assert summary["max_divergence"] < 1e-10
    assert (tmp_path / "fields.xdmf").exists()


def test_taylor_green_2d_decays_at_the_viscous_rate(tmp_path):
    """Periodic Taylor-Green vortex: KE(t) = KE(0) exp(-4 t / Re) (one wavelength per 2 pi box)."""
    import math
    case = case_from_dict({
        "case": {"name": "tg"},
        "grid": {"x": {"kind": "uniform", "range": [0.0, 2 * math.pi], "cells": 32, "periodic": True},
                 "y": {"kind": "uniform", "range": [0.0, 2 * math.pi], "cells": 32, "periodic": True},
                 "z": {"kind": "2d"}},
        "flow": {"reynolds": 10.0}, "time": {"end_time": 1.0, "cfl": 0.5},
        "initial": {"kind": "taylor_green_2d"}, "output": {"every": 1, "fields_final": False}})
    Simulation(case, tmp_path, progress="none").run()
    ts = read_timeseries(tmp_path / "timeseries.h5")
    ratio = ts["kinetic_energy"][-1] / ts["kinetic_energy"][0]
    assert ratio == pytest.approx(math.exp(-4.0 * ts["t"][-1] / 10.0), rel=1e-2)


def run_cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "ibm_solver.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def test_cli_default_case_end_to_end(tmp_path):
    r = run_cli("run", "--out", str(tmp_path / "out"), "--progress", "line")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["final_t"] == pytest.approx(2.0, abs=1e-12)
    assert summary["max_divergence"] < 1e-10
    for name in ("timeseries.h5", "fields.xdmf", "fields_0000.h5", "checkpoint.h5", "run.log"):
        assert (tmp_path / "out" / name).exists(), name


def test_cli_divergence_exit_3(tmp_path):
    case = tmp_path / "blowup.toml"
    case.write_text('[case]\nname = "blowup"\n[grid]\nx = { kind = "uniform", range = [0, 1], cells = 16 }\n'
                    'y = { kind = "uniform", range = [0, 1], cells = 16 }\nz = { kind = "2d" }\n'
                    '[flow]\nreynolds = 100\n[boundary]\ny_high = { kind = "wall", velocity = [1, 0, 0] }\n'
                    '[time]\nsteps = 5\ndt = 0.5\n')
    r = run_cli("run", str(case), "--out", str(tmp_path / "o"), "--progress", "none")
    assert r.returncode == 3
    assert "diverged" in r.stderr and "CFL" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_stop_signal_checkpoints_after_the_step_and_restarts_exactly(tmp_path, signum):
    full = Simulation(case_with(), tmp_path / "full", progress="none")
    full.run()
    sim = Simulation(case_with(), tmp_path / "split", progress="none")

    def send(s):
        if s.state.step == 7:
            os.kill(os.getpid(), signum)   # the handler only sets a flag: the step finishes

    sim.observers.append(StepCallback(send))
    with pytest.raises(RunInterrupted) as info:
        sim.run()
    assert info.value.signum == signum
    assert signal.getsignal(signum) is not sim   # the previous handler is back
    arrays, attrs = checkpoint_arrays(tmp_path / "split" / "checkpoint.h5")
    assert attrs["step"] == 7
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["final_step"] == 7
    assert signal.Signals(signum).name in summary["reason"]
    resumed = Simulation(case_with(), tmp_path / "split", restart=True, progress="none")
    resumed.run()
    a, _ = checkpoint_arrays(tmp_path / "full" / "checkpoint.h5")
    b, attrs_b = checkpoint_arrays(tmp_path / "split" / "checkpoint.h5")
    assert attrs_b["step"] == 16
    for name in "uvwp":
        assert np.array_equal(a[name], b[name]), name


def test_cli_sigterm_exits_143_with_a_checkpoint(tmp_path):
    case = tmp_path / "long.toml"
    case.write_text('[case]\nname = "long"\n[grid]\nx = { kind = "uniform", range = [0, 1], cells = 32 }\n'
                    'y = { kind = "uniform", range = [0, 1], cells = 32 }\nz = { kind = "2d" }\n'
                    '[flow]\nreynolds = 100\n[boundary]\ny_high = { kind = "wall", velocity = [1, 0, 0] }\n'
                    '[time]\nsteps = 1000000\ncfl = 0.5\n[output]\nevery = 1\nfields_final = false\n')
    out = tmp_path / "o"
    returncode, err = sigterm_while_stepping([sys.executable, "-m", "ibm_solver.cli", "run", str(case), "--out",
                                              str(out), "--progress", "line"], out)
    assert returncode == 143, err
    assert "interrupted: stopped by SIGTERM" in err and "--restart" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert int(f.attrs["step"]) == summary["final_step"] > 0
