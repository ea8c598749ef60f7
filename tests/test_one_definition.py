"""One definition each (issue 9): the Table 2 tilt limit and gravity are written once.

The tilt limit (8 deg) stood in six places and g = 9.806 in four; a change in one would leave
the others behind silently. Every other module takes them from
quad_msgs_tools.core.limits.TILT_LIMIT_DEG and quad_plant.core.params.VehicleParams. (The
flight envelope: tests/unit/quad_msgs_tools/test_flight_envelope.py.)
"""
from pathlib import Path
import re

REPO = Path(__file__).resolve().parents[1]
SOURCES = sorted([*REPO.glob('quad_*/quad_*/**/*.py'), *REPO.glob('experiments/*.py'),
                  *REPO.glob('benchmarks/*.py')])


def _hits(pattern: str) -> list[str]:
    rx = re.compile(pattern)
    out = []
    for p in SOURCES:
        for i, line in enumerate(p.read_text().splitlines(), 1):
            code = line.split('#', 1)[0]
            if rx.search(code):
                out.append(f'{p.relative_to(REPO)}:{i}: {line.strip()}')
    return out


def test_gravity_is_written_once():
    assert [h.split(':')[0] for h in _hits(r'\b9\.806\b')] == \
        ['quad_plant/quad_plant/core/params.py'], _hits(r'\b9\.806\b')


def test_the_tilt_limit_is_written_once():
    # an 8 (deg) or its radians next to a tilt/angle-limit name, or an 8-degree conversion
    hits = _hits(r'(?i)(tilt|angle_limit|limit_deg)\w*\s*[:=]\s*(float\s*=\s*)?8(\.0)?\b'
                 r'|radians\(\s*8(\.0)?\s*\)|deg2rad\(\s*8(\.0)?\s*\)|(?i:tilt).*default=8(\.0)?\b')
    assert [h.split(':')[0] for h in hits] == ['quad_msgs_tools/quad_msgs_tools/core/limits.py'], \
        hits


def test_the_users_agree_with_the_definition():
    import math
    from quad_control.core.angle import ANGLE_LIMIT_RAD
    from quad_msgs_tools.bag import metrics
    from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
    from quad_navigation.core import lqt, sweep
    from quad_navigation.core.estimator import EstimatorConfig
    from quad_navigation.core.fly_by_wire import FlyByWireConfig
    from quad_plant.core.params import os4_params, VehicleParams
    assert ANGLE_LIMIT_RAD == math.radians(TILT_LIMIT_DEG) == FlyByWireConfig().tilt_limit_rad
    assert lqt.TILT_LIMIT_DEG == sweep.TILT_LIMIT_DEG == metrics.TILT_LIMIT_DEG == 8.0
    g = VehicleParams.gravity_m_s2
    assert g == os4_params().gravity_m_s2 == lqt.G_M_S2 == FlyByWireConfig().gravity_m_s2 \
        == EstimatorConfig().gravity_m_s2 == 9.806
