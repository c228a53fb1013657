"""One teleoperation trial in lockstep, the whole chain in one process: operator model -> live render ->
MediaPipe detector -> fusion -> retargeting -> motion generator -> pybullet sim (real parts, no stand-ins).
The relocate trial runs about 25 s on this machine when it is quiet."""
import numpy as np
import pytest

from anyteleop_bringup.teleop_trial import Trial, TrialConfig, scaled_camera
from anyteleop_detection.synthetic.camera import rig as load_rig

pytestmark = pytest.mark.slow


def test_the_operator_relocates_the_can_through_the_whole_chain():
    """Seed 2 (a tuned seed, solved in 12.2-13.3 s of simulated time in the benchmark): the rendered operator
    hand is seen, the plan goes through its phases on the measured robot hand, and the sim's own task test
    holds for 0.5 s."""
    trial = Trial(TrialConfig(seed=2, timeout_s=16.0))
    trial.trace = []
    try:
        r = trial.run()
        done = trial.sim.evaluate()
    finally:
        trial.close()
    assert r.success and done.success, f'not solved: {r.detail}, last phase {r.last_phase}'
    assert r.time_to_success_s is not None and 5.0 < r.time_to_success_s < 16.0
    assert r.frames == len(trial.trace)
    assert r.detected_frames >= 0.9 * r.frames               # the rendered operator hand is seen
    phases = [e['phase'] for e in trial.trace]
    assert phases[0] == ''                                     # nothing seen during the reaction delay
    seen = [p for i, p in enumerate(phases) if p and (i == 0 or p != phases[i - 1])]
    for name in ('high', 'above', 'pregrasp', 'reach', 'thumb_in', 'close', 'settle', 'lift', 'carry'):
        assert name in seen, (name, seen)
    # the robot hand went where the operator aimed it: closer to the first goal than it started
    first = next(e for e in trial.trace if e['goal'] is not None)
    d0 = np.linalg.norm(np.subtract(first['goal'], first['hand']))
    hand_at = [e for e in trial.trace if e['phase'] == 'above'][0]
    assert np.linalg.norm(np.subtract(first['goal'], hand_at['hand'])) < 0.5 * d0
    # the can left the table with the hand (the sim's success test is the can at the target)
    assert max(e['objects']['can'][2] for e in trial.trace) > 0.15
    assert all(np.all(np.isfinite(e['hand'])) and np.all(np.isfinite(e['operator'])) for e in trial.trace)
    assert np.isfinite(r.path_length_m) and r.path_length_m > 0.2


def test_a_scaled_camera_keeps_its_field_of_view():
    cam = load_rig('front_far')['cam0']
    half = scaled_camera(cam, 0.5)
    assert (half.intrinsics.width, half.intrinsics.height) == (320, 240)
    p = np.array([[0.05, -0.03, 0.7]])
    assert np.allclose(half.intrinsics.project(p), 0.5 * cam.intrinsics.project(p))
    assert scaled_camera(cam, 1.0) is cam


def test_a_task_without_an_operator_plan_is_an_error():
    with pytest.raises(KeyError, match='no operator task plan'):
        Trial(TrialConfig(scene='open_door'))
