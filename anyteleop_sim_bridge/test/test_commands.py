"""Joint-command validation and time sampling (pure)."""
import math

import numpy as np
import pytest

from anyteleop_sim_bridge.commands import REJECTION_REASONS, CommandValidator, JointCommand, Rejection, TrajectoryPoint

NAMES = ['a', 'b', 'c']


@pytest.fixture
def validator():
    return CommandValidator(NAMES, np.array([-1.0, -2.0, -math.inf]), np.array([1.0, 2.0, math.inf]))


def test_valid_command_maps_names_to_indices(validator):
    cmd = validator.parse(['c', 'a'], [TrajectoryPoint(0.1, [0.5, 0.25])])
    assert isinstance(cmd, JointCommand)
    assert cmd.indices.tolist() == [2, 0]
    assert cmd.positions.tolist() == [[0.5, 0.25]]
    assert cmd.clamped == 0


@pytest.mark.parametrize('names, points, reason', [
    ([], [TrajectoryPoint(0, [])], 'no_joints'),
    (['a', 'zz'], [TrajectoryPoint(0, [0, 0])], 'unknown_joint'),
    (['a', 'a'], [TrajectoryPoint(0, [0, 0])], 'duplicate_joint'),
    (['a'], [], 'no_points'),
    (['a', 'b'], [TrajectoryPoint(0, [0.0])], 'wrong_length'),
    (['a', 'b'], [TrajectoryPoint(0, [0.0, 0.0], [1.0])], 'wrong_length'),
    (['a', 'b'], [TrajectoryPoint(0, [0.0, float('nan')])], 'non_finite'),
    (['a'], [TrajectoryPoint(0, [float('inf')])], 'non_finite'),
    (['a'], [TrajectoryPoint(0, [0.0], [float('nan')])], 'non_finite'),
    (['a'], [TrajectoryPoint(-0.1, [0.0])], 'bad_time'),
    (['a'], [TrajectoryPoint(0.2, [0.0]), TrajectoryPoint(0.1, [0.0])], 'bad_time'),
    (['a'], [TrajectoryPoint(float('nan'), [0.0])], 'non_finite'),
])
def test_bad_commands_are_rejected_with_a_reason(validator, names, points, reason):
    res = validator.parse(names, points)
    assert isinstance(res, Rejection)
    assert res.reason == reason
    assert res.reason in REJECTION_REASONS


def test_out_of_limit_positions_are_clamped_and_counted(validator):
    cmd = validator.parse(['a', 'b', 'c'], [TrajectoryPoint(0, [3.0, -5.0, 1e6]), TrajectoryPoint(1, [0.5, 2.5, 0])])
    assert isinstance(cmd, JointCommand)
    assert cmd.positions.tolist() == [[1.0, -2.0, 1e6], [0.5, 2.0, 0.0]]
    assert cmd.clamped == 3


def test_sampling_interpolates_from_hold_to_first_point_then_between_points(validator):
    cmd = validator.parse(['a'], [TrajectoryPoint(0.1, [0.5]), TrajectoryPoint(0.3, [0.9])])
    cmd.start_time = 10.0
    cmd.hold = np.array([0.1])
    q, v = cmd.sample(10.05)
    assert q == pytest.approx([0.3]) and v == pytest.approx([4.0])
    q, v = cmd.sample(10.2)
    assert q == pytest.approx([0.7]) and v == pytest.approx([2.0])
    q, v = cmd.sample(11.0)            # past the end: hold the last point
    assert q == pytest.approx([0.9]) and v == pytest.approx([0.0])
    q, _ = cmd.sample(9.0)             # before the start: the hold position
    assert q == pytest.approx([0.1])


def test_sampling_is_continuous_along_a_horizon(validator):
    times = np.linspace(0.0, 0.5, 6)
    pts = [TrajectoryPoint(float(t), [float(np.sin(t)), 0.0]) for t in times]
    cmd = validator.parse(['a', 'b'], pts)
    cmd.hold = np.zeros(2)
    ts = np.linspace(0, 0.6, 601)
    qs = np.array([cmd.sample(t)[0][0] for t in ts])
    assert np.max(np.abs(np.diff(qs))) < 2e-3          # no jumps
    assert qs[-1] == pytest.approx(np.sin(0.5))
