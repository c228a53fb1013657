"""Behaviour cloning from collected demonstrations with robomimic (``anyteleop train``).

    anyteleop train DEMOS_DIR_OR_BAGS ... --out runs/relocate_bc --seed 1 [--epochs 50 --steps 100]

1. the bags (a collection directory of :mod:`.collect` gives its successful bags) are exported with
   ``anyteleop export``'s own code as robomimic HDF5 (``OUT/demos.h5``: frames at :data:`RATE`, the
   collection's camera rate, on the message stamps, state and action in one joint order);
2. ``OUT/train.h5``: the observations :data:`OBS_KEYS` (the measured joints, the object poses and
   ``time``, seconds since the episode's start; ``--obs`` can add others of the export, and
   ``wrist_target`` / ``hand_target`` are then the targets in force, the previous frame's),
   standardised per column (minus the mean over the demonstrations, divided by the standard deviation,
   at least :data:`MIN_STD`); the action is the frame's targets, :data:`ACTION_KEYS` (wrist x y z qx qy
   qz qw in the robot's base frame, then the 16 hand joints: what retargeting set after the frame's
   observation), per column ``(target - centre) / scale`` with the demonstrations' range: centre its
   middle, scale its half width x :data:`SCALE_MARGIN` (robomimic's BC policy ends in a tanh). The
   centre, scale and statistics are stored in the file's ``data`` attributes and in
   ``OUT/policy.json`` with the joint order (and the hand targets' joints), the observation and action
   keys and the frame rate;
3. robomimic's BC trains on it in the learning venv (:mod:`.robomimic_side`), CPU only; its
   checkpoint is ``OUT/model.pth``.

A policy then sets ``centre + scale * action`` once per frame as the motion generator's wrist and
hand targets, as retargeting does in teleoperation (:mod:`.evaluate`).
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
from anyteleop_bringup.learning.palm import DERIVED_OBS, PalmKinematics
from anyteleop_bringup.teleop_trial import TrialConfig

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SIDE = HERE / 'robomimic_side.py'
OBS_KEYS = ('joint_positions', 'object_poses', 'time')
#: the frame rate of the training data (Hz): the collection's camera rate, at which retargeting sets new targets
#: (a faster rate repeats each target, and the motion generator's target-velocity estimate sees it stand still)
RATE = TrialConfig.fps
#: the action's parts, in order: the wrist target (x y z qx qy qz qw, robot base frame) and the hand's joint targets
ACTION_KEYS = ('wrist_target', 'hand_target')
SCALE_MARGIN = 1.25
MIN_SCALE = 1e-3
MIN_STD = 0.05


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


def training_targets(demo) -> np.ndarray:
    """Per frame of an exported demonstration: the retargeted targets (:data:`ACTION_KEYS`) set at the
    frame, after its observation: what the policy hands the motion generator then."""
    return np.concatenate([demo[f'obs/{k}'][()] for k in ACTION_KEYS], axis=1)


def action_range(targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column the centre and half width of the demonstrations' targets, the half width x
    :data:`SCALE_MARGIN` (at least :data:`MIN_SCALE`): ``target = centre + scale * action``."""
    lo, hi = targets.min(0), targets.max(0)
    return (lo + hi) / 2, np.maximum((hi - lo) / 2 * SCALE_MARGIN, MIN_SCALE)


def observations(demo, key: str, rate: float, kin: PalmKinematics | None = None) -> np.ndarray:
    """An observation of an exported demonstration; ``time``: seconds since the episode's start; a target
    (:data:`ACTION_KEYS`): the one in force when the frame is observed, the previous frame's (the first
    frame's own at the first); a :data:`~.palm.DERIVED_OBS` key: from the joint positions and object poses
    by ``kin``."""
    if key == 'time':
        return (np.arange(int(demo.attrs['num_samples'])) / rate)[:, None]
    if key in DERIVED_OBS:
        return kin.observations(key, demo['obs/joint_positions'][()], demo['obs/object_poses'][()])
    x = demo[f'obs/{key}'][()]
    return np.concatenate([x[:1], x[:-1]]) if key in ACTION_KEYS else x


def normalise(x: np.ndarray, stats: dict) -> np.ndarray:
    return (np.asarray(x, dtype=float) - np.asarray(stats['mean'])) / np.asarray(stats['std'])


def make_training_file(export_h5: Path, out: Path, obs_keys=OBS_KEYS) -> dict:
    """``export_h5`` (anyteleop export, robomimic layout) -> the training file (see the module doc)."""
    import h5py
    with h5py.File(export_h5, 'r') as src:
        data = src['data']
        demo_keys = sorted(data, key=lambda k: int(k.split('_')[1]))
        env = json.loads(data.attrs['env_args'])['env_kwargs']
        kin = None
        if set(obs_keys) & set(DERIVED_OBS):
            kin = PalmKinematics(env['scene'], json.loads(data.attrs['joint_names']), env['robot_namespace'])
        targets = {k: training_targets(data[k]) for k in demo_keys}
        centre, scale = action_range(np.concatenate(list(targets.values())))
        rate = float(data.attrs['rate'])
        obs = {(k, key): observations(data[k], key, rate, kin) for k in demo_keys for key in obs_keys}
        stats = {}
        for key in obs_keys:
            x = np.concatenate([obs[k, key] for k in demo_keys])
            stats[key] = {'mean': x.mean(0).tolist(), 'std': np.maximum(x.std(0), MIN_STD).tolist()}
        with h5py.File(out, 'w') as f:
            g = f.create_group('data')
            for k in demo_keys:
                d = g.create_group(k)
                for key in obs_keys:
                    x = normalise(obs[k, key], stats[key])
                    d.create_dataset(f'obs/{key}', data=x)
                    d.create_dataset(f'next_obs/{key}', data=np.concatenate([x[1:], x[-1:]]))
                d.create_dataset('actions', data=np.clip((targets[k] - centre) / scale, -1.0, 1.0))
                for key in ('rewards', 'dones'):
                    d.create_dataset(key, data=data[k][key][()])
                d.attrs.update(dict(data[k].attrs))
            g.attrs.update(dict(data.attrs))
            g.attrs['action_centre'] = json.dumps(centre.tolist())
            g.attrs['action_scale'] = json.dumps(scale.tolist())
            g.attrs['obs_stats'] = json.dumps(stats)
            g.attrs['action'] = '([wrist_target, hand_target][t] - action_centre) / action_scale'
            meta = {'joint_names': json.loads(data.attrs['joint_names']),
                    'object_names': json.loads(data.attrs['object_names']), 'rate': float(data.attrs['rate']),
                    'hand_target_names': json.loads(data.attrs['feature_names'])['hand_target'],
                    'obs_keys': list(obs_keys), 'action_keys': list(ACTION_KEYS), 'obs_stats': stats,
                    'start_targets': {key: np.mean([data[k][f'obs/{key}'][0] for k in demo_keys], 0).tolist()
                                      for key in ACTION_KEYS},
                    'action_centre': centre.tolist(),
                    'action_scale': scale.tolist(),
                    'env_args': json.loads(data.attrs['env_args']), 'demos': len(demo_keys),
                    'frames': int(data.attrs['total'])}
    return meta


def train(bags: list[Path], out: Path, seed: int = 1, epochs: int = 50, steps: int = 100, batch: int = 100,
          hidden: tuple = (256, 256), lr: float = 1e-4, scene: str | None = None, obs_keys=OBS_KEYS,
          rate: float = RATE) -> dict:
    """Export, build the training file and train (see the module doc); returns the summary (also in
    ``OUT/policy.json``)."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    ex = demos.prepare_export(bags, rate=rate, scene=scene)
    demos.export_robomimic(ex, out / 'demos.h5')
    meta = make_training_file(out / 'demos.h5', out / 'train.h5', obs_keys)
    export_s = time.time() - t0
    cmd = [learning_python(), str(SIDE), 'train', str(out / 'train.h5'), str(out), '--seed', str(seed),
           '--epochs', str(epochs), '--steps', str(steps), '--batch', str(batch), '--lr', str(lr),
           '--hidden', *map(str, hidden), '--obs', *obs_keys]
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
    ap.add_argument('--obs', nargs='+', default=list(OBS_KEYS), help='observation keys of the export')
    ap.add_argument('--rate', type=float, default=RATE, help='frames per second of the training data')
    a = ap.parse_args(argv)
    bags = expand_bags(a.demos)
    if a.max_demos:
        bags = bags[:a.max_demos]
    if not bags:
        print('anyteleop train: no demonstrations', file=sys.stderr)
        return 2
    try:
        s = train(bags, a.out, a.seed, a.epochs, a.steps, a.batch, tuple(a.hidden), a.lr, a.scene, tuple(a.obs),
                  a.rate)
    except (LearningError, demos.ExportError) as e:
        print(f'anyteleop train: {e}', file=sys.stderr)
        return 1
    print(f'trained robomimic BC on {s["demos"]} demos ({s["frames"]} frames) in {s["train_s"]:.0f} s: '
          f'{s["checkpoint"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
