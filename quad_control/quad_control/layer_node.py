"""Shared plumbing of the three control-layer nodes (not a node itself).

- the vehicle parameters (preset) and the controller design derived from them, once, at start;
- the ``<layer>/enable`` switch (std_msgs/Bool, transient local): a disabled layer publishes
  nothing;
- reference validation against the configured envelope (refused with a /diagnostics reason,
  the last good reference is held);
- input staleness (node_utils.Freshness) on the node's (sim) clock, reported once per episode.
"""
import hashlib
import math
import os
from pathlib import Path
import pickle

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_msgs.msg import Bool

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import parse_pose
from quad_msgs_tools.diagnostics import DiagnosticsReporter
from quad_msgs_tools.node_utils import Freshness, Param, check_envelope, declare_parameters

COMMON_PARAMS = [
    Param('vehicle.preset', 'os4', 'Vehicle parameter set the gains are designed for',
          read_only=True, choices=('os4', 'hummingbird')),
    Param('enabled_at_start', False, 'Layer enabled before the executive says so',
          read_only=True),
    Param('state_timeout_s', 0.1, 'State input older than this (sim) is stale [s]', min=0.005,
          max=10.0),
    Param('reference_timeout_s', 1.0, 'Reference older than this (sim) is reported stale [s]',
          min=0.01, max=1e6),
    Param('envelope.xy_max_m', 10.0, 'Largest |x|, |y| of a position reference [m]', min=0.1,
          max=1e4),
    Param('envelope.z_min_m', 0.0, 'Lowest z of a position reference [m]', min=-1.0, max=100.0),
    Param('envelope.z_max_m', 10.0, 'Highest z of a position reference [m]', min=0.1,
          max=1e4),
]


def load_design(params):
    """The controller design of ``params``, from an on-disk cache when the inputs are unchanged.

    The design (python-control, a numerical search) takes 3 s on a quiet machine and much more
    when several nodes start at once; the cache key hashes the parameters and the source of every
    module the design depends on, so a change to either re-derives the gains.
    """
    from quad_control.core.design import design_controllers
    import quad_control.core as ctl_core
    import quad_plant.core as plant_core
    h = hashlib.sha256(repr(params).encode())
    for pkg in (ctl_core, plant_core):
        for f in sorted(Path(pkg.__file__).parent.glob('*.py')):
            h.update(f.read_bytes())
    base = os.environ.get('QUAD_CACHE_DIR') or os.path.join(
        os.environ.get('VIRTUAL_ENV') or os.path.expanduser('~/.cache'), 'quad_cache')
    path = Path(base) / f'design_{h.hexdigest()[:24]}.pkl'
    try:
        with open(path, 'rb') as f:
            return pickle.load(f)
    except Exception:  # noqa: BLE001 - missing or unreadable cache: derive again
        pass
    design = design_controllers(params)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f'.{os.getpid()}.tmp')
        with open(tmp, 'wb') as f:
            pickle.dump(design, f)
        os.replace(tmp, path)
    except OSError:
        pass
    return design


class LayerNode(Node):
    """Base of angle_controller, height_controller and position_controller."""

    LAYER = ''

    def __init__(self, name: str, extra_params: list[Param], **node_kwargs) -> None:
        super().__init__(name, **node_kwargs)
        self.cfg = declare_parameters(self, COMMON_PARAMS + extra_params)
        from quad_plant.core import params as vehicle_sets
        self.vehicle = getattr(vehicle_sets, f'{self.cfg["vehicle.preset"]}_params')()
        self.design = load_design(self.vehicle)
        self.enabled = bool(self.cfg['enabled_at_start'])
        self.diag = DiagnosticsReporter(self)
        self.create_subscription(Bool, topics.enable_topic(self.LAYER), self._on_enable,
                                 qos.LATCHED)
        self.get_logger().info(f'{self.LAYER} layer ready ({self.cfg["vehicle.preset"]} design, '
                               f'{"enabled" if self.enabled else "disabled"})')

    # --- helpers ---------------------------------------------------------------------------
    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_enable(self, msg: Bool) -> None:
        if bool(msg.data) == self.enabled:
            return
        self.enabled = bool(msg.data)
        self.get_logger().info(f'{self.LAYER} layer {"enabled" if self.enabled else "disabled"}')
        self.on_enable_changed(self.enabled)

    def on_enable_changed(self, enabled: bool) -> None:
        """Hook for subclasses (reset filters, forget references)."""

    def refuse(self, what: str, reason: str) -> None:
        self.diag.report(DiagnosticStatus.ERROR, f'{what} refused: {reason}', name=what)
        self.get_logger().warning(f'{what} refused: {reason}',
                                  throttle_duration_sec=1.0)

    def validate_position_ref(self, msg: PoseStamped) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of a position reference inside the envelope.

        Raises:
            ValueError: NaN/Inf, a bad quaternion or a point outside the envelope.
        """
        x, y, z, yaw = parse_pose(msg)
        c = self.cfg
        check_envelope(x, y, z, c['envelope.xy_max_m'], c['envelope.z_min_m'],
                       c['envelope.z_max_m'])
        if not math.isfinite(yaw):
            raise ValueError('yaw is not finite')
        return x, y, z, yaw
