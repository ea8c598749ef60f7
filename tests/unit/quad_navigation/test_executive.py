"""Executive transition table (STYLE habit 8: nominal walk, failsafe from every mode, every
invalid (mode, event) pair refused with the mode kept) and the layer enables per mode."""

import itertools

import pytest

from quad_navigation.core.executive import (
    LAYERS, TRANSITIONS, Event, Executive, Mode, layer_enables, mode_label)

#: A context in which every guard passes.
OK_CTX = dict(state_fresh=True, hovering=True, plan_ready=True, altitude_m=5.0,
              safe_altitude_m=3.0)
VALID = {(row.source, row.event) for row in TRANSITIONS}
INVALID = sorted(set(itertools.product(Mode, Event)) - VALID,
                 key=lambda me: (me[0].value, me[1].value))


def test_nominal_walk_through_every_mode():
    ex = Executive()
    walk = [
        (Event.TAKEOFF, Mode.TAKE_OFF), (Event.TAKEOFF_DONE, Mode.POSITION),
        (Event.GOAL, Mode.POSITION), (Event.JOY_ACTIVE, Mode.FLY_BY_WIRE),
        (Event.JOY_ACTIVE, Mode.FLY_BY_WIRE), (Event.SET_POSITION, Mode.POSITION),
        (Event.MISSION_EXECUTE, Mode.TRAJECTORY), (Event.MISSION_DONE, Mode.POSITION),
        (Event.FLIP, Mode.LOOPING), (Event.LOOP_DONE, Mode.POSITION),
        (Event.SET_FLY_BY_WIRE, Mode.FLY_BY_WIRE), (Event.GOAL, Mode.POSITION),
        (Event.LAND, Mode.LANDING), (Event.LANDED, Mode.LANDED),
        (Event.TAKEOFF, Mode.TAKE_OFF), (Event.FAILSAFE, Mode.FAILSAFE),
        (Event.LANDED, Mode.LANDED),
    ]
    visited = {ex.mode}
    for event, expected in walk:
        res = ex.process(event, **OK_CTX)
        assert res.accepted, res.reason
        assert ex.mode is expected and res.target is expected and res.reason == ''
        assert res.row and isinstance(res.action, str)
        visited.add(ex.mode)
    assert visited == set(Mode)
    assert len(ex.history) == len(walk)


@pytest.mark.parametrize('mode', list(Mode))
def test_failsafe_reachable_from_every_mode(mode):
    ex = Executive(initial_mode=mode)
    res = ex.process(Event.FAILSAFE)         # no context needed: never guarded
    assert res.accepted and ex.mode is Mode.FAILSAFE
    assert res.action == 'level_descent'


@pytest.mark.parametrize('mode', [m for m in Mode if m is not Mode.LANDED])
def test_stale_state_triggers_failsafe_in_the_air(mode):
    ex = Executive(initial_mode=mode)
    assert ex.process(Event.STALE_STATE).accepted
    assert ex.mode is Mode.FAILSAFE


@pytest.mark.parametrize('mode,event', INVALID, ids=[f'{m.value}-{e.value}' for m, e in INVALID])
def test_invalid_pair_refused_and_mode_kept(mode, event):
    ex = Executive(initial_mode=mode)
    res = ex.process(event, **OK_CTX)
    assert not res.accepted
    assert ex.mode is mode and res.target is mode and res.source is mode
    assert event.value in res.reason and mode.value in res.reason
    assert ex.history[-1] == res


def test_cross_product_is_covered():
    assert len(INVALID) + len(VALID) == len(Mode) * len(Event)
    assert len(INVALID) > 50            # the table is sparse; most requests are invalid


@pytest.mark.parametrize('mode,event,ctx,needle', [
    (Mode.LANDED, Event.TAKEOFF, dict(state_fresh=False), 'stale'),
    (Mode.LANDED, Event.TAKEOFF, dict(), 'state_fresh'),
    (Mode.POSITION, Event.MISSION_EXECUTE, dict(OK_CTX, plan_ready=False), 'planned'),
    (Mode.POSITION, Event.MISSION_EXECUTE, dict(OK_CTX, hovering=False), 'hover'),
    (Mode.POSITION, Event.FLIP, dict(OK_CTX, altitude_m=2.0), 'safe altitude'),
    (Mode.POSITION, Event.FLIP, dict(OK_CTX, hovering=False), 'hover'),
    (Mode.POSITION, Event.FLIP, dict(hovering=True), 'altitude_m'),
])
def test_guard_refusals_keep_mode_with_reason(mode, event, ctx, needle):
    ex = Executive(initial_mode=mode)
    res = ex.process(event, **ctx)
    assert not res.accepted and ex.mode is mode
    assert needle in res.reason


def test_loop_abort_returns_to_position():
    ex = Executive(initial_mode=Mode.LOOPING)
    res = ex.process(Event.LOOP_ABORTED)
    assert res.accepted and ex.mode is Mode.POSITION
    assert res.action == 'return_to_preflip_position'


EXPECTED_LAYERS = {
    Mode.LANDED: (0, 0, 0, 0, 0),
    Mode.TAKE_OFF: (1, 1, 1, 0, 0),
    Mode.POSITION: (1, 1, 1, 0, 0),
    Mode.FLY_BY_WIRE: (1, 1, 0, 1, 0),
    Mode.TRAJECTORY: (1, 1, 0, 1, 0),
    Mode.LOOPING: (0, 0, 0, 0, 1),
    Mode.LANDING: (1, 1, 1, 0, 0),
    Mode.FAILSAFE: (1, 1, 0, 0, 0),
}


@pytest.mark.parametrize('mode', list(Mode))
def test_layer_enables_per_mode(mode):
    got = layer_enables(mode)
    assert tuple(got) == LAYERS
    assert tuple(int(v) for v in got.values()) == EXPECTED_LAYERS[mode]
    assert Executive(initial_mode=mode).layer_enables() == got


def test_looping_control_activation_brings_angle_and_height_back():
    got = layer_enables(Mode.LOOPING, looping_state='CONTROL_ACTIVATION')
    assert got == {'angle': True, 'height': True, 'position': False, 'navigation': False,
                   'looping': True}
    assert layer_enables(Mode.LOOPING, looping_state='SPIN') == layer_enables(Mode.LOOPING)


def test_mode_label_and_duplicate_rows_rejected():
    assert mode_label(Mode.POSITION, 'XY') == 'POSITION/XY'
    assert mode_label(Mode.TRAJECTORY) == 'TRAJECTORY'
    with pytest.raises(ValueError):
        Executive(transitions=TRANSITIONS + (TRANSITIONS[0],))


def test_allowed_events():
    ex = Executive()
    assert set(ex.allowed_events()) == {Event.TAKEOFF, Event.FAILSAFE}
    assert Event.FLIP in ex.allowed_events(Mode.POSITION)
    assert Event.FLIP not in ex.allowed_events(Mode.FLY_BY_WIRE)
