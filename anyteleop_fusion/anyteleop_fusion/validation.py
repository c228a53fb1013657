"""The fusion's input gate: which detections are rejected, and why (pure, no rclpy).

Each check names the reason it returns; the node counts and logs it
(``DiagnosticsReporter.reject``) and drops the detection. Reasons:

* ``unknown_camera``: a camera not in the configured list, or a message whose
  ``camera_id`` names another camera than the topic it came on;
* ``out_of_order``: a capture stamp not newer than the last accepted one of
  that camera (duplicates included);
* ``stamp_in_past`` / ``stamp_in_future``: a capture stamp further than
  ``max_age_s`` behind / ``max_future_s`` ahead of the fusion's clock;
* ``bad_state``: a state that is not LOST, TRACKING or REACQUIRED;
* ``bad_handedness``: a tracked hand that is neither "right" nor "left";
* ``non_finite``: NaN/inf in the keypoints (wrist frame, or camera frame when
  given), the wrist pose or the shape descriptor of a tracked hand;
* ``bad_pose``: a wrist orientation that is not a unit quaternion (|q| off by
  more than 1 %) or an unknown pose source;
* ``bad_descriptor``: a shape descriptor that is not 20 values (or none could
  be computed).

A LOST detection only needs a valid camera, state and stamp (its other fields
are not valid by definition).

Before the gate, :class:`HandFilter` keeps only the detections of one hand
(bimanual: one fusion per hand, both fed by a detector with ``hands: both``,
which publishes one detection per hand per frame with the frame's stamp). The
other hand's detections are not errors: they are ignored and counted.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np

from anyteleop_core.timing import FUTURE_TOLERANCE_S, StampOrder

from anyteleop_fusion.observation import NUM_DESCRIPTOR, POSE_SOURCE_NONE, POSE_SOURCES, STATES, Observation

REASONS = ('unknown_camera', 'out_of_order', 'stamp_in_past', 'stamp_in_future', 'bad_state',
           'bad_handedness', 'non_finite', 'bad_pose', 'bad_descriptor')


HANDEDNESS_FILTERS = ('', 'right', 'left')


class HandFilter:
    """Which hand's detections a fusion takes: ``''`` every detection (one hand per camera), or only
    ``'right'`` / ``'left'`` ones (LOST included: the detector names the hand it lost)."""

    def __init__(self, handedness: str = '') -> None:
        if handedness not in HANDEDNESS_FILTERS:
            raise ValueError(f"handedness must be '', 'right' or 'left', got {handedness!r}")
        self.handedness = handedness
        self.ignored = 0            # detections of another hand (or of no named hand) so far

    def wants(self, obs: Observation) -> bool:
        """True when ``obs`` is this fusion's hand; else it is counted in :attr:`ignored`."""
        if not self.handedness or obs.handedness == self.handedness:
            return True
        self.ignored += 1
        return False


class InputGate:
    """Accepts or rejects detections, one camera's stamps strictly increasing."""

    def __init__(self, cameras: Iterable[str], max_age_s: float = 1.0,
                 max_future_s: float = FUTURE_TOLERANCE_S) -> None:
        self.cameras = tuple(cameras)
        self.max_age_ns = int(max_age_s * 1e9)
        self.max_future_s = float(max_future_s)
        # the future and order checks are the ones every node uses (anyteleop_core.timing),
        # strict: a duplicate stamp is out of order
        self._order: dict[str, StampOrder] = {}

    def check(self, obs: Observation, now_ns: int) -> str | None:
        """The rejection reason, or None when accepted (then the stamp is remembered)."""
        reason = self._reason(obs, now_ns)
        if reason is None:
            self._stream(obs.camera).accept(obs.stamp_ns * 1e-9)
        return reason

    def _stream(self, camera: str) -> StampOrder:
        if camera not in self._order:
            self._order[camera] = StampOrder(self.max_future_s, strict=True)
        return self._order[camera]

    def forget(self, camera: str) -> None:
        """Accept any newer stamp again (e.g. after the camera timed out and restarted)."""
        self._order.pop(camera, None)

    def _reason(self, obs: Observation, now_ns: int) -> str | None:
        if obs.camera not in self.cameras or (obs.camera_id and obs.camera_id != obs.camera):
            return 'unknown_camera'
        if obs.stamp_ns < now_ns - self.max_age_ns:
            return 'stamp_in_past'
        order = self._stream(obs.camera).reason(obs.stamp_ns * 1e-9, now_ns * 1e-9)
        if order is not None:
            return order[0]
        if obs.state not in STATES:
            return 'bad_state'
        if not obs.has_hand:
            return None
        if obs.handedness not in ('right', 'left'):
            return 'bad_handedness'
        q = obs.quat_xyzw
        arrays = [obs.keypoints_wrist, obs.p] + ([q] if q is not None else []) + (
            [obs.keypoints_camera] if obs.keypoints_camera is not None else [])
        if any(a is None or not np.all(np.isfinite(a)) for a in arrays):
            return 'non_finite'
        if obs.descriptor is not None and obs.descriptor.size and not np.all(np.isfinite(obs.descriptor)):
            return 'non_finite'
        if obs.pose_source not in POSE_SOURCES:
            return 'bad_pose'
        if obs.pose_source != POSE_SOURCE_NONE:
            if q is not None and abs(float(np.linalg.norm(q)) - 1.0) > 0.01:
                return 'bad_pose'
            if obs.R is None:
                return 'bad_pose'
        if obs.descriptor is None or obs.descriptor.shape != (NUM_DESCRIPTOR,):
            return 'bad_descriptor'
        return None
