"""Every optimiser on every hand, on the recorded human keypoints (../shared/data/human_joint_right.npz)."""
import numpy as np
import pytest

from anyteleop_core.hand import mirror_keypoints
from anyteleop_core.robots import project_root
from anyteleop_ros.testing import shared_data
from anyteleop_retargeting.config import load_config
from anyteleop_retargeting.retargeter import Retargeter

CONFIGS = project_root() / 'config' / 'retargeting'
#: mean / worst fingertip-vector (residual) error over the 621 frames, metres: measured values
#: (docs/retargeting.md) plus a margin. A robot hand of other proportions cannot match a human exactly.
ERROR_BOUNDS = {
    'allegro_right': (0.055, 0.10), 'allegro_left': (0.055, 0.10), 'allegro_right_dexpilot': (0.045, 0.075),
    'allegro_right_position': (0.06, 0.095), 'inspire_right': (0.035, 0.065), 'inspire_left': (0.035, 0.065),
    'inspire_right_dexpilot': (0.04, 0.065), 'leap_right': (0.02, 0.065), 'leap_left': (0.02, 0.065),
    'leap_right_dexpilot': (0.022, 0.05), 'dclaw': (0.045, 0.07), 'parallel_gripper': (0.002, 0.03),
    'panda_hand': (0.002, 0.03),
}


@pytest.fixture(scope='module')
def human():
    return np.load(shared_data('human_joint_right.npz'))['keypoints']


def test_every_config_has_a_bound():
    assert sorted(p.stem for p in CONFIGS.glob('*.yaml')) == sorted(ERROR_BOUNDS)


@pytest.mark.parametrize('name', sorted(ERROR_BOUNDS))
def test_error_within_bounds_and_output_within_limits(name, human):
    rt = Retargeter.from_file(CONFIGS / f'{name}.yaml')
    hand = rt.hand
    errors = []
    for frame in human:
        out = rt.retarget(frame, 'right')
        errors.append(out.error_m)
        for q in (out.q, out.q_raw):
            assert np.all(np.isfinite(q))
            assert np.all(q >= hand.lower - 1e-9) and np.all(q <= hand.upper + 1e-9)
        for m in hand.mimics:
            assert out.q[hand.joint_index(m.joint)] == pytest.approx(
                m.multiplier * out.q[hand.joint_index(m.source)] + m.offset, abs=1e-9)
    mean_bound, max_bound = ERROR_BOUNDS[name]
    assert np.mean(errors) < mean_bound
    assert np.max(errors) < max_bound


@pytest.mark.parametrize('name', ['allegro_right', 'inspire_right', 'leap_right', 'dclaw', 'allegro_right_position'])
def test_known_robot_pose_is_recovered(name):
    """Keypoints made from a robot pose's own link positions give back that pose's vectors."""
    rt = Retargeter.from_file(CONFIGS / f'{name}.yaml')
    cfg, jm, opt = rt.config, rt.joint_map, rt.optimizer
    rng = np.random.default_rng(1)
    for _ in range(3):
        x_true = jm.x_middle() + rng.uniform(-0.2, 0.2, jm.nx) * (jm.x_upper - jm.x_lower)
        x_true = np.clip(x_true, jm.x_lower, jm.x_upper)
        P = dict(zip(opt.kin.links, opt.kin.positions(x_true)))
        kp = np.zeros((21, 3))
        kp[9] = (0.0, 0.0, 0.09)                       # a plausible palm for the input checks
        if cfg.type == 'vector':
            origin = P[cfg.origin_links[0]]
            for o, t, (a, b) in zip(cfg.origin_links, cfg.task_links, cfg.human_indices.T):
                if o == cfg.origin_links[0] and a == 0:
                    kp[b] = (P[t] - origin) / cfg.scaling
        else:
            for link, h in zip(cfg.links, cfg.human_indices):
                kp[h] = (P[link] - np.asarray(cfg.offset)) / cfg.scaling
        rt.reset()
        for _ in range(8):                             # warm start converges onto the pose
            out = rt.retarget(kp @ cfg.wrist_to_root.T)
        assert out.error_m < 2e-3, f'{name}: residual {out.error_m:.4f} m'


@pytest.mark.parametrize('name,pair,threshold', [
    ('allegro_right_dexpilot', ('link_15.0_tip', 'link_3.0_tip'), 0.02),
    ('inspire_right_dexpilot', ('thumb_tip', 'index_tip'), 0.02),
    ('leap_right_dexpilot', ('thumb_tip', 'index_tip'), 0.02),
])
def test_pinch_brings_robot_fingertips_together(name, pair, threshold, human):
    rt = Retargeter.from_file(CONFIGS / f'{name}.yaml')
    frame = human[300].copy()
    d_open = rt.hand.link_positions(rt.retarget(frame).q_raw, list(pair))
    for _ in range(3):
        rt.retarget(frame)
    open_dist = float(np.linalg.norm(np.subtract(*rt.hand.link_positions(rt.retarget(frame).q_raw, list(pair)))))
    # the human closes thumb and index tips to 1 cm
    pinch = frame.copy()
    mid = 0.5 * (pinch[4] + pinch[8])
    pinch[4] = mid + np.array([0.0, 0.005, 0.0])
    pinch[8] = mid - np.array([0.0, 0.005, 0.0])
    for _ in range(10):
        out = rt.retarget(pinch)
    dist = float(np.linalg.norm(np.subtract(*rt.hand.link_positions(out.q_raw, list(pair)))))
    assert dist < threshold < open_dist, f'{name}: pinched {dist:.4f} m, open {open_dist:.4f} m ({d_open.shape})'
    assert rt.optimizer.projected[0]
    # hysteresis: 4 cm apart (between project 3 cm and escape 5 cm) stays pinched; 6 cm releases
    for gap, expected in ((0.04, True), (0.06, False)):
        frame2 = pinch.copy()
        frame2[4] = mid + np.array([0.0, gap / 2, 0.0])
        frame2[8] = mid - np.array([0.0, gap / 2, 0.0])
        rt.retarget(frame2)
        assert bool(rt.optimizer.projected[0]) is expected


def test_gripper_opening_follows_thumb_index_distance(human):
    rt = Retargeter.from_file(CONFIGS / 'parallel_gripper.yaml')
    frame = human[0].copy()
    openings = []
    for gap in (0.005, 0.03, 0.06, 0.09, 0.2):
        frame[4] = frame[8] + np.array([0.0, gap, 0.0])
        for _ in range(5):
            out = rt.retarget(frame)
        openings.append(2 * out.q_raw[rt.hand.joint_index('left_finger_joint')])
    assert openings[0] == pytest.approx(0.0, abs=1e-4)
    assert openings[2] == pytest.approx(0.8 * 0.06 - 0.01, abs=1e-3)
    assert np.all(np.diff(openings) >= -1e-9)
    assert openings[-1] == pytest.approx(0.08, abs=1e-6)          # clamped at the stroke


def test_left_robot_hand_mirrors_right(human):
    right = Retargeter.from_file(CONFIGS / 'inspire_right.yaml')
    left = Retargeter.from_file(CONFIGS / 'inspire_left.yaml')
    for frame in human[:60]:
        qr = right.retarget(frame, 'right').q
        ql = left.retarget(mirror_keypoints(frame), 'left').q
        assert np.allclose(qr, ql, atol=1e-6)


def test_left_operator_drives_right_robot_by_mirroring(human):
    a = Retargeter.from_file(CONFIGS / 'allegro_right.yaml')
    b = Retargeter.from_file(CONFIGS / 'allegro_right.yaml')
    for frame in human[:30]:
        assert np.allclose(a.retarget(frame, 'right').q, b.retarget(mirror_keypoints(frame), 'left').q)


@pytest.mark.parametrize('name', sorted(ERROR_BOUNDS))
def test_random_and_adversarial_inputs_never_leave_the_limits(name):
    rt = Retargeter.from_file(CONFIGS / f'{name}.yaml')
    lo, hi = rt.hand.lower, rt.hand.upper
    rng = np.random.default_rng(7)
    frames = []
    for _ in range(25):
        kp = rng.normal(scale=0.06, size=(21, 3))     # random point clouds of hand size
        kp[0] = 0
        kp[9] = (0, 0, 0.09)
        frames.append(kp)
    for scale in (0.2, 1.5):                           # tiny and 1.5x human hands
        kp = np.zeros((21, 3))
        kp[1:] = rng.uniform(-0.2, 0.2, (20, 3)) * scale
        kp[9] = (0, 0, 0.1 * scale + 0.03)
        frames.append(kp)
    flipped = frames[0].copy()
    flipped[:, 2] *= -1                                # fingers pointing backwards
    flipped[9] = (0, 0, 0.09)
    frames.append(flipped)
    for kp in frames:
        if rt.check(kp) is not None:
            continue
        out = rt.retarget(kp)
        assert np.all(np.isfinite(out.q)) and np.all(out.q >= lo - 1e-9) and np.all(out.q <= hi + 1e-9)


@pytest.mark.parametrize('bad,reason', [
    (np.full((21, 3), np.nan), 'non_finite'),
    (np.where(np.eye(21, 3, dtype=bool), np.inf, 0.0), 'non_finite'),
    (np.zeros((21, 3)), 'degenerate'),
    (np.ones((21, 3)) * 0.3, 'degenerate'),
    (np.arange(63, dtype=float).reshape(21, 3), 'implausible_size'),
    (np.zeros(10), 'wrong_shape'),
])
def test_bad_inputs_are_rejected_with_a_reason(bad, reason, human):
    rt = Retargeter.from_file(CONFIGS / 'allegro_right.yaml')
    rt.retarget(human[0])
    x_before = rt.x_prev.copy()
    assert rt.check(bad) == reason
    with pytest.raises(ValueError, match=reason):
        rt.retarget(bad)
    assert np.array_equal(rt.x_prev, x_before)              # the last solution is kept


def test_far_outside_keypoint_is_implausible(human):
    rt = Retargeter.from_file(CONFIGS / 'allegro_right.yaml')
    kp = human[0].copy()
    kp[8] = (0.0, 0.0, 2.0)
    assert rt.check(kp) == 'implausible_size'


def test_dex_format_config_gives_the_same_solution_as_ours(tmp_path, human):
    cfg_dex = tmp_path / 'allegro_hand_right.yml'
    cfg_dex.write_text('''retargeting:
  type: vector
  urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
  target_origin_link_names: [palm_link, palm_link, palm_link, palm_link]
  target_task_link_names: [link_15.0_tip, link_3.0_tip, link_7.0_tip, link_11.0_tip]
  scaling_factor: 1.6
  target_link_human_indices: [[0, 0, 0, 0], [4, 8, 12, 16]]
  low_pass_alpha: 0.2
''')
    ours_text = (CONFIGS / 'allegro_right.yaml').read_text().replace('origin: wrist', 'origin: palm_link')
    (tmp_path / 'ours.yaml').write_text(ours_text)
    a = Retargeter(load_config(cfg_dex))
    b = Retargeter(load_config(tmp_path / 'ours.yaml'))
    assert a.config.format == 'dex_retargeting'
    for frame in human[:20]:
        assert np.allclose(a.retarget(frame).q, b.retarget(frame).q, atol=1e-9)
