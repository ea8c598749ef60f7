"""An exclusive advisory file lock shared by processes: one of them does a slow, cacheable job
(compiling the numba kernel, deriving a controller design) while the others wait for its result.

Pure Python (fcntl); never imports ROS.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from pathlib import Path
import time
from typing import Iterator

__all__ = ['file_lock']


@contextlib.contextmanager
def file_lock(path: Path, timeout_s: float = 900.0, poll_s: float = 0.05) -> Iterator[bool]:
    """Hold an exclusive advisory lock on ``path`` (created if needed) while the block runs.

    Waits up to ``timeout_s`` for another process to release it; yields True when the lock is
    held, False when it could not be taken (no lock support, unwritable folder, time-out): the
    caller then proceeds unlocked, which is only slower, never wrong.
    """
    fd = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield False
        return
    held = False
    deadline = time.monotonic() + timeout_s
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                held = True
                break
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES) or \
                        time.monotonic() >= deadline:
                    break
                time.sleep(poll_s)
        yield held
    finally:
        if held:
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
