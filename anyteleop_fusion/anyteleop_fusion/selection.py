"""Which camera drives the fused hand this frame: best confidence, with hysteresis (pure).

The current camera is kept while it is usable, unless another camera beats
its confidence by more than ``margin`` for ``hold_frames`` frames in a row
(a noisy confidence does not flip the choice every frame), or by more than
``immediate_margin`` in one frame (the current camera's detection just went
bad: its motion must not be used even once). When the current camera becomes
unusable (lost, no pose, timed out, not calibrated) the best usable camera
takes over at once.
"""
from __future__ import annotations

from typing import Mapping


class CameraSelector:
    def __init__(self, margin: float = 0.1, hold_frames: int = 3, immediate_margin: float = 0.3,
                 min_confidence: float = 0.0, priority: tuple[str, ...] = ()) -> None:
        if margin < 0 or hold_frames < 1 or immediate_margin < margin:
            raise ValueError('need margin >= 0, hold_frames >= 1 and immediate_margin >= margin')
        self.margin = margin
        self.immediate_margin = immediate_margin
        self.hold_frames = hold_frames
        self.min_confidence = min_confidence
        self._rank = {c: i for i, c in enumerate(priority)}    # ties: the earlier camera
        self.current: str | None = None
        self._challenger: str | None = None
        self._streak = 0
        self.switches = 0

    def reset(self) -> None:
        self.current = None
        self._challenger = None
        self._streak = 0

    def _best(self, conf: Mapping[str, float]) -> str:
        return max(conf, key=lambda c: (conf[c], -self._rank.get(c, len(self._rank))))

    def select(self, confidences: Mapping[str, float]) -> str | None:
        """``confidences`` of the usable cameras this frame -> the selected camera (None: none usable)."""
        usable = {c: v for c, v in confidences.items() if v >= self.min_confidence}
        if not usable:
            self.reset()
            return None
        best = self._best(usable)
        if self.current not in usable:
            if self.current is not None:
                self.switches += 1
            self.current, self._challenger, self._streak = best, None, 0
            return best
        if best != self.current and usable[best] > usable[self.current] + self.margin:
            self._streak = self._streak + 1 if best == self._challenger else 1
            self._challenger = best
            if self._streak >= self.hold_frames or usable[best] > usable[self.current] + self.immediate_margin:
                self.current, self._challenger, self._streak = best, None, 0
                self.switches += 1
        else:
            self._challenger, self._streak = None, 0
        return self.current
