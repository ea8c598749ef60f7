"""Deterministic SIGINT/SIGTERM handling for the bag nodes.

The recorder must close its bag on every SIGINT/SIGTERM. With rclpy's own signal handlers a
signal was occasionally lost under load (measured: 1 in ~25 stops left the recorder spinning
until a second signal), so these nodes turn rclpy's handlers off
(``SignalHandlerOptions.NO``) and install Python handlers that only set an Event; the spin loop
(``spin_once`` with a 0.1 s timeout) checks it, so a stop takes at most ~0.1 s.
"""
from __future__ import annotations

import signal
import threading


class StopOnSignal:
    """Sets ``event`` on SIGINT or SIGTERM; ``signum`` tells which one arrived."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None

    def install(self) -> 'StopOnSignal':
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, self._handler)
        return self

    def _handler(self, signum, _frame) -> None:
        self.signum = signum
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()
