"""The browser operator end to end: config/graphs/browser_operator.yaml with the real launcher, driven by a
real headless Chromium whose fake camera plays the shared real hand video.

The page (``/operate`` of the graph's web viewer) runs MediaPipe Hands for the browser, the viewer publishes
its frames as ``/operator0/browser/hand_detection``, and the graph's unchanged fusion -> retargeting ->
motion -> pybullet sim moves the UR5 + Allegro. The video (../shared/data/human_hand_video.mp4: one real
right hand, unmirrored, fingers closing twice in its first 10 s) is converted at test time into the Y4M
file Chromium's fake camera plays (``--use-file-for-fake-video-capture``); without the shared data the test
is skipped naming the file.

Asserted: the HandDetection messages arrive over DDS (the right hand, finite, RGB-only wrist pose at a
hand's distance, increasing stamps on the server clock), a second page watches and does not drive, the
simulated robot's fingers move while the page drives (and not before), nothing the page sent is rejected
as malformed, closing the page makes the detections and the fused hand lost (the robot holds), and the
recorder's bag holds the browser's detections.
"""
from __future__ import annotations

import importlib.util
import json
import time
import types
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from anyteleop_msgs.msg import HandDetection, OperatorHand
from sensor_msgs.msg import JointState

from anyteleop_core.bag import read_bag
from anyteleop_ros.node_common import stamp_to_ns
from anyteleop_ros.testing import NodeProcess, TopicProbe, shared_data, video_to_y4m, wait_for

pytestmark = [pytest.mark.graph, pytest.mark.browser, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location('web_conftest', ROOT / 'anyteleop_web' / 'test' / 'conftest.py')
web = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(web)            # the web viewer tests' Chromium and /operate page helpers
DETECTIONS = '/operator0/browser/hand_detection'
HAND = '/operator0/operator_hand'
STATES = '/robot0/joint_states'
FINGERS = [f'joint_{i}.0' for i in range(16)]
#: what a page sending valid frames never gets (time may reject frames on a loaded machine: before the page's
#: clock is known, captured more than operate_max_age_s before arriving, late pongs, bursts after a stall)
INVALID = {'too_large', 'not_json', 'bad_message', 'not_driver', 'too_many_hands', 'wrong_length', 'non_finite',
           'bad_image_size', 'absurd_value', 'bad_handedness', 'out_of_order', 'stamp_in_future', 'processing_error'}


@pytest.fixture(scope='module')
def hand_y4m(tmp_path_factory):
    video = shared_data('human_hand_video.mp4')
    out = tmp_path_factory.mktemp('camera') / 'hand.y4m'
    video_to_y4m(video, out, width=480, max_frames=300)       # 10 s (Chromium loops it), two finger closures
    return out


def finger_span(msgs: list[JointState]) -> np.ndarray:
    """Range (rad) of each Allegro joint over the messages."""
    q = np.array([[dict(zip(m.name, m.position)).get(n, np.nan) for n in FINGERS] for m in msgs])
    return np.nanmax(q, axis=0) - np.nanmin(q, axis=0)


def test_browser_operator_drives_the_simulated_robot(tmp_path, hand_y4m):
    from playwright.sync_api import sync_playwright
    exe = web.CHROMIUM if Path(web.CHROMIUM).exists() else None
    if exe is None:
        pytest.skip(f'chromium not installed ({web.CHROMIUM}); scripts/setup.sh installs it')
    bag = tmp_path / 'bag'
    graph = NodeProcess('anyteleop_bringup', 'anyteleop', name='launcher',
                        args=['launch', str(ROOT / 'config/graphs/browser_operator.yaml'), 'port:=0', 'duration:=0',
                              f'bag:={bag}', f'summary:={tmp_path / "summary.json"}'])
    try:
        with TopicProbe() as probe, sync_playwright() as pw:
            for topic, kind in ((DETECTIONS, HandDetection), (HAND, OperatorHand), (STATES, JointState)):
                probe.subscribe(topic, kind)

            def url() -> str | None:
                return next((ln.split('web viewer at ')[1].split()[0] for ln in graph.lines()
                             if 'web viewer at http' in ln), None)
            wait_for(lambda: url() is not None and probe.count(STATES) > 50, 120, 'the viewer and the sim', graph)
            viewer = types.SimpleNamespace(url=url(), proc=graph)
            time.sleep(1.0)
            n_rest = probe.count(STATES)
            browser = pw.chromium.launch(executable_path=exe, headless=True,
                                         args=web.CHROMIUM_ARGS + web.fake_camera(hand_y4m))
            try:
                ctx = browser.new_context()
                rest = probe.get(STATES)[n_rest // 2:]                  # the robot before any page drives it
                page = web.open_operate(ctx, viewer, 3, 90)
                n_drive = probe.count(STATES)
                assert web.page_state(page)['role'] == 'driver'
                watcher = ctx.new_page()                               # a second page watches, it does not drive
                watcher.goto(viewer.url + 'operate')
                wait_for(lambda: web.page_state(watcher).get('role') == 'watcher', 30, 'the second page watching',
                         graph)

                def tracked() -> list[HandDetection]:
                    return [m for m in probe.get(DETECTIONS) if m.state != HandDetection.STATE_LOST]
                wait_for(lambda: len(tracked()) >= 20, 90, '20 tracked HandDetection messages over DDS', graph)
                time.sleep(10.0)                                       # the video's fingers close and open
                driven = probe.get(STATES)[n_drive:]
                state = web.page_state(page)
                api = json.loads(urllib.request.urlopen(viewer.url + 'api/operate', timeout=10).read())
                watcher.close()
                page.close()                                           # the page goes away: lost hand, robot holds
                wait_for(lambda: probe.get(DETECTIONS)[-1].state == HandDetection.STATE_LOST, 15,
                         'a lost hand after the page closed', graph)
                wait_for(lambda: probe.last(HAND).state == OperatorHand.STATE_LOST, 15, 'the fused hand lost',
                         graph)
            finally:
                browser.close()
    finally:
        code = graph.stop(timeout=30)
        (tmp_path / 'launch.log').write_text('\n'.join(graph.lines()))
    assert code == 0, graph.output(80)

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
    assert not set(api['rejected']) & INVALID, api
    assert api['driver'] is not None and api['accepted'] >= 20 and state['sent'] >= api['accepted'], (api, state)
    # the fused hand tracked; the simulated fingers still before the page, moving while it drives
    assert any(m.state != OperatorHand.STATE_LOST for m in probe.get(HAND))
    still, moving = finger_span(rest), finger_span(driven)
    assert np.nanmax(still) < 0.05, dict(zip(FINGERS, still.round(3)))
    assert np.sort(moving)[-4:].min() > 0.2, dict(zip(FINGERS, moving.round(2)))
    # recorded like a camera's detections
    assert len(read_bag(bag, deserialize=False).get(DETECTIONS, [])) >= len(dets) // 2
