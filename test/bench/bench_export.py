#!/usr/bin/env python3
"""Export benchmark: a bag recorded by the demo graph, exported by ``anyteleop export`` and loaded by the real
learning libraries; how far what they deliver is from the bag.

    .venv/bin/python test/bench/bench_export.py [--json PATH] [--duration S] [--bag BAG]

Records ``config/graphs/demo.yaml`` for ``--duration`` s (or takes ``--bag``), exports it (``--whole-bag``: the
demo starts no episode) as LeRobot v3.0, LeRobot v2.1 and robomimic HDF5, loads each with lerobot 0.4.4,
lerobot 0.3.3 and robomimic 0.3.0 in .venv-learn (scripts/setup_learning.sh; the install time is reported
when this run installed it) through a torch DataLoader / SequenceDataset, and compares every frame they
deliver with the bag alone (test/learning_env.py ``bag_reference``): the joint positions with
``/robot0/joint_states`` interpolated on their header stamps, and, for comparison, on the recorder's
receive times (the clock of the exporter before it used the stamps); the action with the last
``/robot0/joint_command`` at each frame, matched by joint name.

JSON keys: ``frames``, ``joint_position_error_rad`` (max over frames and joints, per loader),
``receive_clock_error_rad``, ``action_error_rad`` (per loader), ``loaded`` (per loader: loaded and
batched), ``export_s`` (per format), ``load_s`` (per loader), ``install_s`` (null when already installed),
``machine``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchlib import machine, write_json  # noqa: E402
from learning_env import ROOT, bag_reference, frame_stamps, learning_python, load  # noqa: E402

from anyteleop_core.bag import read_bag  # noqa: E402

FORMATS = {'lerobot': ['--format', 'lerobot'], 'lerobot-0.3': ['--format', 'lerobot', '--lerobot-version', 'v2.1'],
           'robomimic': ['--format', 'hdf5']}


def record(tmp: Path, duration: float) -> Path:
    bag = tmp / 'bag'
    cmd = [sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', str(ROOT / 'config/graphs/demo.yaml'),
           f'bag:={bag}', f'summary:={tmp / "summary.json"}', 'port:=0', f'duration:={duration}',
           '--duration', str(duration + 600)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=duration + 900, cwd=ROOT,
                       env=dict(os.environ, PYTHONUNBUFFERED='1'))
    if r.returncode != 0:
        sys.exit(f'the demo graph failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}')
    return bag


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--json', default=None)
    ap.add_argument('--duration', type=float, default=30.0, help='s of demo to record')
    ap.add_argument('--bag', type=Path, default=None, help='export this bag instead of recording one')
    args = ap.parse_args()
    t = time.monotonic()
    venv_ready = (ROOT / '.venv-learn' / '.stamp').exists()
    python = learning_python()
    install_s = None if venv_ready else round(time.monotonic() - t, 1)
    with tempfile.TemporaryDirectory(prefix='bench_export_') as d:
        tmp = Path(d)
        bag = args.bag or record(tmp, args.duration)
        msgs = read_bag(bag)
        export_s, load_s, got, summaries = {}, {}, {}, {}
        for kind, flags in FORMATS.items():
            out = tmp / ('demo.h5' if kind == 'robomimic' else kind)
            t = time.monotonic()
            r = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'export', str(bag), '--whole-bag',
                                '--out', str(out), *flags], capture_output=True, text=True, timeout=600)
            if r.returncode != 0:
                sys.exit(f'export {kind} failed:\n{r.stderr[-3000:]}')
            export_s[kind] = round(time.monotonic() - t, 2)
            t = time.monotonic()
            summaries[kind], got[kind] = load(python, kind, out, tmp)
            load_s[kind] = round(time.monotonic() - t, 2)
        (episode,) = pq.read_table(tmp / 'lerobot' / 'meta' / 'episodes').to_pylist()
        stamps = frame_stamps(episode['start_stamp'], got['lerobot']['timestamp'], summaries['lerobot']['fps'])
        ref = bag_reference(msgs, stamps)
    result = {
        'frames': len(stamps),
        'joint_position_error_rad': {k: float(np.abs(g['state'] - ref['state']).max()) for k, g in got.items()},
        'receive_clock_error_rad': float(np.abs(ref['state_by_receive_time'] - ref['state']).max()),
        'action_error_rad': {k: float(np.abs(g['action'] - ref['action']).max()) for k, g in got.items()},
        'loaded': {k: bool(len(g['state']) == len(stamps)) for k, g in got.items()},
        'versions': {k: s['version'] for k, s in summaries.items()},
        'export_s': export_s, 'load_s': load_s, 'install_s': install_s,
        'frames_within_joint_states': ref['covered'],
        'machine': machine(),
    }
    print(f'{result["frames"]} frames; max |delivered joint positions - /robot0/joint_states at the stamps|:')
    for k in got:
        print(f'  {k:12s} {result["versions"][k]:7s} state {result["joint_position_error_rad"][k]:.2e} rad, '
              f'action {result["action_error_rad"][k]:.2e} rad, export {export_s[k]:.1f} s, load {load_s[k]:.1f} s')
    print(f'  on the receive-time clock: {result["receive_clock_error_rad"]:.3f} rad')
    write_json(args.json, result)


if __name__ == '__main__':
    main()
