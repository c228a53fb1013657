#!/usr/bin/env python3
"""Benchmark of the collision-aware motion generation (anyteleop_motion).

    .venv/bin/python test/bench/bench_motion.py [--json PATH] [--rate-duration 60] [--quick]

Measures, in one run:

* ``cycle_ms``: compute time (wall) of one motion cycle (MotionGenerator.step: FK,
  hull distances of every checked pair, QP IK with the collision rows, Ruckig,
  the braking-trajectory safety check), per robot (UR5 + Allegro, xArm7 +
  Allegro; ``--all`` every robot), on two workloads: ``teleop`` (a reference
  trajectory near the table: circles, reaches down towards the table, hand
  closing and opening, 30 Hz targets) and ``adversarial`` (random targets
  jumping every cycle, inside the table, inside the robot, out of reach); ``cycle_cpu_ms``
  the same cycles' thread CPU time (what the wall time is on an idle core; the
  machine is shared, so preemption inflates the wall-time p99); ``cycle_ms_intrinsic``
  the teleop workload run twice (it is deterministic: ``identical_commands``), per
  cycle the smaller thread CPU time of the two runs (the shared machine's spikes,
  up to 100+ ms of CPU time in one cycle, rarely hit the same cycle twice);
* ``limit_violations``: position/velocity/acceleration/jerk samples outside the
  limits in all those command streams (reported values and finite differences);
* ``margin_violations``: commands whose minimum pair distance is below the
  margin, by hull distance on every command and by the independent full-mesh
  check (pybullet kinematics + coal on the URDF meshes) on a subsample;
* ``tracking_error_mm``: hand-root position error on the reference circle
  (0.1 m radius, 0.157 and 0.314 m/s, 30 Hz input), median/p95/max, and the lag;
* ``rate_hz``: commands received over DDS from a real ``motion_node`` process
  (fed by ``joint_state_feeder``, 30 Hz wrist targets) over ``--rate-duration``
  seconds, with the default scheduler and with ``realtime_priority`` (SCHED_FIFO): ``rate_hz`` is the
  node's published count (its diagnostics ``count``) over the window, ``received_rate_hz`` what a Python
  subscriber in this process received (it can lose samples when this process is starved).

The machine is shared: the load average at the start and the end is recorded.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from anyteleop_core.stats import summarize_ms
from anyteleop_core.transforms import matrix_to_quat, so3_exp
from anyteleop_motion.generator import MotionGenerator
from anyteleop_motion.targets import TargetRejected
from anyteleop_motion.verify import MeshCollisionChecker

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

PACKAGES = ('numpy', 'pin', 'coal', 'proxsuite', 'ruckig', 'pybullet', 'ros-jazzy-rclpy')
#: the scene the robots stand in (slot robot0): its table is the collision world
SCENE = 'relocate'


# ----------------------------------------------------------------------------- workloads

def circle(T0, t, radius=0.1, freq=0.25):
    T = T0.copy()
    w = 2 * np.pi * freq
    T[:3, 3] = T0[:3, 3] + radius * np.array([np.sin(w * t), np.cos(w * t) - 1, 0.0])
    T[:3, :3] = so3_exp([0, 0, 0.3 * np.sin(w * t)]) @ T0[:3, :3]
    return T


def teleop_reference(T0, t):
    """A grasp-like reference: circling, reaching down to 3 cm above the table, back up."""
    T = circle(T0, t, radius=0.08, freq=0.2)
    down = 0.5 * (1 - math.cos(2 * math.pi * t / 6.0))                 # 0 -> 1 -> 0 every 6 s
    T[2, 3] = T0[2, 3] + down * (0.03 - T0[2, 3] + 0.12)
    return T


class Recorder:
    def __init__(self, gen: MotionGenerator):
        self.g = gen
        self.Q, self.V, self.A, self.ms, self.cpu_ms = [], [], [], [], []

    def step(self, now):
        t, tc = time.perf_counter(), time.thread_time()
        c = self.g.step(now)
        self.ms.append((time.perf_counter() - t) * 1e3)
        self.cpu_ms.append((time.thread_time() - tc) * 1e3)
        self.Q.append(c.state.q.copy())
        self.V.append(c.state.v.copy())
        self.A.append(c.state.a.copy())
        return c


def run_teleop(robot: str, seconds: float) -> tuple[Recorder, dict]:
    g = MotionGenerator(robot, scene=SCENE)
    r = g.robot
    g.start(r.home)
    rec = Recorder(g)
    T0 = r.ee_pose(r.home)
    now, next_in = 100.0, 0.0
    hand_names = [r.joint_names[i] for i in r.hand_idx]
    for k in range(int(seconds / g.dt)):
        t = k * g.dt
        now = 100.0 + t
        if t >= next_in:
            T = teleop_reference(T0, t)
            g.set_wrist_target(T[:3, 3], matrix_to_quat(T[:3, :3]), now, now)
            if hand_names:
                close = 0.5 * (1 - math.cos(2 * math.pi * t / 3.0))
                g.set_hand_target(hand_names, r.lower_cmd[r.hand_idx] + close * 0.6 *
                                  (r.upper_cmd[r.hand_idx] - r.lower_cmd[r.hand_idx]), now)
            next_in += 1 / 30
        rec.step(now)
    return rec, {'filter': g.filter.stats.rejected, 'qp_failures': g.qp_failures}


def run_adversarial(robot: str, n: int, seed: int = 0) -> tuple[Recorder, dict]:
    g = MotionGenerator(robot, scene=SCENE)
    r = g.robot
    g.start(r.home)
    rec = Recorder(g)
    rng = np.random.default_rng(seed)
    T0 = r.ee_pose(r.home)
    rejected = 0
    for k in range(n):
        now = 100.0 + k * g.dt
        phase = (k // 150) % 4
        T = np.eye(4)
        T[:3, :3] = so3_exp(rng.normal(0, 1.5, 3)) @ T0[:3, :3]
        if phase == 0:
            T[:3, 3] = rng.uniform([-1, -1, -0.3], [1.2, 1, 1.2])
        elif phase == 1:
            T[:3, 3] = T0[:3, 3] + rng.normal(0, 0.1, 3)
            T[2, 3] = rng.uniform(-0.2, 0.0)
        elif phase == 2:
            T[:3, 3] = rng.normal(0, 0.05, 3) + [0, 0, rng.uniform(0.0, 0.4)]
        else:
            p = rng.normal(0, 1, 3)
            T[:3, 3] = p / np.linalg.norm(p) * 3
        if k % 10 == 5:
            T[1, 3] = np.nan
        try:
            g.set_wrist_target(T[:3, 3], matrix_to_quat(T[:3, :3]) if np.all(np.isfinite(T)) else [0, 0, 0, 1],
                               now, now)
        except TargetRejected:
            rejected += 1
        if len(r.hand_idx) and k % 4 == 0:
            g.set_hand_target([r.joint_names[i] for i in r.hand_idx],
                              rng.uniform(r.lower[r.hand_idx] - 0.3, r.upper[r.hand_idx] + 0.3), now)
        rec.step(now)
    return rec, {'filter': g.filter.stats.rejected, 'qp_failures': g.qp_failures, 'targets_rejected': rejected}


def limit_violations(rec: Recorder) -> int:
    r, dt = rec.g.robot, rec.g.dt
    Q, V, A = np.array(rec.Q), np.array(rec.V), np.array(rec.A)
    n = int(np.sum(~np.isfinite(Q)) + np.sum(~np.isfinite(V)) + np.sum(~np.isfinite(A)))
    n += int(np.sum((Q < r.lower - 1e-9) | (Q > r.upper + 1e-9)))
    n += int(np.sum(np.abs(V) > r.v_max * (1 + 1e-9) + 1e-12))
    n += int(np.sum(np.abs(A) > r.a_max * (1 + 1e-9) + 1e-12))
    n += int(np.sum(np.abs(np.diff(Q, axis=0)) / dt > r.v_max * (1 + 1e-6) + 1e-9))
    n += int(np.sum(np.abs(np.diff(Q, 2, axis=0)) / dt ** 2 > r.a_max * (1 + 1e-6) + 1e-6))
    n += int(np.sum(np.abs(np.diff(Q, 3, axis=0)) / dt ** 3 > r.j_max * (1 + 1e-6) + 1e-3))
    return n


def margin_check(rec: Recorder, every: int) -> dict:
    """Hull and full-mesh distances against each pair's own margin (``hand_obstacle_margin`` for the hand's
    links vs the scene, ``margin`` for the rest)."""
    g = rec.g
    Q = np.array(rec.Q)
    hull = np.empty(len(Q))
    clearance = np.empty(len(Q))
    for k, q in enumerate(Q):
        g.collision.update(q)
        d = g.collision.distances()
        hull[k], clearance[k] = d.min(), (d - g.collision.pair_margin).min()
    pick = sorted(set(range(0, len(Q), every)) | set(np.argsort(clearance)[:25].tolist()))
    margin_of: dict[tuple[str, str], float] = {}
    for names, m in zip(g.collision.pair_names(), g.collision.pair_margin):
        margin_of[names] = min(margin_of.get(names, np.inf), float(m))
    links = sorted(margin_of)
    margins = np.array([margin_of[x] for x in links])
    chk = MeshCollisionChecker(g.robot.urdf_path, g.collision.obstacles, g.robot.cfg.base_link)
    mesh, mesh_clear = [], []
    try:
        for k in pick:
            d = chk.distances(dict(zip(g.robot.joint_names, Q[k])), links, exact_below=margins.max() + 0.005)
            mesh.append(float(d.min()))
            mesh_clear.append(float((d - margins).min()))
    finally:
        chk.close()
    mesh = np.array(mesh)
    return {'hull_checked': len(Q), 'hull_violations': int(np.sum(clearance < 0)), 'hull_min_m': float(hull.min()),
            'mesh_checked': len(pick), 'mesh_violations': int(np.sum(np.array(mesh_clear) < 0)),
            'mesh_min_m': float(mesh.min())}


def tracking(robot: str, speed_freq: float, seconds: float = 10.0) -> dict:
    g = MotionGenerator(robot, scene=SCENE)
    r = g.robot
    g.start(r.home)
    T0 = r.ee_pose(r.home)
    errs, P, R = [], [], []
    next_in = 0.0
    for k in range(int(seconds / g.dt)):
        t = k * g.dt
        now = 100.0 + t
        if t >= next_in:
            T = circle(T0, t, freq=speed_freq)
            g.set_wrist_target(T[:3, 3], matrix_to_quat(T[:3, :3]), now, now)
            next_in += 1 / 30
        c = g.step(now)
        if t > 3.0:
            Tc = r.ee_pose(c.state.q)
            Tr = circle(T0, t + g.dt, freq=speed_freq)
            errs.append(np.linalg.norm(Tc[:3, 3] - Tr[:3, 3]))
            P.append(Tc[:3, 3])
            R.append(Tr[:3, 3])
    P, R = np.array(P), np.array(R)
    lags = list(range(-24, 25))

    def cost(k):
        return np.mean(np.linalg.norm(P[max(k, 0):len(P) + min(k, 0)] - R[max(-k, 0):len(R) - max(k, 0)], axis=1))
    lag = lags[int(np.argmin([cost(k) for k in lags]))]
    e = np.array(errs) * 1e3
    return {'speed_m_s': 2 * np.pi * speed_freq * 0.1, 'median': float(np.median(e)),
            'p95': float(np.percentile(e, 95)), 'max': float(e.max()), 'lag_ms': lag * g.dt * 1e3}


# ----------------------------------------------------------------------------- node rate over DDS

def node_rate(duration: float, rt_priority: int) -> dict:
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from trajectory_msgs.msg import JointTrajectory

    from anyteleop_ros.node_common import matrix_to_pose, parse_diagnostic_values
    from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
    ns = '/robot0'
    g = MotionGenerator('ur5_allegro', scene=SCENE)
    T0 = g.robot.ee_pose(g.robot.home)
    args = ['-r', f'__ns:={ns}', '-p', 'robot:=ur5_allegro']
    with NodeProcess('anyteleop_motion', 'joint_state_feeder', ros_args=args, name='feeder') as feeder, \
            NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                        ros_args=args + ['-p', f'realtime_priority:={rt_priority}', '-p', f'scene:={SCENE}']) \
            as motion, \
            TopicProbe('bench_probe') as probe:
        probe.subscribe(f'{ns}/joint_command', JointTrajectory)
        probe.subscribe('/diagnostics', DiagnosticArray)
        pub = probe.publisher(f'{ns}/wrist_target', PoseStamped)
        wait_for(lambda: probe.count(f'{ns}/joint_command') > 50, 60, 'commands', feeder, motion)

        def node_count():
            for arr in reversed(probe.get('/diagnostics')):
                for st in arr.status:
                    if st.name == f'{ns}/motion_node':
                        return (arr.header.stamp.sec + 1e-9 * arr.header.stamp.nanosec,
                                parse_diagnostic_values(st)['count'])
            return None
        wait_for(lambda: node_count() is not None, 10, 'motion diagnostics', motion)
        c0 = node_count()
        t0 = time.time()
        n0 = probe.count(f'{ns}/joint_command')
        next_pub = t0
        while time.time() - t0 < duration:
            t = time.time() - t0
            T = teleop_reference(T0, t)
            msg = PoseStamped()
            msg.header.frame_id = 'robot0/base_link'
            now = time.time()
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(now), int((now % 1) * 1e9)
            matrix_to_pose(T, msg.pose)
            pub.publish(msg)
            next_pub += 1 / 30
            time.sleep(max(0.0, next_pub - time.time()))
        elapsed = time.time() - t0
        c1 = node_count()
        msgs = probe.get(f'{ns}/joint_command')[n0:]
        stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
        diag = {}
        for arr in probe.get('/diagnostics'):
            for st in arr.status:
                if st.name == f'{ns}/motion_node':
                    diag = parse_diagnostic_values(st)
    gaps = np.diff(stamps) * 1e3
    span = stamps[-1] - stamps[0]
    published = (c1[1] - c0[1]) / (c1[0] - c0[0]) if c1[0] > c0[0] else 0.0
    return {'rate_hz': published, 'received_rate_hz': len(msgs) / elapsed,
            'received_stamp_rate_hz': (len(stamps) - 1) / span if span > 0 else 0.0,
            'interval_ms': summarize_ms(gaps), 'commands': len(msgs), 'seconds': elapsed,
            'node_proc_ms_median': diag.get('proc_ms_median'), 'node_proc_ms_p99': diag.get('proc_ms_p99'),
            'cycles_skipped': diag.get('cycles_skipped'), 'cycle_overruns': diag.get('cycle_overruns'),
            'input_age_ms_median': diag.get('input_age_ms_median'),
            'target_to_command_ms_median': diag.get('target_to_command_ms_median'),
            'realtime_priority': rt_priority}


# ----------------------------------------------------------------------------- main

def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', type=Path)
    ap.add_argument('--rate-duration', type=float, default=60.0)
    ap.add_argument('--quick', action='store_true', help='short runs (a smoke test of the script)')
    ap.add_argument('--all', action='store_true', help='every robot config, not only UR5 and xArm7')
    ap.add_argument('--only-rate', action='store_true', help='only the node rate over DDS')
    args = ap.parse_args()
    quick = args.quick
    robots = ['ur5_allegro', 'xarm7_allegro']
    if args.all:
        robots += ['ur10_allegro', 'panda_gripper', 'iiwa_inspire', 'floating_allegro']
    out: dict = {'machine': benchlib.machine(PACKAGES), 'cycle_ms': {}, 'cycle_ms_adversarial': {},
                 'limit_violations': 0, 'margin_violations': 0, 'tracking_error_mm': {}, 'detail': {}}
    teleop_s = 5.0 if quick else 25.0
    n_adv = 400 if quick else 2400
    for robot in ([] if args.only_rate else robots):
        rec, info = run_teleop(robot, teleop_s)
        adv, ainfo = run_adversarial(robot, n_adv)
        # the teleop workload is deterministic: a second identical run, and per cycle the smaller of
        # the two times, removes most of the shared machine's spikes (rarely the same cycle twice)
        rec2, _ = run_teleop(robot, teleop_s)
        same = bool(np.array_equal(np.array(rec.Q), np.array(rec2.Q)))
        intrinsic = np.minimum(rec.cpu_ms, rec2.cpu_ms)[10:]
        out.setdefault('cycle_ms_intrinsic', {})[robot] = {**summarize_ms(intrinsic.tolist()),
                                                           'identical_commands': same}
        out['cycle_ms'][robot] = summarize_ms(rec.ms[10:])
        out['cycle_ms_adversarial'][robot] = summarize_ms(adv.ms[10:])
        out.setdefault('cycle_cpu_ms', {})[robot] = summarize_ms(rec.cpu_ms[10:])
        out.setdefault('cycle_cpu_ms_adversarial', {})[robot] = summarize_ms(adv.cpu_ms[10:])
        lv = limit_violations(rec) + limit_violations(adv)
        mc_t = margin_check(rec, every=10 if not quick else 40)
        mc_a = margin_check(adv, every=10 if not quick else 40)
        mv = mc_t['hull_violations'] + mc_t['mesh_violations'] + mc_a['hull_violations'] + mc_a['mesh_violations']
        out['limit_violations'] += lv
        out['margin_violations'] += mv
        out['tracking_error_mm'][robot] = {f'{v["speed_m_s"]:.3f}_m_s': v for v in
                                          (tracking(robot, 0.25, 6 if quick else 10),
                                           tracking(robot, 0.5, 6 if quick else 10))}
        out['detail'][robot] = {'teleop': {**info, **mc_t, 'limit_violations': limit_violations(rec)},
                                'adversarial': {**ainfo, **mc_a, 'limit_violations': limit_violations(adv)},
                                'checked_pairs': rec.g.collision.n_pairs}
        print(f'{robot}: cycle teleop {out["cycle_ms"][robot]["median"]:.3f}/{out["cycle_ms"][robot]["p99"]:.3f}'
              f'/{out["cycle_ms"][robot]["max"]:.2f} ms, adversarial '
              f'{out["cycle_ms_adversarial"][robot]["median"]:.3f}/{out["cycle_ms_adversarial"][robot]["p99"]:.3f}'
              f' ms (median/p99[/max]); limit violations {lv}, margin violations {mv}', flush=True)
    rates = {}
    for prio in (0, 20):
        rates['default' if prio == 0 else f'sched_fifo_{prio}'] = node_rate(5.0 if quick else args.rate_duration,
                                                                            prio)
    out['rate_hz'] = rates['default']['rate_hz']
    out['rate_hz_detail'] = rates
    out['machine']['loadavg_end'] = os.getloadavg()

    print()
    print(f'{"robot":16s} {"workload":12s} {"median ms":>10s} {"p99 ms":>8s} {"max ms":>8s} '
          f'{"cpu median":>10s} {"cpu p99":>8s} {"n":>6s} {"intrinsic p99":>13s}')
    for robot in out['cycle_ms']:
        for wl, key in (('teleop', 'cycle_ms'), ('adversarial', 'cycle_ms_adversarial')):
            s = out[key][robot]
            c = out[key.replace('cycle_ms', 'cycle_cpu_ms')][robot]
            i = out['cycle_ms_intrinsic'][robot] if wl == 'teleop' else None
            print(f'{robot:16s} {wl:12s} {s["median"]:10.3f} {s["p99"]:8.3f} {s["max"]:8.2f} '
                  f'{c["median"]:10.3f} {c["p99"]:8.3f} {s["n"]:6d} '
                  + (f'{i["p99"]:13.3f}' if i else f'{"":13s}'))
    print()
    print(f'{"robot":16s} {"speed m/s":>9s} {"median mm":>10s} {"p95 mm":>8s} {"max mm":>8s} {"lag ms":>7s}')
    for robot in out['tracking_error_mm']:
        for v in out['tracking_error_mm'][robot].values():
            print(f'{robot:16s} {v["speed_m_s"]:9.3f} {v["median"]:10.1f} {v["p95"]:8.1f} {v["max"]:8.1f} '
                  f'{v["lag_ms"]:7.0f}')
    print()
    for name, r in rates.items():
        print(f'motion_node rate ({name}): {r["rate_hz"]:.2f} Hz published (diagnostics count), '
              f'{r["received_rate_hz"]:.2f} Hz received by a Python subscriber over {r["seconds"]:.0f} s '
              f'(interval p99 {r["interval_ms"]["p99"]:.1f} ms, '
              f'node cycle median {r["node_proc_ms_median"]} ms p99 {r["node_proc_ms_p99"]} ms, '
              f'skipped {r["cycles_skipped"]})')
    print(f'limit_violations {out["limit_violations"]}, margin_violations {out["margin_violations"]}; '
          f'load average {out["machine"]["loadavg_start"]} -> {out["machine"]["loadavg_end"]}')
    benchlib.write_json(args.json, out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
