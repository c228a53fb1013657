"""Per-frame confidence of one camera's detection from the operator's hand shape (pure numpy).

The operator's hand does not change shape: its bone lengths over the palm
length (``anyteleop_core.hand.shape_descriptor``) are constant. A frame
whose descriptor is far from the operator's *reference* descriptor (a robust
mean over the calibration frames) is a bad detection, and a bad shape tends
to come with a bad pose. So

    confidence = detection_score * exp(-0.5 * (shape_error / scale)^2)

with ``shape_error`` the RMS difference between the frame's descriptor and
the reference, and ``scale`` = max(``min_scale``, ``k`` * the median shape
error of the calibration frames): the scale adapts to the detector's normal
noise, so an ordinary frame scores near its detection score and a distorted
one near zero.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_fusion.observation import NUM_DESCRIPTOR


def shape_error(descriptor: np.ndarray, reference: np.ndarray) -> float:
    """RMS difference of two shape descriptors (unitless: fractions of the palm length)."""
    d = np.asarray(descriptor, dtype=float) - reference
    return float(np.sqrt(np.mean(d * d)))


@dataclass
class ShapeReference:
    """The operator's reference descriptor and the scale of normal shape errors."""
    descriptor: np.ndarray        # (20,)
    scale: float                  # shape error that lowers the confidence by exp(-0.5)

    def __post_init__(self) -> None:
        self.descriptor = np.asarray(self.descriptor, dtype=float).reshape(NUM_DESCRIPTOR)
        if not np.all(np.isfinite(self.descriptor)) or not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError('shape reference must be finite with a positive scale')

    def error(self, descriptor: np.ndarray) -> float:
        return shape_error(descriptor, self.descriptor)

    def confidence(self, descriptor: np.ndarray, detection_score: float) -> float:
        e = self.error(descriptor) / self.scale
        return float(np.clip(detection_score, 0.0, 1.0) * np.exp(-0.5 * e * e))


class ShapeReferenceBuilder:
    """Collects descriptors of the calibration frames; builds the reference from them."""

    def __init__(self, min_scale: float = 0.03, k: float = 3.0) -> None:
        self.min_scale = min_scale
        self.k = k
        self._samples: list[np.ndarray] = []

    def add(self, descriptor: np.ndarray) -> None:
        d = np.asarray(descriptor, dtype=float)
        if d.shape == (NUM_DESCRIPTOR,) and np.all(np.isfinite(d)):
            self._samples.append(d)

    def __len__(self) -> int:
        return len(self._samples)

    def build(self) -> ShapeReference | None:
        """Element-wise median (robust mean) of the samples; None without samples."""
        if not self._samples:
            return None
        S = np.array(self._samples)
        ref = np.median(S, axis=0)
        errors = np.sqrt(np.mean((S - ref) ** 2, axis=1))
        return ShapeReference(descriptor=ref, scale=max(self.min_scale, self.k * float(np.median(errors))))


def detection_confidence(descriptor: np.ndarray | None, detection_score: float,
                         reference: ShapeReference | None) -> float:
    """Confidence of one detection; the detection score alone until a reference exists."""
    if reference is None or descriptor is None:
        return float(np.clip(detection_score, 0.0, 1.0))
    return reference.confidence(descriptor, detection_score)
