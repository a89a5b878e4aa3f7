"""A run that kills itself (SIGKILL) at a chosen point, for tests/test_crash.py.

    python crash_child.py CASE OUT MODE STEP [--restart]

MODE: ``none`` (run to the end), ``rotation`` (between the two renames of the checkpoint rotation at the
checkpoint of step STEP: the old checkpoint is already checkpoint.prev.h5 and the new one not yet in
place), ``records`` (while timeseries.h5 is being rewritten, at the first flush after step STEP, its
temporary file half written), ``enospc`` (the disk is full at the checkpoint of step STEP: writing its
temporary file fails with ENOSPC); the run goes through ``ibm_solver.cli.main``, whose exit status is
the process's.
"""
from __future__ import annotations

import os
from pathlib import Path
import signal
import sys

import h5py

import errno

from ibm_solver import simulation
from ibm_solver.cli import main as cli_main
from ibm_solver.io import atomic, checkpoint, timeseries


def die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def main() -> int:
    case_path, out, mode, step = sys.argv[1], Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    restart = "--restart" in sys.argv
    sim = None
    real_init = simulation.Simulation.__init__

    def init(self, *args, **kwargs):
        nonlocal sim
        real_init(self, *args, **kwargs)
        sim = self
    simulation.Simulation.__init__ = init
    if mode == "rotation":
        real_replace = os.replace

        def replace(src, dst):
            real_replace(src, dst)
            if Path(dst).name == "checkpoint.prev.h5" and sim is not None and sim.state.step >= step:
                die()
        atomic.os.replace = replace
    elif mode == "records":
        real_write = timeseries.TimeSeriesWriter._write

        def write(writer):
            if writer.path.name == "timeseries.h5" and sim is not None and sim.state.step >= step:
                tmp = writer.path.with_name(writer.path.name + ".tmp")
                with h5py.File(tmp, "w") as f:     # a torn temporary file, then death
                    f["t"] = [0.0]
                die()
            real_write(writer)
        timeseries.TimeSeriesWriter._write = write
    elif mode == "enospc":
        real_atomic = checkpoint.atomic_output

        def full(path, keep_previous=None):
            if sim is not None and sim.state.step >= step:
                raise OSError(errno.ENOSPC, "No space left on device", str(path) + ".tmp")
            return real_atomic(path, keep_previous)
        checkpoint.atomic_output = full
    argv = ["-q", "run", case_path, "--out", str(out), "--progress", "none"] + (["--restart"] if restart else [])
    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
