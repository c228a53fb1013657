"""Demo export: a bag with two episodes becomes HDF5 / LeRobot datasets with the right
episodes, success flags, resampled arrays; arm-hand -> floating-hand conversion keeps the
hand's world pose."""
import json

import h5py
import numpy as np
import pinocchio as pin
import pyarrow.parquet as pq
import pytest

from anyteleop_bringup import demos
from anyteleop_core.bag import BagWriter
from anyteleop_core.robots import composed_urdf_path, load_robot_config

JOINTS = ['j0', 'j1', 'j2']


def stamp(ts, t):
    Time = ts.types['builtin_interfaces/msg/Time']
    Header = ts.types['std_msgs/msg/Header']
    return Header(stamp=Time(sec=int(t), nanosec=int((t % 1) * 1e9)), frame_id='')


def make_bag(path):
    """10 s of joint states at 100 Hz; episode 1 (1-4 s) succeeds, episode 2 (5-9 s) does not."""
    w = BagWriter(path, 'mcap')
    ts = w.typestore
    for topic, typ in (('/robot0/joint_states', 'sensor_msgs/msg/JointState'),
                       ('/scene/task_state', 'anyteleop_msgs/msg/TaskState')):
        w.add_topic(topic, typ)
    JS = ts.types['sensor_msgs/msg/JointState']
    TS = ts.types['anyteleop_msgs/msg/TaskState']
    for i in range(1000):
        t = i / 100
        m = JS(header=stamp(ts, t), name=JOINTS, position=np.array([t, 2 * t, -t]),
               velocity=np.array([1.0, 2.0, -1.0]), effort=np.zeros(0))
        w.write('/robot0/joint_states', ts.serialize_cdr(m, JS.__msgtype__), int(t * 1e9))
    events = [(0.5, 0, 0, False), (1.0, 1, 1, False), (3.5, 1, 1, True), (4.0, 1, 2, True),
              (5.0, 2, 1, False), (9.0, 2, 3, False)]
    for t, ep, state, success in events:
        m = TS(header=stamp(ts, t), task='relocate', episode=ep, episode_state=state, success=success,
               progress=0.0, elapsed=0.0, detail='')
        w.write('/scene/task_state', ts.serialize_cdr(m, TS.__msgtype__), int(t * 1e9))
    w.close()


def test_episodes_and_resampling(tmp_path):
    make_bag(tmp_path / 'bag')
    demo = demos.load_demo(tmp_path / 'bag')
    assert demo.task == 'relocate'
    assert [(round(s, 2), round(e, 2), ok) for s, e, ok, _ in demo.episodes] == [(1.0, 4.0, True), (5.0, 9.0, False)]
    arr = demos.episode_arrays(demo, 1.0, 4.0, rate=30.0)
    assert len(arr['timestamps']) == 90
    # zero-order hold of a 100 Hz ramp: within one sample of the true value
    np.testing.assert_allclose(arr['joint_positions'][:, 0], arr['timestamps'] + 1.0, atol=0.0101)


def test_export_hdf5_and_lerobot(tmp_path):
    make_bag(tmp_path / 'bag')
    n = demos.export_hdf5([tmp_path / 'bag'], tmp_path / 'demos.h5', progress=False)
    assert n == 2
    with h5py.File(tmp_path / 'demos.h5') as f:
        assert sorted(f) == ['episode_0000', 'episode_0001']
        g = f['episode_0000']
        assert g.attrs['success'] and not f['episode_0001'].attrs['success']
        assert json.loads(g.attrs['joint_positions_names']) == JOINTS
        assert g['joint_positions'].shape == (90, 3) and g['joint_velocities'].shape == (90, 3)
    out = tmp_path / 'lerobot'
    assert demos.export_lerobot([tmp_path / 'bag'], out, progress=False) == 2
    info = json.loads((out / 'meta' / 'info.json').read_text())
    assert info['total_episodes'] == 2 and info['fps'] == 30.0
    assert info['features']['observation.state']['names'] == JOINTS
    table = pq.read_table(out / 'data' / 'chunk-000' / 'episode_000001.parquet')
    assert table.num_rows == 120 and set(table.column('episode_index').to_pylist()) == {1}
    assert np.asarray(table.column('observation.state').to_pylist()).shape == (120, 3)
    episodes = [json.loads(line) for line in (out / 'meta' / 'episodes.jsonl').read_text().splitlines()]
    assert [e['success'] for e in episodes] == [True, False]


def test_floating_hand_conversion_keeps_the_hand_pose(tmp_path):
    cfg = load_robot_config('ur5_allegro')
    model = pin.buildModelFromUrdf(str(composed_urdf_path(cfg, cache_dir=tmp_path)))
    data = model.createData()
    fid = model.getFrameId(cfg.hand.root_link)
    names = [model.names[i] for i in range(1, model.njoints)]
    hand_names = names[6:]

    def fk(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].homogeneous

    traj = np.array([pin.randomConfiguration(model) * 0.3 + 0.01 * i for i in range(50)])
    out, out_names = demos.to_floating_hand(traj, names, fk, hand_names)
    assert out_names[:6] == ['float_x', 'float_y', 'float_z', 'float_roll', 'float_pitch', 'float_yaw']
    from anyteleop_core.transforms import rpy_to_matrix
    for q, row in zip(traj[::7], out[::7]):
        T = fk(q)
        np.testing.assert_allclose(row[:3], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(rpy_to_matrix(*row[3:6]), T[:3, :3], atol=1e-9)
        np.testing.assert_allclose(row[6:], q[6:], atol=0)


@pytest.mark.parametrize('rpy', [(0.1, 0.2, 0.3), (-2.0, 1.2, 3.0), (0.5, np.pi / 2, 0.1)])
def test_matrix_to_rpy_inverts_rpy_to_matrix(rpy):
    from anyteleop_core.transforms import rpy_to_matrix
    R = rpy_to_matrix(*rpy)
    np.testing.assert_allclose(rpy_to_matrix(*demos.matrix_to_rpy(R)), R, atol=1e-9)
