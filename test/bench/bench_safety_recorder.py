#!/usr/bin/env python3
"""What a SIGKILL of the recorder costs, after ``anyteleop bag recover``.

    .venv/bin/python test/bench/bench_safety_recorder.py [--json PATH] [--trials N] [--quick]

Each trial: a real recorder (mcap, default ``flush_interval``) records a real
``sequence_publisher`` (JointState at 100 Hz, HandDetection at 30 Hz) for a
few seconds; the recorder is killed with SIGKILL; ``anyteleop bag recover``
finalises the bag; ``recover_lost_s`` is the kill time minus the stamp of the
last message in the recovered bag (the recorder stamps messages with its
receive time), i.e. the bag time lost; the joint states in the bag must be a
contiguous prefix of the sequence. Quiet and with 4 CPU burner processes
(``loaded``); the figure per condition is the worst trial.

:func:`measure_recover_lost` is imported by ``bench_safety.py`` for its
``recover_lost_s`` key.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import benchlib  # noqa: E402
from anyteleop_core.bag import FLUSH_INTERVAL_S, read_bag  # noqa: E402
from anyteleop_ros.testing import NodeProcess, wait_for  # noqa: E402

BURNERS = 4
RECORD_S = 3.0
RATE_HZ = 100.0


def one_kill(record_s: float = RECORD_S) -> dict:
    """One recorder SIGKILL + recover: lost seconds, messages kept, whether they are a contiguous prefix."""
    with tempfile.TemporaryDirectory(prefix='bench-recover-') as tmp:
        bag = Path(tmp) / 'bag'
        with NodeProcess('anyteleop_bringup', 'recorder', ros_args=[
                '-p', f'output:={bag}', '-p', 'topics:=[/joint_states,/cam0/hand_detection]']) as rec, \
             NodeProcess('anyteleop_bringup', 'sequence_publisher', ros_args=[
                '-p', 'joint_states_count:=1000000', '-p', 'detections_count:=1000000',
                '-p', f'joint_states_rate:={RATE_HZ}', '-p', 'wait_for_subscribers:=1']) as pub:
            wait_for(lambda: any('publishing' in line for line in pub.lines()), 60, 'the publisher', rec, pub)
            time.sleep(record_s)
            t_kill = time.time()
            rec.signal(signal.SIGKILL)
            rec.wait(timeout=10)
            pub.stop()
        r = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'bag', 'recover', str(bag)],
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            raise RuntimeError(f'anyteleop bag recover failed: {r.stderr or r.stdout}')
        msgs = read_bag(bag)
    js = msgs.get('/joint_states', [])
    seqs = [int(m.header.frame_id) for _, m in js]
    last = max(t for topic in msgs.values() for t, _ in topic) * 1e-9 if js else float('nan')
    return {'lost_s': t_kill - last, 'joint_states': len(js), 'contiguous': seqs == list(range(len(seqs)))}


def measure_recover(loaded: bool, trials: int = 3, record_s: float = RECORD_S) -> dict:
    """``trials`` kills, quiet or with BURNERS busy processes; the worst loss and every trial."""
    with benchlib.cpu_burners(BURNERS if loaded else 0):
        runs = [one_kill(record_s) for _ in range(trials)]
        load = os.getloadavg()[0]
    return {'recover_lost_s': max(r['lost_s'] for r in runs), 'trials': runs, 'loadavg_1min': load,
            'all_contiguous': all(r['contiguous'] for r in runs)}


def measure_recover_lost(loaded: bool) -> float:
    """Seconds of bag time lost to a recorder SIGKILL after ``anyteleop bag recover`` (worst of 3 kills);
    ``loaded``: with 4 CPU burner processes."""
    return measure_recover(loaded)['recover_lost_s']


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--json', type=Path, help='write the results as one JSON object')
    ap.add_argument('--trials', type=int, default=3, help='kills per condition (default 3)')
    ap.add_argument('--quick', action='store_true', help='one kill per condition')
    args = ap.parse_args()
    trials = 1 if args.quick else args.trials
    result = {'machine': benchlib.machine(), 'flush_interval_s': FLUSH_INTERVAL_S, 'burners': BURNERS,
              'record_s': RECORD_S, 'trials': trials}
    for name, loaded in (('quiet', False), ('loaded', True)):
        result[name] = measure_recover(loaded, trials)
    print(f'recorder SIGKILL + anyteleop bag recover (flush_interval {FLUSH_INTERVAL_S} s, {trials} kill(s) each)')
    print(f'{"condition":<10} {"lost s (worst)":>15} {"per kill":>24} {"contiguous":>11} {"load 1 min":>11}')
    for name in ('quiet', 'loaded'):
        r = result[name]
        per = ' '.join(f'{t["lost_s"]:.3f}' for t in r['trials'])
        print(f'{name:<10} {r["recover_lost_s"]:>15.3f} {per:>24} {str(r["all_contiguous"]):>11} '
              f'{r["loadavg_1min"]:>11.1f}')
    result['recover_lost_s'] = {name: result[name]['recover_lost_s'] for name in ('quiet', 'loaded')}
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
