"""Robust SO(3) averaging: exactness, invariance, noise averaging, outlier rejection."""
import numpy as np
import pytest

from anyteleop_core.transforms import rotation_angle_deg, so3_exp
from anyteleop_fusion.rotation_averaging import (angles_to, geodesic_median, karcher_mean, medoid,
                                                 robust_rotation_average)


def random_rotation(rng):
    return so3_exp(rng.normal(size=3) * 2.0)


def noisy(R, rng, n, sigma_deg):
    return np.array([R @ so3_exp(rng.normal(0, np.radians(sigma_deg), 3)) for _ in range(n)])


def test_identical_samples_give_that_rotation():
    rng = np.random.default_rng(0)
    R = random_rotation(rng)
    avg = robust_rotation_average(np.array([R] * 10))
    assert rotation_angle_deg(avg.R, R) < 1e-6
    assert avg.inliers.all() and avg.residual_deg < 1e-6


def test_estimate_is_a_rotation():
    rng = np.random.default_rng(1)
    avg = robust_rotation_average(noisy(random_rotation(rng), rng, 30, 10.0))
    assert np.allclose(avg.R @ avg.R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(avg.R) == pytest.approx(1.0)


def test_left_invariance():
    """Averaging Q R_i gives Q times the average of R_i (the estimate does not depend on the frame)."""
    rng = np.random.default_rng(2)
    Rs = noisy(random_rotation(rng), rng, 25, 8.0)
    Q = random_rotation(rng)
    a = robust_rotation_average(Rs).R
    b = robust_rotation_average(np.einsum('ij,njk->nik', Q, Rs)).R
    assert rotation_angle_deg(Q @ a, b) < 1e-5


def test_noise_averages_down_with_more_frames():
    rng = np.random.default_rng(3)
    errs = {}
    for n in (5, 50, 500):
        e = []
        for _ in range(10):
            R = random_rotation(rng)
            e.append(rotation_angle_deg(robust_rotation_average(noisy(R, rng, n, 5.0)).R, R))
        errs[n] = np.mean(e)
    assert errs[500] < errs[50] < errs[5]
    # per-axis sigma 5 deg: the mean of n samples errs ~ 5 * sqrt(3 / n) deg
    assert errs[50] < 2.0


def test_residual_measures_the_spread():
    rng = np.random.default_rng(4)
    avg = robust_rotation_average(noisy(np.eye(3), rng, 400, 4.0))
    # RMS angle of isotropic noise with per-axis sigma s is s * sqrt(3)
    assert avg.residual_deg == pytest.approx(4.0 * np.sqrt(3), rel=0.15)


@pytest.mark.parametrize('fraction', [0.1, 0.3, 0.45])
def test_gross_outliers_are_rejected(fraction):
    rng = np.random.default_rng(5)
    R = random_rotation(rng)
    n = 60
    k = int(fraction * n)
    Rs = noisy(R, rng, n, 3.0)
    bad = rng.choice(n, k, replace=False)
    for i in bad:
        Rs[i] = random_rotation(rng)
    avg = robust_rotation_average(Rs)
    assert rotation_angle_deg(avg.R, R) < 2.0
    assert not avg.inliers[bad][angles_to(R, Rs[bad]) > np.radians(20)].any()
    # a plain chordal/Karcher mean of all samples is pulled far away
    assert rotation_angle_deg(karcher_mean(Rs), R) > rotation_angle_deg(avg.R, R)


def test_median_resists_outliers_better_than_mean():
    rng = np.random.default_rng(6)
    Rs = noisy(np.eye(3), rng, 20, 1.0)
    Rs[:5] = so3_exp(np.array([0.0, 0.0, np.radians(90)]))       # 25 % at 90 deg
    assert rotation_angle_deg(geodesic_median(Rs), np.eye(3)) < 3.0
    assert rotation_angle_deg(karcher_mean(Rs), np.eye(3)) > 15.0


def test_medoid_is_a_central_sample():
    Rs = np.array([so3_exp(np.array([0, 0, a])) for a in np.radians([-10, -1, 0.5, 2, 40])])
    assert medoid(Rs) in (1, 2)


def test_bad_shape_is_an_error():
    with pytest.raises(ValueError, match='rotations'):
        robust_rotation_average(np.zeros((0, 3, 3)))
    with pytest.raises(ValueError, match='rotations'):
        robust_rotation_average(np.zeros((4, 3)))
