"""Behaviour cloning from collected demonstrations with robomimic (``anyteleop train``).

    anyteleop train DEMOS_DIR_OR_BAGS ... --out runs/relocate_bc --seed 1 [--epochs 50 --steps 100]

1. the bags (a collection directory of :mod:`.collect` gives its successful bags) are exported with
   ``anyteleop export``'s own code as robomimic HDF5 (``OUT/demos.h5``: 30 Hz frames on the message
   stamps, state and action in one joint order);
2. ``OUT/train.h5`` is that file with the observations standardised (per column: minus the mean over
   the demonstrations, divided by the standard deviation, at least :data:`MIN_STD`) and the training
   action: the joint target of the next frame
   relative to the measured joints now, ``(joint_command[t+1] - joint_positions[t]) / scale``, scaled
   per joint into [-1, 1] (robomimic's BC policy ends in a tanh); ``scale`` (the largest magnitude in
   the demonstrations x :data:`SCALE_MARGIN`) and the observation statistics are stored in the file's
   ``data`` attributes and in ``OUT/policy.json`` with the joint order, the observation keys and the
   frame rate;
3. robomimic's BC trains on it in the learning venv (:mod:`.robomimic_side`), CPU only; its
   checkpoint is ``OUT/model.pth``.

A policy then acts as ``q_target = joint_positions + scale * action`` once per frame
(:mod:`.evaluate`).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from anyteleop_bringup import demos
from anyteleop_bringup.learning.collect import successful_bags

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SIDE = HERE / 'robomimic_side.py'
OBS_KEYS = ('joint_positions', 'joint_velocities', 'object_poses')
SCALE_MARGIN = 1.25
MIN_SCALE = 1e-3
MIN_STD = 1e-3


class LearningError(RuntimeError):
    pass


def learning_python() -> str:
    """The learning venv's python (``ANYTELEOP_LEARN_PYTHON`` or ``.venv-learn/bin/python``)."""
    py = os.environ.get('ANYTELEOP_LEARN_PYTHON') or str(ROOT / '.venv-learn' / 'bin' / 'python')
    if not Path(py).exists():
        raise LearningError(f'no learning venv python at {py}: run `bash scripts/setup_learning.sh` '
                            '(installs robomimic and torch CPU into .venv-learn)')
    return py


def expand_bags(paths: list[Path]) -> list[Path]:
    """Collection directories (with collect.json) -> their successful bags; bags stay as given."""
    out = []
    for p in paths:
        out += successful_bags(p) if (Path(p) / 'collect.json').exists() else [Path(p)]
    return out


def training_actions(q: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """Per frame: the next frame's joint command relative to the measured joints now (rad)."""
    nxt = np.concatenate([cmd[1:], cmd[-1:]])
    return nxt - q


def normalise(x: np.ndarray, stats: dict) -> np.ndarray:
    return (np.asarray(x, dtype=float) - np.asarray(stats['mean'])) / np.asarray(stats['std'])


def make_training_file(export_h5: Path, out: Path) -> dict:
    """``export_h5`` (anyteleop export, robomimic layout) -> the training file (see the module doc)."""
    import h5py
    with h5py.File(export_h5, 'r') as src:
        data = src['data']
        demo_keys = sorted(data, key=lambda k: int(k.split('_')[1]))
        deltas = {k: training_actions(data[k]['obs/joint_positions'][()], data[k]['actions'][()]) for k in demo_keys}
        scale = np.maximum(np.abs(np.concatenate(list(deltas.values()))).max(0) * SCALE_MARGIN, MIN_SCALE)
        stats = {}
        for key in OBS_KEYS:
            x = np.concatenate([data[k][f'obs/{key}'][()] for k in demo_keys])
            stats[key] = {'mean': x.mean(0).tolist(), 'std': np.maximum(x.std(0), MIN_STD).tolist()}
        with h5py.File(out, 'w') as f:
            g = f.create_group('data')
            for k in demo_keys:
                d = g.create_group(k)
                for key in OBS_KEYS:
                    x = normalise(data[k][f'obs/{key}'][()], stats[key])
                    d.create_dataset(f'obs/{key}', data=x)
                    d.create_dataset(f'next_obs/{key}', data=np.concatenate([x[1:], x[-1:]]))
                d.create_dataset('actions', data=np.clip(deltas[k] / scale, -1.0, 1.0))
                for key in ('rewards', 'dones'):
                    d.create_dataset(key, data=data[k][key][()])
                d.attrs.update(dict(data[k].attrs))
            g.attrs.update(dict(data.attrs))
            g.attrs['action_scale'] = json.dumps(scale.tolist())
            g.attrs['obs_stats'] = json.dumps(stats)
            g.attrs['action'] = 'joint_command[t+1] - joint_positions[t], divided by action_scale'
            meta = {'joint_names': json.loads(data.attrs['joint_names']),
                    'object_names': json.loads(data.attrs['object_names']), 'rate': float(data.attrs['rate']),
                    'obs_keys': list(OBS_KEYS), 'obs_stats': stats, 'action_scale': scale.tolist(),
                    'env_args': json.loads(data.attrs['env_args']), 'demos': len(demo_keys),
                    'frames': int(data.attrs['total'])}
    return meta


def train(bags: list[Path], out: Path, seed: int = 1, epochs: int = 50, steps: int = 100, batch: int = 100,
          hidden: tuple = (256, 256), lr: float = 1e-4, scene: str | None = None) -> dict:
    """Export, build the training file and train (see the module doc); returns the summary (also in
    ``OUT/policy.json``)."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    ex = demos.prepare_export(bags, scene=scene)
    demos.export_robomimic(ex, out / 'demos.h5')
    meta = make_training_file(out / 'demos.h5', out / 'train.h5')
    export_s = time.time() - t0
    cmd = [learning_python(), str(SIDE), 'train', str(out / 'train.h5'), str(out), '--seed', str(seed),
           '--epochs', str(epochs), '--steps', str(steps), '--batch', str(batch), '--lr', str(lr),
           '--hidden', *map(str, hidden), '--obs', *OBS_KEYS]
    r = subprocess.run(cmd, capture_output=True, text=True)
    (out / 'train.log').write_text(r.stderr)
    lines = r.stdout.strip().splitlines()
    if r.returncode != 0 or not lines:
        raise LearningError(f'robomimic training failed (exit {r.returncode}; log {out / "train.log"}):\n'
                            f'{r.stderr[-3000:]}')
    summary = json.loads(lines[-1])
    if 'error' in summary:
        raise LearningError(summary['error'])
    meta.update(summary)
    meta.update({'export_s': export_s, 'bags': [str(b) for b in bags], 'warnings': ex.warnings})
    (out / 'policy.json').write_text(json.dumps(meta, indent=1))
    return meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='anyteleop train', description=__doc__.split('\n\n')[0])
    ap.add_argument('demos', nargs='+', type=Path, help='bags, or collection directories (their successful bags)')
    ap.add_argument('--out', type=Path, required=True)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--epochs', type=int, default=50)
    ap.add_argument('--steps', type=int, default=100, help='gradient steps per epoch')
    ap.add_argument('--batch', type=int, default=100)
    ap.add_argument('--hidden', type=int, nargs='+', default=[256, 256])
    ap.add_argument('--lr', type=float, default=1e-4)
    ap.add_argument('--max-demos', type=int, default=0, help='use the first N demonstrations (0: all)')
    ap.add_argument('--scene', default=None)
    a = ap.parse_args(argv)
    bags = expand_bags(a.demos)
    if a.max_demos:
        bags = bags[:a.max_demos]
    if not bags:
        print('anyteleop train: no demonstrations', file=sys.stderr)
        return 2
    try:
        s = train(bags, a.out, a.seed, a.epochs, a.steps, a.batch, tuple(a.hidden), a.lr, a.scene)
    except (LearningError, demos.ExportError) as e:
        print(f'anyteleop train: {e}', file=sys.stderr)
        return 1
    print(f'trained robomimic BC on {s["demos"]} demos ({s["frames"]} frames) in {s["train_s"]:.0f} s: '
          f'{s["checkpoint"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
