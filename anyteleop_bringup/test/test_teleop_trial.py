"""One teleoperation trial in lockstep, the whole chain in one process: operator model -> live render ->
MediaPipe detector -> fusion -> retargeting -> motion generator -> pybullet sim (real parts, no stand-ins)."""
import numpy as np
import pytest

from anyteleop_bringup.teleop_trial import Trial, TrialConfig, scaled_camera
from anyteleop_detection.synthetic.camera import rig as load_rig

pytestmark = pytest.mark.slow


def test_the_chain_sees_the_operator_and_the_robot_follows_its_plan():
    trial = Trial(TrialConfig(seed=0, timeout_s=4.0))
    trial.trace = []
    try:
        r = trial.run()
    finally:
        trial.close()
    assert r.frames == len(trial.trace) == pytest.approx(4.0 * 15, abs=1)
    assert r.detected_frames >= 0.9 * r.frames               # the rendered operator hand is seen
    assert not r.success and r.time_to_success_s is None       # 4 s is too short to relocate the can
    phases = [e['phase'] for e in trial.trace]
    assert phases[0] == ''                                     # nothing seen during the reaction delay
    assert 'high' in phases and 'above' in phases              # the plan advanced on the measured hand
    # the robot hand went where the operator aimed it: closer to the first goal than it started
    first = next(e for e in trial.trace if e['goal'] is not None)
    d0 = np.linalg.norm(np.subtract(first['goal'], first['hand']))
    hand_at = [e for e in trial.trace if e['phase'] == 'above'][0]
    assert np.linalg.norm(np.subtract(first['goal'], hand_at['hand'])) < 0.5 * d0
    assert all(np.all(np.isfinite(e['hand'])) and np.all(np.isfinite(e['operator'])) for e in trial.trace)
    assert np.isfinite(r.path_length_m) and r.path_length_m > 0.05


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
