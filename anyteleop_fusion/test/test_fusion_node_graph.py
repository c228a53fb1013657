"""fusion_node as a real process in a real DDS graph, fed by two camera streams of detections.

The camera streams are published by this test process (a publisher node of its
own, from the synthetic ground-truth rig), stamped with the wall clock as a
camera driver would; the fusion node runs as its own process; its output and
/diagnostics are read back over DDS.
"""
import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from anyteleop_ros.node_common import parse_diagnostic_values, stamp_to_ns
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
from anyteleop_core.transforms import quat_to_matrix, rotation_angle_deg
from anyteleop_fusion.calibration import load_calibration
from anyteleop_fusion.observation import (CALIBRATION_DONE, CALIBRATION_IN_PROGRESS, CALIBRATION_LOADED,
                                          CALIBRATION_NOT_NEEDED, STATE_LOST, Observation)
from anyteleop_fusion.synthetic_streams import Degradation, SyntheticRig, standard_cameras, to_detection_msg
from anyteleop_msgs.msg import HandDetection, OperatorHand

pytestmark = pytest.mark.graph
NS = '/operator0'
OUT = f'{NS}/operator_hand'


def to_msg(obs: Observation, stamp_ns: int) -> HandDetection:
    return to_detection_msg(obs, stamp_ns, frame_id=f'operator0/{obs.camera}_optical_frame')


class CameraStreams:
    """Publishes the rig's cameras at 30 Hz from a thread, stamps = wall clock at 'capture'."""

    def __init__(self, probe: TopicProbe, rig: SyntheticRig, cameras=None):
        self.rig = rig
        self.cameras = cameras or [c.name for c in rig.cameras]
        self.pubs = {c: probe.publisher(f'{NS}/{c}/hand_detection', HandDetection) for c in self.cameras}
        self.node = probe.node
        self.muted: set[str] = set()
        self.frame = 0
        self.sent: list[tuple[str, int, HandDetection]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self._thread.start()
        return self

    def _run(self):
        period = 1 / 30
        t_next = time.monotonic()
        while not self._stop.is_set():
            fr = self.rig.frame(self.frame)
            now = self.node.get_clock().now().nanoseconds
            for k, c in enumerate(self.cameras):
                if c in self.muted:
                    continue
                msg = to_msg(fr.observations[c], now + k * 4_000_000)
                self.pubs[c].publish(msg)
                self.sent.append((c, self.frame, msg))
            self.frame += 1
            t_next += period
            self._stop.wait(max(0.0, t_next - time.monotonic()))     # pacing at the camera rate

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)


def fusion(cameras, *params, name='fusion_node'):
    ros_args = ['-r', f'__ns:={NS}', '-r', f'__node:={name}', '--params-file', 'config/nodes/fusion_node.yaml',
                '-p', f'cameras:=[{", ".join(cameras)}]', *sum((['-p', p] for p in params), [])]
    return NodeProcess('anyteleop_fusion', 'fusion_node', ros_args=ros_args, name=name)


def diag_values(probe, name=f'{NS}/fusion_node'):
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == name:
                return parse_diagnostic_values(st)
    return {}


@pytest.fixture
def probe():
    p = TopicProbe('fusion_test')
    p.subscribe(OUT, OperatorHand)
    p.subscribe('/diagnostics', DiagnosticArray)
    yield p
    p.close()


def test_two_cameras_calibrate_select_reject_timeout_recalibrate_reload(probe, human_keypoints, tmp_path):
    calib = tmp_path / 'operator0.yaml'
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=11,
                       degradations=[Degradation('cam0', 200, 290, dropout=0.3)])
    with fusion(['cam0', 'cam1'], f'calibration_file:={calib}') as node:
        for c in ('cam0', 'cam1'):
            probe.wait_for_subscribers(f'{NS}/{c}/hand_detection', timeout=20)
        streams = CameraStreams(probe, rig).start()
        try:
            # --- self-calibration over DDS, saved to YAML
            wait_for(lambda: any(m.calibration_state == CALIBRATION_DONE for m in probe.get(OUT)), 30,
                     'calibration done', node)
            outs = probe.get(OUT)
            first = outs[0]
            assert first.header.frame_id == 'operator0/operator' and first.operator_id == 'operator0'
            assert any(m.calibration_state == CALIBRATION_IN_PROGRESS and 0 < m.calibration_progress < 1
                       for m in outs)
            done = next(m for m in outs if m.calibration_state == CALIBRATION_DONE)
            assert 2.0 < done.calibration_residual_deg < 12.0
            wait_for(calib.exists, 5, 'calibration file', node)
            saved = load_calibration(calib)
            assert rotation_angle_deg(saved.extrinsics['cam1'].R, rig.camera('cam1').R) < 2.0
            # stamps are the selected camera's capture stamps (no new time base)
            sent_stamps = {stamp_to_ns(m.header.stamp) for _, _, m in streams.sent}
            assert all(stamp_to_ns(m.header.stamp) in sent_stamps for m in outs[:50])

            # --- occlusion of cam0 (frames 200-290): cam1 drives the output
            wait_for(lambda: streams.frame > 300, 30, 'occlusion segment sent', node)
            seg = [m for m in probe.get(OUT) if 215 <= _frame_of(streams, m) < 285]
            assert seg and sum(m.camera_id == 'cam1' for m in seg) >= 0.9 * len(seg)

            # --- bad input: rejected and counted, the node keeps running
            bad_pub = streams.pubs['cam1']
            now = probe.node.get_clock().now().nanoseconds
            good = next(m for c, _, m in reversed(list(streams.sent)) if c == 'cam1')
            # stamped ahead of the stream (within max_stamp_future_s) so that it is not rejected as
            # out of order first: the stream thread keeps publishing meanwhile
            nan = to_msg(rig.frame(5).observations['cam1'], now + 40_000_000)
            nan.keypoints_wrist[7] = float('nan')
            bad_pub.publish(nan)
            wrong = to_msg(rig.frame(5).observations['cam1'], now + 1000)
            wrong.camera_id = 'cam9'
            bad_pub.publish(wrong)
            bad_pub.publish(to_msg(rig.frame(5).observations['cam1'], now - 5_000_000_000))
            bad_pub.publish(to_msg(rig.frame(5).observations['cam1'], now + 5_000_000_000))
            bad_pub.publish(good)                                    # a duplicate: out of order
            wait_for(lambda: all(diag_values(probe).get(f'rejected.{r}', 0) >= 1 for r in
                                 ('non_finite', 'unknown_camera', 'stamp_in_past', 'stamp_in_future',
                                  'out_of_order')), 15, 'rejections in /diagnostics', node)

            # --- cam1 stops: dropped after the timeout, output continues from cam0; back when it returns
            streams.muted.add('cam1')
            wait_for(lambda: diag_values(probe).get('cameras_active') == 'cam0', 10, 'cam1 inactive', node)
            n = probe.count(OUT)
            wait_for(lambda: probe.count(OUT) > n + 20, 10, 'output without cam1', node)
            assert all(m.camera_id == 'cam0' for m in probe.get(OUT)[-10:])
            streams.muted.clear()
            wait_for(lambda: diag_values(probe).get('cameras_active') == 'cam0,cam1', 10, 'cam1 back', node)

            # --- recalibration on the service
            reply = probe.call_trigger(f'{NS}/fusion/recalibrate')
            assert reply.success and 'recalibrating' in reply.message
            n = probe.count(OUT)
            wait_for(lambda: any(m.calibration_state == CALIBRATION_IN_PROGRESS for m in probe.get(OUT)[n:]), 10,
                     'recalibration in progress', node)
            wait_for(lambda: probe.last(OUT).calibration_state == CALIBRATION_DONE, 20, 'recalibrated', node)
            assert node.alive()
        finally:
            streams.stop()
        assert all(np.all(np.isfinite(m.keypoints_wrist)) for m in probe.get(OUT))

    # --- a new node reuses the saved calibration
    n = probe.count(OUT)
    with fusion(['cam0', 'cam1'], f'calibration_file:={calib}', 'load_calibration:=true') as node:
        probe.wait_for_subscribers(f'{NS}/cam1/hand_detection', timeout=20)
        streams = CameraStreams(probe, rig).start()
        try:
            wait_for(lambda: probe.count(OUT) > n + 5, 20, 'output with loaded calibration', node)
            assert all(m.calibration_state == CALIBRATION_LOADED for m in probe.get(OUT)[n:])
        finally:
            streams.stop()


def _frame_of(streams, out_msg) -> int:
    s = stamp_to_ns(out_msg.header.stamp)
    for _, i, m in reversed(streams.sent):
        if stamp_to_ns(m.header.stamp) == s:
            return i
    return -1


def test_single_camera_is_a_pass_through_over_dds(probe, human_keypoints):
    rig = SyntheticRig(standard_cameras(1), human_keypoints, seed=3, lost=[('cam0', 20, 25)])
    with fusion(['cam0']) as node:
        probe.wait_for_subscribers(f'{NS}/cam0/hand_detection', timeout=20)
        streams = CameraStreams(probe, rig).start()
        try:
            wait_for(lambda: probe.count(OUT) >= 40, 20, '40 outputs', node)
        finally:
            streams.stop()
        wait_for(lambda: probe.count(OUT) >= len(streams.sent), 5, 'all outputs', node)
    sent = {stamp_to_ns(m.header.stamp): m for _, _, m in streams.sent}
    outs = probe.get(OUT)
    assert len(outs) == len(sent)
    for o in outs:
        i = sent[stamp_to_ns(o.header.stamp)]
        assert o.calibration_state == CALIBRATION_NOT_NEEDED
        assert o.state == i.state and o.header.frame_id == 'operator0/operator'
        if i.state != STATE_LOST:
            assert np.array_equal(o.keypoints_wrist, i.keypoints_wrist)
            qo, qi = o.wrist_pose.orientation, i.wrist_pose.orientation
            assert np.allclose(quat_to_matrix([qo.x, qo.y, qo.z, qo.w]), quat_to_matrix([qi.x, qi.y, qi.z, qi.w]),
                               atol=1e-12)
            po, pi = o.wrist_pose.position, i.wrist_pose.position
            assert (po.x, po.y, po.z) == (pi.x, pi.y, pi.z)
            assert o.camera_id == 'cam0' and o.handedness == i.handedness
            assert o.confidence == pytest.approx(i.confidence) and o.wrist_pose_source == i.wrist_pose_source


def test_bad_parameters_fail_with_a_clear_message(tmp_path):
    with fusion(['cam0', 'cam0']) as node:
        assert node.wait(20) == 2
    assert 'cameras' in node.output()
    with fusion(['cam0', 'cam1'], 'load_calibration:=true') as node:
        assert node.wait(20) == 2
    assert 'calibration_file' in node.output()
    bad = tmp_path / 'bad.yaml'
    bad.write_text('version: 1\nreference_camera: cam0\ncameras: {cam1: {rotation_xyzw: [1, 1, 1]}}\n')
    with fusion(['cam0', 'cam1'], f'calibration_file:={bad}', 'load_calibration:=true') as node:
        assert node.wait(20) == 2
    assert str(bad) in node.output() and 'rotation_xyzw' in node.output()
