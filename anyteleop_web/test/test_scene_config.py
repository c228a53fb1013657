"""What the viewer draws from the parsed scene and robot configs: shapes, scene objects, workspaces, poses."""
import numpy as np
import pytest

from anyteleop_core.robots import load_robot_config
from anyteleop_core.scenes import Shape, list_scenes, load_scene, parse_scene
from anyteleop_core.transforms import rpy_to_matrix
from anyteleop_core.robots import Workspace, robot_workspace
from anyteleop_web import scene_config as sc


def test_named_poses_of_parameters():
    name, T = sc.parse_named_pose('robot1: 0, 1.0, 0 0 0 1.5708', 'p')
    assert name == 'robot1' and np.allclose(T[:3, 3], [0, 1, 0]) and np.allclose(T[:3, 0], [0, 1, 0], atol=1e-4)
    name, T = sc.parse_named_pose('/robot0: [1 2 3]', 'p')
    assert name == 'robot0' and np.allclose(T, [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    for bad in ('r: 1 2', 'r: 1 2 3 4', 'r: 1 2 3 0 0 0 1', 'r: 1 2 x', 'r: 1 2 nan', 'no colon here'):
        with pytest.raises(sc.SceneConfigError, match='parameter base_poses'):
            sc.parse_named_pose(bad, 'parameter base_poses')


def test_shapes_draw_as_meshcat_geometry():
    assert sc.shape_spec(Shape('box', (1, 2, 3)), None).geometry().lengths == [1, 2, 3]
    cyl = sc.shape_spec(Shape('cylinder', (0.03, 0.1)), (1.0, 0.0, 0.0, 1.0))
    assert cyl.size == (0.03, 0.1) and cyl.rgba == (1.0, 0.0, 0.0, 1.0)
    cyl.geometry()
    assert sc.shape_spec(Shape('sphere', (0.1,)), None).geometry().radius == 0.1
    assert sc.shape_spec(None, None).size == sc.MODEL_PLACEHOLDER_SIZE        # an authored model without a shape
    with pytest.raises(sc.SceneConfigError, match='unknown shape'):
        sc.ShapeSpec('torus', (1,)).geometry()


def test_every_scene_of_the_repository_draws():
    for name in list_scenes():
        spec = load_scene(name)
        objs = {o.name: o for o in sc.scene_objects(spec)}
        assert objs['table'].shape.kind == 'box' and objs['table'].shape.size == spec.table.size, name
        np.testing.assert_allclose(objs['table'].pose[:3, 3], spec.table.pose.xyz)
        assert objs['table'].shape.rgba == sc.DEFAULT_TABLE_RGBA
        for o in spec.objects:
            assert objs[o.name].shape.kind == o.shape.kind and objs[o.name].shape.size == o.shape.size, (name, o.name)
            objs[o.name].shape.geometry()
        for r in spec.robots:
            load_robot_config(r.robot)


def test_scene_objects_follow_the_parsed_scene():
    spec = parse_scene({'table': {'size': [1, 1, 0.05], 'rgba': [0.1, 0.2, 0.3]},
                        'objects': [{'name': 'cube', 'shape': 'box', 'size': [0.05, 0.05, 0.05],
                                     'pose': {'xyz': [0.5, 0, 0.025], 'rpy': [0, 0, 0.4]}},
                                    {'name': 'mug', 'model': 'mug'}]}, name='s')
    table, cube, mug = sc.scene_objects(spec)
    assert table.name == 'table' and table.shape.rgba == (0.1, 0.2, 0.3, 1.0)
    assert cube.shape.size == (0.05, 0.05, 0.05) and cube.shape.rgba == sc.DEFAULT_OBJECT_RGBA
    np.testing.assert_allclose(cube.pose[:3, :3], rpy_to_matrix(0, 0, 0.4))
    assert mug.shape.size == sc.MODEL_PLACEHOLDER_SIZE


def test_workspace_of_a_robot_config():
    c, s = sc.workspace_box(robot_workspace(load_robot_config("ur5_allegro")))
    assert np.all(s > 0)
    c, s = sc.workspace_box(Workspace((0, 0, 0), (1, 2, 3)))
    assert c.tolist() == [0.5, 1, 1.5] and s.tolist() == [1, 2, 3]
