"""synthetic_camera in a real graph: separate processes over DDS, the real hand_detector downstream."""
import time

import numpy as np
import pytest
from anyteleop_msgs.msg import HandDetection, HandGroundTruth
from sensor_msgs.msg import CameraInfo, Image

from anyteleop_core.hand import to_wrist_frame
from anyteleop_ros.node_common import pose_to_matrix, stamp_to_ns
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
from anyteleop_detection.synthetic.camera import rig

pytestmark = pytest.mark.graph
NS = '/operator0'


def _stamp(m):
    return stamp_to_ns(m.header.stamp)


def _settled(probe, topics, quiet_s=0.5, timeout=10.0):
    """Wait (after the publisher stopped) until no more messages arrive on the topics."""
    state = {'counts': None, 'since': time.monotonic()}

    def quiet():
        counts = [probe.count(t) for t in topics]
        if counts != state['counts']:
            state['counts'], state['since'] = counts, time.monotonic()
        return time.monotonic() - state['since'] >= quiet_s
    wait_for(quiet, timeout, 'in-flight messages')


@pytest.fixture
def probe():
    p = TopicProbe()
    yield p
    p.close()


def test_synthetic_camera_feeds_the_hand_detector(probe):
    """Frame by frame (lockstep): every frame detected, its stamp = the truth's, errors small."""
    cam_args = ['-r', f'__ns:={NS}', '-p', 'cameras:=[cam0]', '-p', 'motion:=calibration', '-p', 'mode:=live',
                '-p', 'pacing:=lockstep', '-p', 'rate:=15.0', '-p', 'background:=office']
    # lockstep pacing: the camera waits for each detection, so the colour frame may wait as long as it
    # takes for its depth frame (the 50 ms default falls back to RGB-only on a loaded machine)
    det_args = ['-r', f'__ns:={NS}', '-p', 'camera_id:=cam0', '-p', 'hands:=right', '-p', 'use_depth:=true',
                '-p', 'preview_rate:=0.0', '-p', 'depth_wait_s:=1.0']
    gt_topic, det_topic = f'{NS}/cam0/ground_truth', f'{NS}/cam0/hand_detection'
    probe.subscribe(gt_topic, HandGroundTruth)
    probe.subscribe(det_topic, HandDetection)
    probe.subscribe(f'{NS}/cam0/color/camera_info', CameraInfo)
    probe.subscribe(f'{NS}/cam0/aligned_depth_to_color/image_raw', Image)

    def answered():          # detections of frames whose ground truth the probe has
        gts = {_stamp(m) for m in probe.get(gt_topic)}
        return sum(_stamp(d) in gts for d in probe.get(det_topic))
    # The lockstep camera holds its first frame until the detector is connected (lockstep_connect_s),
    # not until this probe is: start the camera first and the detector once the probe sees the
    # camera, so that DDS discovery (up to seconds on a loaded machine) loses the probe no frame.
    with NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=cam_args, name='synthetic') as cam:
        probe.wait_for_publishers(gt_topic, timeout=120)
        wait_for(lambda: probe.node.count_publishers(f'{NS}/cam0/aligned_depth_to_color/image_raw') >= 1, 60,
                 'the depth publisher', cam)
        time.sleep(1.0)
        with NodeProcess('anyteleop_detection', 'hand_detector', ros_args=det_args, name='detector') as det:
            wait_for(lambda: answered() >= 45, 240, '45 hand detections of frames with ground truth', cam, det)
    _settled(probe, [gt_topic, det_topic])
    gts = {_stamp(m): m for m in probe.get(gt_topic)}
    dets = probe.get(det_topic)
    info = probe.last(f'{NS}/cam0/color/camera_info')
    depth = probe.last(f'{NS}/cam0/aligned_depth_to_color/image_raw')
    # what a camera driver publishes
    K = np.array(info.k).reshape(3, 3)
    np.testing.assert_allclose(K, [[600, 0, 319.5], [0, 600, 239.5], [0, 0, 1]])
    assert info.header.frame_id == 'operator0/cam0_optical_frame' and (info.width, info.height) == (640, 480)
    assert depth.encoding == '16UC1' and depth.header.frame_id == info.header.frame_id
    # every detection answers a published frame, and nearly all report the hand with an RGB-D wrist pose
    # (detections older than the probe's first truth would be frames it was not yet connected for)
    first_truth = min(gts)
    early = [d for d in dets if _stamp(d) < first_truth]
    assert len(early) <= 2, f'{len(early)} detections before the first ground truth the probe received'
    dets = [d for d in dets if _stamp(d) >= first_truth]
    unanswered = [_stamp(d) for d in dets if _stamp(d) not in gts]
    assert not unanswered, f'{len(unanswered)} of {len(dets)} detections carry no published frame\'s stamp'
    later = dets[3:]   # the detector confirms a new hand over its first frames
    tracked = [d for d in later if d.state != HandDetection.STATE_LOST]
    assert len(tracked) >= 0.95 * len(later)
    assert all(d.handedness == 'right' for d in tracked)
    assert sum(d.wrist_pose_source == HandDetection.POSE_SOURCE_RGBD for d in tracked) >= 0.9 * len(tracked)
    err_px, err_mm = [], []
    for d in tracked:
        g = gts[_stamp(d)]
        assert g.header.frame_id == d.header.frame_id == 'operator0/cam0_optical_frame'
        assert g.motion_segment in ('calibration_spread', 'rest')
        kc = np.array(g.keypoints_camera).reshape(21, 3)
        uv_true = kc[:, :2] / kc[:, 2:] * 600 + np.array([320.0, 240.0])     # corner-origin pixels
        err_px.append(np.median(np.linalg.norm(np.array(d.keypoints_image).reshape(21, 2) - uv_true, axis=1)))
        T_true = pose_to_matrix(g.wrist_pose_camera)
        np.testing.assert_allclose(T_true[:3, 3], kc[0], atol=1e-9)          # the wrist pose is the wrist keypoint
        err_mm.append(np.linalg.norm(pose_to_matrix(d.wrist_pose)[:3, 3] - T_true[:3, 3]) * 1e3)
    assert np.median(err_px) < 12
    assert np.median(err_mm) < 40


def test_one_node_serves_a_consistent_multi_camera_rig(probe):
    """Two cameras: the same stamps and the same hand in the world; each camera's truth in its own frame."""
    args = ['-r', f'__ns:={NS}', '-p', 'rig:=stereo', '-p', 'cameras:=[cam0, cam1]', '-p', 'motion:=calibration',
            '-p', 'mode:=live', '-p', 'rate:=10.0', '-p', 'publish_depth:=false']
    for c in ('cam0', 'cam1'):
        probe.subscribe(f'{NS}/{c}/ground_truth', HandGroundTruth)
        probe.subscribe(f'{NS}/{c}/color/image_raw', Image)
    with NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=args, name='synthetic') as cam:
        wait_for(lambda: min(probe.count(f'{NS}/{c}/ground_truth') for c in ('cam0', 'cam1')) >= 8, 180,
                 'ground truth of both cameras', cam)
    _settled(probe, [f'{NS}/{c}/{t}' for c in ('cam0', 'cam1') for t in ('ground_truth', 'color/image_raw')])
    g0 = {_stamp(m): m for m in probe.get(f'{NS}/cam0/ground_truth')}
    g1 = {_stamp(m): m for m in probe.get(f'{NS}/cam1/ground_truth')}
    images = {c: {_stamp(m) for m in probe.get(f'{NS}/{c}/color/image_raw')} for c in ('cam0', 'cam1')}
    common = sorted(set(g0) & set(g1))
    assert len(common) >= 6
    cams = rig('stereo')
    for s in common:
        a, b = g0[s], g1[s]
        np.testing.assert_allclose(a.keypoints_world, b.keypoints_world, atol=1e-12)
        np.testing.assert_allclose(a.keypoints_wrist, b.keypoints_wrist, atol=1e-12)
        for m, cid in ((a, 'cam0'), (b, 'cam1')):
            Twc = pose_to_matrix(m.camera_pose_world)
            np.testing.assert_allclose(Twc, cams[cid].T_world_camera, atol=1e-9)
            kw = np.array(m.keypoints_world).reshape(21, 3)
            kc = np.array(m.keypoints_camera).reshape(21, 3)
            np.testing.assert_allclose(kc @ Twc[:3, :3].T + Twc[:3, 3], kw, atol=1e-9)
            # keypoints_wrist is exactly anyteleop_core.hand's wrist frame of these keypoints
            kp_w, T_cw = to_wrist_frame(kc, 'right')
            np.testing.assert_allclose(kp_w.reshape(-1), m.keypoints_wrist, atol=1e-9)
            np.testing.assert_allclose(T_cw, pose_to_matrix(m.wrist_pose_camera), atol=1e-9)
            assert len(m.joint_angles) == 21 and m.handedness == 'right'
    # the images carry the same stamps as the truth (both cameras, one capture instant per frame)
    both = images['cam0'] & images['cam1']
    assert len(both) >= 5
    assert both <= set(g0) and both <= set(g1)


def test_bad_parameters_stop_the_node_with_a_clear_message():
    with NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=['-p', 'motion:=moonwalk']) as p:
        code = p.wait(timeout=60)
    assert code == 2
    assert 'unknown motion' in p.output() and 'moonwalk' in p.output()
    with NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=['-p', 'mode:=fast']) as p:
        code = p.wait(timeout=60)
    assert code == 2 and 'parameter mode' in p.output()
