#!/usr/bin/env python3
"""Benchmark of camera drivers and hand detection. Prints a table; --json PATH writes the results.

Measured side by side in one run on the shared real video
(../shared/data/human_hand_video.mp4):

* ``raw_mediapipe_ms`` / ``detector_ms``: per-frame time of MediaPipe Hands
  alone and of the whole HandDetector (MediaPipe + wrist frame + RGB PnP +
  shape + tracking) on the same frames, interleaved frame by frame, at
  640x480 (centre crop + resize) and 1280x720, full and lite models;
  ``detector_overhead_ms``: the median of the per-frame differences.
* ``image_hop_ms`` / ``frames_lost``: camera_driver process -> subscriber
  process, 640x480 rgb8 at 30 Hz, capture stamp to subscriber callback, for
  the transport variants (Fast DDS defaults / large-segment SHM profile,
  reliable / best effort, SingleThreaded / Events executor), and the
  in-process capture mode (detector owns the camera: capture -> detection start).
* ``fps_one_camera`` / ``fps_two_cameras``: detections per second per camera
  with camera_driver + hand_detector processes at 30 Hz, one and two cameras
  at once, and the same with the in-process capture mode.

    .venv/bin/python test/bench/bench_detection.py [--quick] [--json results/bench_detection.json]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 230)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)

import benchlib  # noqa: E402
import numpy as np  # noqa: E402

from anyteleop_core.stats import summarize_ms  # noqa: E402
from anyteleop_ros.testing import SHARED_DATA, NodeProcess, TopicProbe, wait_for  # noqa: E402

VIDEO = SHARED_DATA / 'human_hand_video.mp4'
NS = '/bench'


# ----------------------------------------------------------------------------- helpers

def machine_info() -> dict:
    import cv2
    import mediapipe
    return {**benchlib.host(), 'numpy': np.__version__, 'opencv': cv2.__version__,
            'mediapipe': mediapipe.__version__, 'git_commit': benchlib.git_commit(),
            'git_dirty_detection': benchlib.git_dirty('anyteleop_detection', 'test/bench'),
            'loadavg_start': os.getloadavg()}


def cpu_seconds(procs) -> float:
    """User + system CPU time of the node processes (and their children) so far."""
    import psutil
    total = 0.0
    for p in procs:
        try:
            ps = psutil.Process(p.proc.pid)
            for q in [ps, *ps.children(recursive=True)]:
                t = q.cpu_times()
                total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def load_frames(n: int, size: tuple[int, int] | None):
    import cv2
    from anyteleop_detection.sources import Frame, FrameResizer
    cap = cv2.VideoCapture(str(VIDEO))
    resize = FrameResizer(*size) if size else None
    frames = []
    while len(frames) < n:
        ok, bgr = cap.read()
        if not ok:
            break
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        frames.append(resize(Frame(rgb, 0, 0)).rgb if resize else rgb)
    cap.release()
    return frames


# ----------------------------------------------------------------------------- 1. detector vs raw MediaPipe

def bench_detector(n_frames: int) -> dict:
    from mediapipe.python.solutions import hands as mp_hands

    from anyteleop_detection.camera_model import CameraIntrinsics
    from anyteleop_detection.detector import DetectorConfig, HandDetector
    out = {'detector_ms': {}, 'raw_mediapipe_ms': {}, 'detector_overhead_ms': {}, 'detected_fraction': {},
           'detector_cpu_ms': {}, 'raw_mediapipe_cpu_ms': {}, 'detector_overhead_cpu_ms': {}}
    for size in ((640, 480), (1280, 720)):
        frames = load_frames(n_frames, size if size != (1280, 720) else None)
        intr = CameraIntrinsics.from_fov(size[0], size[1], 60.0)
        for model, complexity in (('full', 1), ('lite', 0)):
            key = f'{size[0]}x{size[1]}_{model}'
            raw = mp_hands.Hands(static_image_mode=False, max_num_hands=1, model_complexity=complexity,
                                 min_detection_confidence=0.5, min_tracking_confidence=0.5)
            det = HandDetector(DetectorConfig(model=model, hands='right'))
            t_raw, t_det, c_raw, c_det, found = [], [], [], [], 0
            for i, rgb in enumerate(frames):
                c0, t0 = time.process_time(), time.perf_counter()
                raw.process(rgb)
                c1, t1 = time.process_time(), time.perf_counter()
                r = det.process(rgb, i / 30.0, intr)[0]
                c2, t2 = time.process_time(), time.perf_counter()
                t_raw.append((t1 - t0) * 1e3)
                t_det.append((t2 - t1) * 1e3)
                c_raw.append((c1 - c0) * 1e3)
                c_det.append((c2 - c1) * 1e3)
                found += r.state != 0
            raw.close()
            det.close()
            skip = min(10, len(frames) // 10)          # the first frames include graph warm-up
            out['raw_mediapipe_ms'][key] = summarize_ms(t_raw[skip:])
            out['detector_ms'][key] = summarize_ms(t_det[skip:])
            out['detector_overhead_ms'][key] = summarize_ms(np.subtract(t_det[skip:], t_raw[skip:]))
            out['detected_fraction'][key] = found / len(frames)
            # CPU time of the whole process (MediaPipe's worker threads included): robust to other load
            out['raw_mediapipe_cpu_ms'][key] = summarize_ms(c_raw[skip:])
            out['detector_cpu_ms'][key] = summarize_ms(c_det[skip:])
            out['detector_overhead_cpu_ms'][key] = summarize_ms(np.subtract(c_det[skip:], c_raw[skip:]))
            print(f'  {key}: raw {np.median(t_raw[skip:]):.2f} ms, detector {np.median(t_det[skip:]):.2f} ms '
                  f'(CPU {np.median(c_raw[skip:]):.2f} / {np.median(c_det[skip:]):.2f} ms), '
                  f'detected {found}/{len(frames)}', flush=True)
    return out


# ----------------------------------------------------------------------------- 2. image hop

HOP_VARIANTS = {
    # name: (env of both processes, subscriber reliability)
    'fastdds_default_reliable_single': ({'ANYTELEOP_FASTDDS_PROFILE': 'off', 'ANYTELEOP_EXECUTOR': 'single'},
                                        'reliable'),
    'fastdds_default_best_effort_single': ({'ANYTELEOP_FASTDDS_PROFILE': 'off', 'ANYTELEOP_EXECUTOR': 'single'},
                                           'best_effort'),
    'shm_profile_reliable_single': ({'ANYTELEOP_EXECUTOR': 'single'}, 'reliable'),
    'shm_profile_best_effort_events': ({}, 'best_effort'),
    'shm_profile_reliable_events': ({}, 'reliable'),          # the default of the nodes
}


def hop_subscriber(args) -> None:
    """Subprocess: subscribe to the image topic, record capture-stamp -> callback latency."""
    from anyteleop_detection import image_transport
    image_transport.configure_fastdds()
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image

    from anyteleop_ros.node_common import QOS_IMAGE, make_executor, stamp_to_ns
    rclpy.init()
    node = rclpy.create_node('hop_subscriber')
    qos = QOS_IMAGE if args.qos == 'reliable' else QoSProfile(depth=QOS_IMAGE.depth,
                                                              reliability=ReliabilityPolicy.BEST_EFFORT)
    lat, stamps = [], set()

    def cb(msg):
        now = time.time_ns()
        s = stamp_to_ns(msg.header.stamp)
        lat.append((now - s) * 1e-6)
        stamps.add(s)
        np.frombuffer(msg.data, np.uint8)          # what a detector does first: view the pixels

    node.create_subscription(Image, args.topic, cb, qos)
    # like a detector it takes the camera_info too (a driver with wait_for_subscribers waits for both)
    node.create_subscription(CameraInfo, args.topic.rsplit('/', 1)[0] + '/camera_info', lambda _m: None, qos)
    ex = make_executor()
    ex.add_node(node)
    deadline = time.monotonic() + args.n / 30.0 + 60
    last_change, last_n = time.monotonic(), 0
    while time.monotonic() < deadline and len(stamps) < args.n:
        ex.spin_once(timeout_sec=0.1)
        if len(stamps) != last_n:
            last_change, last_n = time.monotonic(), len(stamps)
        elif last_n and time.monotonic() - last_change > 3.0:
            break                                  # the stream ended with frames missing
    Path(args.out).write_text(json.dumps({'latency_ms': lat, 'received': len(stamps)}))
    node.destroy_node()
    rclpy.try_shutdown()


def bench_hop(name: str, env: dict, qos: str, n: int, tmp: Path) -> dict:
    out = tmp / f'hop_{name}.json'
    topic = f'{NS}/cam0/color/image_raw'
    sub = subprocess.Popen([sys.executable, __file__, '--hop-subscriber', '--topic', topic, '--n', str(n),
                            '--qos', qos, '--out', str(out)], env=dict(os.environ, **env))
    try:
        with NodeProcess('anyteleop_detection', 'camera_driver', name=f'driver_{name}', env=env, ros_args=[
                '-r', f'__ns:={NS}', '-p', f'video_path:={VIDEO}', '-p', 'width:=640', '-p', 'height:=480',
                '-p', f'max_frames:={n}', '-p', 'wait_for_subscribers:=1', '-p', 'loop:=true']) as drv:
            sub.wait(timeout=n / 30.0 + 120)
            drv.stop()
        load = os.getloadavg()[0]
    finally:
        if sub.poll() is None:
            sub.kill()
    res = json.loads(out.read_text())
    lat = res['latency_ms']
    return {'image_hop_ms': summarize_ms(lat), 'frames_lost': int(n - res['received']), 'frames': n,
            'loadavg_1min': load}


def bench_capture_hop(n: int, model: str) -> dict:
    """In-process capture: the detector owns the camera; hop = capture stamp -> start of detection."""
    with TopicProbe('bench_probe') as probe:
        from anyteleop_msgs.msg import HandDetection
        from diagnostic_msgs.msg import DiagnosticArray

        from anyteleop_ros.node_common import QOS_DIAGNOSTICS, parse_diagnostic_values
        probe.subscribe(f'{NS}/cam0/hand_detection', HandDetection)
        probe.subscribe('/diagnostics', DiagnosticArray, QOS_DIAGNOSTICS, keep=500)
        with NodeProcess('anyteleop_detection', 'hand_detector', name='capture_detector', ros_args=[
                '-r', f'__ns:={NS}', '-p', 'capture:=true', '-p', f'video_path:={VIDEO}', '-p', 'width:=640',
                '-p', 'height:=480', '-p', f'max_frames:={n}', '-p', f'model:={model}',
                '-p', 'wait_for_subscribers:=1']) as det:
            wait_for(lambda: probe.count(f'{NS}/cam0/hand_detection') >= 5, 120, 'detections', det)
            last_n, t_last = -1, time.monotonic()
            while time.monotonic() - t_last < 2.0:        # until the detections stop coming
                c = probe.count(f'{NS}/cam0/hand_detection')
                if c != last_n:
                    last_n, t_last = c, time.monotonic()
                time.sleep(0.1)
            time.sleep(1.2)                               # one more diagnostics period
            diag = None
            for arr in reversed(probe.get('/diagnostics')):
                for st in arr.status:
                    if st.name == f'{NS}/hand_detector' and diag is None:
                        diag = parse_diagnostic_values(st)
            received = len({(m.header.stamp.sec, m.header.stamp.nanosec) for m in probe.get(
                f'{NS}/cam0/hand_detection')})
    return {'image_hop_ms': {'median': diag.get('image_age_ms_median'), 'p99': diag.get('image_age_ms_p99'),
                             'n': int(diag.get('count', 0))},
            # no transport in-process: a frame is lost when the detector, still busy with the previous
            # one, never takes it (superseded in the one-frame mailbox); counted by the node
            'frames_lost': int(diag.get('capture_dropped', -1)), 'frames': n, 'frames_detected': received}


# ----------------------------------------------------------------------------- 3. sustained rate

def bench_fps(n_cameras: int, model: str, mode: str, seconds: float) -> dict:
    """Detections per second per camera, all cameras at once (30 Hz video each, 640x480)."""
    from anyteleop_msgs.msg import HandDetection
    from diagnostic_msgs.msg import DiagnosticArray

    from anyteleop_ros.node_common import QOS_DIAGNOSTICS, parse_diagnostic_values
    cams = [f'cam{i}' for i in range(n_cameras)]
    procs = []
    with TopicProbe('bench_fps') as probe:
        for cam in cams:
            probe.subscribe(f'{NS}/{cam}/hand_detection', HandDetection)
        probe.subscribe('/diagnostics', DiagnosticArray, QOS_DIAGNOSTICS, keep=500)
        try:
            for cam in cams:
                common = ['-r', f'__ns:={NS}', '-p', f'camera_id:={cam}', '-p', f'video_path:={VIDEO}',
                          '-p', 'width:=640', '-p', 'height:=480']
                if mode == 'capture':
                    procs.append(NodeProcess('anyteleop_detection', 'hand_detector', name=f'det_{cam}', ros_args=[
                        *common, '-r', f'__node:=det_{cam}', '-p', 'capture:=true', '-p', f'model:={model}']))
                else:
                    procs.append(NodeProcess('anyteleop_detection', 'camera_driver', name=f'drv_{cam}', ros_args=[
                        *common, '-r', f'__node:=drv_{cam}']))
                    procs.append(NodeProcess('anyteleop_detection', 'hand_detector', name=f'det_{cam}', ros_args=[
                        '-r', f'__ns:={NS}', '-r', f'__node:=det_{cam}', '-p', f'camera_id:={cam}',
                        '-p', f'model:={model}']))
            wait_for(lambda: all(probe.count(f'{NS}/{c}/hand_detection') >= 30 for c in cams), 120,
                     'detections from every camera', *procs)
            start = {c: probe.count(f'{NS}/{c}/hand_detection') for c in cams}
            cpu0 = cpu_seconds(procs)
            cpu0_each = {p.name: cpu_seconds([p]) for p in procs}
            t0 = time.monotonic()
            load0 = os.getloadavg()[0]
            time.sleep(seconds)
            dt = time.monotonic() - t0
            cpu1 = cpu_seconds(procs)
            cpu1_each = {p.name: cpu_seconds([p]) for p in procs}
            end = {c: probe.count(f'{NS}/{c}/hand_detection') for c in cams}
            diags = {}
            for arr in reversed(probe.get('/diagnostics')):
                for st in arr.status:
                    diags.setdefault(st.name, parse_diagnostic_values(st))
        finally:
            for p in procs:
                p.stop()
    out = {}
    for c in cams:
        d = diags.get(f'{NS}/det_{c}', {})
        out[c] = {'fps': (end[c] - start[c]) / dt, 'proc_ms_median': d.get('proc_ms_median'),
                  'mediapipe_ms_median': d.get('mediapipe_ms_median'),
                  'image_age_ms_median': d.get('image_age_ms_median'),
                  'input_age_ms_median': d.get('input_age_ms_median'), 'frames_skipped': d.get('frames_skipped'),
                  'capture_dropped': d.get('capture_dropped')}
    out['min_fps'] = min(out[c]['fps'] for c in cams)
    out['loadavg_1min'] = load0
    # CPU cost of the whole pipeline (drivers + detectors) per detected frame, and the rate that cost
    # allows on this machine's cores if nothing else ran: the capacity, next to what the shared load left
    frames = sum(end[c] - start[c] for c in cams)
    out['cpu_ms_per_frame'] = (cpu1 - cpu0) * 1e3 / max(frames, 1)
    out['cpu_cores_used'] = (cpu1 - cpu0) / dt
    out['capacity_fps_per_camera'] = (os.cpu_count() or 1) * 1e3 / out['cpu_ms_per_frame'] / n_cameras
    out['cpu_ms_per_frame_by_process'] = {k: (cpu1_each[k] - cpu0_each[k]) * 1e3 / max(frames / n_cameras, 1)
                                          for k in cpu0_each}
    return out


# ----------------------------------------------------------------------------- main

def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', help='write the results here')
    ap.add_argument('--quick', action='store_true', help='fewer frames and shorter runs')
    ap.add_argument('--only', choices=['detector', 'hop', 'fps'], action='append')
    ap.add_argument('--hop-subscriber', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--topic')
    ap.add_argument('--n', type=int, default=300)
    ap.add_argument('--qos', default='reliable')
    ap.add_argument('--out')
    args = ap.parse_args()
    if args.hop_subscriber:
        hop_subscriber(args)
        return 0
    if not VIDEO.exists():
        print(f'{VIDEO} is absent: the benchmark needs ../shared/data', file=sys.stderr)
        return 2
    parts = set(args.only or ['detector', 'hop', 'fps'])
    n_frames = 120 if args.quick else 300
    hop_n = 150 if args.quick else 300
    seconds = 8.0 if args.quick else 15.0
    res: dict = {'machine': machine_info(), 'quick': args.quick}
    tmp = Path(os.environ.get('TMPDIR', '/tmp')) / f'bench_detection_{os.getpid()}'
    tmp.mkdir(parents=True, exist_ok=True)

    if 'detector' in parts:
        print(f'detector vs raw MediaPipe, {n_frames} frames per variant (interleaved):', flush=True)
        res.update(bench_detector(n_frames))
    if 'hop' in parts:
        print(f'image hop, 640x480 rgb8 at 30 Hz, {hop_n} frames per variant:', flush=True)
        res['image_hop_variants'] = {}
        for name, (env, qos) in HOP_VARIANTS.items():
            r = bench_hop(name, env, qos, hop_n, tmp)
            res['image_hop_variants'][name] = r
            print(f"  {name}: median {r['image_hop_ms']['median']:.2f} ms, p99 {r['image_hop_ms']['p99']:.2f} ms, "
                  f"lost {r['frames_lost']}/{hop_n}", flush=True)
        r = bench_capture_hop(hop_n, 'full')
        res['image_hop_variants']['in_process_capture'] = r
        print(f"  in_process_capture: median {r['image_hop_ms']['median']} ms, p99 {r['image_hop_ms']['p99']} ms, "
              f"not detected (detector busy) {r['frames_lost']}/{hop_n}", flush=True)
        chosen = 'shm_profile_reliable_events'
        res['image_hop_choice'] = chosen
        res['image_hop_ms'] = res['image_hop_variants'][chosen]['image_hop_ms']
        res['frames_lost'] = res['image_hop_variants'][chosen]['frames_lost']
        res['image_hop_ms_capture'] = res['image_hop_variants']['in_process_capture']['image_hop_ms']
        res['frames_lost_capture'] = res['image_hop_variants']['in_process_capture']['frames_lost']
    if 'fps' in parts:
        print(f'sustained detection rate, 30 Hz 640x480 video per camera, {seconds:.0f} s:', flush=True)
        res['fps_one_camera'], res['fps_two_cameras'] = {}, {}
        for mode in ('processes', 'capture'):
            for model in ('full', 'lite'):
                for n_cam, key in ((1, 'fps_one_camera'), (2, 'fps_two_cameras')):
                    r = bench_fps(n_cam, model, mode, seconds)
                    res[key][f'{model}_{mode}'] = r
                    cams = ', '.join(f"{c} {r[c]['fps']:.1f} Hz (proc {r[c]['proc_ms_median']} ms)"
                                     for c in r if c.startswith('cam'))
                    print(f'  {n_cam} camera(s), {model}, {mode}: {cams}; load {r["loadavg_1min"]:.1f}; '
                          f'CPU {r["cpu_ms_per_frame"]:.1f} ms/frame -> capacity '
                          f'{r["capacity_fps_per_camera"]:.1f} Hz per camera', flush=True)
    res['machine']['loadavg_end'] = os.getloadavg()

    print('\nsummary')
    if 'detector' in parts:
        print(f"{'variant':<16}{'raw MP median':>14}{'detector median':>17}{'overhead median':>17}{'detector p99':>14}"
              f"{'overhead CPU':>14}")
        for k in res['detector_ms']:
            print(f"{k:<16}{res['raw_mediapipe_ms'][k]['median']:>14.2f}{res['detector_ms'][k]['median']:>17.2f}"
                  f"{res['detector_overhead_ms'][k]['median']:>17.2f}{res['detector_ms'][k]['p99']:>14.2f}"
                  f"{res['detector_overhead_cpu_ms'][k]['median']:>14.2f}")
    if 'hop' in parts:
        print(f"{'hop variant':<38}{'median ms':>10}{'p99 ms':>10}{'lost':>6}")
        for k, v in res['image_hop_variants'].items():
            med, p99 = v['image_hop_ms']['median'], v['image_hop_ms']['p99']
            print(f"{k:<38}{med if med is not None else float('nan'):>10.2f}"
                  f"{p99 if p99 is not None else float('nan'):>10.2f}{v['frames_lost']:>6}")
    if 'fps' in parts:
        for key in ('fps_one_camera', 'fps_two_cameras'):
            for variant, r in res[key].items():
                print(f"{key:<16}{variant:<20} min {r['min_fps']:.1f} Hz (load {r['loadavg_1min']:.1f}), "
                      f"CPU {r['cpu_ms_per_frame']:.1f} ms/frame, "
                      f"capacity {r['capacity_fps_per_camera']:.1f} Hz/camera")
    benchlib.write_json(args.json, res)
    return 0


if __name__ == '__main__':
    sys.exit(main())
