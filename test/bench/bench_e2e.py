"""End-to-end benchmark of the whole teleoperation graph, with one operator and with two.

    .venv/bin/python test/bench/bench_e2e.py [--duration 60] [--json results/bench_e2e.json]

For each setup the real graph runs (every node its own process, real DDS): the
synthetic operator (cached frames) -> detector -> fusion -> retargeting -> motion
(120 Hz) -> pybullet sim -> web viewer, recorder, monitor. After the frames flow
and a warm-up, one measurement window of ``--duration`` seconds records:

* ``e2e_latency_ms``: camera capture stamp -> the first joint command that follows
  the wrist target made from that frame (the motion node's ``target_to_command_ms``,
  a rolling window of the last 300 targets, sampled every second: the median of
  the sampled medians and of the sampled p99s, and the largest sampled p99);
* ``modules``: per node, processing time mean +- std (the paper's Table II form);
* ``target_age_ms``: the age of the target the robot is moving toward: for every joint
  command, publish time minus the capture stamp of the newest operator data behind it
  (the motion node's ``input_age_ms``, sampled every second like the latency);
* ``frames_processed_ratio``: per detector, frames it processed over frames its camera
  published in the window (the nodes' diagnostics ``count``; 1.0 = every frame seen);
* ``rates_hz``: per node output rate;
* ``cpu_percent``: per node process CPU use (100 = one core) over the window;
* ``tracked_fraction``: per operator hand topic, the fraction of its ``operator_hand``
  messages in the window that carry a tracked hand (not LOST).

Setups: ``one_operator`` (demo.yaml: MediaPipe's lite hand model), ``one_operator_full``
(the same with the full model), ``one_operator_niced`` (the simulator and the synthetic
camera, stand-ins for other hardware, at niceness 5), ``one_operator_single_executor``
(every node on rclpy's SingleThreadedExecutor, ``ANYTELEOP_EXECUTOR=single``),
``one_operator_composed`` (camera + detector + fusion in one container process, retargeting + motion
in another), ``one_operator_operator_composed`` (only the operator unit composed; a container has one
niceness, so the composed setups put the camera at the teleop path's -5), the scheduling study on demo.yaml's
args (docs/launcher.md "Scheduling"; its default: camera, detector, fusion on CPU 0, retargeting, motion, sim
on CPU 1, detector, fusion, retargeting, motion at nice -5, the viewer +10 on its own 10): ``one_operator_unscheduled``
(none of it: every node on every CPU, nice 0 but the recorder, the monitor and the viewer at 10),
``one_operator_pinned_only`` (the affinity, no niceness), ``one_operator_niced_only`` (the niceness, every
node on every CPU), ``two_operators``
(collaborative.yaml, full model), ``bimanual`` (bimanual.yaml: one operator's two hands, one detector with
``hands: both``, a fusion per hand, full model; ``e2e_latency_per_robot_ms`` is the latency per hand:
robot_right follows the right hand, robot_left the left).

Targets: e2e median <= 30 ms, p99 <= 60 ms, target age median <= 45 ms,
frames_processed_ratio >= 0.97, total CPU <= 120 % of one core (one operator) with
everything running.
"""
from __future__ import annotations

import argparse
import io
import os
import random
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

#: demo.yaml's scheduling args: none of its defaults (every node on every CPU, the teleop path and the viewer's
#: process at nice 0), the affinity only, the niceness only
UNPINNED = {'operator_cpus': [], 'robot_cpus': []}
UNSCHEDULED = {**UNPINNED, 'teleop_nice': 0, 'viewer_nice': 0}
#: name -> (graph file, motion nodes, operators, graph args, environment of the nodes)
SETUPS = {
    'one_operator': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'], {}, {}),
    'one_operator_full': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'], {'model': 'full'}, {}),
    'one_operator_niced': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'],
                           {'sim_nice': 5, 'camera_nice': 5}, {}),
    'one_operator_single_executor': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'], {},
                                     {'ANYTELEOP_EXECUTOR': 'single'}),
    # a container has one niceness: the camera joins the teleop path's
    'one_operator_composed': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'],
                              {'operator_unit': 'operator0_unit', 'robot_unit': 'robot0_unit', 'camera_nice': -5},
                              {}),
    'one_operator_operator_composed': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'],
                                       {'operator_unit': 'operator0_unit', 'camera_nice': -5}, {}),
    'two_operators': ('config/graphs/collaborative.yaml', ['/robot0/motion', '/robot1/motion'],
                      ['/operator0', '/operator1'], {}, {}),
    'bimanual': ('config/graphs/bimanual.yaml', ['/robot_right/motion', '/robot_left/motion'],
                 ['/operator0/right', '/operator0/left'], {}, {}),
    'one_operator_unscheduled': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'], UNSCHEDULED, {}),
    'one_operator_pinned_only': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'],
                                 {'teleop_nice': 0, 'viewer_nice': 0}, {}),
    'one_operator_niced_only': ('config/graphs/demo.yaml', ['/robot0/motion'], ['/operator0'], UNPINNED, {}),
}


def run_setup(name: str, graph_file: str, motion_nodes: list[str], operators: list[str], graph_args: dict,
              env: dict, duration: float, warmup: float, tmp: Path) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray

    from anyteleop_core import executables
    from anyteleop_core.interfaces import STATE_LOST
    from anyteleop_bringup.graph import load_graph
    from anyteleop_bringup.launcher import Launcher
    from anyteleop_ros.node_common import QOS_DIAGNOSTICS, parse_diagnostic_values
    from anyteleop_core.profiling import GraphProfile
    from anyteleop_ros.testing import TopicProbe, wait_for

    graph = load_graph(benchlib.REPO / graph_file, {'bag': str(tmp / f'{name}_{time.monotonic_ns()}_bag'),
                                                    'summary': str(tmp / f'{name}_summary.json'), 'port': 0,
                                                    **graph_args},
                       executable_check=executables.resolve)
    for node in graph.nodes:
        node.env.update(env)
    log = io.StringIO()
    launcher = Launcher(graph, out=log)
    thread = threading.Thread(target=launcher.run, kwargs={'install_signal_handlers': False}, daemon=True)
    thread.start()
    probe = TopicProbe(f'bench_e2e_{name}')
    profile = GraphProfile()
    latency = {m: {'median': [], 'p99': []} for m in motion_nodes}
    target_age = {m: {'median': [], 'p99': []} for m in motion_nodes}
    counts: dict[str, dict] = {}             # node -> {'module', 'first', 'last'} of its diagnostics count
    window = {'on': False}

    def on_diag(msg):
        if not window['on']:
            return
        for st in msg.status:
            values = parse_diagnostic_values(st)
            profile.add(st.name, st.hardware_id or 'unknown', values)
            if st.name in latency and isinstance(values.get('target_to_command_ms_median'), float):
                latency[st.name]['median'].append(values['target_to_command_ms_median'])
                latency[st.name]['p99'].append(values['target_to_command_ms_p99'])
            if st.name in target_age and isinstance(values.get('input_age_ms_median'), float):
                target_age[st.name]['median'].append(values['input_age_ms_median'])
                target_age[st.name]['p99'].append(values['input_age_ms_p99'])
            if isinstance(values.get('count'), (int, float)):
                c = counts.setdefault(st.name, {'module': st.hardware_id, 'first': values['count']})
                c['last'] = values['count']
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS_DIAGNOSTICS)
    from anyteleop_msgs.msg import OperatorHand
    for op in operators:
        probe.subscribe(f'{op}/operator_hand', OperatorHand)
    try:
        print(f'[{name}] starting {len(graph.nodes)} nodes; waiting for every operator\'s hand (the first run '
              f'renders the synthetic operator frames, ~1-2 min per operator)', flush=True)
        for op in operators:
            wait_for(lambda op=op: probe.count(f'{op}/operator_hand') > 0, 900, f'{op}/operator_hand')
        time.sleep(warmup)
        procs = {n.label: psutil.Process(n.proc.pid) for n in launcher.nodes if n.alive()}
        cpu0 = {k: sum(p.cpu_times()[:2]) for k, p in procs.items()}
        t0 = time.monotonic()
        n0 = {op: probe.count(f'{op}/operator_hand') for op in operators}
        window['on'] = True
        print(f'[{name}] measuring for {duration:.0f} s', flush=True)
        time.sleep(duration)
        window['on'] = False
        dt = time.monotonic() - t0
        tracked = {}
        for op in operators:
            hands = probe.get(f'{op}/operator_hand')[n0[op]:]
            tracked[op] = sum(h.state != STATE_LOST for h in hands) / len(hands) if hands else 0.0
        cpu = {}
        for k, p in procs.items():
            try:
                cpu[k] = 100.0 * (sum(p.cpu_times()[:2]) - cpu0[k]) / dt
            except psutil.NoSuchProcess:
                cpu[k] = None
    finally:
        launcher.request_stop('benchmark done')
        thread.join(timeout=60)
        probe.close()
    summary = profile.summary()
    lat = {}
    for m, d in latency.items():
        if d['median']:
            lat[m] = {'median': float(np.median(d['median'])), 'p99': float(np.median(d['p99'])),
                      'p99_max': float(np.max(d['p99'])), 'n': len(d['median'])}
    age = {m: {'median': float(np.median(d['median'])), 'p99': float(np.median(d['p99'])), 'n': len(d['median'])}
           for m, d in target_age.items() if d['median']}
    processed = frames_processed(counts)
    modules = {n: {'mean': s['proc_ms_mean'], 'std': s['proc_ms_std'], 'module': s['module']}
               for n, s in summary.items() if s['proc_ms_mean'] is not None}
    rates = {n: s['rate_hz'] for n, s in summary.items() if s['rate_hz'] is not None}
    print(f'\n[{name}] {graph_file}, {dt:.0f} s window, load average {os.getloadavg()[0]:.1f}')
    print(profile.table())
    print('cpu %: ' + ', '.join(f'{k} {v:.0f}' for k, v in cpu.items() if v is not None))
    for m, v in lat.items():
        print(f'e2e latency ({m}): median {v["median"]:.1f} ms, p99 {v["p99"]:.1f} ms (max sampled p99 '
              f'{v["p99_max"]:.1f})')
    for m, v in age.items():
        print(f'target age ({m}): median {v["median"]:.1f} ms, p99 {v["p99"]:.1f} ms')
    print('frames processed: ' + ', '.join(f'{k} {v:.3f}' for k, v in processed.items()))
    print('hand tracked: ' + ', '.join(f'{k} {v:.3f}' for k, v in tracked.items()))
    total = sum(v for v in cpu.values() if v is not None)
    print(f'total cpu {total:.0f} % of one core')
    overall = next(iter(lat.values()), {'median': None, 'p99': None})
    return {'e2e_latency_ms': overall, 'e2e_latency_per_robot_ms': lat,
            'target_age_ms': next(iter(age.values()), {'median': None, 'p99': None}),
            'target_age_per_robot_ms': age, 'frames_processed_ratio': processed, 'modules': modules,
            'rates_hz': rates, 'cpu_percent': dict(cpu, total=total), 'window_s': dt, 'tracked_fraction': tracked,
            'frames_processed_min': min(processed.values()) if processed else None,
            'graph_args': graph_args, 'loadavg_end': os.getloadavg()}


#: what ``--before`` keeps of the earlier run
BEFORE_KEYS = ('e2e_latency_ms', 'target_age_ms', 'frames_processed_ratio', 'cpu_percent', 'rates_hz',
               'loadavg_end', 'duration_s')


def frames_processed(counts: dict[str, dict]) -> dict[str, float]:
    """Per detector node: frames it processed / frames its namespace's camera node published, from the
    first and last diagnostics ``count`` seen in the window (a camera node publishes every camera of its rig
    per tick, so each of its detectors is compared with its tick count)."""
    def ns(name: str) -> str:
        return name.rsplit('/', 1)[0]
    cams = {ns(n): c['last'] - c['first'] for n, c in counts.items() if c['module'] == 'camera' and 'last' in c}
    out = {}
    for n, c in counts.items():
        published = cams.get(ns(n))
        if c['module'] == 'detection' and published:
            out[n] = (c['last'] - c['first']) / published
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--warmup', type=float, default=10.0)
    ap.add_argument('--setups', nargs='*', default=['one_operator', 'two_operators'], choices=list(SETUPS))
    ap.add_argument('--json', default=None)
    ap.add_argument('--before', default=None, help='an earlier bench_e2e JSON (e.g. the committed one, measured on '
                    'the code before a change): its per-setup results are kept in this run\'s JSON under "before", '
                    'for the before/after table of docs/benchmarks.md')
    ap.add_argument('--before-label', default='', help='what the code of --before differs in')
    args = ap.parse_args()
    before = None
    if args.before:
        import json
        old = json.loads(Path(args.before).read_text())
        before = {'label': args.before_label, 'recorded': old.get('recorded'),
                  **{key: old[key] for key in BEFORE_KEYS if key in old}}
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import tempfile
    result = {'machine': benchlib.machine(), 'duration_s': args.duration}
    per = {}
    with tempfile.TemporaryDirectory(prefix='bench_e2e_') as tmp:
        for name in args.setups:
            per[name] = run_setup(name, *SETUPS[name], args.duration, args.warmup, Path(tmp))
    for key in ('e2e_latency_ms', 'target_age_ms', 'frames_processed_ratio', 'modules', 'rates_hz', 'cpu_percent',
                'tracked_fraction', 'frames_processed_min', 'graph_args', 'loadavg_end'):
        result[key] = {name: r[key] for name, r in per.items()}
    result['e2e_latency_per_robot_ms'] = {name: r['e2e_latency_per_robot_ms'] for name, r in per.items()}
    result['targets'] = {'e2e_median_ms': 30, 'e2e_p99_ms': 60, 'target_age_median_ms': 45,
                         'frames_processed_ratio': 0.97, 'total_cpu_percent_one_operator': 120}
    result['loadavg'] = os.getloadavg()
    if before is not None:
        result['before'] = before
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
