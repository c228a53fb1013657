"""Wrist pose and keypoints you can steer a robot with, on rendered hands with exact ground truth.

    .venv/bin/python test/bench/bench_hand_pose.py [--json PATH] [--quick]

Two sets of renders of the synthetic operator (``anyteleop_detection.synthetic``):

* ``tuned``: right hand, hand scale 1.0, light skin, office background,
  640x480 f = 600 px, the renderer's default lights, camera in front;
* ``held_out``: left hand, hand scale 1.15, dark skin, checker background,
  848x480 f = 430 px, another light rig (key light from the right, dimmer,
  more ambient), camera from the front left and higher, other sample times.
  No parameter of the estimators is fitted to this set.

Each set: the ``teleop_demo`` motion (every gesture, all orientations) seen
from 0.30 / 0.45 / 0.60 / 0.80 m (camera to the hand's mean position), a still
open hand at 30 fps (jitter at rest) and the reach, wrist-rotation and lift
segments at 30 fps (lag in motion). MediaPipe (model ``full``, tracking mode)
runs once per frame; its output, the depth image and the truth are cached in
``~/.cache/anyteleop/bench_hand_pose`` ($ANYTELEOP_CACHE), so a second run
only replays the estimators (the project's ``detector.HandDetector.assemble``).

Keys (each under ``tuned`` and ``held_out``): ``wrist_position_mm`` and
``wrist_rotation_deg`` {``rgbd``, ``rgb``, ``rgb_calibrated``} -> {``all``,
``0.3``, ``0.45``, ``0.6``, ``0.8``} -> {median, p90, n}. ``rgb``: the
hand size MediaPipe assumes; ``rgb_calibrated``: the operator's palm length
estimated from that set's RGB-D frames (``wrist_pose.HandSizeEstimator``).
``jitter_mm``/``jitter_deg``: median frame-to-frame change of the wrist pose of
the still hand (RGB-D, filtered; ``_raw``: unfiltered); ``lag_frames``: the
time shift that best aligns the filtered wrist position with the truth minus
that of the unfiltered one (in motion, RGB-D). ``palm_length_mm``: estimated
vs true. ``detector_reacquisitions_per_min``: one camera's detector in the
continuous 30 fps runs.

Multi-camera (``multi_camera``, ``RIGS``): each set's rig of three cameras
(cam0 = the single-camera runs' camera, the others turned about the vertical
through the hand), rendered on the ``RIG_CALIBRATION_SEGMENTS`` of
``teleop_demo`` (15 fps) and on the motion segments (30 fps), one detector
per camera, then the project's ``Fuser`` (``measure_multi``):
``calibration_error_deg`` {``rgbd``, ``rgb``} -> {``2_cameras``,
``3_cameras``} (worst camera's rotation error of the self-calibration),
``fused_vs_best_single_mm`` (fused median wrist position error minus the best
camera's alone; <= 0: fused no worse) and ``reacquisitions_per_min`` of the
fused output (RGB-only with the operator's hand size and palm shape known).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import benchlib  # noqa: E402

from anyteleop_core import hand as H  # noqa: E402
from anyteleop_core.transforms import rotation_angle_deg, so3_log  # noqa: E402
from anyteleop_detection.detector import (POSE_SOURCE_RGBD, STATE_REACQUIRED, DetectorConfig,  # noqa: E402
                                          HandDetector)
from anyteleop_detection.mediapipe_hands import MediaPipeHands, RawHand  # noqa: E402
from anyteleop_detection.synthetic import cache as synth_cache  # noqa: E402
from anyteleop_detection.synthetic.camera import Intrinsics, VirtualCamera, look_at  # noqa: E402
from anyteleop_detection.synthetic.evaluate import detector_intrinsics  # noqa: E402
from anyteleop_detection.synthetic.motion import motion as load_motion  # noqa: E402
from anyteleop_detection.synthetic.scene import SyntheticOperator  # noqa: E402
from anyteleop_detection.messages import to_msg  # noqa: E402
from anyteleop_fusion.fusion import Fuser  # noqa: E402
from anyteleop_fusion.observation import observation_from_msg  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

DISTANCES = (0.3, 0.45, 0.6, 0.8)
SETS = {
    'tuned': dict(handedness='right', hand_scale=1.0, skin='light', background='office', seed=0,
                  intrinsics=Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0), lights=None,
                  direction=(0.0, -1.0, 0.24), time_offset=0.0),
    'held_out': dict(handedness='left', hand_scale=1.15, skin='dark', background='checker', seed=7,
                     intrinsics=Intrinsics(848, 480, 430.0, 430.0, 420.0, 236.0),
                     lights={'key_dir': [0.55, -0.45, -0.70], 'fill_dir': [-0.7, 0.0, -0.7],
                             'rim_dir': [-0.2, -0.6, 0.75], 'levels': [0.62, 0.32, 0.25], 'ambient': 0.34},
                     direction=(-0.35, -1.0, 0.45), time_offset=0.17),
}
MOTION_SEGMENTS = ('reach', 'wrist_rotation', 'lift')
#: the multi-camera rig of each set: cameras turned about the vertical through the hand's mean position from the
#: set's camera direction (deg; cam0 is the single-camera runs' camera), at this distance (m); the cameras
#: calibrate on other segments of teleop_demo (at 15 fps) than the fusion is measured on (MOTION_SEGMENTS, 30 fps)
RIGS = {'tuned': dict(angles=(0.0, 55.0, -55.0), distance=0.5),
        'held_out': dict(angles=(0.0, 40.0, -70.0), distance=0.55)}
RIG_CALIBRATION_SEGMENTS = ('pointing', 'place', 'release')
MP_MODEL = 'full'
#: MediaPipe as the detector runs it (DetectorConfig's defaults)
MEDIAPIPE_OPTIONS = {k: getattr(DetectorConfig(), k) for k in
                     ('min_detection_confidence', 'min_tracking_confidence', 'redetect_on_loss')}


def cache_root() -> Path:
    root = Path(os.environ.get('ANYTELEOP_CACHE', Path.home() / '.cache' / 'anyteleop')) / 'bench_hand_pose'
    root.mkdir(parents=True, exist_ok=True)
    return root


def make_operator(spec: dict, motion: str, distance: float, angles=(0.0,)) -> SyntheticOperator:
    """The operator with cameras ``distance`` from the hand's mean position in ``motion``: cam0 along the set's
    direction, cam<k> that direction turned by ``angles[k]`` deg about the vertical."""
    probe = SyntheticOperator(motion, spec['handedness'], spec['hand_scale'])
    world = probe.keypoint_stream(fps=5)['keypoints_world'][:, H.MIDDLE_MCP]
    centre = world.mean(axis=0)
    d = np.asarray(spec['direction'], dtype=float)
    d /= np.linalg.norm(d)
    rig = {}
    for k, a in enumerate(angles):
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        dk = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ d
        rig[f'cam{k}'] = VirtualCamera(f'cam{k}', spec['intrinsics'], look_at(centre + distance * dk, centre))
    op = SyntheticOperator(motion, spec['handedness'], spec['hand_scale'], rig=rig,
                           background=spec['background'], background_seed=spec['seed'], skin=spec['skin'])
    if spec['lights']:
        op.renderer.lights.update({k: (np.asarray(v, dtype=float) if isinstance(v, list) else v)
                                   for k, v in spec['lights'].items()})
    return op


def run_times(op: SyntheticOperator, kind: str, spec: dict, fps: float) -> np.ndarray:
    if kind == 'poses':
        return op.motion.times(fps) + spec['time_offset'] / fps * 3.0
    if kind == 'still':
        return np.arange(0.0, min(op.duration, 1.5), 1.0 / 30.0)
    if kind == 'calib':
        return np.arange(0.0, op.duration, 1.0 / 30.0)
    labels, rate = (RIG_CALIBRATION_SEGMENTS, 15.0) if kind == 'rig_calib' else (MOTION_SEGMENTS, 30.0)
    seg = [s for s in op.motion.segments if s.label in labels]
    return np.concatenate([np.arange(s.start, s.start + s.duration, 1.0 / rate) for s in seg])


def collect_rig(set_name: str, kind: str, progress: bool = True) -> dict[str, dict]:
    """``collect`` for the set's multi-camera rig (``kind`` 'rig_calib' or 'moving'): {camera: arrays}."""
    spec, rig = SETS[set_name], RIGS[set_name]
    desc = json.dumps({'set': {k: (v.__dict__ if isinstance(v, Intrinsics) else v) for k, v in spec.items()},
                       'rig': rig, 'kind': kind, 'code': synth_cache._code_hash(), 'model': MP_MODEL,
                       'mediapipe': MEDIAPIPE_OPTIONS, 'v': 3}, sort_keys=True, default=str)
    path = cache_root() / f'{set_name}_rig_{kind}_{hashlib.sha256(desc.encode()).hexdigest()[:12]}.npz'
    if path.exists():
        with np.load(path) as z:
            return _split_cameras({k: z[k] for k in z.files})
    op = make_operator(spec, 'teleop_demo', rig['distance'], rig['angles'])
    times = run_times(op, kind, spec, 30.0)
    t0 = time.perf_counter()
    flat = {}
    for cam in op.cameras:
        flat.update({f'{cam}:{k}': v for k, v in _run_mediapipe(op, times, cam, spec).items()})
    op.close()
    if progress:
        print(f'  rendered {set_name}/rig {kind}: {len(times)} frames x {len(rig["angles"])} cameras in '
              f'{time.perf_counter() - t0:.0f} s', file=sys.stderr)
    np.savez_compressed(path, **flat)
    return _split_cameras(flat)


def _split_cameras(flat: dict) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for k, v in flat.items():
        cam, key = k.split(':', 1)
        out.setdefault(cam, {})[key] = v
    return dict(sorted(out.items()))


def collect(set_name: str, kind: str, distance: float, fps: float, progress: bool = True) -> dict:
    """Render, run MediaPipe once per frame (tracking mode), cache; returns the arrays."""
    spec = SETS[set_name]
    motion = {'still': 'static_open', 'calib': 'calibration'}.get(kind, 'teleop_demo')
    desc = json.dumps({'set': {k: (v.__dict__ if isinstance(v, Intrinsics) else v) for k, v in spec.items()},
                       'kind': kind, 'd': distance, 'fps': fps, 'code': synth_cache._code_hash(),
                       'model': MP_MODEL, 'mediapipe': MEDIAPIPE_OPTIONS, 'v': 3}, sort_keys=True, default=str)
    path = cache_root() / f'{set_name}_{kind}_{distance:.2f}_{hashlib.sha256(desc.encode()).hexdigest()[:12]}.npz'
    if path.exists():
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    op = make_operator(spec, motion, distance)
    times = run_times(op, kind, spec, fps)
    t0 = time.perf_counter()
    try:
        out = _run_mediapipe(op, times, 'cam0', spec)
    finally:
        op.close()
    if progress:
        print(f'  rendered {set_name}/{kind}/{distance} m: {len(out["t"])} frames in {time.perf_counter() - t0:.0f} s',
              file=sys.stderr)
    np.savez_compressed(path, **out)
    return out


def _run_mediapipe(op: SyntheticOperator, times: np.ndarray, camera: str, spec: dict) -> dict:
    """One camera's renders at ``times``, MediaPipe once per frame (tracking mode), with the truth."""
    times = times[times < op.duration]
    mp = MediaPipeHands(model=MP_MODEL, max_num_hands=1, **MEDIAPIPE_OPTIONS)
    n = len(times)
    out = {'t': times, 'found': np.zeros(n, bool), 'image_points': np.zeros((n, 21, 2)),
           'image_depth': np.zeros((n, 21)), 'world_points': np.zeros((n, 21, 3)), 'score': np.zeros(n),
           'left': np.zeros(n, bool), 'T_camera_wrist': np.zeros((n, 4, 4)), 'keypoints_wrist': np.zeros((n, 21, 3)),
           'keypoints_camera': np.zeros((n, 21, 3)), 'stress': np.zeros(n, bool),
           'depth_mm': np.zeros((n, spec['intrinsics'].height, spec['intrinsics'].width), np.uint16)}
    try:
        for i, t in enumerate(times):
            truth = op.ground_truth(float(t))
            v = op.view(truth, camera, render=True)
            raw = mp.process(v.rgb)
            out['T_camera_wrist'][i], out['keypoints_wrist'][i] = v.T_camera_wrist, truth.keypoints_wrist
            out['keypoints_camera'][i], out['stress'][i] = v.keypoints_camera, truth.stress
            out['depth_mm'][i] = v.depth_mm()
            if raw:
                r = raw[0]
                out['found'][i] = True
                out['image_points'][i], out['image_depth'][i] = r.image_points, r.image_depth
                out['world_points'][i], out['score'][i] = r.world_points, r.handedness_score
                out['left'][i] = r.handedness == 'left'
    finally:
        mp.close()
    out['T_world_camera'] = op.cameras[camera].T_world_camera
    return out


def replay(data: dict, spec: dict, use_depth: bool, palm_length_m: float = 0.0, filtered: bool = False,
           estimate_hand_size: bool = True, palm_template=(), palm_fit: bool = True) -> dict:
    """The project's detector (``HandDetector.assemble``) on the cached MediaPipe output."""
    cfg = DetectorConfig(model=MP_MODEL, hands=spec['handedness'], palm_length_m=palm_length_m,
                         filter_pose=filtered, estimate_hand_size=estimate_hand_size,
                         palm_template=tuple(np.asarray(palm_template, dtype=float).ravel()))
    det = HandDetector(cfg, mediapipe=_NoMediaPipe())
    det.rgbd.palm_fit = det.rgb.palm_fit = palm_fit
    cam = VirtualCamera('cam0', spec['intrinsics'], np.eye(4))
    intr = detector_intrinsics(cam)
    size = (spec['intrinsics'].width, spec['intrinsics'].height)
    n = len(data['t'])
    res = {'T': np.full((n, 4, 4), np.nan), 'rgbd': np.zeros(n, bool), 'kw': np.full((n, 21, 3), np.nan),
           'points_camera': [None] * n, 'reacquired': np.zeros(n, bool), 'results': [None] * n}
    for i in range(n):
        raw = []
        if data['found'][i]:
            raw = [RawHand(data['image_points'][i], data['image_depth'][i], data['world_points'][i],
                           'left' if data['left'][i] else 'right', float(data['score'][i]), '')]
        depth = None
        if use_depth:
            dm = data['depth_mm'][i]
            depth = np.where(dm > 0, dm.astype(np.float32) / 1000.0, np.nan).astype(np.float32)
        r = det.assemble(raw, float(data['t'][i]), size, intr, depth)[0]
        res['reacquired'][i] = r.state == STATE_REACQUIRED
        res['results'][i] = r
        if r.detected and r.wrist_pose is not None:
            res['T'][i] = r.wrist_pose
            res['rgbd'][i] = r.pose_source == POSE_SOURCE_RGBD
            res['kw'][i] = r.keypoints_wrist
            res['points_camera'][i] = r.keypoints_camera
    res['palm_length_m'] = det.palm_length_m
    res['palm_template'] = det.palm_template
    return res


class _NoMediaPipe:
    """The detector is given MediaPipe's cached output (``assemble``): it never runs MediaPipe here."""

    def close(self) -> None:
        pass


def errors(res: dict, data: dict) -> tuple[np.ndarray, np.ndarray]:
    ok = np.isfinite(res['T'][:, 0, 0])
    pos = np.full(len(ok), np.nan)
    rot = np.full(len(ok), np.nan)
    for i in np.flatnonzero(ok):
        pos[i] = np.linalg.norm(res['T'][i, :3, 3] - data['T_camera_wrist'][i, :3, 3]) * 1e3
        rot[i] = rotation_angle_deg(res['T'][i, :3, :3], data['T_camera_wrist'][i, :3, :3])
    return pos, rot


def dist(values) -> dict:
    a = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if a.size == 0:
        return {'median': None, 'p90': None, 'n': 0}
    return {'median': round(float(np.median(a)), 2), 'p90': round(float(np.percentile(a, 90)), 2), 'n': int(a.size)}


def calibrate_hand(datas: list[dict], spec: dict) -> tuple[float, np.ndarray | None]:
    """The operator's palm length and palm shape as the RGB-D detector estimates them (median over the runs)."""
    runs = [replay(data, spec, use_depth=True) for data in datas]
    values = [r['palm_length_m'] for r in runs if np.isfinite(r['palm_length_m'])]
    palms = [r['palm_template'] for r in runs if r['palm_template'] is not None]
    return (float(np.median(values)) if values else math.nan,
            np.median(np.stack(palms), axis=0) if palms else None)


def shift_frames(est: np.ndarray, truth: np.ndarray, max_shift: float = 6.0) -> float:
    """The delay d (frames, 0.05 steps) minimising |est(t) - truth(t - d)| over the valid frames."""
    ok = np.all(np.isfinite(est), axis=1)
    idx = np.arange(len(truth), dtype=float)
    best, best_d = np.inf, 0.0
    for d in np.arange(-max_shift, max_shift + 1e-9, 0.05):
        q = idx - d
        inside = ok & (q >= 0) & (q <= len(truth) - 1)
        shifted = np.column_stack([np.interp(q[inside], idx, truth[:, k]) for k in range(3)])
        c = float(np.mean(np.sum((est[inside] - shifted) ** 2, axis=1)))
        if c < best:
            best, best_d = c, d
    return round(float(best_d), 2)


def frame_to_frame(res: dict) -> tuple[float, float]:
    T = res['T']
    ok = np.isfinite(T[:, 0, 0])
    dp, dr = [], []
    for i in range(1, len(T)):
        if ok[i] and ok[i - 1]:
            dp.append(np.linalg.norm(T[i, :3, 3] - T[i - 1, :3, 3]) * 1e3)
            dr.append(np.degrees(np.linalg.norm(so3_log(T[i - 1, :3, :3].T @ T[i, :3, :3]))))
    return (round(float(np.median(dp)), 3), round(float(np.median(dr)), 3)) if dp else (None, None)


def measure_set(name: str, fps: float, distances=DISTANCES) -> dict:
    spec = SETS[name]
    poses = {d: collect(name, 'poses', d, fps) for d in distances}
    still = collect(name, 'still', 0.45, fps)
    moving = collect(name, 'moving', 0.45, fps)
    true_palm = float(H.palm_length(poses[distances[0]]['keypoints_wrist'][0]))
    calib = collect(name, 'calib', 0.45, fps)
    palm, template = calibrate_hand([calib], spec)
    out = {'frames': int(sum(len(p['t']) for p in poses.values())), 'palm_length_mm': {
        'true': round(true_palm * 1e3, 1), 'estimated_rgbd': round(palm * 1e3, 1) if np.isfinite(palm) else None}}
    known = dict(palm_length_m=palm if np.isfinite(palm) else 0.0,
                 palm_template=template if template is not None else ())
    variants = {'rgbd': dict(use_depth=True, **known), 'rgbd_online': dict(use_depth=True),
                'rgbd_before': dict(use_depth=True, estimate_hand_size=False, palm_fit=False),
                'rgb': dict(use_depth=False), 'rgb_before': dict(use_depth=False, palm_fit=False),
                'rgb_calibrated': dict(use_depth=False, **known),
                'rgb_true_size': dict(use_depth=False, palm_length_m=true_palm)}
    pos_all: dict = {k: {} for k in variants}
    rot_all: dict = {k: {} for k in variants}
    detected = {}
    for key, kw in variants.items():
        for d in distances:
            res = replay(poses[d], spec, **kw)
            p, r = errors(res, poses[d])
            core = ~poses[d]['stress']
            pos_all[key][d], rot_all[key][d] = p[core], r[core]
            if key == 'rgbd':
                detected[str(d)] = round(float(np.isfinite(p[core]).mean()), 3)
    out['detected'] = detected
    for name_, src in (('wrist_position_mm', pos_all), ('wrist_rotation_deg', rot_all)):
        out[name_] = {k: {'all': dist(np.concatenate(list(v.values()))), **{str(d): dist(v[d]) for d in distances}}
                      for k, v in src.items()}
    raw_still = replay(still, spec, use_depth=True, **known)
    filt_still = replay(still, spec, use_depth=True, filtered=True, **known)
    out['jitter_mm_raw'], out['jitter_deg_raw'] = frame_to_frame(raw_still)
    out['jitter_mm'], out['jitter_deg'] = frame_to_frame(filt_still)
    raw_move = replay(moving, spec, use_depth=True, **known)
    filt_move = replay(moving, spec, use_depth=True, filtered=True, **known)
    truth = moving['T_camera_wrist'][:, :3, 3]
    # the motion is three separate segments: measure the shift on each and take the mean
    seg_starts = np.flatnonzero(np.diff(moving['t'], prepend=-1.0) > 0.05)
    seg_bounds = list(zip(seg_starts, list(seg_starts[1:]) + [len(truth)]))
    lag_raw = [shift_frames(raw_move['T'][a:b, :3, 3], truth[a:b]) for a, b in seg_bounds]
    lag_f = [shift_frames(filt_move['T'][a:b, :3, 3], truth[a:b]) for a, b in seg_bounds]
    out['lag_frames_raw'] = round(float(np.mean(lag_raw)), 2)
    out['lag_frames'] = round(float(np.mean(lag_f)) - out['lag_frames_raw'], 2)
    # one camera's detector (not fusion): re-acquisitions within the continuous stretches of the 30 fps runs
    reacq = 0
    for r, d in ((filt_still, still), (filt_move, moving)):
        continuous = np.diff(d['t'], prepend=-1.0) < 0.05
        reacq += int(np.sum(r['reacquired'] & continuous))
    minutes = (len(still['t']) + len(moving['t'])) / 30.0 / 60.0
    out['detector_reacquisitions_per_min'] = round(reacq / minutes, 2)
    pm, _ = errors(filt_move, moving)
    pr, _ = errors(raw_move, moving)
    out['moving_position_mm'] = {'raw': dist(pr), 'filtered': dist(pm)}
    out['_known'] = known
    return out


def observations(res: dict, data: dict, camera: str) -> list:
    """The detector's results as the fusion receives them (``HandDetection`` -> ``Observation``)."""
    out = []
    for r, t in zip(res['results'], data['t']):
        stamp = 10**12 + int(round(float(t) * 1e9))
        h = Header()
        h.stamp.sec, h.stamp.nanosec = divmod(stamp, 1_000_000_000)
        out.append(observation_from_msg(to_msg(r, h, camera), camera, stamp))
    return out


def measure_multi(name: str, known: dict) -> dict:
    """The set's rig: self-calibration (``calibration_error_deg``: worst camera's rotation error, deg) on the
    calibration segments, then fusion vs each camera alone on the motion segments (wrist position error
    against the truth in cam0's optical frame = the operator frame; each segment fused from a fresh start with
    the calibration loaded); ``reacquisitions_per_min`` of the fused output, RGB-D and RGB-only (with the
    operator's hand size and palm shape known), 2 cameras (cam0, cam1) and 3."""
    spec = SETS[name]
    calib, moving = collect_rig(name, 'rig_calib'), collect_rig(name, 'moving')
    names = list(calib)
    R_w0 = calib['cam0']['T_world_camera'][:3, :3]
    starts = np.flatnonzero(np.diff(moving['cam0']['t'], prepend=-1.0) > 0.05)
    bounds = list(zip(starts, list(starts[1:]) + [len(moving['cam0']['t'])]))
    minutes = len(moving['cam0']['t']) / 30.0 / 60.0
    out: dict = {'calibration_error_deg': {}, 'fused_vs_best_single_mm': {}, 'reacquisitions_per_min': {},
                 'detail': {}}
    for mode in ('rgbd', 'rgb'):
        kw = dict(use_depth=mode == 'rgbd', **known)
        single, obs_cal, obs_mov = {}, {}, {}
        for c in names:
            obs_cal[c] = observations(replay(calib[c], spec, **kw), calib[c], c)
            res = replay(moving[c], spec, **kw)
            obs_mov[c] = observations(res, moving[c], c)
            pos, rot = errors(res, moving[c])
            continuous = np.diff(moving[c]['t'], prepend=-1.0) < 0.05
            single[c] = {'position_mm': dist(pos), 'rotation_deg': dist(rot),
                         'reacquisitions_per_min': round(int(np.sum(res['reacquired'] & continuous)) / minutes, 2)}
        for n in (2, 3):
            cams = names[:n]
            fuser = Fuser(cams)
            for i in range(len(calib['cam0']['t'])):
                fuser.step({c: obs_cal[c][i] for c in cams})
                if fuser.calibration.done:
                    break
            cal = fuser.calibration
            err = {c: round(rotation_angle_deg(cal.extrinsics[c].R, R_w0.T @ calib[c]['T_world_camera'][:3, :3]), 2)
                   if c in cal.extrinsics else None for c in cams[1:]}
            key = f'{n}_cameras'
            detail = {'calibration_error_deg': err, 'calibration_frames': fuser.frames,
                      'method': {c: cal.extrinsics[c].method for c in cams[1:] if c in cal.extrinsics},
                      'single': {c: single[c] for c in cams}}
            out['calibration_error_deg'].setdefault(mode, {})[key] = (
                max(err.values()) if all(v is not None for v in err.values()) else None)
            if not cal.done:
                out['detail'].setdefault(mode, {})[key] = detail
                continue
            pos, rot, reacq, lost = [], [], 0, 0
            truth = moving['cam0']['T_camera_wrist']
            for a, b in bounds:
                f = Fuser(cams, calibration=cal.result())
                for i in range(a, b):
                    o = f.step({c: obs_mov[c][i] for c in cams})
                    if o.state == 0:
                        lost += 1
                        continue
                    reacq += int(o.state == STATE_REACQUIRED and i > a)
                    pos.append(np.linalg.norm(o.p - truth[i, :3, 3]) * 1e3)
                    rot.append(rotation_angle_deg(o.R, truth[i, :3, :3]))
            fused = dist(pos)
            best = min(cams, key=lambda c: single[c]['position_mm']['median'] or np.inf)
            detail.update(fused={'position_mm': fused, 'rotation_deg': dist(rot), 'lost_frames': lost},
                          best_single=best)
            out['fused_vs_best_single_mm'].setdefault(mode, {})[key] = round(
                fused['median'] - single[best]['position_mm']['median'], 2)
            out['reacquisitions_per_min'].setdefault(mode, {})[key] = round(reacq / minutes, 2)
            out['detail'].setdefault(mode, {})[key] = detail
    return out


def print_table(name: str, r: dict) -> None:
    print(f'\n== {name}: {r["frames"]} pose frames; palm length true {r["palm_length_mm"]["true"]} mm, '
          f'estimated from RGB-D {r["palm_length_mm"]["estimated_rgbd"]} mm')
    print(f'{"":16s}' + ''.join(f'{k:>16s}' for k in ['all'] + [str(d) for d in DISTANCES]))
    for key in ('wrist_position_mm', 'wrist_rotation_deg'):
        for v, per in r[key].items():
            cells = [per.get(k) for k in ['all'] + [str(d) for d in DISTANCES]]
            print(f'{key[6:9]} {v:12s}' + ''.join(
                f'{c["median"]:>8.1f}/{c["p90"]:<7.1f}' if c and c['median'] is not None else f'{"-":>16s}'
                for c in cells))
    print(f'jitter at rest: {r["jitter_mm"]} mm / {r["jitter_deg"]} deg (unfiltered {r["jitter_mm_raw"]} mm / '
          f'{r["jitter_deg_raw"]} deg); lag in motion {r["lag_frames"]} frames (unfiltered vs truth '
          f'{r["lag_frames_raw"]}); detected {r["detected"]}; re-acquisitions (one camera) '
          f'{r["detector_reacquisitions_per_min"]} / min')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', help='write the results to this file')
    ap.add_argument('--fps', type=float, default=3.0, help='sampling of the pose runs (teleop_demo, 27.5 s)')
    ap.add_argument('--quick', action='store_true', help='1.5 fps pose runs')
    ap.add_argument('--sets', nargs='*', default=list(SETS), choices=list(SETS))
    a = ap.parse_args(argv)
    fps = 1.5 if a.quick else a.fps
    t0 = time.perf_counter()
    result = {'machine': benchlib.machine(dirty_paths=('anyteleop_detection', 'anyteleop_core')),
              'fps': fps, 'mediapipe_model': MP_MODEL, 'sets': {k: {kk: (vv.__dict__ if isinstance(vv, Intrinsics)
                                                                         else vv) for kk, vv in SETS[k].items()}
                                                                  for k in a.sets},
              'rigs': {k: RIGS[k] for k in a.sets}}
    for name in a.sets:
        result[name] = measure_set(name, fps)
        print_table(name, result[name])
        result[name]['multi_camera'] = multi = measure_multi(name, result[name].pop('_known'))
        for key in ('calibration_error_deg', 'fused_vs_best_single_mm', 'reacquisitions_per_min'):
            print(f'{key}: {multi[key]}')
    result['wall_s'] = round(time.perf_counter() - t0, 1)
    benchlib.write_json(a.json, result)
    return 0


if __name__ == '__main__':
    load_motion('teleop_demo')
    sys.exit(main())
