"""Wrist pose estimators on exact ground truth: known wrist poses, projected keypoints, rendered depth.

Noise model (what MediaPipe gives, ../shared/notes/synthetic-hand.md):
image keypoints with 3 px Gaussian noise; the metric local hand (MediaPipe's
world landmarks) scaled by 0.97-1.03, per-point noise, a few degrees of
orientation error; depth with 2 mm noise and self-occlusion from the
rendered capsule hand.
"""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from anyteleop_core.hand import palm_length, to_wrist_frame
from anyteleop_core.transforms import make_transform, rigid_fit, rotation_angle_deg, so3_exp
from anyteleop_detection.wrist_pose import (PALM_INDICES, SURFACE_DEPTH_PER_PALM, HandSizeEstimator, RgbdWristPose,
                                            RgbWristPose, scale_to_palm_length, translation_given_rotation,
                                            weak_perspective)

_spec = importlib.util.spec_from_file_location('hand_fixtures', Path(__file__).with_name('hand_fixtures.py'))
fx = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fx)

INTR = fx.intrinsics_640()


def _rgbd(**kw) -> RgbdWristPose:
    """The RGB-D estimator with the capsule hand's skin-to-joint depths."""
    return RgbdWristPose(surface_depth_per_palm=fx.SURFACE_DEPTH_PER_PALM, **kw)


def _case(rng, distance, px_noise=3.0, local_noise=0.0, rot_err_deg=5.0, depth=True):
    kw_true = fx.make_hand(rng.uniform(0.0, 0.7), rng.uniform(0, 0.3), rng.uniform(0, 0.6))
    T = fx.random_pose(rng, distance)
    P = fx.camera_points(T, kw_true)
    uv = INTR.project(P) + rng.normal(0, px_noise, (21, 2))
    Rerr = so3_exp(rng.normal(size=3) * np.radians(rot_err_deg) / np.sqrt(3))
    world = (kw_true * rng.uniform(0.97, 1.03)) @ (Rerr @ T[:3, :3]).T + rng.normal(0, local_noise, (21, 3)) \
        + rng.normal(0, 0.05, 3)
    kw, T_world = to_wrist_frame(world)
    d = None
    if depth:
        d = fx.render_depth(INTR, P) + rng.normal(0, 0.002, (INTR.height, INTR.width)).astype(np.float32)
    return T, P, uv, kw, T_world[:3, :3], d


def _errors(T_est, T_ref):
    return np.linalg.norm(T_est[:3, 3] - T_ref[:3, 3]), rotation_angle_deg(T_est[:3, :3], T_ref[:3, :3])


def test_linear_translation_is_exact_without_noise():
    rng = np.random.default_rng(0)
    kw = fx.make_hand(0.4)
    T = fx.random_pose(rng, 0.6)
    xn = INTR.normalize(INTR.project(fx.camera_points(T, kw)))
    t, cond = translation_given_rotation(T[:3, :3], kw, xn)
    assert np.allclose(t, T[:3, 3], atol=1e-9) and cond < 1e6


def test_weak_perspective_is_close_for_a_fronto_parallel_hand():
    kw = fx.make_hand(0.0)
    R = np.column_stack([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T = make_transform(R, [0.02, 0.05, 0.6])
    t = weak_perspective(R, kw, INTR.project(fx.camera_points(T, kw)), INTR)
    assert np.linalg.norm(t - T[:3, 3]) < 0.01


@pytest.mark.parametrize('distance', [0.3, 0.5, 0.8])
def test_rgbd_pose_within_1cm_and_3deg(distance):
    """Exact local hand, 3 px image noise, 2 mm depth noise, self-occluding rendered hand."""
    rng = np.random.default_rng(int(distance * 100))
    pos, rot, inl = [], [], []
    for _ in range(20):
        T, P, uv, _, _, depth = _case(rng, distance, local_noise=0.0)
        kw_true = to_wrist_frame(P)[0]
        est = _rgbd().estimate(kw_true, uv, depth, INTR)
        assert est is not None and est.method == 'rgbd'
        e_p, e_r = _errors(est.T, T)
        pos.append(e_p)
        rot.append(e_r)
        inl.append(est.inliers.mean())
        assert np.all(np.isfinite(est.points_camera))
    print(f'\nRGB-D at {distance} m: position {np.median(pos) * 1000:.1f} mm median, '
          f'{np.percentile(pos, 90) * 1000:.1f} p90; rotation {np.median(rot):.2f} deg median, '
          f'{np.percentile(rot, 90):.2f} p90; inliers {np.mean(inl):.2f}')
    assert np.percentile(pos, 90) < 0.01
    assert np.median(rot) < 3.0
    if distance <= 0.5:
        assert np.percentile(rot, 90) < 3.0


def test_rgbd_with_noisy_local_hand_matches_the_best_rigid_placement():
    """With a noisy local hand the reference is that hand's best placement on the true points."""
    rng = np.random.default_rng(7)
    pos, rot = [], []
    for _ in range(20):
        T, P, uv, kw, _, depth = _case(rng, 0.5, local_noise=0.003)
        est = _rgbd().estimate(kw, uv, depth, INTR)
        e_p, e_r = _errors(est.T, rigid_fit(kw, P))
        pos.append(e_p)
        rot.append(e_r)
    assert np.median(pos) < 0.01 and np.median(rot) < 3.0


def test_rgbd_rejects_keypoints_whose_depth_disagrees():
    rng = np.random.default_rng(3)
    T, P, uv, _, _, depth = _case(rng, 0.5)
    kw = to_wrist_frame(P)[0]
    bad = [4, 8, 12]                     # fingertips: paint a nearer object over them
    for i in bad:
        u, v = np.floor(uv[i]).astype(int)
        depth[v - 4:v + 5, u - 4:u + 5] = P[i, 2] - 0.08
    est = _rgbd().estimate(kw, uv, depth, INTR)
    assert not est.inliers[bad].any()
    e_p, e_r = _errors(est.T, T)
    assert e_p < 0.01 and e_r < 4.0


def test_rgbd_returns_none_without_usable_depth():
    rng = np.random.default_rng(4)
    T, P, uv, kw, _, depth = _case(rng, 0.5)
    assert _rgbd().estimate(kw, uv, np.full_like(depth, np.nan), INTR) is None


def test_rgb_only_error_as_a_function_of_distance():
    """Reported: RGB-only position error grows with distance; < 5 cm at 0.5 m."""
    rng = np.random.default_rng(11)
    table = {}
    for distance in (0.3, 0.5, 0.8, 1.2):
        pos, rot = [], []
        for _ in range(30):
            T, P, uv, kw, R_local, _ = _case(rng, distance, local_noise=0.002, depth=False)
            est = RgbWristPose().estimate(kw, R_local, uv, INTR)
            assert est is not None and np.all(np.isfinite(est.T))
            pos.append(_errors(est.T, T)[0])                    # against the true wrist position
            rot.append(_errors(est.T, rigid_fit(kw, P))[1])     # against this local hand's best orientation
        table[distance] = (np.median(pos), np.percentile(pos, 90), np.median(rot))
    print('\nRGB-only wrist pose: distance -> position median / p90 (mm), rotation median (deg)')
    for d, (m, p90, r) in table.items():
        print(f'  {d:.1f} m: {m * 1000:6.1f} / {p90 * 1000:6.1f} mm, {r:5.2f} deg')
    assert table[0.5][1] < 0.05
    assert table[0.3][0] < table[1.2][0]


def test_rgb_weak_perspective_fallback_when_pnp_fails():
    rng = np.random.default_rng(5)
    T, P, uv, kw, R_local, _ = _case(rng, 0.5, depth=False)
    est = RgbWristPose(max_reprojection_px=1e-6).estimate(kw, R_local, uv, INTR)
    assert est.method == 'weak_perspective'
    assert np.linalg.norm(est.T[:3, 3] - T[:3, 3]) < 0.1


def test_rgb_refinement_improves_orientation_over_the_local_frame():
    rng = np.random.default_rng(6)
    refined, local = [], []
    for _ in range(30):
        T, P, uv, kw, R_local, _ = _case(rng, 0.5, depth=False, rot_err_deg=8.0)
        ref = rigid_fit(kw, P)
        refined.append(_errors(RgbWristPose(refine=True).estimate(kw, R_local, uv, INTR).T, ref)[1])
        local.append(_errors(RgbWristPose(refine=False).estimate(kw, R_local, uv, INTR).T, ref)[1])
    assert np.median(refined) < np.median(local)


# ---------------------------------------------------------------- operator hand size and palm fit
def _wrong_fingers(rng, kw_true, scale=1.0, finger_noise=0.012):
    """MediaPipe-like local hand: the palm right up to ``scale``, the finger joints off by ``finger_noise``."""
    kw = kw_true * scale
    fingers = ~np.isin(np.arange(21), PALM_INDICES)
    kw[fingers] += rng.normal(0, finger_noise, (fingers.sum(), 3))
    return kw


def test_scale_to_palm_length_sets_the_palm_and_keeps_proportions():
    kw = fx.make_hand(0.3)
    out = scale_to_palm_length(kw, 0.09)
    assert palm_length(out) == pytest.approx(0.09)
    assert np.allclose(out / palm_length(out), kw / palm_length(kw))
    assert scale_to_palm_length(kw, 0.0) is kw or np.array_equal(scale_to_palm_length(kw, 0.0), kw)


def test_hand_size_estimator_recovers_palm_length_and_shape_from_rgbd():
    """The local hand is 20 % too small (MediaPipe's one hand size): depth gives the true palm."""
    rng = np.random.default_rng(11)
    est = HandSizeEstimator(min_frames=10)
    kw_true = None
    for i in range(25):
        T, P, uv, _, _, depth = _case(rng, 0.45)
        kw_true = to_wrist_frame(P)[0]
        kw = kw_true * 0.8
        pose = _rgbd().estimate(kw, uv, depth, INTR)
        if i < 5:
            assert math.isnan(est.palm_length_m()) or len(est) >= est.min_frames
        est.add(kw, pose.points_camera, pose.inliers)
    assert est.palm_length_m() == pytest.approx(palm_length(kw_true), rel=0.05)
    template = est.palm_template()
    assert template.shape == (6, 3)
    # the fixture hands vary their thumb only: the finger MCPs and the wrist are the same in every case
    mcp = [0, 2, 3, 4, 5]
    assert np.max(np.linalg.norm(template[mcp] - kw_true[PALM_INDICES][mcp], axis=1)) < 0.006


def test_hand_size_estimator_ignores_too_few_palm_points_and_implausible_sizes():
    est = HandSizeEstimator(min_frames=1)
    kw = fx.make_hand(0.3)
    P = kw + [0.0, 0.0, 0.5]
    few = np.zeros(21, bool)
    few[PALM_INDICES[:3]] = True
    assert not est.add(kw, P, few)
    assert not est.add(kw, (kw * 5.0) + [0.0, 0.0, 0.5], np.ones(21, bool))   # a 40 cm palm
    assert math.isnan(est.palm_length_m()) and est.palm_template() is None
    assert est.add(kw, P, np.ones(21, bool))
    assert est.palm_length_m() == pytest.approx(palm_length(kw))


@pytest.mark.parametrize('depth', [True, False])
def test_palm_fit_against_the_operator_palm_beats_the_all_keypoint_fit(depth):
    """Fingers 12 mm off (what MediaPipe's metric landmarks do): the palm fit's rotation is better."""
    rng = np.random.default_rng(21 + depth)
    before, after, used = [], [], []
    for _ in range(30):
        T, P, uv, _, R_local, d = _case(rng, 0.45, px_noise=2.0, depth=depth)
        kw_true = to_wrist_frame(P)[0]
        kw = _wrong_fingers(rng, kw_true)
        palm = kw_true[PALM_INDICES]
        if depth:
            a = _rgbd().estimate(kw, uv, d, INTR)
            b = _rgbd().estimate(kw, uv, d, INTR, palm_template=palm)
        else:
            a = RgbWristPose().estimate(kw, R_local, uv, INTR)
            b = RgbWristPose().estimate(kw, R_local, uv, INTR, palm_template=palm)
        before.append(_errors(a.T, T)[1])
        after.append(_errors(b.T, T)[1])
        used.append(b.palm_fit)
        assert not a.palm_fit
    print(f'\npalm fit ({"RGB-D" if depth else "RGB"}): rotation {np.median(before):.1f} -> '
          f'{np.median(after):.1f} deg median, used {np.mean(used):.2f}')
    assert np.mean(used) > 0.8
    # RGB: the image keypoints of the fingers still constrain the all-keypoint refinement, the gain is smaller
    assert np.median(after) < (0.75 if depth else 0.95) * np.median(before)


def test_palm_fit_is_rejected_beyond_its_gate():
    """A palm template that does not fit (a mirrored, rotated palm) never takes over the rotation."""
    rng = np.random.default_rng(5)
    T, P, uv, _, _, d = _case(rng, 0.45)
    kw = to_wrist_frame(P)[0]
    wrong = kw[PALM_INDICES] @ so3_exp(np.array([0.0, 0.0, np.radians(90.0)])).T
    ref = _rgbd().estimate(kw, uv, d, INTR)
    est = _rgbd(palm_gate_deg=10.0).estimate(kw, uv, d, INTR, palm_template=wrong)
    assert not est.palm_fit
    assert np.allclose(est.T, ref.T)


@pytest.mark.parametrize('scale', [1.0, 1.3])
def test_rgbd_adds_the_skin_to_joint_depth_in_proportion_to_the_palm_length(scale):
    """A flat hand facing the camera over a flat depth of 0.5 m: each depth-inlier keypoint is placed
    ``SURFACE_DEPTH_PER_PALM`` x the palm length behind the surface (a larger hand is thicker)."""
    kw = fx.make_hand(0.0, 0.0, 0.0) * scale
    T = fx.random_pose(np.random.default_rng(1), 0.5, max_tilt_deg=0.0, lateral=0.0)
    uv = INTR.project(fx.camera_points(T, kw))
    est = RgbdWristPose().estimate(kw, uv, np.full((INTR.height, INTR.width), 0.5, np.float32), INTR)
    assert est is not None and est.inliers.sum() >= 6
    expected = 0.5 + SURFACE_DEPTH_PER_PALM * palm_length(kw)
    assert np.allclose(est.points_camera[est.inliers, 2], expected[est.inliers], atol=1e-6)


def test_rgbd_wrist_position_from_the_palm_fit_averages_out_the_wrist_landmark_noise():
    """MediaPipe's wrist landmark is its least precise palm landmark: with it 8 px off (7 mm at 0.5 m; the
    MCPs 1 px), the measured-wrist position follows it; with the operator's palm the six palm landmarks
    place the wrist."""
    rng = np.random.default_rng(11)
    measured, palm_fit, used = [], [], []
    for _ in range(20):
        T, P, uv, _, _, d = _case(rng, 0.5, px_noise=1.0)
        kw = to_wrist_frame(P)[0]
        uv = uv.copy()
        uv[0] += rng.normal(0.0, 8.0, 2)
        a = _rgbd(palm_position=False).estimate(kw, uv, d, INTR, palm_template=kw[PALM_INDICES])
        b = _rgbd().estimate(kw, uv, d, INTR, palm_template=kw[PALM_INDICES])
        used.append(b.palm_fit)
        measured.append(_errors(a.T, T)[0])
        palm_fit.append(_errors(b.T, T)[0])
    print(f'\nwrist landmark 8 px off: position {np.median(measured) * 1e3:.1f} mm (measured wrist) -> '
          f'{np.median(palm_fit) * 1e3:.1f} mm (palm fit) median, palm fit used {np.mean(used):.2f}')
    assert np.mean(used) > 0.8
    assert np.median(palm_fit) < 0.75 * np.median(measured)
