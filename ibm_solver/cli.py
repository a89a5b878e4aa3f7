"""``ibm-solver``: one subcommand per module in :mod:`ibm_solver.commands`.

Each command module exposes ``add_parser(subparsers)`` and ``run(args) -> int``.  Errors with a
user-facing meaning become one line on stderr and an exit status: CaseError -> 2, DivergenceError -> 3,
RunInterrupted (SIGINT / SIGTERM: checkpoint written after the current step) -> 128 + signal number.
"""
from __future__ import annotations

import argparse
import sys

from .commands import bench, compare, optimize, qs, run
from .errors import CaseError, DivergenceError, RunInterrupted

COMMANDS = {"run": run, "bench": bench, "qs": qs, "compare": compare, "optimize": optimize}

EXIT_OK, EXIT_CASE_ERROR, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 2, 3, 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ibm-solver", description="Immersed-boundary Navier-Stokes solver and "
                                     "quasi-steady blade-element model for flapping wings.")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def _rank_tag() -> str:
    """"[rank r] " on MPI ranks other than 0 (every rank reports a collective error), else ""."""
    from .ns.parallel import world_rank
    rank = world_rank()
    return f"[rank {rank}] " if rank else ""


def _mpi_world():
    """COMM_WORLD when this process runs MPI with more than one rank (mpi4py already initialized), else None."""
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is None or not mpi.Is_initialized() or mpi.Is_finalized() or mpi.COMM_WORLD.Get_size() < 2:
        return None
    return mpi.COMM_WORLD


ERROR_AGREEMENT_S = 10.0   # how long a failed rank waits for the others to fail too before aborting


def _every_rank_stopped() -> bool:
    """Under MPI: whether every rank reached this error path (a collective error: a refused case,
    checkpoint or rank count), by a non-blocking barrier on a communicator used for nothing else,
    waited for at most ERROR_AGREEMENT_S."""
    import time
    from .ns.parallel import error_comm

    comm = error_comm()
    if comm is None:
        return False
    request = comm.Ibarrier()
    deadline = time.monotonic() + ERROR_AGREEMENT_S
    while time.monotonic() < deadline:
        if request.Test():
            return True
        time.sleep(0.01)
    return False


def _abort_other_ranks(code: int) -> None:
    """Under MPI, end the whole job with ``code`` (mpiexec exits with it): a rank that stops alone would
    leave the others waiting in a collective call for ever."""
    world = _mpi_world()
    if world is not None:
        sys.stderr.flush()
        sys.stdout.flush()
        world.Abort(code)


def _stop(message: str, code: int) -> int:
    """Report a user-facing error and give the exit status.  Under MPI a collective error is printed
    once (rank 0) and every rank exits normally; an error of some ranks only is printed by each of them
    (tagged with the rank) and aborts the job with ``code``."""
    if _mpi_world() is None:
        print(_rank_tag() + message, file=sys.stderr)
        return code
    if _every_rank_stopped():
        if not _rank_tag():
            print(message, file=sys.stderr)
        return code
    print(_rank_tag() + message, file=sys.stderr)
    _abort_other_ranks(code)
    return code


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    module = COMMANDS[args.command]
    try:
        return int(module.run(args) or 0)
    except CaseError as e:
        return _stop(f"case error: {e.key}: {e.message}" if e.key else f"case error: {e.message}",
                     EXIT_CASE_ERROR)
    except DivergenceError as e:
        return _stop(f"diverged: {e}", EXIT_DIVERGED)
    except RunInterrupted as e:
        return _stop(f"interrupted: {e}", 128 + e.signum)
    except OSError as e:   # a file that cannot be read or written (permissions, disk full, a path under a file)
        name = f" {e.filename}" if getattr(e, "filename", None) else ""
        return _stop(f"I/O error:{name}: {e.strerror or e}", EXIT_CASE_ERROR)
    except Exception:
        if _mpi_world() is None:
            raise
        import traceback
        traceback.print_exc()
        _abort_other_ranks(1)
        raise
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
