"""The operator's hand calibration file: written from the RGB-D estimate, read back into a detector that then
puts an RGB-only hand at the right distance; bad files name the file and the key."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from anyteleop_detection.detector import POSE_SOURCE_RGB, DetectorConfig, HandDetector
from anyteleop_detection.hand_calibration import (HandCalibration, HandCalibrationError, HandCalibrationSaver,
                                                  load_hand_calibration, save_hand_calibration,
                                                  with_hand_calibration)
from anyteleop_detection.mediapipe_hands import RawHand

_spec = importlib.util.spec_from_file_location('hand_fixtures', Path(__file__).with_name('hand_fixtures.py'))
fx = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fx)
INTR = fx.intrinsics_640()
SIZE = (INTR.width, INTR.height)


def _raw(T, kw, scale=0.8):
    """MediaPipe's view of the hand: image points exact, its metric hand ``scale`` times the true size."""
    P = fx.camera_points(T, kw)
    return RawHand(INTR.project(P), np.zeros(21), (P - P.mean(axis=0)) * scale, 'right', 0.95, 'Left'), P


def _detector(**kw):
    return HandDetector(DetectorConfig(filter_pose=False, **kw), landmarks_from_elsewhere=True)


def test_rgbd_estimate_is_saved_and_puts_an_rgb_only_hand_at_the_right_distance(tmp_path):
    rng = np.random.default_rng(3)
    kw_true = fx.make_hand(0.3)
    palm_true = float(np.linalg.norm(kw_true[9]))
    det = _detector()
    saver = HandCalibrationSaver()
    assert saver.due(det) is None                                   # nothing estimated yet
    for i in range(20):
        raw, P = _raw(fx.random_pose(rng, 0.5), kw_true)
        det.assemble([raw], i / 30, SIZE, INTR, fx.render_depth(INTR, P))
    cal = saver.due(det, 'operator0')
    assert cal is not None and cal.palm_length_m == pytest.approx(palm_true, rel=0.05)
    path = tmp_path / 'calibration' / 'operator0_hand.yaml'
    save_hand_calibration(path, cal)
    saver.saved(cal)
    assert saver.due(det) is None                                   # unchanged estimate: not written again
    assert not list(path.parent.glob('.*.tmp'))                     # the temporary file was renamed into place
    loaded = load_hand_calibration(path)
    assert loaded.palm_length_m == pytest.approx(cal.palm_length_m, abs=1e-6)
    assert np.allclose(loaded.palm_template, cal.palm_template, atol=1e-6)
    assert (loaded.handedness, loaded.operator) == ('right', 'operator0')
    # a new session, RGB only: without the file the hand is 20 % too far, with it at the right distance
    T = fx.random_pose(rng, 0.6)
    raw, _ = _raw(T, kw_true)
    plain = _detector(estimate_hand_size=False).assemble([raw], 0.0, SIZE, INTR)[0]
    calibrated = HandDetector(with_hand_calibration(DetectorConfig(filter_pose=False), loaded),
                              landmarks_from_elsewhere=True).assemble([raw], 0.0, SIZE, INTR)[0]
    assert plain.pose_source == calibrated.pose_source == POSE_SOURCE_RGB
    assert np.linalg.norm(plain.wrist_pose[:3, 3] - T[:3, 3]) > 0.05
    assert np.linalg.norm(calibrated.wrist_pose[:3, 3] - T[:3, 3]) < 0.01


def test_configured_values_win_over_the_file():
    cal = HandCalibration(palm_length_m=0.09, palm_template=np.ones((6, 3)))
    assert with_hand_calibration(DetectorConfig(palm_length_m=0.08), cal).palm_length_m == 0.08
    merged = with_hand_calibration(DetectorConfig(), cal)
    assert merged.palm_length_m == 0.09 and merged.palm_template == (1.0,) * 18
    assert with_hand_calibration(DetectorConfig(), HandCalibration(0.09)).palm_template == ()
    # a configured palm length is not an estimate: nothing to save
    assert HandCalibrationSaver().due(_detector(palm_length_m=0.08)) is None


@pytest.mark.parametrize('content, key', [
    ('version: 2\npalm_length_m: 0.08\n', 'version'),
    ('version: 1\n', 'palm_length_m'),
    ('version: 1\npalm_length_m: 0.5\n', 'palm_length_m'),
    ('version: 1\npalm_length_m: 0.08\npalm_template: [1, 2, 3]\n', 'palm_template'),
    ('version: 1\npalm_length_m: 0.08\npalm_template: [[0, 0, 0], [0, 0, 0], [0, 0, .nan], [0, 0, 0], [0, 0, 0], '
     '[0, 0, 0]]\n', 'palm_template[2]'),
    ('version: 1\npalm_length_m: 0.08\nhandedness: both\n', 'handedness'),
    ('version: 1\npalm_length_m: 0.08\npalm_lenght_m: 0.08\n', 'palm_lenght_m'),
])
def test_bad_file_names_the_file_and_the_key(tmp_path, content, key):
    path = tmp_path / 'hand.yaml'
    path.write_text(content)
    with pytest.raises(HandCalibrationError) as e:
        load_hand_calibration(path)
    assert str(path) in str(e.value) and key in str(e.value)


def test_an_impossible_palm_length_is_not_written(tmp_path):
    with pytest.raises(ValueError, match='palm_length_m'):
        save_hand_calibration(tmp_path / 'hand.yaml', HandCalibration(palm_length_m=0.3))
    assert not (tmp_path / 'hand.yaml').exists()
