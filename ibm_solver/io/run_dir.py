"""The run directory: what a run writes there, and the checks made before it writes anything.

A run directory holds one run's outputs (:data:`RUN_FILES`, :data:`RUN_PATTERNS`).  A fresh run into a
directory that already holds a run is refused unless ``overwrite`` is given, in which case that run's
outputs (and only those) are deleted first; so the outputs of two cases never mix.  Every check is made
before the first file is written, so a refused run leaves the directory exactly as it was.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import CaseError

RUN_FILES = ("summary.json", "checkpoint.h5", "checkpoint.prev.h5", "timeseries.h5", "forces.h5",
             "downwash.h5", "flapping_state.h5", "case.toml", "run.log", "fields.xdmf", "vortex.xdmf")
RUN_PATTERNS = ("fields_*.h5", "vortex_*.h5", "*.h5.tmp", "*.json.tmp", "*.toml.tmp", "*.xdmf.tmp")
# the files that mark a directory as holding a run
RUN_MARKERS = ("summary.json", "checkpoint.h5", "checkpoint.prev.h5", "timeseries.h5", "forces.h5")


def run_outputs(out_dir: Path) -> list[Path]:
    """The files of a run present in ``out_dir``."""
    found = [out_dir / name for name in RUN_FILES if (out_dir / name).is_file()]
    for pattern in RUN_PATTERNS:
        found += [p for p in sorted(out_dir.glob(pattern)) if p.is_file() and p not in found]
    return found


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_writable_dir(out_dir, key: str = "--out") -> None:
    """CaseError (``key``) unless ``out_dir`` is a directory that can be written, or can be made where it
    is; writes nothing."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise CaseError(key, f"{out_dir} is a file; allowed: a directory, or a path where one can be made")
    base = _nearest_existing(out_dir)
    if not base.is_dir():
        raise CaseError(key, f"{out_dir} lies under the file {base}; allowed: a path under directories")
    if not os.access(base, os.W_OK | os.X_OK):
        raise CaseError(key, f"cannot write to {base} (permission denied or a read-only file system); "
                             f"allowed: a writable directory")


def check_run_dir(out_dir, *, restart: bool, overwrite: bool) -> None:
    """CaseError (key ``--out``) unless a run may write into ``out_dir``; writes nothing."""
    out_dir = Path(out_dir)
    check_writable_dir(out_dir)
    if restart:
        if not out_dir.is_dir():
            raise CaseError("restart", f"{out_dir} does not exist; allowed: the directory of an earlier run of this case")
        return
    markers = [name for name in RUN_MARKERS if (out_dir / name).exists()]
    if markers and not overwrite:
        raise CaseError("--out", f"{out_dir} holds the outputs of a run ({', '.join(markers)}); pass --overwrite "
                                 f"to delete them and run afresh, or --restart to continue that run")


def prepare_run_dir(out_dir, *, restart: bool, overwrite: bool) -> None:
    """Create ``out_dir`` and, for a fresh run with ``overwrite``, delete the outputs of the run in it;
    then make sure a file can be written there (CaseError ``--out`` otherwise).  Call after
    :func:`check_run_dir` and every other check."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if overwrite and not restart:
            for path in run_outputs(out_dir):
                path.unlink()
        probe = out_dir / f".write_probe.{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise CaseError("--out", f"cannot write to {out_dir}: {e.strerror or e}") from None
