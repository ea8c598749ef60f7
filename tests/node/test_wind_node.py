"""A wind change at run time (issue 11): plant_sim's writable ``wind.update`` and the scenario
player's ``wind`` entry, as real processes.

Stated tolerances:
- a bad update is refused by the parameter service with the reason (the key named), and changes
  nothing; ``update_rate_hz`` cannot change in flight;
- a good one is applied from the plant's next step and reported on /diagnostics (status
  ``wind``, its sim time ``t_s`` and the wind now in force) and in the log;
- a scenario's ``wind`` entry (required) reaches the plant through the same parameter: the player
  ends with exit 0, the plant reports the change at or after the entry's sim time, with the keys
  of the entry added to the wind in force (its gust counted).
The physics of a change (the same Environment.change_wind in the batch twin) is tested in
tests/unit/quad_plant/test_plant_wind.py and tests/unit/quad_navigation/test_closed_loop_realism.py.
"""
import json

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from node_common import start_node, stopped_cleanly

from quad_msgs_tools import qos
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe


def _set(probe, cli, text: str):
    req = SetParameters.Request(parameters=[ParameterMsg(
        name='wind.update', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                 string_value=text))])
    assert probe.spin_until(cli.service_is_ready, 60.0), 'plant_sim/set_parameters'
    fut = cli.call_async(req)
    assert probe.spin_until(fut.done, 60.0), 'no answer from plant_sim/set_parameters'
    return fut.result().results[0]


def _wind_reports(diags) -> list:
    out = []
    for a in diags:
        for st in a.status:
            if st.name.endswith('wind') and st.message.startswith('wind changed'):
                out.append((st.message, {kv.key: kv.value for kv in st.values}))
    return out


def test_wind_update_refused_applied_and_played_by_a_scenario(node_logs, ros_env, tmp_path):
    plant = start_node('plant_wind', 'quad_plant.plant_node', node_logs, ros_env, ['plant.yaml'],
                       **{'initial.position_m': [0.0, 0.0, 0.0], 'real_time_factor': 2.0})
    with stopped_cleanly(plant), RosProbe('wind_probe') as probe:
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.OBSERVER)
        cli = probe.node.create_client(SetParameters, '/quad/plant_sim/set_parameters')
        bad = _set(probe, cli, json.dumps({'turbulence': 'strong'}))
        assert not bad.successful and 'turbulence' in bad.reason, bad.reason
        rate = _set(probe, cli, '{update_rate_hz: 50}')
        assert not rate.successful and 'update_rate_hz' in rate.reason, rate.reason
        junk = _set(probe, cli, '[1, 2]')
        assert not junk.successful and 'mapping' in junk.reason, junk.reason
        ok = _set(probe, cli, json.dumps({'speed_m_s': 3.0, 'direction_deg': 90.0}))
        assert ok.successful, ok.reason
        assert probe.spin_until(lambda: _wind_reports(diags), 60.0), 'no wind report'
        (msg, vals), = _wind_reports(diags)
        assert '3 m/s from 90 deg, turbulence none, 0 gust(s)' in msg, msg
        assert float(vals['t_s']) > 0.0 and float(vals['speed_m_s']) == 3.0
        assert 'wind changed at t = ' in plant.output()

        # the scenario player's wind entry: the same parameter, at the entry's sim time
        sc = tmp_path / 'wind.yaml'
        sc.write_text('name: wind\nend_after_s: 0.5\nentries:\n'
                      '  - {t: 0.5, request: wind, required: true, turbulence: light,\n'
                      '     gust: {start_s: 0.2, rise_s: 0.3, speed_m_s: 1.5}}\n')
        argv = node_argv('quad_msgs_tools.operator.scenario_node',
                         params_files=[CONFIG_DIR / 'operator.yaml'], use_sim_time=True,
                         extra=['--file', str(sc)])
        player = NodeProcess(argv, node_logs / 'scenario_wind.log', env=ros_env).start()
        try:
            assert probe.spin_until(lambda: not player.alive(), 120.0), player.output()
        finally:
            code = player.stop()
        assert code == 0, player.output()
        out = player.output()
        assert 'wind -> success' in out, out
        assert probe.spin_until(lambda: len(_wind_reports(diags)) == 2, 30.0), \
            _wind_reports(diags)
        msg2, vals2 = _wind_reports(diags)[1]
        # the entry's keys on top of the wind in force: still 3 m/s from 90 deg, now light
        # turbulence and one gust; applied after the first change, at or after the entry's t
        assert '3 m/s from 90 deg, turbulence light, 1 gust(s)' in msg2, msg2
        assert float(vals2['t_s']) >= float(vals['t_s']) + 0.5
