"""Teleoperation success through the whole vision pipeline, with the synthetic operator in the loop.

    .venv/bin/python test/bench/bench_teleop_success.py --json out.json          # 20 held-out + 10 tuned per task
    .venv/bin/python test/bench/bench_teleop_success.py --held-out-from 200 300 --json out.json   # two held-out sets
    .venv/bin/python test/bench/bench_teleop_success.py --quick --json out.json  # a smoke run

Each trial (:mod:`anyteleop_bringup.teleop_trial`) runs the operator model, the live-rendered synthetic
camera (``front_far`` rig, one RGB-D camera unless ``--rgb``), the MediaPipe hand detector, the fusion,
the retargeting, the motion generator and the pybullet sim in lockstep on the simulated clock, from the
scene's randomised initial state of its seed. Seeds: ``TUNED_SEEDS`` (0-9, 100-113) are the ones the
operator and the trial parameters were looked at on (``--tuned N`` runs the first N of them); the
held-out seeds (``--trials N`` of them from each ``--held-out-from`` start, 200) were never looked at while
tuning.
``--workers 2`` runs two trials at a time, each process with its own renderer (every trial is lockstep:
the load changes its wall time, not its outcome).

Keys: ``success_rate`` (per task, over the held-out trials), ``success_rate_tuned`` / ``success_rate_held_out``,
``success_rate_held_out_by_set`` (per task, per held-out start seed), ``regrasps_held_out`` (per task: mean
re-grasps per held-out trial, held-out trials solved after a re-grasp),
``time_to_success_s`` (per task: median / min / max over the successful trials, or null),
``trials`` (one object per trial: success, time to success, robot and operator hand path lengths,
re-grasps, frames, detected frames, wall time, last phase, the task's detail), ``trial_wall_s``.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import benchlib  # noqa: E402

from anyteleop_bringup.teleop_trial import TrialConfig, run_trial  # noqa: E402
from anyteleop_detection.synthetic.renderer import Renderer  # noqa: E402

TASKS = ('relocate',)          # the tasks with an operator plan
#: the seeds the operator model, its plan and the trial's parameters were looked at on
TUNED_SEEDS = tuple(range(10)) + tuple(range(100, 114))
HELD_OUT_FROM = 200
#: simulated seconds per trial: a solved trial takes 12-16 s; the rest leaves room for one re-grasp
TIMEOUT_S = 35.0
_RENDERER: Renderer | None = None


def one_trial(job: tuple) -> dict:
    """One trial (in a worker process: the renderer is made once per process)."""
    global _RENDERER
    task, seed, held_out, kw = job
    _RENDERER = _RENDERER or Renderer()
    t0 = time.perf_counter()
    r = run_trial(TrialConfig(scene=task, seed=seed, **kw), renderer=_RENDERER)
    d = r.as_dict()
    d['held_out'] = held_out
    print(f'{task} seed {seed:3d}{" (held out)" if held_out else ""}: {"solved" if r.success else "failed"}'
          f'{f" in {r.time_to_success_s:.1f} s" if r.success else ""}; {r.detail}; last phase '
          f'{r.last_phase}; re-grasps {r.regrasps}; detected {r.detected_frames}/{r.frames}; '
          f'{time.perf_counter() - t0:.0f} s wall', flush=True)
    return d


def summary(times: list[float]) -> dict | None:
    if not times:
        return None
    return {'median': float(np.median(times)), 'min': float(min(times)), 'max': float(max(times)), 'n': len(times)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', default='')
    ap.add_argument('--quick', action='store_true', help='1 tuned + 2 held-out seeds per task')
    ap.add_argument('--trials', type=int, default=20, help='held-out trials per task')
    ap.add_argument('--held-out-from', type=int, nargs='+', default=[HELD_OUT_FROM],
                    help='the first seed of each held-out set (--trials seeds each)')
    ap.add_argument('--tuned', type=int, default=10, help='tuned seeds per task (the first of TUNED_SEEDS)')
    ap.add_argument('--workers', type=int, default=1, help='trials at a time (processes)')
    ap.add_argument('--rgb', action='store_true', help='RGB only (no depth)')
    ap.add_argument('--timeout', type=float, default=TIMEOUT_S, help='simulated seconds per trial')
    ap.add_argument('--fps', type=float, default=15.0)
    a = ap.parse_args(argv)
    if a.trials < 0 or a.tuned < 0 or a.workers < 1:
        ap.error('--trials and --tuned must be >= 0, --workers >= 1')
    n = 2 if a.quick else a.trials
    tuned = [TUNED_SEEDS[0]] if a.quick else list(TUNED_SEEDS[:a.tuned])
    sets = {start: [start + i for i in range(n)] for start in a.held_out_from}
    # the held-out sets interleaved (a run cut short has measured each of them alike)
    held = [s for group in zip(*sets.values()) for s in group]
    if set(held) & set(TUNED_SEEDS):
        ap.error(f'held-out seeds {sorted(set(held) & set(TUNED_SEEDS))} are tuned seeds')
    if len(set(held)) != len(held):
        ap.error('the held-out sets overlap')
    kw = {'depth': not a.rgb, 'fps': a.fps, 'timeout_s': a.timeout}
    result = {'machine': benchlib.machine(), 'quick': a.quick, 'camera': 'rgb' if a.rgb else 'rgbd',
              'rig': TrialConfig.rig, 'fps': a.fps, 'timeout_s': a.timeout, 'tuned_seeds': list(TUNED_SEEDS),
              'seeds_tuned': tuned, 'seeds_held_out': held, 'held_out_seeds_from': a.held_out_from,
              'held_out_sets': {str(k): v for k, v in sets.items()},
              'workers': a.workers, 'success_rate': {}, 'success_rate_tuned': {}, 'success_rate_held_out': {},
              'success_rate_held_out_by_set': {}, 'time_to_success_s': {}, 'trials': {}, 'trial_wall_s': {}}
    pool = multiprocessing.get_context('spawn').Pool(a.workers) if a.workers > 1 else None
    try:
        for task in TASKS:
            jobs = [(task, s, True, kw) for s in held] + [(task, s, False, kw) for s in tuned]
            rows = []
            for d in (pool.imap(one_trial, jobs) if pool else map(one_trial, jobs)):
                rows.append(d)
                tally(result, task, rows)
                benchlib.write_json(a.json, result)      # after every trial: a cut-short run keeps what it measured
            ok, t_ok, h_ok = tally(result, task, rows)
            print(f'{task}: held-out {sum(h_ok)}/{len(h_ok)}, tuned {sum(t_ok)}/{len(t_ok)}')
    finally:
        if pool:
            pool.close()
            pool.join()
    benchlib.write_json(a.json, result)
    return 0


def tally(result: dict, task: str, rows: list[dict]) -> tuple[list, list, list]:
    """The task's figures in ``result`` from its trials so far; (all, tuned, held-out) successes."""
    ok = [x['success'] for x in rows]
    tuned = [x['success'] for x in rows if not x['held_out']]
    held = [x['success'] for x in rows if x['held_out']]
    result['success_rate'][task] = float(np.mean(held)) if held else None
    result['success_rate_tuned'][task] = float(np.mean(tuned)) if tuned else None
    result['success_rate_held_out'][task] = float(np.mean(held)) if held else None
    result['success_rate_held_out_by_set'][task] = {
        start: float(np.mean(ok)) if ok else None
        for start, seeds in result['held_out_sets'].items()
        for ok in [[x['success'] for x in rows if x['held_out'] and x['seed'] in seeds]]}
    result['time_to_success_s'][task] = summary([x['time_to_success_s'] for x in rows if x['success']])
    result.setdefault('time_to_success_s_held_out', {})[task] = summary(
        [x['time_to_success_s'] for x in rows if x['success'] and x['held_out']])
    result.setdefault('regrasps_held_out', {})[task] = {
        'mean': float(np.mean([x['regrasps'] for x in rows if x['held_out']])) if held else None,
        'solved_after': sum(1 for x in rows if x['held_out'] and x['success'] and x['regrasps'] > 0)}
    result['trials'][task] = rows
    result['trial_wall_s'][task] = summary([x['wall_s'] for x in rows])
    result['machine']['loadavg_end'] = list(os.getloadavg())
    return ok, tuned, held


if __name__ == '__main__':
    raise SystemExit(main())
