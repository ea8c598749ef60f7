"""Every flight node is a managed (lifecycle) node: bad parameters fail configure with the
parameter named, activate/deactivate start and stop its output, shutdown ends its process.

The seven flight nodes run as real processes with ``autostart:=false`` (as the graph runner
starts them); the test drives them through their standard lifecycle services.
"""
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import QuaternionStamped, WrenchStamped
from lifecycle_msgs.msg import Transition
from nav_msgs.msg import Odometry
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from quad_msgs_tools import qos
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess, wait_until
from quad_msgs_tools.probe import lifecycle_state, lifecycle_transition, RosProbe

NODES = {   # name: (module, params file)
    'plant_sim': ('quad_plant.plant_node', 'plant.yaml'),
    'angle_controller': ('quad_control.angle_node', 'control.yaml'),
    'height_controller': ('quad_control.height_node', 'control.yaml'),
    'position_controller': ('quad_control.position_node', 'control.yaml'),
    'navigation': ('quad_navigation.navigation_node', 'navigation.yaml'),
    'looping': ('quad_navigation.looping_node', 'navigation.yaml'),
    'executive': ('quad_navigation.executive_node', 'navigation.yaml'),
}

BAD = {   # name: (parameter, a value the node must refuse)
    'plant_sim': ('rotor_scale', [1.0, 1.0]),
    'angle_controller': ('max_thrust_n', -5.0),
    'height_controller': ('state_timeout_s', 0.0),
    'position_controller': ('envelope.z_min_m', -1.0),
    'navigation': ('variant', 'sideways'),
    'looping': ('flip_rate_rad_s', 0.5),
    'executive': ('rate_hz', 1.0),
}


def _start(name, node_logs, ros_env, **params):
    module, pfile = NODES[name]
    argv = node_argv(module, params_files=[CONFIG_DIR / pfile],
                     params={'autostart': False, **params}, use_sim_time=False)
    return NodeProcess(argv, node_logs / f'{name}.log', env=ros_env).start()


def _statuses(diags, node, what):
    out = []
    for arr in diags:
        for st in arr.status:
            if st.name == f'/quad/{node}: {what}':
                out.append(st)
    return out


def test_bad_parameter_fails_configure_with_the_parameter_named(node_logs, ros_env):
    procs = {n: _start(n, node_logs, ros_env, **{p: v}) for n, (p, v) in BAD.items()}
    try:
        with RosProbe('lifecycle_bad_probe') as probe:
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            for name, (param, _) in BAD.items():
                assert lifecycle_state(probe, f'/quad/{name}', 60.0) == 'unconfigured', \
                    procs[name].output()
                assert lifecycle_transition(probe, f'/quad/{name}', 'configure', 60.0) is False
                assert lifecycle_state(probe, f'/quad/{name}') == 'unconfigured'
                assert probe.spin_until(lambda n=name, p=param: any(
                    f"parameter '{p}'" in st.message and 'configure failed' in st.message
                    for st in _statuses(diags, n, 'lifecycle')), 10.0), \
                    (name, [st.message for st in _statuses(diags, name, 'lifecycle')])
                assert f"parameter '{param}'" in procs[name].output()
    finally:
        codes = {n: p.stop(signal.SIGINT) for n, p in procs.items()}
    assert all(c == 0 for c in codes.values()), codes


def test_hand_start_with_a_bad_parameter_exits_2_naming_it(node_logs, ros_env):
    module, pfile = NODES['height_controller']
    argv = node_argv(module, params_files=[CONFIG_DIR / pfile],
                     params={'state_timeout_s': 0.0}, use_sim_time=False)
    p = NodeProcess(argv, node_logs / 'bad_hand.log', env=ros_env).start()
    try:
        assert wait_until(lambda: not p.alive(), 60.0)
    finally:
        code = p.stop()
    assert code == 2
    assert "ERROR: parameter 'state_timeout_s'" in p.output()


@pytest.fixture
def managed_graph(tmp_path_factory):
    # function scope: a failed test must not leave its seven nodes (same names) running into
    # the next test of this module
    import os
    logs = tmp_path_factory.mktemp('lifecycle_logs')
    env = dict(os.environ)
    procs = {n: _start(n, logs, env) for n in NODES}
    yield procs
    for p in procs.values():
        p.stop(signal.SIGINT)


def _count_while(probe, msgs, seconds):
    n0 = len(msgs)
    probe.spin_for(seconds)
    return len(msgs) - n0


def test_configure_activate_deactivate_and_shutdown(managed_graph):
    procs = managed_graph
    with RosProbe('lifecycle_probe') as probe:
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        motor = probe.collect(JointState, '/quad/motor_cmd', qos.SENSOR)
        thrust = probe.collect(WrenchStamped, '/quad/thrust_cmd', qos.SENSOR)
        att = probe.collect(QuaternionStamped, '/quad/attitude_cmd', qos.SENSOR)
        mode = probe.collect(String, '/quad/mode', qos.LATCHED)
        loop_state = probe.collect(String, '/quad/looping/state', qos.LATCHED)
        nav_state = probe.collect(String, '/quad/navigation/state', qos.LATCHED)
        n = probe.node
        enables = {layer: n.create_publisher(Bool, f'/quad/{layer}/enable', qos.LATCHED)
                   for layer in ('angle', 'height', 'position')}
        for pub in enables.values():
            pub.publish(Bool(data=True))
        # configure all: nothing is published while inactive
        for name in NODES:
            assert lifecycle_transition(probe, f'/quad/{name}', 'configure', 120.0) is True, \
                procs[name].output()[-3000:]
            assert lifecycle_state(probe, f'/quad/{name}') == 'inactive'
        assert _count_while(probe, odom, 1.0) == 0
        assert not motor and not thrust and not att and not mode
        # the executive's services answer, but refuse while it is inactive
        cli = n.create_client(Trigger, '/quad/takeoff')
        assert probe.spin_until(cli.service_is_ready, 30.0)
        fut = cli.call_async(Trigger.Request())
        assert probe.spin_until(fut.done, 30.0)
        assert fut.result().success is False and 'not active' in fut.result().message

        def toggles(name, msgs, what):
            assert lifecycle_transition(probe, f'/quad/{name}', 'activate') is True
            assert probe.spin_until(lambda: len(msgs) > 5, 30.0), (name, what)
            assert lifecycle_transition(probe, f'/quad/{name}', 'deactivate') is True
            probe.spin_for(0.3)          # messages in flight
            assert _count_while(probe, msgs, 1.0) == 0, f'{name} still publishes {what}'
            assert lifecycle_transition(probe, f'/quad/{name}', 'activate') is True
            assert probe.spin_until(lambda: _count_while(probe, msgs, 0.5) > 0, 30.0), \
                f'{name} did not publish {what} again'

        toggles('plant_sim', odom, 'odom')
        toggles('angle_controller', motor, 'motor_cmd')
        toggles('height_controller', thrust, 'thrust_cmd')
        toggles('position_controller', att, 'attitude_cmd')
        # latched state on every activation
        # the executive's start mode is its land detector's answer: the test's enabled layers
        # may have lifted the vehicle off (then POSITION:HOLD at that pose), else LANDED
        for name, msgs, values in (('looping', loop_state, ('DORMANT',)),
                                   ('navigation', nav_state, ('IDLE',)),
                                   ('executive', mode, ('LANDED', 'POSITION:HOLD'))):
            assert lifecycle_transition(probe, f'/quad/{name}', 'activate') is True
            assert probe.spin_until(lambda m=msgs, v=values: any(x.data in v for x in m),
                                    30.0), (name, [x.data for x in msgs])
            k = len(msgs)
            assert lifecycle_transition(probe, f'/quad/{name}', 'deactivate') is True
            assert lifecycle_transition(probe, f'/quad/{name}', 'activate') is True
            assert probe.spin_until(lambda m=msgs, k=k: len(m) > k, 30.0), \
                f'{name} did not publish its state again on re-activation'
        fut = cli.call_async(Trigger.Request())
        assert probe.spin_until(fut.done, 30.0)
        assert 'not active' not in fut.result().message
        # a transition the state does not have, asked by id as a lifecycle manager asks (a
        # second graph runner on the same domain configuring an active graph): refused, said on
        # /diagnostics, and the node stays active and alive (rclpy 7.1.6 alone raised out of
        # its service callback and ended the process)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        for name in NODES:
            assert lifecycle_transition(probe, f'/quad/{name}',
                                        Transition.TRANSITION_CONFIGURE) is False, name
        for name in NODES:
            assert lifecycle_state(probe, f'/quad/{name}') == 'active', procs[name].output()
            assert procs[name].alive(), procs[name].output()[-3000:]
            assert probe.spin_until(lambda n=name: any(
                'change_state refused: transition 1' in st.message and 'active' in st.message
                for st in _statuses(diags, n, 'lifecycle')), 10.0), name
        assert probe.spin_until(lambda: _count_while(probe, odom, 0.5) > 0, 30.0)
        assert probe.spin_until(lambda: _count_while(probe, motor, 0.5) > 0, 30.0)
        # shutdown: every process ends by itself with exit code 0
        for name in reversed(list(NODES)):
            assert lifecycle_transition(probe, f'/quad/{name}', 'shutdown') is True, name
        for name, p in procs.items():
            assert wait_until(lambda p=p: not p.alive(), 30.0), f'{name} still running'
            assert p.proc.returncode == 0, (name, p.output()[-2000:])


def test_a_node_whose_vehicle_differs_from_the_plants_is_not_active(node_logs, ros_env):
    """The plant publishes its vehicle (latched); a layer configured for another vehicle file
    refuses to activate (or, if the plant's message came after its activation, deactivates
    itself), naming the fields that differ."""
    plant = _start('plant_sim', node_logs, ros_env, autostart=True)
    layer = _start('height_controller', node_logs, ros_env, autostart=False,
                   vehicle_file='os4_thesis')
    try:
        with RosProbe('vehicle_probe') as probe:
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            vehicle = probe.collect(String, '/quad/vehicle', qos.LATCHED)
            assert probe.spin_until(lambda: vehicle, 60.0), plant.output()[-2000:]
            assert 'name: os4' in vehicle[0].data and 'hash:' in vehicle[0].data
            assert lifecycle_transition(probe, '/quad/height_controller', 'configure',
                                        120.0) is True
            probe.spin_for(1.0)     # the latched vehicle reaches the layer
            assert lifecycle_transition(probe, '/quad/height_controller', 'activate') is False
            assert lifecycle_state(probe, '/quad/height_controller') == 'inactive'
            assert probe.spin_until(lambda: any(
                'vehicle differs' in st.message and 'mass_kg: 0.65 vs 0.53' in st.message
                for st in _statuses(diags, 'height_controller', 'lifecycle')), 10.0)
    finally:
        codes = [p.stop(signal.SIGINT) for p in (plant, layer)]
    assert codes == [0, 0]
