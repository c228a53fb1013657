"""The web server on real sockets (tornado thread) with real WebSocket/HTTP clients; no ROS."""
import concurrent.futures
import json
import re
import socket
import time
import urllib.error
import urllib.request

import numpy as np
import psutil
import pytest
import websocket

from anyteleop_web import meshcat_codec
from anyteleop_web.scene_model import SceneModel
from anyteleop_web.server import STATIC_DIR, WebServer, is_loopback
from anyteleop_web.status import PreviewStore


def T(x):
    M = np.eye(4)
    M[0, 3] = x
    return M


@pytest.fixture
def served():
    scene = SceneModel()
    scene.set_object('/meshcat/box', meshcat_codec.encode_set_object('/meshcat/box', meshcat_codec.mg.Box([1, 1, 1])))
    scene.set_transform('/meshcat/box', T(0))
    previews = PreviewStore()
    logs = []
    srv = WebServer(scene, previews, port=0, preview_rate_hz=50, log=lambda lvl, m: logs.append(m),
                    status=lambda: {'x': 1}, config=lambda: {'camera': {'position': [1, 1, 1]}})
    srv.start()
    yield srv, scene, previews, logs
    srv.stop()


def ws_connect(srv):
    return websocket.create_connection(f'ws://127.0.0.1:{srv.port}/ws', timeout=10)


def recv_until_batch(ws, with_stamps=True):
    """Frames up to and including the next batch that carries stamps (an update)."""
    frames = []
    while True:
        op, data = ws.recv_data()
        frames.append((op, data))
        if op == websocket.ABNF.OPCODE_TEXT:
            msg = json.loads(data)
            if msg['type'] == 'batch' and ('stamps' in msg or not with_stamps):
                return frames, msg


def transforms_of(msg):
    return {c['path']: c['matrix'] for c in msg['cmds'] if c['type'] == 'set_transform'}


def test_is_loopback():
    assert is_loopback('127.0.0.1') and is_loopback('::1') and is_loopback('localhost') and is_loopback('127.5.0.1')
    assert not is_loopback('0.0.0.0') and not is_loopback('192.0.2.2') and not is_loopback('::')


def test_binds_only_the_configured_host(served):
    srv = served[0]
    assert srv.bound == [('127.0.0.1', srv.port)]
    mine = [c.laddr for c in psutil.Process().net_connections('tcp')
            if c.status == psutil.CONN_LISTEN and c.laddr.port == srv.port]
    assert mine and all(a.ip == '127.0.0.1' for a in mine)


def test_two_clients_same_updates_late_joiner_full_scene(served):
    srv, scene, _, _ = served
    a, b = ws_connect(srv), ws_connect(srv)
    try:
        for ws in (a, b):
            assert json.loads(ws.recv())['type'] == 'hello'
            frames, msg = recv_until_batch(ws)
            texts = [json.loads(d) for op, d in frames if op == websocket.ABNF.OPCODE_TEXT]
            assert texts[0]['reset'] is True                       # a new browser starts from scratch
            binaries = [d for op, d in frames if op == websocket.ABNF.OPCODE_BINARY]
            assert [meshcat_codec.decode(x)['path'] for x in binaries] == ['/meshcat/box']
            assert transforms_of(msg)['/meshcat/box'][12] == 0.0
        scene.set_transform('/meshcat/box', T(2.5))
        srv.notify_scene({'robot0': 1234.0})
        for ws in (a, b):
            frames, msg = recv_until_batch(ws)
            assert len(frames) == 1                                # only the change, no objects again
            assert transforms_of(msg) == {'/meshcat/box': list(np.asarray(T(2.5)).T.reshape(16))}
            assert msg['stamps'] == {'robot0': 1234.0}
        c = ws_connect(srv)
        c.recv()
        frames, msg = recv_until_batch(c)
        assert transforms_of(msg)['/meshcat/box'][12] == 2.5 and msg['stamps'] == {}
        assert srv.client_count() == 3
        c.close()
    finally:
        a.close()
        b.close()


def test_a_browser_that_stops_reading_does_not_stall_the_others(served):
    srv, scene, _, logs = served
    big = meshcat_codec.triangle_mesh(np.random.default_rng(0).random((200000, 3)), np.zeros((1, 3), int))
    scene.set_object('/meshcat/big', meshcat_codec.encode_set_object('/meshcat/big', big))   # ~2.4 MB
    stalled = socket.create_connection(('127.0.0.1', srv.port))
    stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stalled.sendall(b'GET /ws HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n'
                    b'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n' % srv.port)
    good = ws_connect(srv)
    try:
        good.recv()
        recv_until_batch(good)
        for k in range(1, 30):
            scene.set_transform('/meshcat/box', T(k))
            srv.notify_scene({'r': float(k)})
            _, msg = recv_until_batch(good)
            assert transforms_of(msg)['/meshcat/box'][12] == k
        # the stalled one got at most its first writes; it is still registered, not blocking anything
        assert srv.client_count() == 2
    finally:
        stalled.close()
        good.close()
    deadline = time.monotonic() + 10
    while srv.client_count() > 0 and time.monotonic() < deadline:
        srv.notify_scene()
        time.sleep(0.05)
    assert srv.client_count() == 0
    assert any('gone' in m for m in logs)


def test_slow_reader_gets_coalesced_updates_and_the_final_state(served):
    srv, scene, _, _ = served
    ws = ws_connect(srv)
    ws.recv()
    recv_until_batch(ws)
    for k in range(200):
        scene.set_transform('/meshcat/box', T(k))
        srv.notify_scene({'r': float(k)})
    last = None
    n = 0
    deadline = time.monotonic() + 10
    while last != 199.0 and time.monotonic() < deadline:
        _, msg = recv_until_batch(ws)
        last = transforms_of(msg)['/meshcat/box'][12]
        n += 1
    ws.close()
    assert last == 199.0 and n <= 200


def get(srv, path, headers=None):
    req = urllib.request.Request(f'http://127.0.0.1:{srv.port}{path}', headers=headers or {})
    return urllib.request.urlopen(req, timeout=5)


def test_pages_assets_are_local_and_apis_answer(served):
    srv = served[0]
    for page in ('/', '/viewer', '/status', '/operator/operator0', '/operator/operator0/left'):   # a bimanual hand
        html = get(srv, page).read().decode()
        srcs = re.findall(r'(?:src|href)="([^"]+)"', html)
        assert srcs and all(s.startswith('/') for s in srcs), srcs     # nothing from another origin
        for s in srcs:
            assert get(srv, s).status == 200
    for f in STATIC_DIR.iterdir():             # this package's own files (vendor/: npm packages, test_browser_operator)
        if not f.is_file():
            continue
        text = f.read_text()
        assert not re.search(r'https?://', text), f'{f.name} references an external URL'
    assert get(srv, '/meshcat/main.min.js').read(100)
    assert json.loads(get(srv, '/api/status').read())['x'] == 1
    assert json.loads(get(srv, '/api/config').read())['camera']['position'] == [1, 1, 1]
    assert json.loads(get(srv, '/api/scene').read())['paths']['objects'] == ['/meshcat/box']
    with pytest.raises(urllib.error.HTTPError) as e:
        get(srv, '/preview/operator0/cam0.jpg')
    assert e.value.code == 404
    with pytest.raises(urllib.error.HTTPError) as e:
        get(srv, '/meshcat/../../../etc/passwd')
    assert e.value.code in (403, 404)


def test_host_header_must_be_loopback(served):
    srv = served[0]
    with pytest.raises(urllib.error.HTTPError) as e:
        get(srv, '/api/status', {'Host': 'attacker.example'})
    assert e.value.code == 403
    assert get(srv, '/api/status', {'Host': f'localhost:{srv.port}'}).status == 200


def test_episode_without_actions_and_without_header(served):
    srv = served[0]
    for headers, code in (({}, 403), ({'X-Anyteleop-Action': '1'}, 404)):
        req = urllib.request.Request(f'http://127.0.0.1:{srv.port}/api/episode/start', method='POST', data=b'',
                                     headers=headers)
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req, timeout=5)
        assert e.value.code == code


def test_episode_actions_reply():
    def actions(name):
        f = concurrent.futures.Future()
        f.set_result((name == 'reset', f'{name} done' if name == 'reset' else f'{name} refused'))
        return f
    srv = WebServer(SceneModel(), PreviewStore(), port=0, actions=actions, log=lambda *a: None)
    srv.start()
    try:
        req = urllib.request.Request(f'http://127.0.0.1:{srv.port}/api/episode/reset', method='POST', data=b'',
                                     headers={'X-Anyteleop-Action': '1'})
        assert json.loads(urllib.request.urlopen(req, timeout=5).read()) == {'ok': True, 'message': 'reset done'}
        req = urllib.request.Request(f'http://127.0.0.1:{srv.port}/api/episode/start', method='POST', data=b'',
                                     headers={'X-Anyteleop-Action': '1'})
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req, timeout=5)
        assert e.value.code == 503 and json.loads(e.value.read())['message'] == 'start refused'
    finally:
        srv.stop()


def test_mjpeg_stream_and_disconnect(served):
    srv, _, previews, logs = served
    jpeg = b'\xff\xd8' + bytes(range(256)) * 4 + b'\xff\xd9'
    previews.put('operator0/cam0', jpeg)
    s = socket.create_connection(('127.0.0.1', srv.port), timeout=5)
    s.sendall(f'GET /preview/operator0/cam0.mjpg HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\n\r\n'.encode())
    buf = b''
    for k in range(3):
        previews.put('operator0/cam0', jpeg)
        deadline = time.monotonic() + 5
        while buf.count(b'--anyteleopframe') <= k and time.monotonic() < deadline:
            buf += s.recv(65536)
    head = buf.split(b'\r\n\r\n', 1)[0].decode()
    assert 'multipart/x-mixed-replace; boundary=anyteleopframe' in head
    parts = buf.split(b'--anyteleopframe')[1:]
    assert len(parts) >= 3
    body = parts[0].split(b'\r\n\r\n', 1)[1]
    assert body.startswith(jpeg)
    s.close()
    deadline = time.monotonic() + 5
    while not any('preview stream operator0/cam0' in m for m in logs) and time.monotonic() < deadline:
        previews.put('operator0/cam0', jpeg)
        time.sleep(0.05)
    assert any('preview stream operator0/cam0' in m for m in logs)
    assert get(srv, '/preview/operator0/cam0.jpg').read() == jpeg


def test_access_token():
    srv = WebServer(SceneModel(), PreviewStore(), port=0, access_token='t0k', log=lambda *a: None)
    srv.start()
    try:
        with pytest.raises(urllib.error.HTTPError) as e:
            get(srv, '/api/status')
        assert e.value.code == 403
        with pytest.raises(urllib.error.HTTPError) as e:
            get(srv, '/api/status?token=wrong')
        assert e.value.code == 403
        r = get(srv, '/api/status?token=t0k')
        cookie = r.headers['Set-Cookie'].split(';')[0]
        assert get(srv, '/assets/scene.js', {'Cookie': cookie}).status == 200
        with pytest.raises(websocket.WebSocketBadStatusException):
            websocket.create_connection(f'ws://127.0.0.1:{srv.port}/ws', timeout=5)
        ws = websocket.create_connection(f'ws://127.0.0.1:{srv.port}/ws', timeout=5, cookie=cookie)
        assert json.loads(ws.recv())['type'] == 'hello'
        ws.close()
    finally:
        srv.stop()


def test_port_in_use_is_a_clear_error(served):
    srv = served[0]
    other = WebServer(SceneModel(), PreviewStore(), port=srv.port, log=lambda *a: None)
    with pytest.raises(RuntimeError, match=f'cannot serve on 127.0.0.1:{srv.port}'):
        other.start()


def test_a_page_that_acknowledges_gets_at_most_two_unacknowledged_updates(served):
    srv, scene, _, _ = served
    ws = ws_connect(srv)
    try:
        ws.recv()
        ws.send('{"type":"flow"}')
        recv_until_batch(ws)                      # the scene (1 unacknowledged)
        for k in range(1, 50):
            scene.set_transform('/meshcat/box', T(k))
            srv.notify_scene({'r': float(k)})
            time.sleep(0.002)
        ws.settimeout(0.5)
        got = []
        try:
            while True:
                _, msg = recv_until_batch(ws)
                got.append(transforms_of(msg)['/meshcat/box'][12])
        except websocket.WebSocketTimeoutException:
            pass
        assert len(got) == 1                      # 2 unacknowledged now: the server waits
        ws.settimeout(5)
        ws.send('{"type":"ack"}')
        ws.send('{"type":"ack"}')
        _, msg = recv_until_batch(ws)             # the latest state, coalesced
        assert transforms_of(msg)['/meshcat/box'][12] == 49.0
    finally:
        ws.close()


def test_a_client_cannot_put_non_numbers_into_the_viewer_diagnostics(served):
    """Latencies a WebSocket client reports are validated: inf, NaN, 1e308, negatives and non-numbers are
    rejected and counted; the status stays valid JSON with the real values only."""
    srv = served[0]
    ws = ws_connect(srv)
    try:
        ws.send(json.dumps({'type': 'client_stats', 'latency_ms': [5.0, 1e308, -1.0, 'x', True, 7.0]}))
        ws.send('{"type": "client_stats", "latency_ms": [Infinity, NaN, -Infinity]}')
        ws.send('{"type": "client_stats", "latency_ms": 3}')
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            viewer = json.loads(get(srv, '/api/status').read())['viewer']
            if viewer['client_values_rejected'] >= 4 and viewer['client_messages_rejected'] >= 2:
                break
            time.sleep(0.05)
    finally:
        ws.close()
    assert viewer['client_values_rejected'] == 4 and viewer['client_messages_rejected'] == 2, viewer
    assert viewer['browser_latency_ms_median'] == pytest.approx(6.0)
    assert viewer['browser_latency_ms_p99'] <= 7.0


def test_an_episode_post_from_another_origin_is_refused():
    """A browser page of another site can send the custom header (CORS preflight aside, a simple fetch from
    a page it controls); its Origin gives it away. No Origin (curl, scripts) and the served origin pass."""
    calls = []

    def actions(name):
        calls.append(name)
        f = concurrent.futures.Future()
        f.set_result((True, f'{name} done'))
        return f
    srv = WebServer(SceneModel(), PreviewStore(), port=0, actions=actions, log=lambda *a: None)
    srv.start()
    try:
        def post(origin):
            headers = {'X-Anyteleop-Action': '1'}
            if origin is not None:
                headers['Origin'] = origin
            req = urllib.request.Request(f'http://127.0.0.1:{srv.port}/api/episode/start', method='POST', data=b'',
                                         headers=headers)
            try:
                return urllib.request.urlopen(req, timeout=5).status
            except urllib.error.HTTPError as e:
                return e.code
        assert post('http://evil.example') == 403
        assert post(f'http://evil.example:{srv.port}') == 403
        assert post('null') == 403
        assert calls == []                                    # nothing started
        assert post(f'http://127.0.0.1:{srv.port}') == 200
        assert post(None) == 200
        assert calls == ['start', 'start']
    finally:
        srv.stop()
