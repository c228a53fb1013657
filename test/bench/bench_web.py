#!/usr/bin/env python3
"""Benchmark of the web viewer (anyteleop_web web_viewer) with real processes and a real browser.

    .venv/bin/python test/bench/bench_web.py [--json PATH] [--window S] [--quick]

Measures, in one run:

* ``update_hz``: scene updates per second the viewer delivers to a WebSocket
  client that reads everything (what the viewer sustains), with one and with
  two UR5 + Allegro robots whose joint states (all 22 joints moving) arrive
  at 100 Hz from a publisher process; the viewer runs with its default
  ``update_rate_hz`` (60) and its default ``nice`` (10); ``update_hz_viewer_not_niced``
  repeats the two-robot case at nice 0. At the same time a headless Chromium page shows
  the scene: ``browser_update_hz`` (updates it applied; it acknowledges each
  drawn update, so it gets what it can draw), ``frames_hz`` (frames drawn
  with new state), ``server_update_hz`` (all batches the viewer sent).
* ``scene_latency_ms``: joint-state stamp -> receipt by that client;
  ``browser_latency_ms``: stamp -> the browser's first animation frame after
  applying it (the browser reads ``Date.now()``; same machine, same clock).
* ``control_rate_hz_with_viewer``: the rate of the real 120 Hz control loop
  (``anyteleop_motion motion_node`` on a ``joint_state_feeder``, tracking a
  moving wrist target) without the viewer, and with the viewer (default
  parameters: niced by 10) showing the robot to one headless browser, which
  runs niced by 10 (``with_viewer_and_browser_niced``: it stands in for the
  operator's own computer) or at normal priority (``with_viewer_and_browser``:
  everything on this 2-core machine, the worst case).
  The viewer and the page start once, then the conditions alternate (A B C,
  ``--rounds`` times) by pausing (SIGSTOP = "without") and resuming them, so
  start-up work stays out of the windows and the shared machine's drift hits
  every condition alike; the rate is the motion node's own ``rate_hz``
  (diagnostics, 2 s window) averaged over the window, and the
  ``joint_command`` messages counted by a probe.

Every process is a real node over DDS; the browser is Debian's Chromium
(headless, software WebGL) driven by Playwright.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
sys.path.insert(0, str(Path(__file__).resolve().parent))

import benchlib  # noqa: E402

CHROMIUM = '/usr/bin/chromium'
CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
                 '--disable-sync', '--no-first-run', '--disable-dev-shm-usage']
URL_LINE = re.compile(r'web viewer at (http://\S+/)')


# ----------------------------------------------------------------------------- helper processes (this file)

def publish_joint_states(robots: list[str], rate: float, duration: float) -> int:
    """Child mode: every joint of each robot on a sinusoid, stamped now, at ``rate`` Hz."""
    import rclpy
    from sensor_msgs.msg import JointState

    from anyteleop_ros.node_common import QOS_STREAM
    from anyteleop_core.robots import load_robot_config
    from anyteleop_motion.model import RobotModel
    rclpy.init()
    node = rclpy.create_node('bench_joint_states')
    model = RobotModel(load_robot_config('ur5_allegro'))
    names, home = model.joint_names, model.home
    pubs = {r: node.create_publisher(JointState, f'/{r}/joint_states', QOS_STREAM) for r in robots}
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < duration and rclpy.ok():
        t = k / rate
        for i, r in enumerate(robots):
            m = JointState()
            m.header.stamp = node.get_clock().now().to_msg()
            m.name = names
            m.position = [float(h + 0.3 * math.sin(0.7 * t + 0.4 * j + i)) for j, h in enumerate(home)]
            pubs[r].publish(m)
        k += 1
        delay = t0 + k / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def publish_targets(duration: float) -> int:
    """Child mode: a wrist target on a 5 cm circle and closing fingers for /robot0 at 30 Hz."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from anyteleop_ros.node_common import QOS_STREAM, matrix_to_pose
    from anyteleop_core.robots import load_robot_config
    from anyteleop_motion.model import RobotModel
    rclpy.init()
    node = rclpy.create_node('bench_targets')
    model = RobotModel(load_robot_config('ur5_allegro'))
    T0 = model.ee_pose(model.home)
    tp = node.create_publisher(PoseStamped, '/robot0/wrist_target', QOS_STREAM)
    hp = node.create_publisher(JointState, '/robot0/hand_target', QOS_STREAM)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < duration and rclpy.ok():
        t = k / 30.0
        T = T0.copy()
        T[:3, 3] += [0.05 * math.sin(1.5 * t), 0.05 * (math.cos(1.5 * t) - 1), 0.02 * math.sin(0.5 * t)]
        msg = PoseStamped()
        msg.header.frame_id = 'robot0/base_link'
        msg.header.stamp = node.get_clock().now().to_msg()
        matrix_to_pose(T, msg.pose)
        tp.publish(msg)
        hp.publish(JointState(name=model.hand_joints,
                              position=[0.2 + 0.15 * math.sin(t)] * len(model.hand_joints)))
        k += 1
        delay = t0 + k / 30.0 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    node.destroy_node()
    rclpy.shutdown()
    return 0


# ----------------------------------------------------------------------------- orchestration

def child(mode: str, *args: str):
    from anyteleop_core.process import spawn
    return spawn([sys.executable, str(Path(__file__).resolve()), mode, *args],
                 env=dict(os.environ, PYTHONUNBUFFERED='1'))


def start_viewer(robots: list[str], tmp: Path, nice: int | None = None):
    import yaml

    from anyteleop_ros.testing import NodeProcess, wait_for
    params = {'port': 0, 'robots': [f'{r}:ur5_allegro' for r in robots],
              'base_poses': [f'{r}: 0 {0.9 * i} 0 0 0 0' for i, r in enumerate(robots)],
              'operators': ['operator0'], 'discover': False}
    if nice is not None:
        params['nice'] = nice
    pfile = tmp / 'bench_web_viewer.yaml'
    pfile.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}))
    proc = NodeProcess('anyteleop_web', 'web_viewer', name='web_viewer',
                       ros_args=['--params-file', str(REPO / 'config/nodes/web_viewer.yaml'), '--params-file',
                                 str(pfile)])
    url: list[str] = []

    def ready() -> bool:
        for line in proc.lines():
            m = URL_LINE.search(line)
            if m:
                url.append(m.group(1))
                return True
        return False
    wait_for(ready, 90, 'the viewer URL', proc)
    return proc, url[0]


def open_page(browser, url: str) -> tuple[object, object, float]:
    ctx = browser.new_context(viewport={'width': 960, 'height': 640}, bypass_csp=True)   # for wait_for_function
    page = ctx.new_page()
    t0 = time.monotonic()
    page.goto(url + 'viewer')
    page.wait_for_function("window.anyteleop && anyteleop.renderedSeq > 0 && "
                           "anyteleop.hasObject('/meshcat/robots/robot0/links/wrist_3_link_0')",
                           timeout=120000, polling=100)
    return ctx, page, time.monotonic() - t0


def set_browser_nice(value: int) -> None:
    """Niceness of every thread of the Chromium processes this benchmark started (its descendants)."""
    import psutil
    for p in psutil.Process().children(recursive=True):
        try:
            if 'chrom' not in p.name().lower() and 'headless' not in p.name().lower():
                continue
            for t in p.threads():
                try:
                    os.setpriority(os.PRIO_PROCESS, t.id, value)
                except OSError:
                    pass
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass


class RawReader:
    """A WebSocket client that reads every update as fast as it comes (no rendering, no acknowledgements):
    what the viewer itself sustains, and the stamp -> receipt latency."""

    def __init__(self, url: str) -> None:
        import websocket
        self.ws = websocket.create_connection(url.replace('http://', 'ws://') + 'ws', timeout=10)
        self.batches = 0
        self.latencies: list[float] = []
        self.stop = False
        import threading
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        import websocket
        while not self.stop:
            try:
                op, data = self.ws.recv_data()
            except (websocket.WebSocketException, OSError):
                return
            if op == websocket.ABNF.OPCODE_TEXT:
                msg = json.loads(data)
                if msg.get('type') == 'batch' and 'stamps' in msg:
                    now = time.time() * 1e3
                    self.batches += 1
                    self.latencies += [now - v for v in msg['stamps'].values()]

    def close(self) -> None:
        self.stop = True
        self.ws.close()


def cpu_percent(pids: list[int], window: float) -> float:
    import psutil
    procs = []
    for pid in pids:
        try:
            p = psutil.Process(pid)
            procs += [p] + p.children(recursive=True)
        except psutil.NoSuchProcess:
            pass
    for p in procs:
        try:
            p.cpu_percent(None)
        except psutil.NoSuchProcess:
            pass
    time.sleep(window)
    total = 0.0
    for p in procs:
        try:
            total += p.cpu_percent(None)
        except psutil.NoSuchProcess:
            pass
    return total


def measure_updates(browser, n_robots: int, window: float, tmp: Path, nice: int | None = None) -> dict:
    import urllib.request

    from anyteleop_core.process import stop
    from anyteleop_core.stats import summarize_ms
    robots = [f'robot{i}' for i in range(n_robots)]
    viewer, url = start_viewer(robots, tmp, nice)
    pub = child('--publish-joint-states', ','.join(robots), '100', str(window + 120))
    try:
        ctx, page, load_s = open_page(browser, url)
        page.wait_for_function('anyteleop.batches > 10', timeout=60000)
        raw = RawReader(url)
        time.sleep(3.0)                                                    # warm-up
        r0, nlat0 = raw.batches, len(raw.latencies)
        b0 = page.evaluate('[anyteleop.batches, anyteleop.frames, anyteleop.latencies.length]')
        s0 = json.loads(urllib.request.urlopen(url + 'api/status', timeout=5).read())['viewer']['batches_sent']
        t0 = time.monotonic()
        viewer_cpu = cpu_percent([viewer.proc.pid], window)
        dt = time.monotonic() - t0
        b1 = page.evaluate('[anyteleop.batches, anyteleop.frames, anyteleop.latencies.length]')
        lat = page.evaluate(f'anyteleop.latencies.slice(-{b1[2] - b0[2]})') if b1[2] > b0[2] else []
        s1 = json.loads(urllib.request.urlopen(url + 'api/status', timeout=5).read())['viewer']['batches_sent']
        r1, raw_lat = raw.batches, raw.latencies[nlat0:]
        raw.close()
        robots_status = json.loads(urllib.request.urlopen(url + 'api/status', timeout=5).read())['robots']
        ctx.close()
        return {'update_hz': (r1 - r0) / dt, 'browser_update_hz': (b1[0] - b0[0]) / dt,
                'frames_hz': (b1[1] - b0[1]) / dt, 'server_update_hz': (s1 - s0) / dt,
                'scene_latency_ms': summarize_ms(raw_lat), 'browser_latency_ms': summarize_ms(lat),
                'page_load_s': load_s, 'viewer_cpu_percent': viewer_cpu,
                'joint_states_hz': {r['robot']: r['joint_states_hz'] for r in robots_status}}
    finally:
        stop(pub, timeout=3)
        viewer.stop()


def browser_pids() -> list[int]:
    import psutil
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if 'chrom' in p.name().lower() or 'headless' in p.name().lower():
                out.append(p.pid)
        except psutil.NoSuchProcess:
            pass
    return out


def signal_all(pids: list[int], sig: int) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


def measure_control(browser, window: float, rounds: int, tmp: Path) -> dict:
    """The motion node's rate while the viewer + a browser run, are paused, or run with the browser niced.

    The viewer and the page start once; the conditions then alternate by pausing (SIGSTOP) and
    resuming (SIGCONT) the viewer and browser processes, so start-up work stays out of the windows
    and the machine's drift hits every condition alike. A paused viewer uses no CPU (its DDS reader
    stays matched, so the publishers' work is the same as with a running one).
    """
    import signal

    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory

    from anyteleop_ros.node_common import parse_diagnostic_values
    from anyteleop_core.process import stop
    from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
    ns = ['-r', '__ns:=/robot0', '-p', 'robot:=ur5_allegro']
    feeder = NodeProcess('anyteleop_motion', 'joint_state_feeder', name='feeder', ros_args=ns)
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                         ros_args=['--params-file', str(REPO / 'config/nodes/motion_node.yaml'), *ns])
    probe = TopicProbe('bench_web')
    probe.subscribe('/robot0/joint_command', JointTrajectory, keep=400000)
    probe.subscribe('/diagnostics', DiagnosticArray)
    conds = ('without_viewer', 'with_viewer_and_browser_niced', 'with_viewer_and_browser')
    targets = child('--publish-targets', str(rounds * len(conds) * (window + 5) + 200))
    out: dict[str, list] = {k: [] for k in conds}
    counted: dict[str, list] = {k: [] for k in conds}
    viewer_cpu: list[float] = []
    browser_cpu: list[float] = []

    def motion_rates(t_from: float, t_to: float) -> list[float]:
        vals = []
        for arr, t in zip(probe.get('/diagnostics'), probe.stamps['/diagnostics']):
            if t_from <= t <= t_to:
                for st in arr.status:
                    if st.name == '/robot0/motion_node':
                        v = parse_diagnostic_values(st).get('rate_hz')
                        if isinstance(v, float):
                            vals.append(v)
        return vals

    viewer = ctx = None
    try:
        wait_for(lambda: probe.count('/robot0/joint_command') > 200, 60, 'motion commands', feeder, motion)
        viewer, url = start_viewer(['robot0'], tmp)
        ctx, page, _ = open_page(browser, url)
        time.sleep(3.0)
        vpids = [viewer.proc.pid]
        for _ in range(rounds):
            for cond in conds:
                bpids = browser_pids()
                if cond == 'without_viewer':
                    signal_all(vpids + bpids, signal.SIGSTOP)
                else:
                    set_browser_nice(10 if cond.endswith('_niced') else 0)
                    signal_all(vpids + bpids, signal.SIGCONT)
                time.sleep(2.5)                                    # the motion node's 2 s rate window
                t0 = time.monotonic()
                n0 = probe.count('/robot0/joint_command')
                if cond == 'with_viewer_and_browser':
                    browser_cpu.append(cpu_percent(bpids, window / 2))
                    viewer_cpu.append(cpu_percent(vpids, window / 2))
                else:
                    time.sleep(window)
                t1 = time.monotonic()
                n1 = probe.count('/robot0/joint_command')
                time.sleep(1.2)                                    # the diagnostics covering the window end
                rates = motion_rates(t0 + 2.0, t1 + 1.0)
                out[cond].append(sum(rates) / len(rates) if rates else float('nan'))
                counted[cond].append((n1 - n0) / (t1 - t0))
                print(f'  control loop {cond:30s} motion rate_hz {out[cond][-1]:7.2f}   '
                      f'commands counted {counted[cond][-1]:7.2f} Hz   load {os.getloadavg()[0]:.1f}', flush=True)
        signal_all(vpids + browser_pids(), signal.SIGCONT)
    finally:
        if viewer is not None:
            signal_all([viewer.proc.pid] + browser_pids(), signal.SIGCONT)
        if ctx is not None:
            ctx.close()
        if viewer is not None:
            viewer.stop()
        stop(targets, timeout=3)
        motion.stop()
        feeder.stop()
        probe.close()
    return {'control_rate_hz_with_viewer': {k: sum(v) / len(v) for k, v in out.items()},
            'control_rate_rounds_hz': out,
            'control_commands_counted_hz': {k: sum(v) / len(v) for k, v in counted.items()},
            'viewer_cpu_percent_with_motion': sum(viewer_cpu) / max(len(viewer_cpu), 1),
            'browser_cpu_percent_with_motion': sum(browser_cpu) / max(len(browser_cpu), 1)}


# ----------------------------------------------------------------------------- report

def versions() -> dict:
    out = {'python': platform.python_version(),
           **benchlib.versions(('meshcat', 'tornado', 'playwright', 'pin', 'ros-jazzy-rclpy'))}
    try:
        out['chromium'] = subprocess.check_output([CHROMIUM, '--version'], text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return out


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == '--publish-joint-states':
        return publish_joint_states(sys.argv[2].split(','), float(sys.argv[3]), float(sys.argv[4]))
    if len(sys.argv) > 1 and sys.argv[1] == '--publish-targets':
        return publish_targets(float(sys.argv[2]))
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', type=Path, help='write the results as one JSON object here')
    ap.add_argument('--window', type=float, default=10.0, help='seconds measured per condition')
    ap.add_argument('--rounds', type=int, default=3, help='rounds of the control-rate conditions')
    ap.add_argument('--quick', action='store_true', help='short windows, one control round (smoke run)')
    a = ap.parse_args()
    window, rounds = (4.0, 1) if a.quick else (a.window, a.rounds)
    print(f'load average at start {os.getloadavg()}', flush=True)
    import tempfile

    from playwright.sync_api import sync_playwright
    tmp = Path(tempfile.mkdtemp(prefix='bench_web_'))
    t_start = time.monotonic()
    results: dict = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            upd = {}
            for n, key in ((1, 'one_robot'), (2, 'two_robots')):
                upd[key] = measure_updates(browser, n, window, tmp)
                u = upd[key]
                print(f'  {key:10s} update {u["update_hz"]:6.1f} Hz (browser {u["browser_update_hz"]:5.1f}, frames '
                      f'{u["frames_hz"]:5.1f}), latency p50 scene {u["scene_latency_ms"]["median"]:.1f} ms, '
                      f'browser {u["browser_latency_ms"]["median"]:.1f} ms', flush=True)
            # the same with the viewer at normal priority (nice 0): what it sustains when it does not yield
            upd0 = measure_updates(browser, 2, window, tmp, nice=0)
            print(f'  two robots, viewer not niced: update {upd0["update_hz"]:6.1f} Hz, latency p50 scene '
                  f'{upd0["scene_latency_ms"]["median"]:.1f} ms', flush=True)
            control = measure_control(browser, window, rounds, tmp)
        finally:
            browser.close()
    results = {
        'update_hz': {k: round(v['update_hz'], 2) for k, v in upd.items()},
        'update_hz_viewer_not_niced': {'two_robots': round(upd0['update_hz'], 2)},
        'scene_latency_ms_viewer_not_niced': {'two_robots': upd0['scene_latency_ms']},
        'browser_update_hz': {k: round(v['browser_update_hz'], 2) for k, v in upd.items()},
        'scene_latency_ms': {k: v['scene_latency_ms'] for k, v in upd.items()},
        'server_update_hz': {k: round(v['server_update_hz'], 2) for k, v in upd.items()},
        'frames_hz': {k: round(v['frames_hz'], 2) for k, v in upd.items()},
        'browser_latency_ms': {k: v['browser_latency_ms'] for k, v in upd.items()},
        'page_load_s': {k: round(v['page_load_s'], 2) for k, v in upd.items()},
        'viewer_cpu_percent': {k: round(v['viewer_cpu_percent'], 1) for k, v in upd.items()},
        'joint_states_hz': {k: v['joint_states_hz'] for k, v in upd.items()},
        'control_rate_hz_with_viewer': {k: round(v, 2) for k, v in control['control_rate_hz_with_viewer'].items()},
        'control_rate_rounds_hz': control['control_rate_rounds_hz'],
        'control_commands_counted_hz': {k: round(v, 2) for k, v in control['control_commands_counted_hz'].items()},
        'control_viewer_cpu_percent': round(control['viewer_cpu_percent_with_motion'], 1),
        'control_browser_cpu_percent': round(control['browser_cpu_percent_with_motion'], 1),
        'control_loop': 'anyteleop_motion motion_node (120 Hz) on anyteleop_motion joint_state_feeder, '
                        'moving wrist target at 30 Hz',
        'settings': {'joint_states_rate_hz': 100, 'viewer_update_rate_hz': 60, 'viewer_nice': 10, 'window_s': window,
                     'rounds': rounds, 'browser': 'headless Chromium, software WebGL (SwiftShader), same machine'},
        'machine': {'processor': platform.processor(), 'machine': platform.machine(), 'cpu_count': os.cpu_count(),
                    'load_avg_at_end': os.getloadavg()},
        'versions': versions(), 'git_commit': benchlib.git_commit(),
        'duration_s': round(time.monotonic() - t_start, 1),
    }
    print('\nweb viewer benchmark')
    print(f'{"":28s}{"one robot":>14s}{"two robots":>14s}')
    for key, fmt in (('update_hz', '{:.1f}'), ('browser_update_hz', '{:.1f}'), ('frames_hz', '{:.1f}'),
                     ('page_load_s', '{:.2f}'), ('viewer_cpu_percent', '{:.0f}')):
        row = results[key]
        print(f'{key:28s}{fmt.format(row["one_robot"]):>14s}{fmt.format(row["two_robots"]):>14s}')
    for key in ('scene_latency_ms', 'browser_latency_ms'):
        lat = results[key]
        print(f'{key + " p50/p99":28s}{lat["one_robot"]["median"]:>7.1f}/{lat["one_robot"]["p99"]:<6.1f}'
              f'{lat["two_robots"]["median"]:>7.1f}/{lat["two_robots"]["p99"]:<6.1f}')
    print('control loop (motion_node, 120 Hz):')
    for k, v in results['control_rate_hz_with_viewer'].items():
        print(f'  {k:28s}{v:8.2f} Hz   (commands counted {results["control_commands_counted_hz"][k]:.2f} Hz)')
    benchlib.write_json(a.json, results)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
