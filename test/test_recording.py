"""Recording demos: two real node processes started by the launcher exchange JointState and the
custom HandDetection over DDS; the recorder's rosbag2 is read back by independent readers
(rosbags' AnyReader and mcap + mcap-ros2-support) and holds exactly what was published."""
import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml
from anyteleop_msgs.msg import HandDetection
from sensor_msgs.msg import JointState

from anyteleop_core import process
from anyteleop_core.bag import read_bag
from anyteleop_bringup.sequence_publisher import (JOINTS, expected_detection_keypoints,
                                                  expected_joint_state_positions)
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for

pytestmark = pytest.mark.graph
N_JS, N_DET = 300, 90     # 3 s at 100 Hz and 30 Hz


def check_joint_states(msgs, n):
    assert len(msgs) == n
    for seq, m in enumerate(msgs):
        assert m.header.frame_id == str(seq)
        assert list(m.name) == JOINTS
        np.testing.assert_array_equal(np.asarray(m.position), expected_joint_state_positions(seq))


def check_detections(msgs, n):
    assert len(msgs) == n
    for seq, d in enumerate(msgs):
        assert d.camera_id == 'cam0' and d.handedness == 'right'
        assert d.state == HandDetection.STATE_TRACKING
        np.testing.assert_array_equal(np.asarray(d.keypoints_wrist), expected_detection_keypoints(seq))
        assert list(d.shape_descriptor) == [float(seq)]
        assert d.wrist_pose.position.z == pytest.approx(0.5 + seq * 1e-3, abs=0)


def read_with_mcap(path: Path) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    (mcap_file,) = path.glob('*.mcap')
    out: dict[str, list] = {}
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append(decoded)
    return out


@contextlib.contextmanager
def recorder_and_publisher(bag: Path, storage: str = 'mcap'):
    """A recorder of both sequences and a sequence publisher that waits for it and one probe."""
    with NodeProcess('anyteleop_bringup', 'recorder', ros_args=[
            '-p', f'output:={bag}', '-p', f'storage:={storage}',
            '-p', 'topics:=[/joint_states,/cam0/hand_detection]']) as rec, \
         NodeProcess('anyteleop_bringup', 'sequence_publisher', ros_args=[
            '-p', 'joint_states_count:=100000', '-p', 'detections_count:=100000',
            '-p', 'wait_for_subscribers:=2']) as pub:
        yield rec, pub


def launch(graph: Path) -> int:
    proc = process.spawn([sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', str(graph), '--duration', '60'],
                         env=dict(os.environ, PYTHONUNBUFFERED='1'))
    out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 0, out
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_launcher_graph_records_every_message(tmp_path, storage):
    bag = tmp_path / 'bag'
    graph = tmp_path / 'graph.yaml'
    graph.write_text(yaml.safe_dump({'nodes': [
        {'name': 'pub', 'package': 'anyteleop_bringup', 'executable': 'sequence_publisher',
         'parameters': {'joint_states_count': N_JS, 'detections_count': N_DET, 'wait_for_subscribers': 1},
         'shutdown_on_exit': True},
        {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
         'parameters': {'output': str(bag), 'storage': storage,
                        'topics': ['/joint_states', '/cam0/hand_detection']}},
    ]}))
    out = launch(graph)
    assert 'finalised (/' in out
    assert (bag / 'metadata.yaml').exists()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == storage
    assert meta['message_count'] == N_JS + N_DET

    msgs = read_bag(bag)
    check_joint_states([m for _, m in msgs['/joint_states']], N_JS)
    check_detections([m for _, m in msgs['/cam0/hand_detection']], N_DET)
    if storage == 'mcap':
        dec = read_with_mcap(bag)   # decodes HandDetection from the schema stored in the file
        check_joint_states(dec['/joint_states'], N_JS)
        check_detections(dec['/cam0/hand_detection'], N_DET)


def test_sigterm_mid_stream_keeps_everything_published_before_the_stop(tmp_path):
    bag = tmp_path / 'bag'
    probe = TopicProbe('rec_probe')
    raw: list[bytes] = []
    lock = threading.Lock()

    def on_raw(data):
        with lock:
            raw.append(bytes(data))
    probe.node.create_subscription(HandDetection, '/cam0/hand_detection', on_raw, 1000, raw=True)
    probe.subscribe('/joint_states', JointState)
    try:
        with recorder_and_publisher(bag) as (rec, pub):
            wait_for(lambda: probe.count('/joint_states') >= 150, 30, 'publishing', rec, pub)
            rec.signal(signal.SIGTERM)
            seen_js = probe.count('/joint_states')
            with lock:
                seen_det = len(raw)
            assert rec.wait(timeout=20) == 0, rec.output()
            pub.stop()
    finally:
        probe.close()
    msgs = read_bag(bag)
    js = [m for _, m in msgs['/joint_states']]
    det_raw = [m for _, m in read_bag(bag, deserialize=False)['/cam0/hand_detection']]
    # a contiguous prefix of the sequence, at least as long as what was seen before the stop
    assert len(js) >= seen_js and len(det_raw) >= seen_det
    check_joint_states(js, len(js))
    check_detections([m for _, m in msgs['/cam0/hand_detection']], len(det_raw))
    # the stored bytes are exactly the wire bytes another subscriber received
    with lock:
        n = min(len(raw), len(det_raw))
        assert n >= seen_det
        assert det_raw[:n] == raw[:n]


def recover(bag: Path) -> str:
    r = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'bag', 'recover', str(bag)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_of_the_recorder_loses_at_most_the_last_flush_and_recover_makes_a_whole_bag(tmp_path, storage):
    """A SIGKILLed recorder leaves no metadata.yaml; ``anyteleop bag recover`` makes a bag both readers open
    holding a contiguous prefix of what was published, at most ~1 s short of what another subscriber saw."""
    bag = tmp_path / 'bag'
    probe = TopicProbe('kill_probe')
    probe.subscribe('/joint_states', JointState)
    probe.subscribe('/cam0/hand_detection', HandDetection)
    try:
        with recorder_and_publisher(bag, storage) as (rec, pub):
            wait_for(lambda: probe.count('/joint_states') >= 250, 30, 'publishing', rec, pub)
            rec.signal(signal.SIGKILL)
            seen_js = probe.count('/joint_states')
            seen_det = probe.count('/cam0/hand_detection')
            assert rec.wait(timeout=10) == -signal.SIGKILL
            pub.stop()
    finally:
        probe.close()
    assert not (bag / 'metadata.yaml').exists()          # what a SIGKILL leaves
    out = recover(bag)
    assert f'recovered {bag}' in out and (tmp_path / 'bag.damaged').is_dir()
    msgs = read_bag(bag)
    js = [m for _, m in msgs['/joint_states']]
    det = [m for _, m in msgs['/cam0/hand_detection']]
    check_joint_states(js, len(js))                         # a contiguous prefix from the first message
    check_detections(det, len(det))
    assert seen_js - len(js) <= 100 and seen_det - len(det) <= 30, (seen_js, len(js), seen_det, len(det))
    stamps = [t for t, _ in msgs['/joint_states']]
    assert (stamps[-1] - stamps[0]) * 1e-9 >= (seen_js - 1) / 100 - 1.0
    if storage == 'mcap':
        dec = read_with_mcap(bag)
        check_joint_states(dec['/joint_states'], len(js))
        check_detections(dec['/cam0/hand_detection'], len(det))
    again = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'bag', 'recover', str(bag)],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and 'nothing to recover' in again.stderr


def test_sigkill_of_the_launcher_leaves_a_finalised_bag(tmp_path):
    """The recorder gets SIGTERM when its launcher dies and finalises the bag (not a 0-byte mcap)."""
    bag = tmp_path / 'bag'
    graph = tmp_path / 'graph.yaml'
    graph.write_text(yaml.safe_dump({'nodes': [
        {'name': 'pub', 'package': 'anyteleop_bringup', 'executable': 'sequence_publisher',
         'parameters': {'joint_states_count': 100000, 'detections_count': 100000, 'wait_for_subscribers': 1}},
        {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
         'parameters': {'output': str(bag), 'topics': ['/joint_states', '/cam0/hand_detection']}},
    ]}))
    la = process.spawn([sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', str(graph)],
                       env=dict(os.environ, PYTHONUNBUFFERED='1'))
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(line.rstrip() for line in la.stdout), daemon=True)
    reader.start()
    wait_for(lambda: any('publishing' in x for x in lines), 30, 'the publisher up')
    time.sleep(1.5)
    children = [c.pid for c in psutil.Process(la.pid).children(recursive=True)]
    la.kill()
    la.wait(timeout=10)
    wait_for(lambda: not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE
                             for p in children), 20, 'the nodes to end with the launcher')
    assert (bag / 'metadata.yaml').exists(), '\n'.join(lines)
    (mcap_file,) = bag.glob('*.mcap')
    assert mcap_file.stat().st_size > 0
    js = [m for _, m in read_bag(bag)['/joint_states']]
    assert len(js) >= 100
    check_joint_states(js, len(js))
    check_joint_states(read_with_mcap(bag)['/joint_states'], len(js))
