"""Offline re-targeting: a recorded operator hand replayed onto another arm-hand robot (no rclpy).

The recorded ``/<operator>/operator_hand`` stream (the fused human hand) goes
through the pipeline ``retargeting_node`` runs (anyteleop_retargeting.pipeline:
the same checks, rejections, retargeting and wrist mapping) and the motion
generator ``motion_node`` runs (anyteleop_motion), on a simulated clock, as fast
as the CPU allows, and a new bag is written with, for the new robot:
``<robot_ns>/hand_target``, ``<robot_ns>/wrist_target`` (one each per frame the
pipeline accepts, as the live node publishes them), ``<robot_ns>/joint_command``
and ``<robot_ns>/joint_states`` (the commanded state, i.e. a kinematic replay),
plus the original operator hand messages (byte for byte). Targets the motion
generator refuses (as ``motion_node`` would) are counted in ``motion_rejected``.

    anyteleop replay bags/demo_x --robot xarm7_allegro --out bags/demo_x_xarm7
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from anyteleop_core.bag import BagWriter, read_bag
from anyteleop_core.paths import config_path
from anyteleop_core.transforms import matrix_to_quat
from anyteleop_motion.generator import MotionGenerator
from anyteleop_motion.targets import TargetRejected
from anyteleop_retargeting.pipeline import LOST, HandInput, HandPipeline, Rejection
from anyteleop_retargeting.wrist_mapping import PARAMETERS


@dataclass
class ReplayStats:
    hands: int
    accepted: int              # frames the pipeline turned into targets
    rejected: int              # frames it rejected (lost frames are neither)
    motion_rejected: int       # targets the motion generator refused
    cycles: int
    duration_s: float          # recorded time span
    wall_s: float              # time the replay took
    joint_names: list

    @property
    def speedup(self) -> float:
        return self.duration_s / self.wall_s if self.wall_s > 0 else math.inf


def wrist_mapping_parameters() -> dict:
    """The retargeting node's wrist-mapping parameters in config/nodes/retargeting_node.yaml."""
    data = yaml.safe_load(config_path('nodes', 'retargeting_node').read_text())
    params = data['/**']['ros__parameters']
    return {name: params[name] for name in PARAMETERS if name in params}


class _Out:
    """Serialises rosbags messages of the types the replay writes."""

    def __init__(self, writer: BagWriter, robot_ns: str) -> None:
        self.w = writer
        self.ts = writer.typestore
        self.ns = robot_ns.rstrip('/')
        self.topics = {'hand_target': 'sensor_msgs/msg/JointState', 'wrist_target': 'geometry_msgs/msg/PoseStamped',
                       'joint_command': 'trajectory_msgs/msg/JointTrajectory',
                       'joint_states': 'sensor_msgs/msg/JointState'}
        for name, typ in self.topics.items():
            writer.add_topic(f'{self.ns}/{name}', typ)
        T = self.ts.types
        self.Time, self.Header, self.Duration = (T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header'],
                                                 T['builtin_interfaces/msg/Duration'])

    def header(self, t: float, frame: str = ''):
        sec = int(math.floor(t))
        return self.Header(stamp=self.Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000),
                           frame_id=frame)

    def write(self, name: str, msg, t: float) -> None:
        typ = self.topics[name]
        self.w.write(f'{self.ns}/{name}', self.ts.serialize_cdr(msg, typ), int(t * 1e9))

    def joint_state(self, name: str, t: float, names, q, v=None) -> None:
        JS = self.ts.types['sensor_msgs/msg/JointState']
        self.write(name, JS(header=self.header(t), name=list(names), position=np.asarray(q, float),
                            velocity=np.asarray(v if v is not None else [], float), effort=np.zeros(0)), t)

    def wrist(self, t: float, frame: str, T: np.ndarray) -> None:
        T_ = self.ts.types
        q = matrix_to_quat(T[:3, :3])
        pose = T_['geometry_msgs/msg/Pose'](
            position=T_['geometry_msgs/msg/Point'](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
            orientation=T_['geometry_msgs/msg/Quaternion'](x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                           w=float(q[3])))
        self.write('wrist_target', T_['geometry_msgs/msg/PoseStamped'](header=self.header(t, frame), pose=pose), t)

    def command(self, t: float, names, q, v, a, dt: float) -> None:
        T_ = self.ts.types
        ns = int(round(dt * 1e9))
        pt = T_['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=np.asarray(q, float), velocities=np.asarray(v, float), accelerations=np.asarray(a, float),
            effort=np.zeros(0), time_from_start=self.Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        self.write('joint_command', T_['trajectory_msgs/msg/JointTrajectory'](
            header=self.header(t), joint_names=list(names), points=[pt]), t)


def replay(in_bag: str | Path, out_bag: str | Path, robot: str, operator_ns: str = '/operator0',
           robot_ns: str = '/robot0', storage: str = 'mcap', wrist_mapping: dict | None = None,
           progress: bool = True, scene: str | None = None, scene_robot: str = '') -> ReplayStats:
    """Replay the operator hand of ``in_bag`` onto ``robot`` (a config/robots name); write ``out_bag``.

    ``wrist_mapping``: retargeting_node wrist-mapping parameter values (default: its params file).
    ``scene`` (a config/scenes name or path) and ``scene_robot`` (its robot slot; default the robot
    namespace) give motion its collision world, as the motion node's parameters of the same names do;
    without a scene only the robot's own links are checked."""
    t_wall = time.perf_counter()
    topic = f'{operator_ns.rstrip("/")}/operator_hand'
    hands = read_bag(in_bag).get(topic, [])
    raw = read_bag(in_bag, deserialize=False).get(topic, [])
    if not hands:
        raise ValueError(f'{in_bag}: no {topic} messages to replay')
    pipe = HandPipeline.for_robot(robot=robot, wrist=wrist_mapping or wrist_mapping_parameters())
    gen = MotionGenerator(robot, scene=scene or None, scene_robot=scene_robot or robot_ns.strip('/'))
    gen.start(gen.robot.home)
    base_frame = pipe.base_frame(robot_ns)

    writer = BagWriter(out_bag, storage)
    writer.add_topic(topic, 'anyteleop_msgs/msg/OperatorHand')
    out = _Out(writer, robot_ns)

    items = sorted(zip((HandInput.from_message(m) for _, m in hands), raw), key=lambda x: x[0].stamp)
    t = items[0][0].stamp
    dt = gen.dt
    accepted = rejected = motion_rejected = cycles = 0
    bar = tqdm(total=len(items), desc=f'replay onto {robot}', unit='frame') if progress else None
    for hand, (bag_ns, data) in items:
        while t < hand.stamp:                          # 120 Hz cycles up to this frame
            cmd = gen.step(t)
            gen.set_measured(cmd.state.q)
            out.command(t, gen.joint_names, cmd.state.q, cmd.state.v, cmd.state.a, dt)
            out.joint_state('joint_states', t, gen.joint_names, cmd.state.q, cmd.state.v)
            cycles += 1
            t += dt
        writer.write(topic, data, bag_ns)          # the operator hand as recorded
        if bar is not None:
            bar.update(1)
        res = pipe.process(hand)
        if isinstance(res, Rejection):
            rejected += res.reason != LOST
            continue
        accepted += 1
        out.joint_state('hand_target', res.stamp, pipe.joint_names, res.q)
        out.wrist(res.stamp, base_frame, res.wrist)
        try:
            gen.set_hand_target(pipe.joint_names, res.q, t)
        except TargetRejected:
            motion_rejected += 1
        try:
            gen.set_wrist_target(res.wrist[:3, 3], matrix_to_quat(res.wrist[:3, :3]), res.stamp, t)
        except TargetRejected:
            motion_rejected += 1
    if bar is not None:
        bar.close()
    writer.close()
    return ReplayStats(hands=len(items), accepted=accepted, rejected=rejected, motion_rejected=motion_rejected,
                       cycles=cycles, duration_s=items[-1][0].stamp - items[0][0].stamp,
                       wall_s=time.perf_counter() - t_wall, joint_names=list(gen.joint_names))
