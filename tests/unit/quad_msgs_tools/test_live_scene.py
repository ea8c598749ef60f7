"""The live view's scene (core.live_scene) and its Foxglove conversion, without DDS.

The conversion is checked by decoding the SDK's protobuf bytes with the schema the SDK itself
advertises (what the Foxglove app does).
"""
import math
import socket

import numpy as np
import pytest

from quad_msgs_tools.core import live_scene as S
from quad_plant.core.params import hummingbird_params, os4_params


@pytest.fixture
def model():
    return S.VehicleModel.from_params(os4_params())


def test_model_is_the_plants_geometry(model):
    a = 0.232 / math.sqrt(2.0)   # OS4 D = 0.232 m, X configuration (MODEL_SPEC 1)
    # paper numbering: 1 front-left, 2 front-right, 3 rear-right, 4 rear-left (body FLU)
    np.testing.assert_allclose(model.hubs_b_m[:, :2], [[a, a], [a, -a], [-a, -a], [-a, a]],
                               atol=1e-12)
    assert model.arm_length_m == pytest.approx(0.232)
    assert model.rotor_radius_m == 0.15 and model.u_max_v == 12.0
    plus = S.VehicleModel.from_params(hummingbird_params('+'))
    np.testing.assert_allclose(plus.hubs_b_m[0, :2], [0.17, 0.0], atol=1e-12)  # 1 = front


def test_vehicle_entity_has_four_rotors_at_the_hubs(model):
    e = S.vehicle_entity(model, 5_000_000_000, 'base_link', voltages_v=[0.0, 6.0, 12.0, 13.0],
                         label='POSITION:XY')
    assert e['frame_id'] == 'base_link' and e['frame_locked'] and e['id'] == 'vehicle'
    assert len(e['cylinders']) == 4
    for hub, cyl in zip(model.hubs_b_m, e['cylinders']):
        np.testing.assert_allclose(cyl['pose']['position'][:2], hub[:2], atol=1e-12)
        assert cyl['size'][:2] == (0.3, 0.3)   # disc diameter 2 R
    colors = [c['color'] for c in e['cylinders']]
    assert colors[0] == (0.0, 0.0, 1.0, 1.0)     # 0 V: blue, saturated -> opaque
    assert colors[1][1] == pytest.approx(1.0) and colors[1][3] == 0.7   # half: green
    assert colors[2] == (1.0, 0.0, 0.0, 1.0)     # U_max: red, saturated
    assert colors[3] == colors[2]                 # beyond U_max: clamped, still saturated
    # two arms, each joining opposite hubs (1-3, 2-4): centred, 2 D long, along a diagonal
    arms = e['cubes'][1:]
    assert len(arms) == 2
    for arm in arms:
        assert arm['size'][0] == pytest.approx(2 * 0.232)
        np.testing.assert_allclose(arm['pose']['position'], (0.0, 0.0, 0.0), atol=1e-12)
    yaws = sorted(2 * math.atan2(a['pose']['orientation'][2], a['pose']['orientation'][3])
                  for a in arms)
    np.testing.assert_allclose(yaws, [-math.pi / 4, math.pi / 4], atol=1e-12)
    texts = [t['text'] for t in e['texts']]
    assert texts == ['1', '2', '3', '4', 'POSITION:XY']
    # the nose arrow points forward (+x of base_link: identity orientation)
    assert e['arrows'][0]['pose']['orientation'] == S.IDENTITY_XYZW
    grey = S.vehicle_entity(model, 0, 'base_link')
    assert all(c['color'] == S.ROTOR_IDLE for c in grey['cylinders'])


@pytest.mark.parametrize('d', [(1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -2), (0.3, -2, 0.5),
                               (-1, 1e-9, 0)])
def test_arrow_orientation_points_x_along_the_vector(d):
    q = S.quat_x_to(d)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    q_wxyz = (q[3], q[0], q[1], q[2])
    got = S.rotate_wxyz(q_wxyz, (1.0, 0.0, 0.0))
    np.testing.assert_allclose(got, np.asarray(d, float) / np.linalg.norm(d), atol=1e-9)


def test_rotate_and_frame_transform_order():
    q_yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))   # [w, x, y, z]
    np.testing.assert_allclose(S.rotate_wxyz(q_yaw90, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0),
                               atol=1e-12)
    tf = S.frame_transform(7, 'world', 'base_link', (1.0, 2.0, 3.0), q_yaw90)
    assert tf['rotation'] == (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))
    assert tf['translation'] == (1.0, 2.0, 3.0) and tf['child_frame_id'] == 'base_link'


def test_wind_and_velocity_arrows():
    e = S.wind_entity((3.0, 4.0, 0.0), (1.0, 1.0, 2.0), 0, 'world')
    (arrow,) = e['arrows']
    assert arrow['shaft_length'] + arrow['head_length'] == pytest.approx(
        5.0 * S.WIND_ARROW_M_PER_M_S)
    q = arrow['pose']['orientation']
    np.testing.assert_allclose(S.rotate_wxyz((q[3], q[0], q[1], q[2]), (1, 0, 0)),
                               (0.6, 0.8, 0.0), atol=1e-12)
    assert e['texts'][0]['text'] == 'wind 5.0 m/s'
    assert S.wind_entity((0.0, 0.0, 0.0), (0, 0, 1), 0, 'world')['arrows'] == []
    # below 5 cm/s the velocity arrow goes away (a hover shows no flickering arrow)
    assert S.velocity_entity((0.01, 0.0, 0.0), (0, 0, 1), 0, 'world')['arrows'] == []
    assert len(S.velocity_entity((1.0, 0.0, 0.0), (0, 0, 1), 0, 'world')['arrows']) == 1


def test_reference_entity_links_vehicle_and_reference():
    e = S.reference_entity((1.0, 0.5, 1.5), math.pi / 2, (0.0, 0.0, 1.0), 3, 'world')
    assert e['spheres'][0]['pose']['position'] == (1.0, 0.5, 1.5)
    np.testing.assert_allclose(e['lines'][0]['points'], [[0, 0, 1], [1, 0.5, 1.5]])
    assert e['lines'][0]['type'] == 'line_list'
    assert 'lines' in S.reference_entity((1, 0, 1), 0.0, None, 3, 'world')


def test_trail_thins_ages_caps_and_restarts():
    tr = S.Trail(length_s=2.0, min_spacing_m=0.1, max_gap_s=0.5, max_points=100)
    assert tr.add(0.0, (0, 0, 1))
    assert not tr.add(0.01, (0.05, 0, 1))          # too close, too soon
    assert tr.add(0.02, (0.15, 0, 1))              # far enough
    assert not tr.add(0.3, (0.15, 0, 1))
    assert tr.add(0.6, (0.15, 0, 1))               # hovering: kept after max_gap_s
    assert not tr.add(0.7, (math.nan, 0, 1))
    for k in range(40):
        tr.add(1.0 + 0.1 * k, (0.2 * k, 0, 1))
    t = tr.times()
    assert t[-1] == pytest.approx(4.9) and t[0] >= 4.9 - 2.0 - 1e-9   # aged out
    assert np.all(np.diff(t) > 0)
    tr.add(0.5, (0, 0, 1))                         # time ran back (replay again): new trail
    assert len(tr) == 1
    capped = S.Trail(length_s=100.0, min_spacing_m=0.0, max_points=10)
    for k in range(50):
        capped.add(float(k), (k, 0, 0))
    assert len(capped) == 10 and capped.points()[0, 0] == 40.0


def test_trail_pieces_join_up_and_follow_the_ageing():
    tr = S.Trail(length_s=1000.0, min_spacing_m=0.0, max_points=25)
    assert tr.chunks(10) == []
    tr.add(0.0, (0, 0, 0))
    ((k, pts),) = tr.chunks(10)
    assert k == 0 and pts.shape == (1, 3)
    for i in range(1, 23):
        tr.add(float(i), (i, 0, 0))
    pieces = tr.chunks(10)                     # 23 samples: pieces 0..9|10, 10..20, 20..22
    assert [k for k, _ in pieces] == [0, 1, 2]
    assert [p[:, 0].tolist() for _, p in pieces] == [list(range(0, 11)), list(range(10, 21)),
                                                     [20, 21, 22]]
    assert [k for k, _ in tr.chunks(10, last=2)] == [1, 2]
    for i in range(23, 41):                    # 41 samples, only the newest 25 kept (16..40)
        tr.add(float(i), (i, 0, 0))
    pieces = tr.chunks(10)
    assert [k for k, _ in pieces] == [1, 2, 3]          # piece 3 = samples 30..40
    assert pieces[0][1][0, 0] == 16 and pieces[-1][1][-1, 0] == 40
    joined = np.concatenate([pieces[0][1]] + [p[1:] for _, p in pieces[1:]])
    np.testing.assert_array_equal(joined, tr.points())
    tr.add(20.5, (0, 0, 0))                    # time ran back: the pieces start again at 0
    assert [k for k, _ in tr.chunks(10)] == [0]


def test_rate_limiter_holds_the_rate():
    lim = S.RateLimiter(25.0)
    passed = sum(lim.ready(k * 0.001) for k in range(1000))   # 1 s polled every ms
    assert passed == 25
    assert lim.ready(5.0) and not lim.ready(5.001)             # after a gap: no burst


def _decoder(schema, name):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    fds = descriptor_pb2.FileDescriptorSet.FromString(bytes(schema.data))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def test_foxglove_conversion_round_trips(model):
    from foxglove.messages import FrameTransforms, SceneUpdate
    from quad_msgs_tools.live import foxglove_out as F
    trail = S.line_entity('trail', np.array([[0, 0, 1], [0.5, 0, 1.2], [1, 0.5, 1.5]]),
                          2_500_000_000, 'world', S.TRAIL_BLUE)
    upd = F.scene_update([S.vehicle_entity(model, 2_500_000_000, 'base_link',
                                           [5.0, 5.0, 5.0, 5.0], 'HOVER'), trail],
                         deleted_ids=['wind'], t_ns=2_500_000_000)
    msg = _decoder(SceneUpdate.get_schema(), 'foxglove.SceneUpdate').FromString(upd.encode())
    veh, tr = msg.entities
    assert veh.id == 'vehicle' and veh.frame_id == 'base_link' and veh.frame_locked
    assert veh.timestamp.seconds == 2 and veh.timestamp.nanos == 500_000_000
    assert len(veh.cylinders) == 4 and veh.cylinders[0].size.x == pytest.approx(0.3)
    assert veh.cylinders[1].pose.position.y == pytest.approx(-0.232 / math.sqrt(2))
    assert [t.text for t in veh.texts][-1] == 'HOVER'
    assert [(p.x, p.y, p.z) for p in tr.lines[0].points] == [(0, 0, 1), (0.5, 0, 1.2),
                                                              (1, 0.5, 1.5)]
    assert msg.deletions[0].id == 'wind'
    tfs = F.frame_transforms([S.frame_transform(1, 'world', 'base_link', (1, 2, 3),
                                                (1.0, 0.0, 0.0, 0.0))])
    tf = _decoder(FrameTransforms.get_schema(), 'foxglove.FrameTransforms').FromString(
        tfs.encode()).transforms[0]
    assert (tf.translation.x, tf.translation.z, tf.rotation.w) == (1, 3, 1)
    assert tf.parent_frame_id == 'world' and tf.child_frame_id == 'base_link'


def test_ros_schemas_and_header_stamps():
    from quad_msgs_tools.bag.record import jazzy_typestore
    from quad_msgs_tools.live import cdr as C
    from quad_msgs_tools.live import foxglove_out as F
    schema = F.ros2msg_schema('nav_msgs/msg/Odometry')
    text = bytes(schema.data).decode()
    assert schema.encoding == 'ros2msg' and text.startswith('std_msgs/Header header')
    assert 'MSG: geometry_msgs/PoseWithCovariance' in text
    assert F.has_header('nav_msgs/msg/Odometry') and not F.has_header('std_msgs/msg/String')
    with pytest.raises(KeyError):
        F.ros2msg_schema('my_msgs/msg/Unknown')
    ts = jazzy_typestore()
    Time = ts.types['builtin_interfaces/msg/Time']
    Header = ts.types['std_msgs/msg/Header']
    stamped = ts.types['geometry_msgs/msg/Vector3Stamped'](
        header=Header(stamp=Time(sec=12, nanosec=345), frame_id='world'),
        vector=ts.types['geometry_msgs/msg/Vector3'](x=1.0, y=2.0, z=3.0))
    cdr = ts.serialize_cdr(stamped, 'geometry_msgs/msg/Vector3Stamped')
    assert C.header_stamp_ns(bytes(cdr)) == 12_000_000_345
    assert C.header_stamp_ns(b'\x00\x01') == 0
    # odometry position straight from the bytes, whatever the frame id lengths
    for frame in ('', 'w', 'world', 'a_much_longer_frame'):
        odom = ts.types['nav_msgs/msg/Odometry'](
            header=Header(stamp=Time(sec=3, nanosec=7), frame_id=frame), child_frame_id=frame,
            pose=ts.types['geometry_msgs/msg/PoseWithCovariance'](
                pose=ts.types['geometry_msgs/msg/Pose'](
                    position=ts.types['geometry_msgs/msg/Point'](x=1.5, y=-2.25, z=3.0),
                    orientation=ts.types['geometry_msgs/msg/Quaternion'](
                        x=0.1, y=-0.2, z=0.3, w=0.9274)),
                covariance=np.zeros(36)),
            twist=ts.types['geometry_msgs/msg/TwistWithCovariance'](
                twist=ts.types['geometry_msgs/msg/Twist'](
                    linear=ts.types['geometry_msgs/msg/Vector3'](x=0.5, y=-1.0, z=2.0),
                    angular=ts.types['geometry_msgs/msg/Vector3'](x=0, y=0, z=0)),
                covariance=np.zeros(36)))
        data = bytes(ts.serialize_cdr(odom, 'nav_msgs/msg/Odometry'))
        assert C.odometry_stamp_position(data) == (3_000_000_007, 1.5, -2.25, 3.0), frame
        be = bytes(ts.serialize_cdr(odom, 'nav_msgs/msg/Odometry', little_endian=False))
        assert C.odometry_stamp_position(be) == (3_000_000_007, 1.5, -2.25, 3.0), frame
        for d in (data, be):
            assert C.odometry_pose_twist(d) == (3_000_000_007, (1.5, -2.25, 3.0),
                                                (0.1, -0.2, 0.3, 0.9274), (0.5, -1.0, 2.0))
    with pytest.raises(ValueError):
        C.odometry_stamp_position(data[:30])
    with pytest.raises(ValueError):
        C.odometry_pose_twist(data[:200])


def test_server_refuses_bad_address_and_busy_port():
    from quad_msgs_tools.live import foxglove_out as F
    for bad in ('foo.example', '256.1.1.1', ''):
        with pytest.raises(F.ServeError) as err:
            F.start_server(bad, 0)
        assert err.value.parameter == 'host' and 'not an IP address' in str(err.value)
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(F.ServeError) as err:
            F.start_server('127.0.0.1', port)
        assert err.value.parameter == 'port' and 'in use' in str(err.value)
    srv = F.start_server('localhost', 0)
    try:
        assert srv.port > 0
    finally:
        srv.stop()
    assert F.is_loopback('127.0.0.1') and F.is_loopback('::1') and not F.is_loopback('0.0.0.0')
