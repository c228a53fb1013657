"""The web viewer as a real process on real DDS, watched by real headless Chromium sessions.

One viewer process shows the handover scene (config/scenes/handover.yaml: two
UR5 + Allegro robots, ``robot0`` at the origin, ``robot1`` at y = 0.8 m, a
table and a baton) and ``operator0``; the test process publishes their
joint states, an operator hand, a JPEG preview and diagnostics from a
TopicProbe (real publishers), and reads what the browsers show (the three.js
scene state and screenshots, saved under ``$ANYTELEOP_ARTIFACTS/web``).
"""
from __future__ import annotations

import json
import math
import socket
import time
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET

import cv2
import numpy as np
import psutil
import pytest
from anyteleop_msgs.msg import ObjectPoses, OperatorHand
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseStamped
from PIL import Image
from sensor_msgs.msg import CompressedImage, JointState
from std_srvs.srv import Trigger

from anyteleop_ros.node_common import QOS_PREVIEW, matrix_to_pose, parse_diagnostic_values
from anyteleop_core.robots import compose_urdf, load_robot_config
from anyteleop_ros.testing import TopicProbe, wait_for
from anyteleop_core.transforms import make_transform, rpy_to_matrix
from anyteleop_web import hand_skeleton

pytestmark = [pytest.mark.graph, pytest.mark.browser]

JOINTS = [j.get('name') for j in ET.fromstring(compose_urdf(load_robot_config('ur5_allegro'))).findall('joint')
          if j.get('type') != 'fixed']
WRIST = '/meshcat/robots/robot0/links/wrist_3_link_0'
VIEWPORT = {'width': 960, 'height': 640}


def synthetic_hand() -> np.ndarray:
    """21 plausible wrist-frame keypoints (m): fingers along +z, spread along y."""
    kp = np.zeros((21, 3))
    for f, y in enumerate((0.04, 0.025, 0.0, -0.02, -0.038)):
        for j in range(4):
            kp[1 + 4 * f + j] = (0.01 * j, y, 0.03 + 0.025 * (j + 1) if f else 0.02 + 0.02 * j)
    return kp


class Feeder:
    """Real publishers: joint states (50 Hz), an operator hand (30 Hz), a preview (10 Hz), diagnostics (2 Hz)."""

    def __init__(self, probe: TopicProbe, robots: list[str]) -> None:
        self.probe = probe
        self.node = probe.node
        self.q = {r: dict.fromkeys(JOINTS, 0.0) for r in robots}
        self.active = set(robots)
        self.pubs = {r: probe.publisher(f'/{r}/joint_states', JointState) for r in robots}
        self.hand_pub = probe.publisher('/operator0/operator_hand', OperatorHand)
        self.preview_pub = probe.publisher('/operator0/cam0/hand_preview/compressed', CompressedImage, QOS_PREVIEW)
        self.diag_pub = probe.publisher('/diagnostics', DiagnosticArray)
        img = np.zeros((240, 320, 3), np.uint8)
        img[:, :160] = (0, 200, 0)            # BGR: green left half
        img[:, 160:] = (200, 0, 0)            # blue right half
        for u, v in ((60, 60), (100, 120), (240, 80)):
            cv2.circle(img, (u, v), 6, (255, 255, 255), -1)
        self.jpeg = cv2.imencode('.jpg', img)[1].tobytes()
        self.hand = synthetic_hand()
        self.timers = [self.node.create_timer(0.02, self._joints), self.node.create_timer(1 / 30, self._hand),
                       self.node.create_timer(0.1, self._preview), self.node.create_timer(0.5, self._diag)]

    def _joints(self) -> None:
        stamp = self.node.get_clock().now().to_msg()
        for r in list(self.active):
            m = JointState()
            m.header.stamp = stamp
            m.name = list(self.q[r])
            m.position = [float(v) for v in self.q[r].values()]
            self.pubs[r].publish(m)

    def _hand(self) -> None:
        m = OperatorHand()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.header.frame_id = 'operator0/operator'
        m.operator_id, m.handedness, m.camera_id = 'operator0', 'right', 'cam0'
        m.state = OperatorHand.STATE_TRACKING
        m.keypoints_wrist = [float(v) for v in self.hand.reshape(-1)]
        m.wrist_pose.orientation.w = 1.0
        m.confidence = 0.9
        m.calibration_state = OperatorHand.CALIBRATION_IN_PROGRESS
        m.calibration_progress = 0.4
        m.calibration_residual_deg = 1.5
        self.hand_pub.publish(m)

    def _preview(self) -> None:
        m = CompressedImage()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.format = 'jpeg'
        m.data = self.jpeg
        self.preview_pub.publish(m)

    def _diag(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        for name, module, vals in (('/operator0/cam0_detector', 'detection',
                                    {'rate_hz': '29.5', 'proc_ms_median': '11.2', 'input_age_ms_median': '15.3'}),
                                   ('/robot0/motion_node', 'motion', {'rate_hz': '120.0', 'proc_ms_median': '1.7'})):
            st = DiagnosticStatus(name=name, hardware_id=module, message='ok')
            st.values = [KeyValue(key=k, value=v) for k, v in vals.items()]
            arr.status.append(st)
        self.diag_pub.publish(arr)

    def publish_once(self, robot: str, names: list[str], positions: list[float]) -> None:
        m = JointState()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.name, m.position = names, positions
        self.pubs[robot].publish(m)


@pytest.fixture(scope='module')
def graph(tmp_path_factory, viewer_factory, artifacts):
    tmp = tmp_path_factory.mktemp('web')
    probe = TopicProbe('web_test')
    probe.subscribe('/diagnostics', DiagnosticArray)
    # robots, base poses (robot1 at y = 0.8 m), table and the baton from the handover scene file
    viewer = viewer_factory(tmp, {'scene_file': 'config/scenes/handover.yaml', 'operators': ['operator0'],
                                'stale_timeout_s': 1.5, 'hide_axes': True})
    feeder = Feeder(probe, ['robot0', 'robot1'])
    try:
        probe.wait_for_subscribers('/robot0/joint_states', 1, timeout=20)
        yield viewer, probe, feeder
    finally:
        for t in feeder.timers:
            t.cancel()
        viewer.proc.stop()
        (artifacts / 'web_viewer.log').write_text('\n'.join(viewer.proc.lines()) + '\n')
        probe.close()


def wait_page(page, js: str, timeout_s: float = 30.0, what: str = '') -> None:
    """page.wait_for_function, failing with a message naming what was awaited."""
    try:
        page.wait_for_function(js, timeout=timeout_s * 1e3, polling=100)
    except Exception as e:  # playwright's TimeoutError
        raise AssertionError(f'browser: timed out after {timeout_s} s waiting for {what or js}') from e


def get_json(url: str, timeout: float = 5.0) -> dict:
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return json.loads(r.read())


def open_viewer(browser, url: str, page: str = 'viewer'):
    # a separate browser session (own cookies, storage); bypass_csp: playwright's wait_for_function
    # evaluates its predicate with eval(), which the pages' Content-Security-Policy forbids
    ctx = browser.new_context(viewport=VIEWPORT, bypass_csp=True)
    pg = ctx.new_page()
    pg.goto(url + page)
    wait_page(pg, f"window.anyteleop && anyteleop.hasObject('{WRIST}') && anyteleop.renderedSeq > 0",
              60, 'the robot scene in the browser')
    return ctx, pg


def next_frames(pg, n: int = 2) -> None:
    pg.evaluate(f"new Promise(r => {{ let k = {n}; const f = () => (--k ? requestAnimationFrame(f) : r()); "
                "requestAnimationFrame(f); })")


def world_pos(pg, path: str) -> np.ndarray | None:
    m = pg.evaluate(f"anyteleop.worldMatrix('{path}')")
    return None if m is None else np.array(m[12:15])


def wait_pose(pg, path: str, p: np.ndarray, tol: float = 2e-3, timeout_s: float = 20.0, what: str = '') -> None:
    close = ' && '.join(f'Math.abs(m[{12 + i}] - {p[i]}) < {tol}' for i in range(3))
    js = f"(() => {{ const m = anyteleop.worldMatrix('{path}'); return m !== null && {close}; }})()"
    wait_page(pg, js, timeout_s, what or f'{path} at {np.round(p, 4)}')


def settled_pos(pg, path: str, timeout_s: float = 20.0) -> np.ndarray:
    """The position once two reads 0.3 s apart agree (the feeder republishes the same joint state)."""
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        p = world_pos(pg, path)
        if p is not None and last is not None and np.allclose(p, last, atol=1e-7):
            return p
        last = p
        time.sleep(0.3)
    raise AssertionError(f'{path} did not settle within {timeout_s} s')


def pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert('RGB'), dtype=np.int16)


def changed_fraction(a: np.ndarray, b: np.ndarray, box: dict) -> float:
    x0, y0, x1, y1 = (int(round(box[k])) for k in ('x0', 'y0', 'x1', 'y1'))
    da = np.abs(a[y0:y1, x0:x1] - b[y0:y1, x0:x1]).max(axis=2)
    return float((da > 30).mean()) if da.size else 0.0


# ----------------------------------------------------------------------------- the robot is rendered

def test_robot_is_rendered(graph, browser, artifacts):
    viewer, _, _ = graph
    ctx, pg = open_viewer(browser, viewer.url)
    try:
        for r in ('robot0', 'robot1'):          # joint states arrive: no "stale" marker
            wait_page(pg, f"anyteleop.viewer.scene_tree.children.meshcat.children.robots.children.{r}"
                          ".children.stale.object.visible === false", 20, f'{r} not marked stale')
        next_frames(pg)
        shot = artifacts / 'robot_rendered.png'
        pg.screenshot(path=str(shot))
        box = pg.evaluate("anyteleop.screenBox('/meshcat/robots/robot0/links')")
        assert box is not None and box['x1'] - box['x0'] > 40 and box['y1'] - box['y0'] > 40, box
        # the same view with the robots hidden in this browser only = the background behind them
        pg.evaluate("anyteleop.setVisible('/meshcat/robots', false)")
        next_frames(pg)
        bg = artifacts / 'robot_hidden_background.png'
        pg.screenshot(path=str(bg))
        frac = changed_fraction(pixels(shot), pixels(bg), box)
        assert frac > 0.05, f'only {frac:.1%} of the robot box differs from the background ({shot}, {bg})'
        errors = pg.evaluate('anyteleop.errors')
        assert errors == 0
    finally:
        ctx.close()


# ----------------------------------------------------------------------------- two sessions, late joiner

def test_two_sessions_see_joint_change_and_late_joiner_gets_scene(graph, browser, artifacts):
    viewer, _, feeder = graph
    feeder.q['robot0']['shoulder_pan_joint'] = 0.0
    feeder.q['robot0']['elbow_joint'] = 0.6
    sessions = [open_viewer(browser, viewer.url) for _ in range(2)]
    try:
        # the commanded pose (elbow 0.6 rad, shoulder pan 0) as session 1 shows it
        ref = settled_pos(sessions[0][1], WRIST)
        for i, (_, pg) in enumerate(sessions):
            wait_pose(pg, WRIST, ref, what=f'session {i + 1}: the wrist before the change')
            next_frames(pg)
            pg.screenshot(path=str(artifacts / f'session{i + 1}_before.png'))
        # shoulder pan +90 deg: every link of robot0 (base at the origin) turns 90 deg about world z
        feeder.q['robot0']['shoulder_pan_joint'] = math.pi / 2
        expected = np.array([-ref[1], ref[0], ref[2]])
        for i, (_, pg) in enumerate(sessions):
            wait_pose(pg, WRIST, expected, what=f'session {i + 1}: the wrist after shoulder pan +90 deg')
            next_frames(pg)
            pg.screenshot(path=str(artifacts / f'session{i + 1}_after.png'))
        box = sessions[0][1].evaluate("anyteleop.screenBox('/meshcat/robots/robot0/links')")
        for i in range(2):
            frac = changed_fraction(pixels(artifacts / f'session{i + 1}_before.png'),
                                    pixels(artifacts / f'session{i + 1}_after.png'),
                                    {'x0': 0, 'y0': 0, 'x1': VIEWPORT['width'], 'y1': VIEWPORT['height']})
            assert frac > 0.002, f'session {i + 1}: the screenshots before/after the move are the same'
        assert box is not None
        # a window opened now gets the whole current scene, the moved robot included
        ctx3, pg3 = open_viewer(browser, viewer.url)
        try:
            wait_pose(pg3, WRIST, expected, timeout_s=10, what='late joiner: the moved wrist')
            assert pg3.evaluate("anyteleop.hasObject('/meshcat/robots/robot1/links/base_link_0')")
            next_frames(pg3)
            pg3.screenshot(path=str(artifacts / 'late_joiner.png'))
        finally:
            ctx3.close()
        status = get_json(viewer.url + 'api/status')
        assert status['viewer']['clients'] >= 2
    finally:
        feeder.q['robot0']['shoulder_pan_joint'] = 0.0
        for ctx, _ in sessions:
            ctx.close()


# ----------------------------------------------------------------------------- status page

def test_status_page_shows_camera_image_rates_tracking_and_hand(graph, browser, artifacts):
    viewer, _, _ = graph
    ctx = browser.new_context(viewport={'width': 1400, 'height': 900}, bypass_csp=True)
    pg = ctx.new_page()
    try:
        pg.goto(viewer.url + 'operator/operator0')
        wait_page(pg, "(() => { const i = document.getElementById('preview-operator0-cam0'); "
                      "return i !== null && i.naturalWidth === 320 && i.naturalHeight === 240; })()",
                  30, 'the MJPEG camera preview')
        for node, rate in (('/operator0/cam0_detector', '29.5'), ('/robot0/motion_node', '120.0')):
            wait_page(pg, f"(() => {{ const r = document.querySelector(\"tr[data-node='{node}'] td.rate\"); "
                          f"return r !== null && r.textContent === '{rate}'; }})()", 20, f'{node} rate {rate} Hz')
        wait_page(pg, "document.querySelector(\"tr[data-node='/web_viewer'] td.rate\") !== null", 20,
                  "the viewer's own diagnostics row")
        wait_page(pg, "document.getElementById('tracking-operator0').textContent === 'tracking'", 20, 'tracking state')
        wait_page(pg, "document.getElementById('calib-operator0').textContent.startsWith('in_progress 40 %')", 20,
                  'calibration progress 40 %')
        wait_page(pg, "document.getElementById('latency-legend').textContent.includes('/operator0/cam0_detector')",
                  20, 'the latency plot legend')
        pg.screenshot(path=str(artifacts / 'status_page.png'))
        img_shot = artifacts / 'status_camera_preview.png'
        pg.locator('#preview-operator0-cam0').screenshot(path=str(img_shot))
        px = pixels(img_shot)
        h, w = px.shape[:2]
        left = px[h // 4: 3 * h // 4, w // 20: w // 2 - w // 10].reshape(-1, 3).mean(axis=0)
        right = px[h // 4: 3 * h // 4, w // 2 + w // 10: w - w // 20].reshape(-1, 3).mean(axis=0)
        assert left[1] > 150 and left[0] < 60 and left[2] < 60, f'left half not green: {left}'
        assert right[2] > 150 and right[0] < 60 and right[1] < 60, f'right half not blue: {right}'
        # the hand skeleton in the 3D view of the same page, where the operator anchor puts it
        wait_page(pg, "window.anyteleop && anyteleop.hasObject('/meshcat/operators/operator0/hand/joint_12')", 30,
                  'the hand skeleton')
        kp12 = hand_skeleton.keypoints_in_world(synthetic_hand().reshape(-1), hand_skeleton.DEFAULT_WRIST_IN_OPERATOR,
                                                hand_skeleton.DEFAULT_ANCHOR)[12]
        wait_pose(pg, '/meshcat/operators/operator0/hand/joint_12', kp12, what='middle fingertip sphere')
        assert pg.evaluate("anyteleop.viewer.scene_tree.children.meshcat.children.operators.children.operator0"
                           ".children.hand.object.visible")
        status = get_json(viewer.url + 'api/status')
        op = status['operators'][0]
        assert op['operator'] == 'operator0' and op['cameras'] == ['cam0']
        assert status['previews']['operator0/cam0']['rate_hz'] > 0
    finally:
        ctx.close()


# ----------------------------------------------------------------------------- objects and targets

def test_objects_and_wrist_target_follow_their_topics(graph, browser, artifacts):
    viewer, probe, _ = graph
    objects = probe.publisher('/scene/object_poses', ObjectPoses)
    target = probe.publisher('/robot1/wrist_target', PoseStamped)
    ctx, pg = open_viewer(browser, viewer.url)
    try:
        assert pg.evaluate("anyteleop.hasObject('/meshcat/table') && anyteleop.hasObject('/meshcat/objects/baton')")
        T_baton = make_transform(rpy_to_matrix(0.3, 0.0, 0.5), [0.45, 0.35, 0.2])
        T_goal = make_transform(None, [0.45, 0.62, 0.3])
        T_wrist = make_transform(rpy_to_matrix(0.0, 1.0, 0.0), [0.4, -0.1, 0.3])     # robot1 base frame
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            msg = ObjectPoses(names=['baton', 'target'], poses=[matrix_to_pose(T_baton, Pose()),
                                                                matrix_to_pose(T_goal, Pose())])
            msg.header.frame_id = 'world'
            objects.publish(msg)
            ps = PoseStamped()
            ps.header.frame_id = 'robot1/base_link'
            ps.header.stamp = probe.node.get_clock().now().to_msg()
            matrix_to_pose(T_wrist, ps.pose)
            target.publish(ps)
            seen = pg.evaluate("""(() => { const a = anyteleop, b = a.worldMatrix('/meshcat/objects/baton'),
                t = a.worldMatrix('/meshcat/robots/robot1/target');
                const n = a.viewer.scene_tree.children.meshcat.children.robots.children.robot1.children.target;
                return {b, t, visible: n.object.visible, marker: a.hasObject('/meshcat/objects/target')}; })()""")
            if seen['b'] is not None and np.allclose(seen['b'][12:15], T_baton[:3, 3], atol=1e-4) and \
                    seen['t'] is not None and np.allclose(seen['t'][12:15], T_wrist[:3, 3] + [0, 0.8, 0], atol=1e-4) \
                    and seen['visible'] and seen['marker']:
                next_frames(pg)
                pg.screenshot(path=str(artifacts / 'objects_and_target.png'))
                break
            time.sleep(0.1)
        assert seen['b'] is not None and seen['t'] is not None, seen
        m = np.array(seen['b']).reshape(4, 4).T
        assert np.allclose(m, T_baton, atol=1e-4), 'the baton is not where /scene/object_poses puts it'
        t = np.array(seen['t']).reshape(4, 4).T
        assert np.allclose(t[:3, :3], T_wrist[:3, :3], atol=1e-4)
        assert np.allclose(t[:3, 3], T_wrist[:3, 3] + [0, 0.8, 0], atol=1e-4)
        assert seen['visible'], 'the wrist target triad is hidden'
        assert seen['marker'], 'the unknown "target" pose got no marker'
    finally:
        ctx.close()
        probe.node.destroy_publisher(objects)
        probe.node.destroy_publisher(target)


# ----------------------------------------------------------------------------- episode buttons

def test_episode_buttons_absent_then_present_service(graph, browser):
    viewer, probe, _ = graph
    req = urllib.request.Request(viewer.url + 'api/episode/start', method='POST', headers={'X-Anyteleop-Action': '1'})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=5)
    assert e.value.code == 503 and 'not available' in json.loads(e.value.read())['message']
    # without the custom header (what a cross-site form post would send): refused
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(urllib.request.Request(viewer.url + 'api/episode/start', method='POST', data=b''),
                               timeout=5)
    assert e.value.code == 403
    calls = []

    def handle(request, response):
        calls.append(1)
        response.success, response.message = True, f'episode {len(calls)} started'
        return response
    srv = probe.node.create_service(Trigger, '/scene/start_episode', handle)
    ctx = browser.new_context(viewport={'width': 1400, 'height': 900}, bypass_csp=True)
    pg = ctx.new_page()
    try:
        pg.goto(viewer.url + 'status')
        wait_for(lambda: get_json(viewer.url + 'api/status')['services'].get('start'), 20,
                 'the viewer seeing /scene/start_episode', viewer.proc)
        pg.click('#episode-start')
        wait_page(pg, "document.getElementById('episode-msg').textContent === 'episode 1 started'", 15,
                  'the service reply on the page')
        assert calls == [1]
    finally:
        ctx.close()
        probe.node.destroy_service(srv)


# ----------------------------------------------------------------------------- pages under their CSP

def test_pages_run_under_their_content_security_policy(graph, browser):
    """No CDN, no eval, no inline script: every page works with the policy enforced (no console errors)."""
    viewer, _, _ = graph
    ctx = browser.new_context(viewport=VIEWPORT)            # CSP enforced
    try:
        for path in ('', 'viewer', 'status', 'operator/operator0'):
            pg = ctx.new_page()
            problems: list[str] = []
            pg.on('pageerror', lambda e, out=problems: out.append(f'page error: {e}'))
            pg.on('console', lambda m, out=problems: out.append(m.text) if m.type == 'error' else None)
            pg.on('requestfailed', lambda r, out=problems: out.append(f'request failed: {r.url}'))
            pg.goto(viewer.url + path)
            ready = ("window.anyteleopStatus !== undefined && anyteleopStatus.polls > 1" if path == 'status' else
                     f"window.anyteleop !== undefined && anyteleop.hasObject('{WRIST}') && anyteleop.renderedSeq > 0")
            deadline = time.monotonic() + 60
            while not pg.evaluate(ready) and time.monotonic() < deadline:   # evaluate is not subject to the CSP
                time.sleep(0.2)
            assert pg.evaluate(ready), f'/{path} did not come up under its CSP'
            assert not problems, f'/{path}: {problems}'
            pg.close()
    finally:
        ctx.close()


# ----------------------------------------------------------------------------- bad input

def _viewer_diag(probe: TopicProbe) -> dict:
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == '/web_viewer':
                return parse_diagnostic_values(st)
    return {}


def test_bad_joint_states_are_rejected_and_counted(graph, browser):
    viewer, probe, feeder = graph
    ctx, pg = open_viewer(browser, viewer.url)
    try:
        feeder.active.discard('robot0')            # only the bad messages below reach robot0 for a while
        good = dict(feeder.q['robot0'])
        good['shoulder_pan_joint'] = 0.3
        # unknown joint in the message: the known ones are applied, the unknown one is counted
        for _ in range(3):
            feeder.publish_once('robot0', list(good) + ['bogus_joint'], list(good.values()) + [1.0])
        feeder.publish_once('robot0', ['shoulder_pan_joint', 'elbow_joint'], [0.1])          # lengths differ
        feeder.publish_once('robot0', ['shoulder_pan_joint'], [float('nan')])                 # NaN
        wait_for(lambda: _viewer_diag(probe).get('rejected.unknown_joint', 0) >= 1
                 and _viewer_diag(probe).get('rejected.malformed_joint_state', 0) >= 1
                 and _viewer_diag(probe).get('rejected.non_finite_joint', 0) >= 1, 20,
                 'the three rejections in the viewer diagnostics', viewer.proc)
        robots = {r['robot']: r for r in get_json(viewer.url + 'api/status')['robots']}
        assert 'bogus_joint' in robots['robot0']['unknown_joints']
        # the shoulder pan of the message with the unknown joint was applied; the NaN was not
        wait_page(pg, "(() => { const m = anyteleop.worldMatrix('/meshcat/robots/robot0/links/shoulder_link_0'); "
                      "return m !== null && Math.abs(Math.atan2(m[1], m[0]) - 0.3) < 1e-3; })()", 20,
                  'shoulder pan 0.3 rad applied despite the unknown joint')
        m = pg.evaluate(f"anyteleop.worldMatrix('{WRIST}')")
        assert all(math.isfinite(v) for v in m)
        assert viewer.proc.alive()
    finally:
        feeder.active.add('robot0')
        ctx.close()


def test_robot_disappears_and_browser_disconnects_mid_stream(graph, browser):
    import websocket
    viewer, _, feeder = graph
    ctx, pg = open_viewer(browser, viewer.url)
    try:
        # robot1 vanishes: marked stale (red marker), robot0 keeps moving in the browser
        feeder.active.discard('robot1')
        wait_for(lambda: {r['robot']: r for r in get_json(viewer.url + 'api/status')['robots']}['robot1']['stale'],
                 20, 'robot1 reported stale', viewer.proc)
        wait_page(pg, "anyteleop.viewer.scene_tree.children.meshcat.children.robots.children.robot1"
                      ".children.stale.object.visible === true", 20, "robot1's stale marker shown")
        wait_for(lambda: viewer.log_has('robot1: no joint states for'), 10, 'the stale robot logged', viewer.proc)
        # browsers that go away mid-stream: one drops the TCP connection in the middle of the
        # scene snapshot, one opens a socket and never reads, one MJPEG reader hangs up
        port = viewer.port
        ws1 = websocket.create_connection(f'ws://127.0.0.1:{port}/ws', timeout=10)
        ws1.recv()
        ws1.recv()
        ws1.sock.shutdown(socket.SHUT_RDWR)
        ws1.sock.close()
        stalled = websocket.create_connection(f'ws://127.0.0.1:{port}/ws', timeout=10)
        stalled.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        mj = socket.create_connection(('127.0.0.1', port), timeout=5)
        mj.sendall(f'GET /preview/operator0/cam0.mjpg HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n'.encode())
        mj.recv(2000)
        mj.close()
        # the real browser keeps getting updates
        before = pg.evaluate('anyteleop.batches')
        for k in range(3):
            feeder.q['robot0']['shoulder_pan_joint'] = 0.2 * (k + 1)
            wait_page(pg, "(() => { const m = anyteleop.worldMatrix('/meshcat/robots/robot0/links/shoulder_link_0'); "
                          f"return m !== null && Math.abs(Math.atan2(m[1], m[0]) - {0.2 * (k + 1)}) < 1e-3; }})()",
                      20, f'robot0 moving to {0.2 * (k + 1):.1f} rad while other clients misbehave')
        assert pg.evaluate('anyteleop.batches') > before
        wait_for(lambda: viewer.log_has('gone: connection lost mid-stream') or viewer.log_has('gone: closed'), 20,
                 'the viewer logging the dropped browser', viewer.proc)
        wait_for(lambda: viewer.log_has('preview stream operator0/cam0'), 20, 'the dropped MJPEG logged',
                 viewer.proc)
        stalled.sock.close()
        # robot1 comes back: marker hidden again
        feeder.active.add('robot1')
        wait_page(pg, "anyteleop.viewer.scene_tree.children.meshcat.children.robots.children.robot1"
                      ".children.stale.object.visible === false", 20, "robot1's stale marker hidden again")
        assert viewer.proc.alive()
    finally:
        feeder.q['robot0']['shoulder_pan_joint'] = 0.0
        feeder.active.update({'robot0', 'robot1'})
        ctx.close()


# ----------------------------------------------------------------------------- loopback only

def non_loopback_addresses() -> list[str]:
    out = []
    for addrs in psutil.net_if_addrs().values():
        for a in addrs:
            if a.family not in (socket.AF_INET, socket.AF_INET6):
                continue
            ip = a.address.split('%')[0]
            import ipaddress
            addr = ipaddress.ip_address(ip)
            if not addr.is_loopback and not addr.is_link_local:
                out.append(ip)
    return out


def can_connect(addr: str, port: int) -> bool:
    fam = socket.AF_INET6 if ':' in addr else socket.AF_INET
    s = socket.socket(fam, socket.SOCK_STREAM)
    s.settimeout(2)
    try:
        s.connect((addr, port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def test_not_reachable_on_non_loopback_address_by_default(graph, tmp_path, viewer_factory):
    viewer, _, _ = graph
    addrs = non_loopback_addresses()
    if not addrs:
        pytest.skip('this machine has no non-loopback address to test against')
    listening = [c.laddr for c in psutil.Process(viewer.proc.proc.pid).net_connections('tcp')
                 if c.status == psutil.CONN_LISTEN]
    http = [a for a in listening if a.port == viewer.port]
    assert http and all(a.ip == '127.0.0.1' for a in http), listening
    assert can_connect('127.0.0.1', viewer.port)
    for a in addrs:
        assert not can_connect(a, viewer.port), f'viewer reachable on {a}:{viewer.port}'
    # a loopback viewer refuses requests naming another host (DNS rebinding from a web page)
    req = urllib.request.Request(viewer.url + 'api/status', headers={'Host': f'evil.example:{viewer.port}'})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=5)
    assert e.value.code == 403
    # control: with host 0.0.0.0 (explicit remote access) the same check does see it, and
    # access_token then guards every route
    remote = viewer_factory(tmp_path, {'robots': ['robot0:ur5_allegro'], 'host': '0.0.0.0', 'access_token': 's3cret',
                                     'discover': False}, name='remote_viewer')
    try:
        assert remote.log_has('NOT loopback only')
        v4 = [a for a in addrs if ':' not in a]
        if v4:
            assert can_connect(v4[0], remote.port)
            base = f'http://{v4[0]}:{remote.port}/'
        else:
            base = f'http://127.0.0.1:{remote.port}/'
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(base + 'api/status', timeout=5)
        assert e.value.code == 403
        with urllib.request.urlopen(base + 'api/status?token=s3cret', timeout=5) as r:
            assert r.status == 200
            assert 'anyteleop_token=s3cret' in r.headers.get('Set-Cookie', '')
    finally:
        remote.proc.stop()
