"""The synthetic operator: a scripted hand seen by virtual cameras, with exact ground truth (no rclpy).

    from anyteleop_detection.synthetic import SyntheticOperator
    op = SyntheticOperator(motion='teleop_demo', handedness='right', rig='stereo')
    for frame in op.frames(fps=30):                  # renders every camera
        truth = frame.truth                          # keypoints_wrist, T_world_wrist, segment, ...
        view = frame.views['cam0']                   # rgb, depth, keypoints_camera, keypoints_image, ...
    stream = op.keypoint_stream(fps=30)              # ground truth only, no rendering (fast)
    both = SyntheticOperator(motion='bimanual_right', rig='front_far', other_motion='bimanual_left')
    right, left = both.ground_truths(3.0)            # two hands, each with its own motion, in every image

Bimanual (``other_motion``): a second hand of the other side performs its own
motion on the same clock (the operator's duration is the first motion's; a
shorter second motion holds its last pose), mirrored as every left-hand
motion is; the hands stand ``hand_spacing_m`` apart along world x, the right
hand on the operator's right (-x: the operator faces the front camera, -y).
Every rendered image shows both hands; ``ground_truth`` is the first hand's,
``ground_truths`` both.

Frames: world (z up, metres), camera optical frames (``camera.VirtualCamera``),
the wrist frame of docs/interfaces.md for ``keypoints_wrist``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator

import numpy as np
from anyteleop_core import hand as H
from anyteleop_core.transforms import invert_transform

from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.backgrounds import Background
from anyteleop_detection.synthetic.camera import VirtualCamera, rig as load_rig
from anyteleop_detection.synthetic.motion import Motion, mirror_pose, motion as load_motion

#: a keypoint counts as visible when the rendered surface at its pixel is at most this far in front of it
VISIBILITY_TOLERANCE_M = 0.016


@dataclass
class HandTruth:
    """The true hand at one instant (camera independent)."""

    t: float                      # motion time, s
    segment: str
    stress: bool
    handedness: str
    angles: np.ndarray            # (21,) rad, hand_model.JOINT_NAMES order
    keypoints_wrist: np.ndarray   # (21, 3) wrist frame
    T_world_wrist: np.ndarray     # (4, 4)

    @property
    def keypoints_world(self) -> np.ndarray:
        R, t = self.T_world_wrist[:3, :3], self.T_world_wrist[:3, 3]
        return self.keypoints_wrist @ R.T + t


@dataclass
class CameraView:
    """One camera's image of the hand and the truth in its frame."""

    camera: VirtualCamera
    T_camera_wrist: np.ndarray
    keypoints_camera: np.ndarray      # (21, 3) optical frame
    keypoints_image: np.ndarray       # (21, 2) px (pixel-corner origin)
    rgb: np.ndarray | None = None     # (H, W, 3) uint8
    depth: np.ndarray | None = None   # (H, W) float32 m, 0 = no return
    mask: np.ndarray | None = None    # (H, W) bool hand pixels
    visible: np.ndarray | None = None  # (21,) bool: not hidden behind other skin (needs a render)

    def depth_mm(self) -> np.ndarray:
        """Depth as a RealSense driver publishes it: uint16 millimetres, 0 = no return."""
        if self.depth is None:
            raise ValueError('view was not rendered')
        return np.clip(np.round(self.depth * 1000.0), 0, 65535).astype(np.uint16)

    def in_image(self, margin: float = 0.0) -> np.ndarray:
        """(21,) bool: keypoint projects inside the image and lies in front of the camera."""
        w, h = self.camera.intrinsics.width, self.camera.intrinsics.height
        uv = self.keypoints_image
        return ((self.keypoints_camera[:, 2] > 0) & (uv[:, 0] >= margin) & (uv[:, 0] < w - margin)
                & (uv[:, 1] >= margin) & (uv[:, 1] < h - margin))


@dataclass
class SyntheticFrame:
    truth: HandTruth
    views: dict[str, CameraView] = field(default_factory=dict)


class SyntheticOperator:
    """A scripted hand (motion, handedness, size, skin) and a camera rig; renders on demand."""

    def __init__(self, motion: str | Motion = 'teleop_demo', handedness: str = 'right', hand_scale: float = 1.0,
                 rig: str | dict[str, VirtualCamera] = 'front', cameras: list[str] | None = None,
                 background: str = 'plain', background_seed: int = 0, background_depth_m: float = 1.6,
                 skin: str = 'light', sleeve: str = 'navy', noise_sigma: float = 2.0,
                 workspace_offset=(0.0, 0.0, 0.0), other_motion: str | Motion | None = None,
                 hand_spacing_m: float = 0.30) -> None:
        self.motion = load_motion(motion) if isinstance(motion, str) else motion
        self.model = hm.HandModel(handedness, hand_scale)
        self.handedness = self.model.handedness
        #: the second hand of a bimanual operator: (its model, its motion), or None
        self.other: tuple[hm.HandModel, Motion] | None = None
        if other_motion is not None:
            if not (np.isfinite(hand_spacing_m) and hand_spacing_m >= 0):
                raise ValueError(f'hand_spacing_m must be a finite number >= 0, got {hand_spacing_m}')
            other = 'left' if self.handedness == 'right' else 'right'
            self.other = (hm.HandModel(other, hand_scale),
                          load_motion(other_motion) if isinstance(other_motion, str) else other_motion)
        self.hand_spacing_m = float(hand_spacing_m) if self.other is not None else 0.0
        all_cams = load_rig(rig) if isinstance(rig, str) else dict(rig)
        if cameras:
            missing = [c for c in cameras if c not in all_cams]
            if missing:
                raise KeyError(f'cameras {missing} not in the rig (has {", ".join(all_cams)})')
            all_cams = {c: all_cams[c] for c in cameras}
        self.cameras: dict[str, VirtualCamera] = all_cams
        self.backgrounds = {cid: Background(background, background_seed + i, background_depth_m)
                            for i, cid in enumerate(self.cameras)}
        self.skin, self.sleeve, self.noise_sigma = skin, sleeve, noise_sigma
        self.workspace_offset = np.asarray(workspace_offset, dtype=float)
        self._renderer = None

    # ------------------------------------------------------------------ truth
    @property
    def duration(self) -> float:
        return self.motion.duration

    def ground_truth(self, t: float) -> HandTruth:
        """The (first) hand at motion time ``t``."""
        return self._truth(self.model, self.motion, t)

    def ground_truths(self, t: float) -> list[HandTruth]:
        """Every hand at motion time ``t``: the first, then the other of a bimanual operator."""
        return [self.ground_truth(t)] + ([self._truth(*self.other, t)] if self.other is not None else [])

    def _truth(self, model: hm.HandModel, motion: Motion, t: float) -> HandTruth:
        s = motion.sample(t)
        T = s.T_world_wrist if model.handedness == 'right' else mirror_pose(s.T_world_wrist)
        T = T.copy()
        T[:3, 3] += self.workspace_offset
        if self.other is not None:      # the right hand on the operator's right (-x), the left on +x
            T[0, 3] += self.hand_spacing_m / 2 * (-1.0 if model.handedness == 'right' else 1.0)
        kp = model.keypoints(s.angles)
        return HandTruth(s.t, s.segment, s.stress, model.handedness, s.angles, kp, T)

    def view(self, truth: HandTruth, camera_id: str, render: bool = True) -> CameraView:
        """``truth``'s hand seen by a camera; the render shows every hand of the operator at ``truth.t``."""
        cam = self.cameras[camera_id]
        T_cw = invert_transform(cam.T_world_camera) @ truth.T_world_wrist
        kpc = truth.keypoints_wrist @ T_cw[:3, :3].T + T_cw[:3, 3]
        with np.errstate(divide='ignore', invalid='ignore'):
            uv = cam.intrinsics.project(kpc)
        v = CameraView(cam, T_cw, kpc, uv)
        if render:
            from anyteleop_detection.synthetic.renderer import HandInstance
            hands = [truth] + [g for g in self.ground_truths(truth.t) if g.handedness != truth.handedness]
            models = {self.model.handedness: self.model} | ({self.other[0].handedness: self.other[0]}
                                                             if self.other is not None else {})
            res = self.renderer.render(cam, [HandInstance(models[g.handedness], g.angles, g.T_world_wrist)
                                             for g in hands], self.backgrounds[camera_id])
            v.rgb, v.depth, v.mask = res.rgb, res.depth, res.mask
            v.visible = keypoint_visibility(v)
        return v

    def frame(self, t: float, render: bool = True, cameras: list[str] | None = None) -> SyntheticFrame:
        truth = self.ground_truth(t)
        return SyntheticFrame(truth, {cid: self.view(truth, cid, render) for cid in (cameras or self.cameras)})

    def frames(self, fps: float = 30.0, start: float = 0.0, end: float | None = None,
               render: bool = True) -> Iterator[SyntheticFrame]:
        for t in self.motion.times(fps, start, end):
            yield self.frame(float(t), render)

    def keypoint_stream(self, fps: float = 30.0) -> dict:
        """The whole motion's ground truth at ``fps`` without rendering.

        Keys: ``t`` (N,), ``segment`` (N,) str, ``stress`` (N,) bool, ``angles`` (N, 21),
        ``keypoints_wrist`` (N, 21, 3), ``keypoints_world`` (N, 21, 3), ``T_world_wrist`` (N, 4, 4),
        and per camera id ``cameras[id]`` = {``T_world_camera``, ``keypoints_camera`` (N, 21, 3),
        ``keypoints_image`` (N, 21, 2), ``T_camera_wrist`` (N, 4, 4)}.
        """
        truths = [self.ground_truth(float(t)) for t in self.motion.times(fps)]
        out = {
            't': np.array([g.t for g in truths]), 'segment': np.array([g.segment for g in truths]),
            'stress': np.array([g.stress for g in truths]), 'angles': np.stack([g.angles for g in truths]),
            'keypoints_wrist': np.stack([g.keypoints_wrist for g in truths]),
            'keypoints_world': np.stack([g.keypoints_world for g in truths]),
            'T_world_wrist': np.stack([g.T_world_wrist for g in truths]), 'handedness': self.handedness,
            'cameras': {},
        }
        for cid, cam in self.cameras.items():
            views = [self.view(g, cid, render=False) for g in truths]
            out['cameras'][cid] = {
                'T_world_camera': cam.T_world_camera.copy(), 'K': cam.intrinsics.K,
                'keypoints_camera': np.stack([v.keypoints_camera for v in views]),
                'keypoints_image': np.stack([v.keypoints_image for v in views]),
                'T_camera_wrist': np.stack([v.T_camera_wrist for v in views]),
            }
        return out

    # ------------------------------------------------------------------ rendering
    @property
    def renderer(self):
        if self._renderer is None:
            from anyteleop_detection.synthetic.renderer import Renderer
            self._renderer = Renderer(skin=self.skin, sleeve=self.sleeve, noise_sigma=self.noise_sigma)
        return self._renderer

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.release()
            self._renderer = None

    def __enter__(self) -> 'SyntheticOperator':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def keypoint_visibility(view: CameraView, tolerance: float = VISIBILITY_TOLERANCE_M) -> np.ndarray:
    """(21,) bool: a keypoint inside the image whose pixel's rendered surface is not far in front of it."""
    vis = view.in_image()
    if view.depth is None:
        return vis
    h, w = view.depth.shape
    out = np.zeros(H.NUM_KEYPOINTS, dtype=bool)
    for i in np.flatnonzero(vis):
        u, v = view.keypoints_image[i]
        x0, y0 = int(u), int(v)
        patch = view.depth[max(0, y0 - 1):min(h, y0 + 2), max(0, x0 - 1):min(w, x0 + 2)]
        patch_mask = view.mask[max(0, y0 - 1):min(h, y0 + 2), max(0, x0 - 1):min(w, x0 + 2)]
        surf = patch[patch_mask]
        out[i] = surf.size > 0 and float(surf.max()) >= view.keypoints_camera[i, 2] - tolerance
    return out
