"""The teleop path to a real robot under faults and load, real processes over DDS.

Operator keypoints -> retargeting_node -> motion_node -> real_bridge -> fake_ros2_control (the driver
stand-in: it follows each command at once, publishes /joint_states at 100 Hz and checks every command
it receives against the position, velocity and acceleration limits relative to the previous one). The
graph and the fault injection are test/bench/bench_safety.py's ``run``: one OperatorHand and one
wrist_target stamped an hour ahead, the driver paused (SIGSTOP: joint states stop) and resumed, and
``kill -9`` of the motion node.
"""
from __future__ import annotations

import pytest

from bench.bench_safety import MAX_HOLDS_PER_MINUTE, run

pytestmark = pytest.mark.graph


def _check_faults(r: dict) -> None:
    # what reached the driver: every command within the limits relative to the previous one
    assert r['limit_violations'] == 0, r
    assert r['max_step_ratio'] <= 1.0 + 1e-6 and r['max_accel_ratio'] <= 1.0 + 1e-6, r
    # one future stamp is rejected where it enters (retargeting, motion: each counts it once, unless a
    # loaded node's input queue dropped it) and latches nothing: motion resumes after the next fault
    rejected = r['future_stamp_rejected']
    assert max(rejected.values()) == 1 and min(rejected.values()) >= 0, r
    # joint states stopped: the motion node braked to a hold on its last command, then moved again
    assert r['stale_state_stops_fault'] >= 1, r
    assert r['stale_state_stop_ms'] == r['stale_state_stop_ms'], 'the commands never came to rest'
    assert r['stale_state_resume_s'] == r['stale_state_resume_s'], 'no motion after the joint states returned'
    # kill -9 of the motion node: the bridge braked (its last forwarded command at rest; none when it was
    # already holding at rest), then stopped the trajectory controller (run waits for that)
    assert r['kill_braking_commands'] == 0 or r['kill_last_velocity'] == 0.0, r


def test_faults_on_a_quiet_machine():
    """A few seconds of teleoperation, then the three faults."""
    _check_faults(run(3.0, loaded=False, log=lambda *a: None))


@pytest.mark.slow
def test_three_minutes_with_both_cores_oversubscribed():
    """The load test: 150 s of teleoperation with 4 busy processes on the 2 cores, then the faults under
    the same load: no forwarded command over a limit, at most MAX_HOLDS_PER_MINUTE hold/resume cycles."""
    r = run(150.0, loaded=True, log=lambda *a: None)
    _check_faults(r)
    assert r['holds_per_minute'] <= MAX_HOLDS_PER_MINUTE, r
