"""Logging for runs: rank 0 reports info, every rank reports warnings and errors tagged with its rank.

Messages go to stderr (through ``tqdm.write`` while a progress bar is shown, so the bar stays intact)
and, when a log file is given, to that file on rank 0.
"""
from __future__ import annotations

import logging
import sys

_HANDLER_TAG = "_ibm_solver_handler"
_HELD_LEVEL = "_ibm_solver_held_level"   # a terminal handler's level while the start of a run is held back


class _RankFilter(logging.Filter):
    """Adds ``record.rank_tag``; drops below-WARNING records on ranks other than 0."""

    def __init__(self, rank: int, size: int):
        super().__init__()
        self.rank = rank
        self.size = size

    def filter(self, record: logging.LogRecord) -> bool:
        show_rank = self.size > 1 and record.levelno >= logging.WARNING
        record.rank_tag = f"[rank {self.rank}] " if show_rank else ""
        return self.rank == 0 or record.levelno >= logging.WARNING


class _TqdmAwareHandler(logging.StreamHandler):
    """Writes through tqdm when a bar may be active, so log lines do not break it."""

    def emit(self, record):
        try:
            from tqdm import tqdm
            tqdm.write(self.format(record), file=self.stream)
        except Exception:  # pragma: no cover - fall back to the plain handler
            super().emit(record)


def log_level(args) -> int:
    """The logging level of the command-line flags: -v debug, -q warnings, else info."""
    if getattr(args, "verbose", False):
        return logging.DEBUG
    if getattr(args, "quiet", False):
        return logging.WARNING
    return logging.INFO


class _Buffer(logging.Handler):
    """Keeps the records of a run's start until its log file may be written (the case and the output
    directory validated): :func:`attach_log_file` writes them there first."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)


def _file_handler(log_file, rank: int, size: int) -> logging.Handler:
    fh = logging.FileHandler(log_file, mode="a", encoding="utf-8")
    fh.setLevel(logging.INFO)
    fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(rank_tag)s%(name)s: %(message)s"))
    fh.addFilter(_RankFilter(rank, size))
    setattr(fh, _HANDLER_TAG, True)
    return fh


def attach_log_file(log_file, rank: int = 0, size: int = 1) -> None:
    """Start writing the log to ``log_file`` (rank 0), beginning with the records kept since
    :func:`setup_logging` was called with ``buffer=True``."""
    root = logging.getLogger("ibm_solver")
    buffers = [h for h in root.handlers if isinstance(h, _Buffer)]
    for h in buffers:
        root.removeHandler(h)
    for h in root.handlers:   # the terminal gets the held-back lines, then everything at its level
        level = getattr(h, _HELD_LEVEL, None)
        if level is not None:
            for buf in buffers:
                for record in buf.records:
                    if level <= record.levelno < logging.WARNING and h.filter(record):
                        h.handle(record)
            h.setLevel(level)
            delattr(h, _HELD_LEVEL)
    if rank != 0:
        return
    fh = _file_handler(log_file, rank, size)
    for h in buffers:
        for record in h.records:
            if fh.filter(record):
                fh.handle(record)
    root.setLevel(min(root.level, logging.INFO))
    root.addHandler(fh)


def setup_logging(rank: int = 0, size: int = 1, level: int = logging.INFO, log_file=None,
                  buffer: bool = False) -> None:
    """Configure the ``ibm_solver`` logger (idempotent: replaces handlers installed earlier by this function).
    ``buffer``: keep the records for a log file that :func:`attach_log_file` opens later."""
    root = logging.getLogger("ibm_solver")
    for h in list(root.handlers):
        if getattr(h, _HANDLER_TAG, False):
            root.removeHandler(h)
            h.close()
    for h in list(root.handlers):
        if isinstance(h, _Buffer):
            root.removeHandler(h)
    root.setLevel(min(level, logging.INFO) if (log_file or buffer) else level)
    root.propagate = False
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(rank_tag)s%(message)s", datefmt="%H:%M:%S")
    handler = _TqdmAwareHandler(sys.stderr)
    handler.setLevel(level)
    handler.setFormatter(fmt)
    handler.addFilter(_RankFilter(rank, size))
    setattr(handler, _HANDLER_TAG, True)
    root.addHandler(handler)
    if log_file is not None and rank == 0:
        root.addHandler(_file_handler(log_file, rank, size))
    elif buffer:
        # until attach_log_file: the terminal shows warnings and errors only (a refused run prints its one
        # error line), the rest is kept and shown then
        if level < logging.WARNING:
            setattr(handler, _HELD_LEVEL, level)
            handler.setLevel(logging.WARNING)
        buf = _Buffer()
        buf.addFilter(_RankFilter(rank, size))
        root.addHandler(buf)
