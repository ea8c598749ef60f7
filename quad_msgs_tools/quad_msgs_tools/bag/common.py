"""Shared pieces of the bag tools that need neither rclpy nor matplotlib.

Errors, storage detection, the journal file name and a throttled progress printer.
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

JOURNAL_NAME = 'quad_bag_journal.jsonl'
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}


class BagError(Exception):
    """A bag could not be read, written or repaired; the message is one line for the user."""


def storage_file(bag: Path) -> tuple[str, Path] | None:
    """The (storage id, file) of a bag directory, from its files (metadata.yaml not needed)."""
    for storage, suffix in STORAGE_SUFFIX.items():
        files = sorted(p for p in bag.glob(f'*{suffix}') if p.is_file())
        if files:
            return storage, files[0]
    return None


def check_bag_dir(path: Path) -> None:
    """Raise BagError with a helpful one-line message if ``path`` is not a readable bag.

    Raises:
        BagError: missing path, not a directory, no metadata.yaml (unclosed bag), no storage.
    """
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if not path.is_dir():
        raise BagError(f'{path}: not a rosbag2 bag (a bag is a directory with metadata.yaml)')
    if not (path / 'metadata.yaml').exists():
        if (path / JOURNAL_NAME).exists() or storage_file(path) is not None:
            raise BagError(f'{path}: bag was not closed (recorder killed?): '
                           f'run `quad-bag recover {path}`')
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')


class Progress:
    """Throttled progress lines on stderr (one per ``period_s`` at most, after ``delay_s``)."""

    def __init__(self, label: str, total: int | None = None, enabled: bool = True,
                 period_s: float = 1.0, delay_s: float = 1.0) -> None:
        self.label = label
        self.total = total
        self.enabled = enabled
        self.period_s = period_s
        self._t0 = time.monotonic()
        self._next = self._t0 + delay_s
        self._shown = False
        self._tty = sys.stderr.isatty()

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.period_s
        if self.total:
            text = f'{self.label}: {done}/{self.total} ({100.0 * done / self.total:.0f} %)'
        else:
            text = f'{self.label}: {done}'
        self._shown = True
        sys.stderr.write(('\r' + text) if self._tty else (text + '\n'))
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled and self._shown:
            prefix = '\r' if self._tty else ''
            sys.stderr.write(f'{prefix}{self.label}: done ({time.monotonic() - self._t0:.1f} s)\n')
            sys.stderr.flush()
