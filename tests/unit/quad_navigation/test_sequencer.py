"""Position sequencer (MODEL_SPEC 6.8): strict z -> xy -> yaw order on a combined request,
simulated with a trivial first-order kinematic model and a toy height automaton."""

import math

import numpy as np
import pytest

from quad_navigation.core.executive import (
    PositionRequest, PositionSequencer, SeqState, SequencerThresholds)


class KinematicVehicle:
    """Each axis converges to its reference at a bounded speed; a toy height 'automaton'
    reports HOVER after |e_z| < 0.05 and |vz| < 0.1 held for 0.5 s."""

    def __init__(self, pos, yaw):
        self.pos = np.array(pos, dtype=float)
        self.vel = np.zeros(3)
        self.yaw = float(yaw)
        self.hover_timer = 0.0
        self.height_state = 'HOVER'
        self.last_z_ref = self.pos[2]

    def step(self, ref, yaw_ref, dt):
        ref = np.asarray(ref, dtype=float)
        if abs(ref[2] - self.last_z_ref) > 0.02:
            self.height_state = 'CHANGE'
            self.hover_timer = 0.0
        self.last_z_ref = ref[2]
        v_des = np.clip(1.2 * (ref - self.pos), -1.5, 1.5)
        self.vel += np.clip(v_des - self.vel, -3.0 * dt, 3.0 * dt)
        self.pos += self.vel * dt
        e_yaw = (yaw_ref - self.yaw + math.pi) % (2 * math.pi) - math.pi
        self.yaw += np.clip(2.0 * e_yaw, -1.0, 1.0) * dt
        ez = ref[2] - self.pos[2]
        if self.height_state != 'HOVER':
            if abs(ez) < 0.25:
                self.height_state = 'SETTLE'
            if self.height_state == 'SETTLE' and abs(ez) < 0.05 and abs(self.vel[2]) < 0.1:
                self.hover_timer += dt
                if self.hover_timer >= 0.5:
                    self.height_state = 'HOVER'
            else:
                self.hover_timer = 0.0


def test_combined_request_strict_z_xy_yaw_order():
    start = PositionRequest(0.0, 0.0, 5.0, 0.0)
    target = PositionRequest(5.0, 0.0, 5.5, math.pi / 3)
    veh = KinematicVehicle([0.0, 0.0, 5.0], 0.0)
    seq = PositionSequencer(start)
    dt = 0.01
    log = []
    for k in range(3000):
        out = seq.update(target, veh.pos, veh.vel, veh.yaw, veh.height_state)
        log.append((k * dt, out, veh.pos.copy(), veh.yaw, veh.height_state, veh.vel.copy()))
        veh.step(out.position_ref_m, out.yaw_ref_rad, dt)
    states = [o.substate for _, o, _, _, _, _ in log]
    order = [s for i, s in enumerate(states) if i == 0 or s is not states[i - 1]]
    assert order == [SeqState.HEIGHT, SeqState.XY, SeqState.YAW, SeqState.DONE]
    i_xy = states.index(SeqState.XY)
    i_yaw = states.index(SeqState.YAW)
    # xy does not move before the height automaton is in HOVER and |e_z| < 0.1
    assert log[i_xy][4] == 'HOVER' and abs(5.5 - log[i_xy][2][2]) < 0.1
    for _, o, p, _, _, _ in log[:i_xy]:
        assert o.position_ref_m[:2] == (0.0, 0.0) and o.yaw_ref_rad == 0.0
        assert np.hypot(p[0], p[1]) < 1e-9
    # yaw is held constant while xy moves
    for _, o, _, yaw, _, _ in log[:i_yaw]:
        assert o.yaw_ref_rad == 0.0 and abs(yaw) < 1e-12
    p_yaw = log[i_yaw][2]
    assert math.hypot(5.0 - p_yaw[0], p_yaw[1]) < 0.3
    assert math.hypot(*log[i_yaw][5][:2]) < 0.3        # speed test at YAW entry
    assert math.hypot(*log[i_yaw - 1][5][:2]) > 0.0      # xy was still moving just before
    assert log[-1][1].position_ref_m == (5.0, 0.0, 5.5)
    assert log[-1][1].yaw_ref_rad == pytest.approx(math.pi / 3)
    assert abs(veh.yaw - math.pi / 3) < math.radians(2.5)


def test_xy_blocked_until_hover_even_if_z_close():
    seq = PositionSequencer(PositionRequest(0.0, 0.0, 5.0, 0.0))
    req = PositionRequest(3.0, 3.0, 5.0, 1.0)
    out = seq.update(req, [0, 0, 5.0], [0, 0, 0], 0.0, 'SETTLE')
    assert out.substate is SeqState.HEIGHT and out.position_ref_m == (0.0, 0.0, 5.0)
    out = seq.update(req, [0, 0, 5.0], [0, 0, 0], 0.0, 'HOVER')
    assert out.substate is SeqState.XY and out.position_ref_m == (3.0, 3.0, 5.0)
    assert out.yaw_ref_rad == 0.0 and out.changed


def test_yaw_needs_low_speed_not_only_distance():
    th = SequencerThresholds()
    seq = PositionSequencer(PositionRequest(0.0, 0.0, 5.0, 0.0), th)
    req = PositionRequest(1.0, 0.0, 5.0, 1.0)
    seq.update(req, [0, 0, 5.0], [0, 0, 0], 0.0, 'HOVER')
    out = seq.update(req, [0.9, 0, 5.0], [2.6, 0, 0], 0.0, 'HOVER')   # passing at 2.6 m/s
    assert out.substate is SeqState.XY and out.yaw_ref_rad == 0.0
    out = seq.update(req, [0.9, 0, 5.0], [0.2, 0, 0], 0.0, 'HOVER')
    assert out.substate is SeqState.YAW and out.yaw_ref_rad == 1.0


def test_new_request_restarts_from_height_with_previous_refs():
    seq = PositionSequencer(PositionRequest(0.0, 0.0, 5.0, 0.0))
    req1 = PositionRequest(2.0, 0.0, 5.0, 0.5)
    seq.update(req1, [0, 0, 5.0], [0, 0, 0], 0.0, 'HOVER')
    assert seq.substate is SeqState.XY
    req2 = PositionRequest(-1.0, -1.0, 6.0, -0.5)
    out = seq.update(req2, [1.0, 0, 5.0], [0.5, 0, 0], 0.0, 'HOVER')
    assert out.substate is SeqState.HEIGHT
    assert out.position_ref_m == (2.0, 0.0, 6.0)      # xy held at the previous reference
    assert out.yaw_ref_rad == 0.0
    seq.reset(PositionRequest(1.0, 1.0, 4.0, 0.2))
    out = seq.update(None, [1.0, 1.0, 4.0], [0, 0, 0], 0.2, 'HOVER')
    assert out.substate is SeqState.DONE and out.position_ref_m == (1.0, 1.0, 4.0)
