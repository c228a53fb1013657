#!/usr/bin/env python3
"""Benchmark of the synthetic operator (anyteleop_detection.synthetic) through the project's hand detector.

    .venv/bin/python test/bench/bench_synthetic.py [--json PATH] [--fps 10] [--full] [--quick] [--model lite]

For each run (hand x background x camera distance) the scripted motion
``teleop_demo`` is rendered frame by frame and fed, in time order, to
``anyteleop_detection.detector.HandDetector`` (MediaPipe 0.10.21, full model,
tracking mode; one MediaPipe pass feeding an RGB-D and an RGB-only wrist
pose). Measured against the exact ground truth:

* ``detection_rate``: frames in which the detector reports the hand
  (tracking or re-acquired, right handedness), over the core segments (all
  but the two stress segments ``fast`` and ``edge_on``, meant to make one
  camera fail; those are reported separately);
* ``keypoint_2d_px``: image keypoint error (all 21 keypoints, detected frames);
* ``wrist_position_mm`` / ``wrist_rotation_deg`` per source ``rgb`` (PnP) and
  ``rgbd`` (depth fit): the detector's wrist pose vs the true wrist frame;
* ``render_ms``: render + read-back time of one 640x480 frame (Mesa llvmpipe
  via EGL), 1 camera, and per frame of the 3-camera rig;
* ``graph``: the real graph (``synthetic_camera`` and ``hand_detector`` in
  separate processes over DDS, cached playback at 30 Hz and live rendering):
  camera and detector rates, the detection rate over the core segments
  matched to the ground truth by stamp, and the age of a detection at
  arrival (``--no-graph`` skips it).

Default runs (6): right/left x plain/office, each hand at 0.30-0.50 m
(rig front_near), 0.41-0.60 m (front) and 0.64-0.80 m (front_far)
(``--full``: all 12 combinations; ``--quick``: 4 runs at 5 fps).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from anyteleop_core.stats import summarize_ms
from anyteleop_detection.synthetic import SyntheticOperator
from anyteleop_detection.synthetic.evaluate import evaluate, summarize

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

DEFAULT_RUNS = [  # (hand, background, rig)
    ('right', 'plain', 'front_near'), ('right', 'office', 'front'), ('right', 'office', 'front_far'),
    ('left', 'office', 'front_near'), ('left', 'plain', 'front'), ('left', 'plain', 'front_far'),
]
QUICK_RUNS = [('right', 'plain', 'front_near'), ('right', 'office', 'front_far'),
              ('left', 'office', 'front_near'), ('left', 'plain', 'front_far')]
FULL_RUNS = [(h, b, r) for h in ('right', 'left') for b in ('plain', 'office')
             for r in ('front_near', 'front', 'front_far')]


def machine(renderer_info: str) -> dict:
    return {**benchlib.machine(('numpy', 'mediapipe', 'moderngl', 'opencv-python-headless')),
            'gl_renderer': renderer_info, 'load_average': list(os.getloadavg())}


def render_timing(n: int = 60) -> tuple[dict, dict, str]:
    """Render-only time: 1 camera, and the 3-camera rig (per rig frame), over the demo motion."""
    single = SyntheticOperator('teleop_demo', rig='front', background='office')
    triple = SyntheticOperator('teleop_demo', rig='triple', background='office')
    ts = np.linspace(0, single.duration, n)
    one, three = [], []
    try:
        single.frame(0.0)   # warm-up: context, shaders, textures
        triple.frame(0.0)
        info = single.renderer.ctx.info['GL_RENDERER']
        for t in ts:
            t0 = time.perf_counter()
            single.frame(float(t))
            one.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            triple.frame(float(t))
            three.append((time.perf_counter() - t0) * 1e3)
    finally:
        single.close()
        triple.close()
    return summarize_ms(one), summarize_ms(three), info


def graph_run(mode: str, seconds: float = 20.0) -> dict:
    """synthetic_camera -> hand_detector as processes; rates and detection rate seen by a probe."""
    import random
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from anyteleop_msgs.msg import HandDetection, HandGroundTruth
    from sensor_msgs.msg import Image

    from anyteleop_ros.node_common import stamp_to_ns
    from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
    from anyteleop_detection.synthetic.cache import FrameCache
    build_s = 0.0
    if mode == 'cached':   # the node would build the same cache (same key) on its first run
        op = SyntheticOperator('teleop_demo', 'right', rig='front', cameras=['cam0'], background='plain')
        build_s = FrameCache(op, 30.0).build(progress=sys.stderr.isatty())
        op.close()
    ns = '/operator0'
    cam_args = ['-r', f'__ns:={ns}', '-p', 'cameras:=[cam0]', '-p', f'mode:={mode}', '-p', 'rate:=30.0']
    det_args = ['-r', f'__ns:={ns}', '-p', 'camera_id:=cam0', '-p', 'use_depth:=true']
    topics = {'image': (f'{ns}/cam0/color/image_raw', Image), 'truth': (f'{ns}/cam0/ground_truth', HandGroundTruth),
              'detection': (f'{ns}/cam0/hand_detection', HandDetection)}
    with TopicProbe('bench_synthetic') as probe, \
            NodeProcess('anyteleop_detection', 'hand_detector', ros_args=det_args, name='detector') as det, \
            NodeProcess('anyteleop_detection', 'synthetic_camera', ros_args=cam_args, name='camera') as cam:
        for topic, typ in topics.values():
            probe.subscribe(topic, typ)
        wait_for(lambda: probe.count(topics['detection'][0]) >= 30, 180, 'detections', cam, det)
        n0 = {k: probe.count(t) for k, (t, _) in topics.items()}
        t0 = time.monotonic()
        time.sleep(seconds)
        span = time.monotonic() - t0
        n1 = {k: probe.count(t) for k, (t, _) in topics.items()}
        truths = {stamp_to_ns(m.header.stamp): m for m in probe.get(topics['truth'][0])}
        dets = probe.get(topics['detection'][0])[n0['detection']:]
        arrival = probe.stamps[topics['detection'][0]][n0['detection']:]
    wall_minus_mono = time.time() - time.monotonic()
    matched = [(d, truths.get(stamp_to_ns(d.header.stamp))) for d in dets]
    core = [d for d, g in matched if g is not None and g.motion_segment not in ('fast', 'edge_on')]
    ages = [(a + wall_minus_mono - stamp_to_ns(d.header.stamp) * 1e-9) * 1e3 for d, a in zip(dets, arrival)]
    return {
        'mode': mode, 'seconds': span, 'cache_build_s': build_s,
        'camera_rate_hz': (n1['image'] - n0['image']) / span,
        'detector_rate_hz': (n1['detection'] - n0['detection']) / span,
        'detection_rate': float(np.mean([d.state != HandDetection.STATE_LOST for d in core])) if core else None,
        'detections_matched_to_truth': sum(g is not None for _, g in matched), 'detections': len(dets),
        'detection_age_ms': summarize_ms(ages),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--json', type=Path, help='write the results as one JSON object')
    ap.add_argument('--fps', type=float, default=10.0, help='frames per second of motion fed to the detector')
    ap.add_argument('--motion', default='teleop_demo')
    ap.add_argument('--model', choices=('full', 'lite'), default='full', help='MediaPipe hand model')
    ap.add_argument('--full', action='store_true', help='all 12 hand x background x distance runs')
    ap.add_argument('--quick', action='store_true', help='4 runs at 5 fps')
    ap.add_argument('--no-graph', action='store_true', help='skip the real-graph measurement')
    ap.add_argument('--scale-sweep', action='store_true',
                    help='also: wrist errors vs the operator\'s hand size (right/plain/front, first 14 s, 5 fps)')
    args = ap.parse_args(argv)
    runs = FULL_RUNS if args.full else QUICK_RUNS if args.quick else DEFAULT_RUNS
    fps = 5.0 if args.quick else args.fps
    t_start = time.monotonic()
    r1, r3, gl = render_timing(30 if args.quick else 60)
    all_results = []
    labels = []      # (hand, background, rig) of each result
    per_run = {}
    for hand, bg, rig in runs:
        name = f'{hand}/{bg}/{rig}'
        op = SyntheticOperator(args.motion, hand, rig=rig, background=bg, background_seed=len(per_run))
        t0 = time.monotonic()
        try:
            res = evaluate(op, fps=fps, model=args.model, progress=sys.stderr.isatty())
        finally:
            op.close()
        s = summarize(res)
        s['seconds'] = time.monotonic() - t0
        per_run[name] = s
        all_results.extend(res)
        labels.extend([(hand, bg, rig)] * len(res))
        print(f'{name:28s} {s["distance_m"]["min"]:.2f}-{s["distance_m"]["max"]:.2f} m  '
              f'detected {s["detection_rate"] * 100:5.1f} % (all segments {s["detection_rate_all_segments"] * 100:5.1f}'
              f' %)  2D {s["keypoint_2d_px"]["median"]:.1f} px  wrist rgbd '
              f'{s["wrist_position_mm"]["rgbd"]["median"]:.1f} mm  rgb {s["wrist_position_mm"]["rgb"]["median"]:.1f}'
              f' mm  ({s["seconds"]:.0f} s)', flush=True)
    graph = {}
    if not args.no_graph:
        for mode in ('cached', 'live'):
            g = graph_run(mode, 10.0 if args.quick else 20.0)
            graph[mode] = g
            print(f'graph {mode:6s}: camera {g["camera_rate_hz"]:.1f} Hz, detector {g["detector_rate_hz"]:.1f} Hz, '
                  f'detected {100 * (g["detection_rate"] or 0):.1f} %, detection age '
                  f'{g["detection_age_ms"]["median"]:.0f} ms median', flush=True)
    sweep = {}
    if args.scale_sweep:
        for scale in (0.9, 1.0, 1.15, 1.3):
            op = SyntheticOperator(args.motion, 'right', hand_scale=scale, rig='front', background='plain')
            try:
                ss = summarize(evaluate(op, fps=5.0, end=14.0))
            finally:
                op.close()
            sweep[f'{scale:g}'] = {'wrist_position_mm': ss['wrist_position_mm'], 'wrist_bias_camera_mm':
                                   ss['wrist_bias_camera_mm'], 'detection_rate': ss['detection_rate'],
                                   'keypoints_wrist_mm': ss['keypoints_wrist_mm']}
            print(f'hand_scale {scale:4.2f}: wrist rgbd {ss["wrist_position_mm"]["rgbd"]["median"]:.1f} mm, rgb '
                  f'{ss["wrist_position_mm"]["rgb"]["median"]:.1f} mm, bias rgbd {ss["wrist_bias_camera_mm"]["rgbd"]}'
                  f' rgb {ss["wrist_bias_camera_mm"]["rgb"]}', flush=True)
    total = summarize(all_results)
    by_hand = {h: summarize([r for r, lab in zip(all_results, labels) if lab[0] == h]) for h in ('right', 'left')}
    by_bg = {b: summarize([r for r, lab in zip(all_results, labels) if lab[1] == b]) for b in ('plain', 'office')}
    seg_rates = {}
    for r in all_results:
        seg_rates.setdefault(r.segment, []).append(r.detected)
    out = {
        'model': args.model,
        'detection_rate': total['detection_rate'],
        'detection_rate_all_segments': total['detection_rate_all_segments'],
        'detection_rate_stress': {s: float(np.mean(v)) for s, v in seg_rates.items() if s in ('fast', 'edge_on')},
        'detection_rate_by_hand': {h: v['detection_rate'] for h, v in by_hand.items()},
        'detection_rate_by_background': {b: v['detection_rate'] for b, v in by_bg.items()},
        'mediapipe_rate': total['mediapipe_rate'],
        'keypoint_2d_px': total['keypoint_2d_px'],
        'wrist_position_mm': total['wrist_position_mm'],
        'wrist_rotation_deg': total['wrist_rotation_deg'],
        'wrist_bias_camera_mm': total['wrist_bias_camera_mm'],
        'keypoints_wrist_mm': total['keypoints_wrist_mm'],
        'render_ms': r1,
        'render_ms_3_cameras': r3,
        'graph': graph,
        'hand_scale_sweep': sweep,
        'per_segment_detection_rate': {s: float(np.mean(v)) for s, v in seg_rates.items()},
        'distance_m': total['distance_m'],
        'runs': per_run,
        'frames': total['frames'],
        'fps': fps,
        'motion': args.motion,
        'detector': 'anyteleop_detection.detector.HandDetector (MediaPipe 0.10.21 full, tracking mode)',
        'machine': machine(gl),
        'seconds': time.monotonic() - t_start,
    }
    print()
    print(f'{"quantity":34s} {"median":>9s} {"p90":>9s}')
    for key, d in (('keypoint_2d_px', out['keypoint_2d_px']),
                   ('wrist_position_mm rgbd', out['wrist_position_mm']['rgbd']),
                   ('wrist_position_mm rgb', out['wrist_position_mm']['rgb']),
                   ('wrist_rotation_deg rgbd', out['wrist_rotation_deg']['rgbd']),
                   ('wrist_rotation_deg rgb', out['wrist_rotation_deg']['rgb']),
                   ('keypoints_wrist_mm', out['keypoints_wrist_mm'])):
        print(f'{key:34s} {d["median"]:9.2f} {d["p90"]:9.2f}')
    print(f'{"render_ms (1 camera)":34s} {r1["median"]:9.2f} {r1["p90"]:9.2f}')
    print(f'{"render_ms (3 cameras)":34s} {r3["median"]:9.2f} {r3["p90"]:9.2f}')
    print(f'detection rate {out["detection_rate"] * 100:.1f} % over {total["frames"]} frames (core segments); '
          f'by hand {out["detection_rate_by_hand"]}, by background {out["detection_rate_by_background"]}; '
          f'stress segments {out["detection_rate_stress"]}')
    print(f'wrist bias (estimate - truth, camera frame, mm): {out["wrist_bias_camera_mm"]}')
    print(f'{out["seconds"]:.0f} s, load average {out["machine"]["load_average"]}')
    benchlib.write_json(args.json, out)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
