"""One teleoperation trial with the synthetic operator in the loop, in lockstep on the simulated clock.

Every camera frame (``fps`` of simulated time) the chain runs once, in this order, all real parts in
one process:

1. the operator (:class:`~anyteleop_detection.synthetic.operator_model.OperatorModel`) sees the
   scene (object poses, task state, the robot hand's pose from the *measured* joints by forward
   kinematics, all as ``/scene/*`` and ``joint_states`` give them) and moves its hand;
2. the synthetic camera renders that hand live (llvmpipe), RGB-D or RGB;
3. the hand detector (MediaPipe) finds it; its HandDetection message is read as the fusion node
   reads it (the same conversions as the graph); the fusion (one camera: pass-through) puts it in the
   operator frame; an optional injected latency delays it by whole frames;
4. the retargeting pipeline turns it into hand joint targets and a wrist target;
5. the motion generator runs its 120 Hz cycles over the frame, each command goes through the
   sim's command validation, and the physics steps (240 Hz).

The sim and the camera wait for each other (one frame of simulated time per iteration), so a trial
is deterministic and independent of this machine's speed. The episode succeeds when the task's
success test holds ``success_hold_s`` (the sim node's rule); a trial ends at success or
``timeout_s`` of simulated time.
"""
from __future__ import annotations

import dataclasses
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from std_msgs.msg import Header

from anyteleop_core.scenes import load_scene
from anyteleop_core.transforms import (invert_transform, make_transform, matrix_to_quat, quat_to_matrix,
                                      rotation_angle_deg, so3_exp)
from anyteleop_detection.detector import DetectorConfig, HandDetector
from anyteleop_detection.messages import to_msg
from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.backgrounds import Background
from anyteleop_detection.synthetic.camera import Intrinsics, VirtualCamera, rig as load_rig
from anyteleop_detection.synthetic.evaluate import detector_intrinsics
from anyteleop_detection.synthetic.motion import hand_orientation
from anyteleop_detection.synthetic.operator_model import HumanLimits, OperatorModel
from anyteleop_detection.synthetic.renderer import HandInstance, Renderer
from anyteleop_detection.synthetic.task_plans import Observation, RelocatePlan, Tolerance
from anyteleop_fusion.fusion import Fuser
from anyteleop_fusion.observation import observation_from_msg
from anyteleop_motion.generator import MotionGenerator
from anyteleop_retargeting.pipeline import HandInput, HandPipeline, HandTargets
from anyteleop_retargeting.wrist_mapping import WristMapper, WristMappingConfig
from anyteleop_sim_bridge.commands import TrajectoryPoint
from anyteleop_sim_bridge.simulation import Simulation


@dataclass
class TrialConfig:
    scene: str = 'relocate'
    seed: int = 0                      # the scene's randomisation seed (initial state, target)
    operator_seed: int | None = None   # reaction time and tremor (None: the scene seed)
    rig: str = 'front_far'
    camera: str = 'cam0'
    depth: bool = True                 # RGB-D (the rig camera's depth) or RGB only
    resolution_scale: float = 1.0      # render at this fraction of the rig's resolution
    fps: float = 15.0
    timeout_s: float = 25.0
    latency_s: float = 0.0             # injected between detector and fusion (rounded to whole frames)
    optimizer_config: str = ''         # a retargeting config path ('' = the robot's)
    success_hold_s: float = 0.5
    model: str = 'full'
    #: the operator's hand stays in this box of the camera frame (in view of ``front_far``, 0.5-0.95 m away)
    #: (the fingers point up in the image: the wrist stays far enough below the top edge for them)
    limits: HumanLimits = field(default_factory=lambda: HumanLimits(reach_min=(-0.22, -0.07, 0.5),
                                                                    reach_max=(0.22, 0.2, 0.95)))
    #: the operator's hand at the start (world of the rig, m): low enough in the view that it can raise the
    #: robot hand to the highest targets inside the reach box (from 0.33 m it stopped 6 cm short)
    start_xyz: tuple = (0.0, 0.05, 0.28)
    #: the operator's hand turned about the vertical by this much from palm-to-the-camera. Closing the hand
    #: turns the detector's wrist estimate (RGB-D, open -> fist, at the start pose): 23 deg at 0, 2 deg at -45
    #: (but 3-6 deg frame-to-frame noise in motion), 5 deg at 180 (the back of the hand to the camera; at the
    #: relocate grasp pose, 19 deg pitched and 12 cm lower, 33 deg with the 25 deg palm gate, 7 deg without)
    start_yaw_deg: float = 180.0
    #: the detector's palm fit gate (DetectorConfig.palm_gate_deg, 25 by default): with the back of the hand
    #: to the camera the palm landmarks stay visible as the hand closes, and for the fist the all-keypoint
    #: estimate is 33 deg off while the palm fit is within 7 deg (at the relocate grasp pose), so a 25 deg
    #: gate would throw the right estimate away
    palm_gate_deg: float = 90.0
    grasp_posture: str = 'fist'            # how hard the operator closes for the robot's power grasp
    press_m: float = 0.0                   # the operator presses the palm this far into the object
    reach_tolerance_m: float = 0.015       # a phase's pose is reached within this distance
    #: the grasp point above the can's centre: the motion generator keeps the hand's links 13 mm
    #: (hand_obstacle_margin + qp_buffer) above the table, the ring finger is 7 mm above it at the scripted grasp
    grasp_height_m: float = 0.008
    #: the reach stops this far before the grasp (``RelocatePlan.near_m``) until the robot hand has caught up:
    #: held back at the table margin on the way in, it lagged the operator's hand by up to 10 cm, then caught up
    #: at 0.5 m/s and pushed the can 3 cm (relocate seed 1)
    near_m: float = 0.04


@dataclass
class TrialResult:
    scene: str
    seed: int
    success: bool
    time_to_success_s: float | None
    path_length_m: float               # the robot hand's (measured) path
    operator_path_m: float
    regrasps: int
    frames: int
    detected_frames: int
    rejected_frames: int
    wall_s: float
    last_phase: str
    detail: str
    reaches_again: int = 0             # reaches continued to an object seen off the palm (RelocatePlan)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def scaled_camera(cam: VirtualCamera, scale: float) -> VirtualCamera:
    """The same camera with its image (and focal lengths) scaled by ``scale``."""
    if scale == 1.0:
        return cam
    i = cam.intrinsics
    intr = Intrinsics(int(round(i.width * scale)), int(round(i.height * scale)), i.fx * scale, i.fy * scale,
                      i.cx * scale, i.cy * scale)
    return dataclasses.replace(cam, intrinsics=intr)


def make_plan(sim: Simulation, cfg: TrialConfig):
    task = sim.task
    if task.name == 'relocate':
        return RelocatePlan(task.object, float(sim.objects[task.object].spec.params.get('radius', 0.03)),
                            tol=Tolerance(position_m=cfg.reach_tolerance_m), grasp_posture=cfg.grasp_posture,
                            press_m=cfg.press_m, height=cfg.grasp_height_m, near_m=cfg.near_m)
    raise KeyError(f'no operator task plan for task {task.name!r} (have: relocate)')


class Trial:
    """The chain of one trial (see the module doc); :meth:`run` plays it to success or timeout."""

    def __init__(self, cfg: TrialConfig, renderer: Renderer | None = None,
                 detector: HandDetector | None = None) -> None:
        self.cfg = cfg
        self.sim = Simulation(load_scene(cfg.scene), seed=cfg.seed)
        try:
            self.plan = make_plan(self.sim, cfg)
        except KeyError:
            self.sim.close()
            raise
        self.robot = next(iter(self.sim.robots))
        sr = self.sim.robots[self.robot]
        self.gen = MotionGenerator(sr.cfg, scene=self.sim.spec, scene_robot=self.robot)
        self.sim_index = [sr.joint_names.index(n) for n in self.gen.joint_names]
        self.finger_index = np.flatnonzero(sr.groups == 'hand')        # the robot hand's joints (sim order)
        self.T_base_world = invert_transform(make_transform(quat_to_matrix(sr.base_quat), sr.base_xyz))
        self.pipe = HandPipeline.for_robot(sr.cfg.name, config=cfg.optimizer_config)
        self.gen.start(self.measured_q())
        hand0 = self.gen.robot.ee_pose(self.measured_q())
        self.pipe.mapper.home = hand0.copy()          # the retargeting starts from where the robot stands
        cam = load_rig(cfg.rig)[cfg.camera]
        self.cam = scaled_camera(cam, cfg.resolution_scale)
        self.background = Background('plain', cfg.seed, 1.6)
        self.hand_model = hm.HandModel('right')
        self._own_renderer = renderer is None
        self.renderer = renderer or Renderer()
        self._own_detector = detector is None
        self.detector = detector or HandDetector(DetectorConfig(model=cfg.model, hands='right',
                                                                palm_gate_deg=cfg.palm_gate_deg))
        self.intrinsics = detector_intrinsics(self.cam)
        self.fuser = Fuser([cfg.camera])
        # the operator's hand: where the camera looks, palm to it, fingers up
        T_world_hand = make_transform(so3_exp(np.radians([0.0, 0.0, cfg.start_yaw_deg])) @ hand_orientation(),
                                      list(cfg.start_xyz))
        T_op0 = invert_transform(self.cam.T_world_camera) @ T_world_hand
        mc = self.pipe.mapper.cfg
        belief = WristMapper(WristMappingConfig(mode='relative', operator_to_base_rpy=mc.operator_to_base_rpy,
                                                scale=mc.scale, wrist_to_root=mc.wrist_to_root))
        seed = cfg.seed if cfg.operator_seed is None else cfg.operator_seed
        self.operator = OperatorModel(self.plan, belief, T_op0, cfg.limits, seed=seed)
        self.delay = deque()
        self.delay_frames = int(round(cfg.latency_s * cfg.fps))
        self.trace: list[dict] | None = None          # per frame (set to [] to record)
        self.bag = None          # a learning.episode_bag.EpisodeBag to record the episode into (the caller closes it)

    def close(self) -> None:
        if self._own_detector:
            self.detector.close()
        self.sim.close()

    def measured_q(self) -> np.ndarray:
        q, _, _ = self.sim.robots[self.robot].state()
        return q[self.sim_index]

    def observe(self) -> tuple[Observation, np.ndarray]:
        hand = self.gen.robot.ee_pose(self.measured_q())
        objects = {}
        for name, (p, quat) in self.sim.object_poses().items():
            objects[name] = self.T_base_world @ make_transform(quat_to_matrix(quat), p)
        fingers = self.sim.robots[self.robot].state()[0][self.finger_index]
        return Observation(self.sim.time, hand, objects, self.sim.evaluate().success, fingers=fingers), hand

    def _retarget(self, fused, stamp: float) -> HandTargets | None:
        out = self.pipe.process(HandInput(stamp, int(fused.state), fused.handedness or 'right',
                                          fused.keypoints_wrist, fused.p, matrix_to_quat(fused.R)))
        return out if isinstance(out, HandTargets) else None

    def run(self) -> TrialResult:
        cfg = self.cfg
        dt = 1.0 / cfg.fps
        cycles = max(int(round(self.gen.motion.rate_hz / cfg.fps)), 1)
        dt_motion = dt / cycles
        steps = max(int(round(dt_motion / self.sim.dt)), 1)
        t0_wall = time.perf_counter()
        t_start = self.sim.time
        if self.bag is not None:
            self.bag.start(self.sim, self.robot)
        frames = detected = rejected = 0
        tracked = True
        success_since = None
        time_to_success = None
        path = 0.0
        last_hand = None
        cmd = None
        while self.sim.time - t_start < cfg.timeout_s:
            t = self.sim.time
            obs, hand = self.observe()
            if last_hand is not None:
                path += float(np.linalg.norm(hand[:3, 3] - last_hand))
            last_hand = hand[:3, 3].copy()
            if obs.success:
                success_since = t if success_since is None else success_since
                if t - success_since >= cfg.success_hold_s:
                    time_to_success = success_since - t_start
                    break
            else:
                success_since = None
            cmd = self.operator.step(t - t_start, dataclasses.replace(obs, t=t - t_start, tracked=tracked), dt)
            T_world_wrist = self.cam.T_world_camera @ cmd.T_op_wrist
            res = self.renderer.render(self.cam, [HandInstance(self.hand_model, cmd.angles, T_world_wrist)],
                                       self.background)
            depth_m = None
            if cfg.depth:
                mm = np.round(res.depth * 1000.0)
                depth_m = np.where(mm > 0, mm / 1000.0, np.nan).astype(np.float32)
            r = self.detector.process(res.rgb, t, intrinsics=self.intrinsics, depth_m=depth_m)[0]
            frames += 1
            detected += bool(r.detected)
            if self.trace is not None:
                g = cmd.goal
                self.trace.append({'t': t - t_start, 'phase': g.phase if g else '', 'detected': bool(r.detected),
                                   'mode': self.gen.mode,
                                   'turn_deg': rotation_angle_deg(hand[:3, :3], g.pose[:3, :3]) if g else 0.0,
                                   'operator': cmd.T_op_wrist[:3, 3].tolist(), 'hand': hand[:3, 3].tolist(),
                                   'goal': g.pose[:3, 3].tolist() if g else None,
                                   'objects': {k: v[:3, 3].tolist() for k, v in obs.objects.items()}})
            stamp_ns = int(round(t * 1e9))
            # the detector's message and the fusion node's reading of it: the conversions the graph runs
            self.delay.append((t, observation_from_msg(to_msg(r, Header(), cfg.camera), cfg.camera, stamp_ns)))
            targets = None
            if len(self.delay) > self.delay_frames:
                t_cap, cam_obs = self.delay.popleft()
                fused = self.fuser.step({cfg.camera: cam_obs}, int(round(t_cap * 1e9)))
                tracked = fused.state != 0
                targets = self._retarget(fused, t_cap)
                if self.bag is not None:
                    self.bag.operator_hand(fused)
                    if targets is not None:
                        self.bag.targets(t_cap, self.pipe.joint_names, targets.q, targets.wrist)
                if targets is None and fused.state != 0:
                    rejected += 1
            if targets is not None:
                now = self.sim.time
                try:
                    self.gen.set_wrist_target(targets.wrist[:3, 3], matrix_to_quat(targets.wrist[:3, :3]),
                                              stamp=now, now=now)
                    self.gen.set_hand_target(self.pipe.joint_names, targets.q, now=now)
                except ValueError:
                    rejected += 1
            for _ in range(cycles):
                now = self.sim.time
                self.gen.set_measured(self.measured_q(), now)
                c = self.gen.step(now)
                self.sim.command(self.robot, self.gen.joint_names,
                                 [TrajectoryPoint(dt_motion, c.state.q.tolist(), c.state.v.tolist())])
                self.sim.step(steps)
                if self.bag is not None:
                    self.bag.command(now, self.gen.joint_names, c.state.q, c.state.v, c.state.a, dt_motion)
                    self.bag.sim_state(self.sim, self.robot)
        st = self.sim.evaluate()
        return TrialResult(cfg.scene, cfg.seed, time_to_success is not None, time_to_success, path,
                           self.operator.path_m, getattr(self.plan, 'regrasps', 0), frames, detected, rejected,
                           time.perf_counter() - t0_wall, cmd.goal.phase if cmd is not None and cmd.goal else '',
                           st.detail, getattr(self.plan, 'reaches_again', 0))


def run_trial(cfg: TrialConfig, renderer: Renderer | None = None, detector: HandDetector | None = None) -> TrialResult:
    trial = Trial(cfg, renderer, detector)
    try:
        return trial.run()
    finally:
        trial.close()
