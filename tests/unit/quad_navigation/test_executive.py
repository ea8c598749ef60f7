"""Executive transition table (STYLE habit 8: nominal walk, failsafe from every mode, every
invalid (mode, event) pair refused with the mode kept) and the layer enables per mode."""

import itertools

import pytest

from quad_navigation.core.executive import (
    LAYERS, TRANSITIONS, Event, Executive, Mode, layer_enables, mode_label)

#: A context in which every guard passes.
OK_CTX = dict(state_fresh=True, hovering=True, plan_ready=True, altitude_m=5.0,
              safe_altitude_m=3.0)

M, E = Mode, Event
#: The automaton of MODEL_SPEC 6.8-6.9 and docs/executive.md ("Operator inputs", "Failsafe"),
#: written out here independently of the table under test: (mode, event) -> target mode.
#: Every pair not listed must be refused with the mode kept.
SPEC_AUTOMATON = {
    (M.LANDED, E.TAKEOFF): M.TAKE_OFF,
    (M.TAKE_OFF, E.TAKEOFF_DONE): M.POSITION,
    (M.TAKE_OFF, E.LAND): M.LANDING,
    (M.POSITION, E.GOAL): M.POSITION,
    (M.POSITION, E.JOY_ACTIVE): M.FLY_BY_WIRE,
    (M.POSITION, E.SET_FLY_BY_WIRE): M.FLY_BY_WIRE,
    (M.POSITION, E.SET_POSITION): M.POSITION,
    (M.POSITION, E.MISSION_EXECUTE): M.TRAJECTORY,
    (M.POSITION, E.FLIP): M.LOOPING,
    (M.POSITION, E.LAND): M.LANDING,
    (M.FLY_BY_WIRE, E.GOAL): M.POSITION,
    (M.FLY_BY_WIRE, E.JOY_ACTIVE): M.FLY_BY_WIRE,
    (M.FLY_BY_WIRE, E.SET_POSITION): M.POSITION,
    (M.FLY_BY_WIRE, E.LAND): M.LANDING,
    (M.TRAJECTORY, E.GOAL): M.POSITION,             # a goal cancels the mission
    (M.TRAJECTORY, E.JOY_ACTIVE): M.FLY_BY_WIRE,    # pilot override
    (M.TRAJECTORY, E.SET_FLY_BY_WIRE): M.FLY_BY_WIRE,
    (M.TRAJECTORY, E.SET_POSITION): M.POSITION,
    (M.TRAJECTORY, E.MISSION_DONE): M.POSITION,
    (M.TRAJECTORY, E.LAND): M.LANDING,
    (M.LOOPING, E.LOOP_DONE): M.POSITION,
    (M.LOOPING, E.LOOP_ABORTED): M.POSITION,
    (M.LANDING, E.LANDED): M.LANDED,
    (M.FAILSAFE, E.LANDED): M.LANDED,
    # FAILSAFE from every mode; stale state in every mode but LANDED
    **{(m, E.FAILSAFE): M.FAILSAFE for m in Mode},
    **{(m, E.STALE_STATE): M.FAILSAFE for m in Mode if m is not M.LANDED},
}
#: The guarded rows (spec: take-off needs a fresh state; a mission needs a plan and a hover; a
#: flip needs a hover at the safe altitude). Every other allowed pair is never refused.
SPEC_GUARDED = {(M.LANDED, E.TAKEOFF), (M.POSITION, E.MISSION_EXECUTE), (M.POSITION, E.FLIP)}
VALID = set(SPEC_AUTOMATON)
INVALID = sorted(set(itertools.product(Mode, Event)) - VALID,
                 key=lambda me: (me[0].value, me[1].value))


def automaton_of(table):
    """(source, event) -> target of a transition table (the table's own view)."""
    return {(row.source, row.event): row.target for row in table}


def test_table_is_the_spec_automaton():
    got = automaton_of(TRANSITIONS)
    extra = {k: v for k, v in got.items() if k not in SPEC_AUTOMATON}
    missing = {k: v for k, v in SPEC_AUTOMATON.items() if k not in got}
    wrong = {k: (got[k], v) for k, v in SPEC_AUTOMATON.items() if k in got and got[k] is not v}
    assert not extra and not missing and not wrong, (extra, missing, wrong)
    assert len(TRANSITIONS) == len(SPEC_AUTOMATON)      # no duplicate rows either


@pytest.mark.parametrize('key', sorted(SPEC_AUTOMATON, key=lambda me: (me[0].value, me[1].value)),
                         ids=lambda me: f'{me[0].value}-{me[1].value}')
def test_guarded_rows_are_the_spec_ones(key):
    # with no context at all, a guarded row refuses (it needs its context) and an unguarded one
    # passes; with OK_CTX every allowed pair is accepted and lands on the spec's target
    mode, event = key
    bare = Executive(initial_mode=mode).process(event)
    assert bare.accepted is (key not in SPEC_GUARDED), (key, bare.reason)
    ok = Executive(initial_mode=mode).process(event, **OK_CTX)
    assert ok.accepted and ok.target is SPEC_AUTOMATON[key], ok


def test_an_extra_unguarded_row_is_caught():
    # the fault this file once let through: an unguarded TRAJECTORY + FLIP -> LOOPING row
    import dataclasses
    flip = next(r for r in TRANSITIONS if (r.source, r.event) == (Mode.POSITION, Event.FLIP))
    bad = TRANSITIONS + (dataclasses.replace(flip, name='flip_from_mission',
                                             source=Mode.TRAJECTORY,
                                             guard=lambda ctx: (True, '')),)
    assert automaton_of(bad) != SPEC_AUTOMATON
    assert (Mode.TRAJECTORY, Event.FLIP) in INVALID
    # and the invalid-pair check below would refuse it on that table
    res = Executive(initial_mode=Mode.TRAJECTORY, transitions=bad).process(Event.FLIP, **OK_CTX)
    assert res.accepted      # i.e. test_invalid_pair_refused_and_mode_kept fails on `bad`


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
    assert len(VALID) == 39 and len(INVALID) == 81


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
