"""report_throttled: a few bad messages are each reported, a flood of one kind is folded and
counted, distinct kinds do not hide each other (no DDS: a stand-in node records the arrays)."""
from types import SimpleNamespace

from quad_msgs_tools import diagnostics
from quad_msgs_tools.diagnostics import DiagnosticsReporter, ERROR, message_kind


class _Node:
    def __init__(self):
        self.sent = []
        self.pub = SimpleNamespace(publish=self.sent.append)

    def get_fully_qualified_name(self):
        return '/quad/test_node'

    def create_publisher(self, *_args, **_kw):
        return self.pub

    def get_clock(self):
        return SimpleNamespace(now=lambda: SimpleNamespace(to_msg=lambda: None))


def _reporter(monkeypatch, t):
    monkeypatch.setattr(diagnostics.time, 'monotonic', lambda: t[0])
    node = _Node()
    return node, DiagnosticsReporter(node)


def _messages(node):
    return [(s.message, {kv.key: kv.value for kv in s.values}) for a in node.sent
            for s in a.status]


def test_message_kind_strips_values():
    assert message_kind('voltages [50.0, 1.0] outside [-0.5, 15] V') == 'voltages '
    assert message_kind('z=50 outside the envelope') == message_kind('z=9.5 outside the envelope')
    assert message_kind('pose has a NaN position') != message_kind('z=5 outside the envelope')


def test_burst_then_folded_then_counted(monkeypatch):
    t = [100.0]
    node, rep = _reporter(monkeypatch, t)
    for k in range(500):                       # a 1 kHz flood of one kind for 0.5 s
        t[0] = 100.0 + k * 0.001
        rep.report_throttled(ERROR, f'odom refused: x={k} outside', name='odom')
    msgs = _messages(node)
    assert len(msgs) == 5                       # the burst
    t[0] = 100.6                                # the next window: reports again, with the count
    rep.report_throttled(ERROR, 'odom refused: x=1 outside', name='odom')
    msgs = _messages(node)
    assert len(msgs) == 6 and msgs[-1][1]['suppressed'] == '495'


def test_distinct_kinds_are_each_reported(monkeypatch):
    t = [5.0]
    node, rep = _reporter(monkeypatch, t)
    for _ in range(50):
        rep.report_throttled(ERROR, 'motor_cmd refused: has a NaN voltage', name='motor_cmd')
    rep.report_throttled(ERROR, 'motor_cmd refused: names [a, b] unknown', name='motor_cmd')
    rep.report_throttled(ERROR, 'motor_cmd refused: 3 entries, expected 4', name='motor_cmd')
    texts = [m for m, _ in _messages(node)]
    assert texts.count('motor_cmd refused: has a NaN voltage') == 5
    assert any('unknown' in m for m in texts) and any('expected 4' in m for m in texts)
