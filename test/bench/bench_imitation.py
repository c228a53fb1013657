"""Imitation learning from demonstrations collected through the teleoperation chain (the paper's Table IV).

    .venv/bin/anyteleop collect --out demos/relocate --scene relocate --seeds 1000:1400 --want 30
    .venv/bin/python test/bench/bench_imitation.py --demos demos/relocate --trials 100 --json out.json

The demonstrations are a collection of ``anyteleop collect`` (learning.collect: each trial runs the
task-solving synthetic operator, live render, MediaPipe, fusion, retargeting, motion and pybullet in
lockstep and is recorded as the demo graph's bag; the successful ones are kept). For each training seed
(``--seeds``, 1 2 3) ``anyteleop train``'s code exports them (robomimic HDF5) and trains robomimic's BC
on them (learning.train, robomimic 0.3.0 in the learning venv, CPU), and ``anyteleop evaluate``'s code
runs the policy in the pybullet scene for ``--trials`` trials on seeds from ``--first-seed`` (5000:
no demonstration was collected there) with the sim's success rule.

Keys: ``demos`` (per task and embodiment: ``count`` of successful demonstrations used, ``attempts`` and
``success_rate`` of the collection trials, the robot, the collection's trial timeout), ``success_rate``
(per task and embodiment: ``mean`` and ``std`` over the training seeds, ``per_seed``, ``trials`` per seed,
and the paper's figure as ``paper``), ``train_s`` (per task and embodiment: ``mean`` and ``per_seed``,
robomimic's training loop only), ``evaluation`` (every trial), ``table`` (markdown, Table IV form),
the training settings and the machine.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import benchlib  # noqa: E402

from anyteleop_bringup.learning import evaluate, train  # noqa: E402
from anyteleop_bringup.learning.collect import load_manifest, successful_bags  # noqa: E402

#: the paper's Table IV (success rate of policies trained on AnyTeleop demonstrations, %)
PAPER = {'relocate': {'arm_hand': 70.0, 'floating_hand': 53.7}, 'flip_mug': {'arm_hand': 53.7, 'floating_hand': 47.3},
         'open_door': {'arm_hand': 79.7, 'floating_hand': 73.3}}


def key(embodiment: str) -> str:
    return embodiment.replace('-', '_').replace(' ', '_')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--demos', type=Path, nargs='+', required=True, help='collection directories (anyteleop collect)')
    ap.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3], help='training seeds')
    ap.add_argument('--trials', type=int, default=100, help='evaluation trials per training seed')
    ap.add_argument('--first-seed', type=int, default=evaluate.FIRST_SEED)
    ap.add_argument('--timeout', type=float, default=25.0, help='s of simulated time per evaluation trial')
    ap.add_argument('--epochs', type=int, default=50)
    ap.add_argument('--steps', type=int, default=100)
    ap.add_argument('--obs', nargs='+', default=list(train.OBS_KEYS), help='observation keys (anyteleop train --obs)')
    ap.add_argument('--models', type=Path, default=Path('/tmp/bench_imitation'), help='where the models go')
    ap.add_argument('--json', type=Path, default=None)
    a = ap.parse_args(argv)
    out = {'machine': benchlib.host(), 'settings': {'training_seeds': a.seeds, 'trials': a.trials,
                                                    'first_seed': a.first_seed, 'timeout_s': a.timeout,
                                                    'epochs': a.epochs, 'steps_per_epoch': a.steps,
                                                    'obs': a.obs, 'rate': train.RATE},
           'demos': {}, 'success_rate': {}, 'train_s': {}, 'evaluation': [], 'table': ''}
    results = []

    def save():
        if a.json:
            a.json.write_text(json.dumps(out, indent=1))

    for demo_dir in a.demos:
        manifest = load_manifest(demo_dir)
        bags = successful_bags(demo_dir)
        scene = manifest.get('scene', 'relocate')
        emb = key(evaluate.embodiment(scene))
        task = scene.replace('_floating', '')
        attempts = len(manifest['trials'])
        out['demos'].setdefault(task, {})[emb] = {
            'count': len(bags), 'attempts': attempts, 'success_rate': len(bags) / max(attempts, 1), 'scene': scene,
            'collection_timeout_s': manifest.get('timeout_s'), 'seeds': [int(b.name.split('_')[1]) for b in bags]}
        rates, times = [], []
        for s in a.seeds:
            model = a.models / f'{scene}_seed{s}'
            meta = train.train(bags, model, seed=s, epochs=a.epochs, steps=a.steps, obs_keys=tuple(a.obs))
            times.append(meta['train_s'])
            t0 = time.time()
            res = evaluate.evaluate_model(model, a.trials, a.first_seed, a.timeout)
            print(f'{scene} training seed {s}: {res["successes"]} of {res["trials"]} '
                  f'(trained {meta["train_s"]:.0f} s, evaluated {time.time() - t0:.0f} s)', flush=True)
            results.append(res)
            rates.append(res['success_rate'] * 100)
            out['evaluation'].append({k: v for k, v in res.items()})
            out['success_rate'].setdefault(task, {})[emb] = {
                'mean': float(np.mean(rates)), 'std': float(np.std(rates)), 'per_seed': rates, 'trials': a.trials,
                'paper': PAPER.get(task, {}).get(emb), 'robot': res['robot'], 'unit': '%'}
            out['train_s'].setdefault(task, {})[emb] = {'mean': float(np.mean(times)), 'per_seed': times}
            out['table'] = evaluate.table(results)
            save()
    print(out['table'])
    print(f'load: {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
