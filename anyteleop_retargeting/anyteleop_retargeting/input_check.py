"""Plausibility checks of operator hand keypoints before retargeting (pure numpy)."""
from __future__ import annotations

import numpy as np

from anyteleop_core.hand import MIDDLE_MCP, NUM_KEYPOINTS, WRIST


class KeypointValidator:
    """Returns the reason a frame must be rejected, or ``None`` for a usable hand.

    Reasons (the ``rejected.<reason>`` diagnostics keys): ``wrong_shape``,
    ``non_finite`` (NaN/inf), ``degenerate`` (palm shorter than
    ``min_palm_length_m``, e.g. all points equal), ``implausible_size`` (palm
    longer than ``max_palm_length_m`` or a keypoint farther than
    ``max_extent_m`` from the wrist: not a human hand).
    """

    def __init__(self, min_palm_length_m: float = 0.03, max_palm_length_m: float = 0.25,
                 max_extent_m: float = 0.45) -> None:
        if not 0 < min_palm_length_m < max_palm_length_m:
            raise ValueError('need 0 < min_palm_length_m < max_palm_length_m')
        self.min_palm, self.max_palm, self.max_extent = min_palm_length_m, max_palm_length_m, max_extent_m

    def check(self, keypoints) -> str | None:
        kp = np.asarray(keypoints, dtype=float)
        if kp.size != NUM_KEYPOINTS * 3:
            return 'wrong_shape'
        kp = kp.reshape(NUM_KEYPOINTS, 3)
        if not np.all(np.isfinite(kp)):
            return 'non_finite'
        palm = float(np.linalg.norm(kp[MIDDLE_MCP] - kp[WRIST]))
        if palm < self.min_palm:
            return 'degenerate'
        if palm > self.max_palm or float(np.max(np.linalg.norm(kp - kp[WRIST], axis=1))) > self.max_extent:
            return 'implausible_size'
        return None
