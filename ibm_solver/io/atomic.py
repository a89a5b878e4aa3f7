"""Atomic file replacement: a reader (or a crash) sees either the old file or the complete new one."""
from __future__ import annotations

from contextlib import contextmanager
import json
import os
from pathlib import Path


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_output(path, keep_previous=None):
    """Yield a temporary path next to ``path``; on normal exit fsync it and rename it over ``path``.

    The caller writes and closes the temporary file inside the ``with`` block.  If the block raises
    (or the process dies), ``path`` is untouched; the temporary file is removed when possible.
    ``keep_previous``: a path that receives the file ``path`` held before (a rotation of two: a crash at
    any moment leaves at least one complete file of the two).
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        yield tmp
        _fsync_path(tmp)
        if keep_previous is not None and path.exists():
            os.replace(path, keep_previous)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    try:
        _fsync_path(path.parent)
    except OSError:  # some file systems refuse directory fsync; the rename is still atomic
        pass


def write_text_atomic(path, text: str) -> None:
    with atomic_output(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def write_json_atomic(path, obj) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(o):
    try:
        import numpy as np
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:
        pass
    return str(o)
