"""MediaPipe Hands, offline, from pure Python (no rclpy).

Uses the legacy ``mediapipe.solutions.hands`` graph of the mediapipe 0.10.21
wheel, which bundles ``palm_detection_full.tflite`` and
``hand_landmark_{full,lite}.tflite``: nothing is downloaded at run time.

    from anyteleop_detection.mediapipe_hands import MediaPipeHands
    with MediaPipeHands(model='full', max_num_hands=1) as mp_hands:
        for hand in mp_hands.process(rgb):          # rgb: (H, W, 3) uint8, RGB order
            hand.image_points      # (21, 2) px, origin at the top-left pixel corner
            hand.world_points      # (21, 3) m, MediaPipe's metric hand (camera-aligned axes)
            hand.handedness        # 'right' / 'left': the operator's anatomical hand

Handedness convention: MediaPipe's label assumes a mirrored (selfie) image.
For an unmirrored camera (``image_mirrored=False``, the default and what a
RealSense or a video file gives) a right hand comes back labelled "Left", so
the label is flipped. For a mirrored image (``image_mirrored=True``) the label
is kept and the landmarks are un-mirrored (u -> W - u, world x -> -x), so every
output refers to the physical, unmirrored camera geometry.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from anyteleop_core.hand import NUM_KEYPOINTS

MODELS = {'lite': 0, 'full': 1}


@dataclasses.dataclass
class RawHand:
    """One hand as MediaPipe reports it (converted to numpy, unmirrored, anatomical handedness)."""
    image_points: np.ndarray       # (21, 2) float, pixels, corner origin
    image_depth: np.ndarray        # (21,) MediaPipe's relative z (same scale as x pixels, wrist ~ 0)
    world_points: np.ndarray       # (21, 3) float, metres, origin near the hand centre
    handedness: str                # 'right' | 'left' (anatomical)
    handedness_score: float        # 0..1, MediaPipe's classification score of that label
    mediapipe_label: str           # the raw label ('Left' / 'Right')


def model_complexity(model: str | int) -> int:
    if isinstance(model, str):
        if model not in MODELS:
            raise ValueError(f"model must be one of {sorted(MODELS)} (or 0/1), got {model!r}")
        return MODELS[model]
    if model not in (0, 1):
        raise ValueError(f'model complexity must be 0 (lite) or 1 (full), got {model!r}')
    return int(model)


def anatomical_handedness(mediapipe_label: str, image_mirrored: bool) -> str:
    """MediaPipe's label -> the operator's anatomical hand ('right' / 'left')."""
    label = mediapipe_label.strip().lower()
    if label not in ('left', 'right'):
        raise ValueError(f'unexpected MediaPipe handedness label {mediapipe_label!r}')
    if image_mirrored:
        return label
    return 'left' if label == 'right' else 'right'


class MediaPipeHands:
    """A MediaPipe Hands graph (tracking mode unless ``static_image_mode``).

    ``redetect_on_loss`` (tracking mode): when the tracking graph returns fewer
    hands than it did on the previous frame, the same frame also goes through a
    second graph in static-image mode (palm detection + landmarks on the whole
    image), whose answer is used when it finds more hands. The tracking graph
    drops a hand whose landmark presence falls below ``min_tracking_confidence``
    on the region predicted from the previous frame, and only detects it again on
    the next frame: on rendered hands seen from above the palm it lost and found
    the hand every other frame. The extra inference runs only on such frames.
    """

    def __init__(self, model: str | int = 'full', max_num_hands: int = 1,
                 min_detection_confidence: float = 0.5, min_tracking_confidence: float = 0.5,
                 static_image_mode: bool = False, image_mirrored: bool = False,
                 redetect_on_loss: bool = False) -> None:
        if not 1 <= int(max_num_hands) <= 4:
            raise ValueError(f'max_num_hands must be 1..4, got {max_num_hands}')
        for name, v in (('min_detection_confidence', min_detection_confidence),
                        ('min_tracking_confidence', min_tracking_confidence)):
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f'{name} must be in [0, 1], got {v}')
        self.model_complexity = model_complexity(model)
        self.max_num_hands = int(max_num_hands)
        self.image_mirrored = bool(image_mirrored)
        try:
            from mediapipe.python.solutions import hands as mp_hands
        except ImportError as e:  # pragma: no cover - environment problem
            raise RuntimeError(f'mediapipe (0.10.21, with bundled hand models) is not importable: {e}') from e
        self._graph = mp_hands.Hands(static_image_mode=bool(static_image_mode),
                                     max_num_hands=self.max_num_hands,
                                     model_complexity=self.model_complexity,
                                     min_detection_confidence=float(min_detection_confidence),
                                     min_tracking_confidence=float(min_tracking_confidence))
        self._redetect = None
        if redetect_on_loss and not static_image_mode:
            self._redetect = mp_hands.Hands(static_image_mode=True, max_num_hands=self.max_num_hands,
                                            model_complexity=self.model_complexity,
                                            min_detection_confidence=float(min_detection_confidence))
        self._previous_count = 0
        #: frames that went through the static-image graph, and those where it found more hands
        self.redetections = {'attempts': 0, 'recovered': 0}

    def process(self, rgb: np.ndarray) -> list[RawHand]:
        """Detect hands in one RGB frame ((H, W, 3) uint8). Frames must come in time order."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f'expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}')
        if not rgb.flags['C_CONTIGUOUS']:
            rgb = np.ascontiguousarray(rgb)
        h, w = rgb.shape[:2]
        res = self._graph.process(rgb)
        count = len(res.multi_hand_landmarks or ())
        if self._redetect is not None and count < self._previous_count:
            self.redetections['attempts'] += 1
            again = self._redetect.process(rgb)
            if len(again.multi_hand_landmarks or ()) > count:
                self.redetections['recovered'] += 1
                res, count = again, len(again.multi_hand_landmarks)
        self._previous_count = count
        if not res.multi_hand_landmarks:
            return []
        hands = []
        for lms, wlms, cls in zip(res.multi_hand_landmarks, res.multi_hand_world_landmarks,
                                  res.multi_handedness):
            norm = np.array([(p.x, p.y, p.z) for p in lms.landmark], dtype=float)
            world = np.array([(p.x, p.y, p.z) for p in wlms.landmark], dtype=float)
            if norm.shape != (NUM_KEYPOINTS, 3) or world.shape != (NUM_KEYPOINTS, 3):
                continue
            uv = norm[:, :2] * (w, h)
            zrel = norm[:, 2] * w
            label = cls.classification[0].label
            score = float(cls.classification[0].score)
            if self.image_mirrored:
                uv[:, 0] = w - uv[:, 0]
                world[:, 0] = -world[:, 0]
            hands.append(RawHand(uv, zrel, world, anatomical_handedness(label, self.image_mirrored),
                                 score, label))
        return hands

    def close(self) -> None:
        if self._graph is not None:
            self._graph.close()
            self._graph = None
        if self._redetect is not None:
            self._redetect.close()
            self._redetect = None

    def __enter__(self) -> 'MediaPipeHands':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
