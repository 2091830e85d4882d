"""One writer at a time on a leaderboard directory.

``add``, ``render``, ``regroup``, ``retire`` and ``reproduce`` (once its runs are trained) read the evidence,
write to it and render what it gives. Two of them at once would each render from what they read, and the
last to write would drop the other's seeds from the tables. :func:`board_lock` holds an exclusive
``flock`` on ``<board>/.lock`` for the whole read-write-render, so a second writer waits for the first and then
renders from evidence that includes it. Re-entrant within a process (``add`` renders under its own lock).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["board_lock"]

_held: dict[Path, int] = {}  # lock depth per board held by this process


@contextlib.contextmanager
def board_lock(board: Path) -> Iterator[None]:
    """Hold the exclusive lock of the leaderboard directory ``board`` (created if missing)."""
    key = board.resolve()
    if _held.get(key):
        _held[key] += 1
        try:
            yield
        finally:
            _held[key] -= 1
        return
    board.mkdir(parents=True, exist_ok=True)
    fd = os.open(board / ".lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        _held[key] = 1
        try:
            yield
        finally:
            _held[key] = 0
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
