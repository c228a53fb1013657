"""HandDetector pipeline after MediaPipe (``assemble``) on exact synthetic hands: hand selection,
RGB-D vs RGB pose source, jumps, non-finite input, confidence. MediaPipe itself runs in test_detector_video."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from anyteleop_core.hand import mirror_keypoints
from anyteleop_core.transforms import rotation_angle_deg
from anyteleop_detection.detector import (POSE_SOURCE_NONE, POSE_SOURCE_RGB, POSE_SOURCE_RGBD, STATE_LOST,
                                          STATE_REACQUIRED, STATE_TRACKING, DetectorConfig, HandDetector,
                                          ShapeReference)
from anyteleop_detection.mediapipe_hands import MediaPipeHands, RawHand, anatomical_handedness

_spec = importlib.util.spec_from_file_location('hand_fixtures', Path(__file__).with_name('hand_fixtures.py'))
fx = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fx)
INTR = fx.intrinsics_640()
SIZE = (INTR.width, INTR.height)


def _raw(T, handedness='right', kw=None, score=0.95):
    kw = fx.make_hand(0.3) if kw is None else kw
    if handedness == 'left':
        kw = mirror_keypoints(kw)
    P = fx.camera_points(T, kw)
    world = P - P.mean(axis=0)          # MediaPipe's world landmarks: camera-aligned, centred on the hand
    return RawHand(INTR.project(P), np.zeros(21), world, handedness, score, 'x'), P


@pytest.fixture(scope='module')
def mp_hands():
    m = MediaPipeHands()
    yield m
    m.close()


def _detector(mp_hands, **kw):
    return HandDetector(DetectorConfig(**kw), mediapipe=mp_hands)


def test_rgb_pose_and_states_for_a_tracked_hand(mp_hands):
    det = _detector(mp_hands)
    rng = np.random.default_rng(0)
    T = fx.random_pose(rng, 0.5)
    states = []
    for i in range(4):
        raw, _ = _raw(T)
        r = det.assemble([raw], i / 30, SIZE, INTR)[0]
        states.append(r.state)
        assert r.pose_source == POSE_SOURCE_RGB and r.is_finite()
        assert np.linalg.norm(r.wrist_pose[:3, 3] - T[:3, 3]) < 1e-3
        assert rotation_angle_deg(r.wrist_pose[:3, :3], T[:3, :3]) < 0.1
    assert states == [STATE_REACQUIRED, STATE_TRACKING, STATE_TRACKING, STATE_TRACKING]


def test_rgbd_pose_source_and_camera_keypoints(mp_hands):
    det = _detector(mp_hands)
    T = fx.random_pose(np.random.default_rng(1), 0.5)
    raw, P = _raw(T)
    r = det.assemble([raw], 0.0, SIZE, INTR, fx.render_depth(INTR, P))[0]
    assert r.pose_source == POSE_SOURCE_RGBD and r.keypoints_camera is not None
    assert np.linalg.norm(r.wrist_pose[:3, 3] - T[:3, 3]) < 0.01
    assert np.median(np.linalg.norm(r.keypoints_camera - P, axis=1)) < 0.01
    # no usable depth -> RGB fallback, counted
    r = det.assemble([raw], 1 / 30, SIZE, INTR, np.full((480, 640), np.nan, np.float32))[0]
    assert r.pose_source == POSE_SOURCE_RGB and det.counts['depth_fit_failed'] == 1


def test_no_intrinsics_means_no_pose_but_keypoints(mp_hands):
    det = _detector(mp_hands)
    raw, _ = _raw(fx.random_pose(np.random.default_rng(2), 0.5))
    r = det.assemble([raw], 0.0, SIZE, None)[0]
    assert r.detected and r.pose_source == POSE_SOURCE_NONE and r.wrist_pose is None
    assert np.allclose(r.keypoints_wrist, fx.make_hand(0.3), atol=1e-9)


def test_both_hands_are_reported_separately(mp_hands):
    det = _detector(mp_hands, hands='both')
    rng = np.random.default_rng(3)
    right, _ = _raw(fx.random_pose(rng, 0.5), 'right')
    left, _ = _raw(fx.random_pose(rng, 0.5), 'left')
    out = det.assemble([left, right], 0.0, SIZE, INTR)
    assert [r.handedness for r in out] == ['right', 'left'] and all(r.detected for r in out)
    # the left hand's wrist-frame keypoints are the mirror of the right hand's
    assert np.allclose(out[1].keypoints_wrist, mirror_keypoints(out[0].keypoints_wrist), atol=1e-9)
    out = det.assemble([right], 1 / 30, SIZE, INTR)
    assert out[0].state == STATE_TRACKING and out[1].state == STATE_LOST and out[1].handedness == 'left'


def test_wrong_hand_is_lost_and_counted(mp_hands):
    det = _detector(mp_hands, hands='right')
    left, _ = _raw(fx.random_pose(np.random.default_rng(4), 0.5), 'left')
    r = det.assemble([left], 0.0, SIZE, INTR)[0]
    assert r.state == STATE_LOST and r.state_reason == 'wrong_hand' and det.counts['wrong_hand'] == 1


def test_implausible_jump_is_reported_as_reacquisition(mp_hands):
    det = _detector(mp_hands)
    T = fx.random_pose(np.random.default_rng(5), 0.5)
    det.assemble([_raw(T)[0]], 0.0, SIZE, INTR)
    T2 = T.copy()
    T2[0, 3] += 0.25                    # 25 cm in one frame
    r = det.assemble([_raw(T2)[0]], 1 / 30, SIZE, INTR)[0]
    assert r.state == STATE_REACQUIRED and r.state_reason == 'jump_image'


def test_non_finite_or_degenerate_input_is_lost_never_published_as_nan(mp_hands):
    det = _detector(mp_hands)
    raw, _ = _raw(fx.random_pose(np.random.default_rng(6), 0.5))
    raw.world_points[3] = np.nan
    r = det.assemble([raw], 0.0, SIZE, INTR)[0]
    assert r.state == STATE_LOST and r.is_finite()
    raw2, _ = _raw(fx.random_pose(np.random.default_rng(6), 0.5))
    raw2.world_points[:] = 0.0          # all points coincide
    r = det.assemble([raw2], 1 / 30, SIZE, INTR)[0]
    assert r.state == STATE_LOST and r.state_reason == 'degenerate' and r.is_finite()
    assert det.counts['non_finite'] + det.counts['degenerate'] >= 2


def test_confidence_drops_for_a_hand_of_another_shape_and_outside_the_image(mp_hands):
    det = _detector(mp_hands)
    rng = np.random.default_rng(7)
    T = fx.random_pose(rng, 0.5, lateral=0.0)
    for i in range(10):
        r = det.assemble([_raw(T)[0]], i / 30, SIZE, INTR)[0]
    base = r.confidence
    odd = fx.make_hand(0.3)
    odd[[8, 12, 16, 20]] += (0.0, 0.0, 0.04)   # fingertips 4 cm longer: another shape
    r = det.assemble([_raw(T, kw=odd)[0]], 10 / 30, SIZE, INTR)[0]
    assert r.confidence < 0.8 * base
    T_edge = T.copy()
    T_edge[0, 3] = 0.5 * 320 / 600 + 0.05    # hand centre on the right image border
    raw = _raw(T_edge)[0]
    inside = np.mean(raw.image_points[:, 0] <= 640)
    assert 0.1 < inside < 0.9
    r = _detector(mp_hands).assemble([raw], 0.0, SIZE, INTR)[0]
    assert np.isclose(r.confidence, 0.95 * inside)


def test_shape_reference_score():
    ref = ShapeReference(sigma=0.1, min_samples=3)
    d = np.linspace(0.2, 0.6, 20)
    assert ref.score(d) == 1.0
    for _ in range(5):
        ref.add(d)
    assert np.isclose(ref.score(d), 1.0)
    assert ref.score(d * 1.1) < 0.65
    assert ref.score(d * 1.3) < 0.02


def test_handedness_label_convention():
    assert anatomical_handedness('Left', image_mirrored=False) == 'right'
    assert anatomical_handedness('Right', image_mirrored=False) == 'left'
    assert anatomical_handedness('Right', image_mirrored=True) == 'right'
    with pytest.raises(ValueError):
        anatomical_handedness('Up', False)


def test_config_errors_are_clear():
    with pytest.raises(ValueError, match='model'):
        DetectorConfig(model='huge')
    with pytest.raises(ValueError, match='hands'):
        DetectorConfig(hands='three')
    with pytest.raises(ValueError, match='both'):
        DetectorConfig(hands='both', max_num_hands=1)
    with pytest.raises(ValueError, match='palm_length_m'):
        DetectorConfig(palm_length_m=0.5)
    with pytest.raises(ValueError, match='palm_template'):
        DetectorConfig(palm_template=(0.0,) * 5)
    with pytest.raises(ValueError, match='palm_template'):
        DetectorConfig(palm_template=(float('nan'),) * 18)


def test_operator_hand_size_from_rgbd_sets_the_rgb_distance_and_the_keypoints(mp_hands):
    """MediaPipe's local hand 20 % too small: RGB-only PnP puts the hand 20 % too far; the palm length the
    RGB-D frames measured (or the configured one) scales the keypoints and puts it at the right distance."""
    rng = np.random.default_rng(4)
    kw_true = fx.make_hand(0.3)
    det = _detector(mp_hands, filter_pose=False)
    assert np.isnan(det.palm_length_m) and det.palm_template is None
    for i in range(20):
        T = fx.random_pose(rng, 0.5)
        raw, P = _raw(T, kw=kw_true)
        raw.world_points = raw.world_points * 0.8
        det.assemble([raw], i / 30, SIZE, INTR, fx.render_depth(INTR, P))
    assert det.palm_length_m == pytest.approx(np.linalg.norm(kw_true[9]), rel=0.05)
    assert det.palm_template is not None
    T = fx.random_pose(rng, 0.6)
    raw, _ = _raw(T, kw=kw_true)
    raw.world_points = raw.world_points * 0.8
    fresh = _detector(mp_hands, filter_pose=False, estimate_hand_size=False)
    wrong = fresh.assemble([raw], 0.0, SIZE, INTR)[0]
    known = _detector(mp_hands, filter_pose=False, palm_length_m=float(np.linalg.norm(kw_true[9])))
    right = known.assemble([raw], 0.0, SIZE, INTR)[0]
    assert wrong.pose_source == right.pose_source == POSE_SOURCE_RGB
    assert np.linalg.norm(wrong.wrist_pose[:3, 3] - T[:3, 3]) > 0.05
    assert np.linalg.norm(right.wrist_pose[:3, 3] - T[:3, 3]) < 0.01
    assert np.allclose(right.keypoints_wrist, kw_true, atol=1e-6)


def test_filtered_pose_is_smooth_and_restarts_on_reacquisition(mp_hands):
    """The filter is on by default: a still hand's jittery image keypoints give a steadier pose; a jump
    (re-acquired) is taken at once, not smoothed over."""
    rng = np.random.default_rng(8)
    T = fx.random_pose(rng, 0.5)
    outs = {}
    for flt in (False, True):
        det = _detector(mp_hands, filter_pose=flt)
        noise = np.random.default_rng(1)
        poses = []
        for i in range(40):
            raw, _ = _raw(T)
            raw.image_points = raw.image_points + noise.normal(0, 1.0, (21, 2))
            poses.append(det.assemble([raw], i / 30, SIZE, INTR)[0].wrist_pose[:3, 3])
        outs[flt] = np.median(np.linalg.norm(np.diff(np.array(poses[10:]), axis=0), axis=1))
        if flt:
            T2 = T.copy()
            T2[:3, 3] += [0.3, 0.0, 0.0]
            raw, _ = _raw(T2)
            r = det.assemble([raw], 40 / 30, SIZE, INTR)[0]
            assert r.state == STATE_REACQUIRED
            assert np.linalg.norm(r.wrist_pose[:3, 3] - T2[:3, 3]) < 1e-3
    # RGB-only jitter (3.5 mm per frame here) reads as speed to the One Euro filter: it cuts it about 2.4x
    assert outs[True] < outs[False] / 2
