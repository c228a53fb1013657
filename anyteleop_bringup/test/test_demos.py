"""Demo export: a bag with two episodes becomes robomimic HDF5 / LeRobot v3.0 datasets with the right
episodes, success flags and arrays on the header-stamp clock (not the receive time), one joint order
(by name) for state and action, no back-filled frames, and an error for a bag without an episode;
arm-hand -> floating-hand conversion keeps the hand's world pose. (The real learning libraries load
these exports in test/test_learning_export.py and test/test_demo_graph.py.)"""
import json
import subprocess
import sys

import h5py
import numpy as np
import pinocchio as pin
import pyarrow.parquet as pq
import pytest

from anyteleop_bringup import demos
from anyteleop_core.bag import BagWriter
from anyteleop_core.robots import composed_urdf_path, load_robot_config

JOINTS = ['j0', 'j1', 'j2']
COMMAND_ORDER = ['j2', 'j0', 'j1']       # the command lists its joints in another order than the state


def stamp(ts, t):
    Time = ts.types['builtin_interfaces/msg/Time']
    Header = ts.types['std_msgs/msg/Header']
    return Header(stamp=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id='')


def positions(t):
    return np.array([t, 2 * t, -t])


def make_bag(path, episodes=True, delay=None, command_from=0.0, hand_target=False):
    """10 s of joint states at 100 Hz (stamped t, received t + delay(t)); joint commands at 50 Hz from
    ``command_from`` (positions(t) + 10, joints in COMMAND_ORDER); with ``hand_target`` hand targets at 50 Hz
    for j2 and j1 (listed in that order; positions(t) + 20); episode 1 (1-4 s) succeeds, episode 2
    (5-9 s) does not (no task state at all without ``episodes``)."""
    delay = delay or (lambda t: 0.0)
    w = BagWriter(path, 'mcap')
    ts = w.typestore
    topics = [('/robot0/joint_states', 'sensor_msgs/msg/JointState'),
              ('/robot0/joint_command', 'trajectory_msgs/msg/JointTrajectory'),
              ('/scene/task_state', 'anyteleop_msgs/msg/TaskState')]
    for topic, typ in topics + ([('/robot0/hand_target', 'sensor_msgs/msg/JointState')] if hand_target else []):
        w.add_topic(topic, typ)
    JS = ts.types['sensor_msgs/msg/JointState']
    JT = ts.types['trajectory_msgs/msg/JointTrajectory']
    JTP = ts.types['trajectory_msgs/msg/JointTrajectoryPoint']
    Duration = ts.types['builtin_interfaces/msg/Duration']
    TS = ts.types['anyteleop_msgs/msg/TaskState']
    out = []
    for i in range(1000):
        t = i / 100
        m = JS(header=stamp(ts, t), name=JOINTS, position=positions(t),
               velocity=np.array([1.0, 2.0, -1.0]), effort=np.zeros(0))
        out.append((t + delay(t), '/robot0/joint_states', ts.serialize_cdr(m, JS.__msgtype__)))
        if i % 2 == 0 and t >= command_from:
            q = dict(zip(JOINTS, positions(t) + 10))
            pt = JTP(positions=np.array([q[n] for n in COMMAND_ORDER]), velocities=np.zeros(3),
                     accelerations=np.zeros(0), effort=np.zeros(0), time_from_start=Duration(sec=0, nanosec=0))
            c = JT(header=stamp(ts, t), joint_names=COMMAND_ORDER, points=[pt])
            out.append((t + delay(t), '/robot0/joint_command', ts.serialize_cdr(c, JT.__msgtype__)))
        if i % 2 == 0 and hand_target:
            h = JS(header=stamp(ts, t), name=['j2', 'j1'], position=positions(t)[[2, 1]] + 20,
                   velocity=np.zeros(0), effort=np.zeros(0))
            out.append((t + delay(t), '/robot0/hand_target', ts.serialize_cdr(h, JS.__msgtype__)))
    events = [(0.5, 0, 0, False), (1.0, 1, 1, False), (3.5, 1, 1, True), (4.0, 1, 2, True),
              (5.0, 2, 1, False), (9.0, 2, 3, False)]
    for t, ep, state, success in events if episodes else []:
        m = TS(header=stamp(ts, t), task='relocate', episode=ep, episode_state=state, success=success,
               progress=0.0, elapsed=0.0, detail='')
        out.append((t, '/scene/task_state', ts.serialize_cdr(m, TS.__msgtype__)))
    for t, topic, raw in sorted(out, key=lambda x: x[0]):
        w.write(topic, raw, int(t * 1e9))
    w.close()


def test_episodes_and_resampling(tmp_path):
    make_bag(tmp_path / 'bag')
    demo = demos.load_demo(tmp_path / 'bag')
    assert demo.task == 'relocate'
    assert [(round(s, 2), round(e, 2), ok) for s, e, ok, _ in demo.episodes] == [(1.0, 4.0, True), (5.0, 9.0, False)]
    fr = demos.episode_frames(demo, 1.0, 4.0, rate=30.0)
    assert len(fr) == 91 and fr.start == pytest.approx(1.0) and not fr.warnings
    # joint positions are interpolated on the stamps: the ramp exactly
    np.testing.assert_allclose(fr.arrays['joint_positions'][:, 0], fr.arrays['timestamps'] + 1.0, atol=1e-9)
    # the command is held: the last one at or before each frame (50 Hz: at most 0.02 s old)
    lag = fr.arrays['timestamps'] + 1.0 + 10 - fr.arrays['joint_command'][:, 0]
    assert np.all(lag >= -1e-9) and np.all(lag < 0.02 + 1e-9)


def test_a_frame_holds_the_sample_stamped_at_its_own_instant():
    """Targets set every 1/15 s on a clock summed from 1/240 s physics steps, stamps rounded to ns, resampled
    at 15 Hz from the first: every frame holds its own target, not the previous one (float rounding puts
    half the frame times a hair before their stamps)."""
    clock, stamps = 0.25, []
    for _ in range(200):
        stamps.append(round(clock * 1e9) / 1e9)
        for _ in range(16):
            clock += 1.0 / 240
    s = demos.Stream(np.array(stamps), np.arange(200.0)[:, None], kind=demos.HOLD)
    t = stamps[0] + np.arange(200) / 15.0
    np.testing.assert_array_equal(demos.resample(s, t)[:, 0], np.arange(200.0))
    # between two samples the earlier one is held
    np.testing.assert_array_equal(demos.resample(s, t[:-1] + 0.5 / 15)[:, 0], np.arange(199.0))


def test_the_clock_is_the_header_stamps_not_the_receive_time(tmp_path):
    """Messages received up to 0.3 s late (as on a loaded machine): the export follows their stamps."""
    rng = np.random.default_rng(3)
    delays = rng.uniform(0.0, 0.3, 2000)
    make_bag(tmp_path / 'bag', delay=lambda t: float(delays[int(round(t * 100))]))
    ex = demos.prepare_export([tmp_path / 'bag'], rate=30.0)
    for ep in ex.episodes:
        t = ep.frames.start + ep.frames.arrays['timestamps']
        np.testing.assert_allclose(ep.frames.arrays['joint_positions'], np.stack([positions(x) for x in t]),
                                   atol=1e-9)


def test_state_and_action_share_one_joint_order_by_name(tmp_path):
    make_bag(tmp_path / 'bag')
    ex = demos.prepare_export([tmp_path / 'bag'])
    assert ex.joint_names == JOINTS
    arr = ex.episodes[0].frames.arrays
    # action column k is joint JOINTS[k] (the command listed them as j2, j0, j1): command = state + 10
    np.testing.assert_allclose(arr['joint_command'] - arr['joint_positions'], 10.0, atol=0.021 * 2)
    assert np.all(np.sign(arr['joint_command'][:, 2] - 10) <= 0)          # j2 = -t: the third column


def test_hand_targets_are_in_the_joint_order_by_name(tmp_path):
    """Retargeting lists the hand's joints in its own order (the Allegro thumb after joint_3.0): the export
    puts the hand_target columns in the joint_states order and names them."""
    make_bag(tmp_path / 'bag', hand_target=True)
    ex = demos.prepare_export([tmp_path / 'bag'])
    assert ex.hand_target_names == ['j1', 'j2'] and demos.feature_names(ex, 'hand_target') == ['j1', 'j2']
    arr = ex.episodes[0].frames.arrays
    np.testing.assert_allclose(arr['hand_target'] - 20, arr['joint_positions'][:, 1:], atol=2 * 0.021)
    demos.export_robomimic(ex, tmp_path / 'demos.h5')
    with h5py.File(tmp_path / 'demos.h5') as f:
        assert json.loads(f['data'].attrs['feature_names'])['hand_target'] == ['j1', 'j2']


def test_no_back_fill_the_episode_starts_where_every_stream_has_data(tmp_path):
    """The first command comes 1 s after episode 1's start event: the episode is clipped to it with a
    warning; no frame holds a command from the future."""
    make_bag(tmp_path / 'bag', command_from=2.0)
    ex = demos.prepare_export([tmp_path / 'bag'])
    first = ex.episodes[0].frames
    assert first.requested_start == pytest.approx(1.0) and first.start == pytest.approx(2.0)
    assert any('episode 1: starts 1.000 s after its start event: joint_command' in w for w in ex.warnings)
    t = first.start + first.arrays['timestamps']
    assert np.all(first.arrays['joint_command'][:, 0] - 10 <= t + 1e-9)       # never a later command
    assert not ex.episodes[1].frames.warnings


def test_a_bag_without_an_episode_is_an_error_unless_whole_bag(tmp_path):
    make_bag(tmp_path / 'bag', episodes=False)
    with pytest.raises(demos.ExportError, match='no episode'):
        demos.prepare_export([tmp_path / 'bag'], robot='ur5_allegro')
    ex = demos.prepare_export([tmp_path / 'bag'], robot='ur5_allegro', whole_bag=True)
    assert len(ex.episodes) == 1 and not ex.episodes[0].frames.success
    assert any('no episode; the whole bag is exported' in w for w in ex.warnings)
    cli = [sys.executable, '-m', 'anyteleop_bringup.cli', 'export', str(tmp_path / 'bag'), '--robot', 'ur5_allegro',
           '--out', str(tmp_path / 'x.h5')]
    r = subprocess.run(cli, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'no episode' in r.stderr and '--whole-bag' in r.stderr
    assert not (tmp_path / 'x.h5').exists()
    r = subprocess.run(cli + ['--whole-bag'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and 'wrote 1 episode(s), 300 frames at 30 Hz (ur5_allegro' in r.stdout, r.stderr


def test_export_robomimic_layout(tmp_path):
    make_bag(tmp_path / 'bag')
    ex = demos.prepare_export([tmp_path / 'bag'], seed=7)
    assert ex.robot == 'ur5_allegro' and ex.scene == 'relocate'           # from the task's scene
    assert demos.export_robomimic(ex, tmp_path / 'demos.h5') == 2
    with h5py.File(tmp_path / 'demos.h5') as f:
        assert list(f) == ['data'] and sorted(f['data']) == ['demo_0', 'demo_1']
        env = json.loads(f['data'].attrs['env_args'])
        assert env['env_kwargs']['scene'] == 'relocate' and env['env_kwargs']['robot'] == 'ur5_allegro'
        assert env['env_kwargs']['seed'] == 7 and env['type'] == demos.ANYTELEOP_ENV_TYPE and env['env_name']
        assert json.loads(f['data'].attrs['joint_names']) == JOINTS
        g = f['data/demo_0']
        assert g.attrs['num_samples'] == 91 and f['data'].attrs['total'] == 91 + 121
        assert g.attrs['success'] and not f['data/demo_1'].attrs['success']
        assert g['obs/joint_positions'].shape == (91, 3) and g['obs/joint_velocities'].shape == (91, 3)
        assert g['next_obs/joint_positions'].shape == (91, 3) and g['actions'].shape == (91, 3)
        np.testing.assert_array_equal(g['next_obs/joint_positions'][:-1], g['obs/joint_positions'][1:])
        assert g['rewards'][-1] == 1 and g['rewards'][:-1].sum() == 0 and f['data/demo_1/rewards'][:].sum() == 0
        assert list(g['dones'][:]) == [0] * 90 + [1]


def test_export_lerobot_v30_layout_and_chunking(tmp_path):
    make_bag(tmp_path / 'bag')
    ex = demos.prepare_export([tmp_path / 'bag'])
    out = tmp_path / 'lerobot'
    # one episode per data file (tiny file size) and one file per chunk: episode 1 lands in chunk 1
    assert demos.export_lerobot(ex, out, chunks_size=1, data_files_size_in_mb=1e-4) == 2
    info = json.loads((out / 'meta' / 'info.json').read_text())
    assert info['codebase_version'] == 'v3.0' and info['fps'] == 30 and info['robot_type'] == 'ur5_allegro'
    assert info['total_episodes'] == 2 and info['total_frames'] == 212 and info['chunks_size'] == 1
    for key in ('observation.state', 'action', 'observation.velocity'):
        assert info['features'][key]['names'] == JOINTS
    assert info['anyteleop']['joint_names'] == JOINTS
    episodes = pq.read_table(out / 'meta' / 'episodes' / 'chunk-000' / 'file-000.parquet').to_pylist()
    assert [(e['data/chunk_index'], e['data/file_index']) for e in episodes] == [(0, 0), (1, 0)]
    assert [(e['dataset_from_index'], e['dataset_to_index']) for e in episodes] == [(0, 91), (91, 212)]
    assert [e['success'] for e in episodes] == [True, False]
    table = pq.read_table(out / 'data' / 'chunk-001' / 'file-000.parquet')
    assert table.num_rows == 121 and set(table.column('episode_index').to_pylist()) == {1}
    assert np.asarray(table.column('observation.state').to_pylist()).shape == (121, 3)
    stats = json.loads((out / 'meta' / 'stats.json').read_text())
    assert stats['observation.state']['count'] == [212] and len(stats['action']['q99']) == 3
    # the default sizes keep everything in one file
    demos.export_lerobot(ex, tmp_path / 'one')
    assert [p.name for p in (tmp_path / 'one' / 'data').rglob('*.parquet')] == ['file-000.parquet']


def test_export_lerobot_v21_layout(tmp_path):
    make_bag(tmp_path / 'bag')
    out = tmp_path / 'lr21'
    assert demos.export_lerobot(demos.prepare_export([tmp_path / 'bag']), out, chunks_size=1, codebase='v2.1') == 2
    info = json.loads((out / 'meta' / 'info.json').read_text())
    assert info['codebase_version'] == 'v2.1' and info['total_chunks'] == 2 and info['total_videos'] == 0
    assert info['data_path'] == 'data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet'
    assert pq.read_table(out / 'data' / 'chunk-001' / 'episode_000001.parquet').num_rows == 121
    stats = [json.loads(line) for line in (out / 'meta' / 'episodes_stats.jsonl').read_text().splitlines()]
    assert [s['episode_index'] for s in stats] == [0, 1] and stats[1]['stats']['observation.state']['count'] == [121]
    episodes = [json.loads(line) for line in (out / 'meta' / 'episodes.jsonl').read_text().splitlines()]
    assert [(e['length'], e['success']) for e in episodes] == [(91, True), (121, False)]
    assert json.loads((out / 'meta' / 'tasks.jsonl').read_text()) == {'task_index': 0, 'task': 'relocate'}


def test_lerobot_needs_an_integer_fps(tmp_path):
    make_bag(tmp_path / 'bag')
    with pytest.raises(demos.ExportError, match='integer fps'):
        demos.export_lerobot(demos.prepare_export([tmp_path / 'bag'], rate=12.5), tmp_path / 'lr')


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
