"""What users do with recorded demonstrations (pure Python, no rclpy).

* :func:`load_demo` reads a teleoperation bag into streams on the messages' own
  header stamps (capture time for the operator's data, the joint-state stamps
  for the robot; the recorder's receive time only where a message has no stamp);
* :func:`split_episodes` cuts it into episodes with the task's success flag
  (from ``/scene/task_state``: an episode runs from its start event on);
* :func:`episode_frames` puts every stream on one uniform clock from the
  episode start: continuous signals (joint positions and velocities, poses,
  keypoints) are interpolated between the two samples around each frame, commands
  and targets are held (the last one at or before the frame); no frame lies
  before a stream's first sample or after its last (the episode is clipped, with
  a warning, to where every stream has data: nothing is back-filled);
* :func:`prepare_export` does that for every episode of some bags (one joint
  order, by name, for state and action); :func:`export_robomimic` and
  :func:`export_lerobot` write it as a robomimic HDF5 file and a LeRobot
  (codebase v3.0) dataset;
* :func:`to_floating_hand` turns an arm-hand demonstration into a
  floating-hand one (the hand root's world pose as 6 free joints + the fingers).

Topic names follow docs/interfaces.md; the robot namespace (``/robot0``) and
the operator namespace (``/operator0``) are arguments.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from anyteleop_core.bag import read_bag
from anyteleop_core.hand import KEYPOINT_NAMES
from anyteleop_core.interfaces import EPISODE_RUNNING
from anyteleop_core.robots import FLOATING_JOINTS
from anyteleop_core.scenes import SceneConfigError, list_scenes, load_scene
from anyteleop_core.transforms import matrix_to_quat, matrix_to_rpy, quat_to_matrix

#: how each stream is put on the frame clock: interpolated ('linear'; 'pose': position linear,
#: quaternion normalised-linear) or held ('hold': the last sample at or before the frame)
LINEAR, POSE, HOLD = 'linear', 'pose', 'hold'
#: a held sample stamped this little after a frame counts as at the frame: frame times (``start + i / rate``)
#: and stamps (a sum of physics steps, rounded to ns) of the same instant differ by float rounding, and a
#: frame just before its own sample would hold the one of the previous frame
HOLD_TOLERANCE_S = 1e-6
POSE_FIELDS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')
#: robomimic's env_args "type": not one of robomimic's EnvType values (1 robosuite, 2 gym, 3 iGibson);
#: the environment is this project's pybullet scene, replayed by anyteleop, not by robomimic's EnvUtils
ANYTELEOP_ENV_TYPE = 101
LEROBOT_CODEBASE = 'v3.0'
STAT_QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)


class ExportError(ValueError):
    """A bag that cannot be exported as asked (no episode, no joint states, ...)."""


@dataclass
class Stream:
    """Samples of one quantity: ``t`` (N,) seconds (sorted), ``values`` (N, ...)."""
    t: np.ndarray
    values: np.ndarray
    names: list[str] = field(default_factory=list)
    kind: str = LINEAR

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Demo:
    streams: dict[str, Stream]
    episodes: list[tuple[float, float, bool, int]]   # (start, end, success, episode number) on the stamp clock
    task: str = ''
    robot_ns: str = '/robot0'
    bag_end: float = 0.0                             # the last stamp of any stream


def stamp_time(msg, ts_ns: int) -> float:
    """The message's header stamp (s); its receive time where it has no (or a zero) stamp."""
    st = getattr(getattr(msg, 'header', None), 'stamp', None)
    if st is not None and (st.sec or st.nanosec):
        return st.sec + st.nanosec * 1e-9
    return ts_ns * 1e-9


def _pose7(p) -> list[float]:
    return [p.position.x, p.position.y, p.position.z,
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]


def _sorted_stream(t, values, names=None, kind=LINEAR) -> Stream:
    t = np.asarray(t, dtype=float)
    order = np.argsort(t, kind='stable')
    return Stream(t[order], np.asarray(values, dtype=float)[order], list(names or []), kind)


def _named_rows(samples, names: list[str], get_names, get_values) -> tuple[list[float], list[np.ndarray]]:
    """(t, value row in ``names`` order) per message; a joint a message lacks is NaN."""
    idx = {n: i for i, n in enumerate(names)}
    t, rows = [], []
    for ts, m in samples:
        v = np.full(len(names), np.nan)
        for n, x in zip(get_names(m), get_values(m)):
            if n in idx:
                v[idx[n]] = x
        t.append(stamp_time(m, ts))
        rows.append(v)
    return t, rows


def _joint_stream(samples, field_name: str, kind: str = LINEAR) -> Stream | None:
    """JointState samples -> one field per joint, in the joint order of the first message (others by name)."""
    if not samples:
        return None
    names = list(samples[0][1].name)
    t, rows = _named_rows(samples, names, lambda m: m.name, lambda m: getattr(m, field_name))
    return _sorted_stream(t, rows, names, kind)


def load_demo(bag: str | Path, robot_ns: str = '/robot0', operator_ns: str = '/operator0') -> Demo:
    """Read the streams of one robot and one operator from a teleop bag (on the header-stamp clock).

    ``joint_command`` and ``hand_target`` are put in the joint order of ``joint_states`` (by name), so
    state, command and target columns are the same joints in the same order (retargeting lists the
    hand's joints in its own order: the Allegro thumb, ``joint_12.0``-``joint_15.0``, after
    ``joint_3.0``).
    """
    msgs = read_bag(bag)
    streams: dict[str, Stream] = {}

    def get(topic):
        return msgs.get(topic, [])
    js = get(f'{robot_ns}/joint_states')
    if s := _joint_stream(js, 'position'):
        streams['joint_positions'] = s
    if js and len(js[0][1].velocity):
        streams['joint_velocities'] = _joint_stream(js, 'velocity')
    cmd = get(f'{robot_ns}/joint_command')
    if cmd:
        cmd_names = list(cmd[0][1].joint_names)
        state_names = streams['joint_positions'].names if 'joint_positions' in streams else []
        names = [n for n in state_names if n in cmd_names] + [n for n in cmd_names if n not in state_names]
        t, rows = _named_rows(cmd, names, lambda m: m.joint_names,
                              lambda m: m.points[0].positions if len(m.points) else [])
        streams['joint_command'] = _sorted_stream(t, rows, names, HOLD)
    if s := _joint_stream(get(f'{robot_ns}/hand_target'), 'position', HOLD):
        state_names = streams['joint_positions'].names if 'joint_positions' in streams else []
        names = [n for n in state_names if n in s.names] + [n for n in s.names if n not in state_names]
        order = [s.names.index(n) for n in names]
        streams['hand_target'] = Stream(s.t, s.values[:, order], names, HOLD)
    wt = get(f'{robot_ns}/wrist_target')
    if wt:
        streams['wrist_target'] = _sorted_stream([stamp_time(m, ts) for ts, m in wt], [_pose7(m.pose) for _, m in wt],
                                                 POSE_FIELDS, HOLD)
    oh = get(f'{operator_ns}/operator_hand')
    if oh:
        t_oh = [stamp_time(m, ts) for ts, m in oh]
        kp_names = [f'{k}.{c}' for k in KEYPOINT_NAMES for c in 'xyz']
        streams['operator_keypoints'] = _sorted_stream(
            t_oh, [np.asarray(m.keypoints_wrist, dtype=float).reshape(21, 3) for _, m in oh], kp_names)
        streams['operator_wrist'] = _sorted_stream(t_oh, [_pose7(m.wrist_pose) for _, m in oh], POSE_FIELDS, POSE)
        streams['operator_state'] = _sorted_stream(t_oh, [m.state for _, m in oh], ['state'], HOLD)
    op = get('/scene/object_poses')
    if op:
        names = list(op[0][1].names)
        vals = []
        for _, m in op:
            d = dict(zip(m.names, m.poses))
            vals.append([_pose7(d[n]) if n in d else [np.nan] * 7 for n in names])
        streams['object_poses'] = _sorted_stream([stamp_time(m, ts) for ts, m in op], vals, names, POSE)
    task_state = sorted(((stamp_time(m, ts), m) for ts, m in get('/scene/task_state')), key=lambda x: x[0])
    bag_end = max((s.t[-1] for s in streams.values() if len(s)), default=0.0)
    episodes = split_episodes(task_state, bag_end)
    task = task_state[-1][1].task if task_state else ''
    return Demo(streams, episodes, task, robot_ns, bag_end)


def split_episodes(task_states, end: float) -> list[tuple[float, float, bool, int]]:
    """Episodes from (stamp, TaskState): a run of EPISODE_RUNNING (then its end state).

    An episode still running at the end of the bag ends at ``end``. No episode -> [].
    """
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
        episodes.append((current[0], max(end, current[0]), current[1], current[2]))
    return episodes


def resample(stream: Stream, t: np.ndarray) -> np.ndarray:
    """The stream at times ``t`` (which must lie within its first and last sample).

    'hold': the last sample at or before each t (up to :data:`HOLD_TOLERANCE_S`); 'linear': linear
    interpolation between the samples around t; 'pose' (last axis x y z qx qy qz qw): position linear, the quaternion
    interpolated linearly on the shorter arc and normalised.
    """
    t = np.asarray(t, dtype=float)
    n = len(stream)
    if stream.kind == HOLD or n == 1:
        return stream.values[np.clip(np.searchsorted(stream.t, t + HOLD_TOLERANCE_S, side='right') - 1, 0, n - 1)]
    hi = np.clip(np.searchsorted(stream.t, t, side='right'), 1, n - 1)
    lo = hi - 1
    dt = stream.t[hi] - stream.t[lo]
    w = np.clip(np.divide(t - stream.t[lo], dt, out=np.zeros_like(t), where=dt > 0), 0.0, 1.0)
    a, b = stream.values[lo], stream.values[hi]
    w = w.reshape((-1,) + (1,) * (a.ndim - 1))
    if stream.kind == LINEAR:
        return a + w * (b - a)
    out = a + w * (b - a)
    qa, qb = a[..., 3:7], b[..., 3:7]
    qb = np.where(np.sum(qa * qb, axis=-1, keepdims=True) < 0, -qb, qb)
    q = qa + w * (qb - qa)
    out[..., 3:7] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return out


@dataclass
class EpisodeFrames:
    """One episode on the frame clock."""
    arrays: dict[str, np.ndarray]       # 'timestamps' (s from the first frame) and one array per stream
    start: float                        # stamp of the first frame
    requested_start: float              # the episode's start event (or the bag's start with whole_bag)
    end: float
    success: bool
    number: int
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.arrays['timestamps'])


def episode_frames(demo: Demo, start: float, end: float, rate: float = 30.0, success: bool = False,
                   number: int = 0) -> EpisodeFrames:
    """Frames at ``rate`` from ``start`` (clipped to where every stream has data) to ``end``."""
    streams = {k: s for k, s in demo.streams.items() if len(s)}
    first = max((s.t[0] for s in streams.values()), default=start)
    last = min((s.t[-1] for s in streams.values()), default=start)
    warnings = []
    t0, t1 = max(start, first), min(end, last)
    if t0 > start + 1e-6:
        late = max(streams, key=lambda k: streams[k].t[0])
        warnings.append(f'episode {number}: starts {t0 - start:.3f} s after its start event: {late} has no data '
                        f'before then (frames before a stream\'s first message are not invented)')
    if t1 < end - 1.0 / rate:
        early = min(streams, key=lambda k: streams[k].t[-1])
        warnings.append(f'episode {number}: clipped {end - t1:.3f} s before its end: {early} ends there')
    n = int(math.floor((t1 - t0) * rate + 1e-9)) + 1 if t1 >= t0 else 0
    t = t0 + np.arange(n) / rate
    arrays = {'timestamps': t - t0}
    for key, s in streams.items():
        arrays[key] = resample(s, t)
    return EpisodeFrames(arrays, t0, start, end, success, number, warnings)


def episode_arrays(demo: Demo, start: float, end: float, rate: float = 30.0) -> dict[str, np.ndarray]:
    return episode_frames(demo, start, end, rate).arrays


@dataclass
class ExportEpisode:
    bag: Path
    task: str
    frames: EpisodeFrames


@dataclass
class Export:
    """What the writers write: episodes on one clock, with the names and the environment."""
    episodes: list[ExportEpisode]
    rate: float
    joint_names: list[str]              # state and action columns (one order, by name)
    object_names: list[str]
    robot: str                          # the robot model (config/robots name)
    scene: str | None
    seed: int | None
    robot_ns: str
    warnings: list[str]
    hand_target_names: list[str] = field(default_factory=list)   # the hand_target columns (joint_names order)

    def env_args(self) -> dict:
        task = next((e.task for e in self.episodes if e.task), '')
        return {'env_name': f'anyteleop/{self.scene or task or "teleoperation"}', 'type': ANYTELEOP_ENV_TYPE,
                'env_kwargs': {'scene': self.scene, 'robot': self.robot, 'robot_namespace': self.robot_ns,
                               'seed': self.seed, 'task': task, 'rate': self.rate}}


def _infer_scene(scene: str | None, task: str) -> str | None:
    if scene:
        return scene
    return task if task in list_scenes() else None


def _infer_robot(robot: str | None, scene: str | None, robot_ns: str) -> str:
    if robot:
        return robot
    if scene:
        try:
            return load_scene(scene).robot(robot_ns.strip('/')).robot
        except SceneConfigError as e:
            raise ExportError(f'cannot tell the robot model from scene {scene!r}: {e}; pass --robot') from e
    raise ExportError('cannot tell the robot model (no scene of the bag\'s task name): pass --robot')


def prepare_export(bags: list[Path], robot_ns: str = '/robot0', operator_ns: str = '/operator0',
                   rate: float = 30.0, whole_bag: bool = False, robot: str | None = None,
                   scene: str | None = None, seed: int | None = None, progress: bool = False) -> Export:
    """Every episode of ``bags`` on the frame clock. A bag without an episode is an error
    (:class:`ExportError`) unless ``whole_bag`` (then the bag is one episode, not successful)."""
    episodes: list[ExportEpisode] = []
    warnings: list[str] = []
    joint_names: list[str] | None = None
    object_names: list[str] = []
    hand_target_names: list[str] | None = None
    task = ''
    for bag in _progress(bags, len(bags), 'load', progress):
        demo = load_demo(bag, robot_ns, operator_ns)
        if 'joint_positions' not in demo.streams:
            raise ExportError(f'{bag}: no {robot_ns}/joint_states')
        names = demo.streams['joint_positions'].names
        if joint_names is None:
            joint_names = names
        elif names != joint_names:
            raise ExportError(f'{bag}: joint names {names} differ from the first bag\'s {joint_names}')
        if 'joint_command' in demo.streams and demo.streams['joint_command'].names != names:
            raise ExportError(f'{bag}: {robot_ns}/joint_command joints {demo.streams["joint_command"].names} '
                              f'are not the joint_states joints {names}')
        if 'hand_target' in demo.streams:
            ht = demo.streams['hand_target'].names
            if hand_target_names is None:
                hand_target_names = ht
            elif ht != hand_target_names:
                raise ExportError(f'{bag}: {robot_ns}/hand_target joints {ht} differ from the first bag\'s '
                                  f'{hand_target_names}')
        if 'object_poses' in demo.streams:
            object_names = object_names or demo.streams['object_poses'].names
        spans = demo.episodes
        if not spans:
            if not whole_bag:
                raise ExportError(f'{bag}: no episode (no episode start in /scene/task_state); '
                                  'export the whole bag as one episode with --whole-bag')
            first = min(s.t[0] for s in demo.streams.values() if len(s))
            spans = [(first, demo.bag_end, False, 0)]
            warnings.append(f'{bag}: no episode; the whole bag is exported as one (unsuccessful) episode')
        task = task or demo.task
        for start, end, success, number in spans:
            fr = episode_frames(demo, start, end, rate, success, number)
            warnings += [f'{bag}: {w}' for w in fr.warnings]
            if len(fr) < 2:
                warnings.append(f'{bag}: episode {number} has fewer than 2 frames where every stream has data: '
                                'left out')
                continue
            episodes.append(ExportEpisode(Path(bag), demo.task, fr))
    if not episodes:
        raise ExportError('no episode to export')
    scene = _infer_scene(scene, task)
    return Export(episodes, rate, joint_names or [], object_names, _infer_robot(robot, scene, robot_ns), scene, seed,
                  robot_ns, warnings, hand_target_names or [])


def _progress(items: Iterable, total: int, desc: str, show: bool):
    if not show:
        return items
    from tqdm import tqdm
    return tqdm(items, total=total, desc=desc, unit='bag')


def _flat(a: np.ndarray) -> np.ndarray:
    return a.reshape(len(a), -1)


#: the exported vector features: (robomimic obs key / LeRobot feature, stream key); state and action
#: are in the same joint order (Export.joint_names)
ROBOMIMIC_OBS = (('joint_positions', 'joint_positions'), ('joint_velocities', 'joint_velocities'),
                 ('object_poses', 'object_poses'), ('operator_keypoints', 'operator_keypoints'),
                 ('operator_wrist', 'operator_wrist'), ('operator_state', 'operator_state'),
                 ('hand_target', 'hand_target'), ('wrist_target', 'wrist_target'))
LEROBOT_FEATURES = (('observation.state', 'joint_positions'), ('observation.velocity', 'joint_velocities'),
                    ('observation.environment_state', 'object_poses'),
                    ('observation.operator_keypoints', 'operator_keypoints'),
                    ('observation.operator_wrist', 'operator_wrist'), ('action', 'joint_command'))


def feature_names(ex: Export, key: str) -> list[str]:
    """The name of every column of a stream's flattened array."""
    ep = ex.episodes[0].frames.arrays
    if key in ('joint_positions', 'joint_velocities', 'joint_command'):
        return list(ex.joint_names)
    if key == 'object_poses':
        return [f'{o}.{c}' for o in ex.object_names for c in POSE_FIELDS]
    if key == 'operator_keypoints':
        return [f'{k}.{c}' for k in KEYPOINT_NAMES for c in 'xyz']
    if key in ('operator_wrist', 'wrist_target'):
        return list(POSE_FIELDS)
    if key == 'operator_state':
        return ['state']
    if key == 'hand_target':
        return list(ex.hand_target_names) or [f'target.{i}' for i in range(_flat(ep[key]).shape[1])]
    raise KeyError(key)


def export_robomimic(ex: Export, out: Path) -> int:
    """The robomimic HDF5 layout (what robomimic 0.3.0's ``FileUtils.get_env_metadata_from_dataset``
    and ``SequenceDataset`` read).

    ``data`` attrs: ``total`` (frames), ``env_args`` (JSON: env_name, type, env_kwargs with scene,
    robot, seed), ``joint_names``, ``object_names``, ``rate`` and ``feature_names`` (JSON: the
    column names of every obs key). ``data/demo_<i>``: ``obs/<key>`` and ``next_obs/<key>`` (N, D)
    for the keys of ``ROBOMIMIC_OBS`` the bag has, ``actions`` (N, J) = the joint command in the
    ``joint_names`` order, ``rewards`` (1 on the last frame of a successful episode), ``dones`` (1 on
    the last frame); attrs ``num_samples``, ``task``, ``success``, ``bag``, ``episode``,
    ``start_stamp`` (s, header-stamp clock). Returns the number of episodes written.
    """
    import h5py
    out.parent.mkdir(parents=True, exist_ok=True)
    total = 0
    names = {}
    with h5py.File(out, 'w') as f:
        data = f.create_group('data')
        for i, ep in enumerate(ex.episodes):
            arr, n = ep.frames.arrays, len(ep.frames)
            g = data.create_group(f'demo_{i}')
            for key, stream in ROBOMIMIC_OBS:
                if stream not in arr:
                    continue
                x = _flat(arr[stream])
                names[key] = feature_names(ex, stream)
                g.create_dataset(f'obs/{key}', data=x, compression='gzip')
                g.create_dataset(f'next_obs/{key}', data=np.concatenate([x[1:], x[-1:]]), compression='gzip')
            action = arr['joint_command'] if 'joint_command' in arr else arr['joint_positions']
            g.create_dataset('actions', data=action, compression='gzip')
            rewards = np.zeros(n)
            rewards[-1] = float(ep.frames.success)
            dones = np.zeros(n, dtype=np.int64)
            dones[-1] = 1
            g.create_dataset('rewards', data=rewards)
            g.create_dataset('dones', data=dones)
            g.attrs.update({'num_samples': n, 'task': ep.task, 'success': bool(ep.frames.success),
                            'bag': str(ep.bag), 'episode': int(ep.frames.number), 'start_stamp': ep.frames.start})
            total += n
        data.attrs.update({'total': total, 'env_args': json.dumps(ex.env_args()),
                           'joint_names': json.dumps(ex.joint_names), 'object_names': json.dumps(ex.object_names),
                           'rate': ex.rate, 'feature_names': json.dumps(names)})
    return len(ex.episodes)


def feature_stats(x: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics of (N, D) values: min, max, mean, std, count, q01..q99."""
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    out = {'min': x.min(0).tolist(), 'max': x.max(0).tolist(), 'mean': x.mean(0).tolist(),
           'std': x.std(0).tolist(), 'count': [len(x)]}
    for q in STAT_QUANTILES:
        out[f'q{round(q * 100):02d}'] = np.quantile(x, q, axis=0).tolist()
    return out


def _pandas_index_metadata(index_name: str, columns: list[tuple[str, str]]) -> bytes:
    """The pandas schema metadata that makes ``pd.read_parquet`` use ``index_name`` as the index."""
    cols = [{'name': n, 'field_name': n, 'pandas_type': t, 'numpy_type': t, 'metadata': None} for n, t in columns]
    cols.append({'name': None, 'field_name': index_name, 'pandas_type': 'unicode', 'numpy_type': 'object',
                 'metadata': None})
    return json.dumps({'index_columns': [index_name], 'column_indexes': [], 'columns': cols,
                       'creator': {'library': 'pyarrow', 'version': '0'}, 'pandas_version': '2.0.0'}).encode()


LEROBOT_INDEX_FEATURES = (('next.reward', 'float32'), ('next.done', 'bool'), ('next.success', 'bool'),
                          ('timestamp', 'float32'), ('frame_index', 'int64'), ('episode_index', 'int64'),
                          ('index', 'int64'), ('task_index', 'int64'))


@dataclass
class _LeRobotEpisode:
    index: int
    task: str
    rows: dict[str, np.ndarray]         # column -> (N,) or (N, D)
    source: ExportEpisode


def _lerobot_episodes(ex: Export, fps: int) -> tuple[list[_LeRobotEpisode], dict[str, int], dict]:
    """Per episode the LeRobot columns; the task indices; the features (names for every vector)."""
    tasks: dict[str, int] = {}
    features: dict = {}
    out = []
    total = 0
    for i, ep in enumerate(ex.episodes):
        arr, n = ep.frames.arrays, len(ep.frames)
        task = ep.task or 'teleoperation'
        task_index = tasks.setdefault(task, len(tasks))
        rows: dict[str, np.ndarray] = {}
        for col, key in LEROBOT_FEATURES:
            if key in arr:
                rows[col] = _flat(arr[key]).astype(np.float32)
                features[col] = {'dtype': 'float32', 'shape': [rows[col].shape[1]], 'names': feature_names(ex, key)}
        done = np.zeros(n, bool)
        done[-1] = True
        rows['next.reward'] = (done & ep.frames.success).astype(np.float32)
        rows['next.done'] = done
        rows['next.success'] = done & ep.frames.success
        rows['timestamp'] = (np.arange(n) / fps).astype(np.float32)
        rows['frame_index'] = np.arange(n, dtype=np.int64)
        rows['episode_index'] = np.full(n, i, dtype=np.int64)
        rows['index'] = np.arange(total, total + n, dtype=np.int64)
        rows['task_index'] = np.full(n, task_index, dtype=np.int64)
        out.append(_LeRobotEpisode(i, task, rows, ep))
        total += n
    for col, dtype in LEROBOT_INDEX_FEATURES:
        features[col] = {'dtype': dtype, 'shape': [1], 'names': None}
    return out, tasks, features


def _arrow_table(rows_list: list[dict[str, np.ndarray]]):
    import pyarrow as pa
    cols = {}
    for k in rows_list[0]:
        x = np.concatenate([r[k] for r in rows_list])
        cols[k] = pa.FixedSizeListArray.from_arrays(pa.array(x.ravel()), x.shape[1]) if x.ndim == 2 else pa.array(x)
    return pa.table(cols)


def _lerobot_info(ex: Export, version: str, fps: int, episodes: list[_LeRobotEpisode], tasks: dict,
                  features: dict, chunks_size: int, **layout) -> dict:
    n = len(episodes)
    return {'codebase_version': version, 'robot_type': ex.robot, 'total_episodes': n,
            'total_frames': sum(len(e.source.frames) for e in episodes), 'total_tasks': len(tasks),
            **layout, 'chunks_size': chunks_size, 'fps': fps, 'splits': {'train': f'0:{n}'},
            'video_path': None, 'features': features,
            'anyteleop': {'joint_names': ex.joint_names, 'state_and_action_joint_order': 'joint_names',
                          'object_names': ex.object_names, 'env_args': ex.env_args(),
                          'clock': 'message header stamps (frames from each episode start event)'}}


def export_lerobot(ex: Export, out: Path, chunks_size: int = 1000, data_files_size_in_mb: float = 100.0,
                   codebase: str = LEROBOT_CODEBASE) -> int:
    """A LeRobot dataset: codebase v3.0 (lerobot 0.4.x) or, with ``codebase='v2.1'``, v2.1 (lerobot 0.3.x),
    what ``LeRobotDataset(repo_id, root=out)`` loads. Returns the number of episodes written.

    v3.0: ``meta/info.json`` (codebase_version, robot_type = the robot model, fps, totals, chunks_size,
    data_files_size_in_mb, data_path, features with ``names`` for every vector, and ``anyteleop``:
    the joint order, env_args, clock), ``meta/stats.json``, ``meta/tasks.parquet``,
    ``meta/episodes/chunk-000/file-000.parquet`` (per episode: index, tasks, length, data file,
    dataset_from/to_index, per-feature stats, success) and the frames in
    ``data/chunk-{chunk:03d}/file-{file:03d}.parquet``: episodes are appended to a file until it
    would pass ``data_files_size_in_mb`` (raw size), and ``chunks_size`` files make a chunk.
    v2.1: ``meta/info.json``, ``meta/episodes.jsonl``, ``meta/episodes_stats.jsonl``,
    ``meta/tasks.jsonl``, ``meta/stats.json`` and one file per episode,
    ``data/chunk-{episode // chunks_size:03d}/episode_{episode:06d}.parquet``.
    Features: ``observation.state`` (joint positions), ``observation.velocity``,
    ``observation.environment_state`` (object poses, flattened), ``observation.operator_keypoints``
    (63), ``observation.operator_wrist`` (7), ``action`` (the joint command; same joint order as the
    state), ``next.reward``, ``next.done``, ``next.success`` and LeRobot's index columns.
    """
    if codebase not in ('v3.0', 'v2.1'):
        raise ExportError(f'LeRobot codebase {codebase!r}: v3.0 or v2.1')
    if abs(ex.rate - round(ex.rate)) > 1e-9:
        raise ExportError(f'LeRobot needs an integer fps: --rate {ex.rate}')
    fps = int(round(ex.rate))
    episodes, tasks, features = _lerobot_episodes(ex, fps)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'meta').mkdir(exist_ok=True)
    stats = {k: feature_stats(np.concatenate([e.rows[k] for e in episodes])) for k in episodes[0].rows}
    (out / 'meta' / 'stats.json').write_text(json.dumps(stats, indent=2))
    if codebase == 'v2.1':
        _write_lerobot_v21(ex, out, fps, episodes, tasks, features, chunks_size)
    else:
        _write_lerobot_v30(ex, out, fps, episodes, tasks, features, chunks_size, data_files_size_in_mb)
    return len(episodes)


def _write_lerobot_v30(ex, out, fps, episodes, tasks, features, chunks_size, data_files_size_in_mb):
    import pyarrow as pa
    import pyarrow.parquet as pq
    file_counter, file_rows, file_bytes = 0, [], 0
    episodes_meta = []

    def flush():
        nonlocal file_rows, file_bytes, file_counter
        chunk, fidx = divmod(file_counter, chunks_size)
        path = out / 'data' / f'chunk-{chunk:03d}' / f'file-{fidx:03d}.parquet'
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(_arrow_table(file_rows), path)
        file_counter += 1
        file_rows, file_bytes = [], 0

    for ep in episodes:
        size = sum(v.nbytes for v in ep.rows.values())
        if file_rows and (file_bytes + size) / 2 ** 20 >= data_files_size_in_mb:
            flush()
        chunk, fidx = divmod(file_counter, chunks_size)
        file_rows.append(ep.rows)
        file_bytes += size
        first = int(ep.rows['index'][0])
        meta = {'episode_index': ep.index, 'tasks': [ep.task], 'length': len(ep.source.frames),
                'data/chunk_index': chunk, 'data/file_index': fidx, 'dataset_from_index': first,
                'dataset_to_index': first + len(ep.source.frames)}
        for k, v in ep.rows.items():
            for stat, value in feature_stats(v).items():
                meta[f'stats/{k}/{stat}'] = value
        meta.update({'meta/episodes/chunk_index': 0, 'meta/episodes/file_index': 0,
                     'success': bool(ep.source.frames.success), 'bag': str(ep.source.bag),
                     'start_stamp': float(ep.source.frames.start)})
        episodes_meta.append(meta)
    flush()
    info = _lerobot_info(ex, 'v3.0', fps, episodes, tasks, features, chunks_size,
                         data_files_size_in_mb=data_files_size_in_mb, video_files_size_in_mb=200,
                         data_path='data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet')
    (out / 'meta' / 'info.json').write_text(json.dumps(info, indent=2))
    task_table = pa.table({'task_index': pa.array(list(tasks.values()), pa.int64()),
                           '__index_level_0__': pa.array(list(tasks), pa.large_string())})
    task_table = task_table.replace_schema_metadata(
        {b'pandas': _pandas_index_metadata('__index_level_0__', [('task_index', 'int64')])})
    pq.write_table(task_table, out / 'meta' / 'tasks.parquet')
    (out / 'meta' / 'episodes' / 'chunk-000').mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episodes_meta), out / 'meta' / 'episodes' / 'chunk-000' / 'file-000.parquet')


def _jsonl(path: Path, rows: list[dict]) -> None:
    path.write_text(''.join(json.dumps(r) + '\n' for r in rows))


def _write_lerobot_v21(ex, out, fps, episodes, tasks, features, chunks_size):
    import pyarrow.parquet as pq
    for ep in episodes:
        path = out / 'data' / f'chunk-{ep.index // chunks_size:03d}' / f'episode_{ep.index:06d}.parquet'
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(_arrow_table([ep.rows]), path)
    info = _lerobot_info(ex, 'v2.1', fps, episodes, tasks, features, chunks_size,
                         total_chunks=(len(episodes) - 1) // chunks_size + 1, total_videos=0,
                         data_path='data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet')
    (out / 'meta' / 'info.json').write_text(json.dumps(info, indent=2))
    _jsonl(out / 'meta' / 'episodes.jsonl',
           [{'episode_index': e.index, 'tasks': [e.task], 'length': len(e.source.frames),
             'success': bool(e.source.frames.success), 'bag': str(e.source.bag),
             'start_stamp': float(e.source.frames.start)} for e in episodes])
    _jsonl(out / 'meta' / 'episodes_stats.jsonl',
           [{'episode_index': e.index, 'stats': {k: feature_stats(v) for k, v in e.rows.items()}} for e in episodes])
    _jsonl(out / 'meta' / 'tasks.jsonl', [{'task_index': v, 'task': k} for k, v in tasks.items()])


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
