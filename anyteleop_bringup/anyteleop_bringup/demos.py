"""What users do with recorded demonstrations (pure Python, no rclpy).

* :func:`load_demo` reads a teleoperation bag into time-stamped streams;
* :func:`split_episodes` cuts it into episodes with the task's success flag
  (from ``/scene/task_state``; the whole bag is one episode without it);
* :func:`resample` puts every stream on one uniform clock (zero-order hold);
* :func:`export_hdf5` and :func:`export_lerobot` write learning datasets;
* :func:`to_floating_hand` turns an arm-hand demonstration into a
  floating-hand one (the hand root's world pose as 6 free joints + the fingers).

Topic names follow docs/interfaces.md; the robot namespace (``/robot0``) and
the operator namespace (``/operator0``) are arguments.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from anyteleop_core.bag import read_bag
from anyteleop_core.interfaces import EPISODE_RUNNING
from anyteleop_core.robots import FLOATING_JOINTS
from anyteleop_core.transforms import matrix_to_quat, matrix_to_rpy, quat_to_matrix


@dataclass
class Stream:
    """Samples of one quantity: ``t`` (N,) seconds, ``values`` (N, ...)."""
    t: np.ndarray
    values: np.ndarray
    names: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Demo:
    streams: dict[str, Stream]
    episodes: list[tuple[float, float, bool, int]]   # (start, end, success, episode number)
    task: str = ''
    robot_ns: str = '/robot0'


def _t(msg, ts_ns: int, use_header: bool) -> float:
    if use_header and hasattr(msg, 'header'):
        st = msg.header.stamp
        if st.sec or st.nanosec:
            return st.sec + st.nanosec * 1e-9
    return ts_ns * 1e-9


def _pose7(p) -> list[float]:
    return [p.position.x, p.position.y, p.position.z,
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]


def _joint_stream(samples, field_name: str) -> Stream | None:
    """JointState samples -> positions (fixed joint order of the first message; others reordered)."""
    if not samples:
        return None
    names = list(samples[0][1].name)
    idx = {n: i for i, n in enumerate(names)}
    t, vals = [], []
    for ts, m in samples:
        v = np.full(len(names), np.nan)
        data = getattr(m, field_name)
        for n, x in zip(m.name, data):
            if n in idx:
                v[idx[n]] = x
        t.append(ts)
        vals.append(v)
    return Stream(np.asarray(t), np.asarray(vals), names)


def load_demo(bag: str | Path, robot_ns: str = '/robot0', operator_ns: str = '/operator0') -> Demo:
    """Read the streams of one robot and one operator from a teleop bag (receive-time clock)."""
    msgs = read_bag(bag)
    streams: dict[str, Stream] = {}

    def get(topic):
        return [(ts * 1e-9, m) for ts, m in msgs.get(topic, [])]
    js = get(f'{robot_ns}/joint_states')
    if s := _joint_stream(js, 'position'):
        streams['joint_positions'] = s
    if js and len(js[0][1].velocity):
        streams['joint_velocities'] = _joint_stream(js, 'velocity')
    cmd = get(f'{robot_ns}/joint_command')
    if cmd:
        names = list(cmd[0][1].joint_names)
        streams['joint_command'] = Stream(
            np.array([t for t, _ in cmd]),
            np.array([list(m.points[0].positions) if len(m.points) else [np.nan] * len(names) for _, m in cmd]),
            names)
    if s := _joint_stream(get(f'{robot_ns}/hand_target'), 'position'):
        streams['hand_target'] = s
    wt = get(f'{robot_ns}/wrist_target')
    if wt:
        streams['wrist_target'] = Stream(np.array([t for t, _ in wt]), np.array([_pose7(m.pose) for _, m in wt]))
    oh = get(f'{operator_ns}/operator_hand')
    if oh:
        t_oh = np.array([t for t, _ in oh])
        streams['operator_keypoints'] = Stream(t_oh, np.array([np.asarray(m.keypoints_wrist).reshape(21, 3)
                                                               for _, m in oh]))
        streams['operator_wrist'] = Stream(t_oh, np.array([_pose7(m.wrist_pose) for _, m in oh]))
        streams['operator_state'] = Stream(t_oh, np.array([m.state for _, m in oh]))
    op = get('/scene/object_poses')
    if op:
        names = list(op[0][1].names)
        vals = []
        for _, m in op:
            d = dict(zip(m.names, m.poses))
            vals.append([_pose7(d[n]) if n in d else [np.nan] * 7 for n in names])
        streams['object_poses'] = Stream(np.array([t for t, _ in op]), np.array(vals), names)
    task_state = get('/scene/task_state')
    episodes = split_episodes(task_state, streams)
    task = task_state[-1][1].task if task_state else ''
    return Demo(streams, episodes, task, robot_ns)


def split_episodes(task_states, streams: dict[str, Stream]) -> list[tuple[float, float, bool, int]]:
    """Episodes from TaskState messages: a run of EPISODE_RUNNING (then its end state)."""
    if not streams:
        return []
    t0 = min(s.t[0] for s in streams.values() if len(s))
    t1 = max(s.t[-1] for s in streams.values() if len(s))
    if not task_states:
        return [(t0, t1, False, 0)]
    episodes = []
    current = None
    for t, m in task_states:
        if m.episode_state == EPISODE_RUNNING:
            if current is None or current[2] != m.episode:
                if current is not None:
                    episodes.append((current[0], t, current[1], current[2]))
                current = [t, bool(m.success), m.episode]
            current[1] = current[1] or bool(m.success)
        elif current is not None:
            episodes.append((current[0], t, current[1] or bool(m.success), current[2]))
            current = None
    if current is not None:
        episodes.append((current[0], t1, current[1], current[2]))
    return episodes or [(t0, t1, False, 0)]


def resample(stream: Stream, t: np.ndarray) -> np.ndarray:
    """Zero-order hold: the last sample at or before each t (the first sample before it starts)."""
    idx = np.searchsorted(stream.t, t, side='right') - 1
    return stream.values[np.clip(idx, 0, len(stream) - 1)]


def episode_arrays(demo: Demo, start: float, end: float, rate: float = 30.0) -> dict[str, np.ndarray]:
    t = np.arange(start, end, 1.0 / rate)
    out = {'timestamps': t - start}
    for key, s in demo.streams.items():
        if len(s):
            out[key] = resample(s, t)
    return out


def _progress(items: Iterable, total: int, desc: str, show: bool):
    if not show:
        return items
    from tqdm import tqdm
    return tqdm(items, total=total, desc=desc, unit='episode')


def export_hdf5(bags: list[Path], out: Path, robot_ns: str = '/robot0', operator_ns: str = '/operator0',
                rate: float = 30.0, progress: bool = True) -> int:
    """One HDF5 file; a group per episode (``episode_0000``...) with a dataset per stream.

    Attributes: ``task``, ``success``, ``bag``, ``joint_names``, ``object_names``, ``rate``.
    Returns the number of episodes written.
    """
    import h5py
    demos = [(b, load_demo(b, robot_ns, operator_ns)) for b in bags]
    jobs = [(b, d, ep) for b, d in demos for ep in d.episodes]
    out.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(out, 'w') as f:
        f.attrs['format'] = 'anyteleop-demos-1'
        f.attrs['rate'] = rate
        for i, (bag, demo, (start, end, success, number)) in enumerate(
                _progress(jobs, len(jobs), f'export {out.name}', progress)):
            g = f.create_group(f'episode_{i:04d}')
            for key, arr in episode_arrays(demo, start, end, rate).items():
                g.create_dataset(key, data=arr, compression='gzip')
            g.attrs.update({'task': demo.task, 'success': bool(success), 'bag': str(bag), 'episode': int(number),
                            'rate': rate})
            for key in ('joint_positions', 'joint_command', 'hand_target', 'object_poses'):
                if key in demo.streams and demo.streams[key].names:
                    g.attrs[f'{key}_names'] = json.dumps(demo.streams[key].names)
    return len(jobs)


def export_lerobot(bags: list[Path], out: Path, robot_ns: str = '/robot0', operator_ns: str = '/operator0',
                   rate: float = 30.0, progress: bool = True) -> int:
    """The LeRobot dataset layout (v2): ``meta/info.json``, ``meta/episodes.jsonl``,
    ``meta/tasks.jsonl``, ``data/chunk-000/episode_XXXXXX.parquet``.

    ``observation.state`` = joint positions, ``action`` = the commanded joint positions,
    ``observation.environment_state`` = object poses (flattened), plus the operator keypoints.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq
    demos = [(b, load_demo(b, robot_ns, operator_ns)) for b in bags]
    jobs = [(b, d, ep) for b, d in demos for ep in d.episodes]
    (out / 'meta').mkdir(parents=True, exist_ok=True)
    (out / 'data' / 'chunk-000').mkdir(parents=True, exist_ok=True)
    tasks: dict[str, int] = {}
    episodes_meta = []
    total = 0
    features: dict = {}
    for i, (_bag, demo, (start, end, success, _number)) in enumerate(
            _progress(jobs, len(jobs), f'export {out.name}', progress)):
        arr = episode_arrays(demo, start, end, rate)
        n = len(arr['timestamps'])
        task_index = tasks.setdefault(demo.task or 'teleoperation', len(tasks))
        cols = {
            'timestamp': pa.array(arr['timestamps'].astype(np.float32)),
            'frame_index': pa.array(np.arange(n, dtype=np.int64)),
            'episode_index': pa.array(np.full(n, i, dtype=np.int64)),
            'index': pa.array(np.arange(total, total + n, dtype=np.int64)),
            'task_index': pa.array(np.full(n, task_index, dtype=np.int64)),
            'next.success': pa.array(np.r_[np.zeros(n - 1, bool), [bool(success)]] if n else np.zeros(0, bool)),
        }
        mapping = {'observation.state': 'joint_positions', 'action': 'joint_command',
                   'observation.environment_state': 'object_poses', 'observation.operator_keypoints':
                   'operator_keypoints'}
        for col, key in mapping.items():
            if key in arr:
                flat = arr[key].reshape(n, -1).astype(np.float32)
                cols[col] = pa.array(list(flat), type=pa.list_(pa.float32(), flat.shape[1]))
                names = demo.streams[key].names
                features[col] = {'dtype': 'float32', 'shape': [flat.shape[1]],
                                 'names': names if names and len(names) == flat.shape[1] else None}
        pq.write_table(pa.table(cols), out / 'data' / 'chunk-000' / f'episode_{i:06d}.parquet')
        episodes_meta.append({'episode_index': i, 'tasks': [demo.task or 'teleoperation'], 'length': n,
                              'success': bool(success)})
        total += n
    for col, dtype in (('timestamp', 'float32'), ('frame_index', 'int64'), ('episode_index', 'int64'),
                       ('index', 'int64'), ('task_index', 'int64'), ('next.success', 'bool')):
        features[col] = {'dtype': dtype, 'shape': [1], 'names': None}
    info = {'codebase_version': 'v2.1', 'robot_type': robot_ns.strip('/'), 'fps': rate,
            'total_episodes': len(jobs), 'total_frames': total, 'total_tasks': len(tasks),
            'total_chunks': 1, 'chunks_size': 1000, 'splits': {'train': f'0:{len(jobs)}'},
            'data_path': 'data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet',
            'video_path': None, 'features': features}
    (out / 'meta' / 'info.json').write_text(json.dumps(info, indent=2))
    (out / 'meta' / 'episodes.jsonl').write_text(''.join(json.dumps(e) + '\n' for e in episodes_meta))
    (out / 'meta' / 'tasks.jsonl').write_text(''.join(json.dumps({'task_index': v, 'task': k}) + '\n'
                                                      for k, v in tasks.items()))
    return len(jobs)


def to_floating_hand(joint_positions: np.ndarray, joint_names: list[str],
                     hand_root_pose: Callable[[np.ndarray], np.ndarray],
                     hand_joint_names: list[str]) -> tuple[np.ndarray, list[str]]:
    """Arm-hand joint trajectory -> floating-hand trajectory.

    ``hand_root_pose(q)`` gives the 4x4 world pose of the hand root for one
    arm-hand configuration (forward kinematics). Output columns: float_x,
    float_y, float_z (m), float_roll, float_pitch, float_yaw (rad, the URDF
    rpy convention, unwrapped over time), then the hand joints.
    """
    idx = [joint_names.index(n) for n in hand_joint_names]
    out = np.zeros((len(joint_positions), 6 + len(idx)))
    for i, q in enumerate(joint_positions):
        T = hand_root_pose(q)
        out[i, :3] = T[:3, 3]
        out[i, 3:6] = matrix_to_rpy(T[:3, :3])
        out[i, 6:] = q[idx]
    out[:, 3:6] = np.unwrap(out[:, 3:6], axis=0)
    return out, list(FLOATING_JOINTS) + list(hand_joint_names)


def pose7_to_matrix(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(p[3:7])
    T[:3, 3] = p[:3]
    return T


def matrix_to_pose7(T: np.ndarray) -> np.ndarray:
    return np.r_[T[:3, 3], matrix_to_quat(T[:3, :3])]
