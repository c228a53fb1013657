"""A DDS check node: publishes numbered JointState and HandDetection sequences, then exits.

Used by the graph and recorder tests, and by users to check that two machines
(or two containers) see each other: run it on one side and record or echo on
the other. Every message's content is a function of its sequence number
(:func:`expected_joint_state`, :func:`expected_detection`), so a receiver can
check it bit for bit.

Parameters: :data:`PARAMETERS`.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from anyteleop_msgs.msg import HandDetection
from sensor_msgs.msg import JointState

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import AnyteleopNode, QOS_STREAM, run_node

JOINTS = [f'joint_{i}' for i in range(22)]


def expected_joint_state_positions(seq: int) -> np.ndarray:
    return seq + np.arange(len(JOINTS)) * 1e-3


def expected_detection_keypoints(seq: int) -> np.ndarray:
    return np.sin(seq * 0.1 + np.arange(63) * 0.05) * 0.1


PARAMETERS = ParameterTable('sequence_publisher', [
    Param('joint_states_count', 300, 'JointState messages on `joint_states`', minimum=0),
    Param('joint_states_rate', 100.0, 'their rate (Hz)'),
    Param('detections_count', 90, 'HandDetection messages on `cam0/hand_detection`', minimum=0),
    Param('detections_rate', 30.0, 'their rate (Hz)'),
    Param('wait_for_subscribers', 1, 'wait until both topics have this many subscribers', minimum=0),
    Param('wait_timeout', 30.0, 'give up waiting (exit 3) after this long (s)', positive=True),
])


class SequencePublisher(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('sequence_publisher')
        p = self.declare_table(PARAMETERS)
        self.n_js, self.rate_js = p['joint_states_count'], p['joint_states_rate']
        self.n_det, self.rate_det = p['detections_count'], p['detections_rate']
        self.wait_subs, self.wait_timeout = p['wait_for_subscribers'], p['wait_timeout']
        if self.rate_js <= 0 or self.rate_det <= 0:
            raise ValueError('rates must be positive')
        self.pub_js = self.create_publisher(JointState, 'joint_states', QOS_STREAM)
        self.pub_det = self.create_publisher(HandDetection, 'cam0/hand_detection', QOS_STREAM)
        self.sent_js = 0
        self.sent_det = 0
        self.t_start = time.monotonic()
        self.started = False
        self.done_at = None
        self.create_timer(0.002, self.step)

    def step(self) -> None:
        now = time.monotonic()
        if not self.started:
            if (self.pub_js.get_subscription_count() >= self.wait_subs
                    and self.pub_det.get_subscription_count() >= self.wait_subs):
                self.started = True
                self.t_start = now
                self.get_logger().info(f'publishing {self.n_js} joint states and {self.n_det} detections')
            elif now - self.t_start > self.wait_timeout:
                self.get_logger().error('no subscribers; giving up')
                raise SystemExit(3)
            return
        t = now - self.t_start
        while self.sent_js < self.n_js and self.sent_js <= t * self.rate_js:
            msg = JointState()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = str(self.sent_js)
            msg.name = JOINTS
            msg.position = expected_joint_state_positions(self.sent_js).tolist()
            self.pub_js.publish(msg)
            self.sent_js += 1
        while self.sent_det < self.n_det and self.sent_det <= t * self.rate_det:
            d = HandDetection()
            d.header.stamp = self.get_clock().now().to_msg()
            d.header.frame_id = 'operator0/cam0_optical_frame'
            d.camera_id = 'cam0'
            d.handedness = 'right'
            d.state = HandDetection.STATE_TRACKING
            d.keypoints_wrist = expected_detection_keypoints(self.sent_det)
            d.wrist_pose.position.z = 0.5 + self.sent_det * 1e-3
            d.wrist_pose.orientation.w = 1.0
            d.wrist_pose_source = HandDetection.POSE_SOURCE_RGB
            d.shape_descriptor = [float(self.sent_det)]
            d.confidence = 0.9
            self.pub_det.publish(d)
            self.sent_det += 1
        if self.sent_js >= self.n_js and self.sent_det >= self.n_det:
            if self.done_at is None:
                self.done_at = now
                self.get_logger().info(f'sent {self.sent_js} joint states and {self.sent_det} detections')
            elif now - self.done_at > 0.5:
                raise SystemExit(0)


def main(args=None) -> int:
    try:
        return run_node(SequencePublisher, args)
    except SystemExit as e:
        return int(e.code or 0)


if __name__ == '__main__':
    sys.exit(main())
