"""Collect demonstrations through the teleoperation chain: one trial per seed, each recorded as a bag.

    .venv/bin/python -m anyteleop_bringup.learning.collect --out demos/relocate --scene relocate \\
        --seeds 0:200 --want 30

Every trial (:mod:`anyteleop_bringup.teleop_trial`: the task-solving synthetic operator, live
render, MediaPipe, fusion, retargeting, motion, pybullet, in lockstep) writes its episode to
``OUT/seed_NNNNN`` (:class:`~anyteleop_bringup.learning.episode_bag.EpisodeBag`); a failed trial's
bag is deleted unless ``--keep-failed``. ``OUT/collect.json`` (rewritten after every trial) lists
every trial (seed, success, time to success, wall time, bag) and the count of successful ones.
A seed whose bag exists already is skipped (its row kept), so a collection can be resumed or extended.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from anyteleop_bringup.learning.episode_bag import EpisodeBag
from anyteleop_bringup.teleop_trial import Trial, TrialConfig
from anyteleop_detection.synthetic.renderer import Renderer

MANIFEST = 'collect.json'
#: simulated s per trial: the operator's successful relocate trials without a re-grasp reach success in 11.1-15.7 s
#: (bench_teleop_success) and hold it 0.5 s, so a failed trial is cut at 18 s instead of
#: the trial's 25 s (35 s in bench_teleop_success, which leaves time for a re-grasp)
COLLECT_TIMEOUT_S = 18.0


def parse_seeds(text: str) -> list[int]:
    """``A:B`` (B excluded) or ``1,2,5``."""
    if ':' in text:
        a, b = text.split(':')
        return list(range(int(a), int(b)))
    return [int(s) for s in text.split(',') if s.strip()]


def bag_dir(out: Path, seed: int) -> Path:
    return out / f'seed_{seed:05d}'


def load_manifest(out: Path) -> dict:
    path = out / MANIFEST
    return json.loads(path.read_text()) if path.exists() else {'trials': []}


def successful_bags(out: Path) -> list[Path]:
    """The bags of the successful trials of a collection, in seed order."""
    rows = load_manifest(out)['trials']
    return [Path(out) / r['bag'] for r in sorted(rows, key=lambda r: r['seed'])
            if r['success'] and (Path(out) / r['bag']).is_dir()]


def record_trial(cfg: TrialConfig, path: Path, renderer: Renderer | None = None, keep_failed: bool = False):
    """One trial recorded to ``path``; returns its TrialResult (the bag is deleted if it failed and not kept)."""
    trial = Trial(cfg, renderer)
    try:
        trial.bag = EpisodeBag(path, trial.sim.task.name, success_hold_s=cfg.success_hold_s)
        try:
            result = trial.run()
        finally:
            trial.bag.close(trial.sim.time)
    finally:
        trial.close()
    if not result.success and not keep_failed:
        shutil.rmtree(path, ignore_errors=True)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='anyteleop collect', description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', type=Path, required=True, help='collection directory (bags and collect.json)')
    ap.add_argument('--scene', default='relocate')
    ap.add_argument('--seeds', default='1000:1200', help='A:B or a comma list (scene and operator seeds)')
    ap.add_argument('--want', type=int, default=0, help='stop after this many successful demos (0: all seeds)')
    ap.add_argument('--timeout', type=float, default=COLLECT_TIMEOUT_S, help='s of simulated time per trial')
    ap.add_argument('--keep-failed', action='store_true', help='keep the bags of failed trials')
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    manifest = load_manifest(a.out)
    manifest.update({'scene': a.scene, 'timeout_s': a.timeout})
    done = {r['seed'] for r in manifest['trials']}
    renderer = Renderer()
    for seed in parse_seeds(a.seeds):
        ok = sum(r['success'] for r in manifest['trials'])
        if a.want and ok >= a.want:
            break
        if seed in done:
            continue
        path = bag_dir(a.out, seed)
        shutil.rmtree(path, ignore_errors=True)          # a bag left by an interrupted trial
        t0 = time.time()
        try:
            r = record_trial(TrialConfig(scene=a.scene, seed=seed, timeout_s=a.timeout), path, renderer,
                             a.keep_failed)
        except Exception as e:  # noqa: BLE001 - one broken trial is reported and the collection goes on
            shutil.rmtree(path, ignore_errors=True)
            manifest['trials'].append({'seed': seed, 'success': False, 'error': f'{type(e).__name__}: {e}',
                                       'wall_s': round(time.time() - t0, 1), 'bag': None})
            print(f'seed {seed}: error {type(e).__name__}: {e}', flush=True)
            continue
        manifest['trials'].append({'seed': seed, 'success': r.success, 'time_to_success_s': r.time_to_success_s,
                                   'wall_s': round(time.time() - t0, 1), 'last_phase': r.last_phase,
                                   'timeout_s': a.timeout, 'bag': path.name if path.is_dir() else None})
        manifest['successful'] = sum(x['success'] for x in manifest['trials'])
        (a.out / MANIFEST).write_text(json.dumps(manifest, indent=1))
        print(f'seed {seed}: {"success" if r.success else "fail"} ({r.last_phase}, {time.time() - t0:.0f} s); '
              f'{manifest["successful"]} of {len(manifest["trials"])}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
