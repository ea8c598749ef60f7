"""A probe node on a private rclpy Context (``RosProbe``): collects topics, publishes, waits for
discovery and calls services with bounded spins; lifecycle calls on a node by name. Used by
the fault harness, the benchmarks and the tests."""
import time
from typing import Callable

class RosProbe:
    """An in-test rclpy node on a private Context with a background-free bounded spin.

    Usage::

        with RosProbe('probe') as probe:
            msgs = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
            probe.spin_until(lambda: len(msgs) > 10, timeout_sec=20)
    """

    def __init__(self, name: str = 'test_probe', use_sim_time: bool = False):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            name, context=self.context,
            parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> 'RosProbe':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        finally:
            self._rclpy.try_shutdown(context=self.context)

    def collect(self, msg_type, topic: str, qos_profile, keep: list | None = None) -> list:
        """Subscribe and append every message (with its receive time) to the returned list."""
        out: list = [] if keep is None else keep
        self.node.create_subscription(msg_type, topic, out.append, qos_profile)
        return out

    def spin_for(self, duration_sec: float) -> None:
        end = time.monotonic() + duration_sec
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, pred: Callable[[], bool], timeout_sec: float) -> bool:
        deadline = time.monotonic() + timeout_sec
        while time.monotonic() < deadline:
            if pred():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(pred())

    def wait_for_subscribers(self, publisher, timeout_sec: float, count: int = 1) -> bool:
        return self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout_sec)


def lifecycle_transition(probe: 'RosProbe', node: str, label: str | int,
                         timeout_sec: float = 60.0) -> bool | None:
    """Ask managed ``node`` (a full name, e.g. '/quad/plant_sim') for a transition by label
    ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown') or by id (an int, as the
    graph's lifecycle manager asks: lifecycle_msgs/Transition); its success, or None when the
    service or the answer did not come within ``timeout_sec``."""
    from lifecycle_msgs.srv import ChangeState
    cli = probe.node.create_client(ChangeState, f'{node}/change_state')
    try:
        if not probe.spin_until(cli.service_is_ready, timeout_sec):
            return None
        req = ChangeState.Request()
        if isinstance(label, int):
            req.transition.id = label
        else:
            req.transition.label = label
        fut = cli.call_async(req)
        if not probe.spin_until(fut.done, timeout_sec):
            return None
        return bool(fut.result().success) if fut.result() is not None else None
    finally:
        probe.node.destroy_client(cli)


def lifecycle_state(probe: 'RosProbe', node: str, timeout_sec: float = 30.0) -> str | None:
    """The lifecycle state label of managed ``node`` (None if it does not answer in time)."""
    from lifecycle_msgs.srv import GetState
    cli = probe.node.create_client(GetState, f'{node}/get_state')
    try:
        if not probe.spin_until(cli.service_is_ready, timeout_sec):
            return None
        fut = cli.call_async(GetState.Request())
        if not probe.spin_until(fut.done, timeout_sec):
            return None
        return fut.result().current_state.label if fut.result() is not None else None
    finally:
        probe.node.destroy_client(cli)
