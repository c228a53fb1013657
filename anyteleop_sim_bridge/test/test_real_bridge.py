"""Real-bridge logic: config errors, joint maps, conversion, clamping, limiting, braking, watchdog (pure)."""
import copy
import math

import numpy as np
import pytest
import yaml
from anyteleop_core.config import ConfigError
from anyteleop_core.paths import list_configs

from anyteleop_sim_bridge.commands import Rejection, TrajectoryPoint
from anyteleop_sim_bridge.real_bridge import (CommandForwarder, CommandLimiter, DriverState, RealConfigError,
                                              Watchdog, load_real_config, parse_real_config)

ARM = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint']
HAND = [f'joint_{k}.0' for k in range(16)]

CFG = {
    'robot': 'ur5_allegro',
    'command_timeout': 0.2,
    'state_timeout': 0.5,
    'max_deviation': 0.0,
    'controllers': [
        {'name': 'arm_controller', 'type': 'joint_trajectory',
         'joints': [{'driver': f'ur_{n}', 'project': n} for n in reversed(ARM)]},
        {'name': 'hand_controller', 'type': 'forward_position',
         'joints': [{'driver': f'h{k:02d}', 'project': n, 'scale': -1.0 if k == 0 else 1.0,
                     'offset': 0.1 if k == 1 else 0.0} for k, n in enumerate(HAND)]},
    ],
    'limits': {'elbow_joint': {'lower': -1.0, 'upper': 1.0}},
}


@pytest.fixture
def cfg():
    return parse_real_config(copy.deepcopy(CFG))


def _state(cfg, value=0.0):
    s = DriverState(cfg)
    names = [j.driver for c in cfg.controllers for j in c.joints]
    assert s.update(names, [value] * len(names), [], now=0.0) is None
    return s


def _state_at(cfg, q_project):
    """Driver joint states at project positions (one value per cfg.joint_names entry)."""
    s = DriverState(cfg)
    idx = {n: i for i, n in enumerate(cfg.joint_names)}
    names, pos = [], []
    for c in cfg.controllers:
        for j in c.joints:
            names.append(j.driver)
            pos.append(j.scale * float(q_project[idx[j.project]]) + j.offset)
    assert s.update(names, pos, [], now=0.0) is None
    return s


def test_provided_real_configs_load():
    assert {'ur5_allegro', 'xarm6_allegro', 'xarm7_allegro'} <= set(list_configs('real'))
    for name in list_configs('real'):
        c = load_real_config(name)
        mapped = {j.project for ctl in c.controllers for j in ctl.joints}
        assert mapped == set(c.joint_names), f'{name}: every project joint is mapped'
        assert {ctl.type for ctl in c.controllers} == {'joint_trajectory', 'forward_position'}


def test_topics_follow_ros2_control_names(cfg):
    assert cfg.controllers[0].topic == '/arm_controller/joint_trajectory'
    assert cfg.controllers[1].topic == '/hand_controller/commands'


@pytest.mark.parametrize('mutate, needle', [
    (lambda d: d['controllers'][0].update(type='effort'), "controllers[0].type: expected one of"),
    (lambda d: d['controllers'][0]['joints'][0].update(project='nope'), "'nope' is not a joint"),
    (lambda d: d['controllers'][1]['joints'][0].update(project='elbow_joint'), 'already mapped'),
    (lambda d: d['controllers'][1]['joints'][1].update(scale=0), 'scale: must not be 0'),
    (lambda d: d['limits'].update(nope={'lower': 0}), 'limits.nope'),
    (lambda d: d.update(command_timeout=-1), 'command_timeout: must be > 0'),
    (lambda d: d.pop('robot'), "missing key 'robot'"),
    (lambda d: d.update(extra=1), "unknown key(s) ['extra']"),
])
def test_config_errors_name_the_key(mutate, needle):
    d = copy.deepcopy(CFG)
    mutate(d)
    with pytest.raises(RealConfigError) as e:
        parse_real_config(d)
    assert needle in str(e.value)


@pytest.mark.parametrize('mutate, key, message', [
    # unknown keys
    (lambda d: d['controllers'][0].update(topics='/x'), 'controllers[0]', "unknown key(s) ['topics']"),
    (lambda d: d['controllers'][1]['joints'][2].update(sacle=2.0), 'controllers[1].joints[2]',
     "unknown key(s) ['sacle']"),
    (lambda d: d['limits']['elbow_joint'].update(uper=1.0), 'limits.elbow_joint', "unknown key(s) ['uper']"),
    # wrong types and values
    (lambda d: d['controllers'][1]['joints'][0].update(offset='zero'), 'controllers[1].joints[0].offset',
     'expected a number'),
    (lambda d: d['controllers'][0].update(time_from_start=float('nan')), 'controllers[0].time_from_start',
     'expected a finite number'),
    (lambda d: d.update(joint_states_topics=[1]), 'joint_states_topics', 'expected a list of strings'),
    (lambda d: d.update(max_deviation=-0.1), 'max_deviation', 'must be >= 0'),
    (lambda d: d.update(controllers={'name': 'x'}), 'controllers', 'expected a list'),
    # missing required keys
    (lambda d: d['controllers'][0]['joints'][0].pop('driver'), 'controllers[0].joints[0]', "missing key 'driver'"),
    (lambda d: d['controllers'][1].pop('type'), 'controllers[1]', "missing key 'type'"),
    (lambda d: d.pop('controllers'), '', "missing key 'controllers'"),
])
def test_config_errors_start_with_file_and_key(tmp_path, mutate, key, message):
    d = copy.deepcopy(CFG)
    mutate(d)
    p = tmp_path / 'real.yaml'
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(RealConfigError) as e:
        load_real_config(p)
    assert isinstance(e.value, ConfigError)
    assert str(e.value).startswith(f'{p}: {key}: ' if key else f'{p}: ') and message in str(e.value), str(e.value)


def test_one_joint_states_topic_without_a_list(tmp_path):
    assert parse_real_config({**copy.deepcopy(CFG), 'joint_states_topics': '/js'}).joint_states_topics == ['/js']


def test_commands_are_reordered_converted_and_clamped(cfg):
    fwd = CommandForwarder(cfg)
    names = ARM + HAND
    q = np.linspace(-0.5, 0.5, len(names))
    q[2] = 2.5                                      # elbow past the tightened limit 1.0
    at = np.array([q[names.index(n)] for n in cfg.joint_names])
    at[cfg.joint_names.index('elbow_joint')] = 1.0  # the robot stands at the command (no limiter step)
    out = fwd.convert(names, [TrajectoryPoint(0.01, q.tolist(), [0.1] * len(names))], _state_at(cfg, at))
    assert not isinstance(out, Rejection)
    arm, hand = out
    assert arm.controller.driver_names == [f'ur_{n}' for n in reversed(ARM)]
    expected_arm = [q[names.index(n)] for n in reversed(ARM)]
    expected_arm[arm.controller.driver_names.index('ur_elbow_joint')] = 1.0
    assert arm.positions[0] == pytest.approx(expected_arm)
    assert arm.times.tolist() == [0.01]
    assert fwd.clamped_total == 1
    assert hand.positions[0, 0] == pytest.approx(-q[6])          # scale -1
    assert hand.positions[0, 1] == pytest.approx(q[7] + 0.1)     # offset 0.1
    assert hand.velocities[0, 0] == pytest.approx(-0.1)          # velocities scaled, not offset


def test_a_hand_only_command_holds_the_arm_at_its_measured_position(cfg):
    fwd = CommandForwarder(cfg)
    at = np.array([0.3 if n in ARM else 0.4 for n in cfg.joint_names])
    out = fwd.convert(HAND, [TrajectoryPoint(0.0, [0.401] * 16)], _state_at(cfg, at))   # a step from rest
    arm, hand = out
    assert np.allclose(arm.positions, 0.3)
    assert np.allclose(hand.positions[0, 2:], 0.401)


def test_bad_commands_are_rejected(cfg):
    fwd = CommandForwarder(cfg)
    st = _state(cfg)
    assert fwd.convert(['bogus'], [TrajectoryPoint(0, [0.0])], st).reason == 'unknown_joint'
    assert fwd.convert(ARM, [TrajectoryPoint(0, [0.0] * 5)], st).reason == 'wrong_length'
    assert fwd.convert(ARM, [TrajectoryPoint(0, [math.nan] * 6)], st).reason == 'non_finite'


def test_max_deviation_refuses_a_jump(cfg):
    cfg.max_deviation = 0.2
    fwd = CommandForwarder(cfg)
    st = _state(cfg, 0.0)
    assert fwd.convert(ARM, [TrajectoryPoint(0, [0.1] * 6)], st) is not None
    res = fwd.convert(ARM, [TrajectoryPoint(0, [0.5] + [0.0] * 5)], st)
    assert isinstance(res, Rejection) and res.reason == 'far_from_state'


def test_driver_states_map_back_to_project_units(cfg):
    fwd = CommandForwarder(cfg)
    st = _state(cfg, 0.5)
    names, pos, _ = fwd.project_state(st)
    assert set(names) == set(ARM + HAND)
    assert pos[names.index('joint_0.0')] == pytest.approx(-0.5)
    assert pos[names.index('joint_1.0')] == pytest.approx(0.4)
    assert st.update(['h00'], [1.0, 2.0], [], 0.0) == 'state_wrong_length'
    assert st.update(['h00'], [math.inf], [], 0.0) == 'state_non_finite'


def test_watchdog_reasons(cfg):
    st = DriverState(cfg)
    wd = Watchdog(0.2, 0.5)
    assert 'no driver joint states' in wd.reason_to_hold(0.0, st)
    names = [j.driver for c in cfg.controllers for j in c.joints]
    st.update(names[:-1], [0.0] * (len(names) - 1), [], 0.0)
    assert 'missing' in wd.reason_to_hold(0.0, st)              # one joint never reported
    st.update(names, [0.0] * len(names), [], 1.0)
    assert wd.reason_to_hold(1.0, st) == 'no command yet'
    wd.command_received(1.0)
    assert wd.reason_to_hold(1.1, st) is None
    assert 'commands stale' in wd.reason_to_hold(1.3, st)
    wd.command_received(1.6)
    assert 'driver joint states stale' in wd.reason_to_hold(1.7, st)


def _check_steps(lim: CommandLimiter, Q: np.ndarray, tol: float = 1e-9) -> float:
    """Every step of a sent position sequence within the limits; returns the largest step / allowed step."""
    assert np.all(np.isfinite(Q))
    assert np.all(Q >= lim.lower - tol) and np.all(Q <= lim.upper + tol), 'position limit'
    S = np.diff(Q, axis=0)
    assert np.all(np.abs(S) <= lim.ds * (1 + 1e-9) + tol), 'velocity: step over v_max T'
    assert np.all(np.abs(np.diff(S, axis=0)) <= lim.dv * (1 + 1e-6) + tol), 'acceleration: step change over a_max T^2'
    return float(np.max(np.abs(S) / lim.ds))


def test_hostile_commands_are_forwarded_within_position_velocity_and_acceleration_limits(cfg):
    """Jumps, out-of-limit positions, NaN, bursts of far targets, a long gap (the watchdog brakes) and
    then a far command: every position sent is within the limits and every step (and step change)
    relative to the previous one sent within v_max T (a_max T^2). The limits are the robot config's
    motion.limits; smooth commands inside them pass unchanged."""
    assert cfg.period == pytest.approx(1 / 120) and np.all(cfg.v_max > 0) and np.all(cfg.a_max > 0)
    fwd = CommandForwarder(cfg)
    lim = fwd.limiter
    rng = np.random.default_rng(3)
    names = ARM + HAND
    order = [cfg.joint_names.index(n) for n in names]
    st = _state(cfg)
    sent = []

    def send(q):
        out = fwd.convert(names, [TrajectoryPoint(1 / 120, list(q))], st)
        if not isinstance(out, Rejection):
            sent.append(lim.q.copy())
        return out
    mid = np.clip(np.zeros(len(names)), cfg.lower[order], cfg.upper[order])
    for _ in range(200):                                            # random jumps every command
        send(mid + rng.normal(0, 1.0, len(names)))
    for _ in range(50):                                             # far outside every limit
        send(np.where(rng.random(len(names)) < 0.5, 10.0, -10.0))
    assert send([math.nan] * len(names)).reason == 'non_finite'     # NaN: rejected, nothing sent
    for k in range(60):                                             # a burst alternating between extremes
        send(np.full(len(names), 3.0 if k % 2 else -3.0))
    while fwd.brake() is not None:                                  # commands stop: brake to rest
        sent.append(lim.q.copy())
    assert lim.at_rest
    for _ in range(300):                                            # then one far target, held
        send(mid + 0.8)
    Q = np.array(sent)
    ratio = _check_steps(lim, Q)
    assert 0.9 < ratio <= 1.0 + 1e-9                                # the limiter ran at its bound
    # the far target is approached without overshoot and reached
    goal = np.zeros(len(names))
    goal[order] = mid + 0.8
    goal = np.clip(goal, cfg.lower, cfg.upper)
    assert np.allclose(Q[-1], goal, atol=1e-9)
    # a smooth command within the limits passes unchanged
    fwd2 = CommandForwarder(cfg)
    centre = (cfg.lower + cfg.upper) / 2
    t = np.arange(240) / 120
    smooth = [centre[order] + 0.3 * np.sin(1.5 * tk) * (1 - np.cos(np.minimum(tk, 1) * np.pi)) / 2 for tk in t]
    for q in smooth:
        fwd2.convert(names, [TrajectoryPoint(1 / 120, list(q))], _state_at(cfg, centre))
    assert fwd2.limiter.limited_total == 0


def test_limiter_stops_before_a_position_limit():
    lim = CommandLimiter([-1.0], [1.0], [2.0], [10.0], 0.01)
    lim.reset(np.array([0.0]))
    Q = [lim.q.copy()]
    for _ in range(200):
        Q.append(lim.limit(np.array([5.0])))                         # pushes past the upper limit
    Q = np.array(Q)
    _check_steps(lim, Q)
    assert Q[-1, 0] == pytest.approx(1.0) and lim.at_rest or abs(lim.step[0]) <= lim.dv[0]


def test_watchdog_resumes_only_after_resume_after_of_fresh_commands(cfg):
    """Hysteresis: holding starts after command_timeout; a stalling stream (commands 0.25 s apart)
    never resumes; a steady one resumes after resume_after."""
    st = DriverState(cfg)
    names = [j.driver for c in cfg.controllers for j in c.joints]
    wd = Watchdog(0.2, 0.5, resume_after=0.1)
    t = 0.0
    for _ in range(40):                                             # stalls: one command every 0.25 s
        t += 0.25
        st.update(names, [0.0] * len(names), [], t)
        wd.command_received(t)
        assert wd.reason_to_hold(t, st) is not None
    for _ in range(9):                                              # steady at 100 Hz for 0.09 s: not yet
        t += 0.01
        st.update(names, [0.0] * len(names), [], t)
        wd.command_received(t)
        assert 'resuming' in wd.reason_to_hold(t, st)
    t += 0.02
    wd.command_received(t)
    st.update(names, [0.0] * len(names), [], t)
    assert wd.reason_to_hold(t, st) is None and wd.holds == 0       # resumed; it never forwarded before
    assert 'commands stale' in wd.reason_to_hold(t + 0.25, st) and wd.holds == 1
