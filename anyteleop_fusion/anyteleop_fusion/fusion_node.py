"""``anyteleop_fusion fusion_node``: one operator's cameras -> the fused operator hand.

Thin ROS layer over the pure modules: parameters -> :class:`FusionConfig`,
``HandDetection`` -> :class:`Observation` (rejections counted in
``/diagnostics``), capture-time pairing, :class:`Fuser`, ``OperatorHand`` out.

In the operator namespace (``/<operator>``):

* sub ``<camera>/hand_detection`` (``anyteleop_msgs/HandDetection``,
  ``QOS_STREAM``) for each camera of parameter ``cameras`` (reference first);
* with ``handedness`` ``right`` / ``left``, only that hand's detections are
  fused (bimanual: two fusion nodes per operator, outputs remapped apart);
* pub ``operator_hand`` (``anyteleop_msgs/OperatorHand``, ``QOS_STREAM``),
  frame ``<operator>/operator`` = the reference camera's optical frame, one
  message per fusion frame (also when lost);
* srv ``fusion/recalibrate`` (``std_srvs/Trigger``): forget the calibration
  and self-calibrate again from the next frames.

Run by hand::

    .venv/bin/python -m anyteleop_core.run_entry anyteleop_fusion.fusion_node:main fusion_node \\
        --ros-args -r __ns:=/operator0 -p "cameras:=[cam0, cam1]" \\
        --params-file config/nodes/fusion_node.yaml
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from std_srvs.srv import Trigger

from anyteleop_core.interfaces import CALIBRATION_NAMES
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.timing import FUTURE_TOLERANCE_S
from anyteleop_ros.node_common import (AnyteleopNode, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           matrix_to_pose, ns_to_time, run_node, stamp_to_ns)
from anyteleop_fusion.calibration import load_calibration, save_calibration
from anyteleop_fusion.fusion import FusedHand, FusionConfig, Fuser
from anyteleop_fusion.observation import CALIBRATION_IN_PROGRESS, observation_from_msg
from anyteleop_fusion.pairing import TimePairer
from anyteleop_fusion.validation import HANDEDNESS_FILTERS, HandFilter, InputGate
from anyteleop_msgs.msg import HandDetection, OperatorHand

_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')

# FusionConfig fields are forwarded by name.
PARAMETERS = ParameterTable('fusion_node', [
    Param('cameras', ['cam0'], 'camera ids of this operator, the reference camera (operator frame) first; '
          'topics `<camera>/hand_detection`'),
    Param('operator_id', '', 'operator id in the output, frame `<operator_id>/operator` ("" = the node namespace '
          'without "/")'),
    Param('handedness', '', 'the hand this fusion follows: "" = every detection (one hand per camera); `right` / '
          '`left` = only that hand\'s detections, the other hand\'s are ignored and counted (`other_hand_ignored`; '
          'bimanual: one fusion per hand behind a detector with `hands: both`)', choices=HANDEDNESS_FILTERS),
    Param('pairing_tolerance_s', 0.02, 'max capture-time difference of detections fused together', minimum=0.0),
    Param('max_wait_s', 0.1, 'max wait for a missing camera after the first detection of a frame arrived',
          minimum=0.0),
    Param('camera_timeout_s', 1.0, 'a camera silent for this long is dropped from pairing and selection',
          positive=True),
    Param('max_stamp_age_s', 1.0, 'detections captured longer ago than this are rejected (`stamp_in_past`)',
          positive=True),
    Param('max_stamp_future_s', FUTURE_TOLERANCE_S, 'detections stamped further ahead than this are rejected '
          '(`stamp_in_future`; the shared tolerance of anyteleop_core.timing)', minimum=0.0),
    Param('calibration_file', '', 'YAML file of the self-calibration ("" = none); written when a calibration '
          'finishes if `save_calibration`'),
    Param('load_calibration', False, 'start from `calibration_file` if it exists instead of calibrating'),
    Param('save_calibration', True, 'write `calibration_file` when a calibration finishes'),
    Param('poll_period_s', 0.02, 'period of the check for frames whose missing cameras waited long enough',
          positive=True),
    Param('calibration_frames', 50, 'simultaneous frames per camera for the self-calibration', minimum=1),
    Param('calibration_min_inlier_fraction', 0.5, 'fraction of inlier frames a calibration needs (else it '
          'keeps collecting)', minimum=0.0, maximum=1.0),
    Param('calibration_outlier_floor_deg', 3.0, 'outlier cut `max(floor, k * median residual)`: the floor',
          minimum=0.0),
    Param('calibration_outlier_k', 2.5, 'outlier cut `max(floor, k * median residual)`: k', positive=True),
    Param('shape_min_scale', 0.03, 'smallest shape-error scale of the confidence (fraction of the palm length)',
          positive=True),
    Param('shape_scale_k', 3.0, 'shape-error scale = k times the median shape error of the calibration frames',
          positive=True),
    Param('switch_margin', 0.2, 'confidence margin another camera needs for `switch_hold_frames` frames to take '
          'over', minimum=0.0),
    Param('switch_hold_frames', 5, 'frames the margin must hold before switching', minimum=0),
    Param('switch_immediate_margin', 0.4, 'confidence margin that switches at once', minimum=0.0),
    Param('min_confidence', 0.0, 'cameras below this confidence are not selected', minimum=0.0, maximum=1.0),
    Param('orientation_gain', 0.15, 'per-frame pull of the fused orientation towards the mean absolute one of '
          'the trusted cameras that see the hand (reference, keypoint-calibrated; 0 = pure relative motion)',
          minimum=0.0, maximum=1.0),
    Param('position_gain', 0.15, 'per-frame pull of the fused position towards the mean absolute one of the '
          'trusted cameras that see the hand (0 = pure relative motion)', minimum=0.0, maximum=1.0),
    Param('pull_gate_deg', 15.0, 'a trusted camera other than the selected one pulls only while its absolute '
          'orientation is within this of the selected camera\'s', positive=True),
    Param('pull_gate_m', 0.01, '... and its position step since the previous frame is within this of the fused '
          'increment (m)', positive=True),
])
_CONFIG_FIELDS = set(FusionConfig.__dataclass_fields__)


def fused_to_msg(f: FusedHand, frame_id: str, operator_id: str) -> OperatorHand:
    """:class:`FusedHand` -> ``anyteleop_msgs/OperatorHand``."""
    m = OperatorHand()
    m.header.stamp = ns_to_time(f.stamp_ns)
    m.header.frame_id = frame_id
    m.operator_id = operator_id
    m.handedness = f.handedness
    m.state = f.state
    m.keypoints_wrist = np.asarray(f.keypoints_wrist, dtype=float).reshape(63)
    T = np.eye(4)
    T[:3, :3] = f.R
    T[:3, 3] = f.p
    matrix_to_pose(T, m.wrist_pose)
    m.wrist_pose_source = f.pose_source
    m.camera_id = f.camera
    m.confidence = float(f.confidence)
    m.calibration_state = f.calibration_state
    m.calibration_progress = float(f.calibration_progress)
    m.calibration_residual_deg = float(f.calibration_residual_deg)
    return m


class FusionNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('fusion_node')
        p = self.declare_table(PARAMETERS)
        self.cameras = [str(c) for c in p['cameras']]
        bad = [c for c in self.cameras if not _NAME.match(c)]
        if not self.cameras or bad or len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f'parameter cameras must be unique topic-name-safe ids, got {self.cameras}')
        self.operator_id = p['operator_id'] or self.get_namespace().strip('/').replace('/', '_') or 'operator'
        self.frame_id = f'{self.operator_id}/operator'
        config = FusionConfig(**{k: type(getattr(FusionConfig, k))(v) for k, v in p.items() if k in _CONFIG_FIELDS})
        self.calibration_file = Path(p['calibration_file']).expanduser() if p['calibration_file'] else None
        self.save = bool(p['save_calibration'])
        loaded = None
        if p['load_calibration'] and len(self.cameras) > 1:
            if self.calibration_file is None:
                raise ValueError('parameter load_calibration is true but calibration_file is empty')
            if self.calibration_file.exists():
                loaded = load_calibration(self.calibration_file)
                self.get_logger().info(f'loaded calibration from {self.calibration_file}')
            else:
                self.get_logger().warning(f'calibration file {self.calibration_file} does not exist yet: '
                                          'self-calibrating')
        try:
            self.fuser = Fuser(self.cameras, config, calibration=loaded)
        except ValueError as e:
            if loaded is None:
                raise
            raise ValueError(f'{self.calibration_file}: {e} (delete the file or set load_calibration false)') from None
        self.hand_filter = HandFilter(str(p['handedness']))
        self.gate = InputGate(self.cameras, max_age_s=p['max_stamp_age_s'], max_future_s=p['max_stamp_future_s'])
        self.pairer = TimePairer(self.cameras, tolerance_s=p['pairing_tolerance_s'], max_wait_s=p['max_wait_s'],
                                 timeout_s=p['camera_timeout_s'])
        self._active: dict[str, bool] = {c: False for c in self.cameras}
        self.diag = DiagnosticsReporter(self, 'fusion')
        self.pub = self.create_publisher(OperatorHand, 'operator_hand', QOS_STREAM)
        for cam in self.cameras:
            self.create_subscription(HandDetection, f'{cam}/hand_detection',
                                     lambda msg, cam=cam: self._on_detection(msg, cam), QOS_STREAM)
        self.create_service(Trigger, 'fusion/recalibrate', self._on_recalibrate)
        self.create_timer(p['poll_period_s'], self._on_timer)
        self.create_timer(1.0, self._update_diagnostics)
        mode = 'pass-through (one camera)' if self.fuser.passthrough else (
            f'{len(self.cameras)} cameras, reference {self.cameras[0]}, calibration '
            f'{CALIBRATION_NAMES[self.fuser.calibration.state]}')
        hand = f', {self.hand_filter.handedness} hand only' if self.hand_filter.handedness else ''
        self.get_logger().info(f'fusing {self.cameras} into operator_hand ({self.frame_id}): {mode}{hand}')

    # ------------------------------------------------------------------ input
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_detection(self, msg: HandDetection, camera: str) -> None:
        t0 = time.perf_counter()
        now = self._now_ns()
        try:
            obs = observation_from_msg(msg, camera, stamp_to_ns(msg.header.stamp))
        except (ValueError, TypeError) as e:
            self.diag.reject('malformed', f'{camera}: {e}')
            return
        if not self.hand_filter.wants(obs):
            return
        reason = self.gate.check(obs, now)
        if reason is None:
            reason = self.pairer.push(camera, obs.stamp_ns, obs, now)
        if reason is not None:
            self.diag.reject(reason, f'camera {camera} (camera_id {obs.camera_id!r}), stamp {obs.stamp_ns * 1e-9:.3f}, '
                                     f'now {now * 1e-9:.3f}')
            return
        self._process(now, t0)

    def _on_timer(self) -> None:
        now = self._now_ns()
        for c in self.cameras:
            active = self.pairer.is_active(c, now)
            if self._active[c] and not active:
                self.get_logger().warning(f'camera {c}: no detection for {self.pairer.timeout_ns * 1e-9:.2f} s, '
                                          'dropped from selection until it returns')
            elif active and not self._active[c]:
                self.get_logger().info(f'camera {c}: detections arriving')
            self._active[c] = active
        if self.pairer.pending():
            self._process(now, time.perf_counter())

    def _process(self, now: int, t0: float) -> None:
        for group in self.pairer.pop(now):
            try:
                fused = self.fuser.step(group.items, group.anchor_ns)
            except (ValueError, np.linalg.LinAlgError) as e:     # never die on one frame
                self.diag.reject('fusion_error', f'{type(e).__name__}: {e}')
                continue
            if self.fuser.newly_calibrated:
                self._on_calibrated(self.fuser.newly_calibrated)
            if not (np.all(np.isfinite(fused.R)) and np.all(np.isfinite(fused.p))
                    and np.all(np.isfinite(fused.keypoints_wrist))):
                self.diag.reject('non_finite_output', 'fused pose is not finite; not published')
                continue
            self.pub.publish(fused_to_msg(fused, self.frame_id, self.operator_id))
            self.diag.tick((time.perf_counter() - t0) * 1e3, ns_to_time(fused.stamp_ns))
            t0 = time.perf_counter()

    # ------------------------------------------------------------------ calibration
    def _on_calibrated(self, cameras: list[str]) -> None:
        cal = self.fuser.calibration
        for c in cameras:
            e = cal.extrinsics[c]
            self.get_logger().info(f'camera {c} calibrated: residual {e.residual_deg:.2f} deg, '
                                   f'{e.inliers}/{e.frames} inlier frames')
        if cal.done and self.calibration_file is not None and self.save:
            try:
                save_calibration(self.calibration_file, cal.result(), operator=self.operator_id)
                self.get_logger().info(f'calibration saved to {self.calibration_file}')
            except OSError as e:
                self.get_logger().error(f'could not save the calibration to {self.calibration_file}: {e}')

    def _on_recalibrate(self, request, response):
        if self.fuser.passthrough:
            response.success = False
            response.message = 'one camera: no calibration needed'
            return response
        self.fuser.recalibrate()
        response.success = True
        response.message = (f'recalibrating: {self.fuser.config.calibration_frames} frames with the hand seen by '
                            f'{self.cameras[0]} together with each of {self.cameras[1:]}')
        self.get_logger().info(response.message)
        return response

    def _update_diagnostics(self) -> None:
        d = self.diag
        cal = self.fuser.calibration
        now = self._now_ns()
        active = [c for c in self.cameras if self.pairer.is_active(c, now)]
        d.set('cameras', ','.join(self.cameras))
        d.set('cameras_active', ','.join(active))
        d.set('calibration_state', CALIBRATION_NAMES[cal.state])
        d.set('calibration_progress', float(cal.progress))
        d.set('calibration_residual_deg', float(cal.residual_deg))
        for c in self.cameras[1:]:
            if c in cal.extrinsics:
                d.set(f'calibration.{c}.residual_deg', float(cal.extrinsics[c].residual_deg))
                d.set(f'calibration.{c}.inliers', int(cal.extrinsics[c].inliers))
        for c, n in self.fuser.selected_count.items():
            d.set(f'selected.{c}', int(n))
        d.set('switches', int(self.fuser.selector.switches))
        d.set('frames', int(self.fuser.frames))
        if self.hand_filter.handedness:
            d.set('handedness', self.hand_filter.handedness)
            d.set('other_hand_ignored', int(self.hand_filter.ignored))
        if len(active) < len(self.cameras):
            d.set_level(DiagnosticStatus.WARN, f'cameras not publishing: {sorted(set(self.cameras) - set(active))}')
        elif cal.state == CALIBRATION_IN_PROGRESS:
            d.set_level(DiagnosticStatus.WARN, f'calibrating ({cal.progress:.0%})')
        else:
            d.set_level(DiagnosticStatus.OK, 'ok')


def main(args=None) -> int:
    return run_node(FusionNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())
