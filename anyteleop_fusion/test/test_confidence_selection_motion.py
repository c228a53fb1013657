"""Shape confidence, hysteresis selection and the relative-motion accumulator."""
import numpy as np
import pytest

from anyteleop_core.hand import shape_descriptor
from anyteleop_core.transforms import rotation_angle_deg, so3_exp
from anyteleop_fusion.confidence import ShapeReference, ShapeReferenceBuilder, detection_confidence, shape_error
from anyteleop_fusion.motion import MotionAccumulator
from anyteleop_fusion.selection import CameraSelector
from anyteleop_fusion.synthetic_streams import _distort_fingers


# ----------------------------------------------------------------------------- confidence

def test_reference_is_the_robust_mean_and_confidence_falls_with_shape_error(human_keypoints):
    rng = np.random.default_rng(0)
    b = ShapeReferenceBuilder()
    for kp in human_keypoints[:50]:
        b.add(shape_descriptor(kp + rng.normal(0, 0.002, kp.shape)))
    b.add(np.full(20, 9.0))                              # one garbage frame does not move the median
    ref = b.build()
    true = np.median([shape_descriptor(kp) for kp in human_keypoints[:50]], axis=0)
    assert shape_error(ref.descriptor, true) < 0.01
    good = shape_descriptor(human_keypoints[100] + rng.normal(0, 0.002, (21, 3)))
    bad = shape_descriptor(_distort_fingers(human_keypoints[100], np.array([1.3, 0.7, 1.2, 0.75, 1.3])))
    c_good, c_bad = ref.confidence(good, 0.9), ref.confidence(bad, 0.9)
    assert c_good > 0.7 and c_bad < 0.5 * c_good and c_good <= 0.9
    # monotone in the shape error, scaled by the detection score
    d = ref.descriptor.copy()
    confs = [ref.confidence(d + e, 1.0) for e in (0.0, 0.02, 0.05, 0.1)]
    assert confs == sorted(confs, reverse=True) and confs[0] == pytest.approx(1.0)
    assert ref.confidence(d, 0.5) == pytest.approx(0.5)


def test_confidence_without_reference_is_the_detection_score():
    assert detection_confidence(np.ones(20), 0.7, None) == pytest.approx(0.7)
    assert detection_confidence(np.ones(20), 1.7, None) == 1.0


def test_builder_ignores_malformed_and_scale_has_a_floor():
    b = ShapeReferenceBuilder(min_scale=0.05)
    assert b.build() is None
    b.add(np.ones(5))
    b.add(np.full(20, np.nan))
    assert len(b) == 0
    for _ in range(3):
        b.add(np.ones(20))
    assert b.build().scale == 0.05
    with pytest.raises(ValueError):
        ShapeReference(np.ones(20), 0.0)


# ----------------------------------------------------------------------------- selection

def test_selector_keeps_current_camera_within_margin():
    s = CameraSelector(margin=0.1, hold_frames=3, priority=('a', 'b'))
    assert s.select({'a': 0.8, 'b': 0.85}) == 'b'            # first choice: the best
    for _ in range(20):                                      # a slightly better: no flip
        assert s.select({'a': 0.88, 'b': 0.85}) == 'b'
    assert s.switches == 0


def test_selector_switches_after_hold_frames_or_at_once_for_a_big_drop():
    s = CameraSelector(margin=0.1, hold_frames=3, immediate_margin=0.3)
    s.select({'a': 0.9, 'b': 0.8})
    assert [s.select({'a': 0.6, 'b': 0.8}) for _ in range(3)] == ['a', 'a', 'b']
    assert s.select({'a': 0.9, 'b': 0.85}) == 'b'
    assert s.select({'a': 0.9, 'b': 0.5}) == 'a'             # by 0.4 > immediate margin
    assert s.switches == 2


def test_selector_interrupted_streak_does_not_switch():
    s = CameraSelector(margin=0.1, hold_frames=3)
    s.select({'a': 0.9, 'b': 0.8})
    seq = [{'a': 0.6, 'b': 0.8}, {'a': 0.6, 'b': 0.8}, {'a': 0.75, 'b': 0.8}, {'a': 0.6, 'b': 0.8}]
    assert [s.select(c) for c in seq] == ['a'] * 4


def test_selector_unusable_current_switches_at_once_and_none_when_nothing():
    s = CameraSelector()
    s.select({'a': 0.9, 'b': 0.2})
    assert s.select({'b': 0.2}) == 'b'
    assert s.select({}) is None
    assert s.select({'a': 0.3, 'b': 0.3}) in ('a', 'b')
    s2 = CameraSelector(min_confidence=0.5)
    assert s2.select({'a': 0.3}) is None
    with pytest.raises(ValueError):
        CameraSelector(margin=0.5, immediate_margin=0.1)


def test_selector_ties_go_to_the_earlier_camera():
    assert CameraSelector(priority=('x', 'y')).select({'y': 0.5, 'x': 0.5}) == 'x'


# ----------------------------------------------------------------------------- motion

def random_pose(rng):
    return so3_exp(rng.normal(size=3)), rng.normal(0, 0.2, 3)


def test_increments_of_one_camera_telescope_to_its_absolute_pose():
    rng = np.random.default_rng(1)
    E = so3_exp(rng.normal(size=3))
    poses = [random_pose(rng) for _ in range(50)]
    m = MotionAccumulator(orientation_gain=0, position_gain=0)
    m.anchor(E @ poses[0][0], E @ poses[0][1])
    for (R1, p1), (R2, p2) in zip(poses[:-1], poses[1:]):
        m.apply_delta(E, R1, p1, R2, p2)
    assert np.allclose(m.R, E @ poses[-1][0], atol=1e-12)
    assert np.allclose(m.p, E @ poses[-1][1], atol=1e-12)


def test_increment_is_independent_of_the_anchor_and_of_the_cameras_offset():
    """Two cameras seeing the same motion (different frames, different absolute offsets) give the same
    fused increment: the fused pose does not care which camera moved it."""
    rng = np.random.default_rng(2)
    (Rw1, pw1), (Rw2, pw2) = random_pose(rng), random_pose(rng)
    out = []
    for _ in range(2):
        E = so3_exp(rng.normal(size=3))          # camera -> operator rotation
        t = rng.normal(size=3)                   # camera position (unknown to the fusion)

        def to_cam(R, p, E=E, t=t):
            return E.T @ R, E.T @ (p - t)
        m = MotionAccumulator(0, 0)
        m.anchor(Rw1, pw1)
        m.apply_delta(E, *to_cam(Rw1, pw1), *to_cam(Rw2, pw2))
        out.append((m.R, m.p))
    assert np.allclose(out[0][0], Rw2, atol=1e-12) and np.allclose(out[1][0], Rw2, atol=1e-12)
    assert np.allclose(out[0][1], pw2) and np.allclose(out[1][1], pw2)


def test_pulls_move_a_fraction_of_the_offset_per_frame():
    m = MotionAccumulator(orientation_gain=0.1, position_gain=0.1)
    m.anchor(np.eye(3), np.zeros(3))
    target = so3_exp(np.array([0.0, 0.0, np.radians(10)]))
    m.pull_orientation(target)
    assert rotation_angle_deg(m.R, np.eye(3)) == pytest.approx(1.0, rel=1e-6)
    m.pull_position(np.array([0.02, 0.0, 0.0]))
    assert np.allclose(m.p, [0.002, 0, 0])
    with pytest.raises(ValueError):
        MotionAccumulator(orientation_gain=2.0)
