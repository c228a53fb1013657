"""ROS 2 node: operator hand -> robot hand joint targets and wrist target (thin; logic in the modules).

    retargeting_node --ros-args -r __ns:=/robot0 -r operator_hand:=/operator0/operator_hand \
        -p robot:=ur5_allegro

Subscribes ``operator_hand`` (anyteleop_msgs/OperatorHand), publishes ``hand_target``
(sensor_msgs/JointState, every joint of the hand URDF incl. mimic joints, the input's stamp) and
``wrist_target`` (geometry_msgs/PoseStamped, the hand root link's target in ``<robot>/<base_link>``),
one each per accepted input. Nothing is published while the hand is lost or an input is rejected (the
robot holds its last target); rejections are counted on /diagnostics. The logic is
:class:`~anyteleop_retargeting.pipeline.HandPipeline`, the one ``anyteleop replay`` runs offline.
"""
from __future__ import annotations

import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from anyteleop_ros.node_common import (AnyteleopNode, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           matrix_to_pose, run_node)
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.stats import RollingStats
from anyteleop_msgs.msg import OperatorHand
from anyteleop_retargeting.pipeline import LOST, HandInput, HandPipeline, Rejection
from anyteleop_retargeting.wrist_mapping import DESCRIPTIONS, parameter_defaults

PARAMETERS = ParameterTable('retargeting_node', [
    Param('robot', '', 'a robot config (config/robots/<name>.yaml): its hand is retargeted (its optional section '
          '`retargeting: {config: <path>}`), its `motion.workspace` boxes the wrist target; exactly one of `robot` '
          'and `hand`'),
    Param('hand', '', 'a hand of robots/registry.yaml (no workspace box); exactly one of `robot` and `hand`'),
    Param('config', '', "retargeting YAML (either format); \"\" = the hand's registry `retargeting:` entry"),
    Param('urdf_dir', '', 'dex-retargeting configs: the folder their relative `urdf_path` starts from ("" = the '
          "config's folder)"),
    Param('base_frame', '', 'frame of the wrist targets; "" = `<namespace>/<arm base_link>` (robot) or '
          '`<namespace>/<hand root>` (hand)'),
    *[Param(name, default, DESCRIPTIONS[name][0], **DESCRIPTIONS[name][1])
      for name, default in parameter_defaults().items()],
    Param('diagnostics_period', 1.0, 'period of the diagnostics report (s)', positive=True),
])


class RetargetingNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('retargeting_node')
        p = self.declare_table(PARAMETERS)
        robot, hand, config, urdf_dir, base_frame = p['robot'], p['hand'], p['config'], p['urdf_dir'], p['base_frame']
        wrist = {name: p[name] for name in parameter_defaults()}
        diag_period = p['diagnostics_period']

        self.pipeline = HandPipeline.for_robot(robot, hand, config, urdf_dir, wrist)
        spec, config = self.pipeline.target.spec, str(self.pipeline.target.config_path)
        retargeter = self.pipeline.retargeter
        if retargeter.config.urdf.resolve() != Path(spec.urdf).resolve():
            self.get_logger().warning(f'retargeting config {config} uses {retargeter.config.urdf}, '
                                      f'the robot hand is {spec.urdf}')
        self.joint_names = self.pipeline.joint_names
        self.base_frame = base_frame or self.pipeline.base_frame(self.get_namespace())

        self.pub_hand = self.create_publisher(JointState, 'hand_target', QOS_STREAM)
        self.pub_wrist = self.create_publisher(PoseStamped, 'wrist_target', QOS_STREAM)
        self.diag = DiagnosticsReporter(self, 'retargeting', period_s=diag_period)
        self.solve_ms = RollingStats()
        self.residual = RollingStats()
        self.iterations = RollingStats()
        self.diag.set('hand', spec.name)
        self.diag.set('config', str(config))
        self.last_error_m = float('nan')
        self.create_timer(diag_period, self._update_diagnostics)
        self.create_subscription(OperatorHand, 'operator_hand', self.on_hand, QOS_STREAM)
        m = self.pipeline.mapper
        box = f'workspace {m.lo.tolist()} .. {m.hi.tolist()}' if m.lo is not None else 'no workspace box'
        self.get_logger().info(f'retargeting {spec.name} ({len(self.joint_names)} joints, '
                               f'{retargeter.config.type}) from {config}; wrist targets in {self.base_frame} '
                               f'({wrist["wrist_mode"]} mode, {box})')

    def on_hand(self, msg: OperatorHand) -> None:
        t0 = time.perf_counter()
        res = self.pipeline.process(HandInput.from_message(msg), now=time.time())
        if isinstance(res, Rejection):
            if res.reason != LOST:
                self.diag.reject(res.reason, res.detail)
            return
        js = JointState()
        js.header.stamp = msg.header.stamp
        js.name = self.joint_names
        js.position = [float(v) for v in res.q]
        ps = PoseStamped()
        ps.header.stamp = msg.header.stamp
        ps.header.frame_id = self.base_frame
        matrix_to_pose(res.wrist, ps.pose)
        self.pub_hand.publish(js)
        self.pub_wrist.publish(ps)
        out = res.output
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
        self.diag.set('reanchors', self.pipeline.mapper.anchors)
        self.diag.set('anchors_kept', self.pipeline.mapper.anchors_kept)


def main(args=None) -> int:
    return run_node(RetargetingNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())
