"""ViewerScene: the scene tree a browser receives for robots, objects, hands and targets."""
import numpy as np
import pytest

from anyteleop_web import hand_skeleton, meshcat_codec
from anyteleop_web.robot_geometry import RobotVisualModel
from anyteleop_web.scene_config import SceneObject, ShapeSpec
from anyteleop_web.viewer_scene import ViewerScene


@pytest.fixture(scope='module')
def model():
    return RobotVisualModel.from_robot_config('ur5_allegro', 'robot0')


def _props(scene):
    return {(p, k): v for p, k, v in scene.scene.changes_since(0).properties}


def test_robot_objects_base_home_workspace(model):
    vs = ViewerScene()
    base = np.eye(4)
    base[:3, 3] = (0, 1, 0)
    n_vis = len(model.visuals())
    vs.add_robot('robot1', RobotVisualModel.from_robot_config('ur5_allegro', 'robot1'), base,
                 (np.array([0.5, 0, 0.4]), np.array([0.6, 1.2, 0.7])), {'elbow_joint': 1.0})
    paths = vs.scene.paths()['objects']
    assert sum(p.startswith('/meshcat/robots/robot1/links/') for p in paths) == n_vis
    for p in ('target', 'stale', 'workspace'):
        assert f'/meshcat/robots/robot1/{p}' in paths
    assert not any('/obstacles/' in p for p in paths)     # the environment is the scene's (world), not per robot
    assert np.allclose(vs.scene.transform('/meshcat/robots/robot1'), base)
    assert vs.robots['robot1'].model.joint_positions()['elbow_joint'] == 1.0
    props = _props(vs)
    assert props[('/meshcat/robots/robot1/stale', 'visible')] is True          # until joint states arrive
    assert props[('/meshcat/robots/robot1/target', 'visible')] is False
    with pytest.raises(ValueError, match='home'):
        vs.add_robot('robot2', model, home={'bogus': 1.0})
    with pytest.raises(ValueError, match='twice'):
        vs.add_robot('robot1', model)


def test_joint_state_flush_and_stamps(model):
    vs = ViewerScene()
    vs.add_robot('robot0', model)
    seq = vs.scene.seq
    assert vs.flush() == {}                                            # nothing moved
    res = vs.update_joint_state('robot0', ['shoulder_pan_joint', 'nope'], [0.5, 1.0], stamp_ms=123.0)
    assert res.applied == 1 and res.unknown == ['nope'] and not res.ok
    assert vs.flush() == {'robot0': 123.0}
    d = vs.scene.changes_since(seq)
    moved = {p for p, _ in d.transforms}
    assert '/meshcat/robots/robot0/links/shoulder_link_0' in moved
    assert '/meshcat/robots/robot0/links/base_link_0' not in moved     # unchanged transforms are not re-sent
    T = vs.scene.transform('/meshcat/robots/robot0/links/shoulder_link_0')
    assert np.arctan2(T[1, 0], T[0, 0]) == pytest.approx(0.5, abs=1e-5)
    # a NaN is not applied
    res = vs.update_joint_state('robot0', ['shoulder_pan_joint'], [float('nan')])
    assert res.non_finite == ['shoulder_pan_joint'] and vs.flush() == {}
    assert vs.set_robot_stale('robot0', False) and not vs.set_robot_stale('robot0', False)


def test_objects_targets_and_hand(model):
    vs = ViewerScene()
    vs.add_robot('robot0', model)
    vs.add_object(SceneObject('table', ShapeSpec('box', (1, 1, 0.05)), np.eye(4)))
    vs.add_object(SceneObject('can', ShapeSpec('cylinder', (0.03, 0.12)), np.eye(4)))
    T = np.eye(4)
    T[:3, 3] = (0.5, 0.1, 0.06)
    new = vs.update_objects(['can', 'target', 'mystery'], [T, T, T])
    assert new == ['target', 'mystery']
    assert np.allclose(vs.scene.transform('/meshcat/objects/can'), T)
    data = {meshcat_codec.decode(b)['path']: meshcat_codec.decode(b) for b in vs.scene.changes_since(0).objects}
    assert data['/meshcat/objects/target']['object']['geometries'][0]['type'] == 'SphereGeometry'
    assert data['/meshcat/objects/mystery']['object']['geometries'][0]['type'] == 'BoxGeometry'
    assert '/meshcat/table' in data
    # wrist target shown in the base frame, then hidden
    vs.update_target('robot0', T)
    assert np.allclose(vs.scene.transform('/meshcat/robots/robot0/target'), T)
    assert _props(vs)[('/meshcat/robots/robot0/target', 'visible')] is True
    vs.update_target('robot0', None)
    assert _props(vs)[('/meshcat/robots/robot0/target', 'visible')] is False
    # hand: skeleton in the operator frame under the anchor
    kp = np.random.default_rng(0).normal(size=63) * 0.05
    vs.update_hand('operator0', kp, None)
    assert np.allclose(vs.scene.transform('/meshcat/operators/operator0'), hand_skeleton.DEFAULT_ANCHOR)
    p12 = vs.scene.transform('/meshcat/operators/operator0/hand/joint_12')[:3, 3]
    assert np.allclose(p12, (hand_skeleton.DEFAULT_WRIST_IN_OPERATOR @ np.r_[kp.reshape(21, 3)[12], 1])[:3],
                       atol=1e-6)
    assert _props(vs)[('/meshcat/operators/operator0/hand', 'visible')] is True
    vs.update_hand('operator0', None)
    assert _props(vs)[('/meshcat/operators/operator0/hand', 'visible')] is False
