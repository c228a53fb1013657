"""Synthetic operator, pure parts: hand kinematics, mirroring, motions, cameras, meshing (no rendering)."""
import re

import numpy as np
import pytest
from anyteleop_core import hand as H
from anyteleop_core.config import ConfigError
from anyteleop_core.transforms import rotation_angle_deg

from anyteleop_detection.synthetic import camera as C
from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic import motion as M
from anyteleop_detection.synthetic.scene import SyntheticOperator
from anyteleop_detection.synthetic.surface_nets import surface_nets

RNG = np.random.default_rng(7)


def random_angles(n=20):
    return [RNG.uniform(hm.LOWER, hm.UPPER) for _ in range(n)]


def angle_between(a, b):
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))


# ---------------------------------------------------------------------- forward kinematics

def test_keypoints_are_in_the_wrist_frame_for_any_pose():
    for handedness in ('right', 'left'):
        m = hm.HandModel(handedness)
        for q in random_angles():
            kp = m.keypoints(q)
            assert kp.shape == (21, 3)
            np.testing.assert_allclose(kp[H.WRIST], 0, atol=1e-12)
            np.testing.assert_allclose(H.wrist_frame(kp, handedness), np.eye(3), atol=1e-9)


def test_segment_lengths_do_not_depend_on_the_pose():
    m = hm.HandModel('right', 1.1)
    ref = H.bone_lengths(m.keypoints(np.zeros(hm.NUM_JOINTS)))
    for q in random_angles():
        bl = H.bone_lengths(m.keypoints(q))
        np.testing.assert_allclose(bl[1:], ref[1:], atol=1e-12)
    # wrist -> thumb CMC landmark: the landmark sits off the CMC joint (MediaPipe's definition) and turns
    # with the metacarpal, so this one distance changes with the thumb pose, less than in MediaPipe's own
    # output on the shared real video (35-45 mm, p5-p95)
    wrist_cmc = [H.bone_lengths(m.keypoints(hm.preset(n)))[0] / 1.1 for n in hm.PRESETS_DEG]
    assert 0.036 < min(wrist_cmc) and max(wrist_cmc) < 0.046
    P = m.proportions
    for f in hm.FINGERS:
        i = hm.DIGIT_KEYPOINTS[f]
        np.testing.assert_allclose(ref[[i[1] - 1, i[2] - 1, i[3] - 1]], np.array(P.segments[f]) * 1.1, atol=1e-12)


def test_palm_keypoints_are_rigid():
    m = hm.HandModel()
    palm = [0, 5, 9, 13, 17]
    ref = m.keypoints(np.zeros(hm.NUM_JOINTS))[palm]
    for q in random_angles():
        np.testing.assert_allclose(m.keypoints(q)[palm], ref, atol=1e-12)


@pytest.mark.parametrize('finger', hm.FINGERS)
def test_each_flexion_joint_rotates_the_rest_of_its_chain_by_its_angle(finger):
    m = hm.HandModel()
    mcp, pip, dip, tip = hm.DIGIT_KEYPOINTS[finger]
    for joint, pivot, chain, bone in ((f'{finger}_mcp_flex', mcp, (pip, dip, tip), 'proximal'),
                                      (f'{finger}_pip', pip, (dip, tip), 'middle'),
                                      (f'{finger}_dip', dip, (tip,), 'distal')):
        q0 = hm.preset('relaxed')
        q1 = q0.copy()
        q1[hm.JOINT_INDEX[joint]] += np.radians(25)
        k0, k1 = m.keypoints(q0), m.keypoints(q1)
        np.testing.assert_allclose(k1[:pivot + 1], k0[:pivot + 1], atol=1e-12)   # nothing before moves
        # the joint's flexion axis: +y of the segment it drives (flexion turns z towards the palm side +x)
        axis = m.fk(q0).bones[hm.BONE_INDEX[f'{finger}_{bone}'], :3, 1]
        for c in chain:   # every later point turns 25 deg about that axis through the joint
            a, b = k0[c] - k0[pivot], k1[c] - k1[pivot]
            assert angle_between(a, b) == pytest.approx(25, abs=1e-6)
            assert np.linalg.norm(b) == pytest.approx(np.linalg.norm(a))
            w = np.cross(a, b)
            assert angle_between(w, axis) < 1e-4
        if joint.endswith('mcp_flex'):   # from straight, flexion brings the tip to the palm side
            q = np.zeros(hm.NUM_JOINTS)
            q[hm.JOINT_INDEX[joint]] = 0.4
            assert m.keypoints(q)[tip, 0] > 0.03
        others = [i for i in range(21) if i not in hm.DIGIT_KEYPOINTS[finger]]
        np.testing.assert_allclose(k1[others], k0[others], atol=1e-12)


def test_spread_moves_a_finger_towards_the_thumb_side_and_flexion_keeps_it_in_its_plane():
    m = hm.HandModel()
    q = np.zeros(hm.NUM_JOINTS)
    q[hm.JOINT_INDEX['index_mcp_spread']] = np.radians(15)
    k0, k1 = m.keypoints(np.zeros(hm.NUM_JOINTS)), m.keypoints(q)
    assert k1[8, 1] > k0[8, 1]
    assert angle_between(k0[8] - k0[5], k1[8] - k1[5]) == pytest.approx(15, abs=1e-6)
    # flexed straight finger: the chain stays in one plane through the MCP
    q[hm.JOINT_INDEX['index_mcp_flex']] = np.radians(40)
    q[hm.JOINT_INDEX['index_pip']] = np.radians(60)
    k = m.keypoints(q)[5:9]
    n = np.cross(k[1] - k[0], k[2] - k[0])
    assert abs((k[3] - k[0]) @ n) / np.linalg.norm(n) < 1e-12


def test_thumb_joints_move_only_the_thumb():
    m = hm.HandModel()
    q0 = hm.preset('open')
    for j in ('thumb_cmc_flex', 'thumb_cmc_abd', 'thumb_cmc_rot', 'thumb_mcp', 'thumb_ip'):
        q1 = q0.copy()
        q1[hm.JOINT_INDEX[j]] += 0.3
        k0, k1 = m.keypoints(q0), m.keypoints(q1)
        assert np.linalg.norm(k1[4] - k0[4]) > 1e-3, j
        np.testing.assert_allclose(k1[5:], k0[5:], atol=1e-12)
    # thumb flexion (MCP, IP) curls the tip towards the palm side
    q1 = q0.copy()
    q1[hm.JOINT_INDEX['thumb_ip']] += 0.5
    assert m.keypoints(q1)[4, 0] > m.keypoints(q0)[4, 0]


def test_scale_scales_every_keypoint():
    q = hm.preset('pinch')
    np.testing.assert_allclose(hm.HandModel(scale=1.2).keypoints(q), 1.2 * hm.HandModel().keypoints(q), atol=1e-12)
    with pytest.raises(ValueError, match='scale'):
        hm.HandModel(scale=3.0)


def test_proportions_are_adult():
    kp = hm.HandModel().keypoints(hm.preset('open'))
    assert H.palm_length(kp) == pytest.approx(0.080, abs=0.006)         # wrist landmark -> middle MCP
    assert np.linalg.norm(kp[12] - kp[0]) == pytest.approx(0.17, abs=0.01)


def test_presets_are_what_they_say():
    m = hm.HandModel()
    pinch = m.keypoints(hm.preset('pinch'))
    assert np.linalg.norm(pinch[4] - pinch[8]) < 0.012                  # thumb meets index
    point = m.keypoints(hm.preset('point'))
    assert angle_between(point[6] - point[5], point[8] - point[7]) < 10   # index straight
    fist = m.keypoints(hm.preset('fist'))
    assert all(np.linalg.norm(fist[t] - fist[0]) < 0.10 for t in (8, 12, 16, 20))
    with pytest.raises(KeyError, match='unknown hand preset'):
        hm.preset('wave')
    with pytest.raises(ValueError, match='21 joint angles'):
        m.keypoints(np.zeros(5))
    with pytest.raises(ValueError, match='finite'):
        m.keypoints(np.full(21, np.nan))


# ---------------------------------------------------------------------- mirroring

def test_left_keypoints_and_bones_are_the_mirror_of_right():
    r, l = hm.HandModel('right'), hm.HandModel('left')
    D = np.diag([1.0, -1.0, 1.0, 1.0])
    for q in random_angles(10):
        np.testing.assert_allclose(l.keypoints(q), H.mirror_keypoints(r.keypoints(q)), atol=1e-12)
        np.testing.assert_allclose(l.fk(q).bones, D @ r.fk(q).bones @ D, atol=1e-12)
        # the same hand shape: identical shape descriptors
        np.testing.assert_allclose(H.shape_descriptor(l.keypoints(q)), H.shape_descriptor(r.keypoints(q)))


def test_left_operator_performs_the_mirror_motion_in_the_world():
    right = SyntheticOperator('teleop_demo', 'right')
    left = SyntheticOperator('teleop_demo', 'left')
    for t in (0.0, 5.0, 11.3, 20.0):
        kr, kl = right.ground_truth(t).keypoints_world, left.ground_truth(t).keypoints_world
        np.testing.assert_allclose(kl, kr * np.array([-1.0, 1.0, 1.0]), atol=1e-12)
        Tl = left.ground_truth(t).T_world_wrist
        assert np.linalg.det(Tl[:3, :3]) == pytest.approx(1.0)


def test_a_bimanual_operator_has_two_hands_each_with_its_own_motion():
    """The right hand does its motion on the operator's right (-x), the left hand its own, mirrored, on +x; each
    is exactly the one-handed operator of its motion shifted by half the spacing; they close at different times."""
    both = SyntheticOperator('bimanual_right', 'right', other_motion='bimanual_left', hand_spacing_m=0.3)
    right = SyntheticOperator('bimanual_right', 'right')
    left = SyntheticOperator('bimanual_left', 'left')
    assert both.duration == right.duration == 12.0
    for t in (0.0, 4.5, 8.0, 11.0):
        r, lf = both.ground_truths(t)
        assert (r.handedness, lf.handedness) == ('right', 'left')
        assert both.ground_truth(t).handedness == 'right'
        np.testing.assert_allclose(r.keypoints_world, right.ground_truth(t).keypoints_world - [0.15, 0, 0], atol=1e-12)
        np.testing.assert_allclose(lf.keypoints_world, left.ground_truth(t).keypoints_world + [0.15, 0, 0],
                                   atol=1e-12)
        np.testing.assert_allclose(lf.angles, M.motion('bimanual_left').sample(t).angles)
    closed = hm.preset('power_grasp')
    r, lf = both.ground_truths(4.5)             # the right hand holds its grasp, the left is open
    assert np.abs(r.angles - closed).max() < 1e-9 and np.abs(lf.angles - closed).max() > 0.5
    r, lf = both.ground_truths(8.0)             # and the other way round
    assert np.abs(lf.angles - closed).max() < 1e-9 and np.abs(r.angles - closed).max() > 0.5
    with pytest.raises(ValueError, match='hand_spacing_m'):
        SyntheticOperator('bimanual_right', other_motion='bimanual_left', hand_spacing_m=float('nan'))
    assert right.ground_truths(1.0)[0].handedness == 'right' and len(right.ground_truths(1.0)) == 1


def test_the_frame_cache_key_includes_the_second_hand():
    """Cached frames of a bimanual operator show both hands: its key changes with the second hand's motion and
    the spacing, and differs from the one-handed operator's (whose key the second hand does not enter)."""
    from anyteleop_detection.synthetic.cache import cache_key
    one = cache_key(SyntheticOperator('bimanual_right'), 30.0)
    assert cache_key(SyntheticOperator('bimanual_right'), 30.0) == one
    keys = {cache_key(SyntheticOperator('bimanual_right', other_motion=o, hand_spacing_m=d), 30.0)
            for o, d in (('bimanual_left', 0.3), ('bimanual_right', 0.3), ('bimanual_left', 0.35))}
    assert len(keys) == 3 and one not in keys


# ---------------------------------------------------------------------- motions

def test_demo_motion_has_every_gesture_and_starts_with_spread_fingers():
    m = M.motion('teleop_demo')
    labels = set(m.segment_names())
    for required in ('calibration_spread', 'reach', 'power_grasp', 'precision_pinch', 'lift', 'wrist_rotation',
                     'release', 'pointing', 'fast', 'edge_on'):
        assert required in labels
    for t in np.arange(0, 2.5, 0.1):
        s = m.sample(t)
        assert s.segment == 'calibration_spread'
        assert np.abs(s.angles - hm.preset('spread')).max() < 1e-9
    stress = {s.label for s in m.segments if s.stress}
    assert stress == {'fast', 'edge_on'}


@pytest.mark.parametrize('name', ['teleop_demo', 'relocate', 'calibration', 'bimanual_right', 'bimanual_left'])
def test_motions_are_smooth_at_human_speeds(name):
    m = M.motion(name)
    dt = 1 / 240
    ts = np.arange(0, m.duration, dt)
    samples = [m.sample(t) for t in ts]
    pos = np.array([s.T_world_wrist[:3, 3] for s in samples])
    ang = np.array([s.angles for s in samples])
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / dt
    stress = np.array([s.stress for s in samples[1:]])
    assert speed[~stress].max() < 0.6            # m/s, ordinary movements
    assert speed.max() < 3.0                      # even the fast sweep
    assert np.abs(np.diff(ang, axis=0)).max() / dt < np.radians(400)   # joint speed, rad/s
    rot = [rotation_angle_deg(a.T_world_wrist[:3, :3], b.T_world_wrist[:3, :3]) for a, b in zip(samples, samples[1:])]
    assert max(rot) / dt < 200                    # deg/s
    # the velocity is continuous: no step between neighbouring samples bigger than a smooth profile allows
    assert np.abs(np.diff(speed)).max() < 0.2


def test_minimum_jerk_reaches_every_keyframe():
    m = M.motion('teleop_demo')
    for seg in m.segments:
        s = m.sample(seg.start + seg.duration)
        np.testing.assert_allclose(s.angles, seg.target.angles, atol=1e-9)
        np.testing.assert_allclose(s.T_world_wrist[:3, 3], seg.target.position, atol=1e-9)
    assert M.min_jerk(0.0) == 0 and M.min_jerk(1.0) == 1 and M.min_jerk(0.5) == pytest.approx(0.5)


def test_mirror_pose_is_an_involution_and_proper():
    T = SyntheticOperator('teleop_demo').ground_truth(9.0).T_world_wrist
    Tm = M.mirror_pose(T)
    assert np.linalg.det(Tm[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(M.mirror_pose(Tm), T, atol=1e-12)
    # palm facing the camera, fingers up: the same orientation for the mirror hand (only y flips meaning)
    N = np.eye(4)
    N[:3, :3] = M.R_NEUTRAL
    np.testing.assert_allclose(M.mirror_pose(N), N, atol=1e-12)


def test_bad_motion_files_name_the_key(tmp_path):
    bad = {
        'x.yaml': ('motions: {m: {segments: [{name: a, shape: wave}]}}', 'segments[0].shape'),
        'y.yaml': ('motions: {m: {segments: [{name: a, speed: 3}]}}', "segments[0]: unknown key(s) ['speed']"),
        'z.yaml': ('motions: {m: {segments: [{name: a, position: [1, 2]}]}}', 'segments[0].position'),
        'w.yaml': ('motions: {m: {segments: [{name: a, shape: {joints: {elbow: 3}}}]}}', 'unknown joint'),
        'v.yaml': ('motions: {m: {segments: []}}', 'non-empty list'),
        'u.yaml': ('motions: {m: {segments: [{name: a, duration: -1}]}}', 'duration'),
    }
    for fname, (text, needle) in bad.items():
        p = tmp_path / fname
        p.write_text(text)
        with pytest.raises(ValueError, match=re.escape(needle)) as e:
            M.motion(str(p))
        assert str(p) in str(e.value)
    with pytest.raises(KeyError, match='unknown motion'):
        M.motion('moonwalk')


# ---------------------------------------------------------------------- cameras

def test_look_at_and_projection_conventions():
    T = C.look_at([0, -0.5, 0.3], [0, 0, 0.3])
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1)
    np.testing.assert_allclose(R[:, 2], [0, 1, 0], atol=1e-12)   # looks along +y
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)  # image down = world down
    cam = C.VirtualCamera('c', C.Intrinsics(), T)
    pw = np.array([[0.0, 0.0, 0.3], [0.1, 0.0, 0.4]])
    uv = cam.intrinsics.project(cam.world_to_camera(pw))
    np.testing.assert_allclose(uv[0], [320, 240])               # the image centre (pixel corners)
    assert uv[1, 0] > 320 and uv[1, 1] < 240                     # +x world is right, up is up
    pc = cam.world_to_camera(pw)
    np.testing.assert_allclose(cam.intrinsics.backproject(uv, pc[:, 2]), pc, atol=1e-12)
    P = cam.intrinsics.gl_projection(0.1, 5.0)
    clip = P @ np.array([*pc[1], 1.0])
    ndc = clip[:3] / clip[3]
    np.testing.assert_allclose([(ndc[0] + 1) / 2 * 640, (1 - ndc[1]) / 2 * 480], uv[1], atol=1e-9)


def test_rigs_load_and_bad_rigs_name_the_key(tmp_path):
    stereo = C.rig('stereo')
    assert list(stereo) == ['cam0', 'cam1']
    assert all(c.intrinsics.width == 640 for c in stereo.values())
    p = tmp_path / 'r.yaml'
    p.write_text('rigs: {a: {cameras: {c0: {position: [0, 0, 0]}}}}')
    with pytest.raises(ValueError, match=re.escape('rigs.a.cameras.c0: needs "pose"')):
        C.rig(str(p))
    p.write_text('rigs: {a: {cameras: {c0: {position: [0, 0, 0], look_at: [0, 1], depth: true}}}}')
    with pytest.raises(ValueError, match='cameras.c0.look_at'):
        C.rig(str(p))
    p.write_text('rigs: {a: {cameras: {c0: {pose: {xyz: [0, 0, 0]}}}}, b: {cameras: {c1: {pose: '
                 '{xyz: [0, 0, 1], rpy: [0, 0, 1.5707963267948966]}}}}}')
    c1 = C.rig(f'{p}:b')['c1']
    np.testing.assert_allclose(c1.T_world_camera[:3, 3], [0, 0, 1])
    np.testing.assert_allclose(c1.T_world_camera[:3, 0], [0, 1, 0], atol=1e-12)   # the one pose grammar
    with pytest.raises(ValueError, match='holds 2 rigs'):
        C.rig(str(p))
    with pytest.raises(KeyError, match='unknown camera rig'):
        C.rig('nonexistent')


RIG_ERRORS = [
    # unknown keys
    ('rigs: {a: {cameras: {c0: {position: [0, -1, 0], look_at: [0, 0, 0], dpeth: false}}}}', 'rigs.a.cameras.c0',
     "unknown key(s) ['dpeth']"),
    ('rigs: {a: {cameras: {c0: {pose: {xyz: [0, 0, 0]}, intrinsics: {fov: 60}}}}}', 'rigs.a.cameras.c0.intrinsics',
     "unknown key(s) ['fov']"),
    ('rigs: {a: {camera: {c0: {pose: {}}}}}', 'rigs.a', "missing key 'cameras'"),
    ('rig: {}', '', "missing key 'rigs'"),
    # wrong types and values
    ('rigs: {a: {cameras: {c0: {pose: {xyz: [0, 0, 0]}, depth: "no"}}}}', 'rigs.a.cameras.c0.depth',
     'expected true or false'),
    ('rigs: {a: {cameras: {c0: {pose: {xyz: [0, 0, 0]}, intrinsics: {width: 64.5}}}}}',
     'rigs.a.cameras.c0.intrinsics.width', 'expected an integer'),
    ('rigs: {a: {cameras: {c0: {pose: {xyz: [0, 0, 0]}, intrinsics: {f: -600}}}}}',
     'rigs.a.cameras.c0.intrinsics.f', 'must be > 0'),
    ('rigs: {a: {cameras: {c0: {pose: [0, 0, 0, 0, 0, 0, 1]}}}}', 'rigs.a.cameras.c0.pose', 'expected a mapping'),
    ('rigs: {a: {cameras: {c0: {position: [0, 0, 0], look_at: [0, 0, 0]}}}}', 'rigs.a.cameras.c0',
     'camera position equals its target'),
]
MOTION_ERRORS = [
    # unknown keys
    ('motions: {m: {start: {shape: open, pos: [0, 0, 0.2]}, segments: [{name: a}]}}', 'motions.m.start',
     "unknown key(s) ['pos']"),
    ('motions: {m: {segments: [{name: a, orientation: {roll: 10}}]}}', 'motions.m.segments[0].orientation',
     "unknown key(s) ['roll']"),
    ('motions: {m: {segments: [{name: a, shape: {preset: fist, joint: {}}}]}}', 'motions.m.segments[0].shape',
     "unknown key(s) ['joint']"),
    ('motions: {m: {segments: [{name: a}], loop: true}}', 'motions.m', "unknown key(s) ['loop']"),
    # wrong types
    ('motions: {m: {segments: [{name: a, hold: long}]}}', 'motions.m.segments[0].hold', 'expected a number'),
    ('motions: {m: {segments: [{name: a, stress: 1}]}}', 'motions.m.segments[0].stress', 'expected true or false'),
    ('motions: {m: {segments: [{name: a, shape: {joints: {index_pip: .nan}}}]}}',
     'motions.m.segments[0].shape.joints.index_pip', 'expected a finite number'),
    ('motions: {m: {segments: {name: a}}}', 'motions.m.segments', 'expected a list'),
    # missing required keys
    ('motions: {m: {segments: [{duration: 1}]}}', 'motions.m.segments[0]', "missing key 'name'"),
    ('motions: {m: {start: {shape: open}}}', 'motions.m', "missing key 'segments'"),
]


@pytest.mark.parametrize('load, error, text, key, message',
                         [(C.load_rigs, C.RigConfigError, *c) for c in RIG_ERRORS]
                         + [(M.load_motions, M.MotionConfigError, *c) for c in MOTION_ERRORS])
def test_rig_and_motion_errors_start_with_file_and_key(tmp_path, load, error, text, key, message):
    p = tmp_path / 'f.yaml'
    p.write_text(text)
    with pytest.raises(error) as e:
        load(p)
    assert isinstance(e.value, ConfigError)
    assert str(e.value).startswith(f'{p}: {key}: ' if key else f'{p}: ') and message in str(e.value), str(e.value)


def test_keypoint_stream_is_consistent_across_cameras():
    op = SyntheticOperator('calibration', rig='triple')
    s = op.keypoint_stream(fps=10)
    n = len(s['t'])
    assert s['keypoints_wrist'].shape == (n, 21, 3) and s['keypoints_world'].shape == (n, 21, 3)
    c0, c1 = s['cameras']['cam0'], s['cameras']['cam1']
    T01 = np.linalg.inv(c0['T_world_camera']) @ c1['T_world_camera']     # cam1 in cam0
    for i in range(0, n, 7):
        p1 = c1['keypoints_camera'][i]
        np.testing.assert_allclose(p1 @ T01[:3, :3].T + T01[:3, 3], c0['keypoints_camera'][i], atol=1e-12)
        T = c0['T_camera_wrist'][i]
        np.testing.assert_allclose(s['keypoints_wrist'][i] @ T[:3, :3].T + T[:3, 3], c0['keypoints_camera'][i],
                                   atol=1e-12)
    assert (s['segment'][:20] == 'calibration_spread').all()


# ---------------------------------------------------------------------- meshing

def test_surface_nets_makes_a_closed_outward_mesh_on_the_surface():
    axes = [np.linspace(-1.3, 1.3, 40), np.linspace(-1.3, 1.3, 33), np.concatenate([[-1.3, -1.2], np.linspace(-1.1,
                                                                                   1.3, 50)])]
    X, Y, Z = np.meshgrid(*axes, indexing='ij')
    f = np.sqrt(X ** 2 + (Y / 0.8) ** 2 + Z ** 2) - 1.0
    v, t = surface_nets(f, axes)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert set(counts) == {2}                                   # watertight, manifold edges
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert ((n * v[t].mean(axis=1)).sum(axis=1) > 0).all()       # outward
    r = np.sqrt(v[:, 0] ** 2 + (v[:, 1] / 0.8) ** 2 + v[:, 2] ** 2)
    assert np.abs(r - 1).max() < 0.06
