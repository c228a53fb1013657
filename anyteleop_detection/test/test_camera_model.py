"""Intrinsics: projection conventions, the camera_info YAML format, crop/resize, the FOV guess."""
import math

import numpy as np
import pytest

from anyteleop_detection.camera_model import (CameraIntrinsics, center_crop_box, load_camera_info_yaml,
                                              save_camera_info_yaml)


def _points(rng, n=50):
    return np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n), rng.uniform(0.3, 2.0, n)])


def test_principal_point_projects_to_image_centre_in_corner_pixels():
    intr = CameraIntrinsics.from_fov(640, 480, 60.0)
    uv = intr.project(np.array([[0.0, 0.0, 1.0]]))
    # K convention: centre of the image at (W-1)/2; corner-origin keypoints: W/2
    assert np.allclose(uv, [[320.0, 240.0]])
    assert intr.source == 'fov_guess'
    assert math.isclose(intr.hfov_deg, 60.0)


def test_project_normalize_backproject_round_trip_with_and_without_distortion():
    rng = np.random.default_rng(0)
    P = _points(rng)
    for d in ((), (0.1, -0.05, 0.001, -0.0005, 0.01)):
        intr = CameraIntrinsics(640, 480, 610.0, 605.0, 318.2, 243.9, d)
        uv = intr.project(P)
        back = intr.backproject(uv, P[:, 2])
        assert np.allclose(back, P, atol=1e-6), d


def test_crop_resize_intrinsics_follow_the_pixels():
    rng = np.random.default_rng(1)
    P = _points(rng)
    big = CameraIntrinsics(1280, 720, 900.0, 900.0, 640.3, 359.1)
    x0, y0, w, h = center_crop_box(1280, 720, 640, 480)
    assert (x0, y0, w, h) == (160, 0, 960, 720)
    small = big.cropped_resized(x0, y0, w, h, 640, 480)
    uv_big = big.project(P)
    # corner-origin pixel coordinates scale exactly: u' = (u - x0) * s
    uv_expected = (uv_big - [x0, y0]) * (640 / 960)
    assert np.allclose(small.project(P), uv_expected, atol=1e-9)


def test_mirrored_intrinsics_match_a_flipped_image():
    intr = CameraIntrinsics(640, 480, 600.0, 600.0, 300.0, 240.0)
    P = np.array([[0.1, 0.05, 1.0]])
    u = intr.project(P)[0, 0]
    Pm = P * [-1, 1, 1]
    assert math.isclose(intr.mirrored().project(Pm)[0, 0], 640 - u)


def test_camera_info_yaml_round_trip(tmp_path):
    intr = CameraIntrinsics(640, 480, 615.2, 614.8, 321.4, 238.7, (0.12, -0.2, 0.001, 0.0, 0.05))
    path = tmp_path / 'cam.yaml'
    save_camera_info_yaml(intr, path, 'cam0')
    back = load_camera_info_yaml(path)
    assert back.source == 'file'
    assert np.allclose(back.K, intr.K) and np.allclose(back.D, intr.D)
    assert (back.width, back.height) == (640, 480)


def test_camera_info_yaml_errors_name_file_and_key(tmp_path):
    with pytest.raises(FileNotFoundError, match='missing.yaml'):
        load_camera_info_yaml(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('image_width: 640\nimage_height: 480\n')
    with pytest.raises(KeyError, match=r'bad\.yaml.*camera_matrix'):
        load_camera_info_yaml(bad)
    bad.write_text('image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [1, 2, 3]}\n')
    with pytest.raises(ValueError, match=r'bad\.yaml.*camera_matrix'):
        load_camera_info_yaml(bad)
    bad.write_text('image_width: 640\nimage_height: 480\n'
                   'camera_matrix: {rows: 3, cols: 3, data: [0, 0, 320, 0, 0, 240, 0, 0, 1]}\n')
    with pytest.raises(ValueError, match='focal lengths must be positive'):
        load_camera_info_yaml(bad)


def test_invalid_intrinsics_are_rejected():
    with pytest.raises(ValueError):
        CameraIntrinsics(640, 480, float('nan'), 600.0, 320.0, 240.0)
    with pytest.raises(ValueError):
        CameraIntrinsics(0, 480, 600.0, 600.0, 320.0, 240.0)
    with pytest.raises(ValueError):
        CameraIntrinsics.from_fov(640, 480, 0.0)
