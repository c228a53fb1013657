"""The wrist pose / keypoint filter: jitter removed at rest, at most one frame of lag in motion, restarts."""
import numpy as np

from anyteleop_core.transforms import make_transform, rotation_angle_deg, so3_exp
from anyteleop_detection.pose_filter import PoseFilter

FPS = 30.0


def _run(f, poses, kw=None, rng=None, pos_noise=0.0, rot_noise_deg=0.0):
    out = []
    for i, T in enumerate(poses):
        Tn = T.copy()
        if rng is not None:
            Tn[:3, 3] += rng.normal(0, pos_noise, 3)
            Tn[:3, :3] = T[:3, :3] @ so3_exp(rng.normal(0, np.radians(rot_noise_deg), 3))
        out.append(f.update(i / FPS, Tn, np.zeros((21, 3)) if kw is None else kw[i])[0])
    return out


def _step_sizes(poses):
    dp = [np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in zip(poses, poses[1:])]
    dr = [rotation_angle_deg(a[:3, :3], b[:3, :3]) for a, b in zip(poses, poses[1:])]
    return np.median(dp), np.median(dr)


def test_jitter_at_rest_is_cut_at_least_threefold():
    rng = np.random.default_rng(0)
    still = [make_transform(np.eye(3), [0.0, 0.0, 0.5])] * 90
    raw = _run(PoseFilter(), still, rng=np.random.default_rng(0), pos_noise=0.0003, rot_noise_deg=0.2)
    rng = np.random.default_rng(0)
    noisy = []
    for T in still:
        Tn = T.copy()
        Tn[:3, 3] += rng.normal(0, 0.0003, 3)
        Tn[:3, :3] = so3_exp(rng.normal(0, np.radians(0.2), 3))
        noisy.append(Tn)
    jp, jr = _step_sizes(raw[30:])
    np_, nr = _step_sizes(noisy[30:])
    assert jp < np_ / 3 and jr < nr / 3
    assert all(np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9) for T in raw)


def _lag_frames(est, truth):
    idx = np.arange(len(truth), dtype=float)
    best = min(np.arange(-3, 3.01, 0.05), key=lambda d: np.mean(
        [(e - np.interp(i - d, idx, truth)) ** 2 for i, e in zip(idx[10:], est[10:])]))
    return float(best)


def test_lag_in_motion_is_at_most_one_frame():
    """A min-jerk reach of 0.3 m in 1 s and a 90 deg turn: the filtered output trails by <= 1 frame."""
    n = 45
    s = np.arange(n) / (n - 1)
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    poses = [make_transform(so3_exp(np.array([0.0, 0.0, np.radians(90.0) * m])), [0.3 * m, 0.0, 0.5]) for m in mj]
    out = _run(PoseFilter(), poses)
    x = np.array([T[0, 3] for T in out])
    yaw = np.array([np.arctan2(T[1, 0], T[0, 0]) for T in out])
    assert abs(_lag_frames(x, 0.3 * mj)) <= 1.0
    assert abs(_lag_frames(yaw, np.radians(90.0) * mj)) <= 1.0
    # and it ends where the motion ends
    assert np.linalg.norm(out[-1][:3, 3] - poses[-1][:3, 3]) < 0.01


def test_keypoints_are_filtered_and_a_gap_restarts_the_filter():
    f = PoseFilter()
    T = make_transform(np.eye(3), [0.0, 0.0, 0.5])
    kw0, kw1 = np.zeros((21, 3)), np.full((21, 3), 0.01)
    f.update(0.0, T, kw0)
    _, k = f.update(1 / FPS, T, kw1)
    assert 0.0 < k[0, 0] <= 0.01
    T2 = make_transform(np.eye(3), [0.2, 0.0, 0.5])
    T_out, k = f.update(2.0, T2, kw0)          # 2 s later: a new start, nothing carried over
    assert np.allclose(T_out, T2) and np.allclose(k, kw0)
    T_out, _ = f.update(2.0 - 0.1, T, kw0)     # time going backwards restarts too
    assert np.allclose(T_out, T)
    T_out, k = f.update(2.0, None, kw1)        # no pose this frame: keypoints only
    assert T_out is None and np.all(np.isfinite(k))
