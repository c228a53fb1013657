"""Scripted controllers that solve each task through the joint-command interface (no rclpy).

They prove the physics allow the tasks (a hand can grasp, lift, turn and
pull); they are not part of the teleop path. A script moves a robot's palm
along straight Cartesian segments (position lerp, rotation slerp) and its hand
through named postures; every control tick (default 4 physics steps, 60 Hz)
the palm pose is solved by IK (:class:`~anyteleop_sim_bridge.kinematics.ArmIK`)
and the arm + hand joints are sent with :meth:`Simulation.command`, the same
validated path as a ``joint_command`` message. Scripts may read the scene
between segments (as an operator watching it would) to correct their aim.

The postures and grasp frames are those of the Allegro hand (right), the
hand of the provided scenes; other hands need their own posture table.

    solver = make_solver(sim)
    ok = solver.run(timeout=30.0)     # True when the task's success test holds at the end
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np

from anyteleop_core.grasps import LATERAL, LATERAL_MIRRORED, grasp_offset, lateral_pick
from anyteleop_core.transforms import quat_to_matrix, so3_exp, so3_log

from anyteleop_sim_bridge.commands import JointCommand, TrajectoryPoint
from anyteleop_sim_bridge.kinematics import ArmIK
from anyteleop_sim_bridge.simulation import Simulation

PALM_LINK = 'palm_link'


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def align(v_from: np.ndarray, v_to: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction ``v_from`` to ``v_to``."""
    a = np.asarray(v_from, dtype=float) / np.linalg.norm(v_from)
    b = np.asarray(v_to, dtype=float) / np.linalg.norm(v_to)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    if s < 1e-9:
        return np.eye(3)
    return so3_exp(axis / s * np.arctan2(s, float(a @ b)))


def _allegro(fingers=(0.0, 0.0, 0.0), thumb=(0.263, 0.0, 0.0, 0.0), spread: float = 0.0,
             index=None, middle=None, ring=None) -> dict[str, float]:
    """An Allegro posture: flexion of (proximal, middle, distal) per finger, the thumb's 4 joints."""
    post = {}
    for base, own in zip((0, 4, 8), (index, middle, ring)):
        post[f'joint_{base}.0'] = spread
        for k, v in enumerate(own if own is not None else fingers):
            post[f'joint_{base + k + 1}.0'] = v
    for k, v in enumerate(thumb):
        post[f'joint_{12 + k}.0'] = v
    return post


#: Allegro postures: open with the thumb out of the way, thumb rotated in, the power grasp.
POSTURES = {
    'open': _allegro(),
    'thumb_in': _allegro(thumb=(1.4, 0.2, 0.0, 0.0)),
    'power': _allegro(fingers=(1.2, 1.0, 1.0), thumb=(1.4, 0.3, 1.0, 1.0)),
    # proximal phalanges straight, middle and distal bent: a hook for a bar
    'hook': _allegro(fingers=(0.0, 1.2, 1.2)),
    # the middle finger straight, index and ring folded at their middle joints
    'point': _allegro(fingers=(0.0, 1.7, 1.6), middle=(0.0, 0.0, 0.0)),
}


@dataclass
class Move:
    """Bring ``robot``'s palm to (position, rotation) and its hand to ``posture`` in ``duration`` s.

    ``position``/``rotation``/``posture`` None keep the current ones.
    """
    robot: str
    duration: float
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None
    posture: str | dict[str, float] | None = None


@dataclass
class _Track:
    move: Move
    p0: np.ndarray
    R0: np.ndarray
    p1: np.ndarray
    R1: np.ndarray
    h0: np.ndarray
    h1: np.ndarray
    t0: float


Script = Iterator[list[Move]]


@dataclass
class ScriptRunner:
    """Executes lists of parallel :class:`Move` s on a simulation, tick by tick."""
    sim: Simulation
    control_steps: int = 4
    ik: dict[str, ArmIK] = field(default_factory=dict)
    ik_misses: int = 0
    rejections: int = 0

    def __post_init__(self) -> None:
        self._q: dict[str, np.ndarray] = {}
        for name, robot in self.sim.robots.items():
            self.ik[name] = ArmIK(robot)
            self._q[name] = robot.target
        self._hand = {n: [j for j, g in zip(r.joint_names, r.groups) if g == 'hand']
                      for n, r in self.sim.robots.items()}

    def close(self) -> None:
        for ik in self.ik.values():
            ik.close()

    # ---------------------------------------------------------------- queries
    def palm(self, robot: str) -> tuple[np.ndarray, np.ndarray]:
        """The commanded palm pose (from the commanded joints, not the measured ones)."""
        return self.ik[robot].fk(self._q[robot], PALM_LINK)

    def object_position(self, name: str) -> np.ndarray:
        return self.sim.object_pose(name)[0]

    def object_rotation(self, name: str) -> np.ndarray:
        return quat_to_matrix(self.sim.object_pose(name)[1])

    # ---------------------------------------------------------------- execution
    def _posture(self, robot: str, posture) -> np.ndarray:
        names = self._hand[robot]
        r = self.sim.robots[robot]
        if posture is None:
            return np.array([self._q[robot][r.joint_names.index(n)] for n in names])
        post = POSTURES[posture] if isinstance(posture, str) else posture
        return np.array([post.get(n, 0.0) for n in names])

    def execute(self, moves: list[Move]) -> None:
        tracks = []
        for m in moves:
            p0, R0 = self.palm(m.robot)
            tracks.append(_Track(m, p0, R0,
                                 p0 if m.position is None else np.asarray(m.position, dtype=float),
                                 R0 if m.rotation is None else np.asarray(m.rotation, dtype=float),
                                 self._posture(m.robot, None), self._posture(m.robot, m.posture), self.sim.time))
        period = self.control_steps * self.sim.dt
        duration = max(m.duration for m in moves)
        t_start = self.sim.time
        while True:
            for tr in tracks:
                a = 1.0 if tr.move.duration <= 0 else min((self.sim.time + period - tr.t0) / tr.move.duration, 1.0)
                s = a * a * (3 - 2 * a)          # smoothstep: zero velocity at both ends
                p = tr.p0 + s * (tr.p1 - tr.p0)
                R = tr.R0 @ so3_exp(s * so3_log(tr.R0.T @ tr.R1))
                self._send(tr.move.robot, p, R, tr.h0 + s * (tr.h1 - tr.h0), period)
            self.sim.step(self.control_steps)
            if self.sim.time - t_start >= duration - 1e-9:
                break

    def _send(self, robot: str, p: np.ndarray, R: np.ndarray, hand: np.ndarray, period: float) -> None:
        r = self.sim.robots[robot]
        q, ep, er = self.ik[robot].solve(PALM_LINK, p, R, self._q[robot], rest=r.home, rest_gain=0.05)
        if ep > 0.005 or er > 0.03:
            self.ik_misses += 1
        hand_names = self._hand[robot]
        for n, v in zip(hand_names, hand):
            q[r.joint_names.index(n)] = v
        self._q[robot] = q
        res = self.sim.command(robot, r.joint_names, [TrajectoryPoint(period, q.tolist())])
        if not isinstance(res, JointCommand):
            self.rejections += 1

    def wait(self, seconds: float) -> None:
        self.sim.step(max(int(round(seconds / self.sim.dt)), 1))

    def run(self, script: Script) -> None:
        for moves in script:
            if moves:
                self.execute(moves)


class TaskSolver:
    """A scripted solution of one task: ``script(runner)`` yields lists of parallel moves."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.runner = ScriptRunner(sim)

    def script(self, run: ScriptRunner) -> Script:
        raise NotImplementedError

    def run(self, settle_s: float = 0.5) -> bool:
        """Run the script, wait ``settle_s``, return whether the task's success test holds."""
        try:
            self.runner.run(self.script(self.runner))
            self.runner.wait(settle_s)
            return self.sim.evaluate().success
        finally:
            self.runner.close()


def _table_top(sim: Simulation) -> float:
    t = sim.spec.table
    return 0.0 if t is None else t.pose.xyz[2] + t.size[2] / 2


def _radius(sim: Simulation, name: str) -> float:
    return float(sim.objects[name].spec.params.get('radius', 0.03))


def pick(run: ScriptRunner, robot: str, obj: str, R: np.ndarray, approach: np.ndarray,
         lift: float = 0.15, height: float = 0.0, lift_s: float = 1.0) -> Script:
    """Lateral power grasp of a cylinder ``obj`` from the direction ``approach`` (unit, world).

    ``height`` is the grasp point along the cylinder's axis from its centre (world z when standing).
    """
    c = run.object_position(obj) + run.object_rotation(obj)[:, 2] * height
    for w in lateral_pick(c, _radius(run.sim, obj), R, approach, lift=lift, lift_s=lift_s):
        yield [Move(robot, w.duration, w.position, w.rotation, w.posture)]


def carry_to(run: ScriptRunner, robot: str, obj: str, target: np.ndarray, duration: float = 1.5,
             corrections: int = 2) -> Script:
    """Move the held ``obj`` so its centre reaches ``target``, re-aiming from its observed position."""
    p, _ = run.palm(robot)
    yield [Move(robot, duration, p + (target - run.object_position(obj)))]
    for _ in range(corrections):
        p, _ = run.palm(robot)
        yield [Move(robot, 0.6, p + (target - run.object_position(obj)))]


class RelocateSolver(TaskSolver):
    def script(self, run):
        task = self.sim.task
        robot = next(iter(self.sim.robots))
        yield from pick(run, robot, task.object, LATERAL, np.array([0.0, 1.0, 0.0]))
        yield from carry_to(run, robot, task.object, task.target)


class FlipMugSolver(TaskSolver):
    """Lift the mug's open end with the middle finger inside it, pivoting on the far bottom rim."""
    depth = 0.05          # finger insertion into the opening, m
    arc_deg = 90.0

    def script(self, run):
        task = self.sim.task
        robot = next(iter(self.sim.robots))
        spec = self.sim.objects[task.object].spec
        r = float(spec.params.get('radius', 0.04))
        h = float(spec.params.get('height', spec.params.get('length', 0.10)))
        wall = float(spec.params.get('wall', 0.006))
        c = run.object_position(task.object)
        axis = run.object_rotation(task.object)[:, 2]        # towards the opening
        d_in = -axis.copy()
        d_in[2] = 0.0
        d_in /= np.linalg.norm(d_in)                          # horizontal, opening -> bottom
        up = np.array([0.0, 0.0, 1.0])
        R = np.column_stack([-up, np.cross(d_in, -up), d_in])
        entry = c - d_in * h / 2 + up * (r - wall - 0.0098 - 0.006)
        finger = 0.136                                         # palm origin to the middle fingertip
        inside = entry + d_in * (self.depth - finger)
        p_home, _ = run.palm(robot)
        yield [Move(robot, 1.2, p_home + 0.08 * up, R, 'point')]           # turn the palm down, up high
        yield [Move(robot, 1.2, inside - 0.10 * d_in + 0.15 * up)]
        yield [Move(robot, 1.0, inside - 0.08 * d_in, R, 'point')]
        yield [Move(robot, 1.0, inside, R)]
        pivot = c + d_in * h / 2 - up * r
        u = np.cross(up, d_in)
        steps = 8
        for k in range(1, steps + 1):
            Rk = so3_exp(u * np.radians(self.arc_deg) * k / steps)
            yield [Move(robot, 0.5, pivot + Rk @ (inside - pivot), Rk @ R)]
        p, _ = run.palm(robot)
        yield [Move(robot, 1.2, p + 0.11 * up - 0.05 * d_in)]   # up out of the mug, back within reach


class OpenDoorSolver(TaskSolver):
    """Hook the fingers over the lever bar, push it down, then pull the door round its hinge."""
    push_down = 0.05      # m the hand lowers on the bar (about 45 deg of lever turn)
    open_deg = 40.0

    def script(self, run):
        task = self.sim.task
        robot = next(iter(self.sim.robots))
        g = task.geometry
        lever_p, lever_R = task.link_frame('lever')
        bar = lever_p + lever_R @ np.array([-0.5 * g.lever_length, -g.lever_standoff, 0.0])
        normal = -lever_R[:, 1]                       # out of the door, towards the robot
        normal[2] = 0.0
        normal /= np.linalg.norm(normal)
        up = np.array([0.0, 0.0, 1.0])
        x_palm = -normal
        R = np.column_stack([x_palm, np.cross(up, x_palm), up])
        # in the hook the bar sits at (0.024, 0, 0.058) of the palm frame, under the middle phalanges
        hooked = bar - R @ np.array([0.024, 0.0, 0.058])
        yield [Move(robot, 1.5, hooked + 0.2 * normal + 0.06 * up, R, 'hook')]
        yield [Move(robot, 1.0, hooked + 0.06 * up, R, 'hook')]
        yield [Move(robot, 0.8, hooked)]
        yield [Move(robot, 1.0, hooked - self.push_down * up)]
        hinge_p, _ = task.link_frame('panel')
        # crack the door open while the lever is down (the latch then stays free), let the lever
        # come back up inside the hook (a level bar holds in it best), then pull the door round
        crack = np.radians(6.0)
        p0, R0 = run.palm(robot)
        Rc = rot_z(-crack)
        yield [Move(robot, 0.6, hinge_p + Rc @ (p0 - hinge_p), Rc @ R0)]
        p1, R1 = run.palm(robot)
        yield [Move(robot, 0.6, p1 + self.push_down * up, R1)]
        p1, R1 = run.palm(robot)
        steps = 8
        rest = np.radians(self.open_deg) - crack
        for k in range(1, steps + 1):
            Rk = rot_z(-rest * k / steps)
            yield [Move(robot, 0.5, hinge_p + Rk @ (p1 - hinge_p), Rk @ R1)]


class HandoverSolver(TaskSolver):
    """The giver picks the tall cylinder low, holds it up; the receiver grasps it high; hand over."""

    def script(self, run):
        task = self.sim.task
        a, b = task.giver, task.receiver
        length = float(self.sim.objects[task.object].spec.params.get('length', 0.34))
        level = length / 2 - 0.085                      # each hand's grasp point from the centre
        base_a = self.sim.robots[a].base_xyz
        base_b = self.sim.robots[b].base_xyz
        meet = 0.5 * (base_a + base_b) + np.array([0.5, 0.0, 0.3])
        side = (base_b - base_a) / np.linalg.norm(base_b - base_a)   # from the giver towards the receiver
        yield from pick(run, a, task.object, LATERAL, side, lift=0.08, height=-level)
        yield from carry_to(run, a, task.object, meet, duration=2.0, corrections=1)
        c = run.object_position(task.object)
        axis = run.object_rotation(task.object)[:, 2]
        Rb = align(LATERAL_MIRRORED[:, 1], -axis) @ LATERAL_MIRRORED   # palm y along the (tilted) axis
        grasp_b = c + axis * level - Rb @ grasp_offset(_radius(self.sim, task.object))
        yield [Move(b, 2.0, grasp_b + 0.12 * side + [0, 0, 0.04], Rb, 'open')]
        yield [Move(b, 0.6, grasp_b + 0.12 * side, Rb, 'open')]
        yield [Move(b, 1.0, grasp_b)]
        yield [Move(b, 0.4, posture='thumb_in')]
        yield [Move(b, 0.8, posture='power')]
        yield [Move(b, 0.3)]
        yield [Move(a, 0.6, posture='thumb_in')]
        yield [Move(a, 0.4, posture='open')]
        pa, _ = run.palm(a)
        yield [Move(a, 1.0, pa - 0.12 * side), Move(b, 1.0)]
        pb_, _ = run.palm(b)
        yield [Move(a, 1.5, pa - 0.15 * side - [0, 0, 0.05]),
               Move(b, 1.5, pb_ + (task.target - run.object_position(task.object)))]
        yield from carry_to(run, b, task.object, task.target, duration=0.8, corrections=1)


SOLVERS: dict[str, Callable[[Simulation], TaskSolver]] = {
    'relocate': RelocateSolver,
    'flip_mug': FlipMugSolver,
    'open_door': OpenDoorSolver,
    'handover': HandoverSolver,
}


def make_solver(sim: Simulation) -> TaskSolver:
    name = sim.task.name
    if name not in SOLVERS:
        raise KeyError(f'no scripted solver for task {name!r} (have: {sorted(SOLVERS)})')
    return SOLVERS[name](sim)


def main(argv=None) -> int:
    """``python -m anyteleop_sim_bridge.solvers --scene relocate --seed 0 [--gui]``: run a scripted solution."""
    import argparse

    from anyteleop_core.scenes import load_scene
    ap = argparse.ArgumentParser(description='Solve a task scene with its scripted controller.')
    ap.add_argument('--scene', default='relocate')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--gui', action='store_true', help='pybullet GUI (needs a display)')
    args = ap.parse_args(argv)
    sim = Simulation(load_scene(args.scene), seed=args.seed, gui=args.gui)
    try:
        solver = make_solver(sim)
        ok = solver.run()
        st = sim.evaluate()
        print(f'{args.scene} seed {args.seed}: {"solved" if ok else "NOT solved"} after {sim.time:.1f} s '
              f'simulated ({st.detail}; ik misses {solver.runner.ik_misses})')
        return 0 if ok else 1
    finally:
        sim.close()


if __name__ == '__main__':
    raise SystemExit(main())
