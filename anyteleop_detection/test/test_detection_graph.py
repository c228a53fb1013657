"""camera_driver and hand_detector as real processes over DDS, on the real video; bad inputs; missing devices."""
import glob
import math
import os
import time

import cv2
import numpy as np
import psutil
import pytest
from anyteleop_msgs.msg import HandDetection
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from anyteleop_ros.node_common import (QOS_DIAGNOSTICS, QOS_IMAGE, QOS_PREVIEW, parse_diagnostic_values,
                                           stamp_to_ns)
from anyteleop_ros.testing import NodeProcess, TopicProbe, shared_data, wait_for
from anyteleop_detection import image_transport
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.ros_convert import fill_camera_info, fill_image

# the probe publishes images too: the same large-segment SHM profile as the nodes (if no DDS participant
# exists yet in this pytest process; otherwise it keeps the defaults, which also work)
image_transport.configure_fastdds()

pytestmark = pytest.mark.graph
# a namespace of our own: other sessions' graphs on this host may share the random ROS_DOMAIN_ID
NS = f'/detection_test_{os.getpid()}'
DET = f'{NS}/cam0/hand_detection'


def _finite(msg: HandDetection) -> bool:
    p, o = msg.wrist_pose.position, msg.wrist_pose.orientation
    vals = [*msg.keypoints_wrist, *msg.keypoints_image, *msg.keypoints_camera, *msg.shape_descriptor,
            p.x, p.y, p.z, o.x, o.y, o.z, o.w, msg.confidence, msg.detection_score, msg.handedness_score]
    return all(math.isfinite(v) for v in vals)


def _diag(probe, node_name):
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == node_name:
                return parse_diagnostic_values(st)
    return None


def _check_detections(msgs):
    assert all(_finite(m) for m in msgs)
    found = [m for m in msgs if m.state != HandDetection.STATE_LOST]
    assert len(found) >= 0.9 * len(msgs)
    for m in found:
        assert m.handedness == 'right' and m.camera_id == 'cam0'
        assert m.header.frame_id == f'{NS[1:]}/cam0_optical_frame'
        assert m.wrist_pose_source == HandDetection.POSE_SOURCE_RGB
        assert 0.2 < m.wrist_pose.position.z < 2.0
        assert 0.08 < np.linalg.norm(np.asarray(m.keypoints_wrist).reshape(21, 3)[9]) < 0.115
        assert m.wrist_pose.orientation.w >= 0


def test_driver_and_detector_processes_on_the_real_video():
    video = shared_data('human_hand_video.mp4')
    with TopicProbe() as probe:
        probe.subscribe(DET, HandDetection)
        probe.subscribe(f'{NS}/cam0/color/image_raw', Image, QOS_IMAGE, keep=5)
        probe.subscribe(f'{NS}/cam0/hand_preview/compressed', CompressedImage, QOS_PREVIEW)
        probe.subscribe('/diagnostics', DiagnosticArray, QOS_DIAGNOSTICS, keep=200)
        with NodeProcess('anyteleop_detection', 'camera_driver', name='driver', ros_args=[
                '-r', f'__ns:={NS}', '-p', f'video_path:={video}', '-p', 'width:=640', '-p', 'height:=480']) as cam, \
                NodeProcess('anyteleop_detection', 'hand_detector', name='detector',
                            ros_args=['-r', f'__ns:={NS}', '-p', 'model:=lite']) as det:
            wait_for(lambda: probe.count(DET) >= 60, 90, '60 detections', cam, det)
            wait_for(lambda: probe.count(f'{NS}/cam0/color/image_raw') >= 1, 30, 'an image', cam, det)
            wait_for(lambda: probe.count(f'{NS}/cam0/hand_preview/compressed') >= 2, 30, 'previews', cam, det)
            wait_for(lambda: (_diag(probe, f'{NS}/hand_detector') or {}).get('count', 0) >= 30, 30,
                     'detector diagnostics', cam, det)
            wait_for(lambda: 'intrinsics_source' in (_diag(probe, f'{NS}/camera_driver') or {}), 30,
                     'camera driver diagnostics', cam, det)
            img = probe.last(f'{NS}/cam0/color/image_raw')
            assert (img.width, img.height, img.encoding) == (640, 480, 'rgb8')
            msgs = probe.get(DET)
            d = _diag(probe, f'{NS}/hand_detector')
            c = _diag(probe, f'{NS}/camera_driver')
            assert cam.alive() and det.alive()
    _check_detections(msgs)
    # stamps are capture stamps: strictly increasing, one detection per frame
    stamps = [stamp_to_ns(m.header.stamp) for m in msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    prev = probe.last(f'{NS}/cam0/hand_preview/compressed')
    jpeg = cv2.imdecode(np.frombuffer(bytes(prev.data), np.uint8), cv2.IMREAD_COLOR)
    assert prev.format == 'jpeg' and jpeg.shape == (480, 640, 3)
    for key in ('rate_hz', 'proc_ms_median', 'proc_ms_p99', 'input_age_ms_median', 'mediapipe_ms_median',
                'image_age_ms_median', 'detected_fraction', 'rejected_total'):
        assert key in d, key
    assert d['detected_fraction'] > 0.9
    assert c['intrinsics_source'] == 'fov_guess' and c['width'] == 640.0


def test_detector_in_process_capture_mode_publishes_images_and_detections():
    video = shared_data('human_hand_video.mp4')
    with TopicProbe() as probe:
        probe.subscribe(DET, HandDetection)
        probe.subscribe(f'{NS}/cam0/color/image_raw', Image, QOS_IMAGE, keep=5)
        probe.subscribe(f'{NS}/cam0/color/camera_info', CameraInfo, QOS_IMAGE, keep=5)
        with NodeProcess('anyteleop_detection', 'hand_detector', name='detector', ros_args=[
                '-r', f'__ns:={NS}', '-p', 'capture:=true', '-p', f'video_path:={video}', '-p', 'model:=lite',
                '-p', 'width:=640', '-p', 'height:=480']) as det:
            wait_for(lambda: probe.count(DET) >= 60 and probe.count(f'{NS}/cam0/color/image_raw') >= 5, 90,
                     'detections and images', det)
            msgs = probe.get(DET)
            info = probe.last(f'{NS}/cam0/color/camera_info')
    _check_detections(msgs)
    assert (info.width, info.height) == (640, 480) and info.k[0] > 0


def _publish_and_settle(probe, pub, msg, det, before, reason, timeout=20):
    pub.publish(msg)
    wait_for(lambda: (_diag(probe, f'{NS}/hand_detector') or {}).get(f'rejected.{reason}', 0) > before.get(
        f'rejected.{reason}', 0), timeout, f'rejection {reason}', det)


def test_bad_inputs_are_rejected_counted_and_the_node_survives():
    video = shared_data('human_hand_video.mp4')
    cap = cv2.VideoCapture(str(video))
    good = cv2.cvtColor(cap.read()[1], cv2.COLOR_BGR2RGB)
    cap.release()
    good = np.ascontiguousarray(cv2.resize(good, (640, 360)))
    intr = CameraIntrinsics.from_fov(640, 360, 60.0)
    with TopicProbe() as probe:
        probe.subscribe(DET, HandDetection)
        probe.subscribe('/diagnostics', DiagnosticArray, QOS_DIAGNOSTICS, keep=200)
        img_pub = probe.publisher(f'{NS}/cam0/color/image_raw', Image, QOS_IMAGE)
        info_pub = probe.publisher(f'{NS}/cam0/color/camera_info', CameraInfo, QOS_IMAGE)
        depth_pub = probe.publisher(f'{NS}/cam0/aligned_depth_to_color/image_raw', Image, QOS_IMAGE)
        with NodeProcess('anyteleop_detection', 'hand_detector', name='detector', ros_args=[
                '-r', f'__ns:={NS}', '-p', 'use_depth:=true', '-p', 'model:=lite', '-p', 'depth_wait_s:=0.2']) as det:
            probe.wait_for_subscribers(f'{NS}/cam0/color/image_raw', timeout=60)
            probe.wait_for_subscribers(f'{NS}/cam0/aligned_depth_to_color/image_raw', timeout=30)
            wait_for(lambda: _diag(probe, f'{NS}/hand_detector') is not None, 60, 'diagnostics', det)
            stamp = [0]

            def image(array=None, enc=None, **fields):
                stamp[0] += 1
                m = fill_image(Image(), array, enc) if array is not None else Image(**fields)
                m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_000 + stamp[0], 0
                m.header.frame_id = f'{NS[1:]}/cam0_optical_frame'
                return m

            cases = []
            # 1. an image before any CameraInfo
            cases.append((img_pub, image(good, 'rgb8'), 'no_camera_info'))
            # 2. CameraInfo with K all zeros
            cases.append((info_pub, CameraInfo(width=640, height=360), 'camera_info_invalid'))
            for pub, msg, reason in cases:
                _publish_and_settle(probe, pub, msg, det, _diag(probe, f'{NS}/hand_detector'), reason)
            info_pub.publish(fill_camera_info(CameraInfo(), intr))
            bad = [
                (img_pub, image(good, 'yuv422'), 'encoding'),
                (img_pub, image(height=360, width=640, encoding='rgb8', step=1920,
                                data=bytes(1000)), 'corrupt_frame'),
                (img_pub, image(height=0, width=0, encoding='rgb8', step=0, data=b''), 'empty_frame'),
                (img_pub, image(np.zeros((240, 320, 3), np.uint8), 'rgb8'), 'camera_info_size'),
                (depth_pub, image(np.zeros((360, 640), np.uint8), '8UC1'), 'depth_encoding'),
            ]
            for pub, msg, reason in bad:
                _publish_and_settle(probe, pub, msg, det, _diag(probe, f'{NS}/hand_detector'), reason)
            # an 8000 x 8000 image (192 MB): rejected by its size before it is converted; the memory it took
            # on arrival is given back
            node = psutil.Process(det.proc.pid)
            rss0 = node.memory_info().rss
            huge = image(np.zeros((8000, 8000, 3), np.uint8), 'rgb8')
            _publish_and_settle(probe, img_pub, huge, det, _diag(probe, f'{NS}/hand_detector'), 'image_too_large',
                                timeout=60)
            del huge
            time.sleep(2.0)
            grown = node.memory_info().rss - rss0
            print(f'detector RSS {rss0 / 1e6:.0f} MB before the 8000 x 8000 image, {grown / 1e6:+.0f} MB 2 s after')
            assert grown < 100e6, f'detector RSS grew {grown / 1e6:.0f} MB and stayed'
            n_before = probe.count(DET)
            assert n_before == 0                            # no rejected frame produced a detection
            # a depth image of another size with its colour frame: the colour goes on without depth
            m = image(good, 'rgb8')
            d = fill_image(Image(), np.full((180, 320), 600, np.uint16), '16UC1')
            d.header = m.header
            before = _diag(probe, f'{NS}/hand_detector')
            depth_pub.publish(d)
            _publish_and_settle(probe, img_pub, m, det, before, 'depth_size_mismatch')
            wait_for(lambda: probe.count(DET) >= n_before + 1, 30, 'the frame without depth', det)
            # good colour + depth pairs still work afterwards (one detection per pair)
            for k in range(5):
                m = image(good, 'rgb8')
                d = fill_image(Image(), np.full((360, 640), 600, np.uint16), '16UC1')
                d.header = m.header
                depth_pub.publish(d)
                img_pub.publish(m)
                wait_for(lambda k=k: probe.count(DET) >= n_before + 2 + k, 30, f'detection {k} after bad input', det)
            # a colour frame whose depth never comes goes on without it once it waited depth_wait_s (the
            # expiry timer runs only while a frame waits: after the pairs above none did), then pairs again
            for k, with_depth in enumerate((False, True, False)):
                m = image(good, 'rgb8')
                if with_depth:
                    d = fill_image(Image(), np.full((360, 640), 600, np.uint16), '16UC1')
                    d.header = m.header
                    depth_pub.publish(d)
                img_pub.publish(m)
                wait_for(lambda k=k: probe.count(DET) >= n_before + 7 + k, 30, f'colour frame {k}', det)
            wait_for(lambda: (_diag(probe, f'{NS}/hand_detector') or {}).get('depth.color_only', 0) >= 2, 30,
                     'the colour frames without depth counted', det)
            assert det.alive()
            msgs = probe.get(DET)
    assert all(_finite(m) for m in msgs)
    assert any(m.state != HandDetection.STATE_LOST for m in msgs)


@pytest.mark.parametrize('arg, message', [
    ('model:=huge', "parameter model: expected one of full, lite, got 'huge'"),
    ('palm_gate_deg:=200.0', 'parameter palm_gate_deg: must be <= 180.0, got 200.0'),
])
def test_invalid_parameter_exits_with_a_clear_error(arg, message):
    with NodeProcess('anyteleop_detection', 'hand_detector', name='detector', ros_args=['-p', arg]) as det:
        code = det.wait(60)
    assert code == 2 and message in det.output()


def test_camera_driver_missing_devices_exit_with_a_named_error(tmp_path):
    if not glob.glob('/dev/video*'):
        with NodeProcess('anyteleop_detection', 'camera_driver', name='webcam',
                         ros_args=['-p', 'source:=webcam', '-p', 'device:=/dev/video3']) as cam:
            code = cam.wait(60)
        assert code == 2 and '/dev/video3 does not exist' in cam.output()
    with NodeProcess('anyteleop_detection', 'camera_driver', name='realsense',
                     ros_args=['-p', 'source:=realsense', '-p', 'serial:=123456789']) as cam:
        code = cam.wait(60)
    assert code == 2 and 'RealSense' in cam.output()
    with NodeProcess('anyteleop_detection', 'camera_driver', name='video',
                     ros_args=['-p', f'video_path:={tmp_path}/missing.mp4']) as cam:
        code = cam.wait(60)
    assert code == 2 and 'missing.mp4 does not exist' in cam.output()


def test_consumer_pacing_processes_every_frame_with_file_intrinsics(tmp_path):
    """Offline mode: the driver sends the next frame only after the detector answered the previous one;
    intrinsics from a camera_info YAML (for 1280x720) follow the crop/resize to 640x480."""
    from anyteleop_detection.camera_model import save_camera_info_yaml
    video = shared_data('human_hand_video.mp4')
    calib = tmp_path / 'cam0.yaml'
    save_camera_info_yaml(CameraIntrinsics(1280, 720, 910.0, 905.0, 641.0, 362.0), calib)
    n = 40
    with TopicProbe() as probe:
        probe.subscribe(DET, HandDetection)
        probe.subscribe(f'{NS}/cam0/color/camera_info', CameraInfo, QOS_IMAGE, keep=5)
        probe.subscribe(f'{NS}/cam0/color/image_raw', Image, QOS_IMAGE, keep=2)   # the 2nd reader awaited
        with NodeProcess('anyteleop_detection', 'hand_detector', name='detector',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'model:=lite']) as det:
            probe.wait_for_publishers(DET, timeout=60)      # the probe will see the first detection
            with NodeProcess('anyteleop_detection', 'camera_driver', name='driver', ros_args=[
                    '-r', f'__ns:={NS}', '-p', f'video_path:={video}', '-p', 'width:=640', '-p', 'height:=480',
                    '-p', 'pace:=consumer', '-p', f'max_frames:={n}', '-p', 'wait_for_subscribers:=2',
                    '-p', f'camera_info_file:={calib}']) as cam:
                wait_for(lambda: probe.count(DET) >= n, 120, f'{n} detections', cam, det)
                info = probe.last(f'{NS}/cam0/color/camera_info')
                msgs = probe.get(DET)
    stamps = [stamp_to_ns(m.header.stamp) for m in msgs]
    assert len(set(stamps)) == n                       # every frame, once
    assert sum(m.state != HandDetection.STATE_LOST for m in msgs) >= n - 1
    # 1280x720 -> centre crop 960x720 -> 640x480: scale 2/3, cx shifted by the 160 px crop
    assert np.isclose(info.k[0], 910.0 * 2 / 3) and np.isclose(info.k[4], 905.0 * 2 / 3)
    assert np.isclose(info.k[2], (641.0 - 160 + 0.5) * 2 / 3 - 0.5)
