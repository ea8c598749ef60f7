"""Closed loop on the full nonlinear plant (numba backend, all effects): BatchRunner.

MODEL_SPEC 9.1 U6 / U7 and the issue-3 checks. Every metric is measured on the logged nonlinear
response; the bands are the spec's (or stated here with the reason).
"""
import math

import numpy as np
import pytest

from quad_control.core.batch import BatchRunner
from quad_control.core.design import smooth_metrics
from quad_control.core.height import HEIGHT_STATE_CODES, HeightState

DEG = math.pi / 180.0


def _rise_overshoot(t, y, final):
    m = smooth_metrics(t, y, final)
    return m.rise_time_s, m.overshoot_pct


@pytest.mark.parametrize('which', ['os4', 'hummingbird'])
@pytest.mark.parametrize('axis', [0, 1], ids=['roll', 'pitch'])
def test_nonlinear_angle_step(request, which, axis):
    params = request.getfixturevalue(which)
    design = request.getfixturevalue(f'{which}_design')
    r = BatchRunner(params, design=design, log_rate_hz=1000.0)
    r.run(1.0)
    ref = [0.0, 0.0, 0.0]
    ref[axis] = 5.0 * DEG
    r.set_attitude_ref(*ref, disable_position=True)
    r.run(3.0)
    log = r.log()
    i = log.t_s >= 1.0
    t_r, os_pct = _rise_overshoot(log.t_s[i] - 1.0, log.euler_rad[i, axis], 5.0 * DEG)
    assert 0.23 <= t_r <= 0.28
    assert 10.0 <= os_pct <= 14.0
    other = log.euler_rad[i, 1 - axis]
    assert np.max(np.abs(other)) < 0.1 * DEG  # decoupled axes


@pytest.mark.parametrize('which', ['os4', 'hummingbird'])
def test_nonlinear_yaw_step(request, which):
    # 10 deg stays inside the +-1 rad/s rate and +-2 V limits: the designed 0.6 s / 4 %
    params = request.getfixturevalue(which)
    design = request.getfixturevalue(f'{which}_design')
    r = BatchRunner(params, design=design, log_rate_hz=1000.0)
    r.run(0.5)
    r.set_attitude_ref(0.0, 0.0, 10.0 * DEG, disable_position=True)
    r.run(3.0)
    log = r.log()
    i = log.t_s >= 0.5
    t_r, os_pct = _rise_overshoot(log.t_s[i] - 0.5, log.euler_rad[i, 2], 10.0 * DEG)
    assert t_r == pytest.approx(0.6, abs=0.05)
    assert os_pct <= 5.0


def _perturbed(params, design, controllers_on: bool) -> BatchRunner:
    """U6 from a perturbed start: tilted (3 deg roll, -2 deg pitch), yawed 10 deg off, moving
    0.2 m/s; with the controllers off the motors sit at u_H (the same 60 s, the same start)."""
    from quad_plant.core.trim import hover_trim
    r = BatchRunner(params, design=design)
    r.state = r.plant.initial_state(position_m=(0.0, 0.0, 1.0), yaw_rad=10 * DEG,
                                    roll_rad=3 * DEG, pitch_rad=-2 * DEG,
                                    velocity_m_s=(0.2, 0.0, 0.0), rotors_at_hover=True)
    r.set_position_ref(0.0, 0.0, 1.0, 0.0)
    if not controllers_on:
        r.set_motor_override([hover_trim(params).voltage_v] * 4)
    r.run(60.0)
    return r


def _u6_drift_m(r: BatchRunner) -> float:
    """The U6 figure: the largest drift over the last 40 s of a 60 s hover (after the
    transient), and the distance of the end point from the hover point, whichever is larger."""
    log = r.log()
    p = log.position_m[log.t_s >= 20.0]
    return max(float(np.linalg.norm(p - p[0], axis=1).max()),
               float(np.linalg.norm(p[-1] - [0.0, 0.0, 1.0])))


@pytest.mark.parametrize('which', ['os4', 'hummingbird'])
def test_u6_hover_drift_after_a_perturbation(request, which):
    params = request.getfixturevalue(which)
    r = _perturbed(params, request.getfixturevalue(f'{which}_design'), controllers_on=True)
    assert _u6_drift_m(r) < 0.05
    assert abs(r.log().euler_rad[-1, 2]) < 0.5 * DEG
    assert r.height.state is HeightState.HOVER


def test_u6_fails_with_the_controllers_off(os4, os4_design):
    # the control run: the same start at u_H with no controller must fail the U6 criterion by
    # far (otherwise the test above could not fail)
    r = _perturbed(os4, os4_design, controllers_on=False)
    print(f'U6 control run (controllers off): drift {_u6_drift_m(r):.1f} m')
    assert _u6_drift_m(r) > 1.0, _u6_drift_m(r)


@pytest.mark.parametrize('which', ['os4', 'hummingbird'])
def test_u7_saturated_5m_step(request, which):
    params = request.getfixturevalue(which)
    r = BatchRunner(params, design=request.getfixturevalue(f'{which}_design'))
    r.set_position_ref(5.0, 0.0, 1.0, 0.0)
    r.run(20.0)
    log = r.log()
    x = log.position_m[:, 0]
    os_pct = (x.max() - 5.0) / 5.0 * 100.0
    assert 5.0 <= os_pct <= 20.0, os_pct
    assert np.abs(log.velocity_m_s[:, 0]).max() <= 3.0
    assert np.abs(log.attitude_ref_rad[:, 1]).max() <= 8.0 * DEG + 1e-12  # the clamp held
    assert np.isclose(np.abs(log.attitude_ref_rad[:, 1]).max(), 8.0 * DEG)  # and was reached
    assert abs(x[-1] - 5.0) < 0.05
    assert np.abs(log.position_m[:, 1]).max() < 1e-3


def test_climb_automaton(os4, os4_design):
    pred = os4_design.climb_prediction
    r = BatchRunner(os4, design=os4_design)
    r.run(1.0)
    n0 = len(r.height.transitions)
    r.set_position_ref(0.0, 0.0, 2.0, 0.0)
    r.run(9.0)
    log = r.log()
    tr = r.height.transitions[n0:]
    assert [x[2] for x in tr] == ['CHANGE', 'SETTLE', 'HOVER']
    # motors driven to the limit during CHANGE (bang-bang, paper Fig. 9)
    change = log.height_state == HEIGHT_STATE_CODES[HeightState.CHANGE]
    assert change.sum() >= 20
    first = np.nonzero(change)[0][0]
    np.testing.assert_allclose(log.voltages_v[first], os4.u_max_v)  # all four at U_max
    # then K_dc zdot takes the command back as the climb rate builds up (cap ~2 m/s)
    assert log.voltages_v[change].mean() > os4_design.height.hover_voltage_v + 1.0
    # settles (first HOVER) within the designed time (+20 %, the nonlinear thrust is higher at
    # 12 V than the linear model's)
    t_hover = tr[-1][0] - 1.0
    assert t_hover <= 1.2 * pred.time_to_settle_s
    # overshoot: the designed linear prediction (17 cm for 1 m, the ITAE PI state's own response
    # to the 2 m/s entry) + 5 cm; no windup, since I is frozen in CHANGE
    z = log.position_m[:, 2]
    assert z.max() - 2.0 <= pred.overshoot_m + 0.05
    assert z.max() - 2.0 <= 0.25
    assert abs(r.height.integrator_v) < 0.3
    assert abs(z[-1] - 2.0) < 0.05
    assert log.velocity_m_s[:, 2].max() < 2.6  # the K_dc climb-rate cap
    # and back down: CHANGE drives the motors to 0 V first
    n1 = len(log.t_s)
    r.set_position_ref(0.0, 0.0, 1.0, 0.0)
    r.run(9.0)
    log = r.log()
    down = log.height_state[n1:] == HEIGHT_STATE_CODES[HeightState.CHANGE]
    assert down.sum() >= 10
    assert np.any(np.all(log.voltages_v[n1:][down] == 0.0, axis=1))
    assert [x[2] for x in r.height.transitions[n0 + 3:]] == ['CHANGE', 'SETTLE', 'HOVER']
    assert abs(r.state[2] - 1.0) < 0.05
    assert log.position_m[n1:, 2].min() > 1.0 - 0.25


def test_x_step_overshoot_and_settling(os4, os4_design):
    r = BatchRunner(os4, design=os4_design)
    r.run(1.0)
    r.set_position_ref(1.0, 0.0, 1.0, 0.0)
    r.run(12.0)
    log = r.log()
    i = log.t_s >= 1.0
    t, x = log.t_s[i] - 1.0, log.position_m[i, 0]
    os_pct = (x.max() - 1.0) * 100.0
    assert 7.0 <= os_pct <= 13.0
    out = np.nonzero(np.abs(x - 1.0) > 0.02)[0]
    t_settle = t[out[-1] + 1]
    assert t_settle <= 1.5 * os4_design.position_prediction.linear.settling_time_s
    assert abs(x[-1] - 1.0) < 0.01
    assert np.abs(log.position_m[:, 1]).max() < 1e-3


def test_world_frame_step_with_90deg_yaw(os4, os4_design):
    r = BatchRunner(os4, design=os4_design)
    r.set_position_ref(0.0, 0.0, 1.0, math.pi / 2)
    r.run(6.0)
    assert r.euler()[2] == pytest.approx(math.pi / 2, abs=1 * DEG)
    r.set_position_ref(1.0, 0.0, 1.0, math.pi / 2)
    r.run(12.0)
    log = r.log()
    p = r.state[0:3]
    assert p[0] == pytest.approx(1.0, abs=0.02)
    assert p[1] == pytest.approx(0.0, abs=0.02)
    i = log.t_s >= 6.0
    x = log.position_m[i, 0]
    assert 7.0 <= (x.max() - 1.0) * 100.0 <= 13.0  # same response as with yaw 0
    assert np.abs(log.position_m[i, 1]).max() < 0.02
    # at 90 deg yaw the world x motion is made with roll, not pitch
    assert np.abs(log.euler_rad[i, 0]).max() > 3 * DEG
    assert np.abs(log.euler_rad[i, 1]).max() < 0.5 * DEG


def _hover_and_translate(params, design, rotor_scale=(1.0, 1.0, 1.0, 1.0), compensation=None):
    r = BatchRunner(params, design=design, rotor_scale=rotor_scale,
                    mixer_rotor_scale=compensation)
    r.run(2.0)
    r.set_position_ref(1.0, 1.0, 1.0, 0.0)
    r.run(6.0)
    return r.log()


@pytest.fixture(scope='module')
def nominal_translate(os4, os4_design):
    return _hover_and_translate(os4, os4_design)


@pytest.mark.parametrize('scale, disturbed', [((0.9, 0.9, 1.0, 1.0), 0),
                                              ((1.0, 0.9, 0.9, 1.0), 1)],
                         ids=['rotors12_x', 'rotors23_y'])
def test_imbalance_disturbs_one_axis(os4, os4_design, nominal_translate, scale, disturbed):
    # paper 5.3: rotors 1 & 2 (front) -10 % disturb pitch, hence x, and not y; 2 & 3 mirror it.
    # The P-P angle loop has no integrator, so the pitch torque leaves a pitch error the 8-deg
    # clamped position loop cannot cancel at -10 %: x runs away.
    log = _hover_and_translate(os4, os4_design, rotor_scale=scale)
    dev = np.abs(log.position_m[:, :2] - nominal_translate.position_m[:, :2]).max(axis=0)
    assert dev[disturbed] > 1.0
    assert dev[1 - disturbed] < 0.03


def test_imbalance_compensated_by_mixer(os4, os4_design, nominal_translate):
    scale = (0.9, 0.9, 1.0, 1.0)
    log = _hover_and_translate(os4, os4_design, rotor_scale=scale, compensation=scale)
    dev = np.abs(log.position_m[:, :2] - nominal_translate.position_m[:, :2]).max(axis=0)
    assert dev.max() < 0.1


def test_layers_and_overrides(os4, os4_design):
    r = BatchRunner(os4, design=os4_design)
    seen = []
    r.add_hook(lambda runner, t: seen.append(t))
    r.run(0.1)
    assert seen == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09])
    # raw motor override (looping): all at 12 V climbs; the log shows the override
    r.set_motor_override([12.0] * 4)
    r.run(0.5)
    log = r.log()
    assert np.all(log.voltages_v[-10:] == 12.0)
    assert r.state[5] > 1.0
    r.clear_motor_override()
    # height off: the external thrust is used; angle off: equal voltages
    r.enable(height=False, angle=False)
    r.set_thrust(0.0)
    r.run(0.05)
    assert np.all(r.voltages_v == 0.0)
    assert r.log().height_state[-1] == -1
    with pytest.raises(ValueError):
        r.set_position_ref(float('nan'), 0.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        BatchRunner(os4, design=os4_design, angle_rate_hz=300.0)


def test_deterministic(os4, os4_design):
    def once():
        r = BatchRunner(os4, design=os4_design)
        r.set_position_ref(0.5, -0.5, 1.5, 0.3)
        r.run(3.0)
        return r.state
    np.testing.assert_array_equal(once(), once())


def test_layer4_hook_writes_attitude(os4, os4_design):
    # a layer-4 style hook (100 Hz) commanding pitch from outside with the position layer off:
    # the reference is used in the same tick and the vehicle accelerates along +x
    r = BatchRunner(os4, design=os4_design)
    r.enable(position=False)

    def hook(runner, t):
        runner.set_attitude_ref(0.0, 3.0 * DEG if t >= 0.5 else 0.0, 0.0)
    r.add_hook(hook)
    r.run(2.0)
    log = r.log()
    i = np.searchsorted(log.t_s, 0.5)
    assert log.attitude_ref_rad[i - 1, 1] == 0.0
    assert log.attitude_ref_rad[i, 1] == pytest.approx(3.0 * DEG)
    assert r.state[3] > 0.3 and abs(r.state[4]) < 1e-3
    assert abs(r.state[2] - 1.0) < 0.05  # the height layer holds z
