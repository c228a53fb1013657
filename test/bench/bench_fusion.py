#!/usr/bin/env python3
"""Benchmark of the multi-camera fusion (anyteleop_fusion), on synthetic ground truth.

    .venv/bin/python test/bench/bench_fusion.py [--json PATH] [--seeds N] [--quick]

Measures, in one run:

* ``fuse_ms``: time per fused frame of what the node does per frame without
  DDS (HandDetection -> Observation for each camera, input gate, pairing,
  Fuser.step, OperatorHand message), 2 cameras after calibration; also
  ``fuse_core_ms`` (Fuser.step alone), and both for 3 cameras and for the
  single-camera pass-through;
* ``calibration_error_deg``: relative rotation error after 50 frames
  (worst camera), 2 and 3 cameras, without and with an outlier frame every
  4 frames; mean over seeds (max in the detail); ``calibration_ms`` the time
  of the estimate itself;
* ``fused_vs_best_single_mm``: fused wrist position error minus the best
  single camera's, on occlusion sequences (cam0 degraded for 5 s), mean over
  the sequence after calibration; side by side with the naive baseline that
  switches between the cameras' absolute poses (mapped with the same
  self-calibration), and the largest step error at a camera switch for both;
* ``calibration_error_deg_real_detector`` (unless ``--no-rendered``, and only
  where anyteleop_detection's synthetic operator is installed): the same
  self-calibration on rendered images of the synthetic operator's
  ``calibration`` motion (3 s) through the real MediaPipe detector, stereo and
  triple rigs, RGB-D and RGB-only; ``--demo`` adds the whole ``teleop_demo``
  motion (27 s, stereo RGB-D: fused vs single-camera errors; slow).
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from anyteleop_core.stats import summarize_ms
from anyteleop_ros.testing import SHARED_DATA
from anyteleop_core.transforms import rotation_angle_deg
from anyteleop_fusion.fusion import Fuser
from anyteleop_fusion.fusion_node import fused_to_msg
from anyteleop_fusion.observation import observation_from_msg
from anyteleop_fusion.pairing import TimePairer
from anyteleop_fusion.synthetic_streams import (Degradation, Outliers, SyntheticRig, aligned_position_errors,
                                                single_camera_track, standard_cameras, to_detection_msg)
from anyteleop_fusion.validation import InputGate

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402


# ----------------------------------------------------------------------------- timing

def time_fusion(keypoints, n_cameras: int, frames: int = 1500) -> tuple[dict, dict]:
    """(per-frame node work incl. messages, Fuser.step alone) in ms, after calibration."""
    rig = SyntheticRig(standard_cameras(n_cameras), keypoints, seed=1,
                       degradations=[Degradation('cam0', 600, 800)] if n_cameras > 1 else [])
    cams = [c.name for c in rig.cameras]
    fuser = Fuser(cams)
    gate = InputGate(cams, max_age_s=1e9, max_future_s=1e9)
    pairer = TimePairer(cams)
    msgs = [{c: to_detection_msg(o, o.stamp_ns) for c, o in rig.frame(i).observations.items()}
            for i in range(frames)]
    full, core = [], []
    for i, per_cam in enumerate(msgs):
        t0 = time.perf_counter()
        core_ms = 0.0
        for c, m in per_cam.items():
            stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            obs = observation_from_msg(m, c, stamp)
            if gate.check(obs, stamp) is None:
                pairer.push(c, stamp, obs, stamp)
        for g in pairer.pop(stamp + 10**9):
            t1 = time.perf_counter()
            fused = fuser.step(g.items, g.anchor_ns)
            core_ms += (time.perf_counter() - t1) * 1e3
            fused_to_msg(fused, 'operator0/operator', 'operator0')
        ms = (time.perf_counter() - t0) * 1e3
        if i >= 100:                                    # after calibration
            full.append(ms)
            core.append(core_ms)
    return summarize_ms(full), summarize_ms(core)


# ----------------------------------------------------------------------------- calibration

def calibration_errors(keypoints, n_cameras: int, outliers: bool, seeds: int) -> dict:
    errs, ms, residuals = [], [], []
    for seed in range(seeds):
        cams = standard_cameras(n_cameras)
        outl = [Outliers(c.name, every=4, phase=k) for k, c in enumerate(cams[1:])] if outliers else []
        rig = SyntheticRig(cams, keypoints, outliers=outl, seed=100 + seed)
        fuser = Fuser([c.name for c in cams])
        for fr in rig.frames(50):
            t0 = time.perf_counter()
            fuser.step(fr.observations)
            dt = (time.perf_counter() - t0) * 1e3
        ms.append(dt)                                   # the frame that ran the estimate(s)
        cal = fuser.calibration
        assert cal.done, 'calibration did not finish in 50 frames'
        errs.append(max(rotation_angle_deg(cal.extrinsics[c.name].R, c.R) for c in cams[1:]))
        residuals.append(cal.residual_deg)
    return {'mean': float(np.mean(errs)), 'median': float(np.median(errs)), 'max': float(np.max(errs)),
            'n': seeds, 'residual_deg_mean': float(np.mean(residuals)), 'estimate_ms': summarize_ms(ms)}


# ----------------------------------------------------------------------------- occlusion

def naive_absolute_switching(fuser_outs, frames, fuser) -> np.ndarray:
    """Baseline: the selected camera's ABSOLUTE position mapped by the same calibration (R, t)."""
    P = []
    for o, fr in zip(fuser_outs, frames):
        if o.camera:
            e = fuser.calibration.extrinsics[o.camera]
            P.append(e.R @ fr.observations[o.camera].p + e.t)
        else:
            P.append(P[-1] if P else o.p)
    return np.array(P)


def switch_step_errors(P, G, cams) -> list[float]:
    return [float(np.linalg.norm((P[i] - P[i - 1]) - (G[i] - G[i - 1])))
            for i in range(1, len(P)) if cams[i] and cams[i - 1] and cams[i] != cams[i - 1]]


def occlusion(keypoints, n_cameras: int, seed: int, n: int = 600, start: int = 50) -> dict:
    cams = standard_cameras(n_cameras)
    rig = SyntheticRig(cams, keypoints, degradations=[Degradation('cam0', 200, 350)], seed=seed)
    fuser = Fuser([c.name for c in cams])
    frames = list(rig.frames(n))
    outs = [fuser.step(fr.observations) for fr in frames]
    G = np.array([rig.truth_at(o.stamp_ns)[1] for o in outs])
    P = np.array([o.p for o in outs])
    sel = [o.camera for o in outs]
    e_fused = aligned_position_errors(P[start:], G[start:])
    Pn = naive_absolute_switching(outs, frames, fuser)
    e_naive = aligned_position_errors(Pn[start:], G[start:])
    singles = {}
    for c in cams:
        Pc, Gc = single_camera_track(frames, c)
        singles[c.name] = float(aligned_position_errors(Pc[start:], Gc[start:]).mean() * 1e3)
    best = min(singles, key=singles.get)
    all_steps = np.linalg.norm(np.diff(P[start:], axis=0) - np.diff(G[start:], axis=0), axis=1)
    return {
        'fused_mm': float(e_fused.mean() * 1e3), 'fused_p95_mm': float(np.percentile(e_fused, 95) * 1e3),
        'best_single': best, 'best_single_mm': singles[best], 'single_mm': singles,
        'naive_switching_mm': float(e_naive.mean() * 1e3),
        'switches': sum(1 for i in range(1, n) if sel[i] and sel[i - 1] and sel[i] != sel[i - 1]),
        'switch_jump_mm': max(switch_step_errors(P, G, sel), default=0.0) * 1e3,
        'naive_switch_jump_mm': max(switch_step_errors(Pn, G, sel), default=0.0) * 1e3,
        'step_error_p99_mm': float(np.percentile(all_steps, 99) * 1e3),
        'occluded_frames_on_other_camera': float(np.mean([c != 'cam0' for c in sel[201:350] if c])),
    }


# ----------------------------------------------------------------------------- rendered + real detector

def _rendered_runs(rig: str, motion: str, seconds: float, modes=('rgbd', 'rgb')):
    """Render the synthetic operator once per frame; one real detector per camera and mode.

    Returns {mode: [(truth, {camera: Observation})...]}, the operator's cameras."""
    from std_msgs.msg import Header

    from anyteleop_detection.camera_model import CameraIntrinsics
    from anyteleop_detection.detector import DetectorConfig, HandDetector
    from anyteleop_detection.messages import to_msg
    from anyteleop_detection.synthetic import SyntheticOperator
    out = {m: [] for m in modes}
    with SyntheticOperator(motion=motion, rig=rig) as op:
        cams = dict(op.cameras)
        dets = {(m, c): HandDetector(DetectorConfig(model='full', hands='right')) for m in modes for c in cams}
        intr = {c: CameraIntrinsics(width=v.intrinsics.width, height=v.intrinsics.height, fx=v.intrinsics.fx,
                                    fy=v.intrinsics.fy, cx=v.intrinsics.cx, cy=v.intrinsics.cy)
                for c, v in cams.items()}
        try:
            for fr in op.frames(fps=30, end=seconds):
                stamp = 10**12 + int(round(fr.truth.t * 1e9))
                h = Header()
                h.stamp.sec, h.stamp.nanosec = divmod(stamp, 1_000_000_000)
                for m in modes:
                    group = {}
                    for c, v in fr.views.items():
                        depth = v.depth.astype(float) if m == 'rgbd' else None
                        r = dets[(m, c)].process(v.rgb, stamp * 1e-9, intr[c], depth)[0]
                        group[c] = observation_from_msg(to_msg(r, h, c), c, stamp)
                    out[m].append((fr.truth, group))
        finally:
            for d in dets.values():
                d.close()
    return out, cams


def rendered_calibration(rig: str) -> dict:
    runs, cams = _rendered_runs(rig, 'calibration', 3.0)
    names = list(cams)
    R_ref = cams[names[0]].T_world_camera[:3, :3]
    res = {}
    for mode, frames in runs.items():
        fuser = Fuser(names)
        for _, group in frames:
            fuser.step(group)
            if fuser.calibration.done:
                break
        cal = fuser.calibration
        res[f'{rig}_{mode}'] = {
            c: ({'error_deg': rotation_angle_deg(cal.extrinsics[c].R, R_ref.T @ cams[c].T_world_camera[:3, :3]),
                 'method': cal.extrinsics[c].method, 'residual_deg': cal.extrinsics[c].residual_deg,
                 'frames': cal.extrinsics[c].frames}
                if c in cal.extrinsics else {'error_deg': None, 'method': 'not calibrated'})
            for c in names[1:]}
    return res


def rendered_demo() -> dict:
    from anyteleop_core.transforms import invert_transform
    runs, cams = _rendered_runs('stereo', 'teleop_demo', 1e9, modes=('rgbd',))
    names = list(cams)
    T0 = invert_transform(cams[names[0]].T_world_camera)
    frames = runs['rgbd']
    fuser = Fuser(names)
    outs = [fuser.step(g) for _, g in frames]
    start = next(i for i, o in enumerate(outs) if o.calibration_state != 1)
    G = np.array([(T0 @ t.T_world_wrist)[:3, 3] for t, _ in frames])
    ok = [i for i in range(start, len(outs)) if outs[i].state != 0]
    res = {'frames': len(outs) - start, 'fused_frames': len(ok),
           'fused_mm': float(aligned_position_errors(np.array([outs[i].p for i in ok]), G[ok]).mean() * 1e3),
           'switches': fuser.selector.switches, 'single': {}}
    for c in names:
        Tc = T0 @ cams[c].T_world_camera
        P, seen, last = [], 0, None
        for i in range(start, len(outs)):
            o = frames[i][1][c]
            if o.has_pose:
                last, seen = Tc[:3, :3] @ o.p + Tc[:3, 3], seen + 1
            P.append(last if last is not None else G[i])
        res['single'][c] = {'seen_frames': seen,
                            'mm': float(aligned_position_errors(np.array(P), G[start:]).mean() * 1e3)}
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--json', type=Path, help='write the results as one JSON object')
    ap.add_argument('--seeds', type=int, default=10, help='seeds for the calibration error (default 10)')
    ap.add_argument('--quick', action='store_true', help='fewer frames and seeds (smoke run)')
    ap.add_argument('--no-rendered', action='store_true', help='skip the synthetic operator + real detector part')
    ap.add_argument('--demo', action='store_true', help='also run the 27 s teleop_demo motion (slow)')
    args = ap.parse_args()
    npz = SHARED_DATA / 'human_joint_right.npz'
    if not npz.exists():
        print(f'missing {npz} (../shared/data)', file=sys.stderr)
        return 2
    keypoints = np.load(npz)['keypoints']
    seeds = 3 if args.quick else args.seeds
    frames = 400 if args.quick else 1500
    t_start = time.perf_counter()

    timing = {}
    for n in (1, 2, 3):
        full, core = time_fusion(keypoints, n, frames)
        timing[f'{n}_camera' + ('s' if n > 1 else '')] = {'full': full, 'core': core}
    calib = {f'{n}_cameras{"_outliers" if o else ""}': calibration_errors(keypoints, n, o, seeds)
             for n in (2, 3) for o in (False, True)}
    occ = {f'{n}_cameras_seed{s}': occlusion(keypoints, n, s) for n in (2, 3) for s in range(3 if args.quick else 5)}
    rendered, demo = None, None
    if not args.no_rendered:
        try:
            import anyteleop_detection.synthetic  # noqa: F401
            rendered = {}
            for rig in ('stereo', 'triple'):
                rendered.update(rendered_calibration(rig))
            demo = rendered_demo() if args.demo else None
        except ImportError as e:
            print(f'(synthetic operator not available: {e}; rendered part skipped)')

    # ---- table
    print(f'anyteleop_fusion benchmark ({platform.processor() or platform.machine()}, {os.cpu_count()} cpus)\n')
    print('per fused frame (ms)            median    p99     max')
    for k, v in timing.items():
        for part in ('full', 'core'):
            s = v[part]
            print(f'  {k:10s} {part:5s}               {s["median"]:7.3f} {s["p99"]:7.3f} {s["max"]:7.3f}')
    print('\ncalibration after 50 frames     error deg mean / max   residual deg   estimate ms')
    for k, v in calib.items():
        print(f'  {k:22s}        {v["mean"]:6.2f} / {v["max"]:5.2f}        {v["residual_deg_mean"]:6.2f}'
              f'        {v["estimate_ms"]["median"]:6.1f}')
    print('\nocclusion (cam0 degraded 5 s)  fused  best single  fused-best  naive switch  jump fused/naive  '
          'switches  on other cam')
    for k, v in occ.items():
        print(f'  {k:22s}  {v["fused_mm"]:6.1f}  {v["best_single_mm"]:6.1f} ({v["best_single"]})  '
              f'{v["fused_mm"] - v["best_single_mm"]:+6.1f}     {v["naive_switching_mm"]:6.1f}      '
              f'{v["switch_jump_mm"]:5.1f} / {v["naive_switch_jump_mm"]:5.1f}      {v["switches"]:3d}     '
              f'{v["occluded_frames_on_other_camera"]:.0%}')

    if rendered:
        print('\nrendered synthetic operator + real detector, calibration error after 50 frames (deg)')
        for k, v in rendered.items():
            print(f'  {k:14s} ' + '  '.join(
                f'{c}: {e["error_deg"]:.2f} ({e["method"]})' if e['error_deg'] is not None else f'{c}: -'
                for c, e in v.items()))
    if demo:
        print(f'\nteleop_demo, stereo RGB-D, real detector: fused {demo["fused_mm"]:.1f} mm '
              f'({demo["fused_frames"]}/{demo["frames"]} frames, {demo["switches"]} switches); alone: ' + ', '.join(
                  f'{c} {v["mm"]:.1f} mm (seen {v["seen_frames"]})' for c, v in demo['single'].items()))

    diffs = {n: [v['fused_mm'] - v['best_single_mm'] for k, v in occ.items() if k.startswith(n)]
             for n in ('2_cameras', '3_cameras')}
    result = {
        'fuse_ms': timing['2_cameras']['full'],
        'fuse_core_ms': timing['2_cameras']['core'],
        'fuse_ms_by_cameras': {k: v['full'] for k, v in timing.items()},
        'fuse_core_ms_by_cameras': {k: v['core'] for k, v in timing.items()},
        'calibration_error_deg': {k: v['mean'] for k, v in calib.items()},
        'calibration_error_deg_detail': calib,
        'fused_vs_best_single_mm': {n: float(np.mean(d)) for n, d in diffs.items()},
        'fused_vs_best_single_mm_max': {n: float(np.max(d)) for n, d in diffs.items()},
        'occlusion_detail': occ,
        'switch_jump_mm_max': max(v['switch_jump_mm'] for v in occ.values()),
        'naive_switch_jump_mm_max': max(v['naive_switch_jump_mm'] for v in occ.values()),
        'calibration_error_deg_real_detector': (
            {k: max((e['error_deg'] for e in v.values() if e['error_deg'] is not None), default=None)
             for k, v in rendered.items()}
            if rendered else None),
        'calibration_real_detector_detail': rendered,
        'teleop_demo_real_detector': demo,
        'machine': benchlib.machine(('numpy', 'PyYAML', 'ros-jazzy-rclpy')),
        'seconds': time.perf_counter() - t_start,
    }
    print(f'\nfused - best single camera (mm, mean over seeds): '
          f'{ {k: round(v, 2) for k, v in result["fused_vs_best_single_mm"].items()} }')
    print(f'largest step error at a switch: fused {result["switch_jump_mm_max"]:.1f} mm, naive absolute '
          f'switching {result["naive_switch_jump_mm_max"]:.1f} mm')
    print(f'finished in {result["seconds"]:.0f} s')
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
