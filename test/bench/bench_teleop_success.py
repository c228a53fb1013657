"""Teleoperation success through the whole vision pipeline, with the synthetic operator in the loop.

    .venv/bin/python test/bench/bench_teleop_success.py --json out.json          # 20 trials per task
    .venv/bin/python test/bench/bench_teleop_success.py --quick --json out.json  # a smoke run

Each trial (:mod:`anyteleop_bringup.teleop_trial`) runs the operator model, the live-rendered synthetic
camera (``front_far`` rig, one RGB-D camera unless ``--rgb``), the MediaPipe hand detector, the fusion,
the retargeting, the motion generator and the pybullet sim in lockstep on the simulated clock, from the
scene's randomised initial state of its seed. Seeds: ``--tuned-seeds`` are the ones the operator and the
trial parameters were looked at on; the held-out seeds (from 100 up) were never looked at while tuning.

Keys: ``success_rate`` (per task, over all trials), ``success_rate_tuned`` / ``success_rate_held_out``,
``time_to_success_s`` (per task: median / min / max over the successful trials, or null),
``trials`` (one object per trial: success, time to success, robot and operator hand path lengths,
re-grasps, frames, detected frames, wall time, last phase, the task's detail), ``trial_wall_s``.
"""
from __future__ import annotations

import argparse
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
TUNED_SEEDS = (0, 1, 2, 3, 4, 5)
HELD_OUT_FROM = 100


def summary(times: list[float]) -> dict | None:
    if not times:
        return None
    return {'median': float(np.median(times)), 'min': float(min(times)), 'max': float(max(times)), 'n': len(times)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', default='')
    ap.add_argument('--quick', action='store_true', help='1 tuned + 2 held-out seeds per task')
    ap.add_argument('--trials', type=int, default=20, help='trials per task (the tuned seeds first)')
    ap.add_argument('--rgb', action='store_true', help='RGB only (no depth)')
    ap.add_argument('--timeout', type=float, default=25.0, help='simulated seconds per trial')
    ap.add_argument('--fps', type=float, default=15.0)
    a = ap.parse_args(argv)
    if a.quick:
        seeds = [TUNED_SEEDS[0], HELD_OUT_FROM, HELD_OUT_FROM + 1]
    else:
        seeds = list(TUNED_SEEDS[:a.trials]) + [HELD_OUT_FROM + i for i in range(max(a.trials - len(TUNED_SEEDS), 0))]
    renderer = Renderer()
    result = {'machine': benchlib.machine(), 'quick': a.quick, 'camera': 'rgb' if a.rgb else 'rgbd',
              'rig': TrialConfig.rig, 'fps': a.fps, 'timeout_s': a.timeout, 'tuned_seeds': list(TUNED_SEEDS),
              'held_out_seeds_from': HELD_OUT_FROM, 'success_rate': {}, 'success_rate_tuned': {},
              'success_rate_held_out': {}, 'time_to_success_s': {}, 'trials': {}, 'trial_wall_s': {}}
    for task in TASKS:
        rows = []
        for seed in seeds:
            t0 = time.perf_counter()
            r = run_trial(TrialConfig(scene=task, seed=seed, depth=not a.rgb, fps=a.fps, timeout_s=a.timeout),
                          renderer=renderer)
            d = r.as_dict()
            d['held_out'] = seed >= HELD_OUT_FROM
            rows.append(d)
            print(f'{task} seed {seed:3d}: {"solved" if r.success else "failed"}'
                  f'{f" in {r.time_to_success_s:.1f} s" if r.success else ""}; {r.detail}; last phase '
                  f'{r.last_phase}; re-grasps {r.regrasps}; detected {r.detected_frames}/{r.frames}; '
                  f'{time.perf_counter() - t0:.0f} s wall', flush=True)
            tally(result, task, rows)
            benchlib.write_json(a.json, result)      # after every trial: a cut-short run keeps what it measured
        ok, tuned, held = tally(result, task, rows)
        print(f'{task}: success {np.mean(ok):.0%} ({sum(ok)}/{len(ok)}; tuned {sum(tuned)}/{len(tuned)}, '
              f'held-out {sum(held)}/{len(held)})')
    benchlib.write_json(a.json, result)
    return 0


def tally(result: dict, task: str, rows: list[dict]) -> tuple[list, list, list]:
    """The task's figures in ``result`` from its trials so far; (all, tuned, held-out) successes."""
    ok = [x['success'] for x in rows]
    tuned = [x['success'] for x in rows if not x['held_out']]
    held = [x['success'] for x in rows if x['held_out']]
    result['success_rate'][task] = float(np.mean(ok))
    result['success_rate_tuned'][task] = float(np.mean(tuned)) if tuned else None
    result['success_rate_held_out'][task] = float(np.mean(held)) if held else None
    result['time_to_success_s'][task] = summary([x['time_to_success_s'] for x in rows if x['success']])
    result['trials'][task] = rows
    result['trial_wall_s'][task] = summary([x['wall_s'] for x in rows])
    result['machine']['loadavg_end'] = list(os.getloadavg())
    return ok, tuned, held


if __name__ == '__main__':
    raise SystemExit(main())
