"""Input streams of a node: taking queued messages no executor serves, bounded discovery waits,
and an input's freshness on the node's clock."""
import time

def take_queued(sub, raw: bool, limit: int):
    """Yield ``(message, info)`` for every message queued in subscription ``sub`` (at most
    ``limit``): the take of a subscription no executor serves (the recorder's raw readers,
    lifecycle.ManagedNode.polled_sub)."""
    for _ in range(max(0, limit)):
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, raw)
        if taken is None:
            return
        yield taken


def wait_for_subscribers(publisher, timeout_sec: float, count: int = 1) -> bool:
    """Wait (bounded) until ``publisher`` has at least ``count`` matched subscriptions."""
    deadline = time.monotonic() + timeout_sec
    while time.monotonic() < deadline:
        if publisher.get_subscription_count() >= count:
            return True
        time.sleep(0.02)
    return publisher.get_subscription_count() >= count


class Freshness:
    """The age of one input on the node's clock; says once when it goes stale."""

    def __init__(self, name: str, timeout_s: float) -> None:
        self.name = name
        self.timeout_s = float(timeout_s)
        self.last_s: float | None = None
        self.stale = False

    def touch(self, now_s: float) -> bool:
        """Record a fresh sample; True if the input had been stale (a recovery)."""
        self.last_s = now_s
        was = self.stale
        self.stale = False
        return was

    def fresh(self, now_s: float) -> bool:
        """A sample came within the timeout."""
        return self.last_s is not None and now_s - self.last_s <= self.timeout_s

    def check(self, now_s: float) -> bool:
        """True exactly when the input has just gone stale (it had been seen before)."""
        if self.last_s is None or self.stale:
            return False
        if now_s - self.last_s > self.timeout_s:
            self.stale = True
            return True
        return False
