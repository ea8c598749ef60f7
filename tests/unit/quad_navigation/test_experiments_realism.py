"""The experiments' worlds (issue 11, item 5): a flight made inside ``in_world(...)`` flies on the
sensors and the estimator (and in the world's wind), one made outside flies the paper's world,
and a cached flight of one world is never served in another."""
import numpy as np

from experiments import common, e4_flip as e4
from experiments.common import in_world, LIGHT_TURBULENCE, SENSORS_CALM, world_kwargs


def test_the_paper_world_is_the_default():
    assert world_kwargs() == {}


def test_a_world_gives_each_flight_a_fresh_filter_and_its_wind():
    with in_world(LIGHT_TURBULENCE):
        a, b = world_kwargs(), world_kwargs()
        assert a['estimator'] is not b['estimator']          # a filter per flight
        assert a['wind'].turbulence == 'light' and a['wind'].seed == LIGHT_TURBULENCE.seed
        assert a['sensors'].seed == LIGHT_TURBULENCE.seed
    with in_world(SENSORS_CALM):
        assert world_kwargs()['wind'] is None                # calm air: no wind model
    assert world_kwargs() == {}


def test_flights_fly_in_the_world_they_were_made_in_and_caches_do_not_cross():
    clean = e4.fly(t_end_s=3.0, desc='clean')
    assert clean.runner.estimator is None
    e4.flights.cache_clear()
    with in_world(SENSORS_CALM):
        m = e4.fly(t_end_s=3.0, desc='on the estimator')
        assert m.runner.estimator is not None
        log = m.runner.log()
        # the layers fly on the estimate, which follows the truth closely in calm air
        err = np.linalg.norm(log.nav_state[:, 0:3] - log.position_m, axis=1)
        assert 0.0 < err.max() < 0.01
        assert not np.array_equal(log.nav_state[:, 0:3], log.position_m)
    # a world change empties the experiments' flight caches on the way in and out
    calls = []
    fake = common.functools.lru_cache(maxsize=None)(lambda: calls.append(1) or len(calls))
    e4._fake_flights = fake
    try:
        assert fake() == 1 and fake() == 1
        with in_world(SENSORS_CALM):
            assert fake() == 2
            with in_world(SENSORS_CALM):                     # the same world: kept
                assert fake() == 2
        assert fake() == 3
    finally:
        del e4._fake_flights


def _flip_on_the_estimator(**estimator_overrides):
    import dataclasses
    from quad_navigation.core.estimator import StateEstimator

    class _World(type(SENSORS_CALM)):
        def runner_kwargs(self):
            kw = super().runner_kwargs()
            cfg = dataclasses.replace(kw['estimator'].config, **estimator_overrides)
            kw['estimator'] = StateEstimator(cfg)
            return kw
    with in_world(_World('calm air, sensors, estimator (test)', seed=1)):
        m = e4.fly(t_end_s=20.0, desc='flip on the estimator')
    return m, set(m.runner.log().estimator_health), m.runner.estimator.counters


def test_the_flip_on_the_estimator_keeps_its_fixes_and_recovers():
    # E4's flip on the default sensors, seed 1 (750 deg/s in the spin). The rate-dependent
    # attitude noise (EstimatorConfig.rate_error_time_s) keeps every motion-capture fix inside
    # the gate; without it 20+ fixes in a row failed it, the health latched DIVERGED and the
    # executive landed the vehicle after a flip it had flown well
    m, health, counters = _flip_on_the_estimator()
    assert health == {'OK'} and counters['position_rejected'] <= 3, (health, counters)
    met = e4.loop_metrics(m.runner.log(), m.log(), e4.T_FLIP_S, (0.0, 0.0, 5.0))
    assert abs(met['loop_deg'] - 360.0) <= 20.0 and met['z_min'] >= 2.5
    assert met['recovery_s'] <= 15.0
    assert not [e for e in m.events if e[2] == 'LAND']
    _, health_off, counters_off = _flip_on_the_estimator(rate_error_time_s=0.0)
    assert 'DIVERGED' in health_off and counters_off['position_rejected'] >= 20
