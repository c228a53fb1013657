"""Depth units and the robust per-keypoint depth lookup."""
import numpy as np
import pytest

from anyteleop_detection.depth import DepthLookup, depth_to_metres


def test_depth_units_16uc1_mm_and_32fc1_m():
    mm = np.array([[0, 500], [1234, 65535]], dtype=np.uint16)
    m = depth_to_metres(mm, '16UC1')
    assert np.isnan(m[0, 0]) and np.isclose(m[0, 1], 0.5) and np.isclose(m[1, 0], 1.234)
    f = np.array([[0.0, np.nan], [np.inf, 0.75]], dtype=np.float32)
    m = depth_to_metres(f, '32FC1')
    assert np.isnan(m[0, 0]) and np.isnan(m[0, 1]) and np.isnan(m[1, 0]) and np.isclose(m[1, 1], 0.75)
    with pytest.raises(ValueError, match='encoding'):
        depth_to_metres(mm, '8UC1')
    with pytest.raises(ValueError, match='uint16'):
        depth_to_metres(f, '16UC1')


def test_lookup_rejects_holes_background_and_out_of_image():
    depth = np.full((100, 100), 2.0, dtype=np.float32)          # background
    depth[40:60, 40:60] = 0.5                                    # the hand
    depth[50, 50] = np.nan                                       # a hole at the keypoint itself
    depth[45, 45] = 0.05                                         # a flying pixel (too close)
    uv = np.array([[50.5, 50.5],      # inside the hand, hole at the centre
                   [45.5, 45.5],      # inside, flying pixel at the centre
                   [40.5, 50.5],      # on the hand's edge: window half background
                   [-3.0, 10.0],      # outside the image
                   [np.nan, 3.0]])    # not finite
    z = DepthLookup(radius=2, tolerance=0.02)(depth, uv)
    assert np.allclose(z[:3], 0.5)
    assert np.isnan(z[3]) and np.isnan(z[4])


def test_lookup_invalid_when_too_few_pixels_survive():
    depth = np.full((20, 20), np.nan, dtype=np.float32)
    depth[10, 10] = 0.6
    depth[10, 11] = 0.6
    z = DepthLookup(radius=1, min_valid=3)(depth, np.array([[10.5, 10.5]]))
    assert np.isnan(z[0])
    depth[11, 10] = 0.61
    z = DepthLookup(radius=1, min_valid=3)(depth, np.array([[10.5, 10.5]]))
    assert np.isclose(z[0], 0.6)


def test_lookup_median_is_robust_to_noise():
    rng = np.random.default_rng(0)
    depth = (0.8 + rng.normal(0, 0.003, (50, 50))).astype(np.float32)
    z = DepthLookup(radius=3)(depth, np.array([[25.0, 25.0]] * 5))
    assert np.all(np.abs(z - 0.8) < 0.002)
