"""The fused wrist pose, moved by the selected camera's relative motion (pure numpy).

The fusion does not average absolute poses (an RGB-only camera's absolute
depth is off by centimetres, and two cameras' absolute poses differ by the
calibration error): it *accumulates relative motion*. Between two
consecutive frames of camera ``c`` (poses ``R1, p1 -> R2, p2`` in its optical
frame), the wrist moved, in the operator frame (``E`` = camera ``c``'s
calibrated rotation),

    dR = (E R2) (E R1)^T,     dp = E (p2 - p1)

and the fused pose becomes ``R <- dR R``, ``p <- p + dp``. Within one camera
the increments telescope (the fused pose follows that camera exactly, noise
does not accumulate); at a camera switch the pose is continuous by
construction. While cameras whose absolute pose is trusted see the hand
(the reference camera, whose frame defines the operator frame, and cameras
calibrated from depth-measured keypoints, whose rotation and translation are
both measured), two slow pulls remove the drift of the increments: the
orientation towards their confidence-weighted mean absolute orientation (a
fraction ``orientation_gain`` of the difference per frame) and the position
towards their mean absolute position (``position_gain``); the mean of several
cameras also averages their independent errors. Not towards an RGB-only
camera calibrated from wrist orientations: its translation is off by
centimetres and its rotation may carry the view-dependent wrist-orientation
error.

A per-frame pull of g moves at most g times the offset per frame: with the
fusion's default 0.15 a 2 cm offset moves 3 mm per frame, never a jump.
"""
from __future__ import annotations

import numpy as np

from anyteleop_core.transforms import project_to_so3, so3_exp, so3_log


class MotionAccumulator:
    def __init__(self, orientation_gain: float = 0.02, position_gain: float = 0.02) -> None:
        for name, g in (('orientation_gain', orientation_gain), ('position_gain', position_gain)):
            if not 0.0 <= g <= 1.0:
                raise ValueError(f'{name} must be in [0, 1], got {g}')
        self.orientation_gain = orientation_gain
        self.position_gain = position_gain
        self.R = np.eye(3)
        self.p = np.zeros(3)
        self.anchored = False
        self._steps = 0

    def anchor(self, R: np.ndarray, p: np.ndarray) -> None:
        """Jump to an absolute pose (first frame, or reacquired after a loss)."""
        self.R = np.array(R, dtype=float)
        self.p = np.array(p, dtype=float)
        self.anchored = True

    def apply_delta(self, E: np.ndarray, R1: np.ndarray, p1: np.ndarray, R2: np.ndarray, p2: np.ndarray) -> None:
        """Add camera motion (R1, p1) -> (R2, p2), camera frame, rotated into the operator frame by E."""
        A1 = E @ R1
        A2 = E @ R2
        self.R = A2 @ A1.T @ self.R
        self.p = self.p + E @ (np.asarray(p2) - np.asarray(p1))
        self._steps += 1
        if self._steps % 100 == 0:      # keep R orthonormal against round-off
            self.R = project_to_so3(self.R)

    def pull_orientation(self, R_abs: np.ndarray) -> None:
        g = self.orientation_gain
        if g > 0:
            self.R = so3_exp(g * so3_log(R_abs @ self.R.T)) @ self.R

    def pull_position(self, p_abs: np.ndarray) -> None:
        g = self.position_gain
        if g > 0:
            self.p = self.p + g * (np.asarray(p_abs) - self.p)
