"""meshcat's own server: 0.3.2 listens on every interface; the loopback bridge does not."""
import socket
import subprocess
import sys
import time

import meshcat
import meshcat.geometry as mg
import psutil
import pytest

from anyteleop_web.meshcat_loopback import start_loopback_server


def listening(pid: int, timeout: float = 10.0) -> list:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        addrs = [c.laddr for c in psutil.Process(pid).net_connections('tcp') if c.status == psutil.CONN_LISTEN]
        if len(addrs) >= 2:
            return addrs
        time.sleep(0.1)
    return addrs


def test_loopback_bridge_listens_only_on_loopback_and_serves_a_visualizer():
    proc, zmq_url, web_url = start_loopback_server()
    try:
        assert zmq_url.startswith('tcp://127.0.0.1:') and web_url.startswith('http://127.0.0.1:')
        addrs = listening(proc.pid)
        assert addrs and all(a.ip == '127.0.0.1' for a in addrs), addrs
        vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis['box'].set_object(mg.Box([0.1, 0.1, 0.1]))           # the ZMQ side works as meshcat's
    finally:
        proc.kill()
        proc.wait()


def test_meshcat_own_server_listens_on_all_interfaces():
    """The defect the loopback bridge fixes (fails, i.e. tells us, if a meshcat release fixes it)."""
    proc = subprocess.Popen([sys.executable, '-u', '-m', 'meshcat.servers.zmqserver'], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        line = proc.stdout.readline()
        web = proc.stdout.readline()
        if 'web_url=http://127.0.0.1' not in web:
            pytest.skip(f'unexpected meshcat server output {line!r} {web!r}')
        port = int(web.strip().rsplit(':', 1)[1].split('/')[0])
        addrs = [a for a in listening(proc.pid) if a.port == port]
        assert any(a.ip in ('0.0.0.0', '::') for a in addrs), addrs
    finally:
        proc.kill()
        proc.wait()


def test_refused_on_a_non_loopback_address():
    ips = [a.address for addrs in psutil.net_if_addrs().values() for a in addrs
           if a.family == socket.AF_INET and not a.address.startswith('127.')]
    if not ips:
        pytest.skip('no non-loopback IPv4 address on this machine')
    proc, _, web_url = start_loopback_server()
    try:
        port = int(web_url.rsplit(':', 1)[1].split('/')[0])
        with pytest.raises(OSError):
            socket.create_connection((ips[0], port), timeout=2).close()
        socket.create_connection(('127.0.0.1', port), timeout=2).close()
    finally:
        proc.kill()
        proc.wait()
