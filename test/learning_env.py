"""The learning libraries for the export tests: their venv (scripts/setup_learning.sh) and the loader
(test/learning_load.py) run in it as a subprocess."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
NO_TORCH_CPU = 3        # scripts/setup_learning.sh's exit code when no torch CPU wheel is on this machine


def learning_python() -> str:
    """The python of .venv-learn, installed first if needed (a stamp makes a second call instant)."""
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'setup_learning.sh')], capture_output=True, text=True,
                       timeout=1800)
    if r.returncode == NO_TORCH_CPU:
        pytest.skip(f'the learning libraries cannot be installed here: {r.stderr.strip()[-500:]}')
    assert r.returncode == 0, f'scripts/setup_learning.sh failed:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}'
    return r.stdout.strip().splitlines()[-1]


def load(python: str, kind: str, path: Path, tmp: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """Load an export with the real library and iterate it in batches: (the loader's JSON summary, what the
    library delivered per frame). ``kind``: lerobot (0.4.x, codebase v3.0), lerobot-0.3 (0.3.3, v2.1: the
    venv's lerobot-0.3 folder ahead on the path) or robomimic."""
    out = tmp / f'{kind}_loaded.npz'
    env = {'PATH': '/usr/bin:/bin', 'HOME': str(tmp), 'HF_HUB_OFFLINE': '1', 'HF_DATASETS_OFFLINE': '1',
           'HF_HOME': str(tmp / 'hf')}
    if kind == 'lerobot-0.3':
        env['PYTHONPATH'] = str(Path(python).parent.parent / 'lerobot-0.3')
    r = subprocess.run([python, str(ROOT / 'test' / 'learning_load.py'), kind.split('-')[0], str(path), str(out)],
                       capture_output=True, text=True, timeout=600, cwd=tmp, env=env)
    assert r.returncode == 0, f'{kind} failed to load {path}:\n{r.stdout[-3000:]}\n{r.stderr[-5000:]}'
    with np.load(out) as z:
        return json.loads(r.stdout.strip().splitlines()[-1]), dict(z)


def _stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def _joint_rows(samples, names, get_names, get_values, receive: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(times, values in ``names`` order) of joint messages, sorted by time: the header stamps, or with
    ``receive`` the recorder's receive times."""
    t = np.array([ts * 1e-9 if receive else _stamp(m) for ts, m in samples])
    q = np.array([[dict(zip(get_names(m), get_values(m)))[n] for n in names] for _, m in samples])
    order = np.argsort(t, kind='stable')
    return t[order], q[order]


def frame_stamps(start_stamp: float, timestamps: np.ndarray, fps: float) -> np.ndarray:
    """The header-stamp times a LeRobot export resampled its frames at: ``start + i / fps``. LeRobot's float32
    ``timestamp`` is up to 2 us off at 30 s, enough to move a command stamped within 2 us of a frame to the
    other side of it, so the frame index is recovered from it first."""
    return start_stamp + np.round(np.asarray(timestamps, dtype=float) * fps) / fps


def bag_reference(msgs: dict, stamps: np.ndarray, robot_ns: str = '/robot0') -> dict[str, np.ndarray | list]:
    """What an export of ``msgs`` (read_bag) must hold at the frame ``stamps``, computed from the bag alone:
    ``names`` (the joint-state order), ``state`` (joint_states interpolated linearly on their header stamps),
    ``state_by_receive_time`` (the same on the recorder's receive times), ``action`` (the last joint command at
    or before each stamp, by joint name in the ``names`` order); ``covered``: every stamp lies within the
    joint states and after the first command."""
    js = msgs[f'{robot_ns}/joint_states']
    names = list(js[0][1].name)
    out: dict = {'names': names}
    for key, receive in (('state', False), ('state_by_receive_time', True)):
        t, q = _joint_rows(js, names, lambda m: m.name, lambda m: m.position, receive)
        out[key] = np.stack([np.interp(stamps, t, q[:, j]) for j in range(len(names))], 1)
        if not receive:
            covered = t[0] <= stamps[0] and stamps[-1] <= t[-1]
    t_cmd, q_cmd = _joint_rows(msgs[f'{robot_ns}/joint_command'], names, lambda m: m.joint_names,
                               lambda m: m.points[0].positions)
    out['action'] = q_cmd[np.clip(np.searchsorted(t_cmd, stamps, side='right') - 1, 0, None)]
    out['covered'] = bool(covered and t_cmd[0] <= stamps[0])
    return out
