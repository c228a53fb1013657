#!/usr/bin/env python3
"""Retargeting benchmark: this project vs dex-retargeting (the peer), side by side.

    .venv/bin/python test/bench/bench_retargeting.py [--json PATH] [--frames N] [--no-peer]

Same Allegro right URDF file for both (example-robot-data's, plus a fixed
``wrist`` link 0.095 m behind ``palm_link`` where the palm ends, written to a
temporary file), the same 621 frames of ``../shared/data/human_joint_right.npz``,
the same formulation and weights (vectors wrist -> thumb/index/middle/ring
tips, scaling 1.6, Huber delta 0.02, smoothness 4e-3, low-pass 0.2, warm start
from the last solution, starting at the middle of the joint ranges). Each
library runs the whole sequence in its own pass, one right after the other in
the same process (interleaving them frame by frame made each evict the
other's caches). Timings are of the whole per-frame call of each library
(ours: ``Retargeter.retarget`` incl. input checks and filter; peer:
``SeqRetargeting.retarget``): wall clock (``median_ms``, ``p99_ms``) and the
thread's CPU time (``cpu_time_ms``, insensitive to other processes' load on
this shared machine). Errors and objective values are computed with
one kinematic model (pinocchio, same URDF) on each library's unfiltered
solution: error = mean over the vectors of |robot vector - 1.6 human vector|
(m); objective = the common cost (mean Huber + 4e-3 |q - q_prev|^2, q_prev
each library's own previous solution).

Besides the recorded sequence, the vector case runs on fast-changing input
(``sequences`` in the JSON): the project's parametric hand moving between open,
fist, pinch, point and power grasp (``gesture_sequence``; seed 0 is the tuned
sequence the solver's termination was chosen on, seed 1 held out) and the
recorded keypoints cut into chunks played in random order (``recorded_jumps``,
held out), all with 3 mm Gaussian noise per coordinate. Per frame, ours
"converged at least as well" when its objective is at most the peer's +
``OBJECTIVE_TOL`` (each with its own previous solution); ``same_start`` solves
each frame from the peer's previous solution instead.

The peer is optional: install it with
    .venv/bin/pip install --no-deps -r requirements-peer.txt
Without it the benchmark reports ours only and says so.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / 'anyteleop_retargeting'))
sys.path.insert(0, str(REPO / 'anyteleop_bringup'))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import benchlib  # noqa: E402

from anyteleop_core.robots import example_robot_data_dir, load_urdf_tree  # noqa: E402
from anyteleop_core.stats import summarize_ms  # noqa: E402
from anyteleop_detection.synthetic import hand_model as hm  # noqa: E402
from anyteleop_detection.synthetic.motion import min_jerk  # noqa: E402
from anyteleop_retargeting.config import load_config  # noqa: E402
from anyteleop_retargeting.retargeter import Retargeter  # noqa: E402
from anyteleop_retargeting.solver import RobustGaussNewton, SolverOptions  # noqa: E402

DATA = Path(os.environ.get('ANYTELEOP_SHARED_DATA', REPO.parent / 'shared' / 'data')) / 'human_joint_right.npz'
PEER_INSTALL = '.venv/bin/pip install --no-deps -r requirements-peer.txt'
TIPS = ['link_15.0_tip', 'link_3.0_tip', 'link_7.0_tip', 'link_11.0_tip']
#: "converged at least as well as the peer" on a frame: our objective <= the peer's + this (the objective, the
#: common cost below, is 0.01-0.1 on these inputs; 1e-6 is below what either solver's tolerance resolves)
OBJECTIVE_TOL = 1e-6


#: the gestures of the fast-changing sequences (hand_model presets)
GESTURES = ('open', 'fist', 'pinch', 'point', 'power_grasp')
NOISE_M = 0.003                   # keypoint noise, standard deviation per coordinate (m)
#: the sequences the solver is measured on besides the recorded one: the tuned one (the solver's
#: parameters were chosen on it) and two held out (never used to choose anything)
SEQUENCES = {'gestures_tuned': ('gestures', 0), 'gestures_held_out': ('gestures', 1),
             'recorded_jumps_held_out': ('recorded_jumps', 2)}


def gesture_sequence(seed: int, frames: int = 600, fps: float = 30.0, noise_m: float = NOISE_M) -> np.ndarray:
    """Keypoints (frames, 21, 3) of the project's parametric hand (``synthetic.hand_model``) moving between
    open, fist, pinch, point and power grasp: each move goes to another gesture (every joint jittered by up to
    +-8 deg) in 0.2-0.5 s (minimum jerk) and holds 0-0.4 s; hand scale 0.85-1.15 per sequence; i.i.d.
    Gaussian noise of ``noise_m`` on every coordinate of every keypoint."""
    rng = np.random.default_rng(seed)
    model = hm.HandModel('right', scale=float(rng.uniform(0.85, 1.15)))
    current, name = hm.preset('open'), 'open'
    angles = []
    while len(angles) < frames:
        name = str(rng.choice([g for g in GESTURES if g != name]))
        target = np.clip(hm.preset(name) + np.radians(rng.uniform(-8, 8, hm.NUM_JOINTS)), hm.LOWER, hm.UPPER)
        move = max(int(round(rng.uniform(0.2, 0.5) * fps)), 1)
        hold = int(round(rng.uniform(0.0, 0.4) * fps))
        for i in range(1, move + 1):
            angles.append(current + min_jerk(i / move) * (target - current))
        angles.extend([target] * hold)
        current = target
    kp = np.array([model.keypoints(a) for a in angles[:frames]])
    return kp + rng.normal(0.0, noise_m, kp.shape)


def recorded_jumps(kp: np.ndarray, seed: int, noise_m: float = NOISE_M) -> np.ndarray:
    """The recorded keypoints cut into chunks of 5-30 frames and played in random order (a jump at every cut,
    as when tracking resumes on a changed hand), with i.i.d. Gaussian noise of ``noise_m`` per coordinate."""
    rng = np.random.default_rng(seed)
    cuts, i = [], 0
    while i < len(kp):
        n = int(rng.integers(5, 31))
        cuts.append(kp[i:i + n])
        i += n
    out = np.concatenate([cuts[j] for j in rng.permutation(len(cuts))])
    return out + rng.normal(0.0, noise_m, out.shape)


def sequence(name: str, recorded: np.ndarray) -> np.ndarray:
    kind, seed = SEQUENCES[name]
    return gesture_sequence(seed) if kind == 'gestures' else recorded_jumps(recorded, seed)


def allegro_with_wrist(tmp: Path) -> Path:
    root = load_urdf_tree(example_robot_data_dir() / 'allegro_hand_description/urdf/allegro_right_hand.urdf')
    ET.SubElement(root, 'link', name='wrist')
    j = ET.SubElement(root, 'joint', name='wrist_joint', type='fixed')
    ET.SubElement(j, 'parent', link='palm_link')
    ET.SubElement(j, 'child', link='wrist')
    ET.SubElement(j, 'origin', xyz='0 0 -0.095', rpy='0 0 0')
    path = tmp / 'allegro_right_wrist.urdf'
    path.write_text(ET.tostring(root, encoding='unicode'))
    return path


def ours_allegro(urdf: Path, kind: str) -> Retargeter:
    name = 'allegro_right.yaml' if kind == 'vector' else 'allegro_right_dexpilot.yaml'
    cfg = load_config(REPO / 'config' / 'retargeting' / name)
    cfg.urdf = urdf
    cfg.extra_links = {}          # the URDF has the wrist link itself
    return Retargeter(cfg)


def peer_allegro(urdf: Path, kind: str):
    from dex_retargeting.retargeting_config import RetargetingConfig
    if kind == 'vector':
        d = dict(type='vector', urdf_path=str(urdf), target_origin_link_names=['wrist'] * 4,
                 target_task_link_names=TIPS, scaling_factor=1.6, target_link_human_indices=[[0] * 4, [4, 8, 12, 16]],
                 normal_delta=4e-3, huber_delta=0.02, low_pass_alpha=0.2)
    else:
        d = dict(type='dexpilot', urdf_path=str(urdf), wrist_link_name='wrist', finger_tip_link_names=TIPS,
                 scaling_factor=1.6, low_pass_alpha=0.2)
    return RetargetingConfig.from_dict(d).build()


def run_ours(ours: Retargeter, kp: np.ndarray):
    times, cpu, sols, iters = [], [], [], []
    for frame in kp:
        c0 = time.thread_time_ns()
        t0 = time.perf_counter()
        out = ours.retarget(frame)
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.thread_time_ns() - c0) * 1e-6)
        sols.append(ours.x_prev.copy())
        iters.append(out.iterations)
    return times, cpu, sols, iters


def run_peer(peer, kp: np.ndarray):
    idx = peer.optimizer.target_link_human_indices
    times, cpu, sols = [], [], []
    for frame in kp:
        ref = frame[idx[1]] - frame[idx[0]]
        c0 = time.thread_time_ns()
        t0 = time.perf_counter()
        peer.retarget(ref)
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.thread_time_ns() - c0) * 1e-6)
        sols.append(np.asarray(peer.last_qpos, dtype=float).copy())
    return times, cpu, sols


def score(kind: str, urdf: Path, kp: np.ndarray, sols: list, x0: np.ndarray):
    """Error and objective of a solution sequence, with our kinematics (DexPilot: our pinch flags)."""
    judge = ours_allegro(urdf, kind).optimizer
    errors, costs = [], []
    x_prev = x0
    for frame, x in zip(kp, sols):
        if kind == 'dexpilot':
            judge.update_pinch(frame)
        c, e = judge.evaluate(frame, x, x_prev)
        errors.append(e)
        costs.append(c)
        x_prev = x
    return errors, costs


def compare(kind: str, urdf: Path, kp: np.ndarray, with_peer: bool) -> dict:
    """Each library runs the whole sequence in its own pass (same process, one after the other), so
    neither evicts the other's caches between frames; the scoring happens after the timed passes."""
    ours = ours_allegro(urdf, kind)
    x0 = ours.x_prev.copy()
    t_o, cpu_o, s_o, iters = run_ours(ours, kp)
    e_o, c_o = score(kind, urdf, kp, s_o, x0)
    res = {'ours': {**_side(t_o, e_o, c_o), 'cpu_time_ms': summarize_ms(cpu_o), 'iterations': summarize_ms(iters)}}
    if kind == 'vector':
        gap_o = optimality_gap(urdf, kp, s_o, x0)
        res['ours']['optimality_gap'] = summarize_ms(gap_o)
    if not with_peer:
        return res
    peer = peer_allegro(urdf, kind)
    if list(peer.joint_names) != ours.joint_names:
        raise RuntimeError(f'joint order differs: {peer.joint_names} vs {ours.joint_names}')
    if not np.allclose(np.asarray(peer.last_qpos, dtype=float), x0, atol=1e-6):
        raise RuntimeError('the peer does not start from the same initial configuration')
    t_p, cpu_p, s_p = run_peer(peer, kp)
    e_p, c_p = score(kind, urdf, kp, s_p, x0)
    e_o, e_p = np.array(e_o), np.array(e_p)
    res['peer'] = {**_side(t_p, e_p, c_p), 'cpu_time_ms': summarize_ms(cpu_p)}
    res['frames_ours_not_worse_pct'] = float(np.mean(e_o <= e_p) * 100)
    res['frames_ours_not_worse_within_1um_pct'] = float(np.mean(e_o <= e_p + 1e-6) * 100)
    res['frames_ours_not_worse_within_10um_pct'] = float(np.mean(e_o <= e_p + 1e-5) * 100)
    res['frames_ours_lower_objective_pct'] = float(np.mean(np.array(c_o) <= np.array(c_p)) * 100)
    res['frames_ours_converged_as_well_pct'] = float(np.mean(np.array(c_o) <= np.array(c_p) + OBJECTIVE_TOL) * 100)
    res['objective_tolerance'] = OBJECTIVE_TOL
    res['error_difference_m'] = {'max_ours_worse': float(np.max(e_o - e_p)),
                                 'max_ours_better': float(np.max(e_p - e_o)),
                                 'mean_ours_minus_peer': float(np.mean(e_o - e_p))}
    res['speedup_median'] = res['peer']['median_ms'] / res['ours']['median_ms']
    res['cpu_speedup_median'] = res['peer']['cpu_time_ms']['median'] / res['ours']['cpu_time_ms']['median']
    res['same_start'] = same_start(kind, urdf, kp, s_p, x0)
    if kind == 'vector':
        res['peer_from_ours'] = peer_from_ours(urdf, kp, s_o, c_o, x0)
        gap_p = optimality_gap(urdf, kp, s_p, x0)
        res['peer']['optimality_gap'] = summarize_ms(gap_p)
        res['frames_ours_gap_not_larger_pct'] = float(np.mean(np.array(gap_o) <= np.array(gap_p) + OBJECTIVE_TOL)
                                                      * 100)
    return res


def optimality_gap(urdf: Path, kp: np.ndarray, sols: list, x0: np.ndarray) -> list:
    """Per frame, how far a solution is from the optimum of its own problem (its library's previous solution as
    q_prev): its objective minus that of our solver run to 1e-16 from it."""
    rt = ours_allegro(urdf, 'vector')
    opt = rt.optimizer
    tight = RobustGaussNewton(SolverOptions(max_iterations=200, cost_tolerance=1e-16, step_tolerance=1e-12,
                                            gradient_tolerance=0.0))
    gaps = []
    x_prev = x0
    for frame, x in zip(kp, sols):
        kr = rt.to_root_frame(frame)
        targets, weights = opt.prepare(kr)
        best = tight.solve(opt.residual_fn(targets), np.asarray(x, dtype=float), opt.map.x_lower, opt.map.x_upper,
                           weights, opt.loss, opt.beta, x_prev)
        gaps.append(opt.evaluate(kr, x, x_prev)[0] - best.cost)
        x_prev = x
    return gaps


def peer_from_ours(urdf: Path, kp: np.ndarray, s_o: list, c_o: list, x0: np.ndarray) -> dict:
    """The converse of ``same_start``: per frame, the peer starts from our previous solution (its warm start and
    q_prev) and its solution is scored against ours with that same q_prev: both solve the same problem."""
    peer = peer_allegro(urdf, 'vector')
    judge = ours_allegro(urdf, 'vector').optimizer
    idx = peer.optimizer.target_link_human_indices
    not_worse, gaps = [], []
    x_prev = x0
    for frame, x_o, c in zip(kp, s_o, c_o):
        peer.last_qpos = np.asarray(x_prev, dtype=float).copy()
        peer.retarget(frame[idx[1]] - frame[idx[0]])
        c_p, _ = judge.evaluate(frame, np.asarray(peer.last_qpos, dtype=float), x_prev)
        not_worse.append(c <= c_p + OBJECTIVE_TOL)
        gaps.append(c_p - c)
        x_prev = x_o
    return {'ours_converged_as_well_pct': float(np.mean(not_worse) * 100),
            'objective_gap_peer_minus_ours': summarize_ms(gaps)}


def same_start(kind: str, urdf: Path, kp: np.ndarray, s_p: list, x0: np.ndarray) -> dict:
    """Solver quality without trajectory effects: per frame, our solver starts from the peer's previous
    solution (same warm start, same q_prev) and is compared with the peer's solution of that frame."""
    ours = ours_allegro(urdf, kind)
    opt = ours.optimizer
    judge = ours_allegro(urdf, kind).optimizer
    lower_cost, not_worse, gaps = [], [], []
    x_prev = x0
    for frame, xp in zip(kp, s_p):
        kp_root = ours.to_root_frame(frame)
        if kind == 'dexpilot':
            judge.update_pinch(frame)
            opt.projected[:] = judge.projected
            targets, weights = opt.prepare_stateless(kp_root)
            res = opt.solver.solve(opt.residual_fn(targets), x_prev, opt.map.x_lower, opt.map.x_upper, weights,
                                   opt.loss, opt.beta, x_prev)
            x_o = res.x
        else:
            x_o = opt.solve(kp_root, x_prev).x
        c_o, e_o = judge.evaluate(frame, x_o, x_prev)
        c_p, e_p = judge.evaluate(frame, xp, x_prev)
        lower_cost.append(c_o <= c_p + 1e-12)
        not_worse.append(e_o <= e_p)
        gaps.append(c_p - c_o)
        x_prev = xp
    return {'ours_lower_objective_pct': float(np.mean(lower_cost) * 100),
            'ours_not_worse_error_pct': float(np.mean(not_worse) * 100),
            'objective_gap_peer_minus_ours': summarize_ms(gaps)}


def _side(times, errors, costs) -> dict:
    s = summarize_ms(times)
    return {'median_ms': s['median'], 'p99_ms': s['p99'], 'time_ms': s,
            'mean_error_m': float(np.mean(errors)), 'error_m': summarize_ms(errors),
            'mean_objective': float(np.mean(costs)), 'objective': summarize_ms(costs)}


def per_hand(kp: np.ndarray) -> dict:
    out = {}
    for path in sorted((REPO / 'config' / 'retargeting').glob('*.yaml')):
        rt = Retargeter.from_file(path)
        times, cpu, errors, iters = [], [], [], []
        for frame in kp:
            c0 = time.thread_time_ns()
            t0 = time.perf_counter()
            o = rt.retarget(frame)
            times.append((time.perf_counter() - t0) * 1e3)
            cpu.append((time.thread_time_ns() - c0) * 1e-6)
            errors.append(o.error_m)
            iters.append(o.iterations)
        s = summarize_ms(times)
        out[path.stem] = {'type': rt.config.type, 'dof': rt.hand.dof, 'variables': rt.joint_map.nx,
                          'median_ms': s['median'], 'p99_ms': s['p99'], 'time_ms': s,
                          'cpu_time_ms': summarize_ms(cpu),
                          'mean_error_m': float(np.mean(errors)), 'max_error_m': float(np.max(errors)),
                          'iterations_median': float(np.median(iters)), 'iterations_max': int(np.max(iters))}
    return out


def versions() -> dict:
    import numpy
    import pinocchio
    v = {'python': platform.python_version(), 'numpy': numpy.__version__, 'pinocchio': pinocchio.__version__}
    for mod in ('dex_retargeting', 'torch', 'nlopt'):
        try:
            m = __import__(mod)
            v[mod] = getattr(m, '__version__', 'installed')
        except ImportError:
            v[mod] = None
    return v


def node_overhead(kp: np.ndarray) -> dict:
    """The real ``retargeting_node`` in this process (rclpy, its publishers, no subscribers): the time of
    its whole message callback ``on_hand`` vs the solve inside it, per OperatorHand message."""
    import rclpy
    from anyteleop_msgs.msg import OperatorHand

    from anyteleop_retargeting.retargeting_node import RetargetingNode
    rclpy.init(args=['--ros-args', '-p', 'robot:=ur5_allegro'])
    node = None
    try:
        node = RetargetingNode()
        callback = []
        for k in kp:
            m = OperatorHand()
            m.state = OperatorHand.STATE_TRACKING
            m.handedness = 'right'
            m.keypoints_wrist = np.asarray(k, dtype=float).reshape(-1).tolist()
            m.wrist_pose.orientation.w = 1.0
            m.wrist_pose.position.z = 0.5
            t0 = time.perf_counter()
            node.on_hand(m)
            callback.append((time.perf_counter() - t0) * 1e3)
        cb = summarize_ms(callback[10:])
        solve = node.solve_ms.summary()['median']
        return {'on_hand_ms': cb, 'solve_ms_median': solve, 'overhead_ms_median': cb['median'] - solve}
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', help='write the results as one JSON object to this path')
    ap.add_argument('--frames', type=int, default=0, help='use only the first N frames (default: all 621)')
    ap.add_argument('--no-peer', action='store_true', help='skip dex-retargeting even if installed')
    args = ap.parse_args()
    if not DATA.exists():
        print(f'missing input {DATA} (the shared data folder ../shared/data)', file=sys.stderr)
        return 2
    kp = np.load(DATA)['keypoints']
    if args.frames:
        kp = kp[:args.frames]
    with_peer = not args.no_peer
    peer_note = None
    if with_peer:
        try:
            import dex_retargeting  # noqa: F401
        except ImportError as e:
            with_peer = False
            peer_note = f'dex-retargeting not installed ({e}); install it with: {PEER_INSTALL}'
            print(f'NOTE: {peer_note}\n      reporting ours only.', file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        urdf = allegro_with_wrist(Path(tmp))
        vector = compare('vector', urdf, kp, with_peer)
        dexpilot = compare('dexpilot', urdf, kp, with_peer)
        sequences = {name: {'frames': len(seq), 'noise_m': NOISE_M, **compare('vector', urdf, seq, with_peer)}
                     for name, seq in ((n, sequence(n, kp)) for n in SEQUENCES)}
    hands = per_hand(kp)
    node = node_overhead(kp)
    result = {
        'benchmark': 'retargeting', 'frames': int(len(kp)), 'input': str(DATA.name),
        'case': 'allegro_right vector (same URDF, input, scaling 1.6, huber 0.02, smoothness 4e-3)',
        'ours': vector['ours'], 'peer': vector.get('peer'),
        'frames_ours_not_worse_pct': vector.get('frames_ours_not_worse_pct'),
        'vector': vector, 'dexpilot': dexpilot, 'sequences': sequences, 'per_hand': hands, 'node': node,
        'targets': {'median_ms_max': 1.0, 'p99_ms_max': 3.0, 'frames_ours_not_worse_pct_min': 95.0,
                    'sequences_cpu_median_ms_max': 1.0, 'sequences_converged_as_well_pct_min': 95.0},
        'peer_note': peer_note,
        'machine': {'processor': platform.processor(), 'machine': platform.machine(), 'cpu_count': os.cpu_count(),
                    'load_avg_1min': os.getloadavg()[0]},
        'versions': versions(), 'git_commit': benchlib.git_commit(),
    }
    print_table(result)
    benchlib.write_json(args.json, result)
    return 0


def print_table(r: dict) -> None:
    print(f"\nAllegro right, {r['frames']} frames of {r['input']} (load avg {r['machine']['load_avg_1min']:.1f})")
    print(f"{'case':<10} {'who':<6} {'median ms':>10} {'p99 ms':>8} {'cpu med':>8} {'cpu p99':>8} {'mean err m':>11} "
          f"{'objective':>10}")
    for case in ('vector', 'dexpilot'):
        for who in ('ours', 'peer'):
            s = r[case].get(who)
            if s:
                print(f"{case:<10} {who:<6} {s['median_ms']:>10.3f} {s['p99_ms']:>8.3f} "
                      f"{s['cpu_time_ms']['median']:>8.3f} {s['cpu_time_ms']['p99']:>8.3f} {s['mean_error_m']:>11.5f} "
                      f"{s['mean_objective']:>10.6f}")
        if r[case].get('peer'):
            c = r[case]
            print(f"{case:<10} same start (peer's previous solution): ours lower objective on "
                  f"{c['same_start']['ours_lower_objective_pct']:.1f} % of frames, error not worse on "
                  f"{c['same_start']['ours_not_worse_error_pct']:.1f} %")
            print(f"{case:<10} ours not worse on {c['frames_ours_not_worse_pct']:.1f} % of frames "
                  f"({c['frames_ours_not_worse_within_10um_pct']:.1f} % within 10 um), lower objective on "
                  f"{c['frames_ours_lower_objective_pct']:.1f} %, median speed-up {c['speedup_median']:.1f}x")
    print(f"\nAllegro right, vector, fast-changing sequences ({', '.join(GESTURES)}; noise {NOISE_M * 1e3:.0f} mm)")
    print(f"{'sequence':<26} {'who':<6} {'cpu med':>8} {'cpu p99':>8} {'mean err m':>11} {'objective':>10} "
          f"{'iters':>6}")
    for name, c in r['sequences'].items():
        for who in ('ours', 'peer'):
            s = c.get(who)
            if s:
                it = f"{s['iterations']['median']:>6.0f}" if 'iterations' in s else ''
                print(f"{name:<26} {who:<6} {s['cpu_time_ms']['median']:>8.3f} {s['cpu_time_ms']['p99']:>8.3f} "
                      f"{s['mean_error_m']:>11.5f} {s['mean_objective']:>10.6f} {it}")
        if c.get('peer'):
            print(f"{name:<26} cpu speed-up {c['cpu_speedup_median']:.1f}x; objective not worse than the peer's "
                  f"(+{c['objective_tolerance']:g}) on {c['frames_ours_converged_as_well_pct']:.1f} % of frames "
                  f"(each with its own previous solution); both from the peer's previous solution on "
                  f"{c['same_start']['ours_lower_objective_pct']:.1f} %, both from ours on "
                  f"{c['peer_from_ours']['ours_converged_as_well_pct']:.1f} %")
            print(f"{name:<26} distance from the own problem's optimum: ours p99 "
                  f"{c['ours']['optimality_gap']['p99']:.1e}, peer p99 {c['peer']['optimality_gap']['p99']:.1e}; "
                  f"ours not farther on {c['frames_ours_gap_not_larger_pct']:.1f} % of frames")
    if r['peer_note']:
        print(f"peer: {r['peer_note']}")
    n = r['node']
    print(f"\nretargeting_node.on_hand (whole message callback, in process): median {n['on_hand_ms']['median']:.3f} "
          f"ms, p99 {n['on_hand_ms']['p99']:.3f} ms; solve median {n['solve_ms_median']:.3f} ms; node overhead "
          f"{n['overhead_ms_median']:.3f} ms")
    print(f"\n{'hand config':<28} {'type':<9} {'dof':>4} {'median ms':>10} {'p99 ms':>8} {'cpu med':>8} "
          f"{'cpu p99':>8} {'mean err m':>11} {'iters':>6}")
    for name, h in r['per_hand'].items():
        print(f"{name:<28} {h['type']:<9} {h['dof']:>4} {h['median_ms']:>10.3f} {h['p99_ms']:>8.3f} "
              f"{h['cpu_time_ms']['median']:>8.3f} {h['cpu_time_ms']['p99']:>8.3f} "
              f"{h['mean_error_m']:>11.5f} {h['iterations_median']:>6.0f}")


if __name__ == '__main__':
    sys.exit(main())
