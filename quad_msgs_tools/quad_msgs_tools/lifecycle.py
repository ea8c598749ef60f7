"""Managed (lifecycle) flight nodes: the base class and the process entry point.

Every flight node (plant_sim, the three control layers, executive, navigation, looping) is an
``rclpy.lifecycle`` node with the standard services under its own name (``<node>/change_state``,
``get_state``, ``get_available_states``, ``get_available_transitions``, ``get_transition_graph``)
and the ``<node>/transition_event`` topic:

- the constructor only declares the parameters (fast; a bad value is kept, not raised);
- ``on_configure`` does everything slow -- parameter validation (a refused value fails the
  transition with the parameter named, on the log and on /diagnostics), the controller design or
  its cache, the numba compile and a warm-up step, the planner set-up -- and creates the node's
  publishers, subscriptions and timers (``self.sub``, ``self.pub``, ``self.timer``);
- ``on_activate`` starts publishing (lifecycle publishers) and processing (every subscription
  and timer callback made through ``self.sub``/``self.timer`` runs only while active);
- ``on_deactivate`` stops both, ``on_cleanup`` destroys what configure made (configure can run
  again), ``on_shutdown`` finalizes the node and lets its process exit 0.

While configuring, a node reports what it is doing on /diagnostics (status name
``<node>: lifecycle``, message ``configuring: <phase>``), so the graph's lifecycle manager can
show progress. /diagnostics itself is a plain publisher: refusals and progress are visible in
every state.

A node started by hand configures and activates itself (parameter ``autostart``, default true);
the graph runner starts its nodes with ``autostart:=false`` and drives them
(``quad_msgs_tools.lifecycle_manager``).
"""
from __future__ import annotations

import os
import threading
import time
import traceback
from typing import Any, Callable, Sequence

from lifecycle_msgs.msg import State as StateMsg
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy

from quad_msgs_tools.diagnostics import DiagnosticsReporter, ERROR, OK, WARN
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.streams import take_queued

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE

#: Lifecycle primary states by id (lifecycle_msgs/State), e.g. 3 -> 'active'.
STATE_LABELS = {StateMsg.PRIMARY_STATE_UNKNOWN: 'unknown',
                StateMsg.PRIMARY_STATE_UNCONFIGURED: 'unconfigured',
                StateMsg.PRIMARY_STATE_INACTIVE: 'inactive',
                StateMsg.PRIMARY_STATE_ACTIVE: 'active',
                StateMsg.PRIMARY_STATE_FINALIZED: 'finalized',
                StateMsg.TRANSITION_STATE_CONFIGURING: 'configuring',
                StateMsg.TRANSITION_STATE_CLEANINGUP: 'cleaningup',
                StateMsg.TRANSITION_STATE_SHUTTINGDOWN: 'shuttingdown',
                StateMsg.TRANSITION_STATE_ACTIVATING: 'activating',
                StateMsg.TRANSITION_STATE_DEACTIVATING: 'deactivating',
                StateMsg.TRANSITION_STATE_ERRORPROCESSING: 'errorprocessing'}

#: Status name suffix of the lifecycle reports on /diagnostics (``<node fqn>: lifecycle``).
DIAG_NAME = 'lifecycle'

VEHICLE_FILE = Param('vehicle_file', '', 'Vehicle description file (a name on the vehicle search '
                     'path, e.g. os4, or a path); empty: os4. The graph runner passes one file '
                     'to every node', read_only=True)

AUTOSTART = Param('autostart', True,
                  'Configure and activate at start (a node started by hand); the graph runner '
                  'sets false and drives the lifecycle', read_only=True)


class ManagedNode(LifecycleNode):
    """Base of every flight node: parameters at construction, the slow work in configure.

    Subclasses set ``NODE_NAME`` and ``PARAMS`` (a list of :class:`params.Param`) and
    implement :meth:`configure` (raise :class:`ConfigError` naming the parameter to refuse) and,
    where they need them, :meth:`activate`, :meth:`deactivate` and :meth:`cleanup`.

    Attributes:
        cfg: the declared parameter values (validated again in configure).
        active: True between activate and deactivate.
        finalized: True after shutdown (the process's spin loop then ends).
        configure_error: the reason of the last refused configure ('' if none).
        configure_s: wall time the last configure took [s].
    """

    NODE_NAME = ''
    PARAMS: Sequence[Param] = ()
    #: a node fed by a continuous stream (odom, imu): if its process's EventsExecutor delivers
    #: no subscription message for this long (wall) while the node is active, the process
    #: switches to the SingleThreadedExecutor (process.spin_until_stopped); None: no watch
    INPUT_WATCHDOG_S: float | None = None
    #: the executor of the node's process ('' = the default, rclpy's EventsExecutor). The hot
    #: standby takes 'single' (the wait-set executor): in the fault tests, a SIGKILLed peer made
    #: the EventsExecutor of its subscribers (rclpy 7.1.6, FastDDS) deliver nothing for good;
    #: the watchdog above moves them on after 2 s, which a hot standby cannot afford (it took
    #: command after 2.9 s instead of 30 ms once).
    EXECUTOR_KIND = ''

    def executor_kind(self) -> str:
        """The executor this node's process should spin (process.run_node)."""
        return self.EXECUTOR_KIND

    def __init__(self, name: str | None = None, **node_kwargs: Any) -> None:
        super().__init__(name or self.NODE_NAME, **node_kwargs)
        self.diag = DiagnosticsReporter(self)
        self.active = False
        self.finalized = False
        self.last_input_wall = time.monotonic()   # the last subscription message (watchdog)
        self.configure_error = ''
        self.configure_s = 0.0
        self._entities: list[tuple[str, Any]] = []
        # every callback of this node (subscriptions, timers, services made through sub, timer,
        # service; the poll thread's) runs holding this lock: one callback at a time, as on a
        # single-threaded executor
        self.cb_lock = threading.RLock()
        self._reader = None                       # the unspun node of the polled subscriptions
        self._polled: list[tuple[Any, Callable]] = []
        self._poll_thread: threading.Thread | None = None
        self._poll_stop = threading.Event()
        self._param_error: ConfigError | None = None
        self.cfg: dict[str, Any] = {}
        # a change_state request by id that is no transition of the current state (a second
        # graph runner on the same domain asked an active node to configure) raises out of
        # rclpy 7.1.6's service callback and ended the process: refused instead, and said
        srv = getattr(self, '_service_change_state', None)
        if srv is not None:
            srv.callback = self._refusing_invalid_transitions(srv.callback)
        try:
            self.autostart = bool(self.declare_parameter(
                AUTOSTART.name, AUTOSTART.default,
                ParameterDescriptor(description=AUTOSTART.description, read_only=True)).value)
        except Exception as exc:  # noqa: BLE001 - a wrong type: refuse at configure
            self.autostart = True
            self._param_error = ConfigError(f"parameter 'autostart': {exc}")
        if self._param_error is None:
            try:
                self.cfg = declare_parameters(self, self.params_spec())
            except ConfigError as exc:
                self._param_error = exc

    def _refusing_invalid_transitions(self, inner: Callable) -> Callable:
        def change_state(req, resp):
            try:
                return inner(req, resp)
            except Exception as exc:  # noqa: BLE001 - any refusal keeps the node as it is
                state = self._state_machine.current_state[1]
                t = req.transition
                why = (f'change_state refused: transition {t.id}'
                       f'{" " + repr(t.label) if t.label else ""} is not one of state {state} '
                       f'({str(exc).split(",")[0]})')
                self.get_logger().warning(why)
                self.diag.report(WARN, why, name=DIAG_NAME, state=state)
                resp.success = False
                return resp
        return change_state

    # --- what subclasses provide -----------------------------------------------------------
    @classmethod
    def params_spec(cls) -> list[Param]:
        """The node's parameters (besides ``autostart`` and ``use_sim_time``)."""
        return list(cls.PARAMS)

    def configure(self) -> None:
        """Validate ``self.cfg``, do the slow set-up, create pubs/subs/timers (raise ConfigError)."""

    def activate(self) -> None:
        """Called once the node is active (its lifecycle publishers are enabled)."""

    def deactivate(self) -> None:
        """Called when the node stops being active."""

    def cleanup(self) -> None:
        """Release what configure made besides the entities (those are destroyed for you)."""

    # --- helpers for subclasses ------------------------------------------------------------
    def progress(self, phase: str) -> None:
        """Say what configure is doing now (log + /diagnostics ``configuring: <phase>``)."""
        self.get_logger().info(f'configuring: {phase}')
        self.diag.report(OK, f'configuring: {phase}', name=DIAG_NAME, state='configuring',
                         phase=phase)

    def now_s(self) -> float:
        """The node's clock (sim time in the graph) [s]."""
        return self.get_clock().now().nanoseconds * 1e-9

    def stamp_now_s(self) -> float:
        """The clock a state's stamp is checked against: sim time when the node runs on it
        (the plant stamps with sim time), else 0.0 (a node on the wall clock has nothing to
        compare a sim stamp with; check_stamp then checks nothing) [s]."""
        clock = self.get_clock()
        if not getattr(clock, 'ros_time_is_active', False):
            return 0.0
        return clock.now().nanoseconds * 1e-9

    def sub(self, msg_type, topic: str, callback: Callable, qos_profile, **kwargs):
        """A subscription whose callback runs only while the node is active.

        Latched inputs (a transient-local QoS: ``<layer>/enable``, ``<layer>/state``, ``mode``,
        ``planned_path``) are delivered in every state instead: their one message may arrive
        while the node is still inactive, and the node must know it when it becomes active
        (such callbacks store the value and act only while ``self.active``).
        """
        latched = getattr(qos_profile, 'durability', None) == DurabilityPolicy.TRANSIENT_LOCAL

        def cb(msg, _cb=callback):
            self.last_input_wall = time.monotonic()
            if self.active or latched:
                with self.cb_lock:
                    _cb(msg)
        s = self.create_subscription(msg_type, topic, cb, qos_profile, **kwargs)
        self._entities.append(('sub', s))
        return s

    #: wall period of the poll thread of the polled subscriptions [s]
    POLL_PERIOD_S = 0.002

    def polled_sub(self, msg_type, topic: str, callback: Callable, qos_profile):
        """A subscription no executor serves: a thread of this node takes its messages.

        It lives on a second node of this process (``<name>_reader``) that is never spun, as
        the recorder's readers do; a thread takes every queued message of every polled
        subscription each ``POLL_PERIOD_S`` of wall time (:meth:`poll_inputs`), then calls
        :meth:`after_poll`. The SingleThreadedExecutor rebuilds its wait set in Python on every
        wake (~300 us for a lifecycle node with its services and QoS event handlers, py-spy):
        for a node on it fed by 500 Hz streams (the hot standby) that was half a core; a take is
        ~10 us. The thread needs no executor, so a stalled one cannot stop it either. The topic
        is resolved (remappings applied) on this node. Callbacks run holding ``cb_lock``, only
        while the node is active, in the order the subscriptions were made, every queued
        message of one before the next.
        """
        if self._reader is None:
            import rclpy  # noqa: PLC0415
            self._reader = rclpy.create_node(
                f'{self.get_name()}_reader', namespace=self.get_namespace(),
                context=self.context, use_global_arguments=False,
                start_parameter_services=False, enable_rosout=False)
        s = self._reader.create_subscription(msg_type, self.resolve_topic_name(topic),
                                             _never_called, qos_profile)
        with self.cb_lock:
            self._polled.append((s, callback))
        self._entities.append(('polled', s))
        if self._poll_thread is None:
            self._poll_thread = threading.Thread(target=self._poll_loop, daemon=True,
                                                 name=f'{self.get_name()}_poll')
            self._poll_thread.start()
        return s

    def after_poll(self) -> None:
        """Hook: called by the poll thread after each poll (holding ``cb_lock``)."""

    def _poll_loop(self) -> None:
        while not self._poll_stop.wait(self.POLL_PERIOD_S):
            try:
                with self.cb_lock:
                    if self._poll_stop.is_set():
                        break
                    self.poll_inputs()
                    if self.active:
                        self.after_poll()
            except Exception:  # noqa: BLE001 - the poll must go on; the process says why
                if self._poll_stop.is_set():
                    break
                self.get_logger().error('poll of the polled subscriptions failed:\n'
                                        + traceback.format_exc(), throttle_duration_sec=5.0)

    def poll_inputs(self, limit: int = 2000) -> int:
        """Take every queued message of the polled subscriptions (at most ``limit``) and run
        their callbacks (only while active; the messages are taken anyway); the number taken."""
        n = 0
        for s, callback in list(self._polled):
            for msg, _info in take_queued(s, False, limit - n):
                n += 1
                self.last_input_wall = time.monotonic()
                if self.active:
                    callback(msg)
        return n

    def destroy_node(self):
        self._poll_stop.set()
        if self._poll_thread is not None and self._poll_thread is not threading.current_thread():
            self._poll_thread.join(timeout=2.0)
        if self._reader is not None:
            reader, self._reader, self._polled = self._reader, None, []
            try:
                reader.destroy_node()
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        return super().destroy_node()

    def pub(self, msg_type, topic: str, qos_profile, **kwargs):
        """A lifecycle publisher: it publishes only while the node is active."""
        p = self.create_lifecycle_publisher(msg_type, topic, qos_profile, **kwargs)
        self._entities.append(('pub', p))
        return p

    def timer(self, period_s: float, callback: Callable, **kwargs):
        """A timer whose callback runs only while the node is active."""
        def cb(_cb=callback):
            if self.active:
                with self.cb_lock:
                    _cb()
        t = self.create_timer(period_s, cb, **kwargs)
        self._entities.append(('timer', t))
        return t

    def service(self, srv_type, name: str, callback: Callable, inactive: Callable | None = None):
        """A service; while inactive ``inactive(request, response)`` answers (default: the
        callback runs anyway)."""
        def cb(req, res, _cb=callback):
            with self.cb_lock:
                if not self.active and inactive is not None:
                    return inactive(req, res)
                return _cb(req, res)
        s = self.create_service(srv_type, name, cb)
        self._entities.append(('srv', s))
        return s

    def client(self, srv_type, name: str):
        """A service client destroyed on cleanup."""
        c = self.create_client(srv_type, name)
        self._entities.append(('cli', c))
        return c

    def _destroy_entities(self) -> None:
        with self.cb_lock:            # never under the poll thread's take
            self._destroy_entities_locked()

    def _destroy_entities_locked(self) -> None:
        for kind, e in reversed(self._entities):
            try:
                if kind == 'sub':
                    self.destroy_subscription(e)
                elif kind == 'polled':
                    self._polled = [(s, c) for s, c in self._polled if s is not e]
                    self._reader.destroy_subscription(e)
                elif kind == 'pub':
                    self.destroy_lifecycle_publisher(e)
                elif kind == 'timer':
                    self.destroy_timer(e)
                elif kind == 'srv':
                    self.destroy_service(e)
                elif kind == 'cli':
                    self.destroy_client(e)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        self._entities.clear()

    # --- one vehicle for the whole graph -----------------------------------------------------
    def load_vehicle(self):
        """The vehicle of the ``vehicle_file`` parameter (quad_plant.core.vehicle_file), and a
        subscription to the plant's latched ``vehicle``: a node whose vehicle differs from the
        plant's refuses to activate, naming the fields (call in configure).

        Raises:
            ConfigError: the file is missing or invalid (named).
        """
        from std_msgs.msg import String  # noqa: PLC0415
        from quad_msgs_tools import qos, topics  # noqa: PLC0415
        from quad_plant.core.vehicle_file import load_vehicle, VehicleFileError  # noqa: PLC0415
        try:
            vf = load_vehicle(self.cfg['vehicle_file'] or None)
        except VehicleFileError as exc:
            raise ConfigError(f"parameter 'vehicle_file': {exc}") from None
        self.vehicle_info = vf
        self._plant_vehicle: str | None = None
        self.sub(String, topics.VEHICLE, self._on_plant_vehicle, qos.LATCHED)
        return vf.params

    def _vehicle_mismatch(self) -> str:
        """'' when this node's vehicle is the plant's (or the plant's is not known yet)."""
        info = getattr(self, 'vehicle_info', None)
        plant_text = getattr(self, '_plant_vehicle', None)   # None: not a vehicle checker
        if info is None or not plant_text:
            return ''
        from quad_plant.core.vehicle_file import params_from_dump, vehicle_diff  # noqa: PLC0415
        try:
            plant = params_from_dump(plant_text)
        except Exception as exc:  # noqa: BLE001 - a malformed vehicle message
            return f'the plant\'s vehicle message is unreadable: {exc}'
        diff = vehicle_diff(info.params, plant)
        if not diff:
            return ''
        return (f'vehicle differs from the plant\'s ({info.path.name} here): '
                + '; '.join(f'{d} (here vs plant)' for d in diff))

    def _on_plant_vehicle(self, msg) -> None:
        self._plant_vehicle = msg.data
        why = self._vehicle_mismatch()
        if why and self.active:
            self.get_logger().error(why)
            self.diag.report(ERROR, why, name=DIAG_NAME)
            self.trigger_deactivate()

    # --- the lifecycle transitions ---------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        t0 = time.monotonic()
        self.configure_error = ''
        self.progress('validating parameters')
        try:
            if self._param_error is not None:
                raise self._param_error
            self.configure()
        except ConfigError as exc:
            return self._configure_failed(str(exc))
        except Exception as exc:  # noqa: BLE001 - a failed configure must say why
            self.get_logger().error(traceback.format_exc())
            return self._configure_failed(f'{type(exc).__name__}: {exc}')
        self.configure_s = time.monotonic() - t0
        self.get_logger().info(f'configured in {self.configure_s:.1f} s')
        self.diag.report(OK, f'configured in {self.configure_s:.1f} s', name=DIAG_NAME,
                         state='inactive', configure_s=self.configure_s)
        return SUCCESS

    def _configure_failed(self, reason: str) -> TransitionCallbackReturn:
        self._destroy_entities()
        self.configure_error = reason
        self.get_logger().error(f'configure failed: {reason}')
        self.diag.report(ERROR, f'configure failed: {reason}', name=DIAG_NAME,
                         state='unconfigured')
        return FAILURE

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        why = self._vehicle_mismatch()
        if why:
            self.get_logger().error(f'activate refused: {why}')
            self.diag.report(ERROR, f'activate failed: {why}', name=DIAG_NAME)
            return FAILURE
        ret = super().on_activate(state)        # enables the lifecycle publishers
        if ret != SUCCESS:
            return ret
        self.active = True
        self.last_input_wall = time.monotonic()
        try:
            self.activate()
        except Exception as exc:  # noqa: BLE001
            self.active = False
            self.get_logger().error(traceback.format_exc())
            self.diag.report(ERROR, f'activate failed: {exc}', name=DIAG_NAME)
            return FAILURE
        self.get_logger().info('active')
        self.diag.report(OK, 'active', name=DIAG_NAME, state='active')
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        try:
            self.deactivate()
        finally:
            ret = super().on_deactivate(state)
        self.get_logger().info('inactive')
        self.diag.report(OK, 'inactive', name=DIAG_NAME, state='inactive')
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.cleanup()
        finally:
            self._destroy_entities()
        self.diag.report(OK, 'unconfigured', name=DIAG_NAME, state='unconfigured')
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        was_active = self.active
        self.active = False
        try:
            if was_active:
                self.deactivate()
            self.cleanup()
        except Exception:  # noqa: BLE001 - shutting down anyway
            self.get_logger().error(traceback.format_exc())
        self._destroy_entities()
        self.finalized = True
        self.get_logger().info('finalized')
        self.diag.report(OK, 'finalized', name=DIAG_NAME, state='finalized')
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._destroy_entities()
        self.get_logger().error(f'error processing from {state.label}: back to unconfigured')
        return SUCCESS

    def lifecycle_state(self) -> str:
        """The current primary state label ('unconfigured', 'inactive', 'active', ...)."""
        return self._state_machine.current_state[1]

    def start(self) -> None:
        """Configure and activate now (the ``autostart`` path).

        Raises:
            ConfigError: configure was refused (the message names the parameter).
        """
        if self.trigger_configure() != SUCCESS:
            raise ConfigError(self.configure_error or 'configure failed')
        if self.trigger_activate() != SUCCESS:
            raise ConfigError('activate failed')


def make_executor(kind: str = ''):
    """The executor of a node process: rclpy's EventsExecutor by default ('events'), or the
    SingleThreadedExecutor ('single'); ``QUAD_EXECUTOR`` in the environment overrides both."""
    kind = os.environ.get('QUAD_EXECUTOR') or kind or 'events'
    if kind == 'events':
        from rclpy.experimental import EventsExecutor  # noqa: PLC0415
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    return SingleThreadedExecutor()


def autostart_all(nodes: Sequence[Any]) -> None:
    """Configure and activate every managed node whose ``autostart`` is true, in order.

    Raises:
        ConfigError: a node refused to configure (the message names the node and parameter).
    """
    for n in nodes:
        if isinstance(n, ManagedNode) and n.autostart:
            try:
                n.start()
            except ConfigError as exc:
                raise ConfigError(f'{n.get_name()}: {exc}' if not str(exc).startswith(
                    'parameter') else str(exc)) from None


def all_finalized(nodes: Sequence[Any]) -> bool:
    """True when every managed node in ``nodes`` has been shut down (its process may end)."""
    managed = [n for n in nodes if isinstance(n, ManagedNode)]
    return bool(managed) and all(n.finalized for n in managed)


def _never_called(_msg) -> None:
    """The polled subscriptions' callback: their node is never spun (ManagedNode.poll_inputs)."""
