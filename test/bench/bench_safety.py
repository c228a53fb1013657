"""Safety of the teleop path to a real robot, quiet and under CPU load, with faults.

    .venv/bin/python test/bench/bench_safety.py [--seconds 60] [--json PATH]

The graph (real processes over DDS, namespace /robot0, UR5 + Allegro): recorded operator keypoints
(/work/shared/data/human_joint_right.npz, the wrist moving on a 5 cm circle) replayed as
anyteleop_msgs/OperatorHand at 30 Hz -> ``retargeting_node`` -> ``motion_node`` -> ``real_bridge``
(config/real/ur5_allegro.yaml) -> ``fake_ros2_control``, the driver stand-in (it follows each command
at once, publishes /joint_states at 100 Hz and checks, in project units, every command it receives
against the limits the bridge enforces relative to the previous one). Each run builds a fresh graph;
the loaded run adds 4 busy processes (both cores oversubscribed). After ``--seconds`` of steady
teleoperation each run injects, in order:

1. one OperatorHand and one wrist_target stamped one hour ahead: ``future_stamp_recovery_s`` is the
   longest stretch of commands at rest within 3 s after it (0 = teleoperation never latched);
2. SIGSTOP of the driver (joint states stop): ``stale_state_stop_ms`` is the time until the motion
   node's commands are at rest; SIGCONT, and the time until it moves again;
3. ``kill -9`` of the motion node: the bridge brakes the robot to rest (its forwarded steps shrink to
   zero), then stops the trajectory controller.

Keys (each ``{"quiet": .., "loaded": ..}``): ``max_step_ratio`` (largest forwarded step / allowed step,
over the whole run incl. the faults; <= 1.0), ``limit_violations`` (commands the driver received over
a position, velocity or acceleration limit), ``holds_per_minute`` (bridge hold/resume cycles during
the steady part), ``stale_state_stop_ms``, ``future_stamp_recovery_s``, and ``recover_lost_s`` (bag
time lost to a recorder SIGKILL, from bench_safety_recorder.py when present).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

import benchlib  # noqa: E402
from anyteleop_core.interfaces import STATE_TRACKING  # noqa: E402
from anyteleop_core.robots import load_robot_config  # noqa: E402
from anyteleop_msgs.msg import OperatorHand  # noqa: E402
from anyteleop_ros.node_common import QOS_LATCHED, parse_diagnostic_values  # noqa: E402
from anyteleop_ros.testing import NodeProcess, TopicProbe, shared_data, wait_for  # noqa: E402
from anyteleop_sim_bridge.real_bridge import load_real_config  # noqa: E402

try:
    from bench_safety_recorder import measure_recover_lost
except ImportError:                 # the recorder benchmark is not there: recover_lost_s is left out
    measure_recover_lost = None

NS = '/robot0'
REAL_CONFIG = 'ur5_allegro'
ARM_TOPIC = '/scaled_joint_trajectory_controller/joint_trajectory'
COMMAND = f'{NS}/joint_command'
BURNERS = 4
#: at most this many bridge hold/resume cycles per minute of steady teleoperation (the load test's bound)
MAX_HOLDS_PER_MINUTE = 2.0


def _stamp(msg, t: float) -> None:
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int((t % 1) * 1e9)


class OperatorReplay:
    """The recorded keypoints as OperatorHand at 30 Hz (forwards then backwards), the wrist on a circle."""

    def __init__(self, probe: TopicProbe) -> None:
        self.kp = np.load(shared_data('human_joint_right.npz'))['keypoints']
        self.pub = probe.publisher(f'{NS}/operator_hand', OperatorHand)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.sent = 0

    def message(self, k: int, t: float, stamp: float) -> OperatorHand:
        n = len(self.kp)
        i = k % (2 * n - 2)
        i = i if i < n else 2 * n - 2 - i
        m = OperatorHand()
        _stamp(m, stamp)
        m.operator_id, m.handedness, m.state = 'operator0', 'right', STATE_TRACKING
        m.keypoints_wrist = [float(v) for v in (self.kp[i] - self.kp[i][0]).reshape(-1)]
        w = 2 * math.pi * 0.25
        m.wrist_pose.position.x = 0.05 * math.sin(w * t)
        m.wrist_pose.position.y = 0.05 * (math.cos(w * t) - 1)
        m.wrist_pose.position.z = 0.5
        m.wrist_pose.orientation.w = 1.0
        return m

    def _run(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self._stop.is_set():
            self.pub.publish(self.message(k, time.monotonic() - t0, time.time()))
            self.sent += 1
            k += 1
            self._stop.wait(max(0.0, t0 + k / 30 - time.monotonic()))

    def inject_future(self) -> None:
        self.pub.publish(self.message(0, 0.0, time.time() + 3600.0))

    def __enter__(self) -> 'OperatorReplay':
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=2)


def diagnostics(probe: TopicProbe, name: str) -> dict:
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == name:
                return parse_diagnostic_values(st)
    return {}


def _driver_start() -> tuple[list[str], list[float]]:
    """The driver's joint order and start positions: the robot config's home, hand joints inside their limits."""
    cfg = load_real_config(REAL_CONFIG)
    home = load_robot_config(cfg.robot).home
    order, values = [], []
    for c in cfg.controllers:
        for j in c.joints:
            i = cfg.joint_names.index(j.project)
            q = float(np.clip(home.get(j.project, 0.0), cfg.lower[i] + 0.05, cfg.upper[i] - 0.05))
            order.append(j.driver)
            values.append(j.scale * q + j.offset)
    return order, values


def _rest(msg: JointTrajectory) -> bool:
    p = msg.points[0]
    return not np.any(np.abs(p.velocities) > 1e-9)


class Recorder:
    """Receipt times of the motion node's commands (wall clock) and whether each is at rest."""

    def __init__(self, probe: TopicProbe) -> None:
        self.t: list[float] = []
        self.rest: list[bool] = []
        self.lock = threading.Lock()
        probe.node.create_subscription(JointTrajectory, COMMAND, self._cb, 100)

    def _cb(self, msg: JointTrajectory) -> None:
        if msg.points:
            with self.lock:
                self.t.append(time.monotonic())
                self.rest.append(_rest(msg))

    def since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        with self.lock:
            t, r = np.array(self.t), np.array(self.rest, dtype=bool)
        keep = t >= t0
        return t[keep], r[keep]


def longest_rest(t: np.ndarray, rest: np.ndarray) -> float:
    """The longest stretch (s) of consecutive commands at rest."""
    best, start = 0.0, None
    for ti, ri in zip(t, rest):
        if ri and start is None:
            start = ti
        elif not ri and start is not None:
            best, start = max(best, ti - start), None
    if start is not None and len(t):
        best = max(best, t[-1] - start)
    return float(best)


def run(seconds: float, loaded: bool, log=print) -> dict:
    """One run (a fresh graph): steady teleoperation for ``seconds``, then the faults. Returns its figures."""
    order, start = _driver_start()
    fake = NodeProcess('anyteleop_sim_bridge', 'fake_ros2_control', name='fake_driver',
                       ros_args=['-r', '__node:=fake_driver', '-p', f'config:={REAL_CONFIG}', '-p', 'rate:=100.0',
                                 '-p', f'joint_order:=[{", ".join(order)}]',
                                 '-p', f'initial_positions:=[{", ".join(f"{v:.6f}" for v in start)}]',
                                 '-p', 'realtime_priority:=20'])      # a real driver runs real-time
    bridge = NodeProcess('anyteleop_sim_bridge', 'real_bridge', name='real_bridge',
                         ros_args=['-r', f'__ns:={NS}', '-p', f'config:={REAL_CONFIG}'])
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion_node',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro'])
    retarget = NodeProcess('anyteleop_retargeting', 'retargeting_node', name='retargeting_node',
                           ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro'])
    nodes = (fake, bridge, motion, retarget)
    out: dict = {}
    with contextlib.ExitStack() as stack:
        for n in nodes:
            stack.enter_context(n)
        probe = stack.enter_context(TopicProbe('bench_safety'))
        probe.subscribe(ARM_TOPIC, JointTrajectory)
        probe.subscribe(f'{NS}/hold', Bool, qos=QOS_LATCHED)
        probe.subscribe('/diagnostics', DiagnosticArray)
        commands = Recorder(probe)
        wrist_pub = probe.publisher(f'{NS}/wrist_target', PoseStamped)
        probe.wait_for_subscribers(f'{NS}/operator_hand', timeout=60)
        replay = stack.enter_context(OperatorReplay(probe))
        # the bridge forwards once the motion node streams from the measured state
        wait_for(lambda: probe.last(f'{NS}/hold') is not None and probe.last(f'{NS}/hold').data is False, 60,
                 'the bridge forwarding', *nodes)
        wait_for(lambda: diagnostics(probe, f'{NS}/real_bridge').get('forwarded_total', 0) > 60, 30,
                 'forwarded commands', *nodes)
        stack.enter_context(benchlib.cpu_burners(BURNERS if loaded else 0))
        log(f'{"loaded" if loaded else "quiet"}: steady teleoperation for {seconds:.0f} s')
        time.sleep(1.5)
        holds0 = diagnostics(probe, f'{NS}/real_bridge').get('holds_total', 0)
        t_steady = time.monotonic()
        time.sleep(seconds)
        time.sleep(1.5)                       # a diagnostics report that covers the steady part
        holds = diagnostics(probe, f'{NS}/real_bridge').get('holds_total', 0) - holds0
        out['holds_per_minute'] = holds / ((time.monotonic() - t_steady) / 60.0)
        out['stale_state_stops_steady'] = diagnostics(probe, f'{NS}/motion_node').get('stale_state_stops', 0)
        assert all(n.alive() for n in nodes), [n.name for n in nodes if not n.alive()]

        # 1. one future-stamped operator hand and wrist target
        t_f = time.monotonic()
        replay.inject_future()
        bad = PoseStamped()
        bad.header.frame_id = 'robot0/base_link'
        _stamp(bad, time.time() + 3600.0)
        bad.pose.position.x, bad.pose.position.z, bad.pose.orientation.w = 0.4, 0.4, 1.0
        wrist_pub.publish(bad)
        time.sleep(3.0)
        t, r = commands.since(t_f)
        out['future_stamp_recovery_s'] = longest_rest(t, r)
        with contextlib.suppress(AssertionError):         # the counters arrive with the next diagnostics
            wait_for(lambda: diagnostics(probe, f'{NS}/retargeting_node').get('rejected.stamp_in_future', 0) >= 1
                     and diagnostics(probe, f'{NS}/motion_node').get('rejected.stamp_in_future', 0) >= 1, 10,
                     'the stamp_in_future counts')
        out['future_stamp_rejected'] = {
            'retargeting': diagnostics(probe, f'{NS}/retargeting_node').get('rejected.stamp_in_future', 0),
            'motion': diagnostics(probe, f'{NS}/motion_node').get('rejected.stamp_in_future', 0)}

        # 2. joint states stop (driver paused), then return
        stops0 = diagnostics(probe, f'{NS}/motion_node').get('stale_state_stops', 0)
        t_s = time.monotonic()
        fake.signal(signal.SIGSTOP)
        time.sleep(1.5)
        t, r = commands.since(t_s)
        moving = np.flatnonzero(~r)
        stop_at = t[moving[-1] + 1] if len(moving) and moving[-1] + 1 < len(t) else (t[0] if len(t) and r.all()
                                                                                   else math.nan)
        out['stale_state_stop_ms'] = (stop_at - t_s) * 1e3
        t_c = time.monotonic()
        fake.signal(signal.SIGCONT)
        with contextlib.suppress(TimeoutError, AssertionError):
            wait_for(lambda: (~commands.since(t_c)[1]).any(), 10, 'motion after the joint states returned')
        t, r = commands.since(t_c)
        out['stale_state_resume_s'] = float(t[np.flatnonzero(~r)[0]] - t_c) if (~r).any() else math.nan

        # 3. the motion node dies: the bridge brakes, then stops the trajectory controller
        time.sleep(2.0)
        n_arm = probe.count(ARM_TOPIC)
        motion.signal(signal.SIGKILL)
        wait_for(lambda: probe.last(f'{NS}/hold').data is True, 5, 'the bridge holding after the kill', bridge)
        wait_for(lambda: not probe.last(ARM_TOPIC).points, 5, 'the stop trajectory after braking', bridge)
        after = [m for m in probe.get(ARM_TOPIC)[n_arm:] if m.points]
        vel = [float(np.max(np.abs(m.points[0].velocities))) for m in after]
        out['kill_last_velocity'] = vel[-1] if vel else math.nan
        out['kill_braking_commands'] = len(after)
        time.sleep(1.5)
        out['stale_state_stops_fault'] = diagnostics(probe, f'{NS}/motion_node').get('stale_state_stops', 0) - stops0
        d = diagnostics(probe, '/fake_driver')
        out['max_step_ratio'] = max(float(v) for k, v in d.items() if k.startswith('max_step_ratio.'))
        out['max_accel_ratio'] = max(float(v) for k, v in d.items() if k.startswith('max_accel_ratio.'))
        out['limit_violations'] = int(sum(int(v) for k, v in d.items() if k.startswith('limit_violations.')))
        out['commands_received'] = {k.split('.', 1)[1]: int(v) for k, v in d.items() if k.startswith('received.')}
        out['bridge'] = {k: v for k, v in diagnostics(probe, f'{NS}/real_bridge').items()
                         if k.startswith(('rejected.', 'holds_total', 'limited_total', 'forwarded_total',
                                          'braking_sent'))}
        out['operator_frames_sent'] = replay.sent
        out['bridge_log'] = [ln for ln in bridge.lines() if 'WARN' in ln or 'ERROR' in ln][-40:]
        out['motion_log'] = [ln for ln in motion.lines() if 'WARN' in ln or 'ERROR' in ln][-40:]
        out['loadavg_end'] = os.getloadavg()
        assert bridge.alive() and fake.alive() and retarget.alive()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='steady teleoperation per run (s)')
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    result = {'machine': benchlib.machine(), 'seconds': args.seconds, 'burners': BURNERS}
    runs = {}
    for name, loaded in (('quiet', False), ('loaded', True)):
        runs[name] = run(args.seconds, loaded)
        print(json.dumps(runs[name], default=float))
    for key in ('max_step_ratio', 'limit_violations', 'holds_per_minute', 'stale_state_stop_ms',
                'future_stamp_recovery_s'):
        result[key] = {name: runs[name][key] for name in runs}
    if measure_recover_lost is not None:
        result['recover_lost_s'] = {name: measure_recover_lost(loaded) for name, loaded in
                                    (('quiet', False), ('loaded', True))}
    else:
        print('recover_lost_s: test/bench/bench_safety_recorder.py not found, left out')
    result['runs'] = runs
    print(f'{"":26s} {"quiet":>10s} {"loaded":>10s}')
    for key in ('max_step_ratio', 'limit_violations', 'holds_per_minute', 'stale_state_stop_ms',
                'future_stamp_recovery_s', 'recover_lost_s'):
        if key in result:
            print(f'{key:26s} {result[key]["quiet"]:10.3f} {result[key]["loaded"]:10.3f}')
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
