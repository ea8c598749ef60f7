"""Looping automaton: state sequence on a scripted trace, refusals, abort, tau_1, tilt."""

import math

import numpy as np
import pytest

from quad_navigation.core.looping import (
    LoopEvent, LoopingAutomaton, LoopingConfig, LoopState, tau1_analytic, tau1_with_lag,
    tilt_angle_rad, tilt_error_body)

OS4 = dict(inertia_yy_kg_m2=6.228e-3, arm_length_m=0.232, thrust_max_n=3.95)
U_MAX = 12.0


def _q_pitch(theta):
    return np.array([math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0])


def test_tau1_analytic_os4():
    tau = tau1_analytic(4 * math.pi, **OS4)
    assert tau == pytest.approx(0.060, abs=0.001)
    alpha = math.sqrt(2) * OS4['arm_length_m'] * OS4['thrust_max_n'] / OS4['inertia_yy_kg_m2']
    assert alpha == pytest.approx(208.0, abs=1.0)
    assert tau1_with_lag(4 * math.pi, motor_time_constant_s=0.070, **OS4) == pytest.approx(
        tau + 0.035, abs=1e-12)
    with pytest.raises(ValueError):
        tau1_analytic(0.0, **OS4)


def test_tilt_from_quaternion_through_90_degrees():
    for theta in (0.0, 0.3, math.pi / 2, 2.0, math.pi):
        assert tilt_angle_rad(_q_pitch(theta)) == pytest.approx(theta, abs=1e-12)
    np.testing.assert_allclose(tilt_error_body(_q_pitch(0.3)), [0.0, -0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(tilt_error_body(_q_pitch(2.0)), [0.0, -2.0, 0.0], atol=1e-12)
    # yaw does not count as tilt
    q_yaw = [math.cos(0.5), 0.0, 0.0, math.sin(0.5)]
    assert tilt_angle_rad(q_yaw) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(tilt_error_body(q_yaw), 0.0, atol=1e-12)


class ScriptedVehicle:
    """Crude pitch/heave model driven by the automaton's output (test harness only)."""

    def __init__(self, alpha_rad_s2=208.0):
        self.alpha = alpha_rad_s2
        self.z, self.vz, self.theta, self.wy = 5.0, 0.0, 0.0, 0.0
        self.history = []

    def step(self, out, dt):
        if out.motor_voltages_v is not None:
            u = out.motor_voltages_v / U_MAX
            acc_z = 9.806 * (3.8 * np.mean(u) * math.cos(self.theta) - 1.0)
            alpha = self.alpha * 0.5 * ((u[2] + u[3]) - (u[0] + u[1]))
        else:                       # closed loop: level first (PD toward the nearest level)
            err = (self.theta + math.pi) % (2 * math.pi) - math.pi
            alpha = -60.0 * err - 15.0 * self.wy
            acc_z = -2.0 * self.vz
        self.wy += alpha * dt
        self.theta += self.wy * dt
        self.vz += acc_z * dt
        self.z += self.vz * dt


def _run(auto, veh, t_end=4.0, dt=0.002):
    trace = []
    t = 0.0
    out = auto.update(t, veh.z, veh.vz, veh.wy, _q_pitch(veh.theta))
    while t < t_end:
        veh.step(out, dt)
        t += dt
        out = auto.update(t, veh.z, veh.vz, veh.wy, _q_pitch(veh.theta))
        trace.append((t, out))
        veh.history.append(veh.theta)
    return trace


def _sequence(trace):
    seq = [LoopState.LIFT_OFF]
    for _, out in trace:
        if out.state is not seq[-1]:
            seq.append(out.state)
    return seq


def test_nominal_state_sequence_and_motor_pattern():
    tau1 = 0.060
    auto = LoopingAutomaton(LoopingConfig(tau1_s=tau1))
    veh = ScriptedVehicle()
    res = auto.request(0.0, [1.0, 2.0, veh.z], 0.4, hovering=True)
    assert res.accepted
    trace = _run(auto, veh)
    assert _sequence(trace) == [LoopState.LIFT_OFF, LoopState.SPIN, LoopState.SPINNING,
                                LoopState.COUNTER_SPIN, LoopState.CONTROL_ACTIVATION,
                                LoopState.DORMANT]
    patterns = {LoopState.LIFT_OFF: [U_MAX] * 4, LoopState.SPIN: [0, 0, U_MAX, U_MAX],
                LoopState.SPINNING: [0, 0, 0, 0], LoopState.COUNTER_SPIN: [U_MAX, U_MAX, 0, 0]}
    for _, out in trace:
        if out.state in patterns:
            np.testing.assert_allclose(out.motor_voltages_v, patterns[out.state])
        else:
            assert out.motor_voltages_v is None
    spin_t = [t for t, o in trace if o.state is LoopState.SPIN]
    assert spin_t[-1] - spin_t[0] == pytest.approx(tau1, abs=0.0041)
    # SPIN starts when the climb rate reaches 2.6 m/s
    first_spin = next(i for i, (_, o) in enumerate(trace) if o.state is LoopState.SPIN)
    assert trace[first_spin - 1][1].state is LoopState.LIFT_OFF
    done = [(t, o) for t, o in trace if LoopEvent.LOOP_DONE in o.events]
    assert len(done) == 1
    t_done, o_done = done[0]
    # SPINNING ends on the step where the omega_y integral passes 2 pi
    i_rc = next(i for i, (_, o) in enumerate(trace) if LoopEvent.ROTATION_COMPLETE in o.events)
    rot_rc = trace[i_rc][1].rotation_rad
    assert 2 * math.pi <= rot_rc < 2 * math.pi + 13.0 * 0.002
    assert trace[i_rc - 1][1].rotation_rad < 2 * math.pi
    # the integral tracks the true pitch rotation (trapezoid vs the harness's Euler steps)
    assert rot_rc == pytest.approx(veh.history[i_rc], abs=0.03)
    # the total includes the counter-spin braking (no motor lag in this harness)
    assert o_done.rotation_rad == pytest.approx(2 * math.pi, abs=math.radians(30))
    assert o_done.return_position_m == (1.0, 2.0, 5.0) and o_done.return_yaw_rad == 0.4
    assert not o_done.aborted
    assert not any(LoopEvent.ABORTED in o.events for _, o in trace)
    # layers: open loop alone on the motors, then angle + height (position off) to level
    lift = next(o for _, o in trace if o.state is LoopState.LIFT_OFF)
    assert dict(lift.layers) == {'angle': False, 'height': False, 'position': False}
    ca = next(o for _, o in trace if o.state is LoopState.CONTROL_ACTIVATION)
    assert dict(ca.layers) == {'angle': True, 'height': True, 'position': False}


def test_refused_below_safe_altitude_and_when_not_hovering():
    auto = LoopingAutomaton(LoopingConfig(safe_altitude_m=3.0))
    res = auto.request(0.0, [0.0, 0.0, 2.0], 0.0, hovering=True)
    assert not res.accepted and 'safe altitude' in res.reason
    assert auto.state is LoopState.DORMANT
    res = auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=False)
    assert not res.accepted and 'hover' in res.reason
    assert auto.state is LoopState.DORMANT
    out = auto.update(0.1, 5.0, 3.0, 0.0, _q_pitch(0.0))
    assert out.state is LoopState.DORMANT and out.motor_voltages_v is None
    assert auto.request(0.2, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    busy = auto.request(0.3, [0.0, 0.0, 5.0], 0.0, hovering=True)
    assert not busy.accepted and 'in progress' in busy.reason


def test_abort_when_rotation_not_completed_in_time():
    auto = LoopingAutomaton(LoopingConfig(tau1_s=0.06, rotation_timeout_s=1.0))
    veh = ScriptedVehicle(alpha_rad_s2=20.0)    # far too weak to loop in 1 s
    assert auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    trace = _run(auto, veh, t_end=5.0)
    aborted = [(t, o) for t, o in trace if LoopEvent.ABORTED in o.events]
    assert len(aborted) == 1
    t_ab, o_ab = aborted[0]
    assert o_ab.state is LoopState.CONTROL_ACTIVATION and o_ab.aborted
    assert o_ab.rotation_rad < 2 * math.pi
    t_spin = next(t for t, o in trace if o.state is LoopState.SPIN)
    assert t_ab - t_spin == pytest.approx(1.0, abs=0.01)
    ends = [o for _, o in trace if LoopEvent.RECOVERED in o.events]
    assert len(ends) == 1 and ends[0].state is LoopState.DORMANT
    assert not any(LoopEvent.LOOP_DONE in o.events for _, o in trace)


def test_abort_when_rotation_stalls_in_spinning():
    # motors off in SPINNING: a rotation rate below the stall rate cannot complete 2 pi, so the
    # automaton aborts at once instead of free-falling until the timeout
    auto = LoopingAutomaton(LoopingConfig(tau1_s=0.06, rotation_timeout_s=1.5,
                                          stall_rate_rad_s=0.5))
    veh = ScriptedVehicle(alpha_rad_s2=5.0)     # 0.3 rad/s after tau_1
    assert auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    trace = _run(auto, veh, t_end=3.0)
    stalled = [(t, o) for t, o in trace if LoopEvent.STALLED in o.events]
    assert len(stalled) == 1
    t_st, o_st = stalled[0]
    assert LoopEvent.ABORTED in o_st.events and o_st.state is LoopState.CONTROL_ACTIVATION
    t_spinning = next(t for t, o in trace if o.state is LoopState.SPINNING)
    assert t_st - t_spinning == pytest.approx(0.0, abs=0.0041)
    # disabled rule: the timeout path is taken instead
    auto = LoopingAutomaton(LoopingConfig(tau1_s=0.06, rotation_timeout_s=1.0,
                                          stall_rate_rad_s=0.0))
    veh = ScriptedVehicle(alpha_rad_s2=5.0)
    assert auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    trace = _run(auto, veh, t_end=3.0)
    assert not any(LoopEvent.STALLED in o.events for _, o in trace)
    t_ab = next(t for t, o in trace if LoopEvent.ABORTED in o.events)
    t_spin = next(t for t, o in trace if o.state is LoopState.SPIN)
    assert t_ab - t_spin == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ValueError):
        LoopingConfig(stall_rate_rad_s=-1.0)


def test_abort_when_lift_off_too_weak():
    auto = LoopingAutomaton(LoopingConfig(lift_off_timeout_s=0.5))
    assert auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    out = None
    for k in range(1, 400):
        out = auto.update(k * 0.002, 5.0, 1.0, 0.0, _q_pitch(0.0))   # never reaches 2.6 m/s
        if out.state is not LoopState.LIFT_OFF:
            break
    assert out.state is LoopState.CONTROL_ACTIVATION
    assert LoopEvent.ABORTED in out.events
    assert k * 0.002 == pytest.approx(0.5, abs=0.005)


def test_counter_spin_ends_early_when_rotation_stops():
    auto = LoopingAutomaton(LoopingConfig(tau1_s=0.5))
    assert auto.request(0.0, [0.0, 0.0, 5.0], 0.0, hovering=True).accepted
    auto.update(0.0, 5.0, 3.0, 0.0, _q_pitch(0.0))               # -> SPIN
    assert auto.state is LoopState.SPIN
    t = 0.0
    while auto.state is not LoopState.COUNTER_SPIN:              # spin fast: 2 pi in SPIN
        t += 0.01
        auto.update(t, 5.0, 3.0, 20.0, _q_pitch(0.0))
        assert t < 1.0
    out = auto.update(t + 0.01, 5.0, 3.0, -0.1, _q_pitch(0.0))
    assert out.state is LoopState.CONTROL_ACTIVATION
    assert LoopEvent.COUNTER_SPIN_EARLY_END in out.events


def test_config_validation():
    with pytest.raises(ValueError):
        LoopingConfig(tau1_s=0.0)
