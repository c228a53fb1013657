"""Scene/viewer configuration: poses, shapes, scene files, workspaces, obstacles."""
from pathlib import Path

import numpy as np
import pytest

from anyteleop_core.robots import load_robot_config, project_root
from anyteleop_core.transforms import matrix_to_quat, rpy_to_matrix
from anyteleop_web import scene_config as sc


def test_pose_forms_agree():
    R = rpy_to_matrix(0.1, -0.2, 0.3)
    q = matrix_to_quat(R)
    a = sc.parse_pose({'xyz': [1, 2, 3], 'rpy': [0.1, -0.2, 0.3]}, 'x')
    b = sc.parse_pose({'position': [1, 2, 3], 'orientation': list(q)}, 'x')
    c = sc.parse_pose([1, 2, 3, 0.1, -0.2, 0.3], 'x')
    d = sc.parse_pose([1, 2, 3, *q], 'x')
    for M in (b, c, d):
        assert np.allclose(M, a)
    assert np.allclose(sc.parse_pose([1, 2, 3], 'x')[:3, 3], [1, 2, 3])
    assert np.allclose(sc.parse_pose(None, 'x'), np.eye(4))


@pytest.mark.parametrize('bad, match', [
    ({'xyz': [1, 2]}, r'where\.xyz'), ({'xyz': [0, 0, 'a']}, r'where\.xyz'), ({'pos': [1, 2, 3]}, 'unknown pose keys'),
    ({'orientation': [0, 0, 0, 0]}, 'zero quaternion'), ([1, 2, 3, 4], 'expected 3 or 6 or 7'),
    ([0, 0, float('nan')], 'finite'),
])
def test_bad_poses_name_the_key(bad, match):
    with pytest.raises(sc.SceneConfigError, match=match):
        sc.parse_pose(bad, 'where')


def test_named_entries():
    assert sc.parse_named('robot0: ur5_allegro', 'p') == ('robot0', 'ur5_allegro')
    assert sc.parse_named('robot0=ur5_allegro', 'p') == ('robot0', 'ur5_allegro')
    name, T = sc.parse_named_pose('robot1: 0, 1.0, 0 0 0 1.5708', 'p')
    assert name == 'robot1' and np.allclose(T[:3, 3], [0, 1, 0]) and np.allclose(T[:3, 0], [0, 1, 0], atol=1e-4)
    with pytest.raises(sc.SceneConfigError, match='parameter x'):
        sc.parse_named('no colon here', 'parameter x')
    with pytest.raises(sc.SceneConfigError):
        sc.parse_named_pose('r: 1 2', 'p')


def test_shapes():
    assert sc.parse_shape({'shape': 'box', 'size': [1, 2, 3]}, 'o').size == (1, 2, 3)
    assert sc.parse_shape({'shape': 'box', 'half_extents': [1, 2, 3]}, 'o').size == (2, 4, 6)
    assert sc.parse_shape({'shape': 'cube', 'size': 0.1}, 'o').size == (0.1, 0.1, 0.1)
    cyl = sc.parse_shape({'shape': 'cylinder', 'radius': 0.03, 'height': 0.1, 'color': [1, 0, 0]}, 'o')
    assert cyl.size == (0.03, 0.1) and cyl.rgba == (1, 0, 0, 1)
    assert sc.parse_shape({'model': 'mug'}, 'o').size == sc.MODEL_PLACEHOLDER_SIZE
    for bad, match in (({'shape': 'box'}, 'needs "size"'), ({'shape': 'sphere'}, 'radius'),
                       ({'shape': 'box', 'size': [1, -1, 1]}, 'positive'), ({'shape': 'torus'}, 'unknown shape'),
                       ({'shape': 'box', 'size': [1, 1, 1], 'color': [2, 0, 0]}, '0..1'),
                       ({'shape': 'mesh', 'mesh': 'nope.stl'}, 'does not exist'), ('box', 'mapping')):
        with pytest.raises(sc.SceneConfigError, match=match):
            sc.parse_shape(bad, 'o')


def test_every_scene_file_of_the_repository_loads():
    files = sorted((project_root() / 'config' / 'scenes').glob('*.yaml'))
    if not files:
        pytest.skip('no config/scenes/*.yaml yet')
    for f in files:
        s = sc.load_scene_file(f)
        assert s.robots, f
        for r in s.robots.values():
            assert r.config and np.allclose(r.base_pose[3], [0, 0, 0, 1])
            load_robot_config(r.config)
        assert s.table is not None and s.table.shape.kind == 'box', f
        for o in s.objects.values():
            o.shape.geometry()


def test_scene_file_forms_and_errors(tmp_path: Path):
    f = tmp_path / 's.yaml'
    f.write_text('robots: {robot0: {robot: ur5_allegro, base_pose: [0, 1, 0]}}\n'
                 'table: {size: [1, 1, 0.05], pose: {xyz: [0.5, 0, -0.025]}}\n'
                 'objects: [{name: cube, shape: box, size: [0.05, 0.05, 0.05], pose: [0.5, 0, 0.025]}]\n')
    s = sc.load_scene_file(f)
    assert np.allclose(s.robots['robot0'].base_pose[:3, 3], [0, 1, 0]) and s.table.shape.kind == 'box'
    assert np.allclose(s.objects['cube'].pose[:3, 3], [0.5, 0, 0.025])
    f.write_text('objects: [{shape: box}]\n')
    with pytest.raises(sc.SceneConfigError, match=r'objects\[0\]: expected a mapping with "name"'):
        sc.load_scene_file(f)
    f.write_text('robots: {robot0: {robot: x, base: {xyz: [1]}}}\n')
    with pytest.raises(sc.SceneConfigError, match=r's\.yaml: robots\.robot0\.base\.xyz'):
        sc.load_scene_file(f)
    f.write_text('{{{')
    with pytest.raises(sc.SceneConfigError, match='malformed'):
        sc.load_scene_file(f)
    with pytest.raises(sc.SceneConfigError, match='does not exist'):
        sc.load_scene_file(tmp_path / 'missing.yaml')


def test_workspace_and_obstacles_of_a_robot_config():
    cfg = load_robot_config('ur5_allegro')
    ws = sc.workspace_box(cfg.sections, 'ur5_allegro')
    if ws is not None:
        c, s = ws
        assert np.all(s > 0)
    assert sc.workspace_box({'motion': {'workspace': {'min': [0, 0, 0], 'max': [1, 2, 3]}}}, 'w')[1].tolist() == \
        [1, 2, 3]
    assert sc.workspace_box({}, 'w') is None
    with pytest.raises(sc.SceneConfigError, match='must exceed'):
        sc.workspace_box({'workspace': {'min': [0, 0, 0], 'max': [1, 0, 3]}}, 'w')
    obs = sc.robot_obstacles({'motion': {'collision': {'obstacles': [
        {'name': 'table', 'box': [1, 2, 0.05], 'xyz': [0.3, 0, -0.025]},
        {'name': 'ball', 'sphere': 0.1}, {'name': 'pole', 'capsule': [0.05, 1.0], 'rpy': [0, 1.5708, 0]}]}}}, 'r')
    assert [o.name for o in obs] == ['table', 'ball', 'pole']
    assert obs[0].shape.size == (1, 2, 0.05) and obs[1].shape.size == (0.1,) and obs[2].shape.kind == 'cylinder'
    with pytest.raises(sc.SceneConfigError, match='exactly one'):
        sc.robot_obstacles({'motion': {'collision': {'obstacles': [{'name': 'x'}]}}}, 'r')
