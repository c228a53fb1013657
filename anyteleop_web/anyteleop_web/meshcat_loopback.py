"""meshcat's own server, bound to loopback for real (no rclpy).

meshcat 0.3.2's ``meshcat-server`` (``meshcat.servers.zmqserver``) binds its
ZMQ socket to 127.0.0.1 but starts its tornado HTTP/WebSocket server with
``app.listen(port)``, i.e. on every interface (0.0.0.0 and ::), while it
prints ``http://127.0.0.1:7000/static/``. Anyone on the network can then
watch the scene. The AnyTeleop viewer (:mod:`anyteleop_web.server`) does not
use that server at all; this module is for anyone who wants meshcat's plain
``Visualizer`` (debugging a motion or retargeting module, notebooks):

    from anyteleop_web.meshcat_loopback import start_loopback_server
    proc, zmq_url, web_url = start_loopback_server()
    vis = meshcat.Visualizer(zmq_url=zmq_url)

or ``python -m anyteleop_web.meshcat_loopback`` in a shell (prints the
``zmq_url=`` and ``web_url=`` lines meshcat's server prints).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

from meshcat.servers.zmqserver import ZMQWebSocketBridge, match_web_url, match_zmq_url

from anyteleop_core.process import tie_to_parent


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZMQ <-> WebSocket bridge whose HTTP server listens only on ``host``."""

    def make_app(self):
        app = super().make_app()
        host = self.host                      # set by ZMQWebSocketBridge.__init__ before make_app()
        listen = app.listen

        def listen_on_host(port, address=None, **kwargs):
            return listen(port, address=host, **kwargs)

        app.listen = listen_on_host           # type: ignore[method-assign]
        return app


def start_loopback_server(host: str = '127.0.0.1', timeout: float = 20.0) -> tuple[subprocess.Popen, str, str]:
    """Start the bridge in a child process (killed with this one); returns (process, zmq_url, web_url)."""
    proc = subprocess.Popen([sys.executable, '-u', '-m', 'anyteleop_web.meshcat_loopback', '--host', host],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            preexec_fn=tie_to_parent)
    deadline = time.monotonic() + timeout
    zmq_url = web_url = None
    assert proc.stdout is not None
    while time.monotonic() < deadline and (zmq_url is None or web_url is None):
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                raise RuntimeError(f'meshcat loopback server exited with {proc.returncode}')
            continue
        line = line.strip()
        if line.startswith('zmq_url='):
            zmq_url = match_zmq_url(line)
        elif line.startswith('web_url='):
            web_url = match_web_url(line)
    if zmq_url is None or web_url is None:
        proc.kill()
        raise RuntimeError('meshcat loopback server did not report its URLs in time')
    return proc, zmq_url, web_url


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--host', default='127.0.0.1', help='address for ZMQ and HTTP (default 127.0.0.1)')
    ap.add_argument('--port', type=int, default=None, help='HTTP port (default: 7000 or the next free one)')
    ap.add_argument('--zmq-url', default=None)
    a = ap.parse_args(argv)
    bridge = LoopbackBridge(zmq_url=a.zmq_url, host=a.host, port=a.port)
    print(f'zmq_url={bridge.zmq_url}', flush=True)
    print(f'web_url={bridge.web_url}', flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
