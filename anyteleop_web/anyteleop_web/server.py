"""The viewer's HTTP + WebSocket + MJPEG server (tornado, in its own thread; no rclpy).

Routes (all served from this process, no CDN, nothing fetched from outside):

=================================  ==========================================================
``/``                              3D view with the status panel of every operator beside it
``/operator/<operator>``           3D view with that operator's status page beside it (a bimanual
                                   operator's hand: ``/operator/operator0/left``)
``/viewer``                        3D view only (open as many windows as you like)
``/status``                        status page only (all operators)
``/operate``                       the browser operator: camera + hand tracking in the page
                                   (:mod:`anyteleop_web.browser_operator`), 404 unless enabled
``/ws/operate``                    its frames, clock pings and the operator slot
``/api/operate``                   what the page runs (model, hands) and the slot's state
``/ws``                            scene stream: meshcat ``set_object`` (binary msgpack) and
                                   JSON batches of deletes/properties/transforms
``/api/status``, ``/api/config``   JSON the pages poll
``/api/scene``                     scene paths and sequence number (debugging)
``/preview/<op>/<cam>.mjpg``       MJPEG of the detector's preview (at most ``preview_rate_hz``)
``/preview/<op>/<cam>.jpg``        the latest preview frame
``POST /api/episode/<action>``     ``start``/``stop``/``reset`` -> the scene's Trigger services
``/meshcat/...``                   meshcat's viewer JavaScript, from the installed package
``/assets/...``                    this package's pages, scripts and styles
=================================  ==========================================================

Security: the server binds exactly the configured ``host`` (127.0.0.1 by
default; it never opens other interfaces), checks the ``Host`` header on a
loopback bind (no DNS rebinding from a web page), accepts state-changing
requests only with a custom header (no cross-site form posts) and, when
they carry an ``Origin`` (every browser sends one with a POST), only from the
origin it serves (``http://<Host>``; a request without ``Origin`` is a
non-browser client such as curl and passes), and with an ``access_token``
requires it once as ``?token=`` (then a cookie). What a WebSocket client
reports (``client_stats`` latencies) is checked: a value that is not a
finite number of milliseconds in [0, ``MAX_CLIENT_LATENCY_MS``] is rejected
and counted (``client_values_rejected``), a message that is not plain JSON
(``NaN``, ``Infinity``) or not of the expected shape too
(``client_messages_rejected``).
"""
from __future__ import annotations

import asyncio
import concurrent.futures
import hmac
import ipaddress
import itertools
import json
import socket
import threading
import time
from pathlib import Path
from typing import Any, Callable

import tornado.httpserver
import tornado.iostream
import tornado.netutil
import tornado.web
import tornado.websocket

from anyteleop_core.stats import RateMeter, RollingStats
from anyteleop_web import meshcat_codec
from anyteleop_web.browser_operator import BrowserOperator, no_json_constants
from anyteleop_web.scene_model import SceneModel
from anyteleop_web.status import PreviewStore

STATIC_DIR = Path(__file__).resolve().parent / 'static'
TOKEN_COOKIE = 'anyteleop_token'
ACTION_HEADER = 'X-Anyteleop-Action'
EPISODE_ACTIONS = ('start', 'stop', 'reset')
#: a browser whose socket accepts nothing for this long is dropped
WRITE_TIMEOUT_S = 20.0
#: scene updates sent to a browser (that acknowledges them) before its first unacknowledged one is
#: drawn: a browser that draws slower than the updates come gets fewer, fresher updates instead of a queue
MAX_UNACKED = 2
#: the largest update latency (ms) a browser can report; larger, negative or non-finite values are rejected
MAX_CLIENT_LATENCY_MS = 60_000.0


def client_latency(value: Any) -> float | None:
    """A latency a client reported, or None if it is not a finite number in [0, MAX_CLIENT_LATENCY_MS]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    v = float(value)
    return v if 0.0 <= v <= MAX_CLIENT_LATENCY_MS else None


def meshcat_static_dir() -> Path:
    import meshcat
    return Path(meshcat.__file__).resolve().parent / 'viewer' / 'dist'


def is_loopback(host: str) -> bool:
    if host in ('localhost', 'ip6-localhost'):
        return True
    try:
        return ipaddress.ip_address(host.strip('[]')).is_loopback
    except ValueError:
        return False


class ServerError(RuntimeError):
    pass


class _Client:
    _ids = itertools.count(1)

    def __init__(self, handler: 'SceneSocket') -> None:
        self.id = next(self._ids)
        self.handler = handler
        self.seq = 0
        self.busy = False
        self.stamps: dict[str, float] = {}
        self.batches = 0
        self.opened = time.monotonic()
        self.peer = handler.request.remote_ip
        self.flow = False            # the page acknowledges drawn updates (our page does; raw clients need not)
        self.unacked = 0
        self.acked = asyncio.Event()


# --------------------------------------------------------------------------- handlers

class _Base(tornado.web.RequestHandler):
    def initialize(self, server: 'WebServer') -> None:
        self.server = server

    def prepare(self) -> None:
        self.server._check_request(self)

    def set_default_headers(self) -> None:
        self.set_header('Cache-Control', 'no-store')
        self.set_header('X-Content-Type-Options', 'nosniff')
        self.set_header('Referrer-Policy', 'no-referrer')

    def write_json(self, obj: Any, status: int = 200) -> None:
        self.set_status(status)
        self.set_header('Content-Type', 'application/json')
        self.finish(json.dumps(obj, separators=(',', ':'), allow_nan=False))


class _Page(_Base):
    def initialize(self, server: 'WebServer', page: str) -> None:  # type: ignore[override]
        self.server = server
        self.page = page

    def get(self, *args: str) -> None:
        self.set_header('Content-Type', 'text/html; charset=utf-8')
        self.set_header('Content-Security-Policy',
                        "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
                        "script-src 'self'; connect-src 'self'")
        self.finish((STATIC_DIR / self.page).read_bytes())


class _OperatePage(_Base):
    def get(self) -> None:
        if self.server.operate is None:
            raise tornado.web.HTTPError(404, 'the browser operator is off (web_viewer parameter operate_operator)')
        self.set_header('Content-Type', 'text/html; charset=utf-8')
        # MediaPipe's WASM needs wasm-unsafe-eval; everything still comes from this server
        self.set_header('Content-Security-Policy',
                        "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
                        "script-src 'self' 'wasm-unsafe-eval'; connect-src 'self'; media-src 'self' blob: mediastream:")
        self.finish((STATIC_DIR / 'operate.html').read_bytes())


class _OperateConfig(_Base):
    def get(self) -> None:
        if self.server.operate is None:
            raise tornado.web.HTTPError(404, 'the browser operator is off')
        self.write_json({**self.server.operate_page, **self.server.operate.status()})


class _Static(tornado.web.StaticFileHandler):
    def initialize(self, path: str, server: 'WebServer', default_filename: str | None = None) -> None:  # type: ignore[override]
        super().initialize(path, default_filename)
        self.server = server

    def prepare(self) -> None:
        self.server._check_request(self)


class _NoContent(_Base):
    def get(self) -> None:
        self.set_status(204)
        self.finish()


class _Status(_Base):
    def get(self) -> None:
        self.write_json(self.server.status_json())


class _Config(_Base):
    def get(self) -> None:
        self.write_json(self.server.config_json())


class _SceneInfo(_Base):
    def get(self) -> None:
        self.write_json({'seq': self.server.scene.seq, 'paths': self.server.scene.paths(),
                         'clients': self.server.client_count()})


class _Episode(_Base):
    async def post(self, action: str) -> None:
        if self.request.headers.get(ACTION_HEADER) != '1':
            self.write_json({'ok': False, 'message': f'missing header {ACTION_HEADER}: 1'}, 403)
            return
        origin = self.request.headers.get('Origin')
        if origin is not None and origin != f'{self.request.protocol}://{self.request.host}':
            self.write_json({'ok': False, 'message': f'Origin {origin!r} is not this viewer'}, 403)
            return
        if action not in EPISODE_ACTIONS or self.server.actions is None:
            self.write_json({'ok': False, 'message': f'unknown action {action!r}'}, 404)
            return
        try:
            fut = self.server.actions(action)
            result = await asyncio.wait_for(asyncio.wrap_future(fut), timeout=10.0)
        except asyncio.TimeoutError:
            self.write_json({'ok': False, 'message': f'{action}: no reply within 10 s'}, 504)
            return
        except Exception as e:  # noqa: BLE001 - report to the page, keep serving
            self.write_json({'ok': False, 'message': f'{action}: {e}'}, 503)
            return
        ok, message = result
        self.write_json({'ok': bool(ok), 'message': str(message)}, 200 if ok else 503)


class _Still(_Base):
    def get(self, op: str, cam: str) -> None:
        frame = self.server.previews.get(f'{op}/{cam}')
        if frame is None:
            raise tornado.web.HTTPError(404, f'no preview for {op}/{cam} yet')
        self.set_header('Content-Type', 'image/jpeg')
        self.finish(frame[1])


class _Mjpeg(_Base):
    BOUNDARY = 'anyteleopframe'

    def on_connection_close(self) -> None:
        self._gone = True

    async def get(self, op: str, cam: str) -> None:
        key = f'{op}/{cam}'
        self._gone = False
        self.set_header('Content-Type', f'multipart/x-mixed-replace; boundary={self.BOUNDARY}')
        period = 1.0 / max(self.server.preview_rate_hz, 0.1)
        last = 0
        self.server._mjpeg_clients += 1
        sent = 0
        try:
            while not self._gone and not self.server._stopping:
                frame = self.server.previews.get(key)
                if frame is not None and frame[0] != last:
                    last, jpeg = frame
                    self.write(f'--{self.BOUNDARY}\r\nContent-Type: image/jpeg\r\n'
                               f'Content-Length: {len(jpeg)}\r\n\r\n'.encode() + jpeg + b'\r\n')
                    await asyncio.wait_for(self.flush(), WRITE_TIMEOUT_S)
                    sent += 1
                await asyncio.sleep(period)
            if self._gone:
                self.server.log_info(f'preview stream {key} to {self.request.remote_ip} closed by the client '
                                     f'after {sent} frames')
        except (tornado.iostream.StreamClosedError, asyncio.TimeoutError):
            self.server.log_info(f'preview stream {key} to {self.request.remote_ip} lost mid-stream '
                                 f'after {sent} frames')
        finally:
            self.server._mjpeg_clients -= 1


class OperateSocket(tornado.websocket.WebSocketHandler):
    """``/ws/operate``: one browser operator page (frames in; role, clock pings, acks out)."""
    _ids = itertools.count(1)

    def initialize(self, server: 'WebServer') -> None:
        self.server = server
        self.client = 0
        self._pinger: asyncio.Task | None = None

    def prepare(self) -> None:
        self.server._check_request(self)
        if self.server.operate is None:
            raise tornado.web.HTTPError(404, 'the browser operator is off')

    def open(self) -> None:
        op = self.server.operate
        self.client = next(self._ids)
        hello = op.connect(self.client, has_token=bool(self.server.access_token))
        self.server.log_info(f'operator page {self.client} from {self.request.remote_ip}: {hello["message"]}')
        self._send(hello)
        self._pinger = asyncio.ensure_future(self._ping())

    async def _ping(self) -> None:
        try:
            for i in itertools.count():
                ping = self.server.operate.ping(self.client)
                if ping is None:
                    return
                self._send(ping)
                await asyncio.sleep(0.1 if i < 10 else 1.0)      # a quick first estimate, then refreshes
        except asyncio.CancelledError:
            pass

    def _send(self, msg: dict) -> None:
        try:
            self.write_message(json.dumps(msg, allow_nan=False))
        except tornado.websocket.WebSocketClosedError:
            pass

    def on_message(self, message: str | bytes) -> None:
        op = self.server.operate
        reply = op.message(self.client, message)
        if reply is not None:
            self._send(reply)

    def on_close(self) -> None:
        if self._pinger is not None:
            self._pinger.cancel()
        if self.client:
            was = self.server.operate.slot.holder == self.client
            self.server.operate.disconnect(self.client)
            self.server.log_info(f'operator page {self.client} gone' + (': operator slot released' if was else ''))


class SceneSocket(tornado.websocket.WebSocketHandler):
    def initialize(self, server: 'WebServer') -> None:
        self.server = server
        self.client: _Client | None = None

    def prepare(self) -> None:
        self.server._check_request(self)

    def open(self) -> None:
        self.client = _Client(self)
        self.server._add_client(self.client)

    def on_message(self, message: str | bytes) -> None:
        if self.client is not None:
            self.server._client_message(self.client, message)

    def on_close(self) -> None:
        if self.client is not None:
            self.server._remove_client(self.client, 'closed by the browser')


# --------------------------------------------------------------------------- server

class WebServer:
    """Serves the scene to any number of browsers and the status pages.

    ``start()`` binds and returns the URL; ``notify_scene()`` (any thread)
    pushes what changed to every browser; ``stop()`` closes everything.
    """

    def __init__(self, scene: SceneModel, previews: PreviewStore, *, host: str = '127.0.0.1', port: int = 7070,
                 status: Callable[[], dict] | None = None, config: Callable[[], dict] | None = None,
                 actions: Callable[[str], concurrent.futures.Future] | None = None,
                 access_token: str = '', preview_rate_hz: float = 10.0,
                 log: Callable[[str, str], None] | None = None,
                 operate: BrowserOperator | None = None, operate_page: dict | None = None) -> None:
        self.scene = scene
        self.previews = previews
        self.host = host
        self.port = int(port)
        self._status = status or (lambda: {})
        self._config = config or (lambda: {})
        self.actions = actions
        self.access_token = access_token
        self.preview_rate_hz = float(preview_rate_hz)
        self.operate = operate
        self.operate_page = dict(operate_page or {})
        self._log = log or (lambda level, msg: print(f'[{level}] {msg}', flush=True))
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._http: tornado.httpserver.HTTPServer | None = None
        self._clients: dict[int, _Client] = {}
        self._stamps: dict[str, float] = {}
        self._stamps_lock = threading.Lock()
        self._mjpeg_clients = 0
        self._stopping = False
        self._kick_pending = False
        self.bound: list[tuple[str, int]] = []
        self.allowed_hosts: set[str] = set()
        self.browser_latency = RollingStats(600)
        self.client_values_rejected = 0
        self.client_messages_rejected = 0
        self.batch_rate = RateMeter()
        self.batches_sent = 0
        self.clients_total = 0
        self.clients_dropped = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 10.0) -> str:
        ready = threading.Event()
        error: list[BaseException] = []

        def run() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            self._loop = loop
            try:
                self._listen()
            except BaseException as e:  # noqa: BLE001 - reported to start()
                error.append(e)
                ready.set()
                loop.close()
                return
            ready.set()
            try:
                loop.run_forever()
            finally:
                loop.run_until_complete(loop.shutdown_asyncgens())
                loop.close()

        self._thread = threading.Thread(target=run, name='anyteleop_web_server', daemon=True)
        self._thread.start()
        if not ready.wait(timeout):
            raise ServerError('web server did not start in time')
        if error:
            raise ServerError(f'cannot serve on {self.host}:{self.port}: {error[0]}') from error[0]
        return self.url

    def _listen(self) -> None:
        static = {'server': self}
        app = tornado.web.Application([
            (r'/', _Page, {'server': self, 'page': 'index.html'}),
            (r'/viewer', _Page, {'server': self, 'page': 'viewer.html'}),
            (r'/status', _Page, {'server': self, 'page': 'status.html'}),
            (r'/operator/([A-Za-z0-9_]+(?:/[A-Za-z0-9_]+)*)', _Page, {'server': self, 'page': 'index.html'}),
            (r'/operate', _OperatePage, static),
            (r'/ws/operate', OperateSocket, static),
            (r'/api/operate', _OperateConfig, static),
            (r'/favicon.ico', _NoContent, static),
            (r'/ws', SceneSocket, static),
            (r'/api/status', _Status, static),
            (r'/api/config', _Config, static),
            (r'/api/scene', _SceneInfo, static),
            (r'/api/episode/([a-z]+)', _Episode, static),
            (r'/preview/([A-Za-z0-9_]+)/([A-Za-z0-9_]+)\.mjpg', _Mjpeg, static),
            (r'/preview/([A-Za-z0-9_]+)/([A-Za-z0-9_]+)\.jpg', _Still, static),
            (r'/meshcat/(main\.min\.js)', _Static, {'path': str(meshcat_static_dir()), 'server': self}),
            (r'/assets/(.*)', _Static, {'path': str(STATIC_DIR), 'server': self}),
        ], websocket_ping_interval=10, websocket_ping_timeout=10, compress_response=False)
        family = socket.AF_INET6 if ':' in self.host.strip('[]') else socket.AF_INET
        sockets = tornado.netutil.bind_sockets(self.port, address=self.host.strip('[]'), family=family)
        self._http = tornado.httpserver.HTTPServer(app, xheaders=False)
        self._http.add_sockets(sockets)
        self.bound = [s.getsockname()[:2] for s in sockets]
        self.port = self.bound[0][1]
        if is_loopback(self.host):
            self.allowed_hosts = {f'{h}:{self.port}' for h in ('127.0.0.1', 'localhost', '[::1]')}
            self.allowed_hosts |= {h for h in ('127.0.0.1', 'localhost', '[::1]')} if self.port == 80 else set()

    @property
    def url(self) -> str:
        h = self.host
        if h in ('0.0.0.0', '::', ''):
            h = socket.gethostname()
        elif ':' in h and not h.startswith('['):
            h = f'[{h}]'
        return f'http://{h}:{self.port}/'

    def stop(self, timeout: float = 5.0) -> None:
        loop = self._loop
        if loop is None or self._thread is None:
            return
        self._stopping = True

        async def shutdown() -> None:
            if self._http is not None:
                self._http.stop()
            for c in list(self._clients.values()):
                c.handler.close(1001, 'viewer shutting down')
            await asyncio.sleep(0.05)
            if self._http is not None:
                try:
                    await asyncio.wait_for(self._http.close_all_connections(), 2.0)
                except asyncio.TimeoutError:
                    pass
            others = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for t in others:
                t.cancel()
            await asyncio.gather(*others, return_exceptions=True)
            loop.stop()

        try:
            asyncio.run_coroutine_threadsafe(shutdown(), loop)
        except RuntimeError:
            return
        self._thread.join(timeout)
        self._loop = None

    # ------------------------------------------------------------------ security
    def _check_request(self, handler: tornado.web.RequestHandler) -> None:
        if self.allowed_hosts and handler.request.host not in self.allowed_hosts:
            raise tornado.web.HTTPError(403, f'Host {handler.request.host!r} not allowed')
        if not self.access_token:
            return
        given = handler.get_query_argument('token', None)
        if given is not None:
            if not hmac.compare_digest(given, self.access_token):
                raise tornado.web.HTTPError(403, 'wrong token')
            if not isinstance(handler, tornado.websocket.WebSocketHandler):
                handler.set_cookie(TOKEN_COOKIE, given, httponly=True, samesite='Strict')
            return
        cookie = handler.get_cookie(TOKEN_COOKIE)
        if cookie is None or not hmac.compare_digest(cookie, self.access_token):
            raise tornado.web.HTTPError(403, 'this viewer needs ?token=<access_token>')

    # ------------------------------------------------------------------ scene push
    def notify_scene(self, stamps: dict[str, float] | None = None) -> None:
        """Something changed in the scene (any thread); ``stamps``: robot -> source stamp (ms since epoch)."""
        if stamps:
            with self._stamps_lock:
                self._stamps.update(stamps)
        loop = self._loop
        if loop is None or self._stopping or not self._clients or self._kick_pending:
            return                    # nobody to tell, or a wake-up is on its way already
        self._kick_pending = True
        try:
            loop.call_soon_threadsafe(self._kick)
        except RuntimeError:
            self._kick_pending = False

    def _kick(self) -> None:
        self._kick_pending = False
        for c in list(self._clients.values()):
            if not c.busy:
                c.busy = True
                asyncio.ensure_future(self._pump(c))

    async def _pump(self, c: _Client) -> None:
        try:
            while c.id in self._clients and c.seq < self.scene.seq:
                while c.flow and c.unacked >= MAX_UNACKED and c.id in self._clients:
                    c.acked.clear()
                    try:
                        await asyncio.wait_for(c.acked.wait(), 1.0)
                    except asyncio.TimeoutError:
                        pass                 # a hidden tab draws nothing; wait (updates coalesce meanwhile)
                if c.id not in self._clients:
                    break
                delta = self.scene.changes_since(c.seq)
                with self._stamps_lock:
                    stamps = {k: v for k, v in self._stamps.items() if c.stamps.get(k) != v}
                c.stamps.update(stamps)
                if delta.reset:
                    stamps = {}       # a full scene is not an update: its stamps would count as latency
                ws = c.handler
                if delta.reset or delta.deletes:
                    await self._write(ws, meshcat_codec.encode_batch(
                        [{'type': 'delete', 'path': p} for p in delta.deletes], seq=c.seq, reset=delta.reset))
                for obj in delta.objects:
                    await self._write(ws, obj, binary=True)
                cmds = [{'type': 'set_property', 'path': p, 'property': k, 'value': v}
                        for p, k, v in delta.properties]
                cmds += [{'type': 'set_transform', 'path': p, 'matrix': list(m)} for p, m in delta.transforms]
                await self._write(ws, meshcat_codec.encode_batch(
                    cmds, seq=delta.seq, stamps=stamps, sent_ms=time.time() * 1e3))
                c.seq = delta.seq
                c.unacked += 1
                c.batches += 1
                self.batches_sent += 1
                self.batch_rate.tick()
        except (tornado.websocket.WebSocketClosedError, tornado.iostream.StreamClosedError):
            self._remove_client(c, 'connection lost mid-stream')
        except asyncio.TimeoutError:
            self._remove_client(c, f'no progress writing for {WRITE_TIMEOUT_S:.0f} s')
            c.handler.close(1011, 'too slow')
        except Exception as e:  # noqa: BLE001 - one browser's failure must not stop the others
            self._remove_client(c, f'error while sending: {type(e).__name__}: {e}')
            c.handler.close(1011, 'server error')
        finally:
            c.busy = False

    @staticmethod
    async def _write(ws: SceneSocket, data: str | bytes, binary: bool = False) -> None:
        await asyncio.wait_for(ws.write_message(data, binary=binary), WRITE_TIMEOUT_S)

    def _add_client(self, c: _Client) -> None:
        self._clients[c.id] = c
        self.clients_total += 1
        self.log_info(f'browser {c.id} connected from {c.peer} ({len(self._clients)} open)')
        try:
            c.handler.write_message(json.dumps({'type': 'hello', 'client': c.id}))
        except tornado.websocket.WebSocketClosedError:
            self._remove_client(c, 'closed during hello')
            return
        c.busy = True
        asyncio.ensure_future(self._pump(c))

    def _remove_client(self, c: _Client, why: str) -> None:
        if self._clients.pop(c.id, None) is not None:
            if why != 'closed by the browser':
                self.clients_dropped += 1
            self.log_info(f'browser {c.id} ({c.peer}) gone: {why}; {len(self._clients)} open')

    def _client_message(self, c: _Client, message: str | bytes) -> None:
        try:
            msg = json.loads(message, parse_constant=no_json_constants)
            kind = msg.get('type')
            if kind == 'ack':
                c.flow = True
                c.unacked = max(0, c.unacked - 1)
                c.acked.set()
            elif kind == 'flow':
                c.flow = True
            elif kind == 'client_stats':
                values = msg.get('latency_ms', [])
                if not isinstance(values, list):
                    raise TypeError('latency_ms is not a list')
                for v in values[:1000]:
                    ms = client_latency(v)
                    if ms is None:
                        self.client_values_rejected += 1
                    else:
                        self.browser_latency.add(ms)
        except (ValueError, TypeError, AttributeError):
            self.client_messages_rejected += 1
            self._log('warn', f'browser {c.id}: unreadable message ignored')

    def client_count(self) -> int:
        return len(self._clients)

    def client_info(self) -> list[dict]:
        return [{'id': c.id, 'peer': c.peer, 'seq': c.seq, 'batches': c.batches,
                 'age_s': round(time.monotonic() - c.opened, 1)} for c in list(self._clients.values())]

    # ------------------------------------------------------------------ JSON
    def status_json(self) -> dict:
        st = dict(self._status())
        lat = self.browser_latency.summary()
        st['viewer'] = {'url': self.url, 'clients': self.client_count(), 'preview_streams': self._mjpeg_clients,
                        'batches_sent': self.batches_sent, 'batch_rate_hz': round(self.batch_rate.rate(), 2),
                        'browser_latency_ms_median': lat['median'], 'browser_latency_ms_p99': lat['p99'],
                        'client_values_rejected': self.client_values_rejected,
                        'client_messages_rejected': self.client_messages_rejected,
                        'scene_seq': self.scene.seq}
        if self.operate is not None:
            st['operate'] = self.operate.status()
        return st

    def config_json(self) -> dict:
        cfg = dict(self._config())
        cfg.setdefault('episode_actions', list(EPISODE_ACTIONS) if self.actions else [])
        return cfg

    def log_info(self, msg: str) -> None:
        self._log('info', msg)
