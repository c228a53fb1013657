"""ROS 2 node: operator hand -> robot hand joint targets and wrist target (thin; logic in the modules).

    retargeting_node --ros-args -r __ns:=/robot0 -r operator_hand:=/operator0/operator_hand \
        -p robot:=ur5_allegro

Subscribes ``operator_hand`` (anyteleop_msgs/OperatorHand), publishes ``hand_target``
(sensor_msgs/JointState, every joint of the hand URDF incl. mimic joints, the input's stamp) and
``wrist_target`` (geometry_msgs/PoseStamped, the hand root link's target in ``<robot>/<base_link>``),
one each per accepted input. Nothing is published while the hand is lost or an input is rejected (the
robot holds its last target); rejections are counted on /diagnostics.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from anyteleop_ros.node_common import (AnyteleopNode, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           matrix_to_pose, pose_to_matrix, run_node, stamp_to_sec)
from anyteleop_core.stats import RollingStats
from anyteleop_msgs.msg import OperatorHand
from anyteleop_retargeting.config import load_config, resolve_hand
from anyteleop_retargeting.retargeter import Retargeter
from anyteleop_retargeting.wrist_mapping import WristMapper, WristMappingConfig, config_kwargs, parameter_defaults


class RetargetingNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('retargeting_node')
        p = self.declare_parameter
        robot = p('robot', '').value
        hand = p('hand', '').value
        config = p('config', '').value
        urdf_dir = p('urdf_dir', '').value
        base_frame = p('base_frame', '').value
        wrist = {name: p(name, default).value for name, default in parameter_defaults().items()}
        diag_period = float(p('diagnostics_period', 1.0).value)

        target = resolve_hand(robot, hand, config)
        spec, base_link, config = target.spec, target.base_link, str(target.config_path)
        self.retargeter = Retargeter(load_config(config, urdf_dir or None))
        if self.retargeter.config.urdf.resolve() != Path(spec.urdf).resolve():
            self.get_logger().warning(f'retargeting config {config} uses {self.retargeter.config.urdf}, '
                                      f'the robot hand is {spec.urdf}')
        self.joint_names = self.retargeter.joint_names
        ns = self.get_namespace().strip('/')
        if not base_frame:
            link = base_link or spec.root_link
            base_frame = f'{ns}/{link}' if ns else link
        self.base_frame = base_frame
        self.mapper = WristMapper(WristMappingConfig(wrist_to_root=self.retargeter.config.wrist_to_root,
                                                     **config_kwargs(wrist)))

        self.pub_hand = self.create_publisher(JointState, 'hand_target', QOS_STREAM)
        self.pub_wrist = self.create_publisher(PoseStamped, 'wrist_target', QOS_STREAM)
        self.diag = DiagnosticsReporter(self, 'retargeting', period_s=diag_period)
        self.solve_ms = RollingStats()
        self.residual = RollingStats()
        self.iterations = RollingStats()
        self.diag.set('hand', spec.name)
        self.diag.set('config', str(config))
        self.tracking = False
        self.last_error_m = float('nan')
        self.create_timer(diag_period, self._update_diagnostics)
        self.create_subscription(OperatorHand, 'operator_hand', self.on_hand, QOS_STREAM)
        self.get_logger().info(f'retargeting {spec.name} ({len(self.joint_names)} joints, '
                               f'{self.retargeter.config.type}) from {config}; wrist targets in {base_frame} '
                               f'({wrist["wrist_mode"]} mode)')

    def on_hand(self, msg: OperatorHand) -> None:
        t0 = time.perf_counter()
        if msg.state == OperatorHand.STATE_LOST:
            self.tracking = False
            return
        handedness = (msg.handedness or 'right').lower()
        if handedness not in ('right', 'left'):
            self.diag.reject('bad_handedness', f'handedness {msg.handedness!r}')
            return
        reason = self.retargeter.check(msg.keypoints_wrist)
        if reason is not None:
            self.diag.reject(reason, 'operator hand keypoints')
            return
        try:
            T_op = pose_to_matrix(msg.wrist_pose)
        except (ValueError, ZeroDivisionError, FloatingPointError):
            T_op = None
        q = msg.wrist_pose.orientation
        qn = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if T_op is None or not np.all(np.isfinite(T_op)) or not 0.5 < qn < 1.5:
            self.diag.reject('bad_wrist_pose', 'wrist pose not finite or quaternion not unit')
            return
        try:
            out = self.retargeter.retarget(np.asarray(msg.keypoints_wrist, dtype=float), handedness)
        except ValueError as e:
            self.diag.reject(str(e) if str(e) in ('solver_failed',) else 'invalid_input', str(e))
            return
        except Exception as e:  # noqa: BLE001 - one bad frame must not stop the node
            self.diag.reject('solver_failed', f'{type(e).__name__}: {e}')
            return
        reanchor = msg.state == OperatorHand.STATE_REACQUIRED or not self.tracking
        T_base = self.mapper.map(T_op, reanchor=reanchor, stamp=stamp_to_sec(msg.header.stamp))
        if not (np.all(np.isfinite(out.q)) and np.all(np.isfinite(T_base))):
            self.diag.reject('solver_failed', 'non-finite output')
            return
        self.tracking = True
        js = JointState()
        js.header.stamp = msg.header.stamp
        js.name = self.joint_names
        js.position = [float(v) for v in out.q]
        ps = PoseStamped()
        ps.header.stamp = msg.header.stamp
        ps.header.frame_id = self.base_frame
        matrix_to_pose(T_base, ps.pose)
        self.pub_hand.publish(js)
        self.pub_wrist.publish(ps)
        self.solve_ms.add(out.solve_ms)
        self.residual.add(out.error_m)
        self.iterations.add(float(out.iterations))
        self.last_error_m = float(out.error_m)
        self.diag.tick((time.perf_counter() - t0) * 1e3, msg.header.stamp)

    def _update_diagnostics(self) -> None:
        """Solver statistics for /diagnostics, once per diagnostics period (not per frame: the
        percentiles over the rolling windows cost more than the rest of the frame's bookkeeping)."""
        s, r, it = self.solve_ms.summary(), self.residual.summary(), self.iterations.summary()
        if s['n']:
            self.diag.set('solve_ms_median', s['median'])
            self.diag.set('solve_ms_p99', s['p99'])
            self.diag.set('residual_m_mean', r['mean'])
            self.diag.set('residual_m_last', self.last_error_m)
            self.diag.set('iterations_median', it['median'])
        self.diag.set('reanchors', self.mapper.anchors)
        self.diag.set('anchors_kept', self.mapper.anchors_kept)


def main(args=None) -> int:
    return run_node(RetargetingNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())
