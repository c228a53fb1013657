"""Measure the project's hand detector against the synthetic operator's ground truth (no rclpy).

    from anyteleop_detection.synthetic import SyntheticOperator
    from anyteleop_detection.synthetic.evaluate import evaluate, summarize
    results = evaluate(SyntheticOperator('teleop_demo', 'left', rig='front_far'), fps=10)
    print(summarize(results))

One MediaPipe pass per frame feeds two ``anyteleop_detection.detector``
pipelines: one with the aligned depth (RGB-D wrist pose) and one without
(RGB-only PnP), so both wrist estimates see the very same landmarks. The
depth given to the detector is what the node publishes (16UC1 millimetres,
0 = no return -> NaN).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from anyteleop_core.transforms import rotation_angle_deg

from anyteleop_detection.synthetic.camera import VirtualCamera
from anyteleop_detection.synthetic.scene import SyntheticOperator


def detector_intrinsics(cam: VirtualCamera):
    """The camera's intrinsics as the detector takes them (CameraInfo / pixel-centre convention)."""
    from anyteleop_detection.camera_model import PIXEL_CENTER_OFFSET, CameraIntrinsics
    i = cam.intrinsics
    return CameraIntrinsics(i.width, i.height, i.fx, i.fy, i.cx - PIXEL_CENTER_OFFSET, i.cy - PIXEL_CENTER_OFFSET,
                            source='device')


@dataclass
class FrameResult:
    t: float
    segment: str
    stress: bool
    distance_m: float                      # camera to the middle MCP
    raw_detected: bool                     # MediaPipe found a hand of the right side
    detected: bool                         # the detector reports the hand (tracking or re-acquired)
    handedness: str = ''
    keypoint_2d_px: np.ndarray | None = None          # (21,) per-keypoint image error
    keypoints_wrist_mm: float = np.nan                # mean 3-D error in the wrist frame
    wrist_position_mm: dict = field(default_factory=dict)   # {'rgb': e, 'rgbd': e}
    wrist_rotation_deg: dict = field(default_factory=dict)
    wrist_error_camera: dict = field(default_factory=dict)  # {'rgb': (3,), 'rgbd': (3,)} estimate - truth, m
    render_ms: float = np.nan
    detect_ms: float = np.nan


def evaluate(op: SyntheticOperator, camera_id: str | None = None, fps: float = 10.0, model: str = 'full',
             start: float = 0.0, end: float | None = None, progress: bool = False) -> list[FrameResult]:
    """Run the motion through the project's detector (tracking mode, frames in time order)."""
    from anyteleop_detection.detector import POSE_SOURCE_RGB, POSE_SOURCE_RGBD, DetectorConfig, HandDetector
    cid = camera_id or next(iter(op.cameras))
    cam = op.cameras[cid]
    intr = detector_intrinsics(cam)
    cfg = DetectorConfig(model=model, hands=op.handedness)
    det_d = HandDetector(cfg)
    det_c = HandDetector(cfg, mediapipe=det_d.mediapipe)
    times = op.motion.times(fps, start, end)
    it = times
    if progress:
        from tqdm import tqdm
        it = tqdm(times, desc=f'{op.handedness}/{op.backgrounds[cid].style}', unit='frame', leave=False)
    out = []
    try:
        for t in it:
            truth = op.ground_truth(float(t))
            t0 = time.perf_counter()
            view = op.view(truth, cid, render=True)
            render_ms = (time.perf_counter() - t0) * 1e3
            depth_mm = view.depth_mm()
            depth_m = np.where(depth_mm > 0, depth_mm.astype(np.float32) / 1000.0, np.nan).astype(np.float32)
            t1 = time.perf_counter()
            raw = det_d.mediapipe.process(view.rgb)
            size = (cam.intrinsics.width, cam.intrinsics.height)
            rd = det_d.assemble(raw, float(t), size, intr, depth_m)[0]
            rc = det_c.assemble(raw, float(t), size, intr, None)[0]
            detect_ms = (time.perf_counter() - t1) * 1e3
            fr = FrameResult(float(t), truth.segment, truth.stress, float(np.linalg.norm(view.keypoints_camera[9])),
                             any(r.handedness == op.handedness for r in raw), rd.detected, rd.handedness,
                             render_ms=render_ms, detect_ms=detect_ms)
            if rd.detected:
                fr.keypoint_2d_px = np.linalg.norm(rd.keypoints_image - view.keypoints_image, axis=1)
                fr.keypoints_wrist_mm = float(np.linalg.norm(rd.keypoints_wrist - truth.keypoints_wrist,
                                                             axis=1).mean() * 1e3)
                T = view.T_camera_wrist
                for key, r, src in (('rgbd', rd, POSE_SOURCE_RGBD), ('rgb', rc, POSE_SOURCE_RGB)):
                    if r.detected and r.pose_source == src and r.wrist_pose is not None:
                        err = r.wrist_pose[:3, 3] - T[:3, 3]
                        fr.wrist_error_camera[key] = err
                        fr.wrist_position_mm[key] = float(np.linalg.norm(err) * 1e3)
                        fr.wrist_rotation_deg[key] = rotation_angle_deg(r.wrist_pose[:3, :3], T[:3, :3])
            out.append(fr)
    finally:
        det_d.close()
    return out


def _dist(values) -> dict:
    a = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if a.size == 0:
        return {'median': None, 'p90': None, 'mean': None, 'n': 0}
    return {'median': float(np.median(a)), 'p90': float(np.percentile(a, 90)), 'mean': float(a.mean()),
            'n': int(a.size)}


def summarize(results: list[FrameResult]) -> dict:
    """Detection rates (core segments = all but the stress ones), error distributions, per segment."""
    core = [r for r in results if not r.stress]
    det = [r for r in results if r.detected]
    by_seg: dict[str, list[FrameResult]] = {}
    for r in results:
        by_seg.setdefault(r.segment, []).append(r)
    return {
        'frames': len(results),
        'detection_rate': float(np.mean([r.detected for r in core])) if core else None,
        'detection_rate_all_segments': float(np.mean([r.detected for r in results])) if results else None,
        'mediapipe_rate': float(np.mean([r.raw_detected for r in core])) if core else None,
        'keypoint_2d_px': _dist(np.concatenate([r.keypoint_2d_px for r in det]) if det else []),
        'keypoints_wrist_mm': _dist([r.keypoints_wrist_mm for r in det]),
        'wrist_position_mm': {k: _dist([r.wrist_position_mm.get(k, np.nan) for r in det]) for k in ('rgb', 'rgbd')},
        'wrist_rotation_deg': {k: _dist([r.wrist_rotation_deg.get(k, np.nan) for r in det]) for k in ('rgb', 'rgbd')},
        'wrist_bias_camera_mm': {k: (np.mean([r.wrist_error_camera[k] for r in det if k in r.wrist_error_camera],
                                             axis=0) * 1e3).round(2).tolist()
                                 if any(k in r.wrist_error_camera for r in det) else None for k in ('rgb', 'rgbd')},
        'distance_m': {'min': float(min(r.distance_m for r in results)),
                       'max': float(max(r.distance_m for r in results))} if results else {},
        'per_segment_detection_rate': {s: float(np.mean([r.detected for r in rs])) for s, rs in by_seg.items()},
    }
