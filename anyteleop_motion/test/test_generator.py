"""The motion generator end to end (no ROS): limits, collisions, tracking, smoothing, safety behaviour.

Commands are checked where they matter, on the command stream itself:
positions within the URDF limits, velocities/accelerations within the
configured limits both as reported and as finite differences of the
positions (which also bounds the jerk), the hull distance of every checked
pair >= the margin at every command, and an independent full-mesh check
(pybullet kinematics + coal on the URDF meshes, anyteleop_motion.verify) on a
subsample of the commands.
"""
from __future__ import annotations

import zlib

import numpy as np
import pytest

from anyteleop_core.transforms import matrix_to_quat, so3_exp
from anyteleop_motion.generator import DEVIATION, HOLDING, STALE_STATE, STOPPING, TRACKING, MotionGenerator
from anyteleop_motion.targets import TargetRejected
from anyteleop_motion.verify import MeshCollisionChecker

ROBOTS = ['ur5_allegro', 'ur10_allegro', 'xarm7_allegro', 'panda_gripper', 'iiwa_inspire', 'floating_allegro']


class Run:
    """Drives a generator cycle by cycle on a virtual clock and records the command stream."""

    def __init__(self, gen: MotionGenerator, q0=None, t0: float = 1000.0) -> None:
        self.g = gen
        self.now = t0
        gen.start(gen.robot.home if q0 is None else q0)
        self.Q, self.V, self.A, self.modes, self.accepted = [], [], [], [], []
        self.rejections = 0

    def wrist(self, T, stamp=None) -> None:
        try:
            self.g.set_wrist_target(T[:3, 3], matrix_to_quat(T[:3, :3]), self.now if stamp is None else stamp,
                                    self.now)
        except TargetRejected:
            self.rejections += 1

    def hand(self, q) -> None:
        r = self.g.robot
        self.g.set_hand_target([r.joint_names[i] for i in r.hand_idx], q, self.now)

    def step(self):
        self.now += self.g.dt
        c = self.g.step(self.now)
        self.Q.append(c.state.q.copy())
        self.V.append(c.state.v.copy())
        self.A.append(c.state.a.copy())
        self.modes.append(c.mode)
        self.accepted.append(c.accepted)
        return c

    def arrays(self):
        return np.array(self.Q), np.array(self.V), np.array(self.A)


def check_limits(run: Run) -> None:
    r, dt = run.g.robot, run.g.dt
    Q, V, A = run.arrays()
    assert np.all(np.isfinite(Q)) and np.all(np.isfinite(V)) and np.all(np.isfinite(A)), 'NaN in the commands'
    assert np.all(Q >= r.lower - 1e-9) and np.all(Q <= r.upper + 1e-9), 'position limit'
    assert np.all(np.abs(V) <= r.v_max * (1 + 1e-9) + 1e-12), 'velocity limit'
    assert np.all(np.abs(A) <= r.a_max * (1 + 1e-9) + 1e-12), 'acceleration limit'
    # finite differences of the positions are averages of v, a, j over the cycles
    assert np.all(np.abs(np.diff(Q, axis=0)) / dt <= r.v_max * (1 + 1e-6) + 1e-9), 'velocity (finite differences)'
    assert np.all(np.abs(np.diff(Q, 2, axis=0)) / dt ** 2 <= r.a_max * (1 + 1e-6) + 1e-6), 'acceleration (f.d.)'
    assert np.all(np.abs(np.diff(Q, 3, axis=0)) / dt ** 3 <= r.j_max * (1 + 1e-6) + 1e-3), 'jerk (f.d.)'


def hull_min_clearance(gen: MotionGenerator, Q: np.ndarray) -> np.ndarray:
    """Per command, the smallest hull distance minus that pair's margin (< 0: a margin is violated)."""
    out = np.empty(len(Q))
    for k, q in enumerate(Q):
        gen.collision.update(q)
        out[k] = (gen.collision.distances() - gen.collision.pair_margin).min()
    return out


def check_collisions(run: Run, every: int = 6, closest: int = 25) -> None:
    """Every pair keeps its own margin (``margin``; ``hand_obstacle_margin`` for hand links vs the scene)."""
    g = run.g
    Q, _, _ = run.arrays()
    hull = hull_min_clearance(g, Q)
    assert hull.min() >= 0.0, f'hull distance {hull.min():.5f} below a pair margin'
    # independent full-mesh check: every `every`-th command and the closest ones
    pick = sorted(set(range(0, len(Q), every)) | set(np.argsort(hull)[:closest].tolist()))
    margin_of: dict[tuple[str, str], float] = {}
    for names, m in zip(g.collision.pair_names(), g.collision.pair_margin):
        margin_of[names] = min(margin_of.get(names, np.inf), float(m))
    links = sorted(margin_of)
    margins = np.array([margin_of[x] for x in links])
    chk = MeshCollisionChecker(g.robot.urdf_path, g.collision.obstacles, g.robot.cfg.base_link)
    try:
        worst = np.inf
        for k in pick:
            d = chk.distances(dict(zip(g.robot.joint_names, Q[k])), links, exact_below=margins.max() + 0.005)
            worst = min(worst, float((d - margins).min()))
        assert worst >= 0.0, f'full-mesh distance {worst:.5f} below a pair margin'
    finally:
        chk.close()


def adversarial(run: Run, n: int, seed: int) -> None:
    """Random targets jumping every cycle: in a big box, inside the table, inside the robot, far
    outside the reach, NaN; random hand targets beyond the hand limits."""
    r = run.g.robot
    rng = np.random.default_rng(seed)
    T0 = r.ee_pose(r.home)
    for k in range(n):
        phase = (k // 150) % 5
        T = np.eye(4)
        T[:3, :3] = so3_exp(rng.normal(0, 1.5, 3)) @ T0[:3, :3]
        if phase == 0:
            T[:3, 3] = rng.uniform([-1, -1, -0.3], [1.2, 1, 1.2])
        elif phase == 1:                                   # inside the table
            T[:3, 3] = T0[:3, 3] + rng.normal(0, 0.1, 3)
            T[2, 3] = rng.uniform(-0.2, 0.0)
        elif phase == 2:                                   # inside the robot (its base, its own links)
            T[:3, 3] = rng.normal(0, 0.05, 3) + [0, 0, rng.uniform(0.0, 0.4)]
        elif phase == 3:                                   # far outside the reach
            p = rng.normal(0, 1, 3)
            T[:3, 3] = p / np.linalg.norm(p) * 3
        else:                                              # malformed inputs between valid ones
            T[:3, 3] = T0[:3, 3] + rng.normal(0, 0.1, 3)
            if k % 2:
                T[0, 3] = np.nan
        run.wrist(T)
        if len(r.hand_idx) and k % 4 == 0:
            run.hand(rng.uniform(r.lower[r.hand_idx] - 0.3, r.upper[r.hand_idx] + 0.3))
        run.step()


@pytest.mark.slow
@pytest.mark.parametrize('robot', ROBOTS)
def test_adversarial_targets_never_violate_limits_or_margin(robot, make_generator):
    run = Run(make_generator(robot))
    adversarial(run, 1500, seed=zlib.crc32(robot.encode()))
    assert run.rejections > 50                              # the NaN targets were refused, not followed
    check_limits(run)
    check_collisions(run)


@pytest.mark.slow
@pytest.mark.parametrize('robot', ['ur5_allegro', 'xarm7_allegro', 'floating_allegro'])
def test_safety_filter_alone_keeps_the_margin(robot, make_generator):
    """Without the IK's collision rows the targets drive into the table and the robot itself;
    only the braking-trajectory verification stands between them and a collision."""
    gen = make_generator(robot)
    gen.collision_limit.influence = -1.0                   # no collision rows in the QP
    run = Run(gen)
    adversarial(run, 1200, seed=7)
    assert gen.filter.stats.rejected['collision'] > 0       # the filter had work to do
    check_limits(run)
    check_collisions(run)


def circle(T0, t, radius=0.1, freq=0.25):
    T = T0.copy()
    w = 2 * np.pi * freq
    T[:3, 3] = T0[:3, 3] + radius * np.array([np.sin(w * t), np.cos(w * t) - 1, 0.0])
    T[:3, :3] = so3_exp([0, 0, 0.3 * np.sin(w * t)]) @ T0[:3, :3]
    return T


@pytest.mark.parametrize('robot', ['ur5_allegro', 'xarm7_allegro'])
def test_tracking_a_smooth_reference(robot, make_generator):
    """A 0.1 m circle at 0.157 m/s with a +-0.3 rad wrist rotation, sampled at 30 Hz.
    Measured (docs/motion.md): median error about 2-3 mm, p95 about 4 mm, lag under 20 ms."""
    gen = make_generator(robot)
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    errors, pos, ref = [], [], []
    next_input = 0.0
    for _ in range(int(10 / gen.dt)):
        t = run.now - t0
        if t >= next_input:
            run.wrist(circle(T0, t))
            next_input += 1 / 30
        c = run.step()
        if t > 3.0:
            T = gen.robot.ee_pose(c.state.q)
            R = circle(T0, run.now - t0)
            errors.append(np.linalg.norm(T[:3, 3] - R[:3, 3]))
            pos.append(T[:3, 3])
            ref.append(R[:3, 3])
    errors = np.array(errors)
    assert np.median(errors) < 0.005 and np.percentile(errors, 95) < 0.010, \
        (np.median(errors), np.percentile(errors, 95))
    P, Rf = np.array(pos), np.array(ref)
    lags = range(-12, 13)
    cost = [np.mean(np.linalg.norm(P[max(k, 0):len(P) + min(k, 0)] - Rf[max(-k, 0):len(Rf) - max(k, 0)], axis=1))
            for k in lags]
    lag_s = list(lags)[int(np.argmin(cost))] * gen.dt
    assert abs(lag_s) <= 0.05, lag_s
    check_limits(run)


def test_jittery_25hz_input_gives_a_smooth_120hz_output(make_generator):
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    rng = np.random.default_rng(2)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    next_input = 0.0
    inputs, outputs = [], []
    for _ in range(int(6 / gen.dt)):
        t = run.now - t0
        if t >= next_input:
            T = circle(T0, t, radius=0.08, freq=0.3)
            T[:3, 3] += rng.normal(0, 0.002, 3)                 # 2 mm detection noise
            run.wrist(T, stamp=run.now - rng.uniform(0.0, 0.015))   # and stamp jitter
            inputs.append(T[:3, 3])
            next_input += 1 / 25 + rng.uniform(-0.012, 0.012)  # 25 Hz +- 12 ms
        c = run.step()
        outputs.append(gen.robot.ee_pose(c.state.q)[:3, 3])
    check_limits(run)                                           # jerk within the limit, at 120 Hz
    assert run.modes.count(TRACKING) > 0.95 * len(run.modes)
    # smoother than the input: the hand root's mean acceleration (second differences) is below the
    # one of the noisy input stream (measured: about 2.6 vs 5 m/s^2; the circle itself needs 0.23)
    out = np.array(outputs)
    inp = np.array(inputs)
    acc_out = np.linalg.norm(np.diff(out, 2, axis=0), axis=1).mean() / gen.dt ** 2
    acc_in = np.linalg.norm(np.diff(inp, 2, axis=0), axis=1).mean() * 25 ** 2
    assert acc_out < 0.8 * acc_in, (acc_out, acc_in)


def test_stale_target_stops_within_timeout_plus_braking_and_resumes(make_generator):
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    for k in range(int(2 / gen.dt)):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, radius=0.1, freq=0.5))
        run.step()
    last_target = gen.wrist_gate.last.received
    assert np.abs(run.V[-1]).max() > 0.05                          # moving when the targets stop
    brake = None
    stop_time = None
    for _ in range(int(1.5 / gen.dt)):
        c = run.step()
        if c.mode == STOPPING and brake is None:
            brake = gen.filter.fallback.duration
        if stop_time is None and not np.any(c.state.v) and not np.any(c.state.a):
            stop_time = run.now
    assert brake is not None and stop_time is not None
    timeout = gen.motion.safety.target_timeout_s
    assert stop_time - last_target <= timeout + brake + 2 * gen.dt, (stop_time - last_target, brake)
    assert stop_time - last_target >= timeout                       # it kept going until the timeout
    assert run.modes[-1] == HOLDING
    hold = run.Q[-1].copy()
    for _ in range(30):
        run.step()
    assert np.array_equal(run.Q[-1], hold)                          # holds still
    # resume smoothly
    t1 = run.now
    for k in range(int(1.5 / gen.dt)):
        if k % 4 == 0:
            T = circle(T0, run.now - t1)
            run.wrist(T)
        run.step()
    assert run.modes[-1] == TRACKING
    assert np.abs(np.array(run.Q[-1]) - hold).max() > 1e-3
    check_limits(run)                                               # across stop and resume


def test_startup_from_the_measured_state_without_a_jump(make_generator):
    gen = make_generator('xarm7_allegro')
    q0 = gen.robot.clip(gen.robot.home + 0.1)
    run = Run(gen, q0=q0)
    run.wrist(gen.robot.ee_pose(gen.robot.home))
    c = run.step()
    assert np.abs(c.state.q - q0).max() < gen.robot.v_max.max() * gen.dt
    check_limits(run)
    with pytest.raises(RuntimeError, match='start'):
        make_generator('xarm7_allegro').step(0.0)


def test_far_joint_state_holds_and_reports_then_resumes(make_generator):
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    for k in range(120):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, freq=0.5))
        run.step()
    measured = run.Q[-1].copy()
    measured[1] += 0.4                                              # the shoulder is somewhere else
    assert gen.set_measured(measured)
    for k in range(120):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, freq=0.5))
        run.step()
    assert run.modes[-1] == DEVIATION
    assert not np.any(run.V[-1])                                    # braked to a stop and holds
    assert not gen.set_measured(run.Q[-1])                          # back near the command
    for k in range(60):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, freq=0.5))
        run.step()
    assert run.modes[-1] == TRACKING
    check_limits(run)


def test_unreachable_targets_go_to_the_closest_feasible_pose(make_generator):
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    # inside the table: the hand goes down as far as the margins allow, above the target's x, y
    T = T0.copy()
    T[:3, 3] = [T0[0, 3], T0[1, 3], -0.2]
    for k in range(int(4 / gen.dt)):
        if k % 4 == 0:
            run.wrist(T)
        run.step()
    q = run.Q[-1]
    ee = gen.robot.ee_pose(q)[:3, 3]
    assert np.linalg.norm(ee[:2] - T[:2, 3]) < 0.03
    gen.collision.update(q)
    d = gen.collision.distances()
    table = np.array([p.link2 == 'table' for p in gen.collision.pairs])
    c = gen.motion.collision
    clearance = d[table] - gen.collision.pair_margin[table]      # the hand's links: hand_obstacle_margin
    assert 0.0 <= clearance.min() <= c.qp_buffer + 0.01
    # far outside the workspace: clamped into the box, the hand ends at the closest box point it reaches
    far = T0.copy()
    far[:3, 3] = [5.0, 0.0, 0.3]
    for k in range(int(4 / gen.dt)):
        if k % 4 == 0:
            run.wrist(far)
        run.step()
    ee = gen.robot.ee_pose(run.Q[-1])[:3, 3]
    assert gen.wrist_gate.last.clamped
    assert abs(ee[0] - gen.motion.workspace.max[0]) < 0.05
    check_limits(run)
    check_collisions(run, every=20)


def test_nan_targets_are_rejected_and_leave_the_state_alone(make_generator):
    gen = make_generator('panda_gripper')
    run = Run(gen)
    before = gen.wrist_gate.last
    with pytest.raises(TargetRejected, match='non_finite'):
        gen.set_wrist_target([np.nan, 0, 0], [0, 0, 0, 1], run.now, run.now)
    with pytest.raises(TargetRejected, match='non_finite'):
        gen.set_hand_target(['panda_finger_joint1'], [np.inf], run.now)
    assert gen.wrist_gate.last is before
    for _ in range(10):
        run.step()
    assert run.modes[-1] == HOLDING and np.allclose(run.Q[-1], gen.robot.home)


@pytest.mark.parametrize('robot', ['ur5_allegro', 'iiwa_inspire'])
def test_finger_collision_option_keeps_the_fingers_apart(robot, make_generator):
    from anyteleop_core.robots import load_robot_config
    from anyteleop_motion.config import load_motion_config
    cfg = load_robot_config(robot)
    mc = load_motion_config(cfg)
    mc.collision.finger_collision = True
    gen = make_generator(cfg, mc)
    fingers = np.array([p.fingers for p in gen.collision.pairs])
    assert fingers.sum() > 50
    assert np.all(gen.collision.pair_margin[fingers] == mc.collision.finger_margin)
    run = Run(gen)
    r = gen.robot
    rng = np.random.default_rng(11)
    for k in range(600):
        if k % 3 == 0:                                   # fingers jumping between extremes
            run.hand(np.where(rng.random(len(r.hand_idx)) < 0.5, r.lower[r.hand_idx], r.upper[r.hand_idx]))
        run.step()
    check_limits(run)
    Q, _, _ = run.arrays()
    for q in Q[::3]:
        gen.collision.update(q)
        d = gen.collision.distances()
        assert np.all(d >= gen.margin - 1e-9)            # per pair (finger pairs: finger_margin)
    # the fingers did move (they are not frozen by the constraint)
    assert np.ptp(Q[:, r.hand_idx], axis=0).max() > 0.5


def test_start_from_a_measured_state_just_outside_a_limit_commands_inside_it(make_generator):
    """pybullet reports the Allegro thumb at 0.26299999 for a lower limit of 0.263: the first
    command (the start state at rest) must still be inside the limits."""
    gen = make_generator('ur5_allegro')
    q = gen.robot.home.copy()
    j = gen.joint_names.index('joint_12.0')
    q[j] = gen.robot.lower[j] - 8e-9
    gen.start(q)
    cmd = gen.step(0.0)
    assert np.all(cmd.state.q >= gen.robot.lower) and np.all(cmd.state.q <= gen.robot.upper)
    assert abs(cmd.state.q[j] - gen.robot.lower[j]) < 1e-6


def test_one_future_stamped_target_does_not_stop_tracking(make_generator):
    """A wrist target stamped one hour ahead is rejected (stamp_in_future) and not remembered: the
    correctly stamped targets after it are tracked (it used to latch every later one as out_of_order)."""
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    with pytest.raises(TargetRejected, match='stamp_in_future'):
        gen.set_wrist_target(T0[:3, 3], matrix_to_quat(T0[:3, :3]), run.now + 3600.0, run.now)
    for k in range(120):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, freq=0.5))
        run.step()
    assert run.rejections == 0
    assert run.modes[-1] == TRACKING
    check_limits(run)


def test_stale_joint_states_brake_to_a_hold_and_resume_from_the_measured_state(make_generator):
    """Joint states that stop arriving (the simulator paused) brake the command to a hold within the
    braking distance after ``state_timeout_s``; when they return, motion resumes from the measured state
    without a jump."""
    gen = make_generator('ur5_allegro')
    run = Run(gen)
    T0 = gen.robot.ee_pose(gen.robot.home)
    t0 = run.now
    timeout = gen.motion.safety.state_timeout_s
    assert 0 < timeout <= 0.2
    for k in range(240):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, radius=0.1, freq=0.5))
        gen.set_measured(gen.state.q, run.now)                   # the robot follows the command
        run.step()
    assert np.abs(run.V[-1]).max() > 0.05
    last_state, q_at_loss = run.now, run.Q[-1].copy()
    n_before = len(run.Q)
    for k in range(int(1.5 / gen.dt)):                          # joint states stop for 1.5 s; targets go on
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, radius=0.1, freq=0.5))
        run.step()
    assert run.modes[-1] == STALE_STATE
    assert not np.any(run.V[-1]) and not np.any(run.A[-1])          # braked to rest, holds
    Q = np.array(run.Q[n_before:])
    v0, a = np.abs(run.V[n_before - 1]), gen.robot.a_max
    # motion after the loss: what it travelled in the timeout plus a braking distance from its speed
    allowed = v0 * (timeout + 2 * gen.dt) + gen.robot.v_max * gen.robot.v_max / (2 * a) + 1e-6
    assert np.all(np.abs(Q - q_at_loss) <= allowed)
    held = run.Q[-1].copy()
    assert run.now - last_state > timeout
    # joint states return (the robot stood where it was commanded): tracking resumes from there
    for k in range(180):
        if k % 4 == 0:
            run.wrist(circle(T0, run.now - t0, radius=0.1, freq=0.5))
        gen.set_measured(held if k == 0 else gen.state.q, run.now)
        run.step()
    assert run.modes[-1] == TRACKING
    check_limits(run)                                               # across stop, hold and resume


def test_the_ur5_allegro_reaches_the_scripted_lateral_grasp_of_the_relocate_can(make_generator):
    """The hand's links keep ``hand_obstacle_margin`` from the table (the ring finger is 7 mm above it at the
    sim's scripted grasp) and the thumb may close next to wrist_3_link (a pair that cannot collide): the
    generator brings the palm to the scripted grasp pose and the hand into the power grasp."""
    from anyteleop_core.grasps import LATERAL, lateral_pick
    gen = make_generator('ur5_allegro')
    c = gen.motion.collision
    assert c.hand_obstacle_margin == 0.003 < c.margin
    hand_table = np.array([p.scene and p.link1.startswith(('link_', 'palm')) for p in gen.collision.pairs])
    assert hand_table.any() and np.all(gen.collision.pair_margin[hand_table] == c.hand_obstacle_margin)
    assert np.all(gen.collision.pair_margin[~hand_table] >= c.finger_margin)
    assert ('wrist_3_link', 'link_13.0') not in gen.collision.pair_names()
    ways = {w.name: w for w in lateral_pick(np.array([0.5, 0.0, 0.06]), 0.03, LATERAL, np.array([0.0, 1.0, 0.0]))}
    r = gen.robot
    names = [r.joint_names[i] for i in r.hand_idx]
    power = {'joint_12.0': 1.4, 'joint_13.0': 0.3, 'joint_14.0': 1.0, 'joint_15.0': 1.0}   # the sim's 'power'
    for k in (1, 2, 3, 5, 6, 7, 9, 10, 11):
        power[f'joint_{k}.0'] = (1.2, 1.0, 1.0)[(k - 1) % 4]
    run = Run(gen)
    for name, seconds, posture in (('above', 3.0, {}), ('pregrasp', 1.5, {}), ('reach', 1.5, {}),
                                   ('close', 2.0, power)):
        w = ways[name]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = w.rotation, w.position
        for k in range(int(seconds / gen.dt)):
            if k % 4 == 0:
                run.wrist(T)
                run.hand(np.array([posture.get(n, 0.0) for n in names]))
            run.step()
    check_limits(run)
    check_collisions(run, every=20)
    q = run.Q[-1]
    ee = gen.robot.ee_pose(q)
    assert np.linalg.norm(ee[:3, 3] - T[:3, 3]) < 0.008
    got = dict(zip(names, q[r.hand_idx]))
    assert abs(got['joint_12.0'] - 1.4) < 0.05 and abs(got['joint_13.0'] - 0.3) < 0.05
