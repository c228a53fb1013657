"""The docker image built and run for real: docker/Dockerfile on a local Debian bookworm base,
docker/compose.yaml's services run by Compose.

The engine: Debian's docker.io (installed with docker-compose and debootstrap when missing, as
root), started by this test when `docker info` does not answer and stopped again at the end.
The base: scripts/docker_base.sh (reused when the tag exists). The image: `compose build`
(cached layers: seconds when nothing changed; the first build takes several minutes).
Skipped, saying why, only where no engine can be started (not root, no docker.io available).

Asserted: `up demo` with DURATION=30 exits 0 on its own, prints the profile and the end-to-end
latency, plays the frames rendered into the image (no rendering at start), leaves a finalised
bag on the host volume that this venv reads (detections, a robot that moves), serves the viewer
on 127.0.0.1 and on no other host address, and runs with ROS_DOMAIN_ID from the environment.
The image runs the demo with no network at all (`docker run --network none`). The `collaborative`
profile (two operator containers and the server on the project's network): both robots move,
the server's bag holds both operators' hands, and `compose stop` (SIGTERM, what `down` and
Ctrl-C do) ends every container with exit code 0 and the bag finalised.
"""
import json
import os
import random
import re
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from anyteleop_core.bag import read_bag

pytestmark = [pytest.mark.slow, pytest.mark.graph, pytest.mark.timeout(2400)]   # the first build: minutes
ROOT = Path(__file__).resolve().parents[1]
COMPOSE_FILE = ROOT / 'docker' / 'compose.yaml'
BASE_TAG = 'local/debian:bookworm'
DURATION = 30             # s of teleoperation once the pipeline is up
# what synthetic_camera logs when its frame cache is incomplete
RENDERING = re.compile(r'rendering \d+ frames x')
DEB_PACKAGES = ['docker.io', 'docker-compose', 'debootstrap']


def run(cmd, timeout=120, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def engine_answers() -> bool:
    try:
        return shutil.which('docker') is not None and run(['docker', 'info'], timeout=30).returncode == 0
    except subprocess.TimeoutExpired:
        return False


def install_packages() -> None:
    missing = [p for p in DEB_PACKAGES if run(['dpkg', '-s', p]).returncode != 0]
    if not missing:
        return
    if os.geteuid() != 0:
        pytest.skip(f'no Docker engine: {" ".join(missing)} not installed and not root to install them')
    env = dict(os.environ, DEBIAN_FRONTEND='noninteractive')
    r = run(['apt-get', 'install', '-y', '-qq', '--no-install-recommends', *missing], timeout=900, env=env)
    if r.returncode != 0:
        run(['apt-get', 'update', '-qq'], timeout=600, env=env)
        r = run(['apt-get', 'install', '-y', '-qq', '--no-install-recommends', *missing], timeout=900, env=env)
    if r.returncode != 0:
        pytest.skip(f'no Docker engine: apt-get install {" ".join(missing)} failed: {r.stderr[-500:]}')


@pytest.fixture(scope='module')
def engine():
    """A Docker engine that answers; started here (and stopped at the end) when none runs."""
    install_packages()
    started = None
    log = None
    if not engine_answers():
        if os.geteuid() != 0 or not shutil.which('dockerd'):
            pytest.skip('no Docker engine answers and dockerd cannot be started here (needs root and docker.io)')
        log = tempfile.NamedTemporaryFile('w+', prefix='dockerd-', suffix='.log', delete=False)
        started = subprocess.Popen(['dockerd'], stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + 90
        while not engine_answers():
            if started.poll() is not None or time.monotonic() > deadline:
                started.kill()
                pytest.skip(f'no Docker engine: dockerd did not come up; its log: {Path(log.name).read_text()[-800:]}')
            time.sleep(1)
    yield
    if started is not None:
        started.terminate()
        try:
            started.wait(timeout=60)
        except subprocess.TimeoutExpired:
            started.kill()
            started.wait()
        os.unlink(log.name)


def compose_cmd() -> list[str]:
    if shutil.which('docker-compose'):
        return ['docker-compose']
    if run(['docker', 'compose', 'version']).returncode == 0:
        return ['docker', 'compose']
    pytest.skip('neither docker-compose nor the docker compose plugin is installed')


@pytest.fixture(scope='module')
def image(engine):
    """The base image (made or reused) and the anyteleop image built from it; returns compose argv."""
    r = run(['bash', str(ROOT / 'scripts' / 'docker_base.sh'), BASE_TAG], timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    compose = compose_cmd()
    t0 = time.monotonic()
    r = run([*compose, '-f', str(COMPOSE_FILE), 'build', 'demo'], timeout=2400, env=dict(os.environ, BASE=BASE_TAG))
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    print(f'image built in {time.monotonic() - t0:.0f} s')
    return compose


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def other_host_addresses() -> list[str]:
    """The host's IPv4 addresses other than loopback (its network interfaces, the docker bridges)."""
    out = run(['hostname', '-I']).stdout.split()
    return [a for a in out if ':' not in a and not a.startswith('127.')]


def answers(addr: str, port: int) -> bool:
    """The web viewer answers its status API (JSON) there."""
    try:
        with urllib.request.urlopen(f'http://{addr}:{port}/api/status', timeout=3) as resp:
            return resp.status == 200 and isinstance(json.loads(resp.read()), dict)
    except (OSError, ValueError):
        return False


class Project:
    """One compose project (its own name, bag directory, viewer port and ROS domain); `down` at the end."""

    def __init__(self, compose: list[str], tmp: Path, name: str, **env) -> None:
        self.bags = tmp / 'bags'
        self.bags.mkdir()
        self.port = free_port()
        self.domain = random.randint(30, 99)        # within the 0-101 Linux supports
        self.argv = [*compose, '-p', f'anyteleoptest{name}{os.getpid()}', '-f', str(COMPOSE_FILE)]
        self.env = dict(os.environ, BASE=BASE_TAG, ROS_DOMAIN_ID=str(self.domain), ANYTELEOP_BAGS=str(self.bags),
                        ANYTELEOP_VIEWER_PORT=str(self.port), **env)

    def cmd(self, *args, timeout=300):
        return run([*self.argv, *args], timeout=timeout, env=self.env)

    def container(self, service: str) -> str:
        return self.cmd('ps', '-a', '-q', service).stdout.strip()      # -a: exited ones too (Compose v2)

    def inspect(self, service: str, fmt: str) -> str:
        return run(['docker', 'inspect', '-f', fmt, self.container(service)]).stdout.strip()

    def logs(self, service: str) -> str:
        return self.cmd('logs', '--no-color', service).stdout

    def down(self):
        self.cmd('--profile', 'collaborative', 'down', '--remove-orphans', timeout=180)


def the_bag(bags: Path, prefix: str) -> Path:
    found = sorted(bags.glob(f'{prefix}_*'))
    assert len(found) == 1, f'expected one bag {prefix}_* in {bags}: {list(bags.iterdir())}'
    return found[0]


def fingers_move(msgs, robot: str) -> float:
    q = np.array([m.position for _, m in msgs[f'/{robot}/joint_states']])
    return float(np.ptp(q[:, 6:], axis=0).max())          # the Allegro joints (after the UR5's six)


@pytest.fixture(scope='module')
def demo_run(image, tmp_path_factory):
    tmp = tmp_path_factory.mktemp('docker_demo')
    p = Project(image, tmp, 'demo', DURATION=str(DURATION))
    log = open(tmp / 'up.log', 'w+')
    proc = subprocess.Popen([*p.argv, 'up', '--no-build', '--exit-code-from', 'demo', 'demo'], stdout=log,
                            stderr=subprocess.STDOUT, env=p.env, text=True)
    loopback, elsewhere = False, None
    try:
        deadline = time.monotonic() + DURATION + 600
        while proc.poll() is None and time.monotonic() < deadline:
            if not loopback and answers('127.0.0.1', p.port):
                loopback = True
                elsewhere = [a for a in other_host_addresses() if answers(a, p.port)]
            time.sleep(1)
        code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
        env = p.inspect('demo', '{{json .Config.Env}}')
        log.seek(0)
        out = log.read()
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=60)
        p.down()
        log.close()
    return code, out, p, loopback, elsewhere, env


def test_demo_runs_and_prints_profile_and_latency(demo_run):
    code, out, p, _, _, env = demo_run
    assert code == 0, out[-5000:]
    assert 'pipeline up' in out and 'node monitor finished (exit code 0)' in out, out[-5000:]   # ended by DURATION
    assert 'profile (per node' in out and 'end-to-end latency /robot0/motion' in out, out[-5000:]
    assert 'finalised' in out
    assert not RENDERING.search(out), 'the synthetic frames were rendered at start, not taken from the image'
    assert 'Traceback' not in out and 'FATAL' not in out, out[-5000:]
    assert f'ROS_DOMAIN_ID={p.domain}' in env


def test_demo_bag_on_the_host_volume(demo_run):
    _, out, p, _, _, _ = demo_run
    msgs = read_bag(the_bag(p.bags, 'demo'))
    dets = [m for _, m in msgs['/operator0/cam0/hand_detection']]
    # counts are presence checks (>= 2 Hz detections, >= 20 Hz commands), not rates: the machine's load
    # decides the detector's rate (~18 Hz quiet, ~5 Hz loaded); bench_e2e measures the rates
    assert len(dets) >= 2 * DURATION, out[-3000:]
    assert sum(d.state != 0 for d in dets) > 0.8 * len(dets)          # the hand is detected
    assert len(msgs['/robot0/joint_command']) >= 20 * DURATION
    assert fingers_move(msgs, 'robot0') > 0.3


def test_viewer_on_loopback_only(demo_run):
    _, out, p, loopback, elsewhere, _ = demo_run
    assert loopback, f'the viewer never answered on 127.0.0.1:{p.port}\n{out[-3000:]}'
    assert other_host_addresses(), 'no other host address to try'
    assert elsewhere == [], f'the viewer answers on {elsewhere}, not only on the loopback'


def test_demo_runs_without_network(image):
    """The image alone, no network at all (no registry, no model download, no ../shared)."""
    name = f'anyteleoptestoffline{os.getpid()}'
    try:
        r = run(['docker', 'run', '--name', name, '--network', 'none', '--init', '--shm-size=512m',
                 'anyteleop:latest', 'anyteleop', 'launch', 'config/graphs/demo.yaml', 'duration:=5',
                 '--duration', '500'], timeout=600)
    finally:
        run(['docker', 'rm', '-f', name])
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-5000:]
    assert 'pipeline up' in out and 'finalised' in out, out[-5000:]
    assert not RENDERING.search(out) and 'Traceback' not in out, out[-5000:]


def test_collaborative_profile_and_clean_stop(image, tmp_path):
    p = Project(image, tmp_path, 'collab')
    services = ['operator0', 'operator1', 'server']
    try:
        r = p.cmd('--profile', 'collaborative', 'up', '--no-build', '-d', *services, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        deadline = time.monotonic() + 600
        while 'pipeline up' not in p.logs('server'):
            assert time.monotonic() < deadline, p.logs('server')[-5000:]
            assert p.inspect('server', '{{.State.Running}}') == 'true', p.logs('server')[-5000:]
            time.sleep(5)
        time.sleep(DURATION)
        r = p.cmd('--profile', 'collaborative', 'stop', *services, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        logs = {s: p.logs(s) for s in services}
        codes = {s: p.inspect(s, '{{.State.ExitCode}}') for s in services}
    finally:
        p.down()
    assert codes == dict.fromkeys(services, '0'), {s: logs[s][-2000:] for s in services if codes[s] != '0'}
    for s in services:
        assert 'Traceback' not in logs[s] and 'FATAL' not in logs[s], logs[s][-5000:]
        assert not RENDERING.search(logs[s]), f'{s}: the synthetic frames were rendered at start'
    assert 'finalised' in logs['server'], logs['server'][-3000:]
    msgs = read_bag(the_bag(p.bags, 'collab'))
    for op in ('operator0', 'operator1'):
        stamped = msgs.get(f'/{op}/operator_hand', [])
        hands = [m for _, m in stamped]
        # a presence check, not a rate check: the three containers share this machine's cores
        # with whatever else runs (the detector's rate falls from ~10 Hz to ~5 Hz under load)
        assert len(hands) >= DURATION, f'{op}: {len(hands)} hands in the server bag'
        span = (stamped[-1][0] - stamped[0][0]) * 1e-9
        assert span > 0.5 * DURATION, f'{op}: hands over {span:.1f} s of {DURATION} s'
        assert sum(h.state != 0 for h in hands) > 0.8 * len(hands), op
    for robot in ('robot0', 'robot1'):
        assert fingers_move(msgs, robot) > 0.3, robot
