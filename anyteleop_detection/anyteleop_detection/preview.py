"""Annotated preview JPEG of one camera frame: keypoints and bones drawn (pure OpenCV, no rclpy)."""
from __future__ import annotations

import cv2
import numpy as np

from anyteleop_core.hand import BONES
from anyteleop_detection.tracking import STATE_LOST, STATE_NAMES

#: BGR colours per hand
_COLOURS = {'right': (60, 200, 255), 'left': (255, 160, 60), '': (200, 200, 200)}


def draw_preview(rgb: np.ndarray, hands, max_width: int = 640, image_mirrored: bool = False,
                 label: str = '') -> np.ndarray:
    """BGR image (scaled to at most ``max_width``) with each detected hand's skeleton and state.

    ``hands``: objects with ``state``, ``handedness``, ``keypoints_image`` (21, 2)
    (pixels of the unmirrored image, corner origin) and ``confidence``
    (:class:`anyteleop_detection.detector.HandResult`).
    """
    h, w = rgb.shape[:2]
    s = min(1.0, max_width / float(w))
    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if s < 1.0:
        img = cv2.resize(img, (int(round(w * s)), int(round(h * s))), interpolation=cv2.INTER_AREA)
    lines = [label] if label else []
    for hand in hands:
        name = STATE_NAMES.get(hand.state, '?')
        lines.append(f'{hand.handedness or "hand"}: {name}'
                     + (f' conf {hand.confidence:.2f}' if hand.state != STATE_LOST else ''))
        if hand.state == STATE_LOST:
            continue
        uv = np.array(hand.keypoints_image, dtype=float).reshape(-1, 2)
        if image_mirrored:
            uv[:, 0] = w - uv[:, 0]
        pts = np.round(uv * s).astype(int)
        colour = _COLOURS.get(hand.handedness, _COLOURS[''])
        for a, b in BONES:
            cv2.line(img, tuple(pts[a]), tuple(pts[b]), colour, 2, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, tuple(p), 3, (255, 255, 255), -1, cv2.LINE_AA)
    for i, text in enumerate(lines):
        cv2.putText(img, text, (8, 20 + 20 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, text, (8, 20 + 20 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def encode_jpeg(bgr: np.ndarray, quality: int = 75) -> bytes:
    ok, buf = cv2.imencode('.jpg', bgr, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise ValueError('JPEG encoding failed')
    return buf.tobytes()
