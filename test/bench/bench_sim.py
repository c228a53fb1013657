#!/usr/bin/env python3
"""Benchmark of the pybullet simulation bridge. Prints a table; --json PATH writes the results.

Variants (same run, side by side):

* ``one_robot``  UR5 + Allegro on a table, no objects;
* ``relocate``   the relocate task scene (one robot, a can, the task's checks every step);
* ``two_robots`` the handover task scene (two UR5 + Allegro, a baton).

Measured:

* ``step_ms`` (per variant): the time of one physics step of the Simulation
  (robot motor updates + task mechanics + ``stepSimulation``) while a 120 Hz
  stream of one-point joint commands moves every joint, as the motion node
  would (median, p99, max over 10 s of simulated time);
* ``real_time_factor`` (per variant): simulated seconds per wall second of the
  ``sim_bridge`` node with ``real_time:=false`` (as fast as it runs, publishing
  everything), and ``real_time_factor_paced`` with ``real_time:=true``;
* ``joint_states_hz`` (per variant, per robot): the rate a subscriber in
  another process receives ``/<robot>/joint_states`` with ``real_time:=true``;
* ``tracking_error_rad``: |measured - commanded| of the 120 Hz stream above
  (arm and hand joints, after the first 0.5 s), the bound the tests state.

    .venv/bin/python test/bench/bench_sim.py [--quick] [--json results/bench_sim.json]
"""
from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)

import benchlib  # noqa: E402
import numpy as np  # noqa: E402
import pybullet as pb  # noqa: E402
import yaml  # noqa: E402

from anyteleop_ros.node_common import parse_diagnostic_values  # noqa: E402
from anyteleop_core.scenes import load_scene, parse_scene, scene_path  # noqa: E402
from anyteleop_core.stats import summarize_ms  # noqa: E402
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for  # noqa: E402
from anyteleop_sim_bridge.commands import TrajectoryPoint  # noqa: E402
from anyteleop_sim_bridge.simulation import Simulation  # noqa: E402

ONE_ROBOT = {
    'description': 'benchmark: one UR5 + Allegro on a table',
    'table': {'shape': 'box', 'size': [1.0, 1.4, 0.05], 'pose': {'xyz': [0.45, 0.0, -0.025]}},
    'robots': [{'name': 'robot0', 'robot': 'ur5_allegro', 'base': {'xyz': [0, 0, 0]},
                'home': load_scene('relocate').robots[0].home}],
}


def scene_files(tmp: Path) -> dict[str, str]:
    one = tmp / 'bench_one_robot.yaml'
    one.write_text(yaml.safe_dump(ONE_ROBOT))
    return {'one_robot': str(one), 'relocate': str(scene_path('relocate')), 'two_robots': str(scene_path('handover'))}


def load(path: str):
    p = Path(path)
    return parse_scene(yaml.safe_load(p.read_text()), p, p.stem)


# ----------------------------------------------------------------------------- in-process physics

def step_times(path: str, sim_seconds: float) -> tuple[dict, dict]:
    """Per-step times with a 120 Hz command stream on every joint; tracking errors of the stream."""
    sim = Simulation(load(path), seed=0)
    try:
        refs = {}
        for name, r in sim.robots.items():
            hand = r.groups == 'hand'
            mid = r.home.copy()
            mid[hand] = np.clip(mid[hand], r.lower[hand] + 0.45, r.upper[hand] - 0.45)
            amp = np.where(hand, 0.3, 0.08)
            freq = np.where(hand, 1.0, 0.4)
            refs[name] = (mid, amp, freq)
            sim.command(name, r.joint_names, [TrajectoryPoint(0.5, mid.tolist())])
        sim.step(int(0.6 / sim.dt))

        def ref(name, t):
            mid, amp, freq = refs[name]
            return mid + amp * np.sin(2 * np.pi * freq * t)
        times, err_arm, err_hand = [], [], []
        contact_steps = 0
        bodies = [r.body for r in sim.robots.values()]
        t0 = sim.time
        per = int(round(1 / (120 * sim.dt)))
        n_cmd = int(sim_seconds * 120)
        for k in range(n_cmd):
            t = sim.time - t0
            for name, r in sim.robots.items():
                sim.command(name, r.joint_names, [TrajectoryPoint(1 / 120, ref(name, t + 1 / 120).tolist())])
            for _ in range(per):
                a = time.perf_counter()
                sim.step()
                times.append((time.perf_counter() - a) * 1e3)
                if k >= 60:
                    # robot-environment contact would be a disturbance, not tracking: count such steps
                    touching = any(cp[2] not in (b, sim.table_body) or cp[3] > 0
                                   for b in bodies for cp in pb.getContactPoints(b, physicsClientId=sim.client))
                    contact_steps += int(touching)
                    for name, r in sim.robots.items():
                        q = r.state()[0]
                        e = np.abs(q - ref(name, sim.time - t0))
                        err_arm.append(e[r.groups != 'hand'].max())
                        err_hand.append(e[r.groups == 'hand'].max())
        err = {'arm_max': float(np.max(err_arm)), 'arm_rms': float(np.sqrt(np.mean(np.square(err_arm)))),
               'hand_max': float(np.max(err_hand)), 'hand_rms': float(np.sqrt(np.mean(np.square(err_hand)))),
               'steps_with_contact': contact_steps}
        return summarize_ms(times), err
    finally:
        sim.close()


# ----------------------------------------------------------------------------- the node

def node_run(path: str, robots: list[str], real_time: bool, seconds: float) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    node = NodeProcess('anyteleop_sim_bridge', 'sim_bridge', name='sim_bridge',
                       ros_args=['-p', f'scene:={path}', '-p', f'real_time:={str(real_time).lower()}'])
    probe = TopicProbe('bench_sim')
    try:
        for r in robots:
            probe.subscribe(f'/{r}/joint_states', JointState)
        probe.subscribe('/diagnostics', DiagnosticArray, keep=50)

        def diag():
            for arr in reversed(probe.get('/diagnostics')):
                for st in arr.status:
                    if st.name == '/sim_bridge':
                        return parse_diagnostic_values(st)
            return {}
        wait_for(lambda: all(probe.count(f'/{r}/joint_states') > 20 for r in robots), 60, 'joint states', node)
        wait_for(lambda: 'sim_time' in diag(), 30, 'diagnostics', node)
        time.sleep(1.0)
        c0 = {r: probe.count(f'/{r}/joint_states') for r in robots}
        d0, w0 = diag(), time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - w0
        c1 = {r: probe.count(f'/{r}/joint_states') for r in robots}
        d1 = diag()
        # sim_time is refreshed with the diagnostics (1 Hz): use the diagnostics' own stamps for the span
        span = d1.get('sim_time', 0) - d0.get('sim_time', 0)
        return {'joint_states_hz': {r: (c1[r] - c0[r]) / wall for r in robots},
                'real_time_factor': span / wall if wall > 0 else 0.0,
                'node_rtf_reported': d1.get('real_time_factor'), 'overruns': d1.get('overruns')}
    finally:
        probe.close()
        node.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', help='write the results here')
    ap.add_argument('--quick', action='store_true', help='shorter runs (smoke test)')
    args = ap.parse_args()
    sim_s = 2.0 if args.quick else 10.0
    node_s = 3.0 if args.quick else 6.0
    info = benchlib.machine(dirty_paths=('anyteleop_sim_bridge', 'config/scenes', 'test/bench/bench_sim.py'))
    result = {'machine': info, 'step_ms': {}, 'tracking_error_rad': {}, 'real_time_factor': {},
              'real_time_factor_paced': {}, 'joint_states_hz': {}, 'overruns_paced': {}}
    with tempfile.TemporaryDirectory() as tmp:
        files = scene_files(Path(tmp))
        for variant, path in files.items():
            steps, err = step_times(path, sim_s)
            result['step_ms'][variant] = steps
            result['tracking_error_rad'][variant] = err
            robots = [r.name for r in load(path).robots]
            fast = node_run(path, robots, real_time=False, seconds=node_s)
            paced = node_run(path, robots, real_time=True, seconds=node_s)
            result['real_time_factor'][variant] = fast['real_time_factor']
            result['real_time_factor_paced'][variant] = paced['real_time_factor']
            result['joint_states_hz'][variant] = paced['joint_states_hz']
            result['overruns_paced'][variant] = paced['overruns']
            print(f'{variant}: done', flush=True)
    result['machine']['loadavg_end'] = os.getloadavg()
    print()
    print(f'{"variant":<12} {"step ms med":>11} {"p99":>7} {"max":>7} {"RTF max":>8} {"RTF paced":>9} '
          f'{"joint_states Hz (paced)":>24} {"track arm/hand max rad":>23}')
    for v in result['step_ms']:
        s = result['step_ms'][v]
        hz = ', '.join(f'{k} {x:.1f}' for k, x in result['joint_states_hz'][v].items())
        e = result['tracking_error_rad'][v]
        print(f'{v:<12} {s["median"]:>11.3f} {s["p99"]:>7.3f} {s["max"]:>7.2f} {result["real_time_factor"][v]:>8.2f} '
              f'{result["real_time_factor_paced"][v]:>9.2f} {hz:>24} {e["arm_max"]:>11.2e}/{e["hand_max"]:.2e}')
    print(f'load average {info["loadavg_start"]} -> {result["machine"]["loadavg_end"]}')
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
