"""Self-calibration of relative camera rotations from simultaneous wrist orientations."""
import numpy as np
import pytest

from anyteleop_core.transforms import rotation_angle_deg, so3_exp
from anyteleop_fusion.calibration import (CalibrationResult, CameraExtrinsic, PairCalibrator, SelfCalibration,
                                          load_calibration, save_calibration)
from anyteleop_fusion.confidence import ShapeReference
from anyteleop_fusion.observation import CALIBRATION_DONE, CALIBRATION_IN_PROGRESS, CALIBRATION_LOADED, \
    CALIBRATION_NOT_NEEDED
from anyteleop_fusion.synthetic_streams import Outliers, SyntheticRig, standard_cameras


def calibrate(rig, frames=50, **kw):
    cal = SelfCalibration([c.name for c in rig.cameras], frames=frames, **kw)
    n = 0
    for fr in rig.frames(400):
        cal.add_group(fr.observations)
        n += 1
        if cal.done:
            break
    return cal, n


def errors(cal, rig):
    return {c.name: rotation_angle_deg(cal.extrinsics[c.name].R, c.R) for c in rig.cameras[1:]}


@pytest.mark.parametrize('n_cameras', [2, 3])
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_rotation_error_below_2_deg_after_50_frames(human_keypoints, n_cameras, seed):
    rig = SyntheticRig(standard_cameras(n_cameras), human_keypoints, seed=seed)
    cal, n = calibrate(rig)
    assert n == 50 and cal.done and cal.state == CALIBRATION_DONE
    err = errors(cal, rig)
    assert max(err.values()) < 2.0, err
    # the reported spread is the per-frame relative rotation noise (two cameras, 3 deg per axis each)
    assert 4.0 < cal.residual_deg < 11.0


@pytest.mark.parametrize('n_cameras', [2, 3])
def test_outlier_frame_every_few_frames_keeps_error_below_2_deg(human_keypoints, n_cameras):
    cams = standard_cameras(n_cameras)
    outliers = [Outliers(c.name, every=4, phase=k) for k, c in enumerate(cams[1:])]
    outliers.append(Outliers('cam0', every=7, phase=3))
    rig = SyntheticRig(cams, human_keypoints, outliers=outliers, seed=4)
    cal, n = calibrate(rig)
    assert cal.done
    err = errors(cal, rig)
    assert max(err.values()) < 2.0, err
    for c in cams[1:]:
        e = cal.extrinsics[c.name]
        assert e.inliers <= e.frames - 10          # the outlier frames were cut
    # without rejection the same frames give a worse estimate
    plain = SelfCalibration([c.name for c in cams], frames=50, floor_deg=180.0, k=1e9)
    for fr in rig.frames(n):
        plain.add_group(fr.observations)
    assert max(errors(plain, rig).values()) > max(err.values())


@pytest.mark.parametrize('n_cameras', [2, 3])
def test_rgbd_cameras_calibrate_from_camera_keypoints(human_keypoints, n_cameras):
    cams = standard_cameras(n_cameras, rgbd=True)
    outliers = [Outliers(c.name, every=4, phase=k) for k, c in enumerate(cams[1:])]
    rig = SyntheticRig(cams, human_keypoints, outliers=outliers, seed=6)
    cal, n = calibrate(rig)
    assert n == 50
    assert all(cal.extrinsics[c.name].method == 'keypoints' for c in cams[1:])
    err = errors(cal, rig)
    assert max(err.values()) < 2.0, err
    for c in cams[1:]:       # depth-measured keypoints: the translation is good too
        assert np.linalg.norm(cal.extrinsics[c.name].t - c.t) < 0.02


def test_view_dependent_wrist_orientation_error_spoils_only_the_wrist_method(human_keypoints):
    """A detector whose wrist orientation is off by 10 deg in one view and -10 deg in the other (as
    measured with the real detector on rendered hands): wrist orientations cannot calibrate it,
    depth-measured keypoints can."""
    errs = {}
    for rgbd in (False, True):
        cams = standard_cameras(2, rgbd=rgbd)
        cams[0].rotation_bias_deg = (0.0, 0.0, -10.0)
        cams[1].rotation_bias_deg = (3.0, 0.0, 10.0)
        rig = SyntheticRig(cams, human_keypoints, seed=7)
        cal, _ = calibrate(rig)
        errs[rgbd] = errors(cal, rig)['cam1']
    assert errs[False] > 10.0
    assert errs[True] < 2.0


def test_translation_is_rough_with_rgb_depth_bias(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=0)
    cal, _ = calibrate(rig)
    t_err = np.linalg.norm(cal.extrinsics['cam1'].t - rig.camera('cam1').t)
    assert t_err < 0.10                              # centimetres, not decimetres


def test_progress_and_only_simultaneous_frames_count(human_keypoints):
    rig = SyntheticRig(standard_cameras(3), human_keypoints, lost=[('cam2', 0, 20)], seed=1)
    cal = SelfCalibration(['cam0', 'cam1', 'cam2'], frames=50)
    for fr in rig.frames(30):
        cal.add_group(fr.observations)
    assert cal.state == CALIBRATION_IN_PROGRESS
    assert cal.pairs['cam1'].count == 30 and cal.pairs['cam2'].count == 10
    assert cal.progress == pytest.approx(10 / 50)
    for fr in rig.frames(30, start=30):
        cal.add_group(fr.observations)
    assert cal.is_calibrated('cam1') and not cal.is_calibrated('cam2')
    for fr in rig.frames(10, start=60):
        cal.add_group(fr.observations)
    assert cal.done and cal.progress == 1.0
    assert cal.shape is not None and cal.handedness == 'right'


def test_lost_reference_gives_no_calibration_frames(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, lost=[('cam0', 0, 100)], seed=1)
    cal, n = calibrate(rig)
    assert cal.done and n == 150            # 50 simultaneous frames after the first 100
    rig2 = SyntheticRig(standard_cameras(2), human_keypoints, lost=[('cam0', 0, 400)], seed=1)
    cal2, _ = calibrate(rig2)
    assert not cal2.done and cal2.pairs['cam1'].count == 0


def test_too_many_outliers_keep_calibrating():
    rng = np.random.default_rng(0)
    pc = PairCalibrator(frames=20, min_inlier_fraction=0.8, retry_every=5)
    R_true = so3_exp(np.array([0.3, -0.2, 0.9]))
    done_at = None
    for i in range(200):
        R_cam = so3_exp(rng.normal(size=3))
        noise = so3_exp(rng.normal(0, np.radians(1.0), 3))
        if i < 20 and i % 2:            # the first 20 frames are half garbage
            R_ref = so3_exp(rng.normal(size=3) * 3)
        else:
            R_ref = R_true @ R_cam @ noise
        if pc.add_wrist(R_ref, np.zeros(3), R_cam, np.zeros(3)):
            done_at = i
            break
    assert done_at is not None and done_at > 19
    assert rotation_angle_deg(pc.result.R, R_true) < 1.0


def test_single_camera_needs_no_calibration():
    cal = SelfCalibration(['cam0'])
    assert cal.state == CALIBRATION_NOT_NEEDED and cal.done and cal.progress == 1.0


def test_bad_camera_lists():
    with pytest.raises(ValueError, match='at least one'):
        SelfCalibration([])
    with pytest.raises(ValueError, match='unique'):
        SelfCalibration(['a', 'a'])


def test_yaml_round_trip_and_load(tmp_path, human_keypoints):
    rig = SyntheticRig(standard_cameras(3), human_keypoints, seed=2)
    cal, _ = calibrate(rig)
    path = tmp_path / 'sub' / 'calib.yaml'
    save_calibration(path, cal.result(), operator='operator0')
    back = load_calibration(path)
    assert back.reference == 'cam0' and set(back.extrinsics) == {'cam1', 'cam2'}
    for c in ('cam1', 'cam2'):
        assert rotation_angle_deg(back.extrinsics[c].R, cal.extrinsics[c].R) < 1e-6
        assert np.allclose(back.extrinsics[c].t, cal.extrinsics[c].t)
        assert back.extrinsics[c].inliers == cal.extrinsics[c].inliers
        assert back.extrinsics[c].method == cal.extrinsics[c].method == 'wrist_orientation'
    assert np.allclose(back.shape.descriptor, cal.shape.descriptor)
    fresh = SelfCalibration(['cam0', 'cam1', 'cam2'])
    fresh.load(back)
    assert fresh.state == CALIBRATION_LOADED and fresh.done
    with pytest.raises(ValueError, match='not'):
        SelfCalibration(['cam0', 'cam3']).load(back)
    with pytest.raises(ValueError, match='not'):
        SelfCalibration(['cam1', 'cam0']).load(back)
    fresh.reset()
    assert fresh.state == CALIBRATION_IN_PROGRESS and not fresh.is_calibrated('cam1')


@pytest.mark.parametrize('text, key', [
    ('version: 7\n', 'version'),
    ('version: 1\ncameras: {}\n', 'reference_camera'),
    ('version: 1\nreference_camera: cam0\ncameras: [1]\n', 'cameras'),
    ('version: 1\nreference_camera: cam0\ncameras: {cam1: {rotation_xyzw: [0, 0, 1]}}\n', 'cameras.cam1.rotation_xyzw'),
    ('version: 1\nreference_camera: cam0\ncameras: {cam1: {rotation_xyzw: [0, 0, 2, 0]}}\n',
     'cameras.cam1.rotation_xyzw'),
    ('version: 1\nreference_camera: cam0\ncameras: {cam1: {rotation_xyzw: [0, 0, 0, 1], translation_m: [x]}}\n',
     'cameras.cam1.translation_m'),
    ('version: 1\nreference_camera: cam0\ncameras: {}\nshape_reference: {descriptor: [1, 2], scale: 1}\n',
     'shape_reference.descriptor'),
    ('[unclosed\n', 'YAML'),
])
def test_bad_calibration_file_names_file_and_key(tmp_path, text, key):
    path = tmp_path / 'c.yaml'
    path.write_text(text)
    with pytest.raises(ValueError) as e:
        load_calibration(path)
    assert str(path) in str(e.value) and key in str(e.value)


def test_saved_result_without_shape(tmp_path):
    res = CalibrationResult(reference='a', extrinsics={'b': CameraExtrinsic.identity()})
    save_calibration(tmp_path / 'c.yaml', res)
    back = load_calibration(tmp_path / 'c.yaml')
    assert back.shape is None and np.allclose(back.extrinsics['b'].R, np.eye(3))
    assert isinstance(ShapeReference(np.ones(20), 0.1).confidence(np.ones(20), 0.8), float)
