"""live_view: the flight, live, in Foxglove (a WebSocket server speaking the Foxglove protocol).

Run: ``python -m quad_msgs_tools.live_view_node --ros-args -r __ns:=/quad
--params-file ros2_ws/config/live_view.yaml``, then in Foxglove: Open connection -> Foxglove
WebSocket -> ``ws://127.0.0.1:8765``, and import ``ros2_ws/config/foxglove_layout.json``.
Built on the foxglove-sdk package (protocol ``foxglove.sdk.v1``: current Foxglove, Lichtblick).

Serves (Foxglove channels; names in quad_msgs_tools.live.channels):
    <ns>/live/scene   foxglove.SceneUpdate      at ``scene_rate_hz``: the vehicle at its true pose
                      (body, arms, four rotor discs coloured by motor voltage, nose arrow, rotor
                      numbers, the mode), the velocity, the trail, the position reference (and
                      trajectory_ref when published), the wind arrow when a wind topic exists;
                      planned_path and waypoints on change and every ``static_period_s``
    <ns>/live/tf      foxglove.FrameTransforms  world -> base_link from the true pose
    every forwarded ROS topic under its own name (``/quad/odom``, ``/diagnostics``, ...): its
                      CDR bytes unchanged, ros2msg schema, log time = header stamp (or sim time
                      for header-less types); ``sampled_topics`` as their latest value per tick
    server time       the node's sim time (Foxglove's "time" capability)
Subscribes (only to topics that have a publisher; re-checked every ``discovery_period_s``):
    ``forward_topics`` and the scene inputs: ``pose_topics`` (nav_msgs/Odometry), position_ref,
    trajectory_ref (Odometry or PoseStamped), planned_path, waypoints, mode, motor_cmd, wind
    (geometry_msgs/Vector3Stamped, TwistStamped.linear or Vector3; world, m/s). QoS follows the
    publishers (latched topics arrive on join). Readers keep at most ``queue_depth`` messages and
    are drained on the view tick (a wall-clock timer), so a slow viewer never holds up the
    graph and the cost does not grow with the sim rate. imu (500 Hz) is not read by default.
Publishes:
    /diagnostics: every ``diagnostics_period_s`` (wall): OK 'serving ws://...' with the scene
        rate, the messages forwarded and the pose source; ``<node>: ready`` once, when a pose
        topic is subscribed (a graph runner's ``wait_ready``); a WARN once per topic with a
        malformed message (e.g. a NaN pose), which is then not drawn.
Services: none.
Parameters (ros2_ws/config/live_view.yaml):
    host (str, '127.0.0.1'): bind address, an IP literal or 'localhost' (loopback by default; a
        non-loopback address is served with a warning). Refused at start if malformed or not
        an address of this machine.
    port (int, 8765): TCP port, 0 = any free port (logged). Refused at start if busy.
    scene_rate_hz (float, 25.0): view tick (wall clock) [Hz], 1..60.
    static_period_s (float, 1.0): re-send period of planned_path and waypoints [s] (wall).
    trail_length_s (float, 60.0), trail_spacing_m (float, 0.03), trail_max_points (int, 1000).
    forward_topics (str[], []): topics forwarded; [] = live.channels.FORWARD_TOPICS.
    sampled_topics (str[], []): forwarded as the latest value per tick; [] = [motor_cmd].
    pose_topics (str[], [ground_truth/odom, odom]): the true pose, first one with data wins.
    queue_depth (int, 50): per-topic reader depth between ticks.
    discovery_period_s (float, 1.0), diagnostics_period_s (float, 1.0).
    vehicle_file (str, ''): the vehicle drawn (hub positions, rotor radius, U_max): a vehicle
        file name or path (quad_plant.core.vehicle_file; the graph runner passes the run's).
    use_sim_time (bool): true as every node (stamps and server time are sim time).

Exits 0 on SIGINT/SIGTERM, 2 on a refused parameter (the message names it).
"""
from __future__ import annotations

import importlib
import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.task import Future
from rclpy.serialization import deserialize_message

from quad_msgs_tools import topics as T
from quad_msgs_tools.bag.recorder_node import subscription_qos
from quad_msgs_tools.convert import parse_motor_cmd, parse_pose
from quad_msgs_tools.core import live_scene as S
from quad_msgs_tools.diagnostics import DiagnosticsReporter, OK, WARN
from quad_msgs_tools.live import cdr
from quad_msgs_tools.live import channels as C
from quad_msgs_tools.live import foxglove_out as F
from quad_msgs_tools.lifecycle import VEHICLE_FILE
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.process import run_node, stop_requested

PARAMS = (
    Param('host', '127.0.0.1', 'WebSocket bind address (IP literal or localhost)',
          read_only=True),
    Param('port', 8765, 'WebSocket TCP port (0: any free port)', min=0, max=65535,
          read_only=True),
    Param('scene_rate_hz', 25.0, 'view tick: scene, transform and forwarding (wall clock)',
          min=1.0, max=60.0, read_only=True),
    Param('static_period_s', 1.0, 're-send period of planned_path and waypoints (wall)',
          min=0.1, max=60.0, read_only=True),
    Param('trail_length_s', 60.0, 'trail length (sim time) [s]', min=1.0, max=3600.0,
          read_only=True),
    Param('trail_spacing_m', 0.03, 'minimum spacing of trail points [m]', min=0.0, max=10.0,
          read_only=True),
    Param('trail_max_points', 1000, 'maximum trail points', min=2, max=100000, read_only=True),
    Param('forward_topics', [''], 'ROS topics forwarded; empty: the default set',
          read_only=True),
    Param('sampled_topics', [''], 'topics forwarded as their latest value per tick; empty: '
          'motor_cmd', read_only=True),
    Param('pose_topics', [C.GROUND_TRUTH_ODOM, T.ODOM],
          'true-pose sources (nav_msgs/Odometry), the first with data wins', read_only=True),
    Param('queue_depth', 50, 'per-topic reader depth between ticks', min=1, max=10000,
          read_only=True),
    Param('discovery_period_s', 1.0, 'period of the graph re-check for new topics (wall)',
          min=0.1, max=60.0, read_only=True),
    Param('diagnostics_period_s', 1.0, 'period of the /diagnostics status (wall)', min=0.1,
          max=60.0, read_only=True),
    VEHICLE_FILE,
)

ODOMETRY = 'nav_msgs/msg/Odometry'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
PATH = 'nav_msgs/msg/Path'
STRING = 'std_msgs/msg/String'
JOINT_STATE = 'sensor_msgs/msg/JointState'
WIND_TYPES = ('geometry_msgs/msg/Vector3Stamped', 'geometry_msgs/msg/TwistStamped',
              'geometry_msgs/msg/Vector3')

TRAIL_PIECE = 50   # trail samples per scene entity: a tick re-sends ~2 pieces, not the trail

# scene role -> accepted types
ROLE_TYPES = {
    'pose': (ODOMETRY,), 'ref': (POSE_STAMPED,), 'traj': (ODOMETRY, POSE_STAMPED),
    'path': (PATH,), 'waypoints': (PATH,), 'mode': (STRING,), 'motors': (JOINT_STATE,),
    'wind': WIND_TYPES,
}


def _import_type(msgtype: str):
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _path_points(msg) -> np.ndarray:
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in msg.poses], dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(pts)):
        raise ValueError('path has a NaN or Inf point')
    return pts


class Source:
    """One subscribed topic: its raw reader, its Foxglove channel, what the scene takes from it."""

    def __init__(self, topic: str, msgtype: str, sub, channel, sampled: bool, latched: bool,
                 roles: list[tuple[str, int]]):
        self.topic = topic
        self.latched = latched              # transient local: the last value is re-sent
        self.last: bytes | None = None
        self.had_sinks = False
        self.msgtype = msgtype
        self.sub = sub
        self.channel = channel
        self.sampled = sampled
        self.roles = roles                  # (role, priority) pairs, priority for 'pose'
        self.cls = _import_type(msgtype)
        self.header = channel is not None and F.has_header(msgtype)
        self.received = 0
        self.forwarded = 0
        self.warned = False


class LiveViewNode(Node):
    """Serves the live view; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('live_view')
        p = declare_parameters(self, PARAMS)
        self.p = p
        self._ns = self.get_namespace()
        fwd = [t for t in p['forward_topics'] if t] or list(C.FORWARD_TOPICS)
        sampled = [t for t in p['sampled_topics'] if t] or list(C.SAMPLED_TOPICS)
        self._forward = {self.resolve_topic_name(t) for t in fwd}
        self._sampled = {self.resolve_topic_name(t) for t in sampled}
        self._roles: dict[str, list[tuple[str, int]]] = {}
        for prio, t in enumerate(x for x in p['pose_topics'] if x):
            self._roles.setdefault(self.resolve_topic_name(t), []).append(('pose', prio))
        for role, t in (('ref', T.POSITION_REF), ('traj', C.TRAJECTORY_REF),
                        ('path', T.PLANNED_PATH), ('waypoints', T.WAYPOINTS),
                        ('mode', T.MODE), ('motors', T.MOTOR_CMD), ('wind', C.WIND)):
            self._roles.setdefault(self.resolve_topic_name(t), []).append((role, 0))
        self._wanted = sorted(self._forward | set(self._roles))

        from quad_plant.core.vehicle_file import load_vehicle, VehicleFileError
        try:
            self.model = S.VehicleModel.from_params(load_vehicle(p['vehicle_file'] or None)
                                                    .params)
        except VehicleFileError as exc:
            raise ConfigError(f"parameter 'vehicle_file': {exc}") from None
        self.trail = S.Trail(length_s=p['trail_length_s'], min_spacing_m=p['trail_spacing_m'],
                             max_points=p['trail_max_points'])

        try:
            self.server = F.start_server(p['host'], p['port'])
        except F.ServeError as exc:
            raise ConfigError(f"parameter '{exc.parameter}': {exc}") from None
        self.url = f'ws://{F.check_host(p["host"])}:{self.server.port}'
        if ':' in F.check_host(p['host']):
            self.url = f'ws://[{F.check_host(p["host"])}]:{self.server.port}'
        from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
        self.scene_channel = SceneUpdateChannel(self.resolve_topic_name(C.SCENE))
        self.tf_channel = FrameTransformsChannel(self.resolve_topic_name(C.TF))

        # The readers live on a node no executor spins: the view tick takes their messages, so
        # the cost is paid per tick, not per message callback.
        self._sampler = Node(f'{self.get_name()}_sampler', namespace=self._ns,
                             use_global_arguments=False, enable_rosout=False,
                             start_parameter_services=False, context=self.context)
        self.sources: dict[str, Source] = {}
        self.ready = False
        self._resend_static = True

        # scene inputs (latest values)
        self._pose_prio: int | None = None
        self._pose: tuple[int, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._ref: tuple[np.ndarray, float] | None = None
        self._traj: np.ndarray | None = None
        self._path = np.zeros((0, 3))
        self._waypoints = np.zeros((0, 3))
        self._mode = ''
        self._volts: np.ndarray | None = None
        self._wind: np.ndarray | None = None
        self._last_time_ns = 0
        self._trail_ids: set[str] = set()
        self._trail_added = 0
        self.scenes_sent = 0
        self._scenes_at_diag = 0

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        self._static_limiter = S.RateLimiter(1.0 / p['static_period_s'])
        self.diag = DiagnosticsReporter(self)
        self.create_timer(1.0 / p['scene_rate_hz'], self._tick, clock=steady)
        self.create_timer(p['discovery_period_s'], self._discover, clock=steady)
        self.create_timer(p['diagnostics_period_s'], self._publish_diag, clock=steady)
        if not F.is_loopback(p['host']):
            self.get_logger().warning(f'{self.url} is not a loopback address: the view is '
                                      f'reachable from the network')
        self.get_logger().info(f'serving {self.url} (Foxglove: Open connection -> Foxglove '
                               f'WebSocket); scene at {p["scene_rate_hz"]:g} Hz, '
                               f'{len(self._wanted)} topics wanted')
        self._discover()

    # -- discovery -------------------------------------------------------------------------

    def _discover(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        for topic in self._wanted:
            if topic in self.sources or not graph.get(topic):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = graph[topic][0]
            roles = [(r, pr) for r, pr in self._roles.get(topic, [])
                     if msgtype in ROLE_TYPES[r]]
            for r, _pr in self._roles.get(topic, []):
                if msgtype not in ROLE_TYPES[r]:
                    self.get_logger().warning(f'{topic} is {msgtype}; not drawn as {r} '
                                              f'(expected {list(ROLE_TYPES[r])})')
            channel = None
            if topic in self._forward:
                try:
                    channel = F.ros_channel(topic, msgtype)
                except KeyError:
                    self.get_logger().warning(f'{topic}: {msgtype} is not a standard type; '
                                              f'not forwarded')
            if channel is None and not roles:
                self.sources[topic] = None
                continue
            sampled = topic in self._sampled
            depth = 1 if sampled else int(self.p['queue_depth'])
            try:
                cls = _import_type(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'{topic}: type {msgtype} not importable, skipped')
                self.sources[topic] = None
                continue
            qos = subscription_qos([i.qos_profile for i in infos], depth)
            if sampled:   # only the newest matters: no acknowledgements for a 500 Hz stream
                qos.reliability = ReliabilityPolicy.BEST_EFFORT
            sub = self._sampler.create_subscription(cls, topic, lambda _m: None, qos, raw=True)
            self.sources[topic] = Source(topic, msgtype, sub, channel, sampled,
                                         qos.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                                         roles)
            if not self.ready and any(r == 'pose' for r, _ in roles):
                # as the recorder does: a graph runner may wait for this before sim time runs
                self.ready = True
                self.diag.report(OK, 'ready', name='ready', url=self.url, pose=topic)
                self.get_logger().info(f'ready: {self.url}, pose from {topic}')
            self.get_logger().info(f'{topic} [{msgtype}]' + (' forwarded' if channel else '')
                                   + (' (sampled)' if sampled and channel else '')
                                   + (f', drawn as {[r for r, _ in roles]}' if roles else ''))

    # -- the view tick ---------------------------------------------------------------------

    def _take(self, src: Source) -> list[bytes]:
        out = []
        limit = 1 if src.sampled else int(self.p['queue_depth'])
        for _ in range(limit):
            got = src.sub.handle.take_message(src.sub.msg_type, True)
            if got is None:
                break
            out.append(got[0])
        return out

    def _tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns <= 0:
            return  # no /clock yet: nothing has a time; the readers keep the latest messages
        changed = False
        resend = self._resend_static or self._static_limiter.ready(
            self._steady.now().nanoseconds * 1e-9)
        for src in [s for s in self.sources.values() if s is not None]:
            sinks = src.channel is not None and src.channel.has_sinks()
            if not (sinks or src.roles or src.latched):
                continue  # nobody watches it: the reader's history just rolls over
            msgs = self._take(src)
            if msgs:
                src.received += len(msgs)
                changed = True
                if sinks:
                    for data in msgs:
                        stamp = cdr.header_stamp_ns(data) if src.header else 0
                        src.channel.log(data, log_time=stamp if stamp > 0 else now_ns)
                    src.forwarded += len(msgs)
                if src.latched:
                    src.last = msgs[-1]
                if src.roles:
                    self._consume(src, msgs)
            elif sinks and src.latched and src.last is not None and (
                    resend or not src.had_sinks):
                # a latched value (mode, layer states, planned_path) for viewers that joined
                # after it was published: the current value, stamped now
                src.channel.log(src.last, log_time=now_ns)
            src.had_sinks = sinks
        if now_ns != self._last_time_ns:
            self.server.broadcast_time(now_ns)
            self._last_time_ns = now_ns
        if changed or resend:
            self._send_scene(now_ns, with_static=resend)

    def _consume(self, src: Source, msgs: list[bytes]) -> None:
        # the pose feeds the trail with every sample; the rest need only the newest
        for role, prio in src.roles:
            if role == 'pose':
                if self._pose_prio is not None and prio > self._pose_prio:
                    continue
                if self._pose_prio != prio:
                    self._pose_prio = prio
                    self.trail.clear()
                    self.get_logger().info(f'true pose from {src.topic}')
                # straight from the bytes: a full Odometry deserialisation costs ~70 us
                for data in msgs[:-1]:   # the trail
                    try:
                        t_ns, x, y, z = cdr.odometry_stamp_position(data)
                    except ValueError:
                        continue
                    self.trail.add(t_ns * 1e-9, (x, y, z))
                self._guard(src, self._take_pose, msgs[-1], None)
                continue
            self._guard(src, getattr(self, f'_take_{role}'), msgs[-1], src.cls)

    def _guard(self, src: Source, fn, data: bytes, cls) -> None:
        """``fn`` on the message (``cls`` given) or on the bytes; a failure is reported once."""
        try:
            fn(data if cls is None else deserialize_message(data, cls))
        except Exception as exc:  # noqa: BLE001 - a malformed message is reported, not fatal
            if not src.warned:
                src.warned = True
                self.get_logger().warning(f'{src.topic}: {exc}; not drawn')
                self.diag.report(WARN, f'{src.topic}: {exc}; not drawn', name='input',
                                 topic=src.topic)

    def _take_pose(self, data: bytes) -> None:
        t_ns, p, q_xyzw, lin = cdr.odometry_pose_twist(data)
        if not all(math.isfinite(v) for v in p):
            raise ValueError('pose has a NaN or Inf position')
        x, y, z, w = q_xyzw
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if not (math.isfinite(n) and 0.9 < n < 1.1):
            raise ValueError(f'pose orientation is not a unit quaternion (norm {n:.3g})')
        v_b = lin if all(math.isfinite(v) for v in lin) else (0.0, 0.0, 0.0)
        self._pose = (t_ns, np.array(p), np.array([w / n, x / n, y / n, z / n]), v_b)
        self.trail.add(t_ns * 1e-9, p)

    def _take_ref(self, msg) -> None:
        x, y, z, yaw = parse_pose(msg)
        self._ref = (np.array([x, y, z]), yaw)

    def _take_traj(self, msg) -> None:
        p = msg.pose.pose.position if hasattr(msg, 'twist') else msg.pose.position
        pos = np.array([p.x, p.y, p.z], dtype=float)
        if not np.all(np.isfinite(pos)):
            raise ValueError('trajectory_ref has a NaN or Inf position')
        self._traj = pos

    def _take_path(self, msg) -> None:
        self._path = _path_points(msg)
        self._resend_static = True

    def _take_waypoints(self, msg) -> None:
        self._waypoints = _path_points(msg)
        self._resend_static = True

    def _take_mode(self, msg) -> None:
        self._mode = str(msg.data)

    def _take_motors(self, msg) -> None:
        self._volts = parse_motor_cmd(msg)

    def _take_wind(self, msg) -> None:
        v = msg.vector if hasattr(msg, 'vector') else (
            msg.twist.linear if hasattr(msg, 'twist') else msg)
        w = np.array([v.x, v.y, v.z], dtype=float)
        if not np.all(np.isfinite(w)):
            raise ValueError('wind has a NaN or Inf component')
        self._wind = w

    def _send_scene(self, now_ns: int, with_static: bool) -> None:
        want_scene = self.scene_channel.has_sinks()
        if self._pose is not None and self.tf_channel.has_sinks():
            t_ns, pos, q, _v = self._pose
            self.tf_channel.log(F.frame_transforms([S.frame_transform(
                t_ns, T.WORLD_FRAME, T.BODY_FRAME, pos, q)]), log_time=t_ns or now_ns)
        if not want_scene:
            return      # the static entities stay due until a scene viewer gets them
        if with_static:
            self._resend_static = False
        world = T.WORLD_FRAME
        stamp = self._pose[0] if self._pose is not None else now_ns
        ents = []
        deleted: list[str] = []
        if self._pose is not None:
            _t, pos, q, v_b = self._pose
            ents.append(S.vehicle_entity(self.model, stamp, T.BODY_FRAME, self._volts,
                                         label=self._mode))
            ents.append(S.velocity_entity(S.rotate_wxyz(q, v_b), pos, stamp, world))
            ents += self._trail_entities(stamp, full=with_static, deleted=deleted)
            if self._wind is not None:
                ents.append(S.wind_entity(self._wind, pos, stamp, world))
        if self._ref is not None:
            ents.append(S.reference_entity(self._ref[0], self._ref[1],
                                           None if self._pose is None else self._pose[1],
                                           stamp, world))
        if self._traj is not None:
            ents.append(S.trajectory_ref_entity(self._traj, stamp, world))
        if with_static:
            ents.append(S.line_entity('planned_path', self._path, stamp, world,
                                      S.PATH_ORANGE, thickness_m=0.015))
            ents.append(S.waypoints_entity(self._waypoints, stamp, world))
        if ents or deleted:
            self.scene_channel.log(F.scene_update(ents, deleted, stamp), log_time=stamp)
            self.scenes_sent += 1

    def _trail_entities(self, stamp: int, full: bool, deleted: list[str]) -> list:
        """The trail in pieces: the newest two each tick, all of them when ``full``."""
        if self.trail.added < self._trail_added:        # the trail restarted
            deleted += sorted(self._trail_ids)
            self._trail_ids.clear()
        self._trail_added = self.trail.added
        pieces = self.trail.chunks(TRAIL_PIECE, last=None if full else 2)
        ids = [f'trail/{k}' for k, _p in pieces]
        if full:                                        # aged out since the last full send
            gone = self._trail_ids - set(ids)
            deleted += sorted(gone)
            self._trail_ids -= gone
        self._trail_ids.update(ids)
        return [S.line_entity(i, pts, stamp, T.WORLD_FRAME, S.TRAIL_BLUE)
                for i, (_k, pts) in zip(ids, pieces)]

    # -- health ----------------------------------------------------------------------------

    def _publish_diag(self) -> None:
        period = float(self.p['diagnostics_period_s'])
        rate = (self.scenes_sent - self._scenes_at_diag) / period
        self._scenes_at_diag = self.scenes_sent
        srcs = [s for s in self.sources.values() if s is not None]
        values = {'url': self.url, 'scene_rate_hz': rate,
                  'forwarded': sum(s.forwarded for s in srcs),
                  'topics': len(srcs), 'pose': next(
                      (s.topic for s in srcs if ('pose', self._pose_prio) in s.roles), '-')}
        self.diag.set_status('live_view', OK, f'serving {self.url}', **values)
        self.diag.publish_periodic()

    def destroy_node(self) -> None:
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 - shutting down anyway
            pass
        try:
            self._sampler.destroy_node()
        except Exception:  # noqa: BLE001
            pass
        super().destroy_node()


def _spin(_node, executor) -> None:
    """Spin in 0.2 s slices inside the executor: one ``spin_once`` per event (the /clock
    alone is 200-600 events a second) cost ~1-1.5 % of a core more on this machine."""
    never = Future()
    while not stop_requested():
        executor.spin_until_future_complete(never, timeout_sec=0.2)


def main(args=None) -> None:
    """Spin until SIGINT/SIGTERM: exit 0 (2 on a refused parameter)."""
    import sys
    sys.exit(run_node(LiveViewNode, args, spin=_spin))


if __name__ == '__main__':
    main()
