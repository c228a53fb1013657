"""The fusion end to end on synthetic ground-truth streams: occlusion, switching, loss, pass-through."""
import numpy as np
import pytest

from anyteleop_core.transforms import rotation_angle_deg
from anyteleop_fusion.calibration import CalibrationResult, CameraExtrinsic
from anyteleop_fusion.fusion import FusionConfig, Fuser
from anyteleop_fusion.observation import (CALIBRATION_DONE, CALIBRATION_IN_PROGRESS, CALIBRATION_LOADED,
                                          CALIBRATION_NOT_NEEDED, STATE_LOST, STATE_REACQUIRED, STATE_TRACKING)
from anyteleop_fusion.synthetic_streams import (CameraModel, Degradation, SyntheticRig, aligned_position_errors,
                                                single_camera_track, standard_cameras)


def run(rig, n, fuser=None):
    fuser = fuser or Fuser([c.name for c in rig.cameras])
    frames = list(rig.frames(n))
    outs = [fuser.step(fr.observations) for fr in frames]
    return fuser, frames, outs


def fused_track(rig, outs, start=0):
    P = np.array([o.p for o in outs[start:]])
    G = np.array([rig.truth_at(o.stamp_ns)[1] for o in outs[start:]])
    return P, G


def true_calibration(rig):
    return CalibrationResult(reference=rig.cameras[0].name,
                             extrinsics={c.name: CameraExtrinsic(R=c.R, t=c.t) for c in rig.cameras[1:]})


def switch_jumps(rig, outs):
    """|fused step - true step| at each frame where the selected camera changed (m)."""
    jumps = []
    for i in range(1, len(outs)):
        a, b = outs[i - 1], outs[i]
        if a.camera and b.camera and a.camera != b.camera:
            dg = rig.truth_at(b.stamp_ns)[1] - rig.truth_at(a.stamp_ns)[1]
            jumps.append(float(np.linalg.norm((b.p - a.p) - dg)))
    return jumps


# ----------------------------------------------------------------------------- occlusion

@pytest.mark.parametrize('n_cameras', [2, 3])
def test_occluded_camera_is_replaced_and_error_stays_near_the_best_single_camera(human_keypoints, n_cameras):
    cams = standard_cameras(n_cameras)
    seg = (200, 350)
    rig = SyntheticRig(cams, human_keypoints, degradations=[Degradation('cam0', *seg)], seed=5)
    fuser, frames, outs = run(rig, 600)
    assert outs[60].calibration_state == CALIBRATION_DONE
    # during the occlusion the fusion uses the other camera(s)
    during = [o.camera for o in outs[seg[0] + 1:seg[1]] if o.camera]
    assert sum(c != 'cam0' for c in during) >= 0.95 * len(during)
    assert all(o.state != STATE_LOST for o in outs[1:])          # somebody always sees the hand
    # error over the whole sequence, after calibration (frame 50): fused vs each camera alone
    start = 50
    e_fused = aligned_position_errors(*fused_track(rig, outs, start))
    e_single = {c.name: aligned_position_errors(*(a[start:] for a in single_camera_track(frames, c)))
                for c in cams}
    best = min(e_single, key=lambda c: e_single[c].mean())
    assert e_fused.mean() < e_single[best].mean() + 0.010, (e_fused.mean(), {c: e.mean() for c, e in e_single.items()})
    assert e_fused.mean() < e_single['cam0'].mean()              # better than the occluded camera alone
    # during the occlusion: mean and 95th percentile below the better camera's + 1 cm (frame by frame
    # the cameras' own slowly varying errors are independent, so only the statistics compare)
    sl = slice(seg[0] - start, seg[1] - start)
    better = min(e_single, key=lambda c: e_single[c][sl].mean())
    assert e_fused[sl].mean() < e_single[better][sl].mean() + 0.010
    assert np.percentile(e_fused[sl], 95) < np.percentile(e_single[better][sl], 95) + 0.010
    assert e_fused[sl].mean() < 0.5 * e_single['cam0'][sl].mean()
    # no jump at a switch
    jumps = switch_jumps(rig, outs)
    assert 1 <= len(jumps) <= 6
    assert max(jumps) < 0.010, jumps


def test_alternating_occlusions_fused_beats_every_single_camera(human_keypoints):
    cams = standard_cameras(2)
    rig = SyntheticRig(cams, human_keypoints, degradations=[Degradation('cam0', 150, 300),
                                                            Degradation('cam1', 400, 550)], seed=8)
    _, frames, outs = run(rig, 620)
    start = 50
    e_fused = aligned_position_errors(*fused_track(rig, outs, start))
    singles = [aligned_position_errors(*(a[start:] for a in single_camera_track(frames, c))) for c in cams]
    assert e_fused.mean() < min(e.mean() for e in singles)
    assert [o.camera for o in outs[200:300]].count('cam1') >= 95
    assert [o.camera for o in outs[450:550]].count('cam0') >= 95
    assert max(switch_jumps(rig, outs)) < 0.010
    # orientation: calibrated rotation + the selected camera's noise, never the occluded camera's 20 deg
    rot_err = [rotation_angle_deg(o.R, rig.truth_at(o.stamp_ns)[0]) for o in outs[start:]]
    assert np.median(rot_err) < 6.0 and np.percentile(rot_err, 99) < 15.0


def test_noise_free_motion_is_exact_through_switches_and_dropouts(human_keypoints):
    """With perfect detections and the true calibration the fused pose IS the truth, whichever camera
    moves it and whatever frames are missing: each frame's motion is counted exactly once."""
    exact = dict(rotation_sigma_deg=0.0, lateral_sigma_m=0.0, depth_sigma_m=0.0, slow_lateral_sigma_m=0.0,
                 slow_depth_sigma_m=0.0, keypoint_sigma_m=0.0, stamp_jitter_s=0.0)
    cams = [CameraModel(name=c.name, R=c.R, t=c.t, **exact) for c in standard_cameras(3)]
    lost = [('cam0', 20, 40), ('cam1', 35, 60), ('cam2', 0, 30), ('cam0', 70, 71), ('cam1', 72, 73),
            ('cam0', 90, 120), ('cam2', 100, 110)]
    rig = SyntheticRig(cams, human_keypoints, lost=lost, seed=0)
    fuser = Fuser([c.name for c in cams], FusionConfig(switch_margin=0.0, switch_hold_frames=1),
                  calibration=true_calibration(rig))
    fuser, frames, outs = run(rig, 150, fuser)
    assert outs[0].state == STATE_REACQUIRED and outs[0].calibration_state == CALIBRATION_LOADED
    assert len({o.camera for o in outs}) == 3 and fuser.selector.switches >= 3
    for o in outs:
        R, p = rig.truth_at(o.stamp_ns)
        # the pose is the truth at the capture time of the camera whose motion was applied last
        assert np.linalg.norm(o.p - p) < 2e-3 and rotation_angle_deg(o.R, R) < 0.2


def test_motion_is_from_exactly_one_camera_per_frame(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=3,
                       lost=[('cam1', 100, 101), ('cam0', 130, 140)])
    fuser, _, outs = run(rig, 160)
    assert all(o.motion_camera in ('', 'cam0', 'cam1') for o in outs)
    # cam0 lost -> cam1 selected, its motion used from the next frame on (it saw the previous frame)
    assert outs[130].camera == 'cam1' and outs[130].motion_camera == 'cam1'
    # cam0 back with a REACQUIRED detection: selected again only through the hysteresis, never moving
    # the pose in the frame where its own detector re-anchored
    for i in range(140, 160):
        if outs[i].motion_camera == 'cam0':
            assert i > 140


# ----------------------------------------------------------------------------- loss

def test_lost_everywhere_holds_then_reacquires_at_the_hand(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=2, lost=[('cam0', 100, 130), ('cam1', 100, 130)])
    _, _, outs = run(rig, 160)
    held = outs[99]
    for o in outs[100:130]:
        assert o.state == STATE_LOST and o.camera == '' and o.confidence == 0.0
        assert np.allclose(o.p, held.p) and np.allclose(o.R, held.R)     # pose holds
    assert outs[130].state == STATE_REACQUIRED
    assert all(o.state == STATE_TRACKING for o in outs[131:])
    # re-anchored where the hand is now (the reference camera's absolute pose), not where it was lost
    R, p = rig.truth_at(outs[130].stamp_ns)
    assert np.linalg.norm(outs[130].p - p) < 0.05
    assert np.linalg.norm(outs[130].p - held.p) > 0.01        # the hand moved during the loss


def test_uncalibrated_cameras_are_not_used(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=2, lost=[('cam0', 0, 30)])
    fuser, _, outs = run(rig, 90)
    assert all(o.state == STATE_LOST for o in outs[:30])      # cam1 sees the hand but is not calibrated
    assert outs[30].state == STATE_REACQUIRED and outs[30].calibration_state == CALIBRATION_IN_PROGRESS
    assert outs[30].calibration_progress == pytest.approx(1 / 50)
    assert outs[79].calibration_state == CALIBRATION_DONE


def test_recalibrate_restarts_and_drops_the_other_cameras_meanwhile(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=2, lost=[('cam0', 80, 90)])
    fuser = Fuser(['cam0', 'cam1'])
    frames = list(rig.frames(140))
    outs = [fuser.step(fr.observations) for fr in frames[:60]]
    assert fuser.calibration.done
    fuser.recalibrate()
    outs = [fuser.step(fr.observations) for fr in frames[60:]]
    assert outs[0].calibration_state == CALIBRATION_IN_PROGRESS
    assert all(o.state == STATE_LOST for o in outs[20:30])     # cam0 lost, cam1 not calibrated again yet
    assert outs[-1].calibration_state == CALIBRATION_DONE


# ----------------------------------------------------------------------------- one camera

def test_single_camera_output_equals_input(human_keypoints):
    rig = SyntheticRig(standard_cameras(1), human_keypoints, seed=1,
                       degradations=[Degradation('cam0', 30, 60, dropout=0.5)])
    fuser = Fuser(['cam0'])
    assert fuser.passthrough
    for fr in rig.frames(100):
        o = fr.observations['cam0']
        f = fuser.step(fr.observations)
        assert f.calibration_state == CALIBRATION_NOT_NEEDED and f.calibration_progress == 1.0
        assert f.state == o.state
        if o.has_hand:
            assert f.stamp_ns == o.stamp_ns and f.camera == 'cam0'
            assert np.array_equal(f.keypoints_wrist, o.keypoints_wrist)
            assert np.array_equal(f.R, o.R) and np.array_equal(f.p, o.p)
            assert f.confidence == o.confidence and f.handedness == o.handedness
            assert f.pose_source == o.pose_source
        else:
            assert f.camera == ''


# ----------------------------------------------------------------------------- pull towards trusted cameras

def _still_hand(camera, offset, R=None, stamp=0):
    from anyteleop_fusion.observation import POSE_SOURCE_RGBD, Observation
    return Observation(camera=camera, stamp_ns=stamp, state=STATE_TRACKING, keypoints_wrist=np.zeros((21, 3)),
                       R=np.eye(3) if R is None else R, p=np.array([0.0, 0.0, 0.5]) + offset,
                       pose_source=POSE_SOURCE_RGBD, detection_score=0.9)


@pytest.mark.parametrize('method, expected_x', [('keypoints', 0.0), ('wrist_orientation', 0.01)])
def test_fused_position_is_pulled_to_the_mean_of_the_trusted_cameras(method, expected_x):
    """A still hand, cam0 (reference) sees it 1 cm to +x, cam1 (same frame) 1 cm to -x. cam1 calibrated from
    depth keypoints is trusted: the fused position settles at their mean; calibrated from wrist orientations
    it is not: the fused position stays at the reference camera's."""
    cal = CalibrationResult(reference='cam0', extrinsics={'cam1': CameraExtrinsic(R=np.eye(3), t=np.zeros(3),
                                                                                 method=method)})
    fuser = Fuser(['cam0', 'cam1'], calibration=cal)
    for i in range(80):
        out = fuser.step({'cam0': _still_hand('cam0', [0.01, 0, 0], stamp=i),
                          'cam1': _still_hand('cam1', [-0.01, 0, 0], stamp=i)})
    assert out.camera == 'cam0'
    assert abs(out.p[0] - expected_x) < 5e-4, out.p


@pytest.mark.parametrize('bad', ['tilted', 'jumpy'])
def test_a_trusted_camera_that_disagrees_with_the_selected_one_does_not_pull(bad):
    """As above with cam1 trusted, but cam1's detection is bad: its orientation 30 deg off (beyond
    pull_gate_deg 15), or its position jumping 3 cm between frames (beyond pull_gate_m 0.01 of the fused
    increment): the fused pose stays at the selected reference camera's."""
    from anyteleop_core.transforms import so3_exp
    cal = CalibrationResult(reference='cam0', extrinsics={'cam1': CameraExtrinsic(R=np.eye(3), t=np.zeros(3),
                                                                                 method='keypoints')})
    fuser = Fuser(['cam0', 'cam1'], calibration=cal)
    tilted = so3_exp(np.radians(30.0) * np.array([1.0, 0.0, 0.0]))
    for i in range(80):
        offset = [-0.01, 0.03 * (i % 2), 0] if bad == 'jumpy' else [-0.01, 0, 0]
        out = fuser.step({'cam0': _still_hand('cam0', [0.01, 0, 0], stamp=i),
                          'cam1': _still_hand('cam1', offset, R=tilted if bad == 'tilted' else None, stamp=i)})
    assert abs(out.p[0] - 0.01) < 5e-4 and abs(out.p[1]) < 5e-4 and rotation_angle_deg(out.R, np.eye(3)) < 0.1
