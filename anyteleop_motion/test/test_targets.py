"""Target gates: every bad input has a named rejection; clamping; velocity estimate; deviation hysteresis."""
from __future__ import annotations

import numpy as np
import pytest

from anyteleop_motion.config import SafetyConfig, Workspace
from anyteleop_motion.targets import DeviationMonitor, HandTargetGate, TargetRejected, WristTargetGate

Q = (0.0, 0.0, 0.0, 1.0)


def gate():
    return WristTargetGate(Workspace((0, -1, 0), (1, 1, 1)), SafetyConfig())


@pytest.mark.parametrize('pos, quat, stamp, reason', [
    ((np.nan, 0, 0), Q, 10.0, 'non_finite'),
    ((0, 0, np.inf), Q, 10.0, 'non_finite'),
    ((0, 0, 0), (0, 0, 0, 0), 10.0, 'bad_quaternion'),
    ((0, 0, 0), (0, 0, 0, 3.0), 10.0, 'bad_quaternion'),
    ((0, 0), Q, 10.0, 'malformed'),
    ((0, 0, 0), Q, 5.0, 'too_old'),
])
def test_wrist_rejections(pos, quat, stamp, reason):
    g = gate()
    with pytest.raises(TargetRejected) as e:
        g.accept(pos, quat, stamp, now=10.0)
    assert e.value.reason == reason
    assert g.last is None


def test_out_of_order_and_clamping_and_velocity():
    g = gate()
    t = g.accept((0.5, 0, 0.5), Q, 10.00, 10.00)
    assert not t.clamped
    with pytest.raises(TargetRejected, match='out_of_order'):
        g.accept((0.5, 0, 0.5), Q, 9.99, 10.01)
    t = g.accept((5.0, 0, -3), Q, 10.04, 10.04)
    assert t.clamped and np.allclose(t.T[:3, 3], [1.0, 0.0, 0.0])
    g2 = gate()
    for k in range(10):
        g2.accept((0.2 + 0.01 * k, 0, 0.5), Q, 1.0 + 0.04 * k, 1.0 + 0.04 * k)
    assert np.allclose(g2.twist[:3], [0.25, 0, 0], atol=1e-3)
    assert np.allclose(g2.predicted(1.36 + 0.02, 0.05)[:3, 3], [0.29 + 0.005, 0, 0.5], atol=1e-4)
    assert g2.fresh(1.36 + 0.1) and not g2.fresh(1.36 + 0.3)


def test_hand_gate(cached_generator):
    m = cached_generator('panda_gripper').robot
    h = HandTargetGate(m, SafetyConfig())
    with pytest.raises(TargetRejected, match='malformed'):
        h.accept(['panda_finger_joint1'], [0.01, 0.02], 0.0)
    with pytest.raises(TargetRejected, match='non_finite'):
        h.accept(['panda_finger_joint1'], [np.nan], 0.0)
    with pytest.raises(TargetRejected, match='unknown_joints'):
        h.accept(['panda_joint1'], [0.1], 0.0)                # an arm joint is not a hand target
    t = h.accept(['panda_finger_joint1', 'extra'], [0.02], 0.0) if False else \
        h.accept(['panda_finger_joint1', 'extra'], [0.02, 1.0], 0.0)
    assert t[m.joint_index['panda_finger_joint1']] == pytest.approx(0.02)
    assert t[m.joint_index['panda_finger_joint2']] == pytest.approx(0.02)   # mimic filled
    assert 'extra' in h.ignored_names
    t = h.accept(['panda_finger_joint1'], [1.0], 0.0)
    assert t[m.joint_index['panda_finger_joint1']] == pytest.approx(m.upper_cmd[m.joint_index['panda_finger_joint1']])


def test_deviation_hysteresis(cached_generator):
    m = cached_generator('ur5_allegro').robot
    d = DeviationMonitor(m, SafetyConfig(deviation_threshold=0.2))
    cmd = m.home.copy()
    meas = cmd.copy()
    assert not d.update(meas, cmd)
    meas[m.hand_idx] += 1.0                                   # fingers blocked by an object: ignored
    assert not d.update(meas, cmd)
    meas[0] += 0.25
    assert d.update(meas, cmd) and d.worst_joint == m.joint_names[0]
    meas[0] = cmd[0] + 0.15                                   # below the threshold, above half of it
    assert d.update(meas, cmd)
    meas[0] = cmd[0] + 0.05
    assert not d.update(meas, cmd)


def test_a_future_stamp_is_rejected_and_not_remembered(cached_generator):
    """One target stamped an hour ahead is `stamp_in_future`; the order check then compares with the last
    accepted stamp, so the correctly stamped targets after it are accepted (wrist and hand gates)."""
    g = gate()
    g.accept((0.5, 0, 0.5), Q, 10.0, 10.0)
    with pytest.raises(TargetRejected) as e:
        g.accept((0.5, 0, 0.5), Q, 10.0 + 3600.0, 10.01)
    assert e.value.reason == 'stamp_in_future'
    g.accept((0.5, 0, 0.5), Q, 10.02, 10.02)                    # not out_of_order
    with pytest.raises(TargetRejected, match='out_of_order'):
        g.accept((0.5, 0, 0.5), Q, 10.01, 10.03)
    m = cached_generator('panda_gripper').robot
    h = HandTargetGate(m, SafetyConfig())
    with pytest.raises(TargetRejected, match='stamp_in_future'):
        h.accept(['panda_finger_joint1'], [0.02], 10.0, stamp=10.0 + 3600.0)
    h.accept(['panda_finger_joint1'], [0.02], 10.0, stamp=10.0)
    with pytest.raises(TargetRejected, match='out_of_order'):
        h.accept(['panda_finger_joint1'], [0.02], 10.1, stamp=9.9)
    with pytest.raises(TargetRejected, match='non_finite'):
        h.accept(['panda_finger_joint1'], [0.02], 10.1, stamp=float('nan'))
