"""``ibm-solver run [CASE.toml] [--out DIR] [--restart] [--dims P1xP2]``: run a flow case (default: the
bundled short beetle run, ``ibm_solver/cases/beetle_default.toml``).  Under ``mpiexec -n P`` (P > 1) the run is
distributed over P ranks (2D pencils,
docs/parallel.md); rank 0 writes every output and the log."""
from __future__ import annotations

import importlib.resources
import logging

from . import plain_text
from pathlib import Path

logger = logging.getLogger(__name__)

DEFAULT_CASE = "beetle_default.toml"


def add_parser(subparsers):
    p = subparsers.add_parser("run", help="run a flow case", description=plain_text(__doc__))
    p.add_argument("case", nargs="?",
                   help="case file (default: the bundled short flapping-wing run, ibm_solver/cases/beetle_default.toml)")
    p.add_argument("--out", help="output directory (default: runs/<case name>)")
    p.add_argument("--restart", action="store_true", help="continue from OUT/checkpoint.h5")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run already in OUT (its outputs are deleted first); without it a run "
                        "into a directory holding one is refused")
    p.add_argument("--progress", choices=("auto", "bar", "line", "none"), default="auto",
                   help="progress display (default: a bar on a terminal, log lines otherwise)")
    p.add_argument("--dims", help="MPI process grid P1xP2 (P1 * P2 = ranks; default: the most balanced "
                                  "split; see docs/parallel.md)")
    return p


def parse_dims(text):
    """``"P1xP2"`` -> (p1, p2); None stays None.  CaseError ``--dims`` otherwise."""
    from ..errors import CaseError

    if text is None:
        return None
    parts = str(text).lower().replace(",", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() and int(p) >= 1 for p in parts):
        raise CaseError("--dims", f"got {text!r}; allowed: two positive integers P1xP2, e.g. 4x2")
    return int(parts[0]), int(parts[1])


def bundled_case_path(name: str = DEFAULT_CASE) -> Path:
    return Path(str(importlib.resources.files("ibm_solver").joinpath("cases", name)))


def run(args) -> int:
    from ..casefile.loader import load_case
    from ..logging_setup import attach_log_file, log_level, setup_logging
    from ..simulation import Simulation

    from ..ns.parallel import world_rank, world_size

    from ..errors import CaseError

    if args.restart and args.overwrite:
        raise CaseError("--overwrite", "cannot be combined with --restart (a restart continues the run in OUT; "
                                       "--overwrite deletes it); allowed: one of the two")
    rank, size = world_rank(), world_size()   # from the launcher's environment: no mpi4py import here
    setup_logging(rank=rank, size=size, level=log_level(args), buffer=True)
    dims = parse_dims(getattr(args, "dims", None))
    path = Path(args.case) if args.case else bundled_case_path()
    case = load_case(path)
    out_dir = Path(args.out) if args.out else Path("runs") / case.name
    logger.info("case %s (%s) -> %s%s", case.name, path, out_dir, f" on {size} MPI ranks" if size > 1 else "")
    # everything is validated (case, bodies, output directory) before the first file is written
    sim = Simulation(case, out_dir, restart=args.restart, progress=args.progress, dims=dims,
                     overwrite=args.overwrite)
    attach_log_file(out_dir / "run.log", rank=rank, size=size)
    sim.run()
    return 0
