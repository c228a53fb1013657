"""The synthetic operator in the loop (pure): inverse wrist mapping, phase postures, human limits, correction."""
import numpy as np
import pytest

from anyteleop_core.grasps import LATERAL, grasp_offset
from anyteleop_core.transforms import make_transform, rotation_angle_deg, so3_exp, so3_log
from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.operator_model import HumanLimits, OperatorModel
from anyteleop_detection.synthetic.task_plans import PHASE_POSTURES, Observation, RelocatePlan
from anyteleop_retargeting.wrist_mapping import WristMapper, WristMappingConfig

DT = 1 / 30
CAN = np.array([0.5, 0.02, 0.06])
TARGET = np.array([0.42, 0.12, 0.22])
#: the operator's hand 0.5 m in front of the camera, palm to it (camera optical frame)
T_OP0 = make_transform(so3_exp(np.array([0.0, np.pi / 2, 0.0])), [0.0, 0.05, 0.5])


def robot_home():
    return make_transform(LATERAL, [0.45, -0.15, 0.25])


class KinematicWorld:
    """A robot hand that follows the retargeting's wrist mapping with a lag and an offset error (what it
    did differs from what was commanded), and a can that follows the palm once the power grasp closed."""

    def __init__(self, bias=(0.0, 0.0, 0.0), lag_s=0.15):
        self.mapper = WristMapper(WristMappingConfig(home_position=(0.45, -0.15, 0.25), home_rpy=(0, 0, 0)))
        self.mapper.home = robot_home()
        self.hand = robot_home()
        self.can = make_transform(np.eye(3), CAN)
        self.bias, self.lag = np.asarray(bias), lag_s
        self.held = False

    def step(self, cmd, phase):
        T = self.mapper.map(cmd.T_op_wrist)
        k = min(DT / self.lag, 1.0)
        p = self.hand[:3, 3] + k * (T[:3, 3] + self.bias - self.hand[:3, 3])
        R = self.hand[:3, :3] @ so3_exp(k * so3_log(self.hand[:3, :3].T @ T[:3, :3]))
        self.hand = make_transform(R, p)
        if phase == 'close':
            self.held = True
        if self.held:
            self.can = make_transform(np.eye(3), self.hand[:3, :3] @ grasp_offset(0.03) + self.hand[:3, 3])

    def observe(self, t):
        ok = np.linalg.norm(self.can[:3, 3] - TARGET) < 0.03
        return Observation(t, self.hand.copy(), {'can': self.can.copy(), 'target': make_transform(None, TARGET)}, ok)


def run(seed=0, bias=(0.0, 0.0, 0.0), seconds=25.0, limits=None):
    world = KinematicWorld(bias)
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, limits, seed=seed)
    log = []
    t = 0.0
    while t < seconds:
        cmd = op.step(t, world.observe(t), DT)
        world.step(cmd, cmd.goal.phase if cmd.goal else '')
        log.append(cmd)
        if cmd.goal is not None and cmd.goal.done:
            break
        t += DT
    return op, world, log


def test_inverse_wrist_mapping_round_trip_within_1_mm():
    """operator hand -> robot hand target: the pose the operator picks maps to the goal within 1 mm / 0.1 deg."""
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig(scale=1.2)), T_OP0)
    rng = np.random.default_rng(1)
    for _ in range(10):
        seen = make_transform(so3_exp(rng.uniform(-1, 1, 3)), rng.uniform([0.3, -0.2, 0.1], [0.6, 0.2, 0.4]))
        goal = make_transform(so3_exp(rng.uniform(-1, 1, 3)), rng.uniform([0.3, -0.2, 0.1], [0.6, 0.2, 0.4]))
        T_op = op.target(Observation(0.0, seen), type('G', (), {'pose': goal})())
        # the retargeting's mapper anchored at the same moment takes that operator pose to the goal
        m = WristMapper(WristMappingConfig(scale=1.2))
        m.anchor(op.T, seen)
        got = m.map(T_op)
        assert np.linalg.norm(got[:3, 3] - goal[:3, 3]) < 1e-3
        assert rotation_angle_deg(got[:3, :3], goal[:3, :3]) < 0.1


def test_relocate_plan_solves_the_kinematic_task_with_each_phase_posture():
    op, world, log = run()
    assert log[-1].goal.done, f'not solved; last phase {log[-1].goal.phase}'
    phases = [c.goal.phase for c in log if c.goal is not None]
    for name in ('above', 'pregrasp', 'reach', 'thumb_in', 'close', 'lift', 'carry'):
        assert name in phases
    posture = {c.goal.phase: c.goal.posture for c in log if c.goal is not None}
    assert posture['above'] == posture['reach'] == 'open'
    assert posture['thumb_in'] == 'thumb_in' and posture['close'] == 'power_grasp' == posture['carry']
    # at the end of each phase the fingers have (nearly) reached the phase's posture
    last = {}
    for c in log:
        if c.goal is not None:
            last[c.goal.phase] = c.angles
    for name in ('reach', 'close', 'lift'):
        assert np.abs(last[name] - hm.preset(posture[name])).max() < 0.05
    assert op.plan.regrasps == 0


@pytest.mark.parametrize('name', PHASE_POSTURES)
def test_every_phase_posture_is_a_hand_preset(name):
    assert hm.preset(name).shape == (hm.NUM_JOINTS,)


def test_correction_from_what_the_robot_did():
    """A robot that lands 3 cm off what the mapping commands: the operator still brings the can home."""
    op, world, log = run(bias=(0.03, -0.02, 0.0))
    assert log[-1].goal.done
    # it had to move its own hand away from the commanded-mapping answer to make up for the offset
    assert np.linalg.norm(world.can[:3, 3] - TARGET) < 0.03


def test_human_limits_speed_reaction_tremor_and_seeds():
    op, _, log = run(seed=4)
    p = np.array([c.T_op_wrist[:3, 3] for c in log])
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / DT
    assert v.max() < 0.6 + 0.1          # the tremor adds a little to the 0.6 m/s of the intended motion
    assert 0.15 <= op.reaction_s <= 0.25
    first = next(i for i, c in enumerate(log) if c.goal is not None)
    assert 0.15 <= first * DT + 1e-9 and first * DT <= 0.25 + DT
    # tremor: the shown hand wobbles around the intended one by about a millimetre
    still = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, seed=2)
    wob = np.array([still.step(i * DT, None, DT).T_op_wrist[:3, 3] for i in range(300)]) - T_OP0[:3, 3]
    assert 0.0002 < np.linalg.norm(wob, axis=1).mean() < 0.004
    # seeded: the same seed gives the same operator, another seed another one
    a = [c.T_op_wrist for c in run(seed=4)[2]]
    assert all(np.array_equal(x, y) for x, y in zip(a, [c.T_op_wrist for c in log]))
    assert run(seed=5)[0].reaction_s != op.reaction_s


def test_a_dropped_can_is_grasped_again():
    world = KinematicWorld()
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, seed=0)
    t, dropped = 0.0, False
    while t < 40.0:
        cmd = op.step(t, world.observe(t), DT)
        phase = cmd.goal.phase if cmd.goal else ''
        if phase == 'lift' and not dropped:            # the can slips out and falls back to the table
            world.held, dropped = False, True
            world.can = make_transform(np.eye(3), CAN + [0.03, 0.0, 0.0])
        world.step(cmd, phase)
        if cmd.goal is not None and cmd.goal.done:
            break
        t += DT
    assert dropped and op.plan.regrasps == 1 and cmd.goal.done


@pytest.mark.parametrize('push_m, regrasps', [(0.02, 0), (0.06, 1)])
def test_a_can_pushed_away_while_closing_is_grasped_where_it_is_now(push_m, regrasps):
    """The closing hand pushes the can ``push_m`` along the fingers: 2 cm it keeps closing on it (no re-grasp),
    6 cm (more than ``pushed_m``) it opens, backs off up and picks the can where it lies now, from ``above``
    (not from ``high``), and the task is done."""
    world = KinematicWorld()
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, seed=0)
    t, pushed, phases = 0.0, False, []
    while t < 40.0:
        cmd = op.step(t, world.observe(t), DT)
        phase = cmd.goal.phase if cmd.goal else ''
        if phase == 'thumb_in' and not pushed:
            world.can = make_transform(np.eye(3), CAN + [push_m, 0.0, 0.0])
            pushed = True
        if not phases or phases[-1] != phase:
            phases.append(phase)
        world.step(cmd, phase)
        if cmd.goal is not None and cmd.goal.done:
            break
        t += DT
    assert pushed and op.plan.regrasps == regrasps and cmd.goal.done
    if regrasps:
        i = phases.index('release')
        assert phases[i - 1] == 'thumb_in' and phases[i + 1] == 'above' and 'high' not in phases[i:]
    else:
        assert 'release' not in phases


@pytest.mark.parametrize('kw', [{'reaction_range_s': (0.3, 0.1)}, {'max_speed_m_s': 0.0}, {'gain': -1.0},
                                {'reach_min': (0, 0, 0)}])
def test_bad_limits(kw):
    with pytest.raises(ValueError):
        HumanLimits(**kw)


def test_non_positive_dt_is_an_error():
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0)
    with pytest.raises(ValueError, match='dt'):
        op.step(0.0, None, 0.0)


def test_the_hand_stays_in_its_reach_box_and_holds_still_while_closing():
    lim = HumanLimits(reach_min=(-0.05, -0.05, 0.45), reach_max=(0.05, 0.05, 0.55))
    op, world, log = run(limits=lim, seconds=8.0)
    p = np.array([c.T_op_wrist[:3, 3] for c in log])
    assert np.all(p >= np.array(lim.reach_min) - 0.005) and np.all(p <= np.array(lim.reach_max) + 0.005)
    # unconstrained, the same operator leaves that box (the box is what held it)
    free = np.array([c.T_op_wrist[:3, 3] for c in run(seconds=8.0)[2]])
    assert np.any(free < np.array(lim.reach_min) - 0.01) or np.any(free > np.array(lim.reach_max) + 0.01)
    # closing the fingers on the can, holding its place: the intended wrist does not move (only the tremor shows)
    _, _, log = run(limits=HumanLimits(hold_place_while_closing=True))
    closing = np.array([c.T_op_wrist[:3, 3] for c in log if c.goal is not None and c.goal.steady])
    assert len(closing) > 10 and np.ptp(closing, axis=0).max() < 0.006


@pytest.mark.parametrize('hold, corrected', [(False, True), (True, False)])
def test_a_hand_estimate_that_slides_while_closing_is_corrected(hold, corrected):
    """The hand estimate slides 3 cm along the fingers as the hand closes (as MediaPipe's does from some
    views): the operator keeps the robot hand at the grasp (within the deadband); holding its wrist's place
    (``hold_place_while_closing``) it lets the robot hand slide off."""
    from anyteleop_detection.synthetic.task_plans import Tolerance

    class Sliding(KinematicWorld):
        def step(self, cmd, phase):
            if phase in ('close', 'settle', 'lift'):
                cmd = type(cmd)(cmd.t, cmd.T_op_wrist.copy(), cmd.angles, cmd.goal)
                cmd.T_op_wrist[:3, 3] += cmd.T_op_wrist[:3, :3] @ [0.0, 0.0, 0.03]
            super().step(cmd, phase)

    world = Sliding()
    plan = RelocatePlan('can', 0.03, tol=Tolerance(posture_s=2.5))     # 2.5 s to close the fingers
    op = OperatorModel(plan, WristMapper(WristMappingConfig()), T_OP0, HumanLimits(hold_place_while_closing=hold),
                       seed=0)
    t, err = 0.0, []
    while t < 25.0:
        cmd = op.step(t, world.observe(t), DT)
        phase = cmd.goal.phase if cmd.goal else ''
        world.step(cmd, phase)
        if phase == 'close':
            err.append(float(np.linalg.norm(world.hand[:3, 3] - cmd.goal.pose[:3, 3])))
        t += DT
    assert max(err) > 0.015                                   # the slide showed on the robot hand
    assert (err[-1] < op.limits.deadband_m + 0.002) == corrected


def test_an_untracked_hand_returns_to_the_centre_of_the_view():
    world = KinematicWorld()
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, seed=0)
    for i in range(60):                                        # 2 s of tracked operation
        op.step(i * DT, world.observe(i * DT), DT)
    away = np.linalg.norm(op.T[:3, 3] - T_OP0[:3, 3])
    for i in range(60, 150):                                   # 3 s with the hand shown as lost
        o = world.observe(i * DT)
        o.tracked = False
        op.step(i * DT, o, DT)
    assert away > 0.05 and np.linalg.norm(op.T[:3, 3] - T_OP0[:3, 3]) < 0.01


def test_settle_waits_until_the_robot_fingers_stop_closing():
    """The plan lifts only once the robot's measured fingers stopped moving (closed on the can), not after a
    fixed time: fingers still closing hold it in ``settle``."""
    plan = RelocatePlan('can', 0.03)
    world = KinematicWorld()
    t, f = 0.0, np.zeros(16)
    phase = ''
    objects = world.observe(0.0).objects
    while phase != 'settle' and t < 30.0:
        # a robot hand that is where the plan wants it
        phase = plan.update(Observation(t, g_pose(plan) if plan._steps else world.hand, objects, fingers=f)).phase
        t += DT
    assert phase == 'settle'
    t_settle = t
    while t < t_settle + 3.0:                           # fingers keep closing at 0.5 rad/s: still settling
        f = f + 0.5 * DT
        g = plan.update(Observation(t, g_pose(plan), objects, fingers=f))
        assert g.phase == 'settle'
        t += DT
    t_still = t
    while g.phase == 'settle':                          # they stop: the lift follows after fingers_s
        g = plan.update(Observation(t, g_pose(plan), objects, fingers=f))
        t += DT
    assert g.phase == 'lift' and plan.tol.fingers_s - DT / 2 <= t - t_still <= plan.tol.fingers_s + 3 * DT


def g_pose(plan):
    """The pose of the plan's current phase (a robot hand exactly there)."""
    return plan._steps[plan._k][1].copy()


def test_the_grasp_point_is_raised_by_height():
    low, high = RelocatePlan('can', 0.03), RelocatePlan('can', 0.03, height=0.008)
    o = KinematicWorld().observe(0.0)
    low.update(o)
    high.update(o)
    for (n1, T1, _), (n2, T2, _) in zip(low._steps, high._steps):
        assert n1 == n2 and np.allclose(T2[:3, 3] - T1[:3, 3], [0.0, 0.0, 0.008])


def test_careful_near_the_object():
    """Reaching in, closing the fingers, lifting and carrying the can (also with a robot hand that stops 5 mm
    above the grasp, as at a table margin) the operator moves its hand at most ``careful_speed_m_s``."""
    class Floor(KinematicWorld):
        def step(self, cmd, phase):
            super().step(cmd, phase)
            floor = 0.080                                 # 5 mm above the grasp's palm height
            self.hand[2, 3] = max(self.hand[2, 3], floor)

    lim = HumanLimits()
    world = Floor()
    op = OperatorModel(RelocatePlan('can', 0.03), WristMapper(WristMappingConfig()), T_OP0, lim, seed=0)
    t, log = 0.0, []
    while t < 16.0:
        cmd = op.step(t, world.observe(t), DT)
        world.step(cmd, cmd.goal.phase if cmd.goal else '')
        log.append((cmd.goal.phase if cmd.goal else '', op.T.copy()))
        t += DT
    careful = [T for ph, T in log if ph in ('reach', 'thumb_in', 'close', 'settle', 'lift', 'carry')]
    v = np.linalg.norm(np.diff([T[:3, 3] for T in careful], axis=0), axis=1) / DT
    assert len(careful) > 30 and v.max() <= lim.careful_speed_m_s + 1e-9
    assert v.max() > 0.5 * lim.careful_speed_m_s           # it did move there
    assert 'lift' in [ph for ph, _ in log]


def test_lifting_and_carrying_are_slow_and_gentle():
    """Holding the can (``lift``, ``carry``) the operator's hand moves at most ``holding_speed_m_s`` and its
    speed changes by at most ``holding_accel_m_s2``; reaching in, it is faster than that."""
    lim = HumanLimits(tremor_m=0.0, tremor_deg=0.0)       # the hand as shown: no tremor on it
    _, _, log = run(limits=lim)
    assert log[-1].goal.done
    T = np.array([c.T_op_wrist[:3, 3] for c in log])
    phases = [c.goal.phase if c.goal else '' for c in log]
    v = np.diff(T, axis=0) / DT                         # v[i]: the step into log[i + 1]
    held = np.array([ph in ('lift', 'carry') for ph in phases[1:]])
    speed = np.linalg.norm(v, axis=1)
    assert held.sum() > 30 and speed[held].max() <= lim.holding_speed_m_s + 1e-9
    assert speed[held].max() > 0.8 * lim.holding_speed_m_s              # it did move at that speed
    both = held[1:] & held[:-1]
    dv = np.linalg.norm(np.diff(v, axis=0), axis=1)[both] / DT
    assert dv.max() <= lim.holding_accel_m_s2 + 1e-6
    reach = np.array([ph == 'reach' for ph in phases[1:]])
    assert speed[reach].max() > 1.5 * lim.holding_speed_m_s


@pytest.mark.parametrize('off_m, moves', [(0.004, False), (0.02, True)])
def test_an_error_inside_the_deadband_is_not_corrected(off_m, moves):
    """A robot hand 4 mm from a goal it cannot reach is left there (no pushing on into a table margin);
    20 mm away, the operator moves its hand by that much."""
    from anyteleop_detection.synthetic.task_plans import Goal
    goal = robot_home()

    class Hold:
        def update(self, obs):
            return Goal(goal.copy(), 'open', 'hold')

    op = OperatorModel(Hold(), WristMapper(WristMappingConfig()), T_OP0, seed=0)
    seen = goal.copy()
    seen[2, 3] += off_m                                 # the robot hand stays there, whatever the operator does
    for i in range(90):
        op.step(i * DT, Observation(i * DT, seen.copy()), DT)
    moved = float(np.linalg.norm(op.T[:3, 3] - T_OP0[:3, 3]))
    assert (moved > 0.01) if moves else (moved == 0.0)


def test_the_wrist_turn_is_corrected_while_the_fingers_close():
    """The hand estimate turns 15 deg as the fingers close (as MediaPipe's does): the operator, holding its
    wrist's place, turns its hand back: the robot hand ends the close within the deadband of the grasp's turn."""
    from anyteleop_detection.synthetic.task_plans import Tolerance
    class Turning(KinematicWorld):
        def step(self, cmd, phase):
            if phase in ('close', 'settle', 'lift'):
                cmd = type(cmd)(cmd.t, cmd.T_op_wrist.copy(), cmd.angles, cmd.goal)
                cmd.T_op_wrist[:3, :3] = so3_exp(np.radians([0.0, 15.0, 0.0])) @ cmd.T_op_wrist[:3, :3]
            super().step(cmd, phase)

    world = Turning()
    plan = RelocatePlan('can', 0.03, tol=Tolerance(posture_s=2.5))     # 2.5 s to close the fingers
    op = OperatorModel(plan, WristMapper(WristMappingConfig()), T_OP0, seed=0)
    t, err = 0.0, {}
    while t < 25.0:
        cmd = op.step(t, world.observe(t), DT)
        phase = cmd.goal.phase if cmd.goal else ''
        world.step(cmd, phase)
        if phase == 'close':
            err.setdefault(phase, []).append(rotation_angle_deg(world.hand[:3, :3], cmd.goal.pose[:3, :3]))
        t += DT
    assert max(err['close']) > 5.0                   # the turn showed on the robot hand
    assert err['close'][-1] < op.limits.deadband_deg + 1.0


def test_the_pre_shape_turns_the_robot_thumb_in():
    """The ``thumb_in`` phase's posture (fingers open, the thumb across the palm) retargets to the robot's
    thumb_in (the Allegro's thumb rotation joint_12 near its 1.4 rad); the abducted thumb of ``pregrasp``
    and the open hand leave it at most 0.6 rad (ground-truth keypoints of the hand model through the retargeting)."""
    from anyteleop_core.hand import to_wrist_frame
    from anyteleop_retargeting.pipeline import HandInput, HandPipeline, HandTargets

    def thumb_rotation(posture):
        pipe = HandPipeline.for_robot('ur5_allegro')
        kw, _ = to_wrist_frame(hm.HandModel('right').keypoints(hm.preset(posture)), 'right')
        for i in range(10):
            out = pipe.process(HandInput(i * DT, 2, 'right', kw, [0.0, 0.0, 0.6], [0.0, 0.0, 0.0, 1.0]))
        assert isinstance(out, HandTargets)
        return float(out.q[pipe.joint_names.index('joint_12.0')])

    assert thumb_rotation('thumb_in') > 1.2
    assert thumb_rotation('pregrasp') < 0.6 and thumb_rotation('open') < 0.6


def _plan_at_reach():
    """A relocate plan whose robot hand went wherever it was asked, up to the first frame of ``reach``:
    (plan, the objects it sees, the time)."""
    plan = RelocatePlan('can', 0.03)
    objects = KinematicWorld().observe(0.0).objects
    t = 0.0
    while (plan.update(Observation(t, g_pose(plan) if plan._steps else robot_home(), objects)).phase != 'reach'
           and t < 30.0):
        t += DT
    return plan, objects, t


@pytest.mark.parametrize('short_m, moves_on', [(0.012, False), (0.005, True)])
def test_reach_ends_only_with_the_palm_at_the_grasp(short_m, moves_on):
    """``reach`` ends within ``grasp_position_m`` (8 mm) of the grasp, not the 15 mm of the other phases:
    a palm 12 mm short of the can stays in ``reach`` (until the phase's timeout), 5 mm short moves on."""
    plan, objects, t = _plan_at_reach()
    T = g_pose(plan)
    T[:3, 3] -= short_m * plan.approach                       # stopped short of the can, along the approach
    t_reach = t
    phases = set()
    while t < t_reach + 3.0:
        phases.add(plan.update(Observation(t, T, objects)).phase)
        t += DT
    assert ('thumb_in' in phases) == moves_on


@pytest.mark.parametrize('knocked_m, again', [(0.02, True), (0.005, False)])
def test_a_can_knocked_off_the_palm_is_reached_again_before_closing(knocked_m, again):
    """At the end of ``reach`` the can seen 2 cm beyond the palm's grasp (knocked as the palm came in): the reach
    goes on to the can where it is now, then the fingers close there; 5 mm: the fingers close at once."""
    plan, objects, t = _plan_at_reach()
    T_reach = g_pose(plan)
    objects['can'] = make_transform(np.eye(3), objects['can'][:3, 3] + knocked_m * plan.approach)
    phases, poses = [], [T_reach]
    t_reach = t
    while t < t_reach + 3.0:
        hand = poses[-1]                                         # the robot hand goes where it is asked
        g = plan.update(Observation(t, hand, objects))
        phases.append(g.phase)
        if g.phase == 'reach':
            poses.append(g.pose)
        t += DT
    assert 'thumb_in' in phases and 'close' in phases
    moved = np.linalg.norm(poses[-1][:3, 3] - T_reach[:3, 3])
    assert (plan.reaches_again == 1) == again
    assert moved == pytest.approx(knocked_m if again else 0.0, abs=1e-6)
    # the fingers close where the palm reached the can, and the lift starts from there
    k = [name for name, _, _ in plan._steps].index('close')
    assert np.allclose(plan._steps[k][1][:3, 3], poses[-1][:3, 3])


@pytest.mark.parametrize('short_m, moves_on', [(0.012, False), (0.005, True)])
def test_the_reach_stops_near_the_can_until_the_robot_hand_caught_up(short_m, moves_on):
    """With ``near_m`` the plan goes ``pregrasp`` -> ``near`` (``near_m`` before the grasp along the approach,
    open, careful, following the can as seen) -> ``reach``; ``near`` ends only with the robot hand within
    ``grasp_position_m`` (8 mm) of it: 12 mm short it stays (until the timeout), 5 mm short it moves on."""
    plan = RelocatePlan('can', 0.03, near_m=0.04)
    objects = KinematicWorld().observe(0.0).objects
    t, seen = 0.0, []
    while t < 30.0:
        g = plan.update(Observation(t, g_pose(plan) if plan._steps else robot_home(), objects))
        seen += [g.phase] if not seen or seen[-1] != g.phase else []
        if g.phase == 'near':
            break
        t += DT
    assert seen == ['high', 'above', 'pregrasp', 'near'] and g.posture == 'open' and g.careful
    names = [name for name, _, _ in plan._steps]
    T_near, T_reach = plan._steps[names.index('near')][1], plan._steps[names.index('reach')][1]
    assert np.allclose(T_reach[:3, 3] - T_near[:3, 3], 0.04 * plan.approach)
    assert np.allclose(T_near[:3, :3], T_reach[:3, :3])
    # the can seen 1 cm further along x: the near stop (the hand not at the can yet) follows it
    objects['can'] = make_transform(np.eye(3), objects['can'][:3, 3] + [0.01, 0.0, 0.0])
    plan.update(Observation(t, T_near, objects))
    assert np.allclose(g_pose(plan)[:3, 3], T_near[:3, 3] + [0.01, 0.0, 0.0])
    T = g_pose(plan)
    T[:3, 3] -= short_m * plan.approach                      # the robot hand still short of the stop
    t_near, phases = t, set()
    while t < t_near + 3.0:
        phases.add(plan.update(Observation(t, T, objects)).phase)
        t += DT
    assert ('reach' in phases) == moves_on
