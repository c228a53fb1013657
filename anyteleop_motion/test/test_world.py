"""One world: motion's collision obstacles are the static geometry of the scene the robot stands in.

Every provided scene with each of its robots, every robot config in at least one scene, and a robot
whose base is off the world origin and rotated: the obstacles of the motion generator's collision
model (shape, size, pose) equal the scene's table and fixed primitive objects expressed in that
robot's base frame, computed here from the scene's own numbers.
"""
from __future__ import annotations

import copy

import coal
import numpy as np
import pytest
import yaml

from anyteleop_core.robots import list_robots
from anyteleop_core.scenes import list_scenes, load_scene, override_robots, parse_scene, scene_path
from anyteleop_core.transforms import make_transform, rpy_to_matrix
from anyteleop_motion.generator import MotionGenerator


def _cases() -> list[tuple[str, str, str | None]]:
    """(scene, robot slot, robot config put into the slot or None for the scene's own)."""
    cases, covered = [], set()
    for name in list_scenes():
        for r in load_scene(name).robots:
            cases.append((name, r.name, None))
            covered.add(r.robot)
    for robot in list_robots():
        if robot not in covered:
            cases.append(('relocate', 'robot0', robot))      # the arm-hand robots fit the relocate slot
    return cases


def _matrix(pose) -> np.ndarray:
    return make_transform(rpy_to_matrix(*pose.rpy), pose.xyz)


def expected_world(scene) -> dict[str, tuple[str, tuple[float, ...], np.ndarray]]:
    """name -> (shape, size, world pose) of the scene's static bodies: the table, fixed primitives."""
    out = {}
    if scene.table is not None:
        out['table'] = ('box', tuple(scene.table.size), _matrix(scene.table.pose))
    for o in scene.objects:
        if o.fixed and not o.visual_only and o.kind in ('box', 'cylinder', 'sphere'):
            p = o.params
            size = tuple(p['size']) if o.kind == 'box' else \
                (p['radius'], p['length']) if o.kind == 'cylinder' else (p['radius'],)
            out[o.name] = (o.kind, tuple(float(v) for v in size), _matrix(o.pose))
    return out


def _shape_of(geom) -> tuple[str, tuple[float, ...]]:
    if isinstance(geom, coal.Box):
        return 'box', tuple(float(v) for v in 2 * np.asarray(geom.halfSide))
    if isinstance(geom, coal.Cylinder):
        return 'cylinder', (float(geom.radius), float(2 * geom.halfLength))
    if isinstance(geom, coal.Sphere):
        return 'sphere', (float(geom.radius),)
    raise AssertionError(f'unexpected obstacle geometry {type(geom).__name__}')


def check_obstacles_are_the_scene(gen: MotionGenerator, scene, slot: str) -> None:
    want = expected_world(scene)
    cm = gen.collision
    T_world_base = _matrix(scene.robot(slot).base)
    got = {}
    for go in list(cm.geom_model.geometryObjects)[cm.n_robot_geoms:]:
        assert go.name.startswith('obstacle/') and go.parentJoint == 0      # fixed to the world
        T_base_ob = gen.robot.T_base_world @ go.placement.homogeneous
        got[go.name[len('obstacle/'):]] = (*_shape_of(go.geometry), T_world_base @ T_base_ob)
    assert set(got) == set(want), (scene.name, slot)
    for name, (shape, size, T) in want.items():
        g_shape, g_size, g_T = got[name]
        assert g_shape == shape, name
        np.testing.assert_allclose(g_size, size, rtol=0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(g_T, T, rtol=0, atol=1e-9, err_msg=name)
        # and the robot is kept away from it: the collision model checks pairs of robot links with it
        assert any(p.scene and p.link2 == name for p in cm.pairs), f'{scene.name}/{slot}: no pair with {name}'


@pytest.mark.parametrize('scene_name, slot, robot', _cases(), ids=lambda v: str(v))
def test_motion_obstacles_are_the_scene_static_geometry_in_the_robot_base_frame(scene_name, slot, robot):
    scene = load_scene(scene_name)
    if robot is not None:
        scene = override_robots(scene, [f'{slot}:{robot}'])
    gen = MotionGenerator(scene.robot(slot).robot, scene=scene, scene_robot=slot)
    check_obstacles_are_the_scene(gen, scene, slot)
    assert 'table' in expected_world(scene)


def test_a_rotated_base_off_the_origin_and_fixed_objects(tmp_path):
    """A base turned about all axes away from the world origin; a fixed wall and post (static), a fixed
    visual-only marker and the movable can (not obstacles)."""
    data = yaml.safe_load(scene_path('relocate').read_text())
    data = copy.deepcopy(data)
    data['robots'][0] = {'name': 'robot0', 'robot': 'xarm7_allegro',
                         'base': {'xyz': [-0.25, 0.4, 0.03], 'rpy': [0.02, -0.03, -2.4]}}
    data['objects'] += [
        {'name': 'wall', 'shape': 'box', 'size': [0.05, 1.2, 0.8], 'fixed': True,
         'pose': {'xyz': [1.0, 0.1, 0.4], 'rpy': [0.0, 0.0, 0.3]}},
        {'name': 'post', 'shape': 'cylinder', 'radius': 0.03, 'length': 0.5, 'fixed': True,
         'pose': {'xyz': [0.3, 0.8, 0.25], 'rpy': [0.4, 0.2, 0.0]}},
        {'name': 'marker', 'shape': 'sphere', 'radius': 0.02, 'fixed': True, 'visual_only': True,
         'pose': {'xyz': [0.4, 0.0, 0.3]}}]
    path = tmp_path / 'turned.yaml'
    path.write_text(yaml.safe_dump(data))
    scene = parse_scene(data, path, 'turned')
    gen = MotionGenerator('xarm7_allegro', scene=str(path), scene_robot='robot0')
    assert sorted(o.name for o in gen.obstacles) == ['post', 'table', 'wall']
    check_obstacles_are_the_scene(gen, scene, 'robot0')
    # the table top (world z = 0) is not the plane z = 0 of this base frame
    table = next(o for o in gen.obstacles if o.name == 'table')
    assert abs(table.pose.xyz[2] + 0.025) > 0.01


def test_without_a_scene_only_self_collision_is_checked():
    gen = MotionGenerator('ur5_allegro')
    assert gen.obstacles == [] and not any(p.scene for p in gen.collision.pairs)
    assert gen.collision.n_robot_geoms == gen.collision.geom_model.ngeoms
    with pytest.raises(Exception, match="no robot named 'robot5'"):
        MotionGenerator('ur5_allegro', scene='relocate', scene_robot='robot5')
