"""The paper's camera-configuration study (its Table V), reproduced on the synthetic operator.

    .venv/bin/python test/bench/bench_camera_study.py [--runs 3] [--json results/bench_camera_study.json]

The synthetic operator performs the scripted ``relocate`` motion (reach, power grasp,
lift, carry 0.2 m, place, release) once per run in front of

* ``rgb``: one RGB camera (wrist pose from RGB only),
* ``rgbd``: one RGB-D camera,
* ``two_rgbd``: two RGB-D cameras 55 deg apart (fused, self-calibrated),

and the whole graph runs (detector -> fusion -> retargeting -> motion -> pybullet
relocate scene) with a different sim seed per run. Reported per configuration:
wrist tracking error of the fused operator hand against the rendered ground truth
(position mm, rotation deg; operator frame = the reference camera), the share of
camera frames that produced a tracked fused hand, re-acquisitions, and task success (the sim's relocate success test).
The scripted hand does not see the simulated can, so success measures what the
motion alone achieves; the paper's trend concerns the tracking error.
"""
from __future__ import annotations

import argparse
import io
import os
import random
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

CONFIGS = {
    'rgb': 'config/graphs/synthetic_rgb.yaml',
    'rgbd': 'config/graphs/demo.yaml',
    'two_rgbd': 'config/graphs/synthetic_two_rgbd.yaml',
}
TOPICS = ['/operator0/cam0/ground_truth', '/operator0/operator_hand', '/scene/task_state', '/robot0/wrist_target']


def run_once(name: str, graph_file: str, seed: int, tmp: Path, timeout: float) -> dict:
    from anyteleop_core import executables
    from anyteleop_bringup.graph import NodeSpec, load_graph
    from anyteleop_bringup.launcher import Launcher

    bag = tmp / f'{name}_{seed}'
    graph = load_graph(benchlib.REPO / graph_file, {'motion': 'relocate', 'port': 0},
                       executable_check=executables.resolve)
    nodes = []
    for spec in graph.nodes:
        if spec.name in ('recorder', 'monitor', 'web_viewer'):
            continue                                  # the study records its own topics
        if spec.executable == 'synthetic_camera':
            spec.parameters.update({'loop': False, 'exit_at_end': True})
            spec.shutdown_on_exit = True              # the run ends with the motion
        if spec.executable == 'sim_bridge':
            spec.parameters['seed'] = seed
        nodes.append(spec)
    nodes.append(NodeSpec(name='recorder', package='anyteleop_bringup', executable='recorder',
                          parameters={'output': str(bag), 'topics': TOPICS}))
    graph.nodes = nodes
    log = io.StringIO()
    launcher = Launcher(graph, out=log)
    th = threading.Thread(target=launcher.run, kwargs={'duration': timeout, 'install_signal_handlers': False},
                          daemon=True)
    th.start()
    th.join(timeout + 60)
    return evaluate(bag)


def evaluate(bag: Path) -> dict:
    from anyteleop_core.bag import read_bag
    from anyteleop_core.transforms import quat_to_matrix, rotation_angle_deg
    msgs = read_bag(bag)

    def stamp(m):
        return round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 4)
    gt = {stamp(m): m for _, m in msgs.get('/operator0/cam0/ground_truth', [])}
    hands = [m for _, m in msgs.get('/operator0/operator_hand', [])]
    pos, rot = [], []
    for h in hands:
        g = gt.get(stamp(h))
        if h.state == 0 or g is None:
            continue
        p = np.array([h.wrist_pose.position.x, h.wrist_pose.position.y, h.wrist_pose.position.z])
        q = np.array([g.wrist_pose_camera.position.x, g.wrist_pose_camera.position.y, g.wrist_pose_camera.position.z])
        pos.append(np.linalg.norm(p - q) * 1e3)
        o, og = h.wrist_pose.orientation, g.wrist_pose_camera.orientation
        rot.append(rotation_angle_deg(quat_to_matrix([o.x, o.y, o.z, o.w]), quat_to_matrix([og.x, og.y, og.z, og.w])))
    tasks = [m for _, m in msgs.get('/scene/task_state', [])]
    # fused_fraction: camera frames that produced a tracked fused hand (the rest were lost or skipped)
    return {'frames': len(gt), 'tracked': len(pos), 'fused_fraction': len(pos) / max(len(gt), 1),
            'reacquired': sum(h.state == 2 for h in hands),
            'position_mm': float(np.median(pos)) if pos else None,
            'position_p90_mm': float(np.percentile(pos, 90)) if pos else None,
            'rotation_deg': float(np.median(rot)) if rot else None,
            'success': any(t.success for t in tasks),
            'best_progress': max((t.progress for t in tasks), default=0.0)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--configs', nargs='*', default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument('--timeout', type=float, default=240.0, help='per run (includes a first-time render)')
    ap.add_argument('--json', default=None)
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    result = {'machine': benchlib.machine(), 'runs_per_config': args.runs, 'motion': 'relocate', 'configs': {}}
    with tempfile.TemporaryDirectory(prefix='bench_study_') as tmp:
        for name in args.configs:
            runs = []
            for seed in range(args.runs):
                r = run_once(name, CONFIGS[name], seed, Path(tmp), args.timeout)
                print(f'{name} run {seed}: {r}', flush=True)
                runs.append(r)
            ok = [r for r in runs if r['position_mm'] is not None]
            result['configs'][name] = {
                'wrist_position_mm': float(np.median([r['position_mm'] for r in ok])) if ok else None,
                'wrist_position_p90_mm': float(np.median([r['position_p90_mm'] for r in ok])) if ok else None,
                'wrist_rotation_deg': float(np.median([r['rotation_deg'] for r in ok])) if ok else None,
                'fused_fraction': float(np.mean([r['fused_fraction'] for r in runs])),
                'reacquired_per_run': float(np.mean([r['reacquired'] for r in runs])),
                'success_rate': float(np.mean([r['success'] for r in runs])),
                'runs': runs}
    head = ('config', 'wrist mm', 'p90 mm', 'rot deg', 'fused', 'reacq', 'success')
    print('\n' + ' '.join(f'{h:>9s}' for h in head))
    for name, c in result['configs'].items():
        def f(v, fmt):
            return format(v, fmt) if v is not None else '-'
        print(f'{name:>9s} {f(c["wrist_position_mm"], "9.1f")} {f(c["wrist_position_p90_mm"], "9.1f")} '
              f'{f(c["wrist_rotation_deg"], "9.1f")} {c["fused_fraction"]:9.2f} {c["reacquired_per_run"]:9.1f} '
              f'{c["success_rate"]:9.2f}')
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
