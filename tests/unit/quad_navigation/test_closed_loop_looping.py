"""Looping on the nonlinear plant (MissionRunner + BatchRunner): issue 4 "Looping", MODEL_SPEC
6.9 / 9.5. Shares the E4 flights (experiments/e4_flip.py).

From hover at (0, 0, 5): one loop about y (net rotation SPIN -> levelled 360 +- 20 deg), no
ground contact, back within 0.2 m of the pre-flip position within 15 s, mode back to POSITION;
refused at 1.5 m (mode kept, motors never overridden). tau_1 comes from the vehicle parameters
with the motor-lag correction.
"""
import math

import numpy as np
import pytest

from experiments import e4_flip as e4
from experiments.common import loop_metrics, os4

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def fl():
    return e4.flights()


def test_tau1_from_vehicle_parameters():
    from quad_navigation.core.batch_mission import flip_tau1
    params, design = os4()
    tau = flip_tau1(params, motor_time_constant_s=design.models.motor_time_constant_s)
    assert tau['thrust_max_n'] == pytest.approx(3.95, rel=0.01)      # MODEL_SPEC 6.9
    assert tau['alpha_rad_s2'] == pytest.approx(208.0, rel=0.01)
    assert tau['tau1_analytic_s'] == pytest.approx(0.060, abs=0.001)
    assert tau['tau1_s'] == pytest.approx(tau['tau1_analytic_s'] + 0.5 *
                                          design.models.motor_time_constant_s, abs=1e-12)


def test_flip_completes_and_recovers(fl):
    m = fl['nominal']
    b, n = m.runner.log(), m.log()
    lm = loop_metrics(b, n, e4.T_FLIP_S, e4.HOME)
    assert abs(lm['loop_deg'] - 360.0) <= 20.0
    assert lm['open_loop_deg'] >= 340.0              # the rotation was done open loop
    assert lm['z_min'] > 0.05 and lm['z_min'] >= 2.5  # no ground contact
    assert math.isfinite(lm['recovery_s']) and lm['recovery_s'] <= 15.0
    assert np.linalg.norm(b.position_m[-1] - e4.HOME) <= 0.2
    assert m.mode.value == 'POSITION'
    names = [e[2] for e in m.events if e[1] == 'looping']
    for ev in ('SPIN_STARTED', 'ROTATION_COMPLETE', 'LEVELED', 'LOOP_DONE'):
        assert ev in names
    assert 'ABORTED' not in names


def test_flip_sequence_states_and_layers(fl):
    m = fl['nominal']
    b, n = m.runner.log(), m.log()
    # the looping/state values the looping node publishes (the twin logs the same strings):
    # LIFT_OFF is entered by the accepted request, then the automaton walks the other states
    states = [e[4] for e in m.events if e[1] == 'looping' and e[2] == 'STATE']
    assert [e[2] for e in m.events if e[1] == 'looping'][0] == 'REQUEST'
    assert states == ['LIFT_OFF', 'SPIN', 'SPINNING', 'COUNTER_SPIN', 'CONTROL_ACTIVATION',
                      'DONE', 'DORMANT']
    assert 'LIFT_OFF' in set(n.loop_state)
    # open-loop states: height layer off (logged -1), the automaton's voltages on the motors
    j = np.isin(n.loop_state, ['LIFT_OFF', 'SPIN', 'SPINNING', 'COUNTER_SPIN'])
    assert np.all(b.height_state[::5][:j.size][j] == -1)
    # lift-off ends at the 2.6 m/s trigger
    t_spin = [e[0] for e in m.events if e[2] == 'SPIN_STARTED'][0]
    assert b.velocity_m_s[np.argmin(np.abs(b.t_s - t_spin)), 2] >= 2.6 - 0.05


def test_flip_refused_at_low_altitude(fl):
    m = fl['low_altitude']
    b = m.runner.log()
    flips = [e for e in m.events if e[2] == 'FLIP']
    assert len(flips) == 1 and not flips[0][3]
    assert 'safe altitude' in flips[0][4]
    assert m.mode.value == 'POSITION'
    assert not m.looping.active
    assert np.all(b.height_state[b.t_s > 1.0] >= 1)          # height layer never switched off
    assert np.max(np.linalg.norm(b.position_m - [0.0, 0.0, 1.5], axis=1)) < 0.05


def test_negative_attitude_priority_is_needed(fl):
    # MODEL_SPEC 9.5 negative test: with the analytic tau_1 (slower loop, recovery starts lower
    # and falling) attitude-priority mixing recovers, plain per-motor clipping does not
    good = fl['analytic_tau1']
    bad = fl['analytic_tau1_plain']
    lg = loop_metrics(good.runner.log(), good.log(), e4.T_FLIP_S, e4.HOME)
    lb = loop_metrics(bad.runner.log(), bad.log(), e4.T_FLIP_S, e4.HOME)
    assert math.isfinite(lg['recovery_s']) and lg['recovery_s'] <= 15.0
    assert not math.isfinite(lb['recovery_s'])        # not back within 0.2 m by 30 s
    assert lb['x_exc'] > 2.0 * lg['x_exc']
