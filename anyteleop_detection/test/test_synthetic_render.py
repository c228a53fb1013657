"""Synthetic operator, rendering: the image and the depth agree with the camera model and the ground truth.

Real Mesa llvmpipe rendering through EGL (moderngl); no display needed.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.backgrounds import Background
from anyteleop_detection.synthetic.camera import Intrinsics, VirtualCamera, look_at
from anyteleop_detection.synthetic.hand_mesh import hand_mesh
from anyteleop_detection.synthetic.motion import hand_orientation, mirror_pose
from anyteleop_detection.synthetic.renderer import HandInstance, Markers, Renderer
from anyteleop_detection.synthetic.scene import SyntheticOperator

CAM = VirtualCamera('cam', Intrinsics(), look_at([0.0, -0.45, 0.34], [0.0, 0.0, 0.30]))
BG = Background('plain', 0, depth_m=1.6)


@pytest.fixture(scope='module')
def renderer():
    r = Renderer(noise_sigma=0.0, blur_sigma=0.0)
    yield r
    r.release()


def wrist_pose(pronation=20, flexion=10, deviation=5, pos=(0.01, 0.0, 0.21)):
    T = np.eye(4)
    T[:3, :3] = hand_orientation(pronation, flexion, deviation)
    T[:3, 3] = pos
    return T


def test_a_rendered_keypoint_marker_has_the_true_depth(renderer):
    """Spheres drawn at the true keypoints: the depth at each keypoint's pixel is the sphere's front."""
    model = hm.HandModel('right')
    T = wrist_pose()
    kp_world = model.keypoints(hm.preset('relaxed')) @ T[:3, :3].T + T[:3, 3]
    r = 0.003
    res = renderer.render(CAM, [], BG, markers=Markers(kp_world, radius=r), noise=False, draw_hands=False)
    pc = CAM.world_to_camera(kp_world)
    uv = CAM.intrinsics.project(pc)
    for i in range(21):
        u, v = uv[i]
        d = res.depth[int(v), int(u)]
        # front of the sphere along the ray through its centre, at the pixel centre (<= 0.7 px away)
        expected = pc[i, 2] * (1 - r / np.linalg.norm(pc[i]))
        assert res.mask[int(v), int(u)]
        assert d == pytest.approx(expected, abs=3e-4), f'keypoint {i}'


def test_the_depth_image_lies_on_the_posed_skin(renderer):
    """Back-projecting every hand pixel with the intrinsics lands on the skinned mesh (CPU skinning)."""
    model = hm.HandModel('right', 1.05)
    q = hm.preset('power_grasp')
    T = wrist_pose(pronation=60, flexion=20)
    res = renderer.render(CAM, [HandInstance(model, q, T)], BG, noise=False)
    assert 3000 < res.mask.sum() < 100000
    vs, us = np.nonzero(res.mask)
    pts_cam = CAM.intrinsics.backproject(np.column_stack([us + 0.5, vs + 0.5]), res.depth[vs, us])
    T_cw = np.linalg.inv(CAM.T_world_camera) @ T
    pts_wrist = (pts_cam - T_cw[:3, 3]) @ T_cw[:3, :3]
    mesh = hand_mesh()
    scaled = type(mesh)(mesh.vertices * model.scale, mesh.normals, mesh.triangles, mesh.bone_ids,
                        mesh.bone_weights, mesh.region)
    verts, _ = scaled.pose(model.skinning_matrices(q))
    tri = verts[mesh.triangles]
    bary = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1 / 3, 1 / 3, 1 / 3], [.5, .5, 0], [0, .5, .5], [.5, 0, .5],
                     [.66, .17, .17], [.17, .66, .17], [.17, .17, .66]])
    surface = np.einsum('bk,tkd->tbd', bary, tri).reshape(-1, 3)
    dist, _ = cKDTree(surface).query(pts_wrist)
    assert np.median(dist) < 0.0006
    assert np.percentile(dist, 99) < 0.002
    # and the background is a wall at its stated depth
    assert np.allclose(res.depth[~res.mask], 1.6)


def test_keypoints_project_inside_the_hand_and_behind_its_surface(renderer):
    """The truth's image keypoints fall on hand pixels, the visible ones just behind the skin there."""
    op = SyntheticOperator('static_open', rig={'cam': CAM}, noise_sigma=0.0)
    op._renderer = renderer
    v = op.frame(1.0).views['cam']
    u = v.keypoints_image.astype(int)
    on_hand = v.mask[u[:, 1], u[:, 0]]
    assert on_hand.sum() >= 20
    z_surface = v.depth[u[:, 1], u[:, 0]]
    gap = v.keypoints_camera[:, 2] - z_surface
    assert (gap[on_hand] > -0.002).all()        # never in front of the skin (2 mm: pixel footprint)
    assert (gap[v.visible] < 0.016).all()
    assert v.visible.sum() >= 18                # open palm facing the camera: nearly all visible


def test_the_projection_convention_is_pixel_corner_origin(renderer):
    """A marker aimed at (100.25, 50.75) px: its pixels' centroid (pixel centres at i + 0.5) is there."""
    target = np.array([100.25, 50.75])
    p_cam = CAM.intrinsics.backproject(target[None], np.array([0.5]))[0]
    p_world = CAM.T_world_camera[:3, :3] @ p_cam + CAM.T_world_camera[:3, 3]
    res = renderer.render(CAM, [], BG, markers=Markers(p_world[None], radius=0.004), noise=False, draw_hands=False)
    vs, us = np.nonzero(res.mask)
    centroid = np.array([us.mean() + 0.5, vs.mean() + 0.5])
    np.testing.assert_allclose(centroid, target, atol=0.15)


def test_left_hand_image_is_the_mirror_of_the_right(renderer):
    """Right hand at T, left hand at the mirrored pose, camera on the mirror plane: flipped images."""
    assert abs(CAM.T_world_camera[0, 3]) < 1e-12 and CAM.intrinsics.cx == CAM.intrinsics.width / 2
    q = hm.preset('pinch')
    T = wrist_pose(pronation=35, flexion=15, deviation=10, pos=(0.03, 0.0, 0.2))
    right = renderer.render(CAM, [HandInstance(hm.HandModel('right'), q, T)], BG, noise=False)
    left = renderer.render(CAM, [HandInstance(hm.HandModel('left'), q, mirror_pose(T))], BG, noise=False)
    flipped = left.mask[:, ::-1]
    iou = (flipped & right.mask).sum() / (flipped | right.mask).sum()
    assert iou > 0.98
    both = flipped & right.mask
    dz = np.abs(left.depth[:, ::-1][both] - right.depth[both])
    assert np.median(dz) < 2e-4
    # and the two hands are not the same image (a right hand is not a left hand)
    same_side = (left.mask & right.mask).sum() / (left.mask | right.mask).sum()
    assert same_side < 0.8


def test_a_bimanual_operator_renders_both_hands_in_every_image():
    """Each hand's keypoints project onto skin of the one image; the view of either hand shows both hands, and
    the image is the two one-handed images together (the union of their masks)."""
    cam = {'cam0': VirtualCamera('cam0', Intrinsics(), look_at([0.0, -0.72, 0.50], [0.0, 0.0, 0.30]))}
    with SyntheticOperator('bimanual_right', other_motion='bimanual_left', rig=cam, noise_sigma=0.0) as both, \
            SyntheticOperator('bimanual_right', rig=cam, noise_sigma=0.0, workspace_offset=(-0.15, 0, 0)) as one:
        truths = both.ground_truths(4.5)
        views = [both.view(g, 'cam0') for g in truths]
        np.testing.assert_array_equal(views[0].mask, views[1].mask)
        for v in views:
            assert v.in_image().all() and v.visible.mean() > 0.5
            uv = np.clip(v.keypoints_image.astype(int), 0, [639, 479])
            assert v.mask[uv[:, 1], uv[:, 0]].mean() > 0.8
        # the hands are apart: the right hand on the image's left (the camera faces the operator)
        assert views[0].keypoints_image[:, 0].max() < 320 < views[1].keypoints_image[:, 0].min()
        right_only = one.view(one.ground_truth(4.5), 'cam0').mask
        assert right_only.sum() < 0.7 * views[0].mask.sum()
        assert (right_only & ~views[0].mask).sum() < 0.01 * right_only.sum()


def test_rendering_is_deterministic_and_noise_is_sensor_like(renderer):
    inst = [HandInstance(hm.HandModel('left'), hm.preset('open'), wrist_pose())]
    a = renderer.render(CAM, inst, BG, noise=False)
    b = renderer.render(CAM, inst, BG, noise=False)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    noisy = Renderer(noise_sigma=2.0, blur_sigma=0.0)
    try:
        n = noisy.render(CAM, inst, BG)
    finally:
        noisy.release()
    diff = n.rgb.astype(float) - a.rgb.astype(float)
    assert 1.2 < diff.std() < 3.0                   # ~2 levels of sensor noise
    assert abs(diff.mean()) < 0.3
    np.testing.assert_array_equal(n.depth, a.depth)  # depth stays exact


def test_hand_pixels_look_like_skin_and_the_sleeve_is_dark(renderer):
    res = renderer.render(CAM, [HandInstance(hm.HandModel(), hm.preset('open'), wrist_pose(0, 0, 0))], BG,
                          noise=False)
    rgb = res.rgb[res.mask].astype(float)
    skin = rgb[(rgb[:, 0] > rgb[:, 2] + 20)]
    assert len(skin) > 0.6 * len(rgb)                # mostly warm skin tones (R > B)
    assert np.median(skin[:, 0]) > 150
    # the sleeve: the bottom hand rows in the image are the forearm's dark cloth
    rows = np.nonzero(res.mask.any(axis=1))[0]
    bottom = res.rgb[rows[-5]][res.mask[rows[-5]]].astype(float)
    assert bottom.mean() < 90


def test_bigger_hands_cover_more_pixels(renderer):
    T = wrist_pose(0, 0, 0)
    a = renderer.render(CAM, [HandInstance(hm.HandModel(scale=1.0), hm.preset('spread'), T)], BG, noise=False)
    b = renderer.render(CAM, [HandInstance(hm.HandModel(scale=1.2), hm.preset('spread'), T)], BG, noise=False)
    top = int(np.nonzero(a.mask.any(axis=1))[0][0]), int(np.nonzero(b.mask.any(axis=1))[0][0])
    assert top[1] < top[0] - 10                     # the fingers reach higher in the image
    with pytest.raises(ValueError, match='background'):
        Background('stripes')
