"""Hand skeleton: spheres and unit cylinders posed onto the 21 keypoints."""
import numpy as np
import pytest

from anyteleop_core.hand import BONES
from anyteleop_core.transforms import make_transform, rpy_to_matrix
from anyteleop_web import hand_skeleton as hs


def test_bone_transform_maps_the_unit_cylinder_onto_the_segment():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3)
        T = hs.bone_transform(a, b)
        ends = [T @ np.array([0, s, 0, 1.0]) for s in (-0.5, 0.5)]
        assert np.allclose(ends[0][:3], a) and np.allclose(ends[1][:3], b)
        x, z = T[:3, 0], T[:3, 2]
        assert np.isclose(np.linalg.norm(x), 1) and np.isclose(np.linalg.norm(z), 1)   # radius unscaled
        assert abs(x @ z) < 1e-9 and abs(x @ (b - a)) < 1e-9 and abs(z @ (b - a)) < 1e-9


def test_degenerate_bone_is_finite():
    T = hs.bone_transform(np.ones(3), np.ones(3))
    assert np.all(np.isfinite(T)) and T[1, 1] == hs.MIN_BONE_LENGTH


def test_bone_transforms_poses_every_bone_of_a_batch_on_its_own():
    """The batched form: a zero-length bone and a bone along x (the other helper axis) in the same batch as
    ordinary ones; each row maps the unit cylinder onto its own segment, unscaled across it."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 3))
    b = rng.normal(size=(6, 3))
    b[1] = a[1]                                   # degenerate
    b[2] = a[2] + [0.2, 0.01, 0.0]                # along x: helper z
    b[3] = a[3] + [0.5 * hs.MIN_BONE_LENGTH, 0, 0]
    T = hs.bone_transforms(a, b)
    assert T.shape == (6, 4, 4) and np.all(np.isfinite(T)) and np.all(T[:, 3] == [0, 0, 0, 1])
    for i in (0, 2, 4, 5):
        ends = [T[i] @ np.array([0, s, 0, 1.0]) for s in (-0.5, 0.5)]
        assert np.allclose(ends[0][:3], a[i]) and np.allclose(ends[1][:3], b[i])
        x, z = T[i, :3, 0], T[i, :3, 2]
        assert np.isclose(np.linalg.norm(x), 1) and np.isclose(np.linalg.norm(z), 1)
        assert abs(x @ z) < 1e-9 and abs(x @ (b[i] - a[i])) < 1e-9
    for i in (1, 3):
        assert np.allclose(T[i, :3, :3], np.diag([1.0, hs.MIN_BONE_LENGTH, 1.0]))
        assert np.allclose(T[i, :3, 3], (a[i] + b[i]) / 2)


def test_keypoints_in_world_composes_the_frames():
    kp = np.random.default_rng(1).normal(size=(21, 3)) * 0.05
    W = make_transform(rpy_to_matrix(0.1, 0.2, 0.3), [0.0, 0.1, 0.5])
    A = make_transform(rpy_to_matrix(-0.4, 0.0, 1.0), [1.0, 2.0, 3.0])
    P = hs.keypoints_in_world(kp.reshape(-1), W, A)
    expect = (A @ W @ np.c_[kp, np.ones(21)].T).T[:, :3]
    assert np.allclose(P, expect)


def test_default_anchor_is_a_rotation_looking_along_world_x():
    R = hs.DEFAULT_ANCHOR[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1)
    assert np.allclose(R @ [0, 0, 1], [1, 0, 0])        # optical z (forward) -> world +x
    assert np.allclose(R @ [0, 1, 0], [0, 0, -1])       # optical y (down) -> world -z


def test_skeleton_has_a_sphere_per_keypoint_and_a_bone_per_bone():
    P = np.random.default_rng(2).normal(size=(21, 3))
    tf = hs.skeleton_transforms(P)
    assert len(tf) == 21 + 20
    for k in range(21):
        assert np.allclose(tf[f'joint_{k}'][:3, 3], P[k])
    for parent, child in BONES:
        assert np.allclose(tf[f'bone_{child}'][:3, 3], (P[parent] + P[child]) / 2)
    with pytest.raises(ValueError):
        hs.skeleton_transforms(np.full((21, 3), np.nan))


def test_colours_per_finger():
    assert hs.joint_rgba(0) == hs.PALM_RGBA
    assert hs.joint_rgba(4) == hs.FINGER_RGBA[0] and hs.joint_rgba(20) == hs.FINGER_RGBA[4]
    assert hs.bone_rgba((0, 5)) == hs.PALM_RGBA and hs.bone_rgba((0, 1)) == hs.FINGER_RGBA[0]
