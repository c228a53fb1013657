"""Tracking state of one hand in one camera: lost / tracking / re-acquired (pure Python, no rclpy).

The paper's first failure mode is fast motion: the detector loses the hand or
snaps to a wrong place. Downstream must hold the robot while the hand is lost
and re-anchor (not jump) when it is found again, so every frame gets a state:

* ``LOST``: no hand this frame (or still confirming a new one, see
  ``reacquire_frames``);
* ``REACQUIRED``: a hand after a loss, after a gap in the frame stream longer
  than ``max_gap_s``, or after an implausible jump (the wrist moved faster
  than ``max_image_speed`` palm lengths per second in the image, or faster
  than ``max_speed_mps`` in 3D when both frames have a metric position);
* ``TRACKING``: the same hand, moving plausibly since the previous frame.

The values equal ``anyteleop_msgs/HandDetection.STATE_*``.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from anyteleop_core.interfaces import STATE_LOST, STATE_NAMES, STATE_REACQUIRED, STATE_TRACKING  # noqa: F401


@dataclasses.dataclass(frozen=True)
class TrackerConfig:
    #: wrist image speed above which a frame-to-frame move is a jump (palm lengths / s)
    max_image_speed: float = 40.0
    #: wrist 3D speed above which a move is a jump (m/s), when both poses are metric
    max_speed_mps: float = 5.0
    #: a gap between frames longer than this re-acquires (s)
    max_gap_s: float = 0.5
    #: consecutive detections needed before a new hand is reported
    reacquire_frames: int = 1
    #: floor of the frame interval used for speeds (s), against duplicate stamps
    min_dt_s: float = 1.0 / 120.0

    def __post_init__(self) -> None:
        if self.max_image_speed <= 0 or self.max_speed_mps <= 0 or self.max_gap_s <= 0 \
                or self.reacquire_frames < 1 or self.min_dt_s <= 0:
            raise ValueError(f'invalid TrackerConfig: {self}')


@dataclasses.dataclass
class TrackerUpdate:
    state: int
    #: why: 'lost', 'confirming', 'first', 'after_loss', 'gap', 'jump_image', 'jump_3d',
    #: 'stamp_backwards', 'tracking'
    reason: str


class HandTracker:
    """Frame-to-frame state of one hand (call :meth:`update` once per frame, in stamp order)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._tracking = False
        self._streak = 0
        self._seen_before = False
        self._last_stamp: float | None = None
        self._last_uv: np.ndarray | None = None
        self._last_pos: np.ndarray | None = None
        self.counts = {'lost_frames': 0, 'losses': 0, 'reacquisitions': 0, 'jumps': 0}

    @property
    def tracking(self) -> bool:
        return self._tracking

    def reset(self) -> None:
        self._tracking = False
        self._streak = 0
        self._last_stamp = self._last_uv = self._last_pos = None

    def update(self, detected: bool, stamp_s: float, wrist_uv=None, palm_px: float = math.nan,
               wrist_position=None) -> TrackerUpdate:
        """One frame. ``wrist_uv`` (2,) px, ``palm_px`` the wrist-middle-MCP length in px,
        ``wrist_position`` (3,) m in the camera frame or None when not metric."""
        c = self.config
        if not detected:
            if self._tracking:
                self.counts['losses'] += 1
            self.counts['lost_frames'] += 1
            self._tracking = False
            self._streak = 0
            self._last_stamp = stamp_s
            return TrackerUpdate(STATE_LOST, 'lost')
        uv = np.asarray(wrist_uv, dtype=float) if wrist_uv is not None else None
        pos = np.asarray(wrist_position, dtype=float) if wrist_position is not None else None
        prev_stamp, prev_uv, prev_pos = self._last_stamp, self._last_uv, self._last_pos
        self._last_stamp, self._last_uv, self._last_pos = stamp_s, uv, pos
        if not self._tracking:
            self._streak += 1
            if self._streak < c.reacquire_frames:
                self.counts['lost_frames'] += 1
                return TrackerUpdate(STATE_LOST, 'confirming')
            self._tracking = True
            reason = 'after_loss' if self._seen_before else 'first'
            self._seen_before = True
            self.counts['reacquisitions'] += 1
            return TrackerUpdate(STATE_REACQUIRED, reason)
        dt = stamp_s - prev_stamp if prev_stamp is not None else 0.0
        if dt < 0:
            return self._reacquire('stamp_backwards')
        if dt > c.max_gap_s:
            return self._reacquire('gap')
        dt = max(dt, c.min_dt_s)
        if uv is not None and prev_uv is not None and math.isfinite(palm_px) and palm_px > 1.0:
            if np.linalg.norm(uv - prev_uv) / palm_px / dt > c.max_image_speed:
                self.counts['jumps'] += 1
                return self._reacquire('jump_image')
        if pos is not None and prev_pos is not None:
            if np.linalg.norm(pos - prev_pos) / dt > c.max_speed_mps:
                self.counts['jumps'] += 1
                return self._reacquire('jump_3d')
        return TrackerUpdate(STATE_TRACKING, 'tracking')

    def _reacquire(self, reason: str) -> TrackerUpdate:
        self.counts['reacquisitions'] += 1
        return TrackerUpdate(STATE_REACQUIRED, reason)
