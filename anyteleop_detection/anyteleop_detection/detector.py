"""The hand detector pipeline of one camera (pure Python, no rclpy).

    from anyteleop_detection.detector import DetectorConfig, HandDetector
    det = HandDetector(DetectorConfig(model='full', hands='right'))
    for r in det.process(rgb, stamp_s, intrinsics=intr, depth_m=None):   # one result per configured hand
        r.state, r.handedness, r.keypoints_wrist, r.wrist_pose, r.pose_source, r.confidence

Per frame: MediaPipe Hands (``mediapipe_hands``) -> the configured hand(s)
-> 21 keypoints in the wrist frame (``anyteleop_core.hand``) -> wrist pose
in the camera optical frame (``wrist_pose``: RGB-D rigid fit when a depth
image is given, else RGB-only PnP with a weak-perspective fallback) -> shape
descriptor and confidence -> tracking state (``tracking``). Results hold
plain numpy arrays; ``anyteleop_detection.messages`` turns them into
``anyteleop_msgs/HandDetection``. Nothing non-finite is ever returned: a hand
whose numbers are not finite is reported lost (``state_reason ==
'non_finite'``).
"""
from __future__ import annotations

import collections
import dataclasses
import math
import time

import numpy as np

from anyteleop_core.hand import MIDDLE_MCP, NUM_KEYPOINTS, WRIST, shape_descriptor, to_wrist_frame
from anyteleop_core.interfaces import POSE_SOURCE_NONE, POSE_SOURCE_RGB, POSE_SOURCE_RGBD
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.depth import DepthLookup
from anyteleop_detection.mediapipe_hands import MODELS, MediaPipeHands, RawHand
from anyteleop_detection.pose_filter import PoseFilter
from anyteleop_detection.tracking import (STATE_LOST, STATE_REACQUIRED, STATE_TRACKING, HandTracker,
                                          TrackerConfig)
from anyteleop_detection.wrist_pose import (HandSizeEstimator, RgbdWristPose, RgbWristPose, WristPose,
                                           scale_to_palm_length)

HAND_SELECTIONS = ('right', 'left', 'both', 'any')

__all__ = ['DetectorConfig', 'HandDetector', 'HandResult', 'ShapeReference', 'POSE_SOURCE_NONE',
           'POSE_SOURCE_RGB', 'POSE_SOURCE_RGBD', 'STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED']


@dataclasses.dataclass
class HandResult:
    """One hand in one frame; the fields of ``anyteleop_msgs/HandDetection`` as numpy."""
    handedness: str
    state: int = STATE_LOST
    state_reason: str = 'lost'
    handedness_score: float = 0.0
    keypoints_wrist: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((NUM_KEYPOINTS, 3)))
    keypoints_image: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((NUM_KEYPOINTS, 2)))
    keypoints_camera: np.ndarray | None = None
    wrist_pose: np.ndarray | None = None          # 4x4 in the camera optical frame
    pose_source: int = POSE_SOURCE_NONE
    pose_method: str = ''
    shape_descriptor: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    detection_score: float = 0.0
    confidence: float = 0.0
    reprojection_px: float = math.nan

    @property
    def detected(self) -> bool:
        return self.state != STATE_LOST

    def is_finite(self) -> bool:
        arrays = [self.keypoints_wrist, self.keypoints_image, self.shape_descriptor,
                  [self.handedness_score, self.detection_score, self.confidence]]
        if self.keypoints_camera is not None:
            arrays.append(self.keypoints_camera)
        if self.wrist_pose is not None:
            arrays.append(self.wrist_pose)
        return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


@dataclasses.dataclass(frozen=True)
class DetectorConfig:
    model: str = 'full'                    # 'full' | 'lite' (MediaPipe model complexity 1 / 0)
    hands: str = 'right'                   # 'right' | 'left' | 'both' | 'any'
    max_num_hands: int = 0                 # 0: 1 for one hand, 2 for 'both'
    min_detection_confidence: float = 0.5
    #: MediaPipe's landmark presence below which the tracking graph drops the hand (its default is 0.5: on
    #: rendered hands it dropped hands this detector's own checks keep: tracker, shape score, depth inliers)
    min_tracking_confidence: float = 0.2
    static_image_mode: bool = False
    #: a frame where MediaPipe's tracking lost a hand goes through palm detection too (mediapipe_hands)
    redetect_on_loss: bool = True
    image_mirrored: bool = False
    # RGB-D
    depth_window_radius: int = 2
    depth_min_m: float = 0.1
    depth_max_m: float = 3.0
    depth_tolerance_m: float = 0.02
    depth_outlier_m: float = 0.015
    depth_min_inliers: int = 6
    # RGB
    pnp_refine: bool = True
    # the operator's hand size: palm length |wrist - middle MCP| in metres (0 = not known)
    palm_length_m: float = 0.0
    #: the operator's palm shape: (6, 3) wrist-frame palm landmarks (wrist_pose.PALM_INDICES), () = not known
    palm_template: tuple = ()
    #: estimate what is not known (palm length, palm shape) from the RGB-D frames (wrist_pose.HandSizeEstimator)
    estimate_hand_size: bool = True
    #: RGB-D: the palm fit's rotation is kept within this of the all-keypoint fit (deg, wrist_pose.palm_refine)
    palm_gate_deg: float = 25.0
    # temporal filter of wrist pose and keypoints (pose_filter.PoseFilter)
    filter_pose: bool = True
    # confidence
    shape_sigma: float = 0.15              # RMS relative descriptor deviation at which the shape term is 0.61
    # tracking
    tracker: TrackerConfig = dataclasses.field(default_factory=TrackerConfig)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f'model must be one of {sorted(MODELS)}, got {self.model!r}')
        if self.hands not in HAND_SELECTIONS:
            raise ValueError(f'hands must be one of {HAND_SELECTIONS}, got {self.hands!r}')
        if self.max_num_hands < 0 or self.max_num_hands > 4:
            raise ValueError(f'max_num_hands must be 0 (auto) .. 4, got {self.max_num_hands}')
        if self.hands == 'both' and self.max_num_hands == 1:
            raise ValueError("hands 'both' needs max_num_hands >= 2 (or 0 = auto)")
        if self.shape_sigma <= 0:
            raise ValueError(f'shape_sigma must be positive, got {self.shape_sigma}')
        if not (self.palm_length_m == 0 or 0.03 <= self.palm_length_m <= 0.15):
            raise ValueError(f'palm_length_m must be 0 (not known) or 0.03 .. 0.15 m, got {self.palm_length_m}')
        if len(self.palm_template) not in (0, 18) or not np.all(np.isfinite(np.asarray(self.palm_template, float))):
            raise ValueError(f'palm_template must be empty or 18 finite numbers, got {len(self.palm_template)}')

    @property
    def wanted(self) -> tuple[str, ...]:
        return {'right': ('right',), 'left': ('left',), 'both': ('right', 'left'), 'any': ('any',)}[self.hands]

    @property
    def num_hands(self) -> int:
        return self.max_num_hands or (2 if self.hands == 'both' else 1)


class ShapeReference:
    """The operator's hand shape over recent tracked frames (median descriptor) and a consistency score."""

    def __init__(self, sigma: float = 0.15, window: int = 90, min_samples: int = 5, refresh: int = 10) -> None:
        self.sigma = sigma
        self.min_samples = min_samples
        self.refresh = refresh
        self._ref: np.ndarray | None = None
        self._since = 0
        self._buf: collections.deque[np.ndarray] = collections.deque(maxlen=window)

    def reference(self) -> np.ndarray | None:
        """Median descriptor, recomputed every ``refresh`` additions (it changes slowly)."""
        if len(self._buf) < self.min_samples:
            return None
        if self._ref is None or self._since >= self.refresh:
            self._ref = np.median(np.stack(self._buf), axis=0)
            self._since = 0
        return self._ref

    def score(self, descriptor: np.ndarray) -> float:
        """exp(-0.5 (e / sigma)^2), e the RMS relative deviation from the reference; 1 without a reference."""
        ref = self.reference()
        if ref is None:
            return 1.0
        e = math.sqrt(float(np.mean(((descriptor - ref) / np.maximum(ref, 1e-6)) ** 2)))
        return math.exp(-0.5 * (e / self.sigma) ** 2)

    def add(self, descriptor: np.ndarray) -> None:
        self._buf.append(np.asarray(descriptor, dtype=float))
        self._since += 1


def visible_fraction(uv: np.ndarray, width: int, height: int) -> float:
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= width) & (uv[:, 1] >= 0) & (uv[:, 1] <= height)
    return float(inside.mean())


class HandDetector:
    """MediaPipe + wrist pose + shape + tracking for one camera's frame stream."""

    def __init__(self, config: DetectorConfig | None = None, mediapipe: MediaPipeHands | None = None,
                 landmarks_from_elsewhere: bool = False) -> None:
        """``landmarks_from_elsewhere``: no MediaPipe graph here; the landmarks come to :meth:`assemble` from
        another MediaPipe (the browser operator's page, ``anyteleop_web.browser_operator``)."""
        self.config = c = config or DetectorConfig()
        self.mediapipe = None if landmarks_from_elsewhere else mediapipe or MediaPipeHands(
            model=c.model, max_num_hands=c.num_hands, min_detection_confidence=c.min_detection_confidence,
            min_tracking_confidence=c.min_tracking_confidence, static_image_mode=c.static_image_mode,
            image_mirrored=c.image_mirrored, redetect_on_loss=c.redetect_on_loss)
        self.rgbd = RgbdWristPose(lookup=DepthLookup(radius=c.depth_window_radius, min_depth=c.depth_min_m,
                                                     max_depth=c.depth_max_m, tolerance=c.depth_tolerance_m),
                                  outlier_m=c.depth_outlier_m, min_inliers=c.depth_min_inliers,
                                  palm_gate_deg=c.palm_gate_deg)
        self.rgb = RgbWristPose(refine=c.pnp_refine)
        self.trackers = {h: HandTracker(c.tracker) for h in c.wanted}
        self.shapes = {h: ShapeReference(c.shape_sigma) for h in ('right', 'left')}
        self.hand_size = HandSizeEstimator()
        self.filters = {h: PoseFilter() for h in c.wanted}
        self.counts: collections.Counter[str] = collections.Counter()
        self.last_mediapipe_ms = math.nan

    def close(self) -> None:
        if self.mediapipe is not None:
            self.mediapipe.close()

    @property
    def palm_length_m(self) -> float:
        """The operator's palm length in use: the configured one, else the RGB-D estimate, else NaN."""
        if self.config.palm_length_m > 0:
            return self.config.palm_length_m
        return self.hand_size.palm_length_m() if self.config.estimate_hand_size else math.nan

    @property
    def palm_template(self) -> np.ndarray | None:
        """The operator's palm shape in use (6, 3): the configured one, else the RGB-D estimate, else None."""
        if len(self.config.palm_template):
            return np.asarray(self.config.palm_template, dtype=float).reshape(6, 3)
        return self.hand_size.palm_template() if self.config.estimate_hand_size else None

    # ------------------------------------------------------------------ per frame
    def process(self, rgb: np.ndarray, stamp_s: float, intrinsics: CameraIntrinsics | None = None,
                depth_m: np.ndarray | None = None) -> list[HandResult]:
        """One frame -> one HandResult per configured hand (``config.wanted`` order).

        ``rgb``: (H, W, 3) uint8 RGB; ``depth_m``: (H, W) float metres aligned to
        colour (NaN = none) or None; ``intrinsics`` of this image (None: no wrist pose).
        """
        h, w = rgb.shape[:2]
        if intrinsics is not None and (intrinsics.width, intrinsics.height) != (w, h):
            raise ValueError(f'intrinsics are for {intrinsics.width}x{intrinsics.height}, image is {w}x{h}')
        if depth_m is not None and depth_m.shape != (h, w):
            raise ValueError(f'depth image is {depth_m.shape[1]}x{depth_m.shape[0]}, colour is {w}x{h}')
        if self.config.image_mirrored:
            # MediaPipe's landmarks are un-mirrored (mediapipe_hands): geometry uses the unmirrored image
            intrinsics = intrinsics.mirrored() if intrinsics is not None else None
            depth_m = depth_m[:, ::-1] if depth_m is not None else None
        if self.mediapipe is None:
            raise RuntimeError('this detector has no MediaPipe graph (landmarks_from_elsewhere): call assemble()')
        t0 = time.perf_counter()
        raw = self.mediapipe.process(rgb)
        self.last_mediapipe_ms = (time.perf_counter() - t0) * 1e3
        return self.assemble(raw, stamp_s, (w, h), intrinsics, depth_m)

    def assemble(self, raw: list[RawHand], stamp_s: float, size: tuple[int, int],
                 intrinsics: CameraIntrinsics | None = None, depth_m: np.ndarray | None = None) -> list[HandResult]:
        """The rest of the pipeline on MediaPipe's output (raw hands of one frame)."""
        out = []
        for side in self.config.wanted:
            cands = [r for r in raw if side == 'any' or r.handedness == side]
            result = None
            reason = 'lost'
            if not cands and raw:
                reason = 'wrong_hand'
                self.counts['wrong_hand'] += 1
            if cands:
                best = max(cands, key=lambda r: r.handedness_score)
                result = self.estimate(best, size, intrinsics, depth_m)
                if result is None:
                    reason = 'degenerate'
                elif not result.is_finite():
                    reason = 'non_finite'
                    self.counts['non_finite'] += 1
                    result = None
            out.append(self._track(side, result, reason, stamp_s))
        return out

    def estimate(self, raw: RawHand, size: tuple[int, int], intrinsics: CameraIntrinsics | None,
                 depth_m: np.ndarray | None) -> HandResult | None:
        """Geometry of one raw hand (no tracking state); None for a degenerate hand."""
        try:
            kw, T_world = to_wrist_frame(raw.world_points, raw.handedness)
            desc = shape_descriptor(kw)
            kw = scale_to_palm_length(kw, self.palm_length_m)
        except ValueError:
            self.counts['degenerate'] += 1
            return None
        r = HandResult(handedness=raw.handedness, state=STATE_TRACKING, state_reason='',
                       handedness_score=float(raw.handedness_score), keypoints_wrist=kw,
                       keypoints_image=np.asarray(raw.image_points, dtype=float), shape_descriptor=desc,
                       detection_score=float(raw.handedness_score))
        if intrinsics is not None:
            pose: WristPose | None = None
            if depth_m is not None:
                pose = self.rgbd.estimate(kw, r.keypoints_image, depth_m, intrinsics, self.palm_template)
                if pose is None:
                    self.counts['depth_fit_failed'] += 1
                else:
                    r.pose_source = POSE_SOURCE_RGBD
                    r.keypoints_camera = pose.points_camera
                    if self.config.estimate_hand_size and self.config.palm_length_m == 0:
                        self.hand_size.add(kw, pose.points_camera, pose.inliers, raw.handedness)
            if pose is None:
                pose = self.rgb.estimate(kw, T_world[:3, :3], r.keypoints_image, intrinsics, self.palm_template)
                if pose is not None:
                    r.pose_source = POSE_SOURCE_RGB
                else:
                    self.counts['rgb_pose_failed'] += 1
            if pose is not None:
                r.wrist_pose = pose.T
                r.pose_method = pose.method
                r.reprojection_px = pose.reprojection_px
        vis = visible_fraction(r.keypoints_image, *size)
        shape = self.shapes[raw.handedness].score(desc)
        r.confidence = float(np.clip(r.detection_score * vis * shape, 0.0, 1.0))
        return r

    def _track(self, side: str, result: HandResult | None, reason: str, stamp_s: float) -> HandResult:
        tracker = self.trackers[side]
        if result is None:
            upd = tracker.update(False, stamp_s)
            self.filters[side].reset()
            return HandResult(handedness=side if side != 'any' else '', state=upd.state, state_reason=reason)
        uv = result.keypoints_image
        palm_px = float(np.linalg.norm(uv[MIDDLE_MCP] - uv[WRIST]))
        pos = result.wrist_pose[:3, 3] if result.pose_source == POSE_SOURCE_RGBD else None
        upd = tracker.update(True, stamp_s, uv[WRIST], palm_px, pos)
        if upd.state == STATE_LOST:      # still confirming a new hand
            self.filters[side].reset()
            return HandResult(handedness=result.handedness, state=STATE_LOST, state_reason=upd.reason)
        result.state, result.state_reason = upd.state, upd.reason
        if self.config.filter_pose:
            if upd.state == STATE_REACQUIRED:
                self.filters[side].reset()
            result.wrist_pose, result.keypoints_wrist = self.filters[side].update(
                stamp_s, result.wrist_pose, result.keypoints_wrist)
        if upd.state == STATE_TRACKING:
            self.shapes[result.handedness].add(result.shape_descriptor)
        return result
