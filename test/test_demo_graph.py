"""The main job end to end: the `make demo` graph (synthetic operator -> detector -> fusion ->
retargeting -> motion -> pybullet -> web viewer, recorder, monitor) runs for a short time with
the real launcher; then its bag is checked, replayed onto another robot, and exported.

Asserted: detections flow; the robot in the sim moves with the operator's hand (its hand-root
trajectory correlates with the ground-truth wrist motion mapped into the robot base frame);
no joint command outside the position and velocity limits; the bag holds every recorded topic, and a
teleoperation trial's episode bag (written without the graph) the same topics, types, QoS and frames;
replay and export work on that bag; its exports load in lerobot and robomimic (their own venv,
scripts/setup_learning.sh), which deliver the bag's joint states at their own stamps and the command in
the same joint order; every node stops cleanly at the end. (The first run renders the synthetic
operator's frames: about 1-2 minutes.)"""
import os
import subprocess
import sys

import h5py
import numpy as np
import pinocchio as pin
import pyarrow.parquet as pq
import pytest
import yaml

from rosbags.rosbag2 import Reader

from anyteleop_bringup.learning.episode_bag import EpisodeBag
from anyteleop_core import process
from anyteleop_core.bag import read_bag
from anyteleop_bringup.replay import replay
from anyteleop_core.robots import composed_urdf_path, load_robot_config
from anyteleop_core.scenes import load_scene
from anyteleop_core.transforms import rpy_to_matrix
from anyteleop_fusion.fusion import FusedHand
from anyteleop_sim_bridge.simulation import Simulation
from learning_env import bag_reference, frame_stamps, learning_python, load

pytestmark = [pytest.mark.graph, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DURATION = 60         # s of teleoperation once the pipeline is up (the scripted motion's reach, grasp, lift...)


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('demo')
    bag = tmp / 'bag'
    summary = tmp / 'summary.json'
    cmd = [sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', os.path.join(ROOT, 'config/graphs/demo.yaml'),
           f'bag:={bag}', f'summary:={summary}', 'port:=0', f'duration:={DURATION}', '--duration', str(DURATION + 600)]
    proc = process.spawn(cmd, env=dict(os.environ, PYTHONUNBUFFERED='1'), cwd=ROOT)
    try:
        out, _ = proc.communicate(timeout=DURATION + 700)
    finally:
        process.stop(proc)
    (tmp / 'launch.log').write_text(out)
    return proc.returncode, out, bag, summary


def test_demo_runs_and_prints_status_and_summary(demo_run):
    code, out, bag, summary = demo_run
    assert code == 0, out[-5000:]
    assert 'web viewer: http://127.0.0.1:' in out
    assert 'status: ' in out and 'cam0_detector' in out
    assert 'pipeline up' in out and 'node monitor finished (exit code 0)' in out      # ended by its duration
    assert 'profile (per node' in out and 'detection' in out and 'motion' in out
    assert 'end-to-end latency /robot0/motion' in out
    assert summary.exists()
    assert f'bag {bag} finalised' in out
    # every node stops cleanly at the end (SIGINT from the launcher): no exception, no error exit
    assert 'during shutdown' not in out and 'Traceback' not in out and 'FATAL' not in out, out[-5000:]
    # the upstream nodes stop first; the simulator gets time to bring the robot to a stop, the recorder goes last
    assert 'upstream nodes stopped: giving sim 1 s to bring the robot to a stop' in out
    assert (out.index('giving sim 1 s') < out.index('[anyteleop] stopping sim')
            < out.index('[anyteleop] stopping recorder'))


def test_bag_holds_every_recorded_topic(demo_run):
    _code, out, bag, _ = demo_run
    graph = yaml.safe_load(open(os.path.join(ROOT, 'config/graphs/demo.yaml')))
    topics = graph['include'][-1]['args']['record_topics']
    msgs = read_bag(bag)
    for t in topics:
        assert len(msgs.get(t, [])) > 0, f'{t} missing from the bag'
    dets = [m for _, m in msgs['/operator0/cam0/hand_detection']]
    assert sum(d.state != 0 for d in dets) > 0.8 * len(dets)          # the hand is detected


def _connections(path):
    with Reader(path) as r:
        return {c.topic: (c.msgtype, c.digest, [(q.reliability, q.durability) for q in c.ext.offered_qos_profiles])
                for c in r.connections}


def test_a_trials_episode_bag_has_the_demo_graphs_topics_types_qos_and_frames(demo_run, tmp_path):
    """learning.episode_bag writes, without the graph, what the recorder writes from it: every topic of a trial's
    episode bag is in the demo graph's bag with the same type, definition hash, offered reliability / durability,
    header frame and (joint states) joint names."""
    _code, _out, bag, _ = demo_run
    sim = Simulation(load_scene('relocate'), seed=3)
    try:
        robot = next(iter(sim.robots))
        sr = sim.robots[robot]
        ep = EpisodeBag(tmp_path / 'episode', sim.task.name)
        ep.start(sim, robot)
        t = sim.time
        q = sr.state()[0]
        hand = [n for n, g in zip(sr.joint_names, sr.groups) if g == 'hand']
        ep.operator_hand(FusedHand(int(round(t * 1e9)), 1, 'cam0', 'right', np.full((21, 3), 0.01), np.eye(3),
                                   np.array([0.0, 0.1, 0.6]), 1, 0.9, 0, 1.0, 0.0))
        ep.targets(t, hand, np.zeros(len(hand)), np.eye(4))
        ep.command(t, sr.joint_names, q, np.zeros_like(q), np.zeros_like(q), 1 / 120)
        ep.close(t)
    finally:
        sim.close()
    episode, graph = _connections(tmp_path / 'episode'), _connections(bag)
    assert set(episode) == {t for t in graph if t in episode} and len(episode) == 7
    for topic, conn in episode.items():
        assert conn == graph[topic], topic
    ours, theirs = read_bag(tmp_path / 'episode'), read_bag(bag)
    for topic in episode:
        assert ours[topic][0][1].header.frame_id == theirs[topic][-1][1].header.frame_id, topic
    assert list(ours['/robot0/joint_states'][0][1].name) == list(theirs['/robot0/joint_states'][-1][1].name)


def hand_root_positions(q_rows, names):
    cfg = load_robot_config('ur5_allegro')
    model = pin.buildModelFromUrdf(str(composed_urdf_path(cfg)))
    data = model.createData()
    fid = model.getFrameId(cfg.ee_link)
    order = [model.names[i] for i in range(1, model.njoints)]
    idx = [names.index(n) for n in order]
    out = []
    for q in q_rows:
        pin.framesForwardKinematics(model, data, np.asarray(q)[idx])
        out.append(data.oMf[fid].translation.copy())
    return np.array(out)


def _stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = (a - a.mean(0)).ravel(), (b - b.mean(0)).ravel()
    return float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))


def test_robot_follows_the_operator_hand_within_limits(demo_run):
    """The chain, link by link: the fused operator wrist follows the true (rendered) wrist; the
    retargeted wrist target follows the fused wrist (relative mode: re-anchored, without a jump,
    whenever tracking resumes); the simulated robot's hand follows the wrist target."""
    from anyteleop_motion.generator import MotionGenerator
    _code, _out, bag, _ = demo_run
    msgs = read_bag(bag)
    # 1. operator: fused wrist position vs ground truth at the same capture stamps (camera frame)
    gt = {round(_stamp(m), 4): m for _, m in msgs['/operator0/cam0/ground_truth']}
    hands = [m for _, m in msgs['/operator0/operator_hand'] if m.state != 0 and round(_stamp(m), 4) in gt]
    assert len(hands) > 200
    p_fused = np.array([[h.wrist_pose.position.x, h.wrist_pose.position.y, h.wrist_pose.position.z] for h in hands])
    p_true = np.array([[gt[round(_stamp(h), 4)].wrist_pose_camera.position.x,
                        gt[round(_stamp(h), 4)].wrist_pose_camera.position.y,
                        gt[round(_stamp(h), 4)].wrist_pose_camera.position.z] for h in hands])
    assert _corr(p_fused, p_true) > 0.8
    err = np.linalg.norm(p_fused - p_true, axis=1)
    assert np.median(err) < 0.05, f'fused wrist {np.median(err) * 1e3:.0f} mm from the truth'
    # 2. retargeting: wrist-target motion = R_bo x fused operator motion between re-anchors
    rpy = yaml.safe_load(open(os.path.join(ROOT, 'config/nodes/retargeting_node.yaml')))[
        '/**']['ros__parameters']['operator_to_base_rpy']
    R_bo = rpy_to_matrix(*rpy)
    by_stamp = {round(_stamp(m), 4): m for _, m in msgs['/operator0/operator_hand']}
    # the recorder subscribes to each topic when it discovers it (like ros2 bag record), so the first
    # wrist targets of the bag may come from operator hands it was not yet subscribed to
    wt = [(ts, m) for ts, m in msgs['/robot0/wrist_target'] if round(_stamp(m), 4) in by_stamp]
    assert len(wt) > 0.9 * len(msgs['/robot0/wrist_target'])
    p_wt = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in wt])
    p_op = np.array([[by_stamp[round(_stamp(m), 4)].wrist_pose.position.x,
                      by_stamp[round(_stamp(m), 4)].wrist_pose.position.y,
                      by_stamp[round(_stamp(m), 4)].wrist_pose.position.z] for _, m in wt])
    tracking = np.array([by_stamp[round(_stamp(m), 4)].state == 1 for _, m in wt])[1:]
    d_wt, d_op = np.diff(p_wt, axis=0)[tracking], (np.diff(p_op, axis=0) @ R_bo.T)[tracking]
    inside = np.all((p_wt[1:][tracking] > 0.151) & (p_wt[1:][tracking] < 0.749), axis=1)   # not clamped
    np.testing.assert_allclose(d_wt[inside], d_op[inside], atol=2e-3)
    # 3. motion + sim: the robot's hand root follows the wrist target (base frame), with lag
    js = msgs['/robot0/joint_states']
    names = list(js[0][1].name)
    t_js = np.array([ts for ts, _ in js]) * 1e-9
    p_robot = hand_root_positions([m.position for _, m in js], names)
    t_wt = np.array([ts for ts, _ in wt]) * 1e-9
    t = np.arange(t_wt[0] + 2.0, min(t_js[-1], t_wt[-1]) - 1.0, 0.05)
    assert len(t) > 200
    target = np.stack([np.interp(t, t_wt, p_wt[:, i]) for i in range(3)], 1)
    best, best_err = -1.0, None
    for lag in np.arange(0.0, 1.0, 0.05):
        rr = np.stack([np.interp(t + lag, t_js, p_robot[:, i]) for i in range(3)], 1)
        c = _corr(target, rr)
        if c > best:
            best, best_err = c, np.median(np.linalg.norm(rr - target, axis=1))
    robot_travel = np.ptp(p_robot, axis=0).max()
    assert robot_travel > 0.05, f'the robot hand moved only {robot_travel:.3f} m'
    assert best > 0.6, f'robot hand trajectory correlates only {best:.2f} with the wrist target'
    assert best_err < 0.05, f'robot hand {best_err * 1e3:.0f} mm from the wrist target (median)'
    # every command inside the position limits and the velocity limits
    cmds = msgs['/robot0/joint_command']
    cnames = list(cmds[0][1].joint_names)
    gen = MotionGenerator('ur5_allegro')
    order = [cnames.index(n) for n in gen.joint_names]
    q = np.array([np.asarray(m.points[0].positions)[order] for _, m in cmds])
    v = np.array([np.asarray(m.points[0].velocities)[order] for _, m in cmds])
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
    assert np.all(q >= gen.robot.lower - 1e-9) and np.all(q <= gen.robot.upper + 1e-9)
    assert np.all(np.abs(v) <= gen.robot.v_max + 1e-6)


def test_replay_and_export_of_the_demo_bag(demo_run, tmp_path):
    _code, _out, bag, _ = demo_run
    st = replay(bag, tmp_path / 'xarm7', 'xarm7_allegro', progress=False)
    assert st.accepted > 100
    out = read_bag(tmp_path / 'xarm7')
    assert len(out['/robot0/joint_command']) == st.cycles
    export = [sys.executable, '-m', 'anyteleop_bringup.cli', 'export', str(bag)]
    # the demo starts no episode: an error unless the whole bag is asked for
    r = subprocess.run(export + ['--out', str(tmp_path / 'demo.h5')], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and 'no episode' in r.stderr, r.stderr
    r = subprocess.run(export + ['--whole-bag', '--out', str(tmp_path / 'demo.h5')], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / 'demo.h5') as f:
        ep = f['data/demo_0']
        assert ep['obs/joint_positions'].shape[1] == 22 and ep['obs/operator_keypoints'].shape[1] == 63
        assert ep['actions'].shape[1] == 22 and ep.attrs['task'] == 'relocate'
    r = subprocess.run(export + ['--whole-bag', '--format', 'lerobot', '--out', str(tmp_path / 'lerobot')],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / 'lerobot' / 'meta' / 'info.json').exists()


def test_exports_of_the_demo_bag_load_in_lerobot_and_robomimic(demo_run, tmp_path):
    """The bag's exports (CLI, --whole-bag) load and batch in lerobot and robomimic; the joint positions they
    deliver are the bag's /robot0/joint_states at their own stamps (linear between the two around each frame)
    within 0.01 rad on every frame, and the action is the last joint command, in the same joint order."""
    _code, _out, bag, _ = demo_run
    python = learning_python()
    export = [sys.executable, '-m', 'anyteleop_bringup.cli', 'export', str(bag), '--whole-bag', '--out']
    for fmt, out in (('lerobot', tmp_path / 'lerobot'), ('hdf5', tmp_path / 'demo.h5')):
        r = subprocess.run(export + [str(out), '--format', fmt], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    lr, lr_got = load(python, 'lerobot', tmp_path / 'lerobot', tmp_path)
    rm, rm_got = load(python, 'robomimic', tmp_path / 'demo.h5', tmp_path)
    msgs = read_bag(bag)
    (episode,) = pq.read_table(tmp_path / 'lerobot' / 'meta' / 'episodes').to_pylist()
    stamps = frame_stamps(episode['start_stamp'], lr_got['timestamp'], lr['fps'])
    ref = bag_reference(msgs, stamps)
    assert lr['robot_type'] == 'ur5_allegro' and lr['episodes'] == 1 and lr['frames'] > 1000
    assert lr['names']['observation.state'] == lr['names']['action'] == ref['names']
    assert rm['demos'] == 1 and rm['samples'] == lr['frames'] and rm['env_meta']['env_kwargs']['robot'] == 'ur5_allegro'
    assert ref['covered']           # no frame outside the joint states or before the first command
    dev_lr = np.abs(lr_got['state'] - ref['state']).max()
    dev_rm = np.abs(rm_got['state'] - ref['state']).max()
    print(f'max |exported - joint_states at the stamps|: lerobot {dev_lr:.2e} rad, robomimic {dev_rm:.2e} rad '
          f'over {len(stamps)} frames; on the receive-time clock it would be '
          f'{np.abs(ref["state_by_receive_time"] - ref["state"]).max():.3f} rad')
    assert dev_lr < 0.01 and dev_rm < 0.01
    # action: the last command at or before each frame's stamp, its joints by name in the state's order
    np.testing.assert_allclose(lr_got['action'], ref['action'], atol=1e-5)
    np.testing.assert_allclose(rm_got['action'], ref['action'], atol=1e-9)
