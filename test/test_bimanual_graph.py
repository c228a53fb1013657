"""Bimanual teleoperation end to end: config/graphs/bimanual.yaml with the real launcher.

One synthetic operator shows both hands to one camera, each hand with its own scripted motion
(bimanual_right closes 3-5.5 s into its 12 s loop, bimanual_left 6.5-9 s); the detector
(hands: both) -> one fusion per hand (handedness right / left) -> retargeting + motion per
robot -> pybullet with robot_right (Allegro right) and robot_left (Allegro left) side by side
-> the web viewer; the recorder's bag is checked afterwards.

Asserted: both hands are detected in most frames, each with its own handedness and on its own
side of the image; each fusion publishes only its hand (the other hand's detections ignored and
counted, none rejected as out of order); each robot's fingers follow its own hand (finger closure
correlates with that hand's ground-truth closure, not with the other hand's: nothing crosses
over); the viewer shows both robots (joint states arriving, their links in the meshcat scene) and
both hands (skeletons in the scene). (The first run
renders the synthetic operator's frames: about 30-60 s.)"""
import json
import os
import sys
import threading
import time
import urllib.request
from collections import Counter

import numpy as np
import pytest

from anyteleop_core import process
from anyteleop_core.bag import read_bag
from anyteleop_core.interfaces import STATE_LOST

pytestmark = [pytest.mark.graph, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DURATION = 36          # s once the pipeline is up: three 12 s loops of the scripted motions
ROBOTS = {'right': 'robot_right', 'left': 'robot_left'}
#: Allegro flexion joints of the index, middle and ring fingers (the same names in the right and left hand)
FLEXION = [f'joint_{i}.0' for i in (1, 2, 3, 5, 6, 7, 9, 10, 11)]
TIPS = [8, 12, 16, 20]


def _stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


@pytest.fixture(scope='module')
def bimanual_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('bimanual')
    bag = tmp / 'bag'
    cmd = [sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', os.path.join(ROOT, 'config/graphs/bimanual.yaml'),
           f'bag:={bag}', f'summary:={tmp / "summary.json"}', 'port:=0', f'duration:={DURATION}',
           '--duration', str(DURATION + 400)]
    proc = process.spawn(cmd, env=dict(os.environ, PYTHONUNBUFFERED='1'), cwd=ROOT)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    status = None
    try:
        deadline = time.monotonic() + DURATION + 400
        while proc.poll() is None and time.monotonic() < deadline:
            # the viewer's status once it shows both robots moving and both hands (it loads the robots' meshes
            # first, niced: tens of seconds on a loaded machine), else the last one seen during the run
            url = next((ln.split('web viewer at ')[1].split()[0] for ln in list(lines) if 'web viewer at http' in ln),
                       None)
            if url and not (status and status['complete']):
                try:
                    status = _viewer_status(url)
                except OSError:         # the graph is stopping
                    pass
            time.sleep(1.0)
        proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        process.stop(proc)
        reader.join(timeout=10)
    out = ''.join(lines)
    (tmp / 'launch.log').write_text(out)
    (tmp / 'viewer_status.json').write_text(json.dumps(status, indent=1))
    return proc.returncode, out, read_bag(bag), status


def _viewer_status(url: str) -> dict:
    with urllib.request.urlopen(url + 'api/status', timeout=10) as r:
        status = json.loads(r.read())
    with urllib.request.urlopen(url + 'api/scene', timeout=10) as r:
        status['scene_paths'] = json.loads(r.read())['paths']
    robots = {r['robot']: r for r in status['robots']}
    ops = {o['operator']: o for o in status['operators']}
    status['complete'] = (all(r in robots and robots[r]['joint_states_hz'] > 2 for r in ROBOTS.values())
                          and all(ops.get(f'operator0/{s}', {}).get('hand_rate_hz', 0) > 0 for s in ROBOTS))
    return status


def test_the_graph_runs_and_stops_cleanly(bimanual_run):
    code, out, _msgs, _status = bimanual_run
    assert code == 0, out[-5000:]
    assert 'pipeline up' in out and 'node monitor finished (exit code 0)' in out, out[-5000:]
    assert 'Traceback' not in out and 'FATAL' not in out and 'during shutdown' not in out, out[-5000:]
    for robot in ROBOTS.values():
        assert f'end-to-end latency /{robot}/motion' in out


def test_both_hands_are_detected_and_tracked_separately(bimanual_run):
    _code, _out, msgs, _status = bimanual_run
    dets = [m for _, m in msgs['/operator0/cam0/hand_detection']]
    by_frame: dict[float, list] = {}
    for d in dets:
        by_frame.setdefault(_stamp(d), []).append(d)
    assert len(by_frame) > 30
    # one detection per hand per frame, with the frame's stamp (but the first frame: the recorder may have
    # subscribed between its two messages)
    frames = [by_frame[t] for t in sorted(by_frame)[1:]]
    assert all(sorted(d.handedness for d in f) == ['left', 'right'] for f in frames), \
        Counter(tuple(sorted(d.handedness for d in f)) for f in frames)
    for side in ('right', 'left'):
        tracked = [d for d in dets if d.handedness == side and d.state != STATE_LOST]
        assert len(tracked) > 0.8 * len(by_frame), f'{side}: {len(tracked)} of {len(by_frame)} frames'
    # each where its hand is: the right hand on the image's left (the camera faces the operator), apart
    both = [f for f in frames if all(d.state != STATE_LOST for d in f)]
    gap = [next(d for d in f if d.handedness == 'left').wrist_pose.position.x
           - next(d for d in f if d.handedness == 'right').wrist_pose.position.x for f in both]
    assert np.percentile(gap, 5) > 0.15, np.percentile(gap, [5, 50])    # the hands stand 0.3 m apart


def test_each_fusion_publishes_only_its_own_hand(bimanual_run):
    _code, _out, msgs, _status = bimanual_run
    x = {}
    for side in ('right', 'left'):
        hands = [m for _, m in msgs[f'/operator0/{side}/operator_hand']]
        tracked = [m for m in hands if m.state != STATE_LOST]
        assert len(tracked) > 20
        assert {m.handedness for m in tracked} == {side}
        assert {m.operator_id for m in hands} == {'operator0'}
        x[side] = np.median([m.wrist_pose.position.x for m in tracked])
    assert x['left'] - x['right'] > 0.2
    # the other hand's detections are ignored and counted; none reaches the gate (no out_of_order). The only
    # rejection allowed is a detection the loaded machine delivered more than max_stamp_age_s (1 s) after
    # its capture (stamp_in_past: a stall of the detector), on at most 5 % of the frames
    last = {}
    for _, arr in msgs['/diagnostics']:
        for st in arr.status:
            if st.name.startswith('/operator0/fusion_'):
                last[st.name] = {kv.key: kv.value for kv in st.values}
    assert set(last) == {'/operator0/fusion_right', '/operator0/fusion_left'}, sorted(last)
    for values in last.values():
        assert int(values['other_hand_ignored']) > 20, values
        rejected = {k: int(v) for k, v in values.items() if k.startswith('rejected.') and int(v) > 0}
        assert set(rejected) <= {'rejected.stamp_in_past'}, values
        assert rejected.get('rejected.stamp_in_past', 0) <= 0.05 * int(values['other_hand_ignored']), values


def _closure_series(msgs):
    """Per hand the ground-truth closure (minus the mean fingertip distance to the wrist, m) and per robot
    the mean flexion of its index, middle and ring fingers (rad), each as (t, value) rows."""
    truth = {'right': [], 'left': []}
    for _, m in msgs['/operator0/cam0/ground_truth']:
        kp = np.asarray(m.keypoints_wrist).reshape(21, 3)
        truth[m.handedness].append((_stamp(m), -float(np.mean(np.linalg.norm(kp[TIPS], axis=1)))))
    robot = {}
    for side, name in ROBOTS.items():
        rows = []
        for _, m in msgs[f'/{name}/joint_states']:
            pos = dict(zip(m.name, m.position))
            rows.append((_stamp(m), float(np.mean([pos[j] for j in FLEXION]))))
        robot[side] = np.array(rows)
    return {k: np.array(v) for k, v in truth.items()}, robot


def _correlation(truth: np.ndarray, robot: np.ndarray, lag: float) -> float:
    t0, t1 = max(truth[0, 0], robot[0, 0]) + 2.0, min(truth[-1, 0], robot[-1, 0])
    ts = np.arange(t0, t1, 0.05)
    a, b = np.interp(ts - lag, truth[:, 0], truth[:, 1]), np.interp(ts, robot[:, 0], robot[:, 1])
    return float(np.corrcoef(a, b)[0, 1])


def test_each_robot_follows_its_own_hand_and_nothing_crosses_over(bimanual_run):
    """The hands close at different times (3.5 s apart): a robot's finger closure correlates with its own hand's
    at the pipeline's delay (searched over 0-3 s: 1-1.6 s on a loaded machine, the detector at 3-6 Hz with two
    hands and the retargeting's low-pass filter), and at that same delay not with the other hand's."""
    _code, _out, msgs, _status = bimanual_run
    truth, robot = _closure_series(msgs)
    lags = np.arange(0.0, 3.05, 0.1)
    for side, other in (('right', 'left'), ('left', 'right')):
        own = [_correlation(truth[side], robot[side], lag) for lag in lags]
        lag = lags[int(np.argmax(own))]
        cross = _correlation(truth[other], robot[side], lag)
        assert max(own) > 0.5, (side, max(own), lag, cross)
        assert cross < 0.2 and max(own) - cross > 0.5, (side, max(own), lag, cross)
        # the fingers really moved (closed and opened), by more than a third of a radian on average
        assert np.ptp(robot[side][:, 1]) > 0.35, (side, np.ptp(robot[side][:, 1]))


def test_the_viewer_shows_both_robots_and_both_hands(bimanual_run):
    _code, out, _msgs, status = bimanual_run
    assert status is not None, out[-3000:]
    robots = {r['robot']: r for r in status['robots']}
    assert set(ROBOTS.values()) <= set(robots), robots
    assert robots['robot_right']['config'] == 'ur5_allegro' and robots['robot_left']['config'] == 'ur5_allegro_left'
    assert all(robots[r]['joint_states_hz'] > 2 and not robots[r]['stale'] for r in ROBOTS.values()), robots
    ops = {o['operator']: o for o in status['operators']}
    for side in ('right', 'left'):
        op = ops[f'operator0/{side}']
        assert op['handedness'] == side and op['hand_rate_hz'] > 0, op
    # the meshcat scene the browsers get holds both robots' links and both hands' skeletons
    paths = status['scene_paths']            # {'objects': [...], 'transforms': [...], 'properties': [...]}
    for prefix in ('/meshcat/robots/robot_right/', '/meshcat/robots/robot_left/',
                   '/meshcat/operators/operator0/right/hand/', '/meshcat/operators/operator0/left/hand/'):
        for kind in ('objects', 'transforms'):          # geometry, and posed (links by joint states, skeletons)
            assert sum(p.startswith(prefix) for p in paths[kind]) > 10, (prefix, kind, paths[kind][:40])
