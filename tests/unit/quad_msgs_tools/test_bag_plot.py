"""quad-bag plot as a reader sees it: titles name the run, mode names never overlap."""
import itertools

import pytest

from quad_msgs_tools.bag import plot
from quad_msgs_tools.bag.load import load_flight
from quad_msgs_tools.bag.synth import SyntheticBag

S = 1_000_000_000
# the executive's walk of the default mission, sub-states a fraction of a second apart
MODES = [(0.0, 'LANDED'), (1.0, 'TAKE_OFF'), (4.0, 'POSITION:HEIGHT'), (6.0, 'POSITION:XY'),
         (7.0, 'POSITION:YAW'), (7.4, 'POSITION:DONE'), (7.6, 'POSITION:HOLD'),
         (20.0, 'TRAJECTORY'), (40.0, 'LOOPING:ARMING'), (40.2, 'LOOPING:LIFT_OFF'),
         (40.4, 'LOOPING:SPIN'), (40.6, 'LOOPING:RECOVERY'), (41.0, 'POSITION:HOLD'),
         (44.0, 'LANDING'), (50.0, 'LANDED')]


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp('p') / 'default_mission_20260101_120000' / 'bag'
    bag.parent.mkdir()
    with SyntheticBag(bag) as b:
        for t, m in MODES:
            b.string('mode', int(t * S), m)
        for k in range(0, 561):
            t = k * 100_000_000
            b.odom(t, (0.0, 0.0, 1.0))
            b.pose('position_ref', t, (0.0, 0.0, 1.0))
            b.joints('motor_cmd', t, [5.2] * 4)
    return bag


def test_titles_name_the_run_not_the_bag_folder(run_bag, tmp_path, monkeypatch):
    assert plot.run_name(run_bag) == 'default_mission_20260101_120000'
    assert plot.run_name(tmp_path / 'flight') == 'flight'      # a bag named for itself
    titles = []
    monkeypatch.setattr(plot.plt, 'close',
                        lambda fig: titles.extend(a.get_title() for a in fig.axes))
    flight = load_flight(run_bag)
    plot.plot_states(flight, tmp_path / 'states.png')   # (the 3D figure: the same run_name)
    plot.plot_controls(flight, tmp_path / 'controls.png')
    titles = [t for t in titles if t]
    assert titles == ['position and yaw: default_mission_20260101_120000',
                      'control signals: default_mission_20260101_120000']


def test_mode_names_fit_their_segment_and_never_overlap(run_bag):
    flight = load_flight(run_bag)
    fig, band, _axes = plot._axes_with_mode_band(flight, 4, (9, 9))
    fig.tight_layout()
    plot._mode_band(band, flight)
    renderer = fig.canvas.get_renderer()
    texts = band.texts
    names = [t.get_text() for t in texts]
    # the long segments are named in full; the flip's 0.2 s sub-states are too short to name
    for name in ('POSITION', 'TRAJECTORY', 'LANDING', 'HOLD'):
        assert name in names, names
    assert not {'ARMING', 'LIFT_OFF', 'SPIN'} & set(names), names
    boxes = [t.get_window_extent(renderer) for t in texts]
    for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2):
        assert not a.overlaps(b), (names[i], names[j])
    # each name lies inside its own segment: the top-level mode's (upper row) or the sub-state's
    raw = [(a, b) for _v, a, b in plot.segments(flight, plot.MODE)]
    tops = [[MODES[0][1].split(':')[0], 0.0, 0.0]]
    for value, a, b in plot.segments(flight, plot.MODE):
        if value.split(':')[0] == tops[-1][0]:
            tops[-1][2] = b
        else:
            tops.append([value.split(':')[0], a, b])
    to_px = band.transData.transform
    for t, box in zip(texts, boxes):
        x, y = t.get_position()
        spans = [(a, b) for _n, a, b in tops] if y > 0.5 else raw
        a, b = next((a, b) for a, b in spans if a <= x <= b)
        assert to_px((a, 0))[0] <= box.x0 and box.x1 <= to_px((b, 0))[0], t.get_text()
    plot.plt.close(fig)
