"""The browser operator end to end: real headless Chromium with a fake camera playing the shared real hand
video, MediaPipe Hands for the browser in the ``/operate`` page, the viewer process turning its frames into
HandDetection over DDS, and the unchanged fusion and retargeting nodes driving the robot's fingers from them.

The video (../shared/data/human_hand_video.mp4: one real right hand, unmirrored) is converted at test time
into the Y4M file Chromium's fake camera plays (``--use-file-for-fake-video-capture``); without the shared
data the test is skipped naming the file.
"""
from __future__ import annotations

import json
import time
import urllib.request

import numpy as np
import pytest
from anyteleop_msgs.msg import HandDetection, OperatorHand
from playwright.sync_api import sync_playwright
from sensor_msgs.msg import JointState

from anyteleop_ros.node_common import stamp_to_ns
from anyteleop_ros.testing import NodeProcess, TopicProbe, shared_data, video_to_y4m, wait_for

pytestmark = [pytest.mark.graph, pytest.mark.browser, pytest.mark.slow]
DETECTIONS = '/operator0/browser/hand_detection'
HAND = '/operator0/operator_hand'
TARGET = '/robot0/hand_target'
INVALID = {'too_large', 'not_json', 'bad_message', 'not_driver', 'too_many_hands', 'wrong_length', 'non_finite',
           'bad_image_size', 'absurd_value', 'bad_handedness', 'out_of_order', 'stamp_in_future', 'processing_error'}


@pytest.fixture(scope='module')
def hand_y4m(tmp_path_factory):
    video = shared_data('human_hand_video.mp4')
    out = tmp_path_factory.mktemp('camera') / 'hand.y4m'
    video_to_y4m(video, out, width=480, max_frames=300)       # 10 s (Chromium loops it), two finger closures
    return out


def test_browser_operator_drives_the_fingers(tmp_path, hand_y4m, chromium_args, operate_page, viewer_factory):
    exe, args = chromium_args
    args = args + operate_page.fake_camera(hand_y4m)
    viewer = viewer_factory(tmp_path, {'operate_operator': 'operator0', 'robots': ['robot0:ur5_allegro'],
                                     'discover': False, 'nice': 0})
    fusion = NodeProcess('anyteleop_fusion', 'fusion_node', name='fusion',
                         ros_args=['-r', '__ns:=/operator0', '-p', 'cameras:=[browser]'])
    retargeting = NodeProcess('anyteleop_retargeting', 'retargeting_node', name='retargeting',
                              ros_args=['-r', '__ns:=/robot0', '-r', f'operator_hand:={HAND}',
                                        '-p', 'robot:=ur5_allegro'])
    try:
        with TopicProbe() as probe, sync_playwright() as pw:
            probe.subscribe(DETECTIONS, HandDetection)
            probe.subscribe(HAND, OperatorHand)
            probe.subscribe(TARGET, JointState)
            browser = pw.chromium.launch(executable_path=exe, headless=True, args=args)
            try:
                ctx = browser.new_context()
                page = operate_page.open(ctx, viewer, 3, 60)
                assert operate_page.state(page)['role'] == 'driver'
                watcher = ctx.new_page()                      # a second page watches, it does not drive
                watcher.goto(viewer.url + 'operate')
                wait_for(lambda: operate_page.state(watcher).get('role') == 'watcher', 30, 'the second page watching',
                         viewer.proc)

                def tracked() -> list[HandDetection]:
                    return [m for m in probe.get(DETECTIONS) if m.state != HandDetection.STATE_LOST]
                wait_for(lambda: len(tracked()) >= 40, 60, '40 tracked HandDetection messages over DDS', viewer.proc)
                wait_for(lambda: probe.count(TARGET) >= 20, 60, 'hand targets from the retargeting node',
                         retargeting)
                t_end = time.monotonic() + 8.0                # the video's fingers close and open again
                while time.monotonic() < t_end:
                    time.sleep(0.5)
                state = operate_page.state(page)
                watcher.close()
                page.close()                                  # the page goes away: the hand is lost, robot holds
                wait_for(lambda: probe.get(DETECTIONS)[-1].state == HandDetection.STATE_LOST, 15,
                         'a lost hand after the page closed', viewer.proc)
                wait_for(lambda: probe.last(HAND).state == OperatorHand.STATE_LOST, 15,
                         'the fused hand lost', fusion)
            finally:
                browser.close()
            api = json.loads(urllib.request.urlopen(viewer.url + 'api/status', timeout=10).read())['operate']
    finally:
        for p in (retargeting, fusion):
            p.stop()
        viewer.proc.stop()

    dets = [m for m in probe.get(DETECTIONS) if m.state != HandDetection.STATE_LOST]
    # what a camera + detector pair publishes: the right hand, finite, RGB-only wrist pose at a hand's distance
    assert {m.handedness for m in dets} == {'right'}
    assert all(m.camera_id == 'browser' and m.header.frame_id == 'operator0/browser_optical_frame' for m in dets)
    assert all(m.wrist_pose_source == HandDetection.POSE_SOURCE_RGB for m in dets)
    z = np.array([m.wrist_pose.position.z for m in dets])
    assert np.all(np.isfinite(z)) and 0.1 < np.median(z) < 3.0, np.median(z)
    assert all(np.all(np.isfinite(m.keypoints_wrist)) and len(m.keypoints_image) == 42 for m in dets)
    stamps = [stamp_to_ns(m.header.stamp) for m in dets]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    # nothing the page sent was rejected as malformed or implausible (time may reject frames on a loaded machine:
    # before the page's clock is known, captured more than operate_max_age_s before arriving, late pongs, bursts)
    assert not set(api['rejected']) & INVALID, api
    assert api['accepted'] >= len(dets) and state['sent'] >= api['accepted'], (api, state)
    # the fused hand tracked, and the robot's fingers followed the operator's (the video closes them twice)
    assert any(m.state != OperatorHand.STATE_LOST for m in probe.get(HAND))
    targets = probe.get(TARGET)
    names = list(targets[-1].name)
    q = np.array([[dict(zip(m.name, m.position)).get(n, np.nan) for n in names] for m in targets])
    finger = [i for i, n in enumerate(names) if n.startswith('joint_') and n.endswith('.0')]
    span = np.nanmax(q[:, finger], axis=0) - np.nanmin(q[:, finger], axis=0)
    assert np.sort(span)[-4:].min() > 0.2, dict(zip([names[i] for i in finger], span.round(2)))
