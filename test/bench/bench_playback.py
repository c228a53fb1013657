"""The synthetic camera's cached playback: decoding every frame vs the decoded frames (memory-mapped).

    .venv/bin/python test/bench/bench_playback.py [--seconds 20] [--json PATH]

The demo's synthetic operator (``teleop_demo``, one 640x480 RGB-D camera, 30 Hz) is rendered into a cache
in a temporary directory (once), then:

* ``load_ms``: one frame's ``FrameCache.load`` (median, p99 over every frame of the motion): JPEG + PNG
  decode vs the decoded frames' memory map (after one full loop filled it);
* ``node_cpu_percent``: the real ``synthetic_camera`` node process (100 = one core; its defaults, which
  render their own cache entry on the first run) publishing at 30 Hz for ``--seconds`` with a subscriber
  to its colour and depth images, ``decoded_playback`` false vs true (true: measured after one loop of
  the motion, when the decoded files are complete, as on every later run);
* the load average during the run.
"""
from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402


def load_times(cache, n: int) -> list[float]:
    out = []
    for i in range(n):
        t = time.perf_counter()
        cache.load(i, 'cam0')
        out.append((time.perf_counter() - t) * 1e3)
    return out


def node_cpu(cache_dir: Path, decoded: bool, seconds: float) -> dict:
    from sensor_msgs.msg import Image

    from anyteleop_msgs.msg import HandGroundTruth
    from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
    ros_args = ['-r', '__ns:=/bench', '--params-file', str(benchlib.REPO / 'config/nodes/synthetic_camera.yaml'),
                '-p', f'cache_dir:={cache_dir}', '-p', f'decoded_playback:={str(decoded).lower()}']
    probe = TopicProbe('bench_playback')
    probe.subscribe('/bench/cam0/color/image_raw', Image, keep=2)
    probe.subscribe('/bench/cam0/aligned_depth_to_color/image_raw', Image, keep=2)
    probe.subscribe('/bench/cam0/ground_truth', HandGroundTruth)            # one per frame: the count
    with NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=ros_args) as node:
        try:
            wait_for(lambda: probe.count('/bench/cam0/ground_truth') > 30, 300, 'frames', node)
            if decoded:          # one loop of the motion (27.5 s) fills the decoded files, then every run maps them
                time.sleep(30.0)
            proc = psutil.Process(node.proc.pid)
            n0, c0, t0 = probe.count('/bench/cam0/ground_truth'), sum(proc.cpu_times()[:2]), time.monotonic()
            time.sleep(seconds)
            dt = time.monotonic() - t0
            cpu = 100.0 * (sum(proc.cpu_times()[:2]) - c0) / dt
            rate = (probe.count('/bench/cam0/ground_truth') - n0) / dt
        finally:
            probe.close()
    return {'cpu_percent': cpu, 'rate_hz': rate, 'loadavg': os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--json', default=None)
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from anyteleop_detection import image_transport
    image_transport.configure_fastdds()          # this process subscribes to images, as a detector does
    from anyteleop_detection.synthetic.cache import FrameCache
    from anyteleop_detection.synthetic.scene import SyntheticOperator
    result = {'machine': benchlib.machine(), 'loadavg_start': os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix='bench_playback_') as tmp:
        root = Path(tmp)
        op = SyntheticOperator('teleop_demo', rig='front')
        build = FrameCache(op, 30.0, root)
        print(f'rendering {len(build)} frames into {build.dir} ...', flush=True)
        build.build(progress=True)
        n = len(build)
        plain = load_times(build, n)
        decoded = FrameCache(op, 30.0, root, decoded=True)
        load_times(decoded, n)                         # the first loop decodes and fills the files
        mapped = load_times(FrameCache(op, 30.0, root, decoded=True), n)[1:]
        result['load_ms'] = {k: {'median': float(np.median(v)), 'p99': float(np.percentile(v, 99)), 'n': len(v)}
                             for k, v in (('decode', plain), ('decoded_map', mapped))}
        print(f"load per frame: decode {result['load_ms']['decode']['median']:.2f} ms median, decoded map "
              f"{result['load_ms']['decoded_map']['median']:.3f} ms", flush=True)
        result['node_cpu_percent'] = {}
        for flag in (False, True):
            r = node_cpu(root, flag, args.seconds)
            result['node_cpu_percent']['decoded_playback' if flag else 'decode_every_frame'] = r
            print(f"synthetic_camera decoded_playback={flag}: {r['cpu_percent']:.1f} % CPU at {r['rate_hz']:.1f} Hz "
                  f"(load {r['loadavg']:.1f})", flush=True)
    result['loadavg_end'] = os.getloadavg()
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
