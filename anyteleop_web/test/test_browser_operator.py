"""The browser operator's server logic (anyteleop_web.browser_operator), no ROS, no browser: what each bad
input does, the clock, the rate limit, the operator slot, and frames -> the detector's HandDetection."""
import importlib.util
import json
import math
import re
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import websocket
from anyteleop_msgs.msg import HandDetection

from anyteleop_core.transforms import make_transform, rotation_angle_deg, rpy_to_matrix
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.detector import (POSE_SOURCE_RGB, STATE_LOST, STATE_TRACKING, DetectorConfig,
                                          HandDetector)
from anyteleop_detection.messages import to_msg
from anyteleop_detection.ros_convert import FrameRejected
from anyteleop_web.browser_operator import (MAX_MESSAGE_BYTES, BrowserOperator, ClockSync, OperateConfig,
                                            OperatorSlot, TokenBucket, decode_message, parse_frame, raw_hands)
from anyteleop_web.scene_model import SceneModel
from anyteleop_web.server import WebServer
from anyteleop_web.status import PreviewStore

_spec = importlib.util.spec_from_file_location(
    'hand_fixtures', Path(__file__).resolve().parents[2] / 'anyteleop_detection' / 'test' / 'hand_fixtures.py')
fx = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fx)

W, H, HFOV = 640, 480, 60.0
INTR = CameraIntrinsics.from_fov(W, H, HFOV)
#: a right hand 0.5 m in front of the camera, fingers up, palm away from the camera
POSE = make_transform(rpy_to_matrix(0.1, -0.2, 0.15) @ np.column_stack([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0],
                                                                       [0.0, -1.0, 0.0]]), [0.03, 0.05, 0.5])


def hand_json(T=POSE, label='Left', score=0.95):
    """What the page sends for a right hand at pose T (MediaPipe's label of an unmirrored right hand: Left)."""
    P = fx.camera_points(T, fx.make_hand(0.3))
    uv = INTR.project(P)
    lm = np.column_stack([uv[:, 0] / W, uv[:, 1] / H, (P[:, 2] - P[0, 2]) * INTR.fx / P[:, 2] / W])
    world = P - P.mean(axis=0)
    return {'landmarks': [float(v) for v in lm.reshape(-1)], 'world': [float(v) for v in world.reshape(-1)],
            'label': label, 'score': score}


def frame_json(seq=1, capture_ms=1000.0, hands=None, **over):
    msg = {'type': 'frame', 'seq': seq, 'capture_ms': capture_ms, 'width': W, 'height': H,
           'hands': [hand_json()] if hands is None else hands}
    msg.update(over)
    return msg


def with_hand(**change):
    h = hand_json()
    h.update(change)
    return frame_json(hands=[h])


# --------------------------------------------------------------------------- parsing: each bad input, its reason

def _bad_world():
    h = hand_json()
    h['world'][5] = 2.0
    return frame_json(hands=[h])


def _landmark(value, index=0):
    h = hand_json()
    h['landmarks'][index] = value
    return frame_json(hands=[h])


BAD_FRAMES = {
    'landmarks of 62 numbers': (with_hand(landmarks=hand_json()['landmarks'][:62]), 'wrong_length'),
    'world of 64 numbers': (with_hand(world=hand_json()['world'] + [0.0]), 'wrong_length'),
    'a null landmark (NaN after JSON.stringify)': (_landmark(None), 'non_finite'),
    'an infinite landmark (1e999)': (_landmark(math.inf), 'non_finite'),
    'a string landmark': (_landmark('0.5'), 'bad_message'),
    'a boolean landmark': (_landmark(True), 'bad_message'),
    'a landmark 3 image sizes out of the frame': (_landmark(3.0), 'absurd_value'),
    'a metric landmark 2 m from the hand': (_bad_world(), 'absurd_value'),
    'a hand 1 mm large': (with_hand(world=[v * 0.01 for v in hand_json()['world']]), 'absurd_value'),
    'score 1.5': (with_hand(score=1.5), 'absurd_value'),
    'score NaN (null)': (with_hand(score=None), 'non_finite'),
    'handedness "Up"': (with_hand(label='Up'), 'bad_handedness'),
    'three hands': (frame_json(hands=[hand_json()] * 3), 'too_many_hands'),
    'width 0': (frame_json(width=0), 'bad_image_size'),
    'height 5000': (frame_json(height=5000), 'bad_image_size'),
    'width 640.5': (frame_json(width=640.5), 'bad_image_size'),
    'capture_ms a string': (frame_json(capture_ms='now'), 'bad_message'),
    'capture_ms inf': (frame_json(capture_ms=math.inf), 'non_finite'),
    'seq a float': (frame_json(seq=1.5), 'bad_message'),
    'hands not a list': (frame_json(hands={'a': 1}), 'bad_message'),
    'a hand not an object': (frame_json(hands=[[1, 2, 3]]), 'bad_message'),
    'no world landmarks': (frame_json(hands=[{k: v for k, v in hand_json().items() if k != 'world'}]),
                           'bad_message'),
}


@pytest.mark.parametrize('case', list(BAD_FRAMES))
def test_each_bad_frame_is_rejected_with_its_reason(case):
    msg, reason = BAD_FRAMES[case]
    with pytest.raises(FrameRejected) as e:
        parse_frame(msg)
    assert e.value.reason == reason, e.value


def test_a_good_frame_parses_to_pixels_and_anatomical_handedness():
    f = parse_frame(frame_json(seq=7, capture_ms=123.5))
    assert (f.seq, f.capture_ms, f.width, f.height) == (7, 123.5, W, H)
    raw = raw_hands(f)
    assert len(raw) == 1 and raw[0].handedness == 'right'            # "Left" of an unmirrored frame
    assert np.allclose(raw[0].image_points, INTR.project(fx.camera_points(POSE, fx.make_hand(0.3))))


@pytest.mark.parametrize('text, reason', [
    ('{"type": "frame", "seq": NaN}', 'not_json'),
    ('{"type": "frame", "x": Infinity}', 'not_json'),
    ('not json at all', 'not_json'),
    (b'\xff\xfe\x00garbage', 'not_json'),
    ('[1, 2, 3]', 'bad_message'),
    ('"frame"', 'bad_message'),
    ('{"x": "' + 'a' * MAX_MESSAGE_BYTES + '"}', 'too_large'),
])
def test_undecodable_messages_are_rejected(text, reason):
    with pytest.raises(FrameRejected) as e:
        decode_message(text)
    assert e.value.reason == reason


# --------------------------------------------------------------------------- clock, rate, slot

def test_clock_offset_from_the_lowest_round_trip_ping():
    clock = ClockSync(window=10)
    offset = 12_345.0            # the page's clock is ahead by this (ms)
    for i, (up, down) in enumerate([(40.0, 2.0), (1.0, 1.0), (3.0, 30.0)]):
        t0 = 1000.0 * (i + 1)
        ping = clock.ping(t0)
        clock.pong({'type': 'pong', 'id': ping['id'], 'browser_ms': t0 + up + offset}, t0 + up + down)
    assert clock.rtt_ms == pytest.approx(2.0)
    assert clock.offset_ms == pytest.approx(offset, abs=1e-9)      # symmetric 1 + 1 ms: exact
    assert clock.to_server_ms(50_000.0 + offset) == pytest.approx(50_000.0)


@pytest.mark.parametrize('pong, reason', [
    ({'id': 999, 'browser_ms': 1.0}, 'bad_message'),          # a ping never sent
    ({'id': 1, 'browser_ms': None}, 'non_finite'),
    ({'id': 1, 'browser_ms': 'x'}, 'bad_message'),
    ({'id': True, 'browser_ms': 1.0}, 'bad_message'),
])
def test_bad_pongs_are_rejected(pong, reason):
    clock = ClockSync()
    clock.ping(0.0)
    with pytest.raises(FrameRejected) as e:
        clock.pong(pong, 5.0)
    assert e.value.reason == reason
    assert not clock.known


def test_a_pong_after_the_round_trip_limit_is_no_clock_sample():
    clock = ClockSync(max_rtt_ms=2000.0)
    ping = clock.ping(0.0)
    with pytest.raises(FrameRejected) as e:
        clock.pong({'id': ping['id'], 'browser_ms': 1.0}, 2500.0)
    assert e.value.reason == 'slow_pong' and not clock.known


def test_token_bucket_allows_the_burst_then_the_rate():
    b = TokenBucket(rate=10.0, burst=5)
    assert sum(b.allow(0.0) for _ in range(20)) == 5
    assert sum(b.allow(1.0) for _ in range(20)) == 5             # 10 tokens earned, capped at the burst
    assert [b.allow(1.0 + 0.1 * i) for i in range(1, 6)] == [True] * 5


def test_slot_one_driver_at_a_time_and_token_where_remote():
    slot = OperatorSlot()
    assert slot.claim(1, False) == (True, 'driving')
    granted, why = slot.claim(2, False)
    assert not granted and 'page 1 drives' in why
    assert not slot.release(2) and slot.release(1)
    assert slot.claim(2, False)[0]
    remote = OperatorSlot(require_token=True)
    granted, why = remote.claim(1, has_token=False)
    assert not granted and 'access_token' in why
    assert remote.claim(1, has_token=True)[0]


# --------------------------------------------------------------------------- the operator

class Clock:
    """The server's wall clock, set by the test."""

    def __init__(self, t: float = 1_000_000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


OFFSET_MS = 5_000.0               # page clock - server clock


class Page:
    """A page of the operator: synchronised, sends frames captured at server time ``t`` (page clock)."""

    def __init__(self, op: BrowserOperator, clock: Clock, client: int = 1, has_token: bool = False) -> None:
        self.op, self.clock, self.client = op, clock, client
        self.role = op.connect(client, has_token)
        self.seq = 0

    def sync(self) -> None:
        ping = self.op.ping(self.client)
        self.op.message(self.client, json.dumps({'type': 'pong', 'id': ping['id'],
                                                 'browser_ms': self.clock.t * 1e3 + OFFSET_MS}))

    def send(self, age_s: float = 0.03, **over) -> dict | None:
        self.seq += 1
        msg = frame_json(seq=self.seq, capture_ms=(self.clock.t - age_s) * 1e3 + OFFSET_MS)
        msg.update(over)
        return self.op.message(self.client, json.dumps(msg))


@pytest.fixture
def operator():
    clock = Clock()
    published, released = [], []
    op = BrowserOperator(OperateConfig(hfov_deg=HFOV, max_rate_hz=60.0, burst=10, max_age_s=0.5),
                         HandDetector(DetectorConfig(hands='right'), landmarks_from_elsewhere=True),
                         published.append, lambda: released.append(clock.t), clock)
    return op, clock, published, released


def test_accepted_frames_become_the_detectors_hand_detection(operator):
    op, clock, published, _ = operator
    page = Page(op, clock)
    assert page.role['role'] == 'driver'
    page.send()
    assert op.rejected['no_clock'] == 1 and not published          # the page's clock is not known yet
    page.sync()
    for _ in range(3):
        clock.t += 1 / 30
        page.send(age_s=0.04)
    assert len(published) == 3 and op.accepted == 3
    acc = published[-1]
    assert acc.stamp_s == pytest.approx(clock.t - 0.04, abs=1e-6)   # capture time on the server clock
    (r,) = acc.results
    assert r.state == STATE_TRACKING and r.handedness == 'right' and r.pose_source == POSE_SOURCE_RGB
    # RGB-only wrist pose from the metric landmarks and the stated field of view: the pose the hand was made at
    assert np.linalg.norm(r.wrist_pose[:3, 3] - POSE[:3, 3]) < 0.01
    assert rotation_angle_deg(r.wrist_pose[:3, :3], POSE[:3, :3]) < 3.0
    msg = to_msg(r, HandDetection().header, 'browser')
    assert msg.camera_id == 'browser' and msg.state == HandDetection.STATE_TRACKING
    assert np.all(np.isfinite(msg.keypoints_wrist)) and len(msg.keypoints_image) == 42
    assert op.latency_ms.summary()['median'] == pytest.approx(40.0, abs=1e-3)


def test_a_frame_without_hands_is_a_lost_hand(operator):
    op, clock, published, _ = operator
    page = Page(op, clock)
    page.sync()
    page.send(hands=[])
    assert published[-1].results[0].state == STATE_LOST


@pytest.mark.parametrize('age_s, reason', [(0.6, 'stamp_in_past'), (-0.2, 'stamp_in_future')])
def test_stale_and_future_stamps_are_rejected_after_the_clock_offset(operator, age_s, reason):
    op, clock, published, _ = operator
    page = Page(op, clock)
    page.sync()
    page.send(age_s=age_s)
    assert op.rejected[reason] == 1 and not published
    page.send(age_s=0.02)                                           # a good frame after it passes
    assert len(published) == 1


def test_a_repeated_or_older_stamp_is_out_of_order(operator):
    op, clock, published, _ = operator
    page = Page(op, clock)
    page.sync()
    page.send(age_s=0.02)
    page.send(age_s=0.02)                                           # same capture time again
    page.send(age_s=0.05)
    assert op.rejected['out_of_order'] == 2 and len(published) == 1


def test_a_flood_is_rate_limited(operator):
    op, clock, published, _ = operator
    page = Page(op, clock)
    page.sync()
    for _ in range(200):                                            # 200 frames within 0.2 s
        clock.t += 0.001
        page.send(age_s=0.0005)
    assert len(published) == 10 + 11             # the burst, then 60 Hz over the 0.199 s from first to last
    assert op.rejected['rate_limited'] == 200 - len(published)


def test_a_second_page_watches_until_the_driver_goes(operator):
    op, clock, published, released = operator
    first, second = Page(op, clock, 1), Page(op, clock, 2)
    assert second.role['role'] == 'watcher' and 'page 1 drives' in second.role['message']
    first.sync()
    second.sync()
    second.send()
    assert op.rejected['not_driver'] == 1 and not published
    assert op.message(2, '{"type": "claim"}')['role'] == 'watcher'
    op.disconnect(1)
    assert released == [clock.t]                                   # the node reports the hand lost: robot holds
    op.disconnect(2)
    assert released == [clock.t]                                   # a watcher leaving releases nothing
    third = Page(op, clock, 3)
    assert third.role['role'] == 'driver'


def test_claim_after_the_driver_left(operator):
    op, clock, published, _ = operator
    Page(op, clock, 1)
    second = Page(op, clock, 2)
    op.disconnect(1)
    assert op.message(2, '{"type": "claim"}')['role'] == 'driver'
    second.sync()
    second.send()
    assert len(published) == 1


def test_remote_viewer_needs_the_token_to_drive():
    clock = Clock()
    op = BrowserOperator(OperateConfig(require_token=True),
                         HandDetector(DetectorConfig(), landmarks_from_elsewhere=True), lambda a: None,
                         lambda: None, clock)
    page = Page(op, clock, 1, has_token=False)
    assert page.role['role'] == 'watcher' and 'access_token' in page.role['message']
    assert Page(op, clock, 2, has_token=True).role['role'] == 'driver'


def test_garbage_never_raises_and_is_counted(operator):
    op, clock, published, _ = operator
    page = Page(op, clock)
    page.sync()
    rng = np.random.default_rng(3)
    junk = [b'', b'\x00' * 10, '{}', '{"type": 5}', '{"type": "frame"}', '[[[[]]]]', 'null', '1e999',
            json.dumps({'type': 'frame', 'seq': 1, 'capture_ms': 1, 'width': 640, 'height': 480, 'hands': [None]})]
    junk += [bytes(rng.integers(0, 256, int(n), dtype=np.uint8)) for n in rng.integers(1, 200, 30)]
    for text in junk:
        assert op.message(1, text) is None
    assert op.rejected.total == len(junk) and not published
    page.send(age_s=0.01)
    assert len(published) == 1                                      # still serving


def test_the_detector_without_mediapipe_refuses_images():
    det = HandDetector(DetectorConfig(), landmarks_from_elsewhere=True)
    assert det.mediapipe is None
    with pytest.raises(RuntimeError, match='assemble'):
        det.process(np.zeros((48, 64, 3), np.uint8), 0.0)
    det.close()


def test_config_limits():
    for bad in ({'max_rate_hz': 0}, {'burst': 0}, {'max_age_s': 0}, {'hfov_deg': 5}, {'hfov_deg': 175}):
        with pytest.raises(ValueError):
            OperateConfig(**bad)


# --------------------------------------------------------------------------- over real sockets (tornado, no ROS)

@pytest.fixture
def server():
    """A real WebServer with a browser operator on a free loopback port; its ``released`` calls are listed."""
    released, published = [], []

    def make(access_token=''):
        op = BrowserOperator(OperateConfig(), HandDetector(DetectorConfig(), landmarks_from_elsewhere=True),
                             published.append, lambda: released.append(1), time.time)
        srv = WebServer(SceneModel(), PreviewStore(), port=0, log=lambda lvl, m: None, access_token=access_token,
                        operate=op, operate_page={'model': 'lite'})
        srv.start()
        servers.append(srv)
        return srv
    servers = []
    yield make, released, published
    for s in servers:
        s.stop()


def _ws(srv, path='/ws/operate', **kw):
    return websocket.create_connection(f'ws://127.0.0.1:{srv.port}{path}', timeout=10, **kw)


def _recv_type(ws, kind):
    while True:
        msg = json.loads(ws.recv())
        if msg['type'] == kind:
            return msg


def test_operate_is_off_unless_configured():

    srv = WebServer(SceneModel(), PreviewStore(), port=0, log=lambda lvl, m: None)
    srv.start()
    try:
        for path in ('/operate', '/api/operate'):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(f'http://127.0.0.1:{srv.port}{path}', timeout=10)
            assert e.value.code == 404
    finally:
        srv.stop()


def test_page_and_mediapipe_files_are_served_locally(server):
    make, _, _ = server
    srv = make()
    base = f'http://127.0.0.1:{srv.port}'
    r = urllib.request.urlopen(base + '/operate', timeout=10)
    assert "'wasm-unsafe-eval'" in r.headers['Content-Security-Policy']
    srcs = re.findall(r'src="([^"]+)"', r.read().decode())
    assert '/assets/vendor/mediapipe_hands/hands.js' in srcs and all(s.startswith('/') for s in srcs)
    for name in ('hands.js', 'hands.binarypb', 'hand_landmark_full.tflite', 'hands_solution_simd_wasm_bin.wasm',
                 'hands_solution_packed_assets.data'):
        assert urllib.request.urlopen(f'{base}/assets/vendor/mediapipe_hands/{name}', timeout=10).status == 200
    assert json.loads(urllib.request.urlopen(base + '/api/operate', timeout=10).read())['model'] == 'lite'


def test_one_page_drives_over_real_sockets_and_leaving_releases(server):
    make, released, _ = server
    srv = make()
    first = _ws(srv)
    assert _recv_type(first, 'role')['role'] == 'driver'
    second = _ws(srv)
    assert _recv_type(second, 'role')['role'] == 'watcher'
    ping = _recv_type(first, 'ping')                      # the server starts the clock pings itself
    first.send(json.dumps({'type': 'pong', 'id': ping['id'], 'browser_ms': time.time() * 1e3}))
    first.close()
    deadline = time.monotonic() + 10
    while not released and time.monotonic() < deadline:
        time.sleep(0.02)
    assert released == [1]
    second.send('{"type": "claim"}')
    assert _recv_type(second, 'role')['role'] == 'driver'
    second.close()


def test_operate_needs_the_token_when_one_is_set(server):
    make, _, _ = server
    srv = make(access_token='s3cret')
    with pytest.raises(websocket.WebSocketBadStatusException) as e:
        _ws(srv)
    assert e.value.status_code == 403
    ws = _ws(srv, '/ws/operate?token=s3cret')
    assert _recv_type(ws, 'role')['role'] == 'driver'
    ws.close()
